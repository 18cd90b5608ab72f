#!/usr/bin/env bash
# A short fuzz run of every target that reads what comes over the network (issue 25): the
# HTTP request, the audio socket's header and PCM, what an edge reads from NATS (subjects,
# pose frames, edge announcements) and the static paths. Builds them once (clang, ASan +
# UBSan, libFuzzer), runs each for SECONDS, prints executions and crashes per target, and
# exits non-zero if any crashed. Usage: scripts/fuzz_network.sh [seconds=60]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
seconds="${1:-60}"
targets=(http_request audio_socket edge_message server_input)
build="$root/build-fuzz"
"$root/scripts/setup.sh" --fuzz
cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_COMPILER=clang++ -DDANCECRAFT_FUZZ=ON -DDANCECRAFT_TESTS=OFF >/dev/null
cmake --build "$build" --parallel "$(nproc)" --target "${targets[@]/%/_fuzz}"
mkdir -p "$build/crashes"
failed=0
printf '%-14s %12s %8s %s\n' target executions crashes seconds
for t in "${targets[@]}"; do
  mkdir -p "$build/corpus/$t"
  seeds=()
  [ -d "$root/fuzz/corpus/$t" ] && seeds+=("$root/fuzz/corpus/$t")
  log="$build/$t.log"
  set +e
  "$build/fuzz/${t}_fuzz" "$build/corpus/$t" "${seeds[@]}" -max_len=65536 -max_total_time="$seconds" \
    -artifact_prefix="$build/crashes/$t-" -print_final_stats=1 >"$log" 2>&1
  rc=$?
  set -e
  execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' || echo 0)
  crashes=0
  [ $rc -ne 0 ] && crashes=1 && failed=1 && tail -40 "$log"
  printf '%-14s %12s %8s %s\n' "$t" "${execs:-0}" "$crashes" "$seconds"
done
exit $failed
