#!/usr/bin/env python3
"""tools/report.py and tools/collect.py on a synthetic sweep folder whose every number is known.

Run by ctest (tests/CMakeLists.txt) with Debian's /usr/bin/python3; the figures need
python3-matplotlib (scripts/test.sh installs it). The folder mimics `apes sweep --out`: stage-1
runs under bc/corridor/seed-S/, stage-2 runs under corridor/TASK/METHOD[+pretrained]/seed-S/,
with checkpoints and training state that collect.py must leave behind.
"""
import json
import os
import shutil
import subprocess
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.normpath(os.path.join(HERE, "..", ".."))
REPORT = os.path.join(ROOT, "tools", "report.py")
COLLECT = os.path.join(ROOT, "tools", "collect.py")
# A real stage-1 attention.json (140 input dimensions), so the attention map is drawn from the
# format `apes bc` writes.
ATTENTION = os.path.join(ROOT, "results", "sweep-corridor-quick", "bc", "corridor", "seed-0",
                         "attention.json")
SEEDS = (0, 1, 2)

# Per method and task, one return per seed. APES meets issue 5's sparse-2 target (mean 0.90),
# misses semi-sparse-4's (6.00 < 6.5); H1 is above H10, H20 and S on sparse-2; the no-prior
# methods are near 0 except Hier-RecSAC at 0.15; Table 3's order holds.
RETURNS = {
    ("sparse-2", "apes"): (0.8, 1.0, 0.9),
    ("sparse-2", "apes-h20"): (0.1, 0.2, 0.3),
    ("sparse-2", "apes-h10"): (0.2, 0.3, 0.4),
    ("sparse-2", "apes-h1"): (0.7, 0.8, 0.9),
    ("sparse-2", "apes-s"): (0.0, 0.0, 0.0),
    ("sparse-2", "apes-no-prior"): (0.0, 0.0, 0.0),
    ("sparse-2", "hier-rec-sac"): (0.15, 0.15, 0.15),
    ("sparse-2", "rec-sac"): (0.0, 0.0, 0.0),
    ("semi-sparse-4", "apes"): (6.0, 6.0, 6.0),
    ("semi-sparse-4", "apes-h20"): (3.0, 4.0, 5.0),
    ("semi-sparse-4", "apes-h1"): (5.0, 5.5, 6.0),
    ("semi-sparse-4", "apes-h1-kl-a"): (4.0, 5.0, 6.0),
    ("semi-sparse-4", "apes-h1-flat"): (1.0, 2.0, 3.0),
    # Table 5: the gain of a pretrained pi^H on sparse-2 is +0.3 (H20), +0.1 (H1), 0 (S).
    ("sparse-2", "apes-h20+pretrained"): (0.4, 0.5, 0.6),
    ("sparse-2", "apes-h1+pretrained"): (0.8, 0.9, 1.0),
    ("sparse-2", "apes-s+pretrained"): (0.0, 0.0, 0.0),
}
# Stage 1 per prior: (KL, mask entropy log10), the same on every seed but APES's KL.
PRIORS = {"apes": (None, 1.2), "apes-h20": (0.1, 2.1), "apes-h10": (0.15, 1.8),
          "apes-h1": (0.3, 0.8), "apes-s": (0.7, 0.7)}
APES_KL = (0.10, 0.20, 0.15)


def write(path, obj):
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w") as f:
        json.dump(obj, f)


