"""Classic DEP through a simulated body (DESIGN.md §7): which modes emerge, how they answer a push,
and what short-circuit DEP does with the same κ (paper §4.2: body or rule?).

Protocol: the paper's arm (urdf/planar_2dof) in the vertical x–z plane, where gravity acts, and in
its own horizontal x–y plane; κ ∈ {1, 2, 3} (τ, ρ, h at the body's defaults: dep.cpp's τ = 10
ticks, ρ = 1e-12, h = 0); 20 seeds each (a seed
sets the small initial joint offsets, the only randomness). One run of 60 s per (plane, κ, seed),
pushed once at half time: PUSH_TORQUE on joint 0 for PUSH_DURATION; servos limited to
SERVO_EFFORT. 60 s, not 30: the recovery's windows hold two periods of the motion
(:mod:`dep_arm.body.modes`), and with 15 s on each side of the push every moving run sampled
(8 of 8 at κ = 2) was undecided.

Per run: the mode that emerged (over the 10 s before the push, :func:`emerged_mode`), how the
push ended (:func:`dep_arm.body.modes.recovery`: back in its pre-push mode, after how long, not
back, or undecided) and the mode at the end (last 10 s).

The control: each (plane, κ, seed) is run again with the push's torque set to 0 N m, which
changes nothing in the trajectory (tested bit for bit), and judged by the same criterion at the
same time. Chaotic motion drifts by itself, so the control's "recovered" is the criterion's base
rate: what the push causes is the difference between the pushed runs and their controls.

The contrast, short-circuit DEP (no body) with the same κ, τ, ρ, h (one DEP step per tick), classified by the attractor
classifier (:mod:`.attractors`: zero, period-2, rotation, read as rest, oscillation, rotation):
(a) from the closed loop's own start (its first sensor values, C0 = 0, zero velocities) and
(b) from the attractor map's start (C0 = I) at 20 seeded random x0 ∈ [−1, 1]²; each for the
attractor map's 5,000 DEP steps, so that it is classified on the attractor it settles in.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from dep_arm.body.result import MODES, OUTCOMES, BodyOptions, Push
from dep_arm.errors import ParameterError
from dep_arm.experiments import protocols
from dep_arm.params import DepParams

if TYPE_CHECKING:
    from dep_arm.body.result import BodyResult
    from dep_arm.experiments.study import Progress
    from dep_arm.kinematics import Arm

PLANES = ("xz", "xy")
DEFAULT_KAPPAS = (1.0, 2.0, 3.0)
DEFAULT_SEEDS = 20
DEFAULT_SECONDS = 60.0
#: The servos' torque limit [N m]: the URDF's 10 N m is a placeholder (urdf/planar_2dof/README.md,
#: item 5) below the 11.5 N m that holds the arm horizontal against gravity, so a saturated servo
#: lets it swing as a pendulum; 30 N m is what README "Classic DEP through a body" measured with.
SERVO_EFFORT = 30.0
#: The push: twice the servo limit for 0.1 s, an impulse of 6 N m s. Measured on the resting
#: horizontal arm (κ = 1, seed 0): 20 N m for 0.1 s moved it by 0.03 rad (the servo absorbs it,
#: nothing to recover from), 60 N m by 0.35 rad.
PUSH_TORQUE = 60.0
PUSH_DURATION = 0.1
PUSH_JOINT = 0
#: Short-circuit DEP's kinds, read as the body's modes.
SHORT_CIRCUIT_MODES = {"zero": "rest", "period-2": "oscillation", "rotation": "rotation"}


@dataclass
class BodyStudy:
    """The runs of the body experiment, plane-major, then κ, then seed.

    ``total`` counts runs and ``successes`` those that ran to the end with finite results (a
    recovery is an outcome, not a success); ``controls[i]`` is ``runs[i]`` with a push of 0 N m
    (module docstring); ``short_circuit`` holds the contrast per κ.
    """

    runs: list[BodyResult]
    controls: list[BodyResult]
    labels: list[dict]
    kappas: tuple[float, ...]
    seeds: int
    seconds: float
    push: Push
    short_circuit: list[dict]
    elapsed_s: float
    files: list[str] = field(default_factory=list)
    experiment: str = "body"
    seed: int = 0

    #: What ``successes`` counts, for the command's first line.
    success_word = "ran to the end"

    @property
    def total(self) -> int:
        return len(self.runs)

    @property
    def successes(self) -> int:
        return sum(1 for r, c in zip(self.runs, self.controls) if _finite(r) and _finite(c))

    @property
    def all_found(self) -> bool:
        return self.successes == self.total

    def rows(self) -> list[dict]:
        """One CSV row per run."""
        return [run_row(label, r, c) for label, r, c in zip(self.labels, self.runs, self.controls)]

    def summary_rows(self) -> list[dict]:
        """Per (plane, κ): how often each mode emerged, how the push ended, the mode at the end."""
        out = []
        for plane in PLANES:
            for kappa in self.kappas:
                mine = [k for k, label in enumerate(self.labels) if label["plane"] == plane
                        and label["kappa"] == kappa]
                if not mine:
                    continue
                runs = [self.runs[k] for k in mine]
                outcomes = [r.pushes[0] for r in runs if r.pushes]
                controls = [self.controls[k].pushes[0] for k in mine if self.controls[k].pushes]
                recovered = [o.recovery_s for o in outcomes if o.outcome == "recovered" and o.recovery_s is not None]
                control_recovered = [o.recovery_s for o in controls if o.outcome == "recovered"
                                     and o.recovery_s is not None]
                out.append({
                    "plane": plane, "kappa": kappa, "runs": len(runs),
                    "emerged": _counts(emerged_mode(r) for r in runs),
                    "end": _counts(r.mode for r in runs),
                    "pushed": len(outcomes), "recovered": len(recovered),
                    "fraction_recovered": len(recovered) / len(outcomes) if outcomes else None,
                    "median_recovery_s": float(np.median(recovered)) if recovered else None,
                    "max_recovery_s": float(np.max(recovered)) if recovered else None,
                    "new_mode": sum(1 for o in outcomes if o.outcome == "new mode"),
                    # "new mode" also when the mode's name stayed but its amplitude or frequency moved by > 10 %
                    "new_mode_same_name": sum(1 for o in outcomes if o.outcome == "new mode"
                                              and o.mode_after == o.mode_before),
                    "fraction_new_mode": (sum(1 for o in outcomes if o.outcome == "new mode") / len(outcomes)
                                          if outcomes else None),
                    "transitions": _tally(f"{o.mode_before} → {o.mode_after}" for o in outcomes
                                          if o.outcome == "new mode"),
                    "undecided": sum(1 for o in outcomes if o.outcome == "undecided"),
                    "median_window_s": float(np.median([o.window_s for o in outcomes])) if outcomes else None,
                    # the same criterion on the unpushed run: how often it says "back" without a push
                    "control": _counts([o.outcome for o in controls], OUTCOMES),
                    "control_median_recovery_s": float(np.median(control_recovered)) if control_recovered else None,
                    # both judged (neither undecided): pushed and control outcome side by side
                    "paired": _tally(f"pushed {o.outcome} / control {c.outcome}" for o, c in zip(outcomes, controls)
                                     if "undecided" not in (o.outcome, c.outcome)),
                })
        return out

    def contrast(self) -> list[dict]:
        """Per κ: the modes the body's runs settled in (both planes) beside short-circuit DEP's."""
        rows = {row["kappa"]: row for row in self.short_circuit}
        out = []
        for kappa in self.kappas:
            entry = {"kappa": kappa}
            for plane in PLANES:
                runs = [r for r, label in zip(self.runs, self.labels) if label["plane"] == plane
                        and label["kappa"] == kappa]
                entry[f"body_{plane}"] = _counts(emerged_mode(r) for r in runs)
            entry.update({k: v for k, v in rows.get(kappa, {}).items() if k != "kappa"})
            out.append(entry)
        return out

    def summary_lines(self) -> list[str]:
        """The command's lines: per plane × κ, the modes that emerged and how the push ended."""
        lines = []
        for row in self.summary_rows():
            emerged = ", ".join(f"{m} {n}" for m, n in row["emerged"].items() if n)
            median = "–" if row["median_recovery_s"] is None else f"{row['median_recovery_s']:.2f} s"
            control = row["control"]
            lines.append(f"{row['plane']} κ {row['kappa']:g}: {emerged}; push: {row['recovered']}/{row['pushed']} "
                         f"recovered (median {median}), {row['new_mode']} new mode "
                         f"({row['new_mode_same_name']} of them the same mode, other amplitude or frequency), "
                         f"{row['undecided']} undecided; without the push: {control['recovered']} recovered, "
                         f"{control['new mode']} new mode, {control['undecided']} undecided")
        for row in self.contrast():
            rule = ", ".join(f"{m} {n}" for m, n in row.get("short_circuit_identity", {}).items() if n)
            lines.append(f"short-circuit DEP κ {row['kappa']:g} (C0 = I, random x0): {rule}")
        return lines

    def to_json(self) -> dict:
        return {"experiment": self.experiment, "total": self.total, "successes": self.successes,
                "protocol": {"planes": list(PLANES), "kappas": list(self.kappas), "seeds": self.seeds,
                             "seconds": self.seconds, "push": vars(self.push), "effort": SERVO_EFFORT,
                             "params": {k: v for k, v in _params(1.0).to_dict().items() if k != "kappa"},
                             "modes": list(MODES)},
                "summary": self.summary_rows(), "contrast": self.contrast(),
                "trials": [dict(r.to_json(), protocol=label, control={"pushes": c.to_json()["pushes"], "mode": c.mode})
                           for label, r, c in zip(self.labels, self.runs, self.controls)],
                "elapsed_s": self.elapsed_s, "files": self.files}


