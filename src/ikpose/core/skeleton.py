"""The compiled skeleton: flat arrays for FK, Jacobians and IK (numpy only; no file format).

A file format compiles into it (:mod:`ikpose.formats.asf_skeleton` for Acclaim ASF).

Bones are stored in breadth-first (topological) order, index 0 being the root, so a parent
always comes before its children.

The degrees of freedom form one vector (``Pose.dofs``): the root's rotation dofs (in the
order the root ``order`` lists them) and then every bone's dofs in ASF ``dof`` order, bone
by bone in topological order. Rotations are radians; ``tx ty tz l`` dofs are raw length
units. The root translation is separate (``Pose.root_translation``).

The axis-order / dof-order logic lives in one place, :func:`dof_layout`, which FK, the
Jacobian and AMC reading/writing all use through the arrays it builds.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum
from functools import cached_property

import numpy as np

from ikpose.core.rotations import axis_angle_matrix
from ikpose.errors import SkeletonError


class DofKind(IntEnum):
    """What a dof does. Rotations about / translations along the bone's ``C``-frame axes."""

    RX = 0
    RY = 1
    RZ = 2
    TX = 3
    TY = 4
    TZ = 5
    L = 6  # stretch of the bone's length

    @classmethod
    def from_token(cls, token: str) -> DofKind:
        return cls["L" if token.lower() == "l" else token.upper()]

    @property
    def token(self) -> str:
        return "l" if self is DofKind.L else self.name.lower()

    @property
    def is_rotation(self) -> bool:
        return self <= DofKind.RZ

    @property
    def axis(self) -> int:
        """0, 1, 2 for x, y, z (for ``l`` too: meaningless)."""
        return int(self) % 3


@dataclass
class Pose:
    """Root translation ``(..., 3)`` (raw units) and dof vector ``(..., n_dofs)``.

    Leading dimensions are a batch (frames of a motion, or many IK problems).
    """

    root_translation: np.ndarray
    dofs: np.ndarray

    def copy(self) -> Pose:
        return Pose(np.array(self.root_translation, dtype=float), np.array(self.dofs, dtype=float))

    def __getitem__(self, index) -> Pose:
        """One frame / problem of a batched pose."""
        return Pose(np.asarray(self.root_translation)[index], np.asarray(self.dofs)[index])


@dataclass(frozen=True, eq=False)
class DofLayout:
    """Per-dof tables (length ``n_dofs``) and per-bone index ranges."""

    bone: np.ndarray  # (n_dofs,) int: bone index of each dof
    kind: np.ndarray  # (n_dofs,) int: DofKind of each dof
    start: np.ndarray  # (n_bones + 1,) int: bone i owns dofs start[i]:start[i+1]
    rot_slot_dof: np.ndarray  # (n_bones, 3) int: dof of rotation slot s (slot 0 applied first), -1 unused
    rot_slot_axis: np.ndarray  # (n_bones, 3, 3): unit rest-frame axis C e_k of each slot, 0 unused
    trans_dof: np.ndarray  # (m,) int: translation dofs
    trans_axis: np.ndarray  # (m, 3): their rest-frame axes C e_k
    length_dof: np.ndarray  # (n_bones,) int: the bone's ``l`` dof or -1


def dof_layout(bone_dofs: list[tuple[str, ...]], c_matrices: np.ndarray) -> DofLayout:
    """Build the dof tables from each bone's dof tokens (file order) and its ``C`` matrix.

    The product of a bone's dof rotations is taken in dof order, first listed applied first:
    ``dof rx ry rz`` gives ``M = Rz Ry Rx`` and the local rotation ``C M C^-1``. Each
    rotation ``C R_k(t) C^-1`` is a rotation about the rest-frame axis ``C e_k``, which is
    what ``rot_slot_axis`` stores.
    """
    n = len(bone_dofs)
    bone, kind, start = [], [], [0]
    slot_dof = -np.ones((n, 3), dtype=np.int64)
    slot_axis = np.zeros((n, 3, 3))
    trans_dof, trans_axis = [], []
    length_dof = -np.ones(n, dtype=np.int64)
    for b, tokens in enumerate(bone_dofs):
        slot = 0
        for tok in tokens:
            k = DofKind.from_token(tok)
            d = len(bone)
            bone.append(b)
            kind.append(int(k))
            axis_world = c_matrices[b][:, k.axis]
            if k.is_rotation:
                slot_dof[b, slot] = d
                slot_axis[b, slot] = axis_world
                slot += 1
            elif k is DofKind.L:
                length_dof[b] = d
            else:
                trans_dof.append(d)
                trans_axis.append(axis_world)
        start.append(len(bone))
    return DofLayout(
        bone=np.asarray(bone, dtype=np.int64),
        kind=np.asarray(kind, dtype=np.int64),
        start=np.asarray(start, dtype=np.int64),
        rot_slot_dof=slot_dof,
        rot_slot_axis=slot_axis,
        trans_dof=np.asarray(trans_dof, dtype=np.int64),
        trans_axis=np.asarray(trans_axis, dtype=float).reshape(-1, 3),
        length_dof=length_dof,
    )


