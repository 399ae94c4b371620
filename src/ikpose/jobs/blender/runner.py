"""Run a Blender-side script (``bl_*.py`` in this folder) headless and read its JSON result.

``blender -b --factory-startup --python-exit-code 1 --python SCRIPT -- IN.json OUT.json``:
the script reads its payload from ``IN.json`` and writes its result to ``OUT.json``. Blender
is found by :func:`find_blender`: an explicit path (``--blender PATH``), else the
``IKPOSE_BLENDER`` environment variable, else ``blender`` on ``PATH`` (Debian's package,
which ``scripts/setup.sh`` installs). Every failure (not found, cannot start, exits with an
error, times out, writes no result) raises :class:`BlenderError` naming the executable and
the last lines Blender printed.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

from ikpose.errors import IkposeError

HERE = Path(__file__).resolve().parent
#: seconds a script may run before it is stopped
DEFAULT_TIMEOUT = 300.0


class BlenderError(IkposeError):
    """Blender could not be found, started, or did not finish its script."""


def find_blender(explicit: str | os.PathLike | None = None) -> str | None:
    """The Blender executable to use, or None when there is none. ``explicit`` (a path or a
    name on PATH) must exist: :class:`BlenderError` otherwise."""
    if explicit is not None and str(explicit) != "":
        found = shutil.which(str(explicit))
        if found is None:
            raise BlenderError(f"Blender executable {str(explicit)!r} not found or not executable")
        return found
    env = os.environ.get("IKPOSE_BLENDER")
    if env:
        found = shutil.which(env)
        if found is None:
            raise BlenderError(f"IKPOSE_BLENDER={env!r} is not an executable")
        return found
    return shutil.which("blender")


def require_blender(explicit: str | os.PathLike | None = None) -> str:
    """Like :func:`find_blender`, but a missing Blender is a :class:`BlenderError`."""
    exe = find_blender(explicit)
    if exe is None:
        raise BlenderError("Blender not found: install it (scripts/setup.sh installs Debian's 'blender'), "
                           "put it on PATH, set IKPOSE_BLENDER or pass --blender PATH")
    return exe


def _tail(text: str, n: int = 6) -> str:
    lines = [ln for ln in text.strip().splitlines() if ln.strip()]
    return " | ".join(lines[-n:])


def run_script(script: str | Path, payload: dict, *, blender: str | os.PathLike | None = None,
               timeout: float = DEFAULT_TIMEOUT) -> dict:
    """Run ``bl_<script>.py`` of this folder (a ``Path``: that Blender-side script, e.g. the
    solver benchmark's) in Blender with ``payload``; return the JSON object it wrote (with
    ``"_seconds"``: the wall time of the whole Blender run)."""
    exe = require_blender(blender)
    path = script if isinstance(script, Path) else HERE / f"bl_{script}.py"
    if not path.is_file():
        raise BlenderError(f"no Blender-side script {path.name}")
    with tempfile.TemporaryDirectory(prefix="ikpose-blender-") as tmp:
        src, dst = Path(tmp) / "in.json", Path(tmp) / "out.json"
        src.write_text(json.dumps(payload), encoding="utf-8")
        cmd = [exe, "-b", "--factory-startup", "--python-exit-code", "1", "--python", str(path), "--",
               str(src), str(dst)]
        t0 = time.perf_counter()
        try:
            proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout,
                                  env={**os.environ, "PYTHONDONTWRITEBYTECODE": "1"})
        except subprocess.TimeoutExpired:
            raise BlenderError(f"Blender ({exe}) did not finish {path.name} within {timeout:g} s") from None
        except OSError as exc:
            raise BlenderError(f"Blender ({exe}) failed to start: {exc.strerror or exc}") from None
        seconds = time.perf_counter() - t0
        if proc.returncode != 0:
            raise BlenderError(f"Blender ({exe}) failed to run {path.name} (exit status {proc.returncode}): "
                               f"{_tail(proc.stderr + proc.stdout) or 'no output'}")
        try:
            result = json.loads(dst.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            raise BlenderError(f"Blender ({exe}) ran {path.name} but wrote no result: "
                               f"{_tail(proc.stderr + proc.stdout) or 'no output'}") from None
    if not isinstance(result, dict):
        raise BlenderError(f"Blender ({exe}): {path.name} wrote {type(result).__name__}, not an object")
    if result.get("error"):
        raise BlenderError(f"Blender ({exe}), {path.name}: {result['error']}")
    result["_seconds"] = seconds
    return result
