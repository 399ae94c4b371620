"""BVH (Biovision Hierarchy): the data, and writing it.

numpy + standard library only, and deliberately independent of every other
``ikpose`` module (it has its own rotation helpers), so that it can serve as an
independent reference when checking the ASF/AMC forward kinematics.

Public API
----------
``bvh_parse.parse_bvh(text, *, path="<string>") -> Bvh``, ``bvh_parse.read_bvh(path) -> Bvh``
``format_bvh(bvh) -> str``, ``write_bvh(bvh, path) -> None`` (atomic: temp file + ``os.replace``)
``bvh_fk.bvh_fk(bvh, frames=None, *, position_mode="replace", return_rotations=False)``
``bvh_fk.bvh_rest_positions(bvh) -> (n_joints, 3)``, ``bvh_fk.euler_matrix(axes, angles_deg)``
``Bvh``, ``BvhJoint`` (frozen dataclasses), :class:`~ikpose.errors.BvhError`, ``MAX_BVH_BYTES``.

Conventions
-----------
* Joints are kept in file order (a depth-first pre-order), parents before
  children.  ``End Site`` blocks become joints with ``is_end_site=True``, no
  channels, named ``<parent>_end`` (``<parent>_end2``, ... if a joint has
  several).
* A joint's local transform is ``T · R``: translate by the joint's translation,
  then rotate by its rotation channels.  ``R`` is the product of the rotation
  channels **in the order listed**: ``Zrotation Xrotation Yrotation`` means
  ``R = Rz · Rx · Ry`` acting on column vectors, so the last listed rotation is
  applied first to the child's vectors.  Angles are in degrees.  Where position
  channels appear among the rotation channels does not matter.
* Translation: a joint without position channels is translated by its OFFSET.
  For position channels, ``position_mode="replace"`` (the default) lets each
  ``X/Y/Zposition`` channel REPLACE the corresponding OFFSET component; this is
  what MotionBuilder and Blender do.  MotionBuilder exports (like the shared
  ``imusim_16_15.bvh``) write the root's first-frame position as its OFFSET and
  also give absolute positions in the channels, so adding them would count the
  position twice.  cgspeed/CMU conversions write root OFFSET ``0 0 0``, where
  both modes agree.  ``position_mode="add"`` (OFFSET + channels) is available
  for files that use the channels as a displacement from the OFFSET.

The format is split in three modules: this one (the data, writing), :mod:`.bvh_parse`
(reading) and :mod:`.bvh_fk` (its own forward kinematics).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field

import numpy as np

from ikpose.formats.textio import atomic_write_text

#: Files (or strings) larger than this are refused with a BvhError.
MAX_BVH_BYTES = 256 * 1024 * 1024

#: The six channel names BVH knows, in their canonical spelling.
CHANNEL_NAMES = (
    "Xposition",
    "Yposition",
    "Zposition",
    "Xrotation",
    "Yrotation",
    "Zrotation",
)
_CHANNEL_CANON = {c.lower(): c for c in CHANNEL_NAMES}
_AXIS_INDEX = {"X": 0, "Y": 1, "Z": 2}


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=np.float64, copy=True)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class BvhJoint:
    """One joint (or End Site) of a BVH hierarchy."""

    name: str
    parent: int  # index into Bvh.joints, -1 for a root
    offset: np.ndarray  # (3,) float64, read-only
    channels: tuple[str, ...] = ()
    is_end_site: bool = False

    def __post_init__(self):
        off = np.asarray(self.offset, dtype=np.float64)
        if off.shape != (3,):
            raise ValueError(f"joint {self.name!r}: offset must have shape (3,), got {off.shape}")
        object.__setattr__(self, "offset", _readonly(off))
        chans = []
        for c in self.channels:
            canon = _CHANNEL_CANON.get(str(c).lower())
            if canon is None:
                raise ValueError(f"joint {self.name!r}: unknown channel {c!r}")
            chans.append(canon)
        if len(set(chans)) != len(chans):
            raise ValueError(f"joint {self.name!r}: repeated channel in {chans}")
        if self.is_end_site and chans:
            raise ValueError(f"end site {self.name!r} cannot have channels")
        object.__setattr__(self, "channels", tuple(chans))
        object.__setattr__(self, "parent", int(self.parent))
        object.__setattr__(self, "is_end_site", bool(self.is_end_site))

    def __eq__(self, other):
        if not isinstance(other, BvhJoint):
            return NotImplemented
        return (
            self.name == other.name
            and self.parent == other.parent
            and self.channels == other.channels
            and self.is_end_site == other.is_end_site
            and np.array_equal(self.offset, other.offset)
        )

    __hash__ = None  # type: ignore[assignment]


@dataclass(frozen=True, eq=False)
class Bvh:
    """A parsed BVH file: hierarchy plus motion.

    ``motion`` has shape ``(n_frames, n_channels)``; its columns are the joints'
    channels concatenated in joint order (``channel_start[j]`` is the first
    column of joint ``j``).
    """

    joints: tuple[BvhJoint, ...]
    frame_time: float
    motion: np.ndarray
    channel_start: tuple[int, ...] = field(init=False, repr=False)

    def __post_init__(self):
        joints = tuple(self.joints)
        object.__setattr__(self, "joints", joints)
        # Joints must be a depth-first pre-order: every parent is on the
        # current ancestor path of the previous joint.
        path: list[int] = []
        for i, j in enumerate(joints):
            if not isinstance(j, BvhJoint):
                raise TypeError("Bvh.joints must hold BvhJoint objects")
            p = j.parent
            while path and path[-1] != p:
                path.pop()
            if p == -1:
                if j.is_end_site:
                    raise ValueError(f"joint {i} ({j.name!r}): an end site cannot be a root")
            elif not path:
                raise ValueError(
                    f"joint {i} ({j.name!r}): parent {p} is not an ancestor-path joint "
                    "(joints must be in depth-first pre-order)"
                )
            elif joints[p].is_end_site:
                raise ValueError(f"joint {i} ({j.name!r}): parent {p} is an end site")
            path.append(i)
        starts, n = [], 0
        for j in joints:
            starts.append(n)
            n += len(j.channels)
        object.__setattr__(self, "channel_start", tuple(starts))
        motion = np.asarray(self.motion, dtype=np.float64)
        if motion.ndim == 1 and motion.size == 0:
            motion = motion.reshape(0, n)
        if motion.ndim != 2 or motion.shape[1] != n:
            raise ValueError(f"motion must have shape (n_frames, {n}), got {motion.shape}")
        object.__setattr__(self, "motion", _readonly(motion))
        ft = float(self.frame_time)
        if not math.isfinite(ft) or ft < 0:
            raise ValueError(f"frame_time must be finite and >= 0, got {ft}")
        object.__setattr__(self, "frame_time", ft)

    # -- convenience -------------------------------------------------------
    @property
    def n_frames(self) -> int:
        return int(self.motion.shape[0])

    @property
    def n_channels(self) -> int:
        return int(self.motion.shape[1])

    @property
    def n_joints(self) -> int:
        return len(self.joints)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(j.name for j in self.joints)

    @property
    def parents(self) -> np.ndarray:
        return np.array([j.parent for j in self.joints], dtype=np.int64)

    @property
    def offsets(self) -> np.ndarray:
        return np.array([j.offset for j in self.joints], dtype=np.float64).reshape(-1, 3)

    def joint_index(self, name: str) -> int:
        """Index of the first joint called ``name`` (KeyError if none)."""
        for i, j in enumerate(self.joints):
            if j.name == name:
                return i
        raise KeyError(name)

    def channel_index(self, joint: str | int, channel: str) -> int:
        """Motion column of ``channel`` of ``joint`` (KeyError if absent)."""
        ji = self.joint_index(joint) if isinstance(joint, str) else int(joint)
        canon = _CHANNEL_CANON.get(channel.lower(), channel)
        try:
            k = self.joints[ji].channels.index(canon)
        except ValueError:
            raise KeyError(f"joint {self.joints[ji].name!r} has no channel {channel!r}") from None
        return self.channel_start[ji] + k

    def __eq__(self, other):
        if not isinstance(other, Bvh):
            return NotImplemented
        return (
            self.joints == other.joints
            and self.frame_time == other.frame_time
            and np.array_equal(self.motion, other.motion)
        )

    __hash__ = None  # type: ignore[assignment]


# ---------------------------------------------------------------------------
# Writing
# ---------------------------------------------------------------------------

def _fmt(x: float) -> str:
    s = repr(float(x))  # shortest string that round-trips exactly
    return s[:-2] if s.endswith(".0") else s


def _check_name(name: str) -> None:
    if not name or name != " ".join(name.split()) or "{" in name or "}" in name:
        raise ValueError(f"joint name {name!r} cannot be written to BVH (empty, braces or odd whitespace)")


_MAX_INDENT = 40


def format_bvh(bvh: Bvh) -> str:
    """The BVH text of ``bvh`` (what :func:`write_bvh` writes)."""
    children: list[list[int]] = [[] for _ in bvh.joints]
    roots = []
    for i, j in enumerate(bvh.joints):
        (roots if j.parent < 0 else children[j.parent]).append(i)
    out = ["HIERARCHY"]
    order: list[int] = []
    # explicit stack of (joint, depth, closing?) - no recursion
    stack: list[tuple[int, int, bool]] = [(r, 0, False) for r in reversed(roots)]
    while stack:
        i, d, closing = stack.pop()
        ind = "  " * min(d, _MAX_INDENT)  # cosmetic; capped so deep chains stay small
        if closing:
            out.append(ind + "}")
            continue
        j = bvh.joints[i]
        if j.is_end_site:
            out.append(ind + "End Site")
        else:
            _check_name(j.name)
            out.append(ind + ("ROOT " if j.parent < 0 else "JOINT ") + j.name)
        out.append(ind + "{")
        out.append(ind + "  OFFSET " + " ".join(_fmt(v) for v in j.offset))
        if not j.is_end_site:
            order.append(i)
            out.append(ind + f"  CHANNELS {len(j.channels)}" + "".join(" " + c for c in j.channels))
        stack.append((i, d, True))
        for c in reversed(children[i]):
            stack.append((c, d + 1, False))
    cols = np.concatenate(
        [np.arange(bvh.channel_start[i], bvh.channel_start[i] + len(bvh.joints[i].channels)) for i in order]
        or [np.zeros(0, dtype=np.int64)]
    ).astype(np.int64)
    out.append("MOTION")
    out.append(f"Frames: {bvh.n_frames}")
    out.append(f"Frame Time: {_fmt(bvh.frame_time)}")
    motion = bvh.motion[:, cols]
    for row in motion.tolist():
        out.append(" ".join(_fmt(v) for v in row))
    return "\n".join(out) + "\n"


def write_bvh(bvh: Bvh, path: str | os.PathLike) -> None:
    """Write ``bvh`` to ``path`` atomically (temp file in the same directory,
    then ``os.replace``).  Values are written with ``repr`` precision, so
    :func:`read_bvh` gives back an equal :class:`Bvh` (end-site names are
    regenerated as ``<parent>_end``)."""
    text = format_bvh(bvh)
    atomic_write_text(path, text)


