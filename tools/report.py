#!/usr/bin/env python3
"""The paper's Tables 2, 3, 4 and 5 from sweep folders, beside the paper's numbers, with the
trends checked, and the learning curves, attention maps and Figure 4 as PNGs.

    /usr/bin/python3 tools/report.py DIR [DIR ...] --out REPORT.md [--plots PLOTDIR]
                                     [--title TEXT]

Each DIR is an `apes sweep --out` folder or a copy of its result files (tools/collect.py): every
result.json below it counts, stage 1 (bc/<env>/seed-S/) and stage 2
(<env>/<task>/<method>[@tag][+pretrained]/seed-S/). A run found in two DIRs counts once (the first).
Every cell is the mean +- std over seeds of each seed's 100-episode mean return (n = seeds), then
the paper's mean +- std over 7 seeds and the difference; "Returns per seed" lists each run's
return_mean seed by seed (a dash for a seed without a finished run), and "First reward in
training" the env steps by which each run's training first earned a reward (its metrics.csv).
Table 5 is the gain of starting pi^H from stage 1's pi^H: mean(+pretrained) - mean(default) per
method and task. Needs python3-matplotlib for --plots (Debian's: run with /usr/bin/python3).
"""
import argparse
import csv
import glob
import json
import math
import os
import re
import shlex
import sys

# The paper's numbers: mean, std over 7 seeds (Tables 2, 3, 5), and Table 4's max/min scores.
PAPER_T2 = {
    "apes": {"sparse-2": (0.92, 0.04), "semi-sparse-4": (7.03, 0.06), "blocks-4": (3.36, 0.12)},
    "apes-h20": {"sparse-2": (0.15, 0.07), "semi-sparse-4": (3.79, 0.14), "blocks-4": (1.10, 0.31)},
    "apes-h10": {"sparse-2": (0.25, 0.07), "semi-sparse-4": (4.12, 0.41), "blocks-4": (1.25, 0.19)},
    "apes-h1": {"sparse-2": (0.80, 0.02), "semi-sparse-4": (6.33, 0.13), "blocks-4": (3.13, 0.09)},
    "apes-s": {"sparse-2": (0.00, 0.00), "semi-sparse-4": (2.96, 0.32), "blocks-4": (2.05, 0.11)},
    "apes-no-prior": {"sparse-2": (0.00, 0.00), "semi-sparse-4": (2.30, 0.11),
                      "blocks-4": (0.00, 0.00)},
    "hier-rec-sac": {"sparse-2": (0.00, 0.00), "semi-sparse-4": (0.07, 0.02),
                     "blocks-4": (0.01, 0.00)},
    "rec-sac": {"sparse-2": (0.00, 0.00), "semi-sparse-4": (0.08, 0.01), "blocks-4": (0.01, 0.00)},
    "apes-h1-kl-a": {"sparse-2": (0.75, 0.07), "semi-sparse-4": (5.65, 0.13)},
    "apes-h1-flat": {"sparse-2": (0.06, 0.03), "semi-sparse-4": (4.42, 0.41)},
}
PAPER_T4 = {  # prior: {env: (H(m) log10, KL(pi^H || pi^H_0))}
    "apes": {"corridor": (0.26, 0.16), "stack": (1.20, 0.49)},
    "apes-h20": {"corridor": (2.08, 0.11), "stack": (2.26, 0.47)},
    "apes-h10": {"corridor": (1.78, 0.12), "stack": (1.96, 0.49)},
    "apes-h1": {"corridor": (0.78, 0.22), "stack": (0.95, 0.65)},
    "apes-s": {"corridor": (0.70, 0.81), "stack": (0.70, 0.75)},
}
PAPER_T5 = {  # additional return from a pretrained pi^H
    "apes-h20": {"sparse-2": (0.28, 0.03), "semi-sparse-4": (0.12, 0.22), "blocks-4": (0.84, 0.06)},
    "apes-h10": {"sparse-2": (0.24, 0.07), "semi-sparse-4": (0.62, 0.30), "blocks-4": (1.20, 0.31)},
    "apes-h1": {"sparse-2": (0.13, 0.02), "semi-sparse-4": (0.34, 0.32), "blocks-4": (0.22, 0.24)},
    "apes-s": {"sparse-2": (0.00, 0.00), "semi-sparse-4": (0.48, 0.21), "blocks-4": (0.00, 0.17)},
    "apes-no-prior": {"sparse-2": (0.00, 0.00), "semi-sparse-4": (0.09, 0.08),
                      "blocks-4": (0.49, 0.26)},
    "hier-rec-sac": {"sparse-2": (0.00, 0.00), "semi-sparse-4": (0.02, 0.03),
                     "blocks-4": (0.00, 0.01)},
    "rec-sac": {"sparse-2": (0.00, 0.00), "semi-sparse-4": (0.27, 0.13), "blocks-4": (0.19, 0.05)},
}
TASKS = [("corridor", "sparse-2"), ("corridor", "semi-sparse-4"), ("stack", "blocks-4")]
TABLE2 = ["apes", "apes-h20", "apes-h10", "apes-h1", "apes-s", "apes-no-prior", "hier-rec-sac",
          "rec-sac"]
