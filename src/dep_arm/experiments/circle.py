"""Circle (paper §3.2, Fig. 6): 5 random starts × 5 random radii; paper: 25/25."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from typing import TYPE_CHECKING

from dep_arm.experiments import protocols
from dep_arm.experiments.reach import default_arm
from dep_arm.experiments.study import (Progress, SearchStudy, TrialSpec, point_columns, prepare_out,
                                       run_trials, to_stderr, write_outputs)
from dep_arm.params import DEFAULT_STEPS, DepParams

if TYPE_CHECKING:
    from dep_arm.kinematics import Arm
    from dep_arm.search.grid import Grid

#: ε on the mean squared radius error over one rotation [m²] (paper: 0.01).
DEFAULT_TOLERANCE = 0.01
#: Joint 1 speed [rad/step]; the paper does not give it (DESIGN.md §2).
DEFAULT_OMEGA = 2 * math.pi / 100


def circle_specs(arm: Arm, protocol: protocols.CircleProtocol, omega: float, tolerance: float,
                 degenerate: str = "miss") -> list[TrialSpec]:
    """One circle trial per (start, radius) of ``protocol``, start-major."""
    from dep_arm.search.search import make_circle_task

    width = len(str(max(len(protocol.starts), len(protocol.radii)) - 1))
    specs = []
    for i, j, start, radius in protocol.pairs():
        task = make_circle_task(arm, protocol.q_starts[i], radius, omega, tolerance, degenerate)
        label = {"trial": len(specs), "start_index": i, "radius_index": j, "radius": radius,
                 "omega": omega, "tolerance": tolerance, "degenerate": degenerate, **point_columns("start", start)}
        specs.append(TrialSpec(f"circle-s{i:0{width}d}-r{j:0{width}d}", task, start, label))
    return specs


def elbow_analysis(r) -> dict:
    """How a circle solution traced its circle, over the last rotation before the hit.

    ``elbow_held_fraction``: share of those steps at which eq 12's triangle was degenerate under
    the "hold" rule (b or c below DEGENERATE_SPEED), so that rule holds θ2 (DESIGN.md §2); 1.0
    means DEP had decayed to a fixed point and the circle comes from a frozen elbow, not from a
    DEP limit cycle (under the default "miss" rule such a window cannot succeed, so it is 0 or
    near it there). ``dep_amplitude_at_hit``: max |x_i| at the hit (0 after a decay).
    """
    from dep_arm.drivers import DEGENERATE_SPEED, rotation_steps
    from dep_arm.numerics.fixed_order import row_norms

    x = r.rollout.x
    T = rotation_steps(r.omega)
    speed = row_norms(np.diff(x, axis=0)) if len(x) > 1 else np.zeros(0)  # speed[t-1] = |x^{t+1} − x^t|
    held = (speed[1:] < DEGENERATE_SPEED) | (speed[:-1] < DEGENERATE_SPEED)
    window = held[-T:] if len(held) else held
    return {"elbow_held_fraction": float(window.mean()) if window.size else 0.0,
            "dep_amplitude_at_hit": float(np.abs(x[-1]).max())}


def run_circle(
    arm: Arm | None = None,
    *,
    seed: int = 0,
    n_starts: int = 5,
    n_radii: int = 5,
    omega: float = DEFAULT_OMEGA,
    tolerance: float = DEFAULT_TOLERANCE,
    degenerate: str = "miss",
    params: DepParams | None = None,
    steps: int = DEFAULT_STEPS,
    grid: Grid | None = None,
    engine: str = "simd",
    out: Path | str | None = None,
    record: bool = True,
    progress: Progress | None = to_stderr,
) -> SearchStudy:
    """The circle study: every start × every radius of :func:`protocols.circle_protocol`.

    Args:
        omega: joint 1 speed ω [rad/step].
        tolerance: ε on the mean squared radius error over one rotation [m²].
        degenerate: eq 12's degenerate steps: "miss" (the paper's arithmetic) or "hold".
        out: folder for ``circle.csv``, ``circle.json``, the figures and (with ``record``)
            one recording per trial under ``recordings/``; None writes nothing.
    """
    arm = arm or default_arm()
    params = params or DepParams()
    seed = protocols.check_seed(seed)
    out = prepare_out(out) if out is not None else None
    protocol = protocols.circle_protocol(arm, seed, n_starts, n_radii)
    specs = circle_specs(arm, protocol, omega, tolerance, degenerate)
    record_dir = out / "recordings" if (out is not None and record) else None
    results, elapsed = run_trials(arm, specs, "circle", params=params, steps=steps, grid=grid, engine=engine,
                                  record_dir=record_dir, progress=progress)
    study = SearchStudy("circle", seed, results, [s.label for s in specs], elapsed, info={
        "protocol": {"starts": protocol.starts.tolist(), "radii": protocol.radii.tolist(),
                     "radius_range": list(protocol.radius_range), "omega": omega, "tolerance": tolerance,
                     "degenerate": degenerate,
                     "steps": steps, "engine": engine,
                     "sampling": "starts: joint angles uniform within the limits, then FK "
                                 "(default_rng([seed, 3])); radii uniform in radius_range (default_rng([seed, 2]))"},
        "params": params.to_dict(),
        "paper": {"trials": 25, "successes": 25, "tolerance": 0.01, "example_search_steps": [50, 3412]},
    })
    study.analysis = [elbow_analysis(r) for r in results]
    if out is not None:
        from dep_arm.experiments import figures

        write_outputs(study, out, [lambda: figures.circle_examples(study, arm, out / "fig6-circle-examples.png"),
                                   lambda: figures.circle_overview(study, arm, out / "circle-overview.png")])
    return study
