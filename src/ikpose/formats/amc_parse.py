"""The AMC grammar, read incrementally into preallocated arrays (no Python object per frame).

(A little over 400 lines: one grammar and the two paths that must agree on it, side by side.)

:class:`AmcReader` takes the text in pieces (:func:`~ikpose.formats.textio.feed_text` hands
them over as the file is read) and keeps only two growing arrays, the root translations
``(F, 3)`` and the dof vectors ``(F, n_dofs)``. Two paths read the same grammar:

* the **line path** reads a line at a time and is the reference: the header, the first
  frame, and any stretch of frames that differs from the frame before it (a comment, bones
  in another order, a missing bone, a bad value) go through it, and every error it raises
  names the line;
* the **block path** reads thousands of frames at once when they repeat the last frame's
  lines exactly (same bones, same order, one line each, ASCII numbers, frame numbers
  counting up): one ``split``, one check that every line starts with the expected token,
  one conversion of all the numbers. Anything it does not recognise goes to the line path,
  so it only ever accepts what the line path accepts, with the same values.

Rules (also in the README): numbers are ASCII (``1_000``, ``²`` and full-width digits are
not numbers); every value is within :data:`~ikpose.formats.bounds.MAX_COORDINATE`; frame
numbers count up by one; a last frame that lists only the first bones of the frame before it
is a file cut short: that frame is left out, with a warning.
"""

from __future__ import annotations

import math
import re

import numpy as np

from ikpose.core.skeleton import DofKind, Skeleton
from ikpose.errors import AmcError
from ikpose.formats.asf import AsfSkeleton
from ikpose.formats.bounds import MAX_COORDINATE, out_of_range, range_message
from ikpose.formats.textio import ASCII_INTEGER, parse_float

#: characters of a block the block path takes at once (a few thousand CMU frames)
BLOCK_CHARS = 1 << 22
#: frame numbers have at most this many digits (they must fit an int64)
MAX_FRAME_DIGITS = 18

_NOT_NUMBER_CHAR = re.compile(r"[^0-9eE+\-.]")
_NOT_DIGIT = re.compile(r"[^0-9]")
_LINE_HEADS = re.compile(r"(?m)^[^\S\n]*(\S+)")
_FRAME_LINE = re.compile(r"[^\S\n]*[0-9]+[^\S\n]*")
_FRAME_LINES = re.compile(r"(?m)^[^\S\n]*[0-9]+[^\S\n]*$")
_TO_RAD = math.pi / 180.0


def _angle_unit_and_names(skel: Skeleton) -> tuple[bool, set[str]]:
    """Whether the skeleton file's angles are degrees, and every bone name it lists (also
    those its hierarchy leaves out). Skeletons from other formats: degrees, their bones."""
    src = skel.source
    if isinstance(src, AsfSkeleton):
        return src.units.degrees, {b.name for b in src.bones}
    return True, set(skel.names[1:])


class _Rows:
    """Growable ``root (capacity, 3)`` and ``dofs (capacity, n_dofs)``; new rows start as the
    base pose (the ASF placement of the root, zero bone dofs)."""

    def __init__(self, base_root: np.ndarray, base_dofs: np.ndarray):
        self.base_root, self.base_dofs = base_root, base_dofs
        self.root = np.empty((0, 3))
        self.dofs = np.empty((0, len(base_dofs)))
        self.n = 0
        self.hint = 0  # expected number of rows in all

    def add(self, k: int) -> int:
        """Index of the first of ``k`` new rows."""
        if self.n + k > len(self.root):
            cap = max(self.n + k, int(1.5 * len(self.root)) + 16, self.hint)
            for name in ("root", "dofs"):
                old = getattr(self, name)
                new = np.empty((cap,) + old.shape[1:])
                new[: self.n] = old[: self.n]
                setattr(self, name, new)
        r = self.n
        self.root[r: r + k] = self.base_root
        self.dofs[r: r + k] = self.base_dofs
        self.n += k
        return r

    def drop_front(self, k: int) -> None:
        """Forget the first ``k`` rows."""
        n = self.n - k
        self.root[:n] = self.root[k: self.n]
        self.dofs[:n] = self.dofs[k: self.n]
        self.n = n

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """The rows so far (copied when the arrays are much larger than that)."""
        root, dofs = self.root[: self.n], self.dofs[: self.n]
        if len(self.root) > 1.1 * self.n + 16:
            root, dofs = root.copy(), dofs.copy()
        return root, dofs