TABLE3 = ["apes-h1", "apes-h1-kl-a", "apes-h1-flat"]
TABLE4 = ["apes", "apes-h20", "apes-h10", "apes-h1", "apes-s"]
TABLE5 = ["apes-h20", "apes-h10", "apes-h1", "apes-s", "apes-no-prior", "hier-rec-sac", "rec-sac"]
NAMES = {"apes": "APES", "apes-h20": "APES-H20", "apes-h10": "APES-H10", "apes-h1": "APES-H1",
         "apes-s": "APES-S", "apes-no-prior": "APES-no_prior", "hier-rec-sac": "Hier-RecSAC",
         "rec-sac": "RecSAC", "apes-h1-kl-a": "APES-H1-KL-a", "apes-h1-flat": "APES-H1-flat"}


def variant_of(path, r):
    """The run's variant: its folder name (method[@tag][+pretrained]) when it has one."""
    parts = os.path.normpath(path).split(os.sep)
    folder = parts[-3] if parts[-1] == "result.json" else parts[-2]
    if folder.startswith(r["method"]):
        return folder
    return r["method"] + ("+pretrained" if r.get("pretrained_high_level") else "")


def split_variant(v):
    """method[@tag][+pretrained] -> (method[+pretrained], tag or "")."""
    pre = "+pretrained" if v.endswith("+pretrained") else ""
    method, _, tag = v[:len(v) - len(pre)].partition("@")
    return method + pre, tag


def select_tag(stage2, tag):
    """Only the stage-2 runs of one tag (folders method@TAG[+pretrained]), keyed by their plain
    method name so that the tables and trends judge them as the methods' runs; tag "" keeps the
    untagged runs. A comma-separated list ("noflags,literal") is an order of preference: each
    method and task takes its runs from the first tag that has any (never a mix of tags)."""
    out = {}
    for t_wanted in reversed(tag.split(",")):  # the first tag is written last, so it wins
        for (env, task, v), seeds in stage2.items():
            plain, t = split_variant(v)
            if t == t_wanted:
                out[(env, task, plain)] = seeds
    return out


def select_stage1_tag(stage1, tag):
    """The stage-1 runs of tag TAG (bc/<env>@TAG/seed-S) as each env's stage 1, for Table 4 and the
    attention tables; the untagged ones are left out."""
    return {key.split("@", 1)[0]: runs for key, runs in stage1.items()
            if "@" in key and key.split("@", 1)[1] == tag}


def tags_of(stage2):
    """The tags of the stage-2 runs (folders method@TAG[+pretrained]), in order."""
    return sorted({split_variant(v)[1] for _, _, v in stage2} - {""})


def load(dirs):
    """stage1: {env: {seed: result}}, stage2: {(env, task, variant): {seed: result}}, and the
    presets of every run read (repeats included, so runs of another preset are never mistaken
    for repeats and dropped unseen)."""
    stage1, stage2, sources, presets = {}, {}, {}, set()
    for d in dirs:
        files = sorted(glob.glob(os.path.join(d, "**", "*.json"), recursive=True))
        for f in files:
            base = os.path.basename(f)
            if base.startswith(("sweep-", "spec-")) or base in ("config.json", "run.json",
                                                                  "attention.json", "manifest.json"):
                continue
            try:
                with open(f) as fh:
                    r = json.load(fh)
            except (OSError, json.JSONDecodeError) as e:
                print(f"report: skipping {f}: {e}", file=sys.stderr)
                continue
            if not isinstance(r, dict) or "seed" not in r:
                continue
            if "priors" in r:
                # A tagged stage-1 run (bc/<env>@<tag>/seed-S, sweep_spec.hpp's stage1_tag) is
                # keyed "<env>@<tag>": only untagged runs fill Table 4's env columns.
                tagged = re.search(r"(?:^|/)bc/[^/@]+@([^/]+)/seed-[0-9]+/result\.json$",
                                   f.replace(os.sep, "/"))
                key = r.get("env", "corridor") + ("@" + tagged.group(1) if tagged else "")
                table = stage1
                r["_attention"] = os.path.join(os.path.dirname(f), "attention.json")
            elif "method" in r and "task" in r:
                key, table = (r.get("env", "corridor"), r["task"], variant_of(f, r)), stage2
                r["_metrics"] = os.path.join(os.path.dirname(f), "metrics.csv")
            else:
                continue
            presets.add(r.get("preset", "?"))
            seeds = table.setdefault(key, {})
            if r["seed"] in seeds:
                print(f"report: {f} repeats {key} seed {r['seed']} of {sources[(key, r['seed'])]};"
                      " the first counts", file=sys.stderr)
                continue
            seeds[r["seed"]] = r
            sources[(key, r["seed"])] = f
    return stage1, stage2, sorted(presets)


