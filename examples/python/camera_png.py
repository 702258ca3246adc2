"""Saves one camera frame (`sge/camera/frame`, a [u8] slice with an
`sge::CameraFrameHeader`) as a PNG file (standard library only).

    python3 camera_png.py [--prefix P] [--timeout S] OUT.png

Takes one of the topic's two subscriber slots while it runs.
"""

import argparse
import json
import struct
import sys
import zlib

import sge_client
import sge_types


def png(width: int, height: int, stride: int, pixels: bytes) -> bytes:
    """An 8-bit RGB PNG of `height` rows of `stride` bytes each."""
    rows = b"".join(
        b"\0" + pixels[y * stride : y * stride + width * 3] for y in range(height)
    )

    def chunk(kind: bytes, data: bytes) -> bytes:
        return (
            struct.pack(">I", len(data))
            + kind
            + data
            + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)
        )

    ihdr = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    return (
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", ihdr)
        + chunk(b"IDAT", zlib.compress(rows, 6))
        + chunk(b"IEND", b"")
    )


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out")
    ap.add_argument("--prefix")
    ap.add_argument("--timeout", type=float, default=10.0)
    a = ap.parse_args()
    node = sge_client.node(sge_client.prefix_from_env(a.prefix))
    try:
        service = sge_client.open_topic(node, "sge/camera/frame", a.timeout)
    except sge_client.NotRunning as e:
        print(e, file=sys.stderr)
        return 2
    subscriber = service.subscriber_builder().create()
    sample = sge_client.receive(subscriber, a.timeout)
    if sample is None:
        print(f"no camera frame within {a.timeout} s", file=sys.stderr)
        return 1
    h = sge_client.copy_of(sample.user_header().contents)
    pixels = bytes(sample.payload().as_memory_view())
    del sample
    # The header comes from another process: check it before trusting it.
    if h.pixel_format != sge_types.PIXEL_FORMAT_RGB3:
        print(f"pixel format 0x{h.pixel_format:08x} is not RGB3", file=sys.stderr)
        return 1
    if h.width == 0 or h.height == 0 or h.stride < h.width * 3:
        print(f"bad frame geometry {h.width}x{h.height} stride {h.stride}", file=sys.stderr)
        return 1
    if len(pixels) < h.stride * h.height:
        print(f"slice of {len(pixels)} bytes is shorter than stride x height", file=sys.stderr)
        return 1
    with open(a.out, "wb") as f:
        f.write(png(h.width, h.height, h.stride, pixels))
    print(
        json.dumps(
            {
                "out": a.out,
                "width": h.width,
                "height": h.height,
                "stride": h.stride,
                "frame_number": h.frame_number,
                "sequence": h.header.sequence,
                "bytes": len(pixels),
            }
        )
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
