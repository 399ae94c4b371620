"""Judge BVH files by a real client: import them into Blender (its own importer, headless) and
compare every joint's world position, frame by frame, with ikpose's forward kinematics.

One Blender launch for any number of files (:func:`blender_joint_positions`);
:func:`compare_with_ikpose` maps Blender's bones back to the skeleton's bone starts and ends.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ikpose.core.fk import forward_kinematics
from ikpose.core.skeleton import Pose, Skeleton
from ikpose.formats.bvh import Bvh
from ikpose.jobs.blender.runner import BlenderError, run_script

#: Blender lengthens bones shorter than this (file units at global_scale 1): their tails are not compared
BLENDER_MIN_BONE = 0.001


@dataclass
class BlenderCheck:
    """One file's agreement: ``max_error`` (raw units) over ``frames`` frames and ``points``
    joint positions per frame; ``relative`` = max_error / skeleton height."""

    path: str
    frames: int
    points: int
    max_error: float
    relative: float


def blender_joint_positions(files: list[tuple[str, int]], *, blender=None, timeout: float = 300.0) -> dict:
    """Import each ``(path, n_frames)`` into Blender; its pose bones' heads and tails for
    Blender frames 1..n (BVH frames 0..n-1). The raw result of ``bl_bvh_positions``."""
    payload = {"files": [{"path": str(p), "frames": int(n)} for p, n in files]}
    return run_script("bvh_positions", payload, blender=blender, timeout=timeout)


def compare_with_ikpose(skel: Skeleton, poses: Pose, bvh: Bvh, points: list[tuple[int, bool]], blender_file: dict,
                        *, scale: float = 1.0, path: str = "") -> BlenderCheck:
    """Max distance between Blender's joints and ikpose's FK of ``poses`` (times ``scale``).

    ``bvh``: the file Blender imported; ``points``: for each of its joints the bone and
    whether it is that bone's end (:func:`ikpose.formats.bvh_export.bvh_joint_points`)."""
    fk = forward_kinematics(skel, poses)
    starts = np.asarray(fk.starts).reshape(-1, skel.n_bones, 3) * scale
    ends = np.asarray(fk.ends).reshape(-1, skel.n_bones, 3) * scale
    heads = np.asarray(blender_file["heads"], dtype=float)
    tails = np.asarray(blender_file["tails"], dtype=float)
    names = list(blender_file["bones"])
    if heads.shape[0] != starts.shape[0]:
        raise BlenderError(f"Blender read {heads.shape[0]} frames of {path}, ikpose has {starts.shape[0]}")
    col = {n: i for i, n in enumerate(names)}
    ours, theirs = [], []
    for j, (bone, at_end) in zip(bvh.joints, points, strict=False):
        if not j.is_end_site:
            if j.name not in col:
                raise BlenderError(f"Blender has no bone {j.name!r} after importing {path}")
            ours.append((starts if not at_end else ends)[:, bone])
            theirs.append(heads[:, col[j.name]])
        elif np.linalg.norm(j.offset) > BLENDER_MIN_BONE:
            parent = bvh.joints[j.parent].name
            siblings = [k for k in bvh.joints if k.parent == j.parent]
            if len(siblings) == 1:  # Blender's tail is the End Site only when it is the only child
                ours.append(ends[:, bone])
                theirs.append(tails[:, col[parent]])
    a, b = np.stack(ours, axis=1), np.stack(theirs, axis=1)
    err = float(np.max(np.linalg.norm(a - b, axis=-1)))
    return BlenderCheck(path, int(a.shape[0]), int(a.shape[1]), err, err / (skel.height * scale))
