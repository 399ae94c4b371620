"""``ikpose solve``: inverse kinematics for one effector target, headless.

Targets are raw file units, world frame. ``--json`` prints one object with the keys
``solver, converged, reason, iterations, error, effector, history, time_ms, pose`` (plus
``jacobian``, ``errors``, ``goals``, ``tolerance``).
"""

from __future__ import annotations

import argparse
import math

from ikpose.cli.common import (
    add_motion_arguments,
    add_skeleton_argument,
    add_solve_arguments,
    check_out,
    load_inputs,
    pinned_bones,
    print_json,
    solve_settings,
)
from ikpose.core.fk import forward_kinematics
from ikpose.errors import IkposeError, UsageError
from ikpose.formats.amc import pose_json, save_amc
from ikpose.solvers import SOLVERS, Goal, JacobianKind, get_solver, make_problem, pin


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_skeleton_argument(parser)
    parser.add_argument("--effector", required=True, help="bone whose end (root: its position) should reach the target")
    parser.add_argument("--target", required=True, nargs=3, type=float, metavar=("X", "Y", "Z"),
                        help="target point, raw file units, world frame")
    parser.add_argument("--solver", choices=list(SOLVERS), default="dls", help="IK method (default: dls)")
    parser.add_argument("--jacobian", choices=[k.value for k in JacobianKind], default="analytic",
                        help="Jacobian of the 'jacobian' solver (default: analytic)")
    add_solve_arguments(parser)
    add_motion_arguments(parser)
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--out", default=None, metavar="POSE.amc", help="write the solved pose as a one-frame AMC")


def run(args: argparse.Namespace) -> int:
    if not all(math.isfinite(v) for v in args.target):
        raise UsageError(f"--target must be three finite numbers, not {args.target}")
    check_out(args.out)
    loaded = load_inputs(args, whole_motion=False)
    skel, pose = loaded.skeleton, loaded.pose
    pins = pinned_bones(args)
    goals = [Goal(args.effector, tuple(args.target))] + [pin(skel, pose, _bone(skel, b)) for b in pins]
    settings = solve_settings(args, jacobian=args.jacobian)
    problem = make_problem(skel, goals, settings)
    result = get_solver(args.solver).solve(problem, pose)
    eff = forward_kinematics(skel, result.pose).ends[int(problem.bones[0])]
    numbers = [result.error, *result.errors, *result.history, *eff, *result.pose.dofs, *result.pose.root_translation]
    if not all(math.isfinite(float(v)) for v in numbers):  # never print null for a number, never save it
        raise IkposeError(f"{skel.path}: the {args.solver} solve gave a non-finite result (please report this file)")
    if args.out is not None:
        save_amc(args.out, skel, result.pose, comment=f"ikpose solve --solver {args.solver}: {args.effector} -> {list(args.target)}")
    if args.json:
        print_json({
            "solver": args.solver,
            "jacobian": args.jacobian,
            "converged": result.converged,
            "reason": result.reason.value,
            "iterations": result.iterations,
            "error": result.error,
            "errors": [float(e) for e in result.errors],
            "tolerance": problem.tolerance,
            "effector": [float(v) for v in eff],
            "goals": [{"bone": skel.names[b], "target": [float(v) for v in t], "pinned": bool(p)}
                      for b, t, p in zip(problem.bones, problem.targets, problem.pinned)],
            "history": [float(h) for h in result.history],
            "time_ms": result.time_ms,
            "pose": pose_json(skel, result.pose),
        })
    else:
        what = args.solver + (f" ({args.jacobian} Jacobian)" if args.solver == "jacobian" else "")
        print(f"{what}: {result.reason.value} after {result.iterations} iterations, {result.time_ms:.2f} ms")
        print(f"error {result.error:.6g} (tolerance {problem.tolerance:.3g}); {args.effector} at "
              + " ".join(f"{v:.6g}" for v in eff))
        for b, e, p in zip(problem.bones[1:], result.errors[1:], problem.pinned[1:]):
            print(f"  pin {skel.names[b]}: off by {e:.3g}")
        if args.out is not None:
            print(f"wrote {args.out}")
    return 0


def _bone(skel, name: str) -> str:
    skel.index(name)  # SkeletonError (an IkposeError) for an unknown bone
    return name
