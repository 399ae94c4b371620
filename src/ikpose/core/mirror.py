"""Mirror a pose left <-> right, for any skeleton (numpy only).

:func:`mirror_map` finds, once per skeleton, each bone's mirror and the symmetry plane:

* **pairs** by name first (:mod:`ikpose.core.mirror_names`: ``lhand``/``rhand``,
  ``LeftArm``/``RightArm``, ``hand_L``/``hand_R``..., the rule that pairs the most bones of the
  file), each kept only if the two are mirror-placed in the rest pose; then by geometry
  (:mod:`ikpose.core.mirror_geometry`) for the bones the names leave: two bones whose rest
  offsets mirror and whose parents are paired or the same. Unpaired bones (spine, head) are
  their own mirror. The root always is.
* **the plane** through the root, its normal from the pairs' rest positions (left minus right,
  averaged; exact where the file's rest directions mirror exactly), in the root's own frame.

:func:`mirror_pose`: every joint's local rotation ``C_b M(dofs_b) C_b^-1`` is reflected through
the plane (``S L S``, ``S`` the reflection) and given to its partner ``p``, expressed in ``p``'s
axis frame and decomposed into ``p``'s own dofs and order (three rotation dofs: the exact Euler
angles; fewer: the best fit; ``tx ty tz`` as a mirrored vector, ``l`` copied). Where the
partner's axes are the mirror of the bone's (CMU files) this is a sign flip per dof, which is
what is done there (:attr:`MirrorMap.fast`). A bone whose parent is not its partner's
partner's parent takes the reflected rotation relative to its mirrored parent instead. The
root keeps its translation and rotation, so the character mirrors in place. Dofs are clamped
into their limits only where the exact mirror is outside them, and the result says which.

:func:`mirror_point` reflects a world point through the character's current sagittal plane
(the rest plane carried by the root), for a symmetric drag.
"""

from __future__ import annotations

import threading
import weakref
from dataclasses import dataclass

import numpy as np

from ikpose.core import mirror_geometry as G
from ikpose.core.mirror_dofs import dof_maps, general_dofs, limit_groups, within_limits
from ikpose.core.mirror_names import pair_by_name
from ikpose.core.rotations import axis_angle_matrix
from ikpose.core.skeleton import Pose, Skeleton
from ikpose.errors import MirrorError, SkeletonError


@dataclass(frozen=True, eq=False)
class MirrorMap:
    """Each bone's mirror, the symmetry plane and the per-dof mapping of one skeleton.

    ``partner (n_bones,)`` each bone's mirror (itself when unpaired); ``sides`` per bone
    ``"left"``, ``"right"`` or ``""``; ``rule`` the name rule that paired bones (``""``: none);
    ``by_geometry (n_bones,)`` bool, paired by the rest pose rather than by name; ``normal (3,)``
    the plane's unit normal in the root's frame, toward the character's left (without names,
    the +x side: the CMU convention); ``reflection (3, 3)``; ``consistent (n_bones,)`` bool,
    the bone's parent is the mirror of its partner's parent; ``fast (n_bones,)`` bool, the
    bone's dofs are ``dof_sign * dofs[dof_source]`` exactly; ``dof_source``, ``dof_sign
    (n_dofs,)`` the partner's dof nearest each dof (the exact map where ``fast``), -1 / 0 for
    none.
    """

    names: tuple[str, ...]
    partner: np.ndarray
    sides: tuple[str, ...]
    rule: str
    by_geometry: np.ndarray
    normal: np.ndarray
    reflection: np.ndarray
    consistent: np.ndarray
    fast: np.ndarray
    dof_source: np.ndarray
    dof_sign: np.ndarray
    root_slot_axes: np.ndarray  # (3, 3): the root's rotation axes, slot 0 applied first (0 rows unused)
    root_slot_dofs: np.ndarray  # (3,) their dofs, -1 unused
    limit_groups: tuple  # the sign-flipped dofs with limits (mirror_dofs.limit_groups)

    @property
    def pairs(self) -> list[tuple[int, int]]:
        """``(left, right)`` bone indices of every pair."""
        out = []
        for b, p in enumerate(self.partner):
            if p > b:
                out.append((b, int(p)) if self.sides[b] != "right" else (int(p), b))
        return out

    @property
    def all_fast(self) -> bool:
        """Every dof mirrors by a sign flip (mirror-symmetric axes everywhere)."""
        return bool(np.all(self.fast))


