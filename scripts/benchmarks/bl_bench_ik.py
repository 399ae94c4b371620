"""Blender side of the solver benchmark: time Blender's own IK on the benchmark's chain.

Run by ``scripts/bench_blender.py`` through ``ikpose.jobs.blender.runner.run_script``
(``blender -b --factory-startup --python bl_bench_ik.py -- IN.json OUT.json``). bpy and
mathutils only, and ikpose's ``bl_common`` (which builds the armature) from the folder the
payload names.

Payload::

    {"bl_common_dir": ikpose's jobs/blender folder,
     "spec": armature spec with one IK handle (ikpose.jobs.blender.rig_spec, no pole),
     "targets": [[x, y, z], ...], "check_poses": [pose specs],
     "solvers": [{"key", "ik_solver": "LEGACY" | "ITASC", "itasc": {ik_param field: value}}]}

For every target, every solver in turn, the constraint on, then the same with it muted: the
target empty goes back to the start pose's effector (untimed evaluation; iTaSC's parameters
are set again, which resets its state), then to the target, the armature is tagged and the
depsgraph evaluated once, timed. The muted run's time is what the same evaluation costs
without the IK, so ``on - off`` is the IK solve. Result: ``{"runs": {key: [{"on", "off"
(seconds), "tip" [3]}]}, "checks": [tip of each check pose, constraint muted],
"blender_version"}``.
"""

import json
import os
import sys
import time

import bpy
from mathutils import Vector

with open(sys.argv[sys.argv.index("--") + 1], encoding="utf-8") as _f:
    sys.path.insert(0, json.load(_f)["bl_common_dir"])
import bl_common  # noqa: E402


def evaluate(ob, solver, c, t, home, target, mute):
    """Seconds of one depsgraph evaluation with the target moved from ``home`` to ``target``."""
    c.mute = mute
    if solver["ik_solver"] == "ITASC":
        for k, v in (solver.get("itasc") or {}).items():
            setattr(ob.pose.ik_param, k, v)
    t.location = home
    bpy.context.view_layer.update()
    t.location = Vector(target)
    ob.update_tag()
    t0 = time.perf_counter()
    bpy.context.view_layer.update()
    return time.perf_counter() - t0


def main(payload):
    spec = payload["spec"]
    bl_common.empty_scene()
    ob = bl_common.build_armature(spec)
    ik = spec["ik"][0]
    c, t = bl_common.add_ik(ob, ik, pole=False)
    tip = ob.pose.bones[ik["bone"]]
    c.mute = True
    checks = []
    for pose in payload["check_poses"]:
        bl_common.set_pose(ob, pose)
        bpy.context.view_layer.update()
        checks.append(list(tip.tail))
    bl_common.set_pose(ob, spec["pose"])
    bpy.context.view_layer.update()
    home = Vector(t.location)
    runs = {s["key"]: [] for s in payload["solvers"]}
    for target in payload["targets"]:
        for s in payload["solvers"]:
            ob.pose.ik_solver = s["ik_solver"]
            on = evaluate(ob, s, c, t, home, target, False)
            point = list(tip.tail)
            off = evaluate(ob, s, c, t, home, target, True)
            runs[s["key"]].append({"on": on, "off": off, "tip": point})
    c.mute = False
    return {"runs": runs, "checks": checks, "blender_version": bpy.app.version_string, "pid": os.getpid()}


bl_common.run(main)
