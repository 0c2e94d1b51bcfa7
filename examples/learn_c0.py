"""Learn a map (start, target) → C0 from random rollouts of dep_arm/Reach-v0, and test it on held-out targets.

    nice -n 10 .venv/bin/python examples/learn_c0.py --out docs/results      # a few minutes on 2 cores

The learner is a nearest-neighbour table filled by hindsight relabelling (HER for a one-step
episode): each training episode tries a random C0 from a start towards a random target, and
whatever it achieved — its closest point to that target — is, in hindsight, a target this C0
solves from this start. The table keeps (start, achieved goal, C0); the policy answers a new
target with the C0s of the entries nearest to it, tried in turn (the inverse map is not convex:
averaging neighbours' C0s fails, trying them works), at most --tries rollouts; an entry within ε of
the target is a sure success (its rollout passed within ε), the others are guesses.

Judged as inverse models are judged: on held-out targets, by executing the answers in the
environment and counting successes and the rollouts each answer needed — against the paper's grid
search on the same trials (its search steps are its rollouts to the first success). Training runs
through the batched vector env (``gym.make_vec``); the training rollouts are reported beside.
Starts are fixed (the reach protocol's, seed 0): DEP is chaotic in x0, so a C0 learnt from one start
says little about another, and the table is per start. Writes learn-c0.json and learn-c0.csv.
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

import dep_arm.envs  # noqa: F401  (registers the ids)
from dep_arm.envs import ReachEnv
from dep_arm.envs.problem import distance
from dep_arm.experiments.protocols import random_positions, reach_protocol
from dep_arm.search.search import search
from dep_arm.tasks import ReachTask

#: Seed stream of the held-out targets: not the protocol's streams (0-4), so never a training draw.
HELD_OUT_STREAM = 7


def train(start, rollouts: int, num_envs: int, seed: int):
    """(achieved goals (M, 3) [m], C0s (M, n, n)) of ``rollouts`` random-C0 episodes from ``start``."""
    vec = gym.make_vec("dep_arm/Reach-v0", num_envs=num_envs, start=start)
    vec.reset(seed=seed)
    rng = np.random.default_rng(seed)
    goals, actions = [], []
    for _ in range(-(-rollouts // num_envs)):
        C0s = rng.uniform(-1, 1, size=vec.action_space.shape)
        _, _, _, _, info = vec.step(C0s)
        goals.extend(o["achieved_goal"] for o in info["final_obs"])
        actions.extend(C0s)
    return np.array(goals[:rollouts]), np.array(actions[:rollouts])


def answer(env, table, target, tries: int):
    """Try the table's C0s nearest to ``target`` in turn: (solved, rollouts used). The tries are the
    env's own rollouts (``ReachEnv.step``'s kernel), run as one batch; the count is the position of
    the first success, as if they ran one at a time."""
    goals, C0s = table
    order = np.argsort(distance(goals, target), kind="stable")[:tries]
    env.reset(options={"target": target})
    x0 = np.repeat(env.unwrapped._x0[None], len(order), axis=0)
    out = env.unwrapped.problem.segments(x0, x0, x0, C0s[order], np.zeros(len(order)),
                                         np.repeat(np.asarray(target, float)[None], len(order), axis=0), env.steps,
                                         cycles=True)
    hits = np.flatnonzero(out["hit_step"] >= 0)
    return (True, int(hits[0]) + 1) if hits.size else (False, len(order))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("."))
    parser.add_argument("--starts", type=int, default=5)
    parser.add_argument("--targets", type=int, default=10, help="held-out targets per start")
    parser.add_argument("--table-sizes", type=int, nargs="+", default=[256, 1024, 4096],
                        help="training rollouts per start (the table's entries)")
    parser.add_argument("--tries", type=int, default=64, help="most rollouts per answer")
    parser.add_argument("--num-envs", type=int, default=64)
    args = parser.parse_args()
    t0 = time.perf_counter()
    probe = ReachEnv()
    arm = probe.problem.arm
    starts = reach_protocol(arm, 0, args.starts, 1).starts
    targets = random_positions(arm, args.targets, 0, HELD_OUT_STREAM)
    rows = []
    for i, start in enumerate(starts):
        table = train(start, max(args.table_sizes), args.num_envs, seed=100 + i)
        env = ReachEnv(arm=arm, start=start)
        for j, target in enumerate(targets):
            grid = search(arm, ReachTask(target=target), start)
            row = {"start_index": i, "target_index": j, "grid_found": grid.found, "grid_rollouts": grid.search_steps}
            for size in args.table_sizes:
                solved, used = answer(env, (table[0][:size], table[1][:size]), target, args.tries)
                nearest = float(distance(table[0][:size], target).min())
                row.update({f"table{size}_solved": solved, f"table{size}_rollouts": used if solved else None,
                            f"table{size}_nearest_m": round(nearest, 5)})
            rows.append(row)
            print(row, file=sys.stderr, flush=True)
    summary = {"command": "nice -n 10 python examples/learn_c0.py " + " ".join(sys.argv[1:]),
               "trials": len(rows), "starts": args.starts, "held_out_targets_per_start": args.targets,
               "tolerance_m": 0.01, "rollout_steps": 20000, "tries_per_answer": args.tries,
               "grid": {"solved": sum(r["grid_found"] for r in rows),
                        "rollouts_q25_q50_q75": np.percentile([r["grid_rollouts"] for r in rows if r["grid_found"]],
                                                              [25, 50, 75]).tolist()},
               "tables": {}}
    for size in args.table_sizes:
        used = [r[f"table{size}_rollouts"] for r in rows if r[f"table{size}_solved"]]
        both = [(r[f"table{size}_rollouts"], r["grid_rollouts"]) for r in rows
                if r[f"table{size}_solved"] and r["grid_found"]]
        summary["tables"][str(size)] = {
            "training_rollouts_per_start": size, "solved": len(used),
            "rollouts_q25_q50_q75": np.percentile(used, [25, 50, 75]).tolist() if used else None,
            "fewer_rollouts_than_grid": sum(a < b for a, b in both), "more_than_grid": sum(a > b for a, b in both),
            "nearest_entry_m_median": float(np.median([r[f"table{size}_nearest_m"] for r in rows]))}
    summary["elapsed_s"] = round(time.perf_counter() - t0, 1)
    args.out.mkdir(parents=True, exist_ok=True)
    with open(args.out / "learn-c0.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    (args.out / "learn-c0.json").write_text(json.dumps(summary, indent=1) + "\n")
    print(json.dumps(summary, indent=1))


if __name__ == "__main__":
    main()
