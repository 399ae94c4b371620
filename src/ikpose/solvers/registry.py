"""The solver registry: registry name -> :class:`~ikpose.solvers.base.Solver` class.

The built-in solvers register themselves when :mod:`ikpose.solvers` is imported;
:func:`register` adds another (it then appears in every method list, see
:mod:`ikpose.solvers.methods`).
"""

from __future__ import annotations

from ikpose.errors import IKInputError

#: registry: solver name -> class
SOLVERS: dict[str, type] = {}


def register(cls: type) -> type:
    """Add a solver class to :data:`SOLVERS` under ``cls.name`` (usable as a decorator)."""
    if not getattr(cls, "name", ""):
        raise ValueError(f"{cls.__name__} has no name")
    SOLVERS[cls.name] = cls
    return cls


def solver_names() -> list[str]:
    """Registry names, in registration order."""
    return list(SOLVERS)


def get_solver(name: str):
    """A solver instance by registry name (``ccd``, ``jacobian``, ``dls``...); IKInputError
    listing the names if unknown. A method key such as ``jacobian-numeric`` names a solver
    *and* settings: use :func:`ikpose.solvers.methods.get_method` for it."""
    try:
        return SOLVERS[name]()
    except KeyError:
        raise IKInputError(f"unknown solver {name!r}; choose from {', '.join(SOLVERS)}") from None

