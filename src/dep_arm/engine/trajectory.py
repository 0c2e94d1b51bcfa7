"""Replays of whole rollouts at the SIMD engine's speed, as arrays: :func:`replay` (an arm, a task
and DepParams), :func:`reach_trajectories`, :func:`circle_trajectories` → :class:`Trajectories`.

The kernels and what they compute, bit for bit equal to the reference stepper, are described in
:mod:`dep_arm.engine.simd.replay`; the sensor noise in :mod:`dep_arm.engine.simd.noise`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from dep_arm.checks import is_whole
from dep_arm.drivers import JointRange
from dep_arm.engine.arguments import chain_arrays, dep_constants, joint_arrays
from dep_arm.engine.simd.circle import _circle_inputs, _floor, _smallest_sum_reaching
from dep_arm.engine.simd.inputs import _array
from dep_arm.engine.simd.kinematics import _chain_in_axis_frames
from dep_arm.engine.simd.lanes import (
    CYCLE_WINDOW,
    LANES,
)
from dep_arm.engine.simd.reach import _largest_square_at_most
from dep_arm.engine.simd.replay import CircleTest, Outputs, ReachTest, Rollouts, Schedule, _circle_kernel, _reach_kernel
from dep_arm.errors import ParameterError


#: Refuse recordings larger than this [bytes]: ask for a larger ``every`` instead.
MAX_RECORD_BYTES = 1 << 31
#: What a block does once every rollout's outcome is decided: stop, or run all ``steps``.
UNTIL = ("decided", "steps")


@dataclass(frozen=True)
class Trajectories:
    """L replayed rollouts (index k), and their paths at steps 0, every, 2·every, … if recorded.

    Attributes:
        hit_step: (L,) int64 [steps], the task's first success, -1 for none.
        best: (L,) float64, the smallest task error up to the hit (or over all steps): reach
            distance [m]; circle mean squared radius error [m²], inf if no window was scored.
        best_step: (L,) int64 [steps], the first step with that error (0: none).
        divergence_step: (L,) int64 [steps], first step whose x_next left the band around the
            reference rollout's, -1 if it never did (or had no reference).
        decided_step: (L,) int64 [steps], where the outcome was sealed: the hit, the repeat of
            the DEP state (reach) or its finish step (circle), or ``steps``.
        steps_run: (L,) int64 [steps], the steps the rollout's block ran (≤ ``steps``).
        every: the recording's decimation [steps], 0 if no paths were kept.
        x: (L, m, n) x_next; C: (L, m, n, n); joint_angles: (L, m, n) [rad]; ee: (L, m, 3) [m];
        error: (L, m) the task error per step, as :class:`dep_arm.tasks.TaskOutcome.error`.
            Row r is step r·every; rows past ``steps_run // every`` were not reached (see :meth:`rows`).
    """

    hit_step: np.ndarray
    best: np.ndarray
    best_step: np.ndarray
    divergence_step: np.ndarray
    decided_step: np.ndarray
    steps_run: np.ndarray
    every: int
    x: np.ndarray
    C: np.ndarray
    joint_angles: np.ndarray
    ee: np.ndarray
    error: np.ndarray

    def rows(self, k: int) -> int:
        """How many recorded rows of rollout k are valid (steps 0 … steps_run[k], every ``every``-th)."""
        return int(self.steps_run[k]) // self.every + 1 if self.every else 0


def _per_rollout(value, L, dtype, name, default):
    if value is None:
        return np.full(L, default, dtype=dtype)
    a = np.asarray(value)
    if a.ndim == 0:
        a = np.full(L, a)
    if a.shape != (L,):
        raise ParameterError(name, a.shape, f"must be one value or one per rollout, shape ({L},)")
    return np.require(a.astype(dtype), requirements=["C", "W"])


def _inputs(X0, C0s, steps, libm_tanh, sigma, seed, stream, reference, band, every, until, cycles):
    """The checked rollouts, their schedule and the arrays the kernel writes (:mod:`.simd.replay`)."""
    X0 = _array(X0)
    C0s = _array(C0s)
    if X0.ndim != 2 or C0s.ndim != 3 or C0s.shape != (X0.shape[0], X0.shape[1], X0.shape[1]):
        raise ParameterError("C0s", C0s.shape, f"must have shape (L, n, n) for X0 of shape (L, n) = {X0.shape}")
    if not (np.all(np.isfinite(X0)) and np.all(np.isfinite(C0s))):
        raise ParameterError("X0, C0s", "non-finite values", "must be finite")
    L, n = X0.shape
    steps = int(steps)
    if steps < 0:
        raise ParameterError("steps", steps, "must be >= 0 [steps]")
    libm = _per_rollout(libm_tanh, L, np.bool_, "libm_tanh", False)
    sig = _per_rollout(sigma, L, np.float64, "sigma", 0.0)
    if not np.all(np.isfinite(sig) & (sig >= 0.0)):
        raise ParameterError("sigma", sig.tolist(), "must be finite and >= 0 (the sensor noise's standard deviation)")
    streams = _per_rollout(np.arange(L) if stream is None else stream, L, np.int64, "stream", 0)
    if np.any(streams < 0):
        raise ParameterError("stream", streams.tolist(), "must be >= 0 (the noise's counter key)")
    ref = _per_rollout(reference, L, np.int64, "reference", -1)
    own = np.arange(L)
    if np.any((ref >= 0) & ((ref >= L) | (ref // LANES != own // LANES))):
        raise ParameterError("reference", ref.tolist(), f"must be -1 or the index of a rollout in the same block of "
                             f"{LANES} (indices {LANES}·b … {LANES}·b + {LANES - 1})")
    if not is_whole(seed) or not 0 <= seed < 2**63:
        raise ParameterError("seed", seed, "must be a whole number in [0, 2^63)")
    band = float(band)
    if not (math.isfinite(band) and band > 0):
        raise ParameterError("band", band, "must be a finite distance > 0 in DEP space")
    if not is_whole(every) or every < 0:
        raise ParameterError("every", every, "must be a whole number of steps >= 0 (0: keep no paths)")
    every = int(every)
    if until not in UNTIL:
        raise ParameterError("until", until, f"must be one of {', '.join(UNTIL)}")
    m = steps // every + 1 if every else 0
    if L * m * (2 * n + n * n + 4) * 8 > MAX_RECORD_BYTES:
        raise ParameterError("every", every, f"keeps {m:,} rows of {L} rollouts, more than {MAX_RECORD_BYTES >> 20} "
                             f"MiB: choose every >= {-(-steps * L * (2 * n + n * n + 4) * 8 // MAX_RECORD_BYTES)}")
    out = Outputs(np.full(L, -1, dtype=np.int64), np.full(L, np.inf), np.zeros(L, dtype=np.int64),
                  np.full(L, -1, dtype=np.int64), np.zeros(L, dtype=np.int64), np.zeros(L, dtype=np.int64),
                  np.zeros((L, m, n)), np.zeros((L, m, n, n)), np.zeros((L, m, n)), np.zeros((L, m, 3)),
                  np.zeros((L, m)))
    run = Schedule(int(seed), steps, band, every, CYCLE_WINDOW if cycles else 0, until == "decided")
    return Rollouts(X0, C0s, libm, sig, streams, ref), run, out


def reach_trajectories(X0, C0s, dep, steps, joints, chain, target, tol, *,
                       libm_tanh=None, sigma=None, seed=0, stream=None, reference=None, band=1e-3,
                       every=0, until="decided", cycles=True) -> Trajectories:
    """Replay L rollouts under the reach driver (eq 11) and the test |p_t − target| <= tol.

    Args:
        X0: (L, n) initial DEP inputs; C0s: (L, n, n) initial weights.
        dep, steps, joints, chain, target [m], tol [m]: as :func:`dep_arm.engine.simd.reach.reach_search`.
        libm_tanh: bool per rollout (or one for all): libm's tanh instead of the engine's.
        sigma: per rollout, the sensor noise σ (0: none); seed, stream: its generator's key
            (stream defaults to the rollout's index).
        reference: per rollout, the index of the rollout its divergence is measured from (same
            block of LANES), or -1; band: the divergence threshold, max-abs in DEP space.
        every: keep paths at every ``every``-th step (0: none); until: "decided" or "steps".
        cycles: finish deterministic lanes whose state repeats (results identical either way).
    """
    constants = dep_constants(dep)
    centre, half = joint_arrays(joints)
    rollouts, run, out = _inputs(X0, C0s, steps, libm_tanh, sigma, seed, stream, reference, band, every, until,
                                 cycles)
    L, n = rollouts.x0.shape
    test = ReachTest(_array(centre).reshape(n), _array(half).reshape(n), _array(target).reshape(3),
                     _largest_square_at_most(float(tol)))
    if L:
        _reach_kernel((0,) * n, rollouts, constants, run, test, _chain_in_axis_frames(*chain_arrays(chain)), out)
    return Trajectories(every=run.every, **out._asdict())


def circle_trajectories(X0, C0s, dep, steps, q_start, omega, chain, axis_origin, axis_dir, radius, tol,
                        miss=True, *, libm_tanh=None, sigma=None, seed=0, stream=None, reference=None, band=1e-3,
                        every=0, until="decided", cycles=True, min_motion=0.0) -> Trajectories:
    """Replay L rollouts under the circle driver (eq 12) and the windowed mse test (< tol [m²]).

    Arguments as :func:`reach_trajectories` and :func:`dep_arm.engine.simd.circle.circle_search`.
    """
    floor = _floor(min_motion, miss)
    constants = dep_constants(dep)
    rollouts, run, out = _inputs(X0, C0s, steps, libm_tanh, sigma, seed, stream, reference, band, every, until,
                                 cycles)
    L, n = rollouts.x0.shape
    T, chain, arm_chain = _circle_inputs(n, omega, chain, axis_origin, axis_dir)
    test = CircleTest(_array(q_start).reshape(n), float(omega), float(radius), T, _smallest_sum_reaching(float(tol), T),
                      bool(miss), floor)
    if L:
        _circle_kernel((0,) * n, rollouts, constants, run, test, chain, arm_chain, out)
    return Trajectories(every=run.every, **out._asdict())


def replay(arm, task, params, C0s, X0, *, q_start=None, steps: int, **options) -> Trajectories:
    """:func:`reach_trajectories` or :func:`circle_trajectories` for an :class:`~dep_arm.kinematics.Arm`,
    a :class:`~dep_arm.tasks.ReachTask` or :class:`~dep_arm.tasks.CircleTask` and
    :class:`~dep_arm.params.DepParams`, as :func:`dep_arm.engine.select.run_kernel` calls the search.

    C0s: (L, n, n) or (n, n) for all; X0: (L, n) or (n,) for all; q_start: (n,) [rad], the start
    pose (needed by the circle driver). ``options``: the keyword arguments of those functions.
    """
    from dep_arm._interrupt import interruptible
    from dep_arm.tasks import CircleTask

    C0s = np.asarray(C0s, dtype=np.float64)
    X0 = np.asarray(X0, dtype=np.float64)
    L = max(C0s.shape[0] if C0s.ndim == 3 else 1, X0.shape[0] if X0.ndim == 2 else 1)
    if C0s.ndim == 2:
        C0s = np.broadcast_to(C0s, (L,) + C0s.shape)
    if X0.ndim == 1:
        X0 = np.broadcast_to(X0, (L,) + X0.shape)
    if isinstance(task, CircleTask):
        if q_start is None:
            raise ParameterError("q_start", None, "the circle driver needs the start pose's joint angles [rad]")
        # interruptible: a replay of K perturbed rollouts runs as long as a search; Ctrl-C must stop it too.
        return interruptible(circle_trajectories, X0, C0s, params, steps, q_start, task.omega, arm.chain,
                             task.axis_origin, task.axis_dir, task.radius, task.tolerance, task.degenerate == "miss",
                             min_motion=task.min_motion, **options)
    return interruptible(reach_trajectories, X0, C0s, params, steps, JointRange.of(arm), arm.chain, task.target,
                         task.tolerance, **options)
