"""The limb rule (core/limbs): chains up to the trunk junctions, hands and feet found by the tree."""

from __future__ import annotations

from dataclasses import replace

import pytest

import ikpose
from conftest import ASF_FILES, MOCAP, mocap_params
from ikpose.core.limbs import chain_length, junctions, limb_chain, limbs


def _names(skel, bones):
    return [skel.names[int(b)] for b in bones]


def test_bundled_skeleton_limbs(default_asf):
    skel = ikpose.load_skeleton(default_asf)
    found = {m.name: m for m in limbs(skel)}
    assert set(found) == {"left leg", "right leg", "left arm", "right arm", "other"}
    assert skel.names[found["left leg"].effector] == "lfoot" and skel.names[found["right arm"].effector] == "rhand"
    assert _names(skel, found["left leg"].chain) == ["lfoot", "ltibia", "lfemur", "lhipjoint"]
    assert _names(skel, found["left arm"].chain) == ["lhand", "lwrist", "lradius", "lhumerus", "lclavicle"]
    assert skel.names[found["left leg"].mid] == "ltibia" and skel.names[found["left arm"].mid] == "lradius"
    assert chain_length(skel, found["left leg"].chain) == 3  # lhipjoint has no dofs
    # the junctions: the root (hips) and the thorax (neck and both clavicles)
    assert _names(skel, [b for b, j in enumerate(junctions(skel)) if j]) == ["root", "thorax"]
    assert len(limb_chain(skel, "root")) == 0
    assert _names(skel, limb_chain(skel, "lowerback")) == ["lowerback"]  # its parent is the root


def test_limbs_come_from_the_tree_not_the_names(default_asf):
    """Renamed bones (no hints at all): the same chains, legs and arms by direction, sides by x."""
    skel = ikpose.load_skeleton(default_asf)
    anon = replace(skel, names=("root",) + tuple(f"b{i}" for i in range(1, skel.n_bones)))
    a = {(m.kind, m.side): (m.effector, m.chain, m.mid) for m in limbs(anon)}
    b = {(m.kind, m.side): (m.effector, m.chain, m.mid) for m in limbs(skel)}
    for key in (("leg", "left"), ("leg", "right")):
        assert a[key] == b[key]
    # without a name the arm's effector is the bone after the forearm (CMU calls it lwrist)
    (eff, chain, mid), = [v for k, v in a.items() if k == ("arm", "left")]
    assert skel.names[eff] == "lwrist" and skel.names[mid] == "lradius"
    assert _names(skel, chain) == ["lwrist", "lradius", "lhumerus", "lclavicle"]


@pytest.mark.parametrize("path", mocap_params(ASF_FILES), ids=lambda p: getattr(p, "name", "none"))
def test_every_shared_skeleton(path):
    skel = ikpose.load_skeleton(path)
    for m in limbs(skel):
        assert m.chain[0] == m.effector and m.mid in m.chain + (-1,)
        top = int(m.chain[-1])
        assert junctions(skel)[int(skel.parents[top])]  # the chain stops just below a junction
        assert not any(junctions(skel)[int(b)] for b in m.chain)
        assert chain_length(skel, m.chain) >= 1
    kinds = sorted(m.kind for m in limbs(skel))
    if path.name.endswith(("01.asf", "16.asf", "vicon_fullbody5_B0035.asf", "blade_trial1.asf")):
        assert kinds.count("leg") == 2 and kinds.count("arm") == 2
    if path.name == "timegan_02_legs_only.asf":
        assert kinds == ["leg", "leg"]


def test_cmu_hands_and_feet():
    if not MOCAP.is_dir():
        pytest.skip(f"shared mocap data not found at {MOCAP}")
    skel = ikpose.load_skeleton(MOCAP / "cmu" / "16.asf")
    eff = {m.name: skel.names[m.effector] for m in limbs(skel) if m.kind != "other"}
    assert eff == {"left leg": "lfoot", "right leg": "rfoot", "left arm": "lhand", "right arm": "rhand"}
