"""The animation benchmark cannot rot: ``scripts/bench.py anim --quick`` on a short clip (and its
timeline costs on the bundled skeleton) gives every table, plants held."""

from __future__ import annotations

import json
import os
import subprocess
import sys

from conftest import LIBRARY, MOCAP, ROOT, SRC


def test_a_short_run_reports_every_case(tmp_path):
    """Through the one benchmark entry, as a user runs it: ``bench.py anim --quick``."""
    out = tmp_path / "anim.json"
    run = subprocess.run([sys.executable, str(ROOT / "scripts" / "bench.py"), "anim", "--quick", "--json", str(out),
                        "--", "--frames", "480", "--mocap", str(MOCAP), "--library", str(LIBRARY)],
                         capture_output=True, text=True, timeout=900, cwd=tmp_path,
                         env=dict(os.environ, PYTHONPATH=str(SRC)))
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-2000:]
    data = json.loads(out.read_text())["data"]
    p = data["playback"]
    assert p["play_fps"] > 0 and p["scrub_fps"] > 0 and p["edit_then_scrub_fps"] > 0 and p["frames"] == 41
    if data["bakes"]:  # the shared walk is there
        held = [b for b in data["bakes"] if b["case"].startswith("16_")]
        assert len(held) == 2 and all(b["frames"] == 480 and b["max_slip_of_height"] <= 1e-4 for b in held)
        assert {r["method"].split(" ")[0] for r in data["interpolation"]} >= {"linear", "smooth", "Catmull-Rom"}
        smooth = next(r for r in data["interpolation_at_limits"] if r["method"].startswith("smooth"))
        assert smooth["overshoot_deg"] == 0.0 and smooth["frames_out_of_limits"] == 0
    assert "frames/s" in run.stdout or not data["bakes"]
