"""A plasticity rule through a simulated body (DESIGN.md §7): which modes emerge, how they answer a
push, and what the same rule does with the body removed (paper §4.2: body or rule?).

Protocol: the paper's arm (urdf/planar_2dof) in the vertical x–z plane, where gravity acts, and in
its own horizontal x–y plane; rules ``rules`` (default: dep and its control none, κ = 0: the
servos alone); κ ∈ {1, 2, 3} (τ, ρ, h at the body's defaults: dep.cpp's τ = 10 ticks, ρ = 1e-12,
h = 0; rule none runs once, at κ = 0); 20 seeds each (a seed sets the small initial joint
offsets, the only randomness). One run of 60 s per (rule, plane, κ, seed), pushed once at half
time: PUSH_TORQUE on joint 0 for PUSH_DURATION; servos limited to SERVO_EFFORT.

Per run: the mode that emerged (over the 10 s before the push, :func:`emerged_mode`), the push
judged against the run's unpushed twin (:mod:`dep_arm.body.twin`: bit-identical until the push;
rejoined its trajectory, back in its mode, or a new mode: always decided), the mode at the end.

The contrast, under the same classifier (:func:`dep_arm.body.modes.classify`) on the same signal
(joint angles; short-circuit DEP's read out as eq 11, θ = centre + half_range · x) over the same
window (the 10 s before the push, one DEP step per control tick): the same rule and parameters
with the body removed, (a) from the body run's own start (its first sensor reading, the rule's C0,
zero velocities) and (b) from the attractor map's start (C0 = I) at 20 seeded random x0 ∈ [−1, 1]².
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from dep_arm.body.result import MODES, OUTCOMES, BodyOptions, Push
from dep_arm.checks import is_real
from dep_arm.errors import ParameterError
from dep_arm.experiments import protocols
from dep_arm.experiments.study import Outcome
from dep_arm.params import DepParams

if TYPE_CHECKING:
    from dep_arm.body.result import BodyResult
    from dep_arm.experiments.study import Progress
    from dep_arm.kinematics import Arm

PLANES = ("xz", "xy")
DEFAULT_RULES = ("dep", "none")
DEFAULT_KAPPAS = (1.0, 2.0, 3.0)
DEFAULT_SEEDS = 20
DEFAULT_SECONDS = 60.0
#: The servos' torque limit [N m]: the URDF's 10 N m is a placeholder (urdf/planar_2dof/README.md,
#: item 5) below the 11.5 N m that holds the arm horizontal against gravity, so a saturated servo
#: lets it swing as a pendulum; 30 N m is what docs/body.md measured with.
SERVO_EFFORT = 30.0
#: The push: twice the servo limit for 0.1 s, an impulse of 6 N m s. Measured on the resting
#: horizontal arm (κ = 1, seed 0): 20 N m for 0.1 s moved it by 0.03 rad (the servo absorbs it,
#: nothing to recover from), 60 N m by 0.35 rad.
PUSH_TORQUE = 60.0
PUSH_DURATION = 0.1
PUSH_JOINT = 0


@dataclass
class BodyStudy(Outcome):
    """The runs of the body experiment, rule-major, then plane, κ, seed.

    ``total`` counts runs and ``successes`` those that ran to the end with finite results (a push's
    outcome is an outcome, not a success); ``short_circuit`` holds the contrast per (rule, κ).
    """

    runs: list[BodyResult]
    labels: list[dict]
    rules: tuple[str, ...]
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
        return sum(1 for r in self.runs if _finite(r))

    def rows(self) -> list[dict]:
        """One CSV row per run."""
        return [run_row(label, r) for label, r in zip(self.labels, self.runs)]

    def _cells(self):
        for rule in self.rules:
            for plane in PLANES:
                for kappa in _rule_kappas(rule, self.kappas):
                    mine = [r for r, label in zip(self.runs, self.labels) if label["rule"] == rule
                            and label["plane"] == plane and label["kappa"] == kappa]
                    if mine:
                        yield rule, plane, kappa, mine

    def summary_rows(self) -> list[dict]:
        """Per (rule, plane, κ): how often each mode emerged, how the push ended against the twin."""
        out = []
        for rule, plane, kappa, runs in self._cells():
            outcomes = [r.pushes[0] for r in runs if r.pushes]
            back = [o.recovery_s for o in outcomes if o.recovery_s is not None]
            rejoin = [o.rejoin_s for o in outcomes if o.rejoin_s is not None]
            out.append({
                "rule": rule, "plane": plane, "kappa": kappa, "runs": len(runs),
                "emerged": _counts(emerged_mode(r) for r in runs), "end": _counts(r.mode for r in runs),
                "pushed": len(outcomes), "outcomes": _counts((o.outcome for o in outcomes), OUTCOMES),
                "recovered": sum(1 for o in outcomes if o.outcome in ("rejoined", "recovered")),
                "median_recovery_s": _median(back), "median_rejoin_s": _median(rejoin),
                "median_peak_q_divergence": _median([o.peak_q_divergence for o in outcomes]),
                "median_end_q_divergence": _median([o.end_q_divergence for o in outcomes]),
                "transitions": _tally(f"{o.twin_mode} → {o.mode_after}" for o in outcomes
                                      if o.outcome == "new mode"),
                "max_speed": float(max(np.max(np.abs(r.trajectory.qd)) for r in runs)),
            })
        return out

    def contrast(self) -> list[dict]:
        """Per (rule, κ): the modes the body's runs settled in (both planes) beside the same rule's without
        the body, every column under the same classifier, on joint angles, over the same window."""
        rows = {(row["rule"], row["kappa"]): row for row in self.short_circuit}
        out = []
        for rule in self.rules:
            for kappa in _rule_kappas(rule, self.kappas):
                entry = {"rule": rule, "kappa": kappa}
                for plane in PLANES:
                    runs = [r for r, label in zip(self.runs, self.labels) if label["rule"] == rule
                            and label["plane"] == plane and label["kappa"] == kappa]
                    entry[f"body_{plane}"] = _counts(emerged_mode(r) for r in runs)
                entry.update({k: v for k, v in rows.get((rule, kappa), {}).items() if k not in ("rule", "kappa")})
                out.append(entry)
        return out

    def summary_lines(self) -> list[str]:
        """The command's lines: per rule × plane × κ, the modes that emerged and how the push ended."""
        lines = []
        for row in self.summary_rows():
            emerged = ", ".join(f"{m} {n}" for m, n in row["emerged"].items() if n)
            o = row["outcomes"]
            lines.append(f"{row['rule']} {row['plane']} κ {row['kappa']:g}: {emerged}; push vs its unpushed twin: "
                         f"{o['rejoined']} rejoined, {o['recovered']} back in the twin's mode, {o['new mode']} new "
                         f"mode (median peak divergence {_fmt(row['median_peak_q_divergence'])} rad)")
        for row in self.contrast():
            alone = ", ".join(f"{m} {n}" for m, n in row.get("short_circuit_body_start", {}).items() if n)
            lines.append(f"{row['rule']} κ {row['kappa']:g} without the body, from the body's start: {alone}")
        return lines

    def to_json(self) -> dict:
        return {"experiment": self.experiment, "total": self.total, "successes": self.successes,
                "protocol": {"rules": list(self.rules), "planes": list(PLANES), "kappas": list(self.kappas),
                             "seeds": self.seeds, "seconds": self.seconds, "push": vars(self.push),
                             "effort": SERVO_EFFORT,
                             "params": {k: v for k, v in _params(1.0).to_dict().items() if k != "kappa"},
                             "modes": list(MODES), "classifier": "dep_arm.body.modes.classify on joint angles"},
                "summary": self.summary_rows(), "contrast": self.contrast(),
                "trials": [dict(r.to_json(), protocol=label) for label, r in zip(self.labels, self.runs)],
                "elapsed_s": self.elapsed_s, "files": self.files}


