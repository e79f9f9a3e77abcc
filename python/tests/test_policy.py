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
    mean, returns = policy.evaluate()
    assert len(returns) == run.result["eval_episodes"]
    assert mean == pytest.approx(run.result["return_mean"], abs=1e-9)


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


def test_bad_histories_and_folders_are_named(runs, tmp_path):
    policy = apes.load_policy(runs[1]["rec-sac"].path)
    with pytest.raises(ValueError, match=r"observations must have shape \(t \+ 1, 5\)"):
        policy.act(np.zeros((2, 4), np.float32), np.zeros((1, 1), np.float32))
    with pytest.raises(ValueError, match="one fewer row than the observations"):
        policy.act(np.zeros((2, 5), np.float32), np.zeros((2, 1), np.float32))
    with pytest.raises(ValueError, match="run.json is missing"):
        apes.load_policy(tmp_path)
    with pytest.raises(ValueError, match="only CorridorMaze"):
        (tmp_path / "run.json").write_text('{"env": "stack", "method": "apes"}')
        (tmp_path / "config.json").write_text('{"task": "blocks-4", "seed": 0}')
        apes.load_policy(tmp_path)
