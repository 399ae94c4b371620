"""Acclaim AMC (motion file) <-> :class:`Motion`, against a compiled :class:`Skeleton`.

Reading: ``:FULLY-SPECIFIED``, ``:DEGREES``/``:RADIANS`` (default: the ASF's angle unit),
``#`` header lines, bones in any order within a frame, CRLF and tabs, exponents such as
``1.9e-014``. A bone missing from a frame keeps zero dofs; a missing root keeps the ASF
``position``/``orientation``. Bones that the ASF lists but whose hierarchy leaves out are
ignored with a warning. Frame numbers must count up by one from the first.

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
from ikpose.formats.asf import AsfSkeleton
from ikpose.formats.textio import atomic_write_text, decode_text, read_text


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


def _angle_unit_and_names(skel: Skeleton) -> tuple[bool, set[str]]:
    """Whether the skeleton file's angles are degrees, and every bone name it lists (also
    those its hierarchy leaves out). Skeletons from other formats: degrees, their bones."""
    src = skel.source
    if isinstance(src, AsfSkeleton):
        return src.units.degrees, {b.name for b in src.bones}
    return True, set(skel.names[1:])


def load_amc(path: str | os.PathLike, skel: Skeleton) -> Motion:
    """Read an AMC file for ``skel``. Raises :class:`AmcError`."""
    return parse_amc(read_text(path, AmcError), skel, path=str(path))


def parse_amc(text: str | bytes, skel: Skeleton, *, path: str = "<string>") -> Motion:
    """Parse AMC text (or bytes) for ``skel``. Raises :class:`AmcError` naming the line."""
    if isinstance(text, bytes):
        text = decode_text(text, path, AmcError)
    lines = text.splitlines()
    degrees, asf_names = _angle_unit_and_names(skel)
    header: list[str] = []
    warnings: list[str] = []
    warned: set[str] = set()
    root_cols = skel.root_columns()
    slices = {skel.names[b]: skel.dof_slice(b) for b in range(1, skel.n_bones)}
    n_dofs = skel.n_dofs
    frame_numbers: list[int] = []
    roots: list[np.ndarray] = []
    dof_rows: list[np.ndarray] = []
    root = dofs = None
    seen: set[str] = set()
    frame_line = 0
    to_rad = math.pi / 180.0

    def finish_frame() -> None:
        if root is not None:
            roots.append(root)
            dof_rows.append(dofs)

    for ln, raw in enumerate(lines, start=1):
        hash_at = raw.find("#")
        if hash_at >= 0:
            if not frame_numbers and raw.lstrip().startswith("#"):
                header.append(raw.strip())
            raw = raw[:hash_at]
        toks = raw.split()
        if not toks:
            continue
        head = toks[0]
        if head.startswith(":"):
            if frame_numbers:
                raise AmcError(path, ln, f"keyword {head!r} after the first frame")
            key = head.upper()
            if key == ":DEGREES":
                degrees = True
            elif key == ":RADIANS":
                degrees = False
            elif key != ":FULLY-SPECIFIED":
                warnings.append(f"{path}:{ln}: unknown keyword {head!r} ignored")
            continue
        if len(toks) == 1 and (head.isdigit() or (head[0] in "+-" and head[1:].isdigit())):
            number = int(head)
            if frame_numbers and number != frame_numbers[-1] + 1:
                raise AmcError(path, ln, f"frame {number} out of sequence (expected {frame_numbers[-1] + 1})")
            finish_frame()
            frame_numbers.append(number)
            root = np.array(skel.rest.root_translation, dtype=float)
            dofs = np.zeros(n_dofs)
            dofs[: len(skel.dof_tokens[0])] = skel.rest.dofs[: len(skel.dof_tokens[0])]
            seen = set()
            frame_line = ln
            continue
        if root is None:
            raise AmcError(path, ln, f"expected a frame number before {head!r}")
        name = head
        if name in seen:
            raise AmcError(path, ln, f"bone {name!r} given twice in the frame that starts on line {frame_line}")
        seen.add(name)
        values = toks[1:]
        try:
            nums = [float(v) for v in values]
        except ValueError:
            bad = next(v for v in values if not _is_float(v))
            raise AmcError(path, ln, f"bone {name!r}: {bad!r} is not a number") from None
        if not all(math.isfinite(v) for v in nums):
            raise AmcError(path, ln, f"bone {name!r}: non-finite value")
        if name == "root":
            if len(nums) != len(root_cols):
                raise AmcError(path, ln, f"root has {len(root_cols)} values ({' '.join(skel.root_order)}), got {len(nums)}")
            for v, (is_t, k) in zip(nums, root_cols):
                if is_t:
                    root[k] = v
                else:
                    dofs[k] = v * to_rad if degrees else v
            continue
        sl = slices.get(name)
        if sl is None:
            if name in asf_names:
                if name not in warned:
                    warned.add(name)
                    warnings.append(f"{path}:{ln}: bone {name!r} is not in the skeleton's hierarchy; ignored")
                continue
            raise AmcError(path, ln, f"bone {name!r} is not in skeleton {skel.name or skel.path!r}")
        count = sl.stop - sl.start
        if len(nums) != count:
            tokens = " ".join(skel.dof_tokens[skel.index(name)]) or "none"
            raise AmcError(path, ln, f"bone {name!r} has {count} dofs ({tokens}), got {len(nums)} values")
        if count:
            vals = np.asarray(nums)
            if degrees:
                vals = np.where(_angle_mask(skel, sl), vals * to_rad, vals)
            dofs[sl] = vals
    finish_frame()
    if not frame_numbers:
        raise AmcError(path, None, "no frames (empty or truncated AMC file)")
    poses = Pose(np.asarray(roots).reshape(-1, 3), np.asarray(dof_rows).reshape(-1, n_dofs))
    return Motion(path, np.asarray(frame_numbers, dtype=np.int64), poses, degrees, tuple(header), tuple(warnings))


def _is_float(v: str) -> bool:
    try:
        float(v)
        return True
    except ValueError:
        return False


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
    for number, r, d in zip(frame_numbers, rt, dofs):
        root, bones = pose_values(skel, Pose(r, d))
        out.append(str(int(number)))
        out.append("root " + " ".join(_num(v) for v in root))
        out.extend(f"{name} " + " ".join(_num(v) for v in vals) for name, vals in bones.items())
    return "\n".join(out) + "\n"


def _num(v: float) -> str:
    """15 significant digits: reading back gives the value to within an ulp or two, and a
    value read from a file (0.489518, through radians and back) prints as it was."""
    return format(v, ".15g")


def save_amc(path: str | os.PathLike, skel: Skeleton, poses: Pose, **kwargs) -> None:
    """Write :func:`format_amc` output atomically (temporary file, then rename)."""
    atomic_write_text(path, format_amc(skel, poses, **kwargs))