def _fmt(value) -> str:
    return "–" if value is None else f"{value:.3g}"


def _median(values) -> float | None:
    values = list(values)
    return float(np.median(values)) if values else None


def _rule_kappas(rule: str, kappas) -> tuple[float, ...]:
    """Rule none has no gain: it runs once, labelled κ = 0."""
    return (0.0,) if rule == "none" else tuple(kappas)


def _counts(values, names=MODES) -> dict[str, int]:
    """How often each of ``names`` occurs (every one, in that order, 0 when absent)."""
    values = list(values)
    return {m: values.count(m) for m in names}


def _tally(values) -> dict[str, int]:
    """How often each value occurs, most frequent first."""
    values = list(values)
    return dict(sorted(((v, values.count(v)) for v in set(values)), key=lambda kv: (-kv[1], kv[0])))


def emerged_window(r: BodyResult) -> slice:
    """The rows the run's own mode is judged on: the SUMMARY_SECONDS (10 s) before the first push, or the
    run's last 10 s without one."""
    from dep_arm.body import modes

    ticks, hz = r.trajectory.time.shape[0], r.options.control_hz
    stop = int(round(r.pushes[0].push.time * hz)) if r.pushes else ticks
    return slice(max(0, stop - int(round(modes.SUMMARY_SECONDS * hz))), max(stop, 2))


def emerged_mode(r: BodyResult) -> str:
    """The mode over :func:`emerged_window` (the shared classifier, on the joint angles)."""
    from dep_arm.body import modes

    return modes.classify(r.trajectory.q[emerged_window(r)], 1.0 / r.options.control_hz)


