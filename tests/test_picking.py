import numpy as np
import pytest

from ikpose.app.picking import pick_capsule, pick_point, ray_capsule_entry, ray_segment_distance

EYE = np.array([0.0, 0.0, 10.0])
D = np.array([0.0, 0.0, -1.0])


def test_ray_segment_hand_cases():
    starts = np.array([[-1.0, 0.5, 0], [0, 0, 3], [2, 0, 0], [0, 3, 20], [0, 2, 0], [0, 0, 0]])
    ends = np.array([[1.0, 0.5, 0], [0, 0, 3], [2, 0, -5], [0, 3, 25], [0, 2, 0], [0, 0, -4]])
    dist, t = ray_segment_distance(EYE, D * 3, starts, ends)
    # crossing segment 0.5 above the ray at z=0
    assert dist[0] == pytest.approx(0.5) and t[0] == pytest.approx(10.0)
    # zero-length segment (a point) on the ray
    assert dist[1] == pytest.approx(0.0) and t[1] == pytest.approx(7.0)
    # parallel segment 2 away: distance 2, front-most closest point (its near end)
    assert dist[2] == pytest.approx(2.0) and t[2] == pytest.approx(10.0)
    # segment behind the ray origin: closest to the origin (t = 0)
    assert dist[3] == pytest.approx(np.hypot(3, 10)) and t[3] == 0.0
    # zero-length segment off the ray
    assert dist[4] == pytest.approx(2.0) and t[4] == pytest.approx(10.0)
    # segment along the ray itself: distance 0 from its first point
    assert dist[5] == pytest.approx(0.0) and t[5] == pytest.approx(10.0)


def test_pick_capsule_body_miss_and_order():
    # vertical bone from y=-2 to y=2 at z=0; the ray hits the middle of its body
    starts = np.array([[0.0, -2, 0]])
    ends = np.array([[0.0, 2, 0]])
    assert pick_capsule(EYE, D, starts, ends, 0.1) == 0
    assert ray_capsule_entry(EYE, D, starts, ends, 0.1)[0] == pytest.approx(9.9)
    assert pick_capsule(EYE + [0.099, 0, 0], D, starts, ends, 0.1) == 0
    assert pick_capsule(EYE + [0.101, 0, 0], D, starts, ends, 0.1) is None
    assert pick_capsule(EYE + [0, 2.09, 0], D, starts, ends, 0.1) == 0  # end cap
    assert pick_capsule(EYE + [0, 2.11, 0], D, starts, ends, 0.1) is None
    # two bones on the ray: the nearer wins regardless of order or radius
    s2 = np.array([[0.0, -2, -3], [0.0, -2, 2]])
    e2 = np.array([[0.0, 2, -3], [0.0, 2, 2]])
    assert pick_capsule(EYE, D, s2, e2, [1.0, 0.1]) == 1
    assert pick_capsule(EYE, D, s2[::-1], e2[::-1], [0.1, 1.0]) == 0
    # a fat far bone whose surface is closer than a thin bone's axis beyond it
    s3 = np.array([[0.0, -2, 0.0], [0.0, -2, -0.5]])
    e3 = np.array([[0.0, 2, 0.0], [0.0, 2, -0.5]])
    assert pick_capsule(EYE, D, s3, e3, [0.1, 1.0]) == 1
    assert pick_capsule(EYE, -D, starts, ends, 0.1) is None  # pointing away
    assert pick_capsule(EYE, D, np.zeros((0, 3)), np.zeros((0, 3)), 0.1) is None


def test_pick_capsule_zero_length_and_parallel():
    # zero-length bone: a ball
    p = np.array([[0.0, 0.0, 1.0]])
    assert pick_capsule(EYE, D, p, p, 0.2) == 0
    assert ray_capsule_entry(EYE, D, p, p, 0.2)[0] == pytest.approx(8.8)
    assert pick_capsule(EYE + [0.25, 0, 0], D, p, p, 0.2) is None
    # bone parallel to the ray: first hit is its near cap
    s, e = np.array([[0.05, 0, -4.0]]), np.array([[0.05, 0, 4.0]])
    assert ray_capsule_entry(EYE, D, s, e, 0.1)[0] == pytest.approx(6 - np.sqrt(0.1**2 - 0.05**2))
    assert pick_capsule(EYE + [0.2, 0, 0], D, s, e, 0.1) is None
    # origin inside a capsule -> t = 0
    assert ray_capsule_entry(EYE, D, np.array([[0, 0, 9.0]]), np.array([[0, 0, 11.0]]), 0.5)[0] == 0.0


