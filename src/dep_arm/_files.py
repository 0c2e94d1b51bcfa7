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
    from dep_arm.errors import OutputError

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


def describe_os_error(error: BaseException, folder=None) -> str:
    """A short reason for a failed write: "no space left on device" when that is why (also when a
    library reports it only as a dead writer thread), else the OS's own words."""
    import errno

    if isinstance(error, OSError) and error.errno == errno.ENOSPC:
        return "no space left on device"
    if folder is not None and disk_nearly_full(folder, below=1 << 20):
        return "no space left on device"
    return (error.strerror if isinstance(error, OSError) and error.strerror else str(error)) or type(error).__name__


def prepare_out(out: Path | str) -> Path:
    """Check, before any work, that results can be written to folder ``out``; return it absolute.

    Creates nothing (:func:`ensure_out` does, when the first result is written), so a request
    refused later leaves no folder behind.

    Raises:
        OutputFolderError: ``out`` is a file, or cannot be created or written.
    """
    from dep_arm.errors import OutputFolderError

    out = Path(out).expanduser().absolute()
    if out.exists() and not out.is_dir():
        raise OutputFolderError(f"--out {str(out)!r} is a file, not a folder: give a folder for the results")
    if not writable_folder(out):
        raise OutputFolderError(f"cannot write results to {str(out)!r} ({str(nearest_existing(out))!r} is not a "
                                "writable folder); choose a folder you can write with --out")
    return out


def ensure_out(out: Path) -> Path:
    """Create the results folder checked by :func:`prepare_out` (OutputError if that fails now)."""
    from dep_arm.errors import OutputError

    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise OutputError(f"cannot create the results folder {str(out)!r} ({describe_os_error(error)})") from None
    return out
