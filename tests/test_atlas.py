"""The atlas as an index: built from a tiny coverage sweep, queried, verified, refused when foreign."""

import json

import numpy as np
import pytest

from dep_arm.atlas import AtlasMismatchError, atlas_reach, open_atlas
from dep_arm.params import DepParams
from dep_arm.rollout import simulate
from dep_arm.search.grid import Grid
from dep_arm.search.search import check_search, search
from dep_arm.tasks import ReachTask

RES, STEPS, GRID_SIZE, KEEP, TOLERANCES = 0.25, 300, 3, 3, (0.05, 0.1)


@pytest.fixture(scope="module")
def atlas_dir(tmp_path_factory):
    """A coverage sweep of every 0.25 m cell, 3^4 candidates, 300 steps, written as a sweep writes it."""
    from dep_arm.sweep.expand import expand_tasks
    from dep_arm.sweep.kinds import run_task
    from dep_arm.sweep.spec import parse_spec
    from dep_arm.sweep.store import SweepStore

    spec = parse_spec({"kind": "coverage", "starts": {"every_cell": RES},
                       "options": {"resolution": RES, "tolerances": list(TOLERANCES), "steps": STEPS,
                                   "grid_size": GRID_SIZE, "sampler": "grid", "keep": KEEP}})
    out = tmp_path_factory.mktemp("atlas")
    store = SweepStore(out)
    store.parts.mkdir(parents=True)
    for task in expand_tasks(spec):
        store.write_part(task.key, run_task(task), {})
    return out


@pytest.fixture(scope="module")
def index(atlas_dir):
    return open_atlas(atlas_dir)


def test_the_index_lists_match_the_coverage_map_of_their_start_cell(arm, index):
    from dep_arm.coverage import coverage_maps

    row = len(index.start_cells) // 3
    u, v = index.start_cells[row]
    start = index.origin + u * RES * index.e_u + v * RES * index.e_v
    maps = coverage_maps(arm, start, resolution=RES, tolerances=TOLERANCES, steps=STEPS, grid=Grid(2, GRID_SIZE),
                         keep=KEEP)
    for e, cov in enumerate(maps):
        N = cov.half_cells
        for t_row, (i, j) in enumerate(index.target_cells):
            kept = [int(c) for c in cov.kept_candidate[i + N, j + N] if c > 0]
            first = int(cov.first_candidate[i + N, j + N])
            expected = kept + ([first] if first and first not in kept else [])
            listed = [int(c) for c in index.candidates[row, e, t_row] if c > 0]
            assert listed == expected
    assert index.meta["keep"] == KEEP and index.candidates.shape[3] == KEEP + 1


def test_a_query_at_a_cell_centre_ranks_that_cells_list_first(index):
    row, t_row = 5, 7
    s_cell, t_cell = index.start_cells[row], index.target_cells[t_row]
    centre = lambda c: index.origin + c[0] * RES * index.e_u + c[1] * RES * index.e_v  # noqa: E731
    proposals = index.query(centre(s_cell), centre(t_cell), 0.05, k=40)
    own = [int(c) - 1 for c in index.candidates[row, 0, t_row] if c > 0]
    assert [p.index for p in proposals[:len(own)]] == own
    assert all(p.distance == 0.0 for p in proposals[:len(own)])
    assert len({p.index for p in proposals}) == len(proposals) <= 40
    assert [p.distance for p in proposals] == sorted(p.distance for p in proposals)


def test_the_index_is_saved_beside_the_parts_and_reloaded(atlas_dir, index):
    meta = json.loads((atlas_dir / "index" / "meta.json").read_text())
    assert meta["identity"]["steps"] == STEPS and meta["identity"]["tolerances"] == list(TOLERANCES)
    again = open_atlas(atlas_dir)
    np.testing.assert_array_equal(again.candidates, index.candidates)
    assert isinstance(again.candidates, np.memmap)


def _pairs(arm, count, seed):
    from dep_arm.experiments import protocols

    return zip(protocols.random_positions(arm, count, seed, protocols.STARTS),
               protocols.random_positions(arm, count, seed, protocols.TARGETS))


