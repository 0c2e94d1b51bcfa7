"""The census's random draws: a batch of initial states x0 and weights C0, and the tangent starts.

A batch is fixed by (n, seed, sampler): the same numbers on every machine (numpy's PCG64 and
scipy's scrambled Sobol are specified bit for bit), and run k is the same in a batch of any size
(uniform: its own stream [seed, n, 0, k]; Sobol: the sequence's k-th point), so a row names its run
by (n, seed, sampler, run) and :func:`draw` re-creates its x0 and C0. The draws do not depend on κ, τ, ρ or the C reset:
the runs of a κ × τ slice are paired (common random numbers), which makes their differences
sharper than independent draws would.

* ``uniform``: x0 uniform on [−1, 1]^n and C0 uniform on [−1, 1]^{n×n}, independent;
* ``sobol``: (x0, C0) as one point of a scrambled Sobol sequence on [−1, 1]^{n + n²} (scipy; its
  balance needs ``runs`` to be a power of two).

``perturb = "ulp"`` moves x0's first component to the next double up: the rounding-robustness
rerun (DEP is chaotic; a one-ulp change can change the attractor).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from dep_arm.errors import ParameterError

SAMPLERS = ("uniform", "sobol")
PERTURBATIONS = ("none", "ulp")
#: The random streams of a batch (numpy default_rng([seed, n, stream, run])).
_STATES, _TANGENTS = 0, 1


class Draws(NamedTuple):
    """x0s (runs, n), C0s (runs, n, n), and tangent starts v0s (runs, 3n + n²; normal, the kernel normalises)."""

    x0s: np.ndarray
    C0s: np.ndarray
    v0s: np.ndarray


def draw(n: int, seed: int, runs: int, sampler: str = "uniform", perturb: str = "none") -> Draws:
    """The batch of ``runs`` runs of dimension ``n`` for ``seed`` (module docstring)."""
    if sampler not in SAMPLERS:
        raise ParameterError("sampler", sampler, f"must be one of {', '.join(SAMPLERS)}")
    if perturb not in PERTURBATIONS:
        raise ParameterError("perturb", perturb, f"must be one of {', '.join(PERTURBATIONS)}")
    if sampler == "uniform":
        # One stream per run, so that run k is the same in a batch of any size (a rerun of the first
        # runs of a batch, with a perturbation or longer, pairs with the batch's own).
        x0s, C0s = np.empty((runs, n)), np.empty((runs, n, n))
        for k in range(runs):
            rng = np.random.default_rng([seed, n, _STATES, k])
            x0s[k] = rng.uniform(-1.0, 1.0, n)
            C0s[k] = rng.uniform(-1.0, 1.0, (n, n))
    else:
        if runs & (runs - 1):
            raise ParameterError("runs", runs, "must be a power of two with the sobol sampler (its points are "
                                 "balanced in blocks of 2^k): e.g. 256, 512, 1024")
        from scipy.stats import qmc

        points = qmc.Sobol(d=n + n * n, scramble=True, seed=np.random.default_rng([seed, n, _STATES])).random(runs)
        points = 2.0 * points - 1.0
        x0s, C0s = points[:, :n].copy(), points[:, n:].reshape(runs, n, n).copy()
    if perturb == "ulp":
        x0s[:, 0] = np.nextafter(x0s[:, 0], np.inf)
    v0s = np.stack([np.random.default_rng([seed, n, _TANGENTS, k]).standard_normal(3 * n + n * n)
                    for k in range(runs)])
    return Draws(np.ascontiguousarray(x0s), np.ascontiguousarray(C0s), v0s)
