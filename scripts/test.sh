#!/usr/bin/env bash
# Sets up, builds and runs every test: the GoogleTest suite through CTest, then the fuzz targets
# for a short fixed time each (when clang with libFuzzer is there).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
bash scripts/build.sh -DJISHOU_WERROR=ON
BUILD_DIR=${JISHOU_BUILD_DIR:-build}
ctest --test-dir "$BUILD_DIR" --output-on-failure -j "$(nproc 2>/dev/null || echo 2)"
if [ -f scripts/fuzz.sh ]; then bash scripts/fuzz.sh; fi
