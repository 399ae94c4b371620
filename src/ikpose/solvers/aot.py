"""The serial kernels compiled ahead of time (``python -m ikpose.solvers.aot``), and the
entry points the solvers call: the extension's when it is built and fresh, else the JIT's.

The build (numba.pycc, deprecated in numba but present in 0.68) compiles the exported entry
points and every kernel they call as one module for this machine's CPU (``target_cpu =
"host"``, numba's default flags: no fastmath), so its numbers are the JIT's bit for bit
(``tests/test_aot.py``). It writes ``core/__pycache__/ikpose_aot*.so`` and then its stamp
(:mod:`ikpose.core.aot_loader`). The batch kernels stay JIT: they release the GIL for
threads, which pycc's wrappers do not.
"""

from __future__ import annotations

import os
import shutil
import sys
import tempfile
import time
import warnings
from pathlib import Path

from ikpose.core import aot_loader

_ENTRIES: dict = {}


def entry(name: str):
    """The entry point ``name`` of :mod:`ikpose.solvers.kernels.run` (``run``,
    ``evaluate_entry``, ``numeric_entry``): compiled ahead of time if built, else the JIT's."""
    f = _ENTRIES.get(name)
    if f is None:
        f = aot_loader.entry(name)
        if f is None:
            from ikpose.core import numba_cache

            numba_cache.install()  # before the first JIT kernel loads: a broken disk cache means compiling
            from ikpose.solvers.kernels import run as jit

            f = getattr(jit, name)
        _ENTRIES[name] = f
    return f


def _exports():
    """``{name: (python function, numba signature)}`` of the extension."""
    from numba import types as T

    from ikpose.core.fk_kernels import fk_one
    from ikpose.solvers.kernels.run import evaluate_entry, numeric_entry, run

    i1, f1 = T.Array(T.int64, 1, "C"), T.Array(T.float64, 1, "C")
    f2 = T.Array(T.float64, 2, "C")
    i2_ro, f2_ro = T.Array(T.int64, 2, "C", readonly=True), T.Array(T.float64, 2, "C", readonly=True)
    return {
        "run": (run, T.int64(i1, f1, f2, f1, f1, f1, f1, f1, T.int64, f1, f1)),
        "evaluate_entry": (evaluate_entry, T.float64(i1, f1, f2, f1, f1, f1, f2, f1, f2)),
        "numeric_entry": (numeric_entry, T.none(i1, f1, f2, f1, f1, f1, f2, T.float64)),
        "fk_one": (fk_one, T.none(i2_ro, f2_ro, f1, f1, f2)),
    }


def build(folder: Path = aot_loader.FOLDER) -> float:
    """Compile the extension into ``folder`` (its stamp written last); returns the seconds."""
    from numba.pycc.cc import CC

    t0 = time.perf_counter()
    stamp = aot_loader.stamp()
    folder.mkdir(parents=True, exist_ok=True)
    (folder / aot_loader.STAMP.name).unlink(missing_ok=True)
    with tempfile.TemporaryDirectory(prefix="ikpose-aot-", dir=folder) as tmp, warnings.catch_warnings():
        warnings.simplefilter("ignore")  # pycc's deprecation notice
        cc = CC(aot_loader.NAME)
        cc.output_dir = tmp
        cc.target_cpu = "host"
        for name, (fn, sig) in _exports().items():
            cc.export(name, sig)(fn.py_func)
        cc.compile()
        built = next(Path(tmp).glob(f"{aot_loader.NAME}*"))
        os.replace(built, folder / built.name)
    if stamp is not None:
        (folder / aot_loader.STAMP.name).write_text(stamp)
    return time.perf_counter() - t0


def main() -> int:
    """Build the extension; one line on failure (the JIT is used then)."""
    try:
        seconds = build()
    except Exception as exc:  # noqa: BLE001 - no compiler, no pycc: the JIT still works
        print(f"ikpose: the ahead-of-time kernels were not built ({type(exc).__name__}: {exc}); "
              "the JIT kernels are used", file=sys.stderr)
        return 1
    print(f"ikpose: built the ahead-of-time kernels in {seconds:.1f} s ({aot_loader.extension_path()})")
    return 0


if __name__ == "__main__":
    if shutil.which(os.environ.get("CC", "cc")) is None and shutil.which("gcc") is None:
        print("ikpose: no C compiler found: the ahead-of-time kernels need one", file=sys.stderr)
        raise SystemExit(1)
    raise SystemExit(main())