def test_atlas_answers_are_fresh_rollouts_and_misses_fall_back_to_the_search(arm, index):
    sources = set()
    for start, target in _pairs(arm, 8, seed=11):
        task = ReachTask(target=target, tolerance=0.05)
        answer = atlas_reach(arm, task, start, index=index, steps=STEPS, tries=4)
        sources.add(answer.source)
        result = answer.result
        if answer.source == "atlas":
            setup = check_search(arm, task, start, DepParams(), steps=STEPS)
            q_start, x0 = setup.q_start, setup.x0
            fresh = simulate(arm, task, DepParams(), result.C0, x0, q_start, STEPS)
            assert fresh.hit_step == result.hit_step
            for name in ("x", "C", "joint_angles", "ee", "error"):
                np.testing.assert_array_equal(getattr(fresh, name), getattr(result.rollout, name))
            assert 1 <= answer.atlas_tries <= 4 and result.grid.describe()["sampler"] == "atlas"
        else:
            reference = search(arm, task, start, steps=STEPS, grid=Grid(2, GRID_SIZE))
            assert (result.found, result.search_steps, result.hit_step) == (reference.found, reference.search_steps,
                                                                            reference.hit_step)
            np.testing.assert_array_equal(result.C0, reference.C0)
            assert answer.atlas_tries <= 4
        out = answer.to_json()
        assert out["source"] == answer.source and out["atlas_tries"] == answer.atlas_tries
    assert sources == {"atlas", "search"}


@pytest.mark.parametrize("params", [DepParams(), DepParams(kappa=2.0, tau=10.0, c_reset=True)])
def test_the_verification_rollout_is_the_reference_stepper_s_bit_for_bit(arm, params):
    from dep_arm.atlas.reach import reference_rollout

    start, grid = [0.6, 0.3], Grid(2, GRID_SIZE)
    probe = check_search(arm, ReachTask(target=[0.0, 0.5, 0.0], tolerance=0.05), start, params, steps=STEPS, grid=grid)
    # A target candidate 7 passes at step 100, so that some rollouts hit it.
    target = simulate(arm, ReachTask(target=[0.0, 0.5, 0.0], tolerance=1e-12), params, grid.candidate(7), probe.x0,
                      probe.q_start, 100).ee[100]
    for goal, steps in ((target, STEPS), ([3.0, 3.0, 0.0], 120)):  # hits, and a target out of reach
        task = ReachTask(target=goal, tolerance=0.05)
        setup = check_search(arm, task, start, params, steps=steps, grid=grid)
        hits = 0
        for k in range(0, len(grid), 7):
            C0 = grid.candidate(k)
            want = simulate(arm, task, params, C0, setup.x0, setup.q_start, steps)
            got = reference_rollout(arm, task, params, C0, setup.x0, setup.q_start, steps)
            assert (got.hit_step, got.best) == (want.hit_step, want.best)
            for name in ("C0", "x0", "x", "C", "C_hat", "joint_angles", "ee", "error"):
                np.testing.assert_array_equal(getattr(got, name), getattr(want, name), err_msg=name)
            hits += want.hit_step is not None
        assert (hits > 0) == (goal is target)


def _other_arm(arm, tmp_path):
    """The paper's arm with its first link 0.45 m instead of 0.5 m (another URDF file)."""
    from dep_arm.kinematics import Arm

    text = arm.urdf_path.read_text()
    assert text.count('xyz="0.5 0 0"') >= 1
    path = tmp_path / "short.urdf"
    path.write_text(text.replace('xyz="0.5 0 0"', 'xyz="0.45 0 0"', 1))
    return Arm.from_urdf(path)


@pytest.mark.parametrize("change, named", [
    ("arm", "another arm"), ("kappa", "DEP kappa"), ("steps", "rollouts of 300 steps"), ("tolerance", "ε = 0.05, 0.1"),
])
def test_a_foreign_atlas_is_refused_with_one_line_naming_the_difference(arm, index, tmp_path, change, named):
    asked_arm = _other_arm(arm, tmp_path) if change == "arm" else arm
    params = DepParams(kappa=2.0) if change == "kappa" else DepParams()
    task = ReachTask(target=[0.2, 0.7, 0.0], tolerance=0.02 if change == "tolerance" else 0.05)
    with pytest.raises(AtlasMismatchError, match=named) as error:
        atlas_reach(asked_arm, task, [0.6, 0.3], params, index=index, steps=400 if change == "steps" else STEPS,
                    where="A")
    assert "\n" not in str(error.value)


