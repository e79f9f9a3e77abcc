#!/usr/bin/env python3
"""Draws APES's learnt attention mask from a stage-1 run's attention.json.

    python3 tools/plot_attention.py runs/bc-quick/attention.json -o docs/attention.png

Two panels, as the paper's attention figures (section 5.4 and appendix E):
  left   log10 m per input dimension: one row per component (observation s_i, action a_j, the
         validity flag of the action) and one column per lag (s_{t-lag}, a_{t-lag});
  right  the mask aggregated to the observation and action levels per lag,
         log10(sum_i m^i) (the paper's figure "APES attention", aggregated).
m is the mask as a distribution (softmax of its logits, attention.json's "probability"); pass
--weights to plot the applied factors exp(l - max l) instead. A dimension outside the mask's
support (weight and probability exactly 0: the flags of a run with prior_validity_flags=drop) is
left blank, and its row is marked "(dropped)".
Needs python3-matplotlib (Debian).
"""
import argparse
import json
import math
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def load(path, key):
    with open(path) as f:
        doc = json.load(f)
    dims = doc["dims"]
    if not dims:
        sys.exit(f"{path}: no mask dimensions")
    outside = {(d["kind"], d["component"], d["lag"]) for d in dims
               if d["weight"] == 0 and d["probability"] == 0}
    return doc, [(d["kind"], d["component"], d["lag"], d[key]) for d in dims], outside


def row_label(kind, component):
    if kind == "observation":
        return f"s{component}"
    if kind == "action":
        return f"a{component}"
    if kind == "valid":
        return "valid"
    return f"k{component}"


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("attention", help="attention.json written by `apes bc`")
    ap.add_argument("-o", "--output", default="attention.png", help="image to write")
    ap.add_argument("--weights", action="store_true", help="plot exp(l - max l), not softmax(l)")
    args = ap.parse_args()
    key = "weight" if args.weights else "probability"
    doc, dims, outside = load(args.attention, key)

    rows = []
    for kind, comp, _, _ in dims:
        label = row_label(kind, comp)
        if label not in rows:
            rows.append(label)
    lags = sorted({lag for _, _, lag, _ in dims})
    floor = 1e-12
    grid = [[math.nan] * len(lags) for _ in rows]
    for kind, comp, lag, v in dims:
        if (kind, comp, lag) not in outside:
            grid[rows.index(row_label(kind, comp))][lags.index(lag)] = math.log10(max(v, floor))
    dropped = {row_label(k, c) for k, c, _ in outside}
    dropped = {r for r in dropped
               if all((k, c, l) in outside for k, c, l, _ in dims if row_label(k, c) == r)}

    levels = {"observation": {}, "action": {}}
    for kind, _, lag, v in dims:
        if kind in levels:
            levels[kind][lag] = levels[kind].get(lag, 0.0) + v

    fig, (ax, bx) = plt.subplots(1, 2, figsize=(13, 4.2), gridspec_kw={"width_ratios": [3, 2]})
    im = ax.imshow(grid, aspect="auto", cmap="coolwarm", interpolation="nearest")
    ax.set_xticks(range(len(lags)))
    ax.set_xticklabels([str(l) for l in lags], fontsize=7)
    ax.set_yticks(range(len(rows)))
    ax.set_yticklabels([r + " (dropped)" if r in dropped else r for r in rows])
    ax.set_xlabel("lag (s_{t-lag}, a_{t-lag})")
    ax.set_title(f"log10 m per dimension ({doc.get('igf', 'mask')}, "
                 f"H(m) = {doc.get('entropy_log10', float('nan')):.2f} log10)")
    fig.colorbar(im, ax=ax, label="log10 m")

    for kind, marker in (("observation", "o"), ("action", "s")):
        pts = sorted(levels[kind].items())
        bx.plot([p[0] for p in pts], [math.log10(max(p[1], floor)) for p in pts], marker=marker,
                label=f"{kind} (sum over components)")
    bx.set_xlabel("lag")
    bx.set_ylabel("log10 m (aggregated)")
    bx.set_title("attention by level and lag")
    bx.grid(True, alpha=0.3)
    bx.legend()
    fig.tight_layout()
    fig.savefig(args.output, dpi=130)
    print(f"wrote {args.output}")


if __name__ == "__main__":
    main()
