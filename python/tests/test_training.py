"""Training from Python: apes.bc / transfer / run drive the command (smoke preset), with its
validation and messages, progress callbacks, and the runs read back as NumPy arrays."""

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

import apes


def test_bc_then_transfer_on_the_smoke_preset_with_progress(tmp_path):
    seen = []
    stage1 = apes.bc(env="corridor", preset="smoke", seed=0, out=tmp_path / "bc",
                     progress=seen.append, poll=0.05)
    assert stage1.result is not None and stage1.config["seed"] == 0
    assert os.path.isdir(tmp_path / "bc" / "checkpoint")
    assert seen and seen[-1].done == seen[-1].total  # the last call reports the end
    seen2 = []
    stage2 = apes.transfer(task="sparse-2", method="apes", from_=stage1, preset="smoke", seed=1,
                           out=tmp_path / "apes", eval_episodes=5, progress=seen2.append,
                           poll=0.02)
    assert stage2.config["eval_episodes"] == 5  # the override reached the run
    assert stage2.result["method"] == "apes" and stage2.result["task"] == "sparse-2"
    assert stage2.curve.shape[1] == 2 and np.isfinite(stage2.curve[:, 1]).all()
    assert len(stage2.metrics["env_steps"]) >= 1
    # Stage 2's progress is in env steps of the run's total, never falling, ending at the total.
    done = [p.done for p in seen2]
    assert done == sorted(done) and seen2[-1].total == stage2.config["env_steps"]
    assert seen2[-1].done == seen2[-1].total


def test_the_command_s_errors_become_value_errors_and_nothing_is_written(tmp_path):
    with pytest.raises(ValueError, match='unknown key "lrr"; did you mean "lr"'):
        apes.bc(preset="smoke", out=tmp_path / "bad", lrr=1)
    assert not os.path.exists(tmp_path / "bad")
    with pytest.raises(ValueError, match="unknown method 'apes-h3'"):
        apes.transfer(method="apes-h3", preset="smoke", out=tmp_path / "bad2")
    with pytest.raises(ValueError, match="stage 1 runs on --env corridor"):
        apes.bc(env="pendulum", preset="smoke", out=tmp_path / "bad3")
    with pytest.raises(ValueError, match="give out=DIR"):
        apes.bc(preset="smoke")
    with pytest.raises(ValueError, match="--threads"):
        apes.bc(preset="smoke", out=tmp_path / "bad4", threads=300)
    assert not any(os.path.exists(tmp_path / d) for d in ("bad2", "bad3", "bad4"))


def test_run_does_both_stages_and_returns_every_run(tmp_path):
    runs = apes.run(task="sparse-2", methods=["apes", "rec-sac"], preset="smoke", seed=2,
                    out=tmp_path / "both")
    assert set(runs) == {"bc", "apes", "rec-sac"}
    assert runs["rec-sac"].result["method"] == "rec-sac"


def test_ctrl_c_stops_the_run_with_a_state_that_resume_continues(tmp_path):
    out = tmp_path / "bc"
    script = ("import apes\n"
              f"apes.bc(preset='quick', seed=3, out={str(out)!r}, episodes=300, "
              "checkpoint_every=20)\n")
    child = subprocess.Popen([sys.executable, "-c", script], stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    manifest = out / "state" / "manifest.json"  # a whole training state is there
    while not manifest.exists() and time.monotonic() < deadline and child.poll() is None:
        time.sleep(0.05)
    assert manifest.exists(), "the run wrote no training state"
    child.send_signal(signal.SIGINT)  # what Ctrl-C sends to the notebook's process
    _, stderr = child.communicate(timeout=120)
    assert child.returncode != 0 and "KeyboardInterrupt" in stderr
    assert not (out / "result.json").exists()
    # resume=True goes on from the state and finishes the run.
    run = apes.bc(preset="quick", seed=3, out=out, episodes=300, checkpoint_every=20,
                  resume=True)
    assert run.result is not None
