"""The report's DCC section: Blender's own IK against ikpose's methods on the same problems.

The problems (:func:`dcc_problems`): an arm and a leg (their limb chains,
:func:`ikpose.core.limbs.limb_chain`) and the arm to the root (root locked); the same random
reachable targets (FK of in-limit poses of the chain), the same start pose (rest) and
tolerance (1e-4 of the height) for every method. ikpose's methods come from the method
catalogue (:func:`ikpose.solvers.methods.methods`); Blender's (:data:`BLENDER_METHODS`) run
in one headless Blender launch on the armature of :mod:`ikpose.jobs.blender.rig_spec` (the
ASF axes, dofs as locks, ASF limits as IK limits, no pole targets).

Every result, ikpose's and Blender's, is measured the same way (:data:`MEASURES`) from the
bones' world rotations and the effector point, converted back to ASF dofs
(:mod:`ikpose.jobs.blender.pose_back`): reach error, angle change from the start pose (sum over
the chain of each joint's rotation angle), joint-limit violation in ASF terms, rotation about
axes the ASF joint does not have, time per solve. Naturalness measures (with and without
posing aids) belong in :data:`MEASURES` too.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ikpose.core.fk import forward_kinematics
from ikpose.core.limbs import chain_length, limb_chain, limbs
from ikpose.core.skeleton import Pose, Skeleton
from ikpose.jobs.blender.pose_back import asf_dofs_from_world, limit_violations, rotation_angle, world_from_blender
from ikpose.jobs.blender.rig_spec import Handle, blender_chain, frames, local_rotations, rig_spec
from ikpose.jobs.blender.runner import run_script
from ikpose.solvers.methods import get_method


@dataclass(frozen=True)
class DccProblem:
    """``key`` (``arm``, ``leg``, ``arm-to-root``), ``effector``, the Blender ``chain`` (bones
    from the effector up) and ikpose's ``chain_length`` (None: to the root)."""

    key: str
    label: str
    effector: int
    chain: tuple[int, ...]
    chain_length: int | None


@dataclass(frozen=True)
class BlenderMethod:
    key: str
    label: str
    ik_solver: str  # LEGACY (the Standard solver) or ITASC
    iterations: int | None = None  # the constraint's iterations (Standard)
    itasc: dict = field(default_factory=dict)  # ik_param settings; "precision": None means the tolerance


BLENDER_METHODS = (
    BlenderMethod("blender-standard", "Blender Standard IK", "LEGACY", 500),
    BlenderMethod("blender-itasc", "Blender iTaSC (defaults)", "ITASC"),
    BlenderMethod("blender-itasc-tuned", "Blender iTaSC (precision = tolerance, reiterate always)", "ITASC",
                  itasc={"precision": None, "reiteration_method": "ALWAYS", "iterations": 500}),
)


def dcc_problems(skel: Skeleton) -> list[DccProblem]:
    """An arm, a leg (left preferred) and the arm to the root, where the skeleton has them."""
    found = limbs(skel)
    out = []
    for kind in ("arm", "leg"):
        limb = next((m for m in found if m.kind == kind), None)
        if limb is None:
            continue
        chain = limb_chain(skel, limb.effector)
        out.append(DccProblem(kind, f"{skel.names[limb.effector]} ({kind}: {len(blender_chain(skel, chain))} bones)",
                              limb.effector, tuple(blender_chain(skel, chain)), chain_length(skel, chain)))
    arm = next((m for m in found if m.kind == "arm"), None) or (found[0] if found else None)
    if arm is not None:
        to_root = blender_chain(skel, skel.chain(arm.effector)[:-1])
        out.append(DccProblem("arm-to-root", f"{skel.names[arm.effector]} (to the root, root fixed)", arm.effector,
                              tuple(to_root), None))
    return out


def dcc_targets(skel: Skeleton, problem: DccProblem, n: int, seed: int) -> np.ndarray:
    """``n`` reachable targets ``(n, 3)``: the effector's end in poses whose chain dofs are
    uniform within their limits (infinite limits: +-90 degrees), other dofs at rest."""
    rng = np.random.default_rng([int(seed), int(problem.effector), len(problem.chain), 11])
    dofs = np.concatenate([np.arange(skel.dof_slice(b).start, skel.dof_slice(b).stop) for b in problem.chain])
    lo = np.clip(skel.limits[dofs, 0], -math.pi / 2, math.pi / 2)
    hi = np.clip(skel.limits[dofs, 1], -math.pi / 2, math.pi / 2)
    rest = skel.rest_pose()
    q = np.tile(rest.dofs, (n, 1))
    q[:, dofs] = lo + (hi - lo) * rng.uniform(size=(n, len(dofs)))
    fk = forward_kinematics(skel, Pose(np.tile(rest.root_translation, (n, 1)), q))
    return np.asarray(fk.ends[:, problem.effector])


