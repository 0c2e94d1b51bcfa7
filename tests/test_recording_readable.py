"""Recordings that read at a glance: y ranges the viewer labels, no legend over the data, C and Ĉ
in view, the body recording around its push, the --robust fan in two colours with its key and note,
the top-down view holding the path and its metre scale, labels off the arm, a readable colour key.

Layouts are inspected as the blueprint objects the recordings are written with; the data are read
back from the files.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

rr = pytest.importorskip("rerun")
import rerun.blueprint as rrb  # noqa: E402
from rerun.chunk import RrdReader  # noqa: E402

from dep_arm.recording.blueprint import _FOV_Y, build_blueprint, shown_points  # noqa: E402
from dep_arm.recording.body_layout import body_blueprint, body_headline, push_window  # noqa: E402
from dep_arm.recording.readable import MAX_TICKS, labelled_ticks, readable_range, scale_geometry  # noqa: E402
from dep_arm.recording.search import FAN_HIDDEN_M, label_offset, record_search  # noqa: E402
from dep_arm.recording.style import _FAN_FAIL, _FAN_OK, _SCALE_TEXT  # noqa: E402
from test_recording import JOINTS, REPO_URDF, document, make_result  # noqa: E402
from test_recording_body import make_body_result  # noqa: E402


@pytest.fixture
def urdf():
    return REPO_URDF


# --- y ranges ---------------------------------------------------------------------------------


@pytest.mark.parametrize("low, high", [(-45, 45), (-33, 33), (0, 0.0123), (-4.5, 18), (-0.3, 0.3), (0, 1),
                                       (1e-9, 3e-9), (5, 5), (0.0011, 0.0014), (-2.4e3, 7.9e4)])
def test_a_readable_range_holds_the_data_and_at_least_two_labelled_ticks_at_most_max_ticks_apart(low, high):
    lo, hi = readable_range([low, high])
    assert lo < low <= high < hi
    ticks = labelled_ticks(lo, hi)
    assert len(ticks) >= 2
    step = ticks[1] - ticks[0]
    assert (hi - lo) / step <= MAX_TICKS + 1e-9  # each labelled tick ≥ 1/MAX_TICKS of the plot apart


def test_the_body_torque_range_that_read_only_0_now_labels_its_tens():
    """Servo torques of ±30 N m (the README's run): ticks every 10 N m, not a lone 0."""
    lo, hi = readable_range([-30.0, 30.0])
    assert labelled_ticks(lo, hi) == pytest.approx([-30, -20, -10, 0, 10, 20, 30])
    lo, hi = readable_range([0.0, 0.0123])  # a near-ε plot in metres: 0 and 1 cm
    assert labelled_ticks(lo, hi) == pytest.approx([0.0, 0.01])


# --- blueprint walking --------------------------------------------------------------------------


def views(node, in_tabs: bool = False):
    """(view, inside a Tabs container) for every view of a blueprint or container."""
    if isinstance(node, rrb.Blueprint):
        yield from views(node.root_container, False)
        return
    contents = getattr(node, "contents", None)
    if isinstance(node, rrb.Container) or (isinstance(contents, list) and hasattr(node, "kind")):
        tabs = in_tabs or str(node.kind).lower().endswith("tabs")
        for child in node.contents:
            yield from views(child, tabs)
    else:
        yield node, in_tabs


def time_series(blueprint):
    return [(v, tabs) for v, tabs in views(blueprint) if v.class_identifier == "TimeSeries"]


def y_range(view) -> tuple[float, float]:
    (low, high), = view.properties["ScalarAxis"].range.as_arrow_array().to_pylist()
    return low, high


def assert_plots_read(blueprint, data_by_origin: dict):
    plots = time_series(blueprint)
    assert plots
    for view, _ in plots:
        assert view.properties["PlotLegend"].visible.as_arrow_array().to_pylist() == [False], view.name
        low, high = y_range(view)
        assert len(labelled_ticks(low, high)) >= 2, (view.name, low, high)
        for origin, values in data_by_origin.items():
            if str(view.origin) == origin:
                finite = np.asarray(values)[np.isfinite(values)]
                assert low <= finite.min() and finite.max() <= high, (view.name, low, high)


def test_no_search_plot_has_a_legend_every_one_labels_its_ticks_and_C_and_C_hat_are_never_in_a_tab(urdf):
    result = make_result(urdf)
    blueprint = build_blueprint(result, JOINTS)
    r = result.rollout
    assert_plots_read(blueprint, {"/dep/C": r.C, "/dep/C_hat": r.C_hat})
    origins = {str(v.origin): tabs for v, tabs in time_series(blueprint)}
    assert origins["/dep/C"] is False and origins["/dep/C_hat"] is False and origins["/joints"] is False
    # The titles name the colours the legend would have.
    names = {str(v.origin): v.name for v, _ in time_series(blueprint)}
    assert "00 blue" in str(names["/dep/C"]) and "joint1 blue" in str(names["/joints"])


def top_down_sees(view) -> tuple[np.ndarray, np.ndarray]:
    """(low, high) x, y [m] that a top-down view's camera holds at z = 0 in a panel 1.2 × as wide as high."""
    eye = view.properties["EyeControls3D"]
    position = np.array(eye.position.as_arrow_array().to_pylist()[0])
    half = position[2] * math.tan(_FOV_Y / 2)
    return position[:2] - [1.2 * half, half], position[:2] + [1.2 * half, half]


def test_the_top_down_view_holds_the_whole_path_and_its_metre_scale(urdf):
    result = make_result(urdf)
    blueprint = build_blueprint(result, JOINTS)
    (top,) = [v for v, _ in views(blueprint) if str(v.name).startswith("path")]
    low, high = top_down_sees(top)
    points = shown_points(result)
    scale = scale_geometry(points.min(axis=0), points.max(axis=0))
    for xy in [*points[:, :2], *scale["labels"]]:
        assert np.all(low <= xy) and np.all(xy <= high), xy


def test_a_metre_grid_with_labelled_ticks_is_drawn_under_the_path_and_dep_space(urdf, tmp_path):
    result = make_result(urdf)
    out = record_search(result, tmp_path / "r.rrd", JOINTS)
    for entity, unit in (("/world/scale/ticks", " m"), ("/dep/scale/ticks", "")):
        (chunk,) = list(RrdReader(out).stream().filter(content=entity, components="Points3D:labels"))
        labels = chunk.to_record_batch().column("Points3D:labels").to_pylist()[0]
        assert len(labels) >= 6 and any(label.endswith(" m") for label in labels) == bool(unit), labels
    (chunk,) = list(RrdReader(out).stream().filter(content="/dep/scale/ticks", components="Points3D:labels"))
    assert chunk.to_record_batch().column("Points3D:labels").to_pylist()[0][:5] == ["-1.0", "-0.5", "0.0", "0.5",
                                                                                     "1.0"]


def test_the_target_label_sits_outwards_of_the_target_away_from_the_arm(urdf, tmp_path):
    result = make_result(urdf)
    out = record_search(result, tmp_path / "r.rrd", JOINTS)
    (chunk,) = list(RrdReader(out).stream().filter(content="/world/target/label", components="Points3D:positions"))
    at = np.array(chunk.to_record_batch().column("Points3D:positions").to_pylist()[0][0])
    target = result.target
    np.testing.assert_allclose(at - target, label_offset(target), atol=1e-6)
    outward = target[:2] / np.linalg.norm(target[:2])
    assert (at[:2] - target[:2]) @ outward > 0.15 and at[1] - target[1] > 0.05  # away from the base, above
    # The target itself carries no label any more (its label covered the arm's tip at the hit).
    assert not list(RrdReader(out).stream().filter(content="/world/target", components="Points3D:labels"))


# --- the robust fan -------------------------------------------------------------------------------


def fan_of(result, K: int, spread: float):
    """K perturbed copies of the shown rollout, rollout j moved by j·spread along x [m]."""
    steps = np.arange(0, result.hit_step + 1, dtype=np.int64)
    ee = np.stack([result.rollout.ee[steps] + [j * spread, 0.0, 0.0] for j in range(K)])
    x = np.stack([result.rollout.x[steps]] * K)
    return x, ee, steps


def colours_of(path, entity: str, component: str):
    (chunk,) = [c for c in RrdReader(path).stream().filter(content=entity, components=component)]
    return chunk.to_record_batch().column(component).to_pylist()[0]


def test_the_fan_draws_succeeding_and_failing_rollouts_in_two_colours_with_a_key_and_a_note(urdf, tmp_path):
    import dataclasses

    result = make_result(urdf)
    hits = [result.hit_step, None, result.hit_step + 3, None]
    result = dataclasses.replace(result, robustness={"k": 2, "K": 4, "hit_steps": hits, "divergence_step": 5,
                                                     "perturbation": {"names": ["x0"], "delta": 1e-3, "sigma": None,
                                                                      "seed": 0}})
    out = record_search(result, tmp_path / "r.rrd", JOINTS, fan=fan_of(result, 4, 0.02))
    packed = [int.from_bytes(bytes([*c, 255]), "big") for c in (_FAN_OK, _FAN_FAIL)]
    for j, hit in enumerate(hits):
        (colour,) = colours_of(out, f"/world/robust/{j}", "LineStrips3D:colors")
        assert colour == packed[0 if hit is not None else 1], j
    key = colours_of(out, "/world/robust/key", "Points3D:labels")
    assert key == ["perturbed: succeeds (2)", "perturbed: fails (2)"]
    headline = document(out, "/headline")
    assert "2 of 4 succeed (cyan), 2 fail (red)" in headline and "cannot be seen" not in headline
    blueprint = build_blueprint(result, JOINTS, fan=fan_of(result, 4, 0.02))
    assert any("cyan succeed, red fail" in str(v.name) for v, _ in views(blueprint))


def test_a_fan_on_the_nominal_path_is_said_to_be_hidden_under_it(urdf, tmp_path):
    import dataclasses

    result = make_result(urdf)
    result = dataclasses.replace(result, robustness={"k": 3, "K": 3, "hit_steps": [result.hit_step] * 3,
                                                     "divergence_step": None,
                                                     "perturbation": {"names": ["x0", "tanh"], "delta": 1e-6,
                                                                      "sigma": None, "seed": 0}})
    out = record_search(result, tmp_path / "r.rrd", JOINTS, fan=fan_of(result, 3, FAN_HIDDEN_M / 10))
    headline = document(out, "/headline")
    assert "3 of 3 succeed" in headline and "cannot be seen" in headline and "--sigma" in headline
    events = [str(t) for c in RrdReader(out).stream().filter(content="/events", components="TextLog:text")
              for row in c.to_record_batch().column("TextLog:text").to_pylist() for t in row]
    assert any("cannot be seen" in e for e in events)


# --- the body recording -------------------------------------------------------------------------


def test_the_body_recording_opens_looping_around_its_first_push_and_says_so(arm):
    result = make_body_result(arm)
    blueprint = body_blueprint(result)
    panel = blueprint.time_panel
    assert panel.loop_mode == "selection" and panel.play_state == "playing" and panel.timeline == "time"
    selection = panel.time_selection
    low, high = push_window(result)
    assert (int(selection.min), int(selection.max)) == (round(low * 1e9), round(high * 1e9))  # [ns]
    assert low < result.pushes[0].push.time < high
    assert f"t = {result.pushes[0].push.time:g} s" in body_headline(result).split("\n\n")[1]


def test_every_body_plot_labels_its_ticks_has_no_legend_and_shows_C_and_C_hat(arm):
    result = make_body_result(arm)
    tr = result.trajectory
    blueprint = body_blueprint(result)
    assert_plots_read(blueprint, {"/energy": np.concatenate([tr.kinetic, tr.potential]), "/dep/C": tr.C,
                                  "/dep/C_hat": tr.C_hat, "/joints": tr.q})
    origins = {str(v.origin): tabs for v, tabs in time_series(blueprint)}
    assert set(origins) >= {"/joints", "/torque", "/energy", "/dep", "/dep/C", "/dep/C_hat"}
    assert not any(origins.values())  # no plot hidden in a tab


def test_the_coverage_key_labels_are_light_grey_beside_their_swatches(tmp_path):
    from dep_arm.coverage import coverage_map
    from dep_arm.kinematics import Arm, default_urdf_path
    from dep_arm.recording.coverage import record_coverage
    from dep_arm.search.grid import Grid

    arm = Arm.from_urdf(default_urdf_path())
    cov = coverage_map(arm, [0.6, 0.3], resolution=0.2, tolerance=0.1, steps=40, grid=Grid(2, size=2))
    out = record_coverage(cov, str(arm.urdf_path), tmp_path / "coverage.rrd", arm.joint_names)
    labels = colours_of(out, "/world/key/labels", "Points3D:labels")
    assert labels[0] == "1 step" and labels[-1] == "not reached"
    assert colours_of(out, "/world/key/labels", "Points3D:colors") == [int.from_bytes(bytes([*_SCALE_TEXT, 255]),
                                                                                      "big")]
    assert any(t.endswith(" m") for t in colours_of(out, "/world/scale/ticks", "Points3D:labels"))
