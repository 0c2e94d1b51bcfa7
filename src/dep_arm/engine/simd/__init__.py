"""The fast search engine: DEP rollouts of many C0 candidates at once, in SIMD lanes.

Modules: :mod:`.lanes` (the state layout and the lane queues), :mod:`.stages` (a step's lane
loops), :mod:`.kinematics` (forward kinematics), :mod:`.reach` and :mod:`.circle` (the kernels
and their wrappers), :mod:`.inputs`.

:func:`reach_search` and :func:`circle_search` take the same arguments and return the same
results as the straightforward kernels of :mod:`dep_arm.engine.scalar`, bit for bit. How the
engine vectorises, finishes candidates early (lane queues, repeats), rounds, computes forward
kinematics and evaluates the tasks is docs/simd-engine.md's subject; ``tests/test_simd.py`` checks it.
"""

from dep_arm.engine.simd.circle import circle_search
from dep_arm.engine.simd.lanes import LANES
from dep_arm.engine.simd.reach import reach_search

__all__ = ["LANES", "circle_search", "reach_search"]
