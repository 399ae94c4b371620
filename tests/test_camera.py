import math

import numpy as np
import pytest

from ikpose.render.camera import OrbitCamera, depth_drag, drag_plane_point

W, H = 640, 360


def cam(**kw):
    c = OrbitCamera(target=np.array([1.0, 2.0, -0.5]), distance=7.0, yaw=0.7, pitch=0.3, **kw)
    c.scene_radius = 2.0
    return c


def test_view_is_rigid_and_eye_maps_to_origin():
    c = cam()
    v = c.view_matrix()
    np.testing.assert_allclose(v[:3, :3] @ v[:3, :3].T, np.eye(3), atol=1e-12)
    assert np.linalg.det(v[:3, :3]) == pytest.approx(1.0)
    np.testing.assert_allclose(v @ np.r_[c.eye(), 1.0], [0, 0, 0, 1], atol=1e-12)
    # the target is straight ahead (-z) at the orbit distance
    np.testing.assert_allclose(v @ np.r_[c.target, 1.0], [0, 0, -7.0, 1], atol=1e-12)


def test_target_projects_to_centre_and_known_point():
    c = cam()
    px, depth = c.project(c.target[None], W, H)
    np.testing.assert_allclose(px[0], [W / 2, H / 2], atol=1e-9)
    assert depth[0] == pytest.approx(7.0)
    # a point one unit along camera-right at target depth: x offset = f/aspect * 1/7 in NDC
    p = c.target + c.right()
    px, _ = c.project(p[None], W, H)
    f = 1 / math.tan(c.fov_y / 2)
    np.testing.assert_allclose(px[0], [W / 2 + (f / (W / H)) / 7.0 * W / 2, H / 2], atol=1e-9)
    # camera-up goes up on screen (smaller y)
    px, _ = c.project((c.target + c.up())[None], W, H)
    assert px[0, 1] < H / 2


def test_projection_depth_range():
    c = cam()
    near, far = c.near_far()
    P = c.projection_matrix(W / H)
    for z, want in ((near, -1.0), (far, 1.0)):
        h = P @ np.array([0, 0, -z, 1.0])
        assert h[2] / h[3] == pytest.approx(want)


@pytest.mark.parametrize("scale", [1e-2, 1.8, 35.0, 65.0, 1e3])
def test_near_far_scale_with_scene(scale):
    c = OrbitCamera()
    pts = np.random.default_rng(0).normal(size=(50, 3)) * scale
    c.frame(pts, W / H)
    near, far = c.near_far()
    depth = c.project(pts, W, H)[1]
    assert near < depth.min() and depth.max() < far
    assert far / near < 1e4


def test_ray_project_round_trip():
    c = cam()
    rng = np.random.default_rng(1)
    for _ in range(20):
        px, py = rng.uniform(0, W), rng.uniform(0, H)
        o, d = c.ray_from_pixel(px, py, W, H)
        assert np.linalg.norm(d) == pytest.approx(1.0)
        np.testing.assert_allclose(o, c.eye())
        pts = o + d[None] * rng.uniform(0.5, 20, size=(3, 1))
        pix, depth = c.project(pts, W, H)
        np.testing.assert_allclose(pix, np.tile([px, py], (3, 1)), atol=1e-7)
        assert np.all(depth > 0)


def test_pan_keeps_point_under_cursor():
    c = cam()
    p = c.target + 0.3 * c.right() - 0.2 * c.up()  # a point at target depth
    before, _ = c.project(p[None], W, H)
    c.pan(37.0, -21.0, H)
    after, _ = c.project(p[None], W, H)
    np.testing.assert_allclose(after[0] - before[0], [37.0, -21.0], atol=1e-7)


