"""The ``--state-out`` JSON file (pure: no GL). Its shape is a contract (end-to-end tests
read it)::

    {"window": [width, height],                 # window size in screen pixels
     "effector": bone name or null,
     "solver": registry name ("ccd" | "jacobian" | "dls" | ...),
     "method": UI method key ("jacobian-numeric", ...),
     "mode": "converge" | "incremental",
     "settings": {IKSettings fields; enums as strings, None as null},
     "goals": [{"bone": name, "kind": "position" | "orientation" | "aim", "target": [x, y, z] or null,
                "pinned": bool, "weight": w, "chain": "limb" | "root" | n,
                "pole": [x, y, z] or null (in use: placed or automatic), "pole_auto": bool,
                "pole_pixel": [px, py] or null, "twist": degrees, "orientation": 3x3 or null}],
                                       # "goals": the handles (AppState.handles); the key stays for scripts
     "posing": {"aids": bool, "prior": bool, "root": "none" | "translate" | "rotate" | "both", "symmetric": bool,
                "posture": w, "preferred": {dof: radians}, "stiffness": {bone: s}, "notes": [...]},
     "pose": {"root": [...], "bones": {name: [degrees in ASF dof order]}},   # as `ikpose solve`
     "bones": {name: {"end": [x, y, z], "pixel": [px, py]}},  # window pixels, origin top-left
     "viewport": [x, y, w, h],                  # window rect of the (first) 3D view, top-left origin
     "hover": name or null, "dragging": bool,
     "stats": {"iterations", "total_iterations", "error", "reason", "time_ms", "converged"},
     "compare": {"enabled": bool, "runs": [{"method", "aids", "iterations", "error", "time_ms"}]},
     "undo": {"undo": n, "redo": n}, "skeleton": path, "motion": path or null, "frame": n or null,
     "messages": [last few error / info texts], "fps": f, "frame_count": n, "version": n,
     "timeline": null or {"frame", "first", "last", "fps", "playing", "loop", "onion", "auto_key",
                  "keys": [frames], "interpolations": [...], "blends": [...],
                  "constraints": [{"kind", "bone", "frames", "blend"}], "base", "path", "rebaked"},
     "ui": {the GUI panels' own fields: record fps, paths, ...}}   # written by the GUI (app/gui/outputs.py)

It is written atomically: a temporary file in the same directory, then ``os.replace``.
"""

from __future__ import annotations

import dataclasses
import math
from enum import Enum

import numpy as np

from ikpose.app.state import AppState
from ikpose.app.timeline import timeline_json
from ikpose.app.view import bone_pixels, view_rects
from ikpose.errors import IkposeError
from ikpose.formats.amc import pose_json
from ikpose.formats.textio import atomic_write_text, json_dumps
from ikpose.solvers import warmup
from ikpose.solvers.methods import get_method


def _plain(v):
    if isinstance(v, Enum):
        return v.value
    if isinstance(v, (np.floating, float)):
        return float(v) if math.isfinite(v) else None
    if isinstance(v, (np.integer,)):
        return int(v)
    if isinstance(v, (tuple, list)):
        return [_plain(x) for x in v]
    return v


def settings_json(settings) -> dict:
    if settings is None:
        return {}
    return {f.name: _plain(getattr(settings, f.name)) for f in dataclasses.fields(settings)}


def state_dict(state: AppState, *, frame_count: int = 0) -> dict:
    skel = state.skeleton
    try:
        solver = get_method(state.method).solver
    except IkposeError:
        solver = state.method
    fk = state.fk()
    px, depth = bone_pixels(state, 0)
    bones = {}
    for i, name in enumerate(skel.names):
        p = px[i] if depth[i] > 0 else (math.nan, math.nan)
        bones[name] = {"end": [float(v) for v in fk.ends[i]],
                       "pixel": [_plain(float(p[0])), _plain(float(p[1]))]}
    s = state.stats
    return {
        "window": [int(state.window[0]), int(state.window[1])],
        "effector": state.effector,
        "solver": solver,
        "method": state.method,
        "mode": state.mode.value,
        "settings": settings_json(state.settings),
        "goals": [_handle_json(state, g) for g in state.handles],
        "posing": {"aids": bool(state.aids), "prior": bool(state.prior), "root": state.root_motion.value,
                   "symmetric": bool(state.symmetric), "posture": float(state.posture),
                   "preferred": dict(state.preferred), "stiffness": dict(state.stiffness), "notes": list(state.notes)},
        "pose": pose_json(skel, state.pose),
        "bones": bones,
        "viewport": [int(v) for v in view_rects(state)[0]],
        "hover": state.hover,
        "dragging": state.drag is not None,
        "stats": {"iterations": s.iterations, "total_iterations": s.total_iterations, "error": _plain(s.error),
                  "reason": s.reason, "time_ms": _plain(s.time_ms), "converged": s.converged},
        "compare": {"enabled": state.compare.enabled, "overlay": state.compare.overlay,
                    "runs": [{"method": r.method, "aids": bool(r.aids), "iterations": r.stats.total_iterations,
                              "error": _plain(r.stats.error), "time_ms": _plain(r.stats.time_ms)}
                             for r in state.compare.runs]},
        "undo": {"undo": len(state.history), "redo": state.history.redo_count},
        "skeleton": state.skeleton_path,
        "motion": state.motion_path,
        "frame": state.frame,
        "messages": [m.text for m in state.messages[-5:]],
        "fps": _plain(state.fps),
        "solvers_ready": warmup.ready(),
        "frame_count": int(frame_count),
        "version": int(state.version),
        "timeline": timeline_json(state),
    }


def _kind(h) -> str:
    return "position" if h.target is not None else ("orientation" if h.orientation is not None else "aim")


def _handle_json(state: AppState, h) -> dict:
    """One handle of the state file: what it asks for, its chain and the pole in use."""
    pole = state.poles.get(h.bone, h.pole)
    pixel = None
    if pole is not None:
        x, y, w, hh = view_rects(state)[0]
        p, depth = state.camera.project(np.asarray(pole, float)[None], w, hh)
        if depth[0] > 0:
            pixel = [_plain(float(p[0, 0] + x)), _plain(float(p[0, 1] + y))]
    return {
        "bone": h.bone,
        "kind": _kind(h),
        "target": None if h.target is None else [float(v) for v in h.target],
        "pinned": bool(h.pinned),
        "weight": float(h.effective_weight),
        "chain": h.chain if h.chain is not None else state.chain_spec,
        "pole": None if pole is None else [float(v) for v in pole],
        "pole_auto": h.pole is None and pole is not None,
        "pole_pixel": pixel,
        "twist": float(h.twist),
        "orientation": None if h.orientation is None else [list(map(float, r)) for r in h.orientation],
    }


def write_atomic(path, data: dict) -> None:
    """Write ``data`` as JSON to ``path``: temporary file in the same folder, fsync-free
    flush, then ``os.replace`` (readers never see a partial file)."""
    atomic_write_text(path, json_dumps(data), fsync=False)


def write_state(path, state: AppState, *, frame_count: int = 0) -> None:
    write_atomic(path, state_dict(state, frame_count=frame_count))
