"""The one place numba's options are fixed for every dep_arm kernel.

numba is imported here only, and this module is imported only by modules that compile
kernels, so ``import dep_arm`` and ``dep-arm --help`` never pay for it.

It also keeps numba's on-disk cache honest. numba keys a cached kernel on the timestamp of the
file that defines it, not on the helpers it inlines from other modules (``fastmath``'s sin,
cos and tanh into the SIMD kernels) nor on the module constants it freezes
(``drivers.DEGENERATE_SPEED``): after an edit to one of those, the old machine code kept
running, and once gave wrong coverage maps. So the kernels' sources are hashed together at
import, and cached kernels compiled from other sources are deleted before any is loaded.
"""

from __future__ import annotations

import functools
import hashlib
import os
from pathlib import Path

import numba

#: cache: compiled kernels persist in __pycache__, so a second run starts in about a second.
#: error_model="numpy": division by zero gives inf/nan as in numpy instead of raising, and
#: lets LLVM vectorise divisions. No fastmath: it would let LLVM reorder the arithmetic and
#: the kernels must agree with the reference stepper rounding for rounding.
JIT_OPTIONS = dict(nogil=True, cache=True, error_model="numpy")

#: The package's files that the compiled kernels depend on (relative to the package): the
#: ones that define kernels, and the ones whose constants kernels freeze at compile time.
KERNEL_SOURCES = (
    "_jit.py",
    "dep.py",
    "drivers.py",
    "search/fastmath.py",
    "search/scalar.py",
    "search/simd/__init__.py",
    "search/simd/circle.py",
    "search/simd/inputs.py",
    "search/simd/kinematics.py",
    "search/simd/lanes.py",
    "search/simd/reach.py",
    "search/simd/stages.py",
    "kinematics/chain.py",
    "coverage/kernel.py",
    "coverage/simd_kernel.py",
    "experiments/attractors.py",
)
#: Written next to the cached kernels: the digest of the sources they were compiled from.
STAMP_NAME = "dep_arm-kernel-sources.sha256"


def kernel_sources_digest(package: Path, sources=KERNEL_SOURCES) -> str:
    """SHA-256 over the names and bytes of the kernels' source files (missing ones count too)."""
    digest = hashlib.sha256()
    for name in sources:
        path = package / name
        digest.update(name.encode() + b"\0")
        digest.update(path.read_bytes() if path.is_file() else b"<missing>")
        digest.update(b"\0")
    return digest.hexdigest()


def cache_directories(package: Path, sources=KERNEL_SOURCES, cache_dir: str = ""):
    """{directory: module names} where numba caches the kernels of ``sources``.

    The in-tree ``__pycache__`` of each module, or with ``NUMBA_CACHE_DIR`` the directory numba
    derives from it (``<cache_dir>/<parent>_<sha1 of the module's directory>``, as numba's
    ``UserProvidedCacheLocator`` does).
    """
    directories: dict[Path, set[str]] = {}
    for name in sources:
        source = (package / name).resolve()
        if cache_dir:
            parent = str(source.parent)
            where = Path(cache_dir) / f"{source.parent.name}_{hashlib.sha1(parent.encode()).hexdigest()}"
        else:
            where = source.parent / "__pycache__"
        directories.setdefault(where, set()).add(source.stem)
    return directories


def drop_stale_caches(package: Path, sources=KERNEL_SOURCES, cache_dir: str = "") -> int:
    """Delete cached kernels compiled from other sources than the current ones; returns how many.

    Directories that cannot be read or written (an installed, read-only package) are left
    alone: their sources cannot have been edited in place.
    """
    current = kernel_sources_digest(package, sources)
    removed = 0
    for directory, modules in cache_directories(package, sources, cache_dir).items():
        stamp = directory / STAMP_NAME
        try:
            if stamp.is_file() and stamp.read_text().strip() == current:
                continue
            directory.mkdir(parents=True, exist_ok=True)
            for cached in directory.iterdir():
                module = cached.name.split(".", 1)[0]
                if module in modules and cached.suffix in (".nbi", ".nbc"):
                    cached.unlink()
                    removed += 1
            stamp.write_text(current + "\n")
        except OSError:
            continue
    return removed


drop_stale_caches(Path(__file__).parent, cache_dir=os.environ.get("NUMBA_CACHE_DIR", ""))

jit = functools.partial(numba.njit, **JIT_OPTIONS)
parallel_jit = functools.partial(numba.njit, parallel=True, **JIT_OPTIONS)
prange = numba.prange
