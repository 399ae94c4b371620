"""Mirroring a pose left <-> right (core/mirror): the name rules, the plane, pairing by geometry,
the reflected local rotations in each partner's own axes and dofs, the root kept in place."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import ikpose
from conftest import ASF_FILES, MOCAP, mocap_params
from ikpose.core.mirror import mirror_map
from ikpose.core.mirror_names import name_side, pair_by_name
from ikpose.formats.asf import parse_asf
from ikpose.formats.asf_skeleton import compile_skeleton
from ikpose.formats.resources import default_skeleton_path

BVH_FILES = sorted(MOCAP.glob("bvh/*.bvh")) if MOCAP.is_dir() else []
NO_PAIRS = {"vincentluczkow_simple_test.asf"}  # one bone: nothing to mirror


def _all_skeletons():
    files = [pytest.param(p, id=p.name) for p in ASF_FILES + BVH_FILES if p.name not in NO_PAIRS]
    return [pytest.param(default_skeleton_path(), id="bundled")] + mocap_params(files)


SKELETONS = _all_skeletons()
_LOADED: dict = {}


def _load(path: Path):
    if path not in _LOADED:
        _LOADED[path] = ikpose.load_skeleton(path)
    return _LOADED[path]


def _random_pose(skel, n: int, seed: int = 0) -> ikpose.Pose:
    """``n`` poses uniform within the limits (free rotations in -pi..pi, free lengths -1..1),
    the root moved and turned too."""
    rng = np.random.default_rng(seed)
    rot = skel.layout.kind <= 2
    lo = np.where(np.isfinite(skel.limits[:, 0]), skel.limits[:, 0], np.where(rot, -np.pi, -1.0))
    hi = np.where(np.isfinite(skel.limits[:, 1]), skel.limits[:, 1], np.where(rot, np.pi, 1.0))
    return ikpose.Pose(rng.normal(size=(n, 3)) * skel.height * 0.3, rng.uniform(lo, hi, (n, skel.n_dofs)))


def _asf_text(bones, name: str = "synthetic") -> str:
    """A small ASF: ``bones`` = (name, parent, direction, length, axis (x y z deg), axis order,
    dof tokens, limits (deg) or None: free, but the middle of three rotations within +-85, so
    one Euler branch is inside the limits)."""
    out = [":version 1.10", f":name {name}", ":units", "  mass 1.0", "  length 1.0", "  angle deg",
           ":root", "  order TX TY TZ RX RY RZ", "  axis XYZ", "  position 0 0 0", "  orientation 0 0 0", ":bonedata"]
    children: dict[str, list[str]] = {}
    for i, (nm, parent, direction, length, axis, order, dofs, limits) in enumerate(bones, 1):
        children.setdefault(parent, []).append(nm)
        out += ["  begin", f"    id {i}", f"    name {nm}", "    direction " + " ".join(f"{v:.9f}" for v in direction),
                f"    length {length}", "    axis " + " ".join(f"{v:.9f}" for v in axis) + f" {order}"]
        if dofs:
            out.append("    dof " + " ".join(dofs))
            lim = limits or [(-85.0, 85.0) if len(dofs) == 3 and k == 1 else (-180.0, 180.0) for k in range(len(dofs))]
            out.append("    limits " + "\n           ".join(f"({a} {b})" for a, b in lim))
        out.append("  end")
    out += [":hierarchy", "  begin"] + [f"    {p} {' '.join(c)}" for p, c in children.items()] + ["  end", ""]
    return "\n".join(out)


def _skeleton(bones, name: str = "synthetic"):
    return compile_skeleton(parse_asf(_asf_text(bones, name), path=f"<{name}>"))


def _unit(v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


def _biped(names=None, *, right_axes=None, right_orders=None, dofs=None):
    """A small symmetric biped; ``names`` renames its bones, ``right_axes``/``right_orders``
    give the right side other axis frames (and dof orders), ``dofs`` other dof tokens."""
    base = ["lhip", "rhip", "spine", "lleg", "rleg", "lshin", "rshin", "lfoot", "rfoot", "chest", "larm", "rarm"]
    rename = dict(zip(base, names or base, strict=False))
    rename["root"] = "root"
    geo = {  # direction (left side; right mirrored), length, parent, dofs
        "hip": ((1.0, -0.6, 0.1), 2.0, "root", ()), "leg": ((0.2, -1.0, 0.0), 8.0, "hip", ("rx", "ry", "rz")),
        "shin": ((0.0, -1.0, 0.05), 7.0, "leg", ("rx",)), "foot": ((0.1, -0.3, 1.0), 2.0, "shin", ("rx", "rz")),
        "arm": ((1.0, 0.1, 0.0), 6.0, "chest", ("rx", "ry", "rz"))}
    bones = [(rename["spine"], "root", (0.0, 1.0, 0.0), 4.0, (0, 0, 0), "XYZ", ("rx", "ry", "rz"), None),
             (rename["chest"], rename["spine"], (0.0, 1.0, 0.1), 4.0, (0, 0, 0), "XYZ", ("rx", "ry", "rz"), None)]
    for part in ("hip", "leg", "shin", "foot", "arm"):
        d, length, parent, toks = geo[part]
        toks = dofs.get(part, toks) if dofs else toks
        for side, sx in (("l", 1.0), ("r", -1.0)):
            par = parent if parent in ("root", "chest") else side + parent
            axis, order = (0.0, 0.0, 0.0), "XYZ"
            if side == "r" and right_axes is not None:
                axis = right_axes.get(part, axis)
            if side == "r" and right_orders is not None and toks:
                toks = right_orders.get(part, toks)
            bones.append((rename[side + part], rename.get(par, par), _unit((sx * d[0], d[1], d[2])), length, axis,
                          order, toks, None))
    return _skeleton(bones)


# -- the name rules ------------------------------------------------------------------------
@pytest.mark.parametrize("names, rule, pairs", [
    (["root", "lhumerus", "rhumerus", "lhipjoint", "rhipjoint", "lowerback"], "l/r prefix",
     [("lhumerus", "rhumerus"), ("lhipjoint", "rhipjoint")]),
    (["Hips", "LeftArm", "RightArm", "LeftUpLeg", "RightUpLeg", "Spine"], "left/right",
     [("LeftArm", "RightArm"), ("LeftUpLeg", "RightUpLeg")]),
    (["mixamorig:Hips", "mixamorig:LeftHand", "mixamorig:RightHand"], "left/right",
     [("mixamorig:LeftHand", "mixamorig:RightHand")]),
    (["root", "upperarm_left", "upperarm_right", "HandLeft", "HandRight", "LEFT_FOOT", "RIGHT_FOOT"], "left/right",
     [("upperarm_left", "upperarm_right"), ("HandLeft", "HandRight"), ("LEFT_FOOT", "RIGHT_FOOT")]),
    (["root", "hand_L", "hand_R", "thigh.L", "thigh.R"], "L/R token", [("hand_L", "hand_R"), ("thigh.L", "thigh.R")]),
    (["root", "hand_l", "hand_r", "foot.l", "foot.r", "shin-l", "shin-r"], "L/R token",
     [("hand_l", "hand_r"), ("foot.l", "foot.r"), ("shin-l", "shin-r")]),
    (["root", "L_hand", "R_hand", "l_foot", "r_foot"], "L/R token", [("L_hand", "R_hand"), ("l_foot", "r_foot")]),
    (["Bip01", "Bip01 L Thigh", "Bip01 R Thigh", "Bip01 Spine"], "L/R token", [("Bip01 L Thigh", "Bip01 R Thigh")]),
    (["root", "foot.L.001", "foot.R.001"], "L/R token", [("foot.L.001", "foot.R.001")]),
    (["root", "ArmL", "ArmR", "LegL", "LegR"], "L/R suffix", [("ArmL", "ArmR"), ("LegL", "LegR")]),
    (["root", "root>lfemur", "root>rfemur"], "l/r prefix", [("root>lfemur", "root>rfemur")]),  # BVH connectors
    (["root", "Lhand", "rhand"], "l/r prefix", [("Lhand", "rhand")]),  # case-insensitive
])
def test_name_rules(names, rule, pairs):
    found = pair_by_name(names)
    assert found.rule == rule
    got = [(names[b], names[p]) for b, p in enumerate(found.partner) if p > b]
    assert sorted(got) == sorted(pairs)
    for left, right in pairs:
        assert found.side[names.index(left)] == "left" and found.side[names.index(right)] == "right"


def test_name_rules_need_the_partner_one_to_one_and_no_word_inside_a_word():
    assert pair_by_name(["root", "lowerback", "lhand"]).n_pairs == 0  # no rowerback, no rhand
    assert pair_by_name(["root", "cleftx", "crightx"]).n_pairs == 0  # "left" inside a word
    # "L" and "l" both claim "R" (case-insensitive): only the exact, mutual pair stands
    found = pair_by_name(["root", "L", "R", "l"])
    assert list(found.partner) == [0, 2, 1, 3]


def test_the_rule_that_pairs_the_most_bones_wins():
    names = ["root", "lhand", "rhand", "LeftArm", "RightArm", "LeftLeg", "RightLeg"]
    found = pair_by_name(names)
    assert found.rule == "left/right" and found.n_pairs == 2  # left/right pairs 2, l/r prefix 1
    assert found.partner[1] == 1


def test_name_side_keeps_the_limb_rule():
    """What limbs.py said before (its first cut) it still says, and the new conventions too."""
    names = ["lhand", "rhand", "lowerback"]
    assert name_side("lhand", names) == "left" and name_side("rhand", names) == "right"
    assert name_side("lowerback", names) == ""  # no rowerback
    assert name_side("LeftFoot", []) == "left" and name_side("footright", []) == "right"
    assert name_side("hand_l", []) == "left" and name_side("hand.R", []) == "right"
    assert name_side("mixamorig:LeftHand", []) == "left" and name_side("Bip01 R Foot", []) == "right"
    assert name_side("cleftx", []) == "" and name_side("root", ["root", "loot"]) == "right"


# -- pairs and the plane on the skeletons ---------------------------------------------------
def test_prefix_pairs_are_refused_unless_mirror_placed():
    """``lowerback``/``rowerback`` by the l/r prefix rule: not paired where rowerback is
    somewhere else; paired where it is the mirror."""
    hips = [("lhip", "root", _unit((1, -1, 0)), 2.0, (0, 0, 0), "XYZ", ("rx", "ry", "rz"), None),
            ("rhip", "root", _unit((-1, -1, 0)), 2.0, (0, 0, 0), "XYZ", ("rx", "ry", "rz"), None)]
    back = ("lowerback", "root", _unit((0.2, 1, 0)), 3.0, (0, 0, 0), "XYZ", ("rx", "ry", "rz"), None)
    elsewhere = _skeleton(hips + [back, ("rowerback", "lowerback", _unit((0.1, 1, 0.3)), 3.0, (0, 0, 0), "XYZ",
                                         ("rx",), None)])
    assert pair_by_name(elsewhere.names).n_pairs == 2  # the names alone would pair it
    mm = mirror_map(elsewhere)
    assert mm.rule == "l/r prefix"
    assert ikpose.mirror_bone(mm, "lowerback") == "lowerback" and ikpose.mirror_bone(mm, "rowerback") == "rowerback"
    assert ikpose.mirror_bone(mm, "lhip") == "rhip"
    placed = _skeleton(hips + [back, ("rowerback", "root", _unit((-0.2, 1, 0)), 3.0, (0, 0, 0), "XYZ",
                                      ("rx", "ry", "rz"), None)])
    assert ikpose.mirror_bone(mirror_map(placed), "lowerback") == "rowerback"


@pytest.mark.parametrize("path", SKELETONS)
def test_every_skeleton_pairs_by_name_and_the_same_by_geometry(path):
    """Names pair the limbs of every file; with the names taken away, geometry alone finds the
    same pairs, the same sides and the same plane."""
    skel = _load(path)
    mm = mirror_map(skel)
    assert mm is mirror_map(skel)  # cached
    assert mm.rule and mm.partner[0] == 0
    assert np.array_equal(mm.partner[mm.partner], np.arange(skel.n_bones))  # an involution
    assert abs(np.linalg.norm(mm.normal) - 1.0) < 1e-12
    for left, right in mm.pairs:
        assert mm.sides[left] == "left" and mm.sides[right] == "right"
    lefts = {skel.names[a] for a, _ in mm.pairs}
    if "lhumerus" in skel.names:  # CMU-style files
        assert {"lfemur", "ltibia", "lhumerus", "lhand"} <= lefts
        assert mm.partner[skel.index("lowerback")] == skel.index("lowerback")
    anon = replace(skel, names=("root",) + tuple(f"b{i}" for i in range(1, skel.n_bones)), _cache={})
    geo = mirror_map(anon)
    assert geo.rule == "" and geo.by_geometry.sum() == 2 * len(geo.pairs)
    assert np.array_equal(geo.partner, mm.partner)
    assert geo.sides == tuple(s for s in mm.sides)
    assert abs(abs(float(geo.normal @ mm.normal)) - 1.0) < 1e-9


def test_cmu_plane_and_fast_path():
    """CMU files: the plane is x = 0 exactly (their axes are mirror-symmetric), so every dof
    mirrors by a sign flip; the bundled skeleton too."""
    paths = [default_skeleton_path()] + ([MOCAP / "cmu" / "16.asf"] if MOCAP.is_dir() else [])
    for path in paths:
        mm = mirror_map(_load(path))
        assert np.allclose(mm.normal, [1.0, 0.0, 0.0], atol=1e-12) and mm.all_fast
        skel = _load(path)
        d = {n: i for i, n in enumerate(skel.dof_names())}
        assert mm.dof_source[d["lfemur.rz"]] == d["rfemur.rz"] and mm.dof_sign[d["lfemur.rz"]] == -1
        assert mm.dof_source[d["lowerback.rx"]] == d["lowerback.rx"] and mm.dof_sign[d["lowerback.rx"]] == 1


def test_interchangeable_dofless_bones_pair_so_the_tree_mirrors():
    """Vicon Blade hangs the shoulders from two of three identical dof-less bones at the chest
    (``Spine1_dum2``, ``Spine1_dum3``); they pair, so every bone's parent is its partner's
    partner's parent and every dof mirrors by a sign flip."""
    if not MOCAP.is_dir():
        pytest.skip(f"shared mocap data not found at {MOCAP}")
    skel = _load(MOCAP / "other" / "blade_trial1.asf")
    mm = mirror_map(skel)
    assert ikpose.mirror_bone(mm, "Spine1_dum2") == "Spine1_dum3"
    assert ikpose.mirror_bone(mm, "Spine1_dum1") == "Spine1_dum1"
    assert mm.by_geometry[skel.index("Spine1_dum2")] and mm.sides[skel.index("Spine1_dum2")] == "left"
    assert mm.consistent.all() and mm.all_fast


