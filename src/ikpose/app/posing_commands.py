"""Commands of the posing aids (pure: no GL): poles and twist, orientation holds, the root
motion, the aids switch, stiffness and posture, preferred angles, mirroring, symmetric
drags and the handles file. Re-exported by :mod:`ikpose.app.commands`; each change to the
pose or the handles records one undo step, like the rest of the commands.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from ikpose.app.resolve import push_resolve, resolve, set_settings
from ikpose.app.state import AppState
from ikpose.core.fk import forward_kinematics
from ikpose.core.mirror import mirror_bone, mirror_map, mirror_point, mirror_pose, mirror_rotation
from ikpose.core.skeleton import Pose
from ikpose.errors import IkposeError, WriteError, why
from ikpose.posing import (
    RootMotion,
    Task,
    assume_preferred,
    bend_for,
    preferred_from_pose,
    preferred_pose,
)
from ikpose.posing.build import check_task
from ikpose.posing.taskfile import load_task, save_task


def has_bend(state: AppState, bone: str | None) -> bool:
    """True if ``bone`` ends a leg or an arm (its handle can have a pole)."""
    return bone is not None and bend_for(state.skeleton, bone) is not None


# -- poles ---------------------------------------------------------------------------------

def set_pole(state: AppState, bone: str, point, *, record: bool = True) -> None:
    """Put the pole of ``bone``'s handle at ``point (3,)`` (None: back to the automatic pole)."""
    g = state.handle_for(bone)
    if g is None:
        raise IkposeError(f"{bone} has no handle: drag it or pin it first")
    if point is not None:
        point = tuple(float(v) for v in np.asarray(point, float).reshape(3))
        if not all(math.isfinite(v) for v in point):
            raise IkposeError(f"pole {list(point)} is not finite")
    if record:
        state.push_undo(f"pole {bone}")
    state.put(replace(g, pole=point, twist=0.0 if point is None else g.twist))
    state.pole_moved = point is not None
    if point is None:
        state.poles.pop(bone, None)
    else:
        state.poles[bone] = np.asarray(point, float)
    if state.drag is None:
        resolve(state)
    else:  # a pole drag: the limb swivels from where it is
        state.solver_state = None
        state.solve_pending = True
        state.touch()


def set_twist(state: AppState, bone: str, degrees: float) -> None:
    """Turn the plane of ``bone``'s limb by ``degrees`` about the line from its top to the
    target (the twist of Maya's ikRP handle)."""
    g = state.handle_for(bone)
    if g is None or not math.isfinite(degrees) or float(degrees) == g.twist:
        return
    push_resolve(state)
    state.put(replace(g, twist=float(degrees)))
    state.pole_moved = True  # the limb swings round to its turned pole
    resolve(state)


# -- orientation -----------------------------------------------------------------------------

def hold_orientation(state: AppState, bone: str, on: bool) -> None:
    """``bone``'s handle keeps the bone's world orientation as it is now (off: free)."""
    g = state.handle_for(bone)
    if g is None or (g.orientation is not None) == bool(on):
        return
    state.push_undo(f"{'hold' if on else 'free'} orientation {bone}")
    r = state.fk().R_world[state.skeleton.index(bone)] if on else None
    state.put(g.turned(r))
    resolve(state)


def begin_turn(state: AppState, bone: str) -> None:
    """The gizmo was grabbed on ``bone``: one undo step, and every turn until it is let go
    is solved from the pose now (a turn that comes back gives back this pose)."""
    state.push_undo(f"turn {bone}")
    state.solve_start = state.pose.copy()


def turn_handle(state: AppState, bone: str, rotation) -> None:
    """Set the world orientation ``rotation (3, 3)`` ``bone``'s handle turns the bone to (the
    rotate gizmo, after :func:`begin_turn`); a bone without a handle gets an
    orientation-only one. The bone turns about its joint (a hand about the wrist, as in Maya
    and Blender): a handle's target, at the bone's end, swings round the joint with it."""
    r = np.asarray(rotation, float).reshape(3, 3)
    g = state.handle_for(bone)
    if g is None:
        from ikpose.posing import Handle

        g = Handle(bone, orientation=r.tolist())
    else:
        if g.target is not None:
            g = g.moved(turn_about_joint(state, bone, r))
        g = g.turned(r)
    state.put(g)
    state.solver_state = None
    state.solve_pending = True
    state.touch()


def turn_about_joint(state: AppState, bone: str, rotation) -> np.ndarray:
    """Where ``bone``'s end goes ``(3,)`` when the bone turns to world ``rotation`` about its
    joint (its start), from the pose the turn began at (:func:`begin_turn`)."""
    b = state.skeleton.index(bone)
    fk0 = forward_kinematics(state.skeleton, state.solve_start if state.solve_start is not None else state.pose)
    joint, r0 = fk0.starts[b], fk0.R_world[b]
    return joint + np.asarray(rotation, float) @ r0.T @ (fk0.ends[b] - joint)


# -- root motion, aids, stiffness, posture ----------------------------------------------------

