"""Task files: a :class:`~ikpose.posing.handles.Task` as JSON, for the GUI's Save/Load handles
and ``ikpose solve --task FILE``.

::

    {"format": "ikpose-task", "version": 1, "skeleton": "16.asf",
     "root": "none", "chain": "limb", "posture": 1.0,
     "stiffness": {"lowerback": 6.0}, "preferred_deg": {"ltibia.rx": 25.0},
     "handles": [
       {"bone": "lhand", "target": [10.0, 20.0, 5.0], "pole": [12.0, 15.0, -8.0], "twist": 0.0},
       {"bone": "rfoot", "target": [-3.1, 0.4, 1.2], "pinned": true, "orient_deg": [0.0, 0.0, 0.0]}
     ]}

Points are raw file units in the world frame; ``orient_deg`` is the bone's world frame as XYZ
Euler angles in degrees about the world axes (x applied first, as ``--orient``); a handle may
also give ``orientation`` as a 3x3 matrix, ``aim`` a point, ``chain`` and ``weight``. Errors
name the file, the line and what is wrong.
"""

from __future__ import annotations

import json
import math
import re

import numpy as np

from ikpose.core.rotations import euler_to_matrix, matrix_to_euler
from ikpose.errors import IkposeError, TaskFileError
from ikpose.formats.textio import atomic_write_text, loads_json, read_text
from ikpose.posing.handles import Handle, RootMotion, Task

FORMAT = "ikpose-task"
VERSION = 1
_HANDLE_KEYS = {"bone", "target", "pinned", "weight", "orientation", "orient_deg", "pole", "twist", "chain", "aim"}
_TOP_KEYS = {
    "format",
    "version",
    "skeleton",
    "root",
    "chain",
    "posture",
    "prior",
    "stiffness",
    "preferred_deg",
    "handles",
}


_BRACKET = re.compile(r'["\[\]{}]')
_STRING_END = re.compile(r'(?:[^"\\]|\\.)*"', re.S)


def _handle_lines(text: str) -> list[int]:
    """The 1-based line where each object of the top-level ``"handles"`` array starts."""
    m = re.search(r'"handles"\s*:\s*\[', text)
    if not m:
        return []
    out, depth, i = [], 0, m.end()
    line, counted = 1 + text.count("\n", 0, i), i  # lines counted as the scan goes: one pass
    while True:
        t = _BRACKET.search(text, i)
        if t is None:
            return out
        c, i = t.group(), t.end()
        if c == '"':
            e = _STRING_END.match(text, i)
            if e is None:
                return out
            i = e.end()
        elif c in "[{":
            if depth == 0 and c == "{":
                line += text.count("\n", counted, t.start())
                counted = t.start()
                out.append(line)
            depth += 1
        elif depth == 0:
            return out
        else:
            depth -= 1


def _object(data: dict, key: str) -> dict:
    value = data.get(key, {})
    if not isinstance(value, dict):
        raise ValueError(f"{key} must be an object {{name: number}}")
    return value


