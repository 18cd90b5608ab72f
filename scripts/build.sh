#!/usr/bin/env bash
# Configures and builds into build/ (Release with debug info). Extra args go to cmake.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
werror=OFF
[ "${CI:-}" = "true" ] && werror=ON
cmake -S "$root" -B "$root/build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DDANCECRAFT_WERROR=$werror "$@" >/dev/null
cmake --build "$root/build" --parallel "$(nproc)"
