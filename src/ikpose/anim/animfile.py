"""The animation file (JSON; see docs/animation.md)::

    {"format": "ikpose-animation", "version": 1,
     "skeleton": "16.asf", "base": null, "fps": 30, "frames": [1, 120],
     "keys": [{"frame": 1, "interpolation": "smooth", "blend": 0,
               "pose": {"root": [tx, ty, tz, rx, ry, rz], "bones": {"lfemur": [rx, ry, rz]}}}],
     "constraints": [{"kind": "plant", "bone": "lfoot", "frames": [10, 60], "blend": 6},
                     {"kind": "goal", "bone": "rhand", "frames": [80, 100], "target": [x, y, z], "blend": 6}]}

A ``pose`` is the pose object of ``ikpose solve --json`` (degrees, each bone's values in its
ASF ``dof`` order, the root as in the AMC); a key that leaves out the root or some bones
keys only the bones it lists. Paths are relative to the file. ``"base": "clip.amc"`` (or
``.bvh``) makes the frames the clip's own frame numbers (``frames`` defaults to all of them).
Errors: :class:`~ikpose.errors.AnimationFileError`, one line naming the file, the line and
the field (``keys[1].frame: two keys on frame 30``).
"""

from __future__ import annotations

import json
import math
import os
import re
from pathlib import Path

import numpy as np

from ikpose.anim.model import Animation, Constraint, Key, bone_mask
from ikpose.core.skeleton import Skeleton
from ikpose.errors import AnimationError, AnimationFileError, IkposeError
from ikpose.formats.amc import _angle_mask
from ikpose.formats.textio import atomic_write_text, loads_json, read_text

FORMAT = "ikpose-animation"
VERSION = 1
_TOP = {"format", "version", "skeleton", "base", "fps", "frames", "keys", "constraints"}
_KEY = {"frame", "interpolation", "blend", "pose"}
_CONSTRAINT = {"kind", "bone", "frames", "blend", "target"}


def item_lines(text: str, name: str) -> list[int]:
    """The 1-based line where each object of the top-level array ``name`` starts."""
    m = re.search(r'"' + re.escape(name) + r'"\s*:\s*\[', text)
    if not m:
        return []
    out, depth, i, in_str = [], 0, m.end(), False
    while i < len(text):
        c = text[i]
        if in_str:
            if c == "\\":
                i += 1
            elif c == '"':
                in_str = False
        elif c == '"':
            in_str = True
        elif c in "[{":
            if depth == 0 and c == "{":
                out.append(text.count("\n", 0, i) + 1)
            depth += 1
        elif c in "]}":
            if depth == 0:
                break
            depth -= 1
        i += 1
    return out


def _number(v, what: str) -> float:
    if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v):
        raise AnimationError(f"{what}: {json.dumps(v)[:40]} is not a finite number")
    return float(v)


def _int(v, what: str) -> int:
    if not isinstance(v, int) or isinstance(v, bool):
        raise AnimationError(f"{what}: {json.dumps(v)[:40]} is not a whole number")
    return v


def key_from_json(skel: Skeleton, obj, at: str) -> Key:
    """A :class:`Key` of a key object (``at`` names it in errors: ``keys[3]``)."""
    if not isinstance(obj, dict):
        raise AnimationError(f"{at}: a key is an object {{\"frame\", \"pose\", ...}}")
    unknown = set(obj) - _KEY
    if unknown:
        raise AnimationError(f"{at}: unknown field {sorted(unknown)[0]!r} (a key has {', '.join(sorted(_KEY))})")
    if "frame" not in obj or "pose" not in obj:
        raise AnimationError(f"{at}: a key needs \"frame\" and \"pose\"")
    frame = _int(obj["frame"], f"{at}.frame")
    blend = _int(obj.get("blend", 0), f"{at}.blend")
    pose = obj["pose"]
    if not isinstance(pose, dict) or set(pose) - {"root", "bones"}:
        raise AnimationError(f"{at}.pose: a pose is {{\"root\": [...], \"bones\": {{name: [...]}}}}")
    state = np.concatenate([np.asarray(skel.rest.dofs, float), np.asarray(skel.rest.root_translation, float)])
    keyed = []
    if "root" in pose:
        cols = skel.root_columns()
        vals = pose["root"]
        if not isinstance(vals, list) or len(vals) != len(cols):
            raise AnimationError(f"{at}.pose.root: needs {len(cols)} numbers (the root as in the AMC)")
        for (is_t, k), v in zip(cols, vals, strict=True):
            x = _number(v, f"{at}.pose.root")
            if is_t:
                state[-3 + k] = x
            else:
                state[k] = math.radians(x)
        keyed.append(skel.names[0])
    bones = pose.get("bones", {})
    if not isinstance(bones, dict):
        raise AnimationError(f"{at}.pose.bones: an object {{bone name: [values]}}")
    for name, vals in bones.items():
        what = f"{at}.pose.bones.{name}"
        if name not in skel.names:
            raise AnimationError(f"{what}: unknown bone {name!r}")
        sl = skel.dof_slice(skel.index(name))
        n = sl.stop - sl.start
        if not isinstance(vals, list) or len(vals) != n:
            raise AnimationError(f"{what}: needs {n} numbers (its ASF dofs)")
        v = np.array([_number(x, what) for x in vals])
        state[sl] = np.where(_angle_mask(skel, sl), np.radians(v), v)
        keyed.append(name)
    if not keyed:
        raise AnimationError(f"{at}.pose: a key needs the root or at least one bone")
    whole = bone_mask(skel, keyed).all()
    try:
        return Key(frame, state, None if whole else frozenset(keyed), obj.get("interpolation", "smooth"), blend)
    except AnimationError as exc:
        raise AnimationError(f"{at}.{exc}") from None


