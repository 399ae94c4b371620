"""ikpose: pose articulated characters (Acclaim ASF/AMC) with inverse kinematics.

The public face, no GL::

    import ikpose

    skel = ikpose.load_skeleton("16.asf")
    pose = skel.rest_pose()
    goals = [ikpose.Goal("lhand", (10.0, 20.0, 5.0)), ikpose.pin(skel, pose, "lfoot")]
    problem = ikpose.IKProblem.build(skel, goals, ikpose.IKSettings(tolerance=1e-3))
    result = ikpose.get_solver("dls").solve(problem, pose)
    result.pose, result.error, result.converged, result.iterations

Names load on first use, so ``import ikpose`` is cheap; the layers underneath are
``ikpose.core`` (numpy), ``ikpose.formats`` (files), ``ikpose.solvers`` (IK), ``ikpose.posing``
(handles and the posing aids), ``ikpose.anim`` (keys, constraints, baking) and, above them,
rendering, video, jobs, the app and the CLI (see docs/ARCHITECTURE.md).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ikpose.lazy import lazy_exports

__version__ = "0.1.0"

if TYPE_CHECKING:  # what editors and checkers see; at run time each name loads on first use (below)
    # isort: off
    # files
    from ikpose.formats.loading import (
        load_skeleton as load_skeleton,
        load_motion as load_motion,
        save_motion as save_motion,
    )
    from ikpose.formats.amc import (
        Motion as Motion,
    )
    # the model
    from ikpose.core.skeleton import (
        Skeleton as Skeleton,
        Pose as Pose,
    )
    from ikpose.core.fk import (
        forward_kinematics as forward_kinematics,
    )
    # mirroring
    from ikpose.core.mirror import (
        mirror_map as mirror_map,
        mirror_pose as mirror_pose,
        mirror_point as mirror_point,
        mirror_rotation as mirror_rotation,
        mirror_bone as mirror_bone,
        sagittal_plane as sagittal_plane,
        MirrorMap as MirrorMap,
        MirroredPose as MirroredPose,
    )
    # solving
    from ikpose.solvers.problem import (
        Goal as Goal,
        IKProblem as IKProblem,
        IKSettings as IKSettings,
        pin as pin,
        PIN_WEIGHT as PIN_WEIGHT,
    )
    from ikpose.solvers.result import (
        SolveResult as SolveResult,
        StopReason as StopReason,
    )
    from ikpose.solvers import (
        get_solver as get_solver,
        solver_names as solver_names,
        solve_batch as solve_batch,
    )
    from ikpose.solvers.methods import (
        get_method as get_method,
        methods as methods,
        method_keys as method_keys,
    )
    # goal terms
    from ikpose.solvers.goals import (
        GoalTerm as GoalTerm,
        Position as Position,
        Orientation as Orientation,
        Aim as Aim,
        Pole as Pole,
        Posture as Posture,
        Prior as Prior,
        hold_orientation as hold_orientation,
    )
    # posing: handles, tasks and the aids
    from ikpose.posing import (
        Handle as Handle,
        Task as Task,
        RootMotion as RootMotion,
        solve_task as solve_task,
        drag_solve as drag_solve,
        pin_handle as pin_handle,
        place_poles as place_poles,
        auto_pole as auto_pole,
        default_preferred_pose as default_preferred_pose,
        default_stiffness as default_stiffness,
    )
    from ikpose.posing.taskfile import (
        load_task as load_task,
        save_task as save_task,
    )
    # animation: keys, constraints, layered edits, baking
    from ikpose.anim import (
        Animation as Animation,
        Key as Key,
        Constraint as Constraint,
        bake as bake,
        load_animation as load_animation,
        save_animation as save_animation,
    )
    # errors
    from ikpose.errors import (
        IkposeError as IkposeError,
        ParseError as ParseError,
        AsfError as AsfError,
        AmcError as AmcError,
        BvhError as BvhError,
        ArgumentError as ArgumentError,
        WriteError as WriteError,
        SkeletonError as SkeletonError,
        MirrorError as MirrorError,
        IKInputError as IKInputError,
        TaskFileError as TaskFileError,
        AnimationError as AnimationError,
        AnimationFileError as AnimationFileError,
        RecordError as RecordError,
        UsageError as UsageError,
    )
    # isort: on

def _lazy_names() -> dict[str, str]:
    """``{public name: module}`` read from the ``TYPE_CHECKING`` imports above (the one list)."""
    import ast

    with open(__file__, encoding="utf-8") as f:
        tree = ast.parse(f.read())
    block = next(n for n in tree.body if isinstance(n, ast.If) and getattr(n.test, "id", "") == "TYPE_CHECKING")
    return {a.name: n.module for n in block.body if isinstance(n, ast.ImportFrom) for a in n.names}


_EXPORTS = _lazy_names()

__all__ = sorted(_EXPORTS)


__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, globals())