class _Template:
    """The lines of one frame (bone names in order, values per line) as token positions:
    a frame is ``1 + sum(1 + count)`` tokens, number first."""

    def __init__(self, names: tuple[str, ...], counts: tuple[int, ...], reader: AmcReader):
        self.key = (names, counts)
        self.n_tokens = 1 + sum(1 + c for c in counts)
        self.names = np.array(names, dtype=object)
        self.underscore = any("_" in n for n in names)
        name_pos, value_pos = [], []
        root_src, root_cols, dof_src, dof_cols, scale = [], [], [], [], []
        pos = 1
        skel = reader.skel
        for name, count in zip(names, counts, strict=False):
            name_pos.append(pos)
            first = len(value_pos)
            value_pos.extend(range(pos + 1, pos + 1 + count))
            if name == "root":
                for j, (is_t, k) in enumerate(skel.root_columns()):
                    if is_t:
                        root_src.append(first + j)
                        root_cols.append(k)
                    else:
                        dof_src.append(first + j)
                        dof_cols.append(k)
                        scale.append(_TO_RAD if reader.degrees else 1.0)
            elif name in reader.slices:
                sl = reader.slices[name]
                for j, d in enumerate(range(sl.start, sl.stop)):
                    dof_src.append(first + j)
                    dof_cols.append(d)
                    angle = skel.layout.kind[d] <= int(DofKind.RZ)
                    scale.append(_TO_RAD if (reader.degrees and angle) else 1.0)
            pos += 1 + count
        self.name_pos = np.array(name_pos, dtype=np.int64)
        self.head_pos = np.r_[0, self.name_pos]
        self.value_pos = np.array(value_pos, dtype=np.int64)
        self.root_src, self.root_cols = np.array(root_src, np.int64), np.array(root_cols, np.int64)
        self.dof_src, self.dof_cols = np.array(dof_src, np.int64), np.array(dof_cols, np.int64)
        self.scale = np.array(scale)