def stats(values):
    if not values:
        return None
    m = sum(values) / len(values)
    return m, math.sqrt(sum((v - m) ** 2 for v in values) / len(values)), len(values)


def returns(stage2, env, task, variant):
    return [r["return_mean"] for _, r in sorted(stage2.get((env, task, variant), {}).items())]


def cell(s, digits=2):
    return "—" if s is None else f"{s[0]:.{digits}f} ± {s[1]:.{digits}f} ({s[2]})"


def diff(s, paper):
    return "" if s is None or paper is None else f"{s[0] - paper[0]:+.2f}"


def tasks_present(stage2):
    return [(e, t) for e, t in TASKS if any(k[0] == e and k[1] == t for k in stage2)]


def return_table(stage2, methods, paper, tasks, variant=lambda m: m):
    head = "| method | " + " | ".join(f"{t}: ours | paper | diff" for _, t in tasks) + " |"
    rows = [head, "|---|" + "---:|---:|---:|" * len(tasks)]
    for m in methods:
        cells = []
        for env, task in tasks:
            s = stats(returns(stage2, env, task, variant(m)))
            p = paper.get(m, {}).get(task)
            cells += [cell(s), "—" if p is None else f"{p[0]:.2f} ± {p[1]:.2f}", diff(s, p)]
        rows.append(f"| {NAMES.get(m, m)} | " + " | ".join(cells) + " |")
    return rows


def seeds_of(stage2, tasks):
    """Every seed with a finished stage-2 run on one of `tasks`, in order."""
    return sorted({seed for (e, t, _), runs in stage2.items() if (e, t) in tasks for seed in runs})


def per_seed(runs, seeds, text):
    """One cell: text(run) for each seed's run, seed by seed, a dash where a seed has none."""
    return " / ".join(text(runs[x]) if x in runs else "–" for x in seeds)


def seed_table(stage2, methods, paper, tasks):
    """Each run's return, seed by seed (a dash for a seed without a finished run)."""
    seeds = seeds_of(stage2, tasks)
    span = f"seeds {', '.join(str(x) for x in seeds)}"
    head = "| method | " + " | ".join(f"{t}, {span} | paper" for _, t in tasks) + " |"
    rows = [head, "|---|" + "---|---:|" * len(tasks)]
    for m in methods:
        cells = []
        for env, task in tasks:
            cells.append(per_seed(stage2.get((env, task, m), {}), seeds,
                                  lambda r: f"{r['return_mean']:.2f}"))
            p = paper.get(m, {}).get(task)
            cells.append("—" if p is None else f"{p[0]:.2f}")
        rows.append(f"| {NAMES.get(m, m)} | " + " | ".join(cells) + " |")
    return rows


def first_reward(path):
    """The env steps of the first row of a stage-2 run's metrics.csv whose train_return (the mean
    return of its last, up to 20, training episodes) is above 0: when a training episode was first
    rewarded, to within one row. "never" if no row is; None without a readable metrics.csv. A row
    cut short (a run stopped while writing) ends the reading."""
    try:
        with open(path, newline="") as f:
            rows = list(csv.reader(f))
    except OSError:
        return None
    if not rows or "env_steps" not in rows[0] or "train_return" not in rows[0]:
        print(f"report: {path}: no env_steps and train_return columns; left out", file=sys.stderr)
        return None
    steps, ret = rows[0].index("env_steps"), rows[0].index("train_return")
    for row in rows[1:]:
        try:
            if float(row[ret]) > 0:
                return int(float(row[steps]))
        except (IndexError, ValueError):
            break
    return "never"


def first_reward_table(stage2, methods, tasks):
    """Per method and task, each seed's first_reward (a dash without a run, "?" without a
    metrics.csv)."""
    def text(run):
        v = first_reward(run["_metrics"])
        return "?" if v is None else f"{v:,}" if isinstance(v, int) else v

    seeds = seeds_of(stage2, tasks)
    span = f"seeds {', '.join(str(x) for x in seeds)}"
    rows = ["| method | " + " | ".join(f"{t}, {span}" for _, t in tasks) + " |",
            "|---|" + "---|" * len(tasks)]
    for m in methods:
        cells = [per_seed(stage2.get((env, task, m), {}), seeds, text) for env, task in tasks]
        rows.append(f"| {NAMES.get(m, m)} | " + " | ".join(cells) + " |")
    return rows


