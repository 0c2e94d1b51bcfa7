"""``dep-arm sweep SPEC --out DIR``, ``dep-arm sweep status DIR`` and ``dep-arm atlas``.

Each parses, calls one library function (:func:`dep_arm.sweep.runner.run_sweep`) and prints. Exit
codes: 0 every task done, 1 some tasks failed (each named), 2 a bad spec or folder, 74 a part or
the manifest could not be written, 130/143 interrupted (the tasks done stay; re-running resumes).
Ray, pyarrow and numba are imported inside the commands, never by ``dep-arm --help``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from dep_arm_cli.common import Json
from dep_arm_cli.guard import fail, strict_json

EXIT_SOME_FAILED = 1

Address = Annotated[Optional[str], typer.Option(help="Join a Ray cluster: auto (the one `ray start` began on this "
                                                     "machine) or HOST:PORT of its head (default: a local Ray "
                                                     "inside this command). A head that does not answer within "
                                                     "10 s is an error.",
                                                show_default=False)]
Workers = Annotated[Optional[int], typer.Option(help="CPUs of the local Ray (default: all this process may use, and "
                                                     "at most those); with --address, the most CPUs the sweep's "
                                                     "tasks take.", min=1, show_default=False)]
Threads = Annotated[int, typer.Option(help="numba threads per task (Ray reserves as many CPUs for it).", min=1)]
Retries = Annotated[int, typer.Option(help="Re-runs of a task that raised an unexpected error.", min=0)]


def _notice(line: str) -> None:
    typer.echo(line, err=True)


def _summary(out: Path, manifest: dict | None) -> dict | None:
    from dep_arm.sweep.summary import summarise

    return None if manifest is None else summarise(out, manifest)


def _report(outcome, out: Path, as_json: bool, extra: dict | None = None) -> None:
    from dep_arm.sweep.store import SweepStore
    from dep_arm.sweep.summary import summary_lines

    summary = _summary(out, SweepStore(out).read_manifest())  # what the parts on disk hold, as `status` says
    if as_json:
        typer.echo(strict_json({"total": outcome.total, "done": outcome.done, "failed": outcome.failed,
                                "pending": outcome.pending, "ran": outcome.ran, "wall_s": round(outcome.wall_s, 3),
                                "cpus": outcome.cpus, "parts": str(out / "parts"),
                                "failures": [{"task": k, "error": e} for k, e in outcome.failures],
                                "summary": summary, **(extra or {})}))
    else:
        typer.echo(f"sweep: {outcome.done}/{outcome.total} tasks done, {outcome.failed} failed "
                   f"({outcome.ran} run now in {outcome.wall_s:.1f} s on {outcome.cpus} CPUs); "
                   f"parts in {out / 'parts'}")
        for line in summary_lines(summary) if summary else ():
            typer.echo(line)
    if outcome.failed:
        raise fail(f"{outcome.failed} of {outcome.total} tasks failed (dep-arm sweep status {out} lists them; "
                   "re-running the same command retries them)", EXIT_SOME_FAILED)


def sweep(
    spec: Annotated[str, typer.Argument(help="The sweep's TOML spec, or `status` followed by a sweep folder.",
                                        metavar="SPEC|status")],
    folder: Annotated[Optional[Path], typer.Argument(help="With `status`: the sweep folder.", metavar="DIR",
                                                     show_default=False)] = None,
    out: Annotated[Optional[Path], typer.Option(help="The sweep folder: parts/ (one Parquet part per task) and "
                                                     "manifest.json; re-running resumes there.",
                                                show_default=False)] = None,
    address: Address = None,
    workers: Workers = None,
    threads: Threads = 1,
    retries: Retries = 2,
    as_json: Json = False,
) -> None:
    """Run a sweep (coverage maps, protocols or body runs crossed over parameters, arms, starts, seeds) on Ray, or
    with `status DIR` say how far one is."""
    if spec == "status":
        if folder is None or out is not None:
            raise fail("give the folder: dep-arm sweep status DIR")
        return status(folder, as_json)
    if folder is not None:
        raise fail(f"unexpected argument {str(folder)!r}: give dep-arm sweep SPEC --out DIR")
    if out is None:
        raise fail("give the sweep folder: dep-arm sweep SPEC --out DIR")
    from dep_arm.sweep.runner import run_sweep
    from dep_arm.sweep.spec import load_spec

    parsed = load_spec(spec)
    outcome = run_sweep(parsed, out, address=address, workers=workers, threads=threads, retries=retries,
                        notice=_notice)
    _report(outcome, out, as_json)


def status(folder: Path, as_json: bool) -> None:
    from dep_arm.sweep.store import folder_status

    from dep_arm.sweep.summary import first_line, summary_lines

    st = folder_status(folder)
    manifest, c, failed, damaged = st["manifest"], st["counts"], st["failed"], st["damaged"]
    kind = manifest["spec"]["kind"]
    summary = _summary(folder, manifest)  # the verified parts only (folder_status checked each)
    if as_json:
        typer.echo(strict_json({**c, "total": len(manifest["tasks"]), "kind": kind,
                                "damaged_parts": [{"task": k, "problem": p} for k, p in damaged],
                                "failed_tasks": [{"task": k, "error": e.get("error"), "attempts": e.get("attempts")}
                                                 for k, e in failed.items()], "summary": summary}))
        return
    typer.echo(f"{folder}: {kind} sweep of {len(manifest['tasks'])} tasks: {c['done']} done, "
               f"{c['failed']} failed, {c['pending']} pending")
    for key, problem in damaged:
        typer.echo(f"  damaged part {key} ({problem}): re-running the sweep recomputes it")
    for line in summary_lines({**summary, "failures": []}):
        typer.echo(line)
    for key, entry in failed.items():
        typer.echo(f"  failed {key} ({entry.get('attempts', 0)} attempts): {first_line(entry.get('error'))}")


def atlas(
    resolution: Annotated[float, typer.Option(help="Cell size of the start and target cells [m].", min=1e-4)] = 0.05,
    out: Annotated[Path, typer.Option(help="The atlas folder: the sweep's parts and manifest, atlas.csv, "
                                           "atlas.json and the figures.")] = Path("results/atlas"),
    steps: Annotated[Optional[int], typer.Option(help="Rollout length per candidate [DEP steps] (default 20,000).",
                                                 min=1, show_default=False)] = None,
    grid_size: Annotated[int, typer.Option("--grid-size", help="Values per C0 entry (paper: 8).", min=1)] = 8,
    keep: Annotated[int, typer.Option("--keep", help="Candidates kept per start, target and ε: the fewest-step "
                                                     "ones, for dep-arm reach --atlas.", min=0)] = 4,
    address: Address = None,
    workers: Workers = None,
    threads: Threads = 1,
    as_json: Json = False,
) -> None:
    """The reach-space atlas of the paper's arm: a coverage map (ε = 0.01 and 0.02 m) from every start cell."""
    from dep_arm.experiments.study import ensure_out, prepare_out
    from dep_arm.params import DEFAULT_STEPS
    from dep_arm.sweep import atlas as atlas_lib
    from dep_arm.sweep.runner import require_distributed, run_sweep

    require_distributed()
    steps = steps or DEFAULT_STEPS
    spec = atlas_lib.atlas_spec(resolution, steps, grid_size, keep)
    out = prepare_out(out)
    outcome = run_sweep(spec, out, address=address, workers=workers, threads=threads, notice=_notice)
    from dep_arm.sweep.store import SweepStore

    # Every run that built this atlas (a resumed one has several): when, how long, on how many CPUs.
    runs = [{k: r.get(k) for k in ("started", "wall_s", "cpus", "ran", "threads_per_task", "address")}
            for r in (SweepStore(out).read_manifest() or {}).get("runs", []) if r.get("ran")]
    extra = {"wall_s": round(outcome.wall_s, 1), "cpus": outcome.cpus, "tasks": outcome.total, "runs": runs}
    if outcome.done:
        from dep_arm._files import atomic_write

        ensure_out(out)
        text = atlas_lib.atlas_spec_toml(resolution, steps, grid_size, keep)
        atomic_write(out / "spec.toml", lambda tmp: tmp.write_text(text))
        summary = atlas_lib.summarise_atlas(out / "parts", resolution)
        extra["files"] = atlas_lib.write_atlas_files(summary, out, extra)
        extra["summary"] = summary.to_json()
        if not as_json:
            for tol in summary.tolerances:
                s = extra["summary"][f"eps_{tol}"]
                typer.echo(f"atlas ε = {tol} m: {100 * s['fraction_mean']:.2f} % of the reach space covered on "
                           f"average over {summary.n_starts} starts (min {100 * s['fraction_min']:.2f} %), "
                           f"{s['blind_spots']} blind spots of {s['target_cells']} cells")
            for f in extra["files"]:
                typer.echo(f"  wrote {f}")
    _report(outcome, out, as_json, extra)
