"""The learned pose prior: the term's Jacobian against central differences, the
prior's score on held-out real frames against random in-limit poses (AUC), whole bodies from
five points on held-out subjects (better than bare), the model without scikit-learn or torch,
the note on skeletons without CMU's dofs, and the GUI's whole-body mode (a hand to the floor
with both feet pinned bends the knees and the back)."""

from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import LIBRARY, ROOT, SRC, need_library, need_mocap
from ikpose.core.fk import forward_kinematics
from ikpose.core.skeleton import Pose
from ikpose.errors import IKInputError
from ikpose.formats.loading import load_motion, load_skeleton
from ikpose.formats.resources import default_skeleton_path
from ikpose.posing import Handle, Task, drag_solve, solve_task
from ikpose.posing.prior import knn_start, prior_note
from ikpose.solvers import Goal, IKProblem, IKSettings, Prior
from ikpose.solvers.kernels.knn import knn_mean
from ikpose.solvers.prior_model import ENV, default_prior_model


@pytest.fixture
def eval_model(monkeypatch):
    """The six-subject model (its held-out subjects unseen), as the evaluation uses it."""
    monkeypatch.setenv(ENV, "eval")
    return default_prior_model()


def _eval_module():
    spec = importlib.util.spec_from_file_location("eval_prior", ROOT / "scripts" / "benchmarks" / "prior.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _random_pose(skel, rng, *, scale=1.0) -> Pose:
    lo, hi = np.clip(skel.limits[:, 0], -np.pi, np.pi), np.clip(skel.limits[:, 1], -np.pi, np.pi)
    mid = 0.5 * (lo + hi)
    dofs = mid + scale * (rng.uniform(lo, hi) - mid)
    return Pose(rng.normal(0.0, 1.0, 3), dofs)


@pytest.mark.parametrize("root_free", [False, True])
def test_the_prior_term_jacobian_matches_central_differences(root_free):
    skel = load_skeleton(default_skeleton_path())  # CMU's bone names and dofs
    rng = np.random.default_rng(3)
    goals = [Goal(b, (0.1, 0.2, 0.3), chain="root") for b in ("lhand", "rfoot")]
    prior = Prior(2.0, whole_body=True)
    prob = IKProblem.build(skel, goals + [prior], IKSettings(root_translation=root_free, root_rotation=root_free))
    model = prob.model
    t = model.term_index(prior)
    rows = slice(model.t_row[t], model.t_row[t + 1])
    assert rows.stop - rows.start == default_prior_model().n_dofs + 1
    for _ in range(5):
        q = prob.state(_random_pose(skel, rng, scale=0.3))
        J = prior.jacobian(model, q)
        num = np.zeros_like(J)
        h = 1e-6
        for j, u in enumerate(prob.unknowns):
            qp, qm = q.copy(), q.copy()
            qp[u] += h * model.uscale[j]
            qm[u] -= h * model.uscale[j]
            num[:, j] = (model.residual(qp)[rows] - model.residual(qm)[rows]) / (2 * h)
        assert np.abs(J).max() > 0
        np.testing.assert_allclose(J, num, atol=1e-6 * max(1.0, np.abs(J).max()))
        # the rows' squares are the max-mixture NLL (up to its smallest constant), scaled
        r = prior.residual(model, q)
        m = default_prior_model()
        x = q[m.dof_indices(skel)]
        s = 0.05 * skel.height
        np.testing.assert_allclose(r @ r, 2 * 2.0 * s * s * (m.nll(x) - m.constants.min()), rtol=1e-9)


def _auc(pos: np.ndarray, neg: np.ndarray) -> float:
    """P(score of a positive > score of a negative), ties half."""
    allv = np.concatenate([pos, neg])
    ranks = np.argsort(np.argsort(allv)) + 1.0
    return float((ranks[: len(pos)].sum() - len(pos) * (len(pos) + 1) / 2) / (len(pos) * len(neg)))


def test_the_prior_scores_held_out_real_frames_above_random_in_limit_poses(eval_model):
    m = eval_model
    rng = np.random.default_rng(0)
    for sub in m.meta["held_out_subjects"]:
        skel = load_skeleton(need_library(f"{sub}.asf"))
        idx = m.dof_indices(skel)
        real = []
        for f in sorted(LIBRARY.glob(f"{sub}_*.amc"))[:3]:
            real.append(load_motion(f, skel).poses.dofs[::20])
        real = np.clip(np.concatenate(real), skel.limits[:, 0], skel.limits[:, 1])[:, idx]
        rand = rng.uniform(skel.limits[idx, 0], skel.limits[idx, 1], size=(len(real), len(idx)))
        auc = _auc(-m.nll(real), -m.nll(rand))
        assert auc >= 0.95, (sub, auc)


def test_whole_bodies_from_five_points_on_held_out_subjects_beat_the_bare_solve(eval_model):
    need_library()
    ev = _eval_module()
    for sub in eval_model.meta["held_out_subjects"]:
        skel, items = ev.held_out_frames(LIBRARY, sub, 12)
        bare, prior, knn = [], [], []
        for _, _, true in items:
            out = ev.one(skel, true, ev.FIVE)
            bare.append(out["bare"][0])
            prior.append(out["prior"][0])
            knn.append(out["knn"][0])
            assert out["prior"][1] < 1.0 and out["prior"][2] == 0  # every goal within 1 cm, no limit violated
        # at least 40% better than bare (measured: 59-65%); the kNN start alone, before any solve, beats it too
        assert np.mean(prior) <= 0.6 * np.mean(bare), (sub, np.mean(prior), np.mean(bare))
        assert np.mean(knn) <= 0.8 * np.mean(bare), (sub, np.mean(knn), np.mean(bare))


@pytest.mark.parametrize("bones", [("lhand", "rhand", "head"), ("lhand", "rhand", "lfoot", "rfoot", "head"),
                                   ("lhand", "rhand", "lfoot", "rfoot", "head", "root"),
                                   ("lhand", "lradius", "rfoot", "rtibia", "head")])  # two goals on one limb
def test_the_knn_start_regresses_a_shipped_frame_from_its_points(bones):
    # the shipped frames posed on the bundled skeleton, turned and moved: the start from their
    # points keeps the given root, stays in the limits and ends its goal bones near the points
    skel = load_skeleton(default_skeleton_path())
    m = default_prior_model()
    rng = np.random.default_rng(5)
    root = skel.dof_slice(0)
    errs = []
    for i in rng.choice(len(m.rep_dofs), 6, replace=False):
        true = Pose(rng.normal(0.0, 5.0, 3), np.zeros(skel.n_dofs))
        for k, name in enumerate(m.rep_names):
            true.dofs[skel.dof_index(name)] = m.rep_dofs[i, k]
        true.dofs[:] = np.clip(true.dofs, skel.limits[:, 0], skel.limits[:, 1])
        true.dofs[root] = np.clip(rng.normal(0.0, 0.4, 3), skel.limits[root, 0], skel.limits[root, 1])
        start = Pose(true.root_translation.copy(), np.where(skel.layout.bone == 0, true.dofs, 0.0))
        fk = forward_kinematics(skel, true)
        targets = {skel.index(b): fk.ends[skel.index(b)] for b in bones}
        got = knn_start(skel, start, targets)
        assert got is not None
        np.testing.assert_array_equal(got.dofs[root], true.dofs[root])
        np.testing.assert_array_equal(got.root_translation, true.root_translation)
        assert np.all((got.dofs >= skel.limits[:, 0]) & (got.dofs <= skel.limits[:, 1]))
        ends = forward_kinematics(skel, got).ends
        errs += [np.linalg.norm(ends[b] - p) / skel.height for b, p in targets.items() if b != 0]
    # the points of a frame the table holds: its neighbours' mean lands near them (the zero start: 0.28 on
    # average); with all five points a share of the limbs is the body network's smoother guess
    five = len(set(bones) - {"root"}) == 5 and "lradius" not in bones
    lim = (0.025, 0.06) if five else (0.012, 0.03)  # measured 0.018, 0.042 (five); 0.006, 0.014 (the others)
    assert np.mean(errs) < lim[0] and np.max(errs) < lim[1], (np.mean(errs), np.max(errs))


def test_a_whole_body_solve_starts_from_the_knn_start_and_a_drag_never_does():
    skel = load_skeleton(default_skeleton_path())
    pose = skel.rest_pose()
    fk = forward_kinematics(skel, pose)
    task = Task((Handle("lhand", tuple(fk.ends[skel.index("lhand")] + [0.0, -0.3 * skel.height, 0.1 * skel.height])),
                 Handle("head", tuple(fk.ends[skel.index("head")] + [0.0, -0.1 * skel.height, 0.05 * skel.height]))),
                chain="root", prior=1.0)
    res, built = solve_task(skel, pose, task)
    assert "nearest real poses (kNN)" in built.seeded and res.converged
    res, built = drag_solve(skel, pose, None, task)
    assert "nearest real poses (kNN)" not in built.seeded  # a drag starts from its own start: no pop


BLOCK = """
import sys
class _Block:
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in ("sklearn", "torch"):
            raise ImportError(f"{name} is blocked in this test")
sys.meta_path.insert(0, _Block())
try:
    import sklearn  # noqa
    raise SystemExit("sklearn imported")
except ImportError:
    pass
import json
import ikpose
from ikpose.formats.resources import default_skeleton_path
from ikpose.posing import Handle, Task, solve_task
skel = ikpose.load_skeleton(default_skeleton_path())
fk = ikpose.forward_kinematics(skel, skel.rest_pose())
task = Task((Handle("lhand", tuple(fk.ends[skel.index("lhand")] + [0.0, -3.0, 2.0])),), chain="root", prior=1.0)
res, built = solve_task(skel, skel.rest_pose(), task)
used = any(type(g).__name__ == "Prior" for g in built.problem.terms)
print(json.dumps({"converged": bool(res.converged), "prior": used,
                  "modules": sorted(m for m in sys.modules if m.split(".")[0] in ("sklearn", "torch"))}))
"""


def test_the_model_loads_and_solves_without_scikit_learn_or_torch():
    env = dict(os.environ, PYTHONPATH=str(SRC))
    out = subprocess.run([sys.executable, "-c", BLOCK], capture_output=True, text=True, env=env, timeout=600)
    assert out.returncode == 0, out.stderr
    got = json.loads(out.stdout.strip().splitlines()[-1])
    assert got == {"converged": True, "prior": True, "modules": []}


def test_the_shipped_models_say_what_they_were_trained_on(monkeypatch):
    # the one in use: every subject of the library; the evaluation's: six, two held out
    monkeypatch.delenv(ENV, raising=False)
    used = default_prior_model()
    monkeypatch.setenv(ENV, "eval")
    held = default_prior_model()
    assert held is not used
    for m, train, out in ((used, 8, 0), (held, 6, 2)):
        meta = m.meta
        assert meta["version"] >= 3 and isinstance(meta["seed"], int)
        assert len(meta["train_subjects"]) == train and len(meta["held_out_subjects"]) == out
        assert not set(meta["train_subjects"]) & set(meta["held_out_subjects"])
        assert all(len(f["blob"]) == 40 for f in meta["files"])
        assert {f["file"].split("_")[0].split(".")[0] for f in meta["files"]} == set(meta["train_subjects"])
    size = sum(p.stat().st_size for p in (ROOT / "src" / "ikpose" / "solvers" / "data").iterdir())
    assert size < 3e6
    # a path chooses a model file too; a bad one is a typed error naming it
    monkeypatch.setenv(ENV, str(ROOT / "src" / "ikpose" / "solvers" / "data" / "cmu_prior_eval.npz"))
    assert default_prior_model().meta["held_out_subjects"] == held.meta["held_out_subjects"]
    monkeypatch.setenv(ENV, str(ROOT / "no-such-model.npz"))
    with pytest.raises(IKInputError, match="no-such-model.npz"):
        default_prior_model()


def test_the_knn_start_follows_the_model_in_use(monkeypatch):
    # the kNN table is the model's own: switching models switches the table (and the compiled problem)
    skel = load_skeleton(default_skeleton_path())
    fk = forward_kinematics(skel, skel.rest_pose())
    targets = {skel.index(b): fk.ends[skel.index(b)] + [0.0, -0.2 * skel.height, 0.1 * skel.height]
               for b in ("lhand", "rhand", "head")}
    got = {}
    for choice in ("", "eval"):
        monkeypatch.setenv(ENV, choice)
        got[choice] = knn_start(skel, skel.rest_pose(), targets)
        task = Task(tuple(Handle(skel.names[b], tuple(p)) for b, p in targets.items()), chain="root", prior=1.0)
        _, built = solve_task(skel, skel.rest_pose(), task)
        prior = next(g for g in built.problem.terms if isinstance(g, Prior))
        assert prior.model is default_prior_model()
    assert not np.array_equal(got[""].dofs, got["eval"].dofs)


def test_the_body_network_guesses_held_out_frames_better_than_the_mean_pose(eval_model):
    # its inputs as the trainer makes them (the five points in the root's frame, the up direction)
    spec = importlib.util.spec_from_file_location("train_prior", ROOT / "scripts" / "train_prior.py")
    trainer = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(trainer)
    m = eval_model
    assert m.net_bones == ("lhand", "rhand", "lfoot", "rfoot", "head")
    for sub in m.meta["held_out_subjects"]:
        skel = load_skeleton(need_library(f"{sub}.asf"))
        dofs = np.concatenate([load_motion(f, skel).poses.dofs[::40] for f in sorted(LIBRARY.glob(f"{sub}_*.amc"))])
        x, y = trainer.net_samples(skel, dofs, [skel.dof_index(n) for n in m.net_dofs])
        guess = np.stack([m.body(row) for row in x])
        rms, mean_rms = np.sqrt(np.mean((guess - y) ** 2)), np.sqrt(np.mean((m.net["net_ym"] - y) ** 2))
        assert rms < 0.9 * mean_rms, (sub, np.degrees(rms), np.degrees(mean_rms))  # measured 0.83, 0.74


def test_the_compiled_knn_mean_is_the_weighted_mean_of_the_nearest_rows():
    rng = np.random.default_rng(1)
    feat, values = rng.normal(size=(500, 6)), rng.normal(size=(500, 9))
    cols = np.array([0, 3, 8], dtype=np.int64)
    for k in (1, 16, 500):
        q = rng.normal(size=6)
        d = ((feat - q) ** 2).sum(1)
        idx = np.argsort(d)[:k]
        w = 1.0 / (d[idx] + 0.1)
        np.testing.assert_allclose(knn_mean(feat, q, values, cols, k, 0.1), w @ values[idx][:, cols] / w.sum(),
                                   rtol=1e-12)


def test_a_skeleton_without_cmu_dofs_goes_without_the_prior_and_says_why():
    skel = load_skeleton(need_mocap("other/vicon_fullbody5_B0035.asf"))
    note = prior_note(skel)
    assert note is not None and "CMU" in note and "\n" not in note
    b = next(i for i in range(1, skel.n_bones) if skel.dof_slice(i).stop > skel.dof_slice(i).start)
    fk = forward_kinematics(skel, skel.rest_pose())
    task = Task((Handle(skel.names[b], tuple(fk.ends[b] + 0.01 * skel.height)),), chain="root", prior=1.0)
    res, built = solve_task(skel, skel.rest_pose(), task)
    assert note in built.notes
    assert not any(isinstance(g, Prior) for g in built.problem.terms)


def test_cli_prior_with_a_limb_chain_and_the_note_elsewhere(tmp_path):
    skel_path = default_skeleton_path()
    env = dict(os.environ, PYTHONPATH=str(SRC))
    cmd = [sys.executable, "-m", "ikpose", "solve", str(skel_path), "--goal", "lhand", "8", "10", "4", "--prior",
           "--json"]
    out = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=600)
    assert out.returncode == 0, out.stderr
    got = json.loads(out.stdout)
    assert got["converged"] and any(g["kind"] == "prior" for g in got["goals"])
    other = need_mocap("other/vicon_fullbody5_B0035.asf")
    out = subprocess.run([sys.executable, "-m", "ikpose", "solve", str(other), "--goal", "root", "0", "1", "0",
                          "--chain", "root", "--prior", "--json"], capture_output=True, text=True, env=env, timeout=600)
    assert out.returncode == 0, out.stderr
    assert any("learned prior is off" in n for n in json.loads(out.stdout)["notes"])
    bad = subprocess.run(cmd[:-2] + ["--prior", "-1"], capture_output=True, text=True, env=env, timeout=600)
    assert bad.returncode == 2 and "Traceback" not in bad.stderr