def test_pick_point():
    pts = np.array([[0.0, 0, -1], [0.0, 0, 3], [1.0, 0, 5]])
    assert pick_point(EYE, D, pts, 0.1) == 1
    assert pick_point(EYE + [1, 0, 0], D, pts, 0.1) == 2
    assert pick_point(EYE + [0.5, 0, 0], D, pts, 0.1) is None
    assert pick_point(EYE, D, pts, [0.1, 0.1, 2.0]) == 2


def _point_segment_dist(p, s0, s1):
    a = s1 - s0
    aa = np.einsum("ij,ij->i", a, a)
    s = np.clip(np.einsum("kij,ij->ki", p[:, None, :] - s0[None], a) / np.where(aa > 0, aa, 1), 0, 1)
    q = s0[None] + s[..., None] * a[None]
    return np.linalg.norm(p[:, None, :] - q, axis=2)  # (k, n)


def test_randomized_against_brute_force():
    rng = np.random.default_rng(7)
    ts = np.linspace(0.0, 40.0, 40001)
    for _ in range(20):
        n = 8
        o = rng.normal(size=3) * 3
        d = rng.normal(size=3)
        d /= np.linalg.norm(d)
        starts = o + d * rng.uniform(2, 15, size=(n, 1)) + rng.normal(size=(n, 3))
        ends = starts + rng.normal(size=(n, 3)) * rng.choice([0.0, 1.0, 3.0], size=(n, 1))
        radii = rng.uniform(0.05, 0.8, size=n)
        pts = o + ts[:, None] * d  # dense ray samples
        dd = _point_segment_dist(pts, starts, ends)  # (k, n)
        dist, t = ray_segment_distance(o, d, starts, ends)
        k = dd.argmin(axis=0)
        ref = dd.min(axis=0)
        assert np.all(dist <= ref + 1e-9)
        assert np.all(ref - dist < 1e-3)
        np.testing.assert_allclose(t, ts[k], atol=2e-2)
        # first entry into each capsule, and the picked index
        inside = dd <= radii
        first = np.where(inside.any(axis=0), ts[inside.argmax(axis=0)], np.inf)
        entry = ray_capsule_entry(o, d, starts, ends, radii)
        finite = np.isfinite(first)
        np.testing.assert_allclose(entry[finite], first[finite], atol=2e-3)
        assert np.all(np.isfinite(entry) == finite | (np.abs(dist - radii) < 1e-3))
        got = pick_capsule(o, d, starts, ends, radii)
        if finite.any():
            assert got is not None and first[got] <= first.min() + 1e-3
        else:
            assert got is None or abs(dist[got] - radii[got]) < 1e-3


# -- which bone a click means: nearest axis among the overlapping capsules, cycling

from ikpose.app import view as V  # noqa: E402
from ikpose.app.picking import cycle_next, rank_capsule_hits, ray_capsule_exit  # noqa: E402


def test_capsule_exit_is_the_far_side():
    starts, ends = np.array([[0.0, -2, 0], [0.0, 0, 1.0]]), np.array([[0.0, 2, 0], [0.0, 0, 1.0]])
    np.testing.assert_allclose(ray_capsule_exit(EYE, D, starts, ends, [0.1, 0.5]), [10.1, 9.5])
    assert ray_capsule_exit(EYE + [1, 0, 0], D, starts, ends, 0.1)[0] == np.inf


def test_ranking_prefers_the_axis_under_the_ray_not_the_nearest_surface():
    # a "hand" along x at z=0 and a "thumb" beside it, nearer the camera and 0.15 off the ray:
    # the ray enters the thumb first, but passes through the hand's axis
    starts = np.array([[-1.0, 0, 0], [-1.0, 0.15, 0.6]])
    ends = np.array([[1.0, 0, 0], [0.5, 0.15, 0.6]])
    assert ray_capsule_entry(EYE, D, starts, ends, 0.37).argmin() == 1  # the old rule's pick
    assert rank_capsule_hits(EYE, D, starts, ends, 0.37) == [0, 1]
    # a fat "shin" down to the ankle, where a thin "foot" starts: a click a quarter of the way
    # along the foot is inside the shin's end ball, nearer the camera, yet picks the foot
    starts = np.array([[0.0, 5, 0], [0.0, 0.0, 0]])
    ends = np.array([[0.0, 0.0, 0], [2.0, 0.0, 0.0]])
    ray_o = np.array([0.5, 0.0, 10.0])
    assert ray_capsule_entry(ray_o, D, starts, ends, [0.86, 0.35]).argmin() == 0
    assert rank_capsule_hits(ray_o, D, starts, ends, [0.86, 0.35]) == [1, 0]


