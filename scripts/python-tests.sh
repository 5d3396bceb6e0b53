#!/usr/bin/env bash
# Builds the graspmatch Python package (crates/graspmatch-python) in a venv of its own,
# installs the wheel and runs its pytest suite against the CLI. Needs python3 with venv
# and the package index; run by .ci/run.
#   scripts/python-tests.sh [pytest args...]
set -euo pipefail
cd "$(dirname "$0")/.."
VENV=${GRASPMATCH_VENV:-target/py-venv}
if [[ ! -x "$VENV/bin/python" ]]; then
  python3 -m venv "$VENV"
fi
"$VENV/bin/python" -m pip install -q --disable-pip-version-check "maturin>=1.5,<2" "numpy>=1.21" "pytest>=7" "trimesh>=4"
# The CLI the tests compare against, built as `cargo test --workspace` builds it (the same
# features, so after the README's test command this builds nothing).
cargo test -q --workspace --no-run
rm -rf target/wheels
# The dev profile (optimised dependencies) shares the workspace's compiled crates.
"$VENV/bin/maturin" build -q --profile dev --compatibility linux \
  -m crates/graspmatch-python/Cargo.toml -o target/wheels
"$VENV/bin/python" -m pip install -q --disable-pip-version-check --force-reinstall --no-deps target/wheels/graspmatch-*.whl
GRASPMATCH_BIN="$PWD/target/debug/graspmatch" "$VENV/bin/python" -m pytest -q -p no:cacheprovider \
  crates/graspmatch-python/tests "$@"
