"""The continuous C0 search (CMA-ES) against the grid and Sobol on the reach and circle protocols.

    nice -n 10 .venv/bin/python bench/continuous_search.py --out docs/results     # a few minutes, 2 cores

For the paper's arm (urdf/planar_2dof) and the 3-joint arm (urdf/planar_3dof): the reach protocol
(5 random starts × 5 random targets, ε = 0.01 m) and the circle protocol (4 starts × 4 radii,
ε = 0.01 m²) of :mod:`dep_arm.experiments.protocols`, seed 0, each trial searched by every sampler
with the same budget of 4,096 rollouts of 20,000 steps ("first" objective: stop at the first
verified success). The grid is the paper's 8^4 for 2 joints; for 3 joints 8^9 candidates do not fit,
so the grid is left out and the fixed-order baseline is Sobol (the default there). CMA-ES runs with
--seeds (several per trial: its order is random, so one seed is one draw).

Writes continuous-search.csv (one row per arm, task, trial, sampler and seed),
continuous-search.json (the summaries and the command) and continuous-search.png (the fraction of
trials solved against the rollouts spent, per sampler). The estimand per (arm, task, sampler):
successes in the budget and the quartiles of the rollouts to the first success over the trials it
solved; the paired comparison: per trial solved by both, log2(cmaes / baseline rollouts), its median
with a 95 % bootstrap interval that resamples starts (trials sharing a start are dependent).
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
import time
from pathlib import Path

import numpy as np

from dep_arm.experiments.protocols import circle_protocol, reach_protocol
from dep_arm.kinematics import Arm
from dep_arm.kinematics.urdf import bundled_urdf_dir
from dep_arm.search.samplers import make_sampler
from dep_arm.search.search import make_circle_task, search, start_pose
from dep_arm.tasks import ReachTask

ARMS = {"planar_2dof": "planar_2dof/planar_2dof.urdf", "planar_3dof": "planar_3dof/planar_3dof.urdf"}
BUDGET = 4096
FIELDS = ["arm", "task", "trial", "start_index", "goal_index", "sampler", "seed", "found", "search_steps",
          "hit_step", "best_error", "restarts", "elapsed_s"]


def trials(arm, task, seed, n_starts, n_goals):
    """(trial, start index, goal index, start, task, q_start) of the protocol."""
    if task == "reach":
        protocol = reach_protocol(arm, seed, n_starts, n_goals)
        for k, (i, j, s, g) in enumerate(protocol.pairs()):
            yield k, i, j, s, ReachTask(target=g, tolerance=0.01)
    else:
        protocol = circle_protocol(arm, seed, n_starts, n_goals)
        for k, (i, j, s, r) in enumerate(protocol.pairs()):
            yield k, i, j, s, make_circle_task(arm, start_pose(arm, s), r, tolerance=0.01)


def samplers_for(arm, cmaes_seeds):
    """(name, seed, sampler factory) for the arm: the grid (2 joints) or Sobol, and CMA-ES per seed."""
    out = []
    if arm.n_joints <= 2:
        out.append(("grid", 0, lambda: make_sampler("grid", arm.n_joints)))
    out.append(("sobol", 0, lambda: make_sampler("sobol", arm.n_joints, candidates=BUDGET, seed=0)))
    for s in cmaes_seeds:
        out.append(("cmaes", s, lambda s=s: make_sampler("cmaes", arm.n_joints, candidates=BUDGET, seed=s)))
    return out


def bootstrap_median(values, clusters, rng, draws=2000):
    """95 % interval of the median of ``values``, resampling whole clusters (starts)."""
    values, clusters = np.asarray(values, float), np.asarray(clusters)
    ids = np.unique(clusters)
    groups = [values[clusters == c] for c in ids]
    stats = []
    for _ in range(draws):
        pick = rng.integers(len(ids), size=len(ids))
        stats.append(np.median(np.concatenate([groups[p] for p in pick])))
    return [float(np.percentile(stats, 2.5)), float(np.percentile(stats, 97.5))]


def quartiles(a):
    return [float(v) for v in np.percentile(a, [25, 50, 75])] if len(a) else None


def summarise(rows, cmaes_seeds):
    rng = np.random.default_rng(0)
    out = []
    for arm in ARMS:
        for task in ("reach", "circle"):
            part = [r for r in rows if r["arm"] == arm and r["task"] == task]
            if not part:
                continue
            n_trials = len({r["trial"] for r in part})
            entry = {"arm": arm, "task": task, "trials": n_trials, "samplers": {}, "paired": {}}
            names = sorted({r["sampler"] for r in part}, key=["grid", "sobol", "cmaes"].index)
            for name in names:
                mine = [r for r in part if r["sampler"] == name]
                found = [r for r in mine if r["found"]]
                steps = np.array([r["search_steps"] for r in found], float)
                hits = np.array([r["hit_step"] for r in found], float)
                entry["samplers"][name] = {
                    "runs": len(mine), "successes": len(found),
                    "rollouts_to_success_q25_q50_q75": quartiles(steps), "hit_step_q25_q50_q75": quartiles(hits),
                    "elapsed_s_total": round(sum(r["elapsed_s"] for r in mine), 2)}
            for base in (b for b in ("grid", "sobol") if b in names):
                ratios, clusters, wins, losses, only_c, only_b = [], [], 0, 0, 0, 0
                for r in (r for r in part if r["sampler"] == "cmaes"):
                    b = next(x for x in part if x["sampler"] == base and x["trial"] == r["trial"])
                    if r["found"] and b["found"]:
                        ratios.append(np.log2(r["search_steps"] / b["search_steps"]))
                        clusters.append(r["start_index"])
                        wins += r["search_steps"] < b["search_steps"]
                        losses += r["search_steps"] > b["search_steps"]
                    only_c += r["found"] and not b["found"]
                    only_b += b["found"] and not r["found"]
                ci = bootstrap_median(ratios, clusters, rng) if len(ratios) > 1 else None
                entry["paired"][f"cmaes_vs_{base}"] = {
                    "pairs_both_found": len(ratios), "cmaes_fewer_rollouts": int(wins),
                    "cmaes_more_rollouts": int(losses), "found_by_cmaes_only": int(only_c),
                    "found_by_baseline_only": int(only_b),
                    "median_log2_ratio": float(np.median(ratios)) if ratios else None,
                    "median_log2_ratio_ci95_by_start": ci,
                    "note": f"per CMA-ES seed ({len(cmaes_seeds)}) × trial; log2 < 0: CMA-ES needed fewer rollouts"}
            out.append(entry)
    return out


def figure(rows, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = [(a, t) for a in ARMS for t in ("reach", "circle") if any(r["arm"] == a and r["task"] == t for r in rows)]
    fig, axes = plt.subplots(1, len(panels), figsize=(4 * len(panels), 3.4), sharey=True)
    colours = {"grid": "tab:blue", "sobol": "tab:green", "cmaes": "tab:red"}
    for ax, (arm, task) in zip(np.atleast_1d(axes), panels):
        part = [r for r in rows if r["arm"] == arm and r["task"] == task]
        for name in ("grid", "sobol", "cmaes"):
            mine = [r for r in part if r["sampler"] == name]
            if not mine:
                continue
            steps = np.sort([r["search_steps"] for r in mine if r["found"]])
            x = np.concatenate([[1], steps, [BUDGET]])
            y = np.concatenate([[0], np.arange(1, len(steps) + 1), [len(steps)]]) / len(mine)
            seeds = len({r["seed"] for r in mine})
            ax.step(x, y, where="post", color=colours[name],
                    label=f"{name}{f' ({seeds} seeds)' if seeds > 1 else ''}: {len(steps)}/{len(mine)}")
        ax.set_xscale("log")
        ax.set_xlim(1, BUDGET)
        ax.set_title(f"{task}, {arm}")
        ax.set_xlabel("rollouts to the first success")
        ax.legend(loc="upper left", fontsize=8)
    np.atleast_1d(axes)[0].set_ylabel("fraction of trials solved")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def markdown(summary) -> str:
    """The table of continuous-search.md from the summary."""
    def q(v):
        return "–" if v is None else f"{v[1]:g} ({v[0]:g}–{v[2]:g})"

    lines = ["| arm | task | sampler | solved | rollouts to the first success, median (IQR) | hit step, median (IQR) |"
             " search time [s] |", "|---|---|---|---|---|---|---|"]
    for entry in summary["results"]:
        for name, r in entry["samplers"].items():
            lines.append(f"| {entry['arm']} | {entry['task']} | {name} | {r['successes']}/{r['runs']} | "
                         f"{q(r['rollouts_to_success_q25_q50_q75'])} | {q(r['hit_step_q25_q50_q75'])} | "
                         f"{r['elapsed_s_total']:g} |")
    lines += ["", "| arm | task | comparison | both solved | CMA-ES fewer / more rollouts | solved by CMA-ES only /"
              " baseline only | median log2(CMA-ES / baseline) [95 % CI by start] |", "|---|---|---|---|---|---|---|"]
    for entry in summary["results"]:
        for name, p in entry["paired"].items():
            ci = p["median_log2_ratio_ci95_by_start"]
            med = "–" if p["median_log2_ratio"] is None else f"{p['median_log2_ratio']:+.2f}"
            lines.append(f"| {entry['arm']} | {entry['task']} | {name.replace('_', ' ')} | {p['pairs_both_found']} | "
                         f"{p['cmaes_fewer_rollouts']} / {p['cmaes_more_rollouts']} | {p['found_by_cmaes_only']} / "
                         f"{p['found_by_baseline_only']} | {med}"
                         f"{'' if ci is None else f' [{ci[0]:+.2f}, {ci[1]:+.2f}]'} |")
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("."))
    parser.add_argument("--starts", type=int, default=5, help="reach: random starts")
    parser.add_argument("--goals", type=int, default=5, help="reach: random targets per start")
    parser.add_argument("--circle-starts", type=int, default=4)
    parser.add_argument("--circle-radii", type=int, default=4)
    parser.add_argument("--cmaes-seeds", type=int, nargs="+", default=[0, 1])
    parser.add_argument("--arms", nargs="+", default=list(ARMS), choices=list(ARMS))
    parser.add_argument("--tables-only", action="store_true",
                        help="rewrite continuous-search-table.md and the figure from the CSV and JSON in --out")
    args = parser.parse_args()
    if args.tables_only:
        with open(args.out / "continuous-search.csv") as f:
            rows = [{k: (v == "True" if k == "found" else int(v) if k in ("trial", "start_index", "goal_index", "seed")
                         else (int(v) if v else None) if k in ("search_steps", "hit_step") else
                         float(v) if k in ("best_error", "elapsed_s") else v) for k, v in r.items()}
                    for r in csv.DictReader(f)]
        summary = json.loads((args.out / "continuous-search.json").read_text())
        summary["results"] = summarise(rows, summary["protocol"]["cmaes_seeds"])
        (args.out / "continuous-search.json").write_text(json.dumps(summary, indent=1) + "\n")
        (args.out / "continuous-search-table.md").write_text(markdown(summary))
        figure(rows, args.out / "continuous-search.png")
        return
    t0 = time.perf_counter()
    rows = []
    for arm_name in args.arms:
        arm = Arm.from_urdf(bundled_urdf_dir() / ARMS[arm_name])
        for task_name in ("reach", "circle"):
            sizes = (args.starts, args.goals) if task_name == "reach" else (args.circle_starts, args.circle_radii)
            for k, i, j, start, task in trials(arm, task_name, 0, *sizes):
                for name, seed, make in samplers_for(arm, args.cmaes_seeds):
                    sampler = make()
                    result = search(arm, task, start, grid=sampler)
                    rows.append({"arm": arm_name, "task": task_name, "trial": k, "start_index": i, "goal_index": j,
                                 "sampler": name, "seed": seed, "found": bool(result.found),
                                 "search_steps": result.search_steps, "hit_step": result.hit_step,
                                 "best_error": float(result.rollout.best),
                                 "restarts": sampler.describe().get("restarts", ""),
                                 "elapsed_s": round(result.elapsed_s, 4)})
                done = rows[-len(samplers_for(arm, args.cmaes_seeds)):]
                print(f"{arm_name} {task_name} trial {k}: " + ", ".join(
                    f"{r['sampler']}{r['seed']}={r['search_steps']}" for r in done), file=sys.stderr, flush=True)
    args.out.mkdir(parents=True, exist_ok=True)
    with open(args.out / "continuous-search.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, FIELDS)
        writer.writeheader()
        writer.writerows(rows)
    summary = {"command": "nice -n 10 python bench/continuous_search.py " + " ".join(sys.argv[1:]),
               "protocol": {"seed": 0, "reach": f"{args.starts} starts x {args.goals} targets",
                            "circle": f"{args.circle_starts} starts x {args.circle_radii} radii", "budget": BUDGET,
                            "steps": 20000, "tolerance": {"reach_m": 0.01, "circle_m2": 0.01},
                            "objective": "first", "cmaes_seeds": args.cmaes_seeds,
                            "cmaes": make_sampler("cmaes", 2).describe() | {"restarts": None}},
               "elapsed_s": round(time.perf_counter() - t0, 1), "results": summarise(rows, args.cmaes_seeds)}
    (args.out / "continuous-search.json").write_text(json.dumps(summary, indent=1) + "\n")
    figure(rows, args.out / "continuous-search.png")
    (args.out / "continuous-search-table.md").write_text(markdown(summary))
    print(json.dumps(summary["results"], indent=1))


if __name__ == "__main__":
    main()
