"""Reach (paper §3.1, Fig. 5): 10 random starts × 10 random targets, ε = 0.01 m; paper: 100/100."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from dep_arm.experiments import protocols
from dep_arm.experiments.study import (Progress, SearchStudy, TrialSpec, point_columns, prepare_out,
                                       run_trials, to_stderr, write_outputs)
from dep_arm.params import DEFAULT_STEPS, DepParams

if TYPE_CHECKING:
    from dep_arm.kinematics import Arm
    from dep_arm.search.grid import Grid

DEFAULT_TOLERANCE = 0.01


def default_arm() -> Arm:
    from dep_arm.kinematics import Arm, default_urdf_path

    return Arm.from_urdf(default_urdf_path())


def reach_specs(arm: Arm, protocol: protocols.ReachProtocol, tolerance: float, prefix: str = "reach") -> list[TrialSpec]:
    """One reach trial per (start, target) of ``protocol``, start-major."""
    from dep_arm.tasks import ReachTask

    width = len(str(max(len(protocol.starts), len(protocol.targets)) - 1))
    specs = []
    for i, j, start, target in protocol.pairs():
        label = {"trial": len(specs), "start_index": i, "target_index": j, "tolerance": tolerance,
                 **point_columns("start", start), **point_columns("target", target)}
        specs.append(TrialSpec(f"{prefix}-s{i:0{width}d}-t{j:0{width}d}", ReachTask(target=target, tolerance=tolerance),
                               start, label))
    return specs


def run_reach(
    arm: Arm | None = None,
    *,
    seed: int = 0,
    n_starts: int = 10,
    n_targets: int = 10,
    tolerance: float = DEFAULT_TOLERANCE,
    params: DepParams | None = None,
    steps: int = DEFAULT_STEPS,
    grid: Grid | None = None,
    engine: str = "simd",
    out: Path | str | None = None,
    record: bool = True,
    progress: Progress | None = to_stderr,
) -> SearchStudy:
    """The reach study: every start × every target of :func:`protocols.reach_protocol`.

    Args:
        tolerance: ε [m] (paper: 0.01).
        steps: rollout length per candidate [steps] (paper: 20,000).
        out: folder for ``reach.csv``, ``reach.json``, the figures and (with ``record``) one
            recording per trial under ``recordings/``; None writes nothing.
    """
    arm = arm or default_arm()
    params = params or DepParams()
    seed = protocols.check_seed(seed)
    out = prepare_out(out) if out is not None else None
    protocol = protocols.reach_protocol(arm, seed, n_starts, n_targets)
    specs = reach_specs(arm, protocol, tolerance)
    record_dir = out / "recordings" if (out is not None and record) else None
    results, elapsed = run_trials(arm, specs, "reach", params=params, steps=steps, grid=grid, engine=engine,
                                  record_dir=record_dir, progress=progress)
    study = SearchStudy("reach", seed, results, [s.label for s in specs], elapsed, info={
        "protocol": {"starts": protocol.starts.tolist(), "targets": protocol.targets.tolist(),
                     "tolerance": tolerance, "steps": steps, "engine": engine,
                     "sampling": "joint angles uniform within the limits, then FK; "
                                 "numpy default_rng([seed, 0]) for starts, [seed, 1] for targets"},
        "params": params.to_dict(),
        "paper": {"trials": 100, "successes": 100, "tolerance": 0.01, "example_search_steps": [1541, 179]},
    })
    if out is not None:
        write_reach_outputs(study, arm, out)
    return study


def write_reach_outputs(study: SearchStudy, arm: Arm, out: Path) -> None:
    from dep_arm.experiments import figures

    write_outputs(study, out, [lambda: figures.reach_examples(study, arm, out / "fig5-reach-examples.png"),
                               lambda: figures.reach_overview(study, arm, out / "reach-overview.png")])
