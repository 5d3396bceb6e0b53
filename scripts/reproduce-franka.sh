#!/usr/bin/env bash
# README "Another gripper": `db default` for the Franka hand (built and calibrated once,
# about 20 minutes on the project's 2-core machine, kept in target/generalisation/cache),
# then the planning benchmark on three seeds and the new-object benchmark on it, with the
# test objects scripts/reproduce-generalisation.sh leaves in target/generalisation.
#   scripts/reproduce-franka.sh
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=$PWD/target/release/graspmatch
W=target/generalisation
TEST=("$W/gen-test" "$W/ycb-test")
OUT=docs/results/franka
cargo build --release --quiet
DB=$($BIN db default --gripper franka --cache "$W/cache" | tail -1)
$BIN experiment plan --db "$DB" --objects "${TEST[@]}" --clutter 10 --out-dir "$OUT"
for SEED in 2 3; do
  $BIN experiment plan --db "$DB" --objects "${TEST[@]}" --clutter 0 --seed $SEED \
    --out-dir "$W/res/plan-franka-seed$SEED"
done
$BIN experiment generalisation --db "$DB" --objects "${TEST[@]}" --object-counts 0 --out-dir "$OUT"
find "$OUT" \( -name '*.json' -o -name '*.svg' \) -delete
