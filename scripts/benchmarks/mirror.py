#!/usr/bin/env python
"""Benchmark mirroring: building a skeleton's mirror map, mirroring one pose (sign flips and
the general decomposition) and every frame of a motion.

Figures are medians over many repetitions, each also given as a ratio against forward
kinematics of the same pose(s) measured in the same run (the peer every pose change pays).

    python scripts/bench.py mirror [--quick]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from benchmarks import common
from benchmarks.common import median_time
from ikpose.core.fk import forward_kinematics
from ikpose.core.mirror import build_mirror_map, mirror_map, mirror_pose
from ikpose.formats.loading import load_motion, load_skeleton
from ikpose.formats.resources import default_skeleton_path


def bench_skeleton(path: Path, motion: Path | None, scale: int) -> dict:
    skel = load_skeleton(path)
    row = {"skeleton": path.name, "bones": skel.n_bones, "dofs": skel.n_dofs}
    row["map_ms"] = median_time(lambda: build_mirror_map(skel), repeat=15 // scale) * 1e3
    mm = mirror_map(skel)
    row["all_fast"] = mm.all_fast
    pose = skel.rest_pose()
    fk_one = median_time(lambda: forward_kinematics(skel, pose), repeat=15 // scale, number=200 // scale)
    row["fk_one_us"] = fk_one * 1e6
    for key, fast in (("pose", True), ("pose_general", False)):
        t = median_time(lambda: mirror_pose(skel, pose, fast=fast), repeat=15 // scale, number=50 // scale)
        row[f"{key}_us"] = t * 1e6
        row[f"{key}_vs_fk"] = t / fk_one
    if motion is not None:
        poses = load_motion(motion, skel).poses
        fk_all = median_time(lambda: forward_kinematics(skel, poses), repeat=7 // scale or 1)
        t = median_time(lambda: mirror_pose(skel, poses), repeat=7 // scale or 1)
        row.update(motion=motion.name, frames=len(poses.dofs), motion_frames_per_s=len(poses.dofs) / t,
                   motion_vs_fk=t / fk_all)
    return row


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer repetitions, the bundled skeleton only")
    ap.add_argument("--json", type=Path, default=None, metavar="FILE", help="write the numbers as JSON to FILE")
    args = ap.parse_args(argv)
    mocap = common.mocap()
    cases = [(default_skeleton_path(), None)]
    if mocap.is_dir() and not args.quick:
        cases += [(mocap / "cmu" / "16.asf", mocap / "cmu" / "16_15.amc"),
                  (mocap / "other" / "pyasfamc_test.asf", mocap / "other" / "pyasfamc_test.amc"),
                  (mocap / "bvh" / "imusim_16_15.bvh", None)]
        cases = [(p, m if m is not None and m.is_file() else None) for p, m in cases if p.is_file()]
    mirror_pose(load_skeleton(cases[0][0]), load_skeleton(cases[0][0]).rest_pose())  # warm the FK kernel
    rows = [bench_skeleton(p, m, 5 if args.quick else 1) for p, m in cases]
    table = []
    for r in rows:
        motion = (f"{r['motion']} ({r['frames']} frames): {r['motion_frames_per_s']:,.0f} frames/s, "
                  f"{r['motion_vs_fk']:.1f}x its FK") if "motion" in r else "-"
        table.append([r["skeleton"], str(r["bones"]), "yes" if r["all_fast"] else "no", f"{r['map_ms']:.1f} ms",
                      f"{r['pose_us']:.0f} us ({r['pose_vs_fk']:.1f}x FK)",
                      f"{r['pose_general_us']:.0f} us ({r['pose_general_vs_fk']:.1f}x FK)", motion])
    print(common.markdown(["skeleton", "bones", "sign flips everywhere", "map build", "one pose (sign flips)",
                           "one pose (general)", "a motion"], table), file=sys.stdout)
    if args.json:
        common.write_json(args.json, rows)
    return 0
