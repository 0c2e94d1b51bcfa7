"""The census kind of dep-arm sweep: its table equals the one-process run row for row, its rows are the
library's census batches, and bad census specs are refused by key."""

from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from typer.testing import CliRunner

from dep_arm.census.run import CensusSettings, census_runs
from dep_arm.params import DepParams
from dep_arm.sweep.expand import expand_tasks
from dep_arm.sweep.kinds import run_tasks_here
from dep_arm.sweep.spec import load_spec, parse_spec
from dep_arm.sweep.store import SweepStore
from dep_arm_cli import app

CENSUS = """kind = "census"
[options]
runs = 4
steps = 400
window = 100
max_period = 8
[axes]
n = [2, 3]
tau = [10.0]
"""


def test_a_census_sweep_table_equals_the_same_tasks_run_in_one_process_row_for_row(tmp_path):
    ray = pytest.importorskip("ray")
    from dep_arm.sweep.runner import run_sweep

    (tmp_path / "census.toml").write_text(CENSUS)
    spec = load_spec(tmp_path / "census.toml")
    tasks = sorted(expand_tasks(spec), key=lambda t: t.key)
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        outcome = run_sweep(spec, tmp_path / "out", workers=2)
    finally:
        ray.shutdown()
    assert (outcome.done, outcome.failed, outcome.total) == (2, 0, 2)
    store = SweepStore(tmp_path / "out")
    swept = pa.concat_tables([pq.read_table(store.part_path(t.key)) for t in tasks]).replace_schema_metadata(None)
    assert swept.equals(run_tasks_here(tasks))


def test_a_census_row_is_the_librarys_batch_with_the_tasks_parameters():
    spec = parse_spec({"kind": "census", "options": {"runs": 3, "steps": 400, "window": 100, "max_period": 8},
                       "axes": {"n": 3, "kappa": 2.0, "seed": 5}})
    rows = run_tasks_here(expand_tasks(spec)).to_pylist()
    expected = census_runs(3, DepParams(kappa=2.0), runs=3, seed=5,
                           settings=CensusSettings(steps=400, window=100, max_period=8))
    assert [{k: r[k] for k in e} for r, e in zip(rows, expected)] == expected
    assert {(r["n"], r["kappa"], r["tau"], r["seed"], r["sampler"], r["perturb"], r["steps"]) for r in rows} == {
        (3, 2.0, 100.0, 5, "uniform", "none", 400)}


def test_the_example_census_spec_is_nine_dimensions_of_200_runs():
    spec = load_spec(Path(__file__).resolve().parents[1] / "docs" / "census.toml")
    tasks = expand_tasks(spec)
    assert sorted(t.fields["n"] for t in tasks) == list(range(2, 11))
    assert {t.fields["options"]["runs"] for t in tasks} == {200}


@pytest.mark.parametrize("extra, message", [
    ("[starts]\nlist = [[0.6, 0.3]]", "census tasks have no starts (each run's x0 and C0 are drawn from (n, seed)"),
    ("[options]\nsteps = 400\nwindow = 200", "options.window = 200 is invalid: must be ≤ steps // 4 = 100"),
    ("[options]\nmax_period = 1", "options.max_period = 1 is invalid: must be within 2 … 64"),
    ("[options]\nruns = 3\nsampler = \"sobol\"", "options.runs = 3 is invalid: must be a power of two"),
    ("[options]\nsampler = \"grid\"", "options.sampler = 'grid' is invalid: must be one of uniform, sobol"),
    ("[axes]\nn = [0, 2]", "axes.n = 0 is invalid: must be a dimension 1 … 16"),
    ("[axes]\narm = [\"paper\"]", "axes.arm = ['paper'] is invalid: is not a key of axes; valid: n, kappa, tau"),
])
def test_a_bad_census_spec_is_refused_naming_the_key_the_value_and_what_is_valid(tmp_path, extra, message):
    (tmp_path / "census.toml").write_text(f'kind = "census"\n{extra}\n')
    result = CliRunner().invoke(app, ["sweep", str(tmp_path / "census.toml"), "--out", str(tmp_path / "out")])
    assert result.exit_code == 2 and message in result.output, result.output
    assert not (tmp_path / "out").exists()
