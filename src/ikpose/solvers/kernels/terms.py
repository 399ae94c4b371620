"""Residuals and analytic Jacobians of the goal terms, from the FK of the current state.

Rows are stacked term by term (``t_row``); every term's rows are scaled by the square root
of its weight (``t_w``). Residuals are "current minus wanted", so a Gauss-Newton step
solves ``J dx = -r``. Columns are per unknown, in the unknowns' scaled units
(``dx_raw = dx * uscale``: 1 for dofs, the translation scale for the root translation).

- position: ``e - target`` (the bone's end);
- orientation: ``L log(A T^T)`` (rotation vector of the bone's world frame ``A`` against the
  target ``T``, in the world frame, times a length ``L`` per radian); its Jacobian is the
  exact one, ``L J_l^-1(e) a_j`` for a rotation dof of world axis ``a_j``;
- aim: ``L (A u - unit(p - start))``: the bone axis ``u`` (rest frame) against the direction
  from the bone's start to the point;
- pole: ``L (unit_eps(m_perp) - unit_eps(p_perp))``: the middle joint ``m`` and the pole point
  ``p`` projected on the plane through the first joint ``s`` normal to ``s -> effector``;
  zero when the middle joint lies on the pole's side of that plane's line (``unit_eps`` is
  ``x / sqrt(|x|^2 + eps^2)``, so a straight limb has a finite Jacobian).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ikpose.solvers.kernels.layout import (
    AIM,
    ORIENTATION,
    POLE,
    POSITION,
    TF_AXIS,
    TF_EPS_POLE,
    TF_L_AIM,
    TF_L_ORIENT,
    TF_L_POLE,
    TI_B0,
    TI_B1,
    TI_B2,
    TI_KIND,
    U_LEN,
    U_ROOT,
    U_ROT,
)

#: a pole's pull fades out over the first few degrees of bend: at a middle-joint offset from
#: the limb's line of this fraction of its length, it pulls at half strength
POLE_FADE = 0.03


@njit(cache=True)
def moves_end(j, b, unk_bone, unk_kind, anc):
    """Does unknown ``j`` move the end of bone ``b``?"""
    return unk_kind[j] == U_ROOT or anc[b, unk_bone[j]] != 0


@njit(cache=True)
def moves_start(j, b, unk_bone, unk_kind, anc):
    """Does unknown ``j`` move the start of bone ``b`` (not the bone's own rotations or stretch)?"""
    k = unk_kind[j]
    if k == U_ROOT:
        return True
    ub = unk_bone[j]
    if anc[b, ub] == 0:
        return False
    return not (ub == b and (k == U_ROT or k == U_LEN))


@njit(cache=True)
def point_col(j, x0, x1, x2, qi, unk_kind, uscale, AX, PV, out):
    """``out = d point / d unknown j`` (the caller checked that ``j`` moves the point)."""
    a0, a1, a2 = AX[qi, 0], AX[qi, 1], AX[qi, 2]
    s = uscale[j]
    if unk_kind[j] == U_ROT:
        d0, d1, d2 = x0 - PV[qi, 0], x1 - PV[qi, 1], x2 - PV[qi, 2]
        out[0] = (a1 * d2 - a2 * d1) * s
        out[1] = (a2 * d0 - a0 * d2) * s
        out[2] = (a0 * d1 - a1 * d0) * s
    else:
        out[0] = a0 * s
        out[1] = a1 * s
        out[2] = a2 * s


@njit(cache=True)
def log_rotation(X, e):
    """Rotation vector ``e (3,)`` of the rotation matrix ``X``; returns the angle."""
    tr = X[0, 0] + X[1, 1] + X[2, 2]
    c = min(1.0, max(-1.0, 0.5 * (tr - 1.0)))
    th = np.arccos(c)
    w0 = X[2, 1] - X[1, 2]
    w1 = X[0, 2] - X[2, 0]
    w2 = X[1, 0] - X[0, 1]
    if th < 1e-6:
        e[0], e[1], e[2] = 0.5 * w0, 0.5 * w1, 0.5 * w2
        return th
    if th < np.pi - 1e-4:
        f = th / (2.0 * np.sin(th))
        e[0], e[1], e[2] = f * w0, f * w1, f * w2
        return th
    # near pi: the axis from the diagonal, its sign from the skew part
    b0 = np.sqrt(max(0.0, (X[0, 0] - c) / (1.0 - c)))
    b1 = np.sqrt(max(0.0, (X[1, 1] - c) / (1.0 - c)))
    b2 = np.sqrt(max(0.0, (X[2, 2] - c) / (1.0 - c)))
    if b0 >= b1 and b0 >= b2:
        b1 = b1 if (X[0, 1] + X[1, 0]) >= 0 else -b1
        b2 = b2 if (X[0, 2] + X[2, 0]) >= 0 else -b2
        sgn = 1.0 if w0 >= 0 else -1.0
    elif b1 >= b2:
        b0 = b0 if (X[0, 1] + X[1, 0]) >= 0 else -b0
        b2 = b2 if (X[1, 2] + X[2, 1]) >= 0 else -b2
        sgn = 1.0 if w1 >= 0 else -1.0
    else:
        b0 = b0 if (X[0, 2] + X[2, 0]) >= 0 else -b0
        b1 = b1 if (X[1, 2] + X[2, 1]) >= 0 else -b1
        sgn = 1.0 if w2 >= 0 else -1.0
    n = np.sqrt(b0 * b0 + b1 * b1 + b2 * b2)
    e[0], e[1], e[2] = sgn * th * b0 / n, sgn * th * b1 / n, sgn * th * b2 / n
    return th


@njit(cache=True)
def jl_inverse(e, th, Jinv):
    """Inverse of the left Jacobian of SO(3) at rotation vector ``e`` (angle ``th``)."""
    if th < 1e-4:
        k = 1.0 / 12.0
    else:
        k = 1.0 / (th * th) - (1.0 + np.cos(th)) / (2.0 * th * np.sin(th)) if th < np.pi - 1e-9 else 1.0 / (th * th)
    e0, e1, e2 = e[0], e[1], e[2]
    # I - 1/2 [e]x + k [e]x^2 ;  [e]x^2 = e e^T - |e|^2 I
    n2 = e0 * e0 + e1 * e1 + e2 * e2
    Jinv[0, 0] = 1.0 + k * (e0 * e0 - n2)
    Jinv[1, 1] = 1.0 + k * (e1 * e1 - n2)
    Jinv[2, 2] = 1.0 + k * (e2 * e2 - n2)
    Jinv[0, 1] = 0.5 * e2 + k * e0 * e1
    Jinv[1, 0] = -0.5 * e2 + k * e0 * e1
    Jinv[0, 2] = -0.5 * e1 + k * e0 * e2
    Jinv[2, 0] = 0.5 * e1 + k * e0 * e2
    Jinv[1, 2] = 0.5 * e0 + k * e1 * e2
    Jinv[2, 1] = -0.5 * e0 + k * e1 * e2


@njit(cache=True)
def _unit_eps(x, eps, u):
    k = np.sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2] + eps * eps)
    u[0], u[1], u[2] = x[0] / k, x[1] / k, x[2] / k
    return k