def make_sweep(d, preset="quick"):
    for i, s in enumerate(SEEDS):
        run = os.path.join(d, "bc", "corridor", f"seed-{s}")
        priors = {p: {"kl": APES_KL[i] if kl is None else kl, "kl_level": "z",
                      "mask_entropy_log10": h} for p, (kl, h) in PRIORS.items()}
        write(os.path.join(run, "result.json"),
              {"env": "corridor", "preset": preset, "seed": s, "priors": priors,
               "updates": 100, "train_seconds": 10.0 + s})
        write(os.path.join(run, "config.json"), {"seed": s})
        write(os.path.join(run, "env.json"), {"otherwise": "hallway", "w": 0.9})
        shutil.copyfile(ATTENTION, os.path.join(run, "attention.json"))
        os.makedirs(os.path.join(run, "checkpoint"))
        with open(os.path.join(run, "checkpoint", "pi_l.params"), "wb") as f:
            f.write(b"\0" * 64)
    for (task, variant), values in RETURNS.items():
        method = variant.split("+")[0]
        for s, v in zip(SEEDS, values):
            run = os.path.join(d, "corridor", task, variant, f"seed-{s}")
            write(os.path.join(run, "result.json"),
                  {"env": "corridor", "task": task, "method": method, "seed": s,
                   "preset": preset, "pretrained_high_level": variant.endswith("+pretrained"),
                   "return_mean": v, "env_steps": 1000, "wall_seconds": 5.0,
                   "curve": [[500, v / 2], [1000, v]]})
            write(os.path.join(run, "run.json"), {"seed": s})
            # Training first rewarded by the second row, or never; Hier-RecSAC's seed 0 has no
            # metrics.csv, and its seed 1's second row is cut short.
            if not (method == "hier-rec-sac" and s == 0):
                with open(os.path.join(run, "metrics.csv"), "w") as f:
                    f.write("env_steps,updates,train_return,eval_return\n500,0,0,nan\n")
                    f.write("1000,5" if method == "hier-rec-sac" and s == 1 else
                            f"1000,5,{v},{v}\n1500,9,{v},{v}\n")
            os.makedirs(os.path.join(run, "state"))
            write(os.path.join(run, "state", "manifest.json"), {"seed": s})
    write(os.path.join(d, "sweep-demo.json"), {"runs": []})
    write(os.path.join(d, "spec-demo.json"), {"name": "demo"})
    # A run still in progress: no result.json yet, only its config.
    write(os.path.join(d, "corridor", "sparse-2", "apes-h10", "seed-3", "run.json"), {"seed": 3})


def run(script, *args):
    return subprocess.run([sys.executable, script, *args], capture_output=True, text=True)