def test_ranking_at_a_joint_and_behind():
    # parent ending where two children start: a click on the joint picks the parent
    starts = np.array([[-2.0, 0, 0], [0.0, 0, 0], [0.0, 0, 0]])
    ends = np.array([[0.0, 0, 0], [2.0, 0, 0], [1.0, 1.0, 0]])
    assert rank_capsule_hits(EYE, D, starts, ends, 0.3)[0] == 0
    # a bone far behind the one the ray enters first comes after it, however central it is
    starts = np.array([[-1.0, 0.2, 3.0], [-1.0, 0.0, -3.0]])
    ends = np.array([[1.0, 0.2, 3.0], [1.0, 0.0, -3.0]])
    assert rank_capsule_hits(EYE, D, starts, ends, 0.3) == [0, 1]
    assert rank_capsule_hits(EYE, -D, starts, ends, 0.3) == []


def test_cycle_next_wraps_round():
    assert cycle_next([4, 7, 2], 4) == 7 and cycle_next([4, 7, 2], 2) == 4
    assert cycle_next([4, 7, 2], 9) == 4 and cycle_next([], 4) is None


def _front_state(path, view="front"):
    from ikpose.app import commands as C
    from ikpose.formats.loading import load_skeleton

    st = C.new_state(load_skeleton(path), window=(1280, 720))
    st.viewport = (250, 23, 680, 697)
    C.set_view(st, view)
    C.frame_all(st)
    return st


def _pixel_along(st, bone, s):
    fk = st.fk()
    b = st.skeleton.index(bone)
    x, y, w, h = st.viewport
    p, _ = st.camera.project((fk.starts[b] + s * (fk.ends[b] - fk.starts[b]))[None], w, h)
    return p[0, 0] + x, p[0, 1] + y


SPOTS = (0.25, 0.5, 0.75, 1.0)  # along the bone, 1.0 its end


def test_clicks_on_the_hand_from_the_front_pick_the_hand(default_asf):

    st = _front_state(default_asf)
    for s in SPOTS:
        assert V.pick(st, *_pixel_along(st, "lhand", s)) == "lhand", s
    assert "lthumb" in V.pick_candidates(st, *_pixel_along(st, "lhand", 0.5))  # the thumb does cover it


def _foot_skeletons():
    from conftest import ASF_FILES, mocap_params

    return mocap_params([pytest.param(p, id=p.name) for p in ASF_FILES if p.parent.name == "cmu"]
                        + [pytest.param(p, id=p.name) for p in ASF_FILES if "vicon" in p.name])


@pytest.mark.parametrize("path", _foot_skeletons())
@pytest.mark.parametrize("view", ["front", "left"])
def test_clicks_on_a_foot_pick_the_foot_not_the_shin(path, view):

    st = _front_state(path, view)
    for foot in ("lfoot", "rfoot") if view == "front" else ("lfoot",):  # the right foot hides behind from the left
        for s in SPOTS[:-1]:  # (the end: the toes start there, pointing at the camera from the front)
            assert V.pick(st, *_pixel_along(st, foot, s)) == foot, (foot, s)


def test_a_repeated_click_cycles_and_a_marker_drag_keeps_the_bone(default_asf):
    from ikpose.app import commands as C

    st = _front_state(default_asf)
    spot = _pixel_along(st, "lhand", 0.5)
    cands = V.pick_candidates(st, *spot)
    assert len(cands) >= 2
    seen = []
    for _ in range(len(cands) + 1):
        C.click(st, *spot)
        C.release_click(st)
        seen.append(st.effector)
    assert seen == cands + [cands[0]]  # first the best, then each overlapping bone, round again
    assert not st.handles and len(st.history) == 0  # clicks leave no goal and no undo step
    # a click a few pixels away from the last starts over at the best bone there
    C.click(st, spot[0] + 12, spot[1])
    C.release_click(st)
    assert st.effector == V.pick(st, spot[0] + 12, spot[1])
    # drag the thumb's target; pressing on its marker again and dragging keeps the thumb,
    # though the hand's axis is nearer the ray there
    C.select(st, "lthumb")
    target = C.end_position(st, "lthumb")
    C.set_target(st, "lthumb", target)
    x, y, w, h = st.viewport
    p, _ = st.camera.project(target[None], w, h)
    px, py = p[0, 0] + x, p[0, 1] + y
    assert V.marker_under(st, px, py, "lthumb")
    C.click(st, px, py)
    assert st.drag is not None and st.drag.bone == "lthumb"
    C.move_drag(st, px + 15, py - 10)
    C.release_click(st)
    assert st.effector == "lthumb" and st.drag is None
    g = st.handle_for("lthumb")
    assert g is not None and np.linalg.norm(np.asarray(g.target) - target) > 0.1
