"""numba's cache is keyed on each kernel's own file: dep_arm.numerics.kernel_cache drops kernels whose sources
changed."""

from __future__ import annotations

import hashlib
from pathlib import Path

from dep_arm.numerics import kernel_cache as _kernel_cache

SOURCES = ("maths.py", "kernels/engine.py")


def make_package(root):
    (root / "kernels").mkdir(parents=True)
    (root / "maths.py").write_text("def fast_tanh(x): ...\n")
    (root / "kernels" / "engine.py").write_text("from maths import fast_tanh\n")
    cache = root / "kernels" / "__pycache__"
    cache.mkdir()
    return cache


def cached_kernels(cache):
    names = ("engine.block-10.py311.nbi", "engine.block-10.py311.1.nbc", "other.kernel-3.py311.nbi",
             "engine.cpython-311.pyc")
    for name in names:
        (cache / name).write_bytes(b"x")
    return names


def test_an_edit_to_an_inlined_helper_drops_the_kernels_compiled_from_the_old_source(tmp_path):
    cache = make_package(tmp_path)
    _kernel_cache.drop_stale_caches(tmp_path, SOURCES)
    cached_kernels(cache)
    assert _kernel_cache.drop_stale_caches(tmp_path, SOURCES) == 0  # same sources: every kernel kept
    assert len(list(cache.iterdir())) == 5

    (tmp_path / "maths.py").write_text("def fast_tanh(x): return x\n")  # not the file of the kernel
    assert _kernel_cache.drop_stale_caches(tmp_path, SOURCES) == 2
    kept = sorted(p.name for p in cache.iterdir())
    # Only the engine's numba files go: another module's cache and Python's bytecode stay.
    assert kept == sorted(["engine.cpython-311.pyc", "other.kernel-3.py311.nbi", _kernel_cache.STAMP_NAME])
    assert ((cache / _kernel_cache.STAMP_NAME).read_text().strip()
            == _kernel_cache.kernel_sources_digest(tmp_path, SOURCES))


def test_the_digest_covers_every_source_and_its_name(tmp_path):
    make_package(tmp_path)
    before = _kernel_cache.kernel_sources_digest(tmp_path, SOURCES)
    (tmp_path / "kernels" / "engine.py").write_text("from maths import fast_tanh  # edited\n")
    assert _kernel_cache.kernel_sources_digest(tmp_path, SOURCES) != before
    assert (_kernel_cache.kernel_sources_digest(tmp_path, SOURCES[::-1])
            != _kernel_cache.kernel_sources_digest(tmp_path, SOURCES))


def test_a_user_cache_directory_is_the_one_numba_derives_from_the_module_path(tmp_path):
    make_package(tmp_path)
    where = _kernel_cache.cache_directories(tmp_path, SOURCES, cache_dir=str(tmp_path / "nbcache"))
    module_dir = (tmp_path / "kernels").resolve()
    expected = tmp_path / "nbcache" / f"kernels_{hashlib.sha1(str(module_dir).encode()).hexdigest()}"
    assert where[expected] == {"engine"}


def test_numba_locates_the_package_caches_where_they_are_checked():
    """Ties the check to numba's own locator: if numba moves its cache, this fails."""
    from numba.core.caching import InTreeCacheLocator, UserProvidedCacheLocator

    from dep_arm.numerics import fastmath

    py_file = fastmath.__file__
    package = _kernel_cache.PACKAGE
    in_tree = InTreeCacheLocator(fastmath.fast_tanh.py_func, py_file).get_cache_path()
    assert Path(in_tree) in _kernel_cache.cache_directories(package)
    subpath = UserProvidedCacheLocator.get_suitable_cache_subpath(py_file)
    assert Path("/tmp/nb") / subpath in _kernel_cache.cache_directories(package, cache_dir="/tmp/nb")


def test_the_kernel_sources_exist():
    package = _kernel_cache.PACKAGE
    assert all((package / name).is_file() for name in _kernel_cache.KERNEL_SOURCES)
