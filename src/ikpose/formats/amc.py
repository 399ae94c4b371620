"""Acclaim AMC (motion file) <-> :class:`Motion`, against a compiled :class:`Skeleton`.

Reading (:mod:`ikpose.formats.amc_parse`: the grammar, into preallocated arrays, the file
read a piece at a time): ``:FULLY-SPECIFIED``, ``:DEGREES``/``:RADIANS`` (default: the
ASF's angle unit), ``#`` header lines, bones in any order within a frame, CRLF and tabs,
exponents such as ``1.9e-014``, a UTF-8 BOM. A bone missing from a frame keeps zero dofs; a
missing root keeps the ASF ``position``/``orientation``. Bones that the ASF lists but whose
hierarchy leaves out are ignored with a warning. Frame numbers must count up by one from
the first; numbers are ASCII and bounded; a file cut short in its last frame is refused.
:func:`load_amc_frame` reads only as far as the frame asked for.

Writing produces ``#!OML:ASF`` + ``:FULLY-SPECIFIED`` + ``:DEGREES``, then per frame the
root in its ``order`` and every bone with dofs in ASF file order, with values printed to
15 significant digits, so reading back gives the same numbers to within 1e-15.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np

from ikpose.core.skeleton import DofKind, Pose, Skeleton
from ikpose.errors import AmcError
from ikpose.formats.amc_parse import AmcReader
from ikpose.formats.textio import atomic_write_text, decode_text, feed_text


@dataclass(frozen=True, eq=False)
class Motion:
    """Frames of a motion. ``poses`` is batched: ``root_translation (F, 3)``, ``dofs (F, n_dofs)``."""

    path: str
    frame_numbers: np.ndarray  # (F,) int, as written in the file
    poses: Pose
    degrees: bool
    header: tuple[str, ...] = ()
    warnings: tuple[str, ...] = ()

    def __len__(self) -> int:
        return len(self.frame_numbers)

    def pose_at(self, frame_number: int) -> Pose:
        """The pose of the frame numbered ``frame_number`` in the file (often 1-based)."""
        if len(self) == 0:
            raise IndexError(f"{self.path}: the motion has no frames")
        k = int(frame_number) - int(self.frame_numbers[0])
        if not 0 <= k < len(self):
            raise IndexError(
                f"{self.path}: no frame {frame_number}; frames run {self.frame_numbers[0]}..{self.frame_numbers[-1]}"
            )
        return self.poses[k].copy()


def _angle_mask(skel: Skeleton, sl: slice) -> np.ndarray:
    return skel.layout.kind[sl] <= int(DofKind.RZ)


def load_amc(path: str | os.PathLike, skel: Skeleton) -> Motion:
    """Read an AMC file for ``skel``, a piece at a time (memory: the frames' arrays, not the
    text). Raises :class:`AmcError`."""
    reader, at_end = feed_text(path, AmcError, lambda size: AmcReader(skel, str(path), size_hint=size))
    return _motion(reader, at_end)


def load_amc_frame(path: str | os.PathLike, skel: Skeleton, frame: int | None = None) -> tuple[Motion, Pose, int]:
    """Read an AMC only as far as frame number ``frame`` (default: the first frame), keeping
    no frame before it: ``(motion, pose, number)``, where ``motion`` holds that frame (and
    maybe a few after it), not the whole file. A frame the file does not have is an
    :class:`IndexError` naming the frames it does have (the whole file is read to say so)."""
    def reader(size: int) -> AmcReader:
        return AmcReader(skel, str(path), size_hint=size, stop_after=None if frame is None else int(frame),
                         first_only=frame is None)

    r, at_end = feed_text(path, AmcError, reader)
    motion = _motion(r, at_end)
    if frame is None:
        assert r.first_number is not None  # finish() (in _motion) raised when the file has no frame
        number = r.first_number
    else:
        number = int(frame)
    if not (len(motion) and motion.frame_numbers[0] <= number <= motion.frame_numbers[-1]):
        raise IndexError(f"{path}: no frame {number}; frames run {r.first_number}..{r.last_number}")
    return motion, motion.pose_at(number), number


def parse_amc(text: str | bytes, skel: Skeleton, *, path: str = "<string>") -> Motion:
    """Parse AMC text (or bytes) for ``skel``. Raises :class:`AmcError` naming the line."""
    if isinstance(text, bytes):
        text = decode_text(text, path, AmcError)
    reader = AmcReader(skel, path, size_hint=len(text))
    reader.feed(text.removeprefix("\ufeff"))
    return _motion(reader)


def _motion(reader: AmcReader, at_end: bool = True) -> Motion:
    numbers, root, dofs = reader.finish(at_end)
    return Motion(reader.path, numbers, Pose(root, dofs), reader.degrees, tuple(reader.header), tuple(reader.warnings))


def pose_values(skel: Skeleton, pose: Pose) -> tuple[list[float], dict[str, list[float]]]:
    """A single pose as AMC numbers: root values in ``order`` and, per bone with dofs in file
    order, its values (degrees for rotations, raw units otherwise)."""
    dofs = np.asarray(pose.dofs, dtype=float)
    rt = np.asarray(pose.root_translation, dtype=float)
    root = [float(rt[k]) if is_t else math.degrees(float(dofs[k])) for is_t, k in skel.root_columns()]
    bones: dict[str, list[float]] = {}
    for b in skel.file_order[1:]:
        sl = skel.dof_slice(b)
        if sl.stop == sl.start:
            continue
        vals = dofs[sl]
        vals = np.where(_angle_mask(skel, sl), np.degrees(vals), vals)
        bones[skel.names[b]] = [float(v) for v in vals]
    return root, bones


def pose_json(skel: Skeleton, pose: Pose) -> dict:
    """``{"root": [values in root order], "bones": {name: [degrees in ASF dof order]}}``
    (the pose object of the CLI's ``--json`` output and the GUI's state file)."""
    root, bones = pose_values(skel, pose)
    return {"root": root, "bones": bones}


def pose_from_json(skel: Skeleton, obj: dict) -> Pose:
    """The pose of a :func:`pose_json` object (the inverse: degrees back to radians); a bone
    it leaves out keeps its rest values."""
    pose = skel.rest_pose()
    rt = np.asarray(pose.root_translation, dtype=float).copy()
    dofs = np.asarray(pose.dofs, dtype=float).copy()
    for (is_t, k), v in zip(skel.root_columns(), obj.get("root", []), strict=False):
        if is_t:
            rt[k] = float(v)
        else:
            dofs[k] = math.radians(float(v))
    for name, vals in obj.get("bones", {}).items():
        sl = skel.dof_slice(skel.index(name))
        v = np.asarray(vals, dtype=float)
        dofs[sl] = np.where(_angle_mask(skel, sl), np.radians(v), v)
    return Pose(rt, dofs)


def format_amc(skel: Skeleton, poses: Pose, *, frame_numbers=None, comment: str | None = None) -> str:
    """AMC text (degrees) for a single pose (``dofs (n_dofs,)``) or frames (``(F, n_dofs)``)."""
    dofs = np.asarray(poses.dofs, dtype=float)
    rt = np.asarray(poses.root_translation, dtype=float)
    if dofs.ndim == 1:
        dofs, rt = dofs[None], rt[None]
    if frame_numbers is None:
        frame_numbers = range(1, len(dofs) + 1)
    out = [f"#!OML:ASF {os.path.basename(skel.path) if skel.path else skel.name}"]
    if comment:
        out.extend(f"# {line}" for line in comment.splitlines())
    out += [":FULLY-SPECIFIED", ":DEGREES"]
    values, template = _frame_table(skel, rt, dofs)
    out.extend(template % (int(number), *row) for number, row in zip(frame_numbers, values.tolist(), strict=False))
    return "\n".join(out) + "\n"


def _frame_table(skel: Skeleton, rt: np.ndarray, dofs: np.ndarray) -> tuple[np.ndarray, str]:
    """``(values (F, n), template)``: every frame's AMC numbers (as :func:`pose_values` gives
    them) in one array, and the ``%`` template of one frame's lines (``%.15g``: the same
    digits as :func:`_num`), so a long clip is written without a Python loop per value."""
    cols = [rt[:, k] if is_t else np.degrees(dofs[:, k]) for is_t, k in skel.root_columns()]
    lines = ["%d", "root" + " %.15g" * len(cols)]
    for b in skel.file_order[1:]:
        sl = skel.dof_slice(b)
        if sl.stop == sl.start:
            continue
        vals = np.where(_angle_mask(skel, sl), np.degrees(dofs[:, sl]), dofs[:, sl])
        cols.extend(vals.T)
        lines.append(skel.names[b].replace("%", "%%") + " %.15g" * (sl.stop - sl.start))
    table = np.stack(cols, axis=1) if cols else np.zeros((len(dofs), 0))
    return table, "\n".join(lines)


def _num(v: float) -> str:
    """15 significant digits: reading back gives the value to within an ulp or two, and a
    value read from a file (0.489518, through radians and back) prints as it was."""
    return format(v, ".15g")


def save_amc(path: str | os.PathLike, skel: Skeleton, poses: Pose, **kwargs) -> None:
    """Write :func:`format_amc` output atomically (temporary file, then rename)."""
    atomic_write_text(path, format_amc(skel, poses, **kwargs))
