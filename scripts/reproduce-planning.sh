#!/usr/bin/env bash
# README "Planning on new objects", the db default rows of "New objects", and the physics
# cross-check of docs/physics.md, from the test objects and databases that
# scripts/reproduce-generalisation.sh leaves in target/generalisation (run it first, or
# REUSE_DB=1 it). About an hour on the project's 2-core machine, half of it `db default`.
# The cross-check needs `pip install mujoco numpy`.
#   scripts/reproduce-planning.sh
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=$PWD/target/release/graspmatch
W=target/generalisation
TEST=("$W/gen-test" "$W/ycb-test")
cargo build --release --quiet
# The planning benchmark on the calibrated physics-labelled database, then on db default's.
$BIN experiment plan --db "$W/phys-cal.gmdb" --objects "${TEST[@]}" --clutter 10 --out-dir docs/results/plan
DEFAULT=$($BIN db default --cache "$W/cache" | tail -1)
$BIN experiment plan --db "$DEFAULT" --objects "${TEST[@]}" --clutter 10 --out-dir docs/results/plan-default
# Two more seeds of the single objects: one seed's 65 scenes give top-1 to about ±0.1.
for SEED in 2 3; do
  $BIN experiment plan --db "$DEFAULT" --objects "${TEST[@]}" --clutter 0 --seed $SEED \
    --out-dir "$W/res/plan-default-seed$SEED"
done
$BIN experiment generalisation --db "$DEFAULT" --objects "${TEST[@]}" --object-counts 0 \
  --out-dir docs/results/generalisation/default-9
# The untouched set: 130 objects of another seed, planned once (README "On objects no round
# of tuning has seen").
$BIN objects generate --count 130 --seed 3 --out "$W/gen-fresh"
$BIN experiment plan --db "$DEFAULT" --objects "$W/gen-fresh" --clutter 0 --out-dir docs/results/plan-fresh
# The physics trial against MuJoCo.
mkdir -p "$W/crosscheck" docs/results/physics-crosscheck
$BIN experiment physics-export --objects "${TEST[@]}" --per-object 8 --out "$W/crosscheck/export.json"
X=docs/results/physics-crosscheck
python3 scripts/mujoco_crosscheck.py "$W/crosscheck/export.json" --out "$X/crosscheck-mujoco.json"
python3 scripts/mujoco_crosscheck.py "$W/crosscheck/export.json" --skip-between-pads --out "$X/skip-between-pads.json"
python3 scripts/mujoco_crosscheck.py "$W/crosscheck/export.json" --solref "" --out "$X/mujoco-default-solref.json"
python3 scripts/mujoco_crosscheck.py "$W/crosscheck/export.json" --impratio 1 --out "$X/impratio-1.json"
find docs/results/plan docs/results/plan-default docs/results/plan-fresh docs/results/generalisation/default-9 \
  \( -name '*.json' -o -name '*.svg' \) -delete
rm -f "$X"/*.json
