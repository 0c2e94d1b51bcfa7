"""An atlas task's rows: built as arrays, the same table as one row per reachable cell of each map."""

import math

import pytest

from dep_arm.coverage import coverage_maps
from dep_arm.params import DepParams
from dep_arm.sweep.expand import expand_tasks
from dep_arm.sweep.kinds import run_task
from dep_arm.sweep.spec import parse_spec
from dep_arm.sweep.tasks import _grid, load_arm, task_row


def _reference_rows(fields, maps, base):
    """One dict per (map, reachable cell), in the map's row-major order: the rows as first written."""
    rows = []
    for cov in maps:
        N = cov.half_cells
        for i in range(cov.reachable.shape[0]):
            for j in range(cov.reachable.shape[1]):
                if not cov.reachable[i, j]:
                    continue
                target = cov.centre(i, j)
                kept = cov.kept_candidate[i, j] > 0
                rows.append({**base, "resolution": cov.resolution, "tolerance": cov.tolerance, "cell_u": i - N,
                             "cell_v": j - N, "target_x": float(target[0]), "target_y": float(target[1]),
                             "target_z": float(target[2]),
                             "first_candidate": None if cov.first_candidate[i, j] == 0 else
                             int(cov.first_candidate[i, j]),
                             "first_step": None if cov.first_step[i, j] == -1 else int(cov.first_step[i, j]),
                             "fastest_candidate": None if cov.fastest_candidate[i, j] == 0 else
                             int(cov.fastest_candidate[i, j]),
                             "fastest_step": None if cov.fastest_step[i, j] == -1 else int(cov.fastest_step[i, j]),
                             "kept_candidates": [int(v) for v in cov.kept_candidate[i, j][kept]],
                             "kept_steps": [int(v) for v in cov.kept_step[i, j][kept]]})
    return rows


@pytest.mark.parametrize("keep", [0, 3])
def test_a_coverage_task_has_one_row_per_map_and_reachable_cell_with_nulls_where_none_reaches(keep):
    # 300 steps on a 2^4 grid: many cells stay unreached (nulls), others have short kept lists.
    spec = parse_spec({"kind": "coverage", "options": {"resolution": 0.15, "tolerances": [0.02, 0.06], "steps": 300,
                                                       "grid_size": 2, "sampler": "grid", "keep": keep},
                       "starts": {"list": [[0.6, 0.3]]}})
    task = expand_tasks(spec)[0]
    fields = {**task.fields, "key": task.key}
    arm = load_arm(fields["arm"])
    grid = _grid(arm, fields)
    o = fields["options"]
    maps = coverage_maps(arm, fields["start"], DepParams(**fields["params"]), resolution=o["resolution"],
                         tolerances=o["tolerances"], steps=o["steps"], grid=grid, keep=keep)
    expected = _reference_rows(fields, maps, task_row(fields, grid))
    table = run_task(task).to_pylist()
    assert len(table) == len(expected) == 2 * int(maps[0].reachable.sum())
    for got, want in zip(table, expected):
        assert got == want
        assert all(not isinstance(v, float) or math.isfinite(v) for v in got.values())
    firsts = [r["first_candidate"] for r in table]
    assert None in firsts and any(f is not None for f in firsts)  # both kinds of row occur
    if keep:
        counts = {len(r["kept_candidates"]) for r in table}
        assert 0 in counts and keep in counts
