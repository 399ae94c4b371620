"""Blender side: Blender's own IK on the report's problems (the DCC comparison).

Payload::

    {"spec": armature spec with one IK handle per problem (no poles),
     "problems": [{"ik": handle name, "targets": [[x, y, z], ...]}],
     "solvers": [{"key", "ik_solver": "LEGACY" | "ITASC", "iterations": int | null,
                  "itasc": {ik_param field: value} | null}],
     "bones": [names whose matrices to return]}

For every solver, problem and target: the start pose (the spec's pose) is the basis, only
that problem's constraint is on, its target empty moves to the target and the depsgraph is
evaluated once (the Standard solver starts from the basis every time; iTaSC is reset to it
by re-setting its parameters). Result: ``{"runs": {key: {handle: [{"tip" [3], "matrices"
{bone: 3x3 rows}, "seconds"}]}}, "blender_version"}``.
"""

import os
import sys
import time

import bpy
from mathutils import Vector

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import bl_common  # noqa: E402


def main(payload):
    spec = payload["spec"]
    bl_common.empty_scene()
    ob = bl_common.build_armature(spec)
    bl_common.set_pose(ob, spec["pose"])
    cons, targets, tips = {}, {}, {}
    for ik in spec["ik"]:
        c, t = bl_common.add_ik(ob, ik, pole=False)
        c.mute = True
        cons[ik["name"]], targets[ik["name"]], tips[ik["name"]] = c, t, ik["bone"]
    names = payload["bones"]
    runs = {}
    for solver in payload["solvers"]:
        ob.pose.ik_solver = solver["ik_solver"]
        per = {}
        for prob in payload["problems"]:
            name = prob["ik"]
            c, t = cons[name], targets[name]
            for other in cons.values():
                other.mute = other is not c
            if solver.get("iterations"):
                c.iterations = int(solver["iterations"])
            home = Vector(t.location)
            out = []
            for target in prob["targets"]:
                if solver["ik_solver"] == "ITASC":
                    for k, v in (solver.get("itasc") or {}).items():
                        setattr(ob.pose.ik_param, k, v)
                t.location = home  # back at the start pose's effector: no state carried between solves
                bpy.context.view_layer.update()
                t.location = Vector(target)
                t0 = time.perf_counter()
                bpy.context.view_layer.update()
                seconds = time.perf_counter() - t0
                state = bl_common.bone_state(ob, set(names) | {tips[name]})
                out.append({"tip": state[tips[name]]["tail"], "seconds": seconds,
                            "matrices": {n: state[n]["matrix"] for n in names}})
            t.location = home
            c.mute = True
            per[name] = out
        runs[solver["key"]] = per
    return {"runs": runs, "blender_version": bpy.app.version_string}


bl_common.run(main)
