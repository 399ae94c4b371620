"""A drag builds its task's problem once: later frames reuse the compiled problem with new
goal data (``posing.build.compiled_problem``), and the poses are those of a fresh build."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from ikpose.core.fk import forward_kinematics
from ikpose.errors import IKInputError
from ikpose.formats.loading import load_skeleton
from ikpose.formats.resources import default_skeleton_path
from ikpose.posing import Handle, Task, drag_solve, pin_handle, solve_task
from ikpose.posing import build as posing_build


def _frames(skel, rest, n: int):
    hand = forward_kinematics(skel, rest).ends[skel.index("lhand")]
    pins = (pin_handle(skel, rest, "lfoot"), pin_handle(skel, rest, "rfoot"))
    for k in range(n):
        t = hand + np.array([0.04, 0.03, 0.02]) * k * skel.height
        yield Task((Handle("lhand", tuple(t), pole=tuple(hand + [0.0, 0.0, -0.3 * skel.height])),) + pins)


def test_a_drag_compiles_once_and_gives_the_poses_of_fresh_builds():
    skel = load_skeleton(default_skeleton_path())
    rest = skel.rest_pose()
    posing_build._PROBLEMS.clear()
    reused, blobs = [], []
    for task in _frames(skel, rest, 5):
        res, built = solve_task(skel, rest, task, "dls", reference=rest)
        reused.append(res.pose)
        blobs.append(built.problem.model.ib)
    assert all(b is blobs[0] for b in blobs[1:])  # one compilation for the whole drag
    for task, pose in zip(_frames(skel, rest, 5), reused, strict=True):
        posing_build._PROBLEMS.clear()  # a fresh build every frame
        res, built = solve_task(skel, rest, task, "dls", reference=rest)
        np.testing.assert_array_equal(res.pose.dofs, pose.dofs)
        np.testing.assert_array_equal(res.pose.root_translation, pose.root_translation)


def test_another_structure_compiles_its_own_problem():
    skel = load_skeleton(default_skeleton_path())
    rest = skel.rest_pose()
    task = next(_frames(skel, rest, 1))
    _, a = solve_task(skel, rest, task, "dls")
    heavier = Task((replace(task.handles[0], weight=3.0),) + task.handles[1:])
    _, b = solve_task(skel, rest, heavier, "dls")
    fewer = Task(task.handles[:2])
    _, c = solve_task(skel, rest, fewer, "dls")
    assert b.problem.model.ib is not a.problem.model.ib
    assert c.problem.model.ib is not a.problem.model.ib
    assert len(c.problem.terms) != len(a.problem.terms)


def _drag_tasks(skel, rest, n: int, chain="root"):
    """A hand dragged round a circle with both feet pinned (no pole given: the automatic ones)."""
    hand = forward_kinematics(skel, rest).ends[skel.index("lhand")]
    pins = (pin_handle(skel, rest, "lfoot"), pin_handle(skel, rest, "rfoot"))
    r = 0.3 * skel.height
    for k in range(n):
        a = 2 * np.pi * k / n
        t = hand + r * np.array([np.cos(a) - 1.0, np.sin(a), 0.4 * np.sin(a)])
        yield Task((Handle("lhand", tuple(t)),) + pins, chain=chain)


def _same_built(a, b):
    assert a.seeded == b.seeded and a.poles.keys() == b.poles.keys() and a.notes == b.notes
    np.testing.assert_array_equal(a.start.dofs, b.start.dofs)
    np.testing.assert_array_equal(a.problem.model.t_f, b.problem.model.t_f)
    np.testing.assert_array_equal(a.problem.model.ib, b.problem.model.ib)
    np.testing.assert_array_equal(a.problem.model.fb, b.problem.model.fb)
    np.testing.assert_array_equal(a.problem.targets, b.problem.targets)
    assert [g.target_point() for g in a.problem.terms] == [g.target_point() for g in b.problem.terms]


def test_a_drag_plan_gives_the_builds_and_poses_of_fresh_builds():
    skel = load_skeleton(default_skeleton_path())
    rest = skel.rest_pose()
    for chain in ("root", "limb"):
        posing_build.drag_plan.clear()
        planned, previous = [], None
        for task in _drag_tasks(skel, rest, 24, chain):
            res, built = drag_solve(skel, rest, previous, task, "dls")
            planned.append((res, built))
            previous = res.pose
        assert posing_build.drag_plan._PLANS, "the drag made a plan"
        previous = None
        for task, (res, built) in zip(_drag_tasks(skel, rest, 24, chain), planned, strict=True):
            posing_build.drag_plan.clear()  # a fresh build every frame
            posing_build._PROBLEMS.clear()
            fresh, fresh_built = drag_solve(skel, rest, previous, task, "dls")
            _same_built(built, fresh_built)
            np.testing.assert_array_equal(res.pose.dofs, fresh.pose.dofs)
            np.testing.assert_array_equal(res.pose.root_translation, fresh.pose.root_translation)
            previous = fresh.pose


def test_a_drag_plan_checks_the_moved_target_and_is_not_used_for_the_hips_or_a_twist():
    skel = load_skeleton(default_skeleton_path())
    rest = skel.rest_pose()
    task = next(_drag_tasks(skel, rest, 4))
    posing_build.drag_plan.clear()
    solve_task(skel, rest, task, "dls")
    far = Task((replace(task.handles[0], target=(2e6 * skel.height, 0.0, 0.0)),) + task.handles[1:],
               chain=task.chain)
    with pytest.raises(IKInputError, match="handle lhand: target"):
        solve_task(skel, rest, far, "dls")
    hips = Task(task.handles + (Handle(skel.names[0], tuple(rest.root_translation)),), chain=task.chain)
    twisted = Task((replace(task.handles[0], twist=30.0),) + task.handles[1:], chain=task.chain)
    for t in (hips, twisted):
        assert posing_build.drag_plan.plan_key(skel, rest, t, "dls", True, None, None, True) is None
    assert posing_build.drag_plan.plan_key(skel, rest, task, "dls", True, None, None, True) is not None


def test_a_plan_moved_to_another_start_pose_is_a_fresh_build_from_it(monkeypatch):
    """A drag's re-solve from its last frame's pose moves the plan there (the automatic poles
    placed from that pose): the build is the fresh one from that pose, poles included."""
    skel = load_skeleton(default_skeleton_path())
    rest = skel.rest_pose()
    tasks = list(_drag_tasks(skel, rest, 12, "limb"))
    posing_build.drag_plan.clear()
    posing_build.build_task(skel, rest, tasks[0], "dls", reference=rest, nearest=False)
    moves = []
    plain = posing_build.drag_plan.Plan.moved

    def spy(self, *a):
        out = plain(self, *a)
        moves.append(out is not None)
        return out

    monkeypatch.setattr(posing_build.drag_plan.Plan, "moved", spy)
    previous = rest
    for task in tasks[1:]:
        res, _ = solve_task(skel, previous, task, "dls", reference=rest, nearest=False)
        start = res.pose  # a new start pose each frame: no plan of its own
        built = posing_build.build_task(skel, start, task, "dls", reference=rest, nearest=False)
        fresh = posing_build._build_task(skel, start, task, "dls", aids=True, reference=rest, base=None,
                                         nearest=False)
        _same_built(built, fresh)
        assert built.pole_points.keys() == fresh.pole_points.keys()
        for k, p in fresh.poles.items():
            np.testing.assert_array_equal(built.poles[k], p)
        np.testing.assert_array_equal(built.start.root_translation, fresh.start.root_translation)
        previous = start
    assert moves and all(moves), "every new start pose moved the plan"
    # without a posture reference the posture pulls toward the start pose itself: no move
    key = posing_build.drag_plan.plan_key(skel, previous, tasks[1], "dls", True, None, None, False)
    assert posing_build.drag_plan.movable(key, skel) is None
