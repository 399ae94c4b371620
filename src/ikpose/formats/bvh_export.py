"""A compiled :class:`~ikpose.core.skeleton.Skeleton` and its poses as a BVH
(:class:`~ikpose.formats.bvh.Bvh`): a faithful conversion, so BVH forward kinematics
(:func:`~ikpose.formats.bvh_fk.bvh_fk`, Blender's importer) gives ikpose's joint positions.

* One BVH joint per bone, at the bone's start, carrying the bone's rotation; the joint's
  OFFSET is its parent bone's vector ``length * direction`` (the rest pose, where every
  non-root rotation is the identity); a leaf bone ends in an ``End Site`` at its end.
* Rotation channels hold the bone's local rotation ``C M C^-1`` (ASF axis frame ``C``, dof
  rotations ``M`` in dof order). For a bone whose ``C`` is the identity (the root, and every
  bone of a skeleton read from BVH) the channels are its dof values, exactly; otherwise they
  are that rotation's Euler angles in the bone's own dof order (missing axes appended),
  unwrapped frame to frame so the curves stay continuous. Every joint that rotates gets all
  three rotation channels (Blender's importer needs three), a dof-less bone ``CHANNELS 0``.
* The root gets ``Xposition Yposition Zposition`` (the root translation, OFFSET ``0 0 0``);
  a bone with ``tx ty tz`` dofs, or whose parent has an ``l`` (stretch) dof, gets three
  position channels too (replacing its OFFSET, as MotionBuilder and Blender read them).
* ``scale`` multiplies every length (``skeleton.metres_per_unit`` for metres).
"""

from __future__ import annotations

import math

import numpy as np

from ikpose.core.rotations import axis_angle_matrix, matrix_to_euler
from ikpose.core.skeleton import DofKind, Pose, Skeleton
from ikpose.errors import IkposeError
from ikpose.formats.bvh import Bvh, BvhJoint

_AXES = "xyz"
_POSITION = ("Xposition", "Yposition", "Zposition")


def _depth_first(skel: Skeleton) -> list[int]:
    """Bones in depth-first pre-order (children in index order), without recursion."""
    kids: list[list[int]] = [[] for _ in range(skel.n_bones)]
    for b in range(1, skel.n_bones):
        kids[int(skel.parents[b])].append(b)
    order, stack = [], [0]
    while stack:
        b = stack.pop()
        order.append(b)
        stack.extend(reversed(kids[b]))
    return order


def _rotation_axes(skel: Skeleton, b: int) -> list[int]:
    """The bone's rotation axes in the order they are applied, missing axes appended."""
    axes = [DofKind.from_token(t).axis for t in skel.dof_tokens[b] if DofKind.from_token(t).is_rotation]
    return axes + [a for a in range(3) if a not in axes]


def _local_rotations(skel: Skeleton, b: int, dofs: np.ndarray) -> np.ndarray:
    """``C M C^-1`` of bone ``b`` for every frame, ``(F, 3, 3)``."""
    lay = skel.layout
    r = np.broadcast_to(np.eye(3), (len(dofs), 3, 3)).copy()
    for slot in range(3):  # slot 0 is applied first
        d = int(lay.rot_slot_dof[b, slot])
        if d >= 0:
            r = axis_angle_matrix(lay.rot_slot_axis[b, slot], dofs[:, d]) @ r
    return r


def _unwrap(angles: np.ndarray, axes: list[int]) -> np.ndarray:
    """Euler angles ``(F, 3)`` (applied order ``axes``) made continuous from frame to frame:
    each frame takes whichever of its two equivalent solutions, plus whole turns, lies nearest
    the previous frame."""
    out = np.array(angles, dtype=float)
    two_pi = 2.0 * math.pi
    for f in range(1, len(out)):
        prev = out[f - 1]
        a, b, c = out[f]
        best, best_d = None, math.inf
        for cand in ((a, b, c), (a + math.pi, math.pi - b, c + math.pi)):
            cand = np.asarray(cand)
            cand = cand + two_pi * np.round((prev - cand) / two_pi)
            d = float(np.abs(cand - prev).sum())
            if d < best_d:
                best, best_d = cand, d
        out[f] = best
    return out


def skeleton_to_bvh(skel: Skeleton, poses: Pose | None = None, *, frame_time: float = 1.0 / 120.0,
                    scale: float = 1.0) -> Bvh:
    """The BVH of ``skel`` with one frame per pose of ``poses`` (a batch ``(F, ...)`` or one
    pose; None: the rest pose). Lengths times ``scale``. Raises
    :class:`~ikpose.errors.IkposeError` for a bone name BVH cannot hold (spaces, braces)."""
    return _convert(skel, poses, frame_time, scale)[0]


