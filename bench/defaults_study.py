"""Defaults chosen on evidence: κ × τ on the paper's reach and circle protocols, seeds 0, 1 and 2.

    PYTHONPATH=src python bench/defaults_study.py --out docs/results          # ~25 min on 2 cores
    PYTHONPATH=src python bench/defaults_study.py --confirm 3 --kappa 3 --tau 20 --out docs/results
    PYTHONPATH=src python bench/defaults_study.py --holdout 3 --out docs/results     # the winner and its neighbours

For every κ ∈ {1.5, 2, 2.5, 3, 4} and τ ∈ {5, 10, 20, 50, 100}: the reach protocol (10 starts × 10
targets, ε = 0.01 m) and the circle protocol (5 starts × 5 radii, ε = 0.01 m², eq 12's degenerate steps
never counting) at each seed, nothing recorded, the other parameters at their defaults. Writes
``defaults-study.csv`` (one row per κ, τ, seed and task: successes, median search steps) and prints
the ranking: most successes over all seeds and both tasks, ties broken by the fewer median search
steps over all successful trials. ``--confirm SEED`` runs one setting (and κ = 2, τ = 10 beside it) on
a seed that played no part in the choice, into ``defaults-confirmation.csv``. ``--holdout SEED`` runs the
winner (κ = 2.5, τ = 100) and its two nearest rivals of seeds 0-2 (κ = 2.5, τ = 50: 364/375; κ = 2, τ = 100:
359/375) on a held-out seed, one row per trial (found, search steps), into ``defaults-holdout.csv``, so
that the settings can be compared trial by trial.

Not part of the unit tests: it is the evidence behind ``DepParams``' defaults (docs/design.md "Parameters").
"""

from __future__ import annotations

import argparse
import csv
import itertools
import time
from pathlib import Path

import numpy as np

from dep_arm.params import DepParams

KAPPAS = (1.5, 2.0, 2.5, 3.0, 4.0)
TAUS = (5.0, 10.0, 20.0, 50.0, 100.0)
SEEDS = (0, 1, 2)


def _trials(seed: int):
    """(task name, list of (task, start)) of the seed's reach and circle protocols, cached per seed."""
    from dep_arm.experiments import protocols
    from dep_arm.experiments.reach import default_arm
    from dep_arm.search.search import make_circle_task
    from dep_arm.tasks import ReachTask

    if seed not in _CACHE:
        arm = default_arm()
        reach = protocols.reach_protocol(arm, seed)
        circle = protocols.circle_protocol(arm, seed)
        _CACHE[seed] = (arm, [
            ("reach", [(ReachTask(target=g, tolerance=0.01), s) for _, _, s, g in reach.pairs()]),
            ("circle", [(make_circle_task(arm, circle.q_starts[i], r, 2 * np.pi / 100, 0.01), s)
                        for i, _, s, r in circle.pairs()]),
        ])
    return _CACHE[seed]


_CACHE: dict = {}
CHUNK = 1024
#: The winner of seeds 0-2 and its nearest rivals (README "Parameters").
HOLDOUT_SETTINGS = ((2.5, 100.0), (2.5, 50.0), (2.0, 100.0))


