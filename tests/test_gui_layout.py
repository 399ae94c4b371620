"""Nothing in the panels is clipped ("Pin selected" ran off the Handles panel), at the
default 1280x720 window and a small 960x600 one, in every state ``scripts/layout_shots.py``
puts the app in (the real app, headless). The screenshots stay in ``artifacts/layout/``."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from conftest import ARTIFACTS, ROOT, SRC


@pytest.mark.parametrize("size", ["1280x720", "960x600"])
def test_no_panel_content_runs_past_its_edge(size, tmp_path):
    out = ARTIFACTS / "layout"
    env = dict(os.environ, PYTHONPATH=str(SRC))
    r = subprocess.run([sys.executable, str(ROOT / "scripts" / "layout_shots.py"), "--size", size, "--out", str(out)],
                       cwd=tmp_path, env=env, capture_output=True, text=True, timeout=180)
    assert r.returncode == 0, r.stderr[-2000:]
    report = json.loads(r.stdout)
    assert set(report) == {"start", "selected", "handles", "options", "compare", "error", "help", "save"}
    assert {"Skeleton##panel", "Inspector##panel"} <= set(report["handles"])
    assert "Save pose as AMC" in report["save"] and "Mouse and keys" in report["help"]
    clipped = {state: {win: px for win, px in wins.items() if px > 0.5} for state, wins in report.items()}
    assert not any(clipped.values()), clipped
    for state in report:
        assert (out / f"layout_{size}_{state}.png").stat().st_size > 10_000
    assert not (tmp_path / "imgui.ini").exists()
