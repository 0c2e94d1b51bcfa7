"""Exceptions: one root, with subclasses that carry the offending value.

Every user mistake surfaces as a :class:`DepArmError`; the CLI turns these into a one-line
message and a non-zero exit code, never a traceback.
"""

from __future__ import annotations


class DepArmError(Exception):
    """Root of every error dep_arm raises on purpose."""


class ParameterError(DepArmError, ValueError):
    """A numeric parameter is outside its valid range."""

    def __init__(self, name: str, value: object, valid: str):
        self.name, self.value, self.valid = name, value, valid
        super().__init__(f"{name} = {value!r} is invalid: {valid}")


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


class RecordingError(DepArmError):
    """A recording cannot be written, read or viewed."""
