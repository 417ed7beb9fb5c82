#!/usr/bin/env bash
# The layering check must fail on a violation: a copy of the rooms with two forbidden includes
# added (kernels → engine, scheduler → synth) must exit 1 and name both files and lines.
set -euo pipefail
root=$1
t=$(mktemp -d)
trap 'rm -rf "$t"' EXIT
cp "$root/README.md" "$t/"
for d in library kernels engine detection scheduler synth tools; do [ -d "$root/$d" ] && cp -r "$root/$d" "$t/"; done
echo '#include "engine/kdtree.hpp"' >> "$t/kernels/cl_sources.cpp"
echo '#include "synth/truth.hpp"' >> "$t/scheduler/run.hpp"
k=$(wc -l < "$t/kernels/cl_sources.cpp"); s=$(wc -l < "$t/scheduler/run.hpp")
set +e
out=$(bash "$root/scripts/check_layering.sh" "$t" 2>&1)
rc=$?
set -e
echo "$out"
[ "$rc" -eq 1 ] || { echo "FAIL: exit $rc, expected 1"; exit 1; }
grep -q "kernels/cl_sources.cpp:$k: kernels/ may not include engine/" <<< "$out" || { echo "FAIL: kernels violation not named"; exit 1; }
grep -q "scheduler/run.hpp:$s: scheduler/ may not include synth/" <<< "$out" || { echo "FAIL: scheduler violation not named"; exit 1; }
[ "$(grep -c '^layering: ' <<< "$out")" -eq 2 ] || { echo "FAIL: expected exactly the two violations"; exit 1; }
echo "PASS"