@dataclass
class MirroredPose(Pose):
    """A :class:`Pose` made by :func:`mirror_pose`, with ``clamped (..., n_dofs)`` bool: the
    dofs whose exact mirror was outside their limits (and were clamped, unless asked not to),
    and ``fit_error (..., n_bones)``: radians between each bone's reflected local rotation
    and what its dofs can give (0 where they give it exactly)."""

    clamped: np.ndarray | None = None
    fit_error: np.ndarray | None = None


_CACHE: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
_LOCK = threading.Lock()


def mirror_map(skel: Skeleton) -> MirrorMap:
    """The :class:`MirrorMap` of ``skel`` (built once per skeleton). :class:`MirrorError` when
    no two bones pair, by name or by the rest pose."""
    with _LOCK:
        found = _CACHE.get(skel)
    if found is None:
        found = build_mirror_map(skel)
        with _LOCK:
            _CACHE[skel] = found
    return found


def build_mirror_map(skel: Skeleton) -> MirrorMap:
    """Build ``skel``'s :class:`MirrorMap` afresh (what :func:`mirror_map` caches)."""
    lay = skel.layout
    dofless = lay.start[1:] == lay.start[:-1]
    rest = G.rest_geometry(np.asarray(skel.parents, dtype=np.int64), skel.directions, skel.lengths, dofless)
    naming = pair_by_name(skel.names)
    partner = np.array(naming.partner, dtype=np.int64)
    if partner[0] != 0:  # the root is its own mirror
        partner[partner[0]] = partner[0]
        partner[0] = 0
    normal = None
    if G.count_pairs(partner):
        normal, partner = G.named_plane(rest, partner, naming.side)
    named = partner != np.arange(skel.n_bones)
    if normal is None:
        normal, partner = G.search_plane(rest)
        named[:] = False
        if abs(normal[0]) > 1e-9:  # without names the left is +x (the CMU convention)
            normal = normal * np.sign(normal[0])
    else:
        partner = G.pair_by_geometry(rest, G.reflection(normal), partner)
    if G.count_pairs(partner) == 0:
        raise MirrorError(f"skeleton {skel.name or skel.path!r} has nothing to mirror: no bone names pair up "
                          "(lhand/rhand, LeftHand/RightHand, hand_L/hand_R...) and no two bones mirror each "
                          "other in the rest pose")
    by_geometry = (partner != np.arange(skel.n_bones)) & ~named
    sides = [s if named[b] else "" for b, s in enumerate(naming.side)]
    for left, right in G.oriented_pairs(np.where(by_geometry, partner, np.arange(skel.n_bones)), rest, normal):
        sides[left], sides[right] = "left", "right"
    m = G.reflection(normal)
    consistent = partner[rest.parents] == rest.parents[partner]
    consistent[0] = True
    source, sign, fast = dof_maps(skel, partner, m, consistent)
    return MirrorMap(
        names=skel.names, partner=_frozen(partner), sides=tuple(sides), rule=naming.rule if named.any() else "",
        by_geometry=_frozen(by_geometry), normal=_frozen(normal), reflection=_frozen(m),
        consistent=_frozen(consistent), fast=_frozen(fast), dof_source=_frozen(source), dof_sign=_frozen(sign),
        root_slot_axes=_frozen(lay.rot_slot_axis[0]), root_slot_dofs=_frozen(lay.rot_slot_dof[0]),
        limit_groups=limit_groups(skel, [p for p in range(1, skel.n_bones) if fast[p]]))


def _frozen(a) -> np.ndarray:
    a = np.array(a)
    a.setflags(write=False)
    return a


def mirror_bone(mmap: MirrorMap, bone: int | str) -> int | str:
    """A bone's mirror: a name for a name, an index for an index. :class:`SkeletonError` for a
    bone the skeleton does not have."""
    if isinstance(bone, str):
        try:
            return mmap.names[int(mmap.partner[mmap.names.index(bone)])]
        except ValueError:
            raise SkeletonError(f"unknown bone {bone!r}") from None
    b = int(bone)
    if not 0 <= b < len(mmap.names):
        raise SkeletonError(f"bone index {b} out of range 0..{len(mmap.names) - 1}")
    return int(mmap.partner[b])


