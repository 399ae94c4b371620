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
(handles and the posing aids) and, above them,
rendering, video, jobs, the app and the CLI (see docs/ARCHITECTURE.md).
"""

from __future__ import annotations

import importlib

__version__ = "0.1.0"

_EXPORTS = {
    # files
    "load_skeleton": "ikpose.formats.loading",
    "load_motion": "ikpose.formats.loading",
    "save_motion": "ikpose.formats.loading",
    "Motion": "ikpose.formats.amc",
    # the model
    "Skeleton": "ikpose.core.skeleton",
    "Pose": "ikpose.core.skeleton",
    "forward_kinematics": "ikpose.core.fk",
    # mirroring
    "mirror_map": "ikpose.core.mirror",
    "mirror_pose": "ikpose.core.mirror",
    "mirror_point": "ikpose.core.mirror",
    "mirror_rotation": "ikpose.core.mirror",
    "mirror_bone": "ikpose.core.mirror",
    "sagittal_plane": "ikpose.core.mirror",
    "MirrorMap": "ikpose.core.mirror",
    "MirroredPose": "ikpose.core.mirror",
    # solving
    "Goal": "ikpose.solvers.problem",
    "IKProblem": "ikpose.solvers.problem",
    "IKSettings": "ikpose.solvers.problem",
    "pin": "ikpose.solvers.problem",
    "PIN_WEIGHT": "ikpose.solvers.problem",
    "SolveResult": "ikpose.solvers.result",
    "StopReason": "ikpose.solvers.result",
    "get_solver": "ikpose.solvers",
    "solver_names": "ikpose.solvers",
    "solve_batch": "ikpose.solvers",
    "get_method": "ikpose.solvers.methods",
    "methods": "ikpose.solvers.methods",
    "method_keys": "ikpose.solvers.methods",
    # goal terms
    "GoalTerm": "ikpose.solvers.goals",
    "Position": "ikpose.solvers.goals",
    "Orientation": "ikpose.solvers.goals",
    "Aim": "ikpose.solvers.goals",
    "Pole": "ikpose.solvers.goals",
    "Posture": "ikpose.solvers.goals",
    "Prior": "ikpose.solvers.goals",
    "hold_orientation": "ikpose.solvers.goals",
    # posing: handles, tasks and the aids
    "Handle": "ikpose.posing",
    "Task": "ikpose.posing",
    "RootMotion": "ikpose.posing",
    "solve_task": "ikpose.posing",
    "drag_solve": "ikpose.posing",
    "pin_handle": "ikpose.posing",
    "place_poles": "ikpose.posing",
    "auto_pole": "ikpose.posing",
    "default_preferred_pose": "ikpose.posing",
    "default_stiffness": "ikpose.posing",
    "load_task": "ikpose.posing.taskfile",
    "save_task": "ikpose.posing.taskfile",
    # errors
    "IkposeError": "ikpose.errors",
    "ParseError": "ikpose.errors",
    "AsfError": "ikpose.errors",
    "AmcError": "ikpose.errors",
    "BvhError": "ikpose.errors",
    "WriteError": "ikpose.errors",
    "SkeletonError": "ikpose.errors",
    "MirrorError": "ikpose.errors",
    "IKInputError": "ikpose.errors",
    "TaskFileError": "ikpose.errors",
    "RecordError": "ikpose.errors",
    "UsageError": "ikpose.errors",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'ikpose' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(list(globals()) + __all__)