def test_no_pairs_is_a_typed_error():
    chain = _skeleton([("a", "root", (0, 1, 0), 1.0, (0, 0, 0), "XYZ", ("rx",), None),
                       ("b", "a", (0, 1, 0), 1.0, (0, 0, 0), "XYZ", ("rx",), None)], name="chain")
    with pytest.raises(ikpose.MirrorError, match="nothing to mirror") as err:
        ikpose.mirror_pose(chain, chain.rest_pose())
    assert isinstance(err.value, ikpose.IkposeError) and "chain" in str(err.value)
    if MOCAP.is_dir():
        with pytest.raises(ikpose.MirrorError):
            mirror_map(_load(MOCAP / "edge" / "vincentluczkow_simple_test.asf"))


def test_unhelpful_names_mirror_by_geometry():
    skel = _biped(names=[f"bone{i}" for i in range(12)])  # lhip -> bone0, rhip -> bone1, ...
    mm = mirror_map(skel)
    assert mm.rule == "" and mm.all_fast
    assert sorted((skel.names[a], skel.names[b]) for a, b in mm.pairs) == [
        ("bone0", "bone1"), ("bone10", "bone11"), ("bone3", "bone4"), ("bone5", "bone6"), ("bone7", "bone8")]


def test_geometry_pairs_only_mutual_best_matches():
    """``a`` would take ``b``, but ``b`` mirrors ``a2`` better: ``b`` pairs with ``a2``, and ``a``,
    with no match of its own, stays its own mirror."""
    bone = lambda name, offset: (name, "root", _unit(offset), float(np.linalg.norm(offset)), (0, 0, 0), "XYZ",  # noqa: E731
                                 ("rx", "ry", "rz"), None)
    skel = _skeleton([bone("lhip", (1, -1, 0)), bone("rhip", (-1, -1, 0)), bone("a", (1.0, -1.0, 0.3)),
                      bone("a2", (1.0, -1.3, 0.3)), bone("b", (-1.0, -1.25, 0.3))])
    mm = mirror_map(skel)
    assert mm.rule == "l/r prefix"
    assert ikpose.mirror_bone(mm, "b") == "a2" and ikpose.mirror_bone(mm, "a") == "a"
    assert mm.by_geometry[skel.index("b")] and not mm.by_geometry[skel.index("lhip")]
    assert mm.sides[skel.index("a2")] == "left" and mm.sides[skel.index("b")] == "right"


