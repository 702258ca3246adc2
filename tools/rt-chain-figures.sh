#!/bin/sh
# The figures of docs/performance.md, "Real-time settings": `sge bench
# --suites chain` with and without the robot graph's real-time settings for
# sge-core (cpu_affinity [1], SCHED_FIFO 50, mlockall; tools/launch/graph/robot.toml),
# under a CPU-heavy background load (one busy `yes` per CPU), alternated
# ROUNDS times (default 2).
#
# `sge bench` starts the services next to its own executable, so the RT
# variant runs a copy of `sge` beside a wrapper that execs the real sge-core
# the way `sge run` does: affinity and SCHED_FIFO set before exec, and
# SGE_MLOCKALL=1 (honoured by sge_ipc::init_tracing). The bench driver and
# the other services run as usual in both variants.
#
# Needs: cargo build --release -p sge -p sge-vicon -p sge-core -p sge-speech;
# CAP_SYS_NICE (root, or LimitRTPRIO) for chrt -f; taskset and chrt (util-linux).
# Usage: tools/rt-chain-figures.sh [OUT_DIR]   (default: target/rt-chain)
set -eu
ROOT=$(cd "$(dirname "$0")/.." && pwd)
REL="$ROOT/target/release"
OUT=${1:-"$ROOT/target/rt-chain"}
ROUNDS=${ROUNDS:-2}
mkdir -p "$OUT"
RT="$OUT/rtbin"
rm -rf "$RT"; mkdir -p "$RT"
# RT_SERVICES: the services given the settings (default: the core, as in
# the robot graph; e.g. RT_SERVICES="sge-vicon sge-core sge-speech").
RT_SERVICES=${RT_SERVICES:-sge-core}
cp "$REL/sge" "$RT/sge"
for s in sge-vicon sge-core sge-speech; do
  case " $RT_SERVICES " in
    *" $s "*)
      printf '#!/bin/sh\nexec env SGE_MLOCKALL=1 taskset -c 1 chrt -f 50 %s/%s "$@"\n' "$REL" "$s" > "$RT/$s"
      chmod +x "$RT/$s" ;;
    *) ln -s "$REL/$s" "$RT/$s" ;;
  esac
done
chrt -f 50 true || { echo "chrt -f 50 refused: needs CAP_SYS_NICE" >&2; exit 1; }
pids=""
for _ in $(seq "$(nproc)"); do yes > /dev/null & pids="$pids $!"; done
trap 'kill $pids 2>/dev/null || true' EXIT INT TERM
{ uname -a; nproc; grep -m1 'model name' /proc/cpuinfo; echo "RT_SERVICES: $RT_SERVICES"; echo "load at start: $(cat /proc/loadavg)"; } > "$OUT/machine.txt"
for round in $(seq "$ROUNDS"); do
  "$REL/sge" bench --suites chain --json "$OUT/plain-$round.json" > "$OUT/plain-$round.txt" 2>&1
  "$RT/sge" bench --suites chain --json "$OUT/rt-$round.json" > "$OUT/rt-$round.txt" 2>&1
done
echo "load at end: $(cat /proc/loadavg)" >> "$OUT/machine.txt"
rm -rf "$RT"
echo "chain rows (p50 / p99 / p99.9 us):"
for f in "$OUT"/plain-*.json "$OUT"/rt-*.json; do
  python3 - "$f" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
rows = d["suites"]["chain"]
for r in rows:
    print(f"{sys.argv[1].rsplit('/', 1)[-1]:14} {r['name'][:48]:48} n={r['n']:5} p50={r['p50_us']:8.1f} p99={r['p99_us']:8.1f} p99.9={r['p999_us']:9.1f}")
PY
done
