"""BVH (Biovision Hierarchy) reader, writer and forward kinematics.

numpy + standard library only, and deliberately independent of every other
``ikpose`` module (it has its own rotation helpers), so that it can serve as an
independent reference when checking the ASF/AMC forward kinematics.

Public API
----------
``parse_bvh(text, *, path="<string>") -> Bvh``
``read_bvh(path) -> Bvh``
``format_bvh(bvh) -> str``
``write_bvh(bvh, path) -> None``            (atomic: temp file + ``os.replace``)
``bvh_fk(bvh, frames=None, *, position_mode="replace", return_rotations=False)``
``bvh_rest_positions(bvh) -> (n_joints, 3)``
``euler_matrix(axes, angles_deg) -> (..., 3, 3)``
``Bvh``, ``BvhJoint`` (frozen dataclasses), ``BvhError`` (a ``ValueError``),
``MAX_BVH_BYTES``.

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
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass, field

import numpy as np

from .textio import ParseError, atomic_write_text, parse_float

__all__ = [
    "MAX_BVH_BYTES",
    "CHANNEL_NAMES",
    "Bvh",
    "BvhJoint",
    "BvhError",
    "parse_bvh",
    "read_bvh",
    "format_bvh",
    "write_bvh",
    "bvh_fk",
    "bvh_rest_positions",
    "euler_matrix",
]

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


class BvhError(ParseError):
    """A malformed BVH file.  ``str()`` is ``path:line: message``."""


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
# Parsing
# ---------------------------------------------------------------------------

_FRAMES_RE = re.compile(r"^\s*frames\s*:\s*(\S*)\s*$", re.IGNORECASE)
_FRAME_TIME_RE = re.compile(r"^\s*frame\s+time\s*:\s*(\S*)\s*$", re.IGNORECASE)
_INT_RE = re.compile(r"^[+]?[0-9]+$")


class _Tokens:
    """Whitespace tokens with 1-based line numbers, read lazily line by line."""

    def __init__(self, lines: list[str], path: str):
        self.lines = lines
        self.path = path
        self.li = 0  # index of the current line
        self.toks: list[str] = lines[0].split() if lines else []
        self.ti = 0

    def _advance(self) -> bool:
        while self.ti >= len(self.toks):
            self.li += 1
            if self.li >= len(self.lines):
                self.toks, self.ti = [], 0
                return False
            self.toks, self.ti = self.lines[self.li].split(), 0
        return True

    @property
    def last_line(self) -> int:
        return max(1, len(self.lines))

    def peek(self) -> tuple[str | None, int]:
        if not self._advance():
            return None, self.last_line
        return self.toks[self.ti], self.li + 1

    def next(self, expected: str) -> tuple[str, int]:
        tok, line = self.peek()
        if tok is None:
            raise BvhError(self.path, line, f"unexpected end of file: expected {expected}")
        self.ti += 1
        return tok, line

    def rest_of_line(self) -> list[str]:
        """Remaining tokens on the current line (consumed)."""
        if self.li >= len(self.lines):
            return []
        rest = self.toks[self.ti :]
        self.ti = len(self.toks)
        return rest

    def line_done(self) -> bool:
        return self.ti >= len(self.toks)


def _parse_float(tok: str, path: str, line: int, what: str) -> float:
    return parse_float(tok[:40], path, line, BvhError, what)


class _Pending:
    __slots__ = ("name", "parent", "offset", "channels", "is_end", "line", "has_children", "has_channels")

    def __init__(self, name, parent, is_end, line):
        self.name = name
        self.parent = parent
        self.is_end = is_end
        self.line = line
        self.offset = None
        self.channels: tuple[str, ...] = ()
        self.has_channels = False
        self.has_children = False


def _read_name(tk: _Tokens, keyword: str, kw_line: int) -> str:
    rest = []
    if not tk.line_done():
        rest = tk.toks[tk.ti :]
    # the name is the rest of the keyword's line, up to a '{' if present
    name_toks = []
    consumed = 0
    for t in rest:
        if t == "{" or t.startswith("{"):
            break
        name_toks.append(t)
        consumed += 1
    tk.ti += consumed
    if not name_toks:
        raise BvhError(tk.path, kw_line, f"{keyword} without a joint name")
    return " ".join(name_toks)


def _parse_hierarchy(tk: _Tokens, path: str) -> list[_Pending]:
    tok, line = tk.next("HIERARCHY")
    if tok.upper() != "HIERARCHY":
        raise BvhError(path, line, f"expected 'HIERARCHY', found {tok[:40]!r}")
    joints: list[_Pending] = []
    stack: list[int] = []  # indices of the open blocks (explicit stack, no recursion)
    open_expected = False  # the next token must be '{'
    end_counts: dict[int, int] = {}

    while True:
        if open_expected:
            tok, line = tk.next("'{'")
            if tok != "{":
                j = joints[-1]
                raise BvhError(path, line, f"expected '{{' after {'End Site' if j.is_end else j.name!r}, found {tok[:40]!r}")
            open_expected = False
            continue

        if not stack:
            tok, line = tk.peek()
            if tok is None:
                if not joints:
                    raise BvhError(path, line, "unexpected end of file: expected ROOT")
                raise BvhError(path, line, "unexpected end of file: expected MOTION")
            up = tok.upper()
            if up == "ROOT":
                tk.next("ROOT")
                name = _read_name(tk, "ROOT", line)
                joints.append(_Pending(name, -1, False, line))
                stack.append(len(joints) - 1)
                open_expected = True
                continue
            if up == "MOTION":
                if not joints:
                    raise BvhError(path, line, "MOTION before any ROOT joint")
                tk.next("MOTION")
                extra = tk.rest_of_line()
                if extra:
                    raise BvhError(path, line, f"unexpected {extra[0][:40]!r} after MOTION")
                return joints
            raise BvhError(path, line, f"expected 'ROOT' or 'MOTION', found {tok[:40]!r}")

        cur = joints[stack[-1]]
        what = "End Site" if cur.is_end else f"joint {cur.name!r}"
        tok, line = tk.next(f"'}}' closing {what} (opened on line {cur.line})")
        up = tok.upper()
        if up == "OFFSET":
            if cur.offset is not None:
                raise BvhError(path, line, f"second OFFSET in {what}")
            if cur.has_children:
                raise BvhError(path, line, f"OFFSET after child joints in {what}")
            vals = []
            for k in range(3):
                t, l2 = tk.next("3 OFFSET values")
                if l2 != line:
                    raise BvhError(path, line, f"OFFSET needs 3 values on its line, found {k}")
                vals.append(_parse_float(t, path, l2, "OFFSET"))
            if not tk.line_done():
                t = tk.toks[tk.ti]
                raise BvhError(path, line, f"OFFSET needs 3 values, found more ({t[:40]!r})")
            cur.offset = vals
        elif up == "CHANNELS":
            if cur.is_end:
                raise BvhError(path, line, "an End Site cannot have CHANNELS")
            if cur.has_channels:
                raise BvhError(path, line, f"second CHANNELS in {what}")
            if cur.has_children:
                raise BvhError(path, line, f"CHANNELS after child joints in {what}")
            t, l2 = tk.next("channel count")
            if l2 != line or not _INT_RE.match(t):
                raise BvhError(path, line, f"CHANNELS needs a channel count, found {t[:40]!r}")
            n = int(t)
            if n > 6:
                raise BvhError(path, line, f"CHANNELS count {n} is more than 6")
            chans: list[str] = []
            while True:
                t2, l3 = tk.peek()
                canon = _CHANNEL_CANON.get(t2.lower()) if t2 is not None else None
                if canon is None:
                    break
                if len(chans) == n:
                    raise BvhError(path, line, f"CHANNELS declares {n} channels but more channel names follow")
                if canon in chans:
                    raise BvhError(path, l3, f"channel {canon} listed twice")
                tk.next("channel")
                chans.append(canon)
            if len(chans) != n:
                t2, l3 = tk.peek()
                found = "end of file" if t2 is None else repr(t2[:40])
                raise BvhError(path, line, f"CHANNELS declares {n} channels but found {len(chans)} (then {found})")
            cur.channels = tuple(chans)
            cur.has_channels = True
        elif up == "JOINT":
            if cur.is_end:
                raise BvhError(path, line, "an End Site cannot have child joints")
            if cur.offset is None:
                raise BvhError(path, line, f"{what} has no OFFSET before its children")
            name = _read_name(tk, "JOINT", line)
            cur.has_children = True
            joints.append(_Pending(name, stack[-1], False, line))
            stack.append(len(joints) - 1)
            open_expected = True
        elif up == "END":
            if cur.is_end:
                raise BvhError(path, line, "an End Site cannot have child joints")
            if cur.offset is None:
                raise BvhError(path, line, f"{what} has no OFFSET before its children")
            t, l2 = tk.next("'Site'")
            if t.upper() != "SITE":
                raise BvhError(path, l2, f"expected 'Site' after 'End', found {t[:40]!r}")
            # Some exporters name their end sites ("End Site foo"): accept
            # and ignore a name on the same line, up to a '{'.
            while not tk.line_done() and tk.toks[tk.ti] != "{":
                tk.ti += 1
            pi = stack[-1]
            k = end_counts.get(pi, 0) + 1
            end_counts[pi] = k
            base = joints[pi].name + "_end"
            cur.has_children = True
            joints.append(_Pending(base if k == 1 else f"{base}{k}", pi, True, line))
            stack.append(len(joints) - 1)
            open_expected = True
        elif tok == "}":
            if cur.offset is None:
                raise BvhError(path, line, f"{what} (line {cur.line}) has no OFFSET")
            stack.pop()
        elif tok == "{":
            raise BvhError(path, line, f"unexpected '{{' in {what}")
        elif up == "MOTION":
            raise BvhError(path, line, f"MOTION before the '}}' closing {what} (opened on line {cur.line})")
        else:
            raise BvhError(path, line, f"unexpected {tok[:40]!r} in {what}")


def parse_bvh(text: str, *, path: str | os.PathLike = "<string>") -> Bvh:
    """Parse BVH text.  Raises :class:`BvhError` for any malformed input."""
    path = str(path)
    if not isinstance(text, str):
        raise TypeError("parse_bvh expects str; use read_bvh for files")
    if len(text) > MAX_BVH_BYTES:
        raise BvhError(path, 1, f"input is {len(text)} characters, more than the {MAX_BVH_BYTES}-byte limit")
    if not text.strip():
        raise BvhError(path, 1, "empty file")
    nul = text.find("\x00")
    if nul >= 0:
        raise BvhError(path, text.count("\n", 0, nul) + 1, "NUL byte: this is a binary file, not BVH text")
    if text.startswith("\ufeff"):
        text = text[1:]
    # Split on '\n' only (str.splitlines also splits on \x0b, \x1c, \u2028...,
    # which would put line numbers out of step with editors).
    lines = [ln[:-1] if ln.endswith("\r") else ln for ln in text.split("\n")]
    tk = _Tokens(lines, path)
    pend = _parse_hierarchy(tk, path)
    n_channels = sum(len(p.channels) for p in pend)

    # --- motion header ----------------------------------------------------
    li = tk.li + 1  # first line after MOTION

    def next_nonblank(li: int, expected: str) -> int:
        while li < len(lines) and not lines[li].strip():
            li += 1
        if li >= len(lines):
            raise BvhError(path, max(1, len(lines)), f"unexpected end of file: expected {expected}")
        return li

    li = next_nonblank(li, "'Frames: <count>'")
    m = _FRAMES_RE.match(lines[li])
    if not m:
        raise BvhError(path, li + 1, f"expected 'Frames: <count>', found {lines[li].strip()[:60]!r}")
    if not _INT_RE.match(m.group(1)):
        raise BvhError(path, li + 1, f"frame count {m.group(1)[:40]!r} is not a non-negative integer")
    n_frames = int(m.group(1))
    li = next_nonblank(li + 1, "'Frame Time: <seconds>'")
    m = _FRAME_TIME_RE.match(lines[li])
    if not m:
        raise BvhError(path, li + 1, f"expected 'Frame Time: <seconds>', found {lines[li].strip()[:60]!r}")
    frame_time = _parse_float(m.group(1), path, li + 1, "Frame Time")
    if frame_time < 0:
        raise BvhError(path, li + 1, f"negative Frame Time {frame_time}")
    li += 1

    # --- motion data: one frame per non-blank line -------------------------
    rows: list[list[float]] = []
    row_lines: list[int] = []
    for k in range(li, len(lines)):
        toks = lines[k].split()
        if not toks:
            continue
        if len(rows) == n_frames:
            raise BvhError(path, k + 1, f"more motion lines than 'Frames: {n_frames}'")
        if len(toks) != n_channels:
            raise BvhError(path, k + 1, f"motion line has {len(toks)} values, expected {n_channels} (one per channel)")
        try:
            rows.append([float(t) for t in toks])
        except ValueError:
            for t in toks:
                _parse_float(t, path, k + 1, "motion value")
            raise BvhError(path, k + 1, "bad motion value")  # pragma: no cover
        row_lines.append(k + 1)
    if len(rows) != n_frames and not (n_channels == 0 and not rows):
        raise BvhError(
            path, max(1, len(lines)),
            f"unexpected end of file: 'Frames: {n_frames}' but only {len(rows)} motion lines",
        )
    motion = np.array(rows, dtype=np.float64).reshape(n_frames, n_channels)
    bad = ~np.isfinite(motion)
    if bad.any():
        r = int(np.argwhere(bad)[0][0])
        raise BvhError(path, row_lines[r], "non-finite motion value")

    joints = tuple(
        BvhJoint(p.name, p.parent, np.array(p.offset, dtype=np.float64), p.channels, p.is_end) for p in pend
    )
    try:
        return Bvh(joints=joints, frame_time=frame_time, motion=motion)
    except ValueError as e:  # pragma: no cover - the parser should prevent this
        raise BvhError(path, 1, str(e)) from None


def read_bvh(path: str | os.PathLike) -> Bvh:
    """Read a BVH file.  Malformed content raises :class:`BvhError`;
    a missing/unreadable file raises the usual ``OSError``."""
    path = os.fspath(path)
    with open(path, "rb") as f:
        data = f.read(MAX_BVH_BYTES + 1)
    if len(data) > MAX_BVH_BYTES:
        raise BvhError(path, 1, f"file is larger than the {MAX_BVH_BYTES // (1024 * 1024)} MB limit")
    if b"\x00" in data:
        raise BvhError(path, data.count(b"\n", 0, data.index(b"\x00")) + 1, "NUL byte: this is a binary file, not BVH text")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        # Not UTF-8: joint names are the only place non-ASCII can matter, so
        # fall back to Latin-1 (every byte decodes) and let the grammar judge.
        text = data.decode("latin-1")
    return parse_bvh(text, path=path)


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


# ---------------------------------------------------------------------------
# Rotations and forward kinematics
# ---------------------------------------------------------------------------

def _axis_rotation(axis: int, rad: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) about coordinate axis 0/1/2 by ``rad``."""
    rad = np.asarray(rad, dtype=np.float64)
    c, s = np.cos(rad), np.sin(rad)
    m = np.zeros(rad.shape + (3, 3))
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    m[..., axis, axis] = 1.0
    m[..., i, i] = c
    m[..., j, j] = c
    m[..., i, j] = -s
    m[..., j, i] = s
    return m


