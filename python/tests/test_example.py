"""examples/python/train_and_plot.py end to end on the smoke preset: both runs, the plot, the CSV."""

import csv
import os
import subprocess
import sys

SCRIPT = os.path.join(os.path.dirname(__file__), "..", "..", "examples", "python",
                      "train_and_plot.py")


def test_the_example_trains_both_methods_and_writes_its_plot(tmp_path):
    done = subprocess.run([sys.executable, SCRIPT, str(tmp_path), "--preset", "smoke"],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    png = tmp_path / "curves.png"
    assert png.exists() and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with open(tmp_path / "curves.csv", newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    assert {r["method"] for r in rows} == {"apes", "rec-sac"}
    assert "apes: return" in done.stdout and "rec-sac: return" in done.stdout
