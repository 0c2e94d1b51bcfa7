"""The numerical floor every other layer stands on; it imports nothing else of dep_arm.

- :mod:`fixed_order` — dot products, norms and means in one stated order (the arithmetic
  contract: the same bits on every CPU, BLAS and libm);
- :mod:`fastmath` — the project's own sin, cos, tanh and arccos (branch-free, vectorisable,
  the same last bit everywhere);
- :mod:`jit` — numba's options for every kernel; :mod:`kernel_cache` — keeping numba's
  on-disk cache honest (no numba import).

Nothing is imported here: ``fixed_order`` is pure NumPy, ``fastmath`` and ``jit`` load numba.
"""
