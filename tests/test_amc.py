"""AMC reading and writing: every shared motion loads, round-trips, and bad input is an AmcError."""

import os
import random

import numpy as np
import pytest

from conftest import AMC_PAIRS, MOCAP, mocap_params, need_mocap
from ikpose.errors import AmcError
from ikpose.formats.amc import format_amc, load_amc, parse_amc, save_amc
from ikpose.formats.asf import parse_asf
from ikpose.formats.asf_skeleton import compile_skeleton
from ikpose.formats.loading import load_skeleton
from test_asf import GOOD

# 07_12.amc (the USC mocapPlayer copy) is cut short in its frame 245, which lists 28 of the 29
# bones: that frame is left out with a warning
FRAME_COUNTS = {
    "01_09.amc": 200, "02_01.amc": 343, "03_01.amc": 432, "07_12.amc": 244, "09_06.amc": 141,
    "16_15.amc": 471, "blade_trial1.amc": 1283, "endorphin_walking.amc": 1741,
    "pyasfamc_test.amc": 300, "vicon_fullbody5_B0035_S02_T01.amc": 529,
}


@pytest.fixture(scope="module")
def tiny():
    return compile_skeleton(parse_asf(GOOD, path="tiny.asf"))


@pytest.mark.parametrize("pair", mocap_params(AMC_PAIRS), ids=lambda p: p and p[1])
def test_every_shared_motion_loads_and_round_trips(pair, tmp_path):
    asf, amc = pair
    skel = load_skeleton(MOCAP / asf)
    motion = load_amc(MOCAP / amc, skel)
    name = amc.split("/")[-1]
    assert len(motion) == FRAME_COUNTS[name]
    assert motion.poses.dofs.shape == (len(motion), skel.n_dofs)
    assert np.all(np.isfinite(motion.poses.dofs))
    out = tmp_path / "back.amc"
    save_amc(out, skel, motion.poses, frame_numbers=motion.frame_numbers)
    again = load_amc(out, skel)
    np.testing.assert_array_equal(again.frame_numbers, motion.frame_numbers)
    np.testing.assert_allclose(again.poses.dofs, motion.poses.dofs, rtol=0, atol=1e-12)
    np.testing.assert_allclose(again.poses.root_translation, motion.poses.root_translation, rtol=0, atol=1e-12)


def test_known_values_of_a_cmu_frame():
    m = need_mocap()
    skel = load_skeleton(m / "cmu/16.asf")
    f1 = load_amc(m / "cmu/16_15.amc", skel).pose_at(1)
    np.testing.assert_allclose(f1.root_translation, [1.22935, 17.2598, -26.9208])
    np.testing.assert_allclose(np.degrees(f1.dofs[:3]), [0.489518, -4.81374, -3.87663])
    np.testing.assert_allclose(np.degrees(f1.dofs[skel.dof_slice("rhumerus")]), [-24.6811, -7.02434, -80.7893])
    np.testing.assert_allclose(np.degrees(f1.dofs[skel.dof_slice("rclavicle")]), [-1.16413e-014, -2.38542e-014])


def test_vicon_root_order_and_unordered_bones():
    m = need_mocap()
    skel = load_skeleton(m / "other/vicon_fullbody5_B0035.asf")
    text = (m / "other/vicon_fullbody5_B0035_S02_T01.amc").read_text()
    root_line = next(line for line in text.splitlines() if line.startswith("root"))
    vals = [float(v) for v in root_line.split()[1:]]
    pose = load_amc(m / "other/vicon_fullbody5_B0035_S02_T01.amc", skel).pose_at(1)
    np.testing.assert_allclose(pose.root_translation, vals[:3])
    # order TX TY TZ RZ RY RX: the dof vector keeps the root rotations in that order
    assert skel.dof_tokens[0] == ("rz", "ry", "rx")
    np.testing.assert_allclose(np.degrees(pose.dofs[:3]), vals[3:])
    py = load_skeleton(m / "other/pyasfamc_test.asf")
    assert len(load_amc(m / "other/pyasfamc_test.amc", py)) == 300  # root not first in a frame


AMC_OK = """# header comment
:FULLY-SPECIFIED
:DEGREES
1
root 1 2 3 10 20 30
a 1.9e-014 -5 6
b 45
2
b 10
"""


