"""The census's tables: class fractions by n with Wilson intervals, periods, rotation angles, settling
steps, Lyapunov exponents, what the runs mean for an arm, the κ × τ slice, the robustness reruns and
the runtime, from the folders of ``dep-arm sweep`` census sweeps (docs/census.md).

Every run of a census is an independent draw of (x0, C0), so a class fraction is a binomial proportion;
its interval is Wilson's (95 %). The reruns (one ulp of x0, or 4 × the steps) pair with the census's
own runs by (n, seed, run). Run as::

    python -m dep_arm.experiments.census --census DIR [--slice DIR] [--ulp DIR] [--long DIR] --out OUT
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

from dep_arm.census.classify import CLASSES
from dep_arm.experiments.intervals import wilson

#: The classes whose settling step is defined (the classifier's rules 1-3).
SETTLING_CLASSES = ("zero", "fixed", "periodic")
#: Bins of the leading rotation angle [rad] in the angle table: π/32 wide over (0, π].
ANGLE_BINS = 32
#: A run traces a circle on the paper's arm (eq 12) when its radius varies by less than this [m] (std).
CIRCLE_STD = 1e-3



def load(folder: Path | str) -> dict:
    """The rows of a census sweep folder as {column: numpy array} (lists stay lists, nulls are NaN / None)."""
    import pyarrow.dataset as ds

    table = ds.dataset(Path(folder) / "parts", format="parquet").to_table()
    order = np.lexsort((np.asarray(table["run"]), np.asarray(table["seed"]), np.asarray(table["tau"]),
                        np.asarray(table["kappa"]), np.asarray(table["n"])))
    out = {}
    for name in table.column_names:
        column = table[name]
        values = column.to_pylist() if name in ("eig_abs", "eig_angle", "rotation_angles") else \
            column.to_numpy(zero_copy_only=False)
        out[name] = [values[i] for i in order] if isinstance(values, list) else values[order]
    return out


def _quantiles(values) -> dict:
    values = np.asarray(values, dtype=float)
    if values.size == 0:
        return {"median": None, "q25": None, "q75": None, "q90": None, "max": None}
    q = np.quantile(values, [0.5, 0.25, 0.75, 0.9])
    return {"median": float(q[0]), "q25": float(q[1]), "q75": float(q[2]), "q90": float(q[3]),
            "max": float(values.max())}


def class_rows(rows: dict, by=("n",)) -> list[dict]:
    """Per group of ``by``: runs, and per class its count, fraction and Wilson interval."""
    keys = list(zip(*(rows[b] for b in by)))
    out = []
    for group in sorted(set(keys)):
        mask = np.array([k == group for k in keys])
        labels = rows["attractor"][mask]
        total = int(mask.sum())
        row = {b: (v.item() if hasattr(v, "item") else v) for b, v in zip(by, group)}
        row["runs"] = total
        for c in CLASSES:
            k = int((labels == c).sum())
            low, high = wilson(k, total)
            row.update({c: k, f"{c}_fraction": k / total, f"{c}_low": low, f"{c}_high": high})
        out.append(row)
    return out


def period_rows(rows: dict) -> list[dict]:
    """Per n and period p of the periodic runs: how many, and their share of all the n's runs."""
    out = []
    for n in np.unique(rows["n"]):
        at_n = rows["n"] == n
        periodic = at_n & (rows["attractor"] == "periodic")
        periods, counts = np.unique(rows["period"][periodic].astype(int), return_counts=True)
        out += [{"n": int(n), "period": int(p), "runs": int(c), "fraction": int(c) / int(at_n.sum())}
                for p, c in zip(periods, counts)]
    return out


def angle_rows(rows: dict) -> list[dict]:
    """Per n and class (periodic, quasi-periodic): a histogram of the leading rotation angle of Ĉ."""
    edges = np.linspace(0.0, math.pi, ANGLE_BINS + 1)
    out = []
    for n in np.unique(rows["n"]):
        for c in ("periodic", "quasi-periodic"):
            mask = (rows["n"] == n) & (rows["attractor"] == c)
            angles = [rows["rotation_angles"][i][0] for i in np.flatnonzero(mask) if rows["rotation_angles"][i]]
            counts, _ = np.histogram(angles, bins=edges)
            out += [{"n": int(n), "attractor": c, "angle_low": float(lo), "angle_high": float(hi), "runs": int(k)}
                    for lo, hi, k in zip(edges[:-1], edges[1:], counts)]
    return out


