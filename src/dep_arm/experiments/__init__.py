"""The paper's experiments (DESIGN.md §5), each a library function returning a typed result.

=====================  ===========================================  ==============================
experiment             function                                     paper
=====================  ===========================================  ==============================
reach                  :func:`reach.run_reach`                      Fig. 5, 100/100 at ε = 0.01 m
circle                 :func:`circle.run_circle`                    Fig. 6, 25/25
tolerance              :func:`tolerance.run_tolerance`              Fig. 7, 0.01 → 0.025 m: −75 %
attractors             :func:`attractors.run_attractors`            Fig. 2B
limit-cycles           :func:`limit_cycles.run_limit_cycles`        Fig. 2A
sensitivity            :func:`sensitivity.run_sensitivity`          (not in the paper: κ × τ)
chaos                  :func:`chaos.run_chaos`                      (not in the paper: robustness, issue 13)
all                    :func:`suite.run_all`                        all of the above but sensitivity
=====================  ===========================================  ==============================

Random starts, targets and radii come from :mod:`protocols` (seeded, reproducible); each
experiment module draws its own figures with :mod:`plotting`'s helpers (matplotlib, imported
lazily); what every search experiment shares (trials, tables, outputs) is :mod:`study`; the
command line is :mod:`dep_arm_cli.experiment`. Nothing heavy is imported here.
"""

from __future__ import annotations

import importlib

_LAZY = {
    "run_reach": "reach",
    "run_circle": "circle",
    "run_tolerance": "tolerance",
    "run_sensitivity": "sensitivity",
    "run_attractors": "attractors",
    "run_limit_cycles": "limit_cycles",
    "run_all": "suite",
    "SearchStudy": "study",
    "ExperimentError": "study",
    "OutputFolderError": "study",
}

__all__ = list(_LAZY)


def __getattr__(name: str):
    if name in _LAZY:
        return getattr(importlib.import_module(f"{__name__}.{_LAZY[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(__all__)