def _number(value, what: str) -> float:
    """A JSON number (not a string such as ``"inf"``, not a bool) as a float."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{what[:80]} must be a number, not {json.dumps(value)[:40]}")
    return float(value)


def _point(value, what: str) -> tuple:
    if not (isinstance(value, list) and len(value) == 3 and all(isinstance(v, (int, float)) and not
                                                                isinstance(v, bool) for v in value)):
        raise ValueError(f"{what} must be a list of 3 numbers, not {json.dumps(value)[:60]}")
    if not all(math.isfinite(v) for v in value):
        raise ValueError(f"{what} must be finite")
    return tuple(float(v) for v in value)


def _handle(obj) -> Handle:
    if not isinstance(obj, dict):
        raise ValueError("a handle must be an object {\"bone\": ..., ...}")
    unknown = set(obj) - _HANDLE_KEYS
    if unknown:
        raise ValueError(f"unknown key {sorted(unknown)[0]!r} (a handle has {', '.join(sorted(_HANDLE_KEYS))})")
    bone = obj.get("bone")
    if not isinstance(bone, str) or not bone:
        raise ValueError("a handle needs \"bone\": a bone name")
    orient = None
    if "orient_deg" in obj:
        orient = euler_to_matrix(np.radians(_point(obj["orient_deg"], "orient_deg")), "xyz")
    if "orientation" in obj:
        r = obj["orientation"]
        if not (isinstance(r, list) and len(r) == 3 and all(isinstance(row, list) and len(row) == 3 for row in r)):
            raise ValueError("orientation must be a 3x3 matrix (a list of 3 rows of 3 numbers)")
        orient = np.array([_point(row, "orientation row") for row in r])
    pinned = obj.get("pinned", False)
    if not isinstance(pinned, bool):
        raise ValueError("pinned must be true or false")
    twist = obj.get("twist", 0.0)
    if not isinstance(twist, (int, float)) or isinstance(twist, bool):
        raise ValueError("twist must be a number of degrees")
    return Handle(bone, _point(obj["target"], "target") if obj.get("target") is not None else None, pinned,
                  obj.get("weight"), None if orient is None else orient.tolist(),
                  _point(obj["pole"], "pole") if obj.get("pole") is not None else None, float(twist),
                  obj.get("chain"), _point(obj["aim"], "aim") if obj.get("aim") is not None else None)


def parse_task(text: str, path="<task>") -> Task:
    """A task from JSON text; :class:`~ikpose.errors.TaskFileError` naming line and reason."""
    data = loads_json(text, path, TaskFileError)
    if not isinstance(data, dict):
        raise TaskFileError(path, 1, "a task file holds one JSON object")
    if data.get("format", FORMAT) != FORMAT:
        raise TaskFileError(path, 1, f"not an ikpose task file (format {data.get('format')!r})")
    version = data.get("version", VERSION)
    if not isinstance(version, int) or version > VERSION:
        raise TaskFileError(path, 1, f"task file version {version!r}; this ikpose reads version {VERSION}")
    unknown = set(data) - _TOP_KEYS
    if unknown:
        raise TaskFileError(path, 1, f"unknown key {sorted(unknown)[0]!r}")
    raw = data.get("handles", [])
    if not isinstance(raw, list):
        raise TaskFileError(path, 1, "\"handles\" must be a list")
    lines = _handle_lines(text)
    handles = []
    for i, obj in enumerate(raw):
        line = lines[i] if i < len(lines) else None
        try:
            handles.append(_handle(obj))
        except (ValueError, IkposeError) as exc:
            raise TaskFileError(path, line, f"handle {i + 1}: {exc}") from None
    try:
        stiffness = {str(k): _number(v, f"stiffness of {k}") for k, v in _object(data, "stiffness").items()}
        preferred = {str(k): math.radians(_number(v, f"preferred_deg of {k}"))
                     for k, v in _object(data, "preferred_deg").items()}
        return Task(tuple(handles), RootMotion(data.get("root", "none")), data.get("chain", "limb"), stiffness,
                    preferred, float(data.get("posture", 1.0)), float(data.get("prior", 0.0)))
    except (TypeError, ValueError, IkposeError) as exc:
        raise TaskFileError(path, None, str(exc)) from None


def load_task(path) -> Task:
    """Read a task file (regular files only, size-capped: :func:`~ikpose.formats.textio.read_text`)."""
    return parse_task(read_text(path, TaskFileError), path)


def task_json(task: Task, skeleton_name: str = "") -> dict:
    """The JSON object of a task (see the module docstring)."""
    handles = []
    for h in task.handles:
        d = {"bone": h.bone}
        if h.target is not None:
            d["target"] = list(h.target)
        if h.pinned:
            d["pinned"] = True
        if h.weight is not None:
            d["weight"] = h.weight
        if h.orientation is not None:
            d["orient_deg"] = [float(v) for v in np.degrees(matrix_to_euler(np.asarray(h.orientation), "xyz"))]
        if h.pole is not None:
            d["pole"] = list(h.pole)
            d["twist"] = h.twist
        if h.aim is not None:
            d["aim"] = list(h.aim)
        if h.chain is not None:
            d["chain"] = h.chain
        handles.append(d)
    out = {"format": FORMAT, "version": VERSION}
    if skeleton_name:
        out["skeleton"] = skeleton_name
    out.update({"root": task.root.value, "chain": task.chain, "posture": task.posture})
    if task.prior > 0:
        out["prior"] = task.prior
    if task.stiffness:
        out["stiffness"] = dict(task.stiffness)
    if task.preferred:
        out["preferred_deg"] = {k: math.degrees(v) for k, v in task.preferred.items()}
    out["handles"] = handles
    return out


def save_task(path, task: Task, skeleton_name: str = "") -> None:
    """Write a task file atomically (never over something that is not a regular file)."""
    atomic_write_text(path, task_text(task, skeleton_name))


def task_text(task: Task, skeleton_name: str = "") -> str:
    """The file's text: one key per line, one handle per line (easy to read and to diff)."""
    obj = task_json(task, skeleton_name)
    lines = [f" {json.dumps(k)}: {json.dumps(v)}," for k, v in obj.items() if k != "handles"]
    handles = [f"  {json.dumps(h)}" for h in obj["handles"]]
    return "{\n" + "\n".join(lines) + "\n \"handles\": [\n" + ",\n".join(handles) + "\n ]\n}\n"
