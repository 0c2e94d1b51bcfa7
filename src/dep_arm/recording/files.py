"""Where a recording goes and how it is written: whole, or not at all.

A recording is streamed to a hidden temporary file beside its target, ends with a completion
marker, and is renamed into place only once it is flushed, closed and reads back; a failure (a
full disk, a signal) leaves neither a half-written file under the final name nor the temporary.
"""

from __future__ import annotations

import os
import uuid
from contextlib import suppress
from datetime import datetime, timezone
from pathlib import Path

from dep_arm._files import disk_nearly_full, nearest_existing, temporary_beside, writable_folder
from dep_arm._files import describe_os_error
from dep_arm.errors import RecordingError, RecordingWriteError
from dep_arm.recording.readback import COMPLETE_ENTITY, COMPLETE_TEXT, Unreadable, check_readable

APPLICATION_ID = "dep_arm"
SUFFIX = ".rrd"
#: Longest wait for rerun to write out a recording [s] (its flush never returns after its writer died).
FLUSH_TIMEOUT_S = 120.0
FLUSH_SLICE_S = 0.5


def prepare_path(path: Path | str) -> Path:
    """Check, before any work, that a recording can be written at ``path``; return it absolute.

    Creates nothing: the nearest existing folder on the way must be a folder that can be written
    (missing folders are created when the recording is written). An existing file at ``path`` will
    be replaced when the recording is complete.

    Raises:
        RecordingError: the name does not end in ``.rrd``, names a folder, or its folder cannot be
            created or written.
    """
    path = Path(path).expanduser()
    if path.suffix != SUFFIX:
        raise RecordingError(f"cannot record to {str(path)!r}: a recording's name must end in "
                             f"{SUFFIX} (rerun opens files by that suffix); e.g. {path.name}{SUFFIX}")
    if path.is_dir():
        raise RecordingError(f"cannot record to {str(path)!r}: it is a folder; give a file name "
                             f"such as {str(path / ('recording' + SUFFIX))!r}")
    path = path.absolute()
    existing = nearest_existing(path.parent)
    if not existing.is_dir():
        raise RecordingError(f"cannot record to {str(path)!r}: {str(_first_non_folder(path.parent))!r} is a "
                             "file, not a folder; choose another path")
    if not writable_folder(path.parent):
        raise RecordingError(f"cannot record to {str(path)!r}: the folder {str(existing)!r} is not "
                             "writable; choose a writable location")
    return path


def default_recording_path(task: str, folder: Path | str = "recordings", now: datetime | None = None) -> Path:
    """``<folder>/<task>-<UTC time, e.g. 20261213T224501Z>.rrd``, suffixed -1, -2, … if taken.

    The folder is checked (and created) as :func:`prepare_path` does.
    """
    stamp = (now or datetime.now(timezone.utc)).astimezone(timezone.utc).strftime("%Y%m%dT%H%M%SZ")
    folder = Path(folder)
    candidate = folder / f"{task}-{stamp}{SUFFIX}"
    count = 0
    while candidate.exists():
        count += 1
        candidate = folder / f"{task}-{stamp}-{count}{SUFFIX}"
    return prepare_path(candidate)


def _first_non_folder(folder: Path) -> Path:
    for parent in [*reversed(folder.parents), folder]:
        if parent.exists() and not parent.is_dir():
            return parent
    return folder


def write_recording(path: Path, blueprint, log) -> Path:
    """Stream ``log(rec)`` into a temporary file beside ``path``, end it with the completion marker,
    and rename it into place only once it is complete and reads back, so a failure (a full disk, a
    signal) never leaves a half-written file at ``path`` nor the temporary one.

    Raises:
        RecordingWriteError: the environment failed while writing (e.g. no space left on device).
        RecordingError: what ``log`` raises for bad input (e.g. a URDF rerun cannot read).
    """
    import rerun as rr

    path = prepare_path(path)
    tmp = temporary_beside(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise RecordingWriteError(f"cannot create the folder {str(path.parent)!r} for the recording "
                                  f"({describe_os_error(e)})") from None
    rec = rr.RecordingStream(application_id=APPLICATION_ID, recording_id=str(uuid.uuid4()))
    try:
        rec.save(tmp, default_blueprint=blueprint)
        log(rec)
        rec.log(COMPLETE_ENTITY, rr.TextDocument(COMPLETE_TEXT), static=True)  # last: a truncated file lacks it
        _flush(rec, path.parent)
        rec.disconnect()
        check_readable(tmp)
        os.replace(tmp, path)
    except BaseException as e:
        with suppress(Exception):
            rec.disconnect()
        with suppress(OSError):
            tmp.unlink(missing_ok=True)
        if isinstance(e, (OSError, RuntimeError, Unreadable)):
            raise RecordingWriteError(f"writing the recording {str(path)!r} failed "
                                      f"({describe_os_error(e, path.parent)}); nothing was written there") from None
        raise
    return path




def _flush(rec, folder: Path) -> None:
    """``rec.flush()``, in slices: rerun's flush never returns once its file writer has died (a full
    disk), so between slices a full disk ends the wait at once, and FLUSH_TIMEOUT_S ends it anyway."""
    import errno
    import time

    deadline = time.monotonic() + FLUSH_TIMEOUT_S
    while True:
        try:
            rec.flush(timeout_sec=FLUSH_SLICE_S)
            return
        except Exception as error:  # rerun raises on a timed-out wait
            if disk_nearly_full(folder, below=1 << 16):
                raise OSError(errno.ENOSPC, "no space left on device") from None
            if time.monotonic() > deadline:
                raise RuntimeError(f"rerun did not finish writing within {FLUSH_TIMEOUT_S:g} s ({error})") from None


