"""A reach answered from the atlas: its candidates verified from the actual start, else the search.

An atlas cell is not the user's point: a candidate that reaches a cell centre from a start cell's
centre is only a proposal for a start and target nearby (DEP is chaotic). So every candidate is
rolled out from the actual start by the search's own kernel (bit-identical to the reference), and
the one that reaches soonest (ties to the atlas' order; found by rolling all of them out to a few
hundred steps first, :func:`verify_candidates`) is re-run as a search's solution is, by the
reference rollout (its DEP path compiled, the reference stepper's numbers bit for bit, its FK
Pinocchio's: :func:`reference_rollout`, tested equal to :func:`dep_arm.rollout.simulate`); only
that verified rollout is reported. When none verifies, the full grid
search runs and its answer is reported.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from dep_arm.atlas.identity import check_identity
from dep_arm.errors import ParameterError
from dep_arm.params import DEFAULT_STEPS, DepParams

if TYPE_CHECKING:
    from dep_arm.atlas.index import AtlasIndex
    from dep_arm.kinematics import Arm
    from dep_arm.search.result import SearchResult
    from dep_arm.tasks import ReachTask
    from dep_arm.search.search import SearchSetup

#: Atlas candidates tried before the search (one kernel call: a block of SIMD lanes holds 64).
DEFAULT_TRIES = 64


@dataclass(frozen=True)
class AtlasTries:
    """The candidates an atlas answer tried, in order: positions ``indices`` (0-based) of ``grid``.
    A result's ``search_steps`` and ``best_candidate`` are 1-based positions in this list."""

    grid: object
    indices: tuple[int, ...]

    @property
    def n(self) -> int:
        return self.grid.n

    def __len__(self) -> int:
        return len(self.indices)

    def candidates(self, start: int, stop: int) -> np.ndarray:
        picked = self.indices[start:stop]
        if not picked:
            return np.empty((0, self.n, self.n))
        return np.stack([self.grid.candidate(i) for i in picked])

    def candidate(self, index: int) -> np.ndarray:
        return self.grid.candidate(self.indices[index])

    def describe(self) -> dict:
        return {"sampler": "atlas", "grid": self.grid.describe(), "candidates": [i + 1 for i in self.indices]}


@dataclass(frozen=True)
class AtlasAnswer:
    """A reach answered with an atlas.

    Attributes:
        result: the search result (verified rollout, same fields as a search's); for an atlas
            answer its grid is the :class:`AtlasTries`.
        source: "atlas" (a candidate verified) or "search" (none did: the full search's answer).
        atlas_tries: atlas candidates rolled out (every proposal, each as far as needed) before the
            answer (or before the search).
        elapsed_s: wall time of the whole answer [s]: the query, the verification and any search.
    """

    result: SearchResult
    source: str
    atlas_tries: int
    elapsed_s: float

    def to_json(self) -> dict:
        return {**self.result.to_json(), "source": self.source, "atlas_tries": self.atlas_tries,
                "elapsed_s": self.elapsed_s}


def reference_rollout(arm: Arm, task: ReachTask, params: DepParams, C0, x0, q_start, steps: int):
    """:func:`dep_arm.rollout.simulate` of a reach, bit for bit (tested), without its Python DEP loop:
    the DEP path of :func:`dep_arm.engine.reach_path.reach_path` (the reference stepper's numbers),
    then the reference's own Pinocchio FK of its joint angles and the task's own test. The
    verification of an atlas answer is this rollout; its word is final. (``q_start`` is the
    reference's argument; the reach driver reads the pose from x0.)"""
    from dep_arm.drivers import JointRange
    from dep_arm.engine.reach_path import reach_path
    from dep_arm.rollout import Rollout, normalise_each

    x, C, joints = reach_path(C0, x0, params, int(steps), JointRange.of(arm))
    ee = arm.fk_many(joints)
    outcome = task.evaluate(ee)
    end = outcome.hit_step + 1 if outcome.hit_step is not None else len(ee)
    return Rollout(C0=np.asarray(C0, dtype=float), x0=np.asarray(x0, dtype=float), x=x[:end], C=C[:end],
                   C_hat=normalise_each(C[:end], params), joint_angles=joints[:end], ee=ee[:end],
                   error=outcome.error[:end], hit_step=outcome.hit_step, best=outcome.best)


#: Rollout lengths [steps] the candidates are first rolled out to, all of them, before the full
#: length: the atlas lists the candidates that reach a cell soonest, so a verified one mostly
#: reaches within a few hundred steps, while a candidate that fails runs to its full length.
HORIZONS = (256, 2048)


