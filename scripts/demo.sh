#!/usr/bin/env bash
# The main job on the data built into jishou: sets up and builds, then takes a zou shou of the
# starter library, makes a noisy virtual scan of it placed in survey coordinates (turned 30 degrees,
# at +500000 +4400000 +50 m) and registers the template into that scan. Outputs go to demo-out/.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
bash scripts/build.sh
J=${JISHOU_BUILD_DIR:-build}/jishou
OUT=${JISHOU_DEMO_DIR:-demo-out}
mkdir -p "$OUT"
CODE=SARDEZS04
"$J" library show "$CODE"
"$J" sample "$CODE" --views 6 --spacing 0.004 --noise 0.0005 --at 500000 4400000 50 --yaw 30 --seed 7 \
  --out "$OUT/scan.ply"
"$J" cloud info "$OUT/scan.ply"
"$J" register --template "$CODE" --scan "$OUT/scan.ply" --json >"$OUT/registration.json"
"$J" register --template "$CODE" --scan "$OUT/scan.ply"
echo "demo: scan in $OUT/scan.ply, registration in $OUT/registration.json"
