"""The per-dof work of mirroring (see :mod:`ikpose.core.mirror`): which of a partner's dofs
feeds each dof and with which sign, whether that sign flip is exact, and the general
decomposition where it is not (numpy only, leading batch dimensions).

A rotation about axis ``a`` reflected through a plane (``S R(a, t) S``) is the rotation about
``S a`` by ``-t``; a translation along ``v`` becomes one along ``S v``. So where each rotation
slot of the partner turns about the mirror of the same slot's axis (up to sign), in the same
order, the mirrored dof is a sign flip of the partner's; else the reflected local rotation is
decomposed in the bone's own axes and dof order (:mod:`ikpose.core.mirror_fit`).
"""

from __future__ import annotations

import numpy as np

from ikpose.core.mirror_fit import body_rotations, fit_angles, local_rotations, pick_equivalent
from ikpose.core.skeleton import DofKind, Skeleton

_EXACT = 1e-9  # two unit axes closer than this are the same line
_MOVES = (DofKind.TX, DofKind.TY, DofKind.TZ)


def span(skel: Skeleton, b: int) -> tuple[int, int]:
    """Bone ``b``'s dofs: ``range(*span(skel, b))``."""
    return int(skel.layout.start[b]), int(skel.layout.start[b + 1])


def _translations(skel: Skeleton, b: int) -> list[tuple[int, int]]:
    """``(dof, axis)`` of bone ``b``'s ``tx ty tz`` dofs (axis 0, 1, 2 of its ``C`` frame)."""
    kinds = skel.layout.kind
    return [(d, DofKind(kinds[d]).axis) for d in range(*span(skel, b)) if DofKind(kinds[d]) in _MOVES]


def _best_match(axis: np.ndarray, m: np.ndarray, others: np.ndarray) -> tuple[int, float, bool]:
    """The line in ``others (k, 3)`` nearest the mirror of ``axis``: its index, the sign that
    turns it onto the mirror, and whether it is that line (to :data:`_EXACT`)."""
    if len(others) == 0:
        return -1, 0.0, False
    mirrored = m @ axis
    t = int(np.argmax(np.abs(others @ mirrored)))
    sign = 1.0 if float(others[t] @ mirrored) >= 0 else -1.0
    return t, sign, float(np.linalg.norm(others[t] - sign * mirrored)) < _EXACT


def dof_maps(skel: Skeleton, partner: np.ndarray, m: np.ndarray, consistent: np.ndarray):
    """Per dof: the partner's dof nearest it and the sign; per bone: whether that is exact."""
    lay = skel.layout
    source = -np.ones(skel.n_dofs, dtype=np.int64)
    sign = np.zeros(skel.n_dofs)
    fast = np.zeros(skel.n_bones, dtype=bool)
    root = skel.dof_slice(0)
    source[root], sign[root], fast[0] = np.arange(root.start, root.stop), 1.0, True
    for p in range(1, skel.n_bones):
        b = int(partner[p])
        ok = bool(consistent[p])
        rot_p, rot_b = lay.rot_slot_dof[p][lay.rot_slot_dof[p] >= 0], lay.rot_slot_dof[b][lay.rot_slot_dof[b] >= 0]
        ok &= len(rot_p) == len(rot_b)
        for s, d in enumerate(rot_p):  # M R(a, t) M = R(M a, -t)
            t, cos_sign, exact = _best_match(lay.rot_slot_axis[p, s], m, lay.rot_slot_axis[b, : len(rot_b)])
            if t >= 0:
                source[d], sign[d] = rot_b[t], -cos_sign
            ok &= t == s and exact
        trans_p, trans_b = _translations(skel, p), _translations(skel, b)
        axes_b = np.array([skel.C[b][:, k] for _, k in trans_b]).reshape(-1, 3)
        used = set()
        for d, k in trans_p:  # a move along v mirrors to one along M v
            t, cos_sign, exact = _best_match(skel.C[p][:, k], m, axes_b)
            if t >= 0:
                source[d], sign[d] = trans_b[t][0], cos_sign
            ok &= exact and t not in used
            used.add(t)
        ok &= len(trans_p) == len(trans_b)
        lp, lb = int(lay.length_dof[p]), int(lay.length_dof[b])
        if lp >= 0 and lb >= 0:
            source[lp], sign[lp] = lb, 1.0
        ok &= (lp >= 0) == (lb >= 0)
        fast[p] = ok
    return source, sign, fast


