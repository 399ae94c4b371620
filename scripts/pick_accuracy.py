"""How often a click on a bone picks that bone: every bone of every skeleton in
``../shared/mocap`` and the bundled one, clicked at 25 / 50 / 75 % of its length and at its end,
from the front, the left side, the top and the app's default view, by the ranking the app
uses (:func:`ikpose.app.picking.rank_capsule_hits`) and by the rule before it (the first
capsule the ray enters, with an end-joint exception). Clicks on a bone hidden behind another
(the far leg from the side, the spine from the top) count as misses for both rules.

    python scripts/pick_accuracy.py [--bones lhand,lfoot,...]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from benchmarks import common
from ikpose.app import commands as C
from ikpose.app.picking import pick_point, rank_capsule_hits, ray_capsule_entry
from ikpose.formats.loading import load_skeleton
from ikpose.formats.resources import default_skeleton_path
from ikpose.render.viewgeom import pick_radii

MOCAP = common.mocap()
VIEWS = ("default", "front", "left", "top")
FRACTIONS = (0.25, 0.5, 0.75, 1.0)


def first_entered(o, d, starts, ends, radii):
    """The rule before the ranking: the capsule entered first, except that a bone's end
    joint (its sphere hit about as near) picks the bone ending there."""
    t = ray_capsule_entry(o, d, starts, ends, radii)
    if not np.isfinite(t).any():
        return None
    best = int(np.argmin(t))
    tip = pick_point(o, d, ends, 0.9 * radii)
    if tip is not None and np.isfinite(t[tip]) and float((ends[tip] - o) @ d) <= t[best] + 2.0 * radii[tip]:
        return int(tip)
    return best


def measure(path, bones_wanted=None):
    skel = load_skeleton(path)
    st = C.new_state(skel, window=(1280, 720))
    st.viewport = (250, 23, 680, 697)
    r = pick_radii(skel)
    counts = {"clicks": 0, "ranked": 0, "first": 0}
    x, y, w, h = st.viewport
    for view in VIEWS:
        if view != "default":
            C.set_view(st, view)
        C.frame_all(st)
        fk = st.fk()
        for b, name in enumerate(skel.names):
            if bones_wanted and not any(k in name.lower() for k in bones_wanted):
                continue
            if np.linalg.norm(fk.ends[b] - fk.starts[b]) < 1e-9:
                continue
            for s in FRACTIONS:
                p = fk.starts[b] + s * (fk.ends[b] - fk.starts[b])
                pix, depth = st.camera.project(p[None], w, h)
                if depth[0] <= 0:
                    continue
                o, dvec = st.camera.ray_from_pixel(pix[0, 0], pix[0, 1], w, h)
                counts["clicks"] += 1
                ranked = rank_capsule_hits(o, dvec, fk.starts, fk.ends, r)
                counts["ranked"] += bool(ranked) and ranked[0] == b
                counts["first"] += first_entered(o, dvec, fk.starts, fk.ends, r) == b
    return counts


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bones", default="", help="only bones whose names contain one of these (comma separated)")
    args = ap.parse_args()
    wanted = [b.strip().lower() for b in args.bones.split(",") if b.strip()]
    files = [default_skeleton_path()] + (sorted(MOCAP.glob("*/*.asf")) if MOCAP.is_dir() else [])
    print("| skeleton | clicks | picks the clicked bone: axis ranking (now) | first capsule entered (before) |")
    print("|---|---:|---:|---:|")
    total = {"clicks": 0, "ranked": 0, "first": 0}
    for f in files:
        c = measure(f, wanted)
        for k in total:
            total[k] += c[k]
        n = max(c["clicks"], 1)
        print(f"| {Path(f).name} | {c['clicks']} | {100 * c['ranked'] / n:.1f}% | {100 * c['first'] / n:.1f}% |")
    n = max(total["clicks"], 1)
    print(f"| all | {total['clicks']} | {100 * total['ranked'] / n:.1f}% | {100 * total['first'] / n:.1f}% |")


if __name__ == "__main__":
    main()