def test_the_cli_answers_from_the_atlas_and_refuses_a_foreign_one_with_exit_2(atlas_dir, arm):
    from typer.testing import CliRunner

    from dep_arm_cli import app

    base = ["reach", "--start", "0.6,0.3", "--target", "0.2,0.7", "--tolerance", "0.05", "--grid-size", "3",
            "--no-record", "--json", "--atlas", str(atlas_dir)]
    result = CliRunner().invoke(app, [*base, "--steps", str(STEPS)])
    assert result.exit_code in (0, 1), result.output
    out = json.loads(result.stdout)
    assert out["source"] in ("atlas", "search") and out["atlas_tries"] >= 0 and out["elapsed_s"] > 0
    refused = CliRunner().invoke(app, [*base, "--steps", "500"])
    assert refused.exit_code == 2
    lines = [line for line in refused.output.splitlines() if line.strip()]
    assert len(lines) == 1 and "rollouts of 300 steps, not 500" in lines[0]


def test_the_generalise_study_scores_each_method_by_re_execution(arm, index, tmp_path):
    from dep_arm.experiments.generalise import run_generalise, write_generalise
    from dep_arm.search.engines import run_kernel

    study = run_generalise(arm, {"0.25": index}, pairs=4, starts=2, seed=5, tolerance=0.05, search_pairs=2)
    methods = [r["method"] for r in study.rows]
    assert methods.count("nearest-k") == methods.count("vote") == methods.count("random") == 4
    assert methods.count("search") == 2
    # Crossed as the reach protocol: 2 starts × 2 targets; the search on each start's first target.
    pairs = {(r["start_index"], r["target_index"]) for r in study.rows}
    assert pairs == {(0, 0), (0, 1), (1, 0), (1, 1)}
    assert {(r["start_index"], r["target_index"]) for r in study.rows if r["method"] == "search"} == {(0, 0), (1, 0)}
    for r in study.rows:
        if r["method"] == "nearest-k":
            ranked = [c.index for c in index.query([r["start_x"], r["start_y"]], [r["target_x"], r["target_y"]],
                                                   0.05, 64)]
            assert r["proposals"] == len(ranked)
    for row in study.rows:
        if row["method"] == "nearest-k" and row["position"] is not None:
            start = [row["start_x"], row["start_y"]]
            target = [row["target_x"], row["target_y"], 0.0]
            task = ReachTask(target=target, tolerance=0.05)
            setup = check_search(arm, task, start, DepParams(), steps=STEPS)
            q_start, x0 = setup.q_start, setup.x0
            picked = index.query(start, target, 0.05, 64)[row["position"] - 1]
            hit, _, _ = run_kernel("simd", task, arm, DepParams(), picked.C0[None], x0, q_start, STEPS)
            assert hit[0] >= 0
    summary = study.summary()
    for method in ("nearest-k", "vote", "random"):
        fractions = [s["fraction"] for s in summary if s["method"] == method]
        assert fractions == sorted(fractions)
    for row in summary:
        assert row["starts"] == 2
        assert 0.0 <= row["ci_low"] <= row["fraction"] <= row["ci_high"] <= 1.0
    files = write_generalise(study, tmp_path)
    assert len(files) == 4 and (tmp_path / "generalise.png").stat().st_size > 10_000


def test_an_atlas_answer_carries_its_robustness_unless_asked_for_none(arm, atlas_dir):
    from dep_arm.robustness import solution_robustness
    from dep_arm.runs import run_search

    def answer(start, target, robust):
        return run_search(arm, ReachTask(target=target, tolerance=0.05), start, record=False, steps=STEPS,
                          grid=Grid(2, GRID_SIZE), robust=robust, atlas=atlas_dir)

    runs = (answer(start, target, {"K": 16}) for start, target in _pairs(arm, 8, seed=11))
    run = next(run for run in runs if run.atlas.source == "atlas" and run.result.found)
    result = run.result
    alone = solution_robustness(arm, result.task, result.params, result.C0, result.x0, q_start=result.q_start,
                                steps=STEPS)
    assert result.robustness == alone.to_json() and run.atlas.to_json()["robustness"] == alone.to_json()
    plain = answer(result.start[:2], result.task.target, None)
    assert plain.result.robustness is None and np.array_equal(plain.result.C0, result.C0)