def constraint_from_json(obj, at: str) -> Constraint:
    if not isinstance(obj, dict):
        raise AnimationError(f"{at}: a constraint is an object {{\"kind\", \"bone\", \"frames\", ...}}")
    unknown = set(obj) - _CONSTRAINT
    if unknown:
        raise AnimationError(f"{at}: unknown field {sorted(unknown)[0]!r} "
                             f"(a constraint has {', '.join(sorted(_CONSTRAINT))})")
    for need in ("kind", "bone", "frames"):
        if need not in obj:
            raise AnimationError(f"{at}: a constraint needs \"{need}\"")
    target = obj.get("target")
    if target is not None:
        if not isinstance(target, list) or len(target) != 3:
            raise AnimationError(f"{at}.target: a point [x, y, z]")
        target = tuple(_number(v, f"{at}.target") for v in target)
    try:
        return Constraint(obj["kind"], str(obj["bone"]), obj["frames"], obj.get("blend", 0), target)
    except AnimationError as exc:
        raise AnimationError(f"{at}.{exc}") from None


def parse_animation(text: str, path: str | os.PathLike = "<animation>", *, skeleton: Skeleton | None = None,
                    base=None) -> Animation:
    """An :class:`Animation` from JSON text; skeleton and base are loaded from their paths
    (relative to ``path``'s folder) unless given."""
    from ikpose.formats.loading import load_motion, load_skeleton

    path = str(path)
    data = loads_json(text, path, AnimationFileError)  # strict: depth, NaN, huge numbers refused with the line
    if not isinstance(data, dict):
        raise AnimationFileError(path, 1, "an animation file holds one JSON object")

    def fail(line, msg):
        raise AnimationFileError(path, line, msg)

    if data.get("format") != FORMAT:
        fail(1, f"format: {data.get('format')!r} is not {FORMAT!r}")
    version = data.get("version", VERSION)
    if not isinstance(version, int) or version > VERSION:
        fail(1, f"version: {version!r}; this ikpose reads version {VERSION}")
    unknown = set(data) - _TOP
    if unknown:
        fail(1, f"unknown field {sorted(unknown)[0]!r}")
    folder = Path(path).parent

    def beside(name: str) -> Path:  # a path relative to the file, without "a/../" left in it
        return Path(os.path.normpath(folder / name))

    skel_name = data.get("skeleton")
    if skeleton is None:
        if not isinstance(skel_name, str) or not skel_name:
            fail(1, "skeleton: the skeleton file's path is required")
        skeleton = load_skeleton(beside(skel_name))
    base_name = data.get("base")
    if base is None and base_name is not None:
        if not isinstance(base_name, str) or not base_name:
            fail(1, "base: a motion file's path, or null")
        base = load_motion(beside(base_name), skeleton)
    try:
        fps = _number(data.get("fps", 120 if base is not None else 30), "fps")
        fr = data.get("frames")
        if fr is None:
            if base is None:
                raise AnimationError("frames: [first, last] is required without a base")
            fr = [int(base.frame_numbers[0]), int(base.frame_numbers[-1])]
        if not isinstance(fr, list) or len(fr) != 2:
            raise AnimationError("frames: [first, last]")
        first, last = _int(fr[0], "frames"), _int(fr[1], "frames")
        for name in ("keys", "constraints"):
            if not isinstance(data.get(name, []), list):
                raise AnimationError(f"{name}: a list")
    except AnimationError as exc:
        fail(1, str(exc))
    key_lines, con_lines = item_lines(text, "keys"), item_lines(text, "constraints")
    keys, cons = [], []
    for i, obj in enumerate(data.get("keys", [])):
        try:
            keys.append(key_from_json(skeleton, obj, f"keys[{i}]"))
        except (AnimationError, IkposeError) as exc:
            fail(key_lines[i] if i < len(key_lines) else None, str(exc))
    for i, obj in enumerate(data.get("constraints", [])):
        try:
            cons.append(constraint_from_json(obj, f"constraints[{i}]"))
        except (AnimationError, IkposeError) as exc:
            fail(con_lines[i] if i < len(con_lines) else None, str(exc))
    try:
        return Animation(skeleton, fps, first, last, base, tuple(keys), tuple(cons),
                         str(beside(skel_name)) if skel_name else None,
                         str(beside(base_name)) if base_name else None)
    except AnimationError as exc:
        msg = str(exc)
        m = re.match(r"(keys|constraints)\[(\d+)\]", msg)
        line = None
        if m:
            # the model sorts keys by frame: name the file's own item
            lines = key_lines if m.group(1) == "keys" else con_lines
            k = int(m.group(2))
            if m.group(1) == "keys":
                order = sorted(range(len(keys)), key=lambda j: keys[j].frame)
                k = order[k] if k < len(order) else k
                msg = f"keys[{k}]" + msg[m.end():]
            line = lines[k] if k < len(lines) else None
        fail(line, msg)


