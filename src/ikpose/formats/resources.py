"""Locating the data files bundled with ikpose.

The wheel force-includes ``assets/asf`` as ``ikpose/assets/asf/`` (see
pyproject.toml); a source checkout or editable install has it at
``<repo>/assets/asf/``.  (This module is called ``resources`` rather than
``assets`` so that it does not clash with the ``ikpose/assets/`` data
directory inside the wheel.)
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["DEFAULT_SKELETON_NAME", "default_skeleton_path"]

DEFAULT_SKELETON_NAME = "ikpose_humanoid.asf"


def _candidates(name: str) -> list[Path]:
    out: list[Path] = []
    try:
        from importlib.resources import files

        res = files("ikpose") / "assets" / "asf" / name
        # A package installed as a plain directory (wheel, editable) gives a
        # real filesystem path; a zipped install would not, and is skipped.
        out.append(Path(str(res)))
    except Exception:  # pragma: no cover - importlib.resources edge cases
        pass
    out.append(Path(__file__).resolve().parents[3] / "assets" / "asf" / name)  # src/ikpose/formats -> repo
    return out


def default_skeleton_path() -> Path:
    """Path of the bundled default skeleton ``ikpose_humanoid.asf``.

    Looks in the installed package (``ikpose/assets/asf/``) first, then in a
    source checkout (``<repo>/assets/asf/``).  Raises FileNotFoundError if
    neither exists.
    """
    cands = _candidates(DEFAULT_SKELETON_NAME)
    for p in cands:
        if p.is_file():
            return p
    raise FileNotFoundError(
        f"ikpose's default skeleton {DEFAULT_SKELETON_NAME!r} was not found; looked in: "
        + ", ".join(str(p) for p in cands)
        + " (a broken install? reinstall ikpose, or run from a source checkout)"
    )
