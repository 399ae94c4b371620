"""One iteration of FABRIK (Aristidou & Lasenby 2011) on the ASF skeleton.

The points FABRIK moves are the *pivots*, the starts of the bones with a moving rotation
dof, and the goals' effector points (bone ends). Between a pivot and the next point down the
tree the skeleton is rigid (bones without moving rotations in between), so each segment keeps
its length. An ASF joint is not a free ball: its 1-3 rotation dofs turn about their axes,
within their limits. So wherever FABRIK sets a segment's direction, the joint at the segment's
top *realizes* it (:func:`_realize`: closed-form hinge angles per dof, in axis order, clamped
to the limits, two passes, its parent's frame as it is now) and the direction it can reach is
used instead. One iteration:

1. forward reaching, from the effectors to the root: each effector point goes to its target;
   each point is placed at its segment length from its child, toward its old position as
   far as its joint can turn; where several goal chains meet (a sub-base), the point is the
   weighted centroid of what each child branch asks for (the sub-base rule for several end
   effectors; pins weigh heavily);
2. backward reaching, from the root down, on the skeleton itself: the top points stay (with
   the root translation free, the body follows them); each pivot bone, from where its start
   actually is, turns its dofs so its child points lie toward where the forward pass put them;
   an effector bone with an orientation goal also turns toward that orientation.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ikpose.core.kernels import F_SLOT_AXES, I_PARENT, I_SLOT, fk_bones, rotate_frame
from ikpose.solvers.kernels.hinge import axis_rotation, frame_terms, point_terms, rotate_about, rotate_frame_left
from ikpose.solvers.kernels.layout import C_LIMITS, ORIENTATION, TF_L_ORIENT, U_ROOT


@njit(cache=True)
def _unit_towards(a, b, out):
    """out = unit(b - a) (zero if they coincide)."""
    d0, d1, d2 = b[0] - a[0], b[1] - a[1], b[2] - a[2]
    n = np.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
    if n < 1e-300:
        out[0] = out[1] = out[2] = 0.0
        return False
    out[0], out[1], out[2] = d0 / n, d1 / n, d2 / n
    return True


@njit(cache=True)
def _point(node_bone, node_term, t_i, S, E, k, out):
    """Where node ``k`` is now: a pivot's bone start, or an effector's bone end."""
    b = node_bone[k]
    if node_term[k] >= 0:
        out[0], out[1], out[2] = E[b, 0], E[b, 1], E[b, 2]
    else:
        out[0], out[1], out[2] = S[b, 0], S[b, 1], S[b, 2]


@njit(cache=True)
def _realize(sk_i, sk_f, b, R, theta, slot_j, lo, hi, limits, vecs, wts, orient, ow):
    """Turn bone ``b``'s rotation slots (angles ``theta (3,)``, updated; ``slot_j[k]`` the
    unknown of slot k or -1 for a fixed one) so the vectors ``vecs[i, 0:3]`` (from the
    bone's start, current) move toward ``vecs[i, 3:6]`` (wanted), weights ``wts``, and its
    frame toward ``orient`` (weight ``ow``, 0: none); the parent's frame is ``R[parent]``.
    Closed-form hinge angles, innermost slot first, two passes, clamped to the limits; the
    vectors are turned along."""
    nv = vecs.shape[0]
    p = sk_i[b, I_PARENT]
    F = np.empty((3, 3))
    Fn = np.empty((3, 3))
    G = np.empty((3, 3))
    axes = np.zeros((3, 3))
    X = np.empty((3, 3))
    for _pass in range(2):
        # the slots' world axes for the current angles (the bone's FK)
        for i in range(3):
            for j in range(3):
                F[i, j] = R[p, i, j] if p >= 0 else (1.0 if i == j else 0.0)
        for k in range(2, -1, -1):
            if sk_i[b, I_SLOT + k] < 0:
                continue
            o = F_SLOT_AXES + 3 * k
            ux, uy, uz = sk_f[b, o], sk_f[b, o + 1], sk_f[b, o + 2]
            for i in range(3):
                axes[k, i] = F[i, 0] * ux + F[i, 1] * uy + F[i, 2] * uz
            rotate_frame(F, ux, uy, uz, theta[k], Fn)
            for i in range(3):
                for j in range(3):
                    F[i, j] = Fn[i, j]
        for k in range(3):  # innermost first: updating slot k leaves the axes above it as they are
            j = slot_j[k]
            if j < 0:
                continue
            a0, a1, a2 = axes[k, 0], axes[k, 1], axes[k, 2]
            num = 0.0
            den = 0.0
            for i in range(nv):
                nu, de = point_terms(a0, a1, a2, vecs[i, 0], vecs[i, 1], vecs[i, 2], vecs[i, 3], vecs[i, 4], vecs[i, 5])
                num += 2.0 * wts[i] * nu
                den += 2.0 * wts[i] * de
            if ow > 0:  # X = A T^T
                for i in range(3):
                    for m in range(3):
                        X[i, m] = F[i, 0] * orient[m, 0] + F[i, 1] * orient[m, 1] + F[i, 2] * orient[m, 2]
                nu, de = frame_terms(a0, a1, a2, X)
                num += ow * nu
                den += ow * de
            if num == 0.0:
                continue
            new = theta[k] + np.arctan2(num, den)
            if limits:
                new = min(max(new, lo[j]), hi[j])
            phi = new - theta[k]
            if phi == 0.0:
                continue
            theta[k] = new
            axis_rotation(a0, a1, a2, phi, G)
            for i in range(nv):
                rotate_about(G, 0.0, 0.0, 0.0, vecs[i, 0:3])
            rotate_frame_left(G, F)  # the bone's frame turns too (for the orientation term)


@njit(cache=True)
def _bone_slots(sk_i, b, q, dof_j, theta, slot_j):
    for k in range(3):
        d = sk_i[b, I_SLOT + k]
        theta[k] = q[d] if d >= 0 else 0.0
        slot_j[k] = dof_j[d] if d >= 0 else -1


@njit(cache=True)
def fabrik_iterate(P, tg, cfg, q, buf):
    """One FABRIK iteration from ``q`` (updated in place); ``buf`` is scratch FK storage."""
    sk_i, sk_f, order, anc, n_dofs, unk, unk_kind, uscale, lo, hi = (
        P.sk_i, P.sk_f, P.order, P.anc, P.n_dofs, P.unk, P.unk_kind, P.uscale, P.lo, P.hi)
    t_i, t_w, t_f = P.t_i, P.t_w, tg.t_f
    node_bone, node_term, node_parent, node_order, node_w = (
        P.node_bone, P.node_term, P.node_parent, P.node_order, P.node_w)
    ori_node, ori_pos = P.ori_node, P.ori_pos
    R, S, E, AX, PV = buf
    N = node_bone.shape[0]
    limits = cfg[C_LIMITS] > 0
    dof_j = -np.ones(q.shape[0], dtype=np.int64)  # dof -> unknown
    for j in range(unk.shape[0]):
        dof_j[unk[j]] = j
    fk_bones(sk_i, sk_f, order, q, n_dofs, R, S, E, AX, PV)
    X = np.empty((N, 3))
    for k in range(N):
        _point(node_bone, node_term, t_i, S, E, k, X[k])
    seg = np.zeros(N)
    for k in range(N):
        p = node_parent[k]
        if p >= 0:
            seg[k] = np.sqrt((X[k, 0] - X[p, 0]) ** 2 + (X[k, 1] - X[p, 1]) ** 2 + (X[k, 2] - X[p, 2]) ** 2)
    theta = np.empty(3)
    slot_j = np.empty(3, dtype=np.int64)
    vecs = np.empty((N, 6))
    wts = np.ones(N)
    noor = np.zeros((3, 3))
    zero3 = np.zeros(3)
    zero_w = cfg[C_LIMITS] * 0.0  # a weight of 0 that numba does not see as a constant
    u = np.empty(3)
    cur = np.empty(3)
    # 1. forward reaching (deepest first)
    Xn = X.copy()
    acc = np.zeros((N, 3))
    accw = np.zeros(N)
    for t in range(t_i.shape[0]):  # an oriented bone's pivot: target end - T A^T (end - pivot)
        k = ori_node[t]
        pt = ori_pos[t]
        if k < 0 or pt < 0:
            continue
        b = t_i[t, 1]
        bp = node_bone[k]
        wt = t_w[t] * t_w[t]
        for i in range(3):
            v = 0.0
            for m in range(3):
                vl = R[b, 0, m] * (E[b, 0] - S[bp, 0]) + R[b, 1, m] * (E[b, 1] - S[bp, 1]) + R[b, 2, m] * (E[b, 2] - S[bp, 2])
                v += t_f[t, 3 * i + m] * vl
            acc[k, i] += wt * (t_f[pt, i] - v)
        accw[k] += wt
    for kk in range(N - 1, -1, -1):
        k = node_order[kk]
        t = node_term[k]
        if t >= 0:
            wt = t_w[t] * t_w[t]
            for i in range(3):
                acc[k, i] += wt * t_f[t, i]
            accw[k] += wt
        if accw[k] > 0:
            for i in range(3):
                Xn[k, i] = acc[k, i] / accw[k]
        p = node_parent[k]
        if p < 0:
            continue
        # the segment p -> k wants to point at k's new place from p's old one; p's joint says how far it can
        for i in range(3):
            vecs[0, i] = X[k, i] - X[p, i]
            vecs[0, 3 + i] = Xn[k, i] - X[p, i]
        bp = node_bone[p]
        _bone_slots(sk_i, bp, q, dof_j, theta, slot_j)
        _realize(sk_i, sk_f, bp, R, theta, slot_j, lo, hi, limits, vecs[:1], wts[:1], noor, zero_w)
        if not _unit_towards(zero3, vecs[0, 0:3], u):
            _unit_towards(X[p], X[k], u)
        w = node_w[k]
        for i in range(3):
            acc[p, i] += w * (Xn[k, i] - seg[k] * u[i])
        accw[p] += w
    # 2. backward reaching (parents first), on the skeleton itself
    root_free = False
    for j in range(unk.shape[0]):
        if unk_kind[j] == U_ROOT:
            root_free = True
    if root_free:
        shift = np.zeros(3)
        n_top = 0.0
        for k in range(N):
            if node_parent[k] < 0:
                for i in range(3):
                    shift[i] += Xn[k, i] - X[k, i]
                n_top += 1.0
        for j in range(unk.shape[0]):
            if unk_kind[j] == U_ROOT and n_top > 0:
                c = unk[j] - n_dofs
                v = q[unk[j]] + shift[c] / n_top
                if limits:
                    v = min(max(v, lo[j] * uscale[j]), hi[j] * uscale[j])
                q[unk[j]] = v
    orient = np.empty((3, 3))
    for kk in range(N):
        k = node_order[kk]
        b = node_bone[k]
        if b < 0 or node_term[k] >= 0:
            continue
        fk_bones(sk_i, sk_f, order, q, n_dofs, R, S, E, AX, PV)
        nv = 0
        for c in range(N):  # each child, at its segment length from this pivot toward the forward pass's point
            if node_parent[c] != k:
                continue
            _point(node_bone, node_term, t_i, S, E, c, cur)
            if not _unit_towards(S[b], Xn[c], u):
                _unit_towards(S[b], cur, u)
            for i in range(3):
                vecs[nv, i] = cur[i] - S[b, i]
                vecs[nv, 3 + i] = seg[c] * u[i]
            wts[nv] = node_w[c]
            nv += 1
        n_children = nv
        # the grandchildren too, at half weight and their current distance: that is what sets
        # this joint's twist, the plane a hinge below it (a knee, an elbow) bends in
        for c in range(N):
            if node_parent[c] < 0 or node_parent[node_parent[c]] != k or node_parent[c] == k:
                continue
            _point(node_bone, node_term, t_i, S, E, c, cur)
            dist = np.sqrt((cur[0] - S[b, 0]) ** 2 + (cur[1] - S[b, 1]) ** 2 + (cur[2] - S[b, 2]) ** 2)
            if not _unit_towards(S[b], Xn[c], u):
                continue
            for i in range(3):
                vecs[nv, i] = cur[i] - S[b, i]
                vecs[nv, 3 + i] = dist * u[i]
            wts[nv] = 0.5 * node_w[c]
            nv += 1
        ow = 0.0
        # a pivot whose dofs only twist its segment (every axis along it: a wrist's twist) cannot
        # be set by positions; it turns for the orientation goals below it
        twist = n_children == 1
        if twist:
            sl = np.sqrt(vecs[0, 0] ** 2 + vecs[0, 1] ** 2 + vecs[0, 2] ** 2)
            for kslot in range(3):
                d = sk_i[b, I_SLOT + kslot]
                if d < 0 or dof_j[d] < 0:
                    continue
                ad = (AX[d, 0] * vecs[0, 0] + AX[d, 1] * vecs[0, 1] + AX[d, 2] * vecs[0, 2]) / max(sl, 1e-300)
                if abs(ad) < 0.95:
                    twist = False
        for t in range(t_i.shape[0]):  # orientation goals on this bone's pivot (or below a twist)
            bo = t_i[t, 1]
            if t_i[t, 0] != ORIENTATION or anc[bo, b] == 0:
                continue
            if ori_node[t] != k and not twist:
                continue
            # this bone's frame target: T A_bo^T A_b (the bone below turns with this one)
            L = t_f[t, TF_L_ORIENT]
            ow = t_w[t] * t_w[t] * L * L
            for i in range(3):
                for m in range(3):
                    v = 0.0
                    for a in range(3):
                        rel = R[bo, 0, a] * R[b, 0, m] + R[bo, 1, a] * R[b, 1, m] + R[bo, 2, a] * R[b, 2, m]
                        v += t_f[t, 3 * i + a] * rel
                    orient[i, m] = v
        _bone_slots(sk_i, b, q, dof_j, theta, slot_j)
        _realize(sk_i, sk_f, b, R, theta, slot_j, lo, hi, limits, vecs[:nv], wts[:nv], orient, ow)
        for kslot in range(3):
            if slot_j[kslot] >= 0:
                q[sk_i[b, I_SLOT + kslot]] = theta[kslot]
        for i in range(nv):
            wts[i] = 1.0
