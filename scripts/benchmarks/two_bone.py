"""Two-bone vs DLS vs CCD on limbs: every skeleton's legs and arms, N reachable targets each
(the effector's end for random in-limit poses of the limb's two joints), from the rest pose,
the goal's chain the limb, the default tolerance (1e-4 x height). Prints a markdown table:
median and p95 time per solve (ms, wall clock around ``solve``) and the share reached, all
methods interleaved in the same run.

    python scripts/bench.py two-bone [--quick] [-- --targets 30 --seed 1]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from benchmarks import common
from ikpose.core.fk import forward_kinematics
from ikpose.core.limbs import limb_segments, limbs
from ikpose.core.skeleton import Pose
from ikpose.formats.loading import load_skeleton
from ikpose.formats.resources import default_skeleton_path
from ikpose.solvers import Goal, IKProblem, IKSettings
from ikpose.solvers.methods import method_solver

METHODS = ("two-bone", "dls", "ccd")


def skeletons(quick: bool) -> list[Path]:
    """The bundled skeleton and every shared one (``quick``: the bundled one and the first shared)."""
    found = common.skeleton_files()
    return [default_skeleton_path()] + (found[:1] if quick else found)


def targets(skel, upper: int, lower: int, eff: int, n: int, rng) -> np.ndarray:
    dofs = [d for b in (upper, lower) for d in range(*skel.dof_slice(b).indices(skel.n_dofs))]
    lim = np.where(np.isfinite(skel.limits), skel.limits, np.array([-np.pi, np.pi]))[dofs]
    rest = skel.rest_pose()
    D = np.tile(rest.dofs, (n, 1))
    D[:, dofs] = rng.uniform(lim[:, 0], lim[:, 1], size=(n, len(dofs)))
    return forward_kinematics(skel, Pose(np.tile(rest.root_translation, (n, 1)), D)).ends[:, eff]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--targets", type=int, default=None, help="targets per limb (default 30, 4 with --quick)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--json", type=Path, default=None, metavar="FILE", help="write the numbers as JSON to FILE")
    args = ap.parse_args(argv)
    n_targets = args.targets or (4 if args.quick else 30)
    files = skeletons(args.quick)
    out = sys.stdout
    rng = np.random.default_rng(args.seed)
    solvers = {k: method_solver(k) for k in METHODS}
    times = {k: [] for k in METHODS}
    reached = {k: 0 for k in METHODS}
    worse = 0
    total = 0
    limbs_run = 0
    for path in files:
        skel = load_skeleton(path)
        rest = skel.rest_pose()
        for m in limbs(skel):
            seg = limb_segments(skel, m) if m.kind in ("leg", "arm") else None
            if seg is None:
                continue
            limbs_run += 1
            T = targets(skel, seg[0], seg[1], m.effector, n_targets, rng)
            prob = IKProblem.build(skel, [Goal(skel.names[m.effector], tuple(T[0]), chain="limb")], IKSettings())
            for k in METHODS:  # first calls (caches, the plan) untimed
                solvers[k].solve(prob, rest)
            for t in T:
                p = prob.with_targets([t])
                errs = {}
                for k in METHODS:
                    t0 = time.perf_counter()
                    r = solvers[k].solve(p, rest)
                    times[k].append((time.perf_counter() - t0) * 1e3)
                    reached[k] += bool(r.converged)
                    errs[k] = r.error
                worse += errs["two-bone"] > max(errs["dls"], 1e-12)
                total += 1
    rows = []
    for k in METHODS:
        a = np.asarray(times[k])
        rows.append((k, float(np.median(a)), float(np.percentile(a, 95)), reached[k] / max(total, 1)))
    base = next(r for r in rows if r[0] == "dls")[1]
    print(f"{limbs_run} limbs on {len(files)} skeletons, {n_targets} targets each ({total} solves per "
          f"method), from the rest pose, tolerance 1e-4 x height\n", file=out)
    print(common.markdown(["method", "median ms", "p95 ms", "reached", "median vs DLS"],
                          [[k, f"{med:.3f}", f"{p95:.3f}", f"{100 * ok:.1f}%", f"{med / base:.2f}x"]
                           for k, med, p95, ok in rows]), file=out)
    print(f"\ntwo-bone's error above DLS's on {worse} of {total} targets", file=out)
    if args.json:
        common.write_json(args.json, {"rows": rows, "solves": total, "limbs": limbs_run, "two_bone_worse": worse})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
