"""Prints the learner's belief state (`sge/belief/state`) as JSON lines.

    python3 read_belief.py [--prefix P] [--count N] [--timeout S] [--dump FILE]

--dump writes each sample's raw bytes (user header, then payload) for
examples/c/sge_decode.
"""

import argparse
import json
import sys

import sge_client
import sge_types


def belief_json(state: sge_types.BeliefState, problems: list) -> dict:
    """The fields of a BeliefState, validated."""
    count = state.belief_count
    if count > sge_types.MAX_BELIEFS:
        problems.append(f"belief_count {count} over {sge_types.MAX_BELIEFS}")
        count = sge_types.MAX_BELIEFS
    beliefs = []
    for b in state.beliefs[:count]:
        n = b.percept_count
        if n > sge_types.MAX_PERCEPTS:
            problems.append(f"percept_count {n} over {sge_types.MAX_PERCEPTS}")
            n = sge_types.MAX_PERCEPTS
        percepts = {}
        for p in b.percepts[:n]:
            try:
                percepts[sge_client.fixed_str(p.name)] = sge_client.fixed_str(p.value)
            except UnicodeDecodeError as e:
                problems.append(f"belief {b.belief_id}: {e}")
        beliefs.append({"belief_id": b.belief_id, "stale": b.stale == 1, "percepts": percepts})
    return {"state_id": state.state_id, "belief_count": state.belief_count, "beliefs": beliefs}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--prefix")
    ap.add_argument("--count", type=int, default=1)
    ap.add_argument("--timeout", type=float, default=10.0)
    ap.add_argument("--dump")
    a = ap.parse_args()
    node = sge_client.node(sge_client.prefix_from_env(a.prefix))
    try:
        service = sge_client.open_topic(node, "sge/belief/state", a.timeout)
    except sge_client.NotRunning as e:
        print(e, file=sys.stderr)
        return 2
    subscriber = service.subscriber_builder().create()
    dump = open(a.dump, "wb") if a.dump else None
    bad = 0
    for _ in range(a.count):
        sample = sge_client.receive(subscriber, a.timeout)
        if sample is None:
            print(f"no belief state within {a.timeout} s", file=sys.stderr)
            return 1
        header = sample.user_header().contents
        state = sample.payload().contents
        problems: list = []
        line = {"header": sge_client.header_dict(header), **belief_json(state, problems)}
        if dump:
            dump.write(sge_client.struct_bytes(header, sge_types.SampleHeader))
            dump.write(sge_client.struct_bytes(state, sge_types.BeliefState))
        del header, state, sample
        if problems:
            line["problems"] = problems
            bad += 1
        print(json.dumps(line), flush=True)
    if dump:
        dump.close()
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
