#!/usr/bin/env bash
# The Ray recipe for a database build spread over a cluster (scripts/ray_build.py,
# docs/database-build.md): a local Ray cluster on this machine, one task per shard calling
# the graspmatch binary, then the merge, checked byte for byte against the unsharded build.
# Needs python3 with venv and the package index; run by .ci/run.
#   scripts/ray-tests.sh [pytest args...]
set -euo pipefail
cd "$(dirname "$0")/.."
VENV=${GRASPMATCH_RAY_VENV:-target/ray-venv}
if [[ ! -x "$VENV/bin/python" ]]; then
  python3 -m venv "$VENV"
fi
"$VENV/bin/python" -m pip install -q --disable-pip-version-check "ray>=2.9,<3" "pytest>=7"
# The CLI as `cargo test --workspace` builds it (after the README's test command this
# builds nothing).
cargo test -q --workspace --no-run
RAY_USAGE_STATS_ENABLED=0 GRASPMATCH_BIN="$PWD/target/debug/graspmatch" \
  "$VENV/bin/python" -m pytest -q -p no:cacheprovider scripts/tests "$@"
