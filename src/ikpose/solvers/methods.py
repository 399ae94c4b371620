"""The one catalogue of IK *methods*: what a user picks in the GUI, types on the command
line and reads in a report.

A method is a registered solver (:data:`ikpose.solvers.registry.SOLVERS`) plus the
settings that make it what it is: ``jacobian-analytic`` and ``jacobian-numeric`` are the
``jacobian`` solver with ``IKSettings.jacobian`` set. Each :class:`Method` carries its
``key`` (as typed), a ``label`` (GUI), a ``short`` label (pictures, reports), the solver
options the GUI's Solver panel shows for it (:class:`Option`) and its accent ``colour``
(labels, plots, compare views). A solver registered later without an entry here still gets
a method of its own (:func:`methods`), so nothing else needs an ``if`` for a new method.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from ikpose.errors import IkposeError


@dataclass(frozen=True)
class Option:
    """A solver setting shown for a method: the :class:`~ikpose.solvers.problem.IKSettings`
    ``field``, its ``label`` and widget range ``low..high``.

    ``degrees``: shown in degrees, stored in radians. ``log``: a logarithmic slider.
    ``integer``: an integer slider. ``off_at_zero``: 0 in the widget stores None (off).
    ``auto``: a checkbox of that label; ticked stores None (automatic), unticked stores
    ``manual`` and shows the slider.
    """

    field: str
    label: str
    low: float
    high: float
    degrees: bool = False
    log: bool = False
    integer: bool = False
    off_at_zero: bool = False
    auto: str = ""
    manual: float = 0.0
    tooltip: str = ""
    fmt: str = "%.3g"

    def shown(self, value) -> float:
        """The widget value for a settings value (None -> 0 or ``manual``)."""
        if value is None:
            return 0.0 if self.off_at_zero else self.manual
        return math.degrees(value) if self.degrees else float(value)

    def widget_format(self, shown: float) -> str:
        """The widget's format for ``shown``: "no limit" where 0 switches the option off (CCD's
        max angle 0), else :attr:`fmt`."""
        return "no limit" if self.off_at_zero and shown <= 0 else self.fmt

    def stored(self, shown: float):
        """The settings value for a widget value."""
        if self.off_at_zero and shown <= 0:
            return None
        v = math.radians(shown) if self.degrees else float(shown)
        return int(round(v)) if self.integer else v


@dataclass(frozen=True)
class Method:
    """A solver choice: registry ``solver`` name plus ``overrides`` (IKSettings fields)."""

    key: str
    label: str
    short: str
    solver: str
    overrides: tuple = ()  # ((field, value), ...)
    options: tuple = ()  # (Option, ...)
    colour: tuple = (180, 180, 180)  # RGB 0-255
    #: solves legs and arms only (a goal off a limb is refused): callers running "every
    #: method" on general chains pick the others (:func:`general_methods`)
    limbs_only: bool = False

    def settings(self, base=None):
        """``base`` (default :class:`IKSettings()`) with this method's overrides."""
        from ikpose.solvers.problem import IKSettings

        s = base if base is not None else IKSettings()
        return replace(s, **dict(self.overrides)) if self.overrides else s

    @property
    def rgba(self) -> tuple[float, float, float, float]:
        """The colour as four floats in 0..1 (GL and imgui)."""
        return (self.colour[0] / 255.0, self.colour[1] / 255.0, self.colour[2] / 255.0, 1.0)


STEP = Option("step", "step (alpha)", 0.05, 1.0, fmt="%.2f")
MAX_DTHETA = Option("max_dtheta", "max angle/step", 0.0, 90.0, degrees=True, off_at_zero=True, fmt="%.1f deg",
                    tooltip="cap on the largest joint-angle change of one update (0: off)")
SVD_RCOND = Option("svd_rcond", "SVD tolerance", 1e-8, 1e-1, log=True, fmt="%.1e",
                   tooltip="singular values below this times |J| are dropped from the pseudoinverse")
FD_DELTA = Option("fd_delta", "FD delta", 1e-9, 1e-2, log=True, fmt="%.1e",
                  tooltip="finite-difference step of the numeric Jacobian")
DAMPING = Option("damping", "damping", 1e-4, 1.0, log=True, auto="adaptive damping", manual=0.01, fmt="%.4f",
                 tooltip="lambda in units of the skeleton height; adaptive: Levenberg-Marquardt")
