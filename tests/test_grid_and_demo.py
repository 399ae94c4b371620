"""The 2 x 2 grid of compared methods (render/frames.panel_viewports, ``ikpose render --grid``)
and the demonstration video shipped in docs/ (made by scripts/make_demo_video.py)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from conftest import gl_error
from ikpose.cli.main import main
from ikpose.render.frames import panel_viewports
from ikpose.solvers.methods import get_method

DOCS = Path(__file__).resolve().parents[1] / "docs"
FOUR = ["ccd", "jacobian-analytic", "jacobian-numeric", "dls"]  # the four classic methods: a 2 x 2 grid


def test_grid_viewports_tile_the_frame_top_left_first():
    vps = panel_viewports(1280, 720, 4, gap=2, grid=True)
    assert vps == [(0, 361, 639, 359), (641, 361, 639, 359), (0, 0, 639, 359), (641, 0, 639, 359)]
    assert panel_viewports(1280, 720, 4, gap=2) == panel_viewports(1280, 720, 4, gap=2, grid=False)
    assert [v[1] for v in panel_viewports(900, 600, 2, grid=True)] == [0, 0]  # two stay side by side
    five = panel_viewports(900, 600, 5, gap=0, grid=True)
    assert len(five) == 5 and {v[2] for v in five} == {300} and five[0][1] > five[3][1]


@pytest.mark.skipif(gl_error() is not None, reason=str(gl_error()))
def test_render_compare_grid(tmp_path, default_asf):
    out = tmp_path / "frames"
    assert (
        main(
            [
                "render",
                str(default_asf),
                "--effector",
                "lhand",
                "--target",
                "12",
                "17",
                "5",
                "--compare",
                ",".join(FOUR),
                "--grid",
                "--size",
                "320x180",
                "--hold",
                "0",
                "--max-iterations",
                "3",
                "--quiet",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    from PIL import Image

    img = np.asarray(Image.open(sorted(out.glob("*.png"))[0]).convert("RGB")).astype(int)
    # each method's accent bar sits at the top left of its own quadrant, in catalogue order
    for key, (x, y) in zip(FOUR, [(0, 0), (161, 0), (0, 91), (161, 91)], strict=False):
        col = np.asarray(get_method(key).colour)
        bar = img[y + 8:y + 30, x + 3:x + 12].reshape(-1, 3)
        assert np.min(np.abs(bar - col).sum(axis=1)) < 40, key


def test_demo_video_and_gif_in_docs():
    import imageio.v2 as imageio
    from PIL import Image

    mp4, gif = DOCS / "demo.mp4", DOCS / "demo.gif"
    assert mp4.stat().st_size < 5e6 and gif.stat().st_size < 5e6  # small enough to ship
    with imageio.get_reader(str(mp4)) as r:
        fps = r.get_meta_data()["fps"]
        frames = [np.asarray(f) for k, f in enumerate(r) if k % 15 == 0]
    assert frames[0].shape == (720, 1280, 3)
    assert len(frames) * 15 >= fps * (5 + 2)  # at least 5 s of movement plus the holds
    diffs = [np.abs(a.astype(int) - b).mean() for a, b in zip(frames, frames[1:], strict=False)]
    assert diffs[0] < 0.5 and max(diffs) > 1.0  # it holds at the start, then the figures move
    with Image.open(gif) as im:
        assert im.n_frames > 20 and im.size[0] <= 800
    assert "docs/demo.gif" in (DOCS.parent / "README.md").read_text()
