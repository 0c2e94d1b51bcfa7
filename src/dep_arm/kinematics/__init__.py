"""Kinematics: a URDF → Pinocchio model (:class:`Arm`) and its fast chain for kernels (:class:`KinematicChain`).

Attributes load on first use, so ``import dep_arm.kinematics`` imports neither Pinocchio,
yourdfpy nor numba (``import pinocchio`` alone costs ~0.25 s, numba more).
"""

from __future__ import annotations

import importlib

__all__ = ["Arm", "KinematicChain", "DEFAULT_URDF", "default_urdf_path"]

_HOMES = {"Arm": "arm", "default_urdf_path": "urdf", "KinematicChain": "chain"}


def __getattr__(name: str):
    if name == "DEFAULT_URDF":
        # The path to the paper's arm (urdf/planar_2dof/planar_2dof.urdf); UrdfError if absent.
        return importlib.import_module(f"{__name__}.urdf").default_urdf_path()
    if name in _HOMES:
        return getattr(importlib.import_module(f"{__name__}.{_HOMES[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(__all__)
