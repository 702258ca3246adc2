#!/usr/bin/env python3
"""Convert a PocketSphinx `sendump` (quantized semi-continuous / PTM mixture
weights) into a Sphinx-III binary `mixture_weights` file, as SphinxTrain's
`bw`, `map_adapt` and `mllr_solve` expect.

Python 3 port of SphinxTrain's python/cmusphinx/sendump.py (Python 2 +
numpy); pure standard library.

Usage: sendump.py IN_SENDUMP OUT_MIXW

The sendump format (pocketsphinx ptm_mgau.c / s2_semi_mgau.c read_sendump):
  int32 len, string (title, NUL-terminated)
  { int32 len, string }*   header lines ("feature_count 3", "cluster_count 0",
                           "mixw_shift N", ...), terminated by int32 0
  if cluster_count == 0: int32 n_density (#codewords), int32 n_sen (#pdfs)
  for each feature stream f, for each density d: n_sen uint8
      value v: weight = 1.0001 ** -(v << mixw_shift)   (mixw_shift default 10)
The output is the s3 3-d array [n_sen][n_feat][n_density] of float32.
"""
import array
import struct
import sys


def read_sendump(path):
    with open(path, "rb") as fh:
        data = fh.read()
    pos = 0
    fmt = "<I"

    def read_u32():
        nonlocal pos, fmt
        (n,) = struct.unpack_from(fmt, data, pos)
        if n > 65536 and fmt == "<I":  # other-endian file
            fmt = ">I"
            (n,) = struct.unpack_from(fmt, data, pos)
        pos += 4
        return n

    def read_str():
        nonlocal pos
        n = read_u32()
        if n == 0:
            return None
        s = data[pos:pos + n].rstrip(b"\0").decode("latin-1")
        pos += n
        return s

    read_str()  # title
    hdr = {}
    while True:
        line = read_str()
        if line is None:
            break
        parts = line.split()
        if len(parts) == 2 and parts[1].lstrip("-").isdigit():
            hdr[parts[0]] = int(parts[1])
    n_feat = hdr.get("feature_count", 0)
    shift = hdr.get("mixw_shift", 10)
    n_clust = hdr.get("cluster_count", 0)
    if n_clust != 0:
        raise SystemExit("clustered sendump (cluster_count %d) not supported" % n_clust)
    if hdr.get("cluster_bits", 8) != 8:
        raise SystemExit("only 8-bit sendump values are supported")
    n_density = read_u32()
    n_sen = read_u32()
    need = n_feat * n_density * n_sen
    if len(data) - pos != need:
        raise SystemExit("sendump: expected %d bytes of weights, found %d"
                         % (need, len(data) - pos))
    # Precompute the 256 possible weights.
    table = [1.0001 ** -(v << shift) for v in range(256)]
    # mixw[s][f][d]
    out = array.array("f", bytes(4 * need))
    for f in range(n_feat):
        for d in range(n_density):
            row = data[pos:pos + n_sen]
            pos += n_sen
            base = f * n_density + d
            stride = n_feat * n_density
            for s, v in enumerate(row):
                out[s * stride + base] = table[v]
    return n_sen, n_feat, n_density, out


def write_s3_3d(path, d1, d2, d3, values):
    with open(path, "wb") as fh:
        head = b"s3\nversion 1.0\n"
        tail = b"endhdr\n"
        lsb = (len(head) + len(tail)) & 3
        if lsb:
            head += b" " * (4 - lsb)
        fh.write(head + tail)
        fh.write(struct.pack("=i", 0x11223344))
        fh.write(struct.pack("=IIII", d1, d2, d3, d1 * d2 * d3))
        values.tofile(fh)


def main(argv):
    if len(argv) != 3:
        print(__doc__.split("\n\n")[2], file=sys.stderr)
        return 2
    n_sen, n_feat, n_density, mixw = read_sendump(argv[1])
    print("senones %d, streams %d, densities %d" % (n_sen, n_feat, n_density),
          file=sys.stderr)
    write_s3_3d(argv[2], n_sen, n_feat, n_density, mixw)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
