#!/usr/bin/env bash
# The new-object benchmark of README "New objects": a training database of 1,000 generated
# objects and two thirds of the YCB development scans (143,538 grids), test objects it never
# held (52 generated from another seed, the other third of YCB), one noisy view each,
# physics trials as the truth; then the database calibrated on 31 of its own objects and
# the benchmark again; the paper's parameters for comparison; and metric against physics
# labels on a 91-object database. About 2.5 hours on the project's 2-core machine (the
# 1,000-object build is one of them).
#   scripts/reproduce-generalisation.sh [YCB_FOLDER]   (default: ../shared/data/ycb)
set -euo pipefail
cd "$(dirname "$0")/.."
YCB=${1:-../shared/data/ycb}
OUT=docs/results/generalisation
BIN=$PWD/target/release/graspmatch
W=target/generalisation
cargo build --release --quiet
mkdir -p "$OUT" "$W/ycb-train" "$W/ycb-test" "$W/calib" "$W/gen65"
# Every third YCB scan (sorted by name) is a test object, the rest train.
i=0
for f in $(ls "$YCB"/*.stl | sort); do
  if (( i % 3 == 0 )); then cp "$f" "$W/ycb-test/"; else cp "$f" "$W/ycb-train/"; fi
  i=$((i + 1))
done
$BIN objects generate --count 1000 --seed 1 --out "$W/gen1000"
$BIN objects generate --count 52 --seed 2 --out "$W/gen-test"
if [[ "${REUSE_DB:-0}" != 1 || ! -f "$W/train.gmdb" ]]; then
  $BIN build-db --objects "$W/gen1000" --out "$W/gen1000.gmdb" | tail -2
  $BIN build-db --objects "$W/ycb-train" --out "$W/ycb-train.gmdb" | tail -2
  $BIN db merge "$W/gen1000.gmdb" "$W/ycb-train.gmdb" --out "$W/train.gmdb"
fi
TEST=("$W/gen-test" "$W/ycb-test")
$BIN experiment generalisation --db "$W/train.gmdb" --objects "${TEST[@]}" --out-dir "$OUT/default"
$BIN experiment generalisation --db "$W/train.gmdb" --objects "${TEST[@]}" --object-counts 0 \
  --preset zhang2011 --out-dir "$OUT/zhang2011-2"
# Calibration objects: the first two of each family the database holds, six YCB scans.
for f in $(ls "$W"/gen1000/gen_000[0-2]*.stl | sort | head -26); do ln -sf "$PWD/$f" "$W/calib/"; done
cp "$W/gen1000/objects.json" "$W/calib/"
for f in $(ls "$W"/ycb-train/*.stl | sort | head -6); do ln -sf "$PWD/$f" "$W/calib/"; done
# Objects the builder skipped (no grasp at all) cannot calibrate.
for f in "$W"/calib/*.stl; do
  n=$(basename "$f")
  $BIN db info "$W/train.gmdb" | grep -q "^$n " || rm "$f"
done
$BIN db calibrate --db "$W/train.gmdb" --objects "$W/calib" --out "$W/train-cal.gmdb"
$BIN experiment generalisation --db "$W/train-cal.gmdb" --objects "${TEST[@]}" --object-counts 0 \
  --out-dir "$OUT/calibrated-2"
# Metric against physics labels, same objects (65 generated, the YCB training scans).
for f in $(ls "$W"/gen1000/*.stl | sort | head -65); do ln -sf "$PWD/$f" "$W/gen65/"; done
cp "$W/gen1000/objects.json" "$W/gen65/"
if [[ "${REUSE_DB:-0}" != 1 || ! -f "$W/phys.gmdb" ]]; then
  $BIN build-db --objects "$W/gen65" "$W/ycb-train" --labels both --out "$W/phys.gmdb" | tail -2
fi
for labels in metric physics; do
  $BIN experiment generalisation --db "$W/phys.gmdb" --objects "${TEST[@]}" --object-counts 0 \
    --match-labels "$labels" --out-dir "$OUT/phys-$labels"
done
$BIN db calibrate --db "$W/phys.gmdb" --match-labels physics --objects "$W/calib" --out "$W/phys-cal.gmdb"
$BIN experiment generalisation --db "$W/phys-cal.gmdb" --match-labels physics --objects "${TEST[@]}" \
  --object-counts 0 --out-dir "$OUT/phys-calibrated-2"
find "$OUT" \( -name 'generalisation.json' -o -name '*.svg' \) -delete