def mean_of(stage2, env, task, m):
    s = stats(returns(stage2, env, task, m))
    return None if s is None else s[0]


def check(text, ok):
    if ok is None:
        return f"- not measured: {text}"
    return f"- {'**holds**' if ok else '**does not hold**'}: {text}"


def trend(text, m, keys, ok, name=lambda k: NAMES[k], n=None):
    """A trend line: ok(m) when every key has a value in m (with those values in brackets),
    "not measured" otherwise. n gives each key's number of seeds; when they differ, each value
    says over how many seeds it is a mean."""
    have = all(m.get(k) is not None for k in keys)
    counts = {n[k] for k in keys} if n and have else set()

    def value(k):
        over = f" over {n[k]} seed{'s' if n[k] != 1 else ''}" if len(counts) > 1 else ""
        return f"{name(k)} {m[k]:.2f}{over}"
    detail = " (" + ", ".join(value(k) for k in keys) + ")" if have else ""
    return check(text + detail, ok(m) if have else None)


def stack_trends(stage2):
    """Issue 6's reading of the paper's Stack column of Table 2 (blocks-4)."""
    t = "blocks-4"
    m = {k: mean_of(stage2, "stack", t, k) for k in TABLE2}
    n = {k: len(returns(stage2, "stack", t, k)) for k in TABLE2}

    def line(text, keys, ok):
        return trend(text, m, keys, ok, n=n)

    abl = ["apes-h20", "apes-h10", "apes-h1", "apes-s", "apes-no-prior"]
    present = [k for k in abl if m[k] is not None]  # H10 is not among issue 6's methods
    return [
        line("APES ≥ every ablation run on blocks-4 (paper: APES 3.36 > H1 3.13 > S 2.05 > "
             "H10 1.25 > H20 1.10 > no_prior 0.00)", ["apes"] + present,
             lambda m: all(m["apes"] >= m[k] for k in present)),
        line("APES-H1 and APES-S above APES-H20 on blocks-4 (less information transfers "
             "better: paper 3.13, 2.05 vs 1.10)", ["apes-h1", "apes-s", "apes-h20"],
             lambda m: min(m["apes-h1"], m["apes-s"]) > m["apes-h20"]),
        line("APES-H1 above APES-S on blocks-4 (paper 3.13 vs 2.05)", ["apes-h1", "apes-s"],
             lambda m: m["apes-h1"] > m["apes-s"]),
        line("APES-no_prior and RecSAC near 0 (< 0.1) on blocks-4 (paper 0.00, 0.01)",
             ["apes-no-prior", "rec-sac"],
             lambda m: m["apes-no-prior"] < 0.1 and m["rec-sac"] < 0.1),
    ]


def corridor_trends(stage2):
    """Issue 5's trends on CorridorMaze (Tables 2 and 3)."""
    out = []
    c = "corridor"
    m = {(t, k): mean_of(stage2, c, t, k) for t in ("sparse-2", "semi-sparse-4")
         for k in TABLE2 + TABLE3}
    n = {key: len(returns(stage2, c, *key)) for key in m}

    def line(text, keys, ok):
        return trend(text, m, keys, ok, name=lambda k: NAMES[k[1]], n=n)

    for t, target in (("sparse-2", 0.85), ("semi-sparse-4", 6.5)):
        k = (t, "apes")
        have = m[k] is not None
        out.append(check(f"APES ≥ {target} on {t} (issue 5's target; paper "
                         f"{PAPER_T2['apes'][t][0]:.2f})" + (f": {m[k]:.2f}" if have else ""),
                         m[k] >= target if have else None))
    for t in ("sparse-2", "semi-sparse-4"):
        abl = ["apes-h20", "apes-h10", "apes-h1", "apes-s", "apes-no-prior"]
        out.append(line(f"APES ≥ every ablation on {t}", [(t, k) for k in ["apes"] + abl],
                        lambda m, t=t: all(m[(t, "apes")] >= m[(t, k)] for k in abl)))
    t = "sparse-2"
    keys = [(t, k) for k in ("apes-h1", "apes-h10", "apes-h20", "apes-s")]
    out.append(line("APES-H1 above APES-H10, APES-H20 and APES-S on sparse-2", keys,
                    lambda m: all(m[keys[0]] > m[k] for k in keys[1:])))
    keys2 = [(t, k) for k in ("apes-no-prior", "hier-rec-sac", "rec-sac")]
    out.append(line("APES-no_prior, Hier-RecSAC and RecSAC near 0 (< 0.1) on sparse-2", keys2,
                    lambda m: all(m[k] < 0.1 for k in keys2)))
    t = "semi-sparse-4"
    keys3 = [(t, k) for k in ("apes-h1-flat", "apes-h1-kl-a", "apes-h1")]
    out.append(line("APES-H1-flat < APES-H1-KL-a ≤ APES-H1 on semi-sparse-4 (Table 3)", keys3,
                    lambda m: m[keys3[0]] < m[keys3[1]] <= m[keys3[2]]))
    return out


