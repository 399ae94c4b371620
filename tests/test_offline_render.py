"""Headless rendering (ikpose.jobs.clips): solve videos, compare panels, motion playback.

Small sizes (480x360 and less) and few frames, so the module runs in a few seconds.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ikpose.core.fk import forward_kinematics
from ikpose.core.skeleton import Pose
from ikpose.formats.loading import load_skeleton
from ikpose.solvers import IKSettings

pytest.importorskip("moderngl")
from conftest import need_gl  # noqa: E402
from ikpose.jobs.clips import motion_frame_indices, render_motion, render_solve, solve_panels  # noqa: E402
from ikpose.jobs.progress import Progress  # noqa: E402
from ikpose.jobs.solve_plan import plan_solve  # noqa: E402
from ikpose.solvers.methods import get_method, method_colour, method_keys  # noqa: E402

W, H = 480, 360


@pytest.fixture(scope="module", autouse=True)
def _gl():
    need_gl()


@pytest.fixture(scope="module")
def skel(default_asf):
    return load_skeleton(default_asf)


def reachable_target(skel, bone="lhand", seed=3, chain=3):
    rng = np.random.default_rng(seed)
    pose = skel.rest_pose()
    sl = skel.chain_dofs(bone, length=chain)
    lo, hi = skel.limits[sl, 0], skel.limits[sl, 1]
    pose.dofs[sl] = lo + (hi - lo) * rng.uniform(0.3, 0.7, len(sl))
    return forward_kinematics(skel, pose).ends[skel.index(bone)]


def decode(path):
    import imageio.v2 as imageio

    with imageio.get_reader(str(path)) as r:
        return [np.asarray(f) for f in r]


def png_frames(directory):
    from PIL import Image

    return [np.asarray(Image.open(p).convert("RGB")) for p in sorted(directory.glob("frame_*.png"))]


def orange_mask(img):
    """Pixels of the effector's colour (SceneStyle.effector, orange, lit)."""
    f = img.astype(np.float32)
    r, g, b = f[..., 0], f[..., 1], f[..., 2]
    return (r > 110) & (g > 0.38 * r) & (g < 0.70 * r) & (b < 0.35 * r)


def magenta_mask(img):
    f = img.astype(np.float32)
    r, g, b = f[..., 0], f[..., 1], f[..., 2]
    return (r > 90) & (b > 90) & (g < 0.55 * np.minimum(r, b))


def near(mask, px, radius):
    h, w = mask.shape
    yy, xx = np.mgrid[0:h, 0:w]
    return int(np.sum(mask & ((xx + 0.5 - px[0]) ** 2 + (yy + 0.5 - px[1]) ** 2 <= radius ** 2)))


def expected_frames(plan, hold, fps, k):
    return 1 + max(math.ceil(t.iterations[-1] / k) for t in plan.tracks) + round(hold * fps)


def test_solve_video_mp4_frames_motion_and_effector_at_target(tmp_path, skel):
    target = reachable_target(skel)
    settings = IKSettings(chain_length=3)
    hold, fps, k = 0.5, 24, 1
    plan = plan_solve(skel, skel.rest_pose(), "lhand", target, [get_method("dls")], settings=settings,
                      iterations_per_frame=k, hold=hold, fps=fps)
    assert plan.tracks[0].reasons[-1] == "converged"
    n = expected_frames(plan, hold, fps, k)
    assert plan.n_frames == n
    out = tmp_path / "solve.mp4"
    from ikpose.render.scene import SceneStyle

    # a vivid effector and a small target marker, so the effector shows around the marker
    style = SceneStyle(effector=(1.0, 0.0, 1.0, 1.0), marker_scale=0.006)
    st = render_solve(plan, out, size=(W, H), progress=False, style=style)
    frames = decode(out)
    assert st.frames == n and len(frames) == n
    assert frames[0].shape == (H, W, 3)
    # the picture changes while the solver moves, and stands still during the hold
    def changed(a, b):  # share of pixels that changed by more than codec noise
        return float(np.mean(np.abs(a.astype(int) - b).max(axis=-1) > 48))

    moving = [changed(frames[i + 1], frames[i]) for i in range(3)]
    assert min(moving) > 5e-4, moving
    assert changed(frames[plan.solve_frames - 1], frames[0]) > 3e-3
    held = [changed(frames[-1], frames[-1 - i]) for i in range(1, round(hold * fps))]
    assert max(held) < 2e-4, held
    # the last frame shows the effector at the target; the first does not
    px, depth = st.camera.project(target[None], W, H)
    assert depth[0] > 0 and 0 <= px[0, 0] < W and 0 <= px[0, 1] < H
    e0 = forward_kinematics(skel, skel.rest_pose()).ends[skel.index("lhand")]
    px0, _ = st.camera.project(e0[None], W, H)
    assert np.linalg.norm(px0 - px) > 40  # the hand starts well away from the target
    assert near(magenta_mask(frames[-1]), px[0], 8) >= 4
    assert near(magenta_mask(frames[0]), px[0], 12) == 0
    assert near(magenta_mask(frames[0]), px0[0], 8) >= 4


