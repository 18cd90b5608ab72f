#!/usr/bin/env bash
# Makes the README's screen recording of the kiosk page dancing to the tango:
# docs/images/kiosk-dancing.gif and .webm (web/browser-test/record.mjs, headless Chromium and
# Debian's ffmpeg). Installs and builds what is missing first; extra arguments go to record.mjs
# (--seconds 8 --fps 12 --width 432 --height 768 --avatar NAME --seed 1 --out FILE.gif ...).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/scripts/setup.sh"
"$root/scripts/build.sh"
cli="$root/build/tools/dancecraft/dancecraft"
if [ ! -f "$root/build/library.dclib" ]; then
  "$cli" library build --out "$root/build/library.dclib"
fi
# The caller's options first: record.mjs reads the first of each.
exec node "$root/web/browser-test/record.mjs" "$@" --dancecraft "$cli" --library "$root/build/library.dclib"
