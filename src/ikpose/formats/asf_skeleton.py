"""Compile a parsed Acclaim ASF (:class:`~ikpose.formats.asf.AsfSkeleton`) into the core
:class:`~ikpose.core.skeleton.Skeleton`: bones breadth-first from the root, axis matrices,
dof tables (through :func:`~ikpose.core.skeleton.dof_layout`), limits in radians, the rest
pose from the root's ``position``/``orientation``, and metres by the CMU rule. Refuses
skeletons whose sizes are out of :mod:`~ikpose.formats.bounds` (a bone 1e51 long, a root
at 1e308), naming the line.
"""

from __future__ import annotations

import math

import numpy as np

from ikpose.core.rotations import axis_values_matrix, matrix_to_euler
from ikpose.core.skeleton import Pose, Skeleton, dof_layout
from ikpose.errors import AsfError
from ikpose.formats.asf import ROOT_NAME, AsfSkeleton, load_asf
from ikpose.formats.bounds import MAX_COORDINATE, MIN_EXTENT, out_of_range, range_message

#: CMU's rule: raw values are inches times the ``:units length`` value
INCH_IN_METRES = 0.0254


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
        if out_of_range(b.length):
            raise AsfError(asf.path, b.line, range_message(f"bone {b.name!r}: length", b.length))
        directions[i] = b.direction
        lengths[i] = b.length
        C[i] = axis_values_matrix([to_rad(a) for a in b.axis], b.axis_order)
        dof_tokens.append(b.dofs)
        for tok, (lo_, hi_) in zip(b.dofs, b.limits, strict=False):
            if tok.startswith("r"):
                limits.append((to_rad(lo_) if math.isfinite(lo_) else lo_, to_rad(hi_) if math.isfinite(hi_) else hi_))
            else:
                limits.append((lo_, hi_))
    _check_extent(asf, lengths)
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
    arrays = [
        np.asarray(parents, dtype=np.int64),
        directions,
        lengths,
        C,
        C_inv,
        np.asarray(limits, dtype=float).reshape(-1, 2),
    ]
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
        metres_per_unit=INCH_IN_METRES / asf.units.length,
        source=asf,
    )


def _check_extent(asf: AsfSkeleton, lengths: np.ndarray) -> None:
    """The root position and the sum of the bone lengths (the farthest any bone end can be from
    the root) within :mod:`~ikpose.formats.bounds`."""
    for c in asf.root.position:
        if out_of_range(c):
            raise AsfError(asf.path, asf.root.line, range_message("root position", c))
    total = float(np.sum(lengths))
    if out_of_range(total):
        raise AsfError(asf.path, None, f"the bones are {total:g} long end to end: out of range "
                                       f"(at most {MAX_COORDINATE:g} raw units; see the README's bounds)")
    if 0.0 < total < MIN_EXTENT:
        raise AsfError(asf.path, None, f"the bones are only {total:g} long end to end: too small "
                                       f"(at least {MIN_EXTENT:g} raw units, or all zero; see the README's bounds)")


def load_asf_skeleton(path) -> Skeleton:
    """Parse and compile an ASF file. Raises :class:`~ikpose.errors.AsfError`."""
    return compile_skeleton(load_asf(path))
