#!/usr/bin/env python3
"""The paper's protocol for the attention mask (appendix D.3), step 2: picks alpha_m and the
stage-1 seed from a finished alpha_m sweep and writes the stage-2 sweep spec that transfers every
stage-2 seed from that one stage-1 run.

    python3 tools/paper_protocol.py SWEEP_DIR --spec sweeps/alpha-m-corridor.json \\
        --stage2 sweeps/table2-corridor.json --out SPEC.json

The paper: "we performed a sweep over three orders of magnitude (1, 0.1, 0.01) [...] We chose
the hyper-parameter with lowest D_KL(pi^H || pi^H_0), H(m) combination. Four seeds were ran [...]
and used the best performing seed to bootstrap off for transfer."

Step 1 is `apes sweep` of a spec whose stage-1-only groups are tagged (`stage1_tag`, with their
`stage1_set`, e.g. alpha_m=1 as tag "alpha-1"); its runs are SWEEP_DIR/bc/<env>@<tag>/seed-S. The
rules (docs/fidelity.md, section 5, declared before any run):
  alpha_m  the tag whose APES mean KL and mean H(m) over the seeds are both the lowest; when no
           tag is lowest on both, the lowest sum of its two ranks (1 = lowest), ties by the lower
           mean KL;
  seed     within that tag, the seed of the lowest APES KL (ties: the lower seed).
Every tag needs the same seeds, all finished, or the tool stops naming what is missing.

The stage-2 spec written is --stage2's (a sweep spec of our protocol: each seed its own stage-1
run) with each group given the chosen `stage1_tag`, its `stage1_set` and `from_seed`, and the tag
"paper-protocol" added to the group's own (so both protocols' runs can share one folder), named
<its name>-paper-protocol. Prints the table the choice was made from. Exit status 0, or 2 with a
message naming the problem.
"""
import argparse
import glob
import json
import os
import re
import sys


def fail(text):
    print(f"paper_protocol: {text}", file=sys.stderr)
    sys.exit(2)


def read_json(path):
    try:
        with open(path) as f:
            return json.load(f)
    except (OSError, json.JSONDecodeError) as e:
        fail(f"{path}: {e}")


def ranks(values):
    """1 for the lowest value; equal values share the lower rank."""
    order = sorted(values)
    return [order.index(v) + 1 for v in values]


def choose(table):
    """table: {tag: {seed: (kl, h)}} -> (tag, seed, rows); rows: (tag, mean kl, mean h, rank sum)."""
    tags = sorted(table)
    kl = [sum(v[0] for v in table[t].values()) / len(table[t]) for t in tags]
    h = [sum(v[1] for v in table[t].values()) / len(table[t]) for t in tags]
    rk, rh = ranks(kl), ranks(h)
    rows = [(t, kl[i], h[i], rk[i] + rh[i]) for i, t in enumerate(tags)]
    both = [i for i in range(len(tags)) if rk[i] == 1 and rh[i] == 1]
    best = both[0] if both else min(range(len(tags)), key=lambda i: (rk[i] + rh[i], kl[i]))
    tag = tags[best]
    seed = min(table[tag], key=lambda s: (table[tag][s][0], s))
    return tag, seed, rows


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("sweep_dir", help="the finished alpha_m sweep's --out folder")
    ap.add_argument("--spec", required=True, help="the alpha_m sweep's spec")
    ap.add_argument("--stage2", required=True, help="the stage-2 sweep spec of our protocol")
    ap.add_argument("--out", required=True, help="the stage-2 spec to write")
    ap.add_argument("--prior", default="apes", help="the prior whose KL and H(m) decide (apes)")
    a = ap.parse_args()

    spec = read_json(a.spec)
    stage2 = read_json(a.stage2)
    if not isinstance(stage2, dict) or not stage2.get("groups"):
        fail(f"{a.stage2}: no groups (the stage-2 sweep to write)")
    tagged = [g for g in spec.get("groups", []) if g.get("stage1_tag") and not g.get("methods")]
    if len(tagged) < 2:
        fail(f"{a.spec}: needs at least two stage-1-only groups with a stage1_tag to choose from")
    envs = {g.get("env", "corridor") for g in tagged}
    if len(envs) != 1:
        fail(f"{a.spec}: the tagged stage-1 groups name several environments: {sorted(envs)}")
    env = envs.pop()
    seeds = sorted(set(tagged[0].get("seeds") or spec.get("seeds", [0])))
    table = {}
    for g in tagged:
        tag = g["stage1_tag"]
        if sorted(set(g.get("seeds") or spec.get("seeds", [0]))) != seeds:
            fail(f"tag {tag}: its seeds differ from tag {tagged[0]['stage1_tag']}'s")
        table[tag] = {}
        for s in seeds:
            path = os.path.join(a.sweep_dir, "bc", f"{env}@{tag}", f"seed-{s}", "result.json")
            if not os.path.isfile(path):
                fail(f"{path} is missing: stage-1 run {env}@{tag} seed {s} has not finished")
            r = read_json(path)
            p = r.get("priors", {}).get(a.prior)
            if p is None:
                fail(f"{path}: no prior '{a.prior}'")
            table[tag][s] = (p["kl"], p["mask_entropy_log10"])
    tag, seed, rows = choose(table)
    group = next(g for g in tagged if g["stage1_tag"] == tag)

    print(f"alpha_m sweep on {env}, prior {a.prior}, seeds {seeds} ({a.sweep_dir}):")
    print("| stage-1 tag | settings | mean KL | mean H(m) log10 | rank sum |")
    print("|---|---|---:|---:|---:|")
    for t, kl, h, r in rows:
        sets = next(g.get("stage1_set", []) for g in tagged if g["stage1_tag"] == t)
        print(f"| {t}{' (chosen)' if t == tag else ''} | {', '.join(sets)} | {kl:.4f} | {h:.3f} "
              f"| {r} |")
    print(f"seeds of {tag}: " + ", ".join(
        f"{s}: KL {table[tag][s][0]:.4f}{' (chosen)' if s == seed else ''}" for s in seeds))

    out = {k: v for k, v in stage2.items() if k != "groups"}
    out["name"] = stage2.get("name", "sweep") + "-paper-protocol"
    for key in ("preset", "stage1_set"):
        if key in spec:
            out[key] = spec[key]
    out["description"] = (stage2.get("description", "") + f" The paper's protocol, chosen by "
                          f"tools/paper_protocol.py from {a.sweep_dir}: stage-1 tag {tag}, every "
                          f"stage-2 seed from stage-1 seed {seed}.").strip()
    out["groups"] = []
    for g in stage2["groups"]:
        if g.get("env", "corridor") != env or not g.get("methods"):
            continue
        g = dict(g)
        g["tag"] = (g["tag"] + "-" if g.get("tag") else "") + "paper-protocol"
        g.update({"stage1_tag": tag, "stage1_set": group.get("stage1_set", []), "from_seed": seed})
        out["groups"].append(g)
    if not out["groups"]:
        fail(f"{a.stage2}: no group with methods on {env}")
    tmp = a.out + ".tmp"
    with open(tmp, "w") as f:
        json.dump(out, f, indent=2)
        f.write("\n")
    os.replace(tmp, a.out)
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