def trends(stage2, stage1):
    corridor = any(k[0] == "corridor" for k in stage2) or "corridor" in stage1
    out = corridor_trends(stage2) if corridor else []
    for env in ("corridor", "stack"):
        kl = {p: stats(prior_values(stage1, env, p, "kl")) for p in TABLE4}
        h = {p: stats(prior_values(stage1, env, p, "mask_entropy_log10")) for p in TABLE4}
        if all(kl[p] is None for p in TABLE4):
            continue
        order = ["apes-s", "apes-h1", "apes-h10", "apes-h20"]
        ok = all(kl[a][0] >= kl[b][0] for a, b in zip(order, order[1:])) \
            if all(kl[p] for p in order) else None
        out.append(check(f"{env}, Table 4: the distillation loss falls as the prior sees more "
                         "(S ≥ H1 ≥ H10 ≥ H20)" + (" (" + ", ".join(
                             f"{NAMES[p]} {kl[p][0]:.2f}" for p in order) + ")" if ok is not None
                             else ""), ok))
        if h["apes"] and h["apes-h1"] and kl["apes"] and kl["apes-h1"]:
            # The paper's relation in this env: APES below H1's distillation loss, and its mask
            # entropy below H1's on CorridorMaze (0.26 vs 0.78) but above on Stack (1.20 vs 0.95).
            (ph, pk), (qh, qk) = PAPER_T4["apes"][env], PAPER_T4["apes-h1"][env]
            rel = "less" if ph < qh else "more"
            out.append(check(
                f"{env}, Table 4: APES attends to {rel} than APES-H1 (H(m) {h['apes'][0]:.2f} vs "
                f"{h['apes-h1'][0]:.2f}; paper {ph:.2f} vs {qh:.2f}) at a lower distillation loss "
                f"({kl['apes'][0]:.2f} vs {kl['apes-h1'][0]:.2f}; paper {pk:.2f} vs {qk:.2f})",
                (h["apes"][0] < h["apes-h1"][0]) == (ph < qh) and kl["apes"][0] < kl["apes-h1"][0]))
        shares = [x for x in (attention_shares(r) for _, r in sorted(stage1.get(env, {}).items()))
                  if x]
        if shares:
            act = sum(x.get("action", 0.0) for x in shares) / len(shares)
            out.append(check(
                f"{env}, the attention figure: APES's mask attends primarily to actions (mask "
                f"probability on actions {100 * act:.1f}%, mean of {len(shares)} seeds; over half "
                "needed)",
                act > 0.5))
    if any(k[0] == "stack" for k in stage2):
        out += stack_trends(stage2)
    if not corridor:
        return out
    g = {k: gain(stage2, "corridor", "sparse-2", k) for k in ("apes-h20", "apes-h1", "apes-s")}
    out.append(check(
        "Table 5 on sparse-2: a prior that sees more gains more from a pretrained pi^H "
        "(H20 ≥ H1 ≥ S)" + (" (" + ", ".join(f"{NAMES[k]} {g[k][0]:+.2f}" for k in g) + ")"
                           if all(g.values()) else ""),
        g["apes-h20"][0] >= g["apes-h1"][0] >= g["apes-s"][0] if all(g.values()) else None))
    return out


def prior_values(stage1, env, prior, key):
    return [r["priors"][prior][key] for _, r in sorted(stage1.get(env, {}).items())
            if prior in r.get("priors", {})]


def gain(stage2, env, task, m):
    """Mean and std of (pretrained - default) over the seeds that have both, and n."""
    a = stage2.get((env, task, m + "+pretrained"), {})
    b = stage2.get((env, task, m), {})
    d = [a[s]["return_mean"] - b[s]["return_mean"] for s in sorted(a) if s in b]
    return stats(d)


def table4(stage1):
    envs = [e for e in ("corridor", "stack") if e in stage1]
    head = "| prior | " + " | ".join(f"{e}: H(m) ours | paper | KL ours | paper" for e in envs) + " |"
    rows = [head, "|---|" + "---:|---:|---:|---:|" * len(envs)]
    for p in TABLE4:
        cells = []
        for e in envs:
            h = stats(prior_values(stage1, e, p, "mask_entropy_log10"))
            kl = stats(prior_values(stage1, e, p, "kl"))
            ph, pk = PAPER_T4[p][e]
            cells += [cell(h), f"{ph:.2f}", cell(kl), f"{pk:.2f}"]
        rows.append(f"| {NAMES[p]} | " + " | ".join(cells) + " |")
    return rows, envs


