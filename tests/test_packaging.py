"""The wheel ships the bundled skeleton where ``ikpose.formats.resources`` looks for it, and the
learned prior's model where ``ikpose.solvers.prior_model`` reads it."""

import subprocess
import sys
import zipfile

from conftest import ROOT


def test_wheel_contains_the_default_skeleton_and_entry_point(tmp_path):
    p = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q",
                        str(ROOT), "-w", str(tmp_path)], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr[-2000:]
    (wheel,) = tmp_path.glob("ikpose-*.whl")
    with zipfile.ZipFile(wheel) as z:
        names = set(z.namelist())
        assert "ikpose/assets/asf/ikpose_humanoid.asf" in names
        assert "ikpose/formats/resources.py" in names and "ikpose/__main__.py" in names
        entry = next(n for n in names if n.endswith("entry_points.txt"))
        assert "ikpose = ikpose.cli.main:main" in z.read(entry).decode()
        asset = z.read("ikpose/assets/asf/ikpose_humanoid.asf")
        # the learned pose prior's models and their metadata (ikpose.solvers.prior_model)
        data = ROOT / "src" / "ikpose" / "solvers" / "data"
        for name in ("cmu_prior.npz", "cmu_prior.json", "cmu_prior_eval.npz", "cmu_prior_eval.json"):
            assert z.read(f"ikpose/solvers/data/{name}") == (data / name).read_bytes()
    assert asset == (ROOT / "assets" / "asf" / "ikpose_humanoid.asf").read_bytes()
