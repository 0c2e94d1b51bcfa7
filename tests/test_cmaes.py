"""The continuous C0 search: CMA-ES as an adaptive sampler, its solutions re-simulated by the reference."""

import json

import numpy as np
import pytest

pytest.importorskip("cmaes", reason="the continuous search needs the cmaes package (pip install 'dep_arm[cmaes]')")

from typer.testing import CliRunner  # noqa: E402

from dep_arm.errors import ParameterError  # noqa: E402
from dep_arm.params import DepParams  # noqa: E402
from dep_arm.rollout import simulate  # noqa: E402
from dep_arm.search.cmaes import ROUNDING, CmaesSampler  # noqa: E402
from dep_arm.search.samplers import make_sampler  # noqa: E402
from dep_arm.search.search import search  # noqa: E402
from dep_arm.tasks import ReachTask  # noqa: E402
from dep_arm_cli import app  # noqa: E402


def drive(sampler, error, generations):
    """Ask and tell ``generations`` generations with errors ``error(C0)``; the candidates asked."""
    asked, k = [], 0
    for _ in range(generations):
        C = sampler.candidates(k, k + 10**6)
        sampler.tell(k, [error(c) for c in C])
        asked.append(C)
        k += len(C)
    return np.concatenate(asked)


def test_the_candidates_are_seeded_rounded_and_inside_the_box():
    def bowl(c):
        return float(np.sum((c - 0.3) ** 2))

    a = drive(CmaesSampler(2, 400, seed=4, low=-0.5, high=0.75), bowl, 10)
    b = drive(CmaesSampler(2, 400, seed=4, low=-0.5, high=0.75), bowl, 10)
    c = drive(CmaesSampler(2, 400, seed=5, low=-0.5, high=0.75), bowl, 10)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    assert a.shape == (80, 2, 2) and a.min() >= -0.5 and a.max() <= 0.75
    np.testing.assert_array_equal(a, np.round(a / ROUNDING) * ROUNDING)


def test_telling_errors_moves_the_search_to_the_minimum():
    target = np.array([[0.5, -0.25], [-0.75, 0.125]])
    sampler = CmaesSampler(2, 4000, seed=0)
    asked = drive(sampler, lambda c: float(np.sum((c - target) ** 2)), 80)
    np.testing.assert_allclose(asked[-8:].mean(axis=0), target, atol=1e-3)
    first = np.sum((asked[:8] - target) ** 2, axis=(1, 2))
    assert np.sum((asked[-8:] - target) ** 2, axis=(1, 2)).max() < first.min()


def test_other_errors_for_an_earlier_generation_rewind_the_optimiser():
    def up(c):
        return float(c.sum())

    def down(c):
        return float(-c.sum())

    reused = CmaesSampler(2, 100, seed=1)
    drive(reused, up, 3)
    fresh = CmaesSampler(2, 100, seed=1)
    np.testing.assert_array_equal(drive(reused, down, 3), drive(fresh, down, 3))


def test_a_generation_must_be_told_before_the_next_is_asked():
    sampler = CmaesSampler(2, 100, seed=0)
    first = sampler.candidates(0, 100)
    assert len(first) == 8  # one generation, 4 + floor(3 ln 4)
    with pytest.raises(RuntimeError, match="tell"):
        sampler.candidates(8, 16)


def test_the_search_tells_its_errors_and_its_solution_is_the_reference_rollout(arm):
    params = DepParams()
    task = ReachTask(target=[-0.5, 0.4], tolerance=0.01)
    sampler = make_sampler("cmaes", 2, candidates=256, seed=3)
    result = search(arm, task, [0.6, 0.3], params, steps=2000, grid=sampler, engine="simd")
    assert result.found
    np.testing.assert_array_equal(result.C0, sampler.candidate(result.search_steps - 1))
    np.testing.assert_array_equal(sampler._run.errors, result.candidate_best)  # the errors the sampler learnt from
    reference = simulate(arm, task, params, result.C0, result.x0, result.q_start, 2000)
    assert reference.hit_step == result.hit_step
    np.testing.assert_array_equal(reference.x, result.rollout.x)
    again = search(arm, task, [0.6, 0.3], params, steps=2000, grid=make_sampler("cmaes", 2, candidates=256, seed=3))
    assert (again.search_steps, again.hit_step) == (result.search_steps, result.hit_step)
    out = json.loads(json.dumps(result.to_json()))
    assert out["grid"]["sampler"] == "cmaes" and out["grid"]["seed"] == 3 and out["grid"]["candidates"] == 256


def test_bad_sampler_options_are_refused(arm):
    for kwargs, name in [(dict(sigma=0.0), "sigma"), (dict(sigma=-0.1), "sigma"), (dict(sigma=3.0), "sigma"),
                         (dict(population=1), "population"), (dict(count=0), "candidates"),
                         (dict(low=0.5, high=0.5), "range")]:
        with pytest.raises(ParameterError, match=name):
            CmaesSampler(2, **{"count": 10, **kwargs})
    with pytest.raises(ParameterError, match="grid size"):
        make_sampler("cmaes", 2, grid_size=4)
    with pytest.raises(ParameterError, match="cmaes sigma"):
        make_sampler("sobol", 2, cmaes_sigma=0.3)
    with pytest.raises(ParameterError, match="fastest"):
        search(arm, ReachTask(target=[-0.4, 0.5]), [0.6, 0.3], steps=10, grid=CmaesSampler(2, 10), objective="fastest")


REACH = ["reach", "--start", "0.6,0.3", "--target", "-0.4,0.5", "--steps", "300", "--no-record"]


@pytest.mark.parametrize("extra, message", [
    (["--sampler", "cmaes", "--grid-size", "4"], "grid size"),
    (["--sampler", "cmaes", "--cmaes-sigma", "0"], "cmaes-sigma"),
    (["--sampler", "cmaes", "--cmaes-sigma", "-0.5"], "cmaes-sigma"),
    (["--sampler", "cmaes", "--cmaes-population", "1"], "cmaes-population"),
    (["--sampler", "grid", "--cmaes-sigma", "0.3"], "cmaes sampler only"),
    (["--sampler", "cmaes", "--objective", "fastest"], "fastest"),
])
def test_the_cli_refuses_bad_continuous_search_options_with_exit_2(extra, message):
    result = CliRunner().invoke(app, REACH + extra)
    assert result.exit_code == 2, result.output
    assert message in " ".join(result.output.split()) and "Traceback" not in result.output


def test_the_cli_runs_the_continuous_search_and_coverage_refuses_it():
    result = CliRunner().invoke(app, REACH + ["--sampler", "cmaes", "--candidates", "64", "--tolerance", "0.05",
                                              "--json"])
    assert result.exit_code in (0, 1), result.output
    out = json.loads(result.stdout)
    assert out["grid"]["sampler"] == "cmaes" and out["candidates_tried"] <= 64
    cov = CliRunner().invoke(app, ["coverage", "--start", "0.6,0.3", "--sampler", "cmaes", "--no-record"])
    assert cov.exit_code == 2 and "fixed candidate set" in " ".join(cov.output.split())


def test_without_the_cmaes_package_the_sampler_says_how_to_install_it(monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "cmaes", None)  # import cmaes now raises ImportError
    with pytest.raises(ParameterError, match=r"pip install 'dep_arm\[cmaes\]'"):
        make_sampler("cmaes", 2)