@njit(cache=True)
def _d_unit_eps(x, k, dx, out):
    xd = (x[0] * dx[0] + x[1] * dx[1] + x[2] * dx[2]) / (k * k * k)
    out[0] = dx[0] / k - x[0] * xd
    out[1] = dx[1] / k - x[1] * xd
    out[2] = dx[2] / k - x[2] * xd


@njit(cache=True)
def _perp(v, nh, out):
    d = v[0] * nh[0] + v[1] * nh[1] + v[2] * nh[2]
    out[0], out[1], out[2] = v[0] - d * nh[0], v[1] - d * nh[1], v[2] - d * nh[2]
    return d


@njit(cache=True)
def _d_perp(v, dv, nh, dnh, vn, out):
    """d(v - (v.nh) nh) for changes dv, dnh (vn = v.nh)."""
    dd = dv[0] * nh[0] + dv[1] * nh[1] + dv[2] * nh[2] + v[0] * dnh[0] + v[1] * dnh[1] + v[2] * dnh[2]
    for i in range(3):
        out[i] = dv[i] - dd * nh[i] - vn * dnh[i]


@njit(cache=True)
def eval_terms(P, t_f, fk, r, J, errs):
    """Residuals ``r (m,)`` and, unless ``J`` is empty, the Jacobian ``J (m, n)`` of every term
    of the problem ``P`` (:class:`~.bundle.Problem`) with term floats ``t_f (T, 16)`` at the FK
    ``fk`` (:class:`~.bundle.FK`); ``errs (T,)`` each term's error in its own unit (distance,
    or radians). One function per term kind; a new kind adds its constant (``layout``), its
    function here and one branch below."""
    want_J = J.shape[0] > 0
    for t in range(P.t_i.shape[0]):
        kind = P.t_i[t, TI_KIND]
        if kind == POSITION:
            _position(P, t, t_f, fk, r, J, errs, want_J)
        elif kind == ORIENTATION:
            _orientation(P, t, t_f, fk, r, J, errs, want_J)
        elif kind == AIM:
            _aim(P, t, t_f, fk, r, J, errs, want_J)
        elif kind == POLE:
            _pole(P, t, t_f, fk, r, J, errs, want_J)
        # PRIOR: its rows read the dof values, not the FK (kernels.prior_term, from evaluate)


