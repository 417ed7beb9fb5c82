#!/usr/bin/env bash
# Builds the libFuzzer targets (tests/fuzz/fuzz_*.cpp) with clang into build-fuzz and runs each for
# a short fixed time on a seed corpus generated into the build folder (with the checked-in seeds
# and the kept corpus tests/fuzz/corpus/NAME/). Exits non-zero when a target crashes; skips
# (exit 0) when clang++ or libFuzzer is not installed.
# `--soak MINUTES`: the targets share MINUTES of wall time (JOBS at a time), and afterwards every
# input that reached new coverage is merged into the kept corpus (libFuzzer -merge=1), so the next
# soak starts where this one ended (the kept corpus is git-ignored: megabytes, it stays on the
# machine that soaks).
# Environment: JISHOU_FUZZ_SECONDS (default 10) per target, JISHOU_FUZZ_JOBS (default: the core
# count) targets at a time, JISHOU_FUZZ_BUILD_DIR (default build-fuzz).
set -euo pipefail
cd "$(dirname "$0")/.."
SOAK_MINUTES=0
if [ "${1:-}" = "--soak" ]; then
  SOAK_MINUTES=${2:?"fuzz: --soak needs MINUTES"}
  [[ "$SOAK_MINUTES" =~ ^[0-9]+$ ]] && [ "$SOAK_MINUTES" -gt 0 ] || { echo "fuzz: --soak $SOAK_MINUTES: not a whole number of minutes" >&2; exit 2; }
elif [ $# -gt 0 ]; then
  echo "usage: scripts/fuzz.sh [--soak MINUTES]" >&2
  exit 2
fi
KEPT=tests/fuzz/corpus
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
  # Seeds checked in beside the targets (tests/fuzz/seeds/NAME/) and the kept corpus join the generated ones.
  if [ -d "tests/fuzz/seeds/$name" ]; then cp -r "tests/fuzz/seeds/$name/." "$corpus/$name/"; fi
  if [ -d "$KEPT/$name" ]; then cp -r "$KEPT/$name/." "$corpus/$name/"; fi
  log="$BUILD_DIR/$name.log"
  if "$target" -max_total_time="$SECONDS_PER_TARGET" -rss_limit_mb=2048 -timeout=10 -print_final_stats=1 \
      -artifact_prefix="$BUILD_DIR/crashes/$name/" "$corpus/$name" >"$log" 2>&1; then
    runs=$(grep -oE 'stat::number_of_executed_units: *[0-9]+' "$log" | grep -oE '[0-9]+$' || echo "?")
    cov=$(grep -oE 'cov: [0-9]+' "$log" | tail -1 | grep -oE '[0-9]+' || echo "?")
    echo "fuzz: $name ok: $runs runs in ${SECONDS_PER_TARGET}s, coverage $cov" >"$BUILD_DIR/$name.result"
    if [ "$SOAK_MINUTES" -gt 0 ]; then  # keep what reached new coverage (a minimal set)
      mkdir -p "$KEPT/$name"
      "$target" -merge=1 -rss_limit_mb=2048 -timeout=10 "$KEPT/$name" "$corpus/$name" >"$BUILD_DIR/$name.merge.log" 2>&1 ||
        echo "fuzz: $name: merging into $KEPT/$name failed (log $BUILD_DIR/$name.merge.log)" >>"$BUILD_DIR/$name.result"
      echo "fuzz: $name: kept corpus $(find "$KEPT/$name" -type f | wc -l) inputs" >>"$BUILD_DIR/$name.result"
    fi
  else
    { echo "fuzz: $name FAILED (log $log, inputs in $BUILD_DIR/crashes/$name/):"
      grep -E 'ERROR|SUMMARY|runtime error|deadly signal|Test unit written' "$log" | head -5 | sed 's/^/  /'
    } >"$BUILD_DIR/$name.result"
  fi
}

# Targets run JOBS at a time (one per core): 11 targets x 10 s on 2 cores take about a minute.
targets=()
for target in "$BUILD_DIR"/fuzz/fuzz_*; do [ -x "$target" ] && targets+=("$target"); done
if [ "$SOAK_MINUTES" -gt 0 ]; then  # rounds of JOBS targets share the soak's wall time
  rounds=$(( (${#targets[@]} + JOBS - 1) / JOBS ))
  SECONDS_PER_TARGET=$(( SOAK_MINUTES * 60 / rounds ))
  echo "fuzz: soak of $SOAK_MINUTES min: ${#targets[@]} targets, $JOBS at a time, ${SECONDS_PER_TARGET}s each"
fi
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
