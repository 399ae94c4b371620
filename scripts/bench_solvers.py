"""Benchmark the IK solvers (issue 3): 200 random reachable targets (fixed seed) for a hand
chain up to the root (its rotation included), start pose zero, tolerance 1e-4 x skeleton height, on the bundled
skeleton and a CMU one. Per method: median / p95 ms per solve, iterations, success rate,
final error. Also a whole-body solve (hand goal, both feet and head pinned, all dofs), the
batched API (solves/s at batch 1, 100, 10000) and ikpy on an equivalent chain (if installed).

    PYTHONPATH=src python scripts/bench_solvers.py [--json] [--targets N] [--ikpy-targets N]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from ikpose.core.fk import forward_kinematics  # noqa: E402
from ikpose.core.skeleton import Pose  # noqa: E402
from ikpose.formats.loading import load_skeleton
from ikpose.solvers import Goal, IKProblem, IKSettings, get_solver, pin, solve_batch  # noqa: E402

SKELETONS = [ROOT / "assets" / "asf" / "ikpose_humanoid.asf", ROOT.parent / "shared" / "mocap" / "cmu" / "16.asf"]
METHODS = [("dls", "analytic"), ("jacobian", "analytic"), ("jacobian", "numeric"), ("ccd", "analytic")]


def random_dofs(skel, n, rng, dofs=None):
    lim = np.where(np.isfinite(skel.limits), skel.limits, np.array([-np.pi, np.pi]))
    out = np.zeros((n, skel.n_dofs))
    idx = np.arange(skel.n_dofs) if dofs is None else np.asarray(dofs)
    out[:, idx] = rng.uniform(lim[idx, 0], lim[idx, 1], size=(n, len(idx)))
    return out


def stats(results):
    t = np.array([r.time_ms for r in results])
    ok = np.array([r.converged for r in results])
    return {
        "median_ms": float(np.median(t)), "p95_ms": float(np.percentile(t, 95)),
        "median_ms_converged": float(np.median(t[ok])) if ok.any() else None,
        "mean_iterations": float(np.mean([r.iterations for r in results])),
        "median_iterations": float(np.median([r.iterations for r in results])),
        "success_rate": float(ok.mean()),
        "median_error": float(np.median([r.error for r in results])),
        "max_error": float(np.max([r.error for r in results])),
    }


def ikpy_chain(skel, bone):
    """An ikpy chain equivalent to the ASF chain root -> ``bone``: one revolute link per dof
    (rest world rotations are the identity, so dof axes are the rest-frame slot axes)."""
    from ikpy.chain import Chain
    from ikpy.link import OriginLink, URDFLink

    chain = list(skel.chain(bone))[::-1]
    links = [OriginLink()]
    lay = skel.layout
    pending = np.zeros(3)
    for b in chain:
        for s in (2, 1, 0):  # C M C^-1 = S2 S1 S0: S2 outermost
            d = int(lay.rot_slot_dof[b, s])
            if d < 0:
                continue
            lo, hi = skel.limits[d]
            links.append(URDFLink(
                name=f"{skel.names[b]}.{s}", origin_translation=pending.copy(), origin_orientation=np.zeros(3),
                rotation=lay.rot_slot_axis[b, s].copy(),
                bounds=(float(lo) if math.isfinite(lo) else -1e9, float(hi) if math.isfinite(hi) else 1e9)))
            pending = np.zeros(3)
        pending = pending + skel.lengths[b] * skel.directions[b]
    links.append(URDFLink(name="tip", origin_translation=pending, origin_orientation=np.zeros(3), rotation=None,
                          joint_type="fixed"))
    mask = [False] + [True] * (len(links) - 2) + [False]
    return Chain(links, active_links_mask=mask)


def bench_skeleton(path, n_targets, n_ikpy, log):
    skel = load_skeleton(path)
    rng = np.random.default_rng(2024)
    effector = "lhand"
    b = skel.index(effector)
    dofs = random_dofs(skel, n_targets, rng)
    targets = forward_kinematics(skel, Pose(np.zeros((n_targets, 3)), dofs)).ends[:, b]
    out = {"skeleton": path.name, "n_targets": n_targets, "chain_dofs": int(len(skel.chain_dofs(b)))}  # incl. root
    zero = skel.zero_pose()
    for method, jac in METHODS:
        # the whole chain up to and including the root's rotation (as the ikpy chain below)
        prob = IKProblem.build(skel, [Goal(effector, tuple(targets[0]))], IKSettings(jacobian=jac, root_rotation=True))
        out["tolerance"] = prob.tolerance
        solver = get_solver(method)
        solver.solve(prob, zero)  # warm up
        res = [solver.solve(prob.with_targets([t]), zero) for t in targets]
        key = method if method != "jacobian" else f"jacobian-{jac}"
        out[key] = stats(res)
        log(f"  {key:18s} median {out[key]['median_ms']:.3f} ms  p95 {out[key]['p95_ms']:.3f} ms  "
            f"iters {out[key]['mean_iterations']:.1f}  success {out[key]['success_rate']:.1%}  "
            f"median error {out[key]['median_error']:.2e}")
    # whole body: hand goal, feet and head pinned, all dofs on the way (legs via the pins)
    arm = np.concatenate([np.arange(skel.dof_slice(x).start, skel.dof_slice(x).stop)
                          for x in skel.chain(b) if skel.names[x] in ("lclavicle", "lhumerus", "lradius", "lwrist", "lhand")])
    wb_dofs = random_dofs(skel, n_targets, np.random.default_rng(7), arm)
    wb_targets = forward_kinematics(skel, Pose(np.zeros((n_targets, 3)), wb_dofs)).ends[:, b]
    pins = [pin(skel, zero, x) for x in ("lfoot", "rfoot", "head")]
    # all dofs on the goals' chains, the root's rotation and translation included
    prob = IKProblem.build(skel, [Goal(effector, tuple(wb_targets[0]))] + pins,
                           IKSettings(root_rotation=True, root_translation=True))
    out["whole_body_dofs"] = int(len(prob.active))
    for method in ("dls", "jacobian", "ccd"):
        solver = get_solver(method)
        res = [solver.solve(prob.with_targets([t] + [p.target for p in pins]), zero) for t in wb_targets]
        out[f"whole_body_{method}"] = stats(res)
        st = out[f"whole_body_{method}"]
        log(f"  whole body {method:8s} ({out['whole_body_dofs']} dofs, 4 goals) median {st['median_ms']:.3f} ms  "
            f"p95 {st['p95_ms']:.3f} ms  success {st['success_rate']:.1%}")
    # batched
    prob = IKProblem.build(skel, [Goal(effector, tuple(targets[0]))], IKSettings(root_rotation=True))
    batch = {}
    for B in (1, 100, 10000):
        bt = targets[np.arange(B) % n_targets]
        reps = 20 if B == 1 else (3 if B == 100 else 1)
        t0 = time.perf_counter()
        for _ in range(reps):
            br = solve_batch(prob, bt, zero, method="dls")
        dt = (time.perf_counter() - t0) / reps
        batch[str(B)] = {"solves_per_s": B / dt, "success_rate": float(br.converged.mean())}
        log(f"  batched dls B={B:6d}: {B / dt:10.0f} solves/s  success {br.converged.mean():.1%}")
    out["batched_dls"] = batch
    # ikpy
    try:
        import ikpy  # noqa: F401
    except ImportError:
        out["ikpy"] = None
        log("  ikpy not installed: skipped")
        return out
    chain = ikpy_chain(skel, b)
    # check the equivalence on a random pose
    q = random_dofs(skel, 1, np.random.default_rng(1))[0]
    order = [int(skel.layout.rot_slot_dof[x, s]) for x in list(skel.chain(b))[::-1] for s in (2, 1, 0)
             if skel.layout.rot_slot_dof[x, s] >= 0]
    angles = np.concatenate([[0.0], q[order], [0.0]])
    ik_end = chain.forward_kinematics(angles)[:3, 3]
    fk_end = forward_kinematics(skel, Pose(np.zeros(3), q)).ends[b]
    assert np.allclose(ik_end, fk_end, atol=1e-9), (ik_end, fk_end)
    init = np.zeros(len(chain.links))
    for i, link in enumerate(chain.links):
        lo, hi = getattr(link, "bounds", (None, None))
        lo = -np.inf if lo is None else lo
        hi = np.inf if hi is None else hi
        init[i] = min(max(0.0, lo + 1e-6), hi - 1e-6) if hi > lo else lo  # strictly inside
    times, errs = [], []
    for t in targets[:n_ikpy]:
        t0 = time.perf_counter()
        sol = chain.inverse_kinematics(t, initial_position=init)
        times.append((time.perf_counter() - t0) * 1e3)
        errs.append(float(np.linalg.norm(chain.forward_kinematics(sol)[:3, 3] - t)))
    errs = np.array(errs)
    med = float(np.median(times))
    out["ikpy"] = {"n_targets": n_ikpy, "median_ms": med, "p95_ms": float(np.percentile(times, 95)),
                   "success_rate": float(np.mean(errs <= out["tolerance"])), "median_error": float(np.median(errs)),
                   "dls_speedup": med / out["dls"]["median_ms"]}
    log(f"  ikpy ({n_ikpy} targets)  median {med:.2f} ms  success(tol) {out['ikpy']['success_rate']:.1%}  "
        f"median error {np.median(errs):.2e}  -> dls is {out['ikpy']['dls_speedup']:.0f}x faster")
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    ap.add_argument("--targets", type=int, default=200)
    ap.add_argument("--ikpy-targets", type=int, default=200)
    args = ap.parse_args(argv)
    log = (lambda *a: print(*a, file=sys.stderr)) if args.json else print
    report = {"skeletons": []}
    for path in SKELETONS:
        if not path.exists():
            log(f"{path}: missing, skipped")
            continue
        log(f"{path.name}:")
        report["skeletons"].append(bench_skeleton(path, args.targets, args.ikpy_targets, log))
    if args.json:
        print(json.dumps(report))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
