"""Write docs/animation/walk.json: a four-pose walk cycle on the bundled skeleton (the first
pose repeated at the end to close the loop), the example of docs/animation.md and the GUI's
end-to-end test. ``python scripts/make_anim_example.py [OUT.json]``."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from ikpose.anim import Animation, Key, save_animation
from ikpose.formats.loading import load_skeleton
from ikpose.formats.resources import default_skeleton_path

ROOT = Path(__file__).resolve().parents[1]

#: degrees per dof name; everything else at rest. Contact (left leg forward), passing (left
#: leg under the body, right knee up), contact (right forward), passing (the mirror).
POSES = [
    {"lfemur.rx": -28, "ltibia.rx": 5, "lfoot.rx": -10, "rfemur.rx": 18, "rtibia.rx": 20, "rfoot.rx": 15,
     "lhumerus.rx": 12, "rhumerus.rx": -12, "lradius.rx": 20, "rradius.rx": 30, "root.ty": -0.8},
    {"lfemur.rx": 0, "ltibia.rx": 8, "rfemur.rx": -25, "rtibia.rx": 60, "rfoot.rx": 10,
     "lhumerus.rx": 0, "rhumerus.rx": 0, "lradius.rx": 20, "rradius.rx": 20, "root.ty": 0.0},
    {"rfemur.rx": -28, "rtibia.rx": 5, "rfoot.rx": -10, "lfemur.rx": 18, "ltibia.rx": 20, "lfoot.rx": 15,
     "rhumerus.rx": 12, "lhumerus.rx": -12, "rradius.rx": 20, "lradius.rx": 30, "root.ty": -0.8},
    {"rfemur.rx": 0, "rtibia.rx": 8, "lfemur.rx": -25, "ltibia.rx": 60, "lfoot.rx": 10,
     "rhumerus.rx": 0, "lhumerus.rx": 0, "rradius.rx": 20, "lradius.rx": 20, "root.ty": 0.0},
]
#: arms down by the sides (the bundled rest pose holds them out)
ARMS = {"lhumerus.rz": 70, "rhumerus.rz": -70}
STEP = 10  # frames between poses (30 fps: a 1.33 s cycle)


def walk(skel_path: str | Path | None = None) -> Animation:
    skel_path = default_skeleton_path() if skel_path is None else skel_path
    skel = load_skeleton(skel_path)
    keys = []
    for i, pose in enumerate(POSES + POSES[:1]):
        q = np.concatenate([np.asarray(skel.rest.dofs, float), np.asarray(skel.rest.root_translation, float)])
        for name, deg in {**ARMS, **pose}.items():
            if name == "root.ty":
                q[-2] = deg
                continue
            d = skel.dof_index(name)
            if d is not None:
                q[d] = np.radians(deg)
        keys.append(Key(1 + STEP * i, q))
    return Animation(skel, 30.0, 1, 1 + STEP * len(POSES), keys=tuple(keys), skeleton_path=str(skel_path))


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    out = Path(argv[0]) if argv else ROOT / "docs" / "animation" / "walk.json"
    anim = walk(ROOT / "assets" / "asf" / "ikpose_humanoid.asf")
    for w in anim.warnings:
        print(f"warning: {w}")
    save_animation(out, anim)
    print(f"wrote {out}: {len(anim.keys)} keys, frames {anim.first}..{anim.last} at {anim.fps:g} fps")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
