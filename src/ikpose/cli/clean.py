"""``ikpose clean IN.amc|IN.bvh|DIR --out OUT``: remove foot skate from a clip, or from every
clip of a folder.

One clip: ``--out OUT.amc|OUT.bvh`` the cleaned frames (AMC or BVH by the suffix), or
``--out OUT.json`` the animation file: the input clip as its base and a plant constraint per
contact (at the lock's point), for the GUI to show and a user to edit and bake. It prints
one line: contacts, sliding before -> after (mm per frame), the largest change of the joints
outside the legs, the hips' move; ``--json`` the same as an object; ``--dry-run`` only
detects the contacts. A folder: the folder runner (:mod:`ikpose.jobs.folder`), local
processes or a Dask cluster, a ``summary.csv``.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from ikpose.cli.folder_args import add_folder_arguments, run_folder_command
from ikpose.errors import UsageError

SUFFIXES = (".amc", ".bvh")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("input", type=Path, help="an .amc or .bvh clip, or a folder of them")
    parser.add_argument("--skeleton", type=Path, default=None, metavar="S.asf",
                        help="the ASF of an .amc (default: NN.asf beside NN_MM.amc, or the folder's one .asf)")
    parser.add_argument("--out", type=Path, default=None, metavar="OUT.amc|OUT.bvh|OUT.json|DIR",
                        help="where to write (OUT.json: the animation with its plant constraints)")
    parser.add_argument("--dry-run", action="store_true", help="detect the contacts only; write nothing")
    parser.add_argument("--json", action="store_true", help="print the result as one JSON object")
    parser.add_argument("--fps", type=float, default=None, help="frame rate (default: a BVH's own, else 120 as CMU)")
    parser.add_argument("--ground", type=float, default=None, metavar="Y",
                        help="the ground's height in file units (default: from the clip)")
    parser.add_argument("--blend", type=float, default=None, metavar="SECONDS",
                        help="fade of each foot lock in and out (default 0.1 s)")
    parser.add_argument("--max-hips", type=float, default=None, metavar="FRACTION",
                        help="largest move of the hips where a leg cannot reach, times the skeleton's height "
                             "(default 0.02)")
    parser.add_argument("--solver", choices=("locks", "bake"), default="locks",
                        help="locks: the clean-up's own foot-lock solve (the default); bake: the same locks as "
                             "plants of an animation, baked by the animation layer (slower; the hips stay)")
    add_folder_arguments(parser)


def settings(args: argparse.Namespace):
    from dataclasses import replace

    from ikpose.anim.cleanup import CleanSettings

    s = CleanSettings(solver=args.solver)
    for name in ("fps", "ground", "blend", "max_hips"):
        v = getattr(args, name)
        if v is not None and not math.isfinite(v):
            raise UsageError(f"--{name.replace('_', '-')} must be a finite number, not {v}")
    if args.fps is not None and not 0 < args.fps <= 10000:
        raise UsageError(f"--fps must be in (0, 10000], not {args.fps}")
    if args.ground is not None:
        s = replace(s, contacts=replace(s.contacts, ground=float(args.ground)))
    if args.blend is not None:
        s = replace(s, blend=float(args.blend))
    if args.max_hips is not None:
        s = replace(s, max_hips=float(args.max_hips))
    return s


def run(args: argparse.Namespace) -> int:
    clean = settings(args)
    if args.input.is_dir():
        if args.dry_run:
            raise UsageError("--dry-run is for one clip")
        return run_folder_command("clean", args, skeleton=args.skeleton, options={"settings": clean, "fps": args.fps})
    if args.input.suffix.lower() not in SUFFIXES:
        raise UsageError(f"{args.input}: expected an .amc or .bvh clip, or a folder")
    if not args.input.is_file():
        raise UsageError(f"{args.input}: no such file")
    if args.out is None and not args.dry_run:
        raise UsageError("--out OUT.amc|OUT.bvh is needed (or --dry-run)")
    out = None if args.dry_run else Path(args.out)
    if out is not None:
        if out.suffix.lower() not in SUFFIXES + (".json",):
            raise UsageError(f"--out must end in .amc, .bvh or .json, not {str(out)!r}")
        if not out.parent.is_dir():
            raise UsageError(f"--out: directory {str(out.parent)!r} does not exist")
        if out.resolve() == args.input.resolve():
            raise UsageError("--out must not be the input clip")
    return _one(args, clean, out)


def _one(args: argparse.Namespace, clean, out: Path | None) -> int:
    from ikpose.cli.common import print_json
    from ikpose.jobs.clip_tasks import Item, fps_of, load_clip
    from ikpose.jobs.folder import skeleton_for

    asf, why = (None, None) if args.input.suffix.lower() == ".bvh" else skeleton_for(args.input, args.skeleton)
    if why:
        raise UsageError(why)
    skel, motion = load_clip(Item(args.input.name, str(args.input), asf, str(out or "")))
    if motion is None or len(motion) == 0:
        raise UsageError(f"{args.input}: the motion has no frames")
    args.warnings = list(getattr(motion, "warnings", ()))
    fps = fps_of(motion, args.fps)
    if args.dry_run:
        return _dry(args, skel, motion, fps, clean)
    from ikpose.anim.cleanup import clean_clip

    res = clean_clip(skel, motion.poses, fps, clean)
    if out.suffix.lower() == ".json":
        from ikpose.anim.animfile import save_animation
        from ikpose.anim.cleanup import clean_animation

        save_animation(out, clean_animation(skel, motion, fps, res, skeleton_path=asf or str(args.input),
                                            base_path=str(args.input)))
    else:
        _write(out, skel, motion, res.poses, fps)
    s = res.summary()
    if args.json:
        print_json({"input": str(args.input), "out": str(out), "fps": fps, **s,
                    "stages_ms": {k: round(v, 2) for k, v in res.times.items()}})
        return 0
    mm = skel.metres_per_unit * 1000.0
    hips = (f"; hips moved on {s['hips_moved_frames']} frames, at most {s['hips_largest_move'] * mm:.1f} mm"
            if s["hips_moved_frames"] else "")
    print(f"{args.input.name}: {s['frames']} frames, {s['contacts']} contacts; sliding {s['sliding_before_mm']:.3f} -> "
          f"{s['sliding_after_mm']:.3f} mm/frame ({100 * s['reduction']:.0f}% less); largest change above the hips "
          f"{s['largest_other_change_deg']:.2f} deg (legs {s['largest_leg_change_deg']:.1f} deg){hips}; wrote {out}")
    return 0


def _dry(args, skel, motion, fps, clean) -> int:
    from ikpose.anim.cleanup import detect
    from ikpose.anim.contacts import point_positions
    from ikpose.anim.sliding import sliding_mm
    from ikpose.cli.common import print_json

    c = detect(skel, motion.poses, fps, clean)
    pos = point_positions(skel, motion.poses, c.points) if c.points else None
    slide = sliding_mm(pos, c.heights, c.down, skel.metres_per_unit) if c.points else 0.0
    numbers = [int(n) for n in motion.frame_numbers]
    contacts = [{"point": p.name, "bone": skel.names[p.bone], "frames": [[numbers[a], numbers[b]] for a, b in iv]}
                for p, iv in zip(c.points, c.intervals, strict=True)]
    if args.json:
        print_json({"input": str(args.input), "frames": len(numbers), "fps": fps, "ground": c.ground,
                    "contacts": c.count, "sliding_mm": round(slide, 4), "points": contacts})
        return 0
    per = ", ".join(f"{d['point']} {len(d['frames'])}" for d in contacts) or "no feet found"
    print(f"{args.input.name}: {len(numbers)} frames, {c.count} contacts ({per}); sliding {slide:.3f} mm/frame; "
          f"ground at {c.ground:.4g} file units (dry run: nothing written)")
    return 0


def _write(out: Path, skel, motion, poses, fps: float) -> None:
    from ikpose.formats.textio import atomic_write_text
    from ikpose.jobs.clip_tasks import cleaned_text

    atomic_write_text(out, cleaned_text(str(out), skel, motion, poses, fps))