# ----------------------------------------------------------------------------- measuring


@dataclass
class Solve:
    """One solve's outcome, whoever made it: the effector point, every bone's world rotation
    ``(n_bones, 3, 3)``, the time, and the measuring context."""

    skel: Skeleton
    problem: DccProblem
    start_local: np.ndarray  # (n_bones, 3, 3) the start pose's local rotations
    start_dofs: np.ndarray
    target: np.ndarray
    point: np.ndarray
    world: np.ndarray
    ms: float
    dofs: np.ndarray = None
    off_axis: np.ndarray = None

    def __post_init__(self):
        self.dofs, self.off_axis = asf_dofs_from_world(self.skel, self.world, self.start_dofs)


def _angle_change(s: Solve) -> float:
    local = np.einsum("bji,bjk->bik", s.world[np.maximum(s.skel.parents, 0)], s.world)
    local[0] = s.world[0]
    chain = list(s.problem.chain)
    return float(np.degrees(rotation_angle(np.einsum("bji,bjk->bik", s.start_local[chain], local[chain])).sum()))


def _worst_violation(s: Solve) -> tuple[float, str]:
    dofs = np.concatenate([np.arange(s.skel.dof_slice(b).start, s.skel.dof_slice(b).stop) for b in s.problem.chain])
    v = limit_violations(s.skel, s.dofs, dofs)
    k = int(np.argmax(v)) if len(v) else 0
    return (float(np.degrees(v[k])), s.skel.dof_names()[dofs[k]]) if len(v) else (0.0, "")


def _at_limit(s: Solve) -> list[list]:
    """The chain's dofs that ended within 0.1 degree of a finite limit: ``[name, limit in
    degrees, start value in degrees]``."""
    names = s.skel.dof_names()
    out = []
    for b in s.problem.chain:
        for d in range(s.skel.dof_slice(b).start, s.skel.dof_slice(b).stop):
            for lim in s.skel.limits[d]:
                if abs(s.dofs[d] - lim) < math.radians(0.1):
                    out.append([names[d], float(np.degrees(lim)), float(np.degrees(s.start_dofs[d]))])
    return out


def _worst_off_axis(s: Solve) -> tuple[float, str]:
    chain = list(s.problem.chain)
    k = int(np.argmax(s.off_axis[chain]))
    return float(np.degrees(s.off_axis[chain][k])), s.skel.names[chain[k]]


#: per-solve measures: (key, function(Solve) -> number or (number, where)); the summary and the
#: report's table take their columns from here
MEASURES: tuple[tuple[str, Callable], ...] = (
    ("error", lambda s: float(np.linalg.norm(s.point - s.target))),
    ("angle_change_deg", _angle_change),
    ("violation_deg", _worst_violation),
    ("off_axis_deg", _worst_off_axis),
    ("at_limit", _at_limit),
    ("ms", lambda s: s.ms),
)


def measure(solves: list[Solve], tolerance: float) -> dict:
    """Per-solve lists of every measure (``<key>_where`` for the bone or dof), and a summary."""
    out: dict = {}
    for key, fn in MEASURES:
        vals = [fn(s) for s in solves]
        if vals and isinstance(vals[0], tuple):
            out[key], out[key + "_where"] = [v[0] for v in vals], [v[1] for v in vals]
        else:
            out[key] = vals
    err = np.asarray(out["error"])
    ok = err <= tolerance
    viol = np.asarray(out["violation_deg"])
    off = np.asarray(out["off_axis_deg"])
    worst_v = int(np.argmax(viol)) if len(viol) else 0
    worst_o = int(np.argmax(off)) if len(off) else 0
    out["success"] = ok.tolist()
    stuck: dict = {}
    for miss, hits in zip(~ok, out["at_limit"], strict=False):
        for name, lim, start in hits if miss else ():
            n, _, _ = stuck.get((name, lim), (0, lim, start))
            stuck[(name, lim)] = (n + 1, lim, start)
    top = max(stuck, key=lambda k: stuck[k][0]) if stuck else None
    out["summary"] = {
        "misses": int((~ok).sum()), "miss_at_limit_dof": top[0] if top else "",
        "miss_at_limit_count": int(stuck[top][0]) if top else 0,
        "miss_at_limit_deg": stuck[top][1] if top else None, "miss_at_limit_start_deg": stuck[top][2] if top else None,
        "success_rate": float(ok.mean()),
        "error_median": float(np.median(err)), "error_max": float(err.max()),
        "angle_change_median_deg": float(np.median(out["angle_change_deg"])),
        "violating_share": float(np.mean(viol > 0.01)),
        "violation_max_deg": float(viol.max()), "violation_max_where": out["violation_deg_where"][worst_v],
        "off_axis_max_deg": float(off.max()), "off_axis_max_where": out["off_axis_deg_where"][worst_o],
        "ms_median": float(np.median(out["ms"])),
    }
    return out


