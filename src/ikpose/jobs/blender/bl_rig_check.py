"""Blender side: open saved rigs and report what they hold and how their IK behaves.

Payload: ``{"path": RIG.blend, "moves": [{"ik": handle name, "target": [x, y, z],
"pole": [x, y, z] (optional: the pole target moved too), "bones": [names] (optional: report
only these)}]}`` (points in armature space), or ``{"rigs": [payload, ...]}`` to check many
rigs in one launch. Result::

    {"rest": {bone: {"matrix", "head"}}, "basis": {bone: state}, "evaluated": {bone: state},
     "constraints": [{"name", "bone", "chain_count", "target", "pole", "pole_angle", "use_tail"}],
     "locks": {bone: [x, y, z]}, "limits": {bone: [[lo, hi] or null] * 3},
     "moves": [{"ik", "target", "bones": {bone: state}}], "object_rotation": [x, y, z]}

(batched: ``{"rigs": [result, ...]}``). ``basis`` is the pose with every constraint muted (the
stored basis: a straight limb's small pre-bend shows there), ``evaluated`` with the IK
constraints on at their saved targets; a state is ``{"head", "tail", "matrix"}``.
"""

import os
import sys

import bpy
from mathutils import Vector

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import bl_common  # noqa: E402


def _constraints(ob):
    out = []
    for pb in ob.pose.bones:
        for c in pb.constraints:
            if c.type == "IK":
                out.append((pb, c))
    return out


def check(payload):
    bpy.ops.wm.open_mainfile(filepath=payload["path"])
    ob = next(o for o in bpy.data.objects if o.type == "ARMATURE")
    cons = _constraints(ob)
    result = {"rest": bl_common.rest_frames(ob), "object_rotation": list(ob.rotation_euler)}
    result["constraints"] = [{"name": c.name, "bone": pb.name, "chain_count": c.chain_count,
                              "target": list(c.target.location) if c.target else None,
                              "pole": list(c.pole_target.location) if c.pole_target else None,
                              "pole_angle": c.pole_angle, "use_tail": c.use_tail} for pb, c in cons]
    result["locks"] = {pb.name: [pb.lock_ik_x, pb.lock_ik_y, pb.lock_ik_z] for pb in ob.pose.bones}
    result["limits"] = {pb.name: [[getattr(pb, f"ik_min_{a}"), getattr(pb, f"ik_max_{a}")]
                                  if getattr(pb, f"use_ik_limit_{a}") else None for a in "xyz"]
                        for pb in ob.pose.bones}
    result["evaluated"] = bl_common.bone_state(ob)
    for _, c in cons:
        c.mute = True
    result["basis"] = bl_common.bone_state(ob)
    for _, c in cons:
        c.mute = False
    by_name = {c.name: c for _, c in cons}
    moves = []
    for mv in payload.get("moves", []):
        c = by_name["IK " + mv["ik"]]
        old = Vector(c.target.location)
        c.target.location = Vector(mv["target"])
        old_pole = None
        if mv.get("pole") is not None and c.pole_target is not None:
            old_pole = Vector(c.pole_target.location)
            c.pole_target.location = Vector(mv["pole"])
        names = set(mv["bones"]) if mv.get("bones") else None
        moves.append({"ik": mv["ik"], "target": mv["target"], "bones": bl_common.bone_state(ob, names)})
        c.target.location = old
        if old_pole is not None:
            c.pole_target.location = old_pole
    result["moves"] = moves
    return result


def main(payload):
    if "rigs" in payload:
        return {"rigs": [check(r) for r in payload["rigs"]]}
    return check(payload)


bl_common.run(main)
