#!/usr/bin/env bash
# Builds the libFuzzer targets (clang, ASan + UBSan) into build-fuzz/ and runs the BVH
# fuzzer. Usage: scripts/fuzz.sh [seconds=60] [extra libFuzzer args...]
# New inputs go to build-fuzz/corpus/bvh (the committed seeds in fuzz/corpus/bvh stay
# untouched); crashes are written to build-fuzz/crashes/.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
seconds="${1:-60}"
[ $# -gt 0 ] && shift
build="$root/build-fuzz"
"$root/scripts/setup.sh" --fuzz

cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_COMPILER=clang++ -DDANCECRAFT_FUZZ=ON -DDANCECRAFT_TESTS=OFF >/dev/null
cmake --build "$build" --target bvh_fuzz --parallel "$(nproc)"

mkdir -p "$build/corpus/bvh" "$build/crashes"
# The first corpus folder is where libFuzzer writes; the seeds are only read.
"$build/fuzz/bvh_fuzz" "$build/corpus/bvh" "$root/fuzz/corpus/bvh" \
  -dict="$root/fuzz/bvh.dict" -max_len=65536 -max_total_time="$seconds" \
  -artifact_prefix="$build/crashes/" -print_final_stats=1 "$@"
