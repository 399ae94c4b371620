"""Blender's IK as a peer of the solver benchmark (helpers of ``scripts/bench_solvers.py``).

The chain becomes the armature ikpose's Blender export builds
(:func:`ikpose.jobs.blender.rig_spec.rig_spec`: bones with the ASF axes as their local axes,
axes without a dof locked, ASF limits as IK limits) with one IK constraint on a tip bone
whose tail is the effector's end, its chain count every bone of the chain. Blender runs
``scripts/bl_bench_ik.py`` headless and returns JSON; the times are measured inside Blender
(the IK solve only: an evaluation with the constraint on minus the same with it muted).

Blender's IK limits are swing-twist, not the ASF's Euler ranges, and are widened to include
0 (see rig_spec), so its feasible set is close to but not the same as ikpose's.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from benchmarks.cases import Chain, Outcome, random_dofs

HERE = Path(__file__).resolve().parent
#: Blender's solvers: the Standard one (its constraint's default 500 iterations) and iTaSC with
#: its precision set to the benchmark's tolerance (absolute, scene units)
SOLVERS = (("blender-standard", "Blender Standard IK", "LEGACY", {}),
           ("blender-itasc", "Blender iTaSC (precision = tolerance)", "ITASC",
            {"precision": None, "reiteration_method": "ALWAYS", "iterations": 500}))


def run_blender(chain: Chain, blender: str | None, log, *, timeout: float = 900.0) -> tuple[dict, dict]:
    """``({key: [Outcome]}, facts)`` of Blender's solvers on ``chain``; ``({}, {"skipped":
    why})`` when Blender is not there, fails, or its FK disagrees with ikpose's."""
    from ikpose.jobs.blender import runner
    from ikpose.jobs.blender.rig_spec import Handle, blender_chain, frames, pose_spec, rig_spec

    try:
        exe = runner.find_blender(blender)
    except runner.BlenderError as exc:
        return {}, {"skipped": str(exc)}
    if exe is None:
        return {}, {"skipped": "no blender on PATH (set IKPOSE_BLENDER or pass --blender PATH)"}
    skel = chain.skel
    handle = Handle("bench", chain.bone, tuple(blender_chain(skel, skel.chain(chain.bone))))
    spec = rig_spec(skel, chain.start, handles=[handle], poles=False, name="bench")
    rng = np.random.default_rng(99)
    check_dofs = random_dofs(skel, chain.dofs, 5, rng, chain.start.dofs)
    fr = frames(skel)
    poses = [chain.start.copy() for _ in check_dofs]
    for p, q in zip(poses, check_dofs, strict=False):
        p.dofs[:] = q
    solvers = [{"key": k, "ik_solver": s, "itasc": {f: (chain.tolerance if v is None else v) for f, v in it.items()}}
               for k, _, s, it in SOLVERS]
    payload = {"spec": spec, "targets": chain.targets.tolist(), "solvers": solvers,
               "check_poses": [pose_spec(skel, p, fr, 1.0) for p in poses]}
    try:
        result = _run(exe, payload, timeout)
    except runner.BlenderError as exc:
        return {}, {"skipped": str(exc)}
    import ikpose

    want = np.asarray([ikpose.forward_kinematics(skel, p).ends[chain.bone] for p in poses])
    diff = float(np.max(np.linalg.norm(np.asarray(result["checks"]) - want, axis=1)))
    facts = {"label": f"Blender {result['blender_version']}", "fk_max_diff": diff, "executable": exe,
             "chain_count": spec["ik"][0]["chain_count"], "warnings": spec["warnings"],
             "seconds": result["_seconds"]}
    log(f"peer Blender {result['blender_version']} ({exe}): armature FK agrees with ikpose's to {diff:.2g} "
        f"(float32; max over 5 random poses); IK chain count {facts['chain_count']}")
    if not diff <= 1e-2 * chain.tolerance:
        return {}, {**facts, "skipped": f"its FK differs from ikpose's by {diff:.3g}"}
    out = {}
    for key, *_ in SOLVERS:
        rows = result["runs"][key]
        solves = []
        for t, r in zip(chain.targets, rows, strict=False):
            err = float(np.linalg.norm(np.asarray(r["tip"]) - t))
            solves.append(Outcome(1e3 * (r["on"] - r["off"]), err <= chain.tolerance, float("nan"), err))
        out[key] = solves
        facts[key] = {"median_on_ms": 1e3 * float(np.median([r["on"] for r in rows])),
                      "median_off_ms": 1e3 * float(np.median([r["off"] for r in rows]))}
    return out, facts


def labels() -> dict[str, str]:
    return {k: label for k, label, *_ in SOLVERS}


def _run(exe: str, payload: dict, timeout: float) -> dict:
    """Run ``bl_bench_ik.py`` in Blender (it imports ikpose's ``bl_common`` from the folder
    the payload names); BlenderError naming what went wrong."""
    import ikpose.jobs.blender as jb
    from ikpose.jobs.blender.runner import run_script

    payload = {**payload, "bl_common_dir": str(Path(jb.__file__).resolve().parent)}
    return run_script(HERE / "bl_bench_ik.py", payload, blender=exe, timeout=timeout)
