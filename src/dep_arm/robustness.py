"""How far a solution is true of DEP and not of one rounding: K perturbed rollouts of one C0.

DEP transients are chaotic (DESIGN.md §6): a one-ulp difference grows to O(1) in DEP space within
~100–200 steps, so a C0 whose hit comes late can be an accident of this code's exact arithmetic.
:func:`solution_robustness` replays the solution K times, each perturbed, and counts the rollouts
that still succeed; :func:`robust_first` finds the first candidate in grid order whose success
survives all K (``--objective robust``).

The perturbations (``perturb``, any non-empty combination; every one of the K rollouts carries all
that are chosen):

* ``"x0"``: rollout j starts from x0_j = x0 ⊙ (1 + δ u_j), elementwise, where u_j is a unit vector
  in R^n (|u_j| = 1, so no component moves by more than δ|x0_i|) pointing in a uniformly random
  direction: u_j = g_j / |g_j| with g_j ~ N(0, I_n) drawn by the noise generator
  :func:`dep_arm.engine.simd.noise.sensor_noise` at (seed, stream j, step 0) — a step the sensor
  noise never uses. A component x0_i = 0 is not moved.
* ``"tanh"``: libm's tanh instead of the engine's (a different, equally valid rounding of eq 7).
  Alone it is deterministic: its K rollouts are one rollout, counted K times.
* ``"noise"``: Gaussian sensor noise of standard deviation σ added to the newest DEP output at
  every step (where exactly: :mod:`dep_arm.engine.trajectory`), stream j for rollout j.

Success is the task's own test over ``steps`` steps. ``divergence_step`` is the median over the K
rollouts of the first step at which the perturbed x^{t+1} leaves the band max_i |x_i − x_nominal,i|
≤ 1e-3 around the unperturbed rollout's (engine tanh, the given x0, no noise): the lower median
(the ⌈K/2⌉-th smallest), a rollout that never leaves counting as later than every step, and None
when that median rollout never leaves.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from dep_arm.checks import check_integer, is_real
from dep_arm.errors import ParameterError
from dep_arm.numerics.fixed_order import norm
from dep_arm.params import DEFAULT_STEPS, MAX_STEPS, DepParams
from dep_arm.tasks import CircleTask, ReachTask

#: The perturbations :func:`solution_robustness` knows, in their canonical order.
PERTURBATIONS = ("x0", "tanh", "noise")
DEFAULT_K = 16
DEFAULT_PERTURB = ("x0", "tanh")
DEFAULT_DELTA = 1e-9
#: The band around the nominal DEP path whose leaving is the divergence step [DEP units, max-abs].
DIVERGENCE_BAND = 1e-3
#: Most perturbed rollouts per solution.
MAX_K = 4096


@dataclass(frozen=True)
class Robustness:
    """The robustness of one solution.

    Attributes:
        k: perturbed rollouts that succeeded.
        K: perturbed rollouts run.
        perturbation: what was perturbed: {"names": [...], "delta": δ or None, "sigma": σ or None, "seed": s}.
        hit_steps: per perturbed rollout its hit step [steps], None for a miss (a list of K).
        divergence_step: median first step of leaving the 1e-3 band around the nominal [steps], or None.
        divergence_steps: per perturbed rollout that first step, None where it never left (a list of K).
        nominal_hit_step: the unperturbed rollout's hit step [steps], or None.
        steps: rollout length [steps].
    """

    k: int
    K: int
    perturbation: dict
    hit_steps: list
    divergence_step: int | None
    divergence_steps: list
    nominal_hit_step: int | None
    steps: int

    @property
    def all_succeed(self) -> bool:
        return self.k == self.K

    def to_json(self) -> dict:
        """The issue's object: ``{k, K, perturbation, hit_steps, divergence_step}``."""
        return {"k": self.k, "K": self.K, "perturbation": dict(self.perturbation), "hit_steps": list(self.hit_steps),
                "divergence_step": self.divergence_step}


