"""A :class:`~ikpose.posing.handles.Task` turned into a solve: goal terms, settings and the
start pose, with the posing aids or without them.

The **posing aids** (on by default; the bare methods are what is left
with ``aids=False``):

- *preferred angles*: a straight or backward-bent knee or elbow that has to fold starts at
  its preferred bend (:func:`ikpose.posing.preferred.seed_bends`), and a knee or elbow with
  a one-sided range never bends past straight (:func:`no_hyperextension`);
- *poles*: every leg and arm handle gets a pole where the limb bends now
  (:func:`ikpose.posing.poles.auto_pole`) unless it has one;
- *posture*: a pull of every moving dof toward the start pose (the pose when a drag
  started), weighted by the per-bone stiffness, so what need not move stays put and a drag
  loop returns the pose to where it began.

The **learned prior** (``Task.prior > 0``; :mod:`ikpose.posing.prior`) is a control, with or
without the aids: a :class:`~ikpose.solvers.goals.Prior` term, and with ``chain="root"`` the
whole-body mode (every body dof moves; the solve may start from a k-nearest-neighbour
regression over real poses, ``nearest``; the prior decides the bends and holds what need not move, so no
automatic poles, and the posture pull holds only the hips' turn). A skeleton
without CMU's bone names and dofs does without it, and the notes say why.

A pole the user placed is a control, not an aid: it is used with or without the aids. A
method that cannot solve a kind of term (CCD and FABRIK: poles and posture) does without
it, and :attr:`Built.notes` says so.
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass, field, fields, replace

import numpy as np

from ikpose.core.fk import forward_kinematics
from ikpose.core.limbs import chain_bones
from ikpose.core.skeleton import Pose, Skeleton
from ikpose.errors import IKInputError, IkposeError, check_argument
from ikpose.posing import drag_plan
from ikpose.posing.handles import Handle, Task
from ikpose.posing.poles import auto_pole, swivel_to, twisted_pole
from ikpose.posing.preferred import bend_for, bend_to, bends, knee_side, preferred_side, seed_bends
from ikpose.posing.prior import knn_start, prior_note
from ikpose.posing.stiffness import stiffness_per_dof
from ikpose.solvers.goals import Aim, Orientation, Pole, Position, Posture, Prior
from ikpose.solvers.goals.base import as_point
from ikpose.solvers.methods import get_method, method_solver
from ikpose.solvers.prior_model import default_prior_model
from ikpose.solvers.problem import IKProblem, IKSettings, check_point


@dataclass(frozen=True, eq=False)
class Built:
    """A task ready to solve: ``problem``, the ``start`` pose (seeded), the ``poles``
    ``{handle bone: point (3,)}`` in use (after twist), which bends were ``seeded`` (lower
    bone names) and ``notes`` (what the method could not use)."""

    problem: IKProblem
    start: Pose
    poles: dict
    seeded: tuple
    notes: tuple
    aids: bool
    pole_points: dict = field(default_factory=dict)  # {lower bone name: pole point} of the pole terms
    preferred: Pose | None = None  # the task's preferred pose (None: the default)
    placed: Pose | None = None  # the pose given with the hips placed, before any seeding


def preferred_pose(skel: Skeleton, task: Task) -> Pose | None:
    """The task's preferred pose: the default one with its ``preferred`` dofs on top (None:
    the default, nothing set)."""
    if not task.preferred:
        return None
    from ikpose.posing.preferred import default_preferred_pose

    pose = default_preferred_pose(skel)
    for name, value in task.preferred.items():
        d = skel.dof_index(name)
        if d is None:
            raise IKInputError(f"preferred angle: {name!r} is not a dof of the skeleton (bone.rx ...)")
        pose.dofs[d] = float(value)
    return pose


def check_task(skel: Skeleton, task: Task) -> None:
    """IKInputError naming the handle if a bone is not in ``skel`` or a point (target, pole,
    aim) is not finite or absurdly far from the skeleton (a typing error in a file), or a
    stiffness or a preferred angle names a bone or a dof the skeleton has not."""
    for h in task.handles:
        _bone(skel, h.bone)
        for what, p in (("target", h.target), ("pole", h.pole), ("aim point", h.aim)):
            if p is not None:
                check_point(p, skel.height, f"handle {h.bone}: {what}")
    if task.stiffness:
        stiffness_per_dof(skel, task.stiffness)
    preferred_pose(skel, task)


def _bone(skel: Skeleton, name: str) -> int:
    try:
        return skel.index(name)
    except IkposeError as exc:
        raise IKInputError(f"handle {name}: {exc}") from None


def no_hyperextension(skel: Skeleton) -> tuple:
    """IKSettings ``bounds`` that keep every one-sided knee and elbow dof on its bending
    side (straight at most: never into the few degrees of hyperextension a file allows)."""
    out = []
    for bd in bends(skel):
        if bd.one_sided:
            for d, v in zip(bd.dofs, bd.preferred, strict=False):
                if v > 0:
                    out.append((int(d), 0.0, float(skel.limits[d, 1])))
                elif v < 0:
                    out.append((int(d), float(skel.limits[d, 0]), 0.0))
    return tuple(out)


def task_settings(task: Task, method_key: str, base: IKSettings | None = None, skel: Skeleton | None = None,
                  *, aids: bool = False) -> IKSettings:
    """The solve settings of a task: ``base`` with the task's default chain and root motion
    and the method's own overrides; with the ``aids``, knees and elbows that do not
    hyperextend (:func:`no_hyperextension`)."""
    base = base or IKSettings()
    s = replace(base, chain_length=task.chain, root_translation=task.root.translation,
                root_rotation=task.root.rotation)
    if aids and skel is not None:
        s = replace(s, bounds=tuple(base.bounds) + no_hyperextension(skel))
    return get_method(method_key).settings(s)


def _prior_term(skel: Skeleton, task: Task, supports, method_key: str, notes: list) -> Prior | None:
    """The task's learned-prior term, or None (off, or not for this skeleton or method: a note says why)."""
    if task.prior <= 0:
        return None
    why = prior_note(skel)
    if why is not None:
        notes.append(why)
        return None
    if Prior not in supports:
        notes.append(f"{method_key} cannot use the learned prior: use dls, sdls or a jacobian method")
        return None
    return Prior(float(task.prior), model=default_prior_model(), whole_body=task.chain == "root")


