"""The one place numba's options are fixed for every dep_arm kernel.

numba is imported here only, and this module is imported only by modules that compile
kernels, so ``import dep_arm`` and ``dep-arm --help`` never pay for it. Importing it first
drops cached kernels compiled from other sources (:mod:`dep_arm.numerics.kernel_cache`).
"""

from __future__ import annotations

import functools
import os

import numba

from dep_arm.numerics.kernel_cache import PACKAGE, drop_stale_caches

#: cache: compiled kernels persist in __pycache__, so a second run starts in about a second.
#: error_model="numpy": division by zero gives inf/nan as in numpy instead of raising, and
#: lets LLVM vectorise divisions. No fastmath: it would let LLVM reorder the arithmetic and
#: the kernels must agree with the reference stepper rounding for rounding.
JIT_OPTIONS = dict(nogil=True, cache=True, error_model="numpy")

drop_stale_caches(PACKAGE, cache_dir=os.environ.get("NUMBA_CACHE_DIR", ""))

jit = functools.partial(numba.njit, **JIT_OPTIONS)
parallel_jit = functools.partial(numba.njit, parallel=True, **JIT_OPTIONS)
prange = numba.prange