def _counts(values, names=MODES) -> dict[str, int]:
    """How often each of ``names`` occurs (every one, in that order, 0 when absent)."""
    values = list(values)
    return {m: values.count(m) for m in names}


def _tally(values) -> dict[str, int]:
    """How often each value occurs, most frequent first."""
    values = list(values)
    return dict(sorted(((v, values.count(v)) for v in set(values)), key=lambda kv: (-kv[1], kv[0])))


def emerged_mode(r: BodyResult) -> str:
    """The mode over the SUMMARY_SECONDS (10 s) before the first push, or the run's last 10 s
    without one: the window the run's own mode is judged on. (The recovery judges on its own window,
    two periods of the motion; a 5 s window held at most one period of the arm's slowest swings,
    0.1–0.2 Hz: on the 30 s protocol it disagreed with 10 s on 27 of 120 runs.)"""
    from dep_arm.body import modes

    if not r.pushes:
        return r.mode
    tr = r.trajectory
    window = tr.q[(tr.time >= r.pushes[0].push.time - modes.SUMMARY_SECONDS) & (tr.time < r.pushes[0].push.time)]
    return modes.classify(window, 1.0 / r.options.control_hz) if len(window) >= 2 else r.mode


def _finite(r: BodyResult) -> bool:
    tr = r.trajectory
    return bool(np.isfinite(r.energy_end) and all(np.isfinite(getattr(tr, name)).all() for name in
                                                  ("q", "qd", "torque", "C", "kinetic", "potential")))


