#!/usr/bin/env bash
# The build figures of docs/architecture.md ("Build figures"): a clean
# release build of the workspace, a clean test build, the incremental
# rebuild of `sge` after touching one benchmark file and after touching the
# learner, the release `sge`'s size, and the packages the supervisor crate
# links. Run from the workspace root on a quiet machine:
#   bash tools/build-figures.sh TARGET_DIR [BENCH_FILE] [LEARNER_FILE] [SUPERVISOR_PACKAGE]
# TARGET_DIR is removed first (a clean build). The defaults are this
# layout's: tools/rig/src/bench/hop.rs, learner/src/lib.rs, sge-launch.
set -euo pipefail
T=${1:?usage: bash tools/build-figures.sh TARGET_DIR [BENCH_FILE] [LEARNER_FILE] [SUPERVISOR]}
BENCH=${2:-tools/rig/src/bench/hop.rs}
LEARN=${3:-learner/src/lib.rs}
SUP=${4:-sge-launch}
export CARGO_TARGET_DIR=$T
export CARGO_TERM_COLOR=never
rm -rf "$T"
seconds() {
  local s e
  s=$(date +%s.%N)
  "$@" >/dev/null 2>&1
  e=$(date +%s.%N)
  echo "$e - $s" | bc
}
echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs), $(uptime)"
echo "clean release build: $(seconds cargo build --release --workspace) s"
echo "clean test build (cargo test --workspace --no-run): $(seconds cargo test --workspace --no-run) s"
# The dev `sge` once (resolved without dev-dependencies: not the test build).
cargo build --bin sge >/dev/null 2>&1
for round in 1 2; do
  touch "$BENCH"
  echo "sge after touching $BENCH ($round): $(seconds cargo build --bin sge) s"
  touch "$LEARN"
  echo "sge after touching $LEARN ($round): $(seconds cargo build --bin sge) s"
done
echo "release sge: $(stat -c %s "$T/release/sge") bytes"
closure=$(cargo tree -p "$SUP" -e normal,build --prefix none --no-dedupe 2>/dev/null | sed 's/ (\*)//' | sort -u | wc -l)
echo "packages $SUP links (cargo tree -e normal,build): $closure of $(grep -c '^name = ' Cargo.lock) in Cargo.lock"
echo "end: $(uptime)"
