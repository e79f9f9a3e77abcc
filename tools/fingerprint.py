#!/usr/bin/python3
"""The numerical fingerprint of an apes build: short deterministic runs of each stage, hashed.

Runs, with the `apes` command given (optionally under a wrapper such as
`qemu-x86_64 -cpu Haswell`, with --threads N and extra environment variables):
  corridor-bc     stage 1 on CorridorMaze (smoke preset, seed 0)
  corridor-apes   stage 2 of APES on sparse-2 from it (smoke preset, seed 0)
  corridor-h1     stage 2 of APES-H1 (a hand-set prior over one step)
  corridor-kla    stage 2 of APES-H1-KL-a (KL at the action level: the mixture density)
  stack-bc        stage 1 on Stack (smoke preset, a few updates; only with a Stack build)
  sac-pendulum    SAC on Pendulum, 600 env steps
and hashes every file each run wrote (SHA-256; JSON files without their wall-clock and path
fields, metrics.csv and its copy in the training state without the seconds column, checkpoint
manifests, the folder lock and the list of checksums skipped: they hold or hash the wall clock). The hashes cover the results, the learning curves and every
parameter of the checkpoints.

  fingerprint.py --apes BIN --toolchain STR --write FILE   records the hashes
  fingerprint.py --apes BIN --toolchain STR --check FILE   compares with FILE: exit 0 when every
      hash agrees, 1 naming each file that differs, 77 (ctest's skip) when FILE was made by
      another toolchain (compiler, Eigen, instruction set), whose bits are not comparable.
"""
import argparse
import hashlib
import json
import os
import shlex
import shutil
import subprocess
import sys
import tempfile
import time

WALL = {"train_seconds", "wall_seconds", "from", "out", "command"}

RUNS = [
    ("corridor-bc", ["bc", "--env", "corridor", "--preset", "smoke", "--seed", "0"], None),
    ("corridor-apes", ["transfer", "--env", "corridor", "--task", "sparse-2", "--method", "apes",
                       "--preset", "smoke", "--seed", "0"], "corridor-bc"),
    ("corridor-h1", ["transfer", "--env", "corridor", "--task", "sparse-2", "--method", "apes-h1",
                     "--preset", "smoke", "--seed", "0"], "corridor-bc"),
    ("corridor-kla", ["transfer", "--env", "corridor", "--task", "sparse-2", "--method",
                      "apes-h1-kl-a", "--preset", "smoke", "--seed", "0"], "corridor-bc"),
    ("stack-bc", ["bc", "--env", "stack", "--preset", "smoke", "--seed", "0",
                  "--set", "episodes=8", "--set", "warmup_episodes=4"], None),
    ("sac-pendulum", ["sac", "--env", "pendulum", "--steps", "600", "--seed", "0",
                      "--eval-every", "0", "--eval-episodes", "1"], None),
]


def strip(x):
    if isinstance(x, dict):
        return {k: strip(v) for k, v in x.items() if k not in WALL}
    if isinstance(x, list):
        return [strip(v) for v in x]
    return x


def normalised(path):
    data = open(path, "rb").read()
    name = os.path.basename(path)
    if name.endswith(".json"):
        return json.dumps(strip(json.loads(data)), sort_keys=True).encode()
    # metrics.csv, and the copy of its rows that a training state keeps (state/metrics_csv.gN.bin):
    # the 4th column is seconds.
    if name == "metrics.csv" or (name.startswith("metrics_csv.") and name.endswith(".bin")):
        rows = [r.split(",") for r in data.decode().splitlines()]
        return "\n".join(",".join(r[:3] + r[4:]) for r in rows).encode()
    return data


def hashes(folder):
    out = {}
    for root, _, files in os.walk(folder):
        for f in sorted(files):
            if f == "manifest.json" and os.path.basename(root) == "state":
                continue
            # The folder's lock and stage 1's list of its files' checksums are bookkeeping: the
            # lock holds a pid and a time, and the list only restates files hashed here.
            if f.endswith(".lock") or f == "checksums.json":
                continue
            p = os.path.join(root, f)
            out[os.path.relpath(p, folder)] = hashlib.sha256(normalised(p)).hexdigest()
    return dict(sorted(out.items()))


