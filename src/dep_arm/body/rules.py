"""The plasticity rules a body can run, named, and their readable reference (one Python tick each).

Every rule reads the sensors x_t (joint angles scaled to [−1, 1] by the range, :mod:`.controller`),
keeps its C (n × n: row = motor, column = sensor), normalises it to Ĉ and sets the motors
y_t = tanh(Ĉ x_t + h). At tick t, in this order (lpzrobots dep.cpp's ``stepNoLearning`` order):
store the newest sensor value, update C, normalise, update h, act with the fresh Ĉ and h.

=========  ==================================================================================
rule       C update; normalisation; bias
=========  ==================================================================================
dep        C ← C + (χ vᵀ − C)/τ, χ = x_t − x_{t−1}, v = x_{t−1} − x_{t−2} (paper eqs 6-8, M = I);
           Ĉ = κ C/(‖C‖_F + ρ), the paper's global Frobenius norm; h the given constant. The
           project's body default, so that κ, τ, ρ, h mean what they mean in the short circuit.
depcpp     dep.cpp as its defaults run it (``DEPRule``, ``indnorm = 1``, S = 0, A = I): χ as dep,
           v = x_{t−d} − x_{t−d−1} with the time distance d = ``timedist`` (dep.cpp's default 1);
           the sensors averaged first, x̄ ← x̄ + (x − x̄)/s (``s4avg`` = ``smoothing``, default 1:
           none); per-motor normalisation Ĉ_i = (κ/√n) C_i/(‖C_i‖ + ρ), so ‖Ĉ‖_F = κ as in dep
           (dep.cpp's 0.3·synboost = 1.5 per row is κ = 1.5·√n); the learnt bias
           h ← h − (clip(BIAS_RATE·y_{t−1}, ±BIAS_STEP) + BIAS_DECAY·h) (``epsh`` = 0.1).
frozen     no plasticity: C stays its initial matrix (:data:`FROZEN_C0`, the identity, unless
           given); Ĉ and h as dep.
hebbian    the paper's Table 1, τĊ = x yᵀ with dep's decay term and normalisation:
           C ← C + (x_t y_{t−1}ᵀ − C)/τ (the newest sensor value on the row, the motor command
           that preceded it on the column, as dep orders its velocities); Ĉ and h as dep.
none       no controller (κ = 0): Ĉ = 0, y = tanh(h), the servos hold the range's centre (h = 0):
           the body alone, the control for what the servo does without DEP.
=========  ==================================================================================

Where this departs from dep.cpp, and why: the velocity buffers start at the first reading
(zero initial velocities, the project's convention; dep.cpp's buffers start at zero, so its
first χ is the whole first reading); a continuous joint's velocity is the wrapped difference
(:func:`velocity`), so a turn through ±π is a small step, not a jump of 2.

Arithmetic: every sum runs in a fixed order (C row-major, Ĉx left to right) with the project's
tanh, so :mod:`.kernel`'s compiled tick equals :func:`rule_tick` bit for bit (tested), and
:func:`rule_tick` with rule "dep" equals :func:`dep_arm.dep.dep_step` bit for bit (tested).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from dep_arm.dep import normalise
from dep_arm.numerics.scalar_math import tanh
from dep_arm.params import DepParams

#: The rules, in the order tables use; the kernel's rule code is the index.
RULES = ("dep", "depcpp", "frozen", "hebbian", "none")
#: The rules that learn (the others keep C fixed).
PLASTIC = ("dep", "depcpp", "hebbian")
#: dep.cpp's bias learning: rate ``epsh``, the per-tick clip and the decay.
BIAS_RATE, BIAS_STEP, BIAS_DECAY = 0.1, 0.05, 0.001
#: Largest time distance and smoothing accepted [ticks] (dep.cpp's parameter ranges: 0-10, 1-buffer).
MAX_TIMEDIST, MAX_SMOOTHING = 10, 100
#: The initial C each rule starts from unless told ("zero": dep.cpp's initFeedbackStrength = 0;
#: frozen and hebbian do nothing from C = 0: Ĉ x = 0, so y = tanh(h) = 0 and x yᵀ = 0).
DEFAULT_C0 = {"dep": "zero", "depcpp": "zero", "frozen": "identity", "hebbian": "identity", "none": "zero"}
C0_CHOICES = ("zero", "identity")
#: The frozen rule's matrix when not given: the identity (the attractor map's C0, DESIGN.md §5).
FROZEN_C0 = "identity"


def initial_c(name: str, n: int) -> np.ndarray:
    """C0 (n, n) of a :data:`C0_CHOICES` name."""
    return np.eye(n) if name == "identity" else np.zeros((n, n))


class RuleState(NamedTuple):
    """A rule's state after tick t, n sensors and motors.

    Attributes:
        history: (d + 2, n) the smoothed sensor values, newest first (row k is x_{t−k}), d = max(timedist, 1).
        x_smooth: (n,) the smoothed sensors x̄_t (x_t itself without smoothing).
        y_prev: (n,) the motors y_t (0 before the first tick).
        h: (n,) the bias.
        C: (n, n) the unnormalised matrix; C_hat: (n, n) Ĉ.
    """

    history: np.ndarray
    x_smooth: np.ndarray
    y_prev: np.ndarray
    h: np.ndarray
    C: np.ndarray
    C_hat: np.ndarray


def initial_rule_state(x0: np.ndarray, C0: np.ndarray, h: float, timedist: int = 1) -> RuleState:
    """Zero initial velocities (every buffered reading is x0), the bias h on every motor, no motor yet."""
    x0 = np.asarray(x0, dtype=float)
    n = x0.shape[0]
    return RuleState(np.tile(x0, (max(timedist, 1) + 2, 1)), x0.copy(), np.zeros(n), np.full(n, float(h)),
                     np.array(C0, dtype=float).reshape(n, n), np.zeros((n, n)))


def wrap_unit(u: float) -> float:
    """u wrapped into [−1, 1) (sensor units of a continuous joint: 2 is one turn)."""
    return u - 2.0 * math.floor((u + 1.0) / 2.0)


def velocity(a: float, b: float, continuous: bool) -> float:
    """a − b [sensor units], wrapped into [−1, 1) on a continuous joint (the short way round)."""
    d = a - b
    return wrap_unit(d) if continuous else d


def rule_tick(rule: str, state: RuleState, x: np.ndarray, params: DepParams, continuous, timedist: int = 1,
              smoothing: int = 1) -> tuple[RuleState, np.ndarray]:
    """One tick of ``rule`` (module docstring) on the measured sensors x (n,): (new state, motors y (n,)).
    ``continuous`` (n,) bools: which joints wrap."""
    n = len(x)
    tau, kappa, rho = params.tau, params.kappa, params.rho
    xs = np.array(x, dtype=float)
    if rule == "depcpp" and smoothing > 1:
        xs = np.array([wrap_unit(state.x_smooth[i] + velocity(x[i], state.x_smooth[i], True) / smoothing)
                       if continuous[i] else state.x_smooth[i] + (x[i] - state.x_smooth[i]) / smoothing
                       for i in range(n)])
    history = np.vstack([xs[None, :], state.history[:-1]])
    C = state.C.copy()
    if rule in ("dep", "depcpp"):
        d = 1 if rule == "dep" else timedist
        chi = [velocity(history[0, i], history[1, i], continuous[i]) for i in range(n)]
        v = [velocity(history[d, j], history[d + 1, j], continuous[j]) for j in range(n)]
        C = C + (np.outer(chi, v) - C) / tau  # eq 8 as dep.dep_step writes it
    elif rule == "hebbian":
        C = C + (np.outer(xs, state.y_prev) - C) / tau
    C_hat = np.zeros((n, n))
    if rule == "depcpp":
        row_kappa = kappa / math.sqrt(n)
        for i in range(n):
            total = 0.0
            for j in range(n):
                total += C[i, j] * C[i, j]
            norm = math.sqrt(total) + rho
            for j in range(n):
                C_hat[i, j] = (row_kappa * C[i, j]) / norm
    elif rule != "none":
        C_hat = normalise(C, params)  # eq 6, the paper's reference
    h = state.h.copy()
    if rule == "depcpp":
        for i in range(n):
            step = min(BIAS_STEP, max(-BIAS_STEP, BIAS_RATE * state.y_prev[i]))
            h[i] = h[i] - (step + BIAS_DECAY * h[i])
    y = np.zeros(n)
    for i in range(n):
        z = 0.0
        for j in range(n):
            z = z + C_hat[i, j] * xs[j]
        y[i] = tanh(z + h[i])
    return RuleState(history, xs, y, h, C, C_hat), y


def short_circuit(rule: str, x0: np.ndarray, C0: np.ndarray, params: DepParams, ticks: int, timedist: int = 1,
                  smoothing: int = 1) -> dict:
    """The same rule with the body removed, from the same start: x_0 read once, then x_t = y_{t−1}
    (the paper's short circuit, §2.2). Arrays x, y (ticks, n) and C_hat (ticks, n, n), row t after tick t."""
    n = len(x0)
    state = initial_rule_state(x0, C0, params.h, timedist)
    x = np.asarray(x0, dtype=float)
    rows = {"x": np.zeros((ticks, n)), "y": np.zeros((ticks, n)), "C_hat": np.zeros((ticks, n, n))}
    flat = np.zeros(n, dtype=bool)
    for t in range(ticks):
        state, y = rule_tick(rule, state, x, params, flat, timedist, smoothing)
        rows["x"][t], rows["y"][t], rows["C_hat"][t] = x, y, state.C_hat
        x = y
    return rows
