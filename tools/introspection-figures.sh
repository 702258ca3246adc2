#!/usr/bin/env bash
# The figures of docs/introspection.md: `sge echo` / `sge hz` attach time,
# recording overhead (CPU, dropped and lost samples) and MCAP size per
# minute, on the shipped graph in GUIDE with the simulated camera at
# 640x480 (10 Hz) and the Vicon at 100 Hz. Release build.
#
#   bash tools/introspection-figures.sh [SECONDS]   # default 60 s per recording
#   SGE=target/release/sge bash tools/introspection-figures.sh   # no build
#
# Also, with the Python packages of examples/python/requirements.txt: the
# latency of a line said with and without notifying the event service
# (say.py), and a SECONDS `sge run --record` read by the Python mcap reader
# (check_recording.py against the run summary).
#
# Takes about 3 x SECONDS + 60 s. Prints one block of figures; the machine
# and its load are printed with them.
set -euo pipefail
cd "$(dirname "$0")/.."
S=${1:-60}
# $SGE (built when unset) and $NOBUILD (the graph's binaries beside it).
. tools/lib/sge-bin.sh
D=$(mktemp -d)
P="sge_fig_$$_"
RUN=""
trap '[ -n "$RUN" ] && kill "$RUN" 2>/dev/null || true; wait 2>/dev/null || true; rm -rf "$D"' EXIT
"$SGE" run --print-graph \
  | sed 's|"--vicon-addr", "127.0.0.1:{vicon_port}"|"--vicon-addr", "127.0.0.1:{vicon_port}", "--width", "640", "--height", "480"|' \
  > "$D/graph.toml"
grep -q -- '"--width", "640"' "$D/graph.toml" || { echo "the world's args changed: edit this script" >&2; exit 1; }
"$SGE" run --graph "$D/graph.toml" --condition guide --seconds $((2 * S + 30)) --prefix "$P" \
  --vicon-port 0 --quiet --json "$D/run.json" "${NOBUILD[@]}" > "$D/run.out" 2>&1 &
RUN=$!
until "$SGE" echo sge/mocap/frame --prefix "$P" --count 1 --seconds 2 > /dev/null 2>&1; do
  kill -0 "$RUN" 2>/dev/null || { cat "$D/run.out"; exit 1; }
  sleep 0.5
done
echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs), load $(cut -d' ' -f1-3 /proc/loadavg)"
echo "--- attach (10 tries each)"
for i in $(seq 10); do "$SGE" hz sge/mocap/frame --prefix "$P" --seconds 0.3 --json; done > "$D/hz.jsonl"
for i in $(seq 10); do
  t0=$(date +%s%N); "$SGE" echo sge/mocap/frame --prefix "$P" --count 1 > /dev/null; t1=$(date +%s%N)
  echo $(( (t1 - t0) / 1000 ))
done > "$D/echo.txt"
python3 - "$D/hz.jsonl" "$D/echo.txt" <<'PY'
import json, statistics, sys
hz = [json.loads(l)["attach_ms"] for l in open(sys.argv[1])]
echo = [int(l) / 1000 for l in open(sys.argv[2])]
print(f"sge hz sge/mocap/frame: first sample {statistics.median(hz):.1f} ms after start (median, max {max(hz):.1f})")
print(f"sge echo sge/mocap/frame --count 1: {statistics.median(echo):.1f} ms wall, process start to exit (median, max {max(echo):.1f})")
PY
echo "--- sge hz, 5 s"
"$SGE" hz sge/mocap/frame --prefix "$P" --seconds 5 | tail -2 | head -1
"$SGE" hz sge/camera/frame --prefix "$P" --seconds 5 | tail -2 | head -1
echo "--- examples/python/say.py, 20 lines: notified, then not (publish to utterance)"
if python3 -c "import iceoryx2" 2> /dev/null; then
  for mode in "" "--no-notify"; do
    (cd examples/python && python3 say.py --prefix "$P" --repeat 20 --timeout 5 $mode "Look Leo, it's blue" | tail -1)
  done
else
  echo "skipped: no iceoryx2 Python package (pip install -r examples/python/requirements.txt)"
fi
for mode in "" "--no-foxglove"; do
  echo "--- sge record $mode, $S s"
  /usr/bin/time -f "wall %e s, user %U s, sys %S s, max RSS %M KB" \
    "$SGE" record "$D/rec.mcap" --prefix "$P" --seconds "$S" $mode --json "$D/rec.json" 2> "$D/time.txt" > /dev/null
  tail -1 "$D/time.txt"
  python3 - "$D/rec.json" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))
lost = sum(t["lost_before_queue"] for t in r["topics"])
print(f"{r['messages']} messages, {r['bytes'] / 1e6:.2f} MB = {r['bytes'] / 1e6 / r['seconds'] * 60:.1f} MB per minute, "
      f"CPU {r['cpu_percent']:.1f} % of a core, dropped {r['dropped']}, lost before the queue {lost}, "
      f"queue peak {r['queue_peak_bytes'] / 1e6:.1f} MB")
for t in r["topics"]:
    if t["topic"] in ("sge/mocap/frame", "sge/camera/frame", "sge/sim/camera_raw"):
        print(f"  {t['topic']}: {t['written']} written ({t['written'] / r['seconds']:.1f}/s)")
PY
done
kill "$RUN" 2> /dev/null || true
wait "$RUN" 2> /dev/null || true
RUN=""
echo "--- sge run --record, $S s, read by the Python mcap package"
if python3 -c "import mcap" 2> /dev/null; then
  "$SGE" run --graph "$D/graph.toml" --condition guide --seconds "$S" --prefix "${P}rec_" \
    --vicon-port 0 --quiet --record "$D/run.mcap" --json "$D/run2.json" "${NOBUILD[@]}" > "$D/run2.out" 2>&1 \
    || { tail -5 "$D/run2.out"; exit 1; }
  (cd examples/python && python3 check_recording.py "$D/run.mcap" --summary "$D/run2.json") > "$D/check.json" || true
  python3 - "$D/check.json" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))
worst = max((abs(t["recorded"] - t["run"]) / max(t["run"], 1), k) for k, t in r["topics"].items() if "run" in t)
apart = (f"largest count difference to the run summary {worst[0] * 100:.2f} % ({worst[1]})"
         if worst[0] > 0 else "every topic's count equal to the run summary's")
print(f"{r['channels']} channels, {r['schemas']} schemas, {r['messages']} messages; {apart}; "
      f"problems: {r['problems'] or 'none'}")
PY
else
  echo "skipped: no mcap Python package (pip install -r examples/python/requirements.txt)"
fi