def _params(kappa: float) -> DepParams:
    """The rule's parameters at κ: the body's defaults for the rest (dep.cpp's τ and ρ,
    :func:`dep_arm.body.controller.body_params`), for the closed loop and the short-circuit alike, so
    the two differ only in what closes the loop."""
    from dep_arm.body.controller import body_params

    return body_params(kappa=kappa)


def run_columns(r: BodyResult, control: BodyResult | None) -> dict:
    """What one run did and how its control (the same run pushed with 0 N m) judged the same moment, as
    typed values: None where there is no push (and so no control) or no recovery time."""
    o = r.pushes[0] if r.pushes else None
    c = control.pushes[0] if control is not None and control.pushes else None
    return {"mode_emerged": emerged_mode(r), "mode_before": o.mode_before if o else None,
            "outcome": o.outcome if o else None, "recovery_s": o.recovery_s if o else None,
            "window_s": o.window_s if o else None, "needed_s": o.needed_s if o else None,
            "control_outcome": c.outcome if c else None, "control_recovery_s": c.recovery_s if c else None,
            "control_window_s": c.window_s if c else None,
            "mode_after": o.mode_after if o else None, "mode_end": r.mode,
            "push_time": o.push.time if o else None, "push_joint": o.push.joint if o else None,
            "push_torque": o.push.torque if o else None, "push_duration": o.push.duration if o else None,
            "energy_end": r.energy_end}


