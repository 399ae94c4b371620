"""The problem's arrays travel into the kernels as two flat blobs, one of int64 and one of
float64 (one argument each: numba checks a tuple of two dozen arrays far more slowly than
two arrays), and :func:`unpack` turns them back into views, inside compiled code.

Int blob: a 16-entry header ``[n_bones, n_dofs, n_order, n_unknowns, n_terms, n_pairs,
n_ccd, n_nodes, ...]`` then ``sk_i, order, anc, unk, unk_bone, unk_kind, t_i, t_row, t_hard,
t_pin, top, pairs, ccd_order, node_bone, node_term, node_parent, node_order, ori_node,
ori_pos, pr_i`` (header[8:10]: the prior's part sizes, :mod:`.prior_term`).
Float blob: ``sk_f, uscale, lo, hi, t_w, t_tol, p_w, p_ref, reach, inner, pair_len, node_w, pr_f``.
"""

from __future__ import annotations

import numpy as np
from numba import njit

HEADER = 16
INT_PARTS = ("sk_i", "order", "anc", "unk", "unk_bone", "unk_kind", "t_i", "t_row", "t_hard", "t_pin", "top", "pairs",
             "ccd_order", "node_bone", "node_term", "node_parent", "node_order", "ori_node", "ori_pos", "pr_i")
FLOAT_PARTS = ("sk_f", "uscale", "lo", "hi", "t_w", "t_tol", "p_w", "p_ref", "reach", "inner", "pair_len", "node_w",
               "pr_f")


def pack(sizes: dict, ints: dict, floats: dict) -> tuple[np.ndarray, np.ndarray]:
    """The two blobs from named arrays (see the module docstring for the order)."""
    head = np.zeros(HEADER, dtype=np.int64)
    head[:10] = [sizes.get(k, 0) for k in ("nb", "n_dofs", "k", "n", "T", "npairs", "nccd", "nnodes", "npri", "nprf")]
    ib = np.concatenate([head] + [np.asarray(ints[k], dtype=np.int64).reshape(-1) for k in INT_PARTS])
    fb = np.concatenate([np.asarray(floats[k], dtype=np.float64).reshape(-1) for k in FLOAT_PARTS])
    return ib, fb


@njit(cache=True)
def unpack(ib, fb):
    """``(P, ccd_order, fab)``: the problem tuple the kernels read, as views of the blobs."""
    nb, nd, k, n, T, npr, nccd, N = ib[0], ib[1], ib[2], ib[3], ib[4], ib[5], ib[6], ib[7]
    o = HEADER
    sk_i = ib[o:o + nb * 8].reshape((nb, 8))
    o += nb * 8
    order = ib[o:o + k]
    o += k
    anc = ib[o:o + nb * nb].reshape((nb, nb))
    o += nb * nb
    unk = ib[o:o + n]
    o += n
    unk_bone = ib[o:o + n]
    o += n
    unk_kind = ib[o:o + n]
    o += n
    t_i = ib[o:o + T * 4].reshape((T, 4))
    o += T * 4
    t_row = ib[o:o + T + 1]
    o += T + 1
    t_hard = ib[o:o + T]
    o += T
    t_pin = ib[o:o + T]
    o += T
    top = ib[o:o + T]
    o += T
    pairs = ib[o:o + npr * 2].reshape((npr, 2))
    o += npr * 2
    ccd_order = ib[o:o + nccd]
    o += nccd
    node_bone = ib[o:o + N]
    o += N
    node_term = ib[o:o + N]
    o += N
    node_parent = ib[o:o + N]
    o += N
    node_order = ib[o:o + N]
    o += N
    ori_node = ib[o:o + T]
    o += T
    ori_pos = ib[o:o + T]
    o += T
    pr_i = ib[o:o + ib[8]]
    f = 0
    sk_f = fb[f:f + nb * 22].reshape((nb, 22))
    f += nb * 22
    uscale = fb[f:f + n]
    f += n
    lo = fb[f:f + n]
    f += n
    hi = fb[f:f + n]
    f += n
    t_w = fb[f:f + T]
    f += T
    t_tol = fb[f:f + T]
    f += T
    p_w = fb[f:f + n]
    f += n
    p_ref = fb[f:f + n]
    f += n
    reach = fb[f:f + T]
    f += T
    inner = fb[f:f + T]
    f += T
    pair_len = fb[f:f + npr]
    f += npr
    node_w = fb[f:f + N]
    f += N
    pr_f = fb[f:f + ib[9]]
    P = (sk_i, sk_f, order, anc, nd, unk, unk_bone, unk_kind, uscale, lo, hi, t_i, t_w, t_row, t_hard, t_tol, t_pin,
         p_w, p_ref, reach, inner, top, pairs, pair_len, pr_i, pr_f)
    return P, ccd_order, (node_bone, node_term, node_parent, node_order, node_w, ori_node, ori_pos)
