#!/usr/bin/env bash
# The replay determinism figure of docs/introspection.md: records N `sge run`
# sessions of the shipped graph in GUIDE (the simulated teacher), each with
# another learner seed (1..N), SECONDS each, with `--record`, and replays
# each recording through a fresh learner (`sge replay FILE --learner`),
# which must reproduce the recorded task set (and every step's task-set
# digest) exactly. Release build.
#
#   bash tools/replay-determinism.sh [N] [SECONDS]   # default 10 sessions of 30 s
#   SGE=target/release/sge bash tools/replay-determinism.sh   # no build (the graph's
#                                    binaries beside it are used if there, else built)
#   KEEP=DIR bash tools/replay-determinism.sh        # keep the recordings in DIR
#
# Takes about N x (SECONDS + 15) s. Prints one line per session and the
# count of identical replays; exits 1 if any differs or cannot be replayed.
set -euo pipefail
cd "$(dirname "$0")/.."
N=${1:-10}
S=${2:-30}
# $SGE (built when unset) and $NOBUILD (the graph's binaries beside it).
. tools/lib/sge-bin.sh
if [ -n "${KEEP:-}" ]; then
  D=$KEEP
  mkdir -p "$D"
else
  D=$(mktemp -d)
  trap 'rm -rf "$D"' EXIT
fi
echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs), load $(cut -d' ' -f1-3 /proc/loadavg)"
echo "$N sessions, GUIDE, $S s each, learner seeds 1..$N ($SGE)"
identical=0
for i in $(seq "$N"); do
  # The core's seed: the graph file with "--seed", "i" added to its args.
  "$SGE" run --print-graph \
    | sed "s|\"--checkpoint\", \"{checkpoint}\"\]|\"--checkpoint\", \"{checkpoint}\", \"--seed\", \"$i\"]|" \
    > "$D/graph$i.toml"
  grep -q -- "\"--seed\", \"$i\"" "$D/graph$i.toml" || { echo "the core's args changed: edit this script" >&2; exit 1; }
  P="sge_det_$$_${i}_"
  if ! "$SGE" run --graph "$D/graph$i.toml" --condition guide --seconds "$S" --prefix "$P" \
    --vicon-port 0 --checkpoint "$D/core$i.ckpt" --record "$D/run$i.mcap" --json "$D/run$i.json" \
    --quiet "${NOBUILD[@]}" > "$D/run$i.out" 2>&1; then
    echo "session $i: sge run failed"; tail -5 "$D/run$i.out"
    continue
  fi
  set +e
  "$SGE" replay "$D/run$i.mcap" --learner --json > "$D/replay$i.json" 2> "$D/replay$i.err"
  rc=$?
  set -e
  python3 - "$i" "$rc" "$D/replay$i.json" "$D/replay$i.err" "$D/run$i.json" <<'PY'
import json, sys
i, rc, rep, err, run = sys.argv[1], int(sys.argv[2]), sys.argv[3], sys.argv[4], sys.argv[5]
tasks = len(json.load(open(run))["tasks"])
try:
    r = json.load(open(rep))
except ValueError:
    print(f"session {i}: exit {rc}, not replayable: {open(err).read().strip()}")
    sys.exit(0)
state = "identical" if r["identical"] else (
    f"DIFFERENT: {r['diverging_steps']} steps diverge (first {r['first_divergence']}), "
    f"{r['missing_inputs']} inputs missing, {len(r['diff'])} tasks differ")
print(f"session {i}: exit {rc}, {r['steps']} steps, {r['recorded_tasks']} recorded tasks "
      f"(run summary: {tasks}), {r['replayed_tasks']} replayed: {state}")
PY
  [ "$rc" = 0 ] && identical=$((identical + 1))
done
echo "identical: $identical of $N"
[ "$identical" = "$N" ]
