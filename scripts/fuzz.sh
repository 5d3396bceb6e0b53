#!/usr/bin/env bash
# Runs every cargo-fuzz target of fuzz/ for a while each (default 10 minutes), growing the
# corpora kept in fuzz/corpus/<target>/. Needs a nightly toolchain and cargo-fuzz (installed
# here from crates.io when missing). Outside the required CI path: run on a schedule
# (docs/fuzzing.md). A crash leaves its input in fuzz/artifacts/<target>/ and stops the script.
#   scripts/fuzz.sh [seconds-per-target] [target...]
set -euo pipefail
cd "$(dirname "$0")/.."
SECONDS_PER_TARGET=${1:-600}
shift || true
if ! cargo +nightly --version >/dev/null 2>&1; then
  echo "fuzz.sh: needs a nightly toolchain: rustup toolchain install nightly" >&2
  exit 2
fi
if ! cargo +nightly fuzz --version >/dev/null 2>&1; then
  cargo +nightly install --locked cargo-fuzz
fi
targets=("$@")
if [[ ${#targets[@]} -eq 0 ]]; then
  mapfile -t targets < <(cd fuzz && cargo +nightly fuzz list)
fi
for t in "${targets[@]}"; do
  mkdir -p "fuzz/corpus/$t"
  echo "fuzz.sh: $t for ${SECONDS_PER_TARGET} s" >&2
  (cd fuzz && cargo +nightly fuzz run "$t" "corpus/$t" -- \
    -max_total_time="$SECONDS_PER_TARGET" -max_len=1048576 -rss_limit_mb=4096)
done
