"""What the arm is doing: a window of joint angles → a mode, and whether a push was recovered from.

The classifier, over a window of joint angles q (N, n) [rad] sampled every dt [s], in order:

1. **rest**: every joint's amplitude (half its peak-to-peak) is below REST_AMPLITUDE = 0.02 rad.
2. **rotation**: some joint's angle advances by more than 2π over the window and never falls back
   by more than ROTATION_SLACK = 0.1 rad (only possible for a joint without limits).
3. **oscillation**: every moving joint (amplitude ≥ REST_AMPLITUDE) has a dominant frequency whose
   spectral peak (Hann window, mean removed, the peak bin ± 2) holds at least OSCILLATION_POWER =
   50 % of its power, and a steady amplitude: the two halves' amplitudes within 25 % of each other.
4. **irregular**: anything else.

A joint's dominant frequency is its spectral peak's, refined by a parabola through the peak bin
and its neighbours (log power), 0 for a joint at rest. The resolution is 1/window (0.1 Hz over
10 s): slower motion, e.g. a swing across the range every 20 s, reports the lowest bin, 0.1 Hz.

Recovery from a push (:func:`recovery`), judged on windows long enough to resolve the motion:

1. **The motion's period.** f_slow is the lowest dominant frequency, over the whole run before
   the push starts (its longest view: 0.1 Hz needs ≥ 10 s to show at all), of the joints moving
   (amplitude ≥ REST_AMPLITUDE) in the RECOVERY_WINDOW = 5 s before it: the motion as it is at
   the push, not the start's transient of an arm that has come to rest.
2. **The window.** The motion needs W = max(RECOVERY_WINDOW, RECOVERY_PERIODS / f_slow), RECOVERY_PERIODS = 2
   (5 s when nothing moves): two periods of its slowest joint, so that a window's amplitude and
   frequency do not depend on where in a period it starts. It is judged on W capped by what the run
   has before the push and after the push's end (until the next push starts, or the run ends).
3. **Undecided** when that cap falls short of W (``window_s < needed_s``): fewer than two periods
   fit, and the outcome says so rather than guess.
4. **Back or not.** The pre-push window is the window_s before the push starts; windows of the
   same length, hence the same spectral resolution, slide from the push's end by RECOVERY_HOP =
   0.1 s until one would reach the next push (or the run's end). The motion has recovered at the
   start t of the first window whose mode is the pre-push mode and, for every joint moving before
   the push, whose dominant frequency and amplitude are within 10 % (RECOVERY_TOLERANCE) of the
   pre-push window's; recovery_s = t − the push's end. Else "new mode".

Chaotic motion drifts without a push too: what this criterion calls "new mode" for an unpushed
run (:mod:`dep_arm.experiments.body` measures it) is its false-alarm rate.
"""

from __future__ import annotations

import math

import numpy as np

from dep_arm.body.result import JointSummary, Push, PushOutcome

REST_AMPLITUDE = 0.02
ROTATION_SLACK = 0.1
OSCILLATION_POWER = 0.5
STEADY_RATIO = 1.25
RECOVERY_WINDOW = 5.0
#: Periods of the slowest pre-push joint a recovery window must hold.
RECOVERY_PERIODS = 2.0
RECOVERY_HOP = 0.1
RECOVERY_TOLERANCE = 0.1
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


def _matches(window: np.ndarray, dt: float, mode: str, amplitude: np.ndarray, frequency: np.ndarray) -> bool:
    if classify(window, dt) != mode:
        return False
    moving = amplitude >= REST_AMPLITUDE
    now_amplitude, now_frequency = amplitudes(window), frequencies(window, dt)
    close = (np.abs(now_amplitude - amplitude) <= RECOVERY_TOLERANCE * amplitude) & (
        np.abs(now_frequency - frequency) <= RECOVERY_TOLERANCE * frequency)
    return bool(np.all(close[moving]))


def recovery_window(history: np.ndarray, dt: float) -> float:
    """The window [s] that resolves the motion of q (N, n) [rad] sampled every dt [s] up to a push:
    two periods of its slowest joint moving at the end, at least RECOVERY_WINDOW (module docstring)."""
    if history.shape[0] < 2:
        return RECOVERY_WINDOW
    moving = amplitudes(history[-max(2, int(round(RECOVERY_WINDOW / dt))):]) >= REST_AMPLITUDE
    frequency = frequencies(history, dt)
    slowest = frequency[moving & (frequency > 0)].min(initial=math.inf)
    return float(max(RECOVERY_WINDOW, RECOVERY_PERIODS / slowest)) if math.isfinite(slowest) else RECOVERY_WINDOW


def recovery(q: np.ndarray, dt: float, push: Push, next_start: float | None) -> PushOutcome:
    """How the motion q (N, n) [rad], row i at time i·dt [s], answered ``push`` (module docstring);
    ``next_start``: when the next push starts [s], or None."""
    start, end = int(round(push.time / dt)), int(round((push.time + push.duration) / dt))
    stop = q.shape[0] if next_start is None else min(q.shape[0], int(round(next_start / dt)))
    needed = recovery_window(q[:start], dt)
    # The same length before and after: at least 2 samples, at most what either side of the push holds.
    size = max(2, min(int(round(needed / dt)), start, stop - end))
    before = q[max(0, start - size):max(start, 2)]
    size = before.shape[0]
    after = q[max(end, stop - size):stop] if stop - end >= 2 else q[-2:]
    mode_before, mode_after = classify(before, dt), classify(after, dt)
    judged = dict(window_s=size * dt, needed_s=needed)
    if size * dt < needed - 0.5 * dt:
        return PushOutcome(push, mode_before, mode_after, None, "undecided", **judged)
    amplitude, frequency = amplitudes(before), frequencies(before, dt)
    hop = max(1, int(round(RECOVERY_HOP / dt)))
    for first in range(end, stop - size + 1, hop):
        if _matches(q[first:first + size], dt, mode_before, amplitude, frequency):
            return PushOutcome(push, mode_before, mode_after, (first - end) * dt, "recovered", **judged)
    return PushOutcome(push, mode_before, mode_after, None, "new mode", **judged)