def test_orbit_clamps_pitch_and_zoom_clamps():
    c = cam()
    c.orbit(0.1, 10.0)
    assert 0 < c.pitch < math.pi / 2
    np.testing.assert_allclose(np.linalg.norm(c.eye() - c.target), c.distance)
    assert np.all(np.isfinite(c.view_matrix()))
    c.zoom(1e-9)
    assert c.distance == pytest.approx(0.02 * c.scene_radius)
    c.zoom(1e12)
    assert c.distance == pytest.approx(200 * c.scene_radius)


@pytest.mark.parametrize("seed", range(5))
def test_frame_fits_clouds_of_any_size(seed):
    rng = np.random.default_rng(seed)
    scale = 10.0 ** rng.uniform(-2, 3)
    pts = rng.normal(size=(rng.integers(1, 200), 3)) * scale * rng.uniform(0.1, 3, size=3)
    pts += rng.normal(size=3) * scale * 5
    for w, h in ((W, H), (300, 800)):
        c = OrbitCamera(yaw=rng.uniform(-3, 3), pitch=rng.uniform(-1.4, 1.4))
        f0 = c.forward()
        c.frame(pts, w / h)
        np.testing.assert_allclose(c.forward(), f0)
        pix, depth = c.project(pts, w, h)
        assert np.all(depth > 0)
        assert np.all((pix >= 0) & (pix <= [w, h]))


def test_named_views():
    c = cam()
    c.set_view("front")
    np.testing.assert_allclose(c.forward(), [0, 0, -1], atol=1e-12)
    np.testing.assert_allclose(c.right(), [1, 0, 0], atol=1e-12)  # character's left on screen right
    assert c.eye()[2] > c.target[2]
    c.set_view("back")
    np.testing.assert_allclose(c.forward(), [0, 0, 1], atol=1e-12)
    c.set_view("left")
    np.testing.assert_allclose(c.forward(), [-1, 0, 0], atol=1e-12)
    c.set_view("right")
    np.testing.assert_allclose(c.forward(), [1, 0, 0], atol=1e-12)
    c.set_view("top")
    assert c.forward()[1] < -0.999
    assert np.all(np.isfinite(c.view_matrix()))
    with pytest.raises(ValueError):
        c.set_view("sideways")


def test_copy_is_independent():
    c = cam()
    d = c.copy()
    d.pan(10, 10, H)
    d.orbit(1, 0)
    assert not np.allclose(c.target, d.target)
    assert c.yaw != d.yaw


def test_drag_plane_point():
    c = cam()
    anchor = c.target + np.array([0.4, -0.3, 0.2])
    pix, _ = c.project(anchor[None], W, H)
    np.testing.assert_allclose(drag_plane_point(c, anchor, *pix[0], W, H), anchor, atol=1e-9)
    q = drag_plane_point(c, anchor, pix[0, 0] + 50, pix[0, 1] - 30, W, H)
    assert (q - anchor) @ c.forward() == pytest.approx(0.0, abs=1e-9)
    np.testing.assert_allclose(c.project(q[None], W, H)[0][0], pix[0] + [50, -30], atol=1e-7)
    behind = c.eye() - c.forward()
    np.testing.assert_allclose(drag_plane_point(c, behind, 10, 10, W, H), behind)


def test_depth_drag_stays_under_cursor():
    c = cam()
    p = c.target + np.array([0.5, 0.2, 0.1])
    pix0, d0 = c.project(p[None], W, H)
    q = depth_drag(c, p, 40.0, H)
    pix1, d1 = c.project(q[None], W, H)
    np.testing.assert_allclose(pix1, pix0, atol=1e-7)
    assert d1[0] > d0[0]
    # scaled to the scene: same pixel drag moves a 100x bigger scene 100x further
    big = OrbitCamera(target=c.target * 100, distance=700.0, yaw=c.yaw, pitch=c.pitch)
    qb = depth_drag(big, p * 100, 40.0, H)
    assert np.linalg.norm(qb - p * 100) == pytest.approx(100 * np.linalg.norm(q - p))
    assert np.all(np.isfinite(depth_drag(c, p, -1e9, H)))