def load_animation(path: str | os.PathLike) -> Animation:
    """Read an animation file (regular files only, size-capped). Raises
    :class:`~ikpose.errors.AnimationFileError` (or the skeleton's or base's own ParseError)."""
    return parse_animation(read_text(path, AnimationFileError), path)


def key_json(skel: Skeleton, key: Key) -> dict:
    from ikpose.formats.amc import pose_json

    full = pose_json(skel, key.pose)
    pj = full
    if key.bones is not None:
        pj = {"root": full["root"]} if skel.names[0] in key.bones else {}
        pj["bones"] = {n: v for n, v in full["bones"].items() if n in key.bones}
    return {"frame": key.frame, "interpolation": key.interpolation.value, "blend": key.blend, "pose": pj}


def constraint_json(c: Constraint) -> dict:
    d = {"kind": c.kind.value, "bone": c.bone, "frames": list(c.frames), "blend": c.blend}
    if c.target is not None:
        d["target"] = list(c.target)
    return d


def _rel(p: str | None, folder: Path) -> str | None:
    if p is None:
        return None
    try:
        return os.path.relpath(os.path.abspath(p), os.path.abspath(folder))
    except ValueError:  # another drive (Windows)
        return os.path.abspath(p)


def animation_json(anim: Animation, path: str | os.PathLike | None = None) -> dict:
    """The file's object; paths relative to ``path``'s folder (absolute without a path)."""
    folder = Path(path).parent if path is not None else None
    rel = (lambda p: _rel(p, folder)) if folder is not None else (lambda p: p and os.path.abspath(p))
    return {"format": FORMAT, "version": VERSION, "skeleton": rel(anim.skeleton_path), "base": rel(anim.base_path),
            "fps": anim.fps, "frames": [anim.first, anim.last],
            "keys": [key_json(anim.skeleton, k) for k in anim.keys],
            "constraints": [constraint_json(c) for c in anim.constraints]}


def animation_text(anim: Animation, path=None) -> str:
    """The file's text: one field per line, one key or constraint per line."""
    obj = animation_json(anim, path)
    head = [f" {json.dumps(k)}: {json.dumps(v)}," for k, v in obj.items() if k not in ("keys", "constraints")]
    keys = ",\n".join(f"  {json.dumps(k)}" for k in obj["keys"])
    cons = ",\n".join(f"  {json.dumps(c)}" for c in obj["constraints"])
    return ("{\n" + "\n".join(head) + "\n \"keys\": [\n" + keys + ("\n" if keys else "") + " ],\n"
            " \"constraints\": [\n" + cons + ("\n" if cons else "") + " ]\n}\n")


def save_animation(path: str | os.PathLike, anim: Animation) -> None:
    """Write ``anim`` atomically (:func:`~ikpose.formats.textio.atomic_write_text`); its skeleton
    (and base) paths are written relative to ``path``'s folder, so they must be known."""
    if anim.skeleton_path is None:
        raise AnimationError("skeleton: the animation's skeleton has no file to name in the animation file")
    atomic_write_text(path, animation_text(anim, path))
