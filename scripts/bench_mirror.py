#!/usr/bin/env python
"""Benchmark mirroring: building a skeleton's mirror map, mirroring one pose (sign flips and
the general decomposition) and every frame of a motion.

Figures are medians over many repetitions, each also given as a ratio against forward
kinematics of the same pose(s) measured in the same run (the peer every pose change pays).

    python scripts/bench_mirror.py [--json] [--mocap ../shared/mocap]
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))
sys.path.insert(0, str(ROOT / "scripts"))

from bench_core import timed  # noqa: E402
from ikpose.core import mirror as mirror_module  # noqa: E402
from ikpose.core.fk import forward_kinematics  # noqa: E402
from ikpose.core.mirror import mirror_map, mirror_pose  # noqa: E402
from ikpose.formats.loading import load_motion, load_skeleton  # noqa: E402
from ikpose.formats.resources import default_skeleton_path  # noqa: E402


def median_time(fn, *, repeat: int, number: int = 1) -> float:
    return statistics.median(timed(fn, repeat=repeat, number=number))


def bench_skeleton(path: Path, motion: Path | None) -> dict:
    skel = load_skeleton(path)

    def build():
        mirror_module._CACHE.pop(skel, None)
        mirror_map(skel)

    row = {"skeleton": path.name, "bones": skel.n_bones, "dofs": skel.n_dofs}
    row["map_ms"] = median_time(build, repeat=15) * 1e3
    mm = mirror_map(skel)
    row["all_fast"] = mm.all_fast
    pose = skel.rest_pose()
    fk_one = median_time(lambda: forward_kinematics(skel, pose), repeat=15, number=200)
    row["fk_one_us"] = fk_one * 1e6
    for key, fast in (("pose", True), ("pose_general", False)):
        t = median_time(lambda: mirror_pose(skel, pose, fast=fast), repeat=15, number=50)
        row[f"{key}_us"] = t * 1e6
        row[f"{key}_vs_fk"] = t / fk_one
    if motion is not None:
        poses = load_motion(motion, skel).poses
        fk_all = median_time(lambda: forward_kinematics(skel, poses), repeat=7)
        t = median_time(lambda: mirror_pose(skel, poses), repeat=7)
        row.update(motion=motion.name, frames=len(poses.dofs), motion_frames_per_s=len(poses.dofs) / t,
                   motion_vs_fk=t / fk_all)
    return row


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--mocap", type=Path, default=ROOT.parent / "shared" / "mocap")
    args = ap.parse_args(argv)
    cases = [(default_skeleton_path(), None)]
    if args.mocap.is_dir():
        cases += [(args.mocap / "cmu" / "16.asf", args.mocap / "cmu" / "16_15.amc"),
                  (args.mocap / "other" / "pyasfamc_test.asf", args.mocap / "other" / "pyasfamc_test.amc"),
                  (args.mocap / "bvh" / "imusim_16_15.bvh", None)]
    mirror_pose(load_skeleton(cases[0][0]), load_skeleton(cases[0][0]).rest_pose())  # warm the FK kernel
    rows = [bench_skeleton(p, m) for p, m in cases]
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    print("| skeleton | bones | sign flips everywhere | map build | one pose (sign flips) | one pose (general) "
          "| a motion |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        motion = (f"{r['motion']} ({r['frames']} frames): {r['motion_frames_per_s']:,.0f} frames/s, "
                  f"{r['motion_vs_fk']:.1f}x its FK") if "motion" in r else "-"
        print(f"| {r['skeleton']} | {r['bones']} | {'yes' if r['all_fast'] else 'no'} | {r['map_ms']:.1f} ms "
              f"| {r['pose_us']:.0f} us ({r['pose_vs_fk']:.1f}x FK) | {r['pose_general_us']:.0f} us "
              f"({r['pose_general_vs_fk']:.1f}x FK) | {motion} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
