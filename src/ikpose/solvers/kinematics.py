"""Kinematics of just the bones an IK problem needs: effector positions, dof axes/pivots and
the analytic Jacobian, with as few numpy calls as possible (the solvers call this every
iteration).

The *state* of a solve is one vector ``q (..., n_dofs + 3)``: the skeleton's dof vector
followed by the root translation. The *unknowns* are ``q[..., unknowns]``: the active dofs
and, optionally, the three root translation entries.

:class:`ChainModel` evaluates only the "path" bones (the goal bones and their ancestors),
using the same equations as :func:`ikpose.fk.forward_kinematics` (the tests check that
they agree): per bone ``A_i = A_p S_2 S_1 S_0`` with ``S_k`` the rotation of dof slot ``k``
about its rest-frame axis, and ``end_i = end_p + A_i (length_i direction_i)``. World
rotations are composed by pointer jumping (``ceil(log2(depth))`` batched matmuls) and ends
by one matmul with the 0/1 ancestor matrix. Skeletons whose path bones have translation or
``l`` dofs use :class:`GenericModel` (full :func:`forward_kinematics` + :func:`dof_axes`).

Everything accepts leading batch dimensions on ``q``.
"""

from __future__ import annotations

import numpy as np

from ..fk import dof_axes, forward_kinematics
from ..skeleton import DofKind, Pose, Skeleton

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

    def _init_common(self, skel: Skeleton, goal_bones, active, root_translation: bool) -> None:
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
        self._eye_rows = np.tile(_EYE, (g, 1))  # (3g, 3) root-translation columns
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


class ChainModel(_Base):
    """Rotation-only kinematics of the path bones (see the module docstring)."""

    def __init__(self, skel: Skeleton, goal_bones, active, *, root_translation: bool = False):
        self._init_common(skel, goal_bones, active, root_translation)
        lay = skel.layout
        path = sorted({int(b) for g in self.goal_bones for b in skel.chain(int(g))})
        local = {b: i for i, b in enumerate(path)}
        nb = len(path)
        self.path = np.asarray(path, dtype=np.int64)
        sent = nb  # identity sentinel "bone"
        parent = np.array([local[int(skel.parents[b])] if b != 0 else sent for b in path] + [sent])
        self._parent = parent
        # slot tables: (nb + 1) * 3 slots, unused ones have zero generators (identity rotation)
        slot_q = np.zeros((nb + 1) * 3, dtype=np.int64)
        u = np.zeros((nb + 1, 3, 3))
        for i, b in enumerate(path):
            for s in range(3):
                d = int(lay.rot_slot_dof[b, s])
                if d >= 0:
                    slot_q[3 * i + s] = d
                    u[i, s] = lay.rot_slot_axis[b, s]
        from ..rotations import skew

        K = skew(u.reshape(-1, 3))
        self._slot_q = slot_q
        self._K = K  # ((nb+1)*3, 3, 3)
        self._K2 = K @ K
        self._nb1 = nb + 1
        # pointer jumping
        depth = np.zeros(nb + 1, dtype=np.int64)
        for i in range(nb):
            depth[i] = 0 if parent[i] == sent else depth[parent[i]] + 1
        jumps = []
        anc = parent.copy()
        span = 1
        while span <= int(depth.max()):
            jumps.append(anc.copy())
            anc = anc[anc]
            span *= 2
        self._jumps = tuple(jumps)
        off = np.zeros((nb + 1, 3, 1))
        for i, b in enumerate(path):
            if b != 0:
                off[i, :, 0] = skel.lengths[b] * skel.directions[b]
        self._off = off
        anc_m = np.zeros((nb + 1, nb + 1))
        for i in range(nb):
            j = i
            while j != sent:
                anc_m[i, j] = 1.0
                j = parent[j]
        self._anc = anc_m
        self._goal_local = np.array([local[int(b)] for b in self.goal_bones], dtype=np.int64)
        # active dofs: which bone/slot, pivot = start of the bone = end of its parent (root: root)
        dof_local = np.array([local[int(lay.bone[d])] for d in self.active], dtype=np.int64)
        slot_of = np.zeros(len(self.active), dtype=np.int64)
        for n, d in enumerate(self.active):
            slot_of[n] = int(np.flatnonzero(lay.rot_slot_dof[lay.bone[d]] == d)[0])
        self._dof_local = dof_local
        self._dof_slot = slot_of
        self._pivot_idx = np.where(parent[dof_local] == sent, dof_local, parent[dof_local])
        self._u_active = u[dof_local, slot_of][:, :, None]  # (k, 3, 1)
        # frame giving each slot's world axis: slot 0 -> A_i, slot 1 -> A_p S_2, slot 2 -> A_p
        self._axis_frame_sel = slot_of
        self._nd = skel.n_dofs

    # -- evaluation -----------------------------------------------------------------------
    def _frames(self, q: np.ndarray):
        theta = q[..., self._slot_q]
        s = np.sin(theta)[..., None, None]
        c = np.cos(theta)[..., None, None]
        S = _EYE + s * self._K + (1.0 - c) * self._K2
        S = S.reshape(S.shape[:-3] + (self._nb1, 3, 3, 3))
        S2 = S[..., 2, :, :]
        R = S2 @ S[..., 1, :, :] @ S[..., 0, :, :]
        for j in self._jumps:
            R = R[..., j, :, :] @ R
        V = (R @ self._off)[..., 0]  # (..., nb+1, 3)
        ends = self._anc @ V + q[..., None, self._nd:]
        return R, S2, ends

    def positions(self, q: np.ndarray) -> np.ndarray:
        """Effector positions ``(..., g, 3)``."""
        _, _, ends = self._frames(q)
        return ends[..., self._goal_local, :]

    def axes_pivots(self, q: np.ndarray):
        """``(E (..., g, 3), axes (..., k, 3), pivots (..., k, 3))`` for the active dofs."""
        R, S2, ends = self._frames(q)
        dl = self._dof_local
        Rp = R[..., self._parent[dl], :, :]  # (..., k, 3, 3)
        Ri = R[..., dl, :, :]
        G1 = Rp @ S2[..., dl, :, :]
        frames = np.stack([Ri, G1, Rp], axis=-3)  # (..., k, 3, 3, 3)
        F = frames[..., np.arange(len(dl)), self._axis_frame_sel, :, :]
        axes = (F @ self._u_active)[..., 0]
        pivots = ends[..., self._pivot_idx, :]
        return ends[..., self._goal_local, :], axes, pivots

    def jacobian(self, q: np.ndarray):
        """``(E (..., g, 3), J (..., 3g, n_unknowns))``."""
        E, axes, pivots = self.axes_pivots(q)
        return E, self._assemble(E, axes, pivots)


