"""``ikpose info SKELETON.asf|.bvh``: the bone tree with dofs and limits, and the units;
``ikpose info ANIM.json``: an animation's skeleton, base, range, keys and constraints."""

from __future__ import annotations

import argparse
import math

import numpy as np

from ikpose.cli.common import add_skeleton_argument, load_inputs, print_json
from ikpose.core.fk import forward_kinematics
from ikpose.core.skeleton import DofKind
from ikpose.errors import cut_long

#: the deepest indentation of the bone tree, in levels
MAX_INDENT = 40


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_skeleton_argument(parser, optional=True)
    parser.add_argument("--json", action="store_true", help="print a JSON object instead of the tree")


def _limit_text(kind: int, lo: float, hi: float) -> str:
    def one(v: float) -> str:
        if math.isinf(v):
            return "-inf" if v < 0 else "inf"
        return f"{math.degrees(v):g}" if DofKind(kind).is_rotation else f"{v:g}"

    return f"{one(lo)}..{one(hi)}"


def _file_facts(skel) -> dict:
    """Format, version, units and warnings of the file the skeleton was read from."""
    from ikpose.formats.bvh_skeleton import BvhSource

    src = skel.source
    if isinstance(src, BvhSource):
        return {"format": "bvh", "version": None, "warnings": list(src.warnings), "frames": src.bvh.n_frames,
                "frame_time": src.bvh.frame_time,
                "units": {"mass": None, "length": None, "angle": "deg", "metres_per_unit": skel.metres_per_unit}}
    return {"format": "asf", "version": src.version, "warnings": list(src.warnings),
            "units": {"mass": src.units.mass, "length": src.units.length, "angle": src.units.angle,
                      "metres_per_unit": skel.metres_per_unit}}


def run(args: argparse.Namespace) -> int:
    from ikpose.cli.anim_info import is_animation, run_animation

    if is_animation(args.skeleton):
        return run_animation(args)
    skel = load_inputs(args).skeleton
    facts = _file_facts(skel)
    units = facts["units"]
    lay = skel.layout
    if args.json:
        print_json({
            "path": skel.path, "name": skel.name, "version": facts["version"], "format": facts["format"],
            "units": units,
            "root_order": list(skel.root_order),
            "bones": [{
                "name": skel.names[b], "parent": skel.names[skel.parents[b]] if b else None,
                "length": float(skel.lengths[b]), "direction": skel.directions[b].tolist(),
                "dofs": list(skel.dof_tokens[b]),
                "limits_deg": [[math.degrees(v) if DofKind(lay.kind[d]).is_rotation else v for v in skel.limits[d]]
                               for d in range(skel.dof_slice(b).start, skel.dof_slice(b).stop)],
            } for b in skel.file_order],
            "warnings": facts["warnings"],
        } | ({"frames": facts["frames"], "frame_time": facts["frame_time"]} if "frames" in facts else {}))
        return 0
    if facts["format"] == "bvh":
        print(f"{skel.path}: BVH, root {skel.name}, {facts['frames']} frames at {facts['frame_time']:g} s")
        print(f"units: not stated in BVH; guessed 1 unit = {skel.metres_per_unit:g} m from the height")
    else:
        print(f"{skel.path}: {skel.name or '(unnamed)'}  version {facts['version'] or '?'}")
        print(f"units: mass {units['mass']:g}, length {units['length']:g}, angle {units['angle']}"
              f"  (1 raw unit = {skel.metres_per_unit:.6g} m by the CMU rule)")
    ends = np.ptp(forward_kinematics(skel, skel.rest_pose()).ends, axis=0)
    print(
        f"{skel.n_bones} bones, {skel.n_dofs} dofs; rest-pose extent x {ends[0]:.4g}, y {ends[1]:.4g}, z {ends[2]:.4g}"
    )
    print(f"root order: {' '.join(skel.root_order)}")
    # depth-first listing without recursion
    stack = [(0, 0)]
    while stack:
        b, depth = stack.pop()
        sl = skel.dof_slice(b)
        dofs = "  ".join(f"{DofKind(lay.kind[d]).token}[{_limit_text(lay.kind[d], *skel.limits[d])}]"
                         for d in range(sl.start, sl.stop)) or "-"
        length = "" if b == 0 else f"  length {skel.lengths[b]:.4g}"
        # indentation shows the depth up to MAX_INDENT levels, then says it (a 10k-deep chain
        # would print 100 MB of spaces); a long name is cut
        indent = "  " * depth if depth <= MAX_INDENT else "  " * MAX_INDENT + f"[depth {depth}] "
        print(f"{indent}{cut_long(skel.names[b])}{length}  dofs: {dofs}")
        for c in reversed(skel.children(b).tolist()):
            stack.append((c, depth + 1))
    for w in facts["warnings"]:
        print(f"warning: {w}")
    return 0
