"""A push judged against its unpushed twin: how far the pushed run diverged, and whether it came back.

The twin of push p is the same run without push p and every later push: the same seed, options
and earlier pushes, so the two trajectories are bit for bit the same until push p starts
(tested). Over the judged span, from the push's start to the next push's start or the run's end:

* **Divergence** in the joint angles, Δq(t) = max_j |q_j − q_twin,j| [rad], and in the DEP state,
  ΔĈ(t) = ‖Ĉ − Ĉ_twin‖_F: each one's peak and its value at the span's end.
* **Rejoined**: from some time on to the span's end, Δq ≤ REJOIN_Q: the pushed run is back on its
  twin's trajectory, at the resolution the classifier judges a rest by (REST_AMPLITUDE);
  ``rejoin_s`` is that time after the push's end. ΔĈ is reported, not judged: Ĉ = κC/(‖C‖ + ρ) is
  scale-free, so on an arm at rest its direction is set by vanishing velocities and a push can
  turn it by O(κ) for seconds while the two bodies rest within 1e-3 rad of each other (measured:
  κ = 0.1, an elbow push of 0.8 N m s; ΔĈ under 0.02 only after 9.8 s).
* **Back in the twin's mode**: windows of W = min(TWIN_WINDOW, the span after the push) slide from
  the push's end by TWIN_HOP, the last one ending at the span's end; each is classified
  (:func:`dep_arm.body.modes.classify`) for the pushed run and for its twin on the same samples.
  ``recovery_s`` is the start of the first window from which on every window agrees. "recovered"
  when the last window agrees (and the run did not rejoin), else "new mode".

No period is needed and no outcome is undecided: the twin is the counterfactual at the same
times, so both runs are judged on the same windows and whatever a window cannot resolve, it
cannot resolve for either. A chaotic twin pair diverges after any push, however small: what the
push did beyond chaos is the contrast with the rules and κ that do not diverge (the study's
controls), not a verdict of this rule.
"""

from __future__ import annotations

import numpy as np

from dep_arm.body.modes import REST_AMPLITUDE, classify
from dep_arm.body.result import Push, PushOutcome

#: The rejoin band: joint angles [rad] (the classifier's rest amplitude).
REJOIN_Q = REST_AMPLITUDE
#: The classified windows' length and hop [s].
TWIN_WINDOW = 5.0
TWIN_HOP = 0.5


def _stays_below(within: np.ndarray) -> int | None:
    """The first index from which ``within`` (bool, (N,)) is True to the end; None if its last is False."""
    if within.size == 0 or not within[-1]:
        return None
    outside = np.flatnonzero(~within)
    return 0 if outside.size == 0 else int(outside[-1]) + 1


def judge_push(q: np.ndarray, C_hat: np.ndarray, twin_q: np.ndarray, twin_C_hat: np.ndarray, dt: float, push: Push,
               next_start: float | None) -> PushOutcome:
    """The verdict on ``push`` (module docstring) from the pushed run's joint angles q (N, n) [rad] and Ĉ
    (N, n, n), its twin's (the same shapes), row i at time i·dt [s]; ``next_start``: the next push's
    start [s] or None."""
    count = q.shape[0]
    start = min(int(round(push.time / dt)), count - 1)
    stop = count if next_start is None else max(start + 1, min(count, int(round(next_start / dt))))
    end = min(max(start, int(round((push.time + push.duration) / dt))), stop - 1)
    dq = np.max(np.abs(q[start:stop] - twin_q[start:stop]), axis=1)
    dc = np.sqrt(np.sum((C_hat[start:stop] - twin_C_hat[start:stop]) ** 2, axis=(1, 2)))
    rejoin = _stays_below(dq[end - start:] <= REJOIN_Q)
    size = max(2, min(int(round(TWIN_WINDOW / dt)), stop - end))
    before = q[max(0, start - size):start] if start >= 2 else q[:2]
    firsts = list(range(end, stop - size + 1, max(1, int(round(TWIN_HOP / dt)))))
    last = max(0, stop - size)
    if not firsts or firsts[-1] != last:
        firsts.append(last)
    agree = np.array([classify(q[f:f + size], dt) == classify(twin_q[f:f + size], dt) for f in firsts])
    back = _stays_below(agree)
    twin_mode, mode_after = classify(twin_q[last:stop], dt), classify(q[last:stop], dt)
    recovery_s = None if back is None else max(0, firsts[back] - end) * dt
    rejoin_s = None if rejoin is None else rejoin * dt
    outcome = "rejoined" if rejoin_s is not None else ("recovered" if recovery_s is not None else "new mode")
    return PushOutcome(push=push, mode_before=classify(before, dt), twin_mode=twin_mode, mode_after=mode_after,
                       outcome=outcome, recovery_s=recovery_s, rejoin_s=rejoin_s,
                       peak_q_divergence=float(dq.max()), end_q_divergence=float(dq[-1]),
                       peak_c_divergence=float(dc.max()), end_c_divergence=float(dc[-1]), window_s=size * dt)
