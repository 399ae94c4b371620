"""The posing-task suite on every skeleton: with the app's default method (DLS)
and the posing aids, each task is reached and looks natural by every measure
(:meth:`ikpose.jobs.posing_tasks.Measures.natural`); ``scripts/posing_tasks.py`` prints the
full table for every method."""

from __future__ import annotations

from pathlib import Path

import pytest

from conftest import MOCAP, need_mocap
from ikpose.core.limbs import limbs
from ikpose.formats.loading import load_skeleton
from ikpose.jobs.posing_tasks import TASKS, measure, task_for

pytestmark = pytest.mark.slow  # a sweep of every shared skeleton

ROOT = Path(__file__).resolve().parents[1]
FILES = [ROOT / "assets" / "asf" / "ikpose_humanoid.asf"] + (
    sorted(MOCAP.rglob("*.asf")) + sorted(MOCAP.rglob("*.bvh")) if MOCAP.is_dir() else [])


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.name)
def test_every_posing_task_is_reached_naturally_with_the_aids(path):
    if not path.exists():
        need_mocap(str(path.relative_to(MOCAP)))
    skel = load_skeleton(path)
    kinds = {m.kind for m in limbs(skel)}
    done = 0
    for task in TASKS:
        m = measure(skel, task, "dls")
        if m is None:  # only where the skeleton lacks the limbs the task needs
            needs = {"hand-up": {"arm", "other"}, "touch-head": {"arm", "other"}}.get(task, {"leg"})
            assert not needs <= kinds or task == "crouch", (task, kinds)
            continue
        done += 1
        assert m.natural() == [], (task, m)
        if task == "crouch":
            assert m.root_turn == 0.0 and m.pin_slip <= 1e-4 and m.pin_tilt <= 0.1
        else:
            assert m.trunk_turn == 0.0 and m.head_move == 0.0
    if {"leg", "arm"} <= kinds:
        assert done == 4
    assert done == sum(task_for(skel, t) is not None for t in TASKS)