def attention_shares(r):
    """APES's mask probability by input kind and on a_{t-1}: result.json's "attention" (written
    since issue 29), else the run's attention.json; None when neither is there."""
    att = r.get("attention")
    if att:
        kinds = dict(att["probability_by_kind"])
        lags = att["probability_by_lag"].get("action", [])
        kinds["a_{t-1}"] = lags[1] if len(lags) > 1 else 0.0
        return kinds
    try:
        with open(r.get("_attention", "")) as fh:
            dims = json.load(fh)["dims"]
    except (OSError, ValueError, KeyError):
        return None
    kinds = {}
    for d in dims:
        kinds[d["kind"]] = kinds.get(d["kind"], 0.0) + d["probability"]
    kinds["a_{t-1}"] = sum(d["probability"] for d in dims if d["kind"] == "action" and d["lag"] == 1)
    return kinds


def attention_table(stage1):
    """What APES attends to: its mask's probability (softmax(l)) by input kind, in %."""
    kinds = ["action", "a_{t-1}", "observation", "valid", "task"]
    rows = ["| env | seeds | " + " | ".join(kinds) + " |", "|---|---:|" + "---:|" * len(kinds)]
    for env in ("corridor", "stack"):
        shares = [x for x in (attention_shares(r) for _, r in sorted(stage1.get(env, {}).items()))
                  if x]
        if not shares:
            continue
        cells = [cell(stats([100 * x.get(k, 0.0) for x in shares]), 1) for k in kinds]
        rows.append(f"| {env} | {len(shares)} | " + " | ".join(cells) + " |")
    return rows if len(rows) > 2 else []


def table5(stage2, tasks):
    head = "| method | " + " | ".join(f"{t}: gain ours | paper | diff" for _, t in tasks) + " |"
    rows = [head, "|---|" + "---:|---:|---:|" * len(tasks)]
    for m in TABLE5:
        cells = []
        for env, task in tasks:
            s = gain(stage2, env, task, m)
            p = PAPER_T5[m].get(task)
            cells += [cell(s), f"{p[0]:.2f} ± {p[1]:.2f}", diff(s, p)]
        rows.append(f"| {NAMES[m]} | " + " | ".join(cells) + " |")
    return rows


def cost_table(stage1, stage2):
    rows = ["| run | seeds | env steps (or updates) | wall s per run (mean) |", "|---|---:|---:|---:|"]
    for env, runs in sorted(stage1.items()):
        w = [r["train_seconds"] for r in runs.values()]
        u = sorted({r["updates"] for r in runs.values()})
        rows.append(f"| stage 1, {env} | {len(w)} | {'/'.join(map(str, u))} updates | "
                    f"{sum(w) / len(w):.0f} |")
    for (env, task, v), runs in sorted(stage2.items()):
        w = [r["wall_seconds"] for r in runs.values()]
        steps = sorted({r["env_steps"] for r in runs.values()})
        st = f"{steps[0]}" if len(steps) == 1 else f"{steps[0]}–{steps[-1]}"
        rows.append(f"| {env} {task} {v} | {len(w)} | {st} | {sum(w) / len(w):.0f} |")
    return rows


