"""How paths that once grew quadratically grow now: the limbs of a joint with N children, a
task file of N handles, ``info`` on a chain N deep, a solve on a chain of N joints, and an
unknown-bone message beside a huge name. Prints a table of seconds (and output sizes).

    python scripts/bench.py reliability [--quick]

Run ``scripts/benchmarks/reliability.py`` with another checkout's ``src`` on PYTHONPATH to
compare before and after.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import time
from pathlib import Path


def children_bvh(n: int) -> str:
    out = ["HIERARCHY", "ROOT root", "{", "OFFSET 0 0 0",
           "CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation"]
    for i in range(n):
        out += [f"JOINT k{i}", "{", f"OFFSET {i % 7 - 3} 1 0", "CHANNELS 3 Zrotation Xrotation Yrotation",
                "End Site", "{", "OFFSET 0 1 0", "}", "}"]
    out += ["}", "MOTION", "Frames: 1", "Frame Time: 0.0333", " ".join(["0"] * (6 + 3 * n))]
    return "\n".join(out) + "\n"


def chain_bvh(n: int, name: str = "j") -> str:
    out = ["HIERARCHY", "ROOT root", "{", "OFFSET 0 0 0",
           "CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation"]
    for i in range(n):
        out += [f"JOINT {name}{i}", "{", "OFFSET 0 1 0", "CHANNELS 3 Zrotation Xrotation Yrotation"]
    out += ["End Site", "{", "OFFSET 0 1 0", "}"] + ["}"] * n + ["}"]
    out += ["MOTION", "Frames: 1", "Frame Time: 0.0333", " ".join(["0"] * (6 + 3 * n))]
    return "\n".join(out) + "\n"


def timed(what: str, fn, rows: list) -> None:
    """Run ``fn() -> str`` (its result in words) and add ``(what, seconds, result)`` to ``rows``;
    an exception (an older checkout's traceback) is the result then."""
    t0 = time.perf_counter()
    try:
        result = fn()
    except Exception as exc:  # noqa: BLE001 - an older checkout's failure is a result too
        result = f"{type(exc).__name__}"
    rows.append((what, time.perf_counter() - t0, result))


def cli(argv) -> tuple[int, str, str]:
    from ikpose.cli.main import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(argv)
    return rc, out.getvalue(), err.getvalue()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="the small sizes only")
    ap.add_argument("--json", type=Path, default=None, metavar="FILE", help="write the numbers as JSON to FILE")
    args = ap.parse_args(argv)
    import tempfile

    from ikpose.core.limbs import limbs
    from ikpose.formats.bvh_parse import parse_bvh
    from ikpose.formats.bvh_skeleton import compile_bvh
    from ikpose.posing.taskfile import parse_task

    rows: list = []
    for n in (1000, 3000) if args.quick else (1000, 3000, 10000):
        skel = compile_bvh(parse_bvh(children_bvh(n)))
        timed(f"limbs of a joint with {n} children", lambda skel=skel: f"{len(limbs(skel))} limbs", rows)
    for n in (10_000, 30_000) if args.quick else (10_000, 30_000, 100_000):
        text = '{"handles": [\n' + ",\n".join(f'  {{"bone": "b{i}", "target": [1, 2, 3]}}' for i in range(n)) + "\n]}"
        timed(f"task file of {n} handles", lambda text=text: f"{len(parse_task(text, 't.json').handles)} handles", rows)

    def run(argv) -> str:
        rc, out, err = cli(argv)
        return f"exit {rc}, {len(out) / 1e6:.2f} MB out, {len(err)} chars on stderr"

    with tempfile.TemporaryDirectory() as tmp:
        for n in (1000,) if args.quick else (1000, 10000):
            p = Path(tmp) / f"deep{n}.bvh"
            p.write_text(chain_bvh(n))
            timed(f"info on a chain {n} deep", lambda p=p: run(["info", str(p)]), rows)
        p = Path(tmp) / "chain1200.bvh"
        p.write_text(chain_bvh(1200))
        for solver in ("dls", "fabrik"):
            timed(f"solve --solver {solver} on a 1200-joint chain",
                  lambda solver=solver: run(["solve", str(p), "--effector", "j1199", "--target", "3", "1100", "2",
                                             "--solver", solver, "--max-iterations", "5"]), rows)
        p = Path(tmp) / "longname.bvh"
        p.write_text(chain_bvh(3).replace("JOINT j1\n", "JOINT j1" + "x" * 10_000_000 + "\n"))
        timed("unknown bone beside a 10 MB name (load + message)",
              lambda: run(["solve", str(p), "--effector", "nope", "--target", "1", "2", "3"]), rows)
    width = max(len(r[0]) for r in rows)
    print(f"| {'case'.ljust(width)} | seconds | result |")
    print(f"|{'-' * (width + 2)}|--------:|--------|")
    for what, s, result in rows:
        print(f"| {what.ljust(width)} | {s:7.2f} | {result} |")
    if args.json:
        from benchmarks import common

        common.write_json(args.json, [{"case": w, "seconds": s, "result": r} for w, s, r in rows])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
