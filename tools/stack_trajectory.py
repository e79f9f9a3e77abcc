#!/usr/bin/env python3
"""Draws a recorded Stack episode as a 3-D trajectory plot (as the paper's Figure 5).

    build/bin/apes render --env stack --task blocks-4 --seed 1 --out runs/render
    /usr/bin/python3 tools/stack_trajectory.py runs/render/trajectory.json -o docs/stack-trajectory.png

Reads trajectory.json from `apes render` (per step: the gripper's tool centre point "tcp", the
two finger positions, the four block positions) and draws, in one 3-D axes:
  - the gripper's path, solid and thick where the fingers are closed on a block (carrying),
    thin and dashed where they are open;
  - each block's path in its colour (red, green, blue, yellow = blocks 0..3, heaviest first),
    its start (hollow square) and its final position (filled square);
  - the tube around the goal pad as a wireframe, and the pad.
Needs python3-matplotlib (Debian's; run with /usr/bin/python3, scripts/install-deps.sh --plots).
"""
import argparse
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

COLOURS = {"red": "#d9261f", "green": "#25ad38", "blue": "#2652e6", "yellow": "#f2cc19"}


def segments(mask):
    """Maximal runs [a, b] of equal values in a list of booleans."""
    runs, start = [], 0
    for i in range(1, len(mask) + 1):
        if i == len(mask) or mask[i] != mask[start]:
            runs.append((start, i - 1, mask[start]))
            start = i
    return runs


def draw_tube(ax, half, height, outer):
    for h in (half, outer):
        corners = [(-h, -h), (h, -h), (h, h), (-h, h), (-h, -h)]
        xs, ys = zip(*corners)
        for z in (0.0, height):
            ax.plot(xs, ys, [z] * 5, color="#6b8fb3", lw=0.8, alpha=0.7)
        for x, y in corners[:4]:
            ax.plot([x, x], [y, y], [0, height], color="#6b8fb3", lw=0.8, alpha=0.7)
    pad = [(-0.05, -0.05), (0.05, -0.05), (0.05, 0.05), (-0.05, 0.05), (-0.05, -0.05)]
    xs, ys = zip(*pad)
    ax.plot(xs, ys, [0] * 5, color="#444444", lw=1.2)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("trajectory", help="trajectory.json written by `apes render`")
    ap.add_argument("-o", "--out", default="stack-trajectory.png", help="output PNG")
    ap.add_argument("--elev", type=float, default=24, help="view elevation (degrees)")
    ap.add_argument("--azim", type=float, default=-58, help="view azimuth (degrees)")
    args = ap.parse_args()
    with open(args.trajectory) as f:
        doc = json.load(f)
    steps = doc.get("steps", [])
    if len(steps) < 2:
        sys.exit(f"{args.trajectory}: fewer than two recorded steps")
    tcp = [s["tcp"] for s in steps]
    fingers = [s["fingers"] for s in steps]
    blocks = [[s["blocks"][b] for s in steps] for b in range(len(steps[0]["blocks"]))]
    half = doc.get("block_half_extent", 0.025)
    closed = [f[0] + f[1] < 2 * half + 0.01 for f in fingers]

    fig = plt.figure(figsize=(7.5, 6.2))
    ax = fig.add_subplot(projection="3d")
    inner = doc.get("tube_inner_half", 0.04)
    draw_tube(ax, inner, doc.get("tube_height", 0.2), inner + 0.005)
    # The gripper: solid where carrying (fingers closed), dashed where open.
    for a, b, is_closed in segments(closed):
        lo, hi = max(a - 1, 0), b + 1 if b + 1 < len(tcp) else b
        xs, ys, zs = zip(*tcp[lo:hi + 1])
        ax.plot(xs, ys, zs, color="black", lw=2.0 if is_closed else 0.9,
                ls="-" if is_closed else "--", alpha=0.9)
    ax.scatter(*tcp[0], color="black", marker="o", s=30)
    ax.plot([], [], color="black", lw=2.0, label="gripper, closed (carrying)")
    ax.plot([], [], color="black", lw=0.9, ls="--", label="gripper, open")
    names = doc.get("block_colours", ["red", "green", "blue", "yellow"])
    masses = doc.get("block_masses", [None] * len(blocks))
    for b, path in enumerate(blocks):
        c = COLOURS.get(names[b], names[b])
        xs, ys, zs = zip(*path)
        label = f"block {b}" + (f" ({masses[b]:g} kg)" if masses[b] is not None else "")
        ax.plot(xs, ys, zs, color=c, lw=2.2, label=label)
        ax.scatter(*path[0], color=c, marker="s", s=60, facecolors="none", linewidths=1.5)
        ax.scatter(*path[-1], color=c, marker="s", s=70, edgecolors="black", linewidths=0.6)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.set_xlim(-0.17, 0.17)
    ax.set_ylim(-0.17, 0.17)
    ax.set_zlim(0, 0.28)
    ax.set_box_aspect((1, 1, 0.85))
    ax.view_init(elev=args.elev, azim=args.azim)
    outcome = "success" if doc.get("success") else "failure"
    policy = doc.get("policy")  # `apes render --policy`: a trained stage-2 policy
    actor = (f"{policy.get('method', '?')} after {policy.get('env_steps', '?')} env steps"
             if policy else f"expert (noise std {doc.get('expert_noise', '?')})")
    ax.set_title(f"Stack {doc.get('task', '?')}, {actor}, seed {doc.get('seed', '?')}: return {doc.get('return', 0):g} in "
                 f"{doc.get('length', len(steps) - 1)} steps ({outcome})", fontsize=9)
    ax.legend(loc="upper left", fontsize=7.5, framealpha=0.85)
    fig.tight_layout()
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