def emerged_amplitude(r: BodyResult) -> float:
    """The joints' mean amplitude (half the peak-to-peak angle) [rad] over :func:`emerged_window`."""
    from dep_arm.body import modes

    return float(np.mean(modes.amplitudes(r.trajectory.q[emerged_window(r)])))


def _finite(r: BodyResult) -> bool:
    tr = r.trajectory
    return bool(np.isfinite(r.energy_end) and all(np.isfinite(getattr(tr, name)).all() for name in
                                                  ("q", "qd", "torque", "C", "kinetic", "potential")))


def _params(kappa: float) -> DepParams:
    """The rule's parameters at κ: the body's defaults for the rest (dep.cpp's τ and ρ,
    :func:`dep_arm.body.controller.body_params`), for the body and the short circuit alike, so the
    two differ only in what closes the loop. Rule none's κ = 0 is carried as 1 (it reads no κ)."""
    from dep_arm.body.controller import body_params

    return body_params(kappa=kappa if kappa > 0 else 1.0)


def run_columns(r: BodyResult) -> dict:
    """What one run did and how its push ended against its unpushed twin, as typed values (None where
    there is no push or no time)."""
    o = r.pushes[0] if r.pushes else None
    keys = ("mode_before", "twin_mode", "mode_after", "outcome", "recovery_s", "rejoin_s", "peak_q_divergence",
            "end_q_divergence", "peak_c_divergence", "end_c_divergence", "window_s")
    row = {"rule": r.options.rule, "mode_emerged": emerged_mode(r), "mode_end": r.mode}
    row.update({k: getattr(o, k) if o else None for k in keys})
    row.update({"push_time": o.push.time if o else None, "push_joint": o.push.joint if o else None,
                "push_torque": o.push.torque if o else None, "push_duration": o.push.duration if o else None,
                "energy_end": r.energy_end, "max_speed": float(np.max(np.abs(r.trajectory.qd))),
                "amplitude_emerged": emerged_amplitude(r)})
    return row


def run_row(label: dict, r: BodyResult) -> dict:
    """The CSV columns of one run (:func:`run_columns`, "" for None), its joints and timing."""
    row = dict(label, **{k: "" if v is None else v for k, v in run_columns(r).items()})
    for j in r.joints:
        row[f"{j.name}_amplitude"], row[f"{j.name}_frequency"] = j.amplitude, j.frequency
    row.update(realtime_factor=r.realtime_factor, wall_s=r.wall_s, recording=r.recording or "")
    return row


def check_protocol(rules, kappas, seeds, seconds, push_torque):
    """The protocol's values, or a ParameterError that says what would be valid."""
    from dep_arm.body.rules import RULES

    rules = tuple(rules)
    for rule in rules:
        if rule not in RULES:
            raise ParameterError("rules", rule, f"must be among {', '.join(RULES)}")
    if not rules or len(set(rules)) != len(rules):
        raise ParameterError("rules", ",".join(rules), "must name at least one rule, each once")
    kappas = protocols.distinct_positive("kappas", kappas)
    seeds = protocols.check_count("seeds", seeds)
    shortest = 2 * PUSH_DURATION + 0.2  # the push at half time, and time after it to recover
    if not is_real(seconds) or not np.isfinite(seconds) \
            or seconds < shortest:
        raise ParameterError("seconds", seconds, f"must be a finite number of seconds ≥ {shortest:g} (the push "
                             "comes at half time, and the recovery needs time after it), e.g. 30")
    if not is_real(push_torque) or not np.isfinite(push_torque):
        raise ParameterError("push_torque", push_torque, f"must be a finite torque [N m], e.g. {PUSH_TORQUE:g}")
    runs = 2 * len(rules) * len(PLANES) * len(kappas) * seeds  # each pushed run beside its twin
    if runs > MAX_RUNS:  # refused before the first run, not hours into them
        raise ParameterError("seeds", seeds, f"makes {runs:,} runs of {seconds:g} s ({len(rules)} rules × "
                             f"{len(kappas)} κ × {len(PLANES)} planes × {seeds:,} seeds × 2 with the twins), more "
                             f"than the protocol runs ({MAX_RUNS:,}); give at most {MAX_RUNS // (runs // seeds):,} "
                             "seeds, or a sweep of kind body on a cluster")
    return rules, kappas, seeds, float(seconds), float(push_torque)


#: Most runs of one protocol in one process (pushed and unpushed twin).
MAX_RUNS = 20_000