# -- mirroring poses ------------------------------------------------------------------------
def _fk_property(skel, pose, mirrored, tol=1e-9):
    """World rotations: ``A'_p = S_now A_b S`` (S the rest plane's reflection, S_now the current
    one's); directions: p's world direction equals the reflection of b's, taking p's rest
    direction as the mirror of b's, and directly where the file's rest directions mirror."""
    mm = mirror_map(skel)
    fk0, fk1 = ikpose.forward_kinematics(skel, pose), ikpose.forward_kinematics(skel, mirrored)
    s = mm.reflection
    r0 = fk0.R_world[..., 0, :, :]
    s_now = r0 @ s @ np.swapaxes(r0, -1, -2)
    part = np.asarray(mm.partner)
    want = s_now[..., None, :, :] @ fk0.R_world[..., part, :, :] @ s
    assert np.max(np.abs(fk1.R_world - want)) < tol
    for b in range(skel.n_bones):  # the orientation target of the partner
        assert np.allclose(ikpose.mirror_rotation(mm, pose, fk0.R_world[..., b, :, :]), fk1.R_world[..., part[b], :, :],
                           atol=tol)
    dirs = np.einsum("...bij,bj->...bi", fk0.R_world, skel.directions)
    got = np.einsum("...bij,bj->...bi", fk1.R_world, skel.directions[part] @ s.T)
    assert np.max(np.abs(got - np.einsum("...ij,...bj->...bi", s_now, dirs[..., part, :]))) < 1e-6
    exact = np.linalg.norm(skel.directions - skel.directions[part] @ s.T, axis=1) < 1e-9
    exact &= skel.lengths > 0
    seg0, seg1 = fk0.ends - fk0.starts, fk1.ends - fk1.starts
    u0 = seg0 / np.maximum(np.linalg.norm(seg0, axis=-1, keepdims=True), 1e-300)
    u1 = seg1 / np.maximum(np.linalg.norm(seg1, axis=-1, keepdims=True), 1e-300)
    reflected = np.einsum("...ij,...bj->...bi", s_now, u0[..., part, :])
    assert np.all(np.abs(u1[..., exact, :] - reflected[..., exact, :]) < 1e-6)
    # the root stays where it was, turned as it was
    assert np.array_equal(mirrored.root_translation, pose.root_translation)
    assert np.allclose(fk1.R_world[..., 0, :, :], r0, atol=1e-12)
    return exact