MAX_ANGLE = Option("max_angle", "max angle/hinge", 0.0, 90.0, degrees=True, off_at_zero=True, fmt="%.1f deg",
                   tooltip="cap on each hinge's rotation per update (0: off)")

#: the built-in methods, in the order menus, lists and reports show them
CATALOGUE: tuple[Method, ...] = (
    Method("ccd", "CCD", "CCD", "ccd", (), (MAX_ANGLE,), (235, 110, 70)),
    Method("jacobian-analytic", "Jacobian pseudoinverse (analytic)", "Jacobian pinv (analytic)", "jacobian",
           (("jacobian", "analytic"),), (STEP, MAX_DTHETA, SVD_RCOND), (80, 160, 245)),
    Method("jacobian-numeric", "Jacobian pseudoinverse (numeric)", "Jacobian pinv (numeric)", "jacobian",
           (("jacobian", "numeric"),), (STEP, MAX_DTHETA, SVD_RCOND, FD_DELTA), (150, 110, 235)),
    Method("dls", "Damped least squares (DLS)", "DLS", "dls", (), (STEP, MAX_DTHETA, DAMPING), (90, 200, 120)),
    Method("sdls", "Selectively damped least squares (SDLS)", "SDLS", "sdls", (), (STEP,), (225, 95, 165)),
    Method("fabrik", "FABRIK (forward and backward reaching)", "FABRIK", "fabrik", (), (), (235, 190, 60)),
    Method("two-bone", "Two-bone analytic (limbs)", "Two-bone", "two-bone", (), (), (175, 225, 70), limbs_only=True),
)

#: colours for methods without one of their own, and for a second run of the same method
PALETTE = ((70, 200, 200), (180, 180, 180), (200, 150, 90), (130, 200, 240))


def _default(name: str, index: int) -> Method:
    """The method of a registered solver that has no catalogue entry."""
    label = name.replace("_", " ").upper() if len(name) <= 4 else name.replace("_", " ").title()
    return Method(name, label, label, name, (), (), PALETTE[index % len(PALETTE)])


def methods() -> list[Method]:
    """Every method on offer: the catalogue's whose solver is registered, then one per other
    registered solver (a solver registered later shows up by itself)."""
    from ikpose.solvers.registry import SOLVERS

    out = [m for m in CATALOGUE if m.solver in SOLVERS]
    known = {m.solver for m in out}
    extra = [n for n in SOLVERS if n not in known]
    return out + [_default(n, i) for i, n in enumerate(extra)]


def general_methods() -> list[Method]:
    """The methods that take any chain (every method but the limbs-only ones)."""
    return [m for m in methods() if not m.limbs_only]


def method_keys() -> list[str]:
    """Every method key, in catalogue order (``jacobian`` as its two variants)."""
    return [m.key for m in methods()]


def get_method(name: str, *, jacobian: str | None = None) -> Method:
    """The :class:`Method` for a key (``jacobian-numeric``) or a registry name (``jacobian``,
    whose Jacobian ``jacobian`` picks: ``analytic`` by default). Unknown names raise
    :class:`~ikpose.errors.IkposeError` listing the choices."""
    key = str(name).strip().lower()
    ms = methods()
    if key == "jacobian" and any(m.key == "jacobian-analytic" for m in ms):
        kind = jacobian or "analytic"
        if kind not in ("analytic", "numeric"):
            raise IkposeError(f"--jacobian must be analytic or numeric, not {jacobian!r}")
        key = f"jacobian-{kind}"
    for m in ms:
        if m.key == key:
            return m
    raise IkposeError(f"unknown solver {name!r}; choose from {', '.join(m.key for m in ms)}")


def method_colour(key: str, index: int = 0) -> tuple[int, int, int]:
    """The accent colour (RGB 0-255) of method ``key``; ``index`` picks a palette colour for
    keys without one."""
    for m in CATALOGUE:
        if m.key == key:
            return m.colour
    return PALETTE[index % len(PALETTE)]


def method_solver(key: str):
    """The solver of a method key (``jacobian-numeric``: the ``jacobian`` solver with the
    numeric Jacobian, whatever the problem's settings say); registry names work too."""
    from ikpose.errors import IKInputError
    from ikpose.solvers.registry import SOLVERS

    m = get_method(key)
    jac = dict(m.overrides).get("jacobian")
    try:
        cls = SOLVERS[m.solver]
    except KeyError:
        raise IKInputError(f"unknown solver {m.solver!r}; choose from {', '.join(SOLVERS)}") from None
    return cls(jacobian=jac) if jac is not None else cls()
