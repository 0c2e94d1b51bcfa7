"""The search's compiled engines: whether they are compiled, and every tried candidate's paths.

Which engines exist and one kernel call by engine name are :mod:`dep_arm.engine.select`'s.

Nothing here imports numba until a kernel runs: the CLI asks :func:`kernels_cached` before it
says "compiling".
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from dep_arm.checks import is_whole
from dep_arm.drivers import JointRange
from dep_arm.engine.select import ENGINES, check_engine, run_kernel  # noqa: F401 (the search's engines)
from dep_arm.errors import ParameterError
from dep_arm.tasks import CircleTask

if TYPE_CHECKING:
    from dep_arm.kinematics import Arm
    from dep_arm.search.result import SearchResult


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


def candidate_paths(arm: Arm, task, result: SearchResult, every: int):
    """Every tried candidate's DEP-space and end-effector paths at every ``every``-th step,
    as :class:`dep_arm.search.result.CandidatePath` (for ``--record-candidates``)."""
    from dep_arm.search.result import CandidatePath
    from dep_arm.engine.scalar import trace_candidates

    if not is_whole(every) or every < 1:
        raise ParameterError("every", every, "must be a whole number of steps ≥ 1")
    C0s = np.ascontiguousarray(result.grid.candidates(0, result.candidates_tried))
    omega = task.omega if isinstance(task, CircleTask) else 0.0
    from dep_arm._interrupt import interruptible

    xs, ees = interruptible(trace_candidates, isinstance(task, CircleTask), C0s, result.x0, result.params,
                            result.rollout_steps, int(every), JointRange.of(arm), result.q_start, omega, arm.chain,
                            getattr(task, "degenerate", "miss") == "miss", min_motion=getattr(task, "min_motion", 0.0))
    return [CandidatePath(index=k + 1, x=xs[k], ee=ees[k], hit=bool(result.candidate_hit[k] >= 0))
            for k in range(result.candidates_tried)]