def _exact_and_back(skel, n: int, *, seed: int):
    """Unclamped mirrors of ``n`` random poses: exact (no fit error), the FK property holds,
    and mirroring twice gives the pose back (to 1e-9 per dof). Returns what _fk_property does."""
    pose = _random_pose(skel, n, seed=seed)
    once = ikpose.mirror_pose(skel, pose, clamp=False)
    assert isinstance(once, ikpose.Pose) and once.dofs.shape == pose.dofs.shape
    assert np.max(once.fit_error) < 1e-9
    exact = _fk_property(skel, pose, once)
    assert np.max(np.abs(ikpose.mirror_pose(skel, once, clamp=False).dofs - pose.dofs)) < 1e-9
    return exact


@pytest.mark.parametrize("path", SKELETONS)
def test_mirror_twice_and_the_fk_property(path):
    skel = _load(path)
    exact = _exact_and_back(skel, 40, seed=1)  # every file's partners have the same dofs: exact
    if skel.names[1] in ("lhipjoint", "LeftUpLeg_dum"):  # CMU and Vicon: most limbs' rest directions mirror
        paired = mirror_map(skel).partner != np.arange(skel.n_bones)
        assert exact[paired].sum() >= 4  # the direct direction check is not empty


@pytest.mark.parametrize("path", SKELETONS)
def test_fast_and_general_paths_agree(path):
    skel = _load(path)
    pose = _random_pose(skel, 40, seed=2)
    fast = ikpose.mirror_pose(skel, pose)
    general = ikpose.mirror_pose(skel, pose, fast=False)
    a, b = ikpose.forward_kinematics(skel, fast), ikpose.forward_kinematics(skel, general)
    assert np.max(np.abs(a.R_world - b.R_world)) < 1e-9
    assert np.max(np.abs(fast.dofs - general.dofs)) < 1e-6  # dofs near gimbal lock are ill-conditioned
    assert np.array_equal(fast.clamped, general.clamped)


