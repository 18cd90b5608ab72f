#!/usr/bin/env bash
# The newcomer's second command: install, check the C++ formatting (scripts/check_format.sh
# --fix mends it), build and run the whole test suite with ctest, then the ThreadSanitizer
# build of the concurrency tests and a short fuzz run of every target that reads network
# input (SECONDS each, 60 by default; DANCECRAFT_FUZZ_SECONDS=0 skips it).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/scripts/setup.sh" --fuzz --format
"$root/scripts/check_format.sh"
"$root/scripts/build.sh"
(cd "$root/build" && ctest --output-on-failure --parallel "$(nproc)" --timeout 900)
"$root/scripts/tsan.sh"
fuzz_seconds="${DANCECRAFT_FUZZ_SECONDS:-60}"
if [ "$fuzz_seconds" != 0 ]; then "$root/scripts/fuzz_network.sh" "$fuzz_seconds"; fi