def test_parse_details(tiny):
    mo = parse_amc(AMC_OK.replace("\n", "\r\n").replace(" ", "\t"), tiny, path="x.amc")
    assert mo.frame_numbers.tolist() == [1, 2] and mo.header[0].split() == ["#", "header", "comment"]
    np.testing.assert_allclose(mo.poses.root_translation[0], [1, 2, 3])
    np.testing.assert_allclose(np.degrees(mo.poses.dofs[0]), [10, 20, 30, 1.9e-14, -5, 6, 45])
    # frame 2: root missing -> ASF rest placement; bone a missing -> zero
    np.testing.assert_allclose(mo.poses.root_translation[1], [0, 0, 0])
    np.testing.assert_allclose(np.degrees(mo.poses.dofs[1]), [0, 0, 0, 0, 0, 0, 10])
    rad = parse_amc(AMC_OK.replace(":DEGREES", ":RADIANS"), tiny)
    np.testing.assert_allclose(rad.poses.dofs[0], [10, 20, 30, 1.9e-14, -5, 6, 45])


BAD_AMC = [
    ("bone not in skeleton", ("b 45", "zz 45"), "zz 45", "not in skeleton"),
    ("wrong value count", ("b 45", "b 45 46"), "b 45 46", "has 1 dofs (rz), got 2"),
    ("root value count", ("root 1 2 3 10 20 30", "root 1 2 3"), "root 1 2 3", "root has 6 values"),
    ("non-numeric", ("a 1.9e-014 -5 6", "a 1.9e-014 x 6"), "a 1.9e-014 x 6", "'x' is not a number"),
    ("nan value", ("b 45", "b nan"), "b nan", "non-finite"),
    ("frame out of sequence", ("2\n", "5\n"), "5", "out of sequence"),
    ("bone before frame", ("1\nroot", "root 1 2 3 10 20 30\n1\nroot"), "root 1 2 3 10 20 30", "before"),
    ("duplicate bone", ("b 45", "b 45\nb 45"), "b 45", "twice"),
]


@pytest.mark.parametrize("name,edit,line_text,msg", BAD_AMC, ids=[c[0] for c in BAD_AMC])
def test_bad_amc_names_line_and_reason(tiny, name, edit, line_text, msg):
    text = AMC_OK.replace(*edit, 1)
    with pytest.raises(AmcError) as info:
        parse_amc(text, tiny, path="bad.amc")
    err = info.value
    assert msg in str(err) and str(err).startswith(f"bad.amc:{err.line}:"), str(err)
    assert text.splitlines()[err.line - 1] == line_text


def test_empty_and_binary(tiny):
    with pytest.raises(AmcError, match="no frames"):
        parse_amc(":FULLY-SPECIFIED\n:DEGREES\n", tiny, path="e.amc")
    with pytest.raises(AmcError, match="binary"):
        parse_amc(b"1\nroot \x00\x00", tiny, path="b.amc")


def test_writer_output_is_conventional_amc(tiny, tmp_path):
    mo = parse_amc(AMC_OK, tiny)
    text = format_amc(tiny, mo.poses[0])
    lines = text.splitlines()
    assert lines[0].startswith("#!OML:ASF") and lines[1:4] == [":FULLY-SPECIFIED", ":DEGREES", "1"]
    assert lines[4].split()[0] == "root" and len(lines[4].split()) == 7
    assert lines[4] == "root 1 2 3 10 20 30"  # values read from a file print as they were
    assert lines[5] == "a 1.9e-14 -5 6"
    assert [line.split()[0] for line in lines[5:]] == ["a", "b"]
    path = tmp_path / "pose.amc"
    save_amc(path, tiny, mo.poses[0])
    assert not list(tmp_path.glob(".*tmp"))  # atomic write leaves no temp file
    umask = os.umask(0)
    os.umask(umask)
    assert path.stat().st_mode & 0o777 == 0o666 & ~umask  # not the temporary file's 0600
    np.testing.assert_allclose(load_amc(path, tiny).poses.dofs[0], mo.poses.dofs[0], atol=1e-12)


def test_mutated_real_motions_raise_only_amc_error():
    m = need_mocap()
    rng = random.Random(99)
    for asf, amc in AMC_PAIRS[:4] + AMC_PAIRS[-2:]:
        skel = load_skeleton(m / asf)
        data = (m / amc).read_bytes()[:20000]
        for _ in range(10):
            b = bytearray(data)
            if rng.random() < 0.5:
                b = b[: rng.randrange(len(b))]
            for _ in range(rng.randint(1, 6)):
                b[rng.randrange(len(b))] = rng.randrange(256)
            try:
                parse_amc(bytes(b), skel, path=amc)
            except AmcError as exc:
                assert str(exc).startswith(amc)