def has_stack(apes, wrap):
    r = subprocess.run(wrap + [apes, "transfer", "--help"], capture_output=True, text=True)
    return "stack: blocks-4" in r.stdout


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--apes", required=True, help="the apes command")
    ap.add_argument("--toolchain", required=True,
                    help="compiler, Eigen and instruction set of the build (CMake passes it)")
    ap.add_argument("--wrap", default="", help="a command to run apes under, e.g. 'qemu-x86_64 -cpu Haswell'")
    ap.add_argument("--threads", type=int, default=1, help="apes --threads N")
    ap.add_argument("--setenv", action="append", default=[], metavar="K=V",
                    help="an environment variable for the runs (e.g. GLIBC_TUNABLES=...)")
    ap.add_argument("--keep", help="run in this folder (new or empty) and keep it")
    g = ap.add_mutually_exclusive_group(required=True)
    g.add_argument("--write", metavar="FILE")
    g.add_argument("--check", metavar="FILE")
    a = ap.parse_args()

    wrap = shlex.split(a.wrap)
    if wrap and shutil.which(wrap[0]) is None:
        print(f"fingerprint: '{wrap[0]}' is not installed", file=sys.stderr)
        return 2
    expected = None
    if a.check:
        try:
            expected = json.load(open(a.check))
        except (OSError, ValueError) as e:
            print(f"fingerprint: cannot read {a.check}: {e}", file=sys.stderr)
            return 2
        if expected.get("toolchain") != a.toolchain:
            print(f"fingerprint: {a.check} was made by '{expected.get('toolchain')}', this build is "
                  f"'{a.toolchain}': bits of another toolchain are not comparable (skipped)")
            return 77
    env = dict(os.environ, OMP_NUM_THREADS=str(a.threads))
    for kv in a.setenv:
        k, _, v = kv.partition("=")
        env[k] = v
    if a.keep:
        os.makedirs(a.keep, exist_ok=True)
        if os.listdir(a.keep):
            print(f"fingerprint: --keep folder {a.keep} is not empty", file=sys.stderr)
            return 2
        work = a.keep
    else:
        work = tempfile.mkdtemp(prefix="apes-fingerprint-")
    stack = has_stack(a.apes, wrap)
    got = {}
    try:
        for name, args, source in RUNS:
            if name.startswith("stack") and not stack:
                continue
            out = os.path.join(work, name)
            cmd = wrap + [a.apes, "--threads", str(a.threads)] + args + ["--out", out]
            if source:
                cmd += ["--from", os.path.join(work, source)]
            t0 = time.time()
            r = subprocess.run(cmd, env=env, capture_output=True, text=True)
            if r.returncode != 0:
                print(f"fingerprint: {name} failed (exit {r.returncode}): {shlex.join(cmd)}\n"
                      f"{r.stderr.strip()[-2000:]}", file=sys.stderr)
                return 1
            got[name] = hashes(out)
            print(f"{name}: {len(got[name])} files, {time.time() - t0:.1f} s", flush=True)
    finally:
        if not a.keep:
            shutil.rmtree(work, ignore_errors=True)

    if a.write:
        cpu = next((l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo")
                    if l.startswith("model name")), "unknown")
        doc = {"toolchain": a.toolchain,
               "made_with": {"threads": a.threads, "wrap": a.wrap, "setenv": a.setenv,
                             "cpu": cpu, "date": time.strftime("%Y-%m-%d")},
               "runs": got}
        tmp = a.write + ".tmp"
        with open(tmp, "w") as f:
            json.dump(doc, f, indent=1, sort_keys=True)
            f.write("\n")
        os.replace(tmp, a.write)
        print(f"fingerprint: wrote {a.write} ({sum(len(v) for v in got.values())} files)")
        return 0
    differ = compared = 0
    for name, files in got.items():
        want = expected["runs"].get(name)
        if want is None:
            print(f"fingerprint: {name} is not in {a.check}")
            differ += 1
            continue
        for rel in sorted(set(files) | set(want)):
            compared += 1
            if files.get(rel) != want.get(rel):
                differ += 1
                what = "missing" if rel not in files else "extra" if rel not in want else "differs"
                print(f"fingerprint: {name}/{rel} {what}")
    for name in expected["runs"]:
        if name not in got and not (name.startswith("stack") and not stack):
            print(f"fingerprint: {name} was not run")
            differ += 1
    print(f"fingerprint: {compared} files compared, {differ} differ"
          + (f" (wrap '{a.wrap}')" if a.wrap else "") + f", threads {a.threads}"
          + (f", {' '.join(a.setenv)}" if a.setenv else ""))
    return 1 if differ else 0


if __name__ == "__main__":
    sys.exit(main())