class RobustFirst(NamedTuple):
    """What :func:`robust_first` found.

    Attributes:
        index: 0-based position in the given C0s of the first robust candidate, or None.
        robustness: its :class:`Robustness` (divergence included), or None.
        checked: candidates whose perturbed rollouts were run (each a nominal success).
        nominal_hits: (len(C0s),) int64, the unperturbed hit steps (-1: miss) the check started from.
    """

    index: int | None
    robustness: Robustness | None
    checked: int
    nominal_hits: np.ndarray


# --------------------------------------------------------------------------- validation


def _whole(name: str, value, low: int, high: int, unit: str) -> int:
    return check_integer(name, value, low, high, f"must be a whole number from {low} to {high:,} [{unit}]")


def _perturb_names(perturb) -> tuple[str, ...]:
    names = (perturb,) if isinstance(perturb, str) else tuple(perturb)
    if not names or any(name not in PERTURBATIONS for name in names) or len(set(names)) != len(names):
        raise ParameterError("perturb", perturb, f"must be one or more distinct of {', '.join(PERTURBATIONS)}")
    return tuple(name for name in PERTURBATIONS if name in names)


def _check(arm, task, params, C0, x0, q_start, K, perturb, delta, sigma, seed, steps):
    if not isinstance(task, (ReachTask, CircleTask)):
        raise ParameterError("task", type(task).__name__, "must be a ReachTask or a CircleTask")
    if not isinstance(params, DepParams):
        raise ParameterError("params", type(params).__name__, "must be a DepParams")
    n = arm.n_joints
    C0 = np.asarray(C0, dtype=np.float64)
    x0 = np.asarray(x0, dtype=np.float64)
    if C0.shape[-2:] != (n, n) or C0.ndim not in (2, 3) or not np.all(np.isfinite(C0)):
        raise ParameterError("C0", C0.shape, f"must be finite, of shape ({n}, {n}) (or (K, {n}, {n})) for this arm")
    if x0.shape != (n,) or not np.all(np.isfinite(x0)):
        raise ParameterError("x0", x0.tolist(), f"must be {n} finite numbers (the initial DEP input)")
    if isinstance(task, CircleTask):
        if q_start is None:
            raise ParameterError("q_start", None, "the circle task needs the start pose's joint angles [rad]")
    if q_start is not None:
        q_start = np.asarray(q_start, dtype=np.float64)
        if q_start.shape != (n,) or not np.all(np.isfinite(q_start)):
            raise ParameterError("q_start", q_start.tolist(), f"must be {n} finite joint angles [rad]")
    K, names, delta, sigma, seed = check_options(K, perturb, delta, sigma, seed)
    steps = _whole("steps", steps, 1, MAX_STEPS, "steps")
    return C0, x0, q_start, K, names, delta, sigma, seed, steps


def check_options(K: int = DEFAULT_K, perturb=DEFAULT_PERTURB, delta: float = DEFAULT_DELTA, sigma: float = 0.0,
                  seed: int = 0) -> tuple[int, tuple[str, ...], float, float, int]:
    """The perturbed rollouts' options, checked (ParameterError naming the one that is wrong), so that a
    search can refuse them before it runs: (K, perturbation names, δ, σ, seed)."""
    K = _whole("K", K, 1, MAX_K, "rollouts")
    names = _perturb_names(perturb)
    if not is_real(delta) or not (math.isfinite(delta) and 0 <= delta < 1):
        raise ParameterError("delta", delta, "must be a relative size in [0, 1)")
    if not is_real(sigma) or not (math.isfinite(sigma) and sigma >= 0):
        raise ParameterError("sigma", sigma, "must be a finite standard deviation >= 0 [DEP units]")
    if "noise" in names and sigma == 0:
        raise ParameterError("sigma", sigma, "must be > 0 with the 'noise' perturbation (its standard deviation)")
    if "noise" not in names and sigma != 0:
        raise ParameterError("sigma", sigma, "is the 'noise' perturbation's: add 'noise' to perturb, or leave sigma 0")
    seed = _whole("seed", seed, 0, 2**63 - 1, "-")
    return K, names, float(delta), float(sigma), seed


