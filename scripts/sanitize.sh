#!/usr/bin/env bash
# Builds apes and its tests with AddressSanitizer and UndefinedBehaviorSanitizer
# (-DAPES_SANITIZE=ON) and runs the suite with ctest; any sanitizer report fails its test.
# Usage: scripts/sanitize.sh [build-dir]   (default: build-asan)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${1:-$root/build-asan}"
bash "$root/scripts/install-deps.sh"
source "$root/scripts/configure.sh"
jobs="$(nproc)"
# The benchmarks are not tests; the examples and the apes command stay (the CLI tests run it).
apes_configure "$build" -DCMAKE_BUILD_TYPE=Release -DAPES_SANITIZE=ON -DAPES_BUILD_BENCHMARKS=OFF
cmake --build "$build" -j "$jobs"
export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
# Excluded: the consumer test. It installs apes and builds a separate project with that project's
# own flags (apes_build_flags is not exported), so no sanitized code runs in it; scripts/test.sh
# runs it already. And the tools test (Python scripts, no apes code runs in it).
# gemm's OpenMP path (two threads) runs under the sanitizers in the autodiff tests. Every other
# test runs with one OpenMP thread: two test processes of two spinning threads each on two cores
# made a stage-1 test three times slower.
status=0
ctest --test-dir "$build" --output-on-failure -j "$jobs" -R '^autodiff' || status=1
OMP_NUM_THREADS=1 ctest --test-dir "$build" --output-on-failure -j "$jobs" \
  -E '^autodiff|^consumer: |^tools: ' || status=1
exit "$status"
