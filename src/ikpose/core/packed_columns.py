"""The column layout of a skeleton packed for the compiled kernels
(:attr:`ikpose.core.skeleton.Skeleton.packed`, read by :mod:`ikpose.core.kernels`), in a
module of its own so that packing a skeleton imports no numba.

``ints (n_bones, N_INTS)``: parent, the dof of rotation slots 0..2 (-1 unused), the dof of
``tx ty tz`` (-1), the ``l`` dof (-1); ``floats (n_bones, N_FLOATS)``: length, direction (3),
the three slot axes ``C e_k`` (9, slot-major), the three translation axes (9).
"""

from __future__ import annotations

I_PARENT, I_SLOT, I_TRANS, I_LEN = 0, 1, 4, 7
F_LENGTH, F_DIR, F_SLOT_AXES, F_TRANS_AXES = 0, 1, 4, 13
N_INTS, N_FLOATS = 8, 22
