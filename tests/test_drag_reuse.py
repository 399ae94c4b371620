"""A drag builds its task's problem once: later frames reuse the compiled problem with new
goal data (``posing.build.compiled_problem``), and the poses are those of a fresh build."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ikpose.core.fk import forward_kinematics
from ikpose.formats.loading import load_skeleton
from ikpose.formats.resources import default_skeleton_path
from ikpose.posing import Handle, Task, pin_handle, solve_task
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