def bvh_joint_points(skel: Skeleton) -> list[tuple[int, bool]]:
    """For each joint of the BVH :func:`skeleton_to_bvh` makes of ``skel`` (End Sites
    included, in file order): the bone and whether the joint sits at that bone's end (End
    Sites) or at its start."""
    return _convert(skel, None, 1.0, 1.0)[1]


def _convert(skel: Skeleton, poses: Pose | None, frame_time: float, scale: float):
    if poses is None:
        poses = skel.rest_pose()
    root_t = np.asarray(poses.root_translation, dtype=float).reshape(-1, 3)
    dofs = np.asarray(poses.dofs, dtype=float).reshape(len(root_t), skel.n_dofs)
    if not (math.isfinite(scale) and scale > 0):
        raise IkposeError(f"BVH scale must be a positive number, not {scale}")
    n_frames = len(dofs)
    lay = skel.layout
    length_dof = lay.length_dof
    eye = np.eye(3)
    joints: list[BvhJoint] = []
    points: list[tuple[int, bool]] = []
    columns: list[np.ndarray] = []
    index: dict[int, int] = {}
    for b in _depth_first(skel):
        p = int(skel.parents[b])
        sl = skel.dof_slice(b)
        kinds = [DofKind(int(k)) for k in lay.kind[sl]]
        has_rot = any(k.is_rotation for k in kinds)
        has_trans = any(k in (DofKind.TX, DofKind.TY, DofKind.TZ) for k in kinds)
        stretch_parent = p >= 0 and int(length_dof[p]) >= 0
        rest_offset = np.zeros(3) if p < 0 else skel.lengths[p] * skel.directions[p]
        channels: list[str] = []
        cols: list[np.ndarray] = []
        if p < 0 or has_trans or stretch_parent:
            if p < 0:
                t = root_t
            else:
                parent_len = skel.lengths[p] + (dofs[:, int(length_dof[p])] if stretch_parent else 0.0)
                if stretch_parent:
                    t = parent_len[..., None] * skel.directions[p]
                else:
                    t = np.tile(rest_offset, (n_frames, 1))
                for d, k in zip(range(sl.start, sl.stop), kinds, strict=False):
                    if k in (DofKind.TX, DofKind.TY, DofKind.TZ):
                        t = t + dofs[:, d, None] * skel.C[b][:, k.axis]
            channels += list(_POSITION)
            cols += [t[:, i] * scale for i in range(3)]
        if has_rot:
            axes = _rotation_axes(skel, b)
            if b == 0 or np.allclose(skel.C[b], eye, rtol=0.0, atol=1e-12):
                by_axis = {
                    k.axis: dofs[:, d] for d, k in zip(range(sl.start, sl.stop), kinds, strict=False) if k.is_rotation
                }
                angles = np.stack([by_axis.get(a, np.zeros(n_frames)) for a in axes], axis=1)
            else:
                angles = _unwrap(matrix_to_euler(_local_rotations(skel, b, dofs), tuple(axes)), axes)
            for i in reversed(range(3)):  # BVH lists the rotation applied first last
                channels.append(_AXES[axes[i]].upper() + "rotation")
                cols.append(np.degrees(angles[:, i]))
        name = skel.names[b]
        if not name or name != " ".join(name.split()) or " " in name or "{" in name or "}" in name:
            raise IkposeError(f"bone {name!r} cannot be written to BVH (a BVH joint name has no spaces or braces)")
        index[b] = len(joints)
        joints.append(BvhJoint(name, index[p] if p >= 0 else -1, rest_offset * scale if p >= 0 else np.zeros(3),
                               tuple(channels)))
        points.append((b, False))
        columns += cols
        if len(skel.children(b)) == 0:
            tip = skel.lengths[b] * skel.directions[b] * scale
            if int(length_dof[b]) >= 0:  # a stretching leaf: its end moves, so it is a joint of its own
                stretch = (skel.lengths[b] + dofs[:, int(length_dof[b])])[:, None] * skel.directions[b] * scale
                joints.append(BvhJoint(f"{name}_tip", index[b], tip, _POSITION))
                columns += [stretch[:, i] for i in range(3)]
                joints.append(BvhJoint(f"{name}_tip_end", len(joints) - 1, np.zeros(3), (), True))
                points += [(b, True), (b, True)]
            else:
                joints.append(BvhJoint(f"{name}_end", index[b], tip, (), True))
                points.append((b, True))
    motion = np.stack(columns, axis=1) if columns else np.zeros((n_frames, 0))
    return Bvh(tuple(joints), float(frame_time), motion), points
