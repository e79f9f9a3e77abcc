"""apes from Python: the toolkit's C++ environments with Gymnasium's interface (docs/python.md).

    import apes
    env = apes.CorridorMaze(task="sparse-2")
    obs, info = env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(env.expert_action())

    venv = apes.VectorCorridorMaze(1024, task="sparse-2", seed=0)
    obs, info = venv.reset()
    obs, reward, terminated, truncated, info = venv.step(actions)   # actions: (1024, 1) float32

    env = apes.Stack(task="blocks-4", expert_noise=0.1)   # when the build has Bullet (HAS_STACK)

Observations and actions are float32 NumPy arrays. A bad action, task, setting or call order
raises ValueError naming the problem. If gymnasium is importable, the environments are
registered as "apes/CorridorMaze-v0", "apes/Pendulum-v0" (and "apes/Stack-v0") through
gymnasium.Env adapters; apes does not need gymnasium.
"""

import csv
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from typing import Callable, Dict, Optional, Tuple

import numpy as np

from . import _apes
from ._apes import (CORRIDOR_TRANSFER_TASKS, HAS_STACK, CorridorMaze, CorridorPolicy, Error,
                    Pendulum, VectorCorridorMaze)

__version__ = _apes.__version__
__all__ = ["Box", "CorridorMaze", "Pendulum", "VectorCorridorMaze", "CORRIDOR_TRANSFER_TASKS",
           "HAS_STACK", "Error", "Run", "load_run", "bc", "transfer", "run", "Progress",
           "command", "CorridorPolicy", "load_policy"]
if HAS_STACK:
    from ._apes import STACK_SOURCE_TASKS, STACK_TRANSFER_TASKS, Stack, StackPolicy, VectorStack

    __all__ += ["Stack", "VectorStack", "StackPolicy", "STACK_TRANSFER_TASKS",
                "STACK_SOURCE_TASKS"]


@dataclass(frozen=True)
class Box:
    """A box space as Gymnasium describes one: shape, bounds (None: unbounded) and dtype."""

    shape: Tuple[int, ...]
    low: Optional[np.ndarray] = None
    high: Optional[np.ndarray] = None
    dtype: type = np.float32

    def contains(self, x) -> bool:
        x = np.asarray(x)
        if x.shape != self.shape:
            return False
        if self.low is not None and np.any(x < self.low):
            return False
        return not (self.high is not None and np.any(x > self.high))

    def sample(self, rng: np.random.Generator) -> np.ndarray:
        """A uniform draw inside the bounds (a bounded box only)."""
        if self.low is None:
            raise ValueError("cannot sample an unbounded box")
        return rng.uniform(self.low, self.high, size=self.shape).astype(self.dtype)


def _box(d) -> Box:
    low = np.asarray(d["low"], dtype=np.float32) if "low" in d else None
    high = np.asarray(d["high"], dtype=np.float32) if "high" in d else None
    return Box(tuple(d["shape"]), low, high)


_ENVS = [CorridorMaze, Pendulum] + ([Stack] if HAS_STACK else [])
for _cls in _ENVS:
    _cls.observation_space = _box(_cls.observation_box)
    _cls.action_space = _box(_cls.action_box)
for _vec, _single in [(VectorCorridorMaze, CorridorMaze)] + (
        [(VectorStack, Stack)] if HAS_STACK else []):
    _vec.single_observation_space = _single.observation_space
    _vec.single_action_space = _single.action_space

@dataclass
class Run:
    """A finished run of `apes bc`, `apes transfer` or `apes run`, as load_run() reads it."""

    path: str
    config: dict  # config.json: every hyperparameter the run used
    result: Optional[dict]  # result.json (None while the run has not finished)
    info: dict  # run.json: the command, the build, the machine
    metrics: Dict[str, np.ndarray] = field(default_factory=dict)  # metrics.csv, one array a column
    curve: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))  # (env steps, return) rows


