"""The before/after figure of docs/cleanup.md: a clip's feet before and after ``ikpose clean``.

``PYTHONPATH=src python scripts/make_cleanup_figure.py [ASF AMC] [--out docs/cleanup/feet.png]``
(default: CMU 16_15 from ../shared/mocap). Top row: each foot point's path seen from above
over its contacts (one panel per point, each contact centred on its mean: the clip's path
thin and blue, the cleaned one bold and red: a dot where the foot is held); bottom row: each
point's horizontal speed over the clip, before and after, the contacts shaded.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ikpose.anim.cleanup import clean_clip  # noqa: E402
from ikpose.anim.contacts import horizontal_speed, point_positions  # noqa: E402
from ikpose.formats.loading import load_motion, load_skeleton  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
MOCAP = Path(os.environ.get("IKPOSE_MOCAP", ROOT.parent / "shared" / "mocap"))


def figure(asf: Path, amc: Path, out: Path, fps: float = 120.0) -> dict:
    skel = load_skeleton(asf)
    motion = load_motion(amc, skel)
    res = clean_clip(skel, motion.poses, fps)
    c = res.contacts
    before = point_positions(skel, motion.poses, c.points)
    after = point_positions(skel, res.poses, c.points)
    mm = skel.metres_per_unit * 1000.0
    P = len(c.points)
    fig, axes = plt.subplots(2, P, figsize=(4.2 * P, 7.5), gridspec_kw={"height_ratios": [1.3, 1]})
    frames = np.asarray(motion.frame_numbers)
    for k, p in enumerate(c.points):
        ax = axes[0, k]
        for a, b in c.intervals[k]:
            sl = slice(a, b + 1)
            x0, z0 = before[sl, k, 0].mean(), before[sl, k, 2].mean()
            ax.plot((before[sl, k, 0] - x0) * mm, (before[sl, k, 2] - z0) * mm, color="tab:blue", lw=1)
            ax.plot((after[sl, k, 0] - x0) * mm, (after[sl, k, 2] - z0) * mm, color="tab:red", lw=2.5,
                    marker="o", ms=3)
        ax.set_title(f"{p.name}: each contact from above\n(mm from the contact's mean)", fontsize=9)
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(True, alpha=0.3)
        ax.set_xlabel("x (mm)")
        if k == 0:
            ax.set_ylabel("z (mm)")
        ax2 = axes[1, k]
        sb = horizontal_speed(before[:, k:k + 1], fps)[:, 0] * skel.metres_per_unit
        sa = horizontal_speed(after[:, k:k + 1], fps)[:, 0] * skel.metres_per_unit
        for a, b in c.intervals[k]:
            ax2.axvspan(frames[a], frames[b], color="tab:green", alpha=0.15, lw=0)
        ax2.plot(frames, sb, color="tab:blue", lw=1, label="clip")
        ax2.plot(frames, sa, color="tab:red", lw=1.2, label="cleaned")
        ax2.set_ylim(0, 0.6)
        ax2.set_xlabel("frame")
        ax2.set_title(f"{p.name}: horizontal speed (m/s), contacts shaded", fontsize=9)
        ax2.grid(True, alpha=0.3)
        if k == 0:
            ax2.legend(fontsize=8, loc="upper right")
    fig.suptitle(f"{amc.name}: foot sliding {res.sliding_before:.3f} -> {res.sliding_after:.3f} mm/frame "
                 f"({100 * res.reduction:.0f}% less); blue: the clip, red: cleaned", fontsize=11)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=90)
    plt.close(fig)
    return res.summary()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("files", nargs="*", type=Path, help="ASF and AMC (default: CMU 16_15)")
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "cleanup" / "feet_16_15.png")
    args = ap.parse_args(argv)
    asf, amc = args.files if args.files else (MOCAP / "cmu" / "16.asf", MOCAP / "cmu" / "16_15.amc")
    s = figure(asf, amc, args.out)
    print(f"wrote {args.out}: sliding {s['sliding_before_mm']} -> {s['sliding_after_mm']} mm/frame")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
