"""numba on-disk caching that notices changes in the kernels a compiled function calls.

numba's ``cache=True`` stamps a cached function with a hash of *its own* source file only.
The engine's loops inline kernels from many modules (model, bounds, filter, design,
closed loop); after an edit of, say, ``design/policies.py`` numba would silently load the
stale machine code. :func:`install` registers a cache locator, used for functions defined in
``uavisac.engine``, whose source stamp is the hash of the function's file *and* of every
kernel source of the ``uavisac`` package (:data:`KERNEL_PARTS`; hashes are memoised per
file mtime and size, so the stamp costs a few ``os.stat`` calls). Any edit of a kernel
recompiles the engine once;
a second run with unchanged sources loads the cache without compiling. A chunk loop built
around a user policy (``engine.montecarlo.chunk_loop``) also carries the hash of that
policy's source file (``__uavisac_stamp__``), so editing the policy recompiles its loop.
"""

from __future__ import annotations

import functools
import hashlib
import os
from pathlib import Path

from numba.core import caching, config

# numba >= 0.61 spells these without the leading underscore
_InTreeLocator = getattr(caching, "InTreeCacheLocator", None) or caching._InTreeCacheLocator

_PACKAGE_DIR = Path(__file__).resolve().parent.parent  # .../uavisac
_ENGINE_DIR = Path(__file__).resolve().parent


#: Parts of the package that hold kernels (what compiled engine code can inline).
KERNEL_PARTS = ("_jit.py", "params.py", "sym4.py", "model", "bounds", "estimation", "design",
                "simulation", "engine")


def package_sources() -> list[str]:
    """The kernel sources of the package, sorted (the dependencies of the engine kernels).

    The CLI, experiments and sweep packages are left out: compiled code never inlines them.
    """
    out = []
    for part in KERNEL_PARTS:
        p = _PACKAGE_DIR / part
        out += [p] if p.is_file() else [q for q in p.rglob("*.py") if "__pycache__" not in q.parts]
    return sorted(str(p) for p in out)


@functools.cache
def _hash_file(path: str, mtime_ns: int, size: int) -> bytes:
    with open(path, "rb") as fh:
        return hashlib.sha256(fh.read()).digest()


def package_stamp() -> bytes:
    """Hash over the contents of all package sources (memoised on mtime and size)."""
    h = hashlib.sha256()
    for path in package_sources():
        st = os.stat(path)
        h.update(path.encode())
        h.update(_hash_file(path, st.st_mtime_ns, st.st_size))
    return h.digest()


class PackageCacheLocator(_InTreeLocator):
    """In-tree (or ``NUMBA_CACHE_DIR``) cache, stamped with the package's kernel sources."""

    def __init__(self, py_func, py_file):
        super().__init__(py_func, py_file)
        # a loop built around a policy from outside the package carries its source hash
        self._extra_stamp = getattr(py_func, "__uavisac_stamp__", b"")
        if config.CACHE_DIR:
            self._cache_path = os.path.join(config.CACHE_DIR,
                                            self.get_suitable_cache_subpath(py_file))

    def get_source_stamp(self):
        return (super().get_source_stamp(), package_stamp(), self._extra_stamp)

    @classmethod
    def from_function(cls, py_func, py_file):
        try:
            inside = Path(py_file).resolve().is_relative_to(_ENGINE_DIR)
        except OSError:
            return None
        if not inside:
            return None
        return super().from_function(py_func, py_file)


def install() -> None:
    """Put :class:`PackageCacheLocator` first in numba's locator list (idempotent)."""
    classes = _impl_class()._locator_classes
    if PackageCacheLocator not in classes:
        classes.insert(0, PackageCacheLocator)


def _impl_class():
    # numba >= 0.61 names it CacheImpl (formerly _CacheImpl)
    return getattr(caching, "CacheImpl", None) or caching._CacheImpl
