"""Goal terms: each kind computes its own residual and Jacobian (the mink idea).

:class:`Position` (``ikpose.Goal``), :class:`Orientation`, :class:`Aim`, :class:`Pole`,
:class:`Posture` and :class:`Prior` (the learned pose prior); :func:`pin` and
:func:`hold_orientation` make pins. The residuals and Jacobians are computed by the compiled
kernels (:mod:`ikpose.solvers.kernels.terms`); a term's :meth:`~GoalTerm.residual` and
:meth:`~GoalTerm.jacobian` evaluate just that term.
"""

from ikpose.solvers.goals.aim import Aim
from ikpose.solvers.goals.base import PIN_WEIGHT, GoalTerm
from ikpose.solvers.goals.orientation import Orientation, hold_orientation
from ikpose.solvers.goals.pole import Pole
from ikpose.solvers.goals.position import Goal, Position, pin
from ikpose.solvers.goals.posture import Posture
from ikpose.solvers.goals.prior import Prior

__all__ = [
    "PIN_WEIGHT",
    "Aim",
    "Goal",
    "GoalTerm",
    "Orientation",
    "Pole",
    "Position",
    "Posture",
    "Prior",
    "hold_orientation",
    "pin",
]
