"""``ikpose info SKELETON.asf``: the bone tree with dofs and limits, and the units."""

from __future__ import annotations

import argparse
import math

import numpy as np

from ikpose.cli.common import add_skeleton_argument, load_inputs, print_json
from ikpose.core.fk import forward_kinematics
from ikpose.core.skeleton import DofKind


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_skeleton_argument(parser, optional=True)
    parser.add_argument("--json", action="store_true", help="print a JSON object instead of the tree")


def _limit_text(kind: int, lo: float, hi: float) -> str:
    def one(v: float) -> str:
        if math.isinf(v):
            return "-inf" if v < 0 else "inf"
        return f"{math.degrees(v):g}" if DofKind(kind).is_rotation else f"{v:g}"

    return f"{one(lo)}..{one(hi)}"


def run(args: argparse.Namespace) -> int:
    skel = load_inputs(args).skeleton
    asf = skel.source
    lay = skel.layout
    if args.json:
        print_json({
            "path": skel.path, "name": skel.name, "version": asf.version,
            "units": {"mass": asf.units.mass, "length": asf.units.length, "angle": asf.units.angle,
                      "metres_per_unit": skel.metres_per_unit},
            "root_order": list(skel.root_order),
            "bones": [{
                "name": skel.names[b], "parent": skel.names[skel.parents[b]] if b else None,
                "length": float(skel.lengths[b]), "direction": skel.directions[b].tolist(),
                "dofs": list(skel.dof_tokens[b]),
                "limits_deg": [[math.degrees(v) if DofKind(lay.kind[d]).is_rotation else v for v in skel.limits[d]]
                               for d in range(skel.dof_slice(b).start, skel.dof_slice(b).stop)],
            } for b in skel.file_order],
            "warnings": list(asf.warnings),
        })
        return 0
    print(f"{skel.path}: {skel.name or '(unnamed)'}  version {asf.version or '?'}")
    print(f"units: mass {asf.units.mass:g}, length {asf.units.length:g}, angle {asf.units.angle}"
          f"  (1 raw unit = {skel.metres_per_unit:.6g} m by the CMU rule)")
    ends = np.ptp(forward_kinematics(skel, skel.rest_pose()).ends, axis=0)
    print(f"{skel.n_bones} bones, {skel.n_dofs} dofs; rest-pose extent x {ends[0]:.4g}, y {ends[1]:.4g}, z {ends[2]:.4g}")
    print(f"root order: {' '.join(skel.root_order)}")
    # depth-first listing without recursion
    stack = [(0, 0)]
    while stack:
        b, depth = stack.pop()
        sl = skel.dof_slice(b)
        dofs = "  ".join(f"{DofKind(lay.kind[d]).token}[{_limit_text(lay.kind[d], *skel.limits[d])}]"
                         for d in range(sl.start, sl.stop)) or "-"
        length = "" if b == 0 else f"  length {skel.lengths[b]:.4g}"
        print(f"{'  ' * depth}{skel.names[b]}{length}  dofs: {dofs}")
        for c in reversed(skel.children(b).tolist()):
            stack.append((c, depth + 1))
    for w in asf.warnings:
        print(f"warning: {w}")
    return 0