def build_task(skel: Skeleton, pose: Pose, task: Task, method_key: str = "dls", *, aids: bool = True,
               reference: Pose | None = None, base: IKSettings | None = None, nearest: bool = True) -> Built:
    """Goal terms, settings and start pose of ``task`` from ``pose`` for method
    ``method_key``; ``reference`` the pose the posture pulls toward (default ``pose``);
    ``nearest``: a whole-body prior solve may start from the real poses nearest the handles
    (:func:`~ikpose.posing.prior.knn_start`; a drag never does).

    A drag's frames (the same task from the same pose, only the handles' targets moved) reuse
    the first frame's build (:mod:`ikpose.posing.drag_plan`): the same problem with the new
    targets swapped in and the seeding redone, identical to a fresh build."""
    call = "solve_task(skeleton, pose, task)"
    check_argument(skel, Skeleton, call, "skeleton", "a Skeleton")
    check_argument(pose, Pose, call, "pose", "a Pose (skeleton.rest_pose())")
    check_argument(task, Task, call, "task", "a Task (ikpose.Task(handles=...))")
    check_argument(method_key, str, call, "method_key", "a method key such as 'dls' (ikpose.method_keys())")
    if not task.handles:
        raise IKInputError("a task needs at least one handle")
    key = drag_plan.plan_key(skel, pose, task, method_key, aids, reference, base, nearest)
    plan = drag_plan.find(key, skel)
    if plan is None:  # another start pose (a drag's re-solve from its last frame): move the plan there
        other = drag_plan.movable(key, skel)
        plan = None if other is None else other.moved(pose, task, _start_state)
    if plan is not None:
        problem = plan.problem_for(task)  # (the moved targets checked; the rest is what the plan checked)
        start, seeded = None, ()
        if plan.built.aids:  # (no plan has the kNN start: plan_key)
            unmet = _unmet(problem, plan.q)
            if unmet not in plan.seeds:
                plan.seeds[unmet] = _fold(skel, pose, problem, plan.built.preferred, plan.pole_bends, unmet)
            start, seeded = plan.seeds[unmet]
        return replace(plan.built, problem=problem, start=pose if start is None else start.copy(), seeded=seeded,
                       placed=pose)
    autos: list = []
    built = _build_task(skel, pose, task, method_key, aids=aids, reference=reference, base=base, nearest=nearest,
                        autos=autos)
    if key is not None:
        drag_plan.keep(key, skel, built, task, _start_state(built.problem, pose), tuple(autos))
    return built


