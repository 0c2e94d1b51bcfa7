"""dep_arm: short-circuit Differential Extrinsic Plasticity as a controller for robot arms.

A reference implementation of Birrell, Abdulali & Iida (2022), "Reach Space Analysis of Baseline
Differential Extrinsic Plasticity Control". Layers, each importing only from those above it in
this list (enforced by import-linter, docs/architecture.md):

- :mod:`dep_arm.numerics` — the arithmetic contract and the project's own sin, cos, tanh, arccos;
- :mod:`dep_arm.params`, :mod:`dep_arm.dep`, :mod:`dep_arm.drivers`, :mod:`dep_arm.tasks` — the
  paper's rules: the DEP rule (eqs 6-8) and its state (eq 9), the readouts (eqs 10-12), success;
- :mod:`dep_arm.kinematics` — the arm, knowing nothing of DEP: URDF → Pinocchio, FK, IK, workspace;
- :mod:`dep_arm.engine` — batched compiled rollouts, bit-identical to the reference stepper
  (:mod:`dep_arm.rollout`);
- :mod:`dep_arm.search`, :mod:`dep_arm.coverage` — the C0 search (Fig. 3B) and reach-space maps;
- :mod:`dep_arm.recording` — rerun recordings of every search and map;
- :mod:`dep_arm.runs`, :mod:`dep_arm.experiments` — one call per job; the paper's experiments;
- :mod:`dep_arm_cli` — the ``dep-arm`` command.

The front door (:mod:`dep_arm.api`): ``dep_arm.reach``, ``dep_arm.circle``, ``dep_arm.find_c0``,
``dep_arm.reach_map``, ``dep_arm.paper_arm``, ``dep_arm.load_arm``. No public name here is also the
name of a subpackage or module (``dep_arm.search`` is the package, never a function), so
``from dep_arm import reach`` gives the function every time, whatever was imported before.

Importing this package is light: Pinocchio, numba and rerun load where they are used.
"""

from __future__ import annotations

__version__ = "0.1.0"

_LAZY = {
    "reach": "dep_arm.api",
    "circle": "dep_arm.api",
    "find_c0": "dep_arm.api",
    "reach_map": "dep_arm.api",
    "paper_arm": "dep_arm.api",
    "load_arm": "dep_arm.api",
    "reach_task": "dep_arm.api",
    "DepParams": "dep_arm.params",
    "DepState": "dep_arm.dep",
    "dep_step": "dep_arm.dep",
    "initial_state": "dep_arm.dep",
    "ReachDriver": "dep_arm.drivers",
    "CircleDriver": "dep_arm.drivers",
    "ReachTask": "dep_arm.tasks",
    "CircleTask": "dep_arm.tasks",
    "Grid": "dep_arm.search.grid",
    "SearchResult": "dep_arm.search.result",
    "CoverageMap": "dep_arm.coverage.map",
    "Arm": "dep_arm.kinematics",
    "DepArmError": "dep_arm.errors",
    "OutputNotWritten": "dep_arm.errors",
}

__all__ = ["__version__", *_LAZY]


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'dep_arm' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
