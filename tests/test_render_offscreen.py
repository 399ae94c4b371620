import pathlib

import numpy as np
import pytest

from ikpose.render.camera import OrbitCamera

moderngl = pytest.importorskip("moderngl")
from ikpose.render import OffscreenTarget, SkeletonRenderer  # noqa: E402
from ikpose.render.meshes import grid_lines, octahedral_bone, uv_sphere  # noqa: E402

ARTIFACTS = pathlib.Path(__file__).resolve().parents[1] / "artifacts"
W, H = 640, 400
BONE = (0.85, 0.55, 0.20, 1.0)  # saturated orange, easy to find
SELECTED = (0.95, 0.25, 0.85, 1.0)  # magenta


def figure(scale=1.0):
    """A small stick figure (facing +z, left = +x), bones as (starts, ends) (n, 3)."""
    j = {
        "hips": (0, 1.0, 0),
        "spine": (0, 1.3, 0),
        "neck": (0, 1.6, 0),
        "head": (0, 1.8, 0.02),
        "lhip": (0.1, 0.95, 0),
        "lknee": (0.12, 0.5, 0.02),
        "lfoot": (0.12, 0.06, -0.02),
        "ltoe": (0.12, 0.02, 0.12),
        "rhip": (-0.1, 0.95, 0),
        "rknee": (-0.12, 0.5, 0.02),
        "rfoot": (-0.12, 0.06, -0.02),
        "rtoe": (-0.12, 0.02, 0.12),
        "lsh": (0.18, 1.55, 0),
        "lelb": (0.45, 1.35, 0),
        "lhand": (0.62, 1.15, 0.1),
        "rsh": (-0.18, 1.55, 0),
        "relb": (-0.45, 1.35, 0),
        "rhand": (-0.62, 1.15, 0.1),
    }
    pairs = [("hips", "spine"), ("spine", "neck"), ("neck", "head"), ("hips", "lhip"), ("lhip", "lknee"),
             ("lknee", "lfoot"), ("lfoot", "ltoe"), ("hips", "rhip"), ("rhip", "rknee"), ("rknee", "rfoot"),
             ("rfoot", "rtoe"), ("neck", "lsh"), ("lsh", "lelb"), ("lelb", "lhand"), ("neck", "rsh"),
             ("rsh", "relb"), ("relb", "rhand")]
    s = np.array([j[a] for a, _ in pairs], float) * scale
    e = np.array([j[b] for _, b in pairs], float) * scale
    return s, e


@pytest.fixture(scope="module")
def ctx(gl_context):
    return gl_context


@pytest.fixture(scope="module")
def renderer(ctx):
    r = SkeletonRenderer(ctx)
    yield r
    r.release()


@pytest.fixture()
def target(ctx):
    t = OffscreenTarget(ctx, W, H, samples=4)
    yield t
    t.release()


def framed_camera(s, e, aspect, view="front"):
    cam = OrbitCamera()
    cam.set_view(view)
    cam.frame(np.r_[s, e], aspect)
    return cam


def render(renderer, target, cam, s, e, colors=None, **kw):
    target.use()
    renderer.draw(cam.view_matrix(), cam.projection_matrix(target.width / target.height), s, e,
                  colors if colors is not None else BONE, grid_y=float(np.r_[s, e][:, 1].min(initial=0.0)), **kw)
    return target.read()


def is_colour(px, rgb, tol=0.18):
    """Lit version of ``rgb``: normalised colour direction close, and saturated."""
    px = np.asarray(px, float)
    a = px / (np.linalg.norm(px, axis=-1, keepdims=True) + 1e-9)
    b = np.asarray(rgb[:3], float)
    b = b / np.linalg.norm(b)
    saturated = px.max(-1) - px.min(-1) > 0.4 * px.max(-1)
    return (np.linalg.norm(a - b, axis=-1) < tol) & saturated & (px.max(-1) > 40)


def no_gizmo(img):
    """Image with the axes gizmo's bottom-left corner blanked out."""
    img = img.copy()
    img[-130:, :130] = 0
    return img


def is_background(px):
    px = np.asarray(px, float)
    return (px.max(-1) < 90) & (px.max(-1) - px.min(-1) < 12)


def test_meshes():
    p, n = octahedral_bone()
    assert p.shape == (24, 3) and n.shape == (24, 3)
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1, atol=1e-6)
    # outward normals: the centroid-to-face vector agrees with the normal
    tri = p.reshape(-1, 3, 3).mean(axis=1) - [0, 0.12, 0]
    assert np.all(np.einsum("ij,ij->i", tri, n[::3]) > 0)
    assert p[:, 1].min() == 0 and p[:, 1].max() == 1
    sp, sn = uv_sphere()
    np.testing.assert_allclose(np.linalg.norm(sp, axis=1), 1, atol=1e-6)
    t = sp.reshape(-1, 3, 3)
    assert np.all(np.einsum("ij,ij->i", np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]), t.mean(1)) > 0)
    g = grid_lines(2.0, 1.0, y=0.5)
    assert g.shape == (20, 3) and np.all(g[:, 1] == 0.5)


def test_render_figure(renderer, target):
    s, e = figure()
    cam = framed_camera(s, e, W / H, "front")
    img = render(renderer, target, cam, s, e)
    assert img.shape == (H, W, 3) and img.dtype == np.uint8
    assert img.std() > 5  # not blank
    mids, depth = cam.project((s + e) / 2, W, H)
    assert np.all(depth > 0)
    for (x, y) in mids:  # bone colour near each projected midpoint
        x, y = int(x), int(y)
        patch = img[max(y - 3, 0): y + 4, max(x - 3, 0): x + 4]
        assert is_colour(patch, BONE).any(), (x, y, patch.reshape(-1, 3)[:3])
    # nothing in the top corners and between the legs above the ground
    assert is_background(img[5, 5]) and is_background(img[5, W - 5])
    between, _ = cam.project(np.array([[0.0, 0.75, 0.0]]), W, H)
    bx, by = between[0].astype(int)
    assert is_background(img[by, bx])
    ARTIFACTS.mkdir(exist_ok=True)
    from PIL import Image

    Image.fromarray(img).save(ARTIFACTS / "render_front.png")