def test_each_c0_of_a_pair_is_rolled_out_once_and_its_verdict_reused():
    from dep_arm.experiments.generalise import PairVerdicts

    truth = {3: -1, 5: 40, 7: -1, 9: 12, 11: -1}  # grid position → hit step of its rollout (-1: none)
    calls = []

    def verify_many(indices):  # as run_kernel(first_only=True): nothing after the first hit is simulated
        calls.append(list(indices))
        hit = np.array([truth[i] for i in indices])
        first = np.flatnonzero(hit >= 0)
        simulated = np.arange(len(indices)) <= (first[0] if first.size else len(indices))
        return np.where(simulated, hit, -1), simulated

    v = PairVerdicts(verify_many)
    assert v.first_success([3, 7, 9, 5]) == 3 and calls == [[3, 7, 9, 5]]
    assert v.rollouts == 3  # 5 came after the hit: never rolled out
    assert v.first_success([7, 3, 11]) is None and calls[-1] == [11]
    assert v.first_success([11, 5, 9]) == 2 and calls[-1] == [5]  # 11 known to miss; 5 before the known 9
    assert v.first_success([9, 5]) == 1 and len(calls) == 3  # all known: no rollout
    assert v.first_success([]) is None


def test_the_crossed_bootstrap_sees_the_spread_between_targets_that_resampling_starts_misses():
    from dep_arm.experiments.clustered import clustered_bootstrap
    from dep_arm.experiments.generalise import _grid_of, crossed_bootstrap

    assert crossed_bootstrap(np.full((6, 5), 0.25)) == (0.25, 0.25)
    # Every start solves the same targets (a pure target effect): resampling the starts alone shows
    # no spread at all; the crossed bootstrap, resampling the targets too, does.
    values = np.tile([1.0, 1.0, 0.0, 0.0, 1.0, 0.0, 1.0, 0.0], (10, 1))
    starts = np.repeat(np.arange(10), 8)
    by_start = clustered_bootstrap(np.zeros(80), starts, lambda rows: float(values.ravel()[rows].mean()),
                                   resamples=500)["ci95"]
    assert by_start == [0.5, 0.5]
    low, high = crossed_bootstrap(values)
    assert low < 0.5 - 0.1 and high > 0.5 + 0.1
    rows = [{"start_index": s, "target_index": g} for s in range(2) for g in range(3)]
    np.testing.assert_array_equal(_grid_of(rows, np.arange(6.0)), [[0, 1, 2], [3, 4, 5]])
    with pytest.raises(ValueError, match="every start with every target"):
        _grid_of(rows[:-1], np.arange(5.0))


def test_contrasts_read_each_finer_atlas_against_the_next_coarser_and_end_to_end():
    from dep_arm.experiments.generalise import GeneraliseStudy

    # 2 starts × 2 targets; at atlas a the first `solved[a]` pairs (in pair order) are solved at position 1.
    solved = {"0.05": 4, "0.1": 3, "0.2": 1, "": 0}
    rows = []
    for method, atlases in (("nearest-k", ("0.05", "0.1", "0.2")), ("vote", ("0.05", "0.1", "0.2")),
                            ("random", ("",))):
        for atlas in atlases:
            for pair in range(4):
                rows.append({"method": method, "atlas": atlas, "start_index": pair // 2, "target_index": pair % 2,
                             "position": 1 if pair < solved[atlas] else None})
    study = GeneraliseStudy(rows=rows, meta={}, elapsed_s=0.0)
    got = {(c["first"], c["second"], c["budget"]): c["difference"] for c in study.contrasts()}
    for m in ("nearest-k", "vote"):
        assert got[(f"{m} 0.05", f"{m} 0.1", 1)] == 0.25  # one pair more of 4
        assert got[(f"{m} 0.1", f"{m} 0.2", 64)] == 0.5
        assert got[(f"{m} 0.05", f"{m} 0.2", 8)] == 0.75  # end to end
        assert got[(f"{m} 0.05", "random", 1)] == 1.0
    assert (("nearest-k 0.1", "nearest-k 0.05", 1)) not in got  # always the finer first
    assert all(c["ci_low"] <= c["difference"] <= c["ci_high"] for c in study.contrasts())
