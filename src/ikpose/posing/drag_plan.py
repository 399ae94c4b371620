"""A drag's build, made once: the frames of a drag pose the same task from the same pose and
only the handles' targets move, so everything else :func:`ikpose.posing.build.build_task`
works out (settings, auto poles, stiffness, the posture, the goals' packing) is the same
every frame.

:func:`plan_key` says what a build depends on besides the targets (None: a task whose build
does depend on them: the hips placed by a handle, a twisted pole, the whole-body prior's
nearest poses). :func:`keep` stores a fresh build under that key and :func:`find` gives it
back; :meth:`Plan.problem_for` is its problem with a task's targets swapped in
(``IKProblem.with_targets``), and :attr:`Plan.seeds` keeps the seeded start per set of unmet
goals. A plan also moves to another start pose (:meth:`Plan.moved`: a drag's re-solve from
its last frame): the automatic poles placed again from that pose, the rest as it was (the
posture's reference is the drag's start, not the pose). ``tests/test_drag_reuse.py`` checks
that the frames and the moved builds are those of fresh builds.
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass, field, fields, replace
from typing import Any

import numpy as np

from ikpose.core.skeleton import Pose, Skeleton
from ikpose.posing.poles import auto_pole
from ikpose.solvers.goals import Pole, Position
from ikpose.solvers.problem import check_point

#: plans kept (the latest drags' tasks)
KEPT = 4
_PLANS: OrderedDict = OrderedDict()
#: the latest plan's key per key without the start pose (the plan a re-solve can move)
_MOVABLE: dict = {}


def value_key(v):
    """A hashable key of a goal's or a handle's field value (arrays and poses by their bytes)."""
    if v is None or isinstance(v, (str, int, float, bool)):
        return v
    if isinstance(v, Pose):
        return ("pose", np.asarray(v.dofs, float).tobytes(), np.asarray(v.root_translation, float).tobytes())
    if isinstance(v, dict):
        return tuple(sorted((str(k), value_key(x)) for k, x in v.items()))
    try:
        a = np.asarray(v, dtype=float)
        return ("array", a.shape, a.tobytes())
    except (TypeError, ValueError):
        return repr(v)


def plan_key(skel: Skeleton, pose: Pose, task, method_key: str, aids: bool, reference: Pose | None, base,
             nearest: bool) -> tuple | None:
    """What a build depends on besides the handles' targets, or None when it depends on them."""
    root = skel.names[0]
    if any(h.twist or (h.bone == root and h.target is not None) for h in task.handles):
        return None  # a twisted pole turns about the target; a hips handle moves the start pose
    if task.prior > 0 and nearest:
        return None  # the whole-body prior may start from the poses nearest the targets
    try:
        handles = tuple(tuple((f.name, value_key(getattr(h, f.name))) for f in fields(h) if f.name != "target")
                        + (("target", h.target is None),) for h in task.handles)
        key = (id(skel), value_key(pose), value_key(reference), method_key, aids, base, nearest, handles,
               task.root, value_key(task.chain), value_key(task.stiffness), value_key(task.preferred),
               task.posture, task.prior)
        hash(key)
    except TypeError:  # an unhashable setting: build every time
        return None
    return key


