"""The public FK's compiled entry points (numba, ``cache=True``) over :func:`ikpose.core.kernels.fk_bones`.

- :func:`fk_one`: one pose in one call, into one buffer ``out (5 n_bones + 2 (n_dofs + 3), 3)``
  whose rows are the rotations ``R (3 n_bones rows)``, starts, ends, dof axes and pivots. One
  array to check and one to allocate instead of five keeps the call a few microseconds.
- :func:`fk_frames`: a motion's frames over numba's threads (``parallel=True``, ``prange``),
  with no Python per frame.

Both run :func:`fk_bones` per pose, so their results are bit for bit those of
:func:`ikpose.core.kernels.fk_pose` and :func:`ikpose.core.kernels.fk_many`
(``tests/test_fk_fast.py``).

numba invalidates a cache when the file of the function changes, not when a callee in another
file does: :func:`ikpose.core.numba_cache.drop_stale` drops this file's cache entries when
``kernels.py`` or this file changed since they were written.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numba import njit, prange

from ikpose.core import numba_cache
from ikpose.core.kernels import fk_bones

_HERE = Path(__file__).resolve()
numba_cache.drop_stale(_HERE.parent / "__pycache__", "fk_kernels",
                        [_HERE, _HERE.parent / "kernels.py", _HERE.parent / "packed_columns.py"])


def buffer_rows(n_bones: int, n_dofs: int) -> int:
    """Rows of :func:`fk_one`'s ``out`` (3 columns each)."""
    return 5 * n_bones + 2 * (n_dofs + 3)


@njit(cache=True)
def fk_one(ints, floats, dofs, root, out):
    """FK of one pose ``dofs (n_dofs,)``, ``root (3,)`` into ``out (buffer_rows, 3)``:
    rows ``[0, 3 nb)`` the rotations ``(nb, 3, 3)``, then ``nb`` starts, ``nb`` ends,
    ``n_dofs + 3`` axes and as many pivots."""
    nb = ints.shape[0]
    n = dofs.shape[0]
    q = np.empty(n + 3)
    q[:n] = dofs
    q[n:] = root
    a = 3 * nb
    m = n + 3
    fk_bones(ints, floats, np.arange(nb), q, n, out[:a].reshape((nb, 3, 3)), out[a:a + nb],
             out[a + nb:a + 2 * nb], out[a + 2 * nb:a + 2 * nb + m], out[a + 2 * nb + m:])


@njit(cache=True, parallel=True)
def fk_frames(ints, floats, dofs, root, R, S, E):
    """FK of every frame ``dofs (B, n_dofs)``, ``root (B, 3)`` into ``R (B, nb, 3, 3)``,
    ``S``, ``E (B, nb, 3)``, the frames spread over numba's threads."""
    nb = ints.shape[0]
    n = dofs.shape[1]
    order = np.arange(nb)
    none = np.empty((0, 3))
    for f in prange(dofs.shape[0]):
        q = np.empty(n + 3)
        q[:n] = dofs[f]
        q[n:] = root[f]
        fk_bones(ints, floats, order, q, n, R[f], S[f], E[f], none, none)
