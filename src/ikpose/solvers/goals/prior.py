"""Prior: a soft pull toward poses a person takes (a Gaussian mixture learned from CMU mocap)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ikpose.solvers.goals.base import GoalTerm
from ikpose.solvers.goals.posture import POSTURE_SCALE
from ikpose.solvers.kernels.layout import PRIOR

if TYPE_CHECKING:
    from ikpose.solvers.prior_model import PriorModel


@dataclass(frozen=True, eq=False)
class Prior(GoalTerm):
    """Pull the pose toward likely human poses: the max-mixture negative log-likelihood of a
    Gaussian mixture over the body's dofs (``model``: a
    :class:`~ikpose.solvers.prior_model.PriorModel`; None: the shipped CMU model), as rows
    ``sqrt(weight) * scale * A_k (x - mu_k)`` (``scale``: a length per unit of whitened
    distance, default 0.05 x the skeleton height, as Posture's per radian). A soft term: the
    Jacobian methods solve it in the null space of the hard goals and pins, within the
    limits. ``whole_body``: every dof the model scores is an unknown (the limbs and spine that
    no goal's chain reaches respond too); otherwise it only shapes the dofs the goals move.
    One per problem; the skeleton needs the model's dofs (CMU's bone names)."""

    weight: float = 1.0
    model: PriorModel | None = None
    whole_body: bool = False
    scale: float | None = None

    kind = PRIOR
    hard = False
    pinned = False
    reads_dofs = True
    bone = 0

    def prior_model(self) -> PriorModel:
        if self.model is not None:
            return self.model
        from ikpose.solvers.prior_model import default_prior_model

        return default_prior_model()

    def row_count(self) -> int:
        return self.prior_model().n_dofs + 1

    def moving_bones(self, skel, bones, default_chain) -> np.ndarray:
        if not self.whole_body:
            return np.zeros(0, dtype=np.int64)
        idx = self.prior_model().dof_indices(skel)
        return np.unique(skel.layout.bone[idx]).astype(np.int64)

    def pack(self, skel, bones, height):
        self.prior_model().dof_indices(skel)  # the typed error when the skeleton does not fit
        return [PRIOR, 0, 0, 0], [0.0] * 16

    def kernel_data(self, skel, t: int, unknowns: np.ndarray, height: float) -> tuple[np.ndarray, np.ndarray]:
        """``(pr_i, pr_f)`` of :mod:`ikpose.solvers.kernels.prior_term` for term index ``t``."""
        m = self.prior_model()
        dof = m.dof_indices(skel)
        where = {int(u): j for j, u in enumerate(unknowns)}
        col = np.asarray([where.get(int(u), -1) for u in dof], dtype=np.int64)
        pr_i = np.concatenate([[m.n_components, m.n_dofs, t], dof, col]).astype(np.int64)
        pr_f = m.packed.copy()
        pr_f[0] = self.scale if self.scale is not None else POSTURE_SCALE * height
        return pr_i, pr_f