# ----------------------------------------------------------------------------- the run


def _ikpose_solves(skel, problem, targets, spec, max_iterations, start) -> tuple[list, float]:
    from ikpose.solvers import Goal, IKProblem, IKSettings, get_solver

    settings = spec.settings(IKSettings(max_iterations=int(max_iterations), locked=(skel.names[0],),
                                        chain_length=problem.chain_length))
    p0 = IKProblem.build(skel, [Goal(skel.names[problem.effector], tuple(float(v) for v in targets[0]))], settings)
    solver = get_solver(spec.solver)
    solver.solve(p0, start)  # warm-up
    out = []
    for t in targets:
        r = solver.solve(p0.with_targets(t[None]), start)
        fk = forward_kinematics(skel, r.pose)
        out.append((np.asarray(fk.ends[problem.effector]), np.asarray(fk.R_world), float(r.time_ms)))
    return out, float(p0.tolerance)


def run_dcc(skel: Skeleton, methods: list[str], *, targets: int, seed: int, max_iterations: int, blender=None,
            progress=None) -> dict:
    """The DCC section's numbers (JSON-ready): every ikpose method in ``methods`` and every
    :data:`BLENDER_METHODS` on :func:`dcc_problems`. Raises
    :class:`~ikpose.jobs.blender.runner.BlenderError` when Blender fails."""
    problems = dcc_problems(skel)
    start = skel.rest_pose()
    start_local = local_rotations(skel, start.dofs)
    fr = frames(skel)
    tolerance = 1e-4 * skel.height
    tgt = {p.key: dcc_targets(skel, p, targets, seed) for p in problems}
    results: dict = {p.key: {} for p in problems}
    labels: dict = {}
    raw: dict = {p.key: {} for p in problems}
    for key in methods:
        spec = get_method(key)
        labels[spec.key] = spec.short
        for p in problems:
            solves, tolerance = _ikpose_solves(skel, p, tgt[p.key], spec, max_iterations, start)
            raw[p.key][spec.key] = solves
            if progress:
                progress(f"dcc {p.key} / {spec.key}")
    handles = [Handle(p.key, p.effector, p.chain) for p in problems]
    armature = rig_spec(skel, start, handles=handles, poles=False, name="dcc")
    to_blender = {v: k for k, v in armature["renamed"].items()}  # names over Blender's 63 bytes
    solvers = [{"key": m.key, "ik_solver": m.ik_solver, "iterations": m.iterations,
                "itasc": {k: (tolerance if v is None else v) for k, v in m.itasc.items()}} for m in BLENDER_METHODS]
    payload = {"spec": armature, "problems": [{"ik": p.key, "targets": tgt[p.key].tolist()} for p in problems],
               "solvers": solvers, "bones": [to_blender.get(n, n) for n in skel.names]}
    bl = run_script("dcc", payload, blender=blender)
    if progress:
        progress("dcc blender")
    for m in BLENDER_METHODS:
        labels[m.key] = m.label
        for p in problems:
            raw[p.key][m.key] = [(np.asarray(r["tip"]),
                                  world_from_blender(skel, fr, {armature["renamed"].get(k, k): v
                                                                for k, v in r["matrices"].items()}),
                                  1000.0 * r["seconds"]) for r in bl["runs"][m.key][p.key]]
    for p in problems:
        for key, solves in raw[p.key].items():
            results[p.key][key] = measure([Solve(skel, p, start_local, start.dofs, t, pt, w, ms)
                                           for t, (pt, w, ms) in zip(tgt[p.key], solves, strict=False)], tolerance)
    return {
        "blender_version": bl.get("blender_version"), "blender_seconds": bl.get("_seconds"),
        "tolerance": tolerance, "targets": int(targets), "start_pose": "rest",
        "problems": [{"key": p.key, "label": p.label, "effector": skel.names[p.effector],
                      "chain": [skel.names[b] for b in p.chain], "chain_length": p.chain_length,
                      "targets": tgt[p.key].tolist()} for p in problems],
        "methods": {"ikpose": [get_method(k).key for k in methods], "blender": [m.key for m in BLENDER_METHODS]},
        "labels": labels, "results": results, "warnings": armature["warnings"],
    }