def verify_candidates(arm: Arm, task: ReachTask, params: DepParams, C0s: np.ndarray, x0, q_start, *,
                      steps: int, engine: str = "simd"):
    """The candidate of ``C0s`` (K, n, n) that reaches soonest from the start state x0 (pose
    q_start), ties to the lower offset: (its offset or None, its reference rollout or None,
    candidates rolled out, hit, best).

    Every candidate is rolled out to each horizon of :data:`HORIZONS` in turn, then to ``steps``,
    until one reaches: the soonest hit within a horizon is the soonest of all. Kernel claims are
    re-run by the reference (:func:`reference_rollout`), whose word is final, soonest first; a
    claim it rejects is dropped. ``hit``: the hit steps within the last horizon rolled out to
    (−1: none there); ``best``: the errors up to it."""
    from dep_arm.search.engines import run_kernel

    horizons = [h for h in HORIZONS if h < steps] + [int(steps)]
    for horizon in horizons:
        hit, best, _ = run_kernel(engine, task, arm, params, C0s, x0, q_start, horizon)
        claims = np.flatnonzero(hit >= 0)
        for offset in claims[np.lexsort((claims, hit[claims]))]:
            rollout = reference_rollout(arm, task, params, C0s[offset], x0, q_start, int(hit[offset]))
            if rollout.hit_step is None:
                hit[offset] = -1  # the kernel's claim did not survive the reference: it is the truth
                continue
            hit[offset] = rollout.hit_step
            return int(offset), rollout, len(C0s), hit, best
    return None, None, len(C0s), hit, best


def atlas_reach(arm: Arm, task: ReachTask, start, params: DepParams | None = None, *, index: AtlasIndex,
                steps: int = DEFAULT_STEPS, grid=None, tries: int = DEFAULT_TRIES, engine: str = "simd",
                where: str = "", **search_options) -> AtlasAnswer:
    """Reach ``task.target`` from ``start`` with the atlas ``index``: its ``tries`` candidates for
    the nearest cells, verified from ``start``; when none succeeds, the full search.

    Args:
        grid: the grid the user asked for (default: the atlas' own); it must be the atlas' grid.
        search_options: the fallback search's other options (objective, chunk_size, robust).
        where: the atlas' folder, named in a refusal.

    Raises:
        AtlasMismatchError: the atlas was made for another arm, DEP parameters, rollout length,
            grid or ε (one line naming the difference).
    """
    from dep_arm.search.search import check_search

    setup = check_search(arm, task, start, params, steps=steps, grid=grid if grid is not None else index.grid(),
                         engine=engine, **search_options)
    return answer_setup(setup, index=index, tries=tries, where=where)


def answer_setup(setup: SearchSetup, *, index: AtlasIndex, tries: int = DEFAULT_TRIES, where: str = "") -> AtlasAnswer:
    """:func:`atlas_reach` for a search already checked (:func:`dep_arm.search.search.check_search`;
    its grid must be the atlas' grid): the atlas' candidates first, then ``setup``'s search."""
    from dep_arm.search.result import SearchResult
    from dep_arm.search.search import run_setup

    if isinstance(tries, bool) or not isinstance(tries, (int, np.integer)) or tries < 1:
        raise ParameterError("atlas tries", tries, "must be a whole number of candidates ≥ 1")
    arm, task, params, options = setup.arm, setup.task, setup.params, setup.options
    start, q_start, x0, steps, grid = setup.start, setup.q_start, setup.x0, options.steps, options.grid
    check_identity(index.identity, arm, params, steps, grid, task.tolerance, where or "given")
    # As a search's elapsed_s: from after the checks (the start's IK) to the verified answer.
    t0 = time.perf_counter()
    proposals = index.query(start, task.target, task.tolerance, int(tries))
    offset = None
    tried = 0
    if proposals:
        C0s = np.stack([p.C0 for p in proposals])
        offset, rollout, tried, hit, best = verify_candidates(arm, task, params, C0s, x0, q_start, steps=steps,
                                                              engine=options.engine)
    if offset is None:
        return AtlasAnswer(run_setup(setup), "search", tried, time.perf_counter() - t0)
    elapsed = time.perf_counter() - t0
    result = SearchResult(
        task=task, found=True, search_steps=offset + 1, candidates_tried=tried, hit_step=rollout.hit_step,
        C0=rollout.C0, best_candidate=offset + 1, x0=x0, q_start=q_start, start=start, params=params,
        rollout_steps=steps, grid=AtlasTries(grid, tuple(p.index for p in proposals[:tried])),
        urdf=str(arm.urdf_path), ee_frame=arm.ee_frame, elapsed_s=elapsed, rollout=rollout,
        candidate_best=np.asarray(best), candidate_hit=np.asarray(hit), objective="atlas")
    return AtlasAnswer(result, "atlas", tried, elapsed)


def replace_recording(answer: AtlasAnswer, recording: str) -> AtlasAnswer:
    """The answer with its result's recording path set."""
    return dataclasses.replace(answer, result=dataclasses.replace(answer.result, recording=recording))
