#!/usr/bin/env bash
# Set-up for the WebAssembly decoder and its browser tests (web/), on Debian 12 as root,
# idempotent: apt's emscripten (3.1.6) and chromium, the npm packages pinned in
# web/package-lock.json (puppeteer-core drives the installed chromium: it downloads no
# browser), then web/build.sh (the decoder-only library for emscripten, dist/*.wasm).
# The main set-up (tools/setup.sh) does not need any of this.
set -euo pipefail
cd "$(dirname "$0")"

missing=""
for p in emscripten chromium; do
  dpkg -s "$p" >/dev/null 2>&1 || missing="$missing $p"
done
if [ -n "$missing" ]; then
  echo "setup_web: installing system packages:$missing"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends $missing >/dev/null
fi
command -v node >/dev/null || { echo "setup_web: node not found (apt: nodejs)"; exit 1; }

# npm ci only when node_modules was not installed from this lock file (a copy kept as a stamp).
if ! cmp -s package-lock.json node_modules/.libsac-lock 2>/dev/null; then
  echo "setup_web: npm ci (web/node_modules)"
  npm ci --no-audit --no-fund --loglevel=error >/dev/null
  cp package-lock.json node_modules/.libsac-lock
fi
bash build.sh >/dev/null
echo "setup_web: ok (emcc $(NODE_PATH=/usr/share/nodejs emcc --version | sed -n '1s/.* \([0-9][0-9.]*\) .*/\1/p'), $(chromium --version 2>/dev/null | sed -n '1p'), node $(node --version); $(cd dist && ls *.wasm | tr '\n' ' '))"
