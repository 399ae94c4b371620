"""Foot contacts, the sliding metric and the clean-up's aims.

- contacts on a real walking clip (CMU 07_12) against its foot-down phases, listed by hand
  from a plot of the feet's heights and horizontal speeds;
- the sliding metric on a synthetic clip that slides at a known speed and height equals the
  formula (mm per frame, weighted by ``2 - 2^(h/H)``, H = 5 cm);
- on every shared clip with contacts: sliding down by >= 80%, the joints above the hips
  unchanged (median < 1 degree), no new limit violation, no frame-to-frame jump larger than
  the clip's own largest.
"""

from __future__ import annotations

import numpy as np
import pytest

from conftest import AMC_PAIRS, LIBRARY, MOCAP, mocap_params, need_mocap
from ikpose.anim.cleanup import CleanSettings, clean_clip, plants
from ikpose.anim.contacts import ContactSettings, detect_contacts, foot_points, point_positions
from ikpose.anim.sliding import sliding_mm, sliding_weight
from ikpose.core.skeleton import Pose
from ikpose.formats.loading import load_motion, load_skeleton

#: CMU 07_12 (a walk), foot-down phases by hand (AMC frame numbers, first and last frame
#: down) from the plot of each point's height above its floor and horizontal speed: down
#: where the height sits flat at its floor and the speed is near zero, up from where the
#: heel (or the ball after it) starts to lift or the foot to move.
WALK_07_12 = {
    "left ankle": [(33, 66), (142, 167)],
    "left toes": [(34, 72), (142, 173)],
    "right ankle": [(1, 9), (90, 113), (193, 213)],
    "right toes": [(1, 14), (87, 132), (193, 238)],
}


def test_contacts_match_the_hand_listed_phases_of_a_walk():
    skel = load_skeleton(need_mocap("cmu/07.asf"))
    motion = load_motion(need_mocap("cmu/07_12.amc"), skel)
    c = detect_contacts(skel, motion.poses, 120.0)
    assert [p.name for p in c.points] == list(WALK_07_12)
    assert [skel.names[p.bone] for p in c.points] == ["ltibia", "lfoot", "rtibia", "rfoot"]
    nums = motion.frame_numbers
    for p, found in zip(c.points, c.intervals, strict=True):
        got = [(int(nums[a]), int(nums[b])) for a, b in found]
        want = WALK_07_12[p.name]
        assert len(got) == len(want), (p.name, got, want)
        for (ga, gb), (wa, wb) in zip(got, want, strict=True):
            assert abs(ga - wa) <= 3 and abs(gb - wb) <= 4, (p.name, got, want)
    # every frame listed down by hand is down, give or take the phases' edges
    for k, p in enumerate(c.points):
        for a, b in WALK_07_12[p.name]:
            inner = np.arange(a + 3, b - 3) - nums[0]
            assert c.down[inner, k].all(), p.name


def test_contacts_find_the_feet_of_any_skeleton():
    """By the tree, not the names: Vicon Blade's LeftLeg/LeftFoot, endorphin's joints."""
    for asf, bones in (("other/blade_trial1.asf", {"LeftLeg", "LeftFoot", "RightLeg", "RightFoot"}),
                       ("other/endorphin_character01.asf", None)):
        skel = load_skeleton(need_mocap(asf))
        pts = foot_points(skel)
        assert len(pts) == 4 and len({p.leg for p in pts}) == 2
        if bones is not None:
            assert {skel.names[p.bone] for p in pts} == bones


def test_a_clip_without_feet_has_no_contacts():
    skel = load_skeleton(need_mocap("edge/vincentluczkow_simple_test.asf"))
    poses = Pose(np.zeros((5, 3)), np.zeros((5, skel.n_dofs)))
    c = detect_contacts(skel, poses, 120.0)
    assert c.points == () and c.count == 0


def sliding_by_hand(xz: np.ndarray, h_m: np.ndarray, down: np.ndarray, mpu: float) -> float:
    """The literature's formula, written out: mean over contact frame pairs of each point's
    horizontal step (mm) x clip(2 - 2^(h/0.05), 0, 1)."""
    total, n = 0.0, 0
    for k in range(xz.shape[1]):
        for t in range(len(xz) - 1):
            if down[t, k] and down[t + 1, k]:
                step = float(np.hypot(*(xz[t + 1, k] - xz[t, k]))) * mpu * 1000.0
                total += step * min(1.0, max(0.0, 2.0 - 2.0 ** (h_m[t, k] / 0.05)))
                n += 1
    return total / n


@pytest.mark.parametrize("lift_cm", [0.0, 2.0, 4.0, "air"])
def test_sliding_of_a_synthetic_sliding_clip_equals_the_formula(skel, lift_cm):
    """The bundled character in its rest pose glides 1 mm per frame along x, its feet
    ``lift_cm`` above the given ground: sliding = 1 mm x (2 - 2^(lift/5 cm)), at most 1."""
    F = 60
    mpu = skel.metres_per_unit
    step = 0.001 / mpu  # 1 mm per frame in raw units (0.12 m/s at 120 fps: under the speed threshold)
    rest = skel.rest_pose()
    poses = Pose(rest.root_translation[None] + np.outer(np.arange(F), [step, 0.0, 0.0]),
                 np.repeat(rest.dofs[None], F, axis=0))
    pts = foot_points(skel)
    pos = point_positions(skel, poses, pts)
    low = float(min(pos[0, :, 1] - [p.rest_height for p in pts]))
    if lift_cm == "air":  # above the height threshold (a fraction of the skeleton's height)
        lifted = 1.05 * ContactSettings().height_on * skel.height
        c = detect_contacts(skel, poses, 120.0, ContactSettings(ground=low - lifted), positions=pos)
        assert c.count == 0 and sliding_mm(pos, c.heights, c.down, mpu) == 0.0
        return
    ground = low - lift_cm / 100.0 / mpu
    c = detect_contacts(skel, poses, 120.0, ContactSettings(ground=ground), positions=pos)
    assert c.down.all() and c.count == len(pts)
    got = sliding_mm(pos, c.heights, c.down, mpu)
    want = 1.0 * min(1.0, max(0.0, 2.0 - 2.0 ** ((lift_cm / 100.0) / 0.05)))
    assert got == pytest.approx(want, rel=1e-9, abs=1e-12)
    assert got == pytest.approx(sliding_by_hand(pos[:, :, [0, 2]], c.heights * mpu, c.down, mpu), rel=1e-12)


