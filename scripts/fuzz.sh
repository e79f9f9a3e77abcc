#!/usr/bin/env bash
# Builds the libFuzzer targets of fuzz/ with clang (-DAPES_FUZZ=ON; address and undefined-behaviour
# sanitizers on) and runs each for a while on a scratch copy of its corpus in fuzz/corpus/<target>/.
# A crash, a sanitizer report, an exception other than apes::Error, a timeout or an out-of-memory
# fails the script and leaves the input that caused it in the build folder (crash-*, timeout-*).
# Usage: scripts/fuzz.sh [build-dir] [seconds per target]   (defaults: build-fuzz, 30)
# A long run (issue 9 asks for 10 minutes per target once): scripts/fuzz.sh build-fuzz 600
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${1:-$root/build-fuzz}"
seconds="${2:-30}"
bash "$root/scripts/install-deps.sh" --fuzz
# Only the fuzz targets: no tests, examples, benchmarks, Bullet or OpenMP (the loaders need none).
cmake -S "$root" -B "$build" -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=Release \
  -DAPES_FUZZ=ON -DAPES_BUILD_TESTS=OFF -DAPES_BUILD_EXAMPLES=OFF -DAPES_BUILD_BENCHMARKS=OFF \
  -DAPES_WITH_STACK=OFF -DAPES_OPENMP=OFF >/dev/null
cmake --build "$build" -j "$(nproc)" --target apes_fuzz_config apes_fuzz_checkpoint apes_fuzz_sweep_spec
status=0
for target in config checkpoint sweep_spec; do
  work="$build/fuzz/run-$target"
  rm -rf "$work"
  mkdir -p "$work/corpus"
  # New inputs go to the scratch corpus (the first folder); fuzz/corpus/ is only read.
  # -rss_limit_mb also caps single allocations: a loader that trusts a size in its input fails.
  if "$build/fuzz/apes_fuzz_$target" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 \
      -print_final_stats=1 -artifact_prefix="$work/" "$work/corpus" "$root/fuzz/corpus/$target" \
      >"$work/log" 2>&1; then
    execs="$(sed -n 's/^stat::number_of_executed_units: *//p' "$work/log")"
    echo "fuzz: $target: ${execs:-?} inputs in ${seconds} s, no findings"
  else
    echo "fuzz: $target: FINDING (log: $work/log)"
    grep -E "ERROR|SUMMARY|terminate|what\(\)|Test unit written" "$work/log" | head -20 || true
    status=1
  fi
done
exit "$status"
