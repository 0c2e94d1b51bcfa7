"""What a search reports: the verified solution (or best miss) and what re-simulates it."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dep_arm.checks import is_whole
from dep_arm.errors import ParameterError
from dep_arm.params import DepParams
from dep_arm.rollout import Rollout
from dep_arm.search.grid import Grid
from dep_arm.tasks import CircleTask, ReachTask


@dataclass(frozen=True)
class SearchResult:
    """What a search found, and everything needed to re-simulate the claim.

    Attributes:
        task: the task searched, a :class:`~dep_arm.tasks.ReachTask` or :class:`~dep_arm.tasks.CircleTask`
            (its tolerance ε [m] or [m²], and for a circle its radius, ω, axis and degenerate rule).
        found: whether a candidate succeeded.
        search_steps: 1-based grid position of the solution (paper's "search steps"), or None.
        candidates_tried: candidates simulated, in grid order.
        hit_step: DEP steps from the initial state to the first success, or None.
        C0: the solution's initial weights, or the best candidate's when nothing was found, (n, n).
        best_candidate: 1-based grid position of the candidate with the smallest error.
        x0: initial DEP input, (n,); the initial state is x_prev = x = x_next = x0, C = C0.
        q_start: joint angles of the start pose (IK of ``start``), (n,) [rad].
        start: (3,) [m].
        elapsed_s: wall time of the search [s]: the kernel calls and the reference
            verification, not the one-off compilation (or cache load) of the kernel before it.
        rollout: the verified reference rollout of ``C0``, up to the hit (or whole).
        candidate_best: per candidate tried, the best error it reached, (candidates_tried,).
        candidate_hit: per candidate tried, its hit step or -1, (candidates_tried,).
        robustness: with ``robust`` (or the "robust" objective), the solution's K perturbed
            rollouts (:meth:`dep_arm.robustness.Robustness.to_json`); None without a solution.

    A found answer is *fragile* (:attr:`fragile`) when its robustness was measured and fewer than
    all K perturbed rollouts succeed (k < K): the answer may be an accident of this code's exact
    rounding; ``objective="robust"`` (``--objective robust``) finds the first that survives all K.
    """

    task: ReachTask | CircleTask
    found: bool
    search_steps: int | None
    candidates_tried: int
    hit_step: int | None
    C0: np.ndarray
    best_candidate: int
    x0: np.ndarray
    q_start: np.ndarray
    start: np.ndarray
    params: DepParams
    rollout_steps: int
    grid: Grid
    urdf: str
    ee_frame: str
    elapsed_s: float
    rollout: Rollout
    candidate_best: np.ndarray
    candidate_hit: np.ndarray
    objective: str = "first"
    recording: str | None = None
    robustness: dict | None = None

    @property
    def kind(self) -> str:
        """"reach" or "circle"."""
        return self.task.name

    @property
    def target(self) -> np.ndarray:
        """The reach target, or the circle's centre on the first joint's axis, (3,) [m]."""
        return self.task.axis_origin if isinstance(self.task, CircleTask) else self.task.target

    @property
    def tolerance(self) -> float:
        """ε [m] (reach) or [m²] (circle)."""
        return self.task.tolerance

    @property
    def fragile(self) -> bool | None:
        """True when fewer than all K perturbed rollouts of the answer succeed (k < K), False when all
        do; None when nothing was found or the robustness was not measured."""
        if not self.found or self.robustness is None:
            return None
        return self.robustness["k"] < self.robustness["K"]

    @property
    def error_at_hit(self) -> float | None:
        return None if self.hit_step is None else float(self.rollout.error[self.hit_step])

    def to_json(self) -> dict:
        """The ``--json`` object of ``dep-arm reach`` / ``dep-arm circle``."""
        at_hit = self.hit_step
        out = {
            "task": self.kind,
            "found": self.found,
            "search_steps": self.search_steps,
            "candidates_tried": self.candidates_tried,
            "hit_step": self.hit_step,
            "C0": self.C0.tolist(),
            "initial_state": {"x_prev": self.x0.tolist(), "x": self.x0.tolist(), "x_next": self.x0.tolist()},
            "params": self.params.to_dict(),
            "rollout_steps": self.rollout_steps,
            "tolerance": self.tolerance,
            "start": self.start.tolist(),
            "target": self.target.tolist(),
            "ee_at_hit": None if at_hit is None else self.rollout.ee[at_hit].tolist(),
            "joint_angles_at_hit": None if at_hit is None else self.rollout.joint_angles[at_hit].tolist(),
            "joint_angles_start": self.q_start.tolist(),
            "best_candidate": self.best_candidate,
            "best_error": float(self.rollout.best),
            "grid": self.grid.describe(),
            "urdf": self.urdf,
            "ee_frame": self.ee_frame,
            "recording": self.recording,
            "objective": self.objective,
            "elapsed_s": self.elapsed_s,
        }
        if self.robustness is not None or self.objective == "robust":
            out["robustness"] = self.robustness
            out["fragile"] = self.fragile
        if isinstance(self.task, CircleTask):
            task = self.task
            out.update(radius=task.radius, omega=task.omega, axis=task.axis_dir.tolist(),
                       rotation_steps=task.rotation_steps, mse_at_hit=self.error_at_hit, degenerate=task.degenerate,
                       min_motion=task.min_motion)
        return out


@dataclass(frozen=True)
class CandidatePath:
    """One tried candidate's rollout, subsampled for the recording.

    Attributes:
        index: 1-based grid position of the candidate (the search's ``search_step``).
        x: DEP-space path x^{t+1} at the kept steps, shape (m, n).
        ee: end-effector positions at the kept steps, shape (m, 3) [m].
        hit: whether the candidate solved the task.
    """

    index: int
    x: np.ndarray
    ee: np.ndarray
    hit: bool = False

    def __post_init__(self) -> None:
        if not is_whole(self.index) or self.index < 1:
            raise ParameterError("CandidatePath.index", self.index, "must be a 1-based grid position ≥ 1")
        x = np.asarray(self.x, dtype=float)
        ee = np.asarray(self.ee, dtype=float)
        if x.ndim != 2 or x.shape[0] < 1:
            raise ParameterError("CandidatePath.x", x.shape, "must have shape (m, n) with m ≥ 1")
        if ee.shape != (x.shape[0], 3):
            raise ParameterError("CandidatePath.ee", ee.shape, f"must have shape ({x.shape[0]}, 3) to match x")
        object.__setattr__(self, "index", int(self.index))
        object.__setattr__(self, "x", x)
        object.__setattr__(self, "ee", ee)
        object.__setattr__(self, "hit", bool(self.hit))
