"""Limit cycles of short-circuit DEP (paper Fig. 2A): rotations, period-2 oscillations, decay.

Examples are found, not hand-picked: the classifier of :mod:`dep_arm.experiments.attractors`
looks over a coarse grid of initial x for one C0 after another (the map's C0, then the C0
search grid in grid order) and keeps the first run of each kind; each is then re-run with the
reference stepper (:func:`dep_arm.dep.rollout`) for the figure.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from dep_arm.experiments.attractors import (CLASS_NAMES, DEFAULT_KEEP, DEFAULT_MAP_C0, DEFAULT_WINDOW, classify,
                                            dep_tails)
from dep_arm.experiments.plotting import START, dep_axes, figure, save, time_path
from dep_arm.experiments.study import Outcome
from dep_arm.params import DepParams


@dataclass
class CycleExample:
    """One DEP run that shows a kind of limit cycle, re-run with the reference stepper.

    Attributes:
        kind: "rotation", "period-2" or "zero"; angle: its rotation angle [rad] or None.
        x0: initial input (2,); C0: initial weights (2, 2); params: DEP parameters.
        x: the DEP-space path x^{t+1}, t = 0 … steps, (steps + 1, 2).
        C_hat: Ĉ^t, (steps + 1, 2, 2).
    """

    kind: str
    angle: float | None
    x0: np.ndarray
    C0: np.ndarray
    params: DepParams
    x: np.ndarray
    C_hat: np.ndarray

    def to_json(self) -> dict:
        return {"kind": self.kind, "angle": self.angle, "x0": self.x0.tolist(), "C0": self.C0.tolist(),
                "params": self.params.to_dict(), "steps": len(self.x) - 1,
                "x_final": self.x[-1].tolist(), "C_hat_final": self.C_hat[-1].tolist(), "found": True}


#: The gallery: two rotations of different angles, a period-2 oscillation, a decay.
GALLERY = ("rotation", "rotation", "period-2", "zero")


def find_examples(params: DepParams | None = None, *, steps: int = 2000, probe: int = 12,
                  first_C0=DEFAULT_MAP_C0, kinds=GALLERY, max_C0: int = 4096,
                  min_angle_gap: float = 0.3, min_transient: int = 10) -> list[CycleExample]:
    """The first run of each kind in ``kinds``, looking over a probe × probe grid of x0 on
    [−1, 1]² for ``first_C0``, then for each C0 of the search grid in grid order.

    A run qualifies when its kind is still wanted, its angle has settled, and it takes at
    least ``min_transient`` steps to get near its limit cycle (so the figure shows an approach:
    |x| < 1e-3 for a decay, x^t ≈ x^{t−2} within 1e-3 for period-2). A second "rotation" must
    differ in |angle| by at least ``min_angle_gap`` [rad] from the first. Kinds not found
    within ``max_C0`` C0 values are left out.
    """
    from dep_arm.dep import initial_state, normalise, rollout
    from dep_arm.search.grid import Grid

    params = params or DepParams()
    values = np.linspace(-1.0, 1.0, probe)
    X1, X2 = np.meshgrid(values, values)
    x0s = np.stack([X1.ravel(), X2.ravel()], axis=1)
    grid = Grid(2)
    wanted = list(kinds)
    found: list[tuple[str, float | None, np.ndarray, np.ndarray]] = []
    window = min(DEFAULT_WINDOW, steps // 2)
    candidates = [np.asarray(first_C0, dtype=float)] + [grid.candidate(k) for k in range(min(max_C0, len(grid)))]
    for C0 in candidates:
        if not wanted:
            break
        full = dep_tails(x0s, C0, params, steps, steps + 1, window)
        classes = classify(full._replace(x=full.x[:, -DEFAULT_KEEP:]), params)
        for k in range(len(x0s)):
            kind = CLASS_NAMES[int(classes.label[k])]
            if kind not in wanted or not classes.settled[k] or _transient(full.x[k], kind) < min_transient:
                continue
            angle = None if kind != "rotation" else float(classes.angle[k])
            if angle is not None and any(a is not None and abs(abs(a) - abs(angle)) < min_angle_gap
                                         for _, a, _, _ in found):
                continue
            found.append((kind, angle, x0s[k].copy(), C0))
            wanted.remove(kind)
    examples = []
    for kind, angle, x0, C0 in sorted(found, key=lambda f: list(kinds).index(f[0])):
        states = rollout(initial_state(x0, C0), params, steps)
        examples.append(CycleExample(kind, angle, x0, C0, params, np.array([s.x_next for s in states]),
                                     np.array([normalise(s.C, params) for s in states])))
    return examples


def _transient(x: np.ndarray, kind: str, near: float = 1e-3) -> int:
    """Steps until a path x (T + 1, 2) is near its limit cycle (rotations: no test, T)."""
    if kind == "zero":
        close = np.abs(x).max(axis=1) < near
    elif kind == "period-2":
        close = np.concatenate([[False, False], np.abs(x[2:] - x[:-2]).max(axis=1) < near])
    else:
        return len(x) - 1
    return int(np.argmax(close)) if close.any() else len(x) - 1


@dataclass
class LimitCycleStudy(Outcome):
    """The gallery: ``total`` kinds asked for, ``successes`` kinds found; each example's JSON
    is one of ``trials``."""

    seed: int
    kinds: tuple[str, ...]
    examples: list[CycleExample]
    elapsed_s: float
    files: list[str] = field(default_factory=list)
    experiment: str = "limit-cycles"

    @property
    def total(self) -> int:
        return len(self.kinds)

    @property
    def successes(self) -> int:
        return len(self.examples)

    def rows(self) -> list[dict]:
        return [{"example": k, "kind": e.kind, "angle": "" if e.angle is None else e.angle,
                 "x0_1": float(e.x0[0]), "x0_2": float(e.x0[1]),
                 **{f"C0_{i}{j}": float(e.C0[i, j]) for i in range(2) for j in range(2)},
                 "steps": len(e.x) - 1, "c_reset": e.params.c_reset,
                 "x_final_1": float(e.x[-1, 0]), "x_final_2": float(e.x[-1, 1])}
                for k, e in enumerate(self.examples)]

    def to_json(self) -> dict:
        return {"experiment": self.experiment, "seed": self.seed, "total": self.total,
                "successes": self.successes, "trials": [e.to_json() for e in self.examples],
                "kinds": list(self.kinds), "elapsed_s": self.elapsed_s, "files": self.files,
                "note": "DEP alone, no arm; seed unused (examples are the first found in a fixed order)"}


def run_limit_cycles(
    *,
    seed: int = 0,
    params: DepParams | None = None,
    steps: int = 2000,
    probe: int = 12,
    kinds=GALLERY,
    out: Path | str | None = None,
    progress=None,
) -> LimitCycleStudy:
    """Fig. 2A: find one example of each kind (:func:`find_examples`) and draw them.

    Writes ``limit-cycles.csv``, ``limit-cycles.json`` and ``fig2a-limit-cycles.png`` into ``out``.
    """
    from dep_arm.experiments.protocols import check_seed
    from dep_arm.experiments.study import ensure_out, prepare_out, quiet, write_csv, write_study_json

    seed = check_seed(seed)
    progress = progress or quiet
    out = prepare_out(out) if out is not None else None
    t0 = time.perf_counter()
    examples = find_examples(params, steps=steps, probe=probe, kinds=kinds)
    for e in examples:
        angle = "" if e.angle is None else f", angle {e.angle:+.3f} rad"
        progress(f"limit-cycles {e.kind}{angle}: x0 = {np.round(e.x0, 3).tolist()}, C0 = {np.round(e.C0, 3).tolist()}")
    study = LimitCycleStudy(seed, tuple(kinds), examples, time.perf_counter() - t0)
    if out is not None:
        ensure_out(out)
        files = [write_csv(out / "limit-cycles.csv", study.rows()),
                 limit_cycle_figure(examples, out / "fig2a-limit-cycles.png")]
        write_study_json(study, out, files)
    return study


# --------------------------------------------------------------------------- figures


def limit_cycle_figure(examples: list[CycleExample], path: Path, tail: int = 24) -> Path:
    """Fig. 2A: each example's DEP-space path (light → dark blue), and x1, x2 over its last
    ``tail`` steps, where the limit cycle shows."""
    fig = figure(4.2 * max(len(examples), 1), 7.6)
    axes = fig.subplots(2, max(len(examples), 1), squeeze=False, height_ratios=[1.35, 1])
    for col, ex in enumerate(examples):
        top, bottom = axes[0, col], axes[1, col]
        dep_axes(top)
        steps = len(ex.x) - 1
        time_path(top, ex.x, linewidth=0.9)
        top.plot(*ex.x0, "o", color=START, markersize=7, zorder=4)
        angle = "" if ex.angle is None else f", angle {ex.angle:+.3f} rad"
        top.set_title(f"{ex.kind}{angle}\nx0 = {np.round(ex.x0, 3).tolist()}, "
                      f"C0 = {np.round(ex.C0, 2).tolist()}", fontsize=8.5)
        t = np.arange(steps - tail + 1, steps + 1)
        for i, colour in enumerate(("#08519c", "#e6550d")):
            bottom.plot(t, ex.x[-tail:, i], "-o", color=colour, markersize=3, linewidth=1, label=f"$x_{i + 1}$")
        bottom.set_ylim(-1.1, 1.1)
        bottom.set_xlabel("DEP step")
        bottom.legend(loc="lower right", fontsize=7)
        bottom.set_title(f"last {tail} of {steps} steps", fontsize=8.5)
    if examples:
        p = examples[0].params
        fig.suptitle(f"Limit cycles of short-circuit DEP (cf. paper Fig. 2A): κ = {p.kappa:g}, τ = {p.tau:g}, "
                     f"{'C reset' if p.c_reset else 'strict'}", fontsize=11)
    return save(fig, path)
