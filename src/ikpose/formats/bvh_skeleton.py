"""Compile a BVH (:class:`~ikpose.formats.bvh.Bvh`) into the core
:class:`~ikpose.core.skeleton.Skeleton`, and its frames into poses, so a BVH opens everywhere
an ASF/AMC pair does, with forward kinematics equal to the BVH's own
(:func:`~ikpose.formats.bvh_fk.bvh_fk`, position channels replacing OFFSETs).

* Each joint is a bone named after it, starting at the joint and carrying its rotation: its
  dofs are the rotation channels in the order they are applied (the file lists them the other
  way round: ``Zrotation Xrotation Yrotation`` is ``R = Rz Rx Ry``, dofs ``ry rx rz``), axis
  frame ``C`` the identity, limits unlimited. Position channels of a non-root joint are
  ``tx ty tz`` dofs (the channel minus the OFFSET component it replaces).
* A joint whose children (End Sites included) all sit at the same offset is a bone from the
  joint to that point. Otherwise (the hips, the chest) it is a zero-length bone, and each
  child with a non-zero offset hangs from a dof-less *connector* bone of that offset, named
  ``<joint>><child>`` (an End Site: ``<joint>_end``). The root is always zero-length.
* The root's position channels are the root translation (a root without them stays at its
  OFFSET); its rotation channels are the root's rotation dofs. The rest pose has every
  channel zero.
* Units: BVH files do not state theirs. ``metres_per_unit`` is a guess from the rest pose's
  height: the one of metres, centimetres, millimetres and inches that makes it nearest 1.7 m.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ikpose.core.skeleton import Pose, Skeleton, dof_layout
from ikpose.errors import BvhError
from ikpose.formats.amc import Motion
from ikpose.formats.bvh import Bvh
from ikpose.formats.bvh_fk import bvh_rest_positions
from ikpose.formats.bvh_parse import read_bvh

_UNITS = (1.0, 0.01, 0.001, 0.0254)  # metres, centimetres, millimetres, inches


@dataclass(frozen=True, eq=False)
class BvhSource:
    """What a BVH skeleton was compiled from: the parsed file and, for each BVH joint (End
    Sites included, file order), the bone it is and whether it sits at that bone's end."""

    bvh: Bvh
    joint_bone: tuple[int, ...]
    joint_at_end: tuple[bool, ...]
    path: str = ""
    warnings: tuple[str, ...] = ()


@dataclass(frozen=True, eq=False)
class BvhMotion(Motion):
    """The frames of a BVH as poses of its skeleton; ``frame_time`` seconds per frame.
    Frames are numbered from 1, as Blender's timeline shows them."""

    frame_time: float = 0.0


def _guess_metres_per_unit(height: float) -> float:
    if not height > 0:
        return 1.0
    return min(_UNITS, key=lambda u: abs(math.log(height * u / 1.7)))


