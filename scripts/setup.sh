#!/usr/bin/env bash
# Installs what the project needs from Debian's packages, only what is missing.
# Safe to run again; used by start.sh, test.sh and .ci/run.
set -euo pipefail

packages=(
  build-essential cmake ninja-build pkg-config git
  libeigen3-dev zlib1g-dev libcli11-dev nlohmann-json3-dev libtinygltf-dev libstb-dev
  libmeshoptimizer-dev libcairo2-dev libtinyxml2-dev libzstd-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  libsndfile1-dev libsoxr-dev libebur128-dev libfftw3-dev libpulse-dev
  # Audio fingerprints: which song plays, and where in it (authored routines).
  libchromaprint-dev
  libtorch-dev
  # libtorch's GEMMs go through the libblas.so.3 alternative; Debian's default there is
  # ATLAS, which makes a transition twice as slow (bench_transition_cost prints which).
  # OpenBLAS's priority puts it first as soon as it is installed.
  libopenblas0-serial
  libboost-dev libssl-dev libqrencode-dev libcurl4-openssl-dev libnats-dev nats-server
  # The NATS TLS test makes its certificates with the openssl CLI.
  openssl
  # The browser tests drive Debian's headless Chromium (WebGL2 through SwiftShader).
  chromium
  # web.recording and the README's screen recording encode the page's frames (GIF, WebM).
  ffmpeg
)
# `setup.sh --bench` adds the peers and the audio renderers that bench_tempo and
# bench_musictype (bench/analysis/) compare against and make their data with (never needed by
# the tests).
bench_packages=(
  aubio-tools libaubio-dev libqm-dsp-dev bpm-tools soundstretch vamp-examples vamp-plugin-sdk
  mma fluidsynth fluid-soundfont-gm espeak-ng sox openttd-openmsx wesnoth-1.16-music
)
# `setup.sh --fuzz` adds what the libFuzzer build needs (scripts/fuzz.sh); `--format` adds
# clang-format 14, which scripts/check_format.sh pins the style to.
for arg in "$@"; do
  case "$arg" in
    --fuzz) packages+=(clang libclang-rt-14-dev) ;;
    --format) packages+=(clang-format-14) ;;
    --bench) packages+=("${bench_packages[@]}") ;;
  esac
done

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done

if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${missing[*]}"
  sudo_cmd=()
  [ "$(id -u)" -ne 0 ] && sudo_cmd=(sudo)
  "${sudo_cmd[@]}" apt-get update -qq
  DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends \
    "${missing[@]}" >/dev/null
fi
echo "setup: all packages present"