def plots(stage1, stage2, plot_dir, prefix):
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("report: matplotlib missing (apt-get install python3-matplotlib); no plots",
              file=sys.stderr)
        return []
    os.makedirs(plot_dir, exist_ok=True)
    made = []
    for env, task in tasks_present(stage2):
        fig, ax = plt.subplots(figsize=(7, 4.2))
        for (e, t, v), runs in sorted(stage2.items()):
            if (e, t) != (env, task) or "@" in v:
                continue
            curves = [r["curve"] for r in runs.values() if r.get("curve")]
            if not curves:
                continue
            n = min(len(c) for c in curves)
            xs = [curves[0][i][0] for i in range(n)]
            ys = [[c[i][1] for c in curves] for i in range(n)]
            mu = [sum(y) / len(y) for y in ys]
            sd = [math.sqrt(sum((a - m) ** 2 for a in y) / len(y)) for y, m in zip(ys, mu)]
            line, = ax.plot(xs, mu, label=f"{NAMES.get(v, v)} ({len(curves)})",
                            linestyle="--" if "+pretrained" in v else "-")
            ax.fill_between(xs, [m - s for m, s in zip(mu, sd)], [m + s for m, s in zip(mu, sd)],
                            color=line.get_color(), alpha=0.12)
        ax.set_xlabel("env steps")
        ax.set_ylabel("return (mean over seeds ± std)")
        ax.set_title(f"{env} {task}: learning curves")
        ax.legend(fontsize=7, ncol=2)
        name = os.path.join(plot_dir, f"{prefix}curves-{env}-{task}.png")
        fig.tight_layout()
        fig.savefig(name, dpi=110)
        plt.close(fig)
        made.append(name)
    # Figure 4: distillation loss (stage 1) vs transfer gain (Table 5), fitted second-order curve.
    points = []
    for env, task in tasks_present(stage2):
        for p in ("apes-h20", "apes-h10", "apes-h1", "apes-s"):
            g = gain(stage2, env, task, p)
            kl = stats(prior_values(stage1, env, p, "kl"))
            if g and kl:
                points.append((env, task, p, kl[0], g[0]))
    if points:
        fig, ax = plt.subplots(figsize=(6, 4.2))
        for env, task in tasks_present(stage2):
            pts = [(x, y, p) for e, t, p, x, y in points if (e, t) == (env, task)]
            if not pts:
                continue
            sc = ax.scatter([x for x, _, _ in pts], [y for _, y, _ in pts], label=f"{env} {task}")
            for x, y, p in pts:
                ax.annotate(NAMES[p].replace("APES-", ""), (x, y), fontsize=7)
            if len(pts) >= 3:
                a, b, c = polyfit2([x for x, _, _ in pts], [y for _, y, _ in pts])
                lo, hi = min(x for x, _, _ in pts), max(x for x, _, _ in pts)
                xs = [lo + (hi - lo) * i / 50 for i in range(51)]
                ax.plot(xs, [a * x * x + b * x + c for x in xs], color=sc.get_facecolor()[0],
                        alpha=0.6)
        ax.set_xlabel("distillation loss KL(pi^H || pi^H_0) at the end of stage 1")
        ax.set_ylabel("transfer gain of a pretrained pi^H")
        ax.set_title("Figure 4: expressivity vs transferability")
        ax.legend(fontsize=7)
        name = os.path.join(plot_dir, f"{prefix}figure4.png")
        fig.tight_layout()
        fig.savefig(name, dpi=110)
        plt.close(fig)
        made.append(name)
    # The attention map of each env's first stage-1 seed (tools/plot_attention.py).
    here = os.path.dirname(os.path.abspath(__file__))
    for env, runs in sorted(stage1.items()):
        first = runs[min(runs)]
        if os.path.isfile(first["_attention"]):
            name = os.path.join(plot_dir, f"{prefix}attention-{env}.png")
            code = os.system(f"'{sys.executable}' '{here}/plot_attention.py' "
                             f"'{first['_attention']}' -o '{name}' > /dev/null")
            if code == 0:
                made.append(name)
    return made


