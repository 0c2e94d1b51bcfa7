"""The body's controller: sensors, motors, servo targets, defaults (Der & Martius 2015; lpzrobots
``selforg/controller/dep.cpp``). The rules themselves, named, are :mod:`.rules`'.

Sensors and motors, one of each per actuated joint, at every control tick t::

    x_t    = (q_t − centre) / half_range                  joint angles scaled to [−1, 1] by the range
                                                          (a continuous joint's wrapped into [−1, 1))
    y_t    = tanh(Ĉ_t x_t + h)                            motors (the rule's Ĉ and h)
    target = centre + (1 − TARGET_MARGIN) half_range y_t  the servos' set points [rad]

The rule's inverse model is M = I: motor i drives the joint whose angle sensor i reads, so a
motor's effect shows up in its own sensor. The time delay is one control tick (20 ms at 50 Hz):
the command of tick t−1 moves the servo during the tick, and its effect is χ at tick t,
correlated with the velocity that caused the command. For rule "dep" that is eqs 6-8 of the
paper with x^{t+1} the measured x_t instead of y^{t−1} (:func:`dep_arm.dep.dep_step` on the
measured sensors, tested bit for bit). The sensor velocity is measured from the sampled angles,
as in dep.cpp (no differentiator).

The default rule is "dep" (:data:`DEFAULT_RULE`): the paper's global Frobenius normalisation and
a constant h, so κ, τ, ρ, h mean in the body what they mean in the short circuit and the two can
be compared; "depcpp" is dep.cpp as its defaults run it (per-motor normalisation, learnt bias,
time distance and smoothing). The motors are servo targets through TARGET_MARGIN rather than
dep.cpp's raw motor values. Initialisation as dep.cpp's defaults: C0 = 0
(``initFeedbackStrength = 0``) for the learning rules, so the first two ticks (no velocity product
yet) command y = tanh(h), the centre for h = 0; the body starts at rest at the range's centre plus
seeded offsets (:func:`initial_angles`). Defaults: dep.cpp's τ and ρ (BODY_TAU, BODY_RHO,
:func:`body_params`), not the short-circuit ones; sensor noise (``sensor_noise``, seeded, added to
x before the rule sees it) is off unless asked for.

Time scales, stated: τ = 10 ticks is 0.2 s at 50 Hz, about the 5 Hz servo's settling time
(0.19 s), so C forgets as fast as the servo settles; the body study varies the servo's bandwidth
(``servo_hz``) against it.
"""

from __future__ import annotations

import numpy as np

from dep_arm.body.rules import wrap_unit
from dep_arm.dep import DepState, dep_step
from dep_arm.params import DepParams

#: The rule a body runs unless told (module docstring: why "dep").
DEFAULT_RULE = "dep"

#: The body's τ [control ticks], dep.cpp's default (``urate`` = 0.1). Measured on the paper's arm in
#: the x–z plane (30 N m servos, κ = 2, seeds 0-3, 30-60 s): with τ = 10 every 5 s window after the
#: first 10 s moved by more than 2 rad; with DepParams' τ = 100 the arm stopped for seconds at a time
#: at a saturated corner (C, learnt from motion, forgets too slowly to leave it).
BODY_TAU = 10.0
#: The body's ρ (eq 6's regulariser), dep.cpp's default (``regularization`` = 12: 10^-12). Measured
#: on the paper's arm at 50 Hz: sensor velocities are ~1e-3 per tick, so ‖C‖ ~ 1e-8, and with
#: DepParams' ρ = 1e-6 (chosen for short-circuit DEP, whose velocities are O(1)) Ĉ stays far below
#: κ and DEP never moves the arm; with 1e-12 the normalisation gives ‖Ĉ‖ = κ as eq 6 intends.
BODY_RHO = 1e-12
#: Servo targets stay this fraction of the half range inside the joint limits: for the paper's
#: ±π joints, within ±0.95π, so a saturated motor (|y| → 1) does not hold the joint on its stop.
TARGET_MARGIN = 0.05
#: Largest initial offset from the range's centre [rad] (uniform, seeded): so that the seed matters
#: and DEP, which learns only from motion, has something to learn from.
INITIAL_OFFSET = 0.1


def body_params(**given) -> DepParams:
    """DepParams with the body's defaults (τ = BODY_TAU, ρ = BODY_RHO) where ``given`` has none."""
    return DepParams(**{"tau": BODY_TAU, "rho": BODY_RHO, **given})


def initial_angles(centre: np.ndarray, half_range: np.ndarray, seed: int) -> np.ndarray:
    """Start angles (n,) [rad]: centre + U(−a, a), a = min(INITIAL_OFFSET, half_range / 2)."""
    rng = np.random.default_rng(seed)
    amplitude = np.minimum(INITIAL_OFFSET, half_range / 2)
    return centre + amplitude * rng.uniform(-1.0, 1.0, centre.shape[0])


def sensor_noise(sigma: float, ticks: int, n: int, seed: int) -> np.ndarray:
    """Gaussian sensor noise (ticks, n) of standard deviation sigma [sensor units], seeded (its own stream)."""
    return sigma * np.random.default_rng([seed, 1]).standard_normal((ticks, n))


def sensors(q: np.ndarray, centre: np.ndarray, half_range: np.ndarray) -> np.ndarray:
    """x (n,): the joint angles q (n,) [rad] scaled by the range (beyond ±1 only inside a stop)."""
    return (q - centre) / half_range


def sensor_reading(q: np.ndarray, centre: np.ndarray, half_range: np.ndarray, noise: np.ndarray,
                   continuous: np.ndarray) -> np.ndarray:
    """x (n,) the rule reads: :func:`sensors` plus noise (n,), wrapped into [−1, 1) on a continuous joint
    (the kernel's operations, in its order)."""
    x = (np.asarray(q, dtype=float) - centre) / half_range + noise
    return np.array([wrap_unit(float(v)) if c else float(v) for v, c in zip(x, continuous)])


def targets(y: np.ndarray, centre: np.ndarray, half_range: np.ndarray) -> np.ndarray:
    """Servo targets (n,) [rad] of the motors y (n,) in (−1, 1)."""
    return centre + target_reach(half_range) * y


def target_reach(half_range: np.ndarray) -> np.ndarray:
    """How far (n,) [rad] a saturated motor moves its target from the centre."""
    return (1.0 - TARGET_MARGIN) * half_range


def control_tick(state: DepState, x_measured: np.ndarray, params: DepParams) -> DepState:
    """One tick: the measured sensors become the newest input, then :func:`dep_arm.dep.dep_step`
    (C update, normalisation, motors); the result's x_next is the motor output y_t."""
    return dep_step(state._replace(x_next=x_measured), params)
