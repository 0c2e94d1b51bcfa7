"""The search engines by name: which exist, and one kernel call on a batch of candidates.

Importing this module loads no kernel: :func:`run_kernel` imports the engine it is asked for.
"""

from __future__ import annotations

import numpy as np

from dep_arm.drivers import JointRange
from dep_arm.errors import ParameterError
from dep_arm.tasks import ReachTask

#: "simd": candidates in SIMD lanes (fast); "scalar": one candidate per thread (the cross-check).
ENGINES = ("simd", "scalar")


def check_engine(name: str) -> None:
    """ParameterError unless ``name`` is an engine (imports nothing)."""
    if name not in ENGINES:
        raise ParameterError("engine", name, f"must be one of {', '.join(ENGINES)}")


def _engine(name: str):
    check_engine(name)
    if name == "simd":
        try:
            from dep_arm.engine import simd as engine
        except ImportError:
            raise ParameterError("engine", name, "is not available in this version; use scalar") from None
    else:
        from dep_arm.engine import scalar as engine
    return engine


def run_kernel(engine_name, task, arm, params, C0s, x0, q_start, steps, *, first_only=False):
    """One kernel call on candidates ``C0s`` (K, n, n) → (hit_step (K,), best (K,), simulated (K,) bool).

    With ``first_only`` the SIMD engine drops the candidates after the lowest one that hits
    (``simulated`` False there; their hit_step and best mean nothing); every candidate before it
    is simulated. The scalar engine simulates every candidate either way.
    """
    from dep_arm._interrupt import interruptible

    engine = _engine(engine_name)
    C0s = np.ascontiguousarray(C0s, dtype=np.float64)
    options = {}
    steps_out = None
    if engine_name == "simd":
        steps_out = np.zeros(len(C0s), dtype=np.int64)
        options = dict(first_only=first_only, steps_out=steps_out)
    if isinstance(task, ReachTask):
        hit, best = interruptible(engine.reach_search, C0s, x0, params, int(steps), JointRange.of(arm), arm.chain,
                                  task.target, task.tolerance, **options)
    else:
        hit, best, _ = interruptible(engine.circle_search, C0s, x0, params, int(steps), q_start, task.omega,
                                     arm.chain, task.axis_origin, task.axis_dir, task.radius, task.tolerance,
                                     task.degenerate == "miss", min_motion=task.min_motion, **options)
    simulated = np.ones(len(C0s), dtype=bool) if steps_out is None or steps <= 0 else steps_out > 0
    return hit, best, simulated
