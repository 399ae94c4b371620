"""``ikpose info ANIM.json``: what an animation file holds (the skeleton, the base clip, the
range and fps, every key and constraint), as text or ``--json``."""

from __future__ import annotations

import argparse
from pathlib import Path

from ikpose.cli.common import print_json


def is_animation(path) -> bool:
    """Whether ``path`` names an animation file (``.json``)."""
    return path is not None and Path(str(path)).suffix.lower() == ".json"


def summary(anim) -> dict:
    """The JSON summary of an :class:`~ikpose.anim.Animation`."""
    return {"skeleton": anim.skeleton_path, "base": anim.base_path, "fps": anim.fps,
            "frames": [anim.first, anim.last], "n_frames": anim.n_frames,
            "keys": [{"frame": k.frame, "interpolation": k.interpolation.value, "blend": k.blend,
                      "bones": None if k.bones is None else sorted(k.bones)} for k in anim.keys],
            "constraints": [{"kind": c.kind.value, "bone": c.bone, "frames": list(c.frames), "blend": c.blend}
                            for c in anim.constraints],
            "warnings": list(anim.warnings)}


def run_animation(args: argparse.Namespace) -> int:
    from ikpose.anim import load_animation

    anim = load_animation(args.skeleton)
    s = summary(anim)
    if args.json:
        print_json(s)
        return 0
    print(f"{args.skeleton}: {anim.n_frames} frames ({anim.first}..{anim.last}) at {anim.fps:g} fps "
          f"({anim.n_frames / anim.fps:.2f} s)")
    print(f"skeleton: {anim.skeleton_path}  ({anim.skeleton.n_bones} bones, {anim.skeleton.n_dofs} dofs)")
    print(f"base: {anim.base_path or 'none (the keys alone)'}")
    print(f"keys: {len(anim.keys)}")
    for k in s["keys"]:
        what = "whole pose" if k["bones"] is None else ", ".join(k["bones"])
        print(f"  frame {k['frame']}: {k['interpolation']}, blend {k['blend']}, {what}")
    print(f"constraints: {len(anim.constraints)}")
    for c in s["constraints"]:
        print(f"  {c['kind']} {c['bone']}: frames {c['frames'][0]}..{c['frames'][1]}, blend {c['blend']}")
    for w in anim.warnings:
        print(f"warning: {w}")
    return 0