def test_bundled_skeleton_mirrors_positions_and_keeps_limits(default_asf):
    """The bundled skeleton is symmetric with mirror-symmetric limits: an in-limit pose mirrors
    inside the limits (nothing clamped, twice is the pose), and every joint lands on the
    mirror of its partner's place, through the current sagittal plane (mirror_point)."""
    skel = _load(default_asf)
    mm = mirror_map(skel)
    pose = _random_pose(skel, 30, seed=3)
    once = ikpose.mirror_pose(skel, pose)
    assert not once.clamped.any()
    assert np.max(np.abs(ikpose.mirror_pose(skel, once).dofs - pose.dofs)) < 1e-9
    fk0, fk1 = ikpose.forward_kinematics(skel, pose), ikpose.forward_kinematics(skel, once)
    per_bone = ikpose.Pose(pose.root_translation[:, None], pose.dofs[:, None])  # broadcasts over the bones
    expected = ikpose.mirror_point(mm, per_bone, fk0.ends[:, mm.partner])
    assert np.max(np.abs(fk1.ends - expected)) < 1e-9 * skel.height
    # the plane goes through the root with the root's turn; a point on it stays
    origin, normal = ikpose.sagittal_plane(mm, pose)
    assert np.allclose(origin, pose.root_translation)
    assert np.allclose(ikpose.mirror_point(mm, pose, origin), origin)
    p = np.array([1.0, 2.0, 3.0])
    assert np.allclose(ikpose.mirror_point(mm, pose[0], ikpose.mirror_point(mm, pose[0], p)), p)