def test_selected_colour_and_markers_and_ghost(renderer, target):
    s, e = figure(35.0)  # CMU-sized
    cam = framed_camera(s, e, W / H, "front")
    cam.orbit(0.5, 0.25)
    colors = np.tile(BONE, (len(s), 1))
    colors[13] = SELECTED  # left forearm
    target.use()
    view, proj = cam.view_matrix(), cam.projection_matrix(W / H)
    goals = np.array([[0.7, 1.3, 0.3], [-0.5, 0.2, 0.3]]) * 35.0
    renderer.draw(view, proj, s, e, colors, grid_y=float(e[:, 1].min()),
                  markers=(goals, [(1.0, 0.85, 0.1, 1.0), (1.0, 0.3, 0.6, 1.0)], 0.7))
    s2 = s + np.array([3.0, 0, -3.0])
    renderer.draw(view, proj, s2, s2 + (e - s) * 0.98, (0.5, 0.8, 1.0, 1.0), ghost=True,
                  clear=False, show_axes=False)
    img = target.read()
    (mx, my), = cam.project(((s[13] + e[13]) / 2)[None], W, H)[0].astype(int)
    assert is_colour(img[my - 2: my + 3, mx - 2: mx + 3], SELECTED).any()
    (gx, gy), = cam.project(goals[:1], W, H)[0].astype(int)
    assert is_colour(img[gy, gx], (1.0, 0.85, 0.1))
    from PIL import Image

    ARTIFACTS.mkdir(exist_ok=True)
    Image.fromarray(img).save(ARTIFACTS / "render_selected_ghost.png")


def test_two_viewports_side_by_side(renderer, ctx):
    t = OffscreenTarget(ctx, 2 * W, H)
    try:
        s, e = figure(1.8)
        cam_l = framed_camera(s, e, W / H, "front")
        cam_r = cam_l.copy()
        cam_r.set_view("left")
        t.use()
        proj = cam_l.projection_matrix(W / H)
        renderer.draw(cam_l.view_matrix(), proj, s, e, BONE, viewport=(0, 0, W, H), grid_y=0.0)
        renderer.draw(cam_r.view_matrix(), proj, s, e, SELECTED, viewport=(W, 0, W, H), grid_y=0.0)
        img = t.read()
        left, right = no_gizmo(img[:, :W]), no_gizmo(img[:, W:])
        assert is_colour(left, BONE).sum() > 200 and is_colour(left, SELECTED).sum() == 0
        assert is_colour(right, SELECTED).sum() > 200 and is_colour(right, BONE).sum() == 0
        # each figure sits where its own camera projects it, inside its half
        (x, y), = cam_r.project(((s[1] + e[1]) / 2)[None], W, H)[0].astype(int)
        assert is_colour(right[y - 3: y + 4, x - 3: x + 4], SELECTED).any()
    finally:
        t.release()


def test_zero_length_and_degenerate_bones(renderer, target):
    s, e = figure(65.0)
    e[2] = s[2]  # zero-length neck->head
    e[0] = s[0]  # zero-length root bone
    s = np.r_[s, [[0, 0, 0]]]
    e = np.r_[e, [[0, -5.0, 0]]]  # straight down (-y, the singular direction)
    cam = framed_camera(s, e, W / H, "right")
    img = render(renderer, target, cam, s, e)
    assert img.std() > 5
    assert np.isfinite(img).all()
    (x, y), = cam.project(((s[-1] + e[-1]) / 2)[None], W, H)[0].astype(int)
    assert is_colour(img[y - 3: y + 4, x - 3: x + 4], BONE).any()
    # empty skeleton draws just the background and grid
    empty = render(renderer, target, cam, np.zeros((0, 3)), np.zeros((0, 3)))
    assert is_colour(no_gizmo(empty), BONE).sum() == 0


def test_screenshot_three_quarter(renderer, ctx):
    """Writes artifacts/render_three_quarter.png (1280x720) for a human look."""
    t = OffscreenTarget(ctx, 1280, 720)
    try:
        s, e = figure(1.8)
        cam = framed_camera(s, e, 1280 / 720, "front")
        cam.orbit(0.6, 0.3)
        colors = np.tile((0.80, 0.62, 0.38, 1.0), (len(s), 1))
        colors[12:14] = (0.35, 0.75, 0.95, 1.0)  # a "selected" chain
        goals = (np.array([[0.75, 1.45, 0.3]]), [(1.0, 0.8, 0.15, 1.0)], 0.03)
        img = render(renderer, t, cam, s, e, colors, markers=goals)
        assert img.std() > 5
        from PIL import Image

        ARTIFACTS.mkdir(exist_ok=True)
        Image.fromarray(img).save(ARTIFACTS / "render_three_quarter.png")
    finally:
        t.release()


def test_target_resize_and_no_msaa(renderer, ctx):
    t = OffscreenTarget(ctx, 64, 48, samples=0)
    try:
        assert t.samples == 0 and t.read().shape == (48, 64, 3)
        t.resize(80, 30)
        s, e = figure()
        img = render(renderer, t, framed_camera(s, e, 80 / 30), s, e)
        assert img.shape == (30, 80, 3) and is_colour(img, BONE).any()
    finally:
        t.release()
