"""Cyclic coordinate descent (``ccd``), the ASF joints as successive hinges (see
:mod:`ikpose.solvers.kernels.ccd_step`). Position and orientation goals."""

from __future__ import annotations

from ikpose.solvers.base import Solver
from ikpose.solvers.goals import Orientation, Position
from ikpose.solvers.kernels.layout import M_CCD


class CCDSolver(Solver):
    name = "ccd"
    method = M_CCD
    supports = (Position, Orientation)
