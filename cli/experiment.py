"""``dep-arm experiment …``: the paper's experiments, one thin command each.

Each command parses, calls one library function, prints (``--json``: one object on stdout;
progress: one line per trial on stderr). Exit codes: 0 when every trial succeeded, 1 when
some did not, 2 on bad input (a one-line message, no traceback), and the other codes of
:mod:`dep_arm_cli.guard`.
"""

from __future__ import annotations

import functools
from pathlib import Path
from typing import Annotated, Optional

import typer

from dep_arm.paper import TOLERANCE
from dep_arm_cli.common import (Bias, Engine, GridSize, Json, Kappa, Rho, Steps, Tau, dep_params, finite, given,
                                parse_floats)
from dep_arm_cli.guard import GuardedGroup

# GuardedGroup: one-line errors and exit codes also when this group is invoked on its own (tests).
experiment_app = typer.Typer(
    name="experiment",
    cls=GuardedGroup,
    help="Reproduce the paper's experiments: tables (CSV, JSON), figures (PNG) and one recording per trial.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)

EXIT_SOME_FAILED = 1

Seed = Annotated[int, typer.Option(help="Seed of the random starts, targets and radii (a whole number ≥ 0).")]
Out = Annotated[Path, typer.Option("--out", help="Folder for the tables, figures and recordings.")]
NoRecord = Annotated[bool, typer.Option("--no-record", help="Write no recordings.")]
NoRobust = Annotated[bool, typer.Option("--no-robust",
                                        help="Skip the robustness of each solution (16 perturbed rollouts: x0 by "
                                             "1e-9, libm tanh) and, with all, the chaos figures.")]
NoRecordDep = Annotated[bool, typer.Option("--no-record",
                                           help="Accepted for symmetry: DEP-only experiments write no recordings.")]
Starts = Annotated[Optional[int], typer.Option(help="Random start positions (default: the paper's count).", min=1,
                                               show_default=False)]
Targets = Annotated[Optional[int], typer.Option(help="Random targets (default: the paper's count).", min=1,
                                                show_default=False)]
MinMotion = Annotated[Optional[float], typer.Option(
    "--min-motion", help="Motion floor F [DEP units/step] of the moving-DEP reading: every trial is also searched "
                         "with steps where DEP moved by less than F counted as degenerate (default 1e-6, the finest a "
                         "20-bit joint encoder resolves in DEP units; 0 leaves the reading out). The paper's "
                         "arithmetic (F = 0) is always searched.", callback=finite("min-motion", positive=False),
    show_default=False)]


def _finish(study, as_json: bool) -> None:
    if as_json:
        from dep_arm.strict_json import strict_json

        typer.echo(strict_json(study.to_json()))
    else:
        word = getattr(study, "success_word", "succeeded")
        typer.echo(f"{study.experiment}: {study.successes}/{study.total} {word} ({study.elapsed_s:.1f} s)")
        for line in _summary_lines(study):
            typer.echo(f"  {line}")
        shown = [f for f in study.files if not f.endswith(".rrd")]
        recordings = len(study.files) - len(shown)
        for f in shown:
            typer.echo(f"  wrote {f}")
        if recordings:
            typer.echo(f"  wrote {recordings} recordings (open one: dep-arm view FILE.rrd)")
    if not study.all_found:
        raise typer.Exit(EXIT_SOME_FAILED)


def _summary_lines(study) -> list[str]:
    from dep_arm.experiments.study import SearchStudy, summary

    if getattr(study, "experiment", "") == "all":
        return [f"{s.experiment}: {s.successes}/{s.total}" for s in study.studies]
    if hasattr(study, "summary_lines"):
        return study.summary_lines()
    lines = []
    if isinstance(study, SearchStudy):
        s = summary(study.trials)
        if s["median_search_steps"] is not None:
            lines.append(f"search steps: median {s['median_search_steps']:.0f}, quartiles {s['q1_search_steps']:.0f}–"
                         f"{s['q3_search_steps']:.0f}, max {s['max_search_steps']:.0f}")
    if hasattr(study, "summary_rows"):
        for row in study.summary_rows():
            key = ", ".join(f"{k} {row[k]:g}" for k in ("tolerance", "kappa", "tau") if k in row)
            median = "–" if row["median_search_steps"] is None else f"{row['median_search_steps']:.0f}"
            lines.append(f"{key}: {row['successes']}/{row['trials']}, median search steps {median}")
    return lines


def _grid(grid_size: int):
    from dep_arm.search.grid import Grid

    return Grid(_arm().n_joints, size=grid_size)


@functools.lru_cache(maxsize=1)
def _arm():
    from dep_arm.experiments.reach import default_arm

    return default_arm()


def _reduced(value: Optional[int], default: int) -> int:
    return default if value is None else value


@experiment_app.command()
def reach(seed: Seed = 0, out: Out = Path("results"), no_record: NoRecord = False, as_json: Json = False,
          starts: Starts = None, targets: Targets = None,
          tolerance: Annotated[float, typer.Option(help="ε [m].")] = TOLERANCE,
          steps: Steps = None, grid_size: GridSize = 8, tau: Tau = None, kappa: Kappa = None,
          engine: Engine = "simd", no_robust: NoRobust = False) -> None:
    """Reach: 10 random starts × 10 random targets, ε = 0.01 m (paper Fig. 5: 100/100)."""
    from dep_arm.experiments.reach import run_reach
    from dep_arm.experiments.study import to_stderr

    _finish(run_reach(_arm(), seed=seed, n_starts=_reduced(starts, 10), n_targets=_reduced(targets, 10),
                      tolerance=tolerance, params=dep_params(tau, kappa), **given(steps=steps), grid=_grid(grid_size),
                      engine=engine, out=out, record=not no_record, robust=not no_robust, progress=to_stderr), as_json)


@experiment_app.command()
def circle(seed: Seed = 0, out: Out = Path("results"), no_record: NoRecord = False, as_json: Json = False,
           starts: Starts = None,
           radii: Annotated[Optional[int], typer.Option(help="Random radii (default 5).", min=1,
                                                        show_default=False)] = None,
           tolerance: Annotated[float, typer.Option(help="ε on the mean squared radius error [m²].")] = TOLERANCE,
           steps: Steps = None, grid_size: GridSize = 8, tau: Tau = None, kappa: Kappa = None,
           engine: Engine = "simd",
           degenerate: Annotated[str, typer.Option(help="Eq 12's degenerate steps: miss (the paper's arithmetic) "
                                                        "or hold (the earlier convention).")] = "miss",
           min_motion: MinMotion = None, rho: Rho = None, h: Bias = None,
           no_robust: NoRobust = False) -> None:
    """Circle: 5 random starts × 5 random radii (paper Fig. 6: 25/25), under the paper's arithmetic and with DEP
    moving (--min-motion)."""
    from dep_arm.experiments.circle import run_circle
    from dep_arm.experiments.study import to_stderr

    _finish(run_circle(_arm(), seed=seed, n_starts=_reduced(starts, 5), n_radii=_reduced(radii, 5),
                       tolerance=tolerance, degenerate=degenerate, params=dep_params(tau, kappa, rho, h),
                       **_floor(min_motion, degenerate), **given(steps=steps),
                       grid=_grid(grid_size), engine=engine, out=out, record=not no_record, robust=not no_robust,
                       progress=to_stderr),
            as_json)


def _seeds(text: str, example: str) -> tuple[int, ...]:
    """--seeds as whole numbers ≥ 0, or a BadParameter naming the option, the value and an example."""
    values = parse_floats("--seeds", text, example=example)
    if any(v != int(v) or v < 0 for v in values):
        raise typer.BadParameter(f"--seeds {text!r}: seeds are whole numbers ≥ 0, e.g. {example}")
    return tuple(int(v) for v in values)


def _floor(min_motion: Optional[float], degenerate: str = "miss") -> dict:
    """run_circle's min_motion: the library's default when not given; 0 (or the hold rule) leaves the reading out."""
    if min_motion is None:
        return {} if degenerate == "miss" else {"min_motion": None}
    return {"min_motion": min_motion or None}


@experiment_app.command("circle-floors")
def circle_floors(out: Out = Path("results"), as_json: Json = False,
                  seeds: Annotated[str, typer.Option(help="Protocol seeds, comma-separated.")] = "0,3",
                  floors: Annotated[str, typer.Option(help="Motion floors F [DEP units/step], comma-separated.")] = (
                      "0,1e-12,1e-9,1e-6,1e-3"),
                  tolerances: Annotated[str, typer.Option(help="ε on the mean squared radius error [m²], "
                                                               "comma-separated (1e-4: RMS 0.01 m).")] = "0.01,1e-4",
                  steps: Steps = None, tau: Tau = None, kappa: Kappa = None, rho: Rho = None, h: Bias = None,
                  engine: Engine = "simd") -> None:
    """The circle protocol over motion floors F and tolerances, every C0 of the grid run (order-free counts)."""
    from dep_arm.experiments.circle_floors import run_circle_floors
    from dep_arm.experiments.study import to_stderr

    _finish(run_circle_floors(_arm(), seeds=_seeds(seeds, "0,3"),
                              floors=parse_floats("--floors", floors, example="0,1e-6"),
                              tolerances=parse_floats("--tolerances", tolerances, example="0.01,1e-4"),
                              params=dep_params(tau, kappa, rho, h), **given(steps=steps), engine=engine, out=out,
                              progress=to_stderr), as_json)


@experiment_app.command("null-models")
def null_models(seed: Seed = 0, out: Out = Path("results"), as_json: Json = False,
                coverage_starts: Annotated[int, typer.Option(help="Starts whose full coverage maps are made "
                                                                   "(each: 4,096 candidates × the steps).",
                                                              min=1)] = 2,
                steps: Steps = None, tau: Tau = None, kappa: Kappa = None, rho: Rho = None, h: Bias = None) -> None:
    """Reach protocol and coverage under DEP and its null models: random poses, C frozen, Hebbian (same budget)."""
    from dep_arm.experiments.null_models import run_null_models
    from dep_arm.experiments.study import to_stderr

    _finish(run_null_models(_arm(), seed=seed, coverage_starts=coverage_starts, params=dep_params(tau, kappa, rho, h),
                            **given(steps=steps), out=out, progress=to_stderr), as_json)


@experiment_app.command("attractor-basins")
def attractor_basins(out: Out = Path("results"), as_json: Json = False,
           sample: Annotated[int, typer.Option(help="Other C0 of the grid to measure (seeded sample).", min=0)] = 12
           ) -> None:
    """Basins measured: neighbour agreement and basin entropy of the attractor maps against shuffled maps."""
    from dep_arm.experiments.basin_study import run_basins
    from dep_arm.experiments.study import to_stderr

    _finish(run_basins(sample=sample, out=out, progress=to_stderr), as_json)


@experiment_app.command("tolerance-orderfree")
def tolerance_orderfree(out: Out = Path("results"), as_json: Json = False,
                        seeds: Annotated[str, typer.Option(help="Protocol seeds, comma-separated.")] = "0,1,2,3",
                        steps: Steps = None, tau: Tau = None, kappa: Kappa = None, rho: Rho = None, h: Bias = None,
                        engine: Engine = "simd") -> None:
    """Tolerance without grid order: per pair and ε the C0 that succeed, and the 0.01 → 0.025 m change with a
    bootstrap over starts within seeds."""
    from dep_arm.experiments.study import to_stderr
    from dep_arm.experiments.tolerance_orderfree import run_tolerance_orderfree

    _finish(run_tolerance_orderfree(_arm(), seeds=_seeds(seeds, "0,1,2,3"),
                                    params=dep_params(tau, kappa, rho, h), **given(steps=steps), engine=engine,
                                    out=out, progress=to_stderr), as_json)


@experiment_app.command("robustness-radius")
def robustness_radius(out: Out = Path("results"), as_json: Json = False,
                      results: Annotated[Path, typer.Option(help="Folder with reach.json and circle.json (from "
                                                                 "experiment all) whose solutions are measured.")] = (
                          Path("docs/results")),
                      k: Annotated[int, typer.Option("--k", help="Perturbed rollouts per δ.", min=1)] = 16) -> None:
    """Per solution: the largest δ (1e-12 … 1e-2) at which ≥ 90 % of K perturbed rollouts still succeed, and the
    finite-time Lyapunov exponent of the DEP map along its rollout."""
    from dep_arm.experiments.robustness_radius import run_robustness_radius
    from dep_arm.experiments.study import to_stderr

    for name in ("reach.json", "circle.json"):
        if not (results / name).is_file():
            raise typer.BadParameter(f"--results {str(results)!r} has no {name}: run dep-arm experiment all there")
    _finish(run_robustness_radius(_arm(), results=results, K=k, out=out, progress=to_stderr), as_json)


@experiment_app.command()
def tolerance(seed: Seed = 0, out: Out = Path("results"), no_record: NoRecord = False, as_json: Json = False,
              starts: Starts = None, targets: Targets = None,
              tolerances: Annotated[str, typer.Option(help="ε values [m], comma-separated.")] = (
                  "0.005,0.01,0.015,0.02,0.025,0.05"),
              steps: Steps = None, grid_size: GridSize = 8, tau: Tau = None, kappa: Kappa = None,
              engine: Engine = "simd") -> None:
    """Search steps vs reach tolerance ε on the same 25 start/target pairs (paper Fig. 7)."""
    from dep_arm.experiments.study import to_stderr
    from dep_arm.experiments.tolerance import run_tolerance

    _finish(run_tolerance(_arm(), seed=seed, n_starts=_reduced(starts, 5), n_targets=_reduced(targets, 5),
                          tolerances=parse_floats("--tolerances", tolerances), params=dep_params(tau, kappa),
                          **given(steps=steps),
                          grid=_grid(grid_size), engine=engine, out=out, record=not no_record,
                          progress=to_stderr), as_json)


@experiment_app.command()
def sensitivity(seed: Seed = 0, out: Out = Path("results"), no_record: NoRecord = False, as_json: Json = False,
                starts: Starts = None, targets: Targets = None,
                kappas: Annotated[str, typer.Option(help="κ values, comma-separated.")] = "1.5,2,3",
                taus: Annotated[str, typer.Option(help="τ values [steps], comma-separated.")] = "1,10,50,100",
                steps: Steps = None, grid_size: GridSize = 8, engine: Engine = "simd") -> None:
    """Reach success and search steps over a κ × τ grid (25 reach trials per setting)."""
    from dep_arm.experiments.sensitivity import run_sensitivity
    from dep_arm.experiments.study import to_stderr

    _finish(run_sensitivity(_arm(), seed=seed, n_starts=_reduced(starts, 5), n_targets=_reduced(targets, 5),
                            kappas=parse_floats("--kappas", kappas), taus=parse_floats("--taus", taus),
                            **given(steps=steps),
                            grid=_grid(grid_size), engine=engine, out=out, record=not no_record,
                            progress=to_stderr), as_json)


@experiment_app.command()
def attractors(seed: Seed = 0, out: Out = Path("results"), no_record: NoRecordDep = False, as_json: Json = False,
               resolution: Annotated[int, typer.Option(help="Initial (x1, x2) per axis (paper map: ≥ 200).",
                                                       min=2)] = 200,
               steps: Annotated[int, typer.Option(help="DEP steps per run.", min=2)] = 5000,
               tau: Tau = None, kappa: Kappa = None) -> None:
    """The attractor map over initial (x1, x2) ∈ [−1, 1]², strict and with the C reset (paper Fig. 2B)."""
    from dep_arm.experiments.attractors import run_attractors
    from dep_arm.experiments.study import to_stderr

    _finish(run_attractors(seed=seed, params=dep_params(tau, kappa), resolution=resolution, steps=steps,
                           window=min(100, steps // 2), out=out, progress=to_stderr), as_json)


@experiment_app.command("limit-cycles")
def limit_cycles(seed: Seed = 0, out: Out = Path("results"), no_record: NoRecordDep = False, as_json: Json = False,
                 steps: Annotated[int, typer.Option(help="DEP steps per run.", min=4)] = 2000,
                 tau: Tau = None, kappa: Kappa = None) -> None:
    """A gallery of DEP limit cycles: rotations, period-2, decay (paper Fig. 2A)."""
    from dep_arm.experiments.limit_cycles import run_limit_cycles
    from dep_arm.experiments.study import to_stderr

    _finish(run_limit_cycles(seed=seed, params=dep_params(tau, kappa), steps=steps, out=out, progress=to_stderr),
            as_json)


@experiment_app.command("body")
def body(out: Out = Path("results"), no_record: NoRecord = False, as_json: Json = False,
         seeds: Annotated[Optional[int], typer.Option(help="Runs per κ × plane, seeds 0 … N−1 of the initial "
                                                       "offsets (default 20).", show_default=False)] = None,
         kappas: Annotated[Optional[str], typer.Option(help="κ values, comma-separated (default 1,2,3).",
                                                       show_default=False)] = None,
         seconds: Annotated[Optional[float], typer.Option(help="Simulated time per run [s] (default 60); the push "
                                                          "comes at half time.", show_default=False)] = None,
         push_torque: Annotated[Optional[float], typer.Option(help="The push's torque on joint 0 [N m] for 0.1 s "
                                                              "(default 60: twice the 30 N m servos).",
                                                              show_default=False)] = None,
         ) -> None:
    """Classic DEP through the simulated arm, vertical (x–z) and horizontal (x–y): modes per κ, one push per run."""
    from dep_arm.experiments.body import run_body_experiment
    from dep_arm.experiments.study import to_stderr

    parsed = None if kappas is None else parse_floats("--kappas", kappas, example="1,2,3")
    _finish(run_body_experiment(_arm(), **given(kappas=parsed, seeds=seeds, seconds=seconds, push_torque=push_torque),
                                out=out, record=not no_record, progress=to_stderr), as_json)


@experiment_app.command("all")
def all_experiments(seed: Seed = 0, out: Out = Path("results"), no_record: NoRecord = False, as_json: Json = False,
                    engine: Engine = "simd",
                    with_sensitivity: Annotated[bool, typer.Option("--with-sensitivity",
                                                                   help="Also run the κ × τ study "
                                                                        "(300 more searches).")] = False,
                    with_body: Annotated[bool, typer.Option("--with-body",
                                                            help="Also run classic DEP through the body "
                                                                 "(experiment body: 120 runs, each with its "
                                                                 "unpushed control).")] = False,
                    tau: Tau = None, kappa: Kappa = None, rho: Rho = None, h: Bias = None,
                    min_motion: MinMotion = None,
                    no_robust: NoRobust = False) -> None:
    """Every experiment above on the paper's protocols, into one folder (with summary.md); --kappa --tau --rho --h
    run them all with other DEP parameters (e.g. the earlier κ = 2, τ = 10)."""
    from dep_arm.experiments.study import to_stderr
    from dep_arm.experiments.suite import run_all

    _finish(run_all(_arm(), seed=seed, out=out, record=not no_record, engine=engine, sensitivity=with_sensitivity,
                    body=with_body, robust=not no_robust, params=dep_params(tau, kappa, rho, h),
                    **_floor(min_motion), progress=to_stderr), as_json)


@experiment_app.command("coverage")
def coverage(seed: Seed = 0, out: Out = Path("results"), no_record: NoRecordDep = False, as_json: Json = False,
             starts: Starts = None, steps: Steps = None, grid_size: GridSize = 8,
             resolution: Annotated[float, typer.Option(help="Cell size [m].", min=1e-4)] = 0.02,
             tau: Tau = None, kappa: Kappa = None) -> None:
    """Reach-space coverage over random starts and tolerances ε ∈ {0.005, 0.01, 0.02} m."""
    from dep_arm.experiments.coverage import run_coverage

    study = run_coverage(_arm(), seed=seed, n_starts=_reduced(starts, 5), resolution=resolution, **given(steps=steps),
                         params=dep_params(tau, kappa), grid=_grid(grid_size), out=out)
    if as_json:
        from dep_arm.strict_json import strict_json

        typer.echo(strict_json(study.to_json()))
    else:
        for row in study.rows:
            typer.echo(f"start {row['start_index']} ε = {row['tolerance']} m: {100 * row['coverage']:.2f} % of "
                       f"{row['cells_reachable']} cells")


@experiment_app.command("generalise")
def generalise(
    atlas: Annotated[list[Path], typer.Option("--atlas", help="An atlas folder (dep-arm atlas --out); repeat it to "
                                                               "compare resolutions.", show_default=False)],
    out: Out = Path("results/atlas"),
    pairs: Annotated[int, typer.Option(help="Held-out (start, target) pairs, drawn as the reach protocol draws them: "
                                            "--starts starts × ⌈pairs / starts⌉ targets.", min=1)] = 1000,
    starts: Annotated[int, typer.Option(help="Held-out starts; each meets every target.", min=1)] = 40,
    seed: Annotated[int, typer.Option(help="Seed of the held-out pairs (the atlas holds cell centres only).",
                                      min=0)] = 2022,
    tolerance: Annotated[float, typer.Option(help="Reach tolerance ε [m]: one of the atlas' ε.", min=1e-9)] = 0.01,
    search_pairs: Annotated[Optional[int], typer.Option("--search-pairs", help="Pairs the full grid search also "
                                                        "runs on: every start's first ⌈N / starts⌉ targets (default: "
                                                        "all).", min=0, show_default=False)] = None,
    as_json: Json = False,
) -> None:
    """Does the target → C0 map generalise? Atlas C0, a learned vote, random C0 and the search on unseen pairs."""
    from dep_arm.atlas import open_atlas
    from dep_arm.experiments.generalise import run_generalise, write_generalise
    from dep_arm.experiments.study import ensure_out, prepare_out, to_stderr
    from dep_arm.strict_json import strict_json

    out = prepare_out(out)
    indexes = {f"{index.resolution:g}": index for index in (open_atlas(folder) for folder in atlas)}
    study = run_generalise(_arm(), indexes, pairs=pairs, starts=starts, seed=seed, tolerance=tolerance,
                           search_pairs=search_pairs,
                           progress=to_stderr)
    ensure_out(out)
    files = write_generalise(study, out)
    if as_json:
        typer.echo(strict_json(study.to_json()))
        return
    for row in study.summary():
        if row["budget"] in (1, 64, 4096):
            typer.echo(f"{row['method']:>9} {row['atlas']:>5} budget {row['budget']:>4}: {100 * row['fraction']:.1f} % "
                       f"[{100 * row['ci_low']:.1f}, {100 * row['ci_high']:.1f}] of {row['pairs']} pairs "
                       f"({row['starts']} starts), {row['mean_rollouts']:.1f} rollouts")
    for f in files:
        typer.echo(f"  wrote {f}")


@experiment_app.command("c0-basins")
def c0_basins(
    out: Out = Path("results/atlas"),
    starts: Annotated[int, typer.Option(help="Random starts (drawn as the reach protocol draws them).", min=2)] = 8,
    seed: Annotated[int, typer.Option(help="Seed of the starts.", min=0)] = 2022,
    steps: Steps = None,
    grid_size: GridSize = 8,
    as_json: Json = False,
) -> None:
    """Are there basins of attraction for C0? Grid neighbours' reached regions against random pairs'."""
    from dep_arm.experiments.basins import run_basins, write_basins
    from dep_arm.experiments.study import ensure_out, prepare_out, to_stderr
    from dep_arm.strict_json import strict_json

    out = prepare_out(out)
    study = run_basins(_arm(), starts=starts, seed=seed, grid_size=grid_size, progress=to_stderr,
                       **given(steps=steps))
    ensure_out(out)
    files = write_basins(study, out)
    if as_json:
        typer.echo(strict_json(study.to_json()))
        return
    e = study.estimate()
    typer.echo(f"basins: Jaccard of grid neighbours − random pairs {e['difference']['mean']:.3f} "
               f"[{e['difference']['ci_low']:.3f}, {e['difference']['ci_high']:.3f}], ratio {e['ratio']['mean']:.2f} "
               f"over {len(study.rows)} starts")
    for f in files:
        typer.echo(f"  wrote {f}")
