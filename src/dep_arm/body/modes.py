"""What the arm is doing: a window of joint angles → a mode. One classifier, for every side of a comparison.

The classifier, over a window of joint angles q (N, n) [rad] sampled every dt [s], in order:

1. **rest**: every joint's amplitude (half its peak-to-peak) is below REST_AMPLITUDE = 0.02 rad.
2. **rotation**: some joint's angle advances by more than 2π over the window and never falls back
   by more than ROTATION_SLACK = 0.1 rad (only possible for a continuous joint: q is not wrapped).
3. **oscillation**: every moving joint (amplitude ≥ REST_AMPLITUDE) has a dominant frequency whose
   spectral peak (Hann window, mean removed, the peak bin ± 2) holds at least OSCILLATION_POWER =
   50 % of its power, and a steady amplitude: the two halves' amplitudes within 25 % of each other.
4. **irregular**: anything else.

The same function judges the body (its measured joint angles) and short-circuit DEP (its joint
angles read out as eq 11 does, θ = centre + half_range · x, one DEP step per control tick), on
windows of the same length: :mod:`dep_arm.experiments.body` compares like with like. (Short-circuit
DEP's own attractor classes, zero / period-2 / rotation of Ĉ, are a classification of C, not of
the motion: a rotation of Ĉ moves each joint back and forth, an oscillation here.)

A joint's dominant frequency is its spectral peak's, refined by a parabola through the peak bin
and its neighbours (log power), 0 for a joint at rest. The resolution is 1/window (0.1 Hz over
10 s): slower motion, e.g. a swing across the range every 20 s, reports the lowest bin, 0.1 Hz.
A push is judged against its unpushed twin (:mod:`.twin`), on this classifier's windows.
"""

from __future__ import annotations

import math

import numpy as np

from dep_arm.body.result import JointSummary

REST_AMPLITUDE = 0.02
ROTATION_SLACK = 0.1
OSCILLATION_POWER = 0.5
STEADY_RATIO = 1.25
#: Length of the summary window at the end of a run [s].
SUMMARY_SECONDS = 10.0


def amplitudes(q: np.ndarray) -> np.ndarray:
    """Half the peak-to-peak angle (n,) [rad] of each column of q (N, n)."""
    return (q.max(axis=0) - q.min(axis=0)) / 2


def spectral_peak(signal: np.ndarray, dt: float) -> tuple[float, float]:
    """(dominant frequency [Hz], fraction of the power in its peak) of a 1-D signal sampled every dt [s]."""
    count = signal.shape[0]
    if count < 4:
        return 0.0, 0.0
    power = np.abs(np.fft.rfft((signal - signal.mean()) * np.hanning(count))) ** 2
    power[0] = 0.0
    total = power.sum()
    if not total > 0:
        return 0.0, 0.0
    k = int(np.argmax(power))
    fraction = float(power[max(k - 2, 1):k + 3].sum() / total)
    offset = 0.0
    if 1 <= k < power.shape[0] - 1 and min(power[k - 1], power[k + 1]) > 0:
        a, b, c = np.log(power[k - 1]), np.log(power[k]), np.log(power[k + 1])
        denominator = a - 2 * b + c
        offset = 0.5 * (a - c) / denominator if denominator < 0 else 0.0
    return float((k + offset) / (count * dt)), fraction


def frequencies(q: np.ndarray, dt: float) -> np.ndarray:
    """Dominant frequency (n,) [Hz] of each joint, 0 where it rests."""
    moving = amplitudes(q) >= REST_AMPLITUDE
    return np.array([spectral_peak(q[:, j], dt)[0] if moving[j] else 0.0 for j in range(q.shape[1])])


def _rotates(angle: np.ndarray) -> bool:
    for sign in (1.0, -1.0):
        a = sign * angle
        if a[-1] - a[0] > 2 * math.pi and np.max(np.maximum.accumulate(a) - a) <= ROTATION_SLACK:
            return True
    return False


def classify(q: np.ndarray, dt: float) -> str:
    """The mode (one of result.MODES) of joint angles q (N, n) [rad] sampled every dt [s]."""
    q = np.asarray(q, dtype=float).reshape(q.shape[0], -1)
    amplitude = amplitudes(q)
    if np.all(amplitude < REST_AMPLITUDE):
        return "rest"
    if any(_rotates(q[:, j]) for j in range(q.shape[1])):
        return "rotation"
    half = q.shape[0] // 2
    for j in np.flatnonzero(amplitude >= REST_AMPLITUDE):
        _, fraction = spectral_peak(q[:, j], dt)
        first, second = amplitudes(q[:half, j:j + 1])[0], amplitudes(q[half:, j:j + 1])[0]
        if fraction < OSCILLATION_POWER or not (max(first, second) <= STEADY_RATIO * min(first, second)):
            return "irregular"
    return "oscillation"


def summarise(q: np.ndarray, dt: float, names) -> tuple[tuple[JointSummary, ...], str]:
    """Per joint summary and the mode over the last SUMMARY_SECONDS of q (N, n) [rad]."""
    window = q[-max(2, int(round(SUMMARY_SECONDS / dt))):]
    amplitude, frequency = amplitudes(window), frequencies(window, dt)
    joints = tuple(JointSummary(str(name), float(a), float(f)) for name, a, f in zip(names, amplitude, frequency))
    return joints, classify(window, dt)
