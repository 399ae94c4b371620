"""Blender side: build rigs from armature specs and save them as .blend files.

Payload: ``{"spec": {...} (see bl_common), "out": path}``, or ``{"rigs": [{"spec", "out"}, ...]}``
to save many in one launch. The armature keeps ikpose's coordinates (Y up) in armature space;
the object is turned +90 degrees about X so the character stands up in Blender's Z-up world.
Each IK handle's target and pole are empties parented to the armature; straight limbs keep a
small bend in their basis for IK to start from (``spec["ik_start"]``, see ikpose's
rig_bends), and each pole angle is fitted so the IK keeps the pose (a straight limb: its
preferred bend, ``spec["ik_fit"]``). Result:
``{"bones": n, "ik": [names], "blender_version": str, "pole_fit": {name: offset}}`` (batched:
``{"rigs": [result, ...]}``).
"""

import math
import os
import sys

import bpy
from mathutils import Vector

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import bl_common  # noqa: E402


def build(spec, out):
    bl_common.empty_scene()
    ob = bl_common.build_armature(spec)
    ob.data.display_type = "OCTAHEDRAL"
    ob.show_in_front = True
    bl_common.set_pose(ob, spec["pose"])
    for b in spec["bones"]:
        if "ikpose_name" in b:  # a name over Blender's 63 bytes: the bone was renamed; this maps it back
            ob.data.bones[b["name"]]["ikpose_name"] = b["ikpose_name"]
    bpy.context.view_layer.update()
    turn = {ik["name"]: ob.pose.bones[ik["follow"]].matrix.to_quaternion() for ik in spec["ik"] if ik.get("follow")}
    # the pole angles are fitted where each limb is bent (a straight one at its preferred bend), then the
    # targets go back to the pose's own and the straight limbs to their small pre-bend
    bl_common.set_rotations(ob, spec.get("ik_fit", {}))
    want = {ik["name"]: bl_common.chain_points(ob, ik["chain"]) for ik in spec["ik"]}
    at = {ik["name"]: list(ob.pose.bones[ik["bone"]].tail) for ik in spec["ik"]}
    size = 0.04 * float(spec["height"])
    names, targets = [], []
    for ik in spec["ik"]:
        fitting = dict(ik, target=at[ik["name"]])
        _, target = bl_common.add_ik(ob, fitting, size=size, want=want[ik["name"]], turn=turn.get(ik["name"]))
        ik["pole_fit"] = fitting.get("pole_fit")
        targets.append((target, ik))
        names.append(ik["name"])
    for target, ik in targets:
        target.location = Vector(ik["target"])
    bl_common.set_rotations(ob, spec.get("ik_start", {}))
    ob.rotation_euler = (math.pi / 2, 0.0, 0.0)
    bpy.context.view_layer.update()
    bpy.ops.wm.save_as_mainfile(filepath=out, check_existing=False, compress=True)
    return {"bones": len(spec["bones"]), "ik": names, "blender_version": bpy.app.version_string,
            "pole_fit": {ik["name"]: ik.get("pole_fit") for ik in spec["ik"]}}


def main(payload):
    if "rigs" in payload:
        return {"rigs": [build(r["spec"], r["out"]) for r in payload["rigs"]]}
    return build(payload["spec"], payload["out"])


bl_common.run(main)