def _build_task(skel: Skeleton, pose: Pose, task: Task, method_key: str, *, aids: bool, reference: Pose | None,
                base: IKSettings | None, nearest: bool, autos: list | None = None) -> Built:
    """:func:`build_task` from scratch (the arguments checked); ``autos`` gets each
    automatic pole's ``(handle index, bone, lower bone, whether it gave a pole)``."""
    check_task(skel, task)
    supports = method_solver(method_key).supports
    settings = task_settings(task, method_key, base, skel, aids=aids)
    preferred = preferred_pose(skel, task)
    goals, poles, notes = [], {}, []
    prior = _prior_term(skel, task, supports, method_key, notes)
    whole_body = prior is not None and prior.whole_body
    aids_poles = aids and not whole_body  # (whole body: the prior decides where knees and elbows point)
    pole_bends = {}
    hips = next((h for h in task.handles if h.target is not None and _bone(skel, h.bone) == 0), None)
    if hips is not None:
        # the hips are placed, not solved for (Maya's and Blender's hips control): the root
        # goes where it is dragged and the other handles solve from there
        pose = pose.copy()
        pose.root_translation[:] = hips.target
        settings = replace(settings, root_translation=False)
    for i, h in enumerate(task.handles):
        b = _bone(skel, h.bone)
        chain = h.chain if h.chain is not None else task.chain
        if h is hips:
            if h.orientation is not None:
                goals.append(Orientation(h.bone, h.orientation, h.effective_weight, h.pinned, chain=chain))
                settings = replace(settings, root_rotation=True)
            continue
        if h.target is not None:
            goals.append(Position(h.bone, h.target, h.effective_weight, h.pinned, chain))
        if h.orientation is not None:
            goals.append(Orientation(h.bone, h.orientation, h.effective_weight, h.pinned, chain=chain))
        if h.aim is not None:
            if Aim not in supports:
                raise IKInputError(f"{method_key} cannot solve aim goals (handle {h.bone}); use dls, sdls or a "
                                   "jacobian method")
            goals.append(Aim(h.bone, h.aim, weight=h.effective_weight, chain=chain))
        bend = bend_for(skel, b)
        moving = set(int(x) for x in chain_bones(skel, b, chain))
        if bend is None or not {bend.upper, bend.lower} <= moving or bend.lower in pole_bends:
            continue  # (two handles on one limb, a foot and its toes: the first one's pole steers it)
        point = h.pole
        if point is None and aids_poles:
            point = auto_pole(skel, pose, b, preferred)
            if autos is not None:
                autos.append((i, b, bend.lower, point is not None))
        if point is None:
            continue
        if Pole not in supports:
            notes.append(f"{method_key} cannot use poles: the pole of {h.bone} is not used")
            continue
        point = twisted_pole(skel, pose, bend, point, h.twist, h.target)
        poles[h.bone] = point
        pole_bends[bend.lower] = point
        goals.append(Pole(skel.names[bend.lower], as_point(point, f"pole of {h.bone}"), skel.names[bend.upper]))
    if not goals:  # only the hips placed: the root holds where it was put (met from the start)
        goals.append(Position(skel.names[0], as_point(pose.root_translation, "the root"), 1.0, True))
        settings = replace(settings, root_translation=True)
    if whole_body and not settings.root_rotation:
        pass  # (the posture would hold the hips' turn only, and they do not turn: nothing to hold)
    elif aids and task.posture > 0:
        if Posture in supports:
            ref = reference if reference is not None else pose
            stiff = stiffness_per_dof(skel, task.stiffness)
            if whole_body:  # the prior's rows span the body's dofs: the posture holds the hips' turn only
                stiff = np.where(skel.layout.bone == 0, stiff, 0.0)
            goals.append(Posture(reference=ref, stiffness=stiff, weight=float(task.posture)))
        else:
            notes.append(f"{method_key} cannot use a posture pull: bones outside the handles' needs may drift")
    if prior is not None:
        goals.append(prior)
    problem = compiled_problem(skel, goals, settings)
    start, seeded = pose, ()
    near = None
    if whole_body and nearest:
        near = knn_start(skel, pose, {_bone(skel, h.bone): h.target for h in task.handles
                                      if h.target is not None})
    if near is not None:
        start, seeded = near, ("nearest real poses (kNN)",)
    elif aids:
        start, seeded = _seed(skel, pose, problem, preferred, pole_bends)
    return Built(problem, start, poles, seeded, tuple(dict.fromkeys(notes)), aids,
                 {skel.names[lower]: p for lower, p in pole_bends.items()}, preferred, pose)