class GenericModel(_Base):
    """Any skeleton (translation and ``l`` dofs too), through the full FK."""

    def __init__(self, skel: Skeleton, goal_bones, active, *, root_translation: bool = False):
        self._init_common(skel, goal_bones, active, root_translation)
        kinds = skel.layout.kind[self.active]
        rot = kinds <= int(DofKind.RZ)
        self._trans_cols = None if np.all(rot) else ~rot
        self._nd = skel.n_dofs

    def _fk(self, q):
        return forward_kinematics(self.skel, Pose(q[..., self._nd:], q[..., : self._nd]))

    def positions(self, q):
        return self._fk(q).ends[..., self.goal_bones, :]

    def axes_pivots(self, q):
        fk = self._fk(q)
        axes, pivots = dof_axes(self.skel, fk)
        return fk.ends[..., self.goal_bones, :], axes[..., self.active, :], pivots[..., self.active, :]

    def jacobian(self, q):
        E, axes, pivots = self.axes_pivots(q)
        return E, self._assemble(E, axes, pivots, self._trans_cols)


def make_model(skel: Skeleton, goal_bones, active, *, root_translation: bool = False):
    """The fast :class:`ChainModel` when the path bones have rotation dofs only, else generic."""
    lay = skel.layout
    path = {int(b) for g in goal_bones for b in skel.chain(int(g))}
    kinds = lay.kind[np.isin(lay.bone, list(path))]
    if np.all(kinds <= int(DofKind.RZ)):
        return ChainModel(skel, goal_bones, active, root_translation=root_translation)
    return GenericModel(skel, goal_bones, active, root_translation=root_translation)
