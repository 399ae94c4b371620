"""Bad input is one line and exit 2, refused before anything is
allocated for it; non-finite or absurd values are refused, not solved; the public face checks
its arguments. Runs go in-process through ``ikpose.cli.main.main`` (:func:`run_cli` of the fuzz
test: a hang or a traceback is reported as such)."""

from __future__ import annotations

import json
import os

import pytest

from test_reliability_fuzz import run_cli


def bvh_text(n_joints: int = 1, *, channels: int = 3, frames: str = "1", frame_time: str = "0.0333",
             rows: int | None = None, name: str = "j") -> str:
    """A chain of ``n_joints`` joints under the root (each CHANNELS ``channels`` rotations, 0 for
    none), with ``frames`` in the header and ``rows`` motion lines of zeros (default: 1)."""
    rot = {0: "CHANNELS 0", 3: "CHANNELS 3 Zrotation Xrotation Yrotation"}[channels]
    root = "CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation" if channels else "CHANNELS 0"
    out = ["HIERARCHY", "ROOT root", "{", "OFFSET 0 0 0", root]
    for i in range(n_joints):
        out += [f"JOINT {name}{i}", "{", "OFFSET 0 1 0", rot]
    out += ["End Site", "{", "OFFSET 0 1 0", "}"] + ["}"] * n_joints + ["}"]
    n_values = (6 + 3 * n_joints) if channels else 0
    out += ["MOTION", f"Frames: {frames}", f"Frame Time: {frame_time}"]
    out += [" ".join(["0"] * n_values)] * (rows if rows is not None else (1 if n_values else 0))
    return "\n".join(out) + "\n"


def one_line(rc, out, err, *needles) -> str:
    assert rc == 2, (rc, err[-1500:])
    lines = err.strip().splitlines()
    assert len(lines) == 1, err[-1500:]
    for n in needles:
        assert n in lines[0], lines[0]
    return lines[0]


# -- item 1: counts bounded by the file's size ----------------------------------------------------
@pytest.mark.parametrize("frames", ["1000000000000", "1" * 23, "9" * 5000])
def test_a_frame_count_beyond_the_file_is_refused_before_allocating(tmp_path, frames):
    p = tmp_path / "zero.bvh"
    p.write_text(bvh_text(1, channels=0, frames=frames))
    for argv in (["info", str(p)], ["fk", str(p), "--all-frames", "--json"]):
        one_line(*run_cli(argv), "zero.bvh:", "frame count", "more than")


def test_a_channel_count_of_5000_digits_is_one_line(tmp_path):
    p = tmp_path / "c.bvh"
    p.write_text(bvh_text(1).replace("CHANNELS 3 Zrotation", "CHANNELS " + "9" * 5000 + " Zrotation"))
    one_line(*run_cli(["info", str(p)]), "c.bvh:", "CHANNELS")


def test_a_bvh_with_channels_and_a_frame_count_of_zero_rows_still_reads(tmp_path):
    p = tmp_path / "ok.bvh"
    p.write_text(bvh_text(1, channels=0, frames="12"))
    rc, out, err = run_cli(["info", str(p), "--json"])
    assert rc == 0, err
    assert json.loads(out)["frames"] == 12


# -- item 2: no recursion over the tree -----------------------------------------------------------
@pytest.mark.parametrize("solver", ["dls", "fabrik"])
def test_a_solve_on_a_1200_joint_chain_is_no_recursion_error(tmp_path, solver):
    p = tmp_path / "chain.bvh"
    p.write_text(bvh_text(1200))
    rc, out, err = run_cli(["solve", str(p), "--effector", "j1199", "--target", "3", "1100", "2", "--solver",
                            solver, "--max-iterations", "5", "--json"])
    assert rc == 0, err[-1500:]
    assert json.loads(out)["iterations"] >= 1


