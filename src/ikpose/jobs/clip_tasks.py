"""One clip's work for the folder runner: clean it, export it as BVH, or its positions as .npz.

Each task reads its input, computes, writes its output atomically
(:func:`ikpose.formats.textio.atomic_write_bytes`) and returns a row for the summary. The same
bytes come out whichever process or machine runs it: nothing in an output depends on the time,
the host or the number of threads (the .npz's zip entries carry a fixed date).
"""

from __future__ import annotations

import io
import os
import time
import zipfile
from dataclasses import dataclass

import numpy as np

from ikpose.errors import IkposeError, UsageError

#: the kinds of work and the suffix of their outputs (None: the input's own)
KINDS = {"clean": None, "export": ".bvh", "fk": ".npz"}
#: CMU's frame rate, the AMC's when nothing else says
DEFAULT_FPS = 120.0


@dataclass(frozen=True)
class Item:
    """One clip to do: ``name`` its path relative to the input folder, ``source`` the motion
    file, ``skeleton`` its skeleton (the ASF; None for a BVH), ``output`` where the result
    goes, ``problem`` why it cannot be done (no skeleton found), or None."""

    name: str
    source: str
    skeleton: str | None
    output: str
    problem: str | None = None


def fps_of(motion, fps: float | None) -> float:
    """The clip's frame rate: ``fps`` if given, a BVH's own, else :data:`DEFAULT_FPS`."""
    if fps:
        return float(fps)
    ft = float(getattr(motion, "frame_time", 0.0) or 0.0)
    return 1.0 / ft if ft > 0 else DEFAULT_FPS


def load_clip(item: Item):
    """``(skeleton, motion)`` of an item (an AMC with its ASF, or a BVH)."""
    from ikpose.formats.bvh_skeleton import own_motion
    from ikpose.formats.loading import is_bvh, load_motion, load_skeleton

    if is_bvh(item.source):
        skel = load_skeleton(item.source)
        return skel, own_motion(skel)
    skel = load_skeleton(item.skeleton)
    return skel, load_motion(item.source, skel)


def npz_bytes(arrays: dict) -> bytes:
    """An uncompressed .npz of ``arrays`` whose bytes depend only on the arrays (fixed entry dates)."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_STORED) as z:
        for name, a in arrays.items():
            info = zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0))
            data = io.BytesIO()
            np.lib.format.write_array(data, np.require(a, requirements="C"), allow_pickle=False)
            z.writestr(info, data.getvalue())
    return buf.getvalue()


def cleaned_text(out: str, skel, motion, poses, fps: float) -> str:
    """The cleaned clip as the text of ``out``'s format (``.bvh``, else AMC with the clip's
    frame numbers)."""
    from ikpose.formats.amc import format_amc
    from ikpose.formats.bvh import format_bvh
    from ikpose.formats.bvh_export import skeleton_to_bvh
    from ikpose.formats.loading import is_bvh

    if is_bvh(out):
        return format_bvh(skeleton_to_bvh(skel, poses, frame_time=1.0 / fps))
    return format_amc(skel, poses, frame_numbers=motion.frame_numbers,
                      comment="cleaned by ikpose clean (foot skate removed)")


def _clean(item: Item, skel, motion, options: dict) -> dict:
    from ikpose.anim.cleanup import clean_clip

    fps = fps_of(motion, options.get("fps"))
    res = clean_clip(skel, motion.poses, fps, options.get("settings"), measures=False)
    t0 = time.perf_counter()
    _write(item.output, cleaned_text(item.output, skel, motion, res.poses, fps).encode("utf-8"))
    s = res.summary()
    times = dict(res.times, write_ms=(time.perf_counter() - t0) * 1e3)
    return {"contacts": s["contacts"], "sliding_before_mm": s["sliding_before_mm"],
            "sliding_after_mm": s["sliding_after_mm"], "stages": times, "solved_frames": s["solved_frames"]}


def _export(item: Item, skel, motion, options: dict) -> dict:
    from ikpose.formats.bvh import format_bvh
    from ikpose.formats.bvh_export import skeleton_to_bvh

    fps = fps_of(motion, options.get("fps"))
    scale = skel.metres_per_unit if options.get("scale") == "m" else 1.0
    _write(item.output, format_bvh(skeleton_to_bvh(skel, motion.poses, frame_time=1.0 / fps, scale=scale))
           .encode("utf-8"))
    return {}


def _fk(item: Item, skel, motion, options: dict) -> dict:
    from ikpose.core.fk import forward_kinematics

    fk = forward_kinematics(skel, motion.poses)
    scale = skel.metres_per_unit if options.get("units") == "m" else 1.0
    order = list(skel.file_order)
    starts = np.asarray(fk.starts)[:, order] * scale
    ends = np.asarray(fk.ends)[:, order] * scale
    if not (np.isfinite(starts).all() and np.isfinite(ends).all()):
        raise IkposeError(f"{item.source}: a bone position is not a finite number")
    _write(item.output, npz_bytes({"frames": np.asarray(motion.frame_numbers, np.int64), "starts": starts,
                                   "ends": ends, "bones": np.array([skel.names[b] for b in order]),
                                   "units": np.array(options.get("units") or "file")}))
    return {}


def _write(path: str, data: bytes) -> None:
    from ikpose.formats.textio import atomic_write_bytes

    os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
    atomic_write_bytes(path, data, fsync=False)


_TASKS = {"clean": _clean, "export": _export, "fk": _fk}


def single_threaded() -> None:
    """Make this process's batches use one thread (a pool runs one process per core)."""
    from ikpose.solvers.batch import THREADS_ENV, threads

    if os.environ.get(THREADS_ENV) != "1":
        os.environ[THREADS_ENV] = "1"
        threads.cache_clear()


def run_item(kind: str, item: Item, options: dict) -> dict:
    """Do ``kind`` for ``item``: its summary row (``file``, ``frames``, ``status`` ok or error,
    ``error`` the one-line reason, ``time_s``, and the task's numbers). Never raises for a bad
    file: the row says what was wrong."""
    if options.get("single_thread", True):
        single_threaded()
    t0 = time.perf_counter()
    row = {"file": item.name, "output": os.path.basename(item.output), "frames": None, "status": "ok", "error": ""}
    try:
        if kind not in _TASKS:
            raise UsageError(f"unknown folder task {kind!r}")
        if item.problem:
            raise IkposeError(item.problem)
        t1 = time.perf_counter()
        skel, motion = load_clip(item)
        read_ms = (time.perf_counter() - t1) * 1e3
        if motion is None or len(motion) == 0:
            raise IkposeError(f"{item.source}: the motion has no frames")
        row["frames"] = int(len(motion))
        extra = _TASKS[kind](item, skel, motion, options)
        stages = extra.pop("stages", {})
        row.update(extra)
        row["stages"] = {"read_ms": read_ms, **stages}
    except IkposeError as exc:
        row.update(status="error", error=str(exc).replace("\n", " "))
    except (OSError, ValueError, MemoryError) as exc:  # an unreadable file, a broken one
        row.update(status="error", error=f"{item.source}: {type(exc).__name__}: {exc}".replace("\n", " "))
    row["time_s"] = time.perf_counter() - t0
    return row
