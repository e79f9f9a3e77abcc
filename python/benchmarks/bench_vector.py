"""Stepping speed of the Python environments (issue 35's targets; a benchmark, not a test).

    PYTHONPATH=<build>/python /usr/bin/python3 python/benchmarks/bench_vector.py [n] [calls]

Prints CorridorMaze environment steps per second for n environments stepped by
VectorCorridorMaze (actions drawn in NumPy beforehand, one call per batch step), and the time of
one step() call of a single CorridorMaze (the per-call overhead), each the median of 5 rounds.
"""

import statistics
import sys
import time

import numpy as np

import apes


def vector_steps_per_second(n, calls):
    venv = apes.VectorCorridorMaze(n, task="sparse-2", seed=0)
    venv.reset()
    actions = np.random.default_rng(0).uniform(0, 1, size=(calls, n, 1)).astype(np.float32)
    start = time.perf_counter()
    for c in range(calls):
        venv.step(actions[c])
    return n * calls / (time.perf_counter() - start)


def single_step_seconds(calls):
    env = apes.CorridorMaze(task="semi-sparse-4")
    env.reset(seed=0)
    actions = np.random.default_rng(1).uniform(0, 1, size=(calls, 1)).astype(np.float32)
    start = time.perf_counter()
    done = 0
    for c in range(calls):
        _, _, terminated, truncated, _ = env.step(actions[c])
        if terminated or truncated:
            env.reset()
            done += 1
    return (time.perf_counter() - start) / calls


def main():
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 1024
    calls = int(sys.argv[2]) if len(sys.argv) > 2 else 2000
    vec = statistics.median(vector_steps_per_second(n, calls) for _ in range(5))
    one = statistics.median(single_step_seconds(20000) for _ in range(5))
    print(f"VectorCorridorMaze, {n} envs: {vec / 1e6:.1f} million env steps/s (median of 5)")
    print(f"CorridorMaze.step, one env: {one * 1e6:.2f} us per call (median of 5)")


if __name__ == "__main__":
    main()