def polyfit2(xs, ys):
    """Least-squares y = a x^2 + b x + c (normal equations, 3x3, Cramer's rule)."""
    s = [sum(x ** k for x in xs) for k in range(5)]
    t = [sum(y * x ** k for x, y in zip(xs, ys)) for k in range(3)]
    m = [[s[4], s[3], s[2]], [s[3], s[2], s[1]], [s[2], s[1], s[0]]]
    r = [t[2], t[1], t[0]]

    def det(a):
        return (a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1]) -
                a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0]) +
                a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]))
    d = det(m)
    if abs(d) < 1e-12:
        return 0.0, 0.0, sum(ys) / len(ys)
    out = []
    for i in range(3):
        a = [row[:] for row in m]
        for j in range(3):
            a[j][i] = r[j]
        out.append(det(a) / d)
    return tuple(out)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("dirs", nargs="+", help="sweep folders (or copies of their result files)")
    ap.add_argument("--out", required=True, help="the markdown report to write")
    ap.add_argument("--plots", help="folder for the PNGs (default: beside --out)")
    ap.add_argument("--prefix", default="", help="prefix of the PNG names")
    ap.add_argument("--title", default="Reproduction report")
    ap.add_argument("--tag", help="judge the runs of this tag (folders METHOD@TAG) as the methods'"
                    " runs; the others are left out (default: the untagged runs). A comma-"
                    "separated list is an order of preference: each method and task takes the "
                    "first tag that has runs")
    ap.add_argument("--stage1-tag", help="Table 4 and the attention tables from the stage-1 runs "
                    "of this tag (bc/<env>@TAG/seed-S) instead of the untagged ones")
    a = ap.parse_args()
    for d in a.dirs:
        if not os.path.isdir(d):
            sys.exit(f"report: error: {d}: no such folder")
    stage1, stage2, presets = load(a.dirs)
    if a.stage1_tag is not None:
        stage1_tags = sorted({k.split("@", 1)[1] for k in stage1 if "@" in k})
        stage1 = select_stage1_tag(stage1, a.stage1_tag)
        if not stage1:
            sys.exit(f"report: error: no stage-1 run of tag '{a.stage1_tag}' (folders "
                     f"bc/<env>@{a.stage1_tag}) under {a.dirs}; its stage-1 tags: "
                     f"{', '.join(stage1_tags) or 'none'}")
    tags = tags_of(stage2)
    if a.tag is not None:
        stage2 = select_tag(stage2, a.tag)
        if not stage2:
            sys.exit(f"report: error: no stage-2 run of tag '{a.tag}' (folders METHOD@{a.tag}) "
                     f"under {a.dirs}; its tags: {', '.join(tags) or 'none'}")
    elif tags:
        untagged = select_tag(stage2, "")
        if not untagged:
            sys.exit(f"report: error: every stage-2 run under {a.dirs} is tagged "
                     f"({', '.join(tags)}); report one tag with --tag TAG")
        n = sum(len(v) for v in stage2.values()) - sum(len(v) for v in untagged.values())
        print(f"report: {n} stage-2 run(s) of tag(s) {', '.join(tags)} left out; --tag TAG "
              "reports one tag's", file=sys.stderr)
    if not stage1 and not stage2:
        sys.exit(f"report: error: no result.json of apes bc or apes transfer under {a.dirs}")
    if len(presets) > 1:
        sys.exit(f"report: error: the folders hold runs of several presets ({', '.join(presets)});"
                 " report one preset at a time")
    tasks = tasks_present(stage2)
    command = ["/usr/bin/python3", "tools/report.py", *a.dirs, "--out", a.out]
    for dest in ("plots", "prefix", "title", "tag", "stage1_tag"):
        if getattr(a, dest) != ap.get_default(dest):
            command += [f"--{dest.replace('_', '-')}", getattr(a, dest)]
    lines = [f"# {a.title}", "",
             f"Generated by `{' '.join(shlex.quote(w) for w in command)}`"
             f" from {sum(len(v) for v in stage1.values())} stage-1 and "
             f"{sum(len(v) for v in stage2.values())} stage-2 runs (preset: {', '.join(presets)}).",
             "Each cell: mean ± std over seeds of each run's 100-episode mean return (n seeds); "
             "the paper's: mean ± std over 7 seeds.", ""]
    lines += ["## Trends", ""] + trends(stage2, stage1) + [""]
    if stage2:
        lines += ["## Table 2: transfer results", ""] + return_table(stage2, TABLE2, PAPER_T2, tasks)
        corridor_tasks = [t for t in tasks if t[0] == "corridor"]
        if corridor_tasks:
            lines += ["", "## Table 3: hierarchy ablation", ""]
            lines += return_table(stage2, TABLE3, PAPER_T2, corridor_tasks)
        # The methods with a run on some task (a dash for a task or seed without one).
        listed = [m for m in TABLE2 + [m for m in TABLE3 if m not in TABLE2]
                  if any((env, task, m) in stage2 for env, task in tasks)]
        lines += ["", "## Returns per seed", "",
                  "Each run's 100-episode mean return (`return_mean` of its result.json), seed by"
                  " seed; a dash where the seed has no finished run; methods without any run are"
                  " left out.", ""]
        lines += seed_table(stage2, listed, PAPER_T2, tasks)
        lines += ["", "## First reward in training", "",
                  "Env steps by which a training episode was first rewarded: the first row of the"
                  " run's metrics.csv (a row per 500 env steps in this project's runs) whose"
                  " train_return, the mean return of the last 20 training episodes, is above 0; \"never\" if"
                  " none in the run's whole budget, \"?\" without a metrics.csv. It separates a"
                  " method that never finds the reward from one that finds it and fails to"
                  " learn from it.", ""]
        lines += first_reward_table(stage2, listed, tasks)
        if any(v.endswith("+pretrained") for _, _, v in stage2):
            lines += ["", "## Table 5: covariate shift (gain of a pretrained pi^H over a random one;"
                      " seeds with both runs)", ""] + table5(stage2, tasks)
    if stage1:
        rows, _ = table4(stage1)
        lines += ["", "## Table 4: mask entropy H(m) (log10) and distillation loss "
                  "KL(pi^H || pi^H_0) at the end of stage 1", ""] + rows
        att = attention_table(stage1)
        if att:
            lines += ["", "## What APES's mask attends to: its probability softmax(l) by input "
                      "kind, % (mean ± std over seeds; a_{t-1} is the previous action alone)",
                      ""] + att
    lines += ["", "## Cost per run", ""] + cost_table(stage1, stage2)
    plot_dir = a.plots or os.path.dirname(os.path.abspath(a.out))
    made = plots(stage1, stage2, plot_dir, a.prefix)
    if made:
        lines += ["", "## Figures", ""]
        rel = os.path.relpath(plot_dir, os.path.dirname(os.path.abspath(a.out)))
        lines += [f"![{os.path.basename(p)}]({os.path.join(rel, os.path.basename(p))})"
                  for p in made]
    text = "\n".join(lines) + "\n"
    tmp = a.out + ".tmp"
    with open(tmp, "w") as f:
        f.write(text)
    os.replace(tmp, a.out)
    print(text)


if __name__ == "__main__":
    main()
