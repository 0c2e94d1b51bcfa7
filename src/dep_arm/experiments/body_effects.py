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


def short_circuit_rows(rows) -> list[dict]:
    """Per (rule, κ, seed) of the body rows: the same rule without the body, from the same start (the seed's
    first sensor reading, the rows' C0, zero velocities), as many DEP steps as the runs have ticks, read out
    as joint angles (eq 11) and classified by the same classifier over the same window (the 10 s before
    the push)."""
    from dep_arm.body.controller import initial_angles, sensors
    from dep_arm.body.modes import SUMMARY_SECONDS
    from dep_arm.experiments.body import short_circuit_mode
    from dep_arm.body.result import BodyOptions
    from dep_arm.kinematics import Arm, default_urdf_path

    arms: dict = {}
    out, seen = [], set()
    for r in rows:
        key = (r["arm"], r["rule"], r["kappa"], r["seed"], r["c0"])
        if key in seen:
            continue
        seen.add(key)
        # "paper" is the sweep's name for the bundled arm; any other arm axis value is a URDF path
        arm = arms.setdefault(r["arm"], Arm.from_urdf(default_urdf_path() if r["arm"] == "paper" else r["arm"]))
        centre, half = np.asarray(arm.joint_centre, dtype=float), np.asarray(arm.joint_half_range, dtype=float)
        x0 = sensors(initial_angles(centre, half, r["seed"]), centre, half)
        ticks, hz = int(round(r["seconds"] * r["control_hz"])), r["control_hz"]
        stop = int(round(r["push_time"] * hz)) if r["push_time"] is not None else ticks
        window = slice(max(0, stop - int(round(SUMMARY_SECONDS * hz))), stop)
        mode = short_circuit_mode(r["rule"], r["kappa"], x0, r["c0"], ticks, window, centre, half, hz, BodyOptions())
        out.append({"rule": r["rule"], "kappa": r["kappa"], "seed": r["seed"], "c0": r["c0"], "mode": mode})
    return out


def _markdown(table: list[dict], columns: list[str], digits: int = 2) -> str:
    def cell(v):
        if isinstance(v, float):
            return f"{v:.{digits}f}"
        return str(v)

    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    lines += ["| " + " | ".join(cell(row[c]) for c in columns) + " |" for row in table]
    return "\n".join(lines)


def main(argv=None) -> None:
    """``python -m dep_arm.experiments.body_effects FACTORIAL CONTROLS OUT``: the tables of docs/body-study.md
    from two finished sweep folders, written to OUT (rows.csv, effects.csv, summary.json, tables.md)."""
    import argparse
    import csv
    import json
    from pathlib import Path

    from dep_arm.body.result import MODES, OUTCOMES

    parser = argparse.ArgumentParser(description=main.__doc__)
    parser.add_argument("factorial"), parser.add_argument("controls"), parser.add_argument("out")
    parser.add_argument("--draws", type=int, default=BOOTSTRAP)
    args = parser.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    keep = ("rule", "kappa", "servo_hz", "effort", "mass_scale", "gravity", "seed", "c0", "mode_emerged",
            "amplitude_emerged", "mode_end", "mode_before", "twin_mode", "mode_after", "outcome", "recovery_s",
            "rejoin_s", "peak_q_divergence", "end_q_divergence", "peak_c_divergence", "end_c_divergence",
            "max_speed", "arm", "seconds", "control_hz", "push_time")
    factorial = [{k: r[k] for k in keep} for r in read_rows(args.factorial)]
    controls = [{k: r[k] for k in keep} for r in read_rows(args.controls)]
    check_balanced(factorial)
    rows = sorted(factorial + controls, key=lambda r: tuple(str(r[k]) for k in keep[:7]))
    with open(out / "rows.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=keep)
        writer.writeheader()
        writer.writerows({k: "" if v is None else v for k, v in r.items()} for r in rows)
    effects = effect_table(factorial, args.draws)
    # The same table within the two DEP variants only: body against the rule's implementation details.
    dep_only = effect_table([r for r in factorial if r["rule"] in ("dep", "depcpp")], args.draws)
    for name, table in (("effects.csv", effects), ("effects-dep-depcpp.csv", dep_only)):
        with open(out / name, "w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=list(table[0]))
            writer.writeheader()
            writer.writerows(table)
    alone = short_circuit_rows(factorial + controls)
    by_rule = counts(factorial + controls, ("rule",), "mode_emerged", MODES)
    by_rule_kappa = counts(factorial, ("rule", "kappa"), "mode_emerged", MODES)
    alone_rule_kappa = counts(alone, ("rule", "kappa"), "mode", MODES)
    by_level = [dict(factor=f, **row) for f in BODY + GAIN for row in counts(factorial, (f,), "mode_emerged", MODES)]
    pushes = counts(factorial + controls, ("rule",), "outcome", OUTCOMES)
    for row in pushes:
        mine = [r for r in factorial + controls if r["rule"] == row["rule"]]
        row["median_peak_q_divergence"] = float(np.median([r["peak_q_divergence"] for r in mine]))
        row["median_end_q_divergence"] = float(np.median([r["end_q_divergence"] for r in mine]))
        rejoin = [r["rejoin_s"] for r in mine if r["rejoin_s"] is not None]
        row["median_rejoin_s"] = float(np.median(rejoin)) if rejoin else None
    speeds = [{"rule": rule, "runs": len(m), "median_max_speed": float(np.median(m)), "max_speed": float(max(m)),
               "over_limit": sum(v > 2 * math.pi for v in m)}
              for rule in ("dep", "depcpp", "frozen", "hebbian", "none")
              for m in [[r["max_speed"] for r in factorial + controls if r["rule"] == rule]] if m]
    summary = {"effects": effects, "effects_dep_depcpp": dep_only, "modes_by_rule": by_rule,
               "modes_by_rule_kappa": by_rule_kappa,
               "short_circuit_by_rule_kappa": alone_rule_kappa, "modes_by_level": by_level, "pushes": pushes,
               "speeds": speeds, "runs": len(rows), "seeds": sorted({r["seed"] for r in rows}),
               "draws": args.draws}
    (out / "summary.json").write_text(json.dumps(summary, indent=1) + "\n")
    for row in by_rule_kappa:
        row["rule alone (same start)"] = next(
            ", ".join(f"{m} {a[m]}" for m in MODES if a[m]) for a in alone_rule_kappa
            if (a["rule"], a["kappa"]) == (row["rule"], row["kappa"]))
    for row in by_level:
        row["level"] = row[row["factor"]]
    tables = [("Effects", effects, list(effects[0])), ("Effects within dep and depcpp", dep_only, list(effects[0])),
              ("Modes by rule", by_rule, ["rule", "runs", *MODES]),
              ("Modes by rule and κ, beside the rule without the body", by_rule_kappa,
               ["rule", "kappa", "runs", *MODES, "rule alone (same start)"]),
              ("Modes by body level", by_level, ["factor", "level", "runs", *MODES]),
              ("Pushes", pushes, ["rule", "runs", *OUTCOMES, "median_peak_q_divergence", "median_end_q_divergence",
                                  "median_rejoin_s"]),
              ("Speeds", speeds, ["rule", "runs", "median_max_speed", "max_speed", "over_limit"])]
    text = "\n\n".join(f"## {title}\n\n{_markdown(table, columns)}" for title, table, columns in tables)
    (out / "tables.md").write_text(text + "\n")


if __name__ == "__main__":
    main()
