"""The Python environments (apes._apes) against the C++ ones, their errors, and the vector env.

Run by ctest with PYTHONPATH=<build>/python and APES_PY_REFERENCE=<the C++ reference program>.
"""

import json
import os
import subprocess

import numpy as np
import pytest

import apes


def reference(env, task, seed):
    out = subprocess.run([os.environ["APES_PY_REFERENCE"], env, task, str(seed)],
                         check=True, capture_output=True, text=True).stdout
    return [json.loads(line) for line in out.splitlines()]


def python_episode(env, seed):
    obs, info = env.reset(seed=seed)
    assert info == {}
    rows = [{"observation": obs.tolist()}]
    while True:
        a = env.expert_action()
        obs, reward, terminated, truncated, info = env.step(a)
        rows.append({"action": a.tolist(), "observation": obs.tolist(), "reward": reward,
                     "terminated": terminated, "truncated": truncated})
        if terminated or truncated:
            return rows


needs_stack = pytest.mark.skipif(not apes.HAS_STACK, reason="built without the Stack domain")


@pytest.mark.parametrize("env,task,make", [
    ("corridor", "sparse-2", lambda: apes.CorridorMaze(task="sparse-2")),
    ("corridor", "semi-sparse-4", lambda: apes.CorridorMaze(task="semi-sparse-4")),
    ("pendulum", "-", apes.Pendulum),
    pytest.param("stack", "blocks-4", lambda: apes.Stack(task="blocks-4"), marks=needs_stack),
    pytest.param("stack", "source-1-3", lambda: apes.Stack(task="source-1-3"), marks=needs_stack),
])
@pytest.mark.parametrize("seed", [0, 7])
def test_a_seeded_expert_episode_is_the_cpp_one_step_by_step(env, task, make, seed):
    want = reference(env, task, seed)
    got = python_episode(make(), seed)
    assert len(got) == len(want)
    # CorridorMaze does no arithmetic on floats: the same bits. Pendulum integrates in double
    # and Stack's scene code is inlined into each program; GCC contracts multiply-adds per
    # translation unit, so the module and the reference program may differ in the last bits
    # (docs/python.md): equal to 1e-5.
    same = np.array_equal if env == "corridor" else (
        lambda a, b: np.allclose(a, b, rtol=1e-5, atol=1e-5))
    for t, (g, w) in enumerate(zip(got, want)):
        # The reference prints float32 values with 9 significant digits: exact round trips.
        assert same(np.float32(g["observation"]), np.float32(w["observation"])), t
        if t:
            assert same(np.float32(g["action"]), np.float32(w["action"])), t
            assert same(np.float32(g["reward"]), np.float32(w["reward"])), t
            assert (g["terminated"], g["truncated"]) == (w["terminated"], w["truncated"]), t


def test_observations_and_actions_are_float32_arrays_of_the_spaces_shapes():
    env = apes.CorridorMaze()
    obs, _ = env.reset(seed=1)
    assert obs.dtype == np.float32 and obs.shape == apes.CorridorMaze.observation_space.shape
    a = env.expert_action()
    assert a.dtype == np.float32 and apes.CorridorMaze.action_space.contains(a)
    assert apes.CorridorMaze.action_space.shape == (1,)
    assert list(apes.CorridorMaze.action_space.low) == [0.0]
    assert list(apes.CorridorMaze.action_space.high) == [1.0]
    assert apes.Pendulum.observation_space.shape == (3,)
    assert list(apes.Pendulum.action_space.low) == [-1.0]
    assert env.horizon == 30  # sparse-2: 5 corridor lengths of 6
    assert apes.CORRIDOR_TRANSFER_TASKS == ["sparse-2", "semi-sparse-4"]


def test_an_episode_without_a_seed_continues_the_stream():
    env = apes.Pendulum()
    first, _ = env.reset(seed=3)
    second, _ = env.reset()
    again, _ = env.reset(seed=3)
    assert np.array_equal(first, again) and not np.array_equal(first, second)


def test_bad_input_raises_value_error_naming_the_problem():
    with pytest.raises(ValueError, match="unknown task 'sparse-3'.*valid tasks: sparse-2, semi-sparse-4"):
        apes.CorridorMaze(task="sparse-3")
    env = apes.CorridorMaze()
    with pytest.raises(ValueError, match="before reset"):
        env.step(np.array([0.5], np.float32))
    env.reset(seed=0)
    with pytest.raises(ValueError, match="outside the action box"):
        env.step(np.array([1.5], np.float32))
    with pytest.raises(ValueError, match="the action has 2 values"):
        env.step(np.array([0.5, 0.5], np.float32))
    with pytest.raises(ValueError, match="NaN|outside"):
        env.step(np.array([np.nan], np.float32))
    # A refused action changes nothing: the episode goes on from where it was.
    while True:
        _, _, terminated, truncated, _ = env.step(np.array([0.0], np.float32))
        if terminated or truncated:
            break
    with pytest.raises(ValueError, match="after the episode ended"):
        env.step(np.array([0.0], np.float32))


