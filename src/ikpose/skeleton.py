"""Compile an :class:`~ikpose.asf.AsfSkeleton` into flat arrays for FK, Jacobians and IK.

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

import math
from dataclasses import dataclass, field
from enum import IntEnum

import numpy as np

from .errors import IkposeError
from .asf import ROOT_NAME, AsfError, AsfSkeleton, load_asf
from .rotations import axis_values_matrix, matrix_to_euler

INCH_IN_METRES = 0.0254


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
    def from_token(cls, token: str) -> "DofKind":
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


class SkeletonError(IkposeError):
    """Bad use of a skeleton: unknown bone name, wrong array shapes."""


@dataclass
class Pose:
    """Root translation ``(..., 3)`` (raw units) and dof vector ``(..., n_dofs)``.

    Leading dimensions are a batch (frames of a motion, or many IK problems).
    """

    root_translation: np.ndarray
    dofs: np.ndarray

    def copy(self) -> "Pose":
        return Pose(np.array(self.root_translation, dtype=float), np.array(self.dofs, dtype=float))

    @property
    def batch_shape(self) -> tuple[int, ...]:
        return np.shape(self.dofs)[:-1]

    def __getitem__(self, index) -> "Pose":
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
    asf: AsfSkeleton
    _cache: dict = field(default_factory=dict, repr=False)

    # -- sizes and names ----------------------------------------------------------------
    @property
    def n_bones(self) -> int:
        return len(self.names)

    @property
    def n_dofs(self) -> int:
        return len(self.layout.bone)

    def index(self, name: str) -> int:
        """Bone index by name; :class:`SkeletonError` listing near names if unknown."""
        idx = self._cache.get("index")
        if idx is None:
            idx = self._cache["index"] = {n: i for i, n in enumerate(self.names)}
        try:
            return idx[name]
        except KeyError:
            import difflib

            near = difflib.get_close_matches(name, self.names, n=3)
            hint = f"; did you mean {', '.join(near)}?" if near else ""
            raise SkeletonError(f"unknown bone {name!r} in skeleton {self.name or self.path!r}{hint}") from None

    def dof_slice(self, bone: int | str) -> slice:
        b = self.index(bone) if isinstance(bone, str) else bone
        return slice(int(self.layout.start[b]), int(self.layout.start[b + 1]))

    def root_columns(self) -> list[tuple[bool, int]]:
        """For each root ``order`` token (the AMC root line's values, in order):
        ``(True, axis)`` for a translation, ``(False, dof index)`` for a rotation (the root's
        rotation dofs are the first entries of the dof vector, in ``order``)."""
        cols = self._cache.get("root_columns")
        if cols is None:
            cols, rot = [], 0
            for tok in self.root_order:
                if tok.startswith("t"):
                    cols.append((True, "xyz".index(tok[1])))
                else:
                    cols.append((False, rot))
                    rot += 1
            self._cache["root_columns"] = cols
        return cols

    def dof_names(self) -> list[str]:
        return [f"{self.names[b]}.{DofKind(k).token}" for b, k in zip(self.layout.bone, self.layout.kind)]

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
        return np.concatenate([np.arange(a, b) for a, b in zip(start, stop)]).astype(np.int64)

    # -- units --------------------------------------------------------------------------
    @property
    def metres_per_unit(self) -> float:
        """CMU's rule: raw values are inches times the ``:units length`` value."""
        return INCH_IN_METRES / self.asf.units.length

    def zero_pose(self) -> Pose:
        return Pose(np.zeros(3), np.zeros(self.n_dofs))

    def rest_pose(self) -> Pose:
        """Root at the ASF ``position``/``orientation``; all other dofs zero."""
        return self.rest.copy()

    def clamp(self, dofs: np.ndarray) -> np.ndarray:
        """Dofs clipped into the joint limits. ``(..., n_dofs)``."""
        return np.clip(dofs, self.limits[:, 0], self.limits[:, 1])


def compile_skeleton(asf: AsfSkeleton) -> Skeleton:
    """Flatten a parsed ASF into a :class:`Skeleton` (bones unreachable from the root dropped)."""
    deg = asf.units.degrees
    to_rad = math.radians if deg else float
    by_name = {b.name: b for b in asf.bones}
    # breadth-first from the root, siblings in hierarchy order
    names = [ROOT_NAME]
    parents = [-1]
    head = 0
    while head < len(names):
        for child in asf.children.get(names[head], ()):
            names.append(child)
            parents.append(head)
        head += 1
    n = len(names)
    directions = np.zeros((n, 3))
    lengths = np.zeros(n)
    C = np.zeros((n, 3, 3))
    C[0] = np.eye(3)
    root_rot_tokens = tuple(t for t in asf.root.order if t.startswith("r"))
    dof_tokens: list[tuple[str, ...]] = [root_rot_tokens]
    limits: list[tuple[float, float]] = [(-math.inf, math.inf)] * len(root_rot_tokens)
    for i in range(1, n):
        b = by_name[names[i]]
        directions[i] = b.direction
        lengths[i] = b.length
        C[i] = axis_values_matrix([to_rad(a) for a in b.axis], b.axis_order)
        dof_tokens.append(b.dofs)
        for tok, (lo_, hi_) in zip(b.dofs, b.limits):
            if tok.startswith("r"):
                limits.append((to_rad(lo_) if math.isfinite(lo_) else lo_, to_rad(hi_) if math.isfinite(hi_) else hi_))
            else:
                limits.append((lo_, hi_))
    layout = dof_layout(dof_tokens, C)
    C_inv = np.transpose(C, (0, 2, 1)).copy()
    rest_dofs = np.zeros(len(layout.bone))
    orientation = np.array([to_rad(a) for a in asf.root.orientation])
    if np.any(orientation != 0.0):
        r0 = axis_values_matrix(orientation, asf.root.axis)
        if len(root_rot_tokens) == 3:
            rest_dofs[:3] = matrix_to_euler(r0, "".join(t[1] for t in root_rot_tokens))
        else:
            raise AsfError(asf.path, None, "root orientation needs three root rotation dofs in 'order'")
    rest = Pose(np.array(asf.root.position, dtype=float), rest_dofs)
    index = {nm: i for i, nm in enumerate(names)}
    file_order = (0,) + tuple(index[b.name] for b in asf.bones if b.name in index)
    arrays = [np.asarray(parents, dtype=np.int64), directions, lengths, C, C_inv, np.asarray(limits, dtype=float).reshape(-1, 2)]
    for a in arrays:
        a.setflags(write=False)
    parents_a, directions, lengths, C, C_inv, limits_a = arrays
    return Skeleton(
        name=asf.name,
        path=asf.path,
        names=tuple(names),
        parents=parents_a,
        directions=directions,
        lengths=lengths,
        C=C,
        C_inv=C_inv,
        dof_tokens=tuple(dof_tokens),
        layout=layout,
        limits=limits_a,
        root_order=asf.root.order,
        rest=rest,
        file_order=file_order,
        asf=asf,
    )


def load_skeleton(path) -> Skeleton:
    """Parse and compile an ASF file. Raises :class:`~ikpose.asf.AsfError`."""
    return compile_skeleton(load_asf(path))