#: goal fields that are data a compiled problem swaps (``IKProblem.with_goals``), not structure
_DATA_FIELDS = frozenset(("target", "rotation", "point", "axis"))
#: the compiled problems of the latest task structures: a drag builds its problem once and
#: every frame swaps only the goals' data
_PROBLEMS: OrderedDict = OrderedDict()
_PROBLEMS_KEPT = 8


def _goal_key(g) -> tuple:
    return (type(g).__name__,) + tuple((f.name, drag_plan.value_key(getattr(g, f.name))) for f in fields(g)
                                       if f.name not in _DATA_FIELDS or isinstance(g, Posture))


def compiled_problem(skel: Skeleton, goals: list, settings: IKSettings) -> IKProblem:
    """``IKProblem.build(skel, goals, settings)``, reusing the problem compiled for the same
    structure (the same kinds of goals on the same bones, weights, chains, posture and
    settings; other targets, rotations or points): that problem with these goals' data,
    identical to a new build, without the build's cost (a drag's frames)."""
    try:
        key = (id(skel), hash(settings), tuple(_goal_key(g) for g in goals))
    except TypeError:  # an unhashable setting: build every time
        return IKProblem.build(skel, goals, settings)
    hit = _PROBLEMS.get(key)
    if hit is not None and hit[0] is skel and hit[1].settings == settings:
        _PROBLEMS.move_to_end(key)
        return hit[1].with_goals(goals)
    problem = IKProblem.build(skel, goals, settings)
    _PROBLEMS[key] = (skel, problem)
    while len(_PROBLEMS) > _PROBLEMS_KEPT:
        _PROBLEMS.popitem(last=False)
    return problem


def is_foot(skel: Skeleton, bone: int | str) -> bool:
    """Whether ``bone`` is the foot of a leg (below its shin): a pin on it keeps it flat."""
    from ikpose.core.limbs import limbs

    b = skel.index(bone) if isinstance(bone, str) else int(bone)
    return any(m.kind == "leg" and m.effector == b and m.effector != m.mid for m in limbs(skel))


def pin_handle(skel: Skeleton, pose: Pose, bone: str, *, flat: bool | None = None) -> Handle:
    """A pin holding ``bone``'s end where it is in ``pose``; ``flat`` also holds its world
    orientation (None: for feet, so a planted foot stays flat)."""
    b = _bone(skel, bone)
    fk = forward_kinematics(skel, pose)
    keep = is_foot(skel, b) if flat is None else flat
    point = fk.starts[0] if b == 0 else fk.ends[b]
    return Handle(skel.names[b], tuple(float(x) for x in point), pinned=True,
                  orientation=np.asarray(fk.R_world[b]).tolist() if keep else None)


def place_poles(skel: Skeleton, pose: Pose, task: Task) -> Task:
    """``task`` with every leg and arm handle that has no pole given its default pole
    (:func:`~ikpose.posing.poles.auto_pole` from ``pose``): placed once, so the poles stay
    put while the handles move (what the GUI does when a handle is made)."""
    preferred = preferred_pose(skel, task)
    out = task
    for h in task.handles:
        if h.pole is None:
            b = _bone(skel, h.bone)
            chain = h.chain if h.chain is not None else task.chain
            bend = bend_for(skel, b)
            if bend is not None and {bend.upper, bend.lower} <= set(int(x) for x in chain_bones(skel, b, chain)):
                point = auto_pole(skel, pose, b, preferred)
                if point is not None:
                    out = out.with_handle(replace(h, pole=tuple(float(x) for x in point)))
    return out


def _start_state(problem: IKProblem, pose: Pose) -> np.ndarray:
    return problem.state(pose)


def _unmet(problem: IKProblem, q: np.ndarray) -> tuple:
    """The position terms not met at state ``q``."""
    errs = problem.model.errors(q)
    tol = problem.tolerance
    return tuple(t for t, g in enumerate(problem.terms) if isinstance(g, Position) and errs[t] > tol)


def _seed(skel: Skeleton, pose: Pose, problem: IKProblem, preferred, pole_bends: dict) -> tuple[Pose, tuple]:
    """Seed the bends that may have to fold: a limb whose lower bone moves, when a goal on
    it is not met yet, or when the root moves and any goal is not met (hips dragged down
    with the feet pinned)."""
    start, seeded = _fold(skel, pose, problem, preferred, pole_bends, _unmet(problem, _start_state(problem, pose)))
    return (pose if start is None else start), seeded


