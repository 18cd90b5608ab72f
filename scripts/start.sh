#!/usr/bin/env bash
# The newcomer's first command: install, build, and run the main job: the DanceCraft server.
# It builds the dance library from ../shared/data once (build/library.dclib), then serves
# the page on http://localhost:8080/ until Ctrl-C. Open it, press "Listen (microphone)" or
# "Play a music file", and the avatar dances. Extra arguments go to `dancecraft serve`
# (e.g. --audio song.ogg to dance to a file without a browser's audio, --address 0.0.0.0).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/scripts/setup.sh"
"$root/scripts/build.sh"
cli="$root/build/tools/dancecraft/dancecraft"
if [ ! -f "$root/build/library.dclib" ]; then
  "$cli" library build --out "$root/build/library.dclib"
fi
"$cli" library info "$root/build/library.dclib" | head -5
cd "$root"
exec "$cli" serve --library "$root/build/library.dclib" "$@"
