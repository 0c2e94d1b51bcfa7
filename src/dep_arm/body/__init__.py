"""Plasticity rules closed through a simulated body (DESIGN.md §7): Pinocchio dynamics, servos, pushes.

==========================  ==============================================================
module                      what
==========================  ==============================================================
:mod:`.result`              the data contract: BodyOptions, Push, Obstacle, BodyResult
:mod:`.model`               the arm's links, motors and stops as the kernel's arrays
:mod:`.dynamics`            compiled forward dynamics (CRBA + RNEA), tested equal to pin.aba
:mod:`.rules`               the rules, named (dep, depcpp, frozen, hebbian, none), their reference tick
:mod:`.controller`          sensors, motors, servo targets, the body's defaults and default rule
:mod:`.kernel`              the compiled run: RK4 physics and the rule's tick in one loop
:mod:`.reference`           the same run as a Python loop over Pinocchio calls (the oracle)
:mod:`.modes`               rest / oscillation / rotation / irregular: one classifier for every side
:mod:`.twin`                a push judged against its unpushed twin (divergence, rejoined, mode)
:mod:`.simulator`           :func:`simulate`: options checked, the kernel run, the summary
==========================  ==============================================================

``simulate`` loads on first use, so ``import dep_arm.body`` imports neither Pinocchio nor numba.
"""

from __future__ import annotations

import importlib

__all__ = ["simulate", "check_options", "kernel_cached"]


def kernel_cached() -> bool:
    """Whether the compiled run is in numba's cache (no import, no compile): the CLI's "compiling" notice.
    One compile serves every joint count (the kernel's types do not depend on it)."""
    import os
    from pathlib import Path

    from dep_arm.numerics.kernel_cache import numba_cache_dir

    source = Path(__file__).resolve().parent / "kernel.py"
    return any(numba_cache_dir(source, os.environ.get("NUMBA_CACHE_DIR", "")).glob("kernel.run-*.nbi"))


def __getattr__(name: str):
    if name in ("simulate", "check_options"):
        return getattr(importlib.import_module(f"{__name__}.simulator"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(__all__)
