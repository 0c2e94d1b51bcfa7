"""What a sweep found, read back from its parts: rows, and per kind its coverage or success fractions
or its outcomes' counts; and its failed tasks, each with the first line of its error.

The same summary ends a run (``dep-arm sweep``) and answers ``dep-arm sweep status``: it is computed
from the parts on disk (the truth about what is done), never from what a run kept in memory, so the
two agree. Only the columns a kind's summary needs are read (pyarrow), part by part.
"""

from __future__ import annotations

from collections import Counter
from pathlib import Path

#: Per kind: the columns read, and what is counted (a fraction of True, or each value's count).
_FRACTIONS = {"reach-protocol": "found", "circle-protocol": "found"}
_COUNTS = {"body": ("mode_end", "outcome"), "census": ("attractor",)}


def first_line(text) -> str:
    lines = str(text or "").strip().splitlines()
    return lines[0] if lines else ""


def _columns(kind: str) -> list[str]:
    if kind == "coverage":
        return ["tolerance", "first_candidate"]
    if kind in _FRACTIONS:
        return [_FRACTIONS[kind]]
    return list(_COUNTS.get(kind, ()))


def summarise(folder: Path | str, manifest: dict) -> dict:
    """The summary of the sweep in ``folder`` from the parts of the tasks ``manifest`` counts as done
    (verified first: :func:`dep_arm.sweep.store.folder_status` or a run's own manifest).

    Returns a JSON-ready dict: ``kind``, ``tasks_done``, ``rows``; for ``coverage`` per ε
    (``tolerances``: tolerance [m], target cells, covered cells and fraction); for the protocols
    ``trials``, ``found``, ``found_fraction``; for ``body`` and ``census`` each value's count
    (``counts``: column → {value: count}, null as "none"); ``parts_without_columns`` (whole parts that
    lack those columns, counted as rows only); and ``failures`` (task, first line).
    """
    import pyarrow.parquet as pq

    from dep_arm.sweep.store import SweepStore

    store, kind = SweepStore(folder), manifest["spec"]["kind"]
    done = sorted(k for k, e in manifest["tasks"].items() if e.get("status") == "done")
    names = _columns(kind)
    rows, covered, cells, found = 0, Counter(), Counter(), 0
    counted = {name: Counter() for name in _COUNTS.get(kind, ())}
    foreign = 0  # whole parts without the kind's columns (a folder another program wrote): rows only
    for key in done:
        path = store.part_path(key)
        if not set(names) <= set(pq.read_schema(path).names):
            foreign += 1
            rows += pq.read_metadata(path).num_rows
            continue
        table = pq.read_table(path, columns=names)
        rows += table.num_rows
        columns = {name: table.column(name).to_pylist() for name in names}
        if kind == "coverage":
            for tolerance, first in zip(columns["tolerance"], columns["first_candidate"]):
                cells[tolerance] += 1
                covered[tolerance] += first is not None
        elif kind in _FRACTIONS:
            found += sum(1 for v in columns[_FRACTIONS[kind]] if v)
        for name, counter in counted.items():
            counter.update("none" if v is None else str(v) for v in columns[name])
    out = {"kind": kind, "tasks_done": len(done), "rows": rows, "parts_without_columns": foreign}
    if kind == "coverage":
        out["tolerances"] = [{"tolerance": t, "cells": cells[t], "covered": covered[t],
                              "fraction": covered[t] / cells[t]} for t in sorted(cells)]
    elif kind in _FRACTIONS:
        out.update(trials=rows, found=found, found_fraction=found / rows if rows else None)
    if counted:
        out["counts"] = {name: dict(counter.most_common()) for name, counter in counted.items()}
    out["failures"] = [{"task": k, "error": first_line(e.get("error"))}
                       for k, e in sorted(manifest["tasks"].items()) if e.get("status") == "failed"]
    return out


def summary_lines(summary: dict) -> list[str]:
    """The summary as lines for a terminal."""
    kind, rows = summary["kind"], summary["rows"]
    head = f"summary ({kind}): {summary['tasks_done']:,} tasks done, {rows:,} rows"
    lines = []
    if kind == "coverage":
        parts = [f"ε = {t['tolerance']:g} m: {100 * t['fraction']:.2f} % of {t['cells']:,} target cells covered"
                 for t in summary["tolerances"]]
        lines.append(head + ("; " + "; ".join(parts) if parts else ""))
    elif "found" in summary:
        share = "" if not rows else f" ({100 * summary['found_fraction']:.1f} %)"
        lines.append(f"{head}; {summary['found']:,} of {rows:,} trials found{share}")
    else:
        lines.append(head)
    if summary.get("parts_without_columns"):
        lines.append(f"  {summary['parts_without_columns']:,} part(s) lack the {kind} columns: counted as rows only")
    for name, counter in summary.get("counts", {}).items():
        lines.append(f"  {name}: " + ", ".join(f"{value} {count:,}" for value, count in counter.items()))
    for failure in summary["failures"]:
        lines.append(f"  failed {failure['task']}: {failure['error']}")
    return lines
