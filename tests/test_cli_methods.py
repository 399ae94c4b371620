"""One set of method keys everywhere (``solve --solver jacobian-numeric`` was refused
while ``render`` took it): every command accepts exactly ``method_keys()``, and refuses
anything else the same way; and without a display ``ikpose gui`` says so in one line."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from conftest import SRC, need_gl
from ikpose.cli.main import main
from ikpose.solvers.methods import method_keys

TARGET = ["--effector", "lhand", "--target", "10", "15", "5"]


def _commands(asf, key, out):
    """Each command run cheaply with method ``key`` (tiny pictures, few iterations)."""
    return {
        "solve": ["solve", asf, *TARGET, "--solver", key, "--max-iterations", "5", "--json"],
        "render": ["render", asf, *TARGET, "--solver", key, "--size", "64x48", "--max-iterations", "3", "--hold", "0",
                   "--out", f"{out}/render_{key}/"],
        "screenshot": ["screenshot", asf, *TARGET, "--solver", key, "--size", "64x48", "--out", f"{out}/{key}.png"],
        "gui": ["gui", asf, "--headless", "--frames", "1", "--solver", key, "--size", "200x150",
                "--state-out", f"{out}/{key}.json"],
    }


def test_every_command_accepts_every_method_key(default_asf, tmp_path, capsys):
    need_gl()
    asf = str(default_asf)
    for key in method_keys():
        for name, argv in _commands(asf, key, tmp_path).items():
            assert main(argv) == 0, (name, key, capsys.readouterr().err[-500:])
            out = capsys.readouterr().out
            if name == "solve":
                assert json.loads(out)["solver"] == key
        assert json.loads((tmp_path / f"{key}.json").read_text())["method"] == key  # the GUI runs that method
        assert len(list((tmp_path / f"render_{key}").glob("*.png"))) >= 2
    # compare: all of them in one report
    assert main(["compare", asf, "--solvers", ",".join(method_keys()), "--targets", "2", "--effector", "lhand",
                 "--drag-steps", "3", "--max-iterations", "5", "--no-pictures", "--no-dcc", "--quiet",
                 "--out", str(tmp_path / "report")]) == 0
    config = json.loads((tmp_path / "report" / "results.json").read_text())["config"]
    # the chains to the root: every general method; the limbs-only ones (two-bone) say why not
    assert config["methods"] + list(config["not_run"]) == method_keys()
    # the help of each command lists the same keys
    for name in ("solve", "render", "screenshot", "compare", "gui"):
        with pytest.raises(SystemExit):
            main([name, "--help"])
        text = " ".join(capsys.readouterr().out.split()).replace("jacobian- ", "jacobian-")  # (wrapped lines)
        assert all(k in text for k in method_keys()), (name, text)


@pytest.mark.parametrize("name", ["solve", "render", "screenshot", "gui", "compare"])
def test_every_command_refuses_an_unknown_method_naming_the_keys(default_asf, tmp_path, capsys, name):
    argv = _commands(str(default_asf), "newton", tmp_path).get(name) or [
        "compare", str(default_asf), "--solvers", "newton", "--no-dcc", "--quiet", "--out", str(tmp_path / "r")]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "newton" in err and "jacobian-numeric" in err, err


def test_gui_without_a_display_prints_one_friendly_line(tmp_path):
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    env.update(DISPLAY="", PYTHONPATH=str(SRC))
    r = subprocess.run([sys.executable, "-m", "ikpose", "gui"], env=env, cwd=tmp_path, capture_output=True,
                       text=True, timeout=60)
    assert r.returncode == 2 and r.stdout == ""
    assert r.stderr.count("\n") == 1, r.stderr  # no GLFWError warning, no traceback before it
    assert r.stderr.startswith("ikpose gui: error: cannot open a window: ") and "--headless" in r.stderr
    assert "Warning" not in r.stderr and "GLFWError" not in r.stderr