class ReportTest(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix="apes-test-report-")
        self.sweep = os.path.join(self.tmp, "sweep")
        make_sweep(self.sweep)

    def tearDown(self):
        shutil.rmtree(self.tmp)

    def report(self, *dirs, prefix="t-", extra=()):
        out = os.path.join(self.tmp, "report.md")
        r = run(REPORT, *dirs, "--out", out, "--plots", os.path.join(self.tmp, "plots"),
                "--prefix", prefix, "--title", "Synthetic", *extra)
        self.assertEqual(r.returncode, 0, r.stderr)
        with open(out) as f:
            return f.read(), r.stderr

    def row(self, text, heading, name):
        """The cells of the row named `name` in the table under `heading`."""
        section = text.split(heading, 1)[1].split("\n## ", 1)[0]
        for line in section.splitlines():
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            if cells and cells[0] == name:
                return cells[1:]
        self.fail(f"no row {name} under {heading}")

    def test_tables_hold_the_mean_and_std_over_seeds_beside_the_paper(self):
        text, _ = self.report(self.sweep)
        self.assertIn("from 3 stage-1 and 48 stage-2 runs (preset: quick)", text)
        # The "Generated by" line is the whole command, every option given.
        self.assertIn(f"--plots {os.path.join(self.tmp, 'plots')} --prefix t- --title Synthetic`",
                      text)
        # APES on sparse-2: mean 0.90, population std 0.0816, paper 0.92 -> diff -0.02.
        apes = self.row(text, "## Table 2", "APES")
        self.assertEqual(apes[:3], ["0.90 ± 0.08 (3)", "0.92 ± 0.04", "-0.02"])
        self.assertEqual(apes[3:], ["6.00 ± 0.00 (3)", "7.03 ± 0.06", "-1.03"])
        # A method run on one task only: a dash on the other.
        self.assertEqual(self.row(text, "## Table 2", "APES-H10")[3], "—")
        flat = self.row(text, "## Table 3", "APES-H1-flat")
        self.assertEqual(flat[3:], ["2.00 ± 0.82 (3)", "4.42 ± 0.41", "-2.42"])
        # Table 5: pretrained minus default per seed.
        self.assertEqual(self.row(text, "## Table 5", "APES-H20")[:3],
                         ["0.30 ± 0.00 (3)", "0.28 ± 0.03", "+0.02"])
        self.assertEqual(self.row(text, "## Table 5", "APES-H1")[0], "0.10 ± 0.00 (3)")
        # Table 4: APES's KL over seeds 0.10, 0.20, 0.15.
        self.assertEqual(self.row(text, "## Table 4", "APES"),
                         ["1.20 ± 0.00 (3)", "0.26", "0.15 ± 0.04 (3)", "0.16"])
        self.assertEqual(self.row(text, "## Cost per run", "stage 1, corridor"),
                         ["3", "100 updates", "11"])

    def test_returns_per_seed_are_each_runs_return_in_seed_order(self):
        # Seed 1 of APES on sparse-2 is left without a result (as a run in progress is).
        os.remove(os.path.join(self.sweep, "corridor", "sparse-2", "apes", "seed-1", "result.json"))
        text, _ = self.report(self.sweep)
        self.assertIn("| method | sparse-2, seeds 0, 1, 2 | paper | semi-sparse-4, seeds 0, 1, 2 |",
                      text)
        apes = self.row(text, "## Returns per seed", "APES")
        self.assertEqual(apes, ["0.80 / – / 0.90", "0.92", "6.00 / 6.00 / 6.00", "7.03"])
        self.assertEqual(self.row(text, "## Returns per seed", "APES-H10")[:2],
                         ["0.20 / 0.30 / 0.40", "0.25"])
        # A method run on one task only: dashes on the other.
        self.assertEqual(self.row(text, "## Returns per seed", "APES-H10")[2], "– / – / –")
        # Table 3's methods follow Table 2's, APES-H1 once.
        section = text.split("## Returns per seed", 1)[1].split("\n## ", 1)[0]
        self.assertEqual(section.count("| APES-H1 |"), 1)
        self.assertIn("| APES-H1-flat |", section)

    def test_a_method_without_any_run_is_left_out_of_the_per_seed_tables(self):
        # RecSAC's runs removed (as on Stack, where no sweep runs Table 3's methods).
        shutil.rmtree(os.path.join(self.sweep, "corridor", "sparse-2", "rec-sac"))
        text, _ = self.report(self.sweep)
        for heading in ("## Returns per seed", "## First reward in training"):
            section = text.split(heading, 1)[1].split("\n## ", 1)[0]
            self.assertNotIn("| RecSAC |", section)
            self.assertIn("| Hier-RecSAC |", section)
        self.assertIn("| RecSAC |", text.split("## Table 2", 1)[1].split("\n## ", 1)[0])

    def test_first_reward_is_the_first_metrics_row_with_a_training_return(self):
        text, err = self.report(self.sweep)
        heading = "## First reward in training"
        self.assertEqual(self.row(text, heading, "APES"), ["1,000 / 1,000 / 1,000"] * 2)
        self.assertEqual(self.row(text, heading, "APES-S")[0], "never / never / never")
        # No metrics.csv: "?"; a row cut short ends the reading: "never".
        self.assertEqual(self.row(text, heading, "Hier-RecSAC")[0], "? / never / 1,000")
        self.assertEqual(self.row(text, heading, "APES-H10")[1], "– / – / –")
        self.assertNotIn("metrics.csv", err)

    def test_a_tag_selects_its_runs_as_the_methods_runs(self):
        # A variant of APES tagged "long" on semi-sparse-4 (folders apes@long), returns 7.0-7.4.
        for s, v in zip(SEEDS, (7.0, 7.2, 7.4)):
            write(os.path.join(self.sweep, "corridor", "semi-sparse-4", "apes@long", f"seed-{s}",
                               "result.json"),
                  {"env": "corridor", "task": "semi-sparse-4", "method": "apes", "seed": s,
                   "preset": "quick", "return_mean": v, "env_steps": 4000, "wall_seconds": 9.0,
                   "curve": [[4000, v]]})
        text, err = self.report(self.sweep)  # untagged: the tagged runs stay out of the tables
        self.assertEqual(self.row(text, "## Table 2", "APES")[3], "6.00 ± 0.00 (3)")
        self.assertIn("3 stage-2 run(s) of tag(s) long left out", err)
        # A tag without runs, or only tagged runs and no --tag: refused, naming the tags.
        out = os.path.join(self.tmp, "r.md")
        r = run(REPORT, self.sweep, "--out", out, "--tag", "short")
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("no stage-2 run of tag 'short'", r.stderr)
        self.assertIn("its tags: long", r.stderr)
        only = os.path.join(self.tmp, "only-tagged")
        shutil.copytree(os.path.join(self.sweep, "corridor", "semi-sparse-4", "apes@long"),
                        os.path.join(only, "corridor", "semi-sparse-4", "apes@long"))
        r = run(REPORT, only, "--out", out)
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("every stage-2 run under", r.stderr)
        self.assertIn("(long); report one tag with --tag TAG", r.stderr)
        self.assertFalse(os.path.exists(out))
        text, _ = self.report(self.sweep, extra=("--tag", "long"))
        self.assertIn("--tag long`", text)
        # No tagged sparse-2 run: the tables have the semi-sparse-4 columns only.
        self.assertNotIn("sparse-2: ours", text.split("## Table 2", 1)[1].split("\n## ", 1)[0])
        apes = self.row(text, "## Table 2", "APES")
        self.assertEqual(apes, ["7.20 ± 0.16 (3)", "7.03 ± 0.06", "+0.17"])
        self.assertEqual(self.row(text, "## Table 2", "APES-H20")[0], "—")
        self.assertIn("**holds**: APES ≥ 6.5 on semi-sparse-4", text)

    def test_a_list_of_tags_takes_each_methods_runs_from_the_first_tag_that_has_them(self):
        # APES on semi-sparse-4 under two tags; RecSAC under the second only.
        for tag, method, values in (("new", "apes", (7.0, 7.2, 7.4)), ("old", "apes", (1, 1, 1)),
                                    ("old", "rec-sac", (0.5, 0.5, 0.5))):
            for s, v in zip(SEEDS, values):
                write(os.path.join(self.sweep, "corridor", "semi-sparse-4", f"{method}@{tag}",
                                   f"seed-{s}", "result.json"),
                      {"env": "corridor", "task": "semi-sparse-4", "method": method, "seed": s,
                       "preset": "quick", "return_mean": v, "env_steps": 4000,
                       "wall_seconds": 9.0, "curve": [[4000, v]]})
        text, _ = self.report(self.sweep, extra=("--tag", "new,old"))
        self.assertIn("--tag new,old`", text)
        self.assertEqual(self.row(text, "## Table 2", "APES")[0], "7.20 ± 0.16 (3)")
        self.assertEqual(self.row(text, "## Table 2", "RecSAC")[0], "0.50 ± 0.00 (3)")
        text, _ = self.report(self.sweep, extra=("--tag", "old,new"))
        self.assertEqual(self.row(text, "## Table 2", "APES")[0], "1.00 ± 0.00 (3)")

    def test_a_stage1_tag_fills_table_4_with_its_runs(self):
        # The same stage-1 runs under bc/corridor@other, with another APES KL.
        for s in SEEDS:
            src = os.path.join(self.sweep, "bc", "corridor", f"seed-{s}")
            dst = os.path.join(self.sweep, "bc", "corridor@other", f"seed-{s}")
            shutil.copytree(src, dst)
            with open(os.path.join(dst, "result.json")) as f:
                r = json.load(f)
            r["priors"]["apes"]["kl"] = 0.5
            write(os.path.join(dst, "result.json"), r)
        untagged, _ = self.report(self.sweep)
        text, _ = self.report(self.sweep, extra=("--stage1-tag", "other"))
        self.assertIn("--stage1-tag other`", text)
        self.assertNotEqual(self.row(untagged, "## Table 4", "APES"),
                            self.row(text, "## Table 4", "APES"))
        self.assertIn("0.50", " ".join(self.row(text, "## Table 4", "APES")))
        out = os.path.join(self.tmp, "r.md")
        r = run(REPORT, self.sweep, "--out", out, "--stage1-tag", "none-such")
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("no stage-1 run of tag 'none-such'", r.stderr)
        self.assertIn("its stage-1 tags: other", r.stderr)

    def test_each_trend_is_judged_from_the_numbers(self):
        text, _ = self.report(self.sweep)
        lines = [l for l in text.split("## Trends", 1)[1].split("\n## ", 1)[0].splitlines() if l]

        def verdict(start):
            hits = [l for l in lines if start in l]
            self.assertEqual(len(hits), 1, f"{start!r} in {lines}")
            return hits[0].split(":", 1)[0]

        self.assertEqual(verdict("APES ≥ 0.85 on sparse-2"), "- **holds**")
        self.assertEqual(verdict("APES ≥ 6.5 on semi-sparse-4"), "- **does not hold**")
        self.assertEqual(verdict("APES ≥ every ablation on sparse-2"), "- **holds**")
        # semi-sparse-4 lacks H10, S and no-prior runs: not measured, not a verdict.
        self.assertEqual(verdict("APES ≥ every ablation on semi-sparse-4"), "- not measured")
        self.assertEqual(verdict("APES-H1 above APES-H10, APES-H20 and APES-S"), "- **holds**")
        self.assertEqual(verdict("APES-no_prior, Hier-RecSAC and RecSAC near 0"),
                         "- **does not hold**")  # Hier-RecSAC 0.15
        self.assertEqual(verdict("APES-H1-flat < APES-H1-KL-a ≤ APES-H1"), "- **holds**")
        # S 0.7 ≥ H1 0.3 ≥ H10 0.15 ≥ H20 0.1.
        self.assertEqual(verdict("the distillation loss falls as the prior sees more"),
                         "- **holds**")
        # APES's mask entropy 1.2 is above H1's 0.8 (the paper's CorridorMaze: below).
        self.assertEqual(verdict("APES attends to less than APES-H1"), "- **does not hold**")
        self.assertEqual(verdict("Table 5 on sparse-2"), "- **holds**")

    def test_what_the_mask_attends_to_is_summed_by_kind_from_either_file(self):
        with open(ATTENTION) as f:
            dims = json.load(f)["dims"]
        action = 100 * sum(d["probability"] for d in dims if d["kind"] == "action")
        text, _ = self.report(self.sweep)  # from attention.json: the same file in every seed
        heading = "## What APES's mask attends to"
        cells = self.row(text, heading, "corridor")
        self.assertEqual(cells[0], "3")
        self.assertEqual(cells[1], f"{action:.1f} ± 0.0 (3)")
        self.assertIn("attends primarily to actions", text)
        # result.json's own "attention" wins over attention.json: seed 0 on actions alone.
        path = os.path.join(self.sweep, "bc", "corridor", "seed-0", "result.json")
        with open(path) as f:
            r = json.load(f)
        r["attention"] = {"probability_by_kind": {"action": 1.0, "observation": 0.0},
                          "probability_by_lag": {"action": [0.0, 0.75, 0.25]}}
        write(path, r)
        text, _ = self.report(self.sweep)
        mean = (100 + 2 * action) / 3
        self.assertTrue(self.row(text, heading, "corridor")[1].startswith(f"{mean:.1f} ± "))
        lines = [l for l in text.splitlines() if "attends primarily to actions" in l]
        self.assertEqual(len(lines), 1)
        self.assertEqual(lines[0].split(":", 1)[0],
                         "- **holds**" if mean > 50 else "- **does not hold**")

    def test_a_trend_over_unequal_seed_counts_says_so(self):
        def line(text, start):
            return [l for l in text.splitlines() if start in l][0]
        text, _ = self.report(self.sweep)  # 3 seeds of every method: no counts in the line
        self.assertNotIn(" seed", line(text, "APES-H1-flat < APES-H1-KL-a"))
        shutil.rmtree(os.path.join(self.sweep, "corridor", "semi-sparse-4", "apes-h1-flat",
                                   "seed-1"))
        shutil.rmtree(os.path.join(self.sweep, "corridor", "semi-sparse-4", "apes-h1-flat",
                                   "seed-2"))
        text, _ = self.report(self.sweep)
        self.assertIn("(APES-H1-flat 1.00 over 1 seed, APES-H1-KL-a 5.00 over 3 seeds, "
                      "APES-H1 5.50 over 3 seeds)", line(text, "APES-H1-flat < APES-H1-KL-a"))

    def test_figures_are_drawn_and_linked(self):
        text, _ = self.report(self.sweep)
        plots = os.path.join(self.tmp, "plots")
        for name in ("t-curves-corridor-sparse-2.png", "t-curves-corridor-semi-sparse-4.png",
                     "t-figure4.png", "t-attention-corridor.png"):
            path = os.path.join(plots, name)
            self.assertTrue(os.path.isfile(path), name)
            with open(path, "rb") as f:
                self.assertEqual(f.read(8), b"\x89PNG\r\n\x1a\n", name)
            self.assertGreater(os.path.getsize(path), 5000, name)
            self.assertIn(f"](plots/{name})", text)

    def test_bad_input_names_the_problem_and_exits_non_zero(self):
        r = run(REPORT, os.path.join(self.tmp, "missing"), "--out", os.path.join(self.tmp, "r.md"))
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("missing: no such folder", r.stderr)
        empty = os.path.join(self.tmp, "empty")
        os.makedirs(empty)
        r = run(REPORT, empty, "--out", os.path.join(self.tmp, "r.md"))
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("no result.json", r.stderr)
        other = os.path.join(self.tmp, "paper")
        make_sweep(other, preset="paper")
        r = run(REPORT, self.sweep, other, "--out", os.path.join(self.tmp, "r.md"))
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("several presets (paper, quick)", r.stderr)
        self.assertFalse(os.path.exists(os.path.join(self.tmp, "r.md")))

    def test_a_truncated_result_is_skipped_with_a_message_and_the_rest_counts(self):
        path = os.path.join(self.sweep, "corridor", "sparse-2", "apes", "seed-2", "result.json")
        with open(path) as f:
            whole = f.read()
        with open(path, "w") as f:
            f.write(whole[: len(whole) // 2])
        text, err = self.report(self.sweep)
        self.assertIn("report: skipping", err)
        self.assertIn("seed-2/result.json", err)
        self.assertEqual(self.row(text, "## Table 2", "APES")[0], "0.90 ± 0.10 (2)")

    def test_a_run_in_two_folders_counts_once(self):
        copy = os.path.join(self.tmp, "copy")
        shutil.copytree(self.sweep, copy)
        text, err = self.report(self.sweep, copy)
        self.assertIn("the first counts", err)
        self.assertEqual(self.row(text, "## Table 2", "APES")[0], "0.90 ± 0.08 (3)")

    def test_the_fitted_curve_is_exact_on_a_parabola(self):
        sys.path.insert(0, os.path.dirname(REPORT))
        try:
            import report
        finally:
            sys.path.pop(0)
        a, b, c = report.polyfit2([0.0, 1.0, 2.0, 3.0], [1.0, 2.0, 7.0, 16.0])  # 2x^2 - x + 1
        self.assertAlmostEqual(a, 2.0, places=9)
        self.assertAlmostEqual(b, -1.0, places=9)
        self.assertAlmostEqual(c, 1.0, places=9)


class CollectTest(unittest.TestCase):
    def test_copies_finished_runs_small_files_only_and_reports_the_same(self):
        tmp = tempfile.mkdtemp(prefix="apes-test-collect-")
        try:
            sweep, results = os.path.join(tmp, "sweep"), os.path.join(tmp, "results")
            make_sweep(sweep)
            r = run(COLLECT, sweep, results)
            self.assertEqual(r.returncode, 0, r.stderr)
            self.assertIn("collect: 51 finished runs", r.stdout)
            kept = sorted(os.path.relpath(os.path.join(p, f), results)
                          for p, _, fs in os.walk(results) for f in fs)
            self.assertIn("sweep-demo.json", kept)
            self.assertIn("bc/corridor/seed-0/attention.json", kept)
            # the environment's settings: `apes transfer --from` compares them with its own
            self.assertIn("bc/corridor/seed-0/env.json", kept)
            self.assertFalse([k for k in kept if "checkpoint" in k or "/state/" in k], kept)
            self.assertFalse([k for k in kept if "seed-3" in k], "unfinished run collected")
            outs = []
            for d in (sweep, results):
                out = os.path.join(tmp, os.path.basename(d) + ".md")
                r = run(REPORT, d, "--out", out, "--plots", os.path.join(tmp, "p"))
                self.assertEqual(r.returncode, 0, r.stderr)
                with open(out) as f:
                    outs.append(f.read().split("\n", 3)[3])  # past the command line
            self.assertEqual(outs[0], outs[1])
            # --stage1-checkpoints: stage 1's frozen modules too, never a training state, and
            # an earlier collection's checkpoint files do not survive a new one.
            stale = os.path.join(results, "bc", "corridor", "seed-0", "checkpoint", "old.params")
            os.makedirs(os.path.dirname(stale))
            with open(stale, "wb") as f:
                f.write(b"old")
            r = run(COLLECT, sweep, results, "--stage1-checkpoints")
            self.assertEqual(r.returncode, 0, r.stderr)
            kept = sorted(os.path.relpath(os.path.join(p, f), results)
                          for p, _, fs in os.walk(results) for f in fs)
            ckpts = [k for k in kept if "checkpoint" in k]
            self.assertEqual(ckpts, [f"bc/corridor/seed-{s}/checkpoint/pi_l.params"
                                     for s in sorted(SEEDS)])
            with open(os.path.join(results, ckpts[0]), "rb") as f:
                self.assertEqual(f.read(), b"\0" * 64)
            self.assertFalse([k for k in kept if "/state/" in k], kept)
            r = run(COLLECT, sweep, results, "--bogus")
            self.assertNotEqual(r.returncode, 0)
            r = run(COLLECT, os.path.join(tmp, "nope"), results)
            self.assertNotEqual(r.returncode, 0)
            self.assertIn("nope: no such folder", r.stderr)
        finally:
            shutil.rmtree(tmp)


if __name__ == "__main__":
    unittest.main(verbosity=2)
