"""Blender side: build the rig from an armature spec and save it as a .blend.

Payload: ``{"spec": {...} (see bl_common), "out": path}``. The armature keeps ikpose's
coordinates (Y up) in armature space; the object is turned +90 degrees about X so the
character stands up in Blender's Z-up world. Each IK handle's target and pole are empties
parented to the armature. Result: ``{"bones": n, "ik": [names], "blender_version": str}``.
"""

import math
import os
import sys

import bpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import bl_common  # noqa: E402


def main(payload):
    spec = payload["spec"]
    bl_common.empty_scene()
    ob = bl_common.build_armature(spec)
    ob.data.display_type = "OCTAHEDRAL"
    ob.show_in_front = True
    bl_common.set_pose(ob, spec["pose"])
    for b in spec["bones"]:
        if "ikpose_name" in b:  # a name over Blender's 63 bytes: the bone was renamed; this maps it back
            ob.data.bones[b["name"]]["ikpose_name"] = b["ikpose_name"]
    size = 0.04 * float(spec["height"])
    names = []
    for ik in spec["ik"]:
        bl_common.add_ik(ob, ik, size=size)
        names.append(ik["name"])
    ob.rotation_euler = (math.pi / 2, 0.0, 0.0)
    bpy.context.view_layer.update()
    bpy.ops.wm.save_as_mainfile(filepath=payload["out"], check_existing=False, compress=True)
    return {"bones": len(spec["bones"]), "ik": names, "blender_version": bpy.app.version_string,
            "pole_fit": {ik["name"]: ik.get("pole_fit") for ik in spec["ik"]}}


bl_common.run(main)
