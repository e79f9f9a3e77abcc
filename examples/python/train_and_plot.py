"""APES and a baseline on CorridorMaze sparse-2 from Python, their learning curves in one plot.

    PYTHONPATH=build/python /usr/bin/python3 examples/python/train_and_plot.py OUT [--preset P] [--seed S]

Trains stage 1 once (apes.bc), then APES and RecSAC in stage 2 from it (apes.transfer), prints
each run's final return, and writes OUT/curves.png (evaluation return against env steps) and
OUT/curves.csv. The quick preset takes minutes a run here; --preset smoke checks the path in
seconds (the test suite runs it so).
"""

import argparse
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import apes  # noqa: E402


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out")
    parser.add_argument("--preset", default="quick", choices=["quick", "paper", "smoke"])
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    os.makedirs(args.out, exist_ok=True)

    def show(p):
        if p.total == p.total and p.total > 0:  # not NaN
            print(f"\r  {p.done:.0f}/{p.total:.0f}  {p.seconds:.0f} s", end="", flush=True)

    print("stage 1 (behavioural cloning, every prior at once)")
    stage1 = apes.bc(preset=args.preset, seed=args.seed, out=os.path.join(args.out, "bc"),
                     progress=show)
    runs = {}
    for method in ("apes", "rec-sac"):
        print(f"\nstage 2: {method}")
        runs[method] = apes.transfer(task="sparse-2", method=method, from_=stage1,
                                     preset=args.preset, seed=args.seed,
                                     out=os.path.join(args.out, method), progress=show)
    print()
    fig, ax = plt.subplots(figsize=(6, 4))
    with open(os.path.join(args.out, "curves.csv"), "w", encoding="utf-8") as f:
        f.write("method,env_steps,return\n")
        for method, run in runs.items():
            ax.plot(run.curve[:, 0], run.curve[:, 1], marker="o", label=method)
            for steps, ret in run.curve:
                f.write(f"{method},{steps:.0f},{ret}\n")
            print(f"{method}: return {run.result['return_mean']:.2f} "
                  f"(paper: {run.result.get('paper', {}).get('mean', 'n/a')})")
    ax.set_xlabel("env steps")
    ax.set_ylabel("evaluation return")
    ax.set_title(f"CorridorMaze sparse-2, {args.preset} preset, seed {args.seed}")
    ax.legend()
    fig.tight_layout()
    path = os.path.join(args.out, "curves.png")
    fig.savefig(path, dpi=100)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
