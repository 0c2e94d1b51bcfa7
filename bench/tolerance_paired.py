"""The tolerance effect measured on pairs: 0.01 → 0.025 m, over seeds 0-3 (paper Fig. 7: −75 %).

    PYTHONPATH=src python bench/tolerance_paired.py --out docs/results     # ~4 min on 2 cores

Runs the tolerance protocol (25 start/target pairs at ε = 0.01 and 0.025 m) for each seed, nothing
recorded, and writes ``tolerance-paired.json``: the per-pair change of search steps on the pairs that
succeed at both ε, its median and mean with bootstrap 95 % intervals
(:func:`dep_arm.experiments.tolerance.paired_change`), beside the change of the medians per seed.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from dep_arm.experiments.tolerance import BASELINE, RELAXED, paired_change, run_tolerance


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("."))
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3])
    args = parser.parse_args()
    studies = [run_tolerance(seed=s, tolerances=(BASELINE, RELAXED), record=False, progress=None) for s in args.seeds]
    result = paired_change(studies)
    result["seeds"] = args.seeds
    result["median_of_medians_change_per_seed"] = {s: (None if st.reduction() is None else -st.reduction())
                                                   for s, st in zip(args.seeds, studies)}
    result["successes"] = {s: {str(t): sum(1 for r, lab in zip(st.trials, st.labels)
                                           if lab["tolerance"] == t and r.found)
                               for t in (BASELINE, RELAXED)} for s, st in zip(args.seeds, studies)}
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "tolerance-paired.json").write_text(json.dumps(result, indent=1) + "\n")
    print(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
