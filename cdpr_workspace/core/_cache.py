"""Numba's on-disk cache, keyed on the core's source so that it can never go stale.

Numba checks a cached kernel against its own file only: a kernel that calls (or
inlines) one from another module, or reads a constant defined there, keeps the
old code after that module changes.  So the cache lives in a folder named by a
hash of every source file of `core`: any edit there starts a fresh cache, and an
unchanged tree reuses it.  Inside it, kernels are filed by their module's path within
the core, not by the absolute path Numba would use, so every copy of the same sources
(a colcon install space, a clean clone, a worktree) loads the kernels compiled once.
A user's own NUMBA_CACHE_DIR is respected (and Numba's own locators are used then).
"""

from __future__ import annotations

import hashlib
import os
import pathlib

import numba
from numba.core.caching import CacheImpl, UserProvidedCacheLocator

CORE = pathlib.Path(__file__).resolve().parent


def source_hash() -> str:
    """Hash of the names and contents of every Python file of the core."""
    digest = hashlib.sha256()
    for path in sorted(CORE.rglob("*.py")):
        digest.update(path.relative_to(CORE).as_posix().encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def cache_root() -> pathlib.Path:
    """Base folder of the kernel caches: CDPR_WORKSPACE_CACHE, else the user's cache folder."""
    if os.environ.get("CDPR_WORKSPACE_CACHE"):
        return pathlib.Path(os.environ["CDPR_WORKSPACE_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return pathlib.Path(base) / "cdpr_workspace"


def configure_cache() -> str | None:
    """Point Numba's cache at the folder of this source tree; must run before any kernel is defined.

    Returns the folder, or None when the user set NUMBA_CACHE_DIR.
    """
    if os.environ.get("NUMBA_CACHE_DIR"):
        return None
    folder = os.fspath(cache_root() / f"numba-{source_hash()}")
    numba.config.CACHE_DIR = folder
    others = numba.config.CACHE_LOCATOR_CLASSES or ",".join(c.__name__ for c in CacheImpl._locator_classes)
    numba.config.CACHE_LOCATOR_CLASSES = f"{__name__}.CoreCacheLocator,{others}"  # Numba's own after ours
    return folder


class CoreCacheLocator(UserProvidedCacheLocator):
    """Numba's locator for the configured cache folder, filing a core kernel under its module's folder within
    the core rather than under its absolute path; for functions defined elsewhere, the next locator."""

    def __init__(self, py_func, py_file):
        super().__init__(py_func, py_file)
        inner = pathlib.Path(py_file).resolve().parent.relative_to(CORE)
        self._cache_path = os.path.join(numba.config.CACHE_DIR, "_".join(("core", *inner.parts)))

    @classmethod
    def from_function(cls, py_func, py_file):
        if not numba.config.CACHE_DIR or not pathlib.Path(py_file).resolve().is_relative_to(CORE):
            return None
        return super().from_function(py_func, py_file)
