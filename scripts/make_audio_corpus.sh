#!/usr/bin/env bash
# Renders the analyzer's evaluation corpus (music with tempo labels, speech, noise, silence,
# mixtures, start/stop sequences) and its manifest.json. See docs/audio-corpus.md.
#   scripts/make_audio_corpus.sh [--out DIR] [--quick] [--jobs N]
# Default DIR: build/cache/audio-corpus (build/cache/audio-corpus-quick with --quick).
# Deterministic and idempotent: items already rendered are kept; delete DIR to start over.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
out="" quick=() jobs=2
while [ $# -gt 0 ]; do
  case "$1" in
    --out) out="$2"; shift 2 ;;
    --quick) quick=(--quick); shift ;;
    --jobs) jobs="$2"; shift 2 ;;
    -h|--help) sed -n 2,6p "$0"; exit 0 ;;
    *) echo "make_audio_corpus: unknown argument $1" >&2; exit 2 ;;
  esac
done
if [ -z "$out" ]; then
  out="$root/build/cache/audio-corpus"
  [ ${#quick[@]} -gt 0 ] && out="$root/build/cache/audio-corpus-quick"
fi
for tool in mma fluidsynth espeak-ng sox soxi python3; do
  command -v "$tool" >/dev/null || { echo "make_audio_corpus: $tool missing: run scripts/setup.sh --bench" >&2; exit 1; }
done
[ -f /usr/share/sounds/sf2/FluidR3_GM.sf2 ] || { echo "make_audio_corpus: FluidR3_GM.sf2 missing (fluid-soundfont-gm)" >&2; exit 1; }
[ -d /usr/share/games/openttd/baseset/openmsx ] || echo "make_audio_corpus: openttd-openmsx not installed: no openmsx items" >&2
[ -d /usr/share/games/wesnoth/1.16/data/core/music ] || echo "make_audio_corpus: wesnoth-1.16-music not installed: no wesnoth items" >&2
shared="${DANCECRAFT_SHARED:-$root/../shared}"
mkdir -p "$out"
exec python3 "$root/bench/corpus/make_corpus.py" --out "$out" --shared "$shared" --jobs "$jobs" "${quick[@]}"