def _fold(skel: Skeleton, pose: Pose, problem: IKProblem, preferred, pole_bends: dict,
          unmet: tuple) -> tuple[Pose | None, tuple]:
    """:func:`_seed` given the ``unmet`` terms: the seeded pose (None: ``pose`` as it is) and
    the lower bones it bent."""
    if not unmet:
        return None, ()
    active = set(int(d) for d in problem.active)
    root_moves = problem.n_unknowns > len(problem.active) or any(int(skel.layout.bone[d]) == 0 for d in active)
    unmet_chains = set()
    for t in unmet:
        unmet_chains.update(int(x) for x in skel.chain(int(problem.model.term_bones[t][0])))
    fold = [bd for bd in bends(skel) if set(bd.dofs) & active and (root_moves or bd.lower in unmet_chains)]
    if not fold:
        return None, ()
    seeded, changed = seed_bends(skel, pose, fold, preferred, _pole_sides(skel, pose, pole_bends))
    return seeded, tuple(skel.names[b] for b in changed)


def _pole_sides(skel: Skeleton, pose: Pose, pole_bends: dict, fk=None) -> dict:
    """``{lower bone: unit direction of its pole from the limb's line}`` in ``pose`` (``fk``: its FK, if known)."""
    fk = forward_kinematics(skel, pose) if fk is None else fk
    sides = {}
    by_lower = {bd.lower: bd for bd in bends(skel)}
    for lower, point in pole_bends.items():
        bd = by_lower[lower]
        top, end = fk.starts[bd.upper], fk.ends[bd.lower]
        u = end - top
        n = float(np.linalg.norm(u))
        if n > 1e-12:
            u = u / n
            off = (np.asarray(point) - top) - ((np.asarray(point) - top) @ u) * u
            if np.linalg.norm(off) > 1e-9:
                sides[lower] = off / np.linalg.norm(off)
    return sides


#: a knee or elbow without a one-sided range that ended bent backward is bent this far
#: toward its side and solved again
REFOLD = np.radians(45.0)


def _bent_backward(skel: Skeleton, pose: Pose, built: Built) -> list:
    """The limbs without a one-sided range (no limits to keep them from it) that the solve
    left bent to the wrong side of their pole (or preferred bend)."""
    free = [bd for bd in bends(skel) if not bd.one_sided]
    if not free:  # (every knee and elbow kept on its side by its limits: nothing to check)
        return []
    fk = forward_kinematics(skel, pose)
    active = set(int(d) for d in built.problem.active)
    sides = _pole_sides(skel, pose, {skel.index(k_lower): p for k_lower, p in built.pole_points.items()}, fk)
    out = []
    for bd in free:
        if not set(bd.dofs) & active:
            continue
        want = sides.get(bd.lower)
        if want is None:
            want = preferred_side(skel, pose, bd, built.preferred)
        side = knee_side(fk, bd)
        if want is not None and side is not None and float(side @ want) < 0.0:
            out.append((bd, want))
    return out


def _swivelled(skel: Skeleton, built: Built) -> Built:
    """``built`` starting with every bent limb swung round to point at its pole
    (:func:`~ikpose.posing.poles.swivel_to`): a pole moved across a bent knee turns the
    leg about its hip-to-ankle line, which the solve's pole term alone only nudges."""
    start = built.start
    by_lower = {bd.lower: bd for bd in bends(skel)}
    for lower, point in built.pole_points.items():
        turned = swivel_to(skel, start, by_lower[skel.index(lower)], point)
        if turned is not None:
            start = turned
    return built if start is built.start else replace(built, start=start)


