"""Where a recording goes and how it is written: whole, or not at all.

A recording is written to a hidden temporary file beside its target, ends with a completion
marker, and is renamed into place only once it is flushed, closed and reads back; a failure (a
full disk, a signal) leaves neither a half-written file under the final name nor the temporary.

The bytes are written by this process, not by rerun's file sink. Measured with rerun 0.41 on a real
full disk (a 256 KiB tmpfs): its file-writer thread dies with ENOSPC, the forwarding thread then
waits forever in the sink's blocking flush, and ``RecordingStream.disconnect()`` waits for it on the
main thread inside native code, so the command hung, SIGTERM could not stop it, and the hidden
temporary stayed. So rerun encodes into an in-memory binary stream (:meth:`RecordingStream.binary_stream`,
which has no I/O to fail), this process writes its bytes to the file, and a failed ``write`` raises
ENOSPC here at once. The stream is read once, at the end: each ``read`` of rerun 0.41's stream ends
an encoded stream of its own, and a file of several such reads fails rerun's CRC check when read back
(measured), so a recording is held in memory until it is written (its size on disk).
"""

from __future__ import annotations

import os
import uuid
from contextlib import suppress
from datetime import datetime, timezone
from pathlib import Path

from dep_arm._files import describe_os_error, nearest_existing, temporary_beside, writable_folder
from dep_arm.errors import RecordingError, RecordingWriteError
from dep_arm.recording.readback import COMPLETE_ENTITY, COMPLETE_TEXT, Unreadable, check_readable

APPLICATION_ID = "dep_arm"
SUFFIX = ".rrd"
#: Longest wait for rerun to encode what was logged into the stream [s].
FLUSH_TIMEOUT_S = 120.0
FLUSH_SLICE_S = 0.5
#: Bytes per write of the encoded stream (a signal is acted on between writes).
WRITE_BLOCK = 1 << 20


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
        stream = rec.binary_stream()
        if blueprint is not None:
            rec.send_blueprint(blueprint, make_active=False, make_default=True)
        log(rec)
        rec.log(COMPLETE_ENTITY, rr.TextDocument(COMPLETE_TEXT), static=True)  # last: a truncated file lacks it
        _write_file(tmp, _encoded(stream))
        check_readable(tmp)
        os.replace(tmp, path)
    except BaseException as e:
        with suppress(OSError):
            tmp.unlink(missing_ok=True)
        if isinstance(e, (OSError, RuntimeError, Unreadable)):
            raise RecordingWriteError(f"writing the recording {str(path)!r} failed "
                                      f"({describe_os_error(e, path.parent)}); nothing was written there") from None
        raise
    finally:
        with suppress(Exception):
            rec.disconnect()  # the memory sink's: nothing to wait for
    return path




def _encoded(stream) -> bytes:
    """Everything logged, encoded: rerun's flush in slices (a signal is acted on between them), bounded."""
    import time

    deadline = time.monotonic() + FLUSH_TIMEOUT_S
    while True:
        try:
            stream.flush(timeout_sec=FLUSH_SLICE_S)
            break
        except Exception as error:  # rerun raises on a timed-out flush: encoding is still under way
            if time.monotonic() > deadline:
                raise RuntimeError(f"rerun did not finish encoding within {FLUSH_TIMEOUT_S:g} s ({error})") from None
    return stream.read(flush=False) or b""


def _write_file(tmp: Path, data: bytes) -> None:
    """``data`` to ``tmp``, flushed and synced to disk; OSError (ENOSPC) at the first write that fails."""
    view = memoryview(data)
    with open(tmp, "wb") as f:
        for at in range(0, len(view), WRITE_BLOCK):
            f.write(view[at:at + WRITE_BLOCK])
        f.flush()
        os.fsync(f.fileno())
