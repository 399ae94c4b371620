"""Shared fixtures: where the real mocap files are, and the bundled skeleton.

Tests over ``../shared/mocap`` skip with a clear reason when that folder is absent (a
user's fresh clone); CI and the developers' machines have it beside the checkout.
"""

from __future__ import annotations

import os
import subprocess
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src"
MOCAP = Path(os.environ.get("IKPOSE_MOCAP", ROOT.parent / "shared" / "mocap"))
# the CMU library (69 files, 8 subjects) sits beside the mocap folder in ../shared
LIBRARY = Path(os.environ.get("IKPOSE_LIBRARY", MOCAP.parent / "cmu-library"))
ARTIFACTS = ROOT / "artifacts"

ASF_FILES = sorted(MOCAP.glob("*/*.asf")) if MOCAP.is_dir() else []
AMC_PAIRS = [
    ("cmu/01.asf", "cmu/01_09.amc"),
    ("cmu/02.asf", "cmu/02_01.amc"),
    ("cmu/03.asf", "cmu/03_01.amc"),
    ("cmu/07.asf", "cmu/07_12.amc"),
    ("cmu/09.asf", "cmu/09_06.amc"),
    ("cmu/16.asf", "cmu/16_15.amc"),
    ("other/blade_trial1.asf", "other/blade_trial1.amc"),
    ("other/endorphin_character01.asf", "other/endorphin_walking.amc"),
    ("other/pyasfamc_test.asf", "other/pyasfamc_test.amc"),
    ("other/vicon_fullbody5_B0035.asf", "other/vicon_fullbody5_B0035_S02_T01.amc"),
]


MOCAP_MISSING = (
    f"shared mocap data not found at {MOCAP} (set IKPOSE_MOCAP or place ../shared/mocap beside the checkout)"
)
LIBRARY_MISSING = (f"the CMU library not found at {LIBRARY} (set IKPOSE_LIBRARY or place ../shared/cmu-library "
                   "beside the checkout)")


def need_mocap(relative: str | None = None) -> Path:
    """The shared mocap folder (or ``relative`` inside it), or skip the calling test saying why."""
    if not MOCAP.is_dir():
        pytest.skip(MOCAP_MISSING)
    if relative is None:
        return MOCAP
    path = MOCAP / relative
    if not path.exists():
        pytest.skip(f"{path} is missing from the shared mocap folder")
    return path


def need_library(relative: str | None = None) -> Path:
    """The shared CMU library folder (or ``relative`` inside it), or skip saying why."""
    if not LIBRARY.is_dir():
        pytest.skip(LIBRARY_MISSING)
    if relative is None:
        return LIBRARY
    path = LIBRARY / relative
    if not path.exists():
        pytest.skip(f"{path} is missing from the shared CMU library")
    return path


def mocap_params(items, *, root: Path = MOCAP):
    """Parametrize over shared files: ``items`` unchanged when the data folder ``root`` is there,
    else a single skipped case that says why (never an error at collection)."""
    if not root.is_dir() or not items:
        why = LIBRARY_MISSING if root == LIBRARY else MOCAP_MISSING
        return [pytest.param(None, marks=pytest.mark.skip(reason=why), id="no-shared-data")]
    return list(items)


_GL: list = []


def gl_error() -> str | None:
    """Why offscreen OpenGL (EGL) cannot be used here, or None when it can (checked once)."""
    if not _GL:
        try:
            from ikpose.render import create_offscreen_context

            create_offscreen_context().release()
            _GL.append(None)
        except Exception as exc:  # RenderError, or moderngl missing
            _GL.append(f"no offscreen OpenGL (EGL): {exc}")
    return _GL[0]


def need_gl() -> None:
    """Skip the calling test, saying why, when offscreen OpenGL is not available."""
    reason = gl_error()
    if reason:
        pytest.skip(reason)


@pytest.fixture(scope="session")
def gl_context():
    """The one headless (EGL) OpenGL context of the test session; skips, saying why, where
    offscreen OpenGL is not available."""
    need_gl()
    from ikpose.render import create_offscreen_context

    ctx = create_offscreen_context()
    yield ctx
    ctx.release()


@pytest.fixture(scope="session")
def default_asf() -> Path:
    from ikpose.formats.resources import default_skeleton_path

    return default_skeleton_path()


@pytest.fixture
def artifacts() -> Path:
    ARTIFACTS.mkdir(exist_ok=True)
    return ARTIFACTS


@pytest.fixture(scope="module")
def skel():
    """The bundled skeleton (modules may define their own ``skel``)."""
    from ikpose.formats.loading import load_skeleton
    from ikpose.formats.resources import default_skeleton_path

    return load_skeleton(default_skeleton_path())


@pytest.fixture()
def st(skel):
    """A fresh GUI state on the bundled skeleton: 1280x720 window, the default panel layout."""
    from ikpose.app import commands as C

    s = C.new_state(skel, window=(1280, 720))
    s.viewport = (250, 23, 680, 697)
    C.frame_all(s)
    return s


# -- full disks and read-only folders -------------------------------------------
def _mount(*args: str) -> bool:
    import subprocess

    try:
        return subprocess.run(["mount", *args], capture_output=True, timeout=10).returncode == 0
    except (OSError, subprocess.TimeoutExpired):
        return False


