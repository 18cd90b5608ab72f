#!/usr/bin/env bash
# Configures and builds into build/ (Release with debug info). Extra args go to cmake.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# The browser client first (web/: npm packages from the registry, bundled by esbuild into
# web/dist), so that CMake finds its test tools (playwright-core) when it configures.
if command -v npm >/dev/null; then
  (cd "$root/web"
   if [ ! -d node_modules ] || [ package-lock.json -nt node_modules/.package-lock.json ]; then
     npm ci --no-audit --no-fund --loglevel=error
   fi
   npm run --silent build)
else
  echo "build: npm not found; the web client (web/dist) is not built" >&2
fi
werror=OFF
[ "${CI:-}" = "true" ] && werror=ON
cmake -S "$root" -B "$root/build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DDANCECRAFT_WERROR=$werror "$@" >/dev/null
cmake --build "$root/build" --parallel "$(nproc)"