def load_run(path) -> Run:
    """Reads a run folder: its config, result and run files, its metrics.csv as one float64 array
    per column, and a stage-2 run's learning curve as an (n, 2) array. A folder that is not a run
    raises ValueError naming the missing file."""
    path = os.fspath(path)

    def read(name, required=True):
        p = os.path.join(path, name)
        if not os.path.exists(p):
            if required:
                raise ValueError(f"{path} is not an apes run: it has no {name}")
            return None
        with open(p, encoding="utf-8") as f:
            try:
                return json.load(f)
            except json.JSONDecodeError as e:
                raise ValueError(f"{p}: not valid JSON ({e})") from None

    run = Run(path, read("config.json"), read("result.json", required=False),
              read("run.json", required=False) or {})
    metrics = os.path.join(path, "metrics.csv")
    if os.path.exists(metrics):
        with open(metrics, newline="", encoding="utf-8") as f:
            rows = list(csv.reader(f))
        if rows:
            columns = list(zip(*rows[1:])) if len(rows) > 1 else [() for _ in rows[0]]
            run.metrics = {name: np.array(col, dtype=np.float64)
                           for name, col in zip(rows[0], columns)}
    if run.result and "curve" in run.result:
        run.curve = np.array(run.result["curve"], dtype=np.float64).reshape(-1, 2)
    return run


@dataclass
class Progress:
    """What a progress callback sees: done of total (stage 2: env steps; stage 1: the command's
    update counter, NaN until its first progress line), the seconds since the call began, and
    the last row of the run's metrics.csv (stage 2; empty before the first)."""

    done: float
    total: float
    seconds: float
    metrics: Dict[str, float]


def command() -> str:
    """The `apes` executable the training calls run: $APES_BIN/apes, else the build's bin/ beside
    this package (build/python/apes -> build/bin/apes), else `apes` on the PATH."""
    candidates = []
    if os.environ.get("APES_BIN"):
        candidates.append(os.path.join(os.environ["APES_BIN"], "apes"))
    here = os.path.dirname(os.path.abspath(__file__))
    candidates.append(os.path.join(here, "..", "..", "bin", "apes"))
    for c in candidates:
        if os.access(c, os.X_OK):
            return os.path.normpath(c)
    found = shutil.which("apes")
    if found is None:
        raise RuntimeError("the apes command was not found: build it (APES_BUILD_EXAMPLES) or set "
                           "APES_BIN to the folder that holds it")
    return found


def _args(options: dict, overrides: dict) -> list:
    args = []
    for key, value in options.items():
        if value is None or value is False:
            continue
        flag = "--" + key.replace("_", "-")
        if value is True:
            args.append(flag)
        elif isinstance(value, (list, tuple)):
            for v in value:
                args += [flag, str(v)]
        else:
            args += [flag, str(value)]
    for key, value in overrides.items():
        if isinstance(value, bool):
            value = "true" if value else "false"
        elif isinstance(value, (list, tuple)):
            value = json.dumps(list(value))
        args += ["--set", f"{key}={value}"]
    return args


def _last_metrics(out):
    path = os.path.join(out, "metrics.csv")
    try:
        with open(path, newline="", encoding="utf-8") as f:
            rows = list(csv.reader(f))
    except OSError:
        return {}
    if len(rows) < 2 or len(rows[-1]) != len(rows[0]):
        return {}
    try:
        return {k: float(v) for k, v in zip(rows[0], rows[-1])}
    except ValueError:
        return {}


def _total(out):
    try:
        with open(os.path.join(out, "config.json"), encoding="utf-8") as f:
            config = json.load(f)
    except (OSError, ValueError):
        return float("nan")
    return float(config.get("env_steps", config.get("episodes", float("nan"))))


_PROGRESS = re.compile(r"(\d+)/(\d+)\s")


def _train(sub: str, out, options: dict, overrides: dict,
           progress: Optional[Callable[[Progress], None]], poll: float) -> Run:
    out = os.fspath(out)
    bar = None
    if progress is True:  # a bar: tqdm's when it is importable, else a line on stderr
        bar = _progress_bar(f"apes {sub} {os.path.basename(os.path.normpath(out))}")
        progress = bar.update_to
    try:
        return _train_child(sub, out, options, overrides, progress, poll)
    finally:
        if bar is not None:
            bar.close()


def _train_child(sub, out, options, overrides, progress, poll) -> Run:
    threads = options.pop("threads", None)
    argv = [command()] + ([] if threads is None else ["--threads", str(threads)]) + [sub]
    argv += _args(dict(options, out=out), overrides)
    start = time.monotonic()
    lines = []  # the command's stderr: its progress lines and, on failure, its message
    with subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                          text=True) as child:
        def read():
            for line in child.stderr:
                lines.append(line)

        reader = threading.Thread(target=read, daemon=True)
        reader.start()
        try:
            while True:
                try:
                    child.wait(timeout=poll)
                    break
                except subprocess.TimeoutExpired:
                    pass
                if progress is not None:
                    progress(_progress_now(sub, out, lines, start))
        except BaseException:
            # Ctrl-C, or an exception from the progress callback: the command stops at once and
            # says where its last good state is (resume=True goes on from it).
            child.send_signal(signal.SIGINT)
            child.wait()
            raise
        reader.join()
    if child.returncode != 0:
        said = [line.strip() for line in lines
                if line.strip() and not line.startswith("Run with --help")]
        errors = [line for line in said if ": error: " in line or "interrupted" in line]
        message = (errors or said or ["(no message)"])[-1].split(": error: ", 1)[-1]
        if child.returncode == 2:  # bad input: the command's usage or input error
            raise ValueError(message)
        raise RuntimeError(f"apes {sub} failed (exit {child.returncode}): {message}")
    if progress is not None:
        p = _progress_now(sub, out, lines, start)
        progress(Progress(p.total, p.total, p.seconds, p.metrics))
    return load_run(out) if os.path.isfile(os.path.join(out, "config.json")) else None


