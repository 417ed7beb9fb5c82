#!/usr/bin/env bash
# The type-name check must fail on the clash it exists for: a copy of the rooms where a second
# jishou::Candidate is defined (as detection/yolo_decode.hpp once did beside
# detection/confidence_rule.hpp) must exit 1 and name both files; a type of the same name inside
# an anonymous namespace, or nested in a class, is no clash.
set -euo pipefail
root=$1
t=$(mktemp -d)
trap 'rm -rf "$t"' EXIT
for d in library kernels engine roof detection scheduler synth tools; do [ -d "$root/$d" ] && cp -r "$root/$d" "$t/"; done
bash "$root/scripts/check_type_names.sh" "$t" > /dev/null || { echo "FAIL: the copy fails before the clash is added"; exit 1; }
# Harmless look-alikes first: the check must still pass.
printf 'namespace jishou {\nnamespace {\nstruct Candidate {\n  int x;\n};\n}  // namespace\nstruct Holder {\n  struct Candidate {\n    int y;\n  };\n};\n}  // namespace jishou\n' > "$t/tools/lookalike.cpp"
bash "$root/scripts/check_type_names.sh" "$t" > /dev/null || { echo "FAIL: an anonymous or nested Candidate counted as a clash"; exit 1; }
sed -i '0,/^namespace jishou {/s//namespace jishou {\nstruct Candidate {\n  float score = 0;\n};/' "$t/detection/yolo_decode.hpp"
set +e
out=$(bash "$root/scripts/check_type_names.sh" "$t" 2>&1)
rc=$?
set -e
echo "$out"
[ "$rc" -eq 1 ] || { echo "FAIL: exit $rc, expected 1"; exit 1; }
grep -q "jishou::Candidate: .*detection/confidence_rule.hpp:[0-9]* .*detection/yolo_decode.hpp:[0-9]*" <<< "$out" ||
  grep -q "jishou::Candidate: .*detection/yolo_decode.hpp:[0-9]* .*detection/confidence_rule.hpp:[0-9]*" <<< "$out" ||
  { echo "FAIL: the clash is not named with both files"; exit 1; }
[ "$(grep -c '^type names: ' <<< "$out")" -eq 1 ] || { echo "FAIL: expected exactly the one clash"; exit 1; }
echo "PASS"
