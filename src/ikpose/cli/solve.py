"""``ikpose solve``: pose a character with handles, headless (what the GUI does on a drag).

Handles come from ``--task FILE`` and the repeatable flags (``--goal``, ``--pin``, ``--pole``,
``--twist``, ``--orient``, ``--aim``); each goal moves its ``--chain`` (default: its limb)
and the posing aids are on unless ``--bare``. Targets are raw file units, world frame.
``--solver`` takes a method key of the catalogue (``ccd``, ``jacobian-analytic``,
``jacobian-numeric``, ``dls``, ...: :func:`ikpose.get_method`) or a registry name
(``jacobian`` with ``--jacobian``). ``--json`` prints one object with the keys ``solver``
(the method key), ``converged, reason, iterations, error, effector, history, time_ms, pose``
(plus ``jacobian``, ``registry``, ``label``, ``errors``, ``goals`` (each with its ``kind``,
``bone``, ``chain`` and ``pole``), ``tolerance``, ``aids``, ``root``, ``chain``, ``seeded``,
``notes``).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from ikpose.cli import task_args
from ikpose.cli.common import (
    add_motion_arguments,
    add_skeleton_argument,
    add_solve_arguments,
    check_out,
    load_inputs,
    print_json,
    solve_settings,
)
from ikpose.core.fk import forward_kinematics
from ikpose.core.rotations import matrix_to_euler
from ikpose.errors import IkposeError, UsageError
from ikpose.formats.amc import pose_json, save_amc
from ikpose.posing import solve_task
from ikpose.posing.taskfile import save_task
from ikpose.solvers import Aim, Goal, JacobianKind, Orientation, Pole, Prior
from ikpose.solvers.methods import get_method, method_keys


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_skeleton_argument(parser)
    task_args.add_arguments(parser)
    parser.add_argument("--solver", default="dls", metavar="METHOD",
                        help=f"IK method: {', '.join(method_keys())}, or 'jacobian' with --jacobian (default: dls)")
    parser.add_argument("--jacobian", choices=[k.value for k in JacobianKind], default=None,
                        help="Jacobian of a plain 'jacobian' solver (default: analytic)")
    add_solve_arguments(parser)
    add_motion_arguments(parser)
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--out", default=None, metavar="POSE.amc", help="write the solved pose as a one-frame AMC")


def run(args: argparse.Namespace) -> int:
    check_out(args.out, args=args)
    check_out(args.save_task, "--save-task", args)
    if args.out is not None and args.save_task is not None and Path(args.out) == Path(args.save_task):
        raise UsageError("--out and --save-task name the same file")
    loaded = load_inputs(args, whole_motion=False)
    skel, pose = loaded.skeleton, loaded.pose
    task = task_args.task_from_args(args, skel, pose)
    spec = method_from_args(args)
    base = solve_settings(args, **({"jacobian": args.jacobian} if args.jacobian else {}))
    placed = any(h.pole is not None for h in task.handles)  # a pole the user put: the limb swings round to it
    result, built = solve_task(skel, pose, task, spec.key, aids=not args.bare, base=base, swivel=placed)
    problem = built.problem
    first = next((h for h in task.handles if h.target is not None and not h.pinned), task.handles[0])
    fk = forward_kinematics(skel, result.pose)
    b = skel.index(first.bone)
    eff = fk.starts[0] if b == 0 else fk.ends[b]
    numbers = [result.error, *result.errors, *result.history, *eff, *result.pose.dofs, *result.pose.root_translation]
    if not all(math.isfinite(float(v)) for v in numbers):  # never print null for a number, never save it
        raise IkposeError(f"{skel.path}: the {spec.key} solve gave a non-finite result (please report this file)")
    if args.save_task is not None:
        save_task(args.save_task, task, str(skel.path))
    if args.out is not None:
        save_amc(args.out, skel, result.pose, comment=f"ikpose solve --solver {spec.key}: "
                 + ", ".join(f"{h.bone}{' (pin)' if h.pinned else ''}" for h in task.handles))
    jacobian = getattr(problem.settings.jacobian, "value", problem.settings.jacobian)
    if args.json:
        print_json({
            "solver": spec.key,
            "registry": spec.solver,
            "label": spec.label,
            "jacobian": jacobian,
            "aids": not args.bare,
            "root": task.root.value,
            "chain": task.chain,
            "converged": result.converged,
            "reason": result.reason.value,
            "iterations": result.iterations,
            "error": result.error,
            "errors": [float(e) for e in result.errors],
            "tolerance": problem.tolerance,
            "effector": [float(v) for v in eff],
            "goals": [goal_json(skel, g, task) for g in problem.terms],
            "seeded": list(built.seeded),
            "notes": list(built.notes),
            "history": [float(h) for h in result.history],
            "time_ms": result.time_ms,
            "pose": pose_json(skel, result.pose),
        })
        return 0
    print(f"{spec.label} ({spec.key}): {result.reason.value} after {result.iterations} iterations, "
          f"{result.time_ms:.2f} ms{' (bare: no posing aids)' if args.bare else ''}")
    print(f"error {result.error:.6g} (tolerance {problem.tolerance:.3g}); {first.bone} at "
          + " ".join(f"{v:.6g}" for v in eff))
    for i, (g, e) in enumerate(zip(problem.terms, result.errors, strict=False)):
        name = skel.names[skel.index(g.bone) if isinstance(g.bone, str) else int(g.bone)]
        if i == 0 and name == first.bone and isinstance(g, Goal):
            continue
        if isinstance(g, Goal):
            print(f"  {'pin' if g.pinned else 'goal'} {name}: off by {e:.3g}")
        elif isinstance(g, Prior):
            print(f"  prior: {e:.3g} (whitened distance to the nearest likely pose)")
        else:
            print(f"  {type(g).__name__.lower()} {name}: off by {math.degrees(e):.3g} degrees")
    for note in built.notes:
        print(f"note: {note}")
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




def goal_json(skel, g, task=None) -> dict:
    """One goal of the JSON output: its kind, bone, chain and what it asks for (a pole: its
    point; the goal of a leg or an arm that has a pole: that pole too)."""
    name = skel.names[skel.index(g.bone) if isinstance(g.bone, str) else int(g.bone)]
    out = {"kind": type(g).__name__.lower(), "bone": name, "pinned": bool(g.pinned)}
    chain = getattr(g, "chain", None)
    if chain is not None:
        out["chain"] = chain
    if isinstance(g, Goal):
        out["target"] = [float(v) for v in g.target]
    elif isinstance(g, Orientation):
        out["rotation_deg"] = [float(v) for v in np.degrees(matrix_to_euler(np.asarray(g.rotation, float), "xyz"))]
    elif isinstance(g, (Aim, Pole)):
        out["point"] = [float(v) for v in g.point]
    h = task.handle(name) if task is not None else None
    if h is not None and h.pole is not None and not isinstance(g, Pole):
        out["pole"] = list(h.pole)
    return out
