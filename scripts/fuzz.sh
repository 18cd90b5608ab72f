#!/usr/bin/env bash
# Builds the libFuzzer targets (clang, ASan + UBSan) into build-fuzz/ and runs one.
# Usage: scripts/fuzz.sh [bvh|gltf|library|audio_decode|safetensors|model_files|server_input] [seconds=60] [extra libFuzzer args...]
# (a first argument that is a number is the seconds, for the BVH fuzzer).
# New inputs go to build-fuzz/corpus/<target>; committed seeds (fuzz/corpus/<target>) and, for
# glTF, the shared avatars are only read. Crashes are written to build-fuzz/crashes/.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
target=bvh
if [ $# -gt 0 ] && ! [[ "$1" =~ ^[0-9]+$ ]]; then target="$1"; shift; fi
seconds="${1:-60}"
[ $# -gt 0 ] && shift
build="$root/build-fuzz"
"$root/scripts/setup.sh" --fuzz

cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_COMPILER=clang++ -DDANCECRAFT_FUZZ=ON -DDANCECRAFT_TESTS=OFF >/dev/null
cmake --build "$build" --target "${target}_fuzz" --parallel "$(nproc)"

mkdir -p "$build/corpus/$target" "$build/crashes"
seeds=()
[ -d "$root/fuzz/corpus/$target" ] && seeds+=("$root/fuzz/corpus/$target")
[ "$target" = gltf ] && [ -d "$root/../shared/data/avatars" ] && seeds+=("$root/../shared/data/avatars")
extra=()
[ -f "$root/fuzz/$target.dict" ] && extra+=(-dict="$root/fuzz/$target.dict")
# Leaks inside system libraries that the target cannot avoid (fuzz/<target>.lsan says which).
if [ -f "$root/fuzz/$target.lsan" ]; then
  export LSAN_OPTIONS="suppressions=$root/fuzz/$target.lsan${LSAN_OPTIONS:+:$LSAN_OPTIONS}"
fi
# The first corpus folder is where libFuzzer writes; the seeds are only read.
"$build/fuzz/${target}_fuzz" "$build/corpus/$target" "${seeds[@]}" "${extra[@]}" \
  -max_len=65536 -max_total_time="$seconds" \
  -artifact_prefix="$build/crashes/" -print_final_stats=1 "$@"