def test_sliding_formula_on_uneven_steps_and_partial_contacts():
    rng = np.random.default_rng(3)
    F, P, mpu = 40, 3, 0.0254
    pos = rng.normal(size=(F, P, 3))
    h = np.abs(rng.normal(0.0, 1.5, size=(F, P)))  # raw units: 0..~4 inches
    down = rng.random((F, P)) > 0.3
    got = sliding_mm(pos, h, down, mpu)
    assert got == pytest.approx(sliding_by_hand(pos[:, :, [0, 2]], h * mpu, down, mpu), rel=1e-12)
    assert sliding_weight(np.array([0.0, 0.05, 0.2]))[[0, 2]].tolist() == [1.0, 0.0]


#: the clips that miss an aim today, and why (strict: one that starts meeting them fails here,
#: so the list only shrinks). Measured with the defaults; see docs/cleanup.md.
SHORT_OF_THE_AIMS = {
    "02_05.amc": "the left toes' step at frame 537 -> 538 is 1.35x the clip's largest of any bone: the clip's own "
                 "glitch there (its toes jump 24 mm, a 31-degree turn, inside a contact) while the lock holds the "
                 "ball still, so the leg's change jumps and the toes swing 10 mm further than in the clip",
}


def _shared_clips():
    pairs = [(MOCAP / a, MOCAP / b) for a, b in AMC_PAIRS] + [(MOCAP / "bvh/imusim_16_15.bvh",) * 2]
    lib = sorted(LIBRARY.glob("*.amc")) if LIBRARY.is_dir() else []
    pairs += [(p.with_name(p.name.split("_")[0] + ".asf"), p) for p in lib]
    return [pytest.param((a, b), id=b.name, marks=[pytest.mark.xfail(strict=True, reason=SHORT_OF_THE_AIMS[b.name])]
                         if b.name in SHORT_OF_THE_AIMS else []) for a, b in pairs]


@pytest.fixture(scope="module")
def _load_cache():
    return {}


def _load(asf, clip, cache):
    key = str(asf)
    if key not in cache:
        cache[key] = load_skeleton(asf)
    skel = cache[key]
    motion = load_motion(clip, skel)
    ft = float(getattr(motion, "frame_time", 0.0) or 0.0)
    return skel, motion, (1.0 / ft if ft > 0 else 120.0)


@pytest.mark.slow  # a sweep of every shared clip
@pytest.mark.parametrize("pair", mocap_params(_shared_clips()))
def test_cleanup_meets_its_aims_on_every_shared_clip(pair, _load_cache):
    asf, clip = pair
    skel, motion, fps = _load(asf, clip, _load_cache)
    res = clean_clip(skel, motion.poses, fps)
    if res.contacts.count == 0:
        assert np.array_equal(res.poses.dofs, motion.poses.dofs)  # nothing to clean: the clip untouched
        pytest.skip(f"{clip.name}: no foot contacts")
    assert res.reduction >= 0.80, (res.sliding_before, res.sliding_after)
    assert res.median_above_hips < 1.0
    assert res.limit_violations == 0
    assert res.jumps == ()
    # the bones above the hips keep their dofs exactly (they may only ride on the hips' move)
    above = [d for b in [0] + _above(skel) for d in range(skel.dof_slice(b).start, skel.dof_slice(b).stop)]
    assert np.array_equal(res.poses.dofs[:, above], motion.poses.dofs[:, above])
    # the hips moved no more than the bound
    assert res.hips.largest <= CleanSettings().max_hips * skel.height * (1 + 1e-9)
    # the plants the GUI gets: one per contact, on the foot points' bones, at the locks
    cons = plants(skel, res, motion.frame_numbers)
    assert len(cons) == res.contacts.count
    assert {c.bone for c in cons} <= {skel.names[p.bone] for p in res.contacts.points}


def _above(skel):
    from ikpose.anim.cleanup import above_hips

    return above_hips(skel)


def test_the_animation_bake_can_stand_behind_the_cleanup():
    """``solver="bake"``: the same locks as plants of an animation over the clip, baked by
    the animation layer, meet the aims on a walk too (the hips stay where the clip has them)."""
    skel = load_skeleton(need_mocap("cmu/16.asf"))
    motion = load_motion(need_mocap("cmu/16_15.amc"), skel)
    res = clean_clip(skel, motion.poses, 120.0, CleanSettings(solver="bake"))
    assert res.reduction >= 0.8 and res.limit_violations == 0 and res.jumps == ()
    assert np.array_equal(res.poses.root_translation, motion.poses.root_translation)
    above = [d for b in _above(skel) for d in range(skel.dof_slice(b).start, skel.dof_slice(b).stop)]
    assert np.array_equal(res.poses.dofs[:, above], motion.poses.dofs[:, above])
