"""apes.load_run on committed runs of the repository (results/) and on folders that are not runs."""

import os

import numpy as np
import pytest

import apes

ROOT = os.path.join(os.path.dirname(__file__), "..", "..")
STAGE2 = os.path.join(ROOT, "results", "corridor-quick-portable", "paper-protocol", "corridor",
                      "sparse-2", "apes@paper-protocol", "seed-0")


def test_a_committed_stage2_run_loads_with_its_curve_and_metrics():
    run = apes.load_run(STAGE2)
    assert run.config["task"] == "sparse-2" and run.result["method"] == "apes"
    assert run.curve.shape[1] == 2 and len(run.curve) >= 2
    assert np.all(np.diff(run.curve[:, 0]) > 0)  # env steps rise
    assert run.curve[-1, 0] == run.result["env_steps"]
    steps = run.metrics["env_steps"]
    assert steps.dtype == np.float64 and len(steps) >= len(run.curve)
    assert set(["critic_loss", "kl_prior", "eval_return"]) <= set(run.metrics)
    # The curve's points are the metrics' evaluation returns at the same env steps.
    ev = dict(zip(steps, run.metrics["eval_return"]))
    for s, r in run.curve[:-1]:
        if s in ev and not np.isnan(ev[s]):
            assert ev[s] == pytest.approx(r, abs=1e-9)


def test_a_folder_that_is_not_a_run_is_named(tmp_path):
    with pytest.raises(ValueError, match="is not an apes run: it has no config.json"):
        apes.load_run(tmp_path)
    (tmp_path / "config.json").write_text("{not json")
    with pytest.raises(ValueError, match="config.json: not valid JSON"):
        apes.load_run(tmp_path)
