#!/usr/bin/env python3
"""Where Stack episodes stop: milestones and the fate of the first block not placed.

    for s in $(seq 0 39); do
      build/bin/apes render --env stack --policy RUNDIR --seed $s --width 16 --height 16 \\
          --out runs/episodes/seed-$s > /dev/null
    done
    python3 tools/stack_episodes.py runs/episodes/seed-*     # add --json for a machine-readable copy

Reads the trajectory.json that `apes render` writes (the expert's episode, or with --policy a
trained policy's) in each folder given, and prints:
  - how many episodes placed 0, 1, 2, ... blocks;
  - per block of the order, in how many episodes it was placed and at which step (median, max);
  - for each episode that did not finish, what became of the next block of the task's order
    (blocks-4: 0, 1, 2, 3; source-I-J: I, J) after the
    last placement, one of
      "lifted, not placed"    it rose above 6 cm (grasped and carried, then dropped or the time
                              limit came first),
      "pushed, not lifted"    it moved more than 1 cm on the table without rising,
      "not reached"           it stayed where it was: the gripper never closed on it,
    with the steps that were left after the last placement (the time limit minus its step) and
    the gripper's closest horizontal approach to the block in them; and, where the fingers held
    another block instead (closed on a block's width, within 2 cm of it), which one, for the
    most steps; and where the gripper stayed after the last placement (medians over the group's
    episodes of each episode's mean horizontal distance from the pad's axis and height, and of
    its share of steps with the fingers closed).
Needs only python3.
"""
import argparse
import json
import math
import os
import statistics
import sys

LIFTED_Z = 0.06  # a block's centre above this has left the table (its half extent is 2.5 cm)
MOVED = 0.01  # a block displaced more than this on the table was pushed
HELD_FINGER = (0.015, 0.035)  # each finger's opening (m) when it has closed on a 5 cm block
HELD_NEAR = 0.02  # the gripper within this of a block's centre, horizontally (m)
HELD_HEIGHT = 0.03  # and within this of it in height (m): the fingers close about its middle


def held(s):
    """The block the fingers hold at step s (closed on a block's width, over it), or None."""
    if not all(HELD_FINGER[0] < f < HELD_FINGER[1] for f in s["fingers"]):
        return None
    for i, b in enumerate(s["blocks"]):
        if math.dist(s["tcp"][:2], b[:2]) < HELD_NEAR and abs(s["tcp"][2] - b[2]) < HELD_HEIGHT:
            return i
    return None


def order(task):
    """The blocks a task stacks, bottom first: blocks-4 all four, source-I-J blocks I and J."""
    if task == "blocks-4":
        return [0, 1, 2, 3]
    parts = task.split("-")
    if len(parts) == 3 and parts[0] == "source":
        return [int(parts[1]), int(parts[2])]
    raise ValueError(f"unknown Stack task '{task}'")


def episode(path):
    with open(os.path.join(path, "trajectory.json")) as f:
        j = json.load(f)
    steps = j["steps"]
    if not steps:
        raise ValueError(f"{path}/trajectory.json has no steps")
    placed_at = {}
    for s in steps:
        for p in range(1, s["progress"] + 1):
            placed_at.setdefault(p, s["t"])
    out = {"folder": path, "placed": steps[-1]["progress"], "length": j["length"],
           "success": j["success"], "placed_at": placed_at}
    p = out["placed"]
    if j["success"] or p >= len(order(j["task"])):
        return out
    nxt = order(j["task"])[p]  # trajectory.json lists the blocks by index
    t0 = placed_at.get(p, 0)
    after = [s for s in steps if s["t"] >= t0]
    start = after[0]["blocks"][nxt]
    rose = any(s["blocks"][nxt][2] > LIFTED_Z for s in after)
    moved = any(math.dist(s["blocks"][nxt][:2], start[:2]) > MOVED for s in after)
    fate = "lifted, not placed" if rose else "pushed, not lifted" if moved else "not reached"
    later = [s for s in after if s["t"] > t0] or after[-1:]
    out["after_last"] = {
        "pad_distance": statistics.mean(math.dist(s["tcp"][:2], (0, 0)) for s in later),
        "height": statistics.mean(s["tcp"][2] for s in later),
        "closed": statistics.mean(sum(s["fingers"]) < 0.06 for s in later)}
    others = [held(s) for s in after]
    others = [i for i in others if i is not None and i != nxt]
    out.update({"next_block": nxt, "fate": fate, "steps_left": j["length"] - t0,
                "closest": min(math.dist(s["tcp"][:2], s["blocks"][nxt][:2]) for s in after),
                "held_instead": max(set(others), key=lambda i: (others.count(i), -i))
                if others else None})
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folders", nargs="+", help="folders holding trajectory.json (apes render --out)")
    ap.add_argument("--json", help="also write every episode's record to this file")
    a = ap.parse_args()
    try:
        eps = [episode(f) for f in a.folders]
    except (OSError, ValueError, KeyError) as e:
        sys.exit(f"stack_episodes: {e}")
    n = len(eps)
    most = max(len(e["placed_at"]) for e in eps)
    print(f"{n} episodes; blocks placed:",
          ", ".join(f"{k}: {sum(e['placed'] == k for e in eps)}" for k in range(most + 1)))
    for p in range(1, most + 1):
        t = [e["placed_at"][p] for e in eps if p in e["placed_at"]]
        print(f"  block {p} of the order placed in {len(t)} of {n}, at step median "
              f"{statistics.median(t):g}, max {max(t)}")
    rest = [e for e in eps if "fate" in e]
    for p in sorted({e["placed"] for e in rest}):
        group = [e for e in rest if e["placed"] == p]
        print(f"after {p} placed ({len(group)} episodes), block {p + 1} of the order:")
        for fate in ("lifted, not placed", "pushed, not lifted", "not reached"):
            g = [e for e in group if e["fate"] == fate]
            if g:
                print(f"  {fate:20s} {len(g):3d}   steps left median "
                      f"{statistics.median(e['steps_left'] for e in g):g}, closest approach "
                      f"median {100 * statistics.median(e['closest'] for e in g):.1f} cm")
        gone = [e["after_last"] for e in group]
        print(f"  the gripper after the last placement, median of the episodes' means: "
              f"{100 * statistics.median(x['pad_distance'] for x in gone):.1f} cm from the "
              f"pad's axis, {100 * statistics.median(x['height'] for x in gone):.1f} cm up, "
              f"fingers closed in {statistics.median(x['closed'] for x in gone):.2f} of the steps")
        wrong = [e["held_instead"] for e in group if e["held_instead"] is not None]
        if wrong:
            print(f"  held another block instead in {len(wrong)}: " + ", ".join(
                f"block {i} in {wrong.count(i)}" for i in sorted(set(wrong))))
    if a.json:
        with open(a.json, "w") as f:
            json.dump(eps, f, indent=1)


if __name__ == "__main__":
    main()
