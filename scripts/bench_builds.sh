#!/usr/bin/env bash
# Compares the speed of two or more builds of apes on the benchmarks that decide a build's cost:
# one training step of the attention prior (3,840 and 128 rows, masked and plain), the batch-1
# forward pass, and SAC on Pendulum (10,000 steps). The builds run in turn, ROUNDS times, one
# thread each, so that a drift of the shared machine's speed falls on all of them alike; it prints
# each build's median and its speed relative to the first build (> 1: faster).
# Usage: scripts/bench_builds.sh [-r ROUNDS] BUILD_DIR_A BUILD_DIR_B [BUILD_DIR_C ...]
#   e.g. scripts/bench_builds.sh /tmp/base/build build        (docs/performance.md, "The portable
#   build against the native one", made this way with base = the native build, -DAPES_NATIVE=ON)
set -euo pipefail
rounds=3
if [[ "${1:-}" == "-r" ]]; then
  rounds="$2"
  shift 2
fi
if [[ $# -lt 2 ]]; then
  echo "usage: $0 [-r ROUNDS] BUILD_DIR_A BUILD_DIR_B [BUILD_DIR_C ...]" >&2
  exit 2
fi
for b in "$@"; do
  for t in bench_attention_prior bench_sac_pendulum; do
    if [[ ! -x "$b/benchmarks/$t" ]]; then
      echo "$0: $b/benchmarks/$t is missing (cmake --build $b --target $t)" >&2
      exit 2
    fi
  done
done
out="$(mktemp)"
trap 'rm -f "$out"' EXIT
for ((r = 1; r <= rounds; r++)); do
  for b in "$@"; do
    OMP_NUM_THREADS=1 "$b/benchmarks/bench_attention_prior" --benchmark_filter='step|forward1' \
        --benchmark_format=csv 2>/dev/null | awk -F, -v b="$b" 'NR > 1 {print b "," $1 "," $3}' >> "$out"
    # Its exit code says whether the return met issue 5's -200; only the time matters here.
    sac="$(OMP_NUM_THREADS=1 "$b/benchmarks/bench_sac_pendulum" 10000 0 || true)"
    echo "$sac" | sed -n 's/.* wall \([0-9.]*\) s.*/'"${b//\//\\/}"',sac-pendulum-10000 (s),\1/p' >> "$out"
  done
done
/usr/bin/python3 - "$out" "$@" <<'PY'
import csv, statistics, sys
rows = list(csv.reader(open(sys.argv[1])))
builds = sys.argv[2:]
times = {}
for b, name, t in rows:
    times.setdefault(name, {}).setdefault(b, []).append(float(t))
print(f"{'benchmark':32s}" + "".join(f"{b[-28:]:>30s}" for b in builds))
for name, per in times.items():
    med = {b: statistics.median(per[b]) for b in builds if b in per}
    cells = []
    for b in builds:
        if b not in med:
            cells.append(f"{'-':>30s}")
            continue
        rel = med[builds[0]] / med[b] if builds[0] in med else float("nan")
        cells.append(f"{med[b]:>20.4g} ({rel:4.2f}x)")
    print(f"{name[:32]:32s}" + "".join(cells))
print(f"medians of {len(next(iter(times.values()))[builds[0]])} rounds; (x) = speed relative to "
      f"{builds[0]}; attention-prior times in Google Benchmark's units (ms for 3840 rows, us else)")
PY
