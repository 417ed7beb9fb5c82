#!/usr/bin/env bash
# The house's function-length rule: no function (lambdas counted in the function around them) in
# engine/, scheduler/ or roof/ longer than MAX_LINES (default 120), measured from its first line to
# its closing brace by Universal Ctags. Prints each one over and exits 1; 0 when none is.
# Usage: check_function_length.sh ROOT [MAX_LINES]
set -euo pipefail
root=${1:-.}
max=${2:-120}
command -v ctags > /dev/null || { echo "check_function_length: ctags (universal-ctags) not found" >&2; exit 2; }
ctags --version | grep -q "Universal Ctags" || { echo "check_function_length: ctags is not Universal Ctags" >&2; exit 2; }
cd "$root"
files=$(ls engine/*.cpp engine/*.hpp scheduler/*.cpp scheduler/*.hpp roof/*.cpp roof/*.hpp 2> /dev/null || true)
[ -n "$files" ] || { echo "check_function_length: no sources under $root/{engine,scheduler,roof}" >&2; exit 2; }
# shellcheck disable=SC2086
over=$(ctags --languages=C++ --kinds-C++=f --fields=+ne -o - $files |
  awk -F'\t' -v max="$max" '{
      l = ""; e = "";
      for (i = 4; i <= NF; ++i) { if ($i ~ /^line:/) l = substr($i, 6); if ($i ~ /^end:/) e = substr($i, 5) }
      if (l != "" && e != "" && e - l + 1 > max) printf "%s:%s: %s is %d lines (at most %d)\n", $2, l, $1, e - l + 1, max
    }' | sort)
count=$(ctags --languages=C++ --kinds-C++=f --fields=+ne -o - $files | grep -c 'end:' || true)
if [ -n "$over" ]; then
  echo "$over"
  echo "function length: $(wc -l <<< "$over") function(s) over $max lines"
  exit 1
fi
echo "function length: all $count functions of engine/, scheduler/, roof/ within $max lines"