def run_setting(kappa: float, tau: float, seed: int, per_trial: list | None = None, chunk: int = CHUNK) -> list[dict]:
    """One setting on one seed's protocols. Each trial is one engine call on the whole grid, the search
    step the first candidate the kernel claims (the search verifies claims with the reference rollout,
    which only refuses one within ~1e-16 of ε; the chosen setting is re-run in full by the experiments)."""
    from dep_arm.search.grid import Grid
    from dep_arm.search.search import check_search
    from dep_arm.search.engines import run_kernel

    params = DepParams(kappa=kappa, tau=tau)
    arm, tasks = _trials(seed)
    grid = Grid(2)
    C0s = grid.candidates(0, len(grid))
    rows = []
    for name, trials in tasks:
        t0 = time.perf_counter()
        steps = []
        for k, (task, start) in enumerate(trials):
            setup = check_search(arm, task, start, params, grid=grid)
            q_start, x0 = setup.q_start, setup.x0
            found = None
            for lo in range(0, len(C0s), chunk):  # in grid order, stopping at the first claim
                hit, _, _ = run_kernel("simd", task, arm, params, C0s[lo:lo + chunk], x0, q_start, 20_000)
                claims = np.flatnonzero(hit >= 0)
                if claims.size:
                    found = lo + int(claims[0]) + 1
                    steps.append(found)
                    break
            if per_trial is not None:
                per_trial.append({"kappa": kappa, "tau": tau, "seed": seed, "task": name, "trial": k,
                                  "found": found is not None, "search_steps": "" if found is None else found})
        rows.append({"kappa": kappa, "tau": tau, "seed": seed, "task": name, "trials": len(trials),
                     "successes": len(steps), "median_search_steps": float(np.median(steps)) if steps else "",
                     "search_steps": " ".join(map(str, steps)), "elapsed_s": round(time.perf_counter() - t0, 1)})
    return rows


def write(path: Path, rows: list[dict]) -> None:
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)


def ranking(rows: list[dict]) -> list[tuple]:
    """(κ, τ, total successes, median search steps over all successes), best first."""
    table = []
    for (kappa, tau), group in itertools.groupby(sorted(rows, key=lambda r: (r["kappa"], r["tau"])),
                                                 key=lambda r: (r["kappa"], r["tau"])):
        group = list(group)
        steps = [int(s) for r in group for s in str(r["search_steps"]).split()]
        table.append((kappa, tau, sum(r["successes"] for r in group), float(np.median(steps)) if steps else np.inf,
                      {t: sum(r["successes"] for r in group if r["task"] == t) for t in ("reach", "circle")}))
    return sorted(table, key=lambda row: (-row[2], row[3]))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("."))
    parser.add_argument("--confirm", type=int, default=None, help="a seed for one setting's confirmation")
    parser.add_argument("--kappa", type=float, default=None)
    parser.add_argument("--tau", type=float, default=None)
    parser.add_argument("--holdout", type=int, default=None, help="a held-out seed for the winner and its rivals")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    if args.holdout is not None:
        trials: list = []
        for kappa, tau in HOLDOUT_SETTINGS:
            for r in run_setting(kappa, tau, args.holdout, trials, chunk=256):
                print(f"κ = {r['kappa']:g}, τ = {r['tau']:g}, seed {r['seed']}, {r['task']}: "
                      f"{r['successes']}/{r['trials']}, median search steps {r['median_search_steps']}", flush=True)
            write(args.out / f"defaults-holdout-seed{args.holdout}.csv", trials)
        return
    if args.confirm is not None:
        rows = run_setting(args.kappa, args.tau, args.confirm)
        if (args.kappa, args.tau) != (2.0, 10.0):
            rows += run_setting(2.0, 10.0, args.confirm)
        write(args.out / "defaults-confirmation.csv", rows)
        for r in rows:
            print(f"κ = {r['kappa']:g}, τ = {r['tau']:g}, seed {r['seed']}, {r['task']}: "
                  f"{r['successes']}/{r['trials']}, median search steps {r['median_search_steps']}")
        return
    rows = []
    for kappa, tau in itertools.product(KAPPAS, TAUS):
        for seed in SEEDS:
            rows += run_setting(kappa, tau, seed)
            print(f"κ = {kappa:g}, τ = {tau:g}, seed {seed}: " + ", ".join(
                f"{r['task']} {r['successes']}/{r['trials']}" for r in rows[-2:]), flush=True)
        write(args.out / "defaults-study.csv", rows)  # after every setting: a stop loses little
    print("\nranking (successes over seeds 0-2, reach + circle; ties: median search steps):")
    for kappa, tau, total, median, per_task in ranking(rows)[:10]:
        print(f"  κ = {kappa:g}, τ = {tau:g}: {total}/375 (reach {per_task['reach']}/300, circle "
              f"{per_task['circle']}/75), median search steps {median:g}")


if __name__ == "__main__":
    main()
