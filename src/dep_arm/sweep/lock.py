"""One sweep at a time in a folder: an exclusive lock on ``DIR/.lock``, held for the whole run.

Two sweeps writing the same folder would each keep their own copy of the manifest, and the one that
ends last would write its stale copy over the other's; two runs of one task would race on its part.
So a sweep takes an exclusive ``flock`` on ``DIR/.lock`` before it reads the manifest, and a second
sweep is refused at once, the holder (process, machine, start time) named. The operating system
drops the lock when its process ends however it ends (SIGKILL included), so a dead sweep never
blocks its resumption; the file itself stays, harmless.
"""

from __future__ import annotations

import json
import os
import platform
import sys
import time
from pathlib import Path

from dep_arm.sweep.store import SweepFolderError

LOCK = ".lock"


class SweepBusy(SweepFolderError):
    """Another sweep holds the folder's lock."""


def _holder(path: Path) -> str:
    try:
        info = json.loads(path.read_text())
        return f"process {info['pid']} on {info['host']}, started {info['started']}"
    except (OSError, ValueError, KeyError, TypeError):
        return "another process"


class SweepLock:
    """The exclusive lock of sweep folder ``out`` (which must exist): :meth:`acquire`, then :meth:`release`."""

    def __init__(self, out: Path | str):
        self.path = Path(out) / LOCK
        self.fd: int | None = None

    def busy(self) -> str | None:
        """Who holds the lock now (without taking it), or None when it is free or the folder has none."""
        import fcntl

        try:
            fd = os.open(self.path, os.O_RDONLY)
        except OSError:
            return None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            return _holder(self.path)
        finally:
            os.close(fd)  # closing drops the probe's lock
        return None

    def acquire(self) -> SweepLock:
        """Take the lock (held already: kept), or SweepBusy naming its holder."""
        import fcntl

        if self.fd is not None:
            return self
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            raise SweepBusy(f"--out {str(self.path.parent)!r} is in use by another sweep ({_holder(self.path)}); "
                            "wait for it to end, or give another --out") from None
        info = {"pid": os.getpid(), "host": platform.node(),
                "started": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()), "command": sys.argv[:6]}
        try:
            os.ftruncate(fd, 0)
            os.write(fd, (json.dumps(info) + "\n").encode())
        except OSError:  # a full disk: the lock holds all the same, only its note is missing
            pass
        self.fd = fd
        return self

    def release(self) -> None:
        if self.fd is not None:
            os.close(self.fd)
            self.fd = None
