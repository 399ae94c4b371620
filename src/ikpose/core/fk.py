"""Forward kinematics and the analytic position Jacobian, vectorised over bones and batches.

Per bone ``i`` with parent ``p``::

    A_i     = A_p  C_i M_i C_i^-1        (world rotation; root: A_0 = M_0)
    start_i = end_p + A_p C_i t_i        (t_i: the bone's tx ty tz dofs, usually none)
    end_i   = start_i + (length_i + l_i) A_i direction_i

``M_i`` is the product of the bone's dof rotations in dof order, first listed applied
first (``dof rx ry rz`` -> ``M = Rz Ry Rx``). The root's start and end are the root
translation.

How it is computed: the skeleton is unrolled into a tree of elementary *links*, each a
4x4 rigid transform: per bone an optional translation-dof link, one rotation link per
rotation dof (``C R_k(t) C^-1`` is a rotation about the rest-frame axis ``C e_k``, last
dof first so the first dof ends up rightmost), and a link for the bone's offset. The world
transform of every link is the product of the links above it: for one pose by pointer
jumping (``ceil(log2(depth))`` batched products), for many poses level by level. The
frame just above a rotation link gives that dof's world axis and pivot, so the Jacobian
costs one more product.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ikpose.core.rotations import skew
from ikpose.core.skeleton import DofKind, Pose, Skeleton

_EYE = np.eye(3)
#: batches at least this big use the level-by-level product (less work per pose)
_LEVEL_BATCH = 16
#: compiled link trees per skeleton, by bone set
_TREES: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


class FKResult(NamedTuple):
    """World-space result of FK.

    ``R_world (..., n_bones, 3, 3)`` world rotation ``A_i`` of each bone,
    ``starts``/``ends (..., n_bones, 3)``, and ``links (..., n_links + 1, 4, 4)`` the world
    transforms of the internal links of :meth:`LinkTree.of(skel) <LinkTree.of>` (used by
    :func:`dof_axes`).
    """

    R_world: np.ndarray
    starts: np.ndarray
    ends: np.ndarray
    links: np.ndarray


@dataclass(frozen=True, eq=False)
class LinkTree:
    """The links of some bones and all their ancestors (all bones for plain FK).

    Build with :meth:`of` (cached per skeleton and bone set). Per pose, :meth:`compose`
    gives the world transform of every link ``(..., n + 1, 4, 4)`` (index ``n`` is an
    identity sentinel); :meth:`ends`, :meth:`starts`, :meth:`rotations` and
    :meth:`axes_pivots` read bones and dofs off it. The IK solvers use a tree of just the
    goal bones' chains, so an iteration composes only the links that matter.
    """

    n: int  # number of links; index n is the identity sentinel
    parent: np.ndarray  # (n,) parent link, n for none
    levels: tuple[tuple[int, int], ...]  # contiguous ranges of equal depth (links sorted by depth)
    jumps: tuple[np.ndarray, ...]  # pointer-jumping parents, one (n+1,) array per step
    template: np.ndarray  # (n+1, 4, 4) constant part of every link
    rot_link: np.ndarray  # (m,) link of each rotation dof
    rot_dof: np.ndarray  # (m,) its dof index
    rot_K: np.ndarray  # (m, 3, 3) skew(u)
    rot_K2: np.ndarray  # (m, 3, 3) skew(u)^2
    root_link: int  # link carrying the root translation
    bone_frame: np.ndarray  # (n_bones,) link whose transform is (A_i, end_i); -1 off the tree
    bone_start: np.ndarray  # (n_bones,) link whose translation is start_i; -1 off the tree
    tdof_link: np.ndarray  # (n_bones,) translation-dof link or -1
    offset_link: np.ndarray  # (n_bones,) offset link or -1 (root, or off the tree)
    dof_frame: np.ndarray  # (n_dofs,) link whose frame gives the dof's axis and pivot; -1 off the tree
    dof_axis_local: np.ndarray  # (n_dofs, 3) axis in that frame
    variable: tuple[int, ...]  # bones on the tree with translation or ``l`` dofs

    @classmethod
    def of(cls, skel: Skeleton, bones=None) -> "LinkTree":
        """Links of ``bones`` (indices) and their ancestors; None: every bone."""
        if bones is None:
            path = tuple(range(skel.n_bones))
        else:
            path = tuple(sorted({int(a) for b in bones for a in skel.chain(int(b))}))
        trees = _TREES.setdefault(skel, {})
        tree = trees.get(path)
        if tree is None:
            tree = trees[path] = _build_links(skel, path)
        return tree

    def compose(self, dofs: np.ndarray, root: np.ndarray, skel: Skeleton) -> np.ndarray:
        """World transforms of all links for ``dofs (..., n_dofs)`` and ``root (..., 3)``."""
        batch = dofs.shape[:-1]
        q = self.template.copy() if not batch else np.array(np.broadcast_to(self.template, batch + self.template.shape))
        theta = dofs[..., self.rot_dof]
        s = np.sin(theta)[..., None, None]
        c = np.cos(theta)[..., None, None]
        q[..., self.rot_link, :3, :3] = _EYE + s * self.rot_K + (1.0 - c) * self.rot_K2
        q[..., self.root_link, :3, 3] = root
        if self.variable:
            _variable_translations(skel, self, q, dofs)
        size = int(np.prod(batch)) if batch else 1
        if size < _LEVEL_BATCH:
            for j in self.jumps:
                q = q[..., j, :, :] @ q
        else:
            par = self.parent
            for lo, hi in self.levels[1:]:
                q[..., lo:hi, :, :] = q[..., par[lo:hi], :, :] @ q[..., lo:hi, :, :]
        return q

    def ends(self, links: np.ndarray, bones) -> np.ndarray:
        """End points ``(..., len(bones), 3)`` of bones on the tree."""
        return links[..., :3, 3][..., self.bone_frame[bones], :]

    def starts(self, links: np.ndarray, bones) -> np.ndarray:
        return links[..., :3, 3][..., self.bone_start[bones], :]

    def axes_pivots(self, links: np.ndarray, dofs) -> tuple[np.ndarray, np.ndarray]:
        """World axis and pivot ``(..., len(dofs), 3)`` of dofs on the tree (see :func:`dof_axes`)."""
        frames = links[..., self.dof_frame[dofs], :, :]
        axes = (frames[..., :3, :3] @ self.dof_axis_local[dofs, :, None])[..., 0]
        return axes, frames[..., :3, 3]


def _build_links(skel: Skeleton, path: tuple[int, ...]) -> LinkTree:
    lay = skel.layout
    parent: list[int] = []
    kind: list[tuple] = []  # ("rot", dof, axis) | ("off", bone) | ("tdof", bone) | ("root",)
    bone_frame = -np.ones(skel.n_bones, dtype=np.int64)
    bone_start = -np.ones(skel.n_bones, dtype=np.int64)
    tdof_link = -np.ones(skel.n_bones, dtype=np.int64)
    offset_link = -np.ones(skel.n_bones, dtype=np.int64)
    dof_frame = -np.ones(skel.n_dofs, dtype=np.int64)
    dof_axis_local = np.zeros((skel.n_dofs, 3))
    variable = []

    def add(p: int, k: tuple) -> int:
        parent.append(p)
        kind.append(k)
        return len(parent) - 1

    for b in path:  # ascending indices: parents come first (breadth-first bone order)
        if b == 0:
            p = add(-1, ("root",))
        else:
            p = int(bone_frame[skel.parents[b]])
        sl = skel.dof_slice(b)
        kinds = lay.kind[sl]
        dof_ids = np.arange(sl.start, sl.stop)
        if b > 0 and np.any((kinds >= DofKind.TX) & (kinds <= DofKind.TZ)):
            frame_above = p
            p = tdof_link[b] = add(p, ("tdof", b))
            for d, k in zip(dof_ids, kinds):
                if DofKind.TX <= k <= DofKind.TZ:
                    dof_frame[d] = frame_above
                    dof_axis_local[d] = skel.C[b][:, k - DofKind.TX]
        start = p
        rot = [(d, k) for d, k in zip(dof_ids, kinds) if k <= DofKind.RZ]
        for d, k in reversed(rot):  # last dof outermost
            dof_frame[d] = p
            dof_axis_local[d] = skel.C[b][:, k]
            p = add(p, ("rot", int(d), skel.C[b][:, k]))
        if b > 0:
            p = offset_link[b] = add(p, ("off", b))
            for d, k in zip(dof_ids, kinds):
                if k == DofKind.L:
                    dof_frame[d] = parent[p]  # the bone's own frame, just above its offset
                    dof_axis_local[d] = skel.directions[b]
        if b > 0 and (tdof_link[b] >= 0 or lay.length_dof[b] >= 0):
            variable.append(b)
        bone_frame[b] = p
        bone_start[b] = start
    n = len(parent)
    depth = np.zeros(n, dtype=np.int64)
    for i in range(n):
        depth[i] = 0 if parent[i] < 0 else depth[parent[i]] + 1
    order = np.argsort(depth, kind="stable")
    new = np.empty(n + 1, dtype=np.int64)
    new[order] = np.arange(n)
    new[n] = -1
    par = np.array([n if parent[i] < 0 else new[parent[i]] for i in order], dtype=np.int64)
    d_sorted = depth[order]
    levels = []
    lo = 0
    for i in range(1, n + 1):
        if i == n or d_sorted[i] != d_sorted[lo]:
            levels.append((lo, i))
            lo = i
    template = np.zeros((n + 1, 4, 4))
    template[:] = np.eye(4)
    rot_link, rot_dof, rot_axis = [], [], []
    for old in range(n):
        k = kind[old]
        i = new[old]
        if k[0] == "rot":
            rot_link.append(i)
            rot_dof.append(k[1])
            rot_axis.append(k[2])
        elif k[0] == "off":
            template[i, :3, 3] = skel.lengths[k[1]] * skel.directions[k[1]]
    jumps = []  # step s composes each link with its ancestor 2^s links up
    j = np.append(par, n)
    reach = 1
    while reach <= int(d_sorted.max(initial=0)):
        jumps.append(j)
        j = j[j]
        reach *= 2
    K = skew(np.asarray(rot_axis, dtype=float).reshape(-1, 3))
    remap = lambda a: new[a]  # noqa: E731  (-1 maps to new[-1] == -1)
    return LinkTree(
        n=n,
        parent=par,
        levels=tuple(levels),
        jumps=tuple(jumps),
        template=template,
        rot_link=np.asarray(rot_link, dtype=np.int64),
        rot_dof=np.asarray(rot_dof, dtype=np.int64),
        rot_K=K,
        rot_K2=K @ K,
        root_link=int(new[0]),
        bone_frame=remap(bone_frame),
        bone_start=remap(bone_start),
        tdof_link=remap(tdof_link),
        offset_link=remap(offset_link),
        dof_frame=remap(dof_frame),
        dof_axis_local=dof_axis_local,
        variable=tuple(variable),
    )


def _check(skel: Skeleton, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
    dofs = np.asarray(pose.dofs, dtype=float)
    root = np.asarray(pose.root_translation, dtype=float)
    if dofs.shape[-1:] != (skel.n_dofs,) or root.shape != dofs.shape[:-1] + (3,):
        raise ValueError(f"pose shapes {root.shape}, {dofs.shape} do not fit a skeleton with {skel.n_dofs} dofs")
    return root, dofs


def forward_kinematics(skel: Skeleton, pose: Pose) -> FKResult:
    """World rotations, bone starts and ends for a pose (any leading batch shape)."""
    root, dofs = _check(skel, pose)
    tree = LinkTree.of(skel)
    q = tree.compose(dofs, root, skel)
    frames = q[..., tree.bone_frame, :, :]
    starts = q[..., :3, 3][..., tree.bone_start, :]
    return FKResult(frames[..., :3, :3], starts, frames[..., :3, 3], q)


def _variable_translations(skel: Skeleton, tree: LinkTree, q: np.ndarray, dofs: np.ndarray) -> None:
    lay = skel.layout
    for b in tree.variable:
        sl = skel.dof_slice(b)
        if tree.tdof_link[b] >= 0:
            t = np.zeros(dofs.shape[:-1] + (3,))
            for d, k in zip(range(sl.start, sl.stop), lay.kind[sl]):
                if DofKind.TX <= k <= DofKind.TZ:
                    t = t + dofs[..., d, None] * skel.C[b][:, k - DofKind.TX]
            q[..., int(tree.tdof_link[b]), :3, 3] = t
        ld = lay.length_dof[b]
        if ld >= 0:
            q[..., int(tree.offset_link[b]), :3, 3] = (skel.lengths[b] + dofs[..., ld, None]) * skel.directions[b]


def dof_axes(skel: Skeleton, fk: FKResult) -> tuple[np.ndarray, np.ndarray]:
    """World axis and pivot of every dof: ``(..., n_dofs, 3)`` each.

    Rotation dof: its rotation axis and the bone's start. Translation dof: the direction it
    moves the bone. ``l`` dof: the bone's world direction. (Pivots matter for rotations only.)
    """
    return LinkTree.of(skel).axes_pivots(fk.links, np.arange(skel.n_dofs))


def rotation_dof_mask(skel: Skeleton) -> np.ndarray:
    """``(n_dofs,)`` bool: which dofs are rotations."""
    return skel.layout.kind <= int(DofKind.RZ)


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product along the last axis, broadcasting (faster than ``np.cross`` on small arrays)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def position_jacobian(
    skel: Skeleton,
    fk: FKResult,
    bone: int,
    dofs: np.ndarray | None = None,
    *,
    point: np.ndarray | None = None,
    axes_pivots: tuple[np.ndarray, np.ndarray] | None = None,
) -> np.ndarray:
    """Analytic Jacobian of a point on ``bone`` (default: its end) w.r.t. ``dofs``.

    Column for a rotation dof: ``a_i x (e - r_i)``; for a translation or ``l`` dof: its
    axis. Dofs that do not move ``bone`` give zero columns. Returns ``(..., 3, k)`` for
    ``k = len(dofs)`` (all dofs when None). The root translation is not a dof: its
    columns are the identity.
    """
    if dofs is None:
        dofs = np.arange(skel.n_dofs)
    dofs = np.asarray(dofs, dtype=np.int64)
    axes, pivots = axes_pivots if axes_pivots is not None else dof_axes(skel, fk)
    e = fk.ends[..., bone, :] if point is None else np.asarray(point, dtype=float)
    a = axes[..., dofs, :]
    rot = rotation_dof_mask(skel)[dofs]
    cols = cross(a, e[..., None, :] - pivots[..., dofs, :])
    if not np.all(rot):
        cols = np.where(rot[:, None], cols, a)
    moves = np.isin(skel.layout.bone[dofs], skel.chain(bone))
    if not np.all(moves):
        cols = cols * moves[:, None]
    return np.swapaxes(cols, -1, -2)
