"""Rule or body? The effect table of a factorial body sweep (docs/body-study.md).

Input: the rows of ``body`` sweeps (:mod:`dep_arm.sweep.body_task`), a full factorial over
FACTORS (rule, κ and the body's servo_hz, effort, mass_scale, gravity) with the same seeds in
every cell. Two estimands, each with 95 % intervals from a bootstrap over seeds (a seed is a
start, shared by every cell, so seeds are the independent units: each draw resamples seeds with
replacement and takes every cell's run of each drawn seed):

* **The mode** (``mode_emerged``, the shared classifier over the 10 s before the push): the share
  of the mode's entropy H(mode) that a set of factors explains, I(mode; factors)/H(mode) (plug-in
  estimates). In a balanced design the factors are independent, so the shares of single factors
  add up to at most the share of the set (the rest is their interaction). A shuffled baseline
  (the modes permuted over all rows) gives what a plug-in estimate explains of noise.
* **The amplitude** (``amplitude_emerged``, mean over joints [rad], the same window): the ANOVA
  decomposition of its variance, η² = SS(factors' cell means)/SS(total), the remainder within
  cells being the spread over seeds.

For each the sets are: rule; κ; the body (servo_hz × effort × mass_scale × gravity, with their
interactions among themselves); rule × body (the part of (rule, body) that neither explains
alone); everything (all six: 1 − the share within cells). ``rule with its interactions`` is what
dropping the rule from the cells loses: share(all) − share(all but rule); likewise the body.
"""

from __future__ import annotations

import math
from collections import Counter

import numpy as np

#: The factorial's factors: the rule, the rule's gain, the body's four.
RULE, GAIN, BODY = ("rule",), ("kappa",), ("servo_hz", "effort", "mass_scale", "gravity")
FACTORS = RULE + GAIN + BODY
#: The sets of factors reported, in the table's order.
SETS = {"rule": RULE, "κ": GAIN, "body (4 factors jointly)": BODY, "servo_hz": ("servo_hz",),
        "effort": ("effort",), "mass_scale": ("mass_scale",), "gravity": ("gravity",),
        "rule + body": RULE + BODY, "all six factors (cells)": FACTORS}
BOOTSTRAP = 1000
SHUFFLES = 200


def _entropy(labels) -> float:
    counts = np.array(list(Counter(labels).values()), dtype=float)
    p = counts / counts.sum()
    return float(-(p * np.log2(p)).sum())


def _conditional_entropy(labels, groups) -> float:
    total = len(labels)
    by = {}
    for label, group in zip(labels, groups):
        by.setdefault(group, []).append(label)
    return sum(len(members) / total * _entropy(members) for members in by.values())


def _keys(rows, factors) -> list[tuple]:
    return [tuple(r[f] for f in factors) for r in rows]


def information_shares(rows, label: str = "mode_emerged") -> dict[str, float]:
    """I(label; set)/H(label) per set of :data:`SETS`, plus the derived interaction and with-interaction shares."""
    labels = [r[label] for r in rows]
    h = _entropy(labels)
    share = {name: (h - _conditional_entropy(labels, _keys(rows, factors))) / h if h > 0 else 0.0
             for name, factors in SETS.items()}
    return _derived(share, lambda factors: (h - _conditional_entropy(labels, _keys(rows, factors))) / h
                    if h > 0 else 0.0)


def _ss(values: np.ndarray, groups) -> float:
    """Between-group sum of squares of ``values`` for the grouping."""
    mean = values.mean()
    by = {}
    for v, g in zip(values, groups):
        by.setdefault(g, []).append(v)
    return float(sum(len(m) * (np.mean(m) - mean) ** 2 for m in by.values()))


def variance_shares(rows, value: str = "amplitude_emerged") -> dict[str, float]:
    """η² per set of :data:`SETS` (module docstring), plus the derived shares."""
    values = np.array([float(r[value]) for r in rows])
    total = float(((values - values.mean()) ** 2).sum())

    def of(factors):
        return _ss(values, _keys(rows, factors)) / total if total > 0 else 0.0

    return _derived({name: of(factors) for name, factors in SETS.items()}, of)