def test_clamped_only_where_the_exact_mirror_leaves_the_limits():
    """CMU limits are not mirror-symmetric (wrist ry is -180..0 on both sides, and the mirror
    flips it): a wrist turned -40 degrees mirrors to +40, which is clamped to 0, and said."""
    if not MOCAP.is_dir():
        pytest.skip(f"shared mocap data not found at {MOCAP}")
    skel = _load(MOCAP / "cmu" / "02.asf")
    d = {n: i for i, n in enumerate(skel.dof_names())}
    pose = skel.rest_pose()
    pose.dofs[d["lwrist.ry"]] = np.radians(-40.0)
    pose.dofs[d["lfemur.rz"]] = np.radians(-20.0)
    out = ikpose.mirror_pose(skel, pose)
    assert [skel.dof_names()[i] for i in np.flatnonzero(out.clamped)] == ["rwrist.ry"]
    assert out.dofs[d["rwrist.ry"]] == 0.0 and np.isclose(out.dofs[d["rfemur.rz"]], np.radians(20.0))
    exact = ikpose.mirror_pose(skel, pose, clamp=False)
    assert np.isclose(exact.dofs[d["rwrist.ry"]], np.radians(40.0)) and exact.clamped[d["rwrist.ry"]]


def test_any_axis_frames_take_the_general_path_exactly():
    """The right side has other axis frames and other dof orders: its dofs are no sign flips,
    yet three-dof joints mirror exactly (the Euler decomposition in the partner's order), and
    back (the limits pick the Euler branch; the exact mirror may leave them, so unclamped)."""
    rng = np.random.default_rng(4)
    axes = {part: tuple(rng.uniform(-90, 90, 3)) for part in ("hip", "leg", "shin", "foot", "arm")}
    three = ("rx", "ry", "rz")
    skel = _biped(right_axes=axes, right_orders={"leg": ("rz", "rx", "ry"), "arm": ("ry", "rz", "rx")},
                  dofs={"shin": three, "foot": three})
    mm = mirror_map(skel)
    assert not mm.fast[skel.index("rleg")] and not mm.fast[skel.index("lleg")] and mm.fast[skel.index("spine")]
    _exact_and_back(skel, 50, seed=5)


