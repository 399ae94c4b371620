"""Helpers for the Blender-side scripts (run by Blender's Python: bpy and mathutils only).

An armature *spec* (built by ikpose's :mod:`ikpose.jobs.blender.rig_spec`) is a JSON object::

    {"name": str,
     "bones": [{"name", "parent" (name or null), "head" [3], "tail" [3], "z_axis" [3],
                "locks" [bool x, y, z], "limits" [[lo, hi] or null per axis, radians]}],
     "pose": {"root_location" [3], "rotations": {bone: [w, x, y, z]}},
     "ik_start": {bone: [w, x, y, z]} (optional: basis rotations IK starts from, see rig_bends),
     "ik": [{"name", "bone" (the tip bone carrying the constraint), "chain_count",
             "chain" [bone names, effector first], "target" [3], "pole" [3] or null,
             "follow" (a bone that copies the target's rotation) or null}]}

Vectors are in armature space (ikpose's world frame, Y up, already scaled). A bone's rest
frame has its Y axis head -> tail and its Z axis ``z_axis``.
"""

import builtins
import contextlib
import json
import math
import sys

import bpy
from mathutils import Quaternion, Vector


def io_paths():
    """(payload path, result path) from the arguments after ``--``."""
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    if len(argv) < 2:
        raise SystemExit("usage: blender -b --python SCRIPT -- IN.json OUT.json")
    return argv[0], argv[1]


def read_payload():
    with open(io_paths()[0], encoding="utf-8") as f:
        return json.load(f)


def write_result(obj):
    with open(io_paths()[1], "w", encoding="utf-8") as f:
        json.dump(obj, f)


def run(main):
    """Run ``main(payload) -> result`` and write the result; an exception becomes
    ``{"error": ...}`` (and a non-zero exit through ``--python-exit-code``)."""
    try:
        result = main(read_payload())
    except Exception as exc:  # reported to ikpose, which raises BlenderError
        import traceback

        traceback.print_exc()
        write_result({"error": f"{type(exc).__name__}: {exc}"})
        raise
    write_result(result)


@contextlib.contextmanager
def open_without_universal_newlines():
    """Debian's Blender 3.4 BVH importer opens files with mode 'rU', which its Python 3.11
    rejects; drop the 'U' while it runs (the installed add-on stays untouched)."""
    original = builtins.open

    def patched(file, mode="r", *args, **kwargs):
        return original(file, mode.replace("U", ""), *args, **kwargs)

    builtins.open = patched
    try:
        yield
    finally:
        builtins.open = original


def empty_scene():
    for ob in list(bpy.data.objects):
        bpy.data.objects.remove(ob, do_unlink=True)


def build_armature(spec):
    """An armature object from ``spec["bones"]`` (rest frames, locks, IK limits)."""
    arm = bpy.data.armatures.new(spec["name"])
    ob = bpy.data.objects.new(spec["name"], arm)
    bpy.context.collection.objects.link(ob)
    bpy.context.view_layer.objects.active = ob
    ob.select_set(True)
    bpy.ops.object.mode_set(mode="EDIT")
    for b in spec["bones"]:
        eb = arm.edit_bones.new(b["name"])
        eb.head = Vector(b["head"])
        eb.tail = Vector(b["tail"])
        eb.align_roll(Vector(b["z_axis"]))
        eb.use_connect = False
    for b in spec["bones"]:
        if b["parent"] is not None:
            arm.edit_bones[b["name"]].parent = arm.edit_bones[b["parent"]]
    bpy.ops.object.mode_set(mode="OBJECT")
    for b in spec["bones"]:
        pb = ob.pose.bones[b["name"]]
        pb.rotation_mode = "QUATERNION"
        for axis, lock, lim in zip("xyz", b["locks"], b["limits"], strict=False):
            setattr(pb, f"lock_ik_{axis}", bool(lock))
            if lim is not None and not lock:
                setattr(pb, f"use_ik_limit_{axis}", True)
                setattr(pb, f"ik_min_{axis}", float(lim[0]))
                setattr(pb, f"ik_max_{axis}", float(lim[1]))
    return ob


def set_pose(ob, pose):
    """Pose bones' basis from ``pose`` (quaternions; the root bone's location)."""
    root = ob.pose.bones[0]
    for pb in ob.pose.bones:
        pb.location = (0.0, 0.0, 0.0)
        pb.rotation_quaternion = Quaternion((1.0, 0.0, 0.0, 0.0))
    root.location = Vector(pose["root_location"])
    for name, q in pose["rotations"].items():
        ob.pose.bones[name].rotation_quaternion = Quaternion(q)


