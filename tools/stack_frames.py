#!/usr/bin/env python3
"""Puts PNG frames of `apes render` side by side in one picture, each captioned by its file name.

    build/bin/apes render --env stack --task blocks-4 --seed 0 --out runs/render
    /usr/bin/python3 tools/stack_frames.py runs/render/frame-00-start.png \\
        runs/render/frame-15-placed-1.png runs/render/frame-65-end.png -o docs/stack-snapshots.png

A frame's caption is its name without "frame-" and ".png" ("15-placed-1": step 15, the first
block placed). Needs python3-matplotlib (Debian's; run with /usr/bin/python3,
scripts/install-deps.sh --plots).
"""
import argparse
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def caption(path):
    name = os.path.basename(path)
    if name.startswith("frame-"):
        name = name[len("frame-"):]
    return name[:-4] if name.endswith(".png") else name


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("frames", nargs="+", help="PNG files, left to right")
    ap.add_argument("-o", "--out", required=True, help="output PNG")
    ap.add_argument("--width", type=float, default=3.2, help="inches per frame")
    a = ap.parse_args()
    try:
        images = [plt.imread(f) for f in a.frames]
    except (OSError, SyntaxError, ValueError) as e:
        sys.exit(f"stack_frames: {e}")
    h, w = images[0].shape[:2]
    fig, axes = plt.subplots(1, len(images), squeeze=False,
                             figsize=(a.width * len(images), a.width * h / w + 0.35))
    for ax, img, f in zip(axes[0], images, a.frames):
        ax.imshow(img)
        ax.set_title(caption(f), fontsize=10)
        ax.axis("off")
    fig.tight_layout(pad=0.3)
    fig.savefig(a.out, dpi=100)


if __name__ == "__main__":
    main()
