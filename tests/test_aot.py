"""The kernels compiled ahead of time (``python -m ikpose.solvers.aot``) give the JIT's
numbers bit for bit, and a stale or missing build is never used."""

from __future__ import annotations

import numpy as np
import pytest

import ikpose
from conftest import MOCAP
from ikpose.core import aot_loader
from ikpose.core.fk_kernels import fk_one
from ikpose.formats.resources import default_skeleton_path
from ikpose.solvers.kernels import run as jit
from ikpose.solvers.methods import method_solver, methods


def _aot():
    mod = aot_loader.module()
    if mod is None:
        pytest.skip("the ahead-of-time kernels are not built (python -m ikpose.solvers.aot), are stale, "
                    "or are off (IKPOSE_AOT=0)")
    return mod


def _skeletons():
    paths = [default_skeleton_path()]
    paths += [p for p in (MOCAP / "cmu" / "16.asf", MOCAP / "other" / "blade_trial1.asf") if p.is_file()]
    return [ikpose.load_skeleton(p) for p in paths]


def _copies(args):
    return [a.copy() if isinstance(a, np.ndarray) else a for a in args]


def test_one_pose_fk_is_the_jit_bit_for_bit():
    mod = _aot()
    rng = np.random.default_rng(5)
    for skel in _skeletons():
        ints, floats = skel.packed
        for _ in range(20):
            d, r = rng.normal(scale=1.5, size=skel.n_dofs), rng.normal(scale=10.0, size=3)
            a = np.empty((5 * skel.n_bones + 2 * (skel.n_dofs + 3), 3))
            b = np.full_like(a, np.nan)
            fk_one(ints, floats, d, r, a)
            mod.fk_one(ints, floats, d, r, b)
            assert np.array_equal(a, b)


def test_every_method_solves_as_the_jit_bit_for_bit(monkeypatch):
    mod = _aot()
    calls = []
    plain = jit.run

    def capture(*args):
        calls.append(_copies(args))
        return plain(*args)

    import ikpose.solvers.aot as aot_entries

    monkeypatch.setitem(aot_entries._ENTRIES, "run", capture)
    rng = np.random.default_rng(11)
    for skel in _skeletons():
        fk = ikpose.forward_kinematics(skel, skel.rest_pose())
        hand = next(b for b in ("lhand", "LeftHand", skel.names[-1]) if b in skel.names)
        for m in methods():
            if m.limbs_only:
                continue
            for _ in range(4):
                target = fk.ends[skel.index(hand)] + rng.normal(size=3) * 0.2 * skel.height
                problem = ikpose.IKProblem.build(skel, [ikpose.Goal(hand, tuple(target))],
                                                 ikpose.IKSettings(root_rotation=True))
                method_solver(m.key).solve(problem, skel.rest_pose())
    assert len(calls) >= 10
    for args in calls:
        a, b = _copies(args), _copies(args)
        assert plain(*a) == mod.run(*b)
        for x, y in zip(a, b, strict=True):
            if isinstance(x, np.ndarray):
                assert np.array_equal(x, y, equal_nan=True)


def test_the_evaluation_entries_are_the_jit_bit_for_bit():
    mod = _aot()
    skel = _skeletons()[-1]
    fk = ikpose.forward_kinematics(skel, skel.rest_pose())
    goals = [ikpose.Goal(skel.names[-1], tuple(fk.ends[-1] + 1.0)), ikpose.Posture()]
    model = ikpose.IKProblem.build(skel, goals, ikpose.IKSettings(root_rotation=True)).model
    q = np.concatenate([np.random.default_rng(2).normal(size=skel.n_dofs) * 0.3, np.zeros(3)])
    m = int(model.t_row[-1])
    outs = []
    for f in (jit.evaluate_entry, mod.evaluate_entry):
        r, J, errs, E = np.zeros(m), np.zeros((m, len(model.unknowns))), np.zeros(model.n_terms), \
            np.zeros((skel.n_bones, 3))
        obj = f(model.ib, model.fb, model.t_f, model.p_ref, q, r, J, errs, E)
        Jn = np.zeros_like(J)
        (jit.numeric_entry if f is jit.evaluate_entry else mod.numeric_entry)(
            model.ib, model.fb, model.t_f, model.p_ref, q, r, Jn, 1e-6)
        outs.append((obj, r, J, errs, E, Jn))
    for x, y in zip(*outs, strict=True):
        assert np.array_equal(x, y)


def test_a_stale_or_switched_off_build_is_not_loaded(monkeypatch):
    monkeypatch.setattr(aot_loader, "_LOADED", [])
    monkeypatch.setattr(aot_loader, "stamp", lambda: "another build")
    assert aot_loader.module() is None
    monkeypatch.setattr(aot_loader, "_LOADED", [])
    monkeypatch.setenv("IKPOSE_AOT", "0")
    assert aot_loader.entry("run") is None