def test_iterations_per_frame_and_gif(tmp_path, skel):
    target = reachable_target(skel, "rfoot", seed=5)
    k, hold, fps = 3, 0.25, 20
    plan = plan_solve(
        skel,
        skel.rest_pose(),
        "rfoot",
        target,
        [get_method("ccd")],
        settings=IKSettings(chain_length=3, max_iterations=40),
        iterations_per_frame=k,
        hold=hold,
        fps=fps,
    )
    t = plan.tracks[0]
    assert all(0 < b - a <= k for a, b in zip(t.iterations[:-1], t.iterations[1:], strict=False))
    out = tmp_path / "solve.gif"
    render_solve(plan, out, size=(240, 180), progress=False)
    from PIL import Image

    with Image.open(out) as im:
        assert im.n_frames == expected_frames(plan, hold, fps, k) and im.size == (240, 180)
        total = 0
        for i in range(im.n_frames):
            im.seek(i)
            total += im.info["duration"]
    assert abs(total / 1000 - plan.n_frames / fps) < 0.011


def test_compare_panels_labelled_and_all_chase_the_same_target(tmp_path, skel):
    target = reachable_target(skel, seed=11)
    keys = ["ccd", "jacobian-numeric", "dls"]
    plan = plan_solve(skel, skel.rest_pose(), "lhand", target, [get_method(k) for k in keys],
                      settings=IKSettings(chain_length=3, max_iterations=30), iterations_per_frame=2, hold=0.1, fps=20)
    # every copy starts from the same pose and chases the same target
    assert all(np.array_equal(t.poses[0].dofs, plan.tracks[0].poses[0].dofs) for t in plan.tracks)
    assert len({t.errors[0] for t in plan.tracks}) == 1
    out = tmp_path / "cmp"
    st = render_solve(plan, out, size=(720, 300), progress=False)
    frames = png_frames(out)
    assert len(frames) == plan.n_frames
    assert len(st.viewports) == 3
    last = frames[-1]
    for i, ((x, y, w, h), key) in enumerate(zip(st.viewports, keys, strict=False)):
        top = 300 - (y + h)
        box = last[top:top + 80, x:x + w]
        accent = np.array(method_colour(key, i))
        assert np.sum(np.all(box == accent, axis=-1)) > 20, key  # the panel's accent bar
        assert np.sum(np.all(box > 200, axis=-1)) > 25, key  # white title text
        # the panel's copy reached (or got close to) the target
        px, _ = st.camera.project(target[None], w, h)
        mask = orange_mask(last[top:top + h, x:x + w])
        assert near(mask, px[0], 14) >= 2, key
    # the label text differs between methods (names) and over time (iteration numbers)
    x, y, w, h = st.viewports[2]
    assert not np.array_equal(frames[0][300 - h:300 - h + 60, x:x + w], frames[-1][300 - h:300 - h + 60, x:x + w])


def test_labels_match_the_plan(skel):
    target = reachable_target(skel)
    plan = plan_solve(skel, skel.rest_pose(), "lhand", target, [get_method("ccd"), get_method("jacobian")],
                      settings=IKSettings(chain_length=3, max_iterations=20))
    panels = solve_panels(plan, 3)
    assert [p.title for p in panels] == ["CCD", "Jacobian pinv (analytic)"]
    assert panels[0].lines[0] == f"iteration {plan.tracks[0].iterations[3]}"
    assert panels[1].lines[1].startswith(f"error {plan.tracks[1].errors[min(3, len(plan.tracks[1].errors) - 1)]:.3g}")


def test_method_names():
    assert method_keys()[:4] == ["ccd", "jacobian-analytic", "jacobian-numeric", "dls"]
    assert get_method("jacobian", jacobian="numeric").key == "jacobian-numeric"
    assert dict(get_method("jacobian-numeric").overrides) == {"jacobian": "numeric"}
    with pytest.raises(Exception, match="unknown solver"):
        get_method("fabrik-9000")
    with pytest.raises(Exception, match="unknown solver"):
        get_method("jacobian-symbolic")


def test_motion_playback_frames(tmp_path, skel):
    from ikpose.formats.amc import Motion

    F = 61
    dofs = np.zeros((F, skel.n_dofs))
    sl = skel.dof_slice("lfemur")
    dofs[:, sl.start] = np.linspace(0, -1.2, F)
    root = np.tile(skel.rest_pose().root_translation, (F, 1))
    root[:, 2] += np.linspace(0, 10, F)
    motion = Motion("walk.amc", np.arange(1, F + 1), Pose(root, dofs), True)
    idx = motion_frame_indices(F, 120.0, 30.0)
    assert len(idx) == 16 and idx[0] == 0 and idx[-1] == 60 and np.all(np.diff(idx) == 4)
    out = tmp_path / "motion.mp4"
    st = render_motion(skel, motion, out, fps=30, motion_fps=120, size=(320, 240), progress=False)
    frames = decode(out)
    assert st.frames == len(frames) == 16 and frames[0].shape == (240, 320, 3)
    assert np.abs(frames[-1].astype(int) - frames[0]).mean() > 0.5
    # from a given frame on
    st2 = render_motion(skel, motion, tmp_path / "m2", fps=30, motion_fps=120, start_frame=41, size=(64, 48),
                        progress=False)
    assert st2.frames == 6


def test_progress_bar_text():
    import io

    s = io.StringIO()
    p = Progress(8, "render", stream=s)
    for i in range(1, 9):
        p.update(i)
    p.finish()
    lines = s.getvalue().splitlines()
    assert lines[0].startswith("render: 1/8") and lines[-1].startswith("render: 8/8 frames (100%)")
    assert len(lines) == 5  # a line at 0-25-50-75-100% on a pipe