def compile_bvh(bvh: Bvh, *, path: str = "<bvh>") -> Skeleton:
    """The :class:`Skeleton` of a parsed BVH (see the module docstring)."""
    roots = [i for i, j in enumerate(bvh.joints) if j.parent < 0]
    if len(roots) != 1:
        raise BvhError(path, None, f"a skeleton needs exactly one ROOT, this file has {len(roots)}")
    if bvh.joints[0].is_end_site:
        raise BvhError(path, None, "the root is an End Site")
    kids: list[list[int]] = [[] for _ in bvh.joints]
    for i, j in enumerate(bvh.joints):
        if j.parent >= 0:
            kids[j.parent].append(i)
    # nodes in creation order (parents first): name, parent node, vector (raw), dof tokens
    names: list[str] = []
    parent: list[int] = []
    vector: list[np.ndarray] = []
    tokens: list[tuple[str, ...]] = []
    joint_node = [-1] * bvh.n_joints  # the node each joint's position is the start (or end) of
    joint_end = [False] * bvh.n_joints
    taken: set[str] = set()

    def new(name: str, par: int, vec, toks) -> int:
        base, k = name, 2
        while name in taken:
            name, k = f"{base}~{k}", k + 1
        taken.add(name)
        names.append(name)
        parent.append(par)
        vector.append(np.asarray(vec, dtype=float))
        tokens.append(tuple(toks))
        return len(names) - 1

    child_parent: dict[int, int] = {}  # BVH child joint -> node it hangs from
    for i, j in enumerate(bvh.joints):  # file order is a pre-order: parents come first
        if j.is_end_site:
            continue
        offs = [bvh.joints[c].offset for c in kids[i]]
        spans = i != roots[0] and bool(offs) and all(np.array_equal(o, offs[0]) for o in offs)
        toks = ["r" + ch[0].lower() for ch in j.channels if ch.endswith("rotation")]
        pos = [("t" + ch[0].lower()) for ch in j.channels if ch.endswith("position")]
        dofs = tuple(toks[::-1]) if j.parent < 0 else tuple(pos) + tuple(toks[::-1])
        par = -1 if j.parent < 0 else child_parent[i]
        node = new(j.name, par, offs[0] if spans else np.zeros(3), dofs)
        joint_node[i] = node
        for c in kids[i]:
            cj = bvh.joints[c]
            if spans or not np.any(cj.offset):
                if cj.is_end_site:
                    joint_node[c], joint_end[c] = node, True
                child_parent[c] = node
            else:
                conn = new(f"{j.name}_end" if cj.is_end_site else f"{j.name}>{cj.name}", node, cj.offset, ())
                if cj.is_end_site:
                    joint_node[c], joint_end[c] = conn, True
                child_parent[c] = conn
    n = len(names)
    # breadth-first order, as the core expects
    node_kids: list[list[int]] = [[] for _ in range(n)]
    for k in range(1, n):
        node_kids[parent[k]].append(k)
    order, head = [0], 0
    while head < len(order):
        order.extend(node_kids[order[head]])
        head += 1
    new_index = np.empty(n, dtype=np.int64)
    new_index[order] = np.arange(n)
    vec = np.array([vector[k] for k in order]).reshape(n, 3)
    lengths = np.linalg.norm(vec, axis=1)
    directions = np.divide(vec, lengths[:, None], out=np.zeros_like(vec), where=lengths[:, None] > 0)
    parents = np.array([-1] + [int(new_index[parent[k]]) for k in order[1:]], dtype=np.int64)
    dof_tokens = tuple(tokens[k] for k in order)
    C = np.tile(np.eye(3), (n, 1, 1))
    layout = dof_layout(list(dof_tokens), C)
    limits = np.tile([-math.inf, math.inf], (len(layout.bone), 1))
    root = bvh.joints[roots[0]]
    root_order = ("tx", "ty", "tz") + dof_tokens[0]
    rest = Pose(np.array(root.offset, dtype=float), np.zeros(len(layout.bone)))
    height = float(np.max(np.ptp(bvh_rest_positions(bvh), axis=0))) if bvh.n_joints else 0.0
    arrays = [parents, directions, lengths, C, C.copy(), limits]
    for a in arrays:
        a.setflags(write=False)
    source = BvhSource(bvh, tuple(int(new_index[k]) for k in joint_node), tuple(joint_end), path=str(path))
    return Skeleton(
        name=root.name, path=str(path), names=tuple(names[k] for k in order), parents=arrays[0],
        directions=arrays[1], lengths=arrays[2], C=arrays[3], C_inv=arrays[4], dof_tokens=dof_tokens,
        layout=layout, limits=arrays[5], root_order=root_order, rest=rest,
        file_order=tuple(int(new_index[k]) for k in range(n)), metres_per_unit=_guess_metres_per_unit(height),
        source=source,
    )


def bvh_poses(skel: Skeleton, bvh: Bvh) -> Pose:
    """Every frame of ``bvh`` as a batched :class:`Pose` of ``skel`` (compiled from a BVH with
    the same joints and channels). Raises :class:`BvhError` when the hierarchies differ."""
    src = skel.source
    if not isinstance(src, BvhSource):
        raise BvhError(getattr(bvh, "path", "<bvh>"), None,
                       f"a BVH motion needs a skeleton read from BVH; {skel.path!r} is not one "
                       "(open the BVH as the skeleton)")
    ref = src.bvh
    if ref.names != bvh.names or [j.channels for j in ref.joints] != [j.channels for j in bvh.joints]:
        raise BvhError(src.path, None, "the BVH motion's joints or channels differ from the skeleton's")
    data = bvh.motion
    n_frames = bvh.n_frames
    root_t = np.tile(np.asarray(skel.rest.root_translation, dtype=float), (n_frames, 1))
    dofs = np.zeros((n_frames, skel.n_dofs))
    for i, j in enumerate(bvh.joints):
        if j.is_end_site or not j.channels:
            continue
        b = src.joint_bone[i]
        sl = skel.dof_slice(b)
        slot = {tok: d for d, tok in zip(range(sl.start, sl.stop), skel.dof_tokens[b], strict=False)}
        c0 = bvh.channel_start[i]
        for k, ch in enumerate(j.channels):
            col = data[:, c0 + k]
            letter = ch[0].lower()
            axis = "xyz".index(letter)
            if ch.endswith("rotation"):
                dofs[:, slot["r" + letter]] = np.radians(col)
            elif b == 0:
                root_t[:, axis] = col
            else:
                dofs[:, slot["t" + letter]] = col - j.offset[axis]
    return Pose(root_t, dofs)


def load_bvh_skeleton(path) -> Skeleton:
    """Parse and compile a BVH file's hierarchy. Raises :class:`~ikpose.errors.BvhError`."""
    return compile_bvh(read_bvh(path), path=str(path))


def load_bvh_motion(path, skel: Skeleton) -> BvhMotion:
    """Every frame of a BVH file as poses of ``skel`` (frames numbered from 1)."""
    return _motion(read_bvh(path), skel, str(path))


def own_motion(skel: Skeleton) -> BvhMotion | None:
    """The frames of the BVH ``skel`` was read from (None for other skeletons)."""
    src = skel.source
    return _motion(src.bvh, skel, src.path) if isinstance(src, BvhSource) else None


def _motion(bvh: Bvh, skel: Skeleton, path: str) -> BvhMotion:
    poses = bvh_poses(skel, bvh)
    return BvhMotion(path, np.arange(1, bvh.n_frames + 1), poses, True, frame_time=bvh.frame_time)
