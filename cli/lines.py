"""The result lines of ``dep-arm reach``, ``circle`` and ``coverage``: numbers a person can act on.

Every error carries its unit and ε; a found reach says its distance and whether the hit is
transient (the recording's own test, :func:`dep_arm.recording.focus.focus_of`); a circle says its
mean squared radius error; every answer says how many perturbed re-runs also succeed, and a
fragile one (fewer than all K) gives the command that finds a robust one; a search that found
nothing says what to try next.
"""

from __future__ import annotations

import math
from collections.abc import Callable


def _number(value: float) -> str:
    return f"{value:.4g}"


def _round_up(value: float, digits: int = 2) -> float:
    """``value`` rounded up to ``digits`` significant digits (a tolerance the best error meets)."""
    if not (math.isfinite(value) and value > 0):
        return value
    scale = 10 ** (math.floor(math.log10(value)) - digits + 1)
    return math.ceil(value / scale - 1e-9) * scale


def perturbation_words(perturbation: dict) -> str:
    """What the perturbed rollouts changed, in words: "x0 moved by a relative 1e-09, libm's tanh"."""
    words = {"x0": f"x0 moved by a relative {perturbation.get('delta') or 0:g}", "tanh": "libm's tanh",
             "noise": f"sensor noise of σ = {perturbation.get('sigma') or 0:g}"}
    return ", ".join(words[name] for name in perturbation["names"])


def robustness_lines(robustness: dict, robust_command: Callable[[], str]) -> list[str]:
    """The robustness line, in full words, and for a fragile answer the command to run instead."""
    k, K = robustness["k"], robustness["K"]
    how = perturbation_words(robustness["perturbation"])
    step = robustness["divergence_step"]
    path = ("their DEP path never leaves the 1e-3 band around the answer's own" if step is None else
            f"their DEP path leaves the 1e-3 band around the answer's own at DEP step {step:,} (median)")
    if k == K:
        return [f"  robustness: all {K} perturbed re-runs ({how}) also succeed; {path}"]
    some = "none" if k == 0 else f"only {k}"
    return [f"  robustness: FRAGILE: {some} of {K} perturbed re-runs ({how}) succeed; {path}; the answer may be "
            "an accident of this code's exact rounding",
            f"  for a robust answer (the first that succeeds in all {K}): {robust_command()}"]


def _hit_line(result) -> str:
    from dep_arm.recording.focus import TRANSIENT_RAD_PER_STEP, focus_of

    unit, eps = result.task.unit, f"ε = {result.tolerance:g} {result.task.unit}"
    error = result.error_at_hit
    if result.kind == "circle":
        return (f"  mean squared radius error over the rotation ending at the hit: {_number(error)} {unit} < {eps} "
                f"(radius {result.task.radius:g} m)")
    focus = focus_of(result)
    ee = [round(float(v), 4) for v in result.rollout.ee[result.hit_step]]
    if focus.transient:
        how = (f"transient: yes, a fly-by: the joints still swing {focus.joint_speed:.2f} rad/step at the hit "
               f"(> {TRANSIENT_RAD_PER_STEP:g}), so the tip does not stay")
    else:
        how = (f"transient: no (the joints move {focus.joint_speed:.3g} rad/step at the hit, "
               f"≤ {TRANSIENT_RAD_PER_STEP:g})")
    return f"  distance to the target at the hit: {_number(error)} {unit} < {eps}, end effector at {ee} m; {how}"


def _next_steps(result, grid_size: int | None) -> str:
    """What to try when nothing was found: the options that would widen the search."""
    unit = result.task.unit
    tries = []
    best = float(result.rollout.best)
    if math.isfinite(best):
        tries.append(f"--tolerance {_round_up(best):g} (the best came within {_number(best)} {unit})")
    tries.append(f"--steps {2 * result.rollout_steps} (now {result.rollout_steps:,})")
    n = len(result.x0)
    if grid_size is not None and result.grid.describe().get("sampler") == "grid":
        finer = grid_size + 2
        tries.append(f"a finer --grid-size {finer} (now {grid_size}: {finer ** (n * n):,} candidates)")
    else:
        tries.append(f"--candidates {4 * len(result.grid)} (now {len(result.grid):,})")
    if result.objective == "robust":
        tries.append("--objective first (a success that need not survive every perturbed re-run)")
    return "  to try: " + ", ".join(tries[:-1]) + ", or " + tries[-1]


def result_lines(result, atlas, time_text: str, grid_size: int | None, robust_command: Callable[[], str]) -> list[str]:
    """The human summary of a search (without its recording line)."""
    lines = []
    if atlas is not None:
        lines.append(f"atlas: {'answered' if atlas.source == 'atlas' else 'no candidate verified'} after "
                     f"{atlas.atlas_tries} tries" + ("" if atlas.source == "atlas" else ", searched the grid")
                     + f" ({atlas.elapsed_s:.3f} s)")
    unit, eps = result.task.unit, f"ε = {result.tolerance:g} {result.task.unit}"
    if result.found:
        lines.append(f"{result.kind}: found C0 at search step {result.search_steps} of {len(result.grid)}, "
                     f"success at DEP step {result.hit_step} ({time_text})")
        lines.append(f"  C0 = {result.C0.tolist()}")
        lines.append(_hit_line(result))
        if result.robustness is not None:
            lines += robustness_lines(result.robustness, robust_command)
        return lines
    robustly = " in every perturbed re-run" if result.objective == "robust" else ""
    what = "mean squared radius error" if result.kind == "circle" else "distance"
    best = float(result.rollout.best)
    lines.append(f"{result.kind}: no C0 in {result.candidates_tried} candidates succeeded{robustly} within "
                 f"{result.rollout_steps} steps ({time_text})")
    lines.append(f"  best: candidate {result.best_candidate}, smallest {what} {_number(best)} {unit} vs {eps}")
    lines.append(_next_steps(result, grid_size))
    return lines


def coverage_lines(cov, summary: dict, time_text: str) -> list[str]:
    """The human summary of a coverage map (without its files' lines)."""
    return [f"coverage from {cov.start.tolist()} m: {100 * cov.fraction:.2f} % of {summary['cells_reachable']} "
            f"reachable cells reached ({summary['cells_covered']} cells; a cell counts when the end effector comes "
            f"within ε = {cov.tolerance:g} m of its centre; cells of {cov.resolution:g} m; "
            f"{len(cov.grid):,} candidates × {cov.steps:,} steps) ({time_text}; the mapping itself "
            f"{cov.elapsed_s:.2f} s once its kernel was loaded)"]
