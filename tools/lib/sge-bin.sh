# Sourced by the figure scripts in tools/: the `sge` binary to run and how
# `sge run` finds the graph's binaries.
#   SGE      path to sge; when unset, a release `sge` is built and used.
#   NOBUILD  `sge run` options that use the graph's binaries beside $SGE when
#            they are built there (else `sge run` builds them).
if [ -z "${SGE:-}" ]; then
  cargo build --release -q -p sge --bin sge
  SGE=target/release/sge
fi
NOBUILD=()
if [ -x "$(dirname "$SGE")/sge-core" ] && [ -x "$(dirname "$SGE")/sge-world" ]; then
  NOBUILD=(--no-build --bin-dir "$(dirname "$SGE")")
fi
