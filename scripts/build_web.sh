#!/usr/bin/env bash
# Builds the roof viewer's script: bundles web/viewer.js with three.js (from npm, never copied into
# the repository) into web/dist/viewer.js, one minified classic IIFE that viewer.html inlines.
# Idempotent: npm ci runs only when node_modules is missing or older than package-lock.json.
set -euo pipefail
cd "$(dirname "$0")/../web"

die() { echo "build_web: $*" >&2; exit 1; }

for tool in node npm; do
  command -v "$tool" >/dev/null 2>&1 ||
    die "'$tool' is not installed; install Node.js 18 or newer with npm (Debian: apt-get install nodejs npm)"
done

# npm writes node_modules/.package-lock.json on every install, so its age is the install's age.
stamp=node_modules/.package-lock.json
if [ ! -f "$stamp" ] || [ package-lock.json -nt "$stamp" ]; then
  echo "build_web: installing web dependencies (npm ci)"
  npm ci --no-audit --no-fund >/dev/null || die "npm ci failed in $(pwd)"
  touch "$stamp"
fi

esbuild=node_modules/.bin/esbuild
[ -x "$esbuild" ] || die "$esbuild is missing; is esbuild listed in web/package.json? (run: cd web && npm ci)"

mkdir -p dist
"$esbuild" viewer.js --bundle --format=iife --minify --target=es2020 --legal-comments=eof \
  --log-level=warning --outfile=dist/viewer.js.tmp || die "esbuild failed to bundle web/viewer.js"

# The bundle is inlined in a <script> element: the filler escapes "</script", but a "<!--" would
# put the HTML parser into its escaped-script state, which no filler rule undoes, so refuse it here.
if grep -q '<!--' dist/viewer.js.tmp; then
  rm -f dist/viewer.js.tmp
  die "the bundle contains '<!--', which is unsafe to inline in viewer.html"
fi
mv dist/viewer.js.tmp dist/viewer.js
echo "build_web: web/dist/viewer.js ($(wc -c <dist/viewer.js) bytes)"
