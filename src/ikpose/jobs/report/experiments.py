"""The solver comparison report (``ikpose compare``): every method on the same problems.

:func:`run_comparison` computes everything (numbers only, no pictures) into a plain dict
(what ``results.json`` holds); :func:`ikpose.jobs.report.document.write_report` draws the
figures (:mod:`.figures`, matplotlib) and the offscreen pictures (:mod:`.pictures`), and writes
``report.md`` and ``report.html`` (same content) next to them. Every number in the report
comes from that run.

The problems, for each effector (default: a hand, a foot and the head, found by name, or
leaf bones for skeletons without those names); the chain is the effector up to the root,
the root's own dofs locked (the body does not tip over), start pose = rest pose:

* **reachable targets**: FK of random in-limit poses of the chain (seeded); success rate,
  iterations and milliseconds to converge (median, p95), error after each iteration;
* **rotation distribution**: mean |angle change| per joint from the effector up, over the
  converged solves (CCD is known to over-rotate the joints nearest the effector);
* **drag along a path**: consecutive targets on a smooth closed path (FK of a joint-space loop),
  each solve warm-started from the previous result: frame-to-frame dof change (jitter), mean and max;
* **near singular**: the rest pose of a limb is fully stretched; targets just beyond and
  just inside the reach along the limb: iterations, final error, largest single-iteration
  joint jump;
* **unreachable**: a target far beyond the reach: final error, reason, and the final pose;
* **DCC** (when ``config.blender`` names a Blender executable): Blender's own IK against
  every method on an arm, a leg and the arm to the root (:mod:`.dcc`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ikpose.core.fk import forward_kinematics
from ikpose.core.skeleton import Pose, Skeleton
from ikpose.errors import IkposeError
from ikpose.solvers.methods import Method, get_method, methods

__all__ = ["CompareConfig", "default_effectors", "sample_targets", "run_comparison", "drag_path", "problem_for"]


@dataclass
class CompareConfig:
    effectors: Sequence[str] = ()
    targets: int = 100
    seed: int = 0
    methods: Sequence[str] = ()
    max_iterations: int = 100
    drag_steps: int = 90
    strip_size: tuple = (200, 200)
    blender: str | None = None  # a Blender executable: run the DCC comparison with it
    dcc_targets: int | None = None  # targets per DCC problem (default: min(targets, 50))
    dcc_note: str = ""  # why there is no DCC section (shown in the report)
    posing: bool = True  # the posing tasks with and without the posing aids


# ----------------------------------------------------------------------------- problems


def default_effectors(skel: Skeleton) -> list[str]:
    """A hand, a foot and the head by name (left side preferred); otherwise leaf bones
    with the longest chains (distinct branches), up to three."""
    names = [n for n in skel.names[1:]]
    low = {n: n.lower() for n in names}
    out: list[str] = []

    def pick(words, avoid=()):
        cands = [n for n in names if any(w in low[n] for w in words) and not any(a in low[n] for a in avoid)
                 and n not in out and _movable(skel, n)]
        if not cands:
            return
        cands.sort(key=lambda n: (not (low[n].startswith("l") or "left" in low[n] or low[n].endswith("_l")), len(n)))
        out.append(cands[0])

    pick(("hand",), ("thumb", "finger", "index", "end"))
    pick(("foot", "ankle"), ("toe", "end"))
    pick(("head",), ("end", "top"))
    if len(out) < 3:
        leaves = [n for i, n in enumerate(skel.names) if i > 0 and len(skel.children(i)) == 0 and _movable(skel, n)]
        leaves.sort(key=lambda n: -len(skel.chain(n)))
        used = {int(b) for n in out for b in skel.chain(n)[:-1]}
        for n in leaves:
            if len(out) >= 3:
                break
            ch = {int(b) for b in skel.chain(n)[:2]}
            if n not in out and not (ch & used):
                out.append(n)
                used |= {int(b) for b in skel.chain(n)[:-1]}
    if not out:
        raise IkposeError(f"no bone of {skel.name or skel.path!r} has dofs to move")
    return out


def _movable(skel: Skeleton, bone: str) -> bool:
    dofs = [d for d in skel.chain_dofs(bone) if int(skel.layout.bone[d]) != 0]
    return len(dofs) > 0


def problem_for(skel: Skeleton, effector: str, spec: Method, max_iterations: int, target=None, *,
                chain_length: int | None = None):
    """The compiled problem of one effector and method (root dofs locked)."""
    from ikpose.solvers import Goal, IKProblem, IKSettings

    s = spec.settings(IKSettings(max_iterations=int(max_iterations), locked=(skel.names[0],),
                                 chain_length=chain_length))
    t = np.zeros(3) if target is None else np.asarray(target, float)
    return IKProblem.build(skel, [Goal(effector, tuple(float(v) for v in t))], s)


def _chain_dofs(skel: Skeleton, effector: str) -> np.ndarray:
    return np.asarray([d for d in skel.chain_dofs(effector) if int(skel.layout.bone[d]) != 0], dtype=np.int64)


def sample_targets(skel: Skeleton, effector: str, n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """``n`` reachable targets ``(n, 3)`` for ``effector``: FK of poses whose chain dofs are
    uniform within their limits (infinite limits: +-90 degrees), other dofs at rest; and
    those poses' dof vectors ``(n, n_dofs)``. Deterministic for a seed and effector."""
    rng = np.random.default_rng([int(seed), skel.index(effector)])
    sl = _chain_dofs(skel, effector)
    lo = np.clip(skel.limits[sl, 0], -math.pi / 2, math.pi / 2)
    hi = np.clip(skel.limits[sl, 1], -math.pi / 2, math.pi / 2)
    rest = skel.rest_pose()
    dofs = np.tile(rest.dofs, (n, 1))
    dofs[:, sl] = lo + (hi - lo) * rng.uniform(size=(n, len(sl)))
    poses = Pose(np.tile(rest.root_translation, (n, 1)), dofs)
    ends = forward_kinematics(skel, poses).ends[:, skel.index(effector)]
    return np.asarray(ends), dofs


