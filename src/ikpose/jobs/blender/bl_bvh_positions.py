"""Blender side: import BVH files with Blender's own importer and read every joint's position.

Payload: ``{"files": [{"path": str, "frames": int}]}``. Each file is imported as an armature
(``rotate_mode='QUATERNION'``, ``axis_forward='Y', axis_up='Z'``: no axis conversion,
``global_scale=1``); for Blender frames 1..frames (BVH frames 0..frames-1) the result has
every pose bone's head and tail in armature space:
``{"files": [{"bones": [names], "heads": [F][n][3], "tails": [F][n][3], "import_seconds"}]}``.
"""

import os
import sys
import time

import bpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import bl_common  # noqa: E402


def main(payload):
    out = []
    scene = bpy.context.scene
    for item in payload["files"]:
        bl_common.empty_scene()
        t0 = time.perf_counter()
        with bl_common.open_without_universal_newlines():
            res = bpy.ops.import_anim.bvh(filepath=item["path"], axis_forward="Y", axis_up="Z", global_scale=1.0,
                                          rotate_mode="QUATERNION", use_fps_scale=False)
        if "FINISHED" not in res:
            raise RuntimeError(f"Blender's BVH importer did not finish {item['path']}: {res}")
        seconds = time.perf_counter() - t0
        ob = bpy.context.view_layer.objects.active
        bones = [pb.name for pb in ob.pose.bones]
        heads, tails = [], []
        for f in range(1, int(item["frames"]) + 1):
            scene.frame_set(f)
            heads.append([list(pb.head) for pb in ob.pose.bones])
            tails.append([list(pb.tail) for pb in ob.pose.bones])
        out.append({"bones": bones, "heads": heads, "tails": tails, "import_seconds": seconds})
    return {"files": out}


bl_common.run(main)