def _derived(share: dict, of) -> dict[str, float]:
    everything = share["all six factors (cells)"]
    out = dict(share)
    out["rule × body interaction"] = share["rule + body"] - share["rule"] - share["body (4 factors jointly)"]
    out["rule with its interactions"] = everything - of(GAIN + BODY)
    out["body with its interactions"] = everything - of(RULE + GAIN)
    out["within cells (seeds)"] = 1.0 - everything
    return out


def _by_seed(rows) -> dict:
    seeds = {}
    for r in rows:
        seeds.setdefault(r["seed"], []).append(r)
    return seeds


def bootstrap(rows, statistic, draws: int = BOOTSTRAP, seed: int = 0) -> dict[str, tuple[float, float]]:
    """95 % percentile intervals of each entry of ``statistic(rows)`` over seeds resampled with replacement."""
    seeds = _by_seed(rows)
    names = sorted(seeds)
    rng = np.random.default_rng(seed)
    samples = []
    for _ in range(draws):
        picked = rng.choice(len(names), size=len(names), replace=True)
        # each drawn seed's rows, relabelled so that a seed drawn twice counts as two seeds
        drawn = [dict(r, seed=(k, r["seed"])) for k, i in enumerate(picked) for r in seeds[names[i]]]
        samples.append(statistic(drawn))
    return {key: (float(np.percentile([s[key] for s in samples], 2.5)),
                  float(np.percentile([s[key] for s in samples], 97.5))) for key in samples[0]}


def shuffled_baseline(rows, label: str = "mode_emerged", draws: int = SHUFFLES, seed: int = 0) -> dict[str, float]:
    """The mean of each information share when the labels are permuted over all rows (the plug-in bias)."""
    rng = np.random.default_rng(seed)
    labels = [r[label] for r in rows]
    totals: dict[str, float] = {}
    for _ in range(draws):
        permuted = rng.permutation(len(labels))
        shares = information_shares([dict(r, **{label: labels[i]}) for r, i in zip(rows, permuted)], label)
        for k, v in shares.items():
            totals[k] = totals.get(k, 0.0) + v / draws
    return totals


def effect_table(rows, draws: int = BOOTSTRAP) -> list[dict]:
    """One row per set: the mode's information share and the amplitude's η², each with its interval and the
    mode's shuffled baseline."""
    info, variance = information_shares(rows), variance_shares(rows)
    info_ci, variance_ci = bootstrap(rows, information_shares, draws), bootstrap(rows, variance_shares, draws)
    null = shuffled_baseline(rows)
    return [{"factors": name, "mode_share": info[name], "mode_low": info_ci[name][0], "mode_high": info_ci[name][1],
             "mode_shuffled": null[name], "amplitude_eta2": variance[name], "amplitude_low": variance_ci[name][0],
             "amplitude_high": variance_ci[name][1]} for name in info]


def check_balanced(rows) -> None:
    """ValueError unless every cell of the factorial holds the same seeds (the decomposition needs it)."""
    cells = {}
    for r in rows:
        cells.setdefault(tuple(r[f] for f in FACTORS), set()).add(r["seed"])
    seeds = next(iter(cells.values()))
    levels = [len({r[f] for r in rows}) for f in FACTORS]
    if any(s != seeds for s in cells.values()) or len(cells) != math.prod(levels):
        raise ValueError(f"not a balanced factorial: {len(cells)} cells of {math.prod(levels)}, seeds per cell "
                         f"{sorted({len(s) for s in cells.values()})}")


def counts(rows, by: tuple[str, ...], column: str, names) -> list[dict]:
    """How often each of ``names`` occurs in ``column`` per value of the ``by`` factors."""
    out = {}
    for r in rows:
        out.setdefault(tuple(r[f] for f in by), Counter())[r[column]] += 1
    return [dict(zip(by, key), runs=sum(c.values()), **{n: c.get(n, 0) for n in names}) for key, c in sorted(
        out.items(), key=lambda kv: tuple(str(v) for v in kv[0]))]


def read_rows(folder) -> list[dict]:
    """The rows of a finished sweep folder (its Parquet parts)."""
    import pyarrow.dataset as ds

    return ds.dataset(f"{folder}/parts").to_table().to_pylist()