def _pct(a, q):
    a = np.asarray(a, float)
    return float(np.percentile(a, q)) if len(a) else None


def _pivot_and_reach(skel: Skeleton, effector: str, problem) -> tuple[np.ndarray, float]:
    fk = forward_kinematics(skel, skel.rest_pose())
    tb = int(problem.top_bone[0])
    return fk.starts[tb], float(problem.reach[0])


def drag_path(skel: Skeleton, effector: str, steps: int, seed: int = 0) -> np.ndarray:
    """A smooth closed path of ``steps + 1`` reachable targets ``(steps + 1, 3)``: the
    effector positions along a loop in joint space, every chain dof swinging sinusoidally
    around the middle of its range (amplitude 30% of the range, seeded phases)."""
    rng = np.random.default_rng([int(seed), skel.index(effector), 7])
    sl = _chain_dofs(skel, effector)
    lo = np.clip(skel.limits[sl, 0], -math.pi / 2, math.pi / 2)
    hi = np.clip(skel.limits[sl, 1], -math.pi / 2, math.pi / 2)
    phase = rng.uniform(0, 2 * math.pi, len(sl))
    t = np.linspace(0.0, 2 * math.pi, steps + 1)
    rest = skel.rest_pose()
    dofs = np.tile(rest.dofs, (steps + 1, 1))
    dofs[:, sl] = (lo + hi) / 2 + 0.3 * (hi - lo) * np.sin(t[:, None] + phase)
    poses = Pose(np.tile(rest.root_translation, (steps + 1, 1)), dofs)
    return np.asarray(forward_kinematics(skel, poses).ends[:, skel.index(effector)])


def limb_chain_length(skel: Skeleton, effector: str) -> int:
    """Bones with dofs from the effector up to the first ball joint (3 rotational dofs),
    at least 2: the limb (hand to shoulder, foot to hip, head to the neck)."""
    n = 0
    for b in skel.chain(effector):
        b = int(b)
        if b == 0:
            break
        k = int(skel.layout.start[b + 1] - skel.layout.start[b])
        if k == 0:
            continue
        n += 1
        if k >= 3 and n >= 2:
            break
    return max(n, 1)


# ----------------------------------------------------------------------------- the run


