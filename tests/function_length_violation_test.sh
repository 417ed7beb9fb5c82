#!/usr/bin/env bash
# The function-length check must fail on what it exists for: a copy of the rooms where one
# function of roof/ grows to 121 lines (one over) must exit 1 and name it with its file and line;
# a 120-line function (the limit) and a long function outside the checked rooms pass.
set -euo pipefail
root=$1
t=$(mktemp -d)
trap 'rm -rf "$t"' EXIT
for d in engine scheduler roof tools; do cp -r "$root/$d" "$t/"; done
bash "$root/scripts/check_function_length.sh" "$t" > /dev/null || { echo "FAIL: the copy fails before a long function is added"; exit 1; }
# A function of N + 1 lines: its signature, N - 2 additions, the return and the closing brace.
long_function() {
  printf 'namespace jishou {\nint %s(int x) {\n' "$2"
  for ((i = 0; i < $1 - 2; ++i)); do printf '  x += %d;\n' "$i"; done
  printf '  return x;\n}\n}  // namespace jishou\n'
}
long_function 119 at_the_limit > "$t/roof/at_the_limit.cpp"   # 120 lines
long_function 200 elsewhere > "$t/tools/elsewhere.cpp"
bash "$root/scripts/check_function_length.sh" "$t" > /dev/null || { echo "FAIL: a 120-line function or one in tools/ counted"; exit 1; }
long_function 120 one_over > "$t/roof/one_over.cpp"            # 121 lines
set +e
out=$(bash "$root/scripts/check_function_length.sh" "$t" 2>&1)
rc=$?
set -e
echo "$out"
[ "$rc" -eq 1 ] || { echo "FAIL: exit $rc, expected 1"; exit 1; }
grep -q "^roof/one_over.cpp:2: one_over is 121 lines (at most 120)$" <<< "$out" || { echo "FAIL: the long function is not named"; exit 1; }
[ "$(grep -c ' lines (at most' <<< "$out")" -eq 1 ] || { echo "FAIL: expected exactly the one long function"; exit 1; }
echo "PASS"
