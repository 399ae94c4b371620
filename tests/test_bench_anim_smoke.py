"""The animation benchmark cannot rot: ``scripts/bench_anim.py`` on a short clip (and its
timeline costs on the bundled skeleton) gives every table, plants held."""

from __future__ import annotations

import json
import sys

from conftest import LIBRARY, MOCAP, ROOT


def test_a_short_run_reports_every_case(tmp_path, capsys):
    sys.path.insert(0, str(ROOT / "scripts"))
    try:
        import bench_anim
    finally:
        sys.path.remove(str(ROOT / "scripts"))
    out = tmp_path / "anim.json"
    assert bench_anim.main(["--quick", "--frames", "480", "--json", str(out), "--mocap", str(MOCAP),
                            "--library", str(LIBRARY)]) == 0
    data = json.loads(out.read_text())
    p = data["playback"]
    assert p["play_fps"] > 0 and p["scrub_fps"] > 0 and p["edit_then_scrub_fps"] > 0 and p["frames"] == 41
    if data["bakes"]:  # the shared walk is there
        held = [b for b in data["bakes"] if b["case"].startswith("16_")]
        assert len(held) == 2 and all(b["frames"] == 480 and b["max_slip_of_height"] <= 1e-4 for b in held)
        assert {r["method"].split(" ")[0] for r in data["interpolation"]} >= {"linear", "smooth", "Catmull-Rom"}
        smooth = next(r for r in data["interpolation_at_limits"] if r["method"].startswith("smooth"))
        assert smooth["overshoot_deg"] == 0.0 and smooth["frames_out_of_limits"] == 0
    assert "frames/s" in capsys.readouterr().out or not data["bakes"]
