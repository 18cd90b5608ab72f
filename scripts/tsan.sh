#!/usr/bin/env bash
# The ThreadSanitizer run: configures build-tsan/ (CMakePresets.json, preset `tsan`: GCC,
# -fsanitize=thread, RelWithDebInfo), builds only the test binaries labelled `concurrency`
# (target concurrency_tests) and runs them with ctest -L concurrency. A data race in our code
# fails the run; the races TSan would report inside the uninstrumented libtorch, OpenBLAS and
# libgomp are suppressed by tsan/tsan.supp, each entry naming its library.
# Usage: scripts/tsan.sh [extra ctest args...]   (JOBS=N: build jobs, default 2)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
cmake --preset tsan >/dev/null
cmake --build --preset tsan --parallel "${JOBS:-2}"
# TSan maps its shadow memory at fixed addresses; with the kernel's full mmap randomisation
# (vm.mmap_rnd_bits > 28) GCC 12's runtime can find them taken and abort, so ASLR is turned
# off for the run where setarch allows it (containers without the personality syscall go on
# without).
run=()
if setarch "$(uname -m)" -R true 2>/dev/null; then run=(setarch "$(uname -m)" -R); fi
"${run[@]}" ctest --preset tsan "$@"
