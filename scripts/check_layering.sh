#!/usr/bin/env bash
# Checks the house's layering: every `#include "room/…"` in a room's sources must name the room
# itself or a room the README's layout table allows it ("may include" column). Prints each
# violation as file:line and exits 1; exits 0 when every include is allowed.
# Usage: scripts/check_layering.sh [ROOT]   (default: the repository root)
set -euo pipefail
root=${1:-$(cd "$(dirname "$0")/.." && pwd)}
readme="$root/README.md"
[ -f "$readme" ] || { echo "check_layering: $readme: missing" >&2; exit 66; }
# Table rows of the layout section: | `room/` | target | may include | holds |
table=$(awk '/^## Layout/{on=1; next} /^## /{on=0} on && /^\| `[a-z]+\/`/' "$readme")
[ -n "$table" ] || { echo "check_layering: $readme: no layout table under '## Layout'" >&2; exit 65; }
declare -A allowed
rooms=()
while IFS= read -r row; do
  room=$(printf '%s' "$row" | awk -F'|' '{print $2}' | grep -o '`[a-z]*/`' | tr -d '`/')
  may=$(printf '%s' "$row" | awk -F'|' '{print $4}')
  list=" $room "
  if printf '%s' "$may" | grep -q 'all rooms'; then list="*"; else
    for r in $(printf '%s' "$may" | grep -o '`[a-z]*/`' | tr -d '`/'); do list+="$r "; done
  fi
  allowed[$room]=$list
  rooms+=("$room")
done <<< "$table"
bad=0
for room in "${rooms[@]}"; do
  [ -d "$root/$room" ] || continue
  [ "${allowed[$room]}" = "*" ] && continue
  while IFS= read -r hit; do
    [ -n "$hit" ] || continue
    target=$(printf '%s' "$hit" | sed -E 's/.*#include "([a-z]+)\/.*/\1/')
    # Only includes of rooms count (generated or third-party paths are not rooms).
    [[ " ${rooms[*]} " == *" $target "* ]] || continue
    if [[ "${allowed[$room]}" != *" $target "* ]]; then
      echo "layering: $(printf "%s" "$hit" | cut -d: -f1,2): $room/ may not include $target/ (README layout table: ${allowed[$room]# $room })"
      bad=1
    fi
  done < <(cd "$root" && grep -rnE --include='*.cpp' --include='*.hpp' --include='*.h' '^[[:space:]]*#[[:space:]]*include "[a-z]+/' "$room" || true)
done
if [ "$bad" -ne 0 ]; then exit 1; fi
echo "layering: ${#rooms[@]} rooms, every include allowed"
