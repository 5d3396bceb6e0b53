#!/usr/bin/env bash
# graspmatch's exhaustive scan against FAISS's IndexBinaryFlat on the same bits (README,
# "Speed"). Makes a venv with faiss-cpu and numpy from PyPI, a database of 60 generated
# objects (or uses the one given), and prints both scan rates and their ratio.
#   scripts/faiss-compare.sh [DB.gmdb]
set -euo pipefail
cd "$(dirname "$0")/.."
W=target/faiss-compare
mkdir -p "$W"
cargo build --release --quiet
BIN=$PWD/target/release/graspmatch
if [ ! -x "$W/venv/bin/python" ]; then
  python3 -m venv "$W/venv"
  "$W/venv/bin/pip" install --quiet faiss-cpu numpy
fi
DB=${1:-}
if [ -z "$DB" ]; then
  DB=$W/db.gmdb
  if [ ! -f "$DB" ]; then
    "$BIN" objects generate --count 60 --seed 7 --out "$W/objects"
    "$BIN" build-db --objects "$W/objects" --out "$DB"
  fi
fi
"$W/venv/bin/python" scripts/faiss_compare.py "$DB" --graspmatch "$BIN" --json "$W/figures.json"
