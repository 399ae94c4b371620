"""The options of a sub-command that runs over a folder (``clean``, ``export``, ``fk``)."""

from __future__ import annotations

import argparse
import sys

from ikpose.errors import UsageError


def add_folder_arguments(parser: argparse.ArgumentParser) -> None:
    g = parser.add_argument_group("a folder of clips (when the input is a folder)")
    g.add_argument("--workers", type=int, default=None, metavar="N",
                   help="local processes (default: one per core)")
    g.add_argument("--scheduler", default=None, metavar="tcp://HOST:8786",
                   help="run on a Dask cluster instead (needs: pip install ikpose[cluster])")
    g.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")


def run_folder_command(kind: str, args: argparse.Namespace, *, skeleton=None, options: dict | None = None) -> int:
    """Run ``kind`` over the folder ``args``' input into ``args.out``; print the summary
    (``--json``: the summary object on stdout). Exit status 1 if any clip failed."""
    from ikpose.cli.common import print_json
    from ikpose.jobs.folder import run_folder

    if args.out is None or not str(args.out).strip():
        raise UsageError("a folder input needs --out FOLDER")
    if args.workers is not None and args.workers < 1:
        raise UsageError(f"--workers must be >= 1, not {args.workers}")
    if args.scheduler is not None and args.workers is not None:
        raise UsageError("--workers is for local runs; a Dask cluster has its own workers")
    res = run_folder(kind, folder_input(args), args.out, skeleton=skeleton, options=options, workers=args.workers,
                     scheduler=args.scheduler, progress=not args.no_progress, stream=sys.stderr)
    if getattr(args, "json", False):
        print_json(res.json())
    else:
        c = res.counts()
        print(f"{len(res.rows)} files ({c['ok']} done, {c['skipped']} skipped, {c['error']} failed) in "
              f"{res.seconds:.1f} s on {res.where}; summary: {res.summary}")
        for r in res.rows:
            if r["status"] == "error":
                print(f"  failed: {r['file']}: {r['error']}")
    return 1 if res.counts()["error"] else 0


def folder_input(args: argparse.Namespace):
    return getattr(args, "input", None) or args.skeleton
