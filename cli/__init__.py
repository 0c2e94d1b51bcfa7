"""The ``dep-arm`` command: thin commands that parse, call one library function and print.

Heavy libraries (Pinocchio, numba, rerun) are imported inside the commands, so ``dep-arm
--help`` stays fast. What happens on bad input, faults and signals (one-line errors, exit codes,
strict JSON) is :mod:`dep_arm_cli.guard`'s.

==========================  =========================  ==========================================
command                     module                     library call
==========================  =========================  ==========================================
``reach``, ``circle``       :mod:`.search`             :func:`dep_arm.runs.run_search`
``coverage``                :mod:`.search`             :func:`dep_arm.runs.run_coverage`
``body``                    :mod:`.body`               :func:`dep_arm.runs.run_body`
``arm``, ``urdf planar``    :mod:`.arm`                ``Arm.describe``, ``write_planar_arm``
``view``                    :mod:`.view`               the rerun viewer
``experiment …``            :mod:`.experiment`         :mod:`dep_arm.experiments`
``sweep [status]``          :mod:`.sweep`              :func:`dep_arm.sweep.runner.run_sweep`
``atlas``                   :mod:`.sweep`              :mod:`dep_arm.sweep.atlas`, ``run_sweep``
==========================  =========================  ==========================================

Options parsed the same way everywhere are :mod:`.common`'s; the search and coverage result lines
:mod:`.lines`'; the live line of each phase and the timings :mod:`.progress`'.
"""

from __future__ import annotations

import typer

from dep_arm_cli import arm, body, search, sweep, view
from dep_arm_cli.experiment import experiment_app
from dep_arm_cli.guard import GuardedGroup

app = typer.Typer(
    name="dep-arm",
    cls=GuardedGroup,
    help="Short-circuit DEP control of robot arms: search C0 for reach and circle tasks "
    "(Birrell, Abdulali & Iida 2022), record every search to rerun.\n\n"
    "Exit codes: 0 found, 1 searched and found nothing, 2 bad input, 70 internal error, "
    "74 an output could not be written (the result is still printed), 130/143 interrupted. "
    "--debug (anywhere) shows tracebacks and library warnings.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    # Help texts carry units in brackets ([m], [rad/step]) and extras ('dep_arm[robots]'), which
    # rich markup would swallow.
    rich_markup_mode=None,
)

app.command()(search.reach)
app.command()(search.circle)
app.command()(search.coverage)
app.command()(body.body)
app.command()(arm.arm)
app.add_typer(arm.urdf_app, name="urdf")
app.command()(view.view)
app.add_typer(experiment_app, name="experiment")
app.command()(sweep.sweep)
app.command()(sweep.atlas)


def main() -> None:
    app()


if __name__ == "__main__":
    main()