# -- item 3: a missing BVH, a symlink loop -------------------------------------------------------
def test_a_missing_or_looping_bvh_is_one_line_on_every_command(tmp_path, default_asf):
    loop = tmp_path / "loop.bvh"
    os.symlink(tmp_path / "loop2.bvh", loop)
    os.symlink(loop, tmp_path / "loop2.bvh")
    for p, why in ((tmp_path / "missing.bvh", "No such file"), (loop, "symbolic links")):
        runs = [["info", str(p)], ["fk", str(p)], ["solve", str(p), "--effector", "j0", "--target", "0", "1", "0"],
                ["export", str(p), "--out", str(tmp_path / "o.bvh")],
                ["fk", str(default_asf), "--amc", str(p)], ["export", str(default_asf), "--amc", str(p), "--out",
                                                            str(tmp_path / "o.bvh")]]
        for argv in runs:
            one_line(*run_cli(argv), str(p), why)


# -- item 4: task files ---------------------------------------------------------------------------
BIG = "9" * 400


@pytest.mark.parametrize("task, needle", [
    ({"handles": [{"bone": "lhand", "target": f"[{BIG}, 1, 2]"}]}, "400 digits"),
    ({"handles": [{"bone": "lhand", "target": [1, 2, 3], "twist": BIG}]}, "400 digits"),
    ({"handles": [{"bone": "lhand", "target": [1, 2, 3], "weight": BIG}]}, "400 digits"),
    ({"posture": BIG, "handles": [{"bone": "lhand", "target": [1, 2, 3]}]}, "400 digits"),
    ({"stiffness": {"lfemur": BIG}, "handles": [{"bone": "lhand", "target": [1, 2, 3]}]}, "400 digits"),
    ({"preferred_deg": {"ltibia.rx": BIG}, "handles": [{"bone": "lhand", "target": [1, 2, 3]}]}, "400 digits"),
    ({"preferred_deg": {"ltibia.rx": "9" * 5000}, "handles": [{"bone": "lhand", "target": [1, 2, 3]}]},
     "5000 digits"),
    ({"handles": [{"bone": "lhand", "target": ["1e999", 1, 2]}]}, "too large"),
])
def test_huge_numbers_in_a_task_file_are_one_line(tmp_path, default_asf, task, needle):
    p = tmp_path / "t.json"
    # the numbers go in as literals, not as JSON strings
    text = json.dumps(task).replace(f'"[{BIG}, 1, 2]"', f"[{BIG}, 1, 2]").replace(f'"{BIG}"', BIG)
    text = text.replace('"' + "9" * 5000 + '"', "9" * 5000).replace('"1e999"', "1e999")
    p.write_text(text)
    one_line(*run_cli(["solve", str(default_asf), "--task", str(p)]), "t.json:1:", needle)


def test_a_task_file_nested_100k_deep_is_one_line(tmp_path, default_asf):
    p = tmp_path / "deep.json"
    p.write_text('{"handles": ' + "[" * 100_000 + "]" * 100_000 + "}")
    one_line(*run_cli(["solve", str(default_asf), "--task", str(p)]), "deep.json:1:", "nested")


# -- item 5: iteration counts and frame rates refused before allocating ---------------------------
@pytest.mark.parametrize("argv, needle", [
    (["solve", "{asf}", "--effector", "lhand", "--target", "5", "20", "5", "--max-iterations", "1000000000000"],
     "max_iterations"),
    (["render", "{asf}", "--effector", "lhand", "--target", "5", "20", "5", "--iterations-per-frame",
      "1000000000000", "--out", "{tmp}/a.gif"], "iterations per frame"),
    (["render", "{asf}", "--effector", "lhand", "--target", "5", "20", "5", "--hold", "1e12", "--out",
      "{tmp}/a.gif"], "hold"),
    (["render", "{tmp}/m.bvh", "--motion-fps", "1e-6", "--out", "{tmp}/a.gif"], "the limit is"),
])
def test_absurd_iterations_and_frame_rates_are_refused(tmp_path, default_asf, argv, needle):
    (tmp_path / "m.bvh").write_text(bvh_text(2, rows=3, frames="3"))
    argv = [a.format(asf=default_asf, tmp=tmp_path) for a in argv]
    one_line(*run_cli(argv), needle)
    assert not (tmp_path / "a.gif").exists()


