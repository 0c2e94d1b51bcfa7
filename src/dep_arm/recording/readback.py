"""Reading a recording back: is it complete, and what does it hold."""

from __future__ import annotations

from pathlib import Path

from dep_arm.errors import RecordingError

#: Logged last into every recording (static); a file without it is truncated or still being written,
#: and :func:`read_summary` (so ``dep-arm view``) refuses it.
COMPLETE_ENTITY = "/meta/complete"
COMPLETE_TEXT = "This recording was written completely by dep_arm."


class Unreadable(RecordingError):
    """A file just written does not read back (the writer failed under it)."""


def check_readable(path: Path) -> None:
    """Cheap integrity check of a freshly written file: its footer (manifest) must read back."""
    from rerun.chunk import RrdReader

    try:
        RrdReader(path).store()
    except Exception as e:
        raise Unreadable(f"the recording written to {str(path)!r} does not read back: {e}") from e


def read_summary(path: Path | str) -> dict[str, int]:
    """Rows logged per entity path of the recording at ``path`` (every chunk read).

    Raises:
        RecordingError: the file is missing or is not a complete rerun recording of this version.
    """
    import rerun as rr
    from rerun.chunk import RrdReader

    path = Path(path)
    if path.is_dir():
        raise RecordingError(f"{str(path)!r} is a folder, not a recording: give a .rrd file (e.g. one in it)")
    if not path.is_file():
        raise RecordingError(f"not a valid rerun recording: {str(path)!r} does not exist")
    counts: dict[str, int] = {}
    try:
        reader = RrdReader(path)
        if not reader.recordings():
            raise ValueError("the file holds no recording")
        for chunk in reader.stream():
            counts[chunk.entity_path] = counts.get(chunk.entity_path, 0) + chunk.num_rows
    except Exception as e:
        raise RecordingError(f"not a valid rerun recording: {str(path)!r} ({e}); it may be truncated, "
                             f"or written by a rerun version other than {rr.__version__}, the one "
                             "dep_arm pins") from None
    if COMPLETE_ENTITY not in counts:
        raise RecordingError(f"the recording {str(path)!r} is incomplete: it lacks the marker dep_arm logs "
                             "last, so it is truncated or still being written (or was made by an older "
                             "dep_arm); record it again")
    return counts


def check_recording(path: Path | str) -> dict[str, int]:
    """:func:`read_summary`, for ``dep-arm view``: raise RecordingError unless ``path`` is readable."""
    return read_summary(path)
