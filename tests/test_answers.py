"""What a search answer says: its robustness by default (``--no-robust`` removes it), a fragile answer
labelled with the command that finds a robust one, units and ε on every error, the transient flag,
what to try when nothing was found, and the whole command's time split into phases (``timings``)."""

import json
import math
import re
import shlex

import numpy as np
import pytest
from typer.testing import CliRunner

import dep_arm
from dep_arm_cli import app
from dep_arm_cli.progress import Phases

runner = CliRunner()
REACH = ["reach", "--start", "0.6,0.3", "--target=-0.5,0.5", "--no-record"]
# A late circle hit of which only 1 of the 16 perturbed re-runs also succeeds (docs/robustness.md).
FRAGILE = ["circle", "--start", "0.3,0.5", "--radius", "0.6", "--no-record"]


def run(*args):
    return runner.invoke(app, [str(a) for a in args])


def as_json(*args):
    result = run(*args, "--json")
    assert result.exit_code in (0, 1), result.output
    return json.loads(result.stdout)


def test_every_reach_answer_carries_its_robustness_and_no_robust_removes_it_leaving_the_answer():
    default, plain = as_json(*REACH), as_json(*REACH, "--no-robust")
    r = default["robustness"]
    assert r["K"] == 16 == len(r["hit_steps"]) and r["perturbation"]["names"] == ["x0", "tanh"]
    assert r["perturbation"]["delta"] == 1e-9 and default["fragile"] is (r["k"] < r["K"])
    assert "robustness" not in plain and "fragile" not in plain
    for key in ("C0", "search_steps", "hit_step", "candidates_tried"):
        assert plain[key] == default[key], key
    # the default is exactly --robust 16
    assert as_json(*REACH, "--robust", "16")["robustness"] == r


def test_the_search_s_robustness_is_the_routine_s_own_called_alone(arm):
    from dep_arm.robustness import solution_robustness

    result = dep_arm.circle((0.3, 0.5), 0.6, arm=arm)
    alone = solution_robustness(arm, result.task, result.params, result.C0, result.x0, q_start=result.q_start,
                                steps=result.rollout_steps)
    assert result.robustness == alone.to_json() and result.fragile is True
    assert dep_arm.circle((0.3, 0.5), 0.6, arm=arm, robust=None).robustness is None
    assert dep_arm.reach((0.6, 0.3), (-0.5, 0.5), arm=arm, robust=False).fragile is None


def test_a_fragile_answer_is_labelled_with_the_command_that_finds_a_robust_one():
    out = as_json(*FRAGILE)
    assert out["found"] and out["fragile"] is True and out["robustness"]["k"] < out["robustness"]["K"] == 16
    command = out["robust_command"]
    assert command == "dep-arm circle --start 0.3,0.5 --radius 0.6 --no-record --objective robust"
    text = run(*FRAGILE).stdout
    assert re.search(rf"robustness: FRAGILE: only {out['robustness']['k']} of 16 perturbed re-runs \(x0 moved by a "
                     r"relative 1e-09, libm's tanh\) succeed", text), text
    assert command in text
    # the command it gives runs, and its answer is not fragile
    robust = as_json(*shlex.split(command)[1:])
    assert robust["found"] and robust["fragile"] is False and robust["robustness"]["k"] == 16
    assert robust["search_steps"] > out["search_steps"]


def test_a_found_reach_says_its_distance_against_eps_in_metres_and_whether_the_hit_is_transient():
    from dep_arm.recording.focus import TRANSIENT_RAD_PER_STEP

    out, text = as_json(*REACH), run(*REACH).stdout
    distance = float(np.linalg.norm(np.subtract(out["ee_at_hit"], out["target"])))
    said = re.search(r"distance to the target at the hit: (\S+) m < ε = 0\.01 m, end effector at \[.*\] m; "
                     r"transient: (yes|no)", text)
    assert said, text
    assert float(said[1]) == pytest.approx(distance, rel=1e-3)
    q = out["joint_angles_at_hit"]
    assert isinstance(out["transient"], bool) and said[2] == ("yes" if out["transient"] else "no")
    speed = re.search(r"swing (\S+) rad/step|move (\S+) rad/step", text)
    assert (float(speed[1] or speed[2]) > TRANSIENT_RAD_PER_STEP) is out["transient"] and len(q) == 2
    assert "all 16 perturbed re-runs (x0 moved by a relative 1e-09, libm's tanh) also succeed; their DEP path " \
           "never leaves the 1e-3 band" in text