def test_gui_whole_body_hand_to_the_floor_with_feet_pinned_bends_knees_and_back(st):
    from ikpose.app import commands as C
    from ikpose.app import solving
    from ikpose.app.statefile import state_dict
    from ikpose.posing import RootMotion

    skel = st.skeleton
    C.set_prior(st, True)
    C.set_root_motion(st, RootMotion.BOTH)
    C.toggle_pin(st, "lfoot")
    C.toggle_pin(st, "rfoot")
    feet = forward_kinematics(skel, st.pose).ends[[skel.index("lfoot"), skel.index("rfoot")]].copy()
    px, _ = C.bone_pixels(st)
    x, y = px[skel.index("rhand")]
    floor_y = px[skel.index("rfoot")][1]
    C.begin_drag(st, "rhand", x, y)
    for k in range(1, 13):
        C.move_drag(st, x + 30 * k / 12, y + (floor_y - y) * k / 12)
        for _ in range(5):
            if not solving.advance(st):
                break
    C.end_drag(st)
    for _ in range(60):
        if not solving.advance(st):
            break
    assert st.stats.converged, st.stats
    fk = st.fk()
    lowest_foot = float(feet[:, 1].min())
    assert fk.ends[skel.index("rhand"), 1] < lowest_foot + 0.12 * skel.height  # the hand is down at the floor
    np.testing.assert_allclose(fk.ends[[skel.index("lfoot"), skel.index("rfoot")]], feet, atol=1e-3 * skel.height)
    d = {n: float(np.degrees(v)) for n, v in zip(skel.dof_names(), st.pose.dofs, strict=True)}
    assert d["ltibia.rx"] > 15 and d["rtibia.rx"] > 15  # both knees bend (forward: never past straight)
    # the back bends: the spine (lowerback's start to thorax's end) leans over by more than 30 degrees,
    # toward the front (the bundled character faces +z)
    spine = fk.ends[skel.index("thorax")] - fk.starts[skel.index("lowerback")]
    assert np.degrees(np.arccos(spine[1] / np.linalg.norm(spine))) > 30 and spine[2] > 0
    assert d["lowerback.rx"] > 5 and d["upperback.rx"] > 5  # in the back itself, not the hips alone
    lo, hi = skel.limits[:, 0], skel.limits[:, 1]
    assert np.all((st.pose.dofs >= lo - 1e-9) & (st.pose.dofs <= hi + 1e-9))
    assert state_dict(st)["posing"]["prior"] is True