def run_comparison(skel: Skeleton, config: CompareConfig, *, progress=None) -> dict:
    """Run every comparison; returns the results dict (JSON-ready)."""
    from ikpose.solvers import get_solver

    effectors = list(config.effectors) or default_effectors(skel)
    for e in effectors:
        skel.index(e)
    asked = [get_method(k).key for k in config.methods] if config.methods else [m.key for m in methods()]
    keys = [k for k in asked if not get_method(k).limbs_only]
    if not keys:
        raise IkposeError(f"{', '.join(asked)} solve legs and arms only; the comparison's chains run to the root: "
                          "add a general method (dls, ccd, ...)")
    specs = [get_method(k) for k in keys]
    # a limbs-only method (two-bone) has no part in the chains to the root, only in the
    # posing and several-goals sections
    not_run = {k: "limbs only: these chains run from the effector to the root (see the posing tasks)"
               for k in asked if get_method(k).limbs_only}
    if config.targets < 1:
        raise IkposeError(f"--targets must be >= 1, not {config.targets}")
    start = skel.rest_pose()
    height = None
    out: dict = {
        "skeleton": {"name": skel.name, "path": str(skel.path), "bones": skel.n_bones, "dofs": skel.n_dofs},
        "config": {
            "effectors": effectors,
            "targets": int(config.targets),
            "seed": int(config.seed),
            "methods": [s.key for s in specs],
            "labels": {**{s.key: s.short for s in specs}, **{k: get_method(k).short for k in not_run}},
            "max_iterations": int(config.max_iterations),
            "drag_steps": int(config.drag_steps),
            "start_pose": "rest",
            "chain": "effector up to the root, root dofs locked",
            "not_run": not_run,
        },
        "effectors": {},
    }
    total = len(effectors) * len(specs) + (1 + 3 * len(specs) if config.blender else 0)
    done = 0
    for e in effectors:
        targets, target_dofs = sample_targets(skel, e, config.targets, config.seed)
        eres: dict = {"targets": targets.tolist(), "methods": {}}
        chain_bones = None
        for spec in specs:
            solver = get_solver(spec.solver)
            problem = problem_for(skel, e, spec, config.max_iterations, targets[0])
            height = problem.height
            if chain_bones is None:
                active = set(int(skel.layout.bone[d]) for d in problem.active)
                chain_bones = [int(b) for b in skel.chain(e) if int(b) in active]
                eres["chain"] = [skel.names[b] for b in chain_bones]
                eres["tolerance"] = problem.tolerance
                eres["reach"] = float(problem.reach[0])
            solver.solve(problem, start)  # warm-up (caches, first-call costs)
            conv, iters, ms, err, hist, reasons, dpb = [], [], [], [], [], [], []
            for t in targets:
                r = solver.solve(problem.with_targets(t[None]), start)
                conv.append(bool(r.converged))
                iters.append(int(r.iterations))
                ms.append(float(r.time_ms))
                err.append(float(r.error))
                hist.append([float(h) for h in r.history])
                reasons.append(r.reason.value)
                dq = np.abs(np.asarray(r.pose.dofs) - np.asarray(start.dofs))
                dpb.append([float(np.degrees(dq[skel.dof_slice(b)].sum())) for b in chain_bones])
            c = np.asarray(conv)
            it_c = np.asarray(iters)[c]
            ms_c = np.asarray(ms)[c]
            dpb_a = np.asarray(dpb)
            m = {
                "converged": conv, "iterations": iters, "time_ms": ms, "final_error": err, "reason": reasons,
                "history": hist,
                "summary": {
                    "success_rate": float(c.mean()),
                    "iterations_median": _pct(it_c, 50), "iterations_p95": _pct(it_c, 95),
                    "ms_median": _pct(ms_c, 50), "ms_p95": _pct(ms_c, 95),
                    "final_error_median": _pct(err, 50),
                },
                "rotation_per_joint_deg": (dpb_a[c].mean(axis=0).tolist() if c.any() else [None] * len(chain_bones)),
            }
            m["drag"] = _drag(skel, e, spec, solver, config)
            m["singular"] = _singular(skel, e, spec, solver, config)
            m["unreachable"] = _unreachable(skel, e, spec, solver, config)
            eres["methods"][spec.key] = m
            done += 1
            if progress:
                progress(done, total, f"{e} / {spec.key}")
        out["effectors"][e] = eres
    out["height"] = height
    from ikpose.jobs.report.several import run_several

    several = run_several(
        skel,
        [s.key for s in specs] + list(not_run),
        targets=min(int(config.targets), 30),
        seed=config.seed,
        max_iterations=config.max_iterations,
    )
    if several is not None:
        out["several"] = several
    if config.posing:
        from ikpose.jobs.report.posing import run_posing

        out["posing"] = run_posing(
            skel,
            [s.key for s in specs] + list(not_run),
            progress=(lambda what: progress(done, total, what)) if progress else None,
        )
    if config.blender:
        from ikpose.jobs.report.dcc import run_dcc

        def step(what):
            nonlocal done
            done += 1
            if progress:
                progress(min(done, total), total, what)

        n = config.dcc_targets or min(int(config.targets), 50)
        out["dcc"] = run_dcc(skel, [s.key for s in specs], targets=n, seed=config.seed,
                             max_iterations=config.max_iterations, blender=config.blender, progress=step)
    elif config.dcc_note:
        out["dcc_note"] = config.dcc_note
    return out


