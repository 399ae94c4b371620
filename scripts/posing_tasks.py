"""The posing-task suite over every skeleton: each task from the rest pose, by each
method, with and without the posing aids; prints one Markdown table per skeleton (angles in
degrees, lengths in % of the height) and what an animator would call wrong.

    .venv/bin/python scripts/posing_tasks.py [--methods dls,ccd,...] [--no-bare] [FILE ...]

Without files: the bundled skeleton and every .asf / .bvh of the shared mocap folder
(``IKPOSE_MOCAP`` or ../shared/mocap).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from benchmarks import common
from ikpose import load_skeleton
from ikpose.jobs.posing_tasks import TASKS, measure
from ikpose.solvers.methods import method_keys

ROOT = Path(__file__).resolve().parents[1]


def files(args) -> list[Path]:
    if args.files:
        return [Path(f) for f in args.files]
    return [ROOT / "assets" / "asf" / "ikpose_humanoid.asf"] + common.skeleton_files()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("files", nargs="*")
    ap.add_argument("--methods", default=",".join(method_keys()))
    ap.add_argument("--no-bare", action="store_true", help="only with the posing aids")
    args = ap.parse_args()
    methods = [m for m in args.methods.split(",") if m]
    total, bad = 0, 0
    for f in files(args):
        skel = load_skeleton(f)
        print(f"\n### {f.name}\n")
        print("| task | method | aids | reached | min flex | trunk turn | head moved % | root turn | pin slip % "
              "| pin tilt | loop drift | iterations | what is wrong |")
        print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
        for aids in (True,) if args.no_bare else (True, False):
            for m in methods:
                for t in TASKS:
                    r = measure(skel, t, m, aids=aids)
                    if r is None:
                        continue
                    wrong = r.natural()
                    total += 1
                    bad += bool(wrong)
                    flex = "-" if r.min_flex == float("inf") else f"{r.min_flex:.1f}"
                    print(
                        f"| {t} | {m} | {'on' if aids else 'off'} | {'yes' if r.reached else 'NO'} | {flex} | "
                        f"{r.trunk_turn:.1f} | {100 * r.head_move:.2f} | {r.root_turn:.1f} | {100 * r.pin_slip:.3f} | "
                        f"{r.pin_tilt:.1f} | {r.loop_drift:.2f} | {r.iterations} | {'; '.join(wrong) or 'natural'} |"
                    )
    print(f"\n{total - bad} of {total} runs natural")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
