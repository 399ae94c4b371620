"""The kernels compiled ahead of time (numba.pycc, by :mod:`ikpose.solvers.aot`), if built.

An extension module ``ikpose_aot`` in ``core/__pycache__/`` holds the serial entry points
(one pose's FK, the solve loop, the evaluation entries) compiled for this machine's CPU.
Loading it imports no numba: a new process skips numba's typing set-up and the loading of
the JIT cache (about half a second). It is used only when its stamp matches: the hash of the
kernels' sources, the numba and Python versions and this CPU (a changed kernel means the JIT
until the next build). ``IKPOSE_AOT=0`` in the environment turns it off.
"""

from __future__ import annotations

import hashlib
import importlib.machinery
import importlib.util
import os
import platform
import sys
from pathlib import Path

_CORE = Path(__file__).resolve().parent
_PACKAGE = _CORE.parent
#: the folder of the extension and its stamp
FOLDER = _CORE / "__pycache__"
NAME = "ikpose_aot"
STAMP = FOLDER / f"{NAME}.stamp"
_LOADED: list = []


def sources() -> list[Path]:
    """The files whose code the extension holds."""
    core = [_CORE / n for n in ("kernels.py", "fk_kernels.py", "packed_columns.py")]
    return sorted((_PACKAGE / "solvers" / "kernels").glob("*.py")) + core


def _cpu() -> str:
    try:
        text = Path("/proc/cpuinfo").read_text()
        lines = [ln for ln in text.splitlines() if ln.startswith(("model name", "flags"))]
        return hashlib.sha256("\n".join(sorted(set(lines))).encode()).hexdigest()[:16]
    except OSError:
        return platform.processor() or platform.machine()


def _numba_version() -> str | None:
    """numba's installed version, from its ``numba-<version>.dist-info`` folder beside the
    package (``importlib.metadata`` costs 40 ms of imports; numba itself is not imported)."""
    spec = importlib.util.find_spec("numba")
    if spec is None or not spec.submodule_search_locations:
        return None
    site = Path(next(iter(spec.submodule_search_locations))).parent
    found = sorted(site.glob("numba-*.dist-info"))
    if len(found) == 1:
        return found[0].name[len("numba-"):-len(".dist-info")]
    from importlib import metadata  # an unusual layout: ask the slower way

    try:
        return metadata.version("numba")
    except metadata.PackageNotFoundError:
        return None


def stamp() -> str | None:
    """The stamp a build for these sources, this numba, this Python and this CPU carries."""
    h = hashlib.sha256()
    try:
        for p in sources():
            h.update(p.read_bytes())
    except OSError:
        return None
    numba_version = _numba_version()
    if numba_version is None:
        return None
    return f"{h.hexdigest()} numba {numba_version} python {sys.version.split()[0]} cpu {_cpu()}"


def extension_path() -> Path | None:
    """The built extension's file, or None."""
    for suffix in importlib.machinery.EXTENSION_SUFFIXES:
        p = FOLDER / f"{NAME}{suffix}"
        if p.is_file():
            return p
    return None


def module():
    """The extension module, or None (not built, stale, turned off or unloadable)."""
    if _LOADED:
        return _LOADED[0]
    mod = None
    path = extension_path()
    if os.environ.get("IKPOSE_AOT") != "0" and path is not None:
        try:
            fresh = STAMP.read_text() == stamp()
        except OSError:
            fresh = False
        if fresh:
            try:
                spec = importlib.util.spec_from_file_location(NAME, path)
                if spec is not None and spec.loader is not None:
                    mod = importlib.util.module_from_spec(spec)
                    spec.loader.exec_module(mod)
            except (ImportError, OSError):
                mod = None
    _LOADED.append(mod)
    return mod


def entry(name: str):
    """The compiled-ahead entry point ``name`` or None."""
    mod = module()
    return None if mod is None else getattr(mod, name, None)