def _drag(skel, e, spec, solver, config) -> dict:
    p0 = problem_for(skel, e, spec, config.max_iterations)
    path = drag_path(skel, e, config.drag_steps, config.seed)
    pose = solver.solve(p0.with_targets(path[:1]), skel.rest_pose()).pose
    prev = np.asarray(pose.dofs)
    steps_deg, errs, conv = [], [], []
    for t in path[1:]:
        r = solver.solve(p0.with_targets(t[None]), pose)
        pose = r.pose
        q = np.asarray(pose.dofs)
        steps_deg.append(float(np.degrees(np.abs(q - prev).max())))
        errs.append(float(r.error))
        conv.append(bool(r.converged))
        prev = q
    s = np.asarray(steps_deg)
    return {"path": path.tolist(), "step_max_dof_change_deg": steps_deg, "error": errs,
            "jitter_mean_deg": float(s.mean()), "jitter_max_deg": float(s.max()),
            "converged_share": float(np.mean(conv))}


def _singular(skel, e, spec, solver, config) -> dict:
    """Targets along the stretched limb of the rest pose, just beyond and just inside reach."""
    p0 = problem_for(skel, e, spec, config.max_iterations, chain_length=limb_chain_length(skel, e))
    fk = forward_kinematics(skel, skel.rest_pose())
    pivot, reach = _pivot_and_reach(skel, e, p0)
    end = fk.ends[skel.index(e)]
    d = end - pivot
    dist = float(np.linalg.norm(d))
    d = d / dist if dist > 0 else np.array([0.0, -1.0, 0.0])
    out = {
        "rest_distance_over_reach": dist / reach if reach > 0 else None,
        "chain": [
            skel.names[int(b)] for b in skel.chain(e) if int(b) in set(int(skel.layout.bone[d]) for d in p0.active)
        ],
    }
    for name, frac in (("beyond", 1.05), ("inside", 0.9)):
        t = pivot + frac * (reach if name == "beyond" else dist) * d
        problem = p0.with_targets(t[None])
        res, pose, jumps, where = None, skel.rest_pose(), [], []
        q_prev = np.asarray(pose.dofs)
        for _ in range(config.max_iterations):
            before = res.state if res is not None else None
            res = solver.step(problem, pose, iterations=1, state=before)
            pose = res.pose
            q = np.asarray(pose.dofs)
            dq = np.abs(q - q_prev)
            k = int(np.argmax(dq))
            jumps.append(float(np.degrees(dq[k])))
            where.append({"dof": skel.dof_names()[k], "from_deg": float(np.degrees(q_prev[k])),
                          "to_deg": float(np.degrees(q[k])),
                          "at_limit": bool(np.isclose(q[k], skel.limits[k, 0], atol=1e-9)
                                           or np.isclose(q[k], skel.limits[k, 1], atol=1e-9)),
                          "restart": bool(res.state.restarts > (before.restarts if before else 0)),
                          "nudge": bool(res.state.nudges > (before.nudges if before else 0))})
            q_prev = q
            if res.done:
                break
        out[name] = {
            "target_distance": frac,
            "relative_to": "reach" if name == "beyond" else "rest distance",
            "iterations": int(res.state.total_iterations),
            "converged": bool(res.converged),
            "reason": res.reason.value,
            "final_error": float(res.error),
            "max_jump_deg": float(max(jumps)) if jumps else 0.0,
            "history": [float(h) for h in res.history],
        }
        if jumps:
            k = int(np.argmax(jumps))
            out[name]["max_jump"] = dict(where[k], iteration=k + 1)
    return out


def _unreachable(skel, e, spec, solver, config) -> dict:
    p0 = problem_for(skel, e, spec, config.max_iterations)
    pivot, reach = _pivot_and_reach(skel, e, p0)
    t = unreachable_target(skel, e, p0)
    r = solver.solve(p0.with_targets(t[None]), skel.rest_pose())
    best = float(np.linalg.norm(t - pivot) - reach)
    return {"target": t.tolist(), "final_error": float(r.error), "lower_bound": best, "reason": r.reason.value,
            "iterations": int(r.iterations), "time_ms": float(r.time_ms),
            "pose_dofs": np.asarray(r.pose.dofs).tolist()}


def unreachable_target(skel, e, problem) -> np.ndarray:
    """A target 1.25 x the reach from the chain's pivot, forward and up (+z, +y)."""
    pivot, reach = _pivot_and_reach(skel, e, problem)
    d = np.array([0.35, 0.5, 0.8])
    d /= np.linalg.norm(d)
    return pivot + 1.25 * reach * d


def base_settings(skel, config):
    from ikpose.solvers import IKSettings

    return IKSettings(max_iterations=int(config.max_iterations), locked=(skel.names[0],))