def test_the_circle_says_its_mean_squared_radius_error_against_eps_not_coordinates():
    out, text = as_json(*FRAGILE), run(*FRAGILE).stdout
    said = re.search(r"mean squared radius error over the rotation ending at the hit: (\S+) m² < ε = 0\.01 m² "
                     r"\(radius 0\.6 m\)", text)
    assert said, text
    assert float(said[1]) == pytest.approx(out["mse_at_hit"], rel=1e-3) and out["mse_at_hit"] < 0.01
    assert "end effector" not in text


def test_a_search_that_finds_nothing_gives_its_best_error_against_eps_and_what_to_try():
    args = [*REACH, "--steps", "40", "--tolerance", "1e-4"]
    out, result = as_json(*args), run(*args)
    assert result.exit_code == 1 and not out["found"] and "robustness" not in out
    text = result.stdout
    said = re.search(r"best: candidate (\d+), smallest distance (\S+) m vs ε = 0\.0001 m", text)
    assert said, text
    assert int(said[1]) == out["best_candidate"] and float(said[2]) == pytest.approx(out["best_error"], rel=1e-3)
    tried = re.search(r"to try: --tolerance (\S+) \(the best came within \S+ m\), --steps 80 \(now 40\), "
                      r"or a finer --grid-size 10 \(now 8: 10,000 candidates\)", text)
    assert tried, text
    # the tolerance its best would meet: the best error rounded up to two significant digits
    best, suggested = out["best_error"], float(tried[1])
    assert best <= suggested < best + 10 ** (math.floor(math.log10(best)) - 1)


def test_json_timings_split_the_whole_command_into_its_phases(tmp_path):
    out = as_json(*REACH[:-1], "--record", tmp_path / "r.rrd")
    timings = out["timings"]
    assert list(timings)[:4] == ["setup", "kernels", "search", "robustness"] and "recording" in timings
    phases = sum(seconds for name, seconds in timings.items() if name != "total")
    assert all(seconds >= 0 for seconds in timings.values())
    assert phases <= timings["total"] + 1e-6 and timings["search"] <= out["elapsed_s"] + 1e-6 <= timings["total"]
    text = run(*REACH).stdout.splitlines()[0]
    total = re.search(r"\((\S+) s: setup \S+ s, .*search \S+ s", text)
    assert total, text


def test_the_fragile_label_reaches_the_recording_s_headline(tmp_path):
    pytest.importorskip("rerun")
    from dep_arm.recording.focus import focus_of, headline


    def document(path, entity):  # the text a rerun TextDocument holds, as the viewer reads it
        from rerun.chunk import RrdReader

        (chunk,) = list(RrdReader(path).stream().filter(content=entity, components="TextDocument:text"))
        return str(chunk.to_record_batch().column("TextDocument:text")[0][0])

    result = dep_arm.circle((0.3, 0.5), 0.6, record=tmp_path / "c.rrd")
    text = document(tmp_path / "c.rrd", "/headline")  # read back from the file
    assert text.startswith(headline(result, focus_of(result)))  # then the fan's note and the plots' colour key
    assert "**FRAGILE**" in text and "`--objective robust`" in text and "1/16 perturbed rollouts" in text
    reach = dep_arm.reach((0.6, 0.3), (-0.5, 0.5), record=tmp_path / "r.rrd")
    robust_text = document(tmp_path / "r.rrd", "/headline")
    assert "FRAGILE" not in robust_text and "16/16 perturbed rollouts" in robust_text and reach.fragile is False


