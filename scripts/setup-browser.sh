#!/usr/bin/env bash
# What the report's browser test needs, installed when missing: Debian's chromium (apt-get) and
# playwright-core from the npm registry into build/browser/ (no browser download: it drives
# /usr/bin/chromium).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
extra=(chromium)
# Node.js and npm may come from elsewhere than Debian (e.g. NodeSource's nodejs bundles npm):
# ask for Debian's packages only when the commands are missing.
command -v node >/dev/null || extra+=(nodejs)
command -v npm >/dev/null || extra+=(npm)
"$root/scripts/setup.sh" "${extra[@]}"
browser="$root/build/browser"
mkdir -p "$browser"
cp "$root/tests/browser/package.json" "$browser/package.json"
if [ ! -d "$browser/node_modules/playwright-core" ]; then
  echo "retarget: installing playwright-core (npm) into build/browser" >&2
  (cd "$browser" && npm install --no-audit --no-fund --loglevel=error)
fi
