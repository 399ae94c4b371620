"""Open skeletons and motions from files, whatever their format (the public entry points).

``load_skeleton(path)`` compiles an Acclaim ``.asf`` or a ``.bvh`` (its hierarchy) into a
:class:`~ikpose.core.skeleton.Skeleton`; ``load_motion(path, skeleton)`` reads an ``.amc``,
or a ``.bvh``'s frames for a skeleton read from that BVH; ``save_motion(path, skeleton, poses)``
writes an AMC (atomically). The format is chosen by the file's suffix (any letter case);
anything but ``.bvh`` is read as Acclaim.
"""

from __future__ import annotations

import os
from pathlib import Path

from ikpose.core.skeleton import Pose, Skeleton
from ikpose.errors import check_argument
from ikpose.formats.amc import Motion, load_amc, save_amc
from ikpose.formats.asf_skeleton import load_asf_skeleton


def is_bvh(path: str | os.PathLike) -> bool:
    """Whether ``path`` names a BVH file (by its suffix)."""
    return Path(str(path)).suffix.lower() == ".bvh"


_PATH = "a file path (str or os.PathLike)"


def load_skeleton(path: str | os.PathLike) -> Skeleton:
    """Parse and compile a skeleton file (``.asf``, or ``.bvh``). Raises a
    :class:`~ikpose.errors.ParseError` naming the file and line for malformed input, an
    :class:`~ikpose.errors.ArgumentError` for a ``path`` that is not a path."""
    check_argument(path, (str, os.PathLike), "load_skeleton(path)", "path", _PATH)
    if is_bvh(path):
        from ikpose.formats.bvh_skeleton import load_bvh_skeleton

        return load_bvh_skeleton(path)
    return load_asf_skeleton(path)


def load_motion(path: str | os.PathLike, skeleton: Skeleton) -> Motion:
    """Every frame of a motion file (``.amc``, or ``.bvh``) for ``skeleton``."""
    check_argument(path, (str, os.PathLike), "load_motion(path, skeleton)", "path", _PATH)
    check_argument(skeleton, Skeleton, "load_motion(path, skeleton)", "skeleton", "a Skeleton (ikpose.load_skeleton)")
    if is_bvh(path):
        from ikpose.formats.bvh_skeleton import load_bvh_motion

        return load_bvh_motion(path, skeleton)
    return load_amc(path, skeleton)


def save_motion(path: str | os.PathLike, skeleton: Skeleton, poses: Pose, **kwargs) -> None:
    """Write ``poses`` (one pose or a batch) as a motion file (temporary file, then rename)."""
    call = "save_motion(path, skeleton, poses)"
    check_argument(path, (str, os.PathLike), call, "path", _PATH)
    check_argument(skeleton, Skeleton, call, "skeleton", "a Skeleton (ikpose.load_skeleton)")
    check_argument(poses, Pose, call, "poses", "a Pose (one pose or a batch)")
    save_amc(path, skeleton, poses, **kwargs)
