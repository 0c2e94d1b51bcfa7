"""Classic DEP closed through the body (Der & Martius 2015; lpzrobots ``selforg/controller/dep.cpp``).

Sensors and motors, one of each per actuated joint, at every control tick t::

    x_t    = (q_t − centre) / half_range                  joint angles scaled to [−1, 1] by the range
    y_t    = tanh(Ĉ_t x_t + h)                            motors
    target = centre + (1 − TARGET_MARGIN) half_range y_t  the servos' set points [rad]

The learning step, as dep.cpp's ``learnController`` does it with its defaults (DEPRule,
timedist = 1, no sensor smoothing, extended model S = 0, model A = I): at tick t, after storing
the newest sensor value x_t and before acting,

    χ = x_t − x_{t−1}        (newest sensor velocity: C's row, the motor index)
    v = x_{t−1} − x_{t−2}    (the one before: C's column, the sensor index)
    C ← C + (M χ vᵀ − C) / τ,   Ĉ = κ C / (‖C‖_F + ρ),   y_t = tanh(Ĉ x_t + h)

with the inverse model M = Aᵀ = I: motor i drives the joint whose angle sensor i reads, so a
motor's effect shows up in its own sensor. The time delay is one control tick (20 ms at 50 Hz):
the command of tick t−1 moves the servo during the tick, and its effect is χ at tick t,
correlated with the velocity that caused the command. That is eqs 6-8 of the paper with
x^{t+1} the measured x_t instead of y^{t−1}, so :func:`dep_arm.dep.dep_step` is the rule here,
unchanged (the reference loop calls it; the kernel repeats its operations and is tested equal).
The sensor velocity is measured from the sampled angles, as in dep.cpp (no differentiator).

Where this departs from dep.cpp, and why: the normalisation is the paper's global Frobenius norm
(dep.cpp's default normalises each motor's row to 0.3·synboost and its global variant clips Ĉ to
±5); h stays the given constant (dep.cpp adapts it, h ← h − clip(0.1 y_{t−1}, ±0.05) − 0.001 h),
so κ, τ, h mean what they mean in the short-circuit runs; the motors are servo targets through
TARGET_MARGIN rather than dep.cpp's raw motor values. Initialisation as dep.cpp's defaults:
C0 = 0 (``initFeedbackStrength = 0``), so the first two ticks (no velocity product yet) command
y = tanh(h), the centre for h = 0; the body starts at rest at the range's centre plus seeded
offsets (:func:`initial_angles`), and x_{−1} = x_0. Defaults: dep.cpp's τ and ρ (BODY_TAU,
BODY_RHO, :func:`body_params`), not the short-circuit ones; sensor noise (``sensor_noise``,
seeded, added to x before the rule sees it) is off unless asked for.
"""

from __future__ import annotations

import numpy as np

from dep_arm.dep import DepState, dep_step
from dep_arm.params import DepParams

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