@pytest.mark.parametrize("frame_time", ["1e300", "1000"])
def test_an_absurd_bvh_frame_time_is_refused_at_the_file(tmp_path, frame_time):
    p = tmp_path / "slow.bvh"
    p.write_text(bvh_text(2, rows=3, frames="3", frame_time=frame_time))
    one_line(*run_cli(["render", str(p), "--out", str(tmp_path / "a.gif")]), "slow.bvh:", "Frame Time")


# -- item 12: non-finite and absurd values ------------------------------------------------------
@pytest.mark.parametrize("fragment, needle", [
    ('"preferred_deg": {"ltibia.rx": NaN}', "NaN"),
    ('"preferred_deg": {"ltibia.rx": Infinity}', "Infinity"),
    ('"preferred_deg": {"ltibia.rx": "inf"}', "must be a number"),
    ('"preferred_deg": {"ltibia.rx": 1e6}', "preferred angle"),
    ('"posture": 1e308', "posture"),
    ('"stiffness": {"lfemur": 1e308}', "stiffness"),
    ('"stiffness": {"lfemur": -1}', "stiffness"),
])
def test_non_finite_and_absurd_task_values_are_refused(tmp_path, default_asf, fragment, needle):
    p = tmp_path / "t.json"
    p.write_text("{" + fragment + ', "handles": [{"bone": "lhand", "target": [5, 20, 5]}]}')
    saved = tmp_path / "saved.json"
    one_line(*run_cli(["solve", str(default_asf), "--task", str(p), "--save-task", str(saved)]), "t.json", needle)
    assert not saved.exists()


def test_a_handle_weight_of_1e308_is_refused(tmp_path, default_asf):
    p = tmp_path / "t.json"
    p.write_text('{"handles": [{"bone": "lhand", "target": [5, 20, 5], "weight": 1e308}]}')
    one_line(*run_cli(["solve", str(default_asf), "--task", str(p)]), "t.json:1:", "weight")


def test_a_saved_task_is_strict_json(tmp_path, default_asf):
    p = tmp_path / "t.json"
    p.write_text('{"preferred_deg": {"ltibia.rx": 20}, "handles": [{"bone": "lhand", "target": [5, 20, 5]}]}')
    saved = tmp_path / "saved.json"
    rc, out, err = run_cli(["solve", str(default_asf), "--task", str(p), "--save-task", str(saved)])
    assert rc == 0, err

    def refuse(name):
        raise ValueError(name)

    assert json.loads(saved.read_text(), parse_constant=refuse)["preferred_deg"]["ltibia.rx"] == pytest.approx(20)


# -- item 15: the public face checks its arguments ---------------------------------------------
def test_the_public_face_says_when_arguments_are_swapped(default_asf):
    import ikpose

    skel = ikpose.load_skeleton(default_asf)
    with pytest.raises(ikpose.ArgumentError, match=r"load_motion\(path, skeleton\): path must be a file path.*order"):
        ikpose.load_motion(skel, default_asf)
    with pytest.raises(TypeError, match="skeleton must be a Skeleton"):  # an ArgumentError is a TypeError too
        ikpose.load_motion(default_asf, default_asf)
    with pytest.raises(ikpose.ArgumentError, match="skeleton must be a Skeleton, not a Pose"):
        ikpose.forward_kinematics(skel.rest_pose(), skel)
    with pytest.raises(ikpose.ArgumentError, match="path must be a file path"):
        ikpose.load_skeleton(None)
    with pytest.raises(ikpose.ArgumentError, match="poses must be a Pose"):
        ikpose.save_motion("x.amc", skel, [0.0])
    with pytest.raises(ikpose.ArgumentError, match="pose must be a Pose"):
        ikpose.solve_task(skel, ikpose.Task(), skel.rest_pose())
    with pytest.raises(ikpose.SkeletonError, match="a bone is named by a string"):
        skel.index(["lhand"])
    assert isinstance(ikpose.ArgumentError("x"), ikpose.IkposeError)
