"""``ikpose bake ANIM.json --out OUT.amc|OUT.bvh [--json]``: every frame of the animation's
range with its keys, layers and constraints applied, written as a motion; a one-line summary,
or with ``--json`` ``{"frames", "fps", "time_ms", "constraints": [{"bone", "kind", "frames",
"max_slip"}]}`` (slip in raw units: how far a planted or goal bone ever is from its target)."""

from __future__ import annotations

import argparse
from pathlib import Path

from ikpose.cli.common import check_out, print_json


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("animation", type=Path, help="animation file (.json, docs/animation.md)")
    parser.add_argument("--out", required=True, metavar="OUT.amc|OUT.bvh", help="the baked motion")
    parser.add_argument("--json", action="store_true", help="print the summary as JSON")


def run(args: argparse.Namespace) -> int:
    from ikpose.anim import bake, load_animation
    from ikpose.jobs.anim_export import check_suffix, write_baked

    check_suffix(args.out)
    check_out(args.out)
    anim = load_animation(args.animation)
    args.warnings = list(anim.warnings)
    baked = bake(anim)
    write_baked(baked, args.out)
    if args.json:
        print_json({"frames": int(anim.n_frames), "fps": anim.fps, "time_ms": baked.time_ms,
                    "constraints": [s.json() for s in baked.slips]})
        return 0
    slip = max((s.max_slip for s in baked.slips), default=0.0)
    print(f"wrote {args.out}: {anim.n_frames} frames ({anim.first}..{anim.last}) at {anim.fps:g} fps, "
          f"{len(anim.keys)} keys, {len(anim.constraints)} constraints (max slip {slip:.3g} units) "
          f"in {baked.time_ms:.0f} ms")
    return 0