def set_root_motion(state: AppState, motion: RootMotion | str) -> None:
    """How the root (the hips) may move when the handles pull: none, translate, rotate, both."""
    m = RootMotion(motion)
    set_settings(state, root_translation=m.translation, root_rotation=m.rotation)


def set_aids(state: AppState, on: bool) -> None:
    """The posing aids on (preferred angles, automatic poles, the posture pull) or off (the
    bare method, as in the solver comparison)."""
    if bool(on) == state.aids:
        return
    push_resolve(state)
    state.aids = bool(on)
    resolve(state)


def set_prior(state: AppState, on: bool) -> None:
    """The whole-body mode with the learned prior ("natural body (learned)") on or off: every
    handle's chain runs to the root and the rest of the body responds as a person would
    (a skeleton without CMU's bone names does without it; the notes say why)."""
    if bool(on) == state.prior:
        return
    push_resolve(state)
    state.prior = bool(on)
    resolve(state)


def set_posture(state: AppState, weight: float) -> None:
    if not (math.isfinite(weight) and weight >= 0) or float(weight) == state.posture:
        return
    push_resolve(state)
    state.posture = float(weight)
    resolve(state)


def set_stiffness(state: AppState, bone: str, value: float | None) -> None:
    """``bone``'s stiffness (how much the posture pull holds it; None: the default)."""
    state.skeleton.index(bone)
    push_resolve(state)
    if value is None:
        if state.stiffness.pop(bone, None) is None:
            return
    elif math.isfinite(value) and value >= 0:
        if state.stiffness.get(bone) == float(value):
            return
        state.stiffness[bone] = float(value)
    else:
        return
    resolve(state)


# -- preferred angles -------------------------------------------------------------------------

def set_preferred_angle(state: AppState) -> int:
    """Maya's "Set preferred angle": every bent knee and elbow of the current pose becomes
    its preferred bend (a straight one keeps the default). Returns how many dofs were set."""
    state.push_undo("set preferred angle")
    state.preferred = preferred_from_pose(state.skeleton, state.pose)
    state.status = f"preferred angle set on {len(state.preferred)} dofs"
    resolve(state)
    return len(state.preferred)


def assume_preferred_angle(state: AppState) -> None:
    """Maya's "Assume preferred angle": knees and elbows go to their preferred bend; the
    selected bone's handle follows its bone, pins hold (solved again)."""
    state.push_undo("assume preferred angle")
    skel = state.skeleton
    pref = preferred_pose(skel, state.task())
    state.pose = assume_preferred(skel, state.pose, pref)
    _follow_effector(state)
    resolve(state)


def _follow_effector(state: AppState) -> None:
    g = state.effector_handle
    if g is not None and not g.pinned and g.target is not None:
        state.put(g.moved(state.fk().ends[state.skeleton.index(g.bone)]))


# -- mirror ---------------------------------------------------------------------------------

def mirror_handle(state: AppState, handle, pose: Pose):
    """``handle`` moved to the other side: its bone's partner, the target, pole and
    orientation reflected through the character's plane in ``pose``."""
    skel = state.skeleton
    mm = mirror_map(skel)
    bone = skel.names[int(mirror_bone(mm, skel.index(handle.bone)))]
    out = replace(handle, bone=bone, twist=-handle.twist)
    if handle.target is not None:
        out = out.moved(mirror_point(mm, pose, handle.target))
    if handle.pole is not None:
        out = replace(out, pole=tuple(float(v) for v in mirror_point(mm, pose, handle.pole)))
    if handle.aim is not None:
        out = replace(out, aim=tuple(float(v) for v in mirror_point(mm, pose, handle.aim)))
    if handle.orientation is not None:
        out = out.turned(mirror_rotation(mm, pose, np.asarray(handle.orientation, float)))
    return out


def mirror(state: AppState) -> None:
    """Mirror the pose left <-> right, and the handles with it (the selection too)."""
    skel = state.skeleton
    state.push_undo("mirror pose")
    old = state.pose
    new = mirror_pose(skel, old)
    state.pose = Pose(np.array(new.root_translation, float), np.array(new.dofs, float))
    state.handles = [mirror_handle(state, h, old) for h in state.handles]
    mm = mirror_map(skel)
    if state.effector is not None:
        state.effector = skel.names[int(mirror_bone(mm, skel.index(state.effector)))]
    # the pole markers go over with their handles (nothing re-solves to draw them again)
    state.poles = {skel.names[int(mirror_bone(mm, skel.index(b)))]: np.asarray(mirror_point(mm, old, p), float)
                   for b, p in state.poles.items()}
    state.solve_start = state.pose.copy()
    state.solve_pending = False
    state.solver_state = None
    state.touch()


def set_symmetric(state: AppState, on: bool) -> None:
    """Symmetric mode: dragging a handle moves its partner's handle mirrored, live."""
    state.symmetric = bool(on)
    state.touch()