# --------------------------------------------------------------------------- the perturbed rollouts


def perturbed_starts(x0: np.ndarray, K: int, delta: float, seed: int) -> np.ndarray:
    """x0_j = x0 ⊙ (1 + δ u_j) for j < K, (K, n): u_j the seeded unit directions of the module docstring."""
    from dep_arm.engine.simd.noise import sensor_noise

    x0 = np.asarray(x0, dtype=np.float64)
    out = np.empty((K, len(x0)))
    for j in range(K):
        g = np.array([sensor_noise(seed, j, 0, i) for i in range(len(x0))])
        u = g / norm(g)
        out[j] = x0 * (1.0 + delta * u)
    return out


def _rollout_options(x0, K, names, delta, sigma, seed):
    """Per perturbed rollout j: its x0, its tanh, its σ and its noise stream."""
    X0 = perturbed_starts(x0, K, delta, seed) if "x0" in names else np.tile(x0, (K, 1))
    libm = np.full(K, "tanh" in names)
    sig = np.full(K, sigma if "noise" in names else 0.0)
    return X0, libm, sig, np.arange(K, dtype=np.int64)


#: Most rows of each perturbed path a recording keeps: longer rollouts are decimated.
MAX_FAN_ROWS = 2000


def perturbed_paths(arm, task, params: DepParams, C0, x0, *, q_start=None, steps: int, K: int = DEFAULT_K,
                    perturb=DEFAULT_PERTURB, delta: float = DEFAULT_DELTA, sigma: float = 0.0, seed: int = 0):
    """The K perturbed rollouts of :func:`solution_robustness` (the same ones) with their paths over
    steps 0 … ``steps``, every ``every``-th step so that at most :data:`MAX_FAN_ROWS` rows are kept:
    (x (K, m, n), ee (K, m, 3) [m], the steps of the rows (m,)). For the recording's fan."""
    from dep_arm.engine.trajectory import replay

    C0, x0, q_start, K, names, delta, sigma, seed, steps = _check(arm, task, params, C0, x0, q_start, K, perturb,
                                                                  delta, sigma, seed, steps)
    X0, libm, sig, stream = _rollout_options(x0, K, names, delta, sigma, seed)
    every = max(1, -(-steps // MAX_FAN_ROWS))
    tr = replay(arm, task, params, C0, X0, q_start=q_start, steps=steps, libm_tanh=libm, sigma=sig, seed=seed,
                stream=stream, every=every, until="steps")
    m = steps // every + 1
    return tr.x[:, :m], tr.ee[:, :m], np.arange(m, dtype=np.int64) * every


def _none(value: int):
    return None if value < 0 else int(value)


def solution_robustness(arm, task, params: DepParams, C0, x0, *, q_start=None, K: int = DEFAULT_K,
                        perturb=DEFAULT_PERTURB, delta: float = DEFAULT_DELTA, sigma: float = 0.0, seed: int = 0,
                        steps: int = DEFAULT_STEPS) -> Robustness:
    """K perturbed rollouts of one solution C0 (n, n) from x0 (n,): how many succeed, and when.

    Args:
        arm, task, params: as :func:`dep_arm.search.search.search`; q_start: (n,) [rad], the start
            pose (required for a circle task).
        K: perturbed rollouts; perturb: names from :data:`PERTURBATIONS` (see the module docstring);
        delta: the relative size of the x0 perturbation; sigma: the noise's σ [DEP units];
        seed: the directions' and the noise's seed; steps: rollout length [steps].
    """
    from dep_arm.engine.simd.lanes import LANES
    from dep_arm.engine.trajectory import replay

    C0, x0, q_start, K, names, delta, sigma, seed, steps = _check(arm, task, params, C0, x0, q_start, K, perturb,
                                                                  delta, sigma, seed, steps)
    if C0.ndim != 2:
        raise ParameterError("C0", C0.shape, f"must be one matrix ({len(x0)}, {len(x0)})")
    X0p, libm_p, sig_p, stream_p = _rollout_options(x0, K, names, delta, sigma, seed)
    # Blocks of LANES rollouts: the nominal first, then up to LANES - 1 perturbed ones measured against it.
    per_block = LANES - 1
    X0, libm, sig, stream, ref, which = [], [], [], [], [], []
    for lo in range(0, K, per_block):
        base = len(X0)
        X0.append(x0), libm.append(False), sig.append(0.0), stream.append(0), ref.append(-1), which.append(-1)
        for j in range(lo, min(lo + per_block, K)):
            X0.append(X0p[j]), libm.append(libm_p[j]), sig.append(sig_p[j]), stream.append(stream_p[j])
            ref.append(base), which.append(j)
    tr = replay(arm, task, params, C0, np.array(X0), q_start=q_start, steps=steps, libm_tanh=np.array(libm),
                sigma=np.array(sig), seed=seed, stream=np.array(stream), reference=np.array(ref),
                band=DIVERGENCE_BAND)
    which = np.array(which)
    lanes = np.flatnonzero(which >= 0)  # in order of j
    hits = [_none(tr.hit_step[k]) for k in lanes]
    divergence = [_none(tr.divergence_step[k]) for k in lanes]
    ordered = sorted(math.inf if d is None else d for d in divergence)
    median = ordered[(K - 1) // 2]
    return Robustness(
        k=len([h for h in hits if h is not None]), K=K,
        perturbation={"names": list(names), "delta": delta if "x0" in names else None,
                      "sigma": sigma if "noise" in names else None, "seed": seed},
        hit_steps=hits, divergence_step=None if median == math.inf else int(median),
        divergence_steps=divergence, nominal_hit_step=_none(tr.hit_step[0]), steps=steps)


def robust_first(arm, task, params: DepParams, C0s, x0, *, q_start=None, nominal_hits=None, K: int = DEFAULT_K,
                 perturb=DEFAULT_PERTURB, delta: float = DEFAULT_DELTA, sigma: float = 0.0, seed: int = 0,
                 steps: int = DEFAULT_STEPS) -> RobustFirst:
    """The first of C0s (M, n, n), in their order, that succeeds unperturbed and in all K perturbed rollouts.

    The unperturbed search comes first (the SIMD search kernel, or ``nominal_hits`` (M,) from a
    search already run: hit step or -1); only its successes are replayed perturbed, in order, a
    few candidates per block of lanes and several blocks per call (one per thread), so a
    candidate early in the order costs one call. Arguments as :func:`solution_robustness`.
    """
    import numba

    from dep_arm.engine.simd.lanes import LANES
    from dep_arm.engine.trajectory import replay
    from dep_arm.engine.select import run_kernel

    C0s, x0, q_start, K, names, delta, sigma, seed, steps = _check(arm, task, params, C0s, x0, q_start, K, perturb,
                                                                   delta, sigma, seed, steps)
    if C0s.ndim != 3:
        raise ParameterError("C0s", C0s.shape, f"must be a batch of matrices (M, {len(x0)}, {len(x0)})")
    M = C0s.shape[0]
    if nominal_hits is None:
        nominal_hits = run_kernel("simd", task, arm, params, C0s, x0, q_start, steps)[0] if M else np.zeros(0, int)
    nominal_hits = np.asarray(nominal_hits, dtype=np.int64)
    if nominal_hits.shape != (M,):
        raise ParameterError("nominal_hits", nominal_hits.shape, f"must be one hit step (or -1) per candidate, ({M},)")
    X0p, libm_p, sig_p, stream_p = _rollout_options(x0, K, names, delta, sigma, seed)
    successes = np.flatnonzero(nominal_hits >= 0)
    group = max(1, LANES // K) * numba.get_num_threads()
    checked = 0
    for lo in range(0, len(successes), group):
        batch = successes[lo:lo + group]
        tr = replay(arm, task, params, np.repeat(C0s[batch], K, axis=0), np.tile(X0p, (len(batch), 1)),
                    q_start=q_start, steps=steps, libm_tanh=np.tile(libm_p, len(batch)),
                    sigma=np.tile(sig_p, len(batch)), seed=seed, stream=np.tile(stream_p, len(batch)))
        for b, index in enumerate(batch):
            checked += 1
            if np.all(tr.hit_step[b * K:(b + 1) * K] >= 0):
                robustness = solution_robustness(arm, task, params, C0s[index], x0, q_start=q_start, K=K,
                                                 perturb=names, delta=delta, sigma=sigma, seed=seed, steps=steps)
                return RobustFirst(int(index), robustness, checked, nominal_hits)
    return RobustFirst(None, None, checked, nominal_hits)


#: The δ ladder of :func:`robustness_radius`: 1e-12 … 1e-2, one per decade.
DELTA_LADDER = tuple(10.0 ** e for e in range(-12, -1))
#: The share of perturbed rollouts that must still succeed at a δ for the solution to hold there.
RADIUS_SHARE = 0.9


def robustness_radius(arm, task, params: DepParams, C0, x0, *, q_start=None, K: int = DEFAULT_K,
                      deltas=DELTA_LADDER, share: float = RADIUS_SHARE, seed: int = 0,
                      steps: int = DEFAULT_STEPS) -> dict:
    """The largest δ of ``deltas`` (ascending) up to which the solution holds: at it and at every smaller
    δ of the ladder, at least ``share`` of K rollouts with x0 moved by a relative δ (``"x0"`` of
    :func:`solution_robustness`, the same seeded directions at every δ) still succeed.

    Returns {"radius": δ or None (already fails at the smallest), "ladder": [{"delta", "k", "K"}, …],
    "K", "share"}; the ladder is run to its end, so a solution that fails at some δ and holds again at
    a larger one shows it. Every δ's rollouts go through one replay call (the successes are those of
    :func:`solution_robustness` with ``perturb=("x0",)``, rollout for rollout).
    """
    from dep_arm.engine.trajectory import replay

    deltas = sorted(float(d) for d in deltas)
    C0, x0, q_start, K, _, _, _, seed, steps = _check(arm, task, params, C0, x0, q_start, K, ("x0",), deltas[0],
                                                      0.0, seed, steps)
    for delta in deltas:
        _check(arm, task, params, C0, x0, q_start, K, ("x0",), delta, 0.0, seed, steps)
    X0 = np.concatenate([perturbed_starts(x0, K, delta, seed) for delta in deltas])
    hits = replay(arm, task, params, C0, X0, q_start=q_start, steps=steps).hit_step.reshape(len(deltas), K)
    ladder, radius, holding = [], None, True
    for delta, row in zip(deltas, hits):
        k = int(np.count_nonzero(row >= 0))
        ladder.append({"delta": delta, "k": k, "K": K})
        holding = holding and k >= share * K
        if holding:
            radius = delta
    return {"radius": radius, "ladder": ladder, "K": K, "share": share}


class RobustnessAhead:
    """:func:`solution_robustness` of one C0, started in a thread now and collected with :meth:`result`:
    the search starts it when the kernel claims a solution, so that the K perturbed rollouts (a
    compiled replay that releases the GIL) run while the Python reference verifies the claim, and the
    answer carries its robustness at little more than the verification's cost. The same call, so the
    same result, bit for bit, as calling it afterwards."""

    def __init__(self, *args, **kwargs) -> None:
        import threading

        self._outcome: dict = {}

        def work() -> None:
            try:
                self._outcome["value"] = solution_robustness(*args, **kwargs)
            except BaseException as error:  # handed to result()
                self._outcome["error"] = error

        self._thread = threading.Thread(target=work, name="dep_arm-robustness", daemon=True)
        self._thread.start()

    def discard(self) -> None:
        """Wait for the rollouts of a claim the reference rejected, and drop them (errors included): the
        caller runs no other compiled call meanwhile."""
        self._thread.join()

    def result(self) -> Robustness:
        """The robustness (waits for it); what :func:`solution_robustness` raised, raised here."""
        self._thread.join()
        if "error" in self._outcome:
            raise self._outcome["error"]
        return self._outcome["value"]
