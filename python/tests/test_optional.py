"""What apes does with the optional packages it does not need: gymnasium (registration through
gymnasium.Env adapters) and tqdm (progress=True). Neither is a Debian package of this machine,
so each is replaced by a minimal stand-in with the part of its interface apes uses; the
behaviour without them (nothing registered, a plain progress line) is tested as it is."""

import sys
import types

import numpy as np
import pytest

import apes


class _Box:
    def __init__(self, low, high, shape, dtype):
        self.low = np.broadcast_to(np.asarray(low, dtype), shape)
        self.high = np.broadcast_to(np.asarray(high, dtype), shape)
        self.shape, self.dtype = shape, dtype


class _Env:
    def reset(self, *, seed=None, options=None):
        self.seeded = seed


@pytest.fixture
def fake_gymnasium(monkeypatch):
    registered = {}
    gym = types.ModuleType("gymnasium")
    gym.Env = _Env
    gym.spaces = types.SimpleNamespace(Box=_Box)
    envs = types.ModuleType("gymnasium.envs")
    registration = types.ModuleType("gymnasium.envs.registration")
    registration.register = lambda id, entry_point, **kw: registered.__setitem__(id, entry_point)
    envs.registration = registration
    gym.envs = envs
    for name, module in [("gymnasium", gym), ("gymnasium.envs", envs),
                         ("gymnasium.envs.registration", registration)]:
        monkeypatch.setitem(sys.modules, name, module)
    return registered


def test_without_gymnasium_nothing_is_registered(monkeypatch):
    monkeypatch.setitem(sys.modules, "gymnasium", None)  # import gymnasium raises ImportError
    assert apes._register_with_gymnasium() == []


def test_with_gymnasium_each_environment_is_registered_as_a_gymnasium_env(fake_gymnasium):
    ids = apes._register_with_gymnasium()
    want = ["apes/CorridorMaze-v0", "apes/Pendulum-v0"] + (["apes/Stack-v0"] if apes.HAS_STACK
                                                           else [])
    assert ids == want and sorted(fake_gymnasium) == sorted(want)
    # The entry point is the adapter, a gymnasium.Env with gymnasium's spaces.
    cls = fake_gymnasium["apes/CorridorMaze-v0"]
    assert cls is apes.gym_envs["CorridorMaze"] and issubclass(cls, _Env)
    assert cls.action_space.shape == (1,) and cls.action_space.high[0] == 1.0
    assert np.isinf(cls.observation_space.high).all()
    env = cls(task="semi-sparse-4")
    obs, info = env.reset(seed=4)
    assert env.seeded == 4  # gymnasium.Env.reset saw the seed (its np_random)
    assert np.array_equal(obs, apes.CorridorMaze(task="semi-sparse-4").reset(seed=4)[0])
    obs, reward, terminated, truncated, info = env.step([0.5])  # a list is an action too
    assert obs.shape == (5,) and isinstance(terminated, bool)


def test_progress_true_draws_tqdm_s_bar_when_tqdm_is_importable(tmp_path, monkeypatch):
    bars = []

    class Tqdm:
        def __init__(self, desc, total, unit):
            self.desc, self.total, self.n, self.closed = desc, total, 0, False
            bars.append(self)

        def update(self, k):
            self.n += k

        def close(self):
            self.closed = True

    monkeypatch.setitem(sys.modules, "tqdm", types.SimpleNamespace(tqdm=Tqdm))
    stage1 = apes.bc(preset="smoke", seed=0, out=tmp_path / "bc", progress=True, poll=0.05)
    run = apes.transfer(task="sparse-2", from_=stage1, preset="smoke", seed=0,
                        out=tmp_path / "apes", progress=True, poll=0.02)
    assert len(bars) == 2 and all(b.closed for b in bars)
    assert bars[1].desc == "apes transfer apes"
    assert bars[1].total == run.config["env_steps"] == bars[1].n


def test_progress_true_without_tqdm_writes_one_line(tmp_path, monkeypatch, capfd):
    monkeypatch.setitem(sys.modules, "tqdm", None)
    apes.bc(preset="smoke", seed=0, out=tmp_path / "bc", progress=True, poll=0.05)
    err = capfd.readouterr().err
    assert "\rapes bc bc:" in err and err.endswith("\n")