def run_row(label: dict, r: BodyResult, control: BodyResult | None) -> dict:
    """The CSV columns of one run and its control (:func:`run_columns`, "" for None), its joints and timing."""
    row = dict(label, **{k: "" if v is None else v for k, v in run_columns(r, control).items()})
    for j in r.joints:
        row[f"{j.name}_amplitude"], row[f"{j.name}_frequency"] = j.amplitude, j.frequency
    row.update(realtime_factor=r.realtime_factor, wall_s=r.wall_s, recording=r.recording or "")
    return row


def run_with_control(arm: Arm, params: DepParams, options: BodyOptions) -> tuple[BodyResult, BodyResult | None]:
    """The run of ``options`` and its control: the same run with every push at 0 N m (module docstring),
    None without a push."""
    import dataclasses

    from dep_arm.body import simulate

    result = simulate(arm, params, options)
    if not options.pushes:
        return result, None
    unpushed = tuple(dataclasses.replace(p, torque=0.0) for p in options.pushes)
    return result, simulate(arm, params, dataclasses.replace(options, pushes=unpushed))


def check_protocol(kappas, seeds, seconds, push_torque) -> tuple[tuple[float, ...], int, float, float]:
    """The protocol's numbers, or a ParameterError that says what would be valid."""
    kappas = protocols.distinct_positive("kappas", kappas)
    seeds = protocols.check_count("seeds", seeds)
    shortest = 2 * PUSH_DURATION + 0.2  # the push at half time, and time after it to recover
    if isinstance(seconds, bool) or not isinstance(seconds, (int, float)) or not np.isfinite(seconds) \
            or seconds < shortest:
        raise ParameterError("seconds", seconds, f"must be a finite number of seconds ≥ {shortest:g} (the push "
                             "comes at half time, and the recovery needs time after it), e.g. 30")
    if isinstance(push_torque, bool) or not isinstance(push_torque, (int, float)) or not np.isfinite(push_torque):
        raise ParameterError("push_torque", push_torque, f"must be a finite torque [N m], e.g. {PUSH_TORQUE:g}")
    runs = 2 * len(PLANES) * len(kappas) * seeds  # each pushed run beside its control
    if runs > MAX_RUNS:  # refused before the first run, not hours into them
        raise ParameterError("seeds", seeds, f"makes {runs:,} runs of {seconds:g} s ({len(kappas)} κ × "
                             f"{len(PLANES)} planes × {seeds:,} seeds × 2 with the controls), more than the protocol "
                             f"runs ({MAX_RUNS:,}); give at most {MAX_RUNS // (runs // seeds):,} seeds, or a sweep of "
                             "kind body on a cluster")
    return kappas, seeds, float(seconds), float(push_torque)


#: Most runs of one protocol in one process (pushed and control).
MAX_RUNS = 20_000


