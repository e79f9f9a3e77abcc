"""apes.load_policy: a trained stage-2 policy acts in a user's own loop as its trainer acted."""

import numpy as np
import pytest

import apes


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("policy")
    stage1 = apes.bc(preset="smoke", seed=4, out=root / "bc")
    out = {}
    for method in ("apes-h1", "apes-h1-kl-a", "rec-sac"):
        out[method] = apes.transfer(task="semi-sparse-4", method=method, from_=stage1,
                                    preset="smoke", seed=5, out=root / method)
    return stage1, out


@pytest.mark.parametrize("method", ["apes-h1", "apes-h1-kl-a", "rec-sac"])
def test_a_loaded_policy_repeats_the_run_s_final_evaluation(runs, method):
    # A frozen reused pi^L (apes-h1), a new pi^H pi^L (apes-h1-kl-a), a flat pi (rec-sac).
    run = runs[1][method]
    policy = apes.load_policy(run.path)
    assert policy.method == method and policy.task == "semi-sparse-4"
    again = policy.evaluate()
    for key in ("return_mean", "return_std", "success_rate", "eval_episodes"):
        assert again[key] == pytest.approx(run.result[key], abs=1e-9), key
    assert policy.evaluate(episodes=3)["eval_episodes"] == 3


def test_act_follows_an_episode_of_the_user_s_own_loop(runs):
    policy = apes.load_policy(runs[1]["apes-h1"].path)
    env = apes.CorridorMaze(task="semi-sparse-4")
    obs, _ = env.reset(seed=0)
    observations, actions = [obs], []
    for t in range(20):
        a = policy.act(np.array(observations), np.array(actions, np.float32).reshape(t, 1),
                       deterministic=True)
        assert a.shape == (1,) and apes.CorridorMaze.action_space.contains(a)
        # The same history gives the same deterministic action.
        again = policy.act(np.array(observations), np.array(actions, np.float32).reshape(t, 1),
                           deterministic=True)
        assert np.array_equal(a, again)
        obs, _, terminated, truncated, _ = env.step(a)
        observations.append(obs)
        actions.append(a)
        if terminated or truncated:
            break


def test_a_batch_of_histories_acts_as_each_history_alone(runs):
    policy = apes.load_policy(runs[1]["apes-h1-kl-a"].path)
    rng = np.random.default_rng(3)
    n, t = 4, 6
    obs = rng.integers(0, 6, size=(n, t + 1, 5)).astype(np.float32)
    act = rng.uniform(0, 1, size=(n, t, 1)).astype(np.float32)
    batch = policy.act(obs, act, seed=9)
    assert batch.shape == (n, 1)
    # History i draws from stream i of the seed: history 0 is the single call's.
    assert np.array_equal(batch[0], policy.act(obs[0], act[0], seed=9))
    assert np.array_equal(policy.act(obs, act, deterministic=True)[2],
                          policy.act(obs[2], act[2], deterministic=True))
    with pytest.raises(ValueError, match=r"actions of shape \(n, t, 1\) with n = 4"):
        policy.act(obs, act[:3])


def test_a_moved_stage_1_run_is_found_through_from_and_checked(runs, tmp_path):
    import shutil
    stage1, out = runs
    moved = tmp_path / "moved-bc"
    shutil.copytree(stage1.path, moved)
    run = tmp_path / "run"
    shutil.copytree(out["apes-h1"].path, run)
    info = (run / "run.json").read_text().replace(stage1.path, "/nowhere/bc")
    (run / "run.json").write_text(info)
    with pytest.raises(ValueError, match=r"is not there; give where it is now: load_policy\(run, from_=BCDIR\)"):
        apes.load_policy(run)
    policy = apes.load_policy(run, from_=moved)
    assert policy.evaluate()["return_mean"] == pytest.approx(
        out["apes-h1"].result["return_mean"], abs=1e-9)
    (moved / "checkpoint" / "pi_l.params").write_bytes(b"other modules")
    with pytest.raises(ValueError, match="from_checkpoint"):
        apes.load_policy(run, from_=moved)


def test_bad_histories_and_folders_are_named(runs, tmp_path):
    policy = apes.load_policy(runs[1]["rec-sac"].path)
    with pytest.raises(ValueError, match=r"observations must have shape \(t \+ 1, 5\)"):
        policy.act(np.zeros((2, 4), np.float32), np.zeros((1, 1), np.float32))
    with pytest.raises(ValueError, match="one fewer row than the observations"):
        policy.act(np.zeros((2, 5), np.float32), np.zeros((2, 1), np.float32))
    with pytest.raises(ValueError, match="run.json is missing"):
        apes.load_policy(tmp_path)
    (tmp_path / "run.json").write_text('{"env": "pendulum", "method": "apes"}')
    (tmp_path / "config.json").write_text('{"task": "sparse-2", "seed": 0}')
    with pytest.raises(ValueError, match="made on environment pendulum, not corridor"):
        apes.load_policy(tmp_path)


@pytest.mark.skipif(not apes.HAS_STACK, reason="built without the Stack domain")
def test_a_stack_policy_acts_in_its_run_s_settings(tmp_path):
    stage1 = apes.bc(env="stack", preset="smoke", seed=1, out=tmp_path / "bc",
                     env_set=["expert_noise=0.05"])
    run = apes.transfer(env="stack", method="apes", from_=stage1, preset="smoke", seed=2,
                        out=tmp_path / "apes", env_set=["expert_noise=0.05"])
    policy = apes.load_policy(run.path)
    assert policy.method == "apes" and policy.task == "blocks-4"
    again = policy.evaluate()
    assert again["return_mean"] == pytest.approx(run.result["return_mean"], abs=1e-9)
    assert again["success_rate"] == pytest.approx(run.result["success_rate"], abs=1e-9)
    env = apes.Stack(task="blocks-4", expert_noise=0.05)
    obs, _ = env.reset(seed=0)
    a = policy.act(obs[None, :], np.zeros((0, 4), np.float32), deterministic=True)
    assert a.shape == (4,) and apes.Stack.action_space.contains(a)
