"""Reading BVH text into a :class:`~ikpose.formats.bvh.Bvh` (see :mod:`ikpose.formats.bvh` for the
conventions). Every malformed input raises :class:`~ikpose.errors.BvhError` naming the line."""

from __future__ import annotations

import os
import re

import numpy as np

from ikpose.errors import BvhError
from ikpose.formats.bounds import MAX_COORDINATE, out_of_range, range_message
from ikpose.formats.bvh import _CHANNEL_CANON, MAX_BVH_BYTES, Bvh, BvhJoint
from ikpose.formats.textio import check_regular_file, parse_float

# ---------------------------------------------------------------------------
# Parsing
# ---------------------------------------------------------------------------

_FRAMES_RE = re.compile(r"^\s*frames\s*:\s*(\S*)\s*$", re.IGNORECASE)
_FRAME_TIME_RE = re.compile(r"^\s*frame\s+time\s*:\s*(\S*)\s*$", re.IGNORECASE)
_INT_RE = re.compile(r"^[+]?[0-9]+$")
#: the longest ``Frame Time`` taken, in seconds (real files: 1/24 .. 1/480)
MAX_FRAME_TIME = 60.0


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

    def __init__(self, name: str, parent: int, is_end: bool, line: int):
        self.name = name
        self.parent = parent
        self.is_end = is_end
        self.line = line
        self.offset: list[float] | None = None  # None until its OFFSET line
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
                raise BvhError(
                    path, line, f"expected '{{' after {'End Site' if j.is_end else j.name!r}, found {tok[:40]!r}"
                )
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
            vals: list[float] = []
            for k in range(3):
                t, l2 = tk.next("3 OFFSET values")
                if l2 != line:
                    raise BvhError(path, line, f"OFFSET needs 3 values on its line, found {k}")
                vals.append(_parse_float(t, path, l2, "OFFSET"))
                if out_of_range(vals[-1]):
                    raise BvhError(path, l2, range_message("OFFSET value", vals[-1]))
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
            n = int(t) if len(t) <= 3 else 7  # a 5000-digit count is more than 6 too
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
    # every frame takes a line of the file (even a frame of no channels, as exporters write it):
    # a count beyond the file's size is a lie, refused before anything is allocated for it
    digits = m.group(1).lstrip("+")
    n_frames = int(digits) if len(digits) <= 12 else len(text) + 1
    if n_frames > len(text):
        raise BvhError(path, li + 1, f"frame count {m.group(1)[:40]} is more than a file of {len(text)} characters "
                                     "can hold (a frame takes a line)")
    li = next_nonblank(li + 1, "'Frame Time: <seconds>'")
    m = _FRAME_TIME_RE.match(lines[li])
    if not m:
        raise BvhError(path, li + 1, f"expected 'Frame Time: <seconds>', found {lines[li].strip()[:60]!r}")
    frame_time = _parse_float(m.group(1), path, li + 1, "Frame Time")
    if frame_time < 0:
        raise BvhError(path, li + 1, f"negative Frame Time {frame_time}")
    if frame_time > MAX_FRAME_TIME:
        raise BvhError(path, li + 1, f"Frame Time {frame_time:g} s is longer than {MAX_FRAME_TIME:g} s "
                                     "(a BVH frame time is a fraction of a second, e.g. 0.0083333)")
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
        row = None
        if lines[k].isascii() and "_" not in lines[k]:  # float() also takes 1_000 and non-ASCII digits
            try:
                row = [float(t) for t in toks]
            except ValueError:
                pass
        rows.append(row if row is not None else [_parse_float(t, path, k + 1, "motion value") for t in toks])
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
    far = np.abs(motion) > MAX_COORDINATE
    if far.any():
        r, c = (int(v) for v in np.argwhere(far)[0])
        raise BvhError(path, row_lines[r], range_message("motion value", float(motion[r, c])))

    joints = tuple(
        BvhJoint(p.name, p.parent, np.array(p.offset, dtype=np.float64), p.channels, p.is_end) for p in pend
    )
    try:
        return Bvh(joints=joints, frame_time=frame_time, motion=motion)
    except ValueError as e:  # pragma: no cover - the parser should prevent this
        raise BvhError(path, 1, str(e)) from None


def read_bvh(path: str | os.PathLike) -> Bvh:
    """Read a BVH file. Malformed content, and a file that cannot be read (missing, a symlink
    loop, no permission), raise :class:`BvhError` naming it."""
    path = os.fspath(path)
    try:
        check_regular_file(path, BvhError, MAX_BVH_BYTES)  # a fifo or a device would never end
        with open(path, "rb") as f:
            data = f.read(MAX_BVH_BYTES + 1)
    except OSError as exc:
        raise BvhError(path, None, f"cannot read file: {exc.strerror or exc}") from None
    if len(data) > MAX_BVH_BYTES:
        raise BvhError(path, 1, f"file is larger than the {MAX_BVH_BYTES // (1024 * 1024)} MB limit")
    if b"\x00" in data:
        raise BvhError(
            path, data.count(b"\n", 0, data.index(b"\x00")) + 1, "NUL byte: this is a binary file, not BVH text"
        )
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        # Not UTF-8: joint names are the only place non-ASCII can matter, so
        # fall back to Latin-1 (every byte decodes) and let the grammar judge.
        text = data.decode("latin-1")
    return parse_bvh(text, path=path)


