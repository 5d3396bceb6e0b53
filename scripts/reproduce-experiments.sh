#!/usr/bin/env bash
# Rebuilds the YCB database at the paper's size, with physics-checked labels beside the
# metric's, and reruns every experiment, writing the reports and plots that README.md shows
# into docs/results/. Takes about 55 minutes on the project's 2-core machine (the physics
# trials are 13 of them).
#   scripts/reproduce-experiments.sh [MESH_FOLDER]   (default: ../shared/data/ycb)
set -euo pipefail
cd "$(dirname "$0")/.."
YCB=${1:-../shared/data/ycb}
OUT=docs/results
BIN=target/release/graspmatch
cargo build --release --quiet
mkdir -p "$OUT" target/experiments
DB=target/experiments/ycb-paper.gmdb
# REUSE_DB=1 keeps an existing database (built by this script from the same code).
if [[ "${REUSE_DB:-0}" != 1 || ! -f "$DB" ]]; then
  $BIN build-db --objects "$YCB" --out "$DB" --good 150 --bad 170 --colliding 20 --max-candidates 8000 \
    --labels both | tail -3
fi
$BIN experiment labels --db "$DB" --out-dir "$OUT/labels"
# Matching judged against (and voting with) the physics labels instead of the metric's.
$BIN experiment ideal --db "$DB" --preset relaxed-symmetric --match-labels physics --out-dir "$OUT/physics"
$BIN experiment single-view --db "$DB" --objects "$YCB" --preset relaxed-symmetric --match-labels physics \
  --out-dir "$OUT/physics"
for preset in zhang2011 relaxed relaxed-symmetric; do
  $BIN experiment ideal --db "$DB" --preset "$preset" --out-dir "$OUT/$preset"
  $BIN experiment single-view --db "$DB" --objects "$YCB" --preset "$preset" --out-dir "$OUT/$preset"
done
for preset in zhang2011 relaxed; do
  $BIN experiment pruning --db "$DB" --preset "$preset" --stride 10 --out-dir "$OUT/$preset"
  $BIN experiment db-size --db "$DB" --sizes 1000,3000,10000 --out-dir "$OUT/$preset" --preset "$preset"
done
# The paper's setting: free-floating objects (no table in the grids), ideal grids only.
FREE=target/experiments/ycb-free.gmdb
if [[ "${REUSE_DB:-0}" != 1 || ! -f "$FREE" ]]; then
  $BIN build-db --objects "$YCB" --out "$FREE" --good 150 --bad 170 --colliding 20 --max-candidates 8000 \
    --no-support-plane | tail -3
fi
$BIN experiment ideal --db "$FREE" --preset relaxed-symmetric --out-dir "$OUT/free-floating"
# A planner-style database: every good grasp refined downhill in energy (docs/database-build.md),
# its own grasps as queries, then the sampled database's grasps judged by it (--queries).
REFINED=target/experiments/ycb-refined.gmdb
if [[ "${REUSE_DB:-0}" != 1 || ! -f "$REFINED" ]]; then
  $BIN build-db --objects "$YCB" --out "$REFINED" --good 150 --bad 170 --colliding 20 --max-candidates 8000 \
    --refine-steps 128 | tail -3
fi
$BIN experiment ideal --db "$REFINED" --preset relaxed-symmetric --out-dir "$OUT/refined"
$BIN experiment single-view --db "$REFINED" --objects "$YCB" --preset relaxed-symmetric --out-dir "$OUT/refined"
$BIN experiment ideal --db "$REFINED" --queries "$DB" --preset relaxed-symmetric --out-dir "$OUT/refined-judging-sampled"
# The paper's protocol (IV.A) on a database built as the paper's was: free-floating objects,
# every good grasp optimised downhill as a planner's are (1024 steps), the bad ones spread
# over 10-100 and colliding; its own grasps as queries, matched with the sharp neighbour
# weight and the collision veto. Then the same database judging sampled grasps, and the
# sampled free-floating database under the same matching (docs/experiments.md).
PAPERDB=target/experiments/ycb-paper-protocol.gmdb
if [[ "${REUSE_DB:-0}" != 1 || ! -f "$PAPERDB" ]]; then
  $BIN build-db --objects "$YCB" --out "$PAPERDB" --good 150 --bad 170 --colliding 20 --max-candidates 8000 \
    --no-support-plane --refine-steps 1024 | tail -3
fi
$BIN experiment ideal --db "$PAPERDB" --preset relaxed-symmetric-sharp --out-dir "$OUT/paper-protocol"
$BIN experiment ideal --db "$PAPERDB" --queries "$FREE" --preset relaxed-symmetric-sharp \
  --out-dir "$OUT/paper-protocol-judging-sampled"
$BIN experiment ideal --db "$FREE" --preset relaxed-symmetric-sharp --out-dir "$OUT/free-floating-sharp"
# The records and the SVG scatter plots are large; the summaries and PNGs are what is kept.
find "$OUT" \( -name 'ideal.json' -o -name 'single-view.json' -o -name '*.svg' \) -delete
