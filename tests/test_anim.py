"""The animation layer (ikpose.anim): keys, interpolation, layered edits, constraints, baking."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import need_mocap
from ikpose.anim import Animation, Constraint, Key, bake
from ikpose.anim.cache import BakeCache
from ikpose.anim.curves import interpolate, tangents
from ikpose.anim.layers import _free_turns
from ikpose.core.fk import forward_kinematics
from ikpose.core.skeleton import Pose
from ikpose.errors import AnimationError
from ikpose.formats.loading import load_motion, load_skeleton
from ikpose.formats.resources import default_skeleton_path


@pytest.fixture(scope="module")
def skel():
    return load_skeleton(default_skeleton_path())


@pytest.fixture(scope="module")
def clip():
    s = load_skeleton(need_mocap("cmu/16.asf"))
    return s, load_motion(need_mocap("cmu/16_15.amc"), s)


def random_key(skel, frame, rng, interpolation="smooth", **kw) -> Key:
    lo, hi = skel.limits[:, 0], skel.limits[:, 1]
    lo, hi = np.maximum(lo, -np.pi), np.minimum(hi, np.pi)
    dofs = lo + (hi - lo) * rng.random(skel.n_dofs)
    root = np.asarray(skel.rest.root_translation) + rng.normal(0, 0.1 * skel.height, 3)
    return Key(frame, np.concatenate([dofs, root]), interpolation=interpolation, **kw)


def _rest(skel) -> np.ndarray:
    return np.concatenate([skel.rest.dofs, skel.rest.root_translation])


def positions(skel, states) -> np.ndarray:
    fk = forward_kinematics(skel, Pose(states[..., -3:], states[..., :-3]))
    return np.asarray(fk.ends)


def in_limits(skel, states, base=None) -> bool:
    lo, hi = skel.limits[:, 0], skel.limits[:, 1]
    if base is not None:
        lo, hi = np.minimum(lo, base), np.maximum(hi, base)
    d = states[:, :-3]
    return bool(np.all(d >= lo - 1e-12) and np.all(d <= hi + 1e-12))


def test_keys_are_exact_and_frames_stay_in_limits(skel):
    rng = np.random.default_rng(1)
    keys = [random_key(skel, f, rng, kind) for f, kind in [(1, "smooth"), (9, "linear"), (20, "step"),
                                                           (31, "smooth"), (40, "smooth"), (52, "smooth")]]
    anim = Animation(skel, 30.0, 1, 60, keys=tuple(keys))
    baked = bake(anim)
    ends = positions(skel, baked.states)
    for k in keys:
        want = positions(skel, k.state)
        assert np.max(np.abs(ends[k.frame - 1] - want)) <= 1e-9 * skel.height
    assert in_limits(skel, baked.states)
    # before the first key and after the last the values hold
    assert np.array_equal(baked.states[-1], keys[-1].state)


def test_step_holds_and_linear_is_linear(skel):
    rng = np.random.default_rng(2)
    a, b, c = random_key(skel, 1, rng, "step"), random_key(skel, 11, rng, "linear"), random_key(skel, 21, rng)
    baked = bake(Animation(skel, 30.0, 1, 21, keys=(a, b, c)))
    assert all(np.array_equal(baked.states[f - 1], a.state) for f in range(1, 11))
    mid = baked.states[15]  # frame 16: half way from b to c (a free turn the short way round)
    c_near = c.state.copy()
    free = _free_turns(skel)
    c_near[free] = b.state[free] + (c.state[free] - b.state[free] + np.pi) % (2 * np.pi) - np.pi
    want = 0.5 * (b.state + c_near)
    gap = mid - want
    gap[free] = (gap[free] + np.pi) % (2 * np.pi) - np.pi  # the same turn, however many times round
    assert np.allclose(gap, 0.0, atol=1e-12)


def test_a_free_turn_goes_the_short_way_round(skel):
    """The root turning from 170 to -170 degrees passes 180, not 0 (a free rotation dof)."""
    ry = skel.dof_names().index(skel.names[0] + ".ry")
    a, b = _rest(skel), _rest(skel)
    a[ry], b[ry] = np.radians(170.0), np.radians(-170.0)
    baked = bake(Animation(skel, 30.0, 1, 11, keys=(Key(1, a, interpolation="linear"), Key(11, b))))
    turn = np.degrees(baked.states[:, ry])
    assert abs(abs(turn[5]) - 180.0) < 1e-9, turn.round(1).tolist()
    assert np.max(np.abs(np.diff(np.unwrap(np.radians(turn))))) <= np.radians(2.0) + 1e-12
    assert turn[0] == 170.0 and abs(turn[-1] + 170.0) < 1e-12  # the keys as written


def test_smooth_is_c1_at_smooth_keys_and_never_overshoots():
    rng = np.random.default_rng(3)
    kf = np.array([0, 7, 15, 30, 34, 50])
    vals = rng.normal(size=(6, 40))
    f = np.linspace(0, 50, 5001)
    v = interpolate(kf, vals, ["smooth"] * 6, f)
    i = np.clip(np.searchsorted(kf, f, side="right") - 1, 0, 4)
    lo = np.minimum(vals[i], vals[i + 1])
    hi = np.maximum(vals[i], vals[i + 1])
    assert np.all(v >= lo - 1e-12) and np.all(v <= hi + 1e-12)  # no overshoot of the keys around it
    m = tangents(kf, vals)
    eps = 1e-6
    for k in range(1, 5):
        left = (interpolate(kf, vals, ["smooth"] * 6, [kf[k]]) - interpolate(kf, vals, ["smooth"] * 6, [kf[k] - eps]))
        right = (interpolate(kf, vals, ["smooth"] * 6, [kf[k] + eps]) - interpolate(kf, vals, ["smooth"] * 6, [kf[k]]))
        assert np.allclose(left / eps, right / eps, atol=1e-4)  # the velocity does not jump
        assert np.allclose(right[0] / eps, m[k], atol=1e-4)
    # a key that is a local extreme gets a flat tangent (auto-clamped)
    bump = interpolate([0, 10, 20], [[0.0], [1.0], [0.0]], ["smooth"] * 3, np.arange(21))
    assert bump.max() == 1.0 and np.argmax(bump) == 10


def test_subset_keys_leave_other_bones_to_their_own_keys(skel):
    rng = np.random.default_rng(4)
    a, b = random_key(skel, 1, rng), random_key(skel, 21, rng)
    part = random_key(skel, 11, rng, bones=frozenset({"lfemur"}))
    full = bake(Animation(skel, 30.0, 1, 21, keys=(a, b))).states
    mixed = bake(Animation(skel, 30.0, 1, 21, keys=(a, b, part))).states
    sl = skel.dof_slice(skel.index("lfemur"))
    assert np.array_equal(mixed[10, sl], part.state[sl])
    other = np.ones(skel.n_dofs + 3, dtype=bool)
    other[sl] = False
    assert np.array_equal(mixed[:, other], full[:, other])


def test_layered_edit_is_the_base_outside_its_fades_and_the_key_at_its_frame(clip):
    skel, motion = clip
    base = np.concatenate([motion.poses.dofs, motion.poses.root_translation], axis=1)
    edited = base[199].copy()
    sl = skel.dof_slice(skel.index("lfemur"))
    edited[sl.start] -= np.radians(20.0)
    edited[-3:] += (0.0, -1.0, 0.0)
    anim = Animation(skel, 120.0, 1, len(motion), base=motion, keys=(Key(200, edited, blend=12),))
    out = bake(anim).states
    outside = np.ones(len(out), dtype=bool)
    outside[200 - 12 - 1:200 + 12] = False
    assert np.array_equal(out[outside], base[outside])  # bit for bit
    assert np.array_equal(out[199], edited)
    ends = positions(skel, out)
    step = np.linalg.norm(np.diff(ends, axis=0), axis=2).max()
    base_step = np.linalg.norm(np.diff(positions(skel, base), axis=0), axis=2).max()
    assert step <= 1.5 * base_step  # the edit eases in and out: no frame jumps
    assert in_limits(skel, out, motion.poses.dofs)


def test_two_keys_carry_the_edit_between_them(clip):
    skel, motion = clip
    base = np.concatenate([motion.poses.dofs, motion.poses.root_translation], axis=1)
    k1, k2 = base[99].copy(), base[139].copy()
    d = skel.dof_slice(skel.index("rhumerus")).start
    k1[d] += 0.3
    k2[d] += 0.3
    out = bake(Animation(skel, 120.0, 1, len(motion), base=motion,
                         keys=(Key(100, k1, blend=10), Key(140, k2, blend=10)))).states
    assert np.allclose(out[99:140, d] - base[99:140, d], 0.3, atol=1e-12)  # the same edit, carried
    assert np.array_equal(out[:89], base[:89]) and np.array_equal(out[150:], base[150:])


def plants(motion):
    return (Constraint("plant", "lfoot", (10, 45), blend=8), Constraint("plant", "rfoot", (90, 112), blend=8))


def test_plant_holds_its_bone_keeps_the_foot_flat_and_fades_without_a_jump(clip):
    skel, motion = clip
    anim = Animation(skel, 120.0, 1, len(motion), base=motion, constraints=plants(motion))
    baked = bake(anim)
    fk = forward_kinematics(skel, baked.poses)
    base = np.concatenate([motion.poses.dofs, motion.poses.root_translation], axis=1)
    for i, c in enumerate(anim.constraints):
        b = skel.index(c.bone)
        a, z = c.frames
        held = fk.ends[a - 1:z, b]
        assert np.max(np.linalg.norm(held - baked.targets[i], axis=1)) <= 1e-4 * skel.height
        assert baked.slips[i].max_slip <= 1e-4 * skel.height
        r0 = fk.R_world[a - 1, b]
        for r in fk.R_world[a - 1:z, b]:
            assert np.arccos(np.clip((np.trace(r0.T @ r) - 1) / 2, -1, 1)) < 3e-3  # flat: keeps its frame
        # frames outside its reach are the base's
        assert np.array_equal(baked.states[z + c.blend:z + c.blend + 5], base[z + c.blend:z + c.blend + 5])
    # no frame jumps: a dof changes per frame by at most the clip's own fastest change plus the
    # smoothstep's steepest slope (1.5 / blend) times how far the constraint moved it
    dq = np.abs(np.diff(baked.states[:, :-3], axis=0)).max(axis=0)
    dq0 = np.abs(np.diff(base[:, :-3], axis=0)).max(axis=0)
    moved = np.abs(baked.states[:, :-3] - base[:, :-3]).max(axis=0)
    assert np.all(dq <= dq0 + 1.5 * moved / 8 + 1e-9)
    knee = skel.dof_slice(skel.index("ltibia")).start
    assert dq[knee] <= 2.0 * dq0[knee]  # the knee never pops
    assert in_limits(skel, baked.states, motion.poses.dofs)


def test_goal_brings_the_hand_to_its_point(clip):
    skel, motion = clip
    fk0 = forward_kinematics(skel, motion.poses[60])
    target = tuple(fk0.ends[skel.index("rhand")] + (0.0, 2.0, 1.0))
    anim = Animation(skel, 120.0, 1, 120, base=motion,
                     constraints=(Constraint("goal", "rhand", (60, 70), blend=10, target=target),))
    baked = bake(anim)
    assert baked.slips[0].max_slip <= 1e-4 * skel.height


def test_cache_rebakes_only_what_an_edit_reaches(clip):
    skel, motion = clip
    anim = Animation(skel, 120.0, 1, len(motion), base=motion, constraints=plants(motion))
    cache = BakeCache(anim)
    cache.all()
    assert cache.rebaked == len(motion)
    q = anim.base_state(300).copy()
    q[skel.dof_slice(skel.index("lhumerus")).start] += 0.2
    edited = anim.with_key(Key(300, q, blend=10))
    cache.update(edited)
    got = cache.all().copy()
    assert cache.rebaked - len(motion) < len(motion) // 2
    assert np.array_equal(got, bake(edited).states)


@pytest.mark.parametrize("make, field", [
    (lambda s: Animation(s, 30.0, 1, 10, keys=(Key(11, _rest(s)),)), "keys[0].frame"),
    (lambda s: Animation(s, 30.0, 1, 10, keys=(Key(3, _rest(s)), Key(3, _rest(s)))), "two keys"),
    (lambda s: Animation(s, 30.0, 1, 10, keys=(Key(3, _rest(s), blend=11),)), "keys[0].blend"),
    (lambda s: Animation(s, 30.0, 1, 10, constraints=(Constraint("plant", "nose", (1, 4)),)), "unknown bone"),
    (lambda s: Animation(s, 30.0, 1, 10, constraints=(Constraint("plant", "lfoot", (1, 4)),
                                                      Constraint("plant", "lfoot", (4, 8)))), "overlaps"),
    (lambda s: Animation(s, 30.0, 1, 10, constraints=(Constraint("plant", "lfoot", (5, 12)),)), "frames"),
])
def test_bad_animations_name_the_field(skel, make, field):
    with pytest.raises(AnimationError, match=field.replace("[", r"\[").replace("]", r"\]")):
        make(skel)


def test_values_outside_the_limits_are_clamped_with_a_warning(skel):
    q = np.concatenate([skel.rest.dofs, skel.rest.root_translation])
    knee = skel.dof_slice(skel.index("ltibia")).start
    q[knee] = np.radians(170.0)
    anim = Animation(skel, 30.0, 1, 10, keys=(Key(1, q),))
    assert anim.keys[0].state[knee] == skel.limits[knee, 1]
    assert any("ltibia.rx" in w and "clamped" in w for w in anim.warnings)


def test_the_public_names_stay_the_functions_after_every_module_is_imported():
    import importlib

    import ikpose
    import ikpose.anim as A

    for name in ("model", "curves", "layers", "solve", "baking", "cache", "animfile"):
        importlib.import_module(f"ikpose.anim.{name}")
    assert callable(A.bake) and callable(ikpose.bake) and A.bake.__module__ == "ikpose.anim.baking"
    assert A.Animation is ikpose.Animation and callable(A.load_animation)
