"""dep_arm: short-circuit Differential Extrinsic Plasticity as a controller for robot arms.

A reference implementation of Birrell, Abdulali & Iida (2022), "Reach Space Analysis of Baseline
Differential Extrinsic Plasticity Control". The layout follows the paper's Fig. 3B:

- :mod:`dep_arm.dep` — the DEP rule (eqs 6-8) and its state (eq 9);
- :mod:`dep_arm.drivers` — reading the state out as joint angles (eqs 10-12);
- :mod:`dep_arm.kinematics` — the arm: URDF → Pinocchio, FK, IK;
- :mod:`dep_arm.tasks` — when a rollout succeeds (reach, circle);
- :mod:`dep_arm.search` — the C0 grid, the compiled kernels, the search loop;
- :mod:`dep_arm.recording` — rerun recordings of every search;
- :mod:`dep_arm.cli` — the ``dep-arm`` command.

Importing this package is light: Pinocchio, numba and rerun load where they are used.
"""

from __future__ import annotations

__version__ = "0.1.0"

_LAZY = {
    "DepParams": "dep_arm.params",
    "DepState": "dep_arm.dep",
    "dep_step": "dep_arm.dep",
    "initial_state": "dep_arm.dep",
    "ReachDriver": "dep_arm.drivers",
    "CircleDriver": "dep_arm.drivers",
    "ReachTask": "dep_arm.tasks",
    "CircleTask": "dep_arm.tasks",
    "Grid": "dep_arm.search.grid",
    "search": "dep_arm.search.search",
    "SearchResult": "dep_arm.search.search",
    "Arm": "dep_arm.kinematics",
    "DepArmError": "dep_arm.errors",
}

__all__ = ["__version__", *_LAZY]


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'dep_arm' has no attribute {name!r}")
