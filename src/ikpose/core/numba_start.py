"""numba's start-up without the scipy it does not need here.

When scipy is installed, numba imports ``scipy.linalg`` the first time it compiles or loads
a kernel (to find a BLAS for ``np.dot`` and ``np.linalg`` inside compiled code): about half a
second of every new process. ikpose's kernels write their linear algebra out
(:mod:`ikpose.solvers.kernels.linalg`) and use no BLAS, so :func:`skip_blas_probe` makes
numba behave as where scipy is absent (compiled ``np.linalg`` then says it needs scipy).
It does nothing if scipy.linalg or numba's array maths are already imported, or with
``IKPOSE_NUMBA_BLAS=1`` in the environment.
"""

from __future__ import annotations

import os
import sys


def _no_blas() -> None:
    raise ImportError("scipy 0.16+ is required for linear algebra (ikpose skips numba's BLAS probe: "
                      "set IKPOSE_NUMBA_BLAS=1 to keep it)")


def skip_blas_probe() -> bool:
    """Make numba skip its scipy BLAS probe; returns whether it did."""
    if (os.environ.get("IKPOSE_NUMBA_BLAS") == "1" or "scipy.linalg" in sys.modules
            or "numba.np.arraymath" in sys.modules):
        return False
    sys.modules["scipy.linalg"] = None  # type: ignore[assignment]  # numba's probe (at its array maths' import) fails

    try:
        import numba.np.arraymath  # noqa: F401
        import numba.np.linalg as numba_linalg
    except ImportError:  # another numba layout: leave it as it is
        return False
    finally:
        del sys.modules["scipy.linalg"]  # scipy.linalg imports as usual for whoever wants it
    if hasattr(numba_linalg, "ensure_blas"):
        numba_linalg.ensure_blas = _no_blas  # compiled np.linalg says it needs scipy, as without it
    return True
