"""Careless input, generated: sweep specs and body options of any shape give exit 0, 1 or 2, one line and
never a traceback, no folder when refused, and strict JSON when they run. Bounded: few examples, small
sizes (a spec that passes every up-front check is not run: that needs Ray, which test_sweep.py covers)."""

from __future__ import annotations

import json
import math

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from dep_arm_cli import app

pytest.importorskip("pyarrow")
pytest.importorskip("ray")

runner = CliRunner()
NUMBERS = st.one_of(st.integers(-3, 10**12), st.floats(allow_nan=True, allow_infinity=True),
                    st.sampled_from([0, 1, 2, 1e-5, 1e300, -1.0, 4.0]))
VALUES = st.one_of(NUMBERS, st.booleans(), st.text(max_size=4), st.lists(NUMBERS, max_size=3))
KEYS = {"options": ["steps", "resolution", "tolerances", "grid_size", "grid_low", "grid_high", "candidates",
                    "sampler", "tolerance", "targets", "starts", "radii", "seconds", "physics_hz", "push", "bogus"],
        "axes": ["kappa", "tau", "rho", "h", "seed", "omega", "degenerate", "plane", "arm", "bogus"],
        "starts": ["list", "random", "every_cell", "seed", "bogus"]}


def toml_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf") if math.isinf(value) else repr(value)
    if isinstance(value, list):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    return json.dumps(value)


SPECS = st.builds(
    lambda kind, tables: f"kind = {json.dumps(kind)}\n" + "".join(
        f"[{table}]\n" + "".join(f"{k} = {toml_value(v)}\n" for k, v in entries.items())
        for table, entries in tables.items()),
    st.sampled_from(["coverage", "reach-protocol", "circle-protocol", "body", "nope"]),
    st.fixed_dictionaries({}, optional={t: st.dictionaries(st.sampled_from(k), VALUES, max_size=3)
                                        for t, k in KEYS.items()}))


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(text=SPECS)
def test_any_spec_is_run_or_refused_in_one_line_with_no_folder(tmp_path_factory, text):
    from dep_arm.errors import DepArmError
    from dep_arm.sweep import cluster
    from dep_arm.sweep.cost import check_cost
    from dep_arm.sweep.expand import check_values, expand_tasks
    from dep_arm.sweep.spec import load_spec

    tmp = tmp_path_factory.mktemp("spec")
    (tmp / "spec.toml").write_text(text)
    try:  # the checks run_sweep makes before Ray, in its order
        spec = load_spec(tmp / "spec.toml")
        check_values(spec)
        check_cost(spec, cluster.usable_cpus())
        expand_tasks(spec)
    except DepArmError:
        result = runner.invoke(app, ["sweep", str(tmp / "spec.toml"), "--out", str(tmp / "out"), "--json"])
        assert result.exit_code == 2, (text, result.output)
        assert "Traceback" not in result.output and result.stderr.strip().startswith("error: ")
        assert len(result.stderr.strip().splitlines()) == 1 and not (tmp / "out").exists()


BODY = st.fixed_dictionaries({}, optional={
    "--seconds": st.sampled_from(["0.2", "0", "-1", "1e300", "nan", "5000"]),
    "--physics-hz": st.sampled_from(["1000", "1010", "0", "1e9", "inf"]),
    "--control-hz": st.sampled_from(["50", "0.01", "7", "1e6"]),
    "--push": st.sampled_from(["0.1:0:1", "0.1:9:1", "x:0:1", "0.1:joint2:1e300", "5:0:1"]),
    "--push-duration": st.sampled_from(["0.05", "1e300", "0", "-1"]),
    "--damping": st.sampled_from(["0", "1e300", "-1", "0.5"]),
    "--noise": st.sampled_from(["0", "2", "-0.1", "0.01"]),
    "--effort": st.sampled_from(["1", "0", "1e300"]),
    "--plane": st.sampled_from(["xy", "xz", "yz"]),
    "--kappa": st.sampled_from(["1", "0", "1e308", "nan"]),
})


@settings(max_examples=10, deadline=None)
@given(options=BODY)
def test_any_body_options_give_exit_0_1_or_2_and_strict_json(options):
    args = ["body", "--no-record", "--json", *[x for k, v in options.items() for x in (k, v)]]
    if "--seconds" not in options:
        args += ["--seconds", "0.2"]  # small runs: the fuzz is about the checks
    result = runner.invoke(app, args)
    assert result.exit_code in (0, 1, 2), (args, result.output)
    assert "Traceback" not in result.output
    if result.exit_code == 2:
        assert result.stderr.strip().splitlines()[-1].startswith("error: "), result.output
    else:
        json.loads(result.stdout, parse_constant=lambda token: pytest.fail(f"non-standard JSON {token}"))