@njit(cache=True)
def _position(P, t, t_f, fk, r, J, errs, want_J):
    """``e - target`` (the bone's end)."""
    unk, unk_bone, unk_kind, uscale, anc = P.unk, P.unk_bone, P.unk_kind, P.uscale, P.anc
    E, AX, PV = fk.E, fk.AX, fk.PV
    row, w, b = P.t_row[t], P.t_w[t], P.t_i[t, TI_B0]
    col = np.empty(3)
    d2 = 0.0
    for i in range(3):
        d = E[b, i] - t_f[t, i]
        r[row + i] = w * d
        d2 += d * d
    errs[t] = np.sqrt(d2)
    if want_J:
        for j in range(unk.shape[0]):
            if moves_end(j, b, unk_bone, unk_kind, anc):
                point_col(j, E[b, 0], E[b, 1], E[b, 2], unk[j], unk_kind, uscale, AX, PV, col)
                for i in range(3):
                    J[row + i, j] = w * col[i]
            else:
                for i in range(3):
                    J[row + i, j] = 0.0


@njit(cache=True)
def _orientation(P, t, t_f, fk, r, J, errs, want_J):
    """``L log(A T^T)``, its exact Jacobian ``L J_l^-1(e) a_j``."""
    unk, unk_bone, unk_kind, uscale, anc = P.unk, P.unk_bone, P.unk_kind, P.uscale, P.anc
    R, AX = fk.R, fk.AX
    row, w, b = P.t_row[t], P.t_w[t], P.t_i[t, TI_B0]
    X = np.empty((3, 3))
    Jinv = np.empty((3, 3))
    ev = np.empty(3)
    L = t_f[t, TF_L_ORIENT]
    for i in range(3):
        for k in range(3):
            X[i, k] = R[b, i, 0] * t_f[t, 3 * k] + R[b, i, 1] * t_f[t, 3 * k + 1] + R[b, i, 2] * t_f[t, 3 * k + 2]
    th = log_rotation(X, ev)
    errs[t] = th
    for i in range(3):
        r[row + i] = w * L * ev[i]
    if want_J:
        jl_inverse(ev, th, Jinv)
        for j in range(unk.shape[0]):
            qi = unk[j]
            if unk_kind[j] == U_ROT and anc[b, unk_bone[j]] != 0:
                a0, a1, a2 = AX[qi, 0], AX[qi, 1], AX[qi, 2]
                for i in range(3):
                    J[row + i, j] = w * L * uscale[j] * (Jinv[i, 0] * a0 + Jinv[i, 1] * a1 + Jinv[i, 2] * a2)
            else:
                for i in range(3):
                    J[row + i, j] = 0.0


