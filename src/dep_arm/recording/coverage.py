"""A coverage map as a rerun recording: the arm at its start pose and the map's cells."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from dep_arm.coverage.map import CoverageMap
from dep_arm.recording.files import write_recording
from dep_arm.recording.readable import scale_geometry
from dep_arm.recording.style import _SCALE, _SCALE_TEXT


def record_coverage(cov: CoverageMap, urdf: str, path: Path | str, joint_names=(), q_start=None) -> Path:
    """Covered cells coloured by the fewest steps to reach them; uncovered ones in red; the arm at
    its start pose ``q_start`` (joints ``joint_names``, the arm's actuated joints in order) [rad]."""
    import matplotlib

    import rerun as rr
    import rerun.blueprint as rrb

    index = np.argwhere(cov.reachable)
    centres = np.array([cov.centre(i, j) for i, j in index])
    steps = cov.fastest_step[cov.reachable].astype(float)
    covered = steps > 0
    shade = np.log1p(np.where(covered, steps, 1.0)) / np.log1p(max(2.0, steps.max()))
    colours = (matplotlib.colormaps["viridis"](shade)[:, :3] * 255).astype(np.uint8)
    colours[~covered] = (214, 39, 40)
    labels = [f"first C0 #{c}, step {s}; fastest C0 #{fc}, step {fs}" if s > 0 else "not reached"
              for c, s, fc, fs in zip(cov.first_candidate[cov.reachable], cov.first_step[cov.reachable],
                                      cov.fastest_candidate[cov.reachable], steps.astype(int))]

    # The colour key: swatches at powers of ten of steps, beside the map, and "not reached".
    top = max(2.0, steps.max()) if len(steps) else 2.0
    key_steps = [s for s in (1, 10, 100, 1000, 10_000, 100_000) if s <= top]
    key_shade = np.log1p(np.array(key_steps, dtype=float)) / np.log1p(top)
    key_colours = np.vstack([(matplotlib.colormaps["viridis"](key_shade)[:, :3] * 255).astype(np.uint8),
                             [(214, 39, 40)]])
    key_labels = [f"{s:,} step{'s' if s > 1 else ''}" for s in key_steps] + ["not reached"]
    low = centres.min(axis=0) if len(centres) else np.zeros(3)
    high = centres.max(axis=0) if len(centres) else np.ones(3)
    gap = max(float(np.max(high - low)[()]) / 12, 3 * cov.resolution)
    key_at = np.array([[high[0] + gap, high[1] - i * gap, low[2]] for i in range(len(key_labels))])

    def log(rec):
        tree = rr.urdf.UrdfTree.from_file_path(urdf, "world", static_transform_entity_path="world/tf/urdf_static")
        tree.log_urdf_to_recording(rec)
        rec.log("world/tf/root", rr.Transform3D(parent_frame="tf#/world", child_frame=tree.root_link().name),
                static=True)
        # Without its joint transforms rerun draws the arm at the zero pose, not where the map starts.
        for name, angle in zip(joint_names, [] if q_start is None else q_start):
            rec.log(f"world/tf/{name}", tree.get_joint_by_name(name).compute_transform(float(angle), clamp=False),
                    static=True)
        rec.log("world/coverage", rr.Points3D(centres, colors=colours, radii=cov.resolution * 0.4, labels=labels,
                                              show_labels=False), static=True)
        # The swatches in their colours; their labels beside them in light grey (a label takes its
        # point's colour, and viridis' dark end is unreadable on the dark background).
        rec.log("world/key", rr.Points3D(key_at, colors=key_colours, radii=gap * 0.3), static=True)
        rec.log("world/key/labels", rr.Points3D(key_at + [gap * 0.45, 0.0, 0.0], colors=[_SCALE_TEXT],
                                                radii=gap * 0.02, labels=key_labels, show_labels=True), static=True)
        # Metre ticks: rerun's 3D view draws none.
        scale = scale_geometry(low, high)
        z = float(low[2]) - 0.01
        rec.log("world/scale/grid", rr.LineStrips3D([np.column_stack([seg, np.full(2, z)]) for seg in scale["lines"]],
                                                    colors=[_SCALE], radii=rr.components.Radius.ui_points(0.5)),
                static=True)
        rec.log("world/scale/ticks", rr.Points3D(np.column_stack([scale["labels"], np.full(len(scale["labels"]), z)]),
                                                 colors=[_SCALE_TEXT], radii=rr.components.Radius.ui_points(0.5),
                                                 labels=scale["texts"], show_labels=True), static=True)
        rec.log("world/start", rr.Points3D([cov.start], colors=[(255, 255, 255)], radii=0.02, labels=["start"]),
                static=True)
        rec.log("description", rr.TextDocument(
            f"**Reach-space coverage: {100 * cov.fraction:.2f} %** of {int(cov.reachable.sum())} reachable "
            f"cells ({cov.resolution} m, ε = {cov.tolerance} m) reached from start {cov.start.tolist()} "
            f"by {len(cov.grid)} C0 candidates in {cov.steps} steps.\n\n"
            f"Colour: fewest DEP steps for some C0 to reach the cell (log scale, viridis; key beside the map); "
            f"red: never reached. The arm is drawn at its start pose. Hover a cell for its first and fastest "
            f"candidates.", media_type="text/markdown"), static=True)

    centre = (low + high) / 2
    extent = float(np.max(high - low)) * 1.35 + 0.3  # the key on the right, the ticks left and below
    eye = rrb.EyeControls3D(position=(float(centre[0] + 1.5 * gap), float(centre[1]), float(centre[2] + extent)),
                            look_target=(float(centre[0] + 1.5 * gap), float(centre[1]), float(centre[2])),
                            eye_up=(0.0, 1.0, 0.0))
    blueprint = rrb.Blueprint(
        rrb.Horizontal(rrb.Spatial3DView(origin="world", name="coverage, top-down (x right, y up): fewest steps "
                                         "to reach each cell", eye_controls=eye,
                                         line_grid=rrb.LineGrid3D(visible=False)),
                       rrb.TextDocumentView(origin="description", name="result"), column_shares=[3, 1]),
        # Everything is static: no timeline to show (an empty log_time otherwise).
        rrb.TimePanel(state="hidden"),
        rrb.BlueprintPanel(state="hidden"),
        rrb.SelectionPanel(state="hidden"),
    )
    return write_recording(Path(path), blueprint, log)
