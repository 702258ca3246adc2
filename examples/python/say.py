"""Says a line to the robot: publishes an `sge::TextLine` on
`sge/speech/text` and notifies the topic's event service, so the speech
service parses it at once; then waits for its `sge/speech/utterance`.

    python3 say.py [--prefix P] [--timeout S] [--repeat N] [--no-notify] TEXT

Prints one JSON line per line said: the utterance heard (kind, labels,
action) and the latency from publishing to receiving the utterance. With
--no-notify it publishes without notifying: the speech service then hears
the line only at its next periodic wake-up (compare the latencies).
"""

import argparse
import json
import statistics
import sys
import time

import sge_client
import sge_types


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("text")
    ap.add_argument("--prefix")
    ap.add_argument("--timeout", type=float, default=10.0)
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--no-notify", action="store_true")
    ap.add_argument("--source-id", type=int, default=0x5059)  # "PY"
    a = ap.parse_args()
    text = a.text.encode("utf-8")
    if len(text) > 128 or b"\0" in text:
        print("the text must be at most 128 bytes of UTF-8 without NUL", file=sys.stderr)
        return 2
    node = sge_client.node(sge_client.prefix_from_env(a.prefix))
    try:
        lines = sge_client.open_topic(node, "sge/speech/text", a.timeout)
        heard = sge_client.open_topic(node, "sge/speech/utterance", a.timeout)
    except sge_client.NotRunning as e:
        print(e, file=sys.stderr)
        return 2
    publisher = lines.publisher_builder().create()
    notifier = sge_client.open_notifier(node, "sge/speech/text")
    subscriber = heard.subscriber_builder().create()
    # Sleep until the speech service notifies its utterance (no polling).
    wake = sge_client.open_listener(node, "sge/speech/utterance")
    latencies = []
    for sequence in range(a.repeat):
        while subscriber.receive() is not None:  # drop older utterances
            pass
        now = time.monotonic_ns()  # CLOCK_MONOTONIC, like the graph's times
        sample = publisher.loan_uninit()
        header = sample.user_header().contents
        header.sequence, header.born_at_ns, header.published_at_ns = sequence, now, now
        header.source_id, header.run_id = a.source_id, 0
        del header
        sample = sample.write_payload(sge_types.TextLine(text=text, spoken_at_ns=now))
        sample.send()
        if not a.no_notify:
            notifier.notify_with_custom_event_id(sge_client.SAMPLE_EVENT)
        end = time.monotonic() + a.timeout
        utterance = None
        while utterance is None and time.monotonic() < end:
            s = sge_client.receive(subscriber, end - time.monotonic(), wake)
            if s is None:
                break
            u = s.payload().contents
            if u.text == text:
                utterance = sge_client.copy_of(u)
            del u, s
        if utterance is None:
            print(f"no utterance for {a.text!r} within {a.timeout} s", file=sys.stderr)
            return 1
        ms = (time.monotonic_ns() - now) / 1e6
        latencies.append(ms)
        act = utterance.act
        kind = sge_types.ScaffoldKind.parse(act.kind)
        n = min(act.label_count, sge_types.MAX_LABELS)
        print(
            json.dumps(
                {
                    "text": sge_client.fixed_str(utterance.text),
                    "kind": kind.name if kind is not None else f"unknown {act.kind}",
                    # A nested char[4][16]: each entry is an array, its bytes are .value.
                    "labels": [sge_client.fixed_str(act.labels[i].value) for i in range(n)],
                    "action": sge_client.fixed_str(act.action),
                    "notified": not a.no_notify,
                    "latency_ms": round(ms, 3),
                }
            ),
            flush=True,
        )
    if a.repeat > 1:
        print(
            json.dumps(
                {
                    "notified": not a.no_notify,
                    "n": len(latencies),
                    "median_ms": round(statistics.median(latencies), 3),
                    "max_ms": round(max(latencies), 3),
                }
            )
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
