"""Prints motion-capture frames (`sge/mocap/frame`) as JSON lines.

    python3 read_mocap.py [--prefix P] [--count N] [--timeout S] [--dump FILE]

--dump writes each sample's raw bytes (user header, then payload) for
examples/c/sge_decode.
"""

import argparse
import json
import sys

import sge_client
import sge_types


def frame_json(frame: sge_types.MocapFrame, problems: list) -> dict:
    """The fields of a MocapFrame, validated."""
    count = frame.body_count
    if count > sge_types.MAX_BODIES:
        problems.append(f"body_count {count} over {sge_types.MAX_BODIES}")
        count = sge_types.MAX_BODIES
    bodies = []
    for b in frame.bodies[:count]:
        try:
            name = sge_client.fixed_str(b.name)
        except UnicodeDecodeError as e:
            problems.append(str(e))
            continue
        bodies.append(
            {
                "name": name,
                "valid": b.valid == 1,
                "translation_mm": list(b.translation_mm),
                "rotation_quat": list(b.rotation_quat),
            }
        )
    return {"frame_number": frame.frame_number, "body_count": frame.body_count, "bodies": bodies}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--prefix")
    ap.add_argument("--count", type=int, default=1)
    ap.add_argument("--timeout", type=float, default=10.0)
    ap.add_argument("--dump")
    a = ap.parse_args()
    node = sge_client.node(sge_client.prefix_from_env(a.prefix))
    try:
        service = sge_client.open_topic(node, "sge/mocap/frame", a.timeout)
    except sge_client.NotRunning as e:
        print(e, file=sys.stderr)
        return 2
    subscriber = service.subscriber_builder().create()
    dump = open(a.dump, "wb") if a.dump else None
    bad = 0
    for _ in range(a.count):
        sample = sge_client.receive(subscriber, a.timeout)
        if sample is None:
            print(f"no mocap frame within {a.timeout} s", file=sys.stderr)
            return 1
        header = sample.user_header().contents
        frame = sample.payload().contents
        problems: list = []
        line = {"header": sge_client.header_dict(header), **frame_json(frame, problems)}
        if dump:
            dump.write(sge_client.struct_bytes(header, sge_types.SampleHeader))
            dump.write(sge_client.struct_bytes(frame, sge_types.MocapFrame))
        del header, frame, sample
        if problems:
            line["problems"] = problems
            bad += 1
        print(json.dumps(line), flush=True)
    if dump:
        dump.close()
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
