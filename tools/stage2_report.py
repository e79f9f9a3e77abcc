#!/usr/bin/env python3
"""Tables 2 and 3 (CorridorMaze) from stage-2 result.json files, beside the paper's numbers,
and learning curves as PNGs.

    tools/stage2_report.py RESULTS_DIR [--plot-dir DIR]

RESULTS_DIR holds <task>/<method>/seed-<s>.json (or seed-<s>/result.json), as written by
`apes transfer`. Prints markdown tables (mean +- std over seeds of each seed's 100-episode mean
return, the paper's value and the difference) and, with --plot-dir and matplotlib, writes
curves-<task>.png (mean over seeds of the learning-curve points, shaded +- std).
"""
import argparse
import glob
import json
import math
import os
import sys

PAPER = {  # Table 2 (CorridorMaze columns) and Table 3: mean, std over 7 seeds
    "apes": {"sparse-2": (0.92, 0.04), "semi-sparse-4": (7.03, 0.06)},
    "apes-h20": {"sparse-2": (0.15, 0.07), "semi-sparse-4": (3.79, 0.14)},
    "apes-h10": {"sparse-2": (0.25, 0.07), "semi-sparse-4": (4.12, 0.41)},
    "apes-h1": {"sparse-2": (0.80, 0.02), "semi-sparse-4": (6.33, 0.13)},
    "apes-s": {"sparse-2": (0.00, 0.00), "semi-sparse-4": (2.96, 0.32)},
    "apes-no-prior": {"sparse-2": (0.00, 0.00), "semi-sparse-4": (2.30, 0.11)},
    "hier-rec-sac": {"sparse-2": (0.00, 0.00), "semi-sparse-4": (0.07, 0.02)},
    "rec-sac": {"sparse-2": (0.00, 0.00), "semi-sparse-4": (0.08, 0.01)},
    "apes-h1-kl-a": {"sparse-2": (0.75, 0.07), "semi-sparse-4": (5.65, 0.13)},
    "apes-h1-flat": {"sparse-2": (0.06, 0.03), "semi-sparse-4": (4.42, 0.41)},
}
TABLE2 = ["apes", "apes-h20", "apes-h10", "apes-h1", "apes-s", "apes-no-prior", "hier-rec-sac",
          "rec-sac"]
TABLE3 = ["apes-h1", "apes-h1-kl-a", "apes-h1-flat"]
TASKS = ["sparse-2", "semi-sparse-4"]


def load(root):
    runs = {}
    for path in sorted(glob.glob(os.path.join(root, "*", "*", "seed-*"))):
        f = path if path.endswith(".json") else os.path.join(path, "result.json")
        if not os.path.isfile(f):
            continue
        with open(f) as fh:
            r = json.load(fh)
        runs.setdefault((r["task"], r["method"]), []).append(r)
    return runs


def stats(values):
    if not values:
        return float("nan"), float("nan")
    m = sum(values) / len(values)
    return m, math.sqrt(sum((v - m) ** 2 for v in values) / len(values))


def table(runs, methods, title):
    out = [f"### {title}", "",
           "| method | " + " | ".join(f"{t} (ours) | {t} (paper) | diff" for t in TASKS) +
           " | seeds | env steps | wall s / run |",
           "|---|" + "---:|---:|---:|" * len(TASKS) + "---:|---:|---:|"]
    for m in methods:
        cells, seeds, steps, wall = [], set(), set(), []
        for t in TASKS:
            rs = runs.get((t, m), [])
            mean, std = stats([r["return_mean"] for r in rs])
            pm, ps = PAPER[m][t]
            if rs:
                cells.append(f"{mean:.2f} ± {std:.2f}")
                cells.append(f"{pm:.2f} ± {ps:.2f}")
                cells.append(f"{mean - pm:+.2f}")
                seeds.add(f"{t}: {len(rs)}")
                steps.add(f"{t}: {rs[0]['env_steps']}")
                wall += [r["wall_seconds"] for r in rs]
            else:
                cells += ["not run", f"{pm:.2f} ± {ps:.2f}", ""]
        w = f"{sum(wall) / len(wall):.0f}" if wall else ""
        out.append(f"| {m} | " + " | ".join(cells) +
                   f" | {', '.join(sorted(seeds))} | {', '.join(sorted(steps))} | {w} |")
    return "\n".join(out) + "\n"


def plot(runs, plot_dir):
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib is missing (scripts/install-deps.sh --plots); no plots", file=sys.stderr)
        return
    os.makedirs(plot_dir, exist_ok=True)
    for t in TASKS:
        fig, ax = plt.subplots(figsize=(7, 4.2))
        drawn = False
        for m in TABLE2 + TABLE3[1:]:
            rs = runs.get((t, m), [])
            if not rs:
                continue
            steps = sorted({p[0] for r in rs for p in r["curve"]})
            xs, ms, ss = [], [], []
            for s in steps:
                vals = [p[1] for r in rs for p in r["curve"] if p[0] == s]
                if len(vals) == len(rs):
                    mean, std = stats(vals)
                    xs.append(s)
                    ms.append(mean)
                    ss.append(std)
            if not xs:
                continue
            line, = ax.plot(xs, ms, label=f"{m} ({len(rs)})")
            ax.fill_between(xs, [a - b for a, b in zip(ms, ss)], [a + b for a, b in zip(ms, ss)],
                            color=line.get_color(), alpha=0.15)
            drawn = True
        if not drawn:
            plt.close(fig)
            continue
        ax.set_xlabel("env steps")
        ax.set_ylabel("return (mean over seeds)")
        ax.set_title(f"CorridorMaze {t}, quick preset (seeds in brackets)")
        ax.legend(fontsize=7, ncol=2)
        ax.grid(alpha=0.3)
        fig.tight_layout()
        path = os.path.join(plot_dir, f"curves-{t}.png")
        fig.savefig(path, dpi=110)
        plt.close(fig)
        print(f"wrote {path}", file=sys.stderr)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("results")
    ap.add_argument("--plot-dir")
    a = ap.parse_args()
    runs = load(a.results)
    if not runs:
        sys.exit(f"no result.json under {a.results}/<task>/<method>/seed-*")
    print(table(runs, TABLE2, "Table 2: transfer (CorridorMaze columns)"))
    print(table(runs, TABLE3, "Table 3: hierarchy ablation"))
    if a.plot_dir:
        plot(runs, a.plot_dir)


if __name__ == "__main__":
    main()