def limit_groups(skel: Skeleton, bones) -> tuple[np.ndarray, np.ndarray]:
    """The rotation dofs of ``bones`` that have limits: ``(g, 3)`` those of bones with three
    distinct axes, ``(k,)`` the others (for :func:`within_limits`)."""
    lay, lim = skel.layout, skel.limits
    three, single = [], []
    for p in bones:
        rot = lay.rot_slot_dof[p][lay.rot_slot_dof[p] >= 0]
        if len(rot) == 0 or not np.any(np.isfinite(lim[rot])):
            continue
        if len(rot) == 3 and len({int(lay.kind[d]) for d in rot}) == 3:
            three.append(rot)
        else:
            single.extend(rot)
    return np.asarray(three, dtype=np.int64).reshape(-1, 3), np.asarray(single, dtype=np.int64)


def within_limits(skel: Skeleton, groups: tuple[np.ndarray, np.ndarray], out: np.ndarray) -> None:
    """Sign-flipped rotation dofs (``groups`` from :func:`limit_groups`) turned into their
    equivalent inside the limits, where there is one (whole turns; the other Euler branch for
    three distinct axes), as the general decomposition chooses them."""
    lim = skel.limits
    for idx, branches in zip(groups, (True, False), strict=False):
        if idx.size:
            t = out[..., idx]
            out[..., idx] = pick_equivalent(t, t, lim[idx, 0], lim[idx, 1], branches=branches)


def general_dofs(skel: Skeleton, mmap, dofs: np.ndarray, bones: list[int], out: np.ndarray,
                 fit_error: np.ndarray) -> None:
    """The decomposition for ``bones`` of the pose ``dofs (..., n_dofs)`` (``mmap`` its
    :class:`~ikpose.core.mirror.MirrorMap`): writes their dofs into ``out`` and their fit
    errors into ``fit_error (..., n_bones)``."""
    m, partner, parents = mmap.reflection, mmap.partner, skel.parents
    lay = skel.layout
    local = local_rotations(skel, dofs, skel.all_bones)
    body = body_rotations(skel, dofs) if not np.all(mmap.consistent[bones]) else None
    ref = np.where(mmap.dof_source >= 0, mmap.dof_sign * dofs[..., np.maximum(mmap.dof_source, 0)], 0.0)
    for p in bones:
        b = int(partner[p])
        if mmap.consistent[p]:
            rel, frame = local[..., b, :, :], None  # b's rotation in its parent's frame
        else:  # relative to the bone whose mirror is p's parent (body is set: not every bone consistent)
            assert body is not None
            x = int(partner[parents[p]])
            to_x = np.swapaxes(body[..., x, :, :], -1, -2)
            rel, frame = to_x @ body[..., b, :, :], to_x @ body[..., int(parents[b]), :, :]
        c_p = skel.C[p]
        r = c_p.T @ (m @ rel @ m) @ c_p
        rot = lay.rot_slot_dof[p][lay.rot_slot_dof[p] >= 0]
        axes = [DofKind(lay.kind[d]).axis for d in rot]
        t, err = fit_angles(r, axes, ref[..., rot], skel.limits[rot, 0], skel.limits[rot, 1])
        out[..., rot] = t
        fit_error[..., p] = err
        moves = _translations(skel, p)
        if moves:  # b's offset as a vector, mirrored, in p's axes
            v = np.zeros(dofs.shape[:-1] + (3,))
            for e, k in _translations(skel, b):
                v = v + dofs[..., e, None] * skel.C[b][:, k]
            if frame is not None:
                v = np.einsum("...ij,...j->...i", frame, v)
            u = (v @ m.T) @ c_p
            for d, k in moves:
                out[..., d] = u[..., k]
        if lay.length_dof[p] >= 0:
            lb = int(lay.length_dof[b])
            out[..., int(lay.length_dof[p])] = dofs[..., lb] if lb >= 0 else 0.0
