"""Keeping numba's on-disk cache honest, without importing numba.

numba keys a cached kernel on the timestamp of the file that defines it, not on the helpers it
inlines from other modules (``fastmath``'s sin, cos and tanh into the SIMD kernels) nor on the
module constants it freezes (``drivers.DEGENERATE_SPEED``): after an edit to one of those, the
old machine code kept running, and once gave wrong coverage maps. So :mod:`dep_arm.numerics.jit` hashes
the kernels' sources together at import and deletes cached kernels compiled from other sources
before any is loaded. :func:`numba_cache_dir` is also what the CLI's "compiling" notice checks,
which must not import numba.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

#: The package's files that the compiled kernels depend on (relative to the package): the
#: ones that define kernels, and the ones whose constants kernels freeze at compile time.
KERNEL_SOURCES = (
    "numerics/jit.py",
    "dep.py",
    "dep_kernel.py",
    "drivers.py",
    "numerics/fastmath.py",
    "engine/scalar.py",
    "engine/simd/__init__.py",
    "engine/simd/circle.py",
    "engine/simd/inputs.py",
    "engine/simd/kinematics.py",
    "engine/simd/lanes.py",
    "engine/simd/reach.py",
    "engine/simd/stages.py",
    "kinematics/chain.py",
    "engine/scalar_coverage.py",
    "engine/simd/coverage.py",
    "engine/simd/dep_only.py",
    "engine/simd/noise.py",
    "engine/simd/replay.py",
    "engine/simd/replay_stages.py",
    "engine/null_models.py",
    "rules.py",
    "body/dynamics.py",
    "body/kernel.py",
    "body/model.py",
    "envs/_kernel.py",
    "census/kernel.py",
)
#: The dep_arm package folder, which KERNEL_SOURCES are relative to.
PACKAGE = Path(__file__).resolve().parent.parent
#: Written next to the cached kernels: the digest of the sources they were compiled from.
STAMP_NAME = "dep_arm-kernel-sources.sha256"
#: Also there: the joint counts an engine has compiled for (search.note_compiled), dropped with them.
COMPILED_STAMP_PREFIX = "dep_arm-compiled-"


def kernel_sources_digest(package: Path, sources=KERNEL_SOURCES) -> str:
    """SHA-256 over the names and bytes of the kernels' source files (missing ones count too)."""
    digest = hashlib.sha256()
    for name in sources:
        path = package / name
        digest.update(name.encode() + b"\0")
        digest.update(path.read_bytes() if path.is_file() else b"<missing>")
        digest.update(b"\0")
    return digest.hexdigest()


def numba_cache_dir(source: Path, cache_dir: str = "") -> Path:
    """Where numba caches the kernels defined in file ``source``: its in-tree ``__pycache__``,
    or with ``NUMBA_CACHE_DIR`` = ``cache_dir`` the directory numba derives from it
    (``<cache_dir>/<parent>_<sha1 of the module's directory>``, as numba's
    ``UserProvidedCacheLocator`` does)."""
    parent = Path(source).resolve().parent
    if cache_dir:
        return Path(cache_dir) / f"{parent.name}_{hashlib.sha1(str(parent).encode()).hexdigest()}"
    return parent / "__pycache__"


def cache_directories(package: Path, sources=KERNEL_SOURCES, cache_dir: str = ""):
    """{directory: module names} where numba caches the kernels of ``sources``."""
    directories: dict[Path, set[str]] = {}
    for name in sources:
        source = package / name
        directories.setdefault(numba_cache_dir(source, cache_dir), set()).add(source.stem)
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
                elif cached.name.startswith(COMPILED_STAMP_PREFIX):  # search.note_compiled's joint counts
                    cached.unlink()
            stamp.write_text(current + "\n")
        except OSError:
            continue
    return removed
