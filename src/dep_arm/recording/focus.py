"""What decides a search, in numbers a recording shows first: the step it opens at and its headline.

A found search opens at its hit; a search that found nothing opens at its best approach, the step
where the best candidate's error was smallest. Rerun opens a file at the last step of its timeline
(a blueprint cannot place the cursor), so a not-found recording animates the rollout up to that
step, and the headline says how the rest of the rollout behaved.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from dep_arm.search.result import SearchResult

#: Joint speed at the focus step above which a hit is a fly-by, not a settled reach [rad/step].
#: DEP at rest moves ~0 rad/step; a chaotic transient swings ±π rad in a step or two.
TRANSIENT_RAD_PER_STEP = 0.5


@dataclass(frozen=True)
class Focus:
    """The step a recording opens at, and why.

    Attributes:
        step: the hit step, or the best-approach step when nothing was found [steps].
        kind: "hit" or "best approach".
        error: the task error there ([m] reach, [m²] circle).
        end: the last step the recording animates (= step) [steps].
        total: the last step of the reference rollout [steps].
        joint_speed: the largest joint change into ``step``, |θ_step − θ_step−1| [rad/step].
        after: (min, max) of the finite error after ``step`` in the full rollout, or None.
    """

    step: int
    kind: str
    error: float
    end: int
    total: int
    joint_speed: float
    after: tuple[float, float] | None

    @property
    def transient(self) -> bool:
        """The end effector only passes through: its joints still swing fast at the focus step."""
        return self.joint_speed > TRANSIENT_RAD_PER_STEP


def focus_of(result: SearchResult) -> Focus:
    """The hit, or (nothing found) the step of the smallest finite error of ``result.rollout``."""
    rollout = result.rollout
    error = np.asarray(rollout.error, dtype=float)
    total = len(error) - 1
    if result.hit_step is not None:
        step, kind = int(result.hit_step), "hit"
    else:
        finite = np.where(np.isfinite(error), error, np.inf)
        step, kind = (int(np.argmin(finite)) if np.isfinite(finite).any() else total), "best approach"
    q = np.asarray(rollout.joint_angles, dtype=float)
    speed = float(np.max(np.abs(q[step] - q[step - 1]))) if step >= 1 else 0.0
    if kind == "hit" and result.kind == "circle":
        speed = 0.0  # the circle driver turns joint 1 by ω every step by construction; it is no fly-by
    tail = error[step + 1:]
    tail = tail[np.isfinite(tail)]
    after = (float(tail.min()), float(tail.max())) if len(tail) else None
    return Focus(step=step, kind=kind, error=float(error[step]), end=step, total=total, joint_speed=speed,
                 after=after)


def _unit(result: SearchResult) -> str:
    return result.task.unit


def _amount(value: float, unit: str) -> str:
    if unit == "m" and abs(value) < 0.1:
        return f"{value * 1000:.3g} mm"
    return f"{value:.4g} {unit}"


def headline(result: SearchResult, focus: Focus) -> str:
    """The result in one Markdown paragraph: found or not, search step, hit step, error, caveats."""
    unit = _unit(result)
    eps = f"ε = {result.tolerance:g} {unit}"
    what = ("mean squared radius error over the last rotation" if result.kind == "circle"
            else "distance to the target")
    if result.found:
        lines = [f"**FOUND ({result.kind})**",
                 f"Candidate **{result.search_steps}** of {result.candidates_tried} tried (search step), "
                 f"hit at DEP step **{focus.step}**: {what} {_amount(focus.error, unit)} < {eps}."]
    else:
        lines = [f"**NOT FOUND ({result.kind})**",
                 f"No candidate of {result.candidates_tried} came within {eps} in {result.rollout_steps} "
                 f"steps. Best: candidate **{result.best_candidate}**, closest at DEP step **{focus.step}** "
                 f"({what} {_amount(focus.error, unit)}), where this recording opens."]
        if focus.after is not None:
            lines.append(f"Shown up to that step of {focus.total}; after it the error stays between "
                         f"{_amount(focus.after[0], unit)} and {_amount(focus.after[1], unit)}.")
    if focus.transient:
        lines.append(f"⚠ Transient {focus.kind}: the tip passes through (a fly-by); the joints still move "
                     f"{focus.joint_speed:.2f} rad/step there, so it does not stay.")
    if result.robustness is not None:
        r = result.robustness
        names = " + ".join(r["perturbation"]["names"])
        diverges = ("never leaves the 1e-3 band around it" if r["divergence_step"] is None
                    else f"leaves the 1e-3 band around it at step {r['divergence_step']} (median)")
        lines.append(f"Robustness: {r['k']}/{r['K']} perturbed rollouts ({names}) succeed too "
                     f"(drawn cyan, the failing ones red); their DEP path {diverges}.")
        if result.fragile:  # fewer than all K: say so, and how to find one that survives them all
            lines.append(f"⚠ **FRAGILE**: fewer than all {r['K']} perturbed rollouts succeed, so this answer may be "
                         f"an accident of this code's rounding; the same search with `--objective robust` "
                         f"(Python: objective=\"robust\") finds the first that succeeds in all {r['K']}.")
    if result.kind == "circle":
        lines.append(f"The task judges the mean over one rotation, so the tip may leave the drawn band "
                     f"r ± √ε = {result.task.radius:g} ± {np.sqrt(result.tolerance):.3g} m at a single step.")
    return lines[0] + "\n\n" + " ".join(lines[1:])
