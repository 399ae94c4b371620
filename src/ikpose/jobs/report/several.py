"""The report's section on several goals and joint limits: a hand reaching random targets
while both feet and the head are pinned and the root is free, by each method (the bare
methods: posture and poles off), with how much the pins give way and how each method
treats the limits (solves ending with a joint at a limit, and the largest violation, which
must be 0)."""

from __future__ import annotations

import math

import numpy as np

from ikpose.core.fk import forward_kinematics
from ikpose.core.limbs import limbs
from ikpose.core.skeleton import Pose, Skeleton
from ikpose.errors import IKInputError
from ikpose.solvers import Goal, IKProblem, IKSettings, pin
from ikpose.solvers.methods import get_method, method_solver


def _setup(skel: Skeleton):
    """``(effector, pinned bones)``: a hand (or the first limb's effector) and the other
    legs' and the head's effectors, or None without two limbs."""
    found = limbs(skel)
    arms = [m for m in found if m.kind == "arm"] or [m for m in found if m.kind != "leg"]
    if not arms:
        return None
    hand = arms[0].effector
    pins = [m.effector for m in found if m.kind in ("leg", "other") and m.effector != hand]
    return (skel.names[hand], [skel.names[b] for b in pins]) if pins else None


def run_several(skel: Skeleton, keys, *, targets: int = 30, seed: int = 0, max_iterations: int = 100) -> dict | None:
    """Per method: success, iterations, ms, the pins' largest slip and the limits' use."""
    made = _setup(skel)
    if made is None:
        return None
    hand, pins = made
    rest = skel.rest_pose()
    fk = forward_kinematics(skel, rest)
    rng = np.random.default_rng([int(seed), 7])
    chain = skel.chain_dofs(hand)
    lo = np.clip(skel.limits[chain, 0], -math.pi / 2, math.pi / 2)
    hi = np.clip(skel.limits[chain, 1], -math.pi / 2, math.pi / 2)
    dofs = np.tile(rest.dofs, (targets, 1))
    moving = [d for d in chain if int(skel.layout.bone[d]) != 0]
    idx = [list(chain).index(d) for d in moving]
    dofs[:, moving] = lo[idx] + (hi[idx] - lo[idx]) * rng.uniform(size=(targets, len(moving)))
    ends = forward_kinematics(skel, Pose(np.tile(rest.root_translation, (targets, 1)), dofs)).ends[:, skel.index(hand)]
    goals = [Goal(hand, tuple(ends[0]), chain="root")] + [pin(skel, rest, b) for b in pins]
    height = skel.height
    out = {"effector": hand, "pins": pins, "targets": int(targets), "methods": {}}
    for k in keys:
        settings = get_method(k).settings(IKSettings(max_iterations=int(max_iterations), root_translation=True,
                                                     root_rotation=True))
        problem = IKProblem.build(skel, goals, settings)
        solver = method_solver(k)
        if get_method(k).limbs_only:
            try:
                solver.check(problem)
            except IKInputError as exc:  # the head's pin, the root free: not a two-bone limb task
                out.setdefault("not_applicable", {})[k] = f"n/a: {exc}"
                continue
        ok, its, ms, slip, at_limit, violation = [], [], [], [], 0, 0.0
        lim = np.stack([problem.lower, problem.upper], axis=1)
        for t in ends:
            p = problem.with_targets(np.concatenate([t[None], [fk.ends[skel.index(b)] for b in pins]]))
            r = solver.solve(p, rest)
            ok.append(bool(r.converged))
            its.append(int(r.iterations))
            ms.append(float(r.time_ms))
            f1 = forward_kinematics(skel, r.pose)
            slip.append(max(float(np.linalg.norm(f1.ends[skel.index(b)] - fk.ends[skel.index(b)])) for b in pins))
            x = np.concatenate([r.pose.dofs, r.pose.root_translation])[problem.unknowns]
            finite = np.isfinite(lim)
            gap = np.minimum(
                np.where(finite[:, 0], x - lim[:, 0], np.inf), np.where(finite[:, 1], lim[:, 1] - x, np.inf)
            )
            at_limit += bool(np.any(gap <= 1e-9))
            violation = max(violation, float(np.degrees(max(0.0, -float(gap.min())))) if len(gap) else 0.0)
        c = np.asarray(ok)
        out["methods"][k] = {
            "success_rate": float(c.mean()), "iterations_median": float(np.median(its)),
            "ms_median": float(np.median(ms)), "pin_slip_max": float(max(slip)) / height,
            "pin_slip_median": float(np.median(slip)) / height,
            "at_limit_share": at_limit / len(ends), "limit_violation_deg": violation,
        }
    return out


def write_several(doc, res: dict) -> None:
    s = res.get("several")
    if not s:
        return
    labels = res["config"]["labels"]
    doc.h(2, "Several goals at once, and the joint limits")
    doc.p(f"`{s['effector']}` reaches {s['targets']} random reachable targets (its chain up to the root, the root "
          f"free to turn and move) while {', '.join(f'`{b}`' for b in s['pins'])} are pinned where they stand "
          "(a pin weighs 100 times the goal). Pin slip: how far the pinned bones moved (% of the height). At a "
          "limit: the share of solves that end with at least one joint at its ASF limit; violation: the largest "
          "excursion past a limit (degrees; every method keeps it at 0).")
    head = ["method", "success", "iterations median", "ms median", "pin slip median (%)", "pin slip max (%)",
            "solves at a limit", "limit violation (deg)"]
    rows = []
    for k, m in s["methods"].items():
        rows.append([labels.get(k, k), f"{100 * m['success_rate']:.0f}%", f"{m['iterations_median']:.0f}",
                     f"{m['ms_median']:.3g}", f"{100 * m['pin_slip_median']:.2g}", f"{100 * m['pin_slip_max']:.2g}",
                     f"{100 * m['at_limit_share']:.0f}%", f"{m['limit_violation_deg']:.2g}"])
    for k, why in s.get("not_applicable", {}).items():
        rows.append([labels.get(k, k), why] + ["-"] * (len(head) - 2))
    doc.table(head, rows)
    best = max(s["methods"].items(), key=lambda kv: (kv[1]["success_rate"], -kv[1]["pin_slip_max"]))
    doc.p(f"{labels.get(best[0], best[0])} reached the most targets ({100 * best[1]['success_rate']:.0f}%) with the "
          f"pins within {100 * best[1]['pin_slip_max']:.2g}% of the height.")