def set_rotations(ob, rotations):
    """Basis quaternions of the named pose bones (``{bone: [w, x, y, z]}``)."""
    for name, q in rotations.items():
        ob.pose.bones[name].rotation_quaternion = Quaternion(q)


def add_empty(name, location, parent, size):
    e = bpy.data.objects.new(name, None)
    e.empty_display_type = "SPHERE"
    e.empty_display_size = size
    bpy.context.collection.objects.link(e)
    e.parent = parent
    e.location = Vector(location)
    return e


def chain_points(ob, names):
    """Armature-space heads and tails of the pose bones ``names``, evaluated now."""
    bpy.context.view_layer.update()
    return [v.copy() for n in names for v in (ob.pose.bones[n].head, ob.pose.bones[n].tail)]


def fit_pole_angle(ob, c, chain, want=None):
    """The ``pole_angle`` of constraint ``c`` that leaves ``chain`` (bone names) where the
    pose puts it (or at ``want``, :func:`chain_points` of the pose to keep) while the target
    is at the effector: found by evaluating Blender's own IK (a coarse scan of the circle,
    then golden-section refinement), so it does not depend on Blender's internal pole
    convention. Returns the largest point offset left (armature units)."""
    if want is None:
        c.mute = True
        want = chain_points(ob, chain)
        c.mute = False

    def cost(a):
        c.pole_angle = a
        got = chain_points(ob, chain)
        return max((g - w).length for g, w in zip(got, want, strict=True))

    steps = 72
    scan = [(cost(-math.pi + 2 * math.pi * k / steps), -math.pi + 2 * math.pi * k / steps) for k in range(steps)]
    _, best = min(scan)
    lo, hi = best - 2 * math.pi / steps, best + 2 * math.pi / steps
    g = (math.sqrt(5) - 1) / 2
    x1, x2 = hi - g * (hi - lo), lo + g * (hi - lo)
    f1, f2 = cost(x1), cost(x2)
    for _ in range(30):
        if f1 < f2:
            hi, x2, f2 = x2, x1, f1
            x1 = hi - g * (hi - lo)
            f1 = cost(x1)
        else:
            lo, x1, f1 = x1, x2, f2
            x2 = lo + g * (hi - lo)
            f2 = cost(x2)
    a = (lo + hi) / 2
    a = (a + math.pi) % (2 * math.pi) - math.pi
    return cost(a)


def add_ik(ob, ik, *, size=0.05, pole=True, want=None, turn=None):
    """One IK constraint (on ``ik["bone"]``, its tail reaching an empty at ``ik["target"]``),
    with an empty as its pole target where ``ik["pole"]`` is given and ``pole`` (its angle
    fitted to keep the chain at ``want``, see :func:`fit_pole_angle`). The bone
    ``ik["follow"]`` copies the target's rotation, which starts at ``turn`` (a quaternion in
    armature space: that bone's own)."""
    target = add_empty(f"{ik['name']} target", ik["target"], ob, size)
    if ik.get("follow"):
        target.rotation_mode = "QUATERNION"
        target.rotation_quaternion = turn if turn is not None else ob.pose.bones[ik["follow"]].matrix.to_quaternion()
        cr = ob.pose.bones[ik["follow"]].constraints.new("COPY_ROTATION")
        cr.name = f"{ik['name']} turn"
        cr.target = target
    c = ob.pose.bones[ik["bone"]].constraints.new("IK")
    c.name = f"IK {ik['name']}"
    c.target = target
    c.chain_count = int(ik["chain_count"])
    c.use_tail = True
    c.use_stretch = False
    if pole and ik.get("pole") is not None:
        p = add_empty(f"{ik['name']} pole", ik["pole"], ob, size * 0.7)
        c.pole_target = p
        ik["pole_fit"] = fit_pole_angle(ob, c, ik["chain"], want)
    return c, target


def bone_state(ob, names=None):
    """Armature-space heads, tails and rotation matrices (row-major 3x3) of the pose bones."""
    bpy.context.view_layer.update()
    out = {}
    for pb in ob.pose.bones:
        if names is not None and pb.name not in names:
            continue
        m = pb.matrix.to_3x3()
        out[pb.name] = {"head": list(pb.head), "tail": list(pb.tail), "matrix": [list(r) for r in m]}
    return out


def rest_frames(ob):
    """Each bone's rest matrix in armature space (row-major 3x3) and head."""
    return {b.name: {"matrix": [list(r) for r in b.matrix_local.to_3x3()], "head": list(b.head_local)}
            for b in ob.data.bones}