class AmcReader:
    """Reads AMC text fed piece by piece (:meth:`feed`, each piece whole lines but maybe the
    last) into arrays; :meth:`finish` checks the end and returns them. ``stop_after``: stop
    once frame ``stop_after`` is complete (when the file has it), ignoring the rest, and keep
    no frame before it (memory stays that of one block whichever frame is asked for);
    ``first_only``: stop after the first frame."""

    def __init__(self, skel: Skeleton, path: str, *, size_hint: int = 0, stop_after: int | None = None,
                 first_only: bool = False):
        self.skel, self.path = skel, path
        self.size_hint, self.stop_after, self.first_only = size_hint, stop_after, first_only
        self.degrees, self.asf_names = _angle_unit_and_names(skel)
        self.root_cols = skel.root_columns()
        self.slices = {skel.names[b]: skel.dof_slice(b) for b in range(1, skel.n_bones)}
        base_dofs = np.zeros(skel.n_dofs)
        n_root = len(skel.dof_tokens[0])
        base_dofs[:n_root] = skel.rest.dofs[:n_root]
        self.rows = _Rows(np.array(skel.rest.root_translation, dtype=float), base_dofs)
        self.header: list[str] = []
        self.warnings: list[str] = []
        self.warned: set[str] = set()
        self.buffer = ""  # text not read yet; starts at the start of line self.line
        self.line = 1
        self.consumed = 0  # characters read so far
        self.first_number: int | None = None  # of the file's first frame
        self.first_kept = 0  # of rows[0] (set with first_number)
        self.last_number = 0  # of the newest frame, open or closed (set with first_number)
        self.open = False  # a frame is being read by the line path
        self.frame_line = 0
        self.frame_names: list[str] = []
        self.frame_counts: list[int] = []
        self.last_closed: tuple[tuple[str, ...], tuple[int, ...]] | None = None
        self.template: _Template | None = None
        self.done = False

    # -- feeding -----------------------------------------------------------------------
    def feed(self, piece: str) -> bool:
        """Read ``piece``; True once ``stop_after`` is complete (no more text needed)."""
        self.buffer += piece
        self._process(final=False)
        return self.done

    def finish(self, at_end: bool = True) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(frame numbers (F,), root translations (F, 3), dofs (F, n_dofs))``. ``at_end``:
        the whole text was fed (False when :meth:`feed` asked to stop)."""
        if not self.done:
            self._process(final=True)
        if at_end and self.open and self.last_closed is not None:
            before = self.last_closed[0]
            now = tuple(self.frame_names)
            if len(now) < len(before) and before[: len(now)] == now:  # cut short: not a pose anyone wrote
                self.warnings.append(f"{self.path}:{self.frame_line}: the file ends in frame {self.last_number}, after "
                                     f"{len(now)} of the {len(before)} bones the frame before it lists (cut short?); "
                                     f"that frame is left out")
                self.rows.n -= 1
                self.last_number -= 1
        if self.first_number is None:
            raise AmcError(self.path, None, "no frames (empty or truncated AMC file)")
        root, dofs = self.rows.arrays()
        numbers = np.arange(self.first_kept, self.first_kept + self.rows.n, dtype=np.int64)
        return numbers, root, dofs

    def _process(self, final: bool) -> None:
        while self.buffer and not self.done:
            cut, whole_frames = self._cut(final)
            if cut == 0:
                return
            block = self.buffer[:cut]
            if not (whole_frames and self._block(block)):
                self._lines(block)
            self.buffer = self.buffer[cut:]
            self.line += block.count("\n")
            self.consumed += len(block)
            if self.first_number is not None and self._complete(self.last_number + whole_frames):
                self.done = True  # (a block of whole frames ends with a complete frame)
            if self.stop_after is not None and self.rows.n > 1:  # frames before the one asked for
                drop = min(self.rows.n - 1, self.stop_after - self.first_kept)
                if drop > 0:
                    self.rows.drop_front(drop)
                    self.first_kept += drop

    def _complete(self, newest: int) -> bool:
        """Whether the frame to stop after is complete once frame ``newest`` has begun."""
        if self.first_number is None:
            return False
        stop = self.first_number if self.first_only else self.stop_after
        return stop is not None and self.first_number <= stop < newest

    def _cut(self, final: bool) -> tuple[int, bool]:
        """Where the next block ends, and whether that is before a frame-number line or at the
        end of the text (so the block holds whole frames): before the last frame-number line
        within :data:`BLOCK_CHARS` (that frame may go on in the next piece), else at a line
        end. 0: wait for more text."""
        buf = self.buffer
        if self.first_number is None:  # the header and the first frame: up to the second frame's number
            lines = _FRAME_LINES.finditer(buf, 0, BLOCK_CHARS)
            if next(lines, None) is not None and (second := next(lines, None)) is not None:
                return second.start(), True
        if final and len(buf) <= BLOCK_CHARS:
            return len(buf), True
        end = buf.rfind("\n", 0, BLOCK_CHARS) + 1
        if end == 0:  # one line longer than a block
            return (len(buf), True) if final else (0, False)
        e = end
        for _ in range(20000):
            s = buf.rfind("\n", 0, e - 1) + 1
            if s == 0:
                break
            if _FRAME_LINE.fullmatch(buf, s, e - 1):
                return s, True
            e = s
        if len(buf) < BLOCK_CHARS and not final:
            return 0, False  # wait for the rest of the frame
        return end, False

    # -- the block path --------------------------------------------------------------------
    def _block(self, block: str) -> bool:
        """Read ``block`` (whole frames repeating the last frame's lines) at once; False,
        having changed nothing, when it is anything else."""
        if self.open:
            key = (tuple(self.frame_names), tuple(self.frame_counts))
        elif self.last_closed is not None:
            key = self.last_closed
        else:
            return False
        if self.template is None or self.template.key != key:
            self.template = _Template(*key, self)
        t = self.template
        if "#" in block:
            return False
        toks = block.split()
        k, rem = divmod(len(toks), t.n_tokens)
        if rem or k == 0:
            return False
        arr = np.array(toks, dtype=object).reshape(k, t.n_tokens)
        if not (arr[:, t.name_pos] == t.names).all():
            return False
        if _LINE_HEADS.findall(block) != arr[:, t.head_pos].ravel().tolist():
            return False  # a line break elsewhere than before each bone
        numbers = arr[:, 0]
        if _NOT_DIGIT.search("".join(numbers)) or any(len(n) > MAX_FRAME_DIGITS for n in numbers):
            return False
        first = int(numbers[0])
        if first != self.last_number + 1 or [int(n) for n in numbers] != list(range(first, first + k)):
            return False
        values = arr[:, t.value_pos]
        # float() also takes 1_000, non-ASCII digits, inf and nan: ASCII without "_" and finite
        # (the bounds) is exactly the ASCII_NUMBER grammar
        if block.isascii() and not t.underscore:
            if "_" in block:
                return False
        else:
            joined = "".join(values.ravel())
            if not joined.isascii() or "_" in joined:
                return False
        try:
            raw = values.astype(np.float64)
        except ValueError:
            return False
        if not (np.abs(raw) <= MAX_COORDINATE).all():
            return False
        self._close_frame()
        if self.rows.hint == 0 and self.stop_after is None and not self.first_only:
            per_frame = len(block) / k
            self.rows.hint = (
                self.rows.n + k + int(1.02 * max(0, self.size_hint - self.consumed - len(block)) / per_frame) + 16
            )
        r = self.rows.add(k)
        self.rows.root[r: r + k, t.root_cols] = raw[:, t.root_src]
        self.rows.dofs[r: r + k, t.dof_cols] = raw[:, t.dof_src] * t.scale
        self.last_number = first + k - 1
        return True

    # -- the line path ---------------------------------------------------------------------
    def _lines(self, block: str) -> None:
        lines = block.split("\n")
        if lines[-1] == "":
            lines.pop()
        for i, raw in enumerate(lines):
            self._line(self.line + i, raw[:-1] if raw.endswith("\r") else raw)
            if self.done:
                return

    def _close_frame(self) -> None:
        if self.open:
            self.last_closed = (tuple(self.frame_names), tuple(self.frame_counts))
            self.open = False

    def _line(self, ln: int, raw: str) -> None:
        hash_at = raw.find("#")
        if hash_at >= 0:
            if self.first_number is None and raw.lstrip().startswith("#"):
                self.header.append(raw.strip())
            raw = raw[:hash_at]
        toks = raw.split()
        if not toks:
            return
        head = toks[0]
        if head.startswith(":"):
            self._keyword(ln, head)
        elif len(toks) == 1 and ASCII_INTEGER.fullmatch(head):
            self._frame_number(ln, head)
        elif self.first_number is None:
            raise AmcError(self.path, ln, f"expected a frame number before {head[:40]!r}")
        elif len(toks) == 1 and head not in self.asf_names and head != "root" and any(c.isdigit() for c in head):
            raise AmcError(self.path, ln, f"{head[:40]!r} is not a frame number (frame numbers are ASCII digits)")
        else:
            self._bone(ln, head, toks[1:])

    def _keyword(self, ln: int, head: str) -> None:
        if self.first_number is not None:
            raise AmcError(self.path, ln, f"keyword {head[:40]!r} after the first frame")
        key = head.upper()
        if key == ":DEGREES":
            self.degrees = True
        elif key == ":RADIANS":
            self.degrees = False
        elif key != ":FULLY-SPECIFIED":
            self.warnings.append(f"{self.path}:{ln}: unknown keyword {head[:40]!r} ignored")

    def _frame_number(self, ln: int, head: str) -> None:
        if len(head.lstrip("+-")) > MAX_FRAME_DIGITS:
            raise AmcError(self.path, ln, f"frame number {head[:40]!r} is too large")
        number = int(head)
        if self.first_number is not None and number != self.last_number + 1:
            raise AmcError(self.path, ln, f"frame {number} out of sequence (expected {self.last_number + 1})")
        if self._complete(number):
            self.done = True  # the frame to stop after is complete
            return
        self._close_frame()
        if self.first_number is None:
            self.first_number = self.first_kept = number
        self.last_number = number
        self.rows.add(1)
        self.open = True
        self.frame_line = ln
        self.frame_names, self.frame_counts = [], []

    def _bone(self, ln: int, name: str, values: list[str]) -> None:
        if name in self.frame_names:
            raise AmcError(
                self.path, ln, f"bone {name[:40]!r} given twice in the frame that starts on line {self.frame_line}"
            )
        nums = self._values(ln, name, values)
        self.frame_names.append(name)
        self.frame_counts.append(len(values))
        r = self.rows.n - 1
        if name == "root":
            if len(nums) != len(self.root_cols):
                raise AmcError(self.path, ln, f"root has {len(self.root_cols)} values "
                                              f"({' '.join(self.skel.root_order)}), got {len(nums)}")
            for v, (is_t, k) in zip(nums, self.root_cols, strict=False):
                if is_t:
                    self.rows.root[r, k] = v
                else:
                    self.rows.dofs[r, k] = v * _TO_RAD if self.degrees else v
            return
        sl = self.slices.get(name)
        if sl is None:
            if name in self.asf_names:
                if name not in self.warned:
                    self.warned.add(name)
                    self.warnings.append(f"{self.path}:{ln}: bone {name!r} is not in the skeleton's hierarchy; ignored")
                return
            raise AmcError(self.path, ln, f"bone {name[:40]!r} is not in skeleton {self.skel.name or self.skel.path!r}")
        count = sl.stop - sl.start
        if len(nums) != count:
            tokens = " ".join(self.skel.dof_tokens[self.skel.index(name)]) or "none"
            raise AmcError(self.path, ln, f"bone {name!r} has {count} dofs ({tokens}), got {len(nums)} values")
        if count:
            vals = np.asarray(nums)
            if self.degrees:
                vals = np.where(self.skel.layout.kind[sl] <= int(DofKind.RZ), vals * _TO_RAD, vals)
            self.rows.dofs[r, sl] = vals

    def _values(self, ln: int, name: str, values: list[str]) -> list[float]:
        """The numbers of a bone line: ASCII, finite, within the bounds."""
        try:
            if _NOT_NUMBER_CHAR.search("".join(values)):
                raise ValueError
            nums = [float(v) for v in values]
        except ValueError:
            for v in values:
                if v.lower().lstrip("+-") in ("inf", "infinity", "nan"):
                    raise AmcError(self.path, ln, f"bone {name[:40]!r}: non-finite value {v!r}") from None
                parse_float(v, self.path, ln, AmcError, f"bone {name[:40]!r}")
            raise AssertionError("unreachable: parse_float raises for the bad token") from None  # pragma: no cover
        for v in nums:
            if not math.isfinite(v):
                raise AmcError(self.path, ln, f"bone {name[:40]!r}: non-finite value")
            if out_of_range(v):
                raise AmcError(self.path, ln, range_message(f"bone {name[:40]!r}: value", v))
        return nums