@njit(cache=True)
def _aim(P, t, t_f, fk, r, J, errs, want_J):
    """``L (A u - unit(p - start))``."""
    unk, unk_bone, unk_kind, uscale, anc = P.unk, P.unk_bone, P.unk_kind, P.uscale, P.anc
    R, S, AX, PV = fk.R, fk.S, fk.AX, fk.PV
    row, w, b = P.t_row[t], P.t_w[t], P.t_i[t, TI_B0]
    col = np.empty(3)
    L = t_f[t, TF_L_AIM]
    u0, u1, u2 = t_f[t, TF_AXIS], t_f[t, TF_AXIS + 1], t_f[t, TF_AXIS + 2]
    v0 = R[b, 0, 0] * u0 + R[b, 0, 1] * u1 + R[b, 0, 2] * u2
    v1 = R[b, 1, 0] * u0 + R[b, 1, 1] * u1 + R[b, 1, 2] * u2
    v2 = R[b, 2, 0] * u0 + R[b, 2, 1] * u1 + R[b, 2, 2] * u2
    d0, d1, d2 = t_f[t, 0] - S[b, 0], t_f[t, 1] - S[b, 1], t_f[t, 2] - S[b, 2]
    dist = np.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
    if dist < 1e-12:
        dist = 1e-12
    h0, h1, h2 = d0 / dist, d1 / dist, d2 / dist
    r[row] = w * L * (v0 - h0)
    r[row + 1] = w * L * (v1 - h1)
    r[row + 2] = w * L * (v2 - h2)
    errs[t] = np.arccos(min(1.0, max(-1.0, v0 * h0 + v1 * h1 + v2 * h2)))
    if want_J:
        for j in range(unk.shape[0]):
            qi = unk[j]
            dv0 = dv1 = dv2 = 0.0
            if unk_kind[j] == U_ROT and anc[b, unk_bone[j]] != 0:
                a0, a1, a2 = AX[qi, 0], AX[qi, 1], AX[qi, 2]
                s = uscale[j]
                dv0, dv1, dv2 = (a1 * v2 - a2 * v1) * s, (a2 * v0 - a0 * v2) * s, (a0 * v1 - a1 * v0) * s
            dh0 = dh1 = dh2 = 0.0
            if moves_start(j, b, unk_bone, unk_kind, anc):
                point_col(j, S[b, 0], S[b, 1], S[b, 2], qi, unk_kind, uscale, AX, PV, col)
                # h = (p - o)/|p - o|: dh = -(I - h h^T) do / dist
                hd = h0 * col[0] + h1 * col[1] + h2 * col[2]
                dh0 = -(col[0] - h0 * hd) / dist
                dh1 = -(col[1] - h1 * hd) / dist
                dh2 = -(col[2] - h2 * hd) / dist
            J[row, j] = w * L * (dv0 - dh0)
            J[row + 1, j] = w * L * (dv1 - dh1)
            J[row + 2, j] = w * L * (dv2 - dh2)


