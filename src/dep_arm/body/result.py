"""What a run of classic DEP through a simulated body returns.

The contract between the body's simulator (:mod:`dep_arm.body`), its recording
(:mod:`dep_arm.recording.body`), the ``dep-arm body`` command and ``dep-arm experiment body``:
the trajectory sampled at the control rate, its summary (per joint amplitude and dominant
frequency, the mode), the pushes and how the motion recovered from each, and what produced it.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from dep_arm.body.rules import DEFAULT_C0
from dep_arm.params import DepParams

#: The mode names of the classifier (:func:`dep_arm.body.modes.classify`), in the order figures use.
MODES = ("rest", "oscillation", "rotation", "irregular")
#: How a push can end (:func:`dep_arm.body.twin.judge_push`), in the order tables use: always decided.
OUTCOMES = ("rejoined", "recovered", "new mode")


@dataclass(frozen=True)
class Push:
    """An external torque of ``torque`` [N m] on actuated joint ``joint`` (0-based), applied from
    ``time`` [s] for ``duration`` [s] (a short constant torque: an impulse of torque × duration)."""

    time: float
    joint: int
    torque: float
    duration: float = 0.05


@dataclass(frozen=True)
class Obstacle:
    """A fixed stop in one joint's range: joint ``joint`` (0-based) cannot pass ``angle`` [rad]
    going up (``side = "above"``: it blocks q > angle) or down (``"below"``: q < angle). Contact
    is the same stiff spring-damper as the joint limits."""

    joint: int
    angle: float
    side: str = "above"


@dataclass(frozen=True)
class BodyOptions:
    """How the body is simulated; every field has the command line's default.

    Attributes:
        seconds: simulated time [s].
        physics_hz, control_hz: physics step rate and DEP/servo-target update rate [Hz];
            physics_hz must be a whole multiple of control_hz.
        gravity: gravity on (9.81 m/s² along the world's -z).
        plane: "xy": the URDF as built (the paper's arm then moves in a horizontal plane and
            gravity does nothing); "xz": the base turned +90° about x, so a planar arm moves in the
            vertical x–z plane and gravity acts in it.
        pushes, obstacles: the perturbations, in time order.
        seed: seeds the only randomness (the initial joint angles' small offsets and any noise).
        damping, friction: joint viscous damping [N m s/rad] and Coulomb friction [N m] of every
            joint; None: the URDF's ``<dynamics damping friction>`` (0 where absent).
        effort: the servos' torque limit [N m] of every joint; None: the URDF's ``<limit effort>``.
        servo_hz: natural frequency of each critically damped position servo [Hz]
            (:mod:`dep_arm.body.model` derives its gains from it).
        sensor_noise: standard deviation of the Gaussian noise added to every sensor reading
            [sensor units: 1 = half the joint's range], seeded by ``seed``.
        rule: the plasticity rule, one of :data:`dep_arm.body.rules.RULES` (dep, depcpp, frozen,
            hebbian, none); "dep" the default (:mod:`dep_arm.body.controller` says why).
        c0: the initial C, "zero" or "identity"; None: the rule's default
            (:data:`dep_arm.body.rules.DEFAULT_C0`: zero for dep and depcpp, identity for frozen,
            whose fixed matrix it is, and hebbian, which cannot start from zero).
        timedist, smoothing: depcpp's time distance of the velocity product [ticks] and its sensor
            averaging [ticks] (dep.cpp's ``timedist``, ``s4avg``; 1 and 1 by default).
        mass_scale: every link's mass and rotational inertia times this (the servo gains follow,
            so ``servo_hz`` stays the bandwidth): the body's weight against its servos and gravity.
    """

    seconds: float = 30.0
    physics_hz: float = 1000.0
    control_hz: float = 50.0
    gravity: bool = True
    plane: str = "xy"
    pushes: tuple[Push, ...] = ()
    obstacles: tuple[Obstacle, ...] = ()
    seed: int = 0
    damping: float | None = None
    friction: float | None = None
    effort: float | None = None
    servo_hz: float = 5.0
    sensor_noise: float = 0.0
    rule: str = "dep"
    c0: str | None = None
    timedist: int = 1
    smoothing: int = 1
    mass_scale: float = 1.0

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True, eq=False)
class BodyTrajectory:
    """The run sampled at the control rate: row i is control tick i, at ``time[i]`` [s], after
    that tick's DEP update. n rows, nj actuated joints. All arrays float64.

    Attributes:
        time: (n,) [s].
        q, qd: (n, nj) joint angles [rad] and velocities [rad/s] (measured).
        target: (n, nj) servo targets [rad] (the motor command mapped into the joint range).
        torque: (n, nj) servo torque applied [N m] (after its limit).
        external: (n, nj) push torque acting at that tick [N m] (0 between pushes).
        x, y: (n, nj) DEP sensors (joint angles scaled to [-1, 1]) and motors tanh(Ĉx + h).
        C, C_hat: (n, nj, nj) DEP's C and its normalised Ĉ.
        h: (n, nj) the bias (constant but for rule depcpp, which learns it).
        kinetic, potential: (n,) energies [J] (potential 0 without gravity).
        ee: (n, 3) end-effector position in the world frame [m] (after ``plane``'s turn).
    """

    time: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    target: np.ndarray
    torque: np.ndarray
    external: np.ndarray
    x: np.ndarray
    y: np.ndarray
    C: np.ndarray
    C_hat: np.ndarray
    h: np.ndarray
    kinetic: np.ndarray
    potential: np.ndarray
    ee: np.ndarray


@dataclass(frozen=True)
class JointSummary:
    """One joint's motion over the summary window (the last 10 s, or the whole run if shorter).

    Attributes:
        name: the URDF joint's name.
        amplitude: half the peak-to-peak joint angle [rad].
        frequency: dominant frequency of the joint angle [Hz] (0 when at rest).
    """

    name: str
    amplitude: float
    frequency: float


@dataclass(frozen=True)
class PushOutcome:
    """How the motion answered one push, judged against its unpushed twin (:mod:`dep_arm.body.twin`):
    the same run without this push (and without any later one), bit-identical until it starts.

    Attributes:
        push: the push.
        mode_before: the mode over the window before the push (the twin's and the run's alike).
        twin_mode, mode_after: the twin's mode and the pushed run's over the last window before the
            next push starts (or the run ends), the same window for both.
        outcome: one of :data:`OUTCOMES`: "rejoined" (the pushed run came back onto its twin's
            trajectory: joint angles within the rejoin band, and stayed); "recovered" (not
            onto the trajectory, but into the twin's mode, and stayed in it); "new mode".
        recovery_s: seconds from the push's end until every window from then on is in the twin's
            mode (None: not back by the last window).
        rejoin_s: seconds from the push's end until Δq stays within the band (None: never).
        peak_q_divergence, end_q_divergence: max over joints of |q − q_twin| [rad], its peak from the
            push's start and its value at the end of the judged span.
        peak_c_divergence, end_c_divergence: ‖Ĉ − Ĉ_twin‖_F, the same two.
        window_s: the length of the windows classified [s].
    """

    push: Push
    mode_before: str
    twin_mode: str
    mode_after: str
    outcome: str
    recovery_s: float | None
    rejoin_s: float | None
    peak_q_divergence: float
    end_q_divergence: float
    peak_c_divergence: float
    end_c_divergence: float
    window_s: float


@dataclass(frozen=True)
class BodyResult:
    """A finished body run and what produced it.

    Attributes:
        urdf: the arm's URDF path; joint_names its actuated joints in order.
        params: the DEP rule's parameters (κ, τ, ρ, h; c_reset is not used by classic DEP); the
            rule that ran is ``options.rule`` (the JSON names it, and the C0 it started from).
        options: how the body was simulated.
        trajectory: the control-rate samples.
        joints: per joint summary over the last 10 s.
        mode: the whole arm's mode over the last 10 s, one of :data:`MODES`.
        energy_end: kinetic + potential energy at the end [J].
        pushes: per push, its outcome.
        sim_seconds, wall_s, realtime_factor: simulated time, wall time of the simulation, and
            their ratio (not counting the one-off compile or cache load).
        recording: the .rrd written, if any.
    """

    urdf: str
    joint_names: tuple[str, ...]
    params: DepParams
    options: BodyOptions
    trajectory: BodyTrajectory
    joints: tuple[JointSummary, ...]
    mode: str
    energy_end: float
    pushes: tuple[PushOutcome, ...]
    sim_seconds: float
    wall_s: float
    realtime_factor: float
    recording: str | None = field(default=None)

    def to_json(self) -> dict:
        """The command's JSON object: everything but the trajectory's arrays."""
        return {
            "urdf": self.urdf,
            "rule": self.options.rule,
            "c0": self.options.c0 or DEFAULT_C0[self.options.rule],
            "joint_names": list(self.joint_names),
            "sim_seconds": self.sim_seconds,
            "wall_s": self.wall_s,
            "realtime_factor": self.realtime_factor,
            "joints": [asdict(j) for j in self.joints],
            "mode": self.mode,
            "energy_end": self.energy_end,
            "pushes": [asdict(p) for p in self.pushes],
            "params": self.params.to_dict(),
            "options": self.options.to_dict(),
            "recording": self.recording,
        }


#: World-from-base rotation of each :attr:`BodyOptions.plane`: "xz" turns the base +90° about x,
#: taking the arm's y axis to the world's z (so gravity acts along the base's -y).
PLANE_ROTATIONS = {
    "xy": ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)),
    "xz": ((1.0, 0.0, 0.0), (0.0, 0.0, -1.0), (0.0, 1.0, 0.0)),
}
