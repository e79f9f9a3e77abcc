#!/usr/bin/env python3
"""Copies the small files of a sweep folder (what a report needs, no checkpoints or training
state) into a results folder that can be committed, keeping the sweep's layout.

    python3 tools/collect.py SWEEP_DIR RESULTS_DIR

Copies every finished run's result.json, config.json and run.json (and stage 1's attention.json),
and the sweep's sweep-<name>.json and spec-<name>.json. A run without result.json is left out.
Each file is written atomically; files of runs already in RESULTS_DIR are replaced by the sweep's.
"""
import os
import shutil
import sys

KEEP = ("result.json", "config.json", "run.json", "attention.json")


def copy(src, dst):
    os.makedirs(os.path.dirname(dst), exist_ok=True)
    tmp = dst + ".tmp"
    shutil.copyfile(src, tmp)
    os.replace(tmp, dst)


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    src, dst = sys.argv[1], sys.argv[2]
    if not os.path.isdir(src):
        sys.exit(f"collect: error: {src}: no such folder")
    runs = 0
    for name in sorted(os.listdir(src)):
        if name.startswith(("sweep-", "spec-")) and name.endswith(".json"):
            copy(os.path.join(src, name), os.path.join(dst, name))
    for root, dirs, files in os.walk(src):
        dirs[:] = sorted(d for d in dirs if d not in ("checkpoint", "state", "logs"))
        if "result.json" not in files:
            continue
        rel = os.path.relpath(root, src)
        for f in KEEP:
            if f in files:
                copy(os.path.join(root, f), os.path.join(dst, rel, f))
        runs += 1
    print(f"collect: {runs} finished runs from {src} into {dst}")


if __name__ == "__main__":
    main()
