"""What a new user met, in the app layer (no GL): the Stats panel after a
reset or undo, saving in compare mode, the camera after loading a motion frame."""

from __future__ import annotations

import numpy as np
import pytest

from ikpose.app import commands as C
from ikpose.errors import IkposeError
from test_app_state import drag


def _stats_shown(st, ui):
    from ikpose.app.gui.panels.inspector import plotted_history

    return st.stats.reason, st.stats.iterations, len(plotted_history(ui, st.stats))


@pytest.mark.parametrize("clear", ["reset to rest", "reset to frame", "undo", "undo then redo"])
def test_stats_panel_is_cleared_when_the_pose_changes_by_hand(st, clear):
    from ikpose.app.gui.ui import UiState
    from ikpose.app.recording import RecordingController

    ui = UiState.for_state(st, RecordingController())
    drag(st, "lhand", -50, -80)
    reason, iterations, plotted = _stats_shown(st, ui)
    assert reason == "converged" and iterations > 0 and plotted >= 2
    if clear == "reset to rest":
        C.reset_rest(st)
    elif clear == "reset to frame":
        C.reset_frame(st)
    else:
        C.undo(st)
        if clear == "undo then redo":
            C.redo(st)
    assert _stats_shown(st, ui) == ("", 0, 0)
    assert not np.isfinite(st.stats.error)
    drag(st, "lhand", -30, -40)  # the next solve fills them again (inward: the arm alone reaches it)
    assert _stats_shown(st, ui)[0] == "converged"


def _camera(st):
    c = st.camera
    return (c.yaw, c.pitch, c.distance, tuple(np.round(c.target, 9)))


def test_loading_a_motion_frame_frames_the_character_when_it_left_the_view():
    from conftest import need_mocap
    from ikpose.app import view as V
    from ikpose.formats.loading import load_skeleton

    cmu = need_mocap() / "cmu"
    st = C.new_state(load_skeleton(cmu / "09.asf"), window=(1280, 720))
    st.viewport = (250, 23, 680, 697)
    C.frame_all(st)
    assert V.character_in_view(st)
    C.load_amc_file(st, cmu / "09_06.amc", 141)  # the last frame: walked 0.75 of a height away
    assert V.character_in_view(st) and st.frame == 141
    # a step to the next frame that stays in view leaves the camera where the user put it
    C.set_view(st, "left")
    C.load_amc_file(st, cmu / "09_06.amc", 1)
    cam = _camera(st)
    C.show_motion_frame(st, 2)
    assert st.frame == 2
    assert _camera(st) == cam and V.character_in_view(st)
    np.testing.assert_allclose(st.pose.dofs, st.motion.pose_at(2).dofs)
    assert np.allclose(st.start_pose.dofs, st.pose.dofs) and not st.handles  # "reset to frame" goes here now
    # stepping far along the motion frames it again when it leaves the view
    C.show_motion_frame(st, 141)
    assert V.character_in_view(st) and _camera(st) != cam
    assert C.undo(st) and st.frame == 2  # each step is one undo step
    with pytest.raises(IkposeError, match="no frame 500"):
        C.show_motion_frame(st, 500)
    assert st.frame == 2


def test_saving_in_compare_mode_says_whose_pose_and_writes_the_chosen_one(st, tmp_path):
    from ikpose.formats.amc import load_amc

    C.compare_start(st, ["dls", "ccd"])
    drag(st, "lhand", -60, -40)
    runs = st.compare.runs
    assert not np.allclose(runs[0].pose.dofs, runs[1].pose.dofs)  # the two methods pose the arm differently
    for run, label in ((None, "Damped least squares (DLS)"), (1, "CCD")):
        path = tmp_path / f"pose_{run}.amc"
        assert C.save_pose(st, path, run=run) == str(path)
        assert st.messages[-1].text == f"saved the {label} pose to {path}"
        saved = load_amc(path, st.skeleton).poses[0]
        np.testing.assert_allclose(saved.dofs, runs[run or 0].pose.dofs, atol=1e-9)
        assert label in path.read_text().splitlines()[1]  # the comment says whose pose it is
    with pytest.raises(IkposeError, match="no compared solver 6"):
        C.save_pose(st, tmp_path / "x.amc", run=5)
    assert not (tmp_path / "x.amc").exists()
    C.compare_stop(st)
    C.save_pose(st, tmp_path / "plain.amc")
    assert st.messages[-1].text.startswith("saved pose to")
