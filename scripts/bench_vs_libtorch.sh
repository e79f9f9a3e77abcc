#!/usr/bin/env bash
# apes against libtorch on the attention prior's training step (issue 8, section 2).
# Builds bench_attention_prior and bench_attention_prior_libtorch (-DAPES_BENCH_LIBTORCH=ON; needs
# scripts/install-deps.sh --libtorch), then runs, ROUNDS times in turn:
#   apes                 the machine's default environment
#   libtorch (default)   the machine's default environment
#   libtorch (best)      one libtorch thread (torch::set_num_threads(1)), OPENBLAS_NUM_THREADS=2,
#                        OPENBLAS_CORETYPE unset for that command only
# and prints two tables with issue 8's targets: (1) per case the median times and the median
# over rounds of each round's ratio apes / libtorch (the two runs next to each other, so load
# that changes slowly cancels); (2) the fastest repetition of each over all rounds and their
# ratio, which approaches what a quiet machine gives when the neighbours are busy.
# Usage: scripts/bench_vs_libtorch.sh [build-dir]   (default: build-perf-torch)
# Environment: ROUNDS (default 3), REPS (Google Benchmark repetitions per run, default 3),
# OUT (where the JSON files go; default a fresh temporary directory), SUMMARY_ONLY=1 (print the
# tables of the JSON files already in OUT, without building or running anything).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${1:-$root/build-perf-torch}"
rounds="${ROUNDS:-3}"
reps="${REPS:-3}"
out="${OUT:-$(mktemp -d /tmp/bench_vs_libtorch.XXXXXX)}"
mkdir -p "$out"

if [ "${SUMMARY_ONLY:-0}" != 1 ]; then
cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Release -DAPES_BENCH_LIBTORCH=ON >/dev/null
cmake --build "$build" -j 2 --target bench_attention_prior bench_attention_prior_libtorch
apes_bin="$build/benchmarks/bench_attention_prior"
torch_bin="$build/benchmarks/libtorch/bench_attention_prior_libtorch"
[ -x "$torch_bin" ] || {
  echo "bench_vs_libtorch: $torch_bin was not built (is libtorch-dev installed?" \
    "scripts/install-deps.sh --libtorch)" >&2
  exit 1
}

flags=(--benchmark_repetitions="$reps" --benchmark_out_format=json)
for r in $(seq 1 "$rounds"); do
  echo "round $r of $rounds (load: $(cut -d' ' -f1-3 /proc/loadavg))" >&2
  "$apes_bin" "${flags[@]}" --benchmark_out="$out/apes-$r.json" >/dev/null 2>&1
  "$torch_bin" "${flags[@]}" --benchmark_out="$out/torch-default-$r.json" >/dev/null 2>&1
  env -u OPENBLAS_CORETYPE OPENBLAS_NUM_THREADS=2 "$torch_bin" --torch_threads=1 "${flags[@]}" \
    --benchmark_out="$out/torch-best-$r.json" >/dev/null 2>&1
done
fi

/usr/bin/python3 - "$out" "$rounds" <<'EOF'
import json, os, statistics, sys

out, rounds = sys.argv[1], int(sys.argv[2])
unit = {"ns": 1e-9, "us": 1e-6, "ms": 1e-3, "s": 1.0}

def load(name, r):
    with open(os.path.join(out, f"{name}-{r}.json")) as f:
        j = json.load(f)
    times, gflops = {}, {}  # per case: one value per repetition
    for b in j["benchmarks"]:
        if b.get("run_type") != "iteration":
            continue
        case = b["run_name"].replace("/real_time", "")
        times.setdefault(case, []).append(b["real_time"] * unit[b["time_unit"]])
        gflops.setdefault(case, []).append(b.get("GFLOP/s", 0.0))
    med = {c: statistics.median(v) for c, v in times.items()}
    gf = {c: statistics.median(v) for c, v in gflops.items()}
    return med, gf, j["context"], times

