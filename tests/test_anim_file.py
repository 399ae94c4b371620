"""The animation file: load / save round trip, paths relative to the file, one-line errors naming the field."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from ikpose.anim import Animation, Key, load_animation, save_animation
from ikpose.anim.animfile import parse_animation
from ikpose.errors import AnimationFileError
from ikpose.formats.loading import load_skeleton
from ikpose.formats.resources import default_skeleton_path


@pytest.fixture()
def folder(tmp_path):
    shutil.copy(default_skeleton_path(), tmp_path / "hero.asf")
    return tmp_path


def doc(**over) -> dict:
    d = {"format": "ikpose-animation", "version": 1, "skeleton": "hero.asf", "base": None, "fps": 24,
         "frames": [1, 40],
         "keys": [{"frame": 1, "interpolation": "step", "blend": 0,
                   "pose": {"root": [0, 17, 0, 0, 0, 0], "bones": {"lfemur": [-30, 0, 0], "ltibia": [40]}}},
                  {"frame": 20, "pose": {"bones": {"lfemur": [10, 0, 0]}}}],
         "constraints": [{"kind": "plant", "bone": "rfoot", "frames": [5, 30], "blend": 4},
                         {"kind": "goal", "bone": "lhand", "frames": [10, 12], "target": [5, 20, 3], "blend": 2}]}
    d.update(over)
    return d


def write(folder, obj) -> str:
    p = folder / "a.json"
    p.write_text(json.dumps(obj, indent=1))
    return str(p)


def test_round_trip_keeps_everything_and_paths_stay_relative(folder):
    anim = load_animation(write(folder, doc()))
    assert (anim.fps, anim.first, anim.last) == (24, 1, 40)
    assert anim.keys[0].bones is not None and anim.keys[1].bones == frozenset({"lfemur"})
    assert anim.keys[0].interpolation.value == "step" and anim.keys[1].interpolation.value == "smooth"
    sub = folder / "out"
    sub.mkdir()
    save_animation(sub / "b.json", anim)
    saved = json.loads((sub / "b.json").read_text())
    assert saved["skeleton"] == "../hero.asf"
    again = load_animation(sub / "b.json")
    assert len(again.keys) == 2 and again.constraints == anim.constraints
    for a, b in zip(anim.keys, again.keys, strict=True):
        assert a.frame == b.frame and a.bones == b.bones and np.allclose(a.state, b.state, atol=1e-12)


def test_a_whole_pose_key_is_whole(folder):
    skel = load_skeleton(default_skeleton_path())
    anim = Animation(skel, 30.0, 1, 10, keys=(Key(3, np.concatenate([skel.rest.dofs, skel.rest.root_translation])),),
                     skeleton_path=str(folder / "hero.asf"))
    save_animation(folder / "w.json", anim)
    assert load_animation(folder / "w.json").keys[0].bones is None


@pytest.mark.parametrize("change, message", [
    (lambda d: d["keys"][1].update(frame=50), "keys[1].frame: 50 is outside the range 1..40"),
    (lambda d: d["keys"][1].update(frame=1), "two keys on frame 1"),
    (lambda d: d["keys"][0]["pose"]["bones"].update(nose=[1]), "keys[0].pose.bones.nose: unknown bone"),
    (lambda d: d["keys"][0]["pose"]["bones"].update(ltibia=[1, 2]), "keys[0].pose.bones.ltibia: needs 1 numbers"),
    (lambda d: d["keys"][0].update(blend=41), "keys[0].blend: 41 frames is longer than the animation"),
    (lambda d: d["keys"][0].update(interpolation="bezier"), "keys[0].interpolation: 'bezier'"),
    (lambda d: d["constraints"][0].update(bone="tail"), "constraints[0].bone: unknown bone 'tail'"),
    (lambda d: d["constraints"][0].update(frames=[5, 41]), "constraints[0].frames: [5, 41] is outside"),
    (lambda d: d["constraints"][0].update(blend=99), "constraints[0].blend: 99 frames is longer"),
    (lambda d: d["constraints"].append({"kind": "plant", "bone": "rfoot", "frames": [32, 35]}),
     "constraints[2].frames: overlaps constraints[0] on rfoot"),
    (lambda d: d["constraints"][1].pop("target"), "constraints[1].target"),
    (lambda d: d.update(fps=-1), "fps"),
    (lambda d: d.update(colour="red"), "unknown field 'colour'"),
])
def test_bad_files_get_one_line_naming_the_field(folder, change, message):
    d = doc()
    change(d)
    with pytest.raises(AnimationFileError) as e:
        load_animation(write(folder, d))
    text = str(e.value)
    assert message in text and "\n" not in text and text.startswith(str(folder / "a.json"))


def test_the_error_names_the_line_of_the_key(folder):
    d = doc()
    d["keys"][1]["frame"] = 99
    p = write(folder, d)
    with pytest.raises(AnimationFileError) as e:
        load_animation(p)
    line = e.value.line
    assert line is not None and '"frame": 20' not in open(p).read().splitlines()[line - 1]
    assert "99" in "\n".join(open(p).read().splitlines()[line - 1:line + 3])


def test_values_outside_limits_are_clamped_with_a_warning(folder):
    d = doc()
    d["keys"][0]["pose"]["bones"]["ltibia"] = [175]
    anim = load_animation(write(folder, d))
    assert any("ltibia.rx = 175 deg is outside its limits" in w and "clamped" in w for w in anim.warnings)


def test_parse_refuses_what_is_not_json(folder):
    with pytest.raises(AnimationFileError, match="not valid JSON"):
        parse_animation("{", str(folder / "x.json"))


def test_animation_files_are_read_as_strict_json(tmp_path):
    """Nesting 100k deep, NaN and 400-digit numbers: one line naming the file and line, never a
    RecursionError or an overflow (the task files' rules)."""
    import ikpose
    from ikpose.errors import AnimationFileError

    for text in ("[" * 100_000 + "]" * 100_000, '{"format": "ikpose-animation", "fps": NaN}',
                 '{"format": "ikpose-animation", "fps": ' + "9" * 400 + "}"):
        path = tmp_path / "bad.json"
        path.write_text(text)
        with pytest.raises(AnimationFileError) as err:
            ikpose.load_animation(path)
        assert str(path) in str(err.value) and len(str(err.value)) < 400