@njit(cache=True)
def _pole(P, t, t_f, fk, r, J, errs, want_J):
    """``L (unit_eps(m_perp) - g unit_eps(p_perp))``, faded as the limb straightens."""
    unk, unk_bone, unk_kind, uscale, anc = P.unk, P.unk_bone, P.unk_kind, P.uscale, P.anc
    S, E, AX, PV = fk.S, fk.E, fk.AX, fk.PV
    row, w = P.t_row[t], P.t_w[t]
    col = np.empty(3)
    c2 = np.empty(3)
    c3 = np.empty(3)
    tmp = np.empty(3)
    tmp2 = np.empty(3)
    bt, bm, be = P.t_i[t, TI_B0], P.t_i[t, TI_B1], P.t_i[t, TI_B2]
    L = t_f[t, TF_L_POLE]
    eps = t_f[t, TF_EPS_POLE]
    n = np.empty(3)
    for i in range(3):
        n[i] = E[be, i] - S[bt, i]
    nu = np.sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2])
    if nu < 1e-12:
        nu = 1e-12
    nh = n / nu
    dv = np.empty(3)
    qv = np.empty(3)
    for i in range(3):
        dv[i] = E[bm, i] - S[bt, i]
        qv[i] = t_f[t, i] - S[bt, i]
    mperp = np.empty(3)
    pperp = np.empty(3)
    dn_ = _perp(dv, nh, mperp)
    qn_ = _perp(qv, nh, pperp)
    um = np.empty(3)
    up = np.empty(3)
    km = _unit_eps(mperp, eps, um)
    kp = _unit_eps(pperp, eps, up)
    # the pull fades out as the limb straightens (g: 0 straight, 1 bent a few degrees):
    # a straight limb has no plane to turn, and must not be bent by its pole
    m2 = mperp[0] * mperp[0] + mperp[1] * mperp[1] + mperp[2] * mperp[2]
    e2 = (POLE_FADE * L) ** 2
    g = m2 / (m2 + e2)
    for i in range(3):
        r[row + i] = w * L * (um[i] - g * up[i])
    mm = np.sqrt(mperp[0] ** 2 + mperp[1] ** 2 + mperp[2] ** 2)
    pp = np.sqrt(pperp[0] ** 2 + pperp[1] ** 2 + pperp[2] ** 2)
    if mm > 1e-12 and pp > 1e-12:
        cs = (mperp[0] * pperp[0] + mperp[1] * pperp[1] + mperp[2] * pperp[2]) / (mm * pp)
        errs[t] = np.arccos(min(1.0, max(-1.0, cs)))
    else:
        errs[t] = 0.0
    if want_J:
        Js = np.empty(3)
        Jm = np.empty(3)
        Je = np.empty(3)
        dnh = np.empty(3)
        ddv = np.empty(3)
        dqv = np.empty(3)
        for j in range(unk.shape[0]):
            qi = unk[j]
            for i in range(3):
                Js[i] = 0.0
                Jm[i] = 0.0
                Je[i] = 0.0
            any_ = False
            if moves_start(j, bt, unk_bone, unk_kind, anc):
                point_col(j, S[bt, 0], S[bt, 1], S[bt, 2], qi, unk_kind, uscale, AX, PV, Js)
                any_ = True
            if moves_end(j, bm, unk_bone, unk_kind, anc):
                point_col(j, E[bm, 0], E[bm, 1], E[bm, 2], qi, unk_kind, uscale, AX, PV, Jm)
                any_ = True
            if moves_end(j, be, unk_bone, unk_kind, anc):
                point_col(j, E[be, 0], E[be, 1], E[be, 2], qi, unk_kind, uscale, AX, PV, Je)
                any_ = True
            if not any_:
                for i in range(3):
                    J[row + i, j] = 0.0
                continue
            for i in range(3):
                tmp[i] = Je[i] - Js[i]  # dn
            nd = nh[0] * tmp[0] + nh[1] * tmp[1] + nh[2] * tmp[2]
            for i in range(3):
                dnh[i] = (tmp[i] - nh[i] * nd) / nu
                ddv[i] = Jm[i] - Js[i]
                dqv[i] = -Js[i]
            _d_perp(dv, ddv, nh, dnh, dn_, col)
            _d_unit_eps(mperp, km, col, c2)
            _d_perp(qv, dqv, nh, dnh, qn_, tmp2)
            _d_unit_eps(pperp, kp, tmp2, c3)
            dg = 2.0 * e2 * (mperp[0] * col[0] + mperp[1] * col[1] + mperp[2] * col[2]) / ((m2 + e2) ** 2)
            for i in range(3):
                J[row + i, j] = w * L * (c2[i] - g * c3[i] - dg * up[i])
