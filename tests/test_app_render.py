"""render/scene.py offscreen (EGL): the default skeleton drawn where the camera says, in
the role colours."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("moderngl")
from ikpose.core.fk import forward_kinematics  # noqa: E402
from ikpose.formats.loading import load_skeleton  # noqa: E402
from ikpose.formats.resources import default_skeleton_path  # noqa: E402
from ikpose.render import OffscreenTarget, SkeletonRenderer, scene  # noqa: E402
from ikpose.render.camera import OrbitCamera, fit_camera  # noqa: E402

W, H = 480, 360
FLAT = scene.SceneStyle(background=(0.1, 0.1, 0.1))


@pytest.fixture(scope="module")
def gl(gl_context):
    target = OffscreenTarget(gl_context, W, H, samples=0)
    r = SkeletonRenderer(gl_context)
    yield gl_context, target, r
    r.release()
    target.release()


@pytest.fixture(scope="module")
def skel():
    return load_skeleton(default_skeleton_path())


def render(gl, skel, fk, cam, **kw):
    ctx, target, r = gl
    target.use()
    scene.draw_skeleton(r, cam, skel, fk, (0, 0, W, H), style=FLAT, framebuffer=target.fbo, **kw)
    return target.read().astype(int)


def near(img, rgb, tol=60):
    return np.abs(img - np.asarray(rgb[:3]) * 255).sum(axis=2) < tol


def test_scene_pixels(gl, skel):
    fk = forward_kinematics(skel, skel.rest_pose())
    cam = OrbitCamera(yaw=0.0, pitch=0.1)
    fit_camera(cam, skel, np.r_[fk.starts, fk.ends], W / H)
    img = render(gl, skel, fk, cam, grid=False, show_axes=False)
    bg = np.array([0.1, 0.1, 0.1]) * 255
    fg = np.abs(img - bg).sum(axis=2) > 30
    assert 0.01 < fg.mean() < 0.5  # not blank, not all skeleton
    # the silhouette is where the camera projects the bones: middles of long bones are drawn
    long_ = np.flatnonzero(skel.lengths > 0.3 * skel.lengths.max())
    mids = (fk.starts[long_] + fk.ends[long_]) / 2
    px, _ = cam.project(mids, W, H)
    hits = [fg[int(y) - 1:int(y) + 2, int(x) - 1:int(x) + 2].any() for x, y in px]
    assert np.mean(hits) > 0.9
    # far from every bone: background
    assert not fg[:10, :10].any()

    # role colours: effector (orange), pinned (crimson), chain (blue)
    img2 = render(
        gl,
        skel,
        fk,
        cam,
        effector="lfemur",
        chain=[skel.index("lowerback"), skel.index("upperback"), skel.index("lhumerus")],
        pinned=["rfemur"],
        grid=False,
        show_axes=False,
    )
    st = FLAT
    for role in ("effector", "pinned", "chain"):
        assert near(img2, getattr(st, role), tol=150).sum() > 20, role
    # the effector colour sits on the effector bone's projection
    i = skel.index("lfemur")
    (x, y), = cam.project(((fk.starts[i] + fk.ends[i]) / 2)[None], W, H)[0]
    patch = img2[int(y) - 3:int(y) + 4, int(x) - 3:int(x) + 4]
    assert near(patch, st.effector, tol=200).any()


def test_target_marker_and_split_viewports(gl, skel):
    fk = forward_kinematics(skel, skel.rest_pose())
    cam = OrbitCamera(yaw=0.0, pitch=0.0)
    fit_camera(cam, skel, np.r_[fk.starts, fk.ends], W / H)
    target = fk.ends[skel.index("lhand")] + np.array([0.0, 8.0, 0.0])
    img = render(gl, skel, fk, cam, effector="lhand", targets=[(target, "target")], grid=False, show_axes=False)
    (x, y), = cam.project(target[None], W, H)[0]
    assert near(img[int(y) - 2:int(y) + 3, int(x) - 2:int(x) + 3], FLAT.target_marker, tol=220).any()
    vps = scene.split_viewports(1000, 500, 3, gap=2)
    assert [v[2] for v in vps] == [332, 332, 332] and vps[-1][0] + vps[-1][2] == 1000
    assert scene.floor_height(fk.ends) == pytest.approx(fk.ends[:, 1].min())


def test_gui_headless_frames_and_state_file(tmp_path):
    """The whole app on the glfw null platform: a few frames, a screenshot and the state file."""
    import json
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    shot, state = tmp_path / "f.png", tmp_path / "s.json"
    r = subprocess.run([sys.executable, "-m", "ikpose", "gui", "--headless", "--frames", "4", "--state-out", str(state),
                        "--screenshot", str(shot), "--size", "800x500"],
                       env={**__import__("os").environ, "PYTHONPATH": str(root / "src")}, cwd=tmp_path,
                       capture_output=True, text=True, timeout=60)
    if r.returncode != 0 and "glfw" in r.stderr.lower() and "platform" in r.stderr.lower():
        pytest.skip(f"glfw null platform unavailable: {r.stderr[-300:]}")
    assert r.returncode == 0, r.stderr[-2000:]
    d = json.loads(state.read_text())
    assert d["window"] == [800, 500] and d["frame_count"] >= 3
    from PIL import Image

    img = np.asarray(Image.open(shot))
    assert img.shape == (500, 800, 3) and img.std() > 10
    assert not (tmp_path / "imgui.ini").exists()


def test_gui_headless_compare_mode_draws_every_run_in_its_colour(tmp_path):
    """`ikpose gui --compare`: two copies side by side, each in its method's colour."""
    import json
    import subprocess
    import sys

    from ikpose.solvers.methods import method_colour

    shot, state = tmp_path / "c.png", tmp_path / "s.json"
    r = subprocess.run([sys.executable, "-m", "ikpose", "gui", "--headless", "--frames", "4", "--compare",
                        "--solver", "dls", "--state-out", str(state), "--screenshot", str(shot), "--size", "1000x560"],
                       cwd=tmp_path, capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr[-2000:]
    d = json.loads(state.read_text())
    assert d["compare"]["enabled"] and [run["method"] for run in d["compare"]["runs"]] == ["dls", "ccd"]
    from PIL import Image

    img = np.asarray(Image.open(shot)).astype(int)
    x, y, w, h = d["viewport"]  # the first of the two side-by-side views
    for i, key in enumerate(("dls", "ccd")):
        view = img[y:y + h, x + i * (w + 2):x + i * (w + 2) + w]
        # the label's colour square is drawn in exactly the method's colour
        hits = np.all(np.abs(view - np.array(method_colour(key))) <= 2, axis=-1)
        assert hits.sum() >= 30, (key, int(hits.sum()))
