"""``ikpose solve``: inverse kinematics for one effector target, headless.

Targets are raw file units, world frame. ``--solver`` takes a method key of the catalogue
(``ccd``, ``jacobian-analytic``, ``jacobian-numeric``, ``dls``, ...: :func:`ikpose.get_method`)
or a registry name (``jacobian`` with ``--jacobian``). ``--json`` prints one object with the
keys ``solver`` (the method key), ``converged, reason, iterations, error, effector, history,
time_ms, pose`` (plus ``jacobian``, ``registry``, ``label``, ``errors``, ``goals``, ``tolerance``).
"""

from __future__ import annotations

import argparse
import math

import numpy as np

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
from ikpose.core.rotations import euler_to_matrix, matrix_to_euler
from ikpose.errors import IkposeError, UsageError
from ikpose.formats.amc import pose_json, save_amc
from ikpose.solvers import Aim, Goal, JacobianKind, Orientation, get_solver, make_problem, pin
from ikpose.solvers.methods import get_method, method_keys


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_skeleton_argument(parser)
    parser.add_argument("--effector", required=True, help="bone whose end (root: its position) should reach the target")
    parser.add_argument("--target", required=True, nargs=3, type=float, metavar=("X", "Y", "Z"),
                        help="target point, raw file units, world frame")
    parser.add_argument("--solver", default="dls", metavar="METHOD",
                        help=f"IK method: {', '.join(method_keys())}, or 'jacobian' with --jacobian (default: dls)")
    parser.add_argument("--jacobian", choices=[k.value for k in JacobianKind], default=None,
                        help="Jacobian of a plain 'jacobian' solver (default: analytic)")
    parser.add_argument("--orient", action="append", default=[], nargs=4, metavar=("BONE", "RX", "RY", "RZ"),
                        help="hold BONE's world frame at this orientation: XYZ Euler angles in degrees about "
                             "the world axes (x applied first); repeatable")
    parser.add_argument("--aim", action="append", default=[], nargs=4, metavar=("BONE", "X", "Y", "Z"),
                        help="turn BONE so its direction points from its start at the point; repeatable")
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
    goals += orientation_goals(skel, args.orient) + aim_goals(skel, args.aim)
    spec = method_from_args(args)
    settings = spec.settings(solve_settings(args, **({"jacobian": args.jacobian} if args.jacobian else {})))
    problem = make_problem(skel, goals, settings)
    result = get_solver(spec.solver).solve(problem, pose)
    eff = forward_kinematics(skel, result.pose).ends[int(problem.bones[0])]
    numbers = [result.error, *result.errors, *result.history, *eff, *result.pose.dofs, *result.pose.root_translation]
    if not all(math.isfinite(float(v)) for v in numbers):  # never print null for a number, never save it
        raise IkposeError(f"{skel.path}: the {spec.key} solve gave a non-finite result (please report this file)")
    if args.out is not None:
        save_amc(args.out, skel, result.pose,
                 comment=f"ikpose solve --solver {spec.key}: {args.effector} -> {list(args.target)}")
    jacobian = getattr(settings.jacobian, "value", settings.jacobian)
    if args.json:
        print_json({
            "solver": spec.key,
            "registry": spec.solver,
            "label": spec.label,
            "jacobian": jacobian,
            "converged": result.converged,
            "reason": result.reason.value,
            "iterations": result.iterations,
            "error": result.error,
            "errors": [float(e) for e in result.errors],
            "tolerance": problem.tolerance,
            "effector": [float(v) for v in eff],
            "goals": [goal_json(skel, g) for g in problem.terms],
            "history": [float(h) for h in result.history],
            "time_ms": result.time_ms,
            "pose": pose_json(skel, result.pose),
        })
    else:
        print(f"{spec.label} ({spec.key}): {result.reason.value} after {result.iterations} iterations, "
              f"{result.time_ms:.2f} ms")
        print(f"error {result.error:.6g} (tolerance {problem.tolerance:.3g}); {args.effector} at "
              + " ".join(f"{v:.6g}" for v in eff))
        for g, e in zip(problem.terms[1:], result.errors[1:]):
            name = skel.names[skel.index(g.bone) if isinstance(g.bone, str) else int(g.bone)]
            if isinstance(g, Goal):
                print(f"  pin {name}: off by {e:.3g}")
            else:
                print(f"  {type(g).__name__.lower()} {name}: off by {math.degrees(e):.3g} degrees")
        if args.out is not None:
            print(f"wrote {args.out}")
    return 0


def method_from_args(args):
    """The catalogue method of ``--solver`` (and ``--jacobian`` for a plain ``jacobian``)."""
    try:
        spec = get_method(args.solver, jacobian=args.jacobian)
    except IkposeError as exc:
        raise UsageError(str(exc)) from None
    wanted = dict(spec.overrides).get("jacobian")
    if args.jacobian and wanted is not None and getattr(wanted, "value", wanted) != args.jacobian:
        raise UsageError(f"--solver {args.solver} uses the {wanted} Jacobian; "
                         f"--jacobian {args.jacobian} contradicts it")
    return spec


def _numbers(values, option: str, bone: str) -> tuple[float, float, float]:
    try:
        out = tuple(float(v) for v in values)
    except ValueError:
        raise UsageError(f"{option} {bone}: expected three numbers, not {' '.join(values)}") from None
    if not all(math.isfinite(v) for v in out):
        raise UsageError(f"{option} {bone}: the numbers must be finite, not {' '.join(values)}")
    return out


def orientation_goals(skel, items) -> list:
    """``--orient BONE RX RY RZ``: Orientation goals (XYZ world Euler angles, degrees)."""
    out = []
    for bone, *vals in items:
        rx, ry, rz = _numbers(vals, "--orient", bone)
        rot = euler_to_matrix(np.radians([rx, ry, rz]), "xyz")
        out.append(Orientation(_bone(skel, bone), tuple(map(tuple, rot))))
    return out


def aim_goals(skel, items) -> list:
    """``--aim BONE X Y Z``: Aim goals (the bone's direction at the point)."""
    return [Aim(_bone(skel, bone), _numbers(vals, "--aim", bone)) for bone, *vals in items]


def goal_json(skel, g) -> dict:
    """One goal of the JSON output: its kind, bone and what it asks for."""
    name = skel.names[skel.index(g.bone) if isinstance(g.bone, str) else int(g.bone)]
    out = {"kind": type(g).__name__.lower(), "bone": name, "pinned": bool(g.pinned)}
    if isinstance(g, Goal):
        out["target"] = [float(v) for v in g.target]
    elif isinstance(g, Orientation):
        out["rotation_deg"] = [float(v) for v in np.degrees(matrix_to_euler(np.asarray(g.rotation, float), "xyz"))]
    elif isinstance(g, Aim):
        out["point"] = [float(v) for v in g.point]
    return out


def _bone(skel, name: str) -> str:
    skel.index(name)  # SkeletonError (an IkposeError) for an unknown bone
    return name
