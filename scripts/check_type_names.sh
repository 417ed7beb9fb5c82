#!/usr/bin/env bash
# Catches the one-definition-rule break that two rooms' types of one name are (the two structs
# jishou::Candidate once made a Debug build of the CLI crash by link order): every class, struct,
# union or enum defined at namespace scope outside an anonymous namespace — in a header or a
# source, of the rooms, the tests or the benchmarks — must have one qualified name no other file
# defines. Prints each clash as its name and files and exits 1; exits 0 when the names are unique.
# The house style opens namespaces and defines namespace-scope types at column 0, which the
# scan relies on (a nested type is indented, a forward declaration ends with ';').
# Usage: scripts/check_type_names.sh [ROOT]   (default: the repository root)
set -euo pipefail
root=${1:-$(cd "$(dirname "$0")/.." && pwd)}
cd "$root"
dirs=()
for d in library kernels engine roof detection scheduler synth tools tests perf; do [ -d "$d" ] && dirs+=("$d"); done
[ "${#dirs[@]}" -gt 0 ] || { echo "check_type_names: $root: no rooms" >&2; exit 66; }
defs=$(find "${dirs[@]}" \( -name '*.hpp' -o -name '*.cpp' -o -name '*.h' \) -print0 | sort -z | xargs -0 awk '
  FNR == 1 { depth = 0; anon = 0 }
  /^namespace[ \t]*\{/ { stack[++depth] = ""; anon++; next }
  /^namespace[ \t]+[A-Za-z_][A-Za-z0-9_:]*[ \t]*\{/ {
    n = $0; sub(/^namespace[ \t]+/, "", n); sub(/[ \t]*\{.*/, "", n); stack[++depth] = n; next }
  /^\}[ \t]*\/\/[ \t]*namespace/ { if (depth > 0) { if (stack[depth] == "") anon--; depth-- } next }
  /^(template[ \t]*<.*>[ \t]*)?(struct|class|union|enum|enum[ \t]+class|enum[ \t]+struct)[ \t]+[A-Za-z_][A-Za-z0-9_]*/ {
    if (anon > 0) next
    line = $0; sub(/[ \t]*\/\/.*/, "", line)
    if (line ~ /;[ \t]*$/ && line !~ /\{/) next            # a forward declaration
    s = line; sub(/^template[ \t]*<.*>[ \t]*/, "", s)
    sub(/^(enum[ \t]+class|enum[ \t]+struct|struct|class|union|enum)[ \t]+/, "", s)
    sub(/^(\[\[[^]]*\]\][ \t]*)+/, "", s)                   # attributes
    name = s; sub(/[^A-Za-z0-9_].*/, "", name)
    rest = substr(s, length(name) + 1)
    if (rest ~ /^[ \t]*</) next                              # a specialisation of a template
    if (rest ~ /^::/) next                                   # a nested type defined outside its class
    q = ""; for (i = 1; i <= depth; i++) q = q stack[i] "::"
    print q name "\t" FILENAME ":" FNR
  }' || true)
clashes=$(printf '%s\n' "$defs" | awk -F'\t' 'NF == 2 {
    split($2, at, ":"); if (!((at[1], $1) in seen)) { seen[at[1], $1] = 1; files[$1] = files[$1] " " $2; n[$1]++ } }
  END { for (k in n) if (n[k] > 1) print k ":" files[k] }' | sort)
if [ -n "$clashes" ]; then
  while IFS= read -r c; do echo "type names: $c defined in more than one file (one definition rule)"; done <<< "$clashes"
  exit 1
fi
echo "type names: $(printf '%s\n' "$defs" | grep -c . || true) namespace-scope types, each name defined once"