def test_translation_and_length_dofs_mirror_as_vectors():
    """Arms that slide (``tx ty tz``) and stretch (``l``): every joint still lands on the mirror
    of its partner's place, by sign flips where the axes mirror and in any other axes too."""
    moving = ("tx", "ty", "tz", "rx", "ry", "rz", "l")
    for right_axes in (None, {"arm": (10.0, -35.0, 70.0)}):
        skel = _biped(right_axes=right_axes, dofs={"arm": moving})
        mm = mirror_map(skel)
        assert mm.fast[skel.index("rarm")] == (right_axes is None)
        pose = _random_pose(skel, 20, seed=8)
        fk0 = ikpose.forward_kinematics(skel, pose)
        per_bone = ikpose.Pose(pose.root_translation[:, None], pose.dofs[:, None])
        for fast in (True, False):
            out = ikpose.mirror_pose(skel, pose, clamp=False, fast=fast)
            fk1 = ikpose.forward_kinematics(skel, out)
            for got, before in ((fk1.starts, fk0.starts), (fk1.ends, fk0.ends)):
                assert np.max(np.abs(got - ikpose.mirror_point(mm, per_bone, before[:, mm.partner]))) < 1e-9
            _fk_property(skel, pose, out)


def test_a_tree_that_is_not_its_own_mirror():
    """The left arm hangs from a collar bone the right side does not have: the arms still pair
    (by name), and the right arm takes the left one's reflected rotation relative to its own
    mirrored parent, so the world rotations mirror all the same."""
    ball = ("rx", "ry", "rz")
    skel = _skeleton([
        ("chest", "root", (0.0, 1.0, 0.0), 5.0, (0, 0, 0), "XYZ", ball, None),
        ("lhip", "root", _unit((1, -1, 0)), 2.0, (0, 0, 0), "XYZ", ball, None),
        ("rhip", "root", _unit((-1, -1, 0)), 2.0, (0, 0, 0), "XYZ", ball, None),
        ("lcollar", "chest", (1.0, 0.0, 0.0), 1.0, (0, 0, 0), "XYZ", ball, None),
        ("larm", "lcollar", (1.0, 0.0, 0.0), 6.0, (0, 0, 30), "XYZ", ball, None),
        ("rarm", "chest", (-1.0, 0.0, 0.0), 7.0, (0, 0, -30), "XYZ", ball, None)])
    mm = mirror_map(skel)
    assert ikpose.mirror_bone(mm, "larm") == "rarm" and ikpose.mirror_bone(mm, "lcollar") == "lcollar"
    assert not mm.consistent[skel.index("larm")] and not mm.consistent[skel.index("rarm")]
    _exact_and_back(skel, 30, seed=9)