def short_circuit_contrast(kappa: float, starts: np.ndarray, seeds: int, steps: int) -> dict:
    """Short-circuit DEP at κ: (a) from the closed loop's starts (x0 rows of ``starts``, C0 = 0),
    (b) from ``seeds`` random x0 ∈ [−1, 1]² with C0 = I; each run ``steps`` DEP steps, classified
    by :func:`.attractors.classify`, counted as the body's mode names."""
    from dep_arm.experiments.attractors import CLASS_NAMES, DEFAULT_KEEP, DEFAULT_MAP_C0, classify, dep_tails

    params = _params(kappa)
    window = max(1, min(100, steps // 2))
    random_x0 = protocols.rng(0, protocols.SHORT_CIRCUIT_STARTS).uniform(-1.0, 1.0, size=(seeds, 2))
    out = {"kappa": kappa, "steps": steps}
    for key, x0s, C0 in (("short_circuit_body_start", starts, np.zeros((2, 2))),
                         ("short_circuit_identity", random_x0, np.asarray(DEFAULT_MAP_C0, dtype=float))):
        tails = dep_tails(np.ascontiguousarray(x0s[:, :2]), C0, params, steps, min(DEFAULT_KEEP, steps + 1), window)
        labels = classify(tails, params).label
        out[key] = _counts(SHORT_CIRCUIT_MODES[CLASS_NAMES[int(k)]] for k in labels)
    return out


def run_body_experiment(
    arm: Arm | None = None,
    *,
    kappas=DEFAULT_KAPPAS,
    seeds: int = DEFAULT_SEEDS,
    seconds: float = DEFAULT_SECONDS,
    push_torque: float = PUSH_TORQUE,
    out: Path | str | None = None,
    record: bool = True,
    progress: Progress | None = None,
) -> BodyStudy:
    """Run the protocol (module docstring) and write ``body.csv`` (one row per run), ``body.json``,
    ``body-modes.png`` and, with ``record``, one recording per run under ``recordings/`` in ``out``."""
    import dataclasses

    from dep_arm.experiments.reach import default_arm
    from dep_arm.experiments.study import ensure_out, prepare_out, quiet, write_csv, write_json

    kappas, seeds, seconds, push_torque = check_protocol(kappas, seeds, seconds, push_torque)
    if arm is not None and arm.n_joints != 2:
        raise ParameterError("arm", arm.urdf_path.name, "must have 2 joints: the contrast is with the paper's "
                             "two-neuron short-circuit DEP")
    out = prepare_out(out) if out is not None else None
    progress = progress or quiet
    arm = arm or default_arm()
    push = Push(time=seconds / 2, joint=PUSH_JOINT, torque=push_torque, duration=PUSH_DURATION)
    t0 = time.perf_counter()
    runs, controls, labels = [], [], []
    total = len(PLANES) * len(kappas) * seeds
    for plane in PLANES:
        for kappa in kappas:
            for seed in range(seeds):
                options = BodyOptions(seconds=seconds, plane=plane, pushes=(push,), seed=seed, effort=SERVO_EFFORT)
                result, control = run_with_control(arm, _params(kappa), options)
                name = f"body-{plane}-k{kappa:g}-s{seed}"
                if out is not None and record:
                    from dep_arm.recording.body import record_body

                    written = record_body(result, ensure_out(out) / "recordings" / f"{name}.rrd", arm)
                    result = dataclasses.replace(result, recording=str(written))
                runs.append(result)
                controls.append(control)
                labels.append({"run": name, "plane": plane, "kappa": kappa, "seed": seed})
                o = result.pushes[0]
                ending = (f"recovered in {o.recovery_s:.2f} s" if o.outcome == "recovered" and o.recovery_s is not None
                          else f"{o.outcome} ({o.mode_after})")
                progress(f"body {len(runs):>{len(str(total))}}/{total} {name}: {emerged_mode(result)}, push {ending}, "
                         f"control {controls[-1].pushes[0].outcome}, end {result.mode} ({result.wall_s:.2f} s)")
    from dep_arm.experiments.attractors import DEFAULT_MAP_STEPS

    contrast = []
    for kappa in kappas:
        # One start per seed: the seed alone sets the initial angles, the same in both planes.
        starts = np.array([r.trajectory.x[0] for r, label in zip(runs, labels)
                           if label["kappa"] == kappa and label["plane"] == PLANES[0]])
        contrast.append(short_circuit_contrast(kappa, starts, seeds, DEFAULT_MAP_STEPS))
    study = BodyStudy(runs, controls, labels, kappas, seeds, seconds, push, contrast, time.perf_counter() - t0)
    if out is not None:
        from dep_arm.experiments.body_figures import body_figure

        ensure_out(out)
        files = [write_csv(out / "body.csv", study.rows()), body_figure(study, out / "body-modes.png")]
        study.files = [str(f) for f in [*files, out / "body.json"]] + [r.recording for r in runs if r.recording]
        write_json(out / "body.json", study.to_json())
    return study