def settling_rows(rows: dict) -> list[dict]:
    """Per n and class with a settling step: its quantiles [steps]."""
    out = []
    for n in np.unique(rows["n"]):
        for c in (*SETTLING_CLASSES, "any"):
            mask = (rows["n"] == n) & (np.isin(rows["attractor"], SETTLING_CLASSES) if c == "any"
                                       else rows["attractor"] == c)
            out.append({"n": int(n), "attractor": c, "runs": int(mask.sum()),
                        **_quantiles(rows["settling_step"][mask])})
    return out


def lyapunov_rows(rows: dict) -> list[dict]:
    """Per n: the chaotic fraction with its interval and the quantiles of λ [1/step] by class."""
    out = []
    for n in np.unique(rows["n"]):
        at_n = rows["n"] == n
        lyap = rows["lyapunov"]
        for c in (*CLASSES, "any"):
            mask = at_n & ((rows["attractor"] == c) if c != "any" else True) & np.isfinite(lyap)
            out.append({"n": int(n), "attractor": c, "runs": int(mask.sum()), **_quantiles(lyap[mask])})
    return out


def arm_rows(rows: dict) -> list[dict]:
    """Per n and moving class: how many joints move (participation ratio), how many of Ĉ's modes are active
    (eigenvalues of modulus > 1), and the eq 12 radius [m]."""
    out = []
    for n in np.unique(rows["n"]):
        for c in ("periodic", "quasi-periodic", "chaotic"):
            mask = (rows["n"] == n) & (rows["attractor"] == c)
            radius = rows["eq12_radius"][mask]
            std = rows["eq12_radius_std"][mask]
            ok = np.isfinite(radius)
            circles = int((ok & (std < CIRCLE_STD)).sum())
            # Ĉ's eigenvalues of modulus > 1 at the end: the modes the motion lives in (tanh holds them at a
            # finite amplitude; the others decay). Period 2: one (−κ), a rotation: a complex pair.
            modes = np.array([sum(v > 1.0 for v in rows["eig_abs"][i]) for i in np.flatnonzero(mask)], dtype=int)
            out.append({"n": int(n), "attractor": c, "runs": int(mask.sum()),
                        "moving_joints_median": _quantiles(rows["moving_joints"][mask])["median"],
                        **{f"radius_{k}": v for k, v in _quantiles(radius[ok]).items() if k != "max"},
                        "circles": circles, "active_modes_mean": float(modes.mean()) if modes.size else None,
                        **{f"active_modes_{k}": int((modes == k).sum()) for k in (1, 2, 3, 4)},
                        "active_modes_5_or_more": int((modes >= 5).sum())})
    return out


def agreement_rows(base: dict, rerun: dict, what: str) -> tuple[list[dict], dict]:
    """Per n: how many rerun runs keep their class (and period, and settling step: null for both counts as
    equal); the class transitions overall."""
    index = {(int(n), int(s), int(r)): i for i, (n, s, r) in enumerate(zip(base["n"], base["seed"], base["run"]))}
    pairs = [(index[(int(n), int(s), int(r))], j) for j, (n, s, r) in enumerate(zip(rerun["n"], rerun["seed"],
                                                                                     rerun["run"]))
             if (int(n), int(s), int(r)) in index]
    out, transitions = [], {}
    for n in np.unique(rerun["n"]):
        mine = [(i, j) for i, j in pairs if rerun["n"][j] == n]
        if not mine:  # the census has no run of this n to pair with
            continue
        same = sum(base["attractor"][i] == rerun["attractor"][j] for i, j in mine)
        same_period = sum(base["attractor"][i] == rerun["attractor"][j] and
                          (base["period"][i] == rerun["period"][j] or
                           (np.isnan(base["period"][i]) and np.isnan(rerun["period"][j]))) for i, j in mine)
        same_settling = sum(base["settling_step"][i] == rerun["settling_step"][j] or
                            (np.isnan(base["settling_step"][i]) and np.isnan(rerun["settling_step"][j]))
                            for i, j in mine)
        low, high = wilson(int(same), len(mine))
        out.append({"rerun": what, "n": int(n), "runs": len(mine), "same_class": int(same),
                    "agreement": same / len(mine), "agreement_low": low, "agreement_high": high,
                    "same_class_and_period": int(same_period), "same_settling_step": int(same_settling)})
    for i, j in pairs:
        key = f"{base['attractor'][i]} -> {rerun['attractor'][j]}"
        transitions[key] = transitions.get(key, 0) + 1
    return out, dict(sorted(transitions.items(), key=lambda kv: -kv[1]))


