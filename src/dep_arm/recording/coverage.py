"""A coverage map as a rerun recording: the arm at its start pose and the map's cells."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from dep_arm.coverage.map import CoverageMap
from dep_arm.recording.files import write_recording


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
        rec.log("world/start", rr.Points3D([cov.start], colors=[(255, 255, 255)], radii=0.02, labels=["start"]),
                static=True)
        rec.log("description", rr.TextDocument(
            f"# Reach-space coverage\n\n{100 * cov.fraction:.2f} % of {int(cov.reachable.sum())} reachable "
            f"cells ({cov.resolution} m, ε = {cov.tolerance} m) reached from start {cov.start.tolist()} "
            f"by {len(cov.grid)} C0 candidates in {cov.steps} steps. Colour: fewest DEP steps to reach "
            f"(log scale, viridis); red: never reached. Hover a cell for its candidates.",
            media_type="text/markdown"), static=True)

    blueprint = rrb.Blueprint(rrb.Horizontal(rrb.Spatial3DView(origin="world", name="coverage"),
                                             rrb.TextDocumentView(origin="description"), column_shares=[3, 1]))
    return write_recording(Path(path), blueprint, log)
