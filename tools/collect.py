#!/usr/bin/env python3
"""Copies the small files of a sweep folder (what a report needs; no training state, and no
checkpoints unless --stage1-checkpoints) into a results folder that can be committed, keeping the
sweep's layout.

    python3 tools/collect.py SWEEP_DIR RESULTS_DIR [--stage1-checkpoints]

Copies every finished run's result.json, config.json and run.json (and stage 1's attention.json, checksums.json and env.json,
stage 2's metrics.csv: its training progress, about 30 KB a quick run),
and the sweep's sweep-<name>.json and spec-<name>.json. A run without result.json is left out.
Each file is written atomically; files of runs already in RESULTS_DIR are replaced by the sweep's.

--stage1-checkpoints also copies each finished stage-1 run's checkpoint/ (the frozen modules that
stage 2 reuses, about 1 MB per quick run; never the training state). A sweep folder started from
such a results folder (cp -r RESULTS_DIR DIR; apes sweep SPEC --out DIR) then counts those
stage-1 runs and the stage-2 runs trained from them as finished on any machine, and trains its
new stage-2 runs from the same modules, although stage 1 itself is not bit-identical across CPUs
(docs/reproduce.md).
"""
import argparse
import os
import shutil
import sys

# checksums.json: stage 1's list of its files' checksums, which `apes transfer --from` checks;
# env.json: stage 1's environment settings, which `apes transfer --from` compares with its own.
KEEP = ("result.json", "config.json", "run.json", "attention.json", "metrics.csv", "checksums.json",
        "env.json")


def copy(src, dst):
    os.makedirs(os.path.dirname(dst), exist_ok=True)
    tmp = dst + ".tmp"
    shutil.copyfile(src, tmp)
    os.replace(tmp, dst)


def copy_folder(src, dst):
    """Replaces dst by a copy of src (built beside it, then renamed), so that no file of an
    earlier run's folder survives and an interrupted copy leaves dst as it was."""
    tmp, old = dst + ".tmp", dst + ".old"
    for d in (tmp, old):
        shutil.rmtree(d, ignore_errors=True)
    shutil.copytree(src, tmp)
    if os.path.isdir(dst):
        os.replace(dst, old)
    os.replace(tmp, dst)
    shutil.rmtree(old, ignore_errors=True)


def main():
    ap = argparse.ArgumentParser(
        prog="collect.py", description=__doc__.split("\n\n")[0],
        formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("sweep_dir", metavar="SWEEP_DIR", help="the folder an `apes sweep` wrote")
    ap.add_argument("results_dir", metavar="RESULTS_DIR", help="the folder to commit")
    ap.add_argument("--stage1-checkpoints", action="store_true",
                    help="also copy each finished stage-1 run's checkpoint/ (about 1 MB each)")
    a = ap.parse_args()
    src, dst, checkpoints = a.sweep_dir, a.results_dir, a.stage1_checkpoints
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
        ckpt = os.path.join(root, "checkpoint")
        if checkpoints and rel.split(os.sep)[0] == "bc" and os.path.isdir(ckpt):
            copy_folder(ckpt, os.path.join(dst, rel, "checkpoint"))
        runs += 1
    print(f"collect: {runs} finished runs from {src} into {dst}")


if __name__ == "__main__":
    main()
