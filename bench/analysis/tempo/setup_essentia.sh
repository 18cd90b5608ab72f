#!/usr/bin/env bash
# Installs the essentia.js peer of bench_tempo (pinned version) into build/cache/node, which is
# git-ignored. Needs node and npm (Debian: nodejs, npm).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../../.." && pwd)"
version=0.1.3
mkdir -p "$root/build/cache/node"
cd "$root/build/cache/node"
if [ "$(node -p "require('./node_modules/essentia.js/package.json').version" 2>/dev/null)" != "$version" ]; then
  npm install --no-audit --no-fund --no-save "essentia.js@$version"
fi
echo "essentia.js $(node -p "require('./node_modules/essentia.js/package.json').version") in $PWD/node_modules"
