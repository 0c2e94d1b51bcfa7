"""The search's compiled engines by name: which exist, whether they are compiled, one kernel call.

Nothing here imports numba until a kernel runs: the CLI asks :func:`kernels_cached` before it
says "compiling".
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from dep_arm.drivers import JointRange
from dep_arm.errors import ParameterError
from dep_arm.tasks import CircleTask, ReachTask

if TYPE_CHECKING:
    from dep_arm.kinematics import Arm
    from dep_arm.search.result import SearchResult

#: "simd": candidates in SIMD lanes (fast); "scalar": one candidate per thread (the cross-check).
ENGINES = ("simd", "scalar")


def _engine_cache_dir(name: str):
    """Where numba caches engine ``name``'s kernels (no import, no compile), or None if unknown."""
    import importlib.util
    import os
    from pathlib import Path

    from dep_arm.numerics.kernel_cache import numba_cache_dir

    spec = importlib.util.find_spec(f"dep_arm.engine.{name}")
    if spec is None or spec.origin is None:
        return None, None
    pattern = "*.nbi" if spec.submodule_search_locations else f"{name}.*.nbi"  # a package: any module
    return numba_cache_dir(Path(spec.origin), os.environ.get("NUMBA_CACHE_DIR", "")), pattern


def _compiled_stamp(name: str):
    folder, _ = _engine_cache_dir(name)
    from dep_arm.numerics.kernel_cache import COMPILED_STAMP_PREFIX

    return None if folder is None else folder / f"{COMPILED_STAMP_PREFIX}{name}.json"


def kernels_cached(name: str, n_joints: int | None = None) -> bool:
    """Whether engine ``name``'s compiled kernels are in numba's cache (no import, no compile); with
    ``n_joints``, also for that joint count (each count compiles its own specialisation, 10-40 s),
    as recorded by :func:`note_compiled`."""
    import json

    folder, pattern = _engine_cache_dir(name)
    if folder is None or not any(folder.glob(pattern)):
        return False
    if n_joints is None:
        return True
    try:
        return int(n_joints) in json.loads(_compiled_stamp(name).read_text())
    except (OSError, ValueError, TypeError):
        return False


def note_compiled(name: str, n_joints: int) -> None:
    """Record that engine ``name`` has compiled (and cached) its kernels for ``n_joints`` joints."""
    import json
    import os

    stamp = _compiled_stamp(name)
    if stamp is None or kernels_cached(name, n_joints):
        return
    try:
        known = set(json.loads(stamp.read_text())) if stamp.is_file() else set()
        tmp = stamp.with_name(f".{stamp.name}.{os.getpid()}.tmp")
        tmp.write_text(json.dumps(sorted(known | {int(n_joints)})))
        os.replace(tmp, stamp)
    except (OSError, ValueError, TypeError):
        pass  # only the compiling notice depends on it


def check_engine(name: str) -> None:
    """ParameterError unless ``name`` is an engine (imports nothing)."""
    if name not in ENGINES:
        raise ParameterError("engine", name, f"must be one of {', '.join(ENGINES)}")


def _engine(name: str):
    if name == "simd":
        try:
            from dep_arm.engine import simd as engine
        except ImportError:
            raise ParameterError("engine", name, "is not available in this version; use scalar") from None
    elif name == "scalar":
        from dep_arm.engine import scalar as engine
    else:
        raise ParameterError("engine", name, f"must be one of {', '.join(ENGINES)}")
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


def candidate_paths(arm: Arm, task, result: SearchResult, every: int):
    """Every tried candidate's DEP-space and end-effector paths at every ``every``-th step,
    as :class:`dep_arm.search.result.CandidatePath` (for ``--record-candidates``)."""
    from dep_arm.search.result import CandidatePath
    from dep_arm.engine.scalar import trace_candidates

    if isinstance(every, bool) or not isinstance(every, (int, np.integer)) or every < 1:
        raise ParameterError("every", every, "must be a whole number of steps ≥ 1")
    C0s = np.ascontiguousarray(result.grid.candidates(0, result.candidates_tried))
    omega = task.omega if isinstance(task, CircleTask) else 0.0
    from dep_arm._interrupt import interruptible

    xs, ees = interruptible(trace_candidates, isinstance(task, CircleTask), C0s, result.x0, result.params,
                            result.rollout_steps, int(every), JointRange.of(arm), result.q_start, omega, arm.chain,
                            getattr(task, "degenerate", "miss") == "miss", min_motion=getattr(task, "min_motion", 0.0))
    return [CandidatePath(index=k + 1, x=xs[k], ee=ees[k], hit=bool(result.candidate_hit[k] >= 0))
            for k in range(result.candidates_tried)]
