"""Foot-skate clean-up at library scale: solve throughput per core, per-stage times, and the
CMU library (../shared/cmu-library) cleaned end to end by the folder runner on 1 and 2 workers.

Run: ``PYTHONPATH=src python scripts/bench_cleanup.py [--quick] [--json OUT.json]``
(``--quick``: six short clips). ``main(argv)`` is the entry point for ``scripts/bench.py``.

1. **Solve** (in this process, one thread: ``IKPOSE_THREADS=1``): every clip through
   :func:`ikpose.anim.cleanup.clean_clip`; frames per second of the foot-lock solve's kernel
   time (``solve_batch``), counted two ways: the frames the solve worked on (one leg, one
   frame: one solved frame) and the clip's frames; and each stage's share (read, detect, plan,
   solve, measure, write).
2. **End to end**: ``run_folder("clean", LIBRARY, tmp)`` with 1 and then 2 local worker
   processes (read, detect, solve, write every clip, the summary; process start-up included),
   wall time and the scaling; the machine's load average before and after, since other jobs
   may share the cores.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

from benchmarks import common

ROOT = common.ROOT
LIBRARY = common.library()


def clips(quick: bool) -> list[tuple[Path, Path]]:
    amcs = sorted(LIBRARY.glob("*.amc"))
    if quick:
        amcs = sorted(amcs, key=lambda p: p.stat().st_size)[:6]
    return [(p.with_name(p.name.split("_")[0] + ".asf"), p) for p in amcs]


def solve_part(pairs) -> dict:
    """Stage times and solve throughput, one thread, in this process."""
    os.environ["IKPOSE_THREADS"] = "1"
    from ikpose.anim.cleanup import clean_clip
    from ikpose.formats.amc import format_amc
    from ikpose.formats.loading import load_motion, load_skeleton
    from ikpose.solvers.batch import threads

    threads.cache_clear()
    assert threads() == 1
    skel0 = load_skeleton(pairs[0][0])
    warm = load_motion(pairs[0][1], skel0)
    clean_clip(skel0, warm.poses, 120.0)  # compile / load the kernels once
    stages = {"read_ms": 0.0, "detect_ms": 0.0, "plan_ms": 0.0, "solve_ms": 0.0, "measure_ms": 0.0, "write_ms": 0.0}
    kernel_ms, solved, frames = 0.0, 0, 0
    skels = {}
    wall0, cpu0 = time.perf_counter(), time.process_time()
    for asf, amc in pairs:
        t0 = time.perf_counter()
        skel = skels.get(asf) or skels.setdefault(asf, load_skeleton(asf))
        motion = load_motion(amc, skel)
        stages["read_ms"] += (time.perf_counter() - t0) * 1e3
        res = clean_clip(skel, motion.poses, 120.0)
        for k, v in res.times.items():
            stages[k] += v
        t0 = time.perf_counter()
        format_amc(skel, res.poses, frame_numbers=motion.frame_numbers)
        stages["write_ms"] += (time.perf_counter() - t0) * 1e3
        kernel_ms += res.stats.time_ms
        solved += res.stats.frames
        frames += len(motion)
    total = sum(stages.values())
    # the share of a core this process got (other jobs may share the cores): CPU time over wall time
    share = (time.process_time() - cpu0) / max(time.perf_counter() - wall0, 1e-9)
    kernel_cpu_ms = kernel_ms * min(share, 1.0)
    return {"core_share": share, "kernel_cpu_ms": kernel_cpu_ms,
            "solved_per_cpu_s": solved / (kernel_cpu_ms / 1e3), "clip_frames_per_cpu_s": frames / (kernel_cpu_ms / 1e3),
            "clips": len(pairs), "frames": frames, "solved_frames": solved, "kernel_ms": kernel_ms,
            "solved_per_s_per_core": solved / (kernel_ms / 1e3),
            "clip_frames_per_s_per_core": frames / (kernel_ms / 1e3),
            "stages_ms": stages, "total_ms": total, "clip_frames_per_s_all_stages": frames / (total / 1e3)}


def end_to_end(pairs, workers: int) -> dict:
    from ikpose.jobs.folder import run_folder

    with tempfile.TemporaryDirectory() as tmp:
        src = Path(tmp) / "in"
        src.mkdir()
        for asf, amc in pairs:  # links, not copies: the library stays where it is
            for p in (asf, amc):
                if not (src / p.name).exists():
                    os.symlink(p, src / p.name)
        load0 = os.getloadavg()
        t0 = time.perf_counter()
        res = run_folder("clean", src, Path(tmp) / "out", workers=workers, progress=False)
        wall = time.perf_counter() - t0
        load1 = os.getloadavg()
    c = res.counts()
    frames = sum(int(r["frames"] or 0) for r in res.rows)
    return {"workers": workers, "wall_s": wall, "frames": frames, "frames_per_s": frames / wall, "ok": c["ok"],
            "errors": c["error"], "load_before": load0[0], "load_after": load1[0],
            "stages_ms": {k: round(v, 1) for k, v in res.stages.items()}}


def table(solve: dict, runs: list) -> str:
    s = solve
    lines = ["## Clean-up benchmark", "",
             f"solve (one thread): {s['clips']} clips, {s['frames']} frames, {s['solved_frames']} leg-frames solved "
             f"in {s['kernel_ms']:.0f} ms of kernel time:",
             f"  {s['solved_per_s_per_core']:,.0f} solved leg-frames/s per core, "
             f"{s['clip_frames_per_s_per_core']:,.0f} clip frames/s per core (solve time)",
             f"  all stages: {s['clip_frames_per_s_all_stages']:,.0f} clip frames/s per core",
             f"  this process got {100 * s['core_share']:.0f}% of a core (CPU time / wall time); per CPU-second of "
             f"solve: {s['solved_per_cpu_s']:,.0f} solved leg-frames/s, "
             f"{s['clip_frames_per_cpu_s']:,.0f} clip frames/s",
             "",
             "| stage | ms | share |", "|---|---:|---:|"]
    lines += [f"| {k[:-3]} | {v:.0f} | {100 * v / s['total_ms']:.0f}% |" for k, v in s["stages_ms"].items()]
    lines += ["", "| workers | wall s | frames | frames/s | ok | errors | load before -> after |",
              "|---:|---:|---:|---:|---:|---:|---|"]
    lines += [f"| {r['workers']} | {r['wall_s']:.1f} | {r['frames']} | {r['frames_per_s']:,.0f} | {r['ok']} | "
              f"{r['errors']} | {r['load_before']:.2f} -> {r['load_after']:.2f} |" for r in runs]
    if len(runs) == 2:
        lines.append(f"\nscaling 1 -> 2 workers: {runs[0]['wall_s'] / runs[1]['wall_s']:.2f}x")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="six short clips only")
    ap.add_argument("--json", type=Path, default=None, help="also write the numbers here")
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2], help="end-to-end runs (default: 1 2)")
    args = ap.parse_args(argv)
    if not LIBRARY.is_dir():
        print(f"bench_cleanup: the CMU library is not at {LIBRARY} (set IKPOSE_LIBRARY)", file=sys.stderr)
        return 2
    pairs = clips(args.quick)
    runs = [end_to_end(pairs, w) for w in args.workers]  # first: fresh processes, before this one warms up
    solve = solve_part(pairs)
    print(table(solve, runs))
    if args.json:
        args.json.write_text(json.dumps({"solve": solve, "end_to_end": runs}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
