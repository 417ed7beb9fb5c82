#!/usr/bin/env bash
# Builds the libFuzzer targets (tests/fuzz/fuzz_*.cpp) with clang into build-fuzz and runs each for
# a short fixed time on a seed corpus generated into the build folder. Exits non-zero when a target
# crashes; skips (exit 0) when clang++ or libFuzzer is not installed.
# Environment: JISHOU_FUZZ_SECONDS (default 15) per target, JISHOU_FUZZ_BUILD_DIR (default build-fuzz).
set -euo pipefail
cd "$(dirname "$0")/.."
SECONDS_PER_TARGET=${JISHOU_FUZZ_SECONDS:-15}
BUILD_DIR=${JISHOU_FUZZ_BUILD_DIR:-build-fuzz}

CXX_BIN=$(command -v clang++ || command -v clang++-14 || true)
CC_BIN=$(command -v clang || command -v clang-14 || true)
if [ -z "$CXX_BIN" ] || [ -z "$CC_BIN" ]; then
  echo "fuzz: clang++ not found; fuzzing skipped"
  exit 0
fi
# libFuzzer ships in libclang-rt-NN-dev; check that clang can link a fuzzer.
probe=$(mktemp -d)
trap 'rm -rf "$probe"' EXIT
echo 'extern "C" int LLVMFuzzerTestOneInput(const unsigned char*, unsigned long) { return 0; }' >"$probe/p.cpp"
if ! "$CXX_BIN" -fsanitize=fuzzer "$probe/p.cpp" -o "$probe/p" >/dev/null 2>&1; then
  echo "fuzz: clang++ cannot link libFuzzer (install libclang-rt-14-dev); fuzzing skipped"
  exit 0
fi

cmake -S . -B "$BUILD_DIR" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DJISHOU_FUZZ=ON \
  -DCMAKE_CXX_COMPILER="$CXX_BIN" -DCMAKE_C_COMPILER="$CC_BIN" >/dev/null
cmake --build "$BUILD_DIR" -j "$(nproc 2>/dev/null || echo 2)"

corpus="$BUILD_DIR/corpus"
mkdir -p "$corpus"
"$BUILD_DIR/fuzz/jishou_fuzz_seeds" "$corpus"
failed=0
for target in "$BUILD_DIR"/fuzz/fuzz_*; do
  [ -x "$target" ] || continue
  name=$(basename "$target")
  mkdir -p "$corpus/$name" "$BUILD_DIR/crashes/$name"
  # Seeds checked in beside the targets (tests/fuzz/seeds/NAME/) join the generated ones.
  if [ -d "tests/fuzz/seeds/$name" ]; then cp -r "tests/fuzz/seeds/$name/." "$corpus/$name/"; fi
  log="$BUILD_DIR/$name.log"
  if "$target" -max_total_time="$SECONDS_PER_TARGET" -rss_limit_mb=2048 -timeout=10 -print_final_stats=1 \
      -artifact_prefix="$BUILD_DIR/crashes/$name/" "$corpus/$name" >"$log" 2>&1; then
    runs=$(grep -oE 'stat::number_of_executed_units: *[0-9]+' "$log" | grep -oE '[0-9]+$' || echo "?")
    cov=$(grep -oE 'cov: [0-9]+' "$log" | tail -1 | grep -oE '[0-9]+' || echo "?")
    echo "fuzz: $name ok: $runs runs in ${SECONDS_PER_TARGET}s, coverage $cov"
  else
    failed=1
    echo "fuzz: $name FAILED (log $log, inputs in $BUILD_DIR/crashes/$name/):"
    grep -E 'ERROR|SUMMARY|runtime error|deadly signal|Test unit written' "$log" | head -5 | sed 's/^/  /'
  fi
done
exit $failed
