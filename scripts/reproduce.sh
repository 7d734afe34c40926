#!/usr/bin/env bash
# Regenerates every image of docs/reproduction.md into docs/images/, from the project's own
# programs: kudaku-sim --snapshot (Fig. 6 analog, pattern strips) and tools/kudaku-map-image (the
# drop-test maps); prints the measured pattern table (tools/kudaku-patterns) and the map grids.
#
#   scripts/reproduce.sh            # builds the three programs in build/ first
#   BUILD=/path/to/build scripts/reproduce.sh   (NO_BUILD=1: do not build)
# SIM, MAP and PATTERNS override the programs' paths. Deterministic: the same build gives the
# same PNG bytes.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
BUILD="${BUILD:-$ROOT/build}"
SIM="${SIM:-$BUILD/server/app/kudaku-sim}"
MAP="${MAP:-$BUILD/tools/kudaku-map-image}"
PATTERNS="${PATTERNS:-$BUILD/tools/kudaku-patterns}"
OUT="$ROOT/docs/images"
SIZE=400x300

if [[ -z "${NO_BUILD:-}" && ( -f "$BUILD/build.ninja" || -f "$BUILD/Makefile" ) ]]; then
  cmake --build "$BUILD" --target kudaku-sim kudaku-map-image kudaku-patterns ||
    { echo "reproduce.sh: build failed (is add_subdirectory(tools) in CMakeLists.txt?)" >&2; exit 1; }
fi
for p in "$SIM" "$MAP" "$PATTERNS"; do
  [[ -x "$p" ]] || { echo "reproduce.sh: $p not built (tools/ needs add_subdirectory(tools))" >&2; exit 1; }
done
mkdir -p "$OUT"
# Only this script's own images: docs/images also holds the latency and trace figures of
# docs/latency.md and docs/performance.md, made by other scripts.
rm -f "$OUT"/{stability,dent,crack,crush,disunion,smash}_t*.png "$OUT"/drop_map_*.png \
  "$OUT"/pattern_[abcd]_t*.png
cd "$ROOT"

# (a) Fig. 6 analog: the five class scenes (and the dent scene) before (t = 0) and after (t = 1 s),
# as the paper's wire frame and as solids (*_solid.png).
for c in stability dent crack crush disunion smash; do
  "$SIM" "config/scenes/classes/$c.yaml" --quiet --snapshot "$OUT" --snapshot-at 0,1.0 \
    --snapshot-size "$SIZE" --snapshot-view 35,20 --snapshot-draw wire,solid
done

# (b) drop-test outcome maps, shipped damping and the paper's literal value (which only the
# implicit integrator can step: symplectic Euler would need thousands of substeps).
MARKS="1.2:1.3:stability,1.05:1.35:dent,1.04:1.08:crack,1.002:1.6:crush,1.01:1.05:disunion,1.01:1.02:smash"
echo "== map, gamma = 0.01 N s/m"
"$MAP" --scene config/scenes/drop.yaml --gamma 0.01 --marks "$MARKS" --out "$OUT/drop_map_gamma0.01.png"
echo "== map, gamma = 10 N s/m (implicit integrator)"
"$MAP" --scene config/scenes/drop.yaml --gamma 10 --marks "$MARKS" --set solver.integrator=implicit \
  --out "$OUT/drop_map_gamma10.png"

# (c) patterns (a)-(d) as time strips (side views).
"$SIM" config/scenes/pattern_a.yaml --quiet --duration 0.6 --snapshot "$OUT" \
  --snapshot-at 0,0.2,0.4,0.6 --snapshot-size "$SIZE" --snapshot-view -90,15 --snapshot-draw wire,solid
"$SIM" config/scenes/pattern_b.yaml --quiet --snapshot "$OUT" \
  --snapshot-at 0,0.05,0.1,0.2 --snapshot-size "$SIZE" --snapshot-view -90,15 --snapshot-draw wire,solid
"$SIM" config/scenes/pattern_c.yaml --quiet --snapshot "$OUT" \
  --snapshot-at 0,0.3,0.6,1.0 --snapshot-size "$SIZE" --snapshot-view 135,8 --snapshot-draw wire,solid
"$SIM" config/scenes/pattern_d.yaml --quiet --snapshot "$OUT" \
  --snapshot-at 0,0.1,0.2,0.5 --snapshot-size "$SIZE" --snapshot-view -90,10 --snapshot-draw wire,solid

# The measured table of docs/reproduction.md, "Patterns (a)-(d)".
"$PATTERNS" config/scenes
mine=("$OUT"/{stability,dent,crack,crush,disunion,smash}_t*.png "$OUT"/drop_map_*.png "$OUT"/pattern_[abcd]_t*.png)
echo "images written to $OUT: ${#mine[@]}, $(du -ch "${mine[@]}" | tail -1 | cut -f1)"
