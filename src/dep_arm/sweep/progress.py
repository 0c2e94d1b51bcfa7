"""A sweep's progress on stderr: a bar (tasks done / total, ETA) on a terminal, one line a minute otherwise."""

from __future__ import annotations

import sys
import time

#: Seconds between progress lines when stderr is not a terminal (a log, CI).
LINE_EVERY_S = 60.0


def _duration(seconds: float) -> str:
    seconds = int(round(seconds))
    if seconds < 60:
        return f"{seconds} s"
    if seconds < 3600:
        return f"{seconds // 60} min {seconds % 60:02d} s"
    return f"{seconds // 3600} h {seconds % 3600 // 60:02d} min"


class SweepProgress:
    """Told the counts as tasks finish; shows them. ``bar``: None picks a bar when stderr is a terminal."""

    def __init__(self, total: int, done: int, bar: bool | None = None, every_s: float = LINE_EVERY_S):
        self.total, self.done_before, self.every_s = total, done, every_s
        self.t0 = self.last_line = time.monotonic()
        self.done, self.failed = done, 0
        self._bar = self._job = None
        if bar if bar is not None else sys.stderr.isatty():
            from rich.console import Console
            from rich.progress import (BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn,
                                       TimeRemainingColumn)

            self._bar = Progress(TextColumn("sweep"), BarColumn(), MofNCompleteColumn(),
                                 TextColumn("{task.fields[failed]}"), TimeElapsedColumn(), TextColumn("ETA"),
                                 TimeRemainingColumn(), console=Console(stderr=True))
            self._bar.start()
            self._job = self._bar.add_task("sweep", total=total, completed=done, failed="")

    def update(self, done: int, failed: int) -> None:
        self.done, self.failed = done, failed
        if self._bar is not None:
            self._bar.update(self._job, completed=done + failed, failed=f"{failed} failed" if failed else "")
            return
        now = time.monotonic()
        if now - self.last_line >= self.every_s:
            self.last_line = now
            print(self.line(), file=sys.stderr, flush=True)

    def eta_s(self) -> float | None:
        ran = self.done + self.failed - self.done_before
        left = self.total - self.done - self.failed
        if ran <= 0:
            return None
        return (time.monotonic() - self.t0) / ran * left

    def line(self) -> str:
        eta = self.eta_s()
        return (f"sweep: {self.done}/{self.total} tasks done, {self.failed} failed, "
                f"{_duration(time.monotonic() - self.t0)} elapsed"
                + ("" if eta is None else f", ETA {_duration(eta)}"))

    def close(self) -> None:
        if self._bar is not None:
            self._bar.stop()
            self._bar = None
