"""The SIMD engine against the scalar kernel (bit-identical to the reference stepper) on the
paper's protocols: 100 reach trials and 25 circle trials, seed 0. Prints every disagreement in
search_steps or hit_step and the totals. Not part of the unit run (several minutes).

    PYTHONPATH=src python bench/engine_agreement.py [--seed 0]
"""

from __future__ import annotations

import argparse
import time

from dep_arm.experiments.circle import run_circle
from dep_arm.experiments.reach import run_reach


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--seed", type=int, default=0)
    seed = parser.parse_args().seed
    for name, run in (("reach", run_reach), ("circle", run_circle)):
        results = {}
        for engine in ("simd", "scalar"):
            t0 = time.perf_counter()
            study = run(seed=seed, engine=engine, record=False, progress=None)
            results[engine] = [(r.search_steps, r.hit_step) for r in study.trials]
            print(f"{name:6s} {engine:6s}: {len(study.trials)} trials, "
                  f"{sum(r.found for r in study.trials)} found, {time.perf_counter() - t0:.1f} s")
        differ = [(k, a, b) for k, (a, b) in enumerate(zip(results["simd"], results["scalar"])) if a != b]
        for k, a, b in differ:
            print(f"  trial {k}: simd (search_steps, hit_step) = {a}, scalar = {b}")
        print(f"{name}: engines agree on {len(results['simd']) - len(differ)} of {len(results['simd'])} trials")


if __name__ == "__main__":
    main()