def _progress_now(sub, out, lines, start):
    """Stage 2: env steps done of the total from metrics.csv, which the run writes as it trains.
    Stage 1: the command's own counter (its updates) from its last progress line, which it prints
    every 10 s (NaN of NaN before the first)."""
    m = _last_metrics(out)
    if sub == "transfer":
        return Progress(m.get("env_steps", 0.0), _total(out), time.monotonic() - start, m)
    done = total = float("nan")
    for line in reversed(lines[-20:]):
        found = _PROGRESS.search(line)
        if found:
            done, total = float(found.group(1)), float(found.group(2))
            break
    return Progress(done, total, time.monotonic() - start, m)


def bc(env="corridor", preset="quick", seed=0, out=None, *, config=None, env_set=(),
       resume=False, overwrite=False, threads=None, progress=None, poll=0.5, **overrides) -> Run:
    """Stage 1 (`apes bc`) into `out`; returns its Run. Keyword overrides are config keys
    (`lr=1e-3` is `--set lr=1e-3`); a bad key or value raises ValueError with the command's
    message. `progress(Progress)` is called every `poll` seconds while it trains; progress=True
    draws a bar instead (tqdm's when tqdm is importable, else one line on stderr). Ctrl-C stops
    the run with its last training state kept: `bc(..., resume=True)` goes on from it.
    `threads`: the command's --threads (threads of the matrix products; its default is 1)."""
    if out is None:
        raise ValueError("give out=DIR, the run's folder")
    return _train("bc", out, dict(env=env, preset=preset, seed=seed, config=config,
                                  env_set=list(env_set), resume=resume, overwrite=overwrite,
                                  threads=threads),
                  overrides, progress, poll)


def transfer(env="corridor", task=None, method="apes", from_=None, preset="quick", seed=0,
             out=None, *, config=None, env_set=(), resume=False, overwrite=False,
             pretrained_high_level=False, threads=None, progress=None, poll=0.5,
             **overrides) -> Run:
    """Stage 2 (`apes transfer`) of `method` on `task` from the stage-1 run `from_` (a folder or
    a Run) into `out`; returns its Run. Options, overrides, errors, progress and Ctrl-C as bc()."""
    if out is None:
        raise ValueError("give out=DIR, the run's folder")
    if isinstance(from_, Run):
        from_ = from_.path
    return _train("transfer", out, {"env": env, "task": task, "method": method, "from": from_,
                                    "preset": preset, "seed": seed, "config": config,
                                    "env_set": list(env_set), "resume": resume,
                                    "overwrite": overwrite,
                                    "pretrained_high_level": pretrained_high_level,
                                    "threads": threads},
                  overrides, progress, poll)


def run(env="corridor", task=None, methods=("apes",), preset="quick", seed=0, out=None, *,
        env_set=(), overwrite=False, threads=None, poll=0.5) -> dict:
    """Both stages (`apes run`): one stage-1 run shared by `methods`, each transferred to `task`,
    with the command's table. Returns {"bc": Run, method: Run, ...} from the folders it writes
    into `out` (finished runs there are reused, interrupted ones continued, as the command does).
    It takes no config overrides (the command takes none): use bc() and transfer() for those."""
    if out is None:
        raise ValueError("give out=DIR, the runs' folder")
    if isinstance(methods, str):
        methods = [methods]
    _train("run", out, {"env": env, "task": task, "method": list(methods), "preset": preset,
                        "seed": seed, "env_set": list(env_set), "overwrite": overwrite,
                        "threads": threads},
           {}, None, poll)
    runs = {}
    for name in sorted(os.listdir(out)):
        folder = os.path.join(out, name)
        if os.path.isfile(os.path.join(folder, "config.json")):
            runs[name] = load_run(folder)
    return runs


