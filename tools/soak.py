#!/usr/bin/env python3
"""Runs a command for a while and samples its resident memory (issue 9, section 7).

    tools/soak.py --minutes 32 --every 30 --warmup 5 --csv soak.csv -- apes transfer ...

Samples VmRSS from /proc/PID/status every --every seconds; after --minutes the command is
stopped (SIGTERM) unless it ended first. Prints the samples, then the growth of the resident
memory from the end of the warm-up (--warmup minutes) to the end:
growth = (last - first after warm-up) / first after warm-up, and the maximum after warm-up.
Exit code 0 when the growth is at most --limit (default 5%), 1 otherwise, 2 on bad use.
"""
import argparse
import csv
import signal
import subprocess
import sys
import time


def rss_kib(pid):
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1])
    except FileNotFoundError:
        return None
    return None


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=30.0)
    ap.add_argument("--every", type=float, default=30.0)
    ap.add_argument("--warmup", type=float, default=5.0)
    ap.add_argument("--limit", type=float, default=0.05)
    ap.add_argument("--csv")
    ap.add_argument("--log", help="file for the command's output (default: discard)")
    ap.add_argument("cmd", nargs=argparse.REMAINDER)
    a = ap.parse_args()
    cmd = a.cmd[1:] if a.cmd and a.cmd[0] == "--" else a.cmd
    if not cmd:
        ap.error("give the command after --")
    if a.warmup >= a.minutes:
        ap.error("--warmup must be shorter than --minutes")
    out = open(a.log, "w") if a.log else subprocess.DEVNULL
    p = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT)
    start = time.monotonic()
    samples = []
    while True:
        t = time.monotonic() - start
        r = rss_kib(p.pid)
        if p.poll() is not None or r is None:
            break
        samples.append((t, r))
        print(f"{t / 60:7.2f} min  RSS {r / 1024:8.1f} MiB", flush=True)
        if t >= a.minutes * 60:
            p.send_signal(signal.SIGTERM)
            p.wait()
            break
        time.sleep(a.every)
    ended = p.returncode
    if a.csv:
        with open(a.csv, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["seconds", "rss_kib"])
            w.writerows((round(t, 1), r) for t, r in samples)
    after = [r for t, r in samples if t >= a.warmup * 60]
    if len(after) < 2:
        print("soak: too few samples after the warm-up (the command ended at "
              f"{samples[-1][0] / 60 if samples else 0:.1f} min with code {ended})")
        return 1
    growth = (after[-1] - after[0]) / after[0]
    peak = (max(after) - after[0]) / after[0]
    span = samples[-1][0] / 60
    print(f"soak: {span:.1f} min, {len(samples)} samples; after the {a.warmup:g}-minute warm-up "
          f"RSS {after[0] / 1024:.1f} -> {after[-1] / 1024:.1f} MiB (growth {100 * growth:+.2f}%, "
          f"peak {100 * peak:+.2f}%); limit {100 * a.limit:g}%")
    return 0 if growth <= a.limit and span >= a.minutes * 0.99 else 1


if __name__ == "__main__":
    sys.exit(main())
