"""What a run of classic DEP through a simulated body returns.

The contract between the body's simulator (:mod:`dep_arm.body`), its recording
(:mod:`dep_arm.recording.body`), the ``dep-arm body`` command and ``dep-arm experiment body``:
the trajectory sampled at the control rate, its summary (per joint amplitude and dominant
frequency, the mode), the pushes and how the motion recovered from each, and what produced it.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from dep_arm.params import DepParams

#: The mode names of the classifier (:func:`dep_arm.body.modes.classify`), in the order figures use.
MODES = ("rest", "oscillation", "rotation", "irregular")
#: How a push can end (:func:`dep_arm.body.modes.recovery`), in the order tables use.
OUTCOMES = ("recovered", "new mode", "undecided")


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
    """How the motion answered one push.

    Attributes:
        push: the push.
        mode_before, mode_after: the mode over the window before the push, and over the last
            window before the next push starts (or the run ends): where this push left it.
        recovery_s: seconds from the push's end until the motion is back in its pre-push mode
            (:mod:`dep_arm.body.modes` defines "back"), or None when it did not come back or
            was not judged.
        outcome: one of :data:`OUTCOMES`: "recovered"; "new mode" (not back within 10 %, a new
            mode's name or the same at another amplitude or frequency); "undecided" (the run has
            too little time before or after the push for a window of two periods of its motion).
        window_s: length of the windows compared [s], the same before and after the push.
        needed_s: the window the motion needs [s] (two periods of its slowest joint, ≥ 5 s);
            "undecided" exactly when window_s falls short of it.
    """

    push: Push
    mode_before: str
    mode_after: str
    recovery_s: float | None
    outcome: str
    window_s: float = 0.0
    needed_s: float = 0.0


@dataclass(frozen=True)
class BodyResult:
    """A finished body run and what produced it.

    Attributes:
        urdf: the arm's URDF path; joint_names its actuated joints in order.
        params: the DEP rule's parameters (κ, τ, ρ, h; c_reset is not used by classic DEP).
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
