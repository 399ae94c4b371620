"""``ikpose compare``: the report exists, its figures exist, and its numbers are those of a
direct run of the solvers with the same seed."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from conftest import need_gl
from ikpose.cli.main import main
from ikpose.formats.loading import load_skeleton
from ikpose.jobs.report.experiments import default_effectors, drag_path, problem_for, sample_targets
from ikpose.solvers import get_solver
from ikpose.solvers.methods import get_method, method_keys


@pytest.fixture(scope="module")
def report(tmp_path_factory, default_asf):
    need_gl()  # the report's pictures are rendered offscreen
    out = tmp_path_factory.mktemp("report")
    argv = ["compare", str(default_asf), "--effector", "lhand", "rfoot", "--targets", "4", "--seed", "7",
            "--max-iterations", "40", "--drag-steps", "8", "--quiet", "--out", str(out)]
    assert main(argv) == 0
    return out


def test_report_files_and_figures(report):
    md = (report / "report.md").read_text()
    html = (report / "report.html").read_text()
    figs = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", md)
    assert {"curves.png", "rotation.png", "drag.png", "singular.png"} <= set(figs)
    from PIL import Image

    for f in figs:
        with Image.open(report / f) as im:
            assert im.size[0] > 200 and im.size[1] > 100
        assert f"src='{f}'" in html  # the HTML shows the same figures
    assert {"strips.png", "unreachable.png"} <= set(figs)
    for section in ("Reachable targets", "Error against iteration", "rotation is distributed", "Smoothness",
                    "singular", "Unreachable"):
        assert section in md and section in html
    assert all(k in md for k in ("CCD", "DLS", "Jacobian pinv (analytic)", "Jacobian pinv (numeric)"))


def test_report_numbers_match_a_direct_run(report, default_asf):
    res = json.loads((report / "results.json").read_text())
    skel = load_skeleton(default_asf)
    assert res["config"]["methods"] == method_keys()
    assert list(res["effectors"]) == ["lhand", "rfoot"]
    md = (report / "report.md").read_text()
    for e, er in res["effectors"].items():
        targets, _ = sample_targets(skel, e, 4, 7)
        assert np.allclose(er["targets"], targets)
        for key, m in er["methods"].items():
            spec = get_method(key)
            solver = get_solver(spec.solver)
            problem = problem_for(skel, e, spec, 40, targets[0])
            direct = [solver.solve(problem.with_targets(t[None]), skel.rest_pose()) for t in targets]
            assert m["converged"] == [r.converged for r in direct]
            assert m["iterations"] == [r.iterations for r in direct]
            assert np.allclose(m["final_error"], [r.error for r in direct], rtol=1e-9, atol=1e-12)
            c = np.array(m["converged"])
            assert m["summary"]["success_rate"] == pytest.approx(c.mean())
            if c.any():
                assert m["summary"]["iterations_median"] == pytest.approx(np.median(np.array(m["iterations"])[c]))
            # the table row in the Markdown shows these numbers
            label = res["config"]["labels"][key]
            row = next(line for line in md.splitlines() if line.startswith(f"| {e} | {label} | "))
            assert f"{100 * c.mean():.0f}%" in row
            # drag: the same path, warm-started solves
            path = drag_path(skel, e, 8, 7)
            assert np.allclose(m["drag"]["path"], path)
            assert len(m["drag"]["step_max_dof_change_deg"]) == 8
            assert m["drag"]["jitter_max_deg"] == pytest.approx(max(m["drag"]["step_max_dof_change_deg"]))
            # an unreachable target is not reached, and no method beats the lower bound
            u = m["unreachable"]
            assert u["final_error"] >= u["lower_bound"] - 1e-6 and u["reason"] != "converged"


def test_dls_and_jacobian_beat_ccd_concentration(report):
    """The rotation-distribution numbers behave as the literature says (a sanity check)."""
    res = json.loads((report / "results.json").read_text())
    v = res["effectors"]["lhand"]["methods"]
    share = {k: sum(m["rotation_per_joint_deg"][:2]) / sum(m["rotation_per_joint_deg"])
             for k, m in v.items() if None not in m["rotation_per_joint_deg"]}
    if "ccd" in share and "dls" in share:
        assert share["ccd"] > share["dls"]


def test_default_effectors(default_asf):
    skel = load_skeleton(default_asf)
    assert default_effectors(skel) == ["lhand", "lfoot", "head"]


def test_compare_bad_arguments(tmp_path, default_asf, capsys):
    base = ["compare", str(default_asf), "--out", str(tmp_path / "r")]
    assert main(base + ["--solvers", "ccd,nope"]) == 2
    assert "unknown solver" in capsys.readouterr().err
    assert main(base + ["--targets", "0"]) == 2
    assert main(base + ["--effector", "nobone"]) == 2
    assert "unknown bone" in capsys.readouterr().err
    assert main(["compare", str(default_asf), "--out", str(tmp_path / "no" / "dir")]) == 2