def solve_task(skel: Skeleton, pose: Pose, task: Task, method_key: str = "dls", *, aids: bool = True,
               reference: Pose | None = None, base: IKSettings | None = None, swivel: bool = False,
               nearest: bool = True):
    """Build and solve ``task`` from ``pose``: ``(SolveResult, Built)``. With the aids, a
    knee or elbow without a one-sided range (nothing in its limits stops it) that ends bent
    backward, the wrong side of its pole, is swung round to its side (or, failing that,
    folded :data:`REFOLD` toward it from the start) and the task solved again from there;
    the second result is kept if it is as good and bent right.
    ``swivel``: first swing every bent limb round to its pole (a pole the user just moved)."""
    built = build_task(skel, pose, task, method_key, aids=aids, reference=reference, base=base, nearest=nearest)
    if swivel:
        built = _swivelled(skel, built)
    solver = method_solver(method_key)
    res = solver.solve(built.problem, _limbs_first(skel, built, solver))
    given = built.placed if built.placed is not None else pose
    if not res.converged and built.start is not given:
        # never worse than the pose it was asked to start from (the hips placed where a handle
        # put them): from a seeded start (a bend toward the preferred side) a solve can stall
        # short of what that pose already had (with ``swivel``, that pose swung round to the
        # poles too: a moved pole or twist is kept)
        problem = built.problem
        if problem.model.error(problem.state(given), problem.tolerance) < res.error:
            plain_built = replace(built, start=given, seeded=())
            if swivel:
                plain_built = _swivelled(skel, plain_built)
            plain = solver.solve(problem, plain_built.start)
            if plain.error < res.error:
                res, built = plain, plain_built
    if not aids:
        return res, built
    wrong = _bent_backward(skel, res.pose, built)
    if not wrong:
        return res, built
    # first swing each such limb round its hip-to-ankle line to its side (the foot stays: the
    # solve from there only tidies up), else fold it toward its side from the start
    for start in (_swung_round(skel, res.pose, wrong), _folded(skel, built.start, wrong)):
        if start is None:
            continue
        again = solver.solve(built.problem, start)
        if again.error <= max(res.error, built.problem.tolerance) and not _bent_backward(skel, again.pose, built):
            return again, replace(built, start=start, seeded=tuple(dict.fromkeys(built.seeded + tuple(
                skel.names[bd.lower] for bd, _ in wrong))))
    return res, built


def _limbs_first(skel: Skeleton, built: Built, solver) -> Pose:
    """The start of a solve whose hips move: from a seeded start (a knee or elbow bent toward
    its side), the limbs reach first with the hips held, as with "hips stay"; the solve with
    the hips free goes on from there. Straight from the seeded start, the hips would make up
    the reach the bend took away and carry the whole body off on a nudge of one hand."""
    problem = built.problem
    s = problem.settings
    bent = [b for b in built.seeded if b in skel.names]
    if (not bent or not (s.root_translation or s.root_rotation) or any(int(b) == 0 for b in problem.bones)
            or any(isinstance(g, Prior) for g in problem.goals)):  # (the whole body: the prior places it)
        return built.start
    held = compiled_problem(skel, list(problem.goals), replace(s, root_translation=False, root_rotation=False))
    return solver.solve(held, built.start).pose


def _swung_round(skel: Skeleton, pose: Pose, wrong) -> Pose | None:
    """``pose`` with each limb of ``wrong`` [(Bend, side (3,))] turned about the line from its
    top to its end until its knee points to ``side`` (None if none would turn)."""
    out, fk = pose, forward_kinematics(skel, pose)
    for bd, side in wrong:
        reach = float(skel.lengths[bd.upper] + skel.lengths[bd.lower])
        turned = swivel_to(skel, out, bd, fk.starts[bd.lower] + reach * np.asarray(side, float))
        out = turned if turned is not None else out
    return None if out is pose else out


def _folded(skel: Skeleton, pose: Pose, wrong) -> Pose:
    """``pose`` with each limb of ``wrong`` bent :data:`REFOLD` toward its side."""
    start = pose.copy()
    for bd, side in wrong:
        vals = bend_to(skel, start, bd.dofs, bd.upper, bd.lower, side, REFOLD)
        if vals is not None:
            lim = skel.limits[list(bd.dofs)]
            start.dofs[list(bd.dofs)] = np.clip(vals, lim[:, 0], lim[:, 1])
    return start


def drag_solve(skel: Skeleton, start: Pose, previous: Pose | None, task: Task, method_key: str = "dls", *,
               aids: bool = True, base: IKSettings | None = None):
    """One frame of a drag: ``task`` solved from ``start`` (the pose when the drag began),
    with the posture pulling toward it, so the pose is a function of where the handles are
    and a drag that comes back to where it began gives back the pose it began with (nothing
    drifts, whatever the path). Where that solve falls short, the solve from ``previous``
    (the last frame's pose) is used if it gets nearer. Returns ``(SolveResult, Built)``."""
    res, built = solve_task(skel, start, task, method_key, aids=aids, reference=start, base=base, nearest=False)
    if res.converged or previous is None:
        return res, built
    res2, built2 = solve_task(skel, previous, task, method_key, aids=aids, reference=start, base=base, nearest=False)
    return (res2, built2) if res2.error < res.error else (res, built)
