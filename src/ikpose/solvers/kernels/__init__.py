"""The compiled (numba) kernels of the solvers: linear algebra, goal terms, one iteration
of each method, and the solve loop. Python never loops over iterations.

numba caches each compiled function on disk beside its source and invalidates that cache
when *its own* file changes, not when a function it calls (in another file) changes. The
kernels here call each other across files and call :mod:`ikpose.core.kernels`, so on
import this package compares a hash of all those sources with the one stamped next to the
cache, and drops the stale cache files when they differ (an edit, a partial upgrade).
"""

from __future__ import annotations

import hashlib
from pathlib import Path

_HERE = Path(__file__).resolve().parent
_SOURCES = sorted(_HERE.glob("*.py")) + [_HERE.parents[1] / "core" / "kernels.py"]


_CACHE = _HERE / "__pycache__"
_WARM = _CACHE / "ikpose-kernels.warm"


def _digest() -> str | None:
    h = hashlib.sha256()
    for p in _SOURCES:
        try:
            h.update(p.read_bytes())
        except OSError:
            return None
    return h.hexdigest()


def _warm_key() -> str:
    import sys

    import numba

    return f"{_digest()} numba {numba.__version__} python {sys.version.split()[0]}"


def cache_is_warm() -> bool:
    """Whether a warm-up (:mod:`ikpose.solvers.warmup`) completed with these sources, this
    numba and this Python, so loading the kernels reads the disk cache and compiles nothing."""
    try:
        return _WARM.read_text() == _warm_key()
    except OSError:
        return False


def mark_warm() -> None:
    """Record that the cache holds every kernel (called at the end of a warm-up)."""
    try:
        _WARM.write_text(_warm_key())
    except OSError:
        pass


def _drop_stale_cache() -> None:
    digest = _digest()
    if digest is None:
        return
    cache = _CACHE
    stamp = cache / "ikpose-kernels.sha256"
    try:
        if stamp.read_text() == digest:
            return
    except OSError:
        pass
    try:
        cache.mkdir(exist_ok=True)
        for f in list(cache.glob("*.nbi")) + list(cache.glob("*.nbc")) + [_WARM]:
            f.unlink(missing_ok=True)
        stamp.write_text(digest)
    except OSError:  # a read-only install: numba keeps its cache elsewhere, per file
        pass


_drop_stale_cache()
