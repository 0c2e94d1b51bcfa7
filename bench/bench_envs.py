"""Rollouts per second of dep_arm/Reach-v0: one env, a loop of single envs, and the batched vector env.

    nice -n 10 .venv/bin/python bench/bench_envs.py [--steps 20000] [--num-envs 64] [--seconds 5]

An env step is one rollout (an episode) of ``--steps`` DEP steps from a random start towards a
random target, with uniformly random C0 actions (seeded), stopping at a hit or once the DEP state
repeats. Measured in one process, after a warm-up that compiles or loads the kernels: ReachEnv
stepped in a Python loop; gymnasium's SyncVectorEnv over N ReachEnvs (same-step autoreset); and
``gym.make_vec('dep_arm/Reach-v0', num_envs=N)`` (one SIMD kernel call per step). Prints one JSON
object: rollouts/s of each and the ratios against the single env and the loop, measured in the same
run (only ratios compare across machines; the machine is shared, so repeat to see the spread).
"""

from __future__ import annotations

import argparse
import json
import time

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, SyncVectorEnv

import dep_arm.envs  # noqa: F401  (registers the ids)
from dep_arm.envs import ReachEnv


def rate(step, batch: int, seconds: float) -> float:
    """Rollouts per second of ``step()`` (``batch`` rollouts a call), over at least ``seconds``."""
    calls, t0 = 0, time.perf_counter()
    while True:
        step()
        calls += 1
        elapsed = time.perf_counter() - t0
        if elapsed >= seconds and calls >= 3:
            return calls * batch / elapsed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20000)
    parser.add_argument("--num-envs", type=int, default=64)
    parser.add_argument("--seconds", type=float, default=5.0)
    args = parser.parse_args()
    N, rng = args.num_envs, np.random.default_rng(0)

    single = ReachEnv(steps=args.steps)
    single.reset(seed=0)

    def step_single():
        single.step(rng.uniform(-1, 1, (2, 2)))
        single.reset()

    loop = SyncVectorEnv([lambda: ReachEnv(steps=args.steps) for _ in range(N)], autoreset_mode=AutoresetMode.SAME_STEP)
    loop.reset(seed=0)
    vec = gym.make_vec("dep_arm/Reach-v0", num_envs=N, steps=args.steps)
    vec.reset(seed=0)
    for step in (step_single, lambda: loop.step(rng.uniform(-1, 1, (N, 2, 2))),
                 lambda: vec.step(rng.uniform(-1, 1, (N, 2, 2)))):
        step()  # warm-up: compile or load the kernels
    rates = {"single_env": rate(step_single, 1, args.seconds),
             f"loop_of_{N}_single_envs": rate(lambda: loop.step(rng.uniform(-1, 1, (N, 2, 2))), N, args.seconds),
             f"vector_env_{N}": rate(lambda: vec.step(rng.uniform(-1, 1, (N, 2, 2))), N, args.seconds)}
    single_rate, loop_rate = rates["single_env"], rates[f"loop_of_{N}_single_envs"]
    print(json.dumps({"rollout_steps": args.steps, "num_envs": N, "rollouts_per_s": {k: round(v, 1) for k, v in
                                                                                     rates.items()},
                      "vector_over_single": round(rates[f"vector_env_{N}"] / single_rate, 2),
                      "vector_over_loop": round(rates[f"vector_env_{N}"] / loop_rate, 2),
                      "loop_over_single": round(loop_rate / single_rate, 2)}, indent=1))


if __name__ == "__main__":
    main()
