#!/usr/bin/env bash
# The newcomer's first command: install, build, and run the main job.
# Until the server exists, the main job builds the dance library and prints its summary.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/scripts/setup.sh"
"$root/scripts/build.sh"
"$root/build/tools/dancecraft/dancecraft" library build --out "$root/build/library.dclib" "$@"
"$root/build/tools/dancecraft/dancecraft" library info "$root/build/library.dclib"