def euler_matrix(axes: str, angles_deg) -> np.ndarray:
    """``R = R_axes[0](a0) · R_axes[1](a1) · ...`` for column vectors.

    ``axes`` is e.g. ``"ZXY"``; ``angles_deg`` has shape ``(..., len(axes))``.
    This is the BVH channel convention: the last listed axis acts first.
    """
    a = np.asarray(angles_deg, dtype=np.float64)
    if a.shape[-1:] != (len(axes),):
        raise ValueError(f"angles must have last dimension {len(axes)}, got shape {a.shape}")
    r = np.broadcast_to(np.eye(3), a.shape[:-1] + (3, 3)).copy()
    for k, ax in enumerate(axes.upper()):
        r = r @ _axis_rotation(_AXIS_INDEX[ax], np.radians(a[..., k]))
    return r


def _frame_indices(n: int, frames) -> np.ndarray:
    if frames is None:
        return np.arange(n)
    idx = np.arange(n)[frames]  # ints, slices, int arrays, bool masks
    return np.atleast_1d(idx)


def bvh_fk(
    bvh: Bvh,
    frames=None,
    *,
    position_mode: str = "replace",
    return_rotations: bool = False,
):
    """World position of every joint (incl. end sites) for the given frames.

    ``frames``: None (all), an int, a slice, or an index array/bool mask.
    Returns ``positions`` of shape ``(n_sel, n_joints, 3)`` (an int gives
    ``n_sel == 1``), and with ``return_rotations=True`` also the world rotation
    of every joint, ``(n_sel, n_joints, 3, 3)`` (an end site has its parent's).
    See the module docstring for the conventions, including ``position_mode``
    ("replace": position channels replace the OFFSET components; "add": they
    are added to it).
    """
    if position_mode not in ("replace", "add"):
        raise ValueError("position_mode must be 'replace' or 'add'")
    idx = _frame_indices(bvh.n_frames, frames)
    data = bvh.motion[idx]
    nf, nj = len(idx), bvh.n_joints
    pos = np.zeros((nf, nj, 3))
    rot = np.zeros((nf, nj, 3, 3))
    for i, j in enumerate(bvh.joints):
        t = np.broadcast_to(j.offset, (nf, 3)).copy()
        r = None
        c0 = bvh.channel_start[i]
        for k, ch in enumerate(j.channels):
            col = data[:, c0 + k]
            ax = _AXIS_INDEX[ch[0]]
            if ch.endswith("position"):
                if position_mode == "replace":
                    t[:, ax] = col
                else:
                    t[:, ax] += col
            else:
                m = _axis_rotation(ax, np.radians(col))
                r = m if r is None else r @ m
        if j.parent < 0:
            pos[:, i] = t
            rot[:, i] = np.eye(3) if r is None else r
        else:
            pr = rot[:, j.parent]
            pos[:, i] = pos[:, j.parent] + np.einsum("fab,fb->fa", pr, t)
            rot[:, i] = pr if r is None else pr @ r
    return (pos, rot) if return_rotations else pos


def bvh_rest_positions(bvh: Bvh) -> np.ndarray:
    """Joint positions ``(n_joints, 3)`` of the rest pose: OFFSETs only, all
    channels ignored (so the root sits at its OFFSET)."""
    pos = np.zeros((bvh.n_joints, 3))
    for i, j in enumerate(bvh.joints):
        pos[i] = j.offset if j.parent < 0 else pos[j.parent] + j.offset
    return pos
