"""The report's offscreen pictures: picture strips of one solve per method, and the final
poses at an unreachable target (EGL, through :class:`~ikpose.render.frames.FrameRenderer`)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ikpose.core.fk import forward_kinematics
from ikpose.formats.textio import atomic_write
from ikpose.jobs.report.experiments import CompareConfig, base_settings
from ikpose.solvers.methods import get_method, method_colour


def draw_pictures(skel, res, outdir: Path, config: CompareConfig) -> dict:
    """Offscreen pictures: the unreachable poses, and strips of one solve per method."""
    from PIL import Image

    from ikpose.jobs.clips import solve_panels
    from ikpose.jobs.solve_plan import plan_solve
    from ikpose.render.frames import FrameRenderer, clip_camera

    keys = res["config"]["methods"]
    specs = [get_method(k) for k in keys]
    labels = res["config"]["labels"]
    effs = list(res["effectors"])
    files = {}
    e = effs[0]
    sw, sh = config.strip_size
    n = len(specs)
    # unreachable: one panel per method, final poses
    fr = FrameRenderer(sw * n, int(sh * 1.2), samples=4)
    try:
        t = np.asarray(res["effectors"][e]["methods"][keys[0]]["unreachable"]["target"])
        plan = plan_solve(skel, skel.rest_pose(), e, t, specs, settings=base_settings(skel, config),
                          iterations_per_frame=config.max_iterations, hold=0)
        from ikpose.render.scene import split_viewports

        vp = split_viewports(fr.width, fr.height, n, gap=2)[0]
        poses = [tr.poses[-1] for tr in plan.tracks] + [skel.rest_pose()]
        pts = np.concatenate([np.r_[forward_kinematics(skel, p).ends] for p in poses] + [t[None]])
        cam = clip_camera(skel, pts, vp[2] / vp[3])
        fr.set_grid(skel, pts)
        img = fr.render(solve_panels(plan, plan.solve_frames - 1), cam,
                        grid_y=float(forward_kinematics(skel, skel.rest_pose()).ends[:, 1].min()))
        atomic_write(outdir / "unreachable.png", lambda f: Image.fromarray(img).save(f, format="PNG", optimize=True))
        files["unreachable"] = "unreachable.png"
    finally:
        fr.release()
    # strips: the first reachable target, iterations 0, 1, 2, 4, 8 and the last, per method
    t = np.asarray(res["effectors"][e]["targets"][0])
    plan = plan_solve(skel, skel.rest_pose(), e, t, specs, settings=base_settings(skel, config), hold=0)
    cols = [0, 1, 2, 4, 8]
    fr = FrameRenderer(sw, sh, samples=4)
    try:
        poses = [p for tr in plan.tracks for p in tr.poses]
        pts = np.r_[np.concatenate([forward_kinematics(skel, p).ends for p in poses]), t[None]]
        cam = clip_camera(skel, pts, sw / sh, lift=0.0)
        fr.set_grid(skel, pts)
        gy = float(forward_kinematics(skel, skel.rest_pose()).ends[:, 1].min())
        rows = []
        for i, tr in enumerate(plan.tracks):
            last = len(tr.poses) - 1
            ks = [k for k in cols if k < last] + [last]
            tiles = []
            for k in ks:
                p = solve_panels(plan, k)[i]
                p.title = f"it {tr.iterations[k]}" + (" (final)" if k == last else "")
                p.lines = [f"err {tr.errors[k] / res['height'] * 100:.2g}%"]
                tiles.append(fr.render([p], cam, grid_y=gy))
            while len(tiles) < len(cols) + 1:
                tiles.append(np.full_like(tiles[0], 245))
            rows.append(np.concatenate(tiles, axis=1))
        # method names in a left margin
        margin = 24 + max(int(fr.font(15).getlength(labels[k])) for k in keys)
        strip = np.full((len(rows) * sh, margin + rows[0].shape[1], 3), 250, np.uint8)
        for i, r in enumerate(rows):
            strip[i * sh:(i + 1) * sh, margin:] = r
        im = Image.fromarray(strip)
        from PIL import ImageDraw

        d = ImageDraw.Draw(im)
        f = fr.font(15)
        for i, k in enumerate(keys):
            d.rectangle([6, i * sh + sh // 2 - 14, 11, i * sh + sh // 2 + 14], fill=method_colour(k, i))
            d.text((18, i * sh + sh // 2 - 10), labels[k], font=f, fill=(30, 30, 30))
        atomic_write(outdir / "strips.png", lambda f: im.save(f, format="PNG", optimize=True))
        files["strips"] = "strips.png"
    finally:
        fr.release()
    return files


