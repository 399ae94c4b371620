"""The Python half of the problem's two blobs (no numba): :func:`pack` writes them and
:func:`table_slice` finds a table in them; :func:`ikpose.solvers.kernels.bundle.unpack`
reads them inside compiled code.

The blobs are one array of int64 and one of float64 (one argument each: numba checks a
tuple of two dozen arrays far more slowly than two arrays). Every offset and shape comes
from :data:`~ikpose.solvers.kernels.layout.TABLES` (name, dtype, shape): the int blob's
header holds the sizes and each table's ``(offset, rows, columns)``.
"""

from __future__ import annotations

import numpy as np

from ikpose.solvers.kernels.layout import HEADER, SIZES, TABLE_NAMES, TABLES

_INDEX = {name: k for k, name in enumerate(TABLE_NAMES)}
_FLOAT = tuple(np.dtype(t[1]) == np.float64 for t in TABLES)


def _shape(shape: tuple, sizes: dict) -> tuple[int, int]:
    dims = [int(sizes[d]) if isinstance(d, str) else int(d) for d in shape]
    return (dims[0], dims[1] if len(dims) > 1 else 1)


def pack(sizes: dict, tables: dict) -> tuple[np.ndarray, np.ndarray]:
    """The two blobs ``(ints (n_i,), floats (n_f,))`` from the sizes (``SIZES``) and the
    named tables (``TABLES``; each is checked against its shape)."""
    head = np.zeros(HEADER, dtype=np.int64)
    sizes = {"npri": 0, "nprf": 0, **sizes, "T1": sizes["T"] + 1}
    head[:len(SIZES)] = [sizes[k] for k in SIZES]
    parts: tuple[list, list] = ([head], [])
    ends = [HEADER, 0]
    for k, (name, dtype, shape) in enumerate(TABLES):
        rows, cols = _shape(shape, sizes)
        a = np.asarray(tables[name], dtype=dtype).reshape(-1)
        if a.size != rows * cols:
            raise ValueError(f"table {name}: {a.size} values for the shape {shape} = {rows} x {cols}")
        blob = 1 if _FLOAT[k] else 0
        head[16 + 3 * k:19 + 3 * k] = (ends[blob], rows, cols)
        parts[blob].append(a)
        ends[blob] += a.size
    return np.concatenate(parts[0]), np.concatenate(parts[1]) if parts[1] else np.zeros(0)


def table_slice(ib: np.ndarray, name: str) -> slice:
    """Where table ``name`` lies in its blob (int or float: see ``TABLES``)."""
    k = _INDEX[name]
    o, rows, cols = (int(x) for x in ib[16 + 3 * k:19 + 3 * k])
    return slice(o, o + rows * cols)