@dataclass(eq=False)
class Plan:
    """The first frame's ``built`` (a :class:`~ikpose.posing.build.Built`), its start state
    ``q``, where each target point of its problem comes from (``points``: a handle's index,
    else a fixed point) and the seeded starts found so far (``seeds``: unmet terms -> (start
    or None, seeded bones))."""

    skel: Skeleton
    built: Any  # a posing.build.Built
    q: np.ndarray
    points: tuple
    pole_bends: dict
    seeds: dict = field(default_factory=dict)
    #: the build's automatic poles: (handle index, bone, lower bone of its bend, whether it
    #: gave a pole) per ``auto_pole`` call, in the build's order
    autos: tuple = ()

    def __post_init__(self):
        terms = [t for t, g in enumerate(self.built.problem.terms) if g.target_point() is not None]
        #: (term row, handle index) of the targets a drag moves
        self.moving = tuple((t, p) for t, p in zip(terms, self.points, strict=True) if isinstance(p, int))

    def problem_for(self, task):
        """The plan's problem with ``task``'s targets (the same compilation): only the terms
        whose target moved are made anew (each target checked as a fresh build does)."""
        problem = self.built.problem
        terms, t_f = list(problem.terms), None
        for t, p in self.moving:
            h = task.handles[p]
            if h.target == problem.terms[t].target:
                continue
            check_point(h.target, self.skel.height, f"handle {h.bone}: target")
            t_f = problem.model.t_f.copy() if t_f is None else t_f
            terms[t] = terms[t].with_target_point(h.target)
            t_f[t, 0:3] = terms[t].target_point()
        if t_f is None:
            return problem
        swap = getattr(problem, "_with_terms", None)
        if swap is None:  # another IKProblem: its public swap of every target point
            return problem.with_targets([task.handles[p].target if isinstance(p, int) else p for p in self.points])
        return swap(tuple(terms), t_f)


    def moved(self, pose: Pose, task, state) -> Plan | None:
        """This plan from the start ``pose`` (its key's other parts the same): each automatic
        pole placed from ``pose`` as a fresh build places it, the seeds to be found again;
        ``state(problem, pose)`` gives the start state. None when ``pose`` changes which
        handles get a pole (a fresh build then)."""
        built, skel = self.built, self.skel
        problem = built.problem
        terms, t_f = list(problem.terms), problem.model.t_f.copy()
        rows = {g.bone: t for t, g in enumerate(terms) if isinstance(g, Pole)}
        points = list(self.points)
        spots = [t for t, g in enumerate(terms) if g.target_point() is not None]
        poles, pole_points, pole_bends = dict(built.poles), dict(built.pole_points), dict(self.pole_bends)
        for i, b, lower, had in self.autos:
            p = auto_pole(skel, pose, b, built.preferred)
            if (p is not None) != had:
                return None
            if p is None:
                continue
            name = skel.names[lower]
            t = rows.get(name)
            if t is None:
                continue  # placed, but the method takes no poles (CCD, FABRIK): the problem has none
            p = np.asarray(p, dtype=float)  # (twisted_pole without a twist: plan_key)
            terms[t] = terms[t].with_target_point(p)
            t_f[t, 0:3] = terms[t].target_point()
            points[spots.index(t)] = p
            poles[task.handles[i].bone] = p
            pole_points[name] = p
            pole_bends[lower] = p
        swap = getattr(problem, "_with_terms", None)
        if swap is None:
            return None
        moved = replace(built, problem=swap(tuple(terms), t_f), poles=poles, pole_points=pole_points, start=pose,
                        seeded=(), placed=pose)
        return Plan(skel, moved, state(moved.problem, pose), tuple(points), pole_bends, autos=self.autos)


def movable(key: tuple | None, skel: Skeleton) -> Plan | None:
    """The latest plan whose key is ``key`` but for the start pose (None: none kept, or the
    posture pulls toward the start pose itself: no reference given)."""
    if key is None or key[2] is None:
        return None
    return find(_MOVABLE.get(key[:1] + key[2:]), skel)


def keep(key: tuple, skel: Skeleton, built, task, q: np.ndarray, autos: tuple = ()) -> None:
    """Store ``built`` (made fresh from ``task``; ``autos``: its ``auto_pole`` calls, see
    :attr:`Plan.autos`) as the plan of ``key``."""
    by_bone = {h.bone: i for i, h in enumerate(task.handles) if h.target is not None}
    points = []
    for g in built.problem.terms:
        p = g.target_point()
        if p is None:
            continue
        name = skel.names[g.bone] if isinstance(g.bone, int) else g.bone
        i = by_bone.get(name) if isinstance(g, Position) else None
        if i is not None and np.array_equal(np.asarray(p, float), np.asarray(task.handles[i].target, float)):
            points.append(i)
        else:
            points.append(np.array(p, dtype=float))
    poles = {skel.index(lower): p for lower, p in built.pole_points.items()}
    _PLANS[key] = Plan(skel, built, q, tuple(points), poles, autos=tuple(autos))
    _PLANS.move_to_end(key)
    _MOVABLE[key[:1] + key[2:]] = key
    while len(_PLANS) > KEPT:
        gone, _ = _PLANS.popitem(last=False)
        if _MOVABLE.get(gone[:1] + gone[2:]) == gone:
            del _MOVABLE[gone[:1] + gone[2:]]


def find(key: tuple | None, skel: Skeleton) -> Plan | None:
    """The plan of ``key`` for this very skeleton, or None."""
    if key is None:
        return None
    plan = _PLANS.get(key)
    if plan is None or plan.skel is not skel:
        return None
    _PLANS.move_to_end(key)
    return plan


def clear() -> None:
    """Forget every plan (tests: fresh builds)."""
    _PLANS.clear()
    _MOVABLE.clear()
