"""What a maintainer relies on: a fresh clone (no ../shared beside it) collects and skips
saying why, the linter and the type checker find nothing, the README's example runs."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import ROOT, SRC, need_mocap


def _tool(name: str) -> str:
    exe = shutil.which(name) or str(Path(sys.executable).parent / name)
    if not Path(exe).exists():
        pytest.fail(f"{name} is not installed: run scripts/setup.sh (it installs the test extras)")
    return exe


def test_the_suite_collects_without_the_shared_data(tmp_path):
    """A user's fresh clone has no ../shared: collection must succeed, with no errors, and the
    data tests must be skipped with the reason (not silently dropped)."""
    env = dict(os.environ, IKPOSE_MOCAP=str(tmp_path / "absent" / "mocap"),
               IKPOSE_LIBRARY=str(tmp_path / "absent" / "lib"), PYTHONPATH=str(SRC))
    p = subprocess.run([sys.executable, "-m", "pytest", "--collect-only", "-q", "-p", "no:cacheprovider"],
                       capture_output=True, text=True, cwd=ROOT, env=env, timeout=300)
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-2000:]
    assert "error" not in p.stdout.splitlines()[-1].lower(), p.stdout[-2000:]
    assert "no-shared-data" in p.stdout  # the placeholder case that skips, saying why


def test_data_tests_skip_saying_why_without_the_shared_data(tmp_path):
    env = dict(os.environ, IKPOSE_MOCAP=str(tmp_path / "absent"), PYTHONPATH=str(SRC))
    p = subprocess.run([sys.executable, "-m", "pytest", "-q", "-rs", "-p", "no:cacheprovider", "tests/test_asf.py",
                        "tests/test_mirror.py", "-k", "no-shared-data or real or shared"],
                       capture_output=True, text=True, cwd=ROOT, env=env, timeout=300)
    assert p.returncode in (0, 5), p.stdout[-3000:]
    assert "shared mocap data not found at" in p.stdout, p.stdout[-3000:]


def test_ruff_finds_nothing():
    p = subprocess.run([_tool("ruff"), "check", "--no-cache", "src", "tests", "scripts"], capture_output=True,
                       text=True, cwd=ROOT, timeout=300)
    assert p.returncode == 0, p.stdout[-4000:] + p.stderr[-1000:]


def test_the_type_checker_finds_nothing():
    """pyright in basic mode over core/, formats/, posing/ and solvers/ (pyrightconfig.json)."""
    p = subprocess.run([_tool("pyright"), "--pythonpath", sys.executable], capture_output=True, text=True, cwd=ROOT,
                       timeout=600)
    assert p.returncode == 0 and re.search(r"^0 errors|\s0 errors", p.stdout), p.stdout[-4000:] + p.stderr[-1000:]


def test_the_readme_example_runs(tmp_path):
    """The library example on the front page, run as written in the CMU folder."""
    cmu = need_mocap("cmu/16_15.amc").parent
    text = (ROOT / "README.md").read_text()
    code = re.search(r"```python\n(.*?)```", text, flags=re.S).group(1)
    code += "\nassert result.converged, result\nprint('ok', fk.ends.shape)\n"
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=cmu,
                       env=dict(os.environ, PYTHONPATH=str(SRC)), timeout=300)
    assert p.returncode == 0 and p.stdout.startswith("ok"), p.stdout + p.stderr[-3000:]


def test_no_issue_numbers_in_the_code_or_the_ui():
    """The code and its messages speak of the project, not of its tracker."""
    found = []
    for path in [*SRC.rglob("*.py"), *(ROOT / "scripts").rglob("*.py"), *(ROOT / "tests").glob("*.py")]:
        for k, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            if re.search(r"\b[Ii]ssues? \d+|the assignment", line) and path != Path(__file__):
                found.append(f"{path.relative_to(ROOT)}:{k}: {line.strip()[:80]}")
    assert not found, "\n".join(found[:20])


def test_the_public_face_is_typed():
    assert (SRC / "ikpose" / "py.typed").is_file()
    import ikpose

    assert ikpose.__all__ and all(hasattr(ikpose, n) for n in ikpose.__all__)



def test_dir_lists_each_public_name_once_after_they_are_loaded():
    import ikpose

    for name in ikpose.__all__:
        getattr(ikpose, name)
    listed = dir(ikpose)
    assert len(listed) == len(set(listed)) and set(ikpose.__all__) <= set(listed)
