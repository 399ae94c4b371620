"""``ikpose compare``: a report comparing every IK solver on the same problems.

Writes ``report.md``, ``report.html`` (same content), PNG figures and ``results.json``
(every number, raw) into ``--out DIR/``. See :mod:`ikpose.jobs.report` for what is measured. With
Blender on PATH (or ``--blender PATH``) the report has a DCC section: Blender's own IK on the
same problems (:mod:`ikpose.jobs.report.dcc`).
"""

from __future__ import annotations

import argparse
import re
import sys

from ikpose.cli.common import add_skeleton_argument, check_out, load_inputs
from ikpose.errors import UsageError
from ikpose.formats.textio import check_folder, write_folder
from ikpose.jobs.progress import Progress
from ikpose.solvers.methods import method_keys

#: what a report folder holds (an existing folder with anything else is not replaced)
REPORT_FILES = re.compile(r"report\.(?:md|html)|results\.json|[A-Za-z0-9_.-]+\.png")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_skeleton_argument(parser, optional=True)
    parser.add_argument("--effector", action="append", default=[], metavar="BONE", nargs="+",
                        help="effectors to test (default: a hand, a foot and the head)")
    parser.add_argument("--targets", type=int, default=100, metavar="N",
                        help="random reachable targets per effector (default 100)")
    parser.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    parser.add_argument("--solvers", default=None, metavar="A,B,...",
                        help=f"methods to compare (default every one: {','.join(method_keys())})")
    parser.add_argument("--max-iterations", type=int, default=100, metavar="N", help="iteration cap (default 100)")
    parser.add_argument("--drag-steps", type=int, default=90, metavar="N", help="steps of the drag path (default 90)")
    parser.add_argument("--no-pictures", action="store_true", help="skip the offscreen pictures (no GL needed)")
    parser.add_argument("--blender", default=None, metavar="PATH",
                        help="Blender executable for the DCC section (default: blender on PATH, if any)")
    parser.add_argument("--no-dcc", action="store_true", help="no DCC section (do not run Blender)")
    parser.add_argument("--dcc-targets", type=int, default=None, metavar="N",
                        help="targets per DCC problem (default: --targets, at most 50)")
    parser.add_argument("--no-posing", action="store_true",
                        help="no posing section (the posing tasks with and without the posing aids)")
    parser.add_argument("--quiet", action="store_true", help="no progress output")
    parser.add_argument("--out", required=True, metavar="DIR/", help="output directory (created)")


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from ikpose.jobs.report.document import write_report
    from ikpose.jobs.report.experiments import CompareConfig, run_comparison
    from ikpose.solvers.methods import get_method

    if args.targets < 1 or args.targets > 100000:
        raise UsageError(f"--targets must be 1..100000, not {args.targets}")
    if args.max_iterations < 1:
        raise UsageError(f"--max-iterations must be >= 1, not {args.max_iterations}")
    if args.drag_steps < 2:
        raise UsageError(f"--drag-steps must be >= 2, not {args.drag_steps}")
    if args.dcc_targets is not None and not 1 <= args.dcc_targets <= 10000:
        raise UsageError(f"--dcc-targets must be 1..10000, not {args.dcc_targets}")
    blender, note = None, ""
    if args.no_dcc:
        note = "This run has no DCC comparison (`--no-dcc`)."
    else:
        from ikpose.jobs.blender.runner import find_blender

        blender = find_blender(args.blender)  # BlenderError (exit 2) for a --blender that is not there
        if blender is None:
            note = "No Blender was found on PATH, so this run has no DCC comparison (`--blender PATH` names one)."
    methods = []
    if args.solvers:
        methods = [n.strip() for n in args.solvers.split(",") if n.strip()]
        try:
            methods = [get_method(n).key for n in methods]
        except Exception as exc:
            raise UsageError(str(exc)) from None
        if len(set(methods)) != len(methods):
            raise UsageError(f"--solvers names a method twice: {args.solvers}")
    check_out(args.out, args=args, folder=True)
    out = Path(args.out)
    check_folder(out, REPORT_FILES)  # a new folder, or an earlier report's: before the work
    loaded = load_inputs(args)
    skel = loaded.skeleton
    effectors = [b for group in args.effector for b in group]
    for e in effectors:
        skel.index(e)
    config = CompareConfig(
        posing=not args.no_posing,
        effectors=effectors,
        targets=args.targets,
        seed=args.seed,
        methods=methods,
        max_iterations=args.max_iterations,
        drag_steps=args.drag_steps,
        blender=blender,
        dcc_targets=args.dcc_targets,
        dcc_note=note,
    )
    bar = None

    def progress(done, total, what):
        nonlocal bar
        if args.quiet:
            return
        if bar is None:
            bar = Progress(total, "compare", unit="runs")
        bar.update(done)

    res = run_comparison(skel, config, progress=progress)
    if bar is not None:
        bar.finish()
    # written whole into a folder beside it, then swapped in: two runs into one --out never mix
    write_folder(out, lambda tmp: write_report(skel, res, tmp, config, pictures=not args.no_pictures), REPORT_FILES)
    if not args.quiet:
        for e, er in res["effectors"].items():
            row = ", ".join(f"{k} {100 * m['summary']['success_rate']:.0f}%" for k, m in er["methods"].items())
            print(f"{e}: {row}", file=sys.stderr)
    print(f"wrote {out / 'report.md'} and {out / 'report.html'}")
    return 0
