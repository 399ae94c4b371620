"""One sweep of cyclic coordinate descent over the ASF dofs, each a hinge (or a slide).

The sweep visits the unknowns from the effector end toward the root (``ccd_order``: bones
deepest first; within a bone its ``l`` dof, rotation slots 0, 1, 2, then ``tx ty tz``), so no
update changes the axis or pivot of a dof still to be visited: axes and pivots come from one
FK per sweep, and only the goal points and frames are turned along.

For a hinge of world axis ``a`` through ``p``, the angle minimising the weighted squared error
of every goal downstream is exact: ``phi = atan2(num, den)`` with, per position goal,
``num += 2 w a.(r x t)``, ``den += 2 w (r.t - (a.r)(a.t))`` (``r = e - p``, ``t = target - p``)
and, per orientation goal of frame ``A`` and target ``T`` (``X = A T^T``),
``num += w L^2 tr([a]x X)``, ``den -= w L^2 tr([a]x^2 X)``. Each update is clipped to
``max_angle`` and into the limits. A slide moves by the weighted mean projection of the
position errors; the root translation (if free) by their weighted mean after the sweep.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ikpose.core.kernels import fk_bones
from ikpose.solvers.kernels.hinge import (
    axis_rotation,
    frame_target_product,
    frame_terms,
    point_terms,
    rotate_about,
    rotate_frame_left,
)
from ikpose.solvers.kernels.layout import C_LIMITS, C_MAX_ANGLE, ORIENTATION, POSITION, TF_L_ORIENT, U_ROOT, U_ROT
from ikpose.solvers.kernels.terms import moves_end


@njit(cache=True)
def ccd_sweep(P, tg, cfg, q, buf):
    """One sweep from ``q`` (updated in place); ``buf`` is scratch FK storage."""
    sk_i, sk_f, order, anc, n_dofs, unk, unk_bone, unk_kind, uscale, lo, hi = (
        P.sk_i, P.sk_f, P.order, P.anc, P.n_dofs, P.unk, P.unk_bone, P.unk_kind, P.uscale, P.lo, P.hi)
    t_i, t_w, t_f, ccd_order = P.t_i, P.t_w, tg.t_f, P.ccd_order
    R, S, E, AX, PV = buf
    fk_bones(sk_i, sk_f, order, q, n_dofs, R, S, E, AX, PV)
    nt = t_i.shape[0]
    ep = np.empty((nt, 3))
    Rc = np.empty((nt, 3, 3))
    W = np.empty(nt)
    for t in range(nt):
        b = t_i[t, 1]
        W[t] = t_w[t] * t_w[t]
        for i in range(3):
            ep[t, i] = E[b, i]
            for k in range(3):
                Rc[t, i, k] = R[b, i, k]
    max_angle = cfg[C_MAX_ANGLE]
    limits = cfg[C_LIMITS] > 0
    G = np.empty((3, 3))
    X = np.empty((3, 3))
    for jj in range(ccd_order.shape[0]):
        j = ccd_order[jj]
        kind = unk_kind[j]
        if kind == U_ROOT:
            continue
        qi = unk[j]
        a0, a1, a2 = AX[qi, 0], AX[qi, 1], AX[qi, 2]
        p0, p1, p2 = PV[qi, 0], PV[qi, 1], PV[qi, 2]
        if kind != U_ROT:  # a slide along its axis
            num = 0.0
            den = 0.0
            for t in range(nt):
                if t_i[t, 0] == POSITION and moves_end(j, t_i[t, 1], unk_bone, unk_kind, anc):
                    num += W[t] * (a0 * (t_f[t, 0] - ep[t, 0]) + a1 * (t_f[t, 1] - ep[t, 1]) + a2 * (t_f[t, 2] - ep[t, 2]))
                    den += W[t]
            if den == 0.0:
                continue
            new = q[qi] + num / den
            if limits:
                new = min(max(new, lo[j]), hi[j])
            dl = new - q[qi]
            q[qi] = new
            for t in range(nt):
                if t_i[t, 0] == POSITION and moves_end(j, t_i[t, 1], unk_bone, unk_kind, anc):
                    ep[t, 0] += dl * a0
                    ep[t, 1] += dl * a1
                    ep[t, 2] += dl * a2
            continue
        num = 0.0
        den = 0.0
        for t in range(nt):
            b = t_i[t, 1]
            if anc[b, unk_bone[j]] == 0:
                continue
            if t_i[t, 0] == POSITION:
                nu, de = point_terms(a0, a1, a2, ep[t, 0] - p0, ep[t, 1] - p1, ep[t, 2] - p2,
                                     t_f[t, 0] - p0, t_f[t, 1] - p1, t_f[t, 2] - p2)
                num += 2.0 * W[t] * nu
                den += 2.0 * W[t] * de
            elif t_i[t, 0] == ORIENTATION:
                frame_target_product(Rc[t], t_f, t, X)
                nu, de = frame_terms(a0, a1, a2, X)
                wl = W[t] * t_f[t, TF_L_ORIENT] ** 2
                num += wl * nu
                den += wl * de
        if num == 0.0:
            continue
        phi = np.arctan2(num, den)
        if max_angle > 0:
            phi = min(max(phi, -max_angle), max_angle)
        new = q[qi] + phi
        if limits:
            new = min(max(new, lo[j]), hi[j])
        phi = new - q[qi]
        if phi == 0.0:
            continue
        q[qi] = new
        axis_rotation(a0, a1, a2, phi, G)  # applied to the affected points and frames
        for t in range(nt):
            b = t_i[t, 1]
            if anc[b, unk_bone[j]] == 0:
                continue
            if t_i[t, 0] == POSITION:
                rotate_about(G, p0, p1, p2, ep[t])
            elif t_i[t, 0] == ORIENTATION:
                rotate_frame_left(G, Rc[t])
    # the root translation: the weighted mean position error
    for j in range(unk.shape[0]):
        if unk_kind[j] != U_ROOT:
            continue
        c = unk[j] - n_dofs
        num = 0.0
        den = 0.0
        for t in range(nt):
            if t_i[t, 0] == POSITION:
                num += W[t] * (t_f[t, c] - ep[t, c])
                den += W[t]
        if den > 0:
            shift = num / den
            new = q[unk[j]] + shift
            if limits:
                new = min(max(new, lo[j] * uscale[j]), hi[j] * uscale[j])
            shift = new - q[unk[j]]
            q[unk[j]] = new
            for t in range(nt):
                if t_i[t, 0] == POSITION:
                    ep[t, c] += shift