def test_the_vector_env_steps_as_n_single_envs_and_resets_at_the_end():
    n = 6
    rng = np.random.default_rng(0)
    venv = apes.VectorCorridorMaze(n, task="sparse-2", seed=5)
    singles = [apes.CorridorMaze(task="sparse-2") for _ in range(n)]
    obs, _ = venv.reset()
    for i, e in enumerate(singles):
        o, _ = e.reset(seed=i)
        assert np.array_equal(obs[i], o)
    ends = 0
    for _ in range(70):  # more than two sparse-2 episodes (30 steps at most)
        actions = rng.uniform(0, 1, size=(n, 1)).astype(np.float32)
        obs, reward, terminated, truncated, info = venv.step(actions)
        assert obs.shape == (n, 5) and reward.shape == (n,) and terminated.dtype == bool
        for i, e in enumerate(singles):
            o, r, te, tr, _ = e.step(actions[i])
            assert np.array_equal(info["final_observation"][i], o)
            assert reward[i] == np.float32(r) and terminated[i] == te and truncated[i] == tr
            if te or tr:
                ends += 1
                o, _ = e.reset()
            assert np.array_equal(obs[i], o)
    assert ends >= 2 * n
    with pytest.raises(ValueError, match=r"shape \(6, 1\)"):
        venv.step(np.zeros((5, 1), np.float32))
    with pytest.raises(ValueError, match="needs at least one environment"):
        apes.VectorCorridorMaze(0)


def test_the_vector_experts_solve_sparse_2():
    venv = apes.VectorCorridorMaze(8, task="sparse-2", seed=1)
    venv.reset()
    total, solved = np.zeros(8), np.zeros(8)
    for _ in range(100):
        _, reward, terminated, _, _ = venv.step(venv.expert_actions())
        total += reward
        solved += terminated
    # Every episode of the expert ends solved (terminated) with the sparse reward 1.
    assert np.all(solved >= 2) and np.array_equal(total, solved)


def test_corridor_takes_its_reading_of_otherwise_by_name_and_refuses_bad_ones():
    # Two steps into corridor 3, then an action in the gap between its bins (a = (3 + 0.5) / 5):
    # the literal reading (the default) sends the agent back to the hallway, "stay" leaves it.
    deeper, gap = np.array([3.2 / 5], dtype=np.float32), np.array([3.5 / 5], dtype=np.float32)
    depth = {}
    for name, env in [("hallway", apes.CorridorMaze(task="sparse-2")),
                      ("stay", apes.CorridorMaze(task="sparse-2", otherwise="stay"))]:
        env.reset(seed=0)
        env.step(deeper)
        env.step(deeper)
        obs, *_ = env.step(gap)
        depth[name] = obs[3]
    assert depth == {"hallway": 0.0, "stay": 2.0}
    venv = apes.VectorCorridorMaze(2, task="sparse-2", seed=0, otherwise="stay", w=0.9)
    venv.reset()
    with pytest.raises(ValueError, match="otherwise is 'hallway'"):
        apes.CorridorMaze(otherwise="back")
    with pytest.raises(ValueError, match="w is the bins' width"):
        apes.VectorCorridorMaze(2, w=2)
    with pytest.raises(ValueError, match="corridor has no setting 'width'; valid settings: w"):
        apes.CorridorMaze(width=0.5)


@needs_stack
def test_stack_takes_its_settings_by_name_and_refuses_bad_ones():
    env = apes.Stack(task="blocks-4", expert_noise=0.0, friction=0.9)
    obs, _ = env.reset(seed=0)
    assert obs.shape == apes.Stack.observation_space.shape == (29,)
    assert apes.Stack.action_space.shape == (4,) and list(apes.Stack.action_space.low) == [-1] * 4
    assert env.horizon == 65 and apes.STACK_TRANSFER_TASKS == ["blocks-4"]
    assert len(apes.STACK_SOURCE_TASKS) == 6
    ret = 0.0
    while True:  # the noiseless expert stacks the four blocks
        _, r, terminated, truncated, _ = env.step(env.expert_action())
        ret += r
        if terminated or truncated:
            break
    assert terminated and env.success and ret == 4.0
    with pytest.raises(ValueError, match="no setting 'tube'; valid settings: expert_noise"):
        apes.Stack(tube=3)
    with pytest.raises(ValueError, match="expert_noise must be at least 0"):
        apes.Stack(expert_noise=-1)
    with pytest.raises(ValueError, match="substeps must be a whole number"):
        apes.Stack(substeps=2.5)
    with pytest.raises(ValueError, match="unknown task 'blocks-5' for Stack"):
        apes.Stack(task="blocks-5")


@needs_stack
def test_the_vector_stack_steps_as_single_stacks():
    # Stack starts every episode in the same state and its dynamics draw nothing: given the
    # same actions, each of the vector's environments is a single Stack.
    venv = apes.VectorStack(3, task="source-0-1", seed=2)
    singles = [apes.Stack(task="source-0-1") for _ in range(3)]
    obs, _ = venv.reset()
    for i, e in enumerate(singles):
        assert np.array_equal(obs[i], e.reset(seed=i)[0])
    rng = np.random.default_rng(1)
    for _ in range(5):
        actions = rng.uniform(-1, 1, size=(3, 4)).astype(np.float32)
        obs, reward, terminated, truncated, _ = venv.step(actions)
        for i, e in enumerate(singles):
            o, r, te, tr, _ = e.step(actions[i])
            assert np.array_equal(obs[i], o) and reward[i] == np.float32(r)
            assert (terminated[i], truncated[i]) == (te, tr)
    with pytest.raises(ValueError, match=r"shape \(3, 4\)"):
        venv.step(np.zeros((3, 1), np.float32))
