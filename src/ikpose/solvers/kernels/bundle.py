"""The problem's tables travel into the kernels as two flat blobs, one of int64 and one of
float64 (one argument each: numba checks a tuple of two dozen arrays far more slowly than
two arrays), and :func:`unpack` turns them back into a :class:`Problem`, a named tuple of
views, inside compiled code.

Every offset and shape comes from :data:`~.layout.TABLES` (name, dtype, shape):
:func:`ikpose.solvers.bundle_pack.pack` (numba-free, so a process on the ahead-of-time
kernels imports no numba) writes the sizes and each table's ``(offset, rows, columns)`` into
the int blob's header, and :func:`unpack` reads them from there.
"""

from __future__ import annotations

from collections import namedtuple

from numba import njit

from ikpose.solvers.kernels.layout import TABLE_NAMES, TABLES

#: the problem as the kernels read it: ``n_dofs`` and every table of ``TABLES`` by name
Problem = namedtuple("Problem", ("n_dofs",) + TABLE_NAMES)
#: one FK of the problem's bones: rotations ``R (nb, 3, 3)``, starts ``S``, ends ``E (nb, 3)``,
#: each dof's world axis ``AX`` and pivot ``PV (n_dofs + 3, 3)``
FK = namedtuple("FK", ("R", "S", "E", "AX", "PV"))
#: what changes between solves of one problem (a drag, a batch item): the term floats
#: ``t_f (T, 16)`` (targets) and the posture's reference ``p_ref (n,)`` (scaled units)
Targets = namedtuple("Targets", ("t_f", "p_ref"))


@njit(cache=True)
def _v1(blob, ib, k):
    o = ib[16 + 3 * k]
    return blob[o:o + ib[17 + 3 * k]]


@njit(cache=True)
def _v2(blob, ib, k):
    o, rows, cols = ib[16 + 3 * k], ib[17 + 3 * k], ib[18 + 3 * k]
    return blob[o:o + rows * cols].reshape((rows, cols))


#: table indices (positions in ``TABLES``) for :func:`unpack`
(_SK_I, _ORDER, _ANC, _UNK, _UNK_BONE, _UNK_KIND, _T_I, _T_ROW, _T_HARD, _T_PIN, _TOP, _PAIRS, _CCD_ORDER, _NODE_BONE,
 _NODE_TERM, _NODE_PARENT, _NODE_ORDER, _ORI_NODE, _ORI_POS, _SK_F, _USCALE, _LO, _HI, _T_W, _T_TOL, _P_W, _REACH,
 _INNER, _PAIR_LEN, _NODE_W, _PR_I, _PR_F) = range(len(TABLES))


@njit(cache=True)
def unpack(ib, fb):
    """The :class:`Problem` (views of the blobs)."""
    z = ib[0] - ib[0]  # 0, not a constant: numba would compile _v1 once per constant table index
    return Problem(
        ib[1],
        _v2(ib, ib, z + _SK_I), _v1(ib, ib, z + _ORDER), _v2(ib, ib, z + _ANC), _v1(ib, ib, z + _UNK),
        _v1(ib, ib, z + _UNK_BONE), _v1(ib, ib, z + _UNK_KIND), _v2(ib, ib, z + _T_I), _v1(ib, ib, z + _T_ROW),
        _v1(ib, ib, z + _T_HARD), _v1(ib, ib, z + _T_PIN), _v1(ib, ib, z + _TOP), _v2(ib, ib, z + _PAIRS),
        _v1(ib, ib, z + _CCD_ORDER), _v1(ib, ib, z + _NODE_BONE), _v1(ib, ib, z + _NODE_TERM),
        _v1(ib, ib, z + _NODE_PARENT), _v1(ib, ib, z + _NODE_ORDER), _v1(ib, ib, z + _ORI_NODE),
        _v1(ib, ib, z + _ORI_POS), _v2(fb, ib, z + _SK_F), _v1(fb, ib, z + _USCALE), _v1(fb, ib, z + _LO),
        _v1(fb, ib, z + _HI), _v1(fb, ib, z + _T_W), _v1(fb, ib, z + _T_TOL), _v1(fb, ib, z + _P_W),
        _v1(fb, ib, z + _REACH), _v1(fb, ib, z + _INNER), _v1(fb, ib, z + _PAIR_LEN), _v1(fb, ib, z + _NODE_W),
        _v1(ib, ib, z + _PR_I), _v1(fb, ib, z + _PR_F))