def test_fewer_dofs_get_the_best_fit():
    """A hinge whose partner's axis is not the mirror of its own: the angle that comes nearest
    the reflected rotation (checked against a fine search); a two-dof joint likewise."""
    skel = _biped(right_axes={"shin": (0.0, 30.0, 0.0), "foot": (20.0, 0.0, 40.0)})
    mm = mirror_map(skel)
    from ikpose.core.mirror_fit import local_rotations, rotation_angle
    from ikpose.core.rotations import euler_to_matrix

    pose = _random_pose(skel, 8, seed=6)
    out = ikpose.mirror_pose(skel, pose)
    s = mm.reflection
    for left, right in (("lshin", "rshin"), ("lfoot", "rfoot")):
        b, p = skel.index(left), skel.index(right)
        want = s @ local_rotations(skel, pose.dofs, [b])[:, 0] @ s
        c = skel.C[p]
        toks = skel.dof_tokens[p]
        grid = np.radians(np.arange(-180.0, 180.0, 0.5 if len(toks) == 1 else 3.0))
        combos = np.stack(np.meshgrid(*[grid] * len(toks), indexing="ij"), -1).reshape(-1, len(toks))
        cands = c @ euler_to_matrix(combos, "".join(t[1] for t in toks)) @ c.T
        for k in range(len(pose.dofs)):
            searched = float(np.min(rotation_angle(np.swapaxes(cands, -1, -2) @ want[k])))
            assert out.fit_error[k, p] <= searched + 1e-9
            got = local_rotations(skel, out.dofs[k], [p])[0]
            assert abs(float(rotation_angle(got.T @ want[k])) - out.fit_error[k, p]) < 1e-9
        assert np.all(out.fit_error[:, p] > 1e-3)  # really not representable: a fit, and it says so


def test_batches_bad_shapes_and_bone_lookup(default_asf):
    skel = _load(default_asf)
    mm = mirror_map(skel)
    pose = _random_pose(skel, 6, seed=7)
    batch = ikpose.mirror_pose(skel, pose)
    for k in range(6):
        assert np.array_equal(ikpose.mirror_pose(skel, pose[k]).dofs, batch.dofs[k])
    with pytest.raises(ikpose.SkeletonError):
        ikpose.mirror_pose(skel, ikpose.Pose(np.zeros(3), np.zeros(skel.n_dofs + 1)))
    bad = skel.rest_pose()
    bad.dofs[3] = np.nan
    with pytest.raises(ikpose.SkeletonError, match="NaN"):
        ikpose.mirror_pose(skel, bad)
    assert ikpose.mirror_bone(mm, "lhand") == "rhand" and ikpose.mirror_bone(mm, "head") == "head"
    assert ikpose.mirror_bone(mm, skel.index("rfoot")) == skel.index("lfoot")
    with pytest.raises(ikpose.SkeletonError):
        ikpose.mirror_bone(mm, "tail")
    assert mm.sides[skel.index("lhand")] == "left" and mm.sides[skel.index("head")] == ""
