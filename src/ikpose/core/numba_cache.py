"""A guard around numba's disk cache of the compiled kernels (``cache=True``; ``NUMBA_CACHE_DIR``).

numba reads its cache when a kernel is first called. A cache file cut short, emptied or
garbled (a killed run, a full disk, a bad copy) makes that read raise, and numba passes the
error on: every run would end in a traceback and never recompile. A full disk makes the
write after compiling raise the same way. :func:`install` wraps numba's ``Cache.load_overload``
and ``save_overload`` (the kernel files are not touched):

- an unreadable cache entry: the index of that kernel's cache is emptied (if it can be), the
  kernel is compiled, and one line on stderr says so;
- a cache that cannot be written: the kernel runs compiled in memory, one line says so;
- a miss (an empty cache: about a minute of compiling before the first solve): one line,
  "compiling ...", when stderr is a terminal (a log or a test's captured stderr stays clean).

Each line is said at most once per process. Installing is idempotent and imports numba: the
callers that load JIT kernels call it first (:func:`ikpose.core.fk`'s JIT path,
:func:`ikpose.solvers.aot.entry` without the ahead-of-time module, the batch kernels), so a
process on the ahead-of-time kernels never imports numba.
"""

from __future__ import annotations

import hashlib
import sys
from pathlib import Path

_SAID: set[str] = set()
_INSTALLED: list[bool] = []


def _say(key: str, line: str, *, only_on_terminal: bool = False) -> None:
    if key in _SAID:
        return
    stream = sys.stderr
    if only_on_terminal and not (hasattr(stream, "isatty") and stream.isatty()):
        return
    _SAID.add(key)
    try:
        print(f"ikpose: {line}", file=stream, flush=True)
    except (OSError, ValueError):  # a closed stderr must not stop a solve
        pass


def _reason(exc: BaseException) -> str:
    text = str(exc).splitlines()[0][:120] if str(exc) else ""
    return f"{type(exc).__name__}{': ' + text if text else ''}"


def install() -> None:
    """Wrap numba's cache loading and saving (see the module docstring). Safe to call often."""
    if _INSTALLED:
        return
    _INSTALLED.append(True)
    from numba.core.caching import Cache

    load, save = Cache.load_overload, Cache.save_overload

    def load_overload(self, sig, target_context):
        try:
            data = load(self, sig, target_context)
        except Exception as exc:  # noqa: BLE001 - any unreadable entry: compile instead
            _say("bad", f"numba's cache of the compiled kernels is unreadable ({_reason(exc)} in {self.cache_path}); "
                        "compiling them afresh (about a minute)")
            try:
                self.flush()  # an empty index: the compiled kernel is saved over the bad entry
            except Exception:  # noqa: BLE001 - a read-only or full disk: compile every run
                pass
            return None
        if data is None:
            _say("compiling", "compiling the numba kernels (the first run after an install or an upgrade; "
                              "about a minute, cached after)", only_on_terminal=True)
        return data

    def save_overload(self, sig, data):
        try:
            save(self, sig, data)
        except Exception as exc:  # noqa: BLE001 - a full disk, a read-only cache folder
            _say("unsaved", f"cannot write numba's cache of the compiled kernels ({_reason(exc)} in "
                            f"{self.cache_path}); they run compiled in memory and compile again next time")

    load_overload.__wrapped__ = load
    save_overload.__wrapped__ = save
    Cache.load_overload = load_overload
    Cache.save_overload = save_overload


def drop_stale(cache: Path, stem: str, sources: list[Path]) -> None:
    """Delete ``cache/<stem>.*`` (numba's entries of the module ``stem``) unless the hash of
    ``sources`` (the module and the files of its callees) is the one stamped beside them.

    numba checks a cache entry against its own file only; a changed callee in another file
    would otherwise run stale code. A read-only cache folder is left as it is."""
    h = hashlib.sha256()
    try:
        for p in sources:
            h.update(p.read_bytes())
    except OSError:
        return
    stamp = cache / f"{stem}.sha256"
    try:
        if stamp.read_text() == h.hexdigest():
            return
    except OSError:
        pass
    try:
        cache.mkdir(exist_ok=True)
        for f in list(cache.glob(f"{stem}.*.nbi")) + list(cache.glob(f"{stem}.*.nbc")):
            f.unlink(missing_ok=True)
        stamp.write_text(h.hexdigest())
    except OSError:
        pass
