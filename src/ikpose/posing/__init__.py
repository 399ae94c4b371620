"""Posing: handles and tasks over the solvers, with the aids that make poses look right
(limb chains, preferred angles, poles, posture and stiffness). GL-free; the GUI and the CLI
both pose through it."""

from ikpose.posing.build import (
           Built,
           build_task,
           drag_solve,
           is_foot,
           pin_handle,
           place_poles,
           preferred_pose,
           solve_task,
           task_settings,
)
from ikpose.posing.handles import Handle, RootMotion, Task
from ikpose.posing.poles import auto_pole
from ikpose.posing.preferred import assume_preferred, bend_for, bends, default_preferred_pose, preferred_from_pose
from ikpose.posing.stiffness import default_stiffness

__all__ = [
    "Built",
    "Handle",
    "RootMotion",
    "Task",
    "assume_preferred",
    "auto_pole",
    "preferred_from_pose",
    "bend_for",
    "bends",
    "build_task",
    "drag_solve",
    "is_foot",
    "pin_handle",
    "default_preferred_pose",
    "default_stiffness",
    "place_poles",
    "preferred_pose",
    "solve_task",
    "task_settings",
]
