"""Exceptions: one root, with subclasses that carry the offending value.

Every user mistake surfaces as a :class:`DepArmError`; the CLI turns these into a one-line
message and a non-zero exit code, never a traceback.
"""

from __future__ import annotations

import os


class DepArmError(Exception):
    """Root of every error dep_arm raises on purpose."""


class ParameterError(DepArmError, ValueError):
    """A numeric parameter is outside its valid range."""

    def __init__(self, name: str, value: object, valid: str):
        self.name, self.value, self.valid = name, value, valid
        shown = repr(os.fspath(value)) if isinstance(value, os.PathLike) else repr(value)
        super().__init__(f"{name} = {shown} is invalid: {valid}")


class UrdfError(DepArmError):
    """The URDF is missing, malformed, or describes an arm dep_arm cannot drive."""


class FrameError(DepArmError):
    """An end-effector frame name that the model does not have."""

    def __init__(self, name: str, available: list[str]):
        self.name, self.available = name, available
        super().__init__(
            f"unknown end-effector frame {name!r}; the model's frames are: {', '.join(available)}"
        )


class OutOfReachError(DepArmError):
    """A position the end effector cannot attain."""


class SimulationError(DepArmError):
    """A simulated body's state stopped being finite (an absurd torque, a step too coarse): the
    message says when and what to change. Never a NaN in a result instead."""


class RecordingError(DepArmError):
    """A recording cannot be written, read or viewed."""


class OutputError(DepArmError):
    """The environment failed while writing an output that was checked writable: a full disk, a
    write error, a folder removed meanwhile. Not the user's input: the CLI exits 74 (EX_IOERR)."""


class OutputFolderError(DepArmError):
    """The folder for results cannot be created or written (checked before any work)."""


class RecordingWriteError(RecordingError, OutputError):
    """Writing a recording failed after its path was checked; nothing was left at the path."""


class OutputNotWritten(OutputError):
    """A library call computed its result, but an output it was asked to write (a recording, a map's
    files) could not be written; nothing partial was left. The result is ``error.result``."""

    def __init__(self, message: str, result: object):
        self.result = result
        super().__init__(message)