#: A quasi-periodic run is "near periodic" when some period p ≤ 16 repeats its tail within this (DEP units).
NEAR_PERIODIC = 1e-3


def quasi_rows(rows: dict) -> list[dict]:
    """Per n, the quasi-periodic runs split by how close their tail is to a period ≤ 16: near periodic
    (some p repeats within :data:`NEAR_PERIODIC`, a periodic orbit contracting more weakly than the
    Lyapunov band, not yet within 1e-8) or not (a torus, or a transient longer than the run)."""
    out = []
    for n in np.unique(rows["n"]):
        mask = (rows["n"] == n) & (rows["attractor"] == "quasi-periodic")
        near = mask & (rows["period_residual"] < NEAR_PERIODIC)
        periods, counts = np.unique(rows["near_period"][near].astype(int), return_counts=True)
        out.append({"n": int(n), "quasi_periodic": int(mask.sum()), "near_periodic": int(near.sum()),
                    "not_near_periodic": int(mask.sum() - near.sum()),
                    "near_periods": " ".join(f"{p}:{c}" for p, c in zip(periods, counts))})
    return out


def runtime(folder: Path | str) -> dict:
    """Per n: tasks, runs, task seconds and ms per run, from a sweep's manifest; and the run's wall time."""
    manifest = json.loads((Path(folder) / "manifest.json").read_text())
    import pyarrow.parquet as pq

    per_n: dict[int, dict] = {}
    for key, entry in manifest["tasks"].items():
        if entry.get("status") != "done":
            continue
        n = int(pq.read_table(Path(folder) / "parts" / f"{key}.parquet", columns=["n"])["n"][0].as_py())
        slot = per_n.setdefault(n, {"tasks": 0, "runs": 0, "task_s": 0.0})
        slot["tasks"] += 1
        slot["runs"] += int(entry["rows"])
        slot["task_s"] += float(entry["elapsed_s"])
    for slot in per_n.values():
        slot["ms_per_run"] = 1000 * slot["task_s"] / slot["runs"]
    runs = manifest.get("runs", [])
    return {"per_n": {str(k): per_n[k] for k in sorted(per_n)},
            "task_s": sum(s["task_s"] for s in per_n.values()),
            "wall_s": sum(r.get("wall_s", 0.0) for r in runs), "cpus": max((r.get("cpus", 0) for r in runs), default=0),
            "threads_per_task": max((r.get("threads_per_task", 1) for r in runs), default=1),
            "spec": manifest["spec"], "versions": manifest["versions"]}


def main(argv=None) -> int:
    from dep_arm.experiments.census_figures import write_figures
    from dep_arm.experiments.study import write_csv, write_json

    parser = argparse.ArgumentParser(prog="python -m dep_arm.experiments.census", description=__doc__.split("\n")[0])
    parser.add_argument("--census", required=True, type=Path, help="the census sweep folder")
    parser.add_argument("--slice", type=Path, help="the κ × τ slice's sweep folder")
    parser.add_argument("--ulp", type=Path, help="the one-ulp rerun's sweep folder")
    parser.add_argument("--long", type=Path, help="the 4 × longer rerun's sweep folder")
    parser.add_argument("--out", required=True, type=Path)
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    rows = load(args.census)
    tables = {"classes": class_rows(rows), "periods": period_rows(rows), "angles": angle_rows(rows),
              "settling": settling_rows(rows), "lyapunov": lyapunov_rows(rows), "arm": arm_rows(rows),
              "quasi": quasi_rows(rows)}
    summary = {"census": {"runs": int(len(rows["n"])), "runtime": runtime(args.census)}}
    slice_rows = None
    if args.slice:
        slice_rows = load(args.slice)
        tables["slice"] = class_rows(slice_rows, by=("n", "kappa", "tau"))
        summary["slice"] = {"runs": int(len(slice_rows["n"])), "runtime": runtime(args.slice)}
    agreement, transitions = [], {}
    for what, folder in (("ulp", args.ulp), ("long", args.long)):
        if folder:
            table, transitions[what] = agreement_rows(rows, load(folder), what)
            agreement += table
            summary[what] = {"runtime": runtime(folder), "transitions": transitions[what]}
    if agreement:
        tables["robustness"] = agreement
    for name, table in tables.items():
        write_csv(args.out / f"{name}.csv", table)
    summary["files"] = [f"{name}.csv" for name in tables] + write_figures(tables, rows, args.out)
    write_json(args.out / "census.json", summary)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
