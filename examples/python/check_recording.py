"""Checks an `sge record` / `sge run --record` MCAP file with the `mcap` package.

    python3 check_recording.py RUN.mcap [--summary RUN.json] [--tolerance 0.01]

Reads the file with the Python `mcap` reader (not the runtime's code) and
checks that every topic of sge_types.TOPICS is a channel of the file, that
every channel has a schema (with data), that the message counts of the
summary section equal the messages actually read, and that each raw message
(encoding `sge-repr-c`) has the size of its topic's user header and payload.
With --summary (the `sge run --json` file), each topic's message count must
match the run's `samples` within the tolerance (default 1 %, at least one
message).

Prints one JSON object (channels, schemas, per-topic counts, problems);
exits 0 if there are no problems, 1 if there are, 2 if the file cannot be
read.
"""

import argparse
import ctypes
import json
import math
import struct
import sys
from collections import Counter

from mcap.exceptions import McapError
from mcap.reader import make_reader

import sge_types

RAW = "sge-repr-c"


def raw_size(topic: sge_types.Topic):
    """The size of a raw message of `topic`, or None for a slice topic."""
    if topic.is_slice:
        return None
    return ctypes.sizeof(topic.user_header) + ctypes.sizeof(topic.payload)


def check(path: str, run: dict, tolerance: float) -> dict:
    """The report of `path` (raises McapError, OSError, struct.error if unreadable)."""
    problems = []
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        if summary is None:
            return {"problems": ["no summary section (the recording was cut short?)"]}
        read = Counter()
        bad_size = Counter()
        for _schema, channel, message in reader.iter_messages():
            read[channel.id] += 1
            if channel.message_encoding == RAW and channel.topic in sge_types.TOPICS:
                want = raw_size(sge_types.TOPICS[channel.topic])
                if want is not None and len(message.data) != want:
                    bad_size[channel.topic] += 1
    stats = summary.statistics
    counted = stats.channel_message_counts if stats else {}
    raw = {}
    for cid, ch in summary.channels.items():
        schema = summary.schemas.get(ch.schema_id)
        if schema is None or not schema.data:
            problems.append(f"channel {ch.topic} ({ch.message_encoding}) has no schema")
        if counted.get(cid, 0) != read[cid]:
            problems.append(
                f"channel {ch.topic}: the summary counts {counted.get(cid, 0)}, "
                f"{read[cid]} were read"
            )
        if ch.message_encoding == RAW:
            raw[ch.topic] = read[cid]
    for t in sge_types.TOPICS:
        if t not in raw:
            problems.append(f"no channel for topic {t}")
    for t, n in bad_size.items():
        problems.append(f"{t}: {n} messages of the wrong size")
    topics = {t: {"recorded": n} for t, n in sorted(raw.items())}
    for t, n in sorted((run or {}).get("samples", {}).items()):
        rec = raw.get(t, 0)
        allowed = max(1, math.ceil(n * tolerance))
        topics.setdefault(t, {"recorded": rec})["run"] = n
        if abs(rec - n) > allowed:
            problems.append(f"{t}: recorded {rec}, the run counted {n} (more than {allowed} apart)")
    return {
        "file": path,
        "channels": len(summary.channels),
        "schemas": len(summary.schemas),
        "messages": sum(read.values()),
        "topics": topics,
        "problems": problems,
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("file")
    ap.add_argument("--summary", help="the JSON summary of sge run (--json)")
    ap.add_argument("--tolerance", type=float, default=0.01)
    a = ap.parse_args()
    run = None
    if a.summary:
        try:
            with open(a.summary) as f:
                run = json.load(f)
        except (OSError, ValueError) as e:
            print(f"cannot read the run summary {a.summary}: {e}", file=sys.stderr)
            return 2
    try:
        report = check(a.file, run, a.tolerance)
    except (OSError, McapError, struct.error, ValueError) as e:
        print(f"cannot read {a.file} as MCAP: {e}", file=sys.stderr)
        return 2
    print(json.dumps(report))
    for p in report["problems"]:
        print(f"problem: {p}", file=sys.stderr)
    return 1 if report["problems"] else 0


if __name__ == "__main__":
    sys.exit(main())
