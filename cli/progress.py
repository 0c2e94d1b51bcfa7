"""What a command shows while it works, and how long each part took: :class:`Phases`.

A command is a few phases (loading the arm, loading or compiling kernels, searching, checking the
answer's robustness, writing the recording, ...). On a terminal one live line on stderr names the
phase being run, with a bar where the phase knows its total (the search's candidates) and the time
spent, so no wait is silent; it is cleared when the command ends. Elsewhere (a pipe, a log, a test)
nothing is drawn and only the notices of long waits (a first compile) are printed, one plain line
each, as the command always did. Either way the seconds of each phase are kept: the result line
prints the whole command's time split into them, and ``--json`` carries them as ``timings``.
"""

from __future__ import annotations

import sys
import time

import typer

#: What each phase's live line says (a phase the command does not name here is shown by its key).
LABELS = {
    "setup": "loading the arm, checking the inputs",
    "kernels": "loading (or compiling) the search kernels",
    "atlas": "trying the atlas's candidates",
    "search": "searching C0",
    "robustness": "re-running the answer perturbed (robustness)",
    "recording": "writing the recording",
    "simulation": "simulating the body",
    "map": "loading the coverage kernel, mapping every candidate",
    "files": "writing the map's files",
}


class Phases:
    """The phases of one command: :meth:`phase` starts the next one (ending the one before),
    :meth:`advance` moves its bar, :attr:`timings` holds the seconds of those that ended.

    Args:
        live: draw the live line (default: when stderr is a terminal).
        console: the rich Console to draw on (default: stderr's).
    """

    def __init__(self, live: bool | None = None, console=None) -> None:
        self.live = sys.stderr.isatty() if live is None else live
        self._console = console
        self._start = time.perf_counter()
        self._since = self._start
        self._current: str | None = "setup"
        self._timings: dict[str, float] = {}
        self._bar = None
        self._job = None

    def __enter__(self) -> Phases:
        if self.live:
            from rich.console import Console
            from rich.progress import BarColumn, Progress, SpinnerColumn, TextColumn, TimeElapsedColumn

            self._bar = Progress(SpinnerColumn(), TextColumn("{task.description}"), BarColumn(),
                                 TextColumn("{task.fields[count]}"), TimeElapsedColumn(),
                                 console=self._console or Console(stderr=True), transient=True)
            self._bar.start()
            self._job = self._bar.add_task(LABELS["setup"], total=None, count="")
        return self

    def __exit__(self, *exc) -> None:
        self.end()

    def phase(self, name: str, label: str | None = None, total: int | None = None) -> None:
        """End the current phase and start ``name`` (shown as ``label``, default :data:`LABELS`'),
        with a bar of ``total`` steps when given. A phase started again adds to its time."""
        self._close()
        self._current = name
        if self._bar is not None:  # a task per phase: its clock starts with it, and total None pulses
            self._bar.remove_task(self._job)
            self._job = self._bar.add_task(label or LABELS.get(name, name), total=total,
                                           count="" if total is None else f"0/{total:,}")
            self._bar.refresh()  # drawn now, not at the next tick: a short phase is seen too

    def advance(self, done: int, total: int) -> None:
        """The current phase's bar at ``done`` of ``total`` (called from any thread)."""
        if self._bar is not None:
            self._bar.update(self._job, completed=done, total=total, count=f"{done:,}/{total:,}", refresh=True)

    def notice(self, text: str) -> None:
        """A line on stderr that stays (a long compile's notice), above the live line when there is one."""
        if self._bar is not None:
            self._bar.console.print(text, highlight=False, markup=False)
        else:
            typer.echo(text, err=True)

    def end(self) -> None:
        """End the current phase and clear the live line."""
        self._close()
        self._current = None
        if self._bar is not None:
            self._bar.stop()
            self._bar = None

    def _close(self) -> None:
        now = time.perf_counter()
        if self._current is not None:
            self._timings[self._current] = self._timings.get(self._current, 0.0) + (now - self._since)
        self._since = now

    @property
    def timings(self) -> dict[str, float]:
        """Seconds per phase, in the order they first ran, and ``total``: the whole command so far [s]."""
        out = dict(self._timings)
        if self._current is not None:
            out[self._current] = out.get(self._current, 0.0) + time.perf_counter() - self._since
        out["total"] = time.perf_counter() - self._start
        return out

    def split(self, *, skip_below: float = 0.05) -> str:
        """The whole command's time and its phases, for a result line: "9.81 s: setup 2.10 s, kernels 7.12
        s, search 0.43 s, ..." (phases shorter than ``skip_below`` [s] left out)."""
        timings = self.timings
        total = timings.pop("total")
        parts = [f"{name} {seconds:.2f} s" for name, seconds in timings.items() if seconds >= skip_below]
        return f"{total:.2f} s" + (f": {', '.join(parts)}" if parts else "")