def _umount(path) -> None:
    import subprocess

    subprocess.run(["umount", "-l", str(path)], capture_output=True, timeout=10)


class FullDisk:
    """A folder on a full disk, for commands run with :meth:`run` (a subprocess).

    Where this process may mount (root): a 64 KiB tmpfs filled to its last block, so every
    write fails with ENOSPC, the real thing. Elsewhere: the command runs with its file-size
    limit (RLIMIT_FSIZE) at 0 and SIGXFSZ ignored, so every write to a file fails (EFBIG),
    which takes the same paths through the code. ``mode`` says which."""

    def __init__(self, tmp_path: Path):
        self.dir = tmp_path / "full"
        self.dir.mkdir()
        self.mounted = _mount("-t", "tmpfs", "-o", "size=64k", "tmpfs", str(self.dir))
        self.mode = "tmpfs ENOSPC" if self.mounted else "RLIMIT_FSIZE EFBIG"
        if self.mounted:
            filler = self.dir / "filler"
            try:
                with open(filler, "wb") as f:
                    while True:
                        f.write(b"\0" * 4096)
                        f.flush()
            except OSError:
                pass
            self.filler = filler

    def free(self) -> None:
        if self.mounted:
            (self.dir / "filler").unlink(missing_ok=True)

    def run(self, cmd, **kwargs):
        import resource
        import signal
        import subprocess

        def limit():
            signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
            resource.setrlimit(resource.RLIMIT_FSIZE, (0, resource.getrlimit(resource.RLIMIT_FSIZE)[1]))

        env = dict(os.environ, PYTHONPATH=str(SRC), PYTHONDONTWRITEBYTECODE="1")
        kwargs.setdefault("timeout", 180)
        return subprocess.run([str(c) for c in cmd], capture_output=True, text=True, env=env,
                              preexec_fn=None if self.mounted else limit, **kwargs)

    def files(self) -> list[str]:
        """What is in the folder now (the filler left out)."""
        return sorted(p.name for p in self.dir.iterdir() if p.name != "filler")

    def close(self) -> None:
        if self.mounted:
            _umount(self.dir)


@pytest.fixture
def full_disk(tmp_path):
    disk = FullDisk(tmp_path)
    yield disk
    disk.close()


@pytest.fixture
def readonly_dir(tmp_path):
    """A folder nobody may write to: chmod 0o555 for an ordinary user; for root (whom modes do
    not stop) a read-only bind mount of it, skipped where mounting is not permitted."""
    d = tmp_path / "ro"
    d.mkdir()
    if os.geteuid() != 0:
        d.chmod(0o555)
        yield d
        d.chmod(0o755)
        return
    if not _mount("--bind", "-o", "ro", str(d), str(d)):
        pytest.skip("root, and a read-only bind mount is not permitted here")
    yield d
    _umount(d)


@pytest.fixture(scope="module")
def display():
    """An Xvfb display (``:N``) for the GUI tests that drive a real window."""
    r, w = os.pipe()
    proc = subprocess.Popen(["Xvfb", "-displayfd", str(w), "-screen", "0", "1280x720x24", "-nolisten", "tcp"],
                            pass_fds=(w,), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    os.close(w)
    num = b""
    deadline = time.time() + 15
    while not num.endswith(b"\n") and time.time() < deadline:
        chunk = os.read(r, 16)
        if not chunk:
            break
        num += chunk
    os.close(r)
    if not num.strip():
        proc.kill()
        pytest.skip("Xvfb did not start")
    yield f":{num.decode().strip()}"
    proc.terminate()
    try:
        proc.wait(5)
    except subprocess.TimeoutExpired:
        proc.kill()


# -- markers (registered in pyproject.toml) --------------------------------------------------
# A test that drives a real window asks for ``display``; one that runs Blender asks for one of
# these fixtures (or carries ``@pytest.mark.blender`` itself).
_BLENDER_FIXTURES = {"blender", "report"}


def pytest_collection_modifyitems(config, items):
    for item in items:
        names = set(getattr(item, "fixturenames", ()))
        if "display" in names:
            item.add_marker(pytest.mark.gui)
        if names & _BLENDER_FIXTURES and item.module.__name__ in ("test_blender", "test_compare_report"):
            item.add_marker(pytest.mark.blender)


# -- the app model driven as the GUI's frames drive it ---------------------------------------
def settle(st, n: int = 60) -> None:
    """Run the app's per-frame solve until it has nothing left to do (at most ``n`` frames)."""
    from ikpose.app import solving

    for _ in range(n):
        if not solving.advance(st):
            break


def drag(st, bone: str, dx: float, dy: float, steps: int = 8) -> None:
    """Press on ``bone`` and drag it ``(dx, dy)`` pixels in ``steps`` mouse moves, the frames'
    solves running between them, then let go and settle."""
    from ikpose.app import commands as C

    px, _ = C.bone_pixels(st)
    x, y = px[st.skeleton.index(bone)]
    C.begin_drag(st, bone, x, y)
    for k in range(1, steps + 1):
        C.move_drag(st, x + dx * k / steps, y + dy * k / steps)
        settle(st, 5)
    C.end_drag(st)
    settle(st)
