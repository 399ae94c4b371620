#!/usr/bin/env python
"""Benchmark the core: parse times of every shared ASF/AMC, FK for one pose and for a motion.

Figures are medians over many repetitions; each FK figure is also given as a ratio against
a plain per-bone loop (``naive_fk`` below) measured in the same run.

    python scripts/bench_core.py [--json] [--mocap ../shared/mocap]
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np

from benchmarks import common
from ikpose.core.fk import forward_kinematics
from ikpose.core.skeleton import Pose
from ikpose.formats.amc import load_amc
from ikpose.formats.asf import load_asf
from ikpose.formats.asf_skeleton import compile_skeleton
from ikpose.formats.loading import load_skeleton
from ikpose.formats.resources import default_skeleton_path

ROOT = Path(__file__).resolve().parents[2]


def timed(fn, *, repeat: int, number: int = 1) -> list[float]:
    out = []
    for _ in range(repeat):
        t = time.perf_counter()
        for _ in range(number):
            fn()
        out.append((time.perf_counter() - t) / number)
    return out


def amc_pairs(mocap: Path) -> list[tuple[str, str]]:
    """Every shared AMC with its skeleton: same folder, the ASF whose stem starts the AMC's
    name (``16_15.amc`` -> ``16.asf``, ``blade_trial1.amc`` -> ``blade_trial1.asf``)."""
    out = []
    for amc in sorted(mocap.glob("*/*.amc")):
        asfs = sorted(amc.parent.glob("*.asf"), key=lambda a: -len(a.stem))
        match = next(
            (a for a in asfs if amc.stem.startswith(a.stem) or amc.stem.split("_")[0] == a.stem.split("_")[0]), None
        )
        if match is not None:
            out.append((str(amc.relative_to(mocap)), str(match.relative_to(mocap))))
    return out


def naive_fk(skel, pose):
    """Baseline: one bone at a time, A_i = A_p C M C^T with per-dof rotation matrices."""
    from ikpose.core.rotations import rotation_about

    n = skel.n_bones
    A = np.zeros((n, 3, 3))
    ends = np.zeros((n, 3))
    for b in range(n):
        sl = skel.dof_slice(b)
        M = np.eye(3)
        for d in range(sl.start, sl.stop):
            k = int(skel.layout.kind[d])
            if k <= 2:
                M = rotation_about(k, pose.dofs[d]) @ M
        local = skel.C[b] @ M @ skel.C_inv[b]
        if b == 0:
            A[0] = M
            ends[0] = pose.root_translation
            continue
        p = skel.parents[b]
        A[b] = A[p] @ local
        ends[b] = ends[p] + skel.lengths[b] * (A[b] @ skel.directions[b])
    return ends


def main(argv=None) -> int:
    """Parse times and FK figures as Markdown tables (``--json FILE``: the numbers too)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer repetitions, the bundled skeleton only")
    ap.add_argument("--json", type=Path, default=None, metavar="FILE", help="write the numbers as JSON to FILE")
    ap.add_argument("--mocap", type=Path, default=common.mocap())
    args = ap.parse_args(argv)
    scale = 10 if args.quick else 1
    report: dict = {"parse_ms": {}}
    if args.mocap.is_dir() and not args.quick:
        for asf in sorted(args.mocap.glob("*/*.asf")):
            report["parse_ms"][str(asf.relative_to(args.mocap))] = 1e3 * statistics.median(
                timed(lambda: compile_skeleton(load_asf(asf)), repeat=7)
            )
        for amc, asf in amc_pairs(args.mocap):
            skel = load_skeleton(args.mocap / asf)
            report["parse_ms"][amc] = 1e3 * statistics.median(timed(lambda: load_amc(args.mocap / amc, skel), repeat=3))
    skel = load_skeleton(default_skeleton_path())
    rng = np.random.default_rng(0)
    lo, hi = np.nan_to_num(skel.limits[:, 0], neginf=-np.pi), np.nan_to_num(skel.limits[:, 1], posinf=np.pi)
    poses = [Pose(rng.normal(size=3), rng.uniform(lo, hi)) for _ in range(200)]
    for p in poses[:5]:
        assert np.allclose(naive_fk(skel, p), forward_kinematics(skel, p).ends)
    it = iter(poses * 100)
    fk_single = timed(lambda: forward_kinematics(skel, next(it)), repeat=2000 // scale)
    it2 = iter(poses * 10)
    naive_single = timed(lambda: naive_fk(skel, next(it2)), repeat=400 // scale)
    frames = 10_000 // scale
    batch = Pose(rng.normal(size=(frames, 3)), rng.uniform(lo, hi, size=(frames, skel.n_dofs)))
    fk_batch = timed(lambda: forward_kinematics(skel, batch), repeat=7)
    report.update({
        "skeleton": str(default_skeleton_path().name),
        "n_bones": skel.n_bones,
        "n_dofs": skel.n_dofs,
        "fk_single_us_median": 1e6 * statistics.median(fk_single),
        "fk_single_us_p95": 1e6 * float(np.percentile(fk_single, 95)),
        "naive_single_us_median": 1e6 * statistics.median(naive_single),
        "fk_motion_frames_per_s": frames / statistics.median(fk_batch),
        "naive_frames_per_s": 1 / statistics.median(naive_single),
    })
    report["speedup_single_vs_naive"] = report["naive_single_us_median"] / report["fk_single_us_median"]
    report["speedup_motion_vs_naive"] = report["fk_motion_frames_per_s"] / report["naive_frames_per_s"]
    if report["parse_ms"]:
        print(common.markdown(["file", "parse ms (median)"], [[k, v] for k, v in report["parse_ms"].items()]))
        print()
    print(common.markdown(["forward kinematics", "ikpose", "a per-bone numpy loop", "x the loop"], [
        [f"one pose ({skel.n_bones} bones): median us", report["fk_single_us_median"],
         report["naive_single_us_median"], report["speedup_single_vs_naive"]],
        ["one pose: p95 us", report["fk_single_us_p95"], "-", "-"],
        [f"a motion of {frames:,} frames at once: frames/s", report["fk_motion_frames_per_s"],
         report["naive_frames_per_s"], report["speedup_motion_vs_naive"]]]))
    if args.json:
        common.write_json(args.json, report)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
