#!/usr/bin/env bash
# Checks a filled viewer.html in a real browser (Debian's chromium-headless-shell, WebGL on SwiftShader).
#   bash check_viewer.sh VIEWER.html EXPECTED_COMPONENT_COUNT SELECT_DETECTION_ID [SCREENSHOT.png]
# (a) --dump-dom of VIEWER.html?select=ID: the page reached data-state="ready", shows the expected
#     component count, and its property panel holds ID and the code that the embedded GLB gives ID;
# (b) --screenshot at 1000x750: not blank (many distinct colours) and the 3D view, right of the
#     300 px side panel, has pixels of the placed-green colour.
# Exits 0 only when every check passes. Needs python3 (stdlib only).
set -euo pipefail

if [ $# -lt 3 ] || [ $# -gt 4 ]; then
  echo "usage: bash check_viewer.sh VIEWER.html EXPECTED_COMPONENT_COUNT SELECT_DETECTION_ID [SCREENSHOT.png]" >&2
  exit 2
fi
html=$(realpath "$1") expected=$2 select=$3 shot=${4:-}
[ -f "$html" ] || { echo "check_viewer: no such file: $1" >&2; exit 2; }
command -v python3 >/dev/null || { echo "check_viewer: python3 is required" >&2; exit 2; }

find_chrome() {
  command -v chromium-headless-shell 2>/dev/null && return
  local p
  for p in /usr/bin/chromium-headless-shell /usr/lib/chromium-headless-shell/chromium-headless-shell; do
    [ -x "$p" ] && { echo "$p"; return; }
  done
  return 1
}
if ! chrome=$(find_chrome); then
  echo "check_viewer: installing chromium-headless-shell" >&2
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq chromium-headless-shell >/dev/null ||
    { echo "check_viewer: could not install chromium-headless-shell" >&2; exit 2; }
  chrome=$(find_chrome) || { echo "check_viewer: chromium-headless-shell not found after install" >&2; exit 2; }
fi

tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
[ -n "$shot" ] || shot="$tmp/viewer.png"
query=$(python3 -c 'import sys, urllib.parse; print(urllib.parse.quote(sys.argv[1], safe=""))' "$select")
url="file://$html?select=$query"

# SwiftShader gives WebGL without a GPU; the virtual time budget lets the page finish before the dump.
run_chrome() {
  timeout 45 "$chrome" --no-sandbox --enable-unsafe-swiftshader --use-angle=swiftshader \
    --allow-file-access-from-files --user-data-dir="$tmp/profile" --hide-scrollbars --mute-audio \
    --virtual-time-budget=10000 "$@" 2>>"$tmp/chrome.log"
}

fail=0
run_chrome --dump-dom "$url" >"$tmp/dom.html" || { echo "FAIL chrome --dump-dom exited $?"; tail -5 "$tmp/chrome.log"; fail=1; }
python3 - "$html" "$tmp/dom.html" "$expected" "$select" <<'PY' || fail=1
# Asserts on the dumped DOM; the expected code comes from the GLB embedded in the page itself.
import base64, html.parser, json, re, struct, sys

page_path, dom_path, expected, wanted = sys.argv[1:]
page = open(page_path, encoding="utf-8").read()
dom = open(dom_path, encoding="utf-8").read()

def embedded_code():
    m = re.search(r'<script[^>]*id="jishou-glb"[^>]*>(.*?)</script>', page, re.S)
    glb = base64.b64decode(m.group(1)) if m else b""
    if glb[:4] != b"glTF":
        return None
    length, = struct.unpack_from("<I", glb, 12)
    gltf = json.loads(glb[20:20 + length])
    for node in gltf.get("nodes", []):
        extras = node.get("extras") or {}
        if str(extras.get("detection")) == wanted:
            return str(extras.get("code"))
    return None

class Texts(html.parser.HTMLParser):
    """Collects body attributes and the text inside elements with the ids we check."""
    def __init__(self, ids):
        super().__init__()
        self.ids, self.text, self.body, self.stack = ids, {i: "" for i in ids}, {}, []
    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "body":
            self.body = a
        if tag in ("br", "img", "input", "meta", "link", "hr"):
            return
        self.stack.append(a.get("id"))
    def handle_endtag(self, tag):
        if self.stack and tag not in ("br", "img", "input", "meta", "link", "hr"):
            self.stack.pop()
    def handle_data(self, data):
        for i in self.ids:
            if i in self.stack:
                self.text[i] += data + " "

t = Texts(["component-count", "props", "message"])
t.feed(dom)
code = embedded_code()
state = t.body.get("data-state")
checks = [
    (state == "ready", f'data-state is "{state}", want "ready" (message: {t.text["message"].strip()!r})'),
    (t.text["component-count"].strip() == expected, f'#component-count is {t.text["component-count"].strip()!r}, want {expected!r}'),
    (t.body.get("data-components") == expected, f'body data-components is {t.body.get("data-components")!r}, want {expected!r}'),
    (code is not None, f"detection {wanted!r} is not in the embedded GLB"),
    (wanted in t.text["props"], f"#props does not mention detection {wanted!r}: {t.text['props'].strip()[:200]!r}"),
    (code is None or code in t.text["props"], f"#props does not mention code {code!r}"),
]
bad = [msg for ok, msg in checks if not ok]
for msg in bad:
    print("FAIL dom:", msg)
if not bad:
    print(f"ok   dom: ready, {expected} components "
          f"({t.body.get('data-placed')} placed, {t.body.get('data-rejected')} rejected), props show {wanted} {code}")
sys.exit(1 if bad else 0)
PY

rm -f "$shot"
run_chrome --window-size=1000,750 --screenshot="$shot" "$url" >/dev/null || { echo "FAIL chrome --screenshot exited $?"; fail=1; }
python3 - "$shot" <<'PY' || fail=1
# Decodes the PNG with zlib alone and asserts it shows a drawn scene, not a blank page.
import struct, sys, zlib

def read_png(path):
    data = open(path, "rb").read()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG"
    pos, idat, head = 8, b"", None
    while pos < len(data):
        n, kind = struct.unpack_from(">I4s", data, pos)
        body = data[pos + 8:pos + 8 + n]
        if kind == b"IHDR":
            head = struct.unpack(">IIBBBBB", body)
        elif kind == b"IDAT":
            idat += body
        pos += 12 + n
    w, h, depth, ctype, _, _, interlace = head
    assert depth == 8 and ctype in (2, 6) and interlace == 0, f"unsupported PNG: depth {depth}, type {ctype}"
    return w, h, 3 if ctype == 2 else 4, zlib.decompress(idat)

def unfilter(w, h, bpp, raw):
    # PNG filters (none, sub, up, average, paeth) per scanline; returns rows of bytes.
    stride, rows, prev = w * bpp, [], bytearray(w * bpp)
    for y in range(h):
        f, line = raw[y * (stride + 1)], bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
        for i in range(stride):
            a = line[i - bpp] if i >= bpp else 0
            b, c = prev[i], prev[i - bpp] if i >= bpp else 0
            if f == 1: line[i] = (line[i] + a) & 255
            elif f == 2: line[i] = (line[i] + b) & 255
            elif f == 3: line[i] = (line[i] + ((a + b) >> 1)) & 255
            elif f == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[i] = (line[i] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        rows.append(line)
        prev = line
    return rows

path = sys.argv[1]
w, h, bpp, raw = read_png(path)
rows = unfilter(w, h, bpp, raw)
colours, view_colours, green = set(), set(), 0
x0 = 310 * w // 1000  # the 3D view starts right of the 300 px side panel
for row in rows:
    for x in range(0, w * bpp, bpp):
        r, g, b = row[x], row[x + 1], row[x + 2]
        colours.add((r, g, b))
        if x // bpp >= x0:
            view_colours.add((r, g, b))
            # placed-green under any lighting: green clearly dominates red and blue
            if g >= 60 and g >= 1.6 * r and g >= 1.4 * b:
                green += 1
checks = [
    (len(colours) >= 300, f"{len(colours)} distinct colours in the screenshot, want >= 300"),
    (len(view_colours) >= 100, f"{len(view_colours)} distinct colours in the 3D view, want >= 100"),
    (green >= 200, f"{green} placed-green pixels in the 3D view, want >= 200"),
]
bad = [msg for ok, msg in checks if not ok]
for msg in bad:
    print("FAIL png:", msg)
if not bad:
    print(f"ok   png: {w}x{h}, {len(colours)} colours ({len(view_colours)} in the view), {green} placed-green pixels -> {path}")
sys.exit(1 if bad else 0)
PY

if [ "$fail" -ne 0 ]; then
  echo "check_viewer: FAILED (chrome log: last lines below)"
  grep -v 'dbus\|bluez\|vaapi\|Floss' "$tmp/chrome.log" | tail -5 || true
  exit 1
fi
echo "check_viewer: all checks passed"
