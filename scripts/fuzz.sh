#!/usr/bin/env bash
# Builds the libFuzzer targets (tests/fuzz/fuzz_*.cpp) with clang into build-fuzz and runs each for
# a short fixed time on a seed corpus generated into the build folder. Exits non-zero when a target
# crashes; skips (exit 0) when clang++ or libFuzzer is not installed.
# Environment: JISHOU_FUZZ_SECONDS (default 10) per target, JISHOU_FUZZ_JOBS (default: the core
# count) targets at a time, JISHOU_FUZZ_BUILD_DIR (default build-fuzz).
set -euo pipefail
cd "$(dirname "$0")/.."
SECONDS_PER_TARGET=${JISHOU_FUZZ_SECONDS:-10}
JOBS=${JISHOU_FUZZ_JOBS:-$(nproc 2>/dev/null || echo 2)}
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
# One target: run it for the fixed time, then print one summary line (and its findings) to NAME.result.
run_target() {
  local target=$1 name log
  name=$(basename "$target")
  mkdir -p "$corpus/$name" "$BUILD_DIR/crashes/$name"
  # Seeds checked in beside the targets (tests/fuzz/seeds/NAME/) join the generated ones.
  if [ -d "tests/fuzz/seeds/$name" ]; then cp -r "tests/fuzz/seeds/$name/." "$corpus/$name/"; fi
  log="$BUILD_DIR/$name.log"
  if "$target" -max_total_time="$SECONDS_PER_TARGET" -rss_limit_mb=2048 -timeout=10 -print_final_stats=1 \
      -artifact_prefix="$BUILD_DIR/crashes/$name/" "$corpus/$name" >"$log" 2>&1; then
    runs=$(grep -oE 'stat::number_of_executed_units: *[0-9]+' "$log" | grep -oE '[0-9]+$' || echo "?")
    cov=$(grep -oE 'cov: [0-9]+' "$log" | tail -1 | grep -oE '[0-9]+' || echo "?")
    echo "fuzz: $name ok: $runs runs in ${SECONDS_PER_TARGET}s, coverage $cov" >"$BUILD_DIR/$name.result"
  else
    { echo "fuzz: $name FAILED (log $log, inputs in $BUILD_DIR/crashes/$name/):"
      grep -E 'ERROR|SUMMARY|runtime error|deadly signal|Test unit written' "$log" | head -5 | sed 's/^/  /'
    } >"$BUILD_DIR/$name.result"
  fi
}

# Targets run JOBS at a time (one per core): 11 targets x 10 s on 2 cores take about a minute.
targets=()
for target in "$BUILD_DIR"/fuzz/fuzz_*; do [ -x "$target" ] && targets+=("$target"); done
rm -f "$BUILD_DIR"/*.result
running=0
for target in "${targets[@]}"; do
  if [ "$running" -ge "$JOBS" ]; then wait -n || true; running=$((running - 1)); fi
  run_target "$target" &
  running=$((running + 1))
done
wait
failed=0
for target in "${targets[@]}"; do
  result="$BUILD_DIR/$(basename "$target").result"
  if [ ! -f "$result" ]; then echo "fuzz: $(basename "$target") FAILED (no result)"; failed=1; continue; fi
  cat "$result"
  if grep -q FAILED "$result"; then failed=1; fi
done
exit $failed
