#!/usr/bin/env bash
# Sets up, builds and runs every test: the GoogleTest suite through CTest on a build with
# AddressSanitizer + UndefinedBehaviorSanitizer (build-asan: every test is also a memory and
# undefined-behaviour check, and any finding fails its test), then the fuzz targets for a short
# fixed time each (when clang with libFuzzer is there). JISHOU_TEST_SANITIZE=0 tests a plain
# Release build in ./build instead.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
if [ "${JISHOU_TEST_SANITIZE:-1}" = "0" ]; then
  BUILD_DIR=${JISHOU_BUILD_DIR:-build}
  JISHOU_BUILD_DIR=$BUILD_DIR bash scripts/build.sh -DJISHOU_WERROR=ON
else
  BUILD_DIR=${JISHOU_BUILD_DIR:-build-asan}
  # clang (setup.sh installs it) compiles the sanitized build in half GCC's time (10 min, not 21,
  # on 2 cores); GCC when it is missing. The data are the same either way (library/random.hpp
  # draw_zyx). -O2 (Eigen's expression templates need the inlining: at -O1 the suite ran 4x
  # slower than Release), line tables for the reports, lld for the ~60 sanitized links.
  compilers=()
  if command -v clang++ >/dev/null && command -v clang >/dev/null; then
    compilers=(-DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang)
  fi
  JISHOU_BUILD_DIR=$BUILD_DIR bash scripts/build.sh "${compilers[@]}" -DJISHOU_WERROR=ON -DJISHOU_SANITIZE=address,undefined \
    -DCMAKE_BUILD_TYPE=RelWithDebInfo "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O2 -g1 -DNDEBUG" \
    "-DCMAKE_C_FLAGS_RELWITHDEBINFO=-O2 -g1 -DNDEBUG" \
    -DCMAKE_EXE_LINKER_FLAGS=-fuse-ld=lld -DCMAKE_MODULE_LINKER_FLAGS=-fuse-ld=lld -DCMAKE_SHARED_LINKER_FLAGS=-fuse-ld=lld
  # Leaks are checked too (none needed a suppression); UBSan's list holds third-party findings, each with why.
  export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:detect_odr_violation=2:strict_string_checks=1:check_initialization_order=1}
  export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1:suppressions=$PWD/tests/sanitizers/ubsan.supp}
fi
ctest --test-dir "$BUILD_DIR" --output-on-failure -j "$(nproc 2>/dev/null || echo 2)"
if [ -f scripts/fuzz.sh ]; then bash scripts/fuzz.sh; fi
