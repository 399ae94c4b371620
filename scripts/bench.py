#!/usr/bin/env python
"""The one benchmark entry: run a suite, print its tables, keep them in docs/benchmarks.md.

    python scripts/bench.py SUITE [--quick] [--json FILE] [--no-docs] [-- SUITE OPTIONS]
    python scripts/bench.py list

A full run (not ``--quick``) writes the suite's tables into ``docs/benchmarks.md``, stamped
with the commit, the date, the machine and its load; ``--quick`` is a smoke run in seconds and
writes nothing there. ``--json FILE`` saves the suite's numbers with the same stamp. Options
after ``--`` go to the suite itself (``bench.py solvers -- --targets 50``).
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import io
import json
import re
import sys
import tempfile
from pathlib import Path

from benchmarks import common

DOCS = common.ROOT / "docs" / "benchmarks.md"

#: suite -> (module under scripts/, what it measures)
SUITES: dict[str, tuple[str, str]] = {
    "solvers": ("benchmarks.solvers", "every method on a chain to the root and the whole body, against the peers"),
    "batch": ("benchmarks.batch", "solve_batch against the serial solve and a numpy lock-step batched DLS"),
    "startup": ("benchmarks.startup", "FK of one pose and a motion; a new process's first solve, warm and cold"),
    "core": ("benchmarks.core", "parsing, forward kinematics of one pose and of a motion"),
    "two-bone": ("benchmarks.two_bone", "the two-bone solver against DLS and CCD on every skeleton's limbs"),
    "mirror": ("benchmarks.mirror", "mirror maps, one pose and whole motions, against FK"),
    "big-motion": ("benchmarks.big_motion", "time and memory of `ikpose fk` on a 200 MB AMC"),
    "gui": ("benchmarks.gui", "the app's frame time with panels and a scripted drag"),
    "record": ("benchmarks.record", "encoding MP4 and GIF"),
    "render": ("benchmarks.render", "offscreen frames of a solve"),
    "soak": ("benchmarks.soak", "the app's memory over thousands of frames"),
    "anim": ("benchmarks.anim", "baking a 10-minute clip with planted feet, playback and scrubbing"),
    "cleanup": ("benchmarks.cleanup", "foot-skate clean-up of the CMU library: solve speed, end to end, 1-2 workers"),
    "prior": ("benchmarks.prior", "whole-body poses from a few points with the learned prior, on held-out subjects"),
    "reliability": ("benchmarks.reliability", "paths that once grew quadratically: big trees, task files, long names"),
}

HEADER = """# Benchmarks

Every table below is written by `python scripts/bench.py SUITE` (a full run) with the commit,
date and machine it was measured on; none is typed by hand. The machines are shared, so read
ratios within one run (every suite measures its peers in the same run), not figures across
runs. `python scripts/bench.py list` names the suites; `--quick` is a smoke run. How each suite
measures is in its module's docstring (`scripts/benchmarks/`).
"""


def run_suite(name: str, quick: bool, extra: list[str]) -> tuple[int, dict, str]:
    """Run suite ``name`` in this process: ``(exit status, its numbers, its Markdown tables)``.
    A suite prints its tables on stdout and writes its numbers to ``--json FILE``."""
    module = importlib.import_module(SUITES[name][0])
    out = io.StringIO()
    with tempfile.TemporaryDirectory(prefix="ikpose-bench-") as tmp:
        numbers = Path(tmp) / "numbers.json"
        argv = [*(["--quick"] if quick else []), "--json", str(numbers), *extra]
        with contextlib.redirect_stdout(out):
            try:
                status = int(module.main(argv) or 0)
            except SystemExit as exc:  # argparse refusing an option
                status = exc.code if isinstance(exc.code, int) else 2
        data = json.loads(numbers.read_text()) if numbers.is_file() else {}
    return status, data, out.getvalue().strip()


def write_docs(name: str, stamp: dict, tables: str) -> None:
    """Replace suite ``name``'s section of docs/benchmarks.md (sections kept in SUITES order)."""
    from ikpose.formats.textio import atomic_write_text

    text = DOCS.read_text(encoding="utf-8") if DOCS.is_file() else HEADER
    sections = dict(re.findall(r"<!-- suite:(\S+) -->\n(.*?)<!-- /suite:\1 -->\n", text, flags=re.S))
    m = stamp["machine"]
    tables = re.sub(r"^#+ ", "### ", tables, flags=re.M)  # a suite's own headings sit under its section's
    sections[name] = (f"## {name}\n\n{SUITES[name][1]}.\n\nCommit `{stamp['commit']}`, {stamp['date']}; {m['cpus']} "
                      f"cores ({m['cpu']}), Python {m['python']}, numpy {m['numpy']}, numba {m['numba']}; load "
                      f"{m['load']} at the start, {stamp['load_end']} at the end.\n\n{tables}\n\n")
    body = HEADER + "".join(f"\n<!-- suite:{k} -->\n{sections[k]}<!-- /suite:{k} -->\n"
                            for k in SUITES if k in sections)
    atomic_write_text(DOCS, body)


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    extra = argv[argv.index("--") + 1:] if "--" in argv else []
    argv = argv[: argv.index("--")] if "--" in argv else argv
    ap = argparse.ArgumentParser(prog="bench.py", description=__doc__.splitlines()[0])
    ap.add_argument("suite", help="a suite name, or 'list'")
    ap.add_argument("--quick", action="store_true", help="a smoke run in seconds (writes nothing to docs/)")
    ap.add_argument("--json", type=Path, metavar="FILE", help="save the numbers, with the stamp, to FILE")
    ap.add_argument("--no-docs", action="store_true", help="do not update docs/benchmarks.md")
    args = ap.parse_args(argv)
    if args.suite == "list":
        for k, (_, what) in SUITES.items():
            print(f"{k:<12} {what}")
        return 0
    if args.suite not in SUITES:
        print(f"bench.py: unknown suite {args.suite!r} (one of: {', '.join(SUITES)})", file=sys.stderr)
        return 2
    stamp = common.stamp()
    print(f"# {args.suite}: commit {stamp['commit']}, load {stamp['machine']['load']}", flush=True)
    status, data, tables = run_suite(args.suite, args.quick, extra)
    stamp["load_end"] = common.load()
    print(tables)
    if status != 0:  # (exit 2: the suite has said why, in one line)
        if status != 2:
            print(f"bench.py: suite {args.suite} failed (exit {status})", file=sys.stderr)
        return status
    if args.json is not None:
        from ikpose.formats.textio import atomic_write_text

        atomic_write_text(args.json, json.dumps({"suite": args.suite, "quick": args.quick, **stamp, "data": data},
                                                indent=1) + "\n")
    if not args.quick and not args.no_docs:
        write_docs(args.suite, stamp, tables)
        print(f"\n(written to {DOCS.relative_to(common.ROOT)})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
