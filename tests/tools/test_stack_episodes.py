#!/usr/bin/env python3
"""tools/stack_episodes.py on synthetic trajectory.json files: it counts placements, finds the next
block of the task's order and says what became of it, and names a folder it cannot read."""
import json
import os
import shutil
import subprocess
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
TOOL = os.path.join(HERE, "..", "..", "tools", "stack_episodes.py")
START = [[0.1, 0.1, 0.025], [-0.1, 0.1, 0.025], [-0.1, -0.1, 0.025], [0.1, -0.1, 0.025]]


def step(t, progress, blocks=START, tcp=(0, 0, 0.2), fingers=(0.04, 0.04)):
    return {"t": t, "progress": progress, "blocks": [list(b) for b in blocks], "tcp": list(tcp),
            "fingers": list(fingers), "reward": 0.0, "segment": "above"}


class StackEpisodesTest(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix="apes-test-stack-episodes-")

    def tearDown(self):
        shutil.rmtree(self.tmp)

    def episode(self, name, task, steps, success=False):
        d = os.path.join(self.tmp, name)
        os.makedirs(d)
        with open(os.path.join(d, "trajectory.json"), "w") as f:
            json.dump({"task": task, "steps": steps, "success": success,
                       "length": steps[-1]["t"]}, f)
        return d

    def run_tool(self, *folders):
        return subprocess.run([sys.executable, TOOL, *folders, "--json",
                               os.path.join(self.tmp, "out.json")],
                              capture_output=True, text=True)

    def test_the_next_block_of_the_order_and_its_fate(self):
        lifted = [list(b) for b in START]
        lifted[3] = [0.1, -0.1, 0.1]  # source-1-3: block 3 is second; it rose, was not placed
        pushed = [list(b) for b in START]
        pushed[1] = [-0.05, 0.1, 0.025]  # blocks-4 after one placed: block 1 slid along the table
        folders = [
            self.episode("a", "source-1-3", [step(0, 0), step(10, 1), step(20, 1, lifted),
                                             step(35, 1, lifted)]),
            self.episode("b", "blocks-4", [step(0, 0), step(16, 1), step(30, 1, pushed),
                                           step(65, 1, pushed)]),
            self.episode("c", "blocks-4", [step(0, 0, tcp=(0.1, -0.1, 0.2)), step(15, 1),
                                           step(30, 2), step(45, 3, tcp=(0.0, 0.0, 0.2)),
                                           step(65, 3, tcp=(0.04, -0.1, 0.2))]),
            self.episode("d", "blocks-4", [step(0, 0), step(15, 1), step(30, 2), step(45, 3),
                                           step(60, 4)], success=True),
            # blocks-4, nothing placed: the fingers close on block 2 (the wrong one) at the table
            # for two steps, on nothing (shut) for one, and hover open over block 1 for one.
            self.episode("e", "blocks-4", [
                step(0, 0), step(5, 0, tcp=(-0.1, -0.1, 0.015), fingers=(0.025, 0.025)),
                step(6, 0, tcp=(-0.1, -0.1, 0.015), fingers=(0.025, 0.024)),
                step(7, 0, tcp=(-0.1, -0.1, 0.015), fingers=(0.0, 0.0)),
                step(65, 0, tcp=(-0.1, 0.1, 0.015))])]
        r = self.run_tool(*folders)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("5 episodes; blocks placed: 0: 1, 1: 2, 2: 0, 3: 1, 4: 1", r.stdout)
        self.assertIn("held another block instead in 1: block 2 in 1", r.stdout)
        self.assertIn("block 3 of the order placed in 2 of 5, at step median 45", r.stdout)
        eps = {os.path.basename(e["folder"]): e for e in json.load(open(
            os.path.join(self.tmp, "out.json")))}
        self.assertEqual((eps["a"]["next_block"], eps["a"]["fate"]), (3, "lifted, not placed"))
        self.assertEqual(eps["a"]["steps_left"], 25)
        self.assertEqual((eps["b"]["next_block"], eps["b"]["fate"]), (1, "pushed, not lifted"))
        self.assertEqual((eps["c"]["next_block"], eps["c"]["fate"]), (3, "not reached"))
        self.assertAlmostEqual(eps["c"]["closest"], 0.06)
        self.assertEqual(eps["c"]["steps_left"], 20)
        # after its third placement (step 45) the gripper is at (0.04, -0.1, 0.2), fingers open
        self.assertAlmostEqual(eps["c"]["after_last"]["pad_distance"], (0.04**2 + 0.1**2)**0.5)
        self.assertAlmostEqual(eps["c"]["after_last"]["height"], 0.2)
        self.assertEqual(eps["c"]["after_last"]["closed"], 0)
        self.assertIn("10.8 cm from the pad's axis, 20.0 cm up, fingers closed in 0.00", r.stdout)
        self.assertNotIn("fate", eps["d"])
        self.assertEqual((eps["e"]["next_block"], eps["e"]["held_instead"]), (0, 2))
        self.assertIsNone(eps["a"]["held_instead"])

    def test_a_folder_without_a_trajectory_is_named(self):
        r = self.run_tool(os.path.join(self.tmp, "none"))
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("none/trajectory.json", r.stderr)


if __name__ == "__main__":
    unittest.main()
