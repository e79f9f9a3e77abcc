#!/usr/bin/env python3
"""tools/paper_protocol.py on synthetic alpha_m sweeps: the rule picks the alpha_m and the seed
docs/fidelity.md (section 5) declares, writes the stage-2 spec, and refuses an unfinished sweep."""
import json
import os
import shutil
import subprocess
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
TOOL = os.path.join(HERE, "..", "..", "tools", "paper_protocol.py")
TAGS = {"alpha-1": "alpha_m=1", "alpha-0.1": "alpha_m=0.1", "alpha-0.01": "alpha_m=0.01"}


def write(path, obj):
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w") as f:
        json.dump(obj, f)


class PaperProtocolTest(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix="apes-test-protocol-")
        self.spec = os.path.join(self.tmp, "alpha.json")
        write(self.spec, {"name": "alpha", "preset": "quick", "seeds": [0, 1, 2, 3], "groups": [
            {"env": "corridor", "stage1_tag": t, "stage1_set": [s]} for t, s in TAGS.items()]})
        self.stage2 = os.path.join(self.tmp, "table2.json")
        write(self.stage2, {"name": "table2", "preset": "quick", "seeds": [0, 1, 2, 3, 4],
                            "groups": [{"env": "corridor", "tasks": ["sparse-2"],
                                        "methods": ["apes", "rec-sac"]}]})
        self.out = os.path.join(self.tmp, "paper.json")

    def tearDown(self):
        shutil.rmtree(self.tmp)

    def sweep(self, values):
        """values: {tag: [(kl, h) per seed]}."""
        for tag, rows in values.items():
            for s, (kl, h) in enumerate(rows):
                write(os.path.join(self.tmp, "sweep", "bc", f"corridor@{tag}", f"seed-{s}",
                                   "result.json"),
                      {"seed": s, "priors": {"apes": {"kl": kl, "mask_entropy_log10": h}}})

    def run_tool(self):
        return subprocess.run([sys.executable, TOOL, os.path.join(self.tmp, "sweep"), "--spec",
                               self.spec, "--stage2", self.stage2, "--out", self.out],
                              capture_output=True, text=True)

    def test_the_value_lowest_on_both_wins_and_its_lowest_kl_seed_is_used(self):
        self.sweep({"alpha-1": [(0.30, 0.5)] * 4,
                    "alpha-0.1": [(0.16, 1.2), (0.14, 1.1), (0.15, 1.3), (0.14, 1.0)],
                    "alpha-0.01": [(0.20, 2.0)] * 4})
        # alpha-0.1: KL 0.1475 lowest but H 1.15 above alpha-1's 0.5: ranks 1+2 = 3; alpha-1:
        # 3+1 = 4; alpha-0.01: 2+3 = 5 -> alpha-0.1, and seeds 1 and 3 tie on KL -> seed 1.
        r = self.run_tool()
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("alpha-0.1 (chosen)", r.stdout)
        with open(self.out) as f:
            spec = json.load(f)
        self.assertEqual(spec["name"], "table2-paper-protocol")
        self.assertEqual(spec["seeds"], [0, 1, 2, 3, 4])
        g = spec["groups"][0]
        self.assertEqual((g["stage1_tag"], g["stage1_set"], g["from_seed"], g["tag"]),
                         ("alpha-0.1", ["alpha_m=0.1"], 1, "paper-protocol"))
        # lowest on both criteria wins outright, whatever the rank sums
        self.sweep({"alpha-1": [(0.10, 0.4)] * 4, "alpha-0.1": [(0.16, 1.2)] * 4,
                    "alpha-0.01": [(0.20, 2.0)] * 4})
        self.assertEqual(self.run_tool().returncode, 0)
        with open(self.out) as f:
            self.assertEqual(json.load(f)["groups"][0]["stage1_tag"], "alpha-1")

    def test_an_unfinished_sweep_is_refused_naming_the_run(self):
        self.sweep({"alpha-1": [(0.3, 0.5)] * 4, "alpha-0.1": [(0.16, 1.2)] * 3,
                    "alpha-0.01": [(0.2, 2.0)] * 4})
        r = self.run_tool()
        self.assertEqual(r.returncode, 2)
        self.assertIn("corridor@alpha-0.1/seed-3/result.json is missing", r.stderr)
        self.assertFalse(os.path.exists(self.out))


if __name__ == "__main__":
    unittest.main(verbosity=2)