@dataclass(frozen=True, eq=False)
class Skeleton:
    """A compiled skeleton. Arrays are read-only; index 0 is the root.

    ``names (n_bones,)``, ``parents (n_bones,)`` (-1 for the root), ``directions (n_bones, 3)``
    (unit, rest world frame), ``lengths (n_bones,)``, ``C``/``C_inv (n_bones, 3, 3)``,
    ``limits (n_dofs, 2)`` (radians for rotations, raw units otherwise; +-inf = free).
    """

    name: str
    path: str
    names: tuple[str, ...]
    parents: np.ndarray
    directions: np.ndarray
    lengths: np.ndarray
    C: np.ndarray
    C_inv: np.ndarray
    dof_tokens: tuple[tuple[str, ...], ...]  # per bone, file order (root: its rotation tokens)
    layout: DofLayout
    limits: np.ndarray
    root_order: tuple[str, ...]  # the root's AMC value order, e.g. ("tx","ty","tz","rx","ry","rz")
    rest: Pose
    file_order: tuple[int, ...]  # bone indices in ASF file order, root first
    metres_per_unit: float  # metres in one raw length unit (see the format's compiler)
    source: object = field(default=None, repr=False)  # the parsed file it was compiled from
    _cache: dict = field(default_factory=dict, repr=False)  # this class's own memo (chains); no one else's

    # -- sizes and names ----------------------------------------------------------------
    @property
    def n_bones(self) -> int:
        return len(self.names)

    @property
    def n_dofs(self) -> int:
        return len(self.layout.bone)

    @cached_property
    def _name_index(self) -> dict[str, int]:
        return {n: i for i, n in enumerate(self.names)}

    @cached_property
    def _dof_name_index(self) -> dict[str, int]:
        return {n: i for i, n in enumerate(self.dof_names())}

    def index(self, name: str) -> int:
        """Bone index by name; :class:`SkeletonError` listing near names if unknown."""
        try:
            return self._name_index[name]
        except (KeyError, TypeError):
            import difflib

            if not isinstance(name, str):
                raise SkeletonError(f"a bone is named by a string, not {type(name).__name__} "
                                    f"{str(name)[:60]!r}") from None
            # near names only among names of a similar length (a 100 MB name is compared with nothing)
            similar = [n for n in self.names if len(n) <= 2 * len(name) + 8 and len(name) <= 2 * len(n) + 8]
            near = difflib.get_close_matches(name, similar, n=3) if len(name) <= 200 else []
            hint = f"; did you mean {', '.join(near)}?" if near else ""
            raise SkeletonError(f"unknown bone {name!r} in skeleton {self.name or self.path!r}{hint}") from None

    def dof_slice(self, bone: int | str) -> slice:
        b = self.index(bone) if isinstance(bone, str) else bone
        return slice(int(self.layout.start[b]), int(self.layout.start[b + 1]))

    def dof_index(self, name: str) -> int | None:
        """Dof index of a ``"bone.rx"``-style name (see :meth:`dof_names`), None if unknown."""
        return self._dof_name_index.get(name)

    @cached_property
    def _root_columns(self) -> tuple[tuple[bool, int], ...]:
        cols, rot = [], 0
        for tok in self.root_order:
            if tok.startswith("t"):
                cols.append((True, "xyz".index(tok[1])))
            else:
                cols.append((False, rot))
                rot += 1
        return tuple(cols)

    def root_columns(self) -> tuple[tuple[bool, int], ...]:
        """For each root ``order`` token (the AMC root line's values, in order):
        ``(True, axis)`` for a translation, ``(False, dof index)`` for a rotation (the root's
        rotation dofs are the first entries of the dof vector, in ``order``)."""
        return self._root_columns

    def dof_names(self) -> list[str]:
        """``"bone.rx"``-style names, in :attr:`Pose.dofs` order."""
        return [f"{self.names[b]}.{DofKind(k).token}" for b, k in zip(self.layout.bone, self.layout.kind, strict=False)]

    @cached_property
    def packed(self) -> tuple[np.ndarray, np.ndarray]:
        """``(ints (n_bones, 8), floats (n_bones, 22))``: the skeleton as the compiled
        kernels read it (columns in :mod:`ikpose.core.packed_columns`, no numba)."""
        from ikpose.core import packed_columns as K

        lay = self.layout
        ints = -np.ones((self.n_bones, K.N_INTS), dtype=np.int64)
        floats = np.zeros((self.n_bones, K.N_FLOATS))
        ints[:, K.I_PARENT] = self.parents
        ints[:, K.I_SLOT:K.I_SLOT + 3] = lay.rot_slot_dof
        ints[:, K.I_LEN] = lay.length_dof
        floats[:, K.F_LENGTH] = self.lengths
        floats[:, K.F_DIR:K.F_DIR + 3] = self.directions
        floats[:, K.F_SLOT_AXES:K.F_SLOT_AXES + 9] = lay.rot_slot_axis.reshape(-1, 9)
        floats[:, K.F_TRANS_AXES:K.F_TRANS_AXES + 9] = np.swapaxes(self.C, 1, 2).reshape(-1, 9)  # columns C e_k
        for d in lay.trans_dof:
            ints[lay.bone[d], K.I_TRANS + int(lay.kind[d]) - int(DofKind.TX)] = d
        ints.setflags(write=False)
        floats.setflags(write=False)
        return ints, floats

    @cached_property
    def all_bones(self) -> np.ndarray:
        """``arange(n_bones)``: every bone, parents first (the order FK evaluates)."""
        out = np.arange(self.n_bones, dtype=np.int64)
        out.setflags(write=False)
        return out

    @cached_property
    def height(self) -> float:
        """Largest extent of the rest pose (bone starts and ends), raw units; the size every
        tolerance, damping and camera distance is relative to. Never zero (the sum of bone
        lengths, or 1, for a degenerate skeleton)."""
        ends = self._rest_ends()
        pts = np.concatenate([ends, self.rest.root_translation[None]])
        h = float(np.max(np.ptp(pts, axis=0)))
        if not h > 0:
            h = float(np.sum(self.lengths)) or 1.0
        return h

    def _rest_ends(self) -> np.ndarray:
        """Bone ends ``(n_bones, 3)`` of the rest pose: every dof but the root's rotation is
        zero there, so each bone only adds its offset, turned by the root's rotation."""
        r0 = np.eye(3)
        for slot in range(3):  # slot 0 is applied first
            d = int(self.layout.rot_slot_dof[0, slot])
            if d >= 0:
                r0 = axis_angle_matrix(self.layout.rot_slot_axis[0, slot], self.rest.dofs[d]) @ r0
        offsets = (self.lengths[:, None] * self.directions) @ r0.T
        ends = np.zeros((self.n_bones, 3))
        ends[0] = self.rest.root_translation
        for b in range(1, self.n_bones):  # parents come first
            ends[b] = ends[self.parents[b]] + offsets[b]
        return ends

    def children(self, bone: int) -> np.ndarray:
        return np.flatnonzero(self.parents == bone)

    # -- chains -------------------------------------------------------------------------
    def chain(self, bone: int | str) -> np.ndarray:
        """Bone indices from ``bone`` up to the root, ``bone`` first."""
        b = self.index(bone) if isinstance(bone, str) else int(bone)
        key = ("chain", b)
        out = self._cache.get(key)
        if out is None:
            path = []
            while b >= 0:
                path.append(b)
                b = int(self.parents[b])
            out = self._cache[key] = np.asarray(path, dtype=np.int64)
            out.setflags(write=False)
        return out

    def chain_dofs(self, bone: int | str, *, length: int | None = None) -> np.ndarray:
        """Dof indices of ``bone`` and its ancestors (``length`` bones, None = to the root).

        ``length`` counts bones with at least one dof, starting at ``bone`` itself, like
        Blender's Auto-IK chain length.
        """
        chain = self.chain(bone)
        start, stop = self.layout.start[chain], self.layout.start[chain + 1]
        if length is not None:
            has = stop > start
            keep = np.cumsum(has) <= length
            start, stop = start[keep], stop[keep]
        if len(start) == 0:
            return np.zeros(0, dtype=np.int64)
        return np.concatenate([np.arange(a, b) for a, b in zip(start, stop, strict=False)]).astype(np.int64)

    # -- poses --------------------------------------------------------------------------
    def zero_pose(self) -> Pose:
        return Pose(np.zeros(3), np.zeros(self.n_dofs))

    def rest_pose(self) -> Pose:
        """Root at the ASF ``position``/``orientation``; all other dofs zero."""
        return self.rest.copy()

    def clamp(self, dofs: np.ndarray) -> np.ndarray:
        """Dofs clipped into the joint limits. ``(..., n_dofs)``."""
        return np.clip(dofs, self.limits[:, 0], self.limits[:, 1])
