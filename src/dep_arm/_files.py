"""Writing files whole or not at all, and checking a destination before any work (stdlib only).

Every output of dep_arm (recordings, coverage files, results) is written under a hidden temporary
name beside its target and renamed onto it when complete, so a fault (a full disk, a signal) never
leaves a half-written file under the final name; and a destination is checked without creating
anything, so that a request refused later leaves no folder behind.
"""

from __future__ import annotations

import os
import shutil
import uuid
from pathlib import Path


def nearest_existing(path: Path) -> Path:
    """``path`` or its nearest ancestor that exists."""
    existing = Path(path)
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    return existing


def writable_folder(folder: Path) -> bool:
    """Whether ``folder`` could be created (if missing) and written: its nearest existing ancestor is
    a folder this process may write."""
    existing = nearest_existing(folder)
    return existing.is_dir() and os.access(existing, os.W_OK | os.X_OK)


def temporary_beside(path: Path) -> Path:
    """A hidden name unique to this writer in ``path``'s folder (so the final rename is atomic)."""
    return path.with_name(f".{path.stem}.{uuid.uuid4().hex[:12]}.partial{path.suffix}")


def disk_nearly_full(folder: Path, below: int) -> bool:
    """Whether fewer than ``below`` bytes are free where ``folder`` is (False when that is unknown)."""
    try:
        return shutil.disk_usage(nearest_existing(folder)).free < below
    except OSError:
        return False


def atomic_write(path: Path, write) -> Path:
    """``write(tmp)`` to :func:`temporary_beside` ``path``, then rename it onto ``path``.

    Raises:
        OutputError: writing failed (the temporary file is removed; ``path`` is left as it was).
    """
    from dep_arm.errors import OutputError, describe_os_error

    tmp = temporary_beside(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        write(tmp)
        os.replace(tmp, path)
    except BaseException as error:
        try:
            tmp.unlink(missing_ok=True)
        except OSError:
            pass
        if isinstance(error, (OSError, RuntimeError, ValueError)):
            raise OutputError(f"writing {str(path)!r} failed ({describe_os_error(error, path.parent)}); "
                              "nothing was written there") from None
        raise
    return path