def mirror_drag(state: AppState, bone: str) -> None:
    """In symmetric mode, after ``bone``'s target moved: the partner bone's handle follows,
    reflected through the plane of the pose the drag started at (a pinned partner holds)."""
    skel = state.skeleton
    g = state.handle_for(bone)
    partner = skel.names[int(mirror_bone(mirror_map(skel), skel.index(bone)))]
    if g is None or g.target is None or partner == bone:
        return
    other = state.handle_for(partner)
    if other is not None and other.pinned:
        return
    plane = state.solve_start if state.solve_start is not None else state.pose
    m = mirror_handle(state, replace(g, pole=None), plane)  # the partner keeps its own pole
    state.put(replace(m, pinned=False, pole=other.pole if other is not None else None))


# -- the handles file ---------------------------------------------------------------------------

def save_handles(state: AppState, path) -> str:
    """Write the handles and posing options as a task file (``ikpose solve --task`` reads it);
    returns the path written. Raises :class:`WriteError` (the path and why)."""
    name = state.skeleton_path.rsplit("/", 1)[-1] if state.skeleton_path else ""
    try:
        save_task(path, state.task(), name)
    except OSError as exc:
        raise WriteError(f"cannot save {path}: {why(exc)}") from exc
    state.info(f"saved the handles to {path}")
    return str(path)


def load_handles(state: AppState, path) -> Task:
    """Read a task file: its handles replace the app's (bones the skeleton lacks are an
    error naming them; nothing changes then), its options the app's; solved from the pose.
    Raises :class:`IkposeError` (a malformed or unreadable file: the path and why)."""
    task = load_task(path)
    missing = [h.bone for h in task.handles if h.bone not in state.skeleton.names]
    if missing:
        raise IkposeError(f"{path}: bones not in this skeleton: {', '.join(missing)}")
    try:
        check_task(state.skeleton, task)
    except IkposeError as exc:
        raise IkposeError(f"{path}: {exc}") from None
    state.push_undo(f"load handles {path}")
    apply_task(state, task)
    return task


def apply_task(state: AppState, task: Task) -> None:
    """Make ``task`` the app's handles and posing options; the unpinned handle (if one)
    becomes the selection."""
    state.handles = list(task.handles)
    state.stiffness, state.preferred, state.posture = dict(task.stiffness), dict(task.preferred), float(task.posture)
    state.prior = task.prior > 0
    free = [h.bone for h in task.handles if not h.pinned]
    state.effector = free[0] if free else state.effector
    chain = None if task.chain == "root" else task.chain
    set_settings(state, chain_length=chain, root_translation=task.root.translation, root_rotation=task.root.rotation)
    state.poles = {}
    resolve(state)


def pole_guides(state: AppState, fk, *, placed_only: bool = False) -> tuple[list, list]:
    """What the view draws of the poles in use for pose ``fk``: markers ``[(point (3,),
    "pole")]`` and lines ``[(point, knee (3,))]`` to the knee or elbow they steer
    (``placed_only``: the poles the user placed, not the automatic ones)."""
    markers, lines = [], []
    skel = state.skeleton
    for bone, point in state.poles.items():
        bd, h = bend_for(skel, bone), state.handle_for(bone)
        if bd is None or h is None or (placed_only and h.pole is None):
            continue
        markers.append((point, "pole"))
        lines.append((point, fk.starts[bd.lower]))
    return markers, lines


def stiffness_of(state: AppState, bone: str) -> float:
    """``bone``'s stiffness in effect (the app's value, else the default)."""
    from ikpose.posing import default_stiffness

    if bone in state.stiffness:
        return float(state.stiffness[bone])
    return float(default_stiffness(state.skeleton).get(bone, 1.0))


def rotate_bone(state: AppState, bone: str, rotation) -> None:
    """FK: turn ``bone`` so its world orientation is ``rotation (3, 3)`` as near as its dofs
    allow (the exact Euler fit in its axis order, else the nearest, within its limits:
    :func:`ikpose.core.mirror_fit.fit_angles`); the gizmo on a bone without a handle. The
    selected bone's unpinned handle follows; pins are solved again."""
    from ikpose.core.mirror_fit import fit_angles

    skel = state.skeleton
    b = skel.index(bone)
    dofs = [int(d) for d in skel.layout.rot_slot_dof[b] if d >= 0]  # in the order they apply
    if not dofs:
        return
    parent = int(skel.parents[b])
    local = np.asarray(rotation, float).reshape(3, 3)
    if parent >= 0:
        local = state.fk().R_world[parent].T @ local
    c = skel.C[b]
    lim = skel.limits[dofs]
    t, _ = fit_angles(c.T @ local @ c, [int(skel.layout.kind[d]) for d in dofs], state.pose.dofs[dofs],
                      lim[:, 0], lim[:, 1])
    p = state.pose.copy()
    p.dofs[dofs] = np.clip(t, lim[:, 0], lim[:, 1])
    if np.array_equal(p.dofs, state.pose.dofs):
        return
    state.pose = p
    state.solve_start = p.copy()
    _follow_effector(state)
    state.solver_state = None
    state.solve_pending = any(g.pinned for g in state.handles)
    state.touch()