def test_coverage_says_eps_and_resolution_and_declares_no_sampler_defaults_of_its_own(tmp_path):
    import typer.main

    args = ["coverage", "--start", "0.6,0.3", "--resolution", "0.1", "--steps", "50", "--no-record",
            "--out", tmp_path / "o"]
    result = run(*args)
    assert result.exit_code == 0, result.output
    assert re.search(r"a cell counts when the end effector comes within ε = 0\.05 m of its centre; cells of 0\.1 m; "
                     r"4,096 candidates × 50 steps\) \(\S+ s(: [^;]*)?; the mapping itself \S+ s once its kernel was "
                     r"loaded\)", result.stdout), result.stdout
    out = as_json(*args)
    assert out["grid"]["values_per_entry"] == 8 and {"map", "files", "total"} <= set(out["timings"])
    command = typer.main.get_command(app).commands["coverage"]
    defaults = {p.name: p.default for p in command.params}
    assert defaults["grid_size"] is None and defaults["seed"] is None  # the library's defaults, as reach's


def test_phases_keep_the_seconds_of_each_phase_and_the_total():
    phases = Phases(live=False)
    with phases:
        phases.phase("search")
        phases.phase("recording")
        phases.phase("search")  # a phase run again adds to its time
    timings = phases.timings
    assert list(timings) == ["setup", "search", "recording", "total"]
    assert sum(v for k, v in timings.items() if k != "total") <= timings["total"]
    assert re.fullmatch(r"\d+\.\d\d s(: .*)?", phases.split())


def test_a_claim_the_reference_rejects_does_not_lend_its_robustness_to_the_answer(arm, monkeypatch):
    import dep_arm.search.search as search_module
    from dep_arm.robustness import solution_robustness
    from dep_arm.tasks import ReachTask

    real, calls = search_module.simulate, []

    def rejecting_the_first_claim(arm, task, params, C0, x0, q_start, steps):
        calls.append(steps)  # the first claim is verified one step short: the reference misses it
        return real(arm, task, params, C0, x0, q_start, steps - 1 if len(calls) == 1 else steps)

    monkeypatch.setattr(search_module, "simulate", rejecting_the_first_claim)
    result = search_module.search(arm, ReachTask(target=(-0.5, 0.5)), (0.6, 0.3), robust={"K": 4})
    assert len(calls) >= 2 and result.found and result.search_steps > 967  # 967: the rejected claim
    alone = solution_robustness(arm, result.task, result.params, result.C0, result.x0, q_start=result.q_start,
                                steps=result.rollout_steps, K=4)
    assert result.robustness == alone.to_json()


def test_a_live_line_names_each_phase_and_the_search_s_bar_counts_candidates():
    import io

    from rich.console import Console

    screen = io.StringIO()
    with Phases(live=True, console=Console(file=screen, force_terminal=True, width=120)) as phases:
        phases.phase("kernels")
        phases.phase("search", total=4096)
        phases.advance(967, 4096)
        phases.notice("compiling ...")
        phases.phase("recording")
    drawn = re.sub(r"\x1b\[[0-9;?]*[a-zA-Z]", "", screen.getvalue())
    for text in ("loading the arm, checking the inputs", "loading (or compiling) the search kernels",
                 "searching C0", "967/4,096", "writing the recording", "compiling ..."):
        assert text in drawn, text
    assert list(phases.timings) == ["setup", "kernels", "search", "recording", "total"]


def test_the_search_announces_its_phases_in_order_so_no_bar_waits_on_the_kernels(arm, tmp_path):
    from dep_arm.runs import run_search
    from dep_arm.tasks import ReachTask

    names, progress = [], []
    run_search(arm, ReachTask(target=(-0.5, 0.5)), (0.6, 0.3), record=tmp_path / "r.rrd", robust={"K": 4},
               phase=names.append, progress=lambda done, total: progress.append((len(names), done, total)))
    assert names == ["kernels", "search", "robustness", "recording"]
    assert progress and all(at == 2 for at, _, _ in progress)  # the bar moves only in the "search" phase
    assert progress[-1][1:] == (967, 4096)
