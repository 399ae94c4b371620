"""Blender side: open a saved rig and report what it holds and how its IK behaves.

Payload: ``{"path": RIG.blend, "moves": [{"ik": handle name, "target": [x, y, z]}]}``
(targets in armature space). Result::

    {"rest": {bone: {"matrix", "head"}}, "basis": {bone: state}, "evaluated": {bone: state},
     "constraints": [{"name", "bone", "chain_count", "target", "pole", "pole_angle", "use_tail"}],
     "locks": {bone: [x, y, z]}, "limits": {bone: [[lo, hi] or null] * 3},
     "moves": [{"ik", "target", "bones": {bone: state}}], "object_rotation": [x, y, z]}

``basis`` is the pose with every constraint muted (the stored pose), ``evaluated`` with the
IK constraints on at their saved targets; a state is ``{"head", "tail", "matrix"}``.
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


def main(payload):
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
        moves.append({"ik": mv["ik"], "target": mv["target"], "bones": bl_common.bone_state(ob)})
        c.target.location = old
    result["moves"] = moves
    return result


bl_common.run(main)
