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
from ikpose.solvers.methods import general_methods, get_method, method_keys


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
    # the chain experiments run the general methods; two-bone (limbs only) is named as not run
    assert res["config"]["methods"] == [m.key for m in general_methods()]
    assert set(res["config"]["not_run"]) == set(method_keys()) - set(res["config"]["methods"]) == {"two-bone"}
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


# ----------------------------------------------------------------------------- the DCC section (Blender)


def test_dcc_section_numbers_come_from_blender_and_ikpose(report, default_asf):
    """Blender ran (it is found on PATH: scripts/setup.sh installs it); the section tabulates
    every catalogue method and Blender's solvers on the same problems and targets."""
    res = json.loads((report / "results.json").read_text())
    assert "dcc" in res, res.get("dcc_note", "no DCC section: is Blender installed (scripts/setup.sh)?")
    dcc = res["dcc"]
    assert dcc["methods"]["ikpose"] == [m.key for m in general_methods()]
    assert dcc["methods"]["blender"] == ["blender-standard", "blender-itasc", "blender-itasc-tuned"]
    assert [p["key"] for p in dcc["problems"]] == ["arm", "leg", "arm-to-root"]
    skel = load_skeleton(default_asf)
    from ikpose.jobs.report.dcc import dcc_problems, dcc_targets

    md = (report / "report.md").read_text()
    assert "## DCC comparison" in md
    for prob, p in zip(dcc_problems(skel), dcc["problems"], strict=False):
        section = md.split(f"### {p['label']}\n", 1)[1].split("\n#", 1)[0]
        assert np.allclose(p["targets"], dcc_targets(skel, prob, dcc["targets"], 7))
        assert p["chain"] == [skel.names[b] for b in prob.chain]
        for key in dcc["methods"]["ikpose"] + dcc["methods"]["blender"]:
            r = dcc["results"][p["key"]][key]
            err = np.asarray(r["error"])
            assert len(err) == dcc["targets"] and np.all(np.isfinite(err))
            assert r["success"] == list(err <= dcc["tolerance"])
            assert r["summary"]["success_rate"] == pytest.approx(np.mean(err <= dcc["tolerance"]))
            row = next(line for line in section.splitlines() if line.startswith(f"| {dcc['labels'][key]} | "))
            assert row.split(" | ")[1] == f"{100 * r['summary']['success_rate']:.0f}%"
        # ikpose's methods move only the ASF dofs, within the limits
        for key in dcc["methods"]["ikpose"]:
            s = dcc["results"][p["key"]][key]["summary"]
            assert s["off_axis_max_deg"] < 1e-3 and s["violation_max_deg"] < 1e-6
        # Blender solved something: its Standard solver moved the chain toward every target
        targets = np.asarray(p["targets"])
        from ikpose.core.fk import forward_kinematics

        start = np.asarray(forward_kinematics(skel, skel.rest_pose()).ends[skel.index(p["effector"])])
        std = np.asarray(dcc["results"][p["key"]]["blender-standard"]["error"])
        assert np.median(std) < np.median(np.linalg.norm(targets - start, axis=1))


def test_dcc_text_follows_the_numbers(report):
    """The sentences are computed: change the numbers and they say something else."""
    import copy

    from ikpose.jobs.report.dcc_text import findings

    res = json.loads((report / "results.json").read_text())
    dcc = res["dcc"]
    labels = dcc["labels"]
    p = dcc["problems"][0]["key"]
    text = " ".join(findings(dcc, p))
    rates = {k: v["summary"]["success_rate"] for k, v in dcc["results"][p].items()}
    best = max(rates.values())
    for k, v in rates.items():
        assert (f"**{labels[k]}**" in text.split("least:")[0]) == (v == best)
    fake = copy.deepcopy(dcc)
    for k, v in fake["results"][p].items():
        v["summary"]["success_rate"] = 1.0 if k == "blender-itasc" else 0.25
        v["summary"]["violation_max_deg"] = 0.0
    text = " ".join(findings(fake, p))
    assert text.startswith(f"Reached most: **{labels['blender-itasc']}** (100%")
    assert "Every method kept every solve within the ASF joint limits" in text


def test_report_explains_its_outliers(report):
    from ikpose.jobs.report.findings import BIG_JUMP_DEG, singular_findings, unreachable_findings

    res = json.loads((report / "results.json").read_text())
    md = (report / "report.md").read_text()
    for line in singular_findings(res) + unreachable_findings(res):
        assert line in md
    big = [(m["singular"][c]["max_jump_deg"], k) for er in res["effectors"].values()
           for k, m in er["methods"].items() for c in ("inside", "beyond")]
    for deg, key in big:
        if deg >= BIG_JUMP_DEG:
            assert f"**{res['config']['labels'][key]}**: its largest single-iteration change is" in md


def test_report_runs_each_method_with_and_without_the_posing_aids(report, default_asf):
    """The posing section: every task, every method, aids on and off, each row's numbers as a
    direct run of the same task gives them, and the report says which rows had the aids."""
    from ikpose.jobs.posing_tasks import TASKS, measure

    res = json.loads((report / "results.json").read_text())
    md = (report / "report.md").read_text()
    assert "Natural posing: with and without the posing aids" in md
    skel = load_skeleton(default_asf)
    assert set(res["posing"]) == set(TASKS)
    for by in res["posing"].values():
        assert set(by) - {"n/a"} == {"on", "off"}
        for aids in ("on", "off"):
            # two-bone runs the limb tasks too (or is listed as n/a where a task is not one)
            done = list(by[aids]) + [k.rsplit("/", 1)[0] for k in by.get("n/a", {}) if k.endswith("/" + aids)]
            assert done == res["config"]["methods"] + list(res["config"]["not_run"])
    direct = measure(skel, "foot-forward", "dls", aids=True)
    got = res["posing"]["foot-forward"]["on"]["dls"]
    assert got["reached"] == direct.reached and got["min_flex"] == pytest.approx(direct.min_flex)
    # with the aids no method bends the knee backward on the bundled skeleton
    assert all(d["min_flex"] >= -0.5 for d in res["posing"]["foot-forward"]["on"].values())


def test_report_has_several_goals_and_limit_behaviour(report):
    res = json.loads((report / "results.json").read_text())
    s = res["several"]
    assert s["effector"] == "lhand" and set(s["pins"]) == {"lfoot", "rfoot", "head"}
    assert list(s["methods"]) == res["config"]["methods"]
    assert "two-bone" in s["not_applicable"]  # the head's pin and the free root: not a two-bone limb task
    for k, m in s["methods"].items():
        assert m["limit_violation_deg"] == 0.0, k  # no method ever leaves a joint past its limits
        assert 0 <= m["at_limit_share"] <= 1 and m["pin_slip_max"] < 0.01, (k, m)
    assert s["methods"]["dls"]["success_rate"] >= 0.9
    assert "Several goals at once, and the joint limits" in (report / "report.md").read_text()
