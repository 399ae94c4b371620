"""Kinematics of just the bones an IK problem needs: effector positions, dof axes/pivots and
the analytic Jacobian, with as few numpy calls as possible (the solvers call this every
iteration).

The *state* of a solve is one vector ``q (..., n_dofs + 3)``: the skeleton's dof vector
followed by the root translation. The *unknowns* are ``q[..., unknowns]``: the active dofs
and, optionally, the three root translation entries.

:class:`PathModel` composes only the links of the goal bones and their ancestors
(:class:`ikpose.fk.LinkTree`), so it computes exactly what
:func:`ikpose.fk.forward_kinematics` and :func:`ikpose.fk.dof_axes` would for those bones.
Everything accepts leading batch dimensions on ``q``.
"""

from __future__ import annotations

import numpy as np

from ikpose.core.fk import LinkTree
from ikpose.core.skeleton import DofKind, Skeleton

_EYE = np.eye(3)
_I1 = np.array([1, 2, 0])
_I2 = np.array([2, 0, 1])


def _cross_cols(a: np.ndarray, d: np.ndarray) -> np.ndarray:
    """``a x d`` along the last axis with broadcasting (faster than np.cross)."""
    return a[..., _I1] * d[..., _I2] - a[..., _I2] * d[..., _I1]


class _Base:
    """Shared bits: goal/dof ancestry mask and Jacobian assembly."""

    skel: Skeleton
    goal_bones: np.ndarray
    unknowns: np.ndarray
    active: np.ndarray
    root_translation: bool

    def _init_common(self, skel: Skeleton, goal_bones, active, root_translation: bool,
                     translation_scale: float = 1.0) -> None:
        self.skel = skel
        self.goal_bones = np.asarray(goal_bones, dtype=np.int64)
        self.active = np.asarray(active, dtype=np.int64)
        self.root_translation = bool(root_translation)
        nd = skel.n_dofs
        extra = np.arange(nd, nd + 3) if root_translation else np.zeros(0, dtype=np.int64)
        self.unknowns = np.concatenate([self.active, extra]).astype(np.int64)
        g, k = len(self.goal_bones), len(self.active)
        # moves[j, i]: active dof i is on the chain of goal j (so it moves goal j's effector)
        moves = np.zeros((g, k), dtype=bool)
        dof_bone = skel.layout.bone[self.active]
        for j, b in enumerate(self.goal_bones):
            moves[j] = np.isin(dof_bone, skel.chain(int(b)))
        self.moves = moves
        self._moves_f = moves.astype(float)[:, None, :]  # (g, 1, k)
        # root-translation columns, for the unknowns t / translation_scale: with a length
        # scale comparable to the lever arms of the rotations, the least-norm step does not
        # favour turning joints over moving the root (see IKProblem.unknown_scale)
        self.translation_scale = float(translation_scale)
        self._eye_rows = np.tile(_EYE, (g, 1)) * self.translation_scale  # (3g, 3)
        self.n_goals = g

    def _assemble(self, E: np.ndarray, axes: np.ndarray, pivots: np.ndarray, trans_cols=None) -> np.ndarray:
        """Jacobian ``(..., 3g, n_unknowns)`` from effectors ``(..., g, 3)``, active axes and
        pivots ``(..., k, 3)``. Rows are goal-major: rows ``3j:3j+3`` belong to goal ``j``."""
        d = E[..., :, None, :] - pivots[..., None, :, :]  # (..., g, k, 3)
        cols = _cross_cols(axes[..., None, :, :], d)  # (..., g, k, 3)
        if trans_cols is not None:
            cols = np.where(trans_cols[:, None], axes[..., None, :, :], cols)
        J = np.swapaxes(cols, -1, -2) * self._moves_f  # (..., g, 3, k)
        J = J.reshape(J.shape[:-3] + (3 * self.n_goals, len(self.active)))
        if self.root_translation:
            J = np.concatenate([J, np.broadcast_to(self._eye_rows, J.shape[:-1] + (3,))], axis=-1)
        return J


class PathModel(_Base):
    """Kinematics of the goal bones and their ancestors only, on
    :class:`ikpose.fk.LinkTree` (the same links :func:`~ikpose.fk.forward_kinematics`
    composes, so the equations live in one place); any dof kind."""

    def __init__(self, skel: Skeleton, goal_bones, active, *, root_translation: bool = False,
                 translation_scale: float = 1.0):
        self._init_common(skel, goal_bones, active, root_translation, translation_scale)
        self.tree = LinkTree.of(skel, self.goal_bones)
        kinds = skel.layout.kind[self.active]
        rot = kinds <= int(DofKind.RZ)
        self._trans_cols = None if np.all(rot) else ~rot
        self._nd = skel.n_dofs
        self._goal_links = self.tree.bone_frame[self.goal_bones]
        frames = self.tree.dof_frame[self.active]
        self._dof_frames = frames
        self._dof_axes = self.tree.dof_axis_local[self.active][:, :, None]  # (k, 3, 1)

    def _links(self, q: np.ndarray) -> np.ndarray:
        return self.tree.compose(q[..., : self._nd], q[..., self._nd:], self.skel)

    def positions(self, q: np.ndarray) -> np.ndarray:
        """Effector positions ``(..., g, 3)``."""
        return self._links(q)[..., :3, 3][..., self._goal_links, :]

    def axes_pivots(self, q: np.ndarray):
        """``(E (..., g, 3), axes (..., k, 3), pivots (..., k, 3))`` for the active dofs."""
        L = self._links(q)
        E = L[..., :3, 3][..., self._goal_links, :]
        F = L[..., self._dof_frames, :, :]
        axes = (F[..., :3, :3] @ self._dof_axes)[..., 0]
        return E, axes, F[..., :3, 3]

    def jacobian(self, q: np.ndarray):
        """``(E (..., g, 3), J (..., 3g, n_unknowns))``."""
        E, axes, pivots = self.axes_pivots(q)
        return E, self._assemble(E, axes, pivots, self._trans_cols)


def make_model(skel: Skeleton, goal_bones, active, *, root_translation: bool = False,
               translation_scale: float = 1.0) -> PathModel:
    """The kinematics model of a problem (see :class:`PathModel`). Its Jacobian's root
    translation columns are ``translation_scale * I`` (unknowns ``t / translation_scale``)."""
    return PathModel(skel, goal_bones, active, root_translation=root_translation,
                     translation_scale=translation_scale)
