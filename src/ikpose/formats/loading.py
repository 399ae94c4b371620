"""Open skeletons and motions from files, whatever their format (the public entry points).

``load_skeleton(path)`` compiles an Acclaim ``.asf`` into a
:class:`~ikpose.core.skeleton.Skeleton`; ``load_motion(path, skeleton)`` reads an ``.amc``
for it; ``save_motion(path, skeleton, poses)`` writes one (atomically).
"""

from __future__ import annotations

import os

from ikpose.core.skeleton import Pose, Skeleton
from ikpose.formats.amc import Motion, load_amc, save_amc
from ikpose.formats.asf_skeleton import load_asf_skeleton


def load_skeleton(path: str | os.PathLike) -> Skeleton:
    """Parse and compile a skeleton file. Raises a :class:`~ikpose.errors.ParseError`
    naming the file and line for malformed input."""
    return load_asf_skeleton(path)


def load_motion(path: str | os.PathLike, skeleton: Skeleton) -> Motion:
    """Every frame of a motion file for ``skeleton``."""
    return load_amc(path, skeleton)


def save_motion(path: str | os.PathLike, skeleton: Skeleton, poses: Pose, **kwargs) -> None:
    """Write ``poses`` (one pose or a batch) as a motion file (temporary file, then rename)."""
    save_amc(path, skeleton, poses, **kwargs)
