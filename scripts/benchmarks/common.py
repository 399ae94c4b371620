"""What every benchmark suite shares: timing (median, p95), the machine and its load, the
commit, where the shared data is, and Markdown tables.

Figures are medians over many repetitions; compare ratios within one run, not figures across
runs (the machines are shared, the load is printed with every run)."""

from __future__ import annotations

import math
import os
import platform
import statistics
import subprocess
import time
from collections.abc import Callable, Sequence
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

#: every measurement is taken on this clock
clock = time.perf_counter


def timed(fn: Callable[[], object], *, repeat: int, number: int = 1) -> list[float]:
    """Seconds per call of ``fn``: ``repeat`` samples, each the mean over ``number`` calls."""
    out = []
    for _ in range(repeat):
        t0 = clock()
        for _ in range(number):
            fn()
        out.append((clock() - t0) / number)
    return out


def median_time(fn: Callable[[], object], *, repeat: int, number: int = 1) -> float:
    """The median of :func:`timed` (seconds per call)."""
    return statistics.median(timed(fn, repeat=repeat, number=number))


def p95(samples: Sequence[float]) -> float:
    """The 95th percentile (nearest rank) of ``samples``."""
    s = sorted(samples)
    return s[min(len(s) - 1, max(0, math.ceil(0.95 * len(s)) - 1))] if s else math.nan


def summary(samples: Sequence[float]) -> dict:
    """``{"median", "p95", "n"}`` of ``samples`` (in their own unit)."""
    return {"median": statistics.median(samples) if samples else math.nan, "p95": p95(samples), "n": len(samples)}


def commit() -> str:
    """The checkout's short commit (with ``+`` when the tree has changes), or ``unknown``."""
    try:
        head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"], capture_output=True,
                              text=True, timeout=10).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(ROOT), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=10).stdout.strip()
    except (OSError, subprocess.TimeoutExpired):
        return "unknown"
    return (head + ("+" if dirty else "")) if head else "unknown"


def load() -> list[float]:
    """The 1, 5 and 15-minute load averages."""
    return [round(x, 2) for x in os.getloadavg()]


def machine() -> dict:
    """The machine a run is measured on: cores, Python, numpy, numba, ikpose, the load."""
    import numba
    import numpy as np

    import ikpose

    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"cpu": cpu, "cpus": os.cpu_count(), "python": platform.python_version(), "numpy": np.__version__,
            "numba": numba.__version__, "ikpose": ikpose.__version__, "load": load()}


def stamp() -> dict:
    """Commit, date and machine of a run (what ``docs/benchmarks.md`` prints above each suite)."""
    return {"commit": commit(), "date": time.strftime("%Y-%m-%d %H:%M %Z"), "machine": machine()}


def mocap() -> Path:
    """The shared mocap folder: ``IKPOSE_MOCAP`` or ``../shared/mocap`` beside the checkout."""
    return Path(os.environ.get("IKPOSE_MOCAP", ROOT.parent / "shared" / "mocap"))


def library() -> Path:
    """The shared CMU library: ``IKPOSE_LIBRARY`` or ``cmu-library`` beside the mocap folder."""
    return Path(os.environ.get("IKPOSE_LIBRARY", mocap().parent / "cmu-library"))


def fmt(v, digits: int = 3) -> str:
    """A figure with ``digits`` significant digits (``-`` for None or NaN)."""
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "-"
    if isinstance(v, int):
        return f"{v:,}"
    return f"{v:.{digits}g}" if abs(v) < 10**digits else f"{v:,.0f}"


def markdown(header: Sequence[str], rows: Sequence[Sequence[object]]) -> str:
    """A Markdown table (cells formatted by :func:`fmt` unless they are strings)."""
    def cell(c):
        return c if isinstance(c, str) else fmt(c)

    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    return "\n".join(lines + ["| " + " | ".join(cell(c) for c in r) + " |" for r in rows])


def write_json(path, data) -> None:
    """A suite's numbers as JSON at ``path`` (strict: NaN as null), written whole."""
    from ikpose.formats.textio import atomic_write_text, json_dumps

    atomic_write_text(path, json_dumps(data) + "\n")


def emit_json(where, data) -> None:
    """``--json WHERE``: ``-`` prints the numbers on stdout (the tables went to stderr), a path
    writes them there (:func:`write_json`), nothing does nothing."""
    if where == "-":
        from ikpose.formats.textio import json_dumps

        print(json_dumps(data))
    elif where:
        write_json(where, data)


def skeleton_files() -> list[Path]:
    """Every ASF and BVH of the shared mocap folder (none when it is absent)."""
    m = mocap()
    return sorted(m.glob("*/*.asf")) + sorted(m.glob("*/*.bvh")) if m.is_dir() else []
