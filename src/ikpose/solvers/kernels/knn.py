"""The k-nearest-neighbour regression of the learned prior's whole-body start
(:func:`ikpose.posing.prior.knn_start`) in one compiled pass: the squared distances of a
table's feature rows to a query, the ``k`` nearest, and their distance-weighted mean.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def knn_mean(feat, query, values, cols, k, floor):
    """``(c,)`` the mean of ``values[:, cols]`` (``values (N, n)``, ``cols (c,)``) over the ``k``
    rows of ``feat (N, f)`` nearest ``query (f,)`` (squared distance ``d``), weighted by
    ``1 / (d + floor)``; ties keep the lower row."""
    N, f = feat.shape
    k = min(k, N)
    best = np.full(k, np.inf)
    rows = np.zeros(k, dtype=np.int64)
    for i in range(N):
        d = 0.0
        for j in range(f):
            e = feat[i, j] - query[j]
            d += e * e
        if d < best[k - 1]:
            m = k - 1
            while m > 0 and best[m - 1] > d:
                best[m] = best[m - 1]
                rows[m] = rows[m - 1]
                m -= 1
            best[m] = d
            rows[m] = i
    out = np.zeros(len(cols))
    total = 0.0
    for m in range(k):
        w = 1.0 / (best[m] + floor)
        total += w
        for c in range(len(cols)):
            out[c] += w * values[rows[m], cols[c]]
    return out / total
