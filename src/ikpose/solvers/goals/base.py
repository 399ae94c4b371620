"""The goal-term interface shared by every kind."""

from __future__ import annotations

import math
from typing import ClassVar

import numpy as np

from ikpose.errors import IKInputError
from ikpose.formats.bounds import MAX_COORDINATE

#: default weight of a pin: 100 times an ordinary goal's, so when the goals conflict (a target
#: out of reach) the pins hold and the effector gives way
PIN_WEIGHT = 100.0


def as_point(value, what: str) -> tuple[float, float, float]:
    """Three finite floats within :data:`~ikpose.formats.bounds.MAX_COORDINATE` of the origin
    (the bound every file's coordinates have), or IKInputError naming ``what``."""
    try:
        t = np.asarray(value, dtype=float).reshape(3)
    except (TypeError, ValueError, OverflowError):  # OverflowError: a 400-digit integer
        raise IKInputError(f"{what} must be 3 numbers, not {str(value)[:80]}") from None
    if not np.all(np.isfinite(t)):
        raise IKInputError(f"{what} {t.tolist()} is not finite")
    if np.any(np.abs(t) > MAX_COORDINATE):
        raise IKInputError(f"{what} {t.tolist()} is absurdly far (more than {MAX_COORDINATE:g} from the origin)")
    return (float(t[0]), float(t[1]), float(t[2]))


class GoalTerm:
    """A goal term: ``dim`` residual rows, a ``weight`` (rows scaled by its square root),
    and whether it is a ``pinned`` hold. Subclasses are frozen dataclasses with a ``bone``.

    ``residual(model, q) -> (dim,)`` and ``jacobian(model, q) -> (dim, n_unknowns)`` (the
    exact derivative of the residual; columns per unknown of the problem, in the solver's
    scaled units: see :attr:`IKProblem.unknown_scale`) evaluate this term alone at state
    ``q (n_dofs + 3,)`` of a problem's ``model``.
    """

    kind: ClassVar[int]
    dim: ClassVar[int] = 3
    # declared for the methods below; each subclass's dataclass fields (or class values) set them
    bone: str | int | None
    weight: float
    #: a hard term must be met for a solve to converge; a soft one (pole) only pulls
    hard: ClassVar[bool] = True
    #: its error is an angle (radians) rather than a distance
    angular: ClassVar[bool] = False
    #: it reads dof values, not a bone's frame (the learned prior: kernels.prior_term)
    reads_dofs: ClassVar[bool] = False

    def row_count(self) -> int:
        """Its residual rows (``dim``; a prior: one per dof it scores, and one)."""
        return self.dim

    def check_weight(self, name: str) -> float:
        w = float(self.weight)
        if not (math.isfinite(w) and w > 0):
            raise IKInputError(f"{name}: weight must be positive and finite, not {self.weight!r}")
        return w

    def bones(self) -> tuple:
        """The bones (names or indices) the term reads; the first is its own."""
        return (self.bone,)

    def moving_bones(self, skel, bones: tuple[int, ...], default_chain) -> np.ndarray:
        """The bones whose dofs this term moves: its ``chain`` (``"limb"``, ``"root"``, a
        count of bones with dofs; None: ``default_chain``, the settings' ``chain_length``)
        from its own bone up (:func:`ikpose.core.limbs.chain_bones`)."""
        from ikpose.core.limbs import chain_bones

        chain = getattr(self, "chain", None)
        return chain_bones(skel, bones[0], default_chain if chain is None else chain)

    def check_chain(self, name: str) -> None:
        from ikpose.core.limbs import check_chain_spec

        try:
            check_chain_spec(getattr(self, "chain", None))
        except ValueError as exc:
            raise IKInputError(f"{name}: {exc}") from None

    def pack(self, skel, bones: tuple[int, ...], height: float) -> tuple[list[int], list[float]]:
        """The term's row of the kernels' ``t_i``/``t_f`` arrays (see kernels.layout)."""
        raise NotImplementedError

    def target_point(self):
        """The point a drag moves (position target, aim point, pole point), or None."""
        return None

    def with_target_point(self, point) -> GoalTerm:
        raise IKInputError(f"{type(self).__name__} has no target point")

    # -- evaluating one term ------------------------------------------------------------
    def residual(self, model, q) -> np.ndarray:
        return model.term_residual(self, q)

    def jacobian(self, model, q) -> np.ndarray:
        return model.term_jacobian(self, q)
