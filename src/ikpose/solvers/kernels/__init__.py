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


def _drop_stale_cache() -> None:
    h = hashlib.sha256()
    for p in _SOURCES:
        try:
            h.update(p.read_bytes())
        except OSError:
            return
    digest = h.hexdigest()
    cache = _HERE / "__pycache__"
    stamp = cache / "ikpose-kernels.sha256"
    try:
        if stamp.read_text() == digest:
            return
    except OSError:
        pass
    try:
        cache.mkdir(exist_ok=True)
        for f in list(cache.glob("*.nbi")) + list(cache.glob("*.nbc")):
            f.unlink()
        stamp.write_text(digest)
    except OSError:  # a read-only install: numba keeps its cache elsewhere, per file
        pass


_drop_stale_cache()