def _root_rotation(mmap: MirrorMap, dofs: np.ndarray) -> np.ndarray:
    """The root's world rotation ``(..., 3, 3)`` for dofs ``(..., n_dofs)``."""
    r = np.broadcast_to(np.eye(3), dofs.shape[:-1] + (3, 3)).copy()
    for axis, d in zip(mmap.root_slot_axes, mmap.root_slot_dofs, strict=False):
        if d >= 0:
            r = axis_angle_matrix(axis, dofs[..., d]) @ r
    return r


def sagittal_plane(mmap: MirrorMap, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
    """The character's current symmetry plane in world space: a point on it (the root) and its
    unit normal toward the character's left, each ``(..., 3)``."""
    r = _root_rotation(mmap, np.asarray(pose.dofs, dtype=float))
    return np.array(pose.root_translation, dtype=float), r @ mmap.normal


def mirror_point(mmap: MirrorMap, pose: Pose, point) -> np.ndarray:
    """``point (..., 3)`` (world) reflected through the character's current sagittal plane
    (leading shapes of the point and the pose broadcast)."""
    origin, n = sagittal_plane(mmap, pose)
    p = np.asarray(point, dtype=float)
    return p - 2.0 * np.sum((p - origin) * n, axis=-1, keepdims=True) * n


def mirror_rotation(mmap: MirrorMap, pose: Pose, rotation) -> np.ndarray:
    """The world rotation ``(..., 3, 3)`` a bone's partner has in the mirrored pose when the
    bone has world rotation ``rotation (..., 3, 3)`` (``S_now R S``: the current plane's
    reflection after, the rest plane's before); for mirroring an orientation target. The
    leading shapes of ``rotation`` and the pose broadcast."""
    r0 = _root_rotation(mmap, np.asarray(pose.dofs, dtype=float))
    s_now = r0 @ mmap.reflection @ np.swapaxes(r0, -1, -2)
    return s_now @ np.asarray(rotation, dtype=float) @ mmap.reflection


def mirror_pose(skel: Skeleton, pose: Pose, *, clamp: bool = True, fast: bool = True) -> MirroredPose:
    """The pose mirrored left <-> right in place (see the module docstring); any leading batch
    shape (a motion's frames). ``clamp=False`` keeps the exact mirror where it leaves the
    limits (``clamped`` still says where); ``fast=False`` takes the general decomposition
    even where a sign flip would do (the two agree). :class:`MirrorError` for a skeleton with
    nothing to mirror, :class:`SkeletonError` for a pose that does not fit it."""
    mmap = mirror_map(skel)
    dofs = np.asarray(pose.dofs, dtype=float)
    root = np.asarray(pose.root_translation, dtype=float)
    if dofs.shape[-1:] != (skel.n_dofs,) or root.shape != dofs.shape[:-1] + (3,):
        raise SkeletonError(f"pose shapes {root.shape}, {dofs.shape} do not fit skeleton "
                            f"{skel.name or skel.path!r} with {skel.n_dofs} dofs")
    if not (np.all(np.isfinite(dofs)) and np.all(np.isfinite(root))):
        raise SkeletonError("cannot mirror a pose with NaN or infinite values")
    out = np.zeros_like(dofs)
    quick = mmap.fast & (fast | (np.arange(skel.n_bones) == 0))
    lay = skel.layout
    by_sign = quick[lay.bone] & (mmap.dof_source >= 0)
    out[..., by_sign] = mmap.dof_sign[by_sign] * dofs[..., mmap.dof_source[by_sign]]
    if fast:
        within_limits(skel, mmap.limit_groups, out)
    fit_error = np.zeros(dofs.shape[:-1] + (skel.n_bones,))
    slow = [p for p in range(1, skel.n_bones) if not quick[p]]
    if slow:
        general_dofs(skel, mmap, dofs, slow, out, fit_error)
    lower, upper = skel.limits[:, 0], skel.limits[:, 1]
    clamped = (out < lower - 1e-9) | (out > upper + 1e-9)
    if clamp:
        out = np.clip(out, lower, upper)
    return MirroredPose(root.copy(), out, clamped, fit_error)
