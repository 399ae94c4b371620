#!/usr/bin/env python
"""Memory and time of ``ikpose fk`` on a big AMC.

Builds an AMC of about ``--mb`` megabytes in a temporary folder by repeating the frames of a
real trial (``../shared/mocap/cmu/16_15.amc`` by default, renumbered), then runs, each in its
own process, ``ikpose fk SKEL --amc BIG --all-frames --json > /dev/null``, ``--frame 5 --json``
and ``--frame <last> --json``, and reports wall time and peak RSS (``wait4``'s ``ru_maxrss``).
For comparison, the same process's parse alone and FK alone (chunks of 2048 frames, no output)
are timed in this process: the command should cost little more than those.

``--src DIR`` runs the commands from another checkout's ``src`` (e.g. the code before a change).
The generated file is deleted at the end (it is never kept or committed).

    python scripts/bench.py big-motion [--quick] [-- --mb 200 --src DIR --skip-all-frames]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from benchmarks import common

ROOT = common.ROOT
MOCAP = common.mocap()


def make_big_amc(src: Path, out: Path, megabytes: float) -> int:
    """Write the header of ``src`` and then its frames over and over, renumbered from 1, until
    ``out`` holds ``megabytes`` MB. Returns the number of frames."""
    text = src.read_bytes().decode("utf-8", "replace")
    lines = text.split("\n")
    first = next(i for i, line in enumerate(lines) if line.strip().isdigit())
    header = "\n".join(lines[:first]) + "\n"
    frames, cur = [], None
    for line in lines[first:]:
        if line.strip().isdigit():
            cur = []
            frames.append(cur)
        elif line.strip():
            cur.append(line)
    bodies = ["\n".join(f) + "\n" for f in frames]
    eol = "\r\n" if "\r\n" in text else "\n"
    target = int(megabytes * 1e6)
    n = 0
    with open(out, "w", newline="") as f:
        f.write(header)
        size = len(header)
        while size < target:
            s = f"{n + 1}{eol}" + bodies[n % len(bodies)]
            f.write(s)
            size += len(s)
            n += 1
    return n


def run_measured(cmd: list[str], env: dict) -> tuple[float, float, int]:
    """(seconds, peak RSS in MB, exit status) of one child process; stdout to /dev/null."""
    t0 = time.perf_counter()
    with open(os.devnull, "wb") as null:
        proc = subprocess.Popen(cmd, stdout=null, stderr=subprocess.PIPE, env=env)
        _, status, usage = os.wait4(proc.pid, 0)
    seconds = time.perf_counter() - t0
    proc.returncode = os.waitstatus_to_exitcode(status)
    err = proc.stderr.read().decode(errors="replace")
    proc.stderr.close()
    if proc.returncode != 0:
        print(f"  exit {proc.returncode}: {err.strip()[-300:]}", file=sys.stderr)
    return seconds, usage.ru_maxrss / 1024.0, proc.returncode  # ru_maxrss is in KiB on Linux


def in_process(asf: Path, amc: Path) -> dict:
    """Parse alone and FK alone (chunks of 2048 frames, no output), in this process."""
    import numpy as np

    from ikpose import forward_kinematics, load_motion, load_skeleton
    from ikpose.core.skeleton import Pose

    skel = load_skeleton(asf)
    t0 = time.perf_counter()
    motion = load_motion(amc, skel)
    parse = time.perf_counter() - t0
    t0 = time.perf_counter()
    total = 0.0
    for k in range(0, len(motion), 2048):
        fk = forward_kinematics(skel, Pose(motion.poses.root_translation[k:k + 2048], motion.poses.dofs[k:k + 2048]))
        total += float(np.sum(fk.ends[:, -1, 0]))
    return {"parse_s": parse, "fk_s": time.perf_counter() - t0, "frames": len(motion)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--mb", type=float, default=None, help="size of the generated AMC (default 200 MB, 5 quick)")
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--asf", type=Path, default=MOCAP / "cmu" / "16.asf")
    ap.add_argument("--amc", type=Path, default=MOCAP / "cmu" / "16_15.amc", help="the trial whose frames repeat")
    ap.add_argument("--src", type=Path, default=ROOT / "src", help="the ikpose source to run (default this checkout)")
    ap.add_argument("--skip-all-frames", action="store_true", help="only the one-frame runs")
    ap.add_argument("--json", type=Path, default=None, metavar="FILE", help="write the numbers as JSON to FILE")
    args = ap.parse_args(argv)
    args.mb = args.mb or (5.0 if args.quick else 200.0)
    if not args.amc.is_file():
        print(f"no {args.amc} (set IKPOSE_MOCAP or pass --asf/--amc)", file=sys.stderr)
        return 2
    env = dict(os.environ, PYTHONPATH=str(args.src.resolve()))
    rows = []
    with tempfile.TemporaryDirectory(prefix="ikpose-big-") as tmp:
        big = Path(tmp) / "big.amc"
        n = make_big_amc(args.amc, big, args.mb)
        mb = big.stat().st_size / 1e6
        cases = [("--frame 5", ["--frame", "5"]), (f"--frame {n}", ["--frame", str(n)])]
        if not args.skip_all_frames:
            cases.insert(0, ("--all-frames", ["--all-frames"]))
        for label, extra in cases:
            cmd = [sys.executable, "-m", "ikpose", "fk", str(args.asf), "--amc", str(big), *extra, "--json"]
            seconds, rss, rc = run_measured(cmd, env)
            rows.append({"case": label, "seconds": seconds, "peak_rss_mb": rss, "exit": rc})
        alone = in_process(args.asf, big) if args.src.resolve() == (ROOT / "src").resolve() else None
    out = {"file_mb": mb, "frames": n, "src": str(args.src), "runs": rows, "in_process": alone}
    stream = sys.stdout
    print(f"{mb:.0f} MB AMC, {n} frames ({args.amc.name} repeated); ikpose from {args.src}\n", file=stream)
    table = [[r["case"] + ("" if r["exit"] == 0 else f" (exit {r['exit']})"), r["seconds"], r["peak_rss_mb"],
              r["peak_rss_mb"] / mb, n / r["seconds"] if r["case"] == "--all-frames" else None] for r in rows]
    print(common.markdown(["case", "seconds", "peak RSS MB", "RSS / file", "frames/s"], table), file=stream)
    if alone:
        print(f"\nin this process: parse {alone['parse_s']:.1f} s, FK alone {alone['fk_s']:.1f} s "
              f"({alone['frames'] / alone['fk_s']:.0f} frames/s)", file=stream)
    if args.json:
        common.write_json(args.json, out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
