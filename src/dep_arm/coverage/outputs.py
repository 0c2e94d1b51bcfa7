"""Writing a coverage map's files (JSON, PNG, recording), each whole or not at all.

A fault while writing one (a full disk) costs neither the map nor the other files: each is written
under a hidden temporary name beside its target and renamed into place only when complete, and the
summary says which could not be written and why.
"""

from __future__ import annotations

from pathlib import Path

from dep_arm._files import atomic_write
from dep_arm.coverage.map import CoverageMap
from dep_arm.errors import OutputError
from dep_arm.strict_json import strict_json


def write_coverage_files(cov: CoverageMap, out: Path, arm, record: bool) -> tuple[dict, list[str]]:
    """coverage.png, coverage.rrd (with ``record``) and coverage.json in ``out``.

    Returns the summary (``cov.to_json()`` plus the paths written, null where a file could not be
    written) and the reasons for the files that could not be.
    """
    from dep_arm.coverage.figures import plot_coverage

    summary = cov.to_json()
    errors: list[str] = []
    try:
        summary["figure"] = str(atomic_write(out / "coverage.png", lambda tmp: plot_coverage(cov, tmp)))
    except OutputError as error:
        summary["figure"], summary["figure_error"] = None, str(error)
        errors.append(str(error))
    summary["recording"] = None
    if record:
        from dep_arm.recording.coverage import record_coverage

        try:
            q_start = arm.joint_range.centre + arm.joint_range.half_range * cov.x0  # the reach driver, eq 11
            summary["recording"] = str(record_coverage(cov, str(arm.urdf_path), out / "coverage.rrd",
                                                       arm.joint_names, q_start))
        except OutputError as error:
            summary["recording_error"] = str(error)
            errors.append(str(error))
    try:
        text = strict_json(summary)
        atomic_write(out / "coverage.json", lambda tmp: tmp.write_text(text))
        summary["json"] = str(out / "coverage.json")
    except OutputError as error:
        summary["json"], summary["json_error"] = None, str(error)
        errors.append(str(error))
    return summary, errors