runs = {n: [load(n, r) for r in range(1, rounds + 1)]
        for n in ("apes", "torch-default", "torch-best")}
cases = list(runs["apes"][0][0].keys())
default_target = {"step/masked/3840": 0.6, "step/plain/3840": 0.6, "step/masked/128": 0.6,
                  "step/plain/128": 0.6, "forward1/masked": 0.7, "forward1/plain": 0.7}
best_target = {"step/masked/3840": 1.0, "step/plain/3840": 1.0}

def fmt_t(s):
    return f"{s * 1e3:.2f} ms" if s >= 1e-3 else f"{s * 1e6:.1f} us"

def median_over_rounds(name, case, idx=0):
    return statistics.median(run[idx][case] for run in runs[name])

def ratio(case, other):
    return statistics.median(a[0][case] / t[0][case] for a, t in zip(runs["apes"], runs[other]))

ctx = runs["apes"][0][2]
print(f"\nbench_vs_libtorch: {ctx.get('host_name', '?')}, {ctx.get('num_cpus', '?')} CPUs at "
      f"{ctx.get('mhz_per_cpu', '?')} MHz; {rounds} rounds x {ctx.get('library', '')} and libtorch "
      f"runs, each with its Google Benchmark repetitions. JSON in {out}")
for name in ("apes", "torch-default", "torch-best"):
    c = runs[name][0][2]
    print(f"  {name:14s} threads: eigen {c.get('eigen_threads', '-')}, torch "
          f"{c.get('torch_threads', '-')}; OPENBLAS_CORETYPE={c.get('OPENBLAS_CORETYPE', '?')}, "
          f"OPENBLAS_NUM_THREADS={c.get('OPENBLAS_NUM_THREADS', '(unset)')}")
def fastest(name, case):
    return min(min(run[3][case]) for run in runs[name])

missed = []
def table(title, t_apes, t_def, t_best, r_def, r_best, tag):
    print(f"\n{title}\n")
    print("| case | apes | GFLOP/s | libtorch default | apes/libtorch | target | libtorch best | "
          "apes/best | target |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    for case in cases:
        a, td, tb = t_apes(case), t_def(case), t_best(case)
        rd, rb = r_def(case), r_best(case)
        g = runs["apes"][0][1][case] * runs["apes"][0][0][case] / a  # GFLOP/s at this time
        cells = []
        for r, targets, env in ((rd, default_target, "default"), (rb, best_target, "best")):
            t = targets.get(case)
            if t is None:
                cells.append((f"{r:.2f}", ""))
                continue
            ok = r <= t
            if not ok:
                missed.append(f"{case} ({tag}, {env}: {r:.2f} > {t})")
            cells.append((f"**{r:.2f}**" if ok else f"{r:.2f} (missed)", f"<= {t}"))
        print(f"| {case} | {fmt_t(a)} | {g:.0f} | {fmt_t(td)} | {cells[0][0]} | {cells[0][1]} | "
              f"{fmt_t(tb)} | {cells[1][0]} | {cells[1][1]} |")

table("Medians (ratio: median over rounds of apes / libtorch in the same round):",
      lambda c: median_over_rounds("apes", c), lambda c: median_over_rounds("torch-default", c),
      lambda c: median_over_rounds("torch-best", c), lambda c: ratio(c, "torch-default"),
      lambda c: ratio(c, "torch-best"), "medians")
table("Fastest repetition over all rounds (each column's minimum; ratio of the minima):",
      lambda c: fastest("apes", c), lambda c: fastest("torch-default", c),
      lambda c: fastest("torch-best", c),
      lambda c: fastest("apes", c) / fastest("torch-default", c),
      lambda c: fastest("apes", c) / fastest("torch-best", c), "fastest")
print("\ntargets: " + ("all met" if not missed else "MISSED: " + "; ".join(missed)))
EOF