def short_circuit_mode(rule: str, kappa: float, x0: np.ndarray, c0: str, ticks: int, window: slice,
                       centre: np.ndarray, half: np.ndarray, control_hz: float, options: BodyOptions) -> str:
    """The mode of ``rule`` at κ without the body, from sensors x0 and C0 named ``c0``: ``ticks`` DEP steps
    (:func:`dep_arm.body.rules.short_circuit`), read out as joint angles (eq 11) and classified over
    ``window`` by the body's classifier."""
    from dep_arm.body import modes
    from dep_arm.body.rules import initial_c, short_circuit

    params = _params(kappa)
    run = short_circuit(rule, x0, initial_c(c0, len(x0)), params, ticks, options.timedist, options.smoothing)
    return modes.classify(centre + half * run["x"][window], 1.0 / control_hz)


def short_circuit_contrast(rule: str, kappa: float, runs: list[BodyResult], seeds: int, arm: Arm) -> dict:
    """The rule at κ without the body: (a) from each body run's start (its first sensors, its C0),
    (b) from ``seeds`` random x0 ∈ [−1, 1]² with C0 = I; each as long as the body runs, classified over
    the same window (:func:`emerged_window`) by the same classifier, counted as the body's modes."""
    from dep_arm.body.rules import DEFAULT_C0

    centre, half = np.asarray(arm.joint_centre, dtype=float), np.asarray(arm.joint_half_range, dtype=float)
    r0 = runs[0]
    ticks, window, hz = r0.trajectory.time.shape[0], emerged_window(r0), r0.options.control_hz
    random_x0 = protocols.rng(0, protocols.SHORT_CIRCUIT_STARTS).uniform(-1.0, 1.0, size=(seeds, arm.n_joints))
    own = [short_circuit_mode(rule, kappa, r.trajectory.x[0], r.options.c0 or DEFAULT_C0[rule], ticks, window,
                              centre, half, hz, r.options) for r in runs]
    mapped = [short_circuit_mode(rule, kappa, x0, "identity", ticks, window, centre, half, hz, r0.options)
              for x0 in random_x0]
    return {"rule": rule, "kappa": kappa, "ticks": ticks,
            "short_circuit_body_start": _counts(own), "short_circuit_identity": _counts(mapped)}


def run_body_experiment(
    arm: Arm | None = None,
    *,
    rules=DEFAULT_RULES,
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

    from dep_arm.body import simulate
    from dep_arm.experiments.reach import default_arm
    from dep_arm.experiments.study import ensure_out, prepare_out, quiet, write_csv, write_study_json

    rules, kappas, seeds, seconds, push_torque = check_protocol(rules, kappas, seeds, seconds, push_torque)
    if arm is not None and arm.n_joints != 2:
        raise ParameterError("arm", arm.urdf_path.name, "must have 2 joints: the contrast is with the paper's "
                             "two-neuron short-circuit DEP")
    out = prepare_out(out) if out is not None else None
    progress = progress or quiet
    arm = arm or default_arm()
    push = Push(time=seconds / 2, joint=PUSH_JOINT, torque=push_torque, duration=PUSH_DURATION)
    t0 = time.perf_counter()
    runs, labels = [], []
    cells = [(rule, plane, kappa) for rule in rules for plane in PLANES for kappa in _rule_kappas(rule, kappas)]
    total = len(cells) * seeds
    for rule, plane, kappa in cells:
        for seed in range(seeds):
            options = BodyOptions(seconds=seconds, plane=plane, pushes=(push,), seed=seed, effort=SERVO_EFFORT,
                                  rule=rule)
            result = simulate(arm, _params(kappa), options)
            name = f"body-{rule}-{plane}-k{kappa:g}-s{seed}"
            if out is not None and record:
                from dep_arm.recording.body import record_body

                written = record_body(result, ensure_out(out) / "recordings" / f"{name}.rrd", arm)
                result = dataclasses.replace(result, recording=str(written))
            runs.append(result)
            labels.append({"run": name, "rule": rule, "plane": plane, "kappa": kappa, "seed": seed})
            o = result.pushes[0]
            progress(f"body {len(runs):>{len(str(total))}}/{total} {name}: {emerged_mode(result)}, push {o.outcome} "
                     f"(peak {o.peak_q_divergence:.2f} rad), end {result.mode} ({result.wall_s:.2f} s)")
    contrast = []
    for rule in rules:
        for kappa in _rule_kappas(rule, kappas):
            # One start per seed: the seed alone sets the initial angles, the same in both planes.
            mine = [r for r, label in zip(runs, labels) if label["rule"] == rule and label["kappa"] == kappa
                    and label["plane"] == PLANES[0]]
            contrast.append(short_circuit_contrast(rule, kappa, mine, seeds, arm))
    study = BodyStudy(runs, labels, rules, kappas, seeds, seconds, push, contrast, time.perf_counter() - t0)
    if out is not None:
        from dep_arm.experiments.body_figures import body_figure

        ensure_out(out)
        files = [write_csv(out / "body.csv", study.rows()), body_figure(study, out / "body-modes.png", SERVO_EFFORT)]
        write_study_json(study, out, files, [r.recording for r in runs if r.recording])
    return study