def load_policy(path, from_=None):
    """The trained policy of a finished stage-2 run (its checkpoint/) on CorridorMaze or Stack,
    acting as the trainer acts: `policy.act(observations, actions, deterministic=False, seed=0)`
    gives the action after an observation history of shape (t + 1, obs) and the t actions taken,
    or (n, d) actions for a batch of n histories of shape (n, t + 1, obs) and (n, t, d) (history
    i draws from seed's stream i, so history 0 acts as a single history would); and
    `policy.evaluate()` repeats the run's final evaluation, a dict of return_mean, return_std,
    success_rate and eval_episodes as result.json reports them. A method that reuses stage 1's
    modules reads them from the stage-1 run that run.json names (a sweep's relative name is looked
    up in the folders above the run), or from `from_` if it has moved
    (the fingerprint run.json recorded must match). A Stack run acts in the settings it was made
    with (run.json's env_settings)."""
    path = os.fspath(path)
    if isinstance(from_, Run):
        from_ = from_.path
    from_ = "" if from_ is None else os.fspath(from_)
    info = os.path.join(path, "run.json")
    env = None
    if os.path.isfile(info):
        with open(info, encoding="utf-8") as f:
            try:
                env = json.load(f).get("env")
            except (json.JSONDecodeError, AttributeError):
                raise ValueError(f"{info}: not a stage-2 run's run.json") from None
    if env == "stack":
        if not HAS_STACK:
            raise ValueError(f"{path} is a Stack run; this build of apes has no Stack domain "
                             "(configure with APES_WITH_STACK=ON and Bullet)")
        return StackPolicy(path, from_)
    return CorridorPolicy(path, from_)


class _TextBar:
    """progress=True without tqdm: one line on stderr, rewritten."""

    def __init__(self, desc):
        self.desc, self.n, self.total = desc, 0.0, None

    def update_to(self, p):
        self.n, self.total = p.done, p.total
        if p.total == p.total and p.done == p.done:  # not NaN
            sys.stderr.write(f"\r{self.desc}: {p.done:.0f}/{p.total:.0f}  {p.seconds:.0f} s")
        else:
            sys.stderr.write(f"\r{self.desc}: starting  {p.seconds:.0f} s")
        sys.stderr.flush()

    def close(self):
        sys.stderr.write("\n")


class _TqdmBar:
    def __init__(self, tqdm, desc):
        self.bar = tqdm(desc=desc, total=None, unit="step")

    def update_to(self, p):
        if p.total == p.total and self.bar.total != p.total:
            self.bar.total = p.total
        if p.done == p.done:
            self.bar.update(p.done - self.bar.n)

    def close(self):
        self.bar.close()


def _progress_bar(desc):
    """A tqdm bar when tqdm is importable, else a plain line on stderr."""
    try:
        from tqdm import tqdm
    except ImportError:
        return _TextBar(desc)
    return _TqdmBar(tqdm, desc)


def _gym_adapter(gym, cls):
    """A gymnasium.Env around one of apes's environments (gymnasium's make wraps only Envs)."""

    def space(box):
        low = -np.inf if box.low is None else box.low
        high = np.inf if box.high is None else box.high
        return gym.spaces.Box(low=low, high=high, shape=box.shape, dtype=np.float32)

    class Adapter(gym.Env):
        metadata = {"render_modes": []}
        observation_space = space(cls.observation_space)
        action_space = space(cls.action_space)

        def __init__(self, **kwargs):
            self.env = cls(**kwargs)

        def reset(self, *, seed=None, options=None):
            super().reset(seed=seed)
            return self.env.reset(seed=seed)

        def step(self, action):
            return self.env.step(np.asarray(action, dtype=np.float32))

    Adapter.__name__ = Adapter.__qualname__ = "Gym" + cls.__name__
    return Adapter


def _register_with_gymnasium():
    """Registers apes/<Env>-v0 with gymnasium, when it is importable; the adapters are
    apes.gym_envs[<Env>]. Returns the ids registered."""
    try:
        import gymnasium as gym
        from gymnasium.envs.registration import register
    except ImportError:
        return []
    ids = []
    for cls in _ENVS:
        gym_envs[cls.__name__] = _gym_adapter(gym, cls)
        env_id = f"apes/{cls.__name__}-v0"
        # The class itself: gymnasium takes a callable entry point as well as "module:attr".
        register(id=env_id, entry_point=gym_envs[cls.__name__])
        ids.append(env_id)
    return ids


gym_envs = {}  # the gymnasium adapters by name, once registered
_register_with_gymnasium()
