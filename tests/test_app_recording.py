"""The GUI's recording controller (ikpose.app.recording) with a fake frame source: no GL."""

from __future__ import annotations

import numpy as np
import pytest

from ikpose.app.recording import RecordingController, SolveDriver, default_record_path
from ikpose.errors import RecordError
from ikpose.formats.loading import load_skeleton


class FakeFramebuffer:
    """Stands in for the app's framebuffer read: frame k is a flat colour that encodes k."""

    def __init__(self, w=64, h=48):
        self.w, self.h = w, h
        self.reads = 0

    def __call__(self):
        k = self.reads
        self.reads += 1
        img = np.zeros((self.h, self.w, 3), np.uint8)
        img[..., 0] = (k * 20) % 256
        img[..., 1] = 128
        img[: self.h // 2, : self.w // 2, 2] = 255
        return img


def _decode(path):
    import imageio.v2 as imageio

    with imageio.get_reader(str(path)) as r:
        return [np.asarray(f) for f in r]


def test_idle_controller_never_reads_the_framebuffer():
    rec = RecordingController()
    fb = FakeFramebuffer()
    for _ in range(5):
        assert rec.begin_frame() is None
        assert rec.on_frame(fb) is False
    assert fb.reads == 0 and rec.status == "" and not rec.active
    assert rec.frame_dt(0.0123) == 0.0123


def test_record_mp4_status_and_fixed_step_clock(tmp_path):
    out = tmp_path / "a.mp4"
    rec = RecordingController()
    assert rec.start(out, fps=30)
    fb = FakeFramebuffer()
    for _ in range(12):
        assert rec.frame_dt(0.5) == pytest.approx(1 / 30)  # fixed step, not wall clock
        assert rec.on_frame(fb)
    assert rec.frames == 12 and rec.seconds == pytest.approx(0.4)
    assert rec.status.startswith("REC 00:00.40  12 frames")
    assert rec.stop() == str(out)
    assert not rec.active and rec.status.startswith("Saved") and rec.error is None
    frames = _decode(out)
    assert len(frames) == 12 and frames[0].shape == (48, 64, 3)
    assert abs(int(frames[-1][40, 60, 0]) - (11 * 20) % 256) < 12  # the last frame is the last one read


def test_record_gif_and_png_sequence(tmp_path):
    for out in (tmp_path / "b.gif", tmp_path / "seq"):
        rec = RecordingController()
        assert rec.start(out, fps=20)
        fb = FakeFramebuffer(40, 30)
        for _ in range(7):
            rec.on_frame(fb)
        rec.close()
        if out.suffix == ".gif":
            from PIL import Image

            with Image.open(out) as im:
                assert im.n_frames == 7 and im.size == (40, 30)
        else:
            assert len(sorted(out.glob("frame_*.png"))) == 7


def test_bad_path_is_reported_and_the_app_keeps_running(tmp_path):
    rec = RecordingController()
    assert rec.start(tmp_path / "no" / "such" / "dir" / "x.mp4") is False
    assert not rec.active and "does not exist" in rec.error and rec.status.startswith("Recording failed")
    assert rec.start(tmp_path / "x.avi") is False and "suffix" in rec.error
    fb = FakeFramebuffer()
    assert rec.on_frame(fb) is False and fb.reads == 0
    assert rec.start(tmp_path / "ok.mp4") and rec.error is None  # a later start works
    rec.on_frame(fb)
    assert rec.stop() is not None


class _FullDisk:
    """A recorder whose third write fails the way a full disk does."""

    def __init__(self):
        self.writes = 0
        self.aborted = False

    def write(self, frame):
        self.writes += 1
        if self.writes == 3:
            raise RecordError("recording to '/x.mp4' failed: No space left on device")

    def close(self):
        pass

    def abort(self):
        self.aborted = True


def test_disk_full_mid_recording_is_reported_not_raised():
    fake = _FullDisk()
    rec = RecordingController(opener=lambda path, **kw: fake)
    assert rec.start("/x.mp4")
    fb = FakeFramebuffer()
    results = [rec.on_frame(fb) for _ in range(5)]
    assert results == [True, True, False, False, False]
    assert fake.aborted and not rec.active
    assert "No space left" in rec.error and "No space left" in rec.status
    assert fb.reads == 3  # nothing read once the recording failed


def test_frame_read_error_is_reported(tmp_path):
    rec = RecordingController()
    assert rec.start(tmp_path / "r.mp4")

    def broken():
        raise RuntimeError("GL_INVALID_OPERATION")

    assert rec.on_frame(broken) is False
    assert not rec.active and "GL_INVALID_OPERATION" in rec.error


def test_window_resize_mid_recording_keeps_one_frame_size(tmp_path):
    out = tmp_path / "seq"
    rec = RecordingController()
    rec.start(out, fps=10)
    rec.on_frame(FakeFramebuffer(64, 48))
    rec.on_frame(FakeFramebuffer(100, 70))  # the user resized the window
    rec.on_frame(FakeFramebuffer(64, 48))
    rec.stop()
    from PIL import Image

    sizes = {Image.open(p).size for p in out.glob("frame_*.png")}
    assert sizes == {(64, 48)}


def test_default_record_path_is_fresh(tmp_path):
    p = default_record_path(tmp_path)
    assert p.endswith(".mp4") and p.startswith(str(tmp_path))
    open(p, "w").close()
    assert default_record_path(tmp_path) != p


@pytest.fixture(scope="module")
def skel(default_asf):
    return load_skeleton(default_asf)


def _reachable_target(skel, bone="lhand"):
    from ikpose.core.fk import forward_kinematics

    rng = np.random.default_rng(3)
    pose = skel.rest_pose()
    sl = skel.chain_dofs(bone, length=3)
    lo, hi = skel.limits[sl, 0], skel.limits[sl, 1]
    pose.dofs[sl] = lo + (hi - lo) * rng.uniform(0.3, 0.7, len(sl))
    return forward_kinematics(skel, pose).ends[skel.index(bone)]


def test_solve_and_record_drives_one_step_per_frame_and_stops_itself(tmp_path, skel):
    from ikpose.jobs.solve_plan import plan_solve
    from ikpose.solvers import IKSettings
    from ikpose.solvers.methods import get_method

    target = _reachable_target(skel)
    settings = IKSettings(chain_length=3, max_iterations=60)
    methods = ["ccd", "jacobian-analytic", "dls"]
    K, hold = 2, 4
    driver = SolveDriver(skel, skel.rest_pose(), methods, effector="lhand", target=target, settings=settings,
                         iterations_per_frame=K, hold_frames=hold)
    out = tmp_path / "solve.mp4"
    rec = RecordingController()
    assert rec.start_solve(out, driver, fps=30)
    fb = FakeFramebuffer()
    shown_log = []
    for _ in range(500):
        if not rec.active:
            break
        shown = rec.begin_frame()
        shown_log.append([(f.key, f.iterations, f.error, f.reason) for f in shown])
        assert len(shown) == 3 and [f.key for f in shown] == methods
        rec.on_frame(fb)
    assert not rec.active and rec.error is None and rec.last_saved == str(out)
    # the same frames as the offline planner: frame 0 = start, one step of K per frame, then the hold
    plan = plan_solve(skel, skel.rest_pose(), "lhand", target, [get_method(m) for m in methods],
                      settings=settings, iterations_per_frame=K, hold=hold / 30, fps=30)
    assert len(shown_log) == plan.n_frames == fb.reads
    for k, row in enumerate(shown_log):
        for i, (_key, iters, err, _reason) in enumerate(row):
            t = plan.tracks[i]
            assert iters == t.iterations[t.at(k)] and err == pytest.approx(t.errors[t.at(k)])
    assert shown_log[0][0][1] == 0  # the first frame is the start pose
    assert all(
        0 < b - a <= K
        for a, b in zip([r[2][1] for r in shown_log[:3]], [r[2][1] for r in shown_log[1:4]], strict=False)
    )
    final = {key: reason for key, _, _, reason in shown_log[-1]}
    assert "running" not in final.values() and final["dls"] == "converged"
    assert len(_decode(out)) == plan.n_frames


def test_stop_mid_solve_keeps_a_valid_file(tmp_path, skel):
    driver = SolveDriver(skel, skel.rest_pose(), ["ccd"], effector="lhand", target=(30.0, 30.0, 30.0),
                         iterations_per_frame=1)
    rec = RecordingController()
    rec.start_solve(tmp_path / "cut.mp4", driver, fps=30)
    fb = FakeFramebuffer()
    for _ in range(5):
        rec.begin_frame()
        rec.on_frame(fb)
    assert rec.active
    rec.close()  # window closed / Ctrl+C mid-solve
    assert len(_decode(tmp_path / "cut.mp4")) == 5


def test_solver_error_in_driver_is_reported(skel):
    from ikpose.errors import IKInputError

    with pytest.raises(IKInputError):
        SolveDriver(skel, skel.rest_pose(), ["dls"], effector="lhand")
    with pytest.raises(Exception, match="unknown solver"):
        SolveDriver(skel, skel.rest_pose(), ["nope"], effector="lhand", target=(0, 0, 0))
