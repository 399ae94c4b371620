"""How the paths issue 20 found quadratic grow now: the limbs of a joint with N children, a
task file of N handles, ``info`` on a chain N deep, a solve on a chain of N joints, and an
unknown-bone message beside a huge name. Prints a table of seconds (and output sizes).

    PYTHONPATH=src python scripts/bench_reliability.py [--quick]

Run it with another checkout's ``src`` on PYTHONPATH to compare before and after.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import time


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


def timed(fn) -> tuple[float, object]:
    t0 = time.perf_counter()
    out = fn()
    return time.perf_counter() - t0, out


def cli(argv) -> tuple[int, str, str]:
    from ikpose.cli.main import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(argv)
    return rc, out.getvalue(), err.getvalue()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="the small sizes only")
    args = ap.parse_args()
    import tempfile
    from pathlib import Path

    from ikpose.core.limbs import limbs
    from ikpose.formats.bvh_parse import parse_bvh
    from ikpose.formats.bvh_skeleton import compile_bvh
    from ikpose.posing.taskfile import parse_task

    rows = []
    for n in (1000, 3000) if args.quick else (1000, 3000, 10000):
        skel = compile_bvh(parse_bvh(children_bvh(n)))
        s, found = timed(lambda skel=skel: limbs(skel))
        rows.append((f"limbs of a joint with {n} children", s, f"{len(found)} limbs"))
    for n in (10_000, 30_000) if args.quick else (10_000, 30_000, 100_000):
        text = '{"handles": [\n' + ",\n".join(f'  {{"bone": "b{i}", "target": [1, 2, 3]}}' for i in range(n)) + "\n]}"
        s, task = timed(lambda text=text: parse_task(text, "t.json"))
        rows.append((f"task file of {n} handles", s, f"{len(task.handles)} handles"))
    with tempfile.TemporaryDirectory() as tmp:
        for n in (1000,) if args.quick else (1000, 10000):
            p = Path(tmp) / f"deep{n}.bvh"
            p.write_text(chain_bvh(n))
            s, (rc, out, err) = timed(lambda p=p: cli(["info", str(p)]))
            rows.append((f"info on a chain {n} deep", s, f"exit {rc}, {len(out) / 1e6:.2f} MB printed"))
        p = Path(tmp) / "chain1200.bvh"
        p.write_text(chain_bvh(1200))
        for solver in ("dls", "fabrik"):
            s, (rc, out, err) = timed(lambda solver=solver: cli(["solve", str(p), "--effector", "j1199", "--target",
                                                                 "3", "1100", "2", "--solver", solver,
                                                                 "--max-iterations", "5"]))
            rows.append((f"solve --solver {solver} on a 1200-joint chain", s, f"exit {rc} {err.strip()[:60]}"))
        p = Path(tmp) / "longname.bvh"
        p.write_text(chain_bvh(3).replace("JOINT j1\n", "JOINT j1" + "x" * 10_000_000 + "\n"))
        s, (rc, out, err) = timed(lambda: cli(["solve", str(p), "--effector", "nope", "--target", "1", "2", "3"]))
        rows.append(("unknown bone beside a 10 MB name (load + message)", s, f"exit {rc}, {len(err)} chars on stderr"))
    width = max(len(r[0]) for r in rows)
    print(f"| {'case'.ljust(width)} | seconds | result |")
    print(f"|{'-' * (width + 2)}|--------:|--------|")
    for what, s, result in rows:
        print(f"| {what.ljust(width)} | {s:7.2f} | {result} |")


if __name__ == "__main__":
    main()
