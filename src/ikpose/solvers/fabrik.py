"""FABRIK (``fabrik``, Aristidou & Lasenby 2011): forward and backward reaching on the joint
positions, then mapped back to the ASF dofs within their limits (see
:mod:`ikpose.solvers.kernels.fabrik_step`). Position goals (several, on a tree, by the
sub-base rule) and the orientation of an effector bone."""

from __future__ import annotations

from ikpose.solvers.base import Solver
from ikpose.solvers.goals import Orientation, Position
from ikpose.solvers.kernels.layout import M_FABRIK


class FABRIKSolver(Solver):
    name = "fabrik"
    method = M_FABRIK
    supports = (Position, Orientation)