def test_task_files_keep_the_prior(tmp_path):
    from ikpose.posing.taskfile import load_task, save_task

    task = Task((Handle("lhand", (1.0, 2.0, 3.0)),), chain="root", prior=2.5)
    save_task(tmp_path / "t.json", task, "x.asf")
    assert load_task(tmp_path / "t.json").prior == 2.5
    save_task(tmp_path / "u.json", Task((Handle("lhand", (1.0, 2.0, 3.0)),)), "x.asf")
    assert "prior" not in json.loads(Path(tmp_path / "u.json").read_text())
    assert load_task(tmp_path / "u.json").prior == 0.0


@pytest.mark.parametrize("mode", ["converge", "incremental"])
def test_gui_whole_body_drag_never_pops_to_the_knn_start(st, mode):
    from ikpose.app import commands as C
    from ikpose.app import solving

    skel = st.skeleton
    C.set_prior(st, True)
    C.set_mode(st, mode)
    before = forward_kinematics(skel, st.pose).ends.copy()
    px, _ = C.bone_pixels(st)
    x, y = px[skel.index("rhand")]
    C.begin_drag(st, "rhand", x, y)
    C.move_drag(st, x + 2, y + 2)  # a two-pixel nudge: the body barely moves
    solving.advance(st)
    moved = np.linalg.norm(forward_kinematics(skel, st.pose).ends - before, axis=1).max()
    C.end_drag(st)
    assert moved < 0.05 * skel.height, moved
