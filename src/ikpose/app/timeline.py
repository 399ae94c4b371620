"""The app's animation timeline (pure: no GL): an :class:`~ikpose.anim.Animation`, its baked
frames (:class:`~ikpose.anim.BakeCache`: playback and scrubbing read arrays, an edit re-bakes
only the frames it reaches) and the current frame, with every command the timeline strip,
the keys and the Animation panel use. A command refused raises an
:class:`~ikpose.errors.IkposeError` (no animation, a key onto another, overlapping plants) and
changes nothing; the keys and the panels show it in the banner (:func:`ikpose.app.commands.attempt`).

Scrubbing shows the baked frame (the handles of the previous frame go: they were an edit of
that frame). ``I`` keys the pose on screen at the current frame, ``Shift+I`` only the
selected bone, ``Alt+I`` deletes the key; with auto-key on, an IK or FK edit that has come to
rest becomes a key. On a base clip a key's edit fades into the clip over :data:`KEY_BLEND`
frames (its blend, set per key).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from ikpose.anim import Animation, BakeCache, Constraint, Key
from ikpose.anim.model import Interpolation
from ikpose.app.state import AppState
from ikpose.core.skeleton import Pose
from ikpose.errors import AnimationError, IkposeError

#: frames over which a key's edit of a base clip fades in and out (a new key's blend)
KEY_BLEND = 12
#: a plant's fade in and out (frames), the Constraints list's default
PLANT_BLEND = 6
#: a new animation without a base: this many frames at this fps
NEW_FRAMES, NEW_FPS = 120, 30.0


@dataclass
class Timeline:
    """``anim``, its baked ``cache``, the current ``frame``; playback (``playing``, ``loop``,
    ``clock``: seconds not yet turned into frames), ``onion`` skin, ``auto_key``, ``path``
    (where it was opened or saved), ``recording`` (Record: play once, one frame per video
    frame), ``shown`` (the state the timeline last put on screen: an edit differs from it)."""

    anim: Animation
    cache: BakeCache
    frame: int
    playing: bool = False
    loop: bool = True
    onion: bool = False
    auto_key: bool = False
    path: str | None = None
    clock: float = 0.0
    recording: bool = False
    shown: np.ndarray | None = field(default=None, repr=False)

    @classmethod
    def of(cls, anim: Animation, frame: int | None = None, path: str | None = None) -> Timeline:
        f = anim.first if frame is None else int(np.clip(int(frame), anim.first, anim.last))
        return cls(anim, BakeCache(anim), f, path=path)

    def state_at(self, frame: int) -> np.ndarray:
        return self.cache.state(frame)

    def pose_at(self, frame: int) -> Pose:
        q = self.state_at(frame)
        return Pose(q[-3:].copy(), q[:-3].copy())

    @property
    def key_frames(self) -> list[int]:
        return [k.frame for k in self.anim.keys]

    def neighbour_keys(self) -> tuple[int | None, int | None]:
        """The key frames before and after the current frame (onion skin)."""
        kf = self.key_frames
        prev = max((f for f in kf if f < self.frame), default=None)
        nxt = min((f for f in kf if f > self.frame), default=None)
        return prev, nxt


def _state(pose: Pose) -> np.ndarray:
    return np.concatenate([np.asarray(pose.dofs, float), np.asarray(pose.root_translation, float)])


# ---------------------------------------------------------------------------------- opening


def start(state: AppState, anim: Animation, *, frame: int | None = None, path: str | None = None) -> None:
    """Make ``anim`` the app's animation and show ``frame`` (default its first)."""
    state.timeline = Timeline.of(anim, frame, path)
    show(state, state.timeline.frame)


def animate_motion(state: AppState) -> None:
    """The loaded motion becomes the base clip of a new animation (its own frame numbers,
    fps from a BVH's frame time, else CMU's 120), at the frame shown."""
    m = state.motion
    if m is None or len(m) == 0:
        state.timeline = None
        return
    ft = getattr(m, "frame_time", 0.0)
    fps = 1.0 / ft if ft else 120.0
    anim = Animation(state.skeleton, float(fps), int(m.frame_numbers[0]), int(m.frame_numbers[-1]), base=m,
                     skeleton_path=state.skeleton_path or None, base_path=state.motion_path)
    start(state, anim, frame=state.frame)


# ---------------------------------------------------------------------------------- frames


def show(state: AppState, frame: int) -> None:
    """Show ``frame`` (clamped into the range): its baked pose; the handles go."""
    tl = state.timeline
    if tl is None:
        return
    tl.frame = int(np.clip(int(frame), tl.anim.first, tl.anim.last))
    pose = tl.pose_at(tl.frame)
    state.pose, state.start_pose = pose, pose.copy()
    tl.shown = _state(pose)
    if tl.anim.base is not None:
        state.frame = tl.frame
    state.handles = []
    state.drag = None
    state.solve_pending = False
    state.solver_state = None
    state.touch()


def step(state: AppState, n: int) -> None:
    """``n`` frames on (back when negative), stopping at the ends."""
    if state.timeline is not None:
        state.timeline.playing = False
        show(state, state.timeline.frame + int(n))


def jump_key(state: AppState, direction: int) -> None:
    """The next key (``direction`` 1) or the previous one (-1); the range's end if none."""
    tl = state.timeline
    if tl is None:
        return
    kf = tl.key_frames
    if direction > 0:
        f = min((k for k in kf if k > tl.frame), default=tl.anim.last)
    else:
        f = max((k for k in kf if k < tl.frame), default=tl.anim.first)
    tl.playing = False
    show(state, f)


def to_end(state: AppState, last: bool) -> None:
    tl = state.timeline
    if tl is not None:
        tl.playing = False
        show(state, tl.anim.last if last else tl.anim.first)


def toggle_play(state: AppState) -> None:
    tl = state.timeline
    if tl is None:
        return
    tl.playing = not tl.playing
    tl.clock = 0.0
    if tl.playing and tl.frame >= tl.anim.last and not tl.loop:
        show(state, tl.anim.first)
    state.touch()


def tick(state: AppState, dt: float) -> None:
    """Once per app frame: playback (``dt`` seconds: wall time, or ``1/fps`` while
    recording) and auto-key."""
    tl = state.timeline
    if tl is None:
        return
    if tl.playing:
        tl.clock += max(float(dt), 0.0)
        n = int(tl.clock * tl.anim.fps + 1e-9)
        if n:
            tl.clock -= n / tl.anim.fps
            f = tl.frame + n
            if f > tl.anim.last:
                if tl.loop and not tl.recording:
                    f = tl.anim.first + (f - tl.anim.first) % tl.anim.n_frames
                else:
                    f, tl.playing = tl.anim.last, False
            show(state, f)
            if tl.recording and f >= tl.anim.last:
                tl.playing = False  # the last frame is drawn and recorded now; the Record stops next
        return
    if tl.auto_key and state.drag is None and not state.solve_pending and tl.shown is not None and \
            not np.array_equal(_state(state.pose), tl.shown):
        try:  # (the frame's update, not a user's command: a refused key is reported here)
            insert_key(state, undo=False)
        except IkposeError as exc:
            state.error(str(exc))


# ---------------------------------------------------------------------------------- keys


def _set_anim(state: AppState, anim: Animation) -> None:
    tl = state.timeline
    tl.anim = anim
    tl.cache.update(anim)
    state.touch()


def insert_key(state: AppState, *, bone_only: bool = False, undo: bool = True, now: float = 0.0) -> None:
    """Key the pose on screen at the current frame (``bone_only``: only the selected bone).
    A key already there keeps its interpolation and blend. Raises :class:`IkposeError` with
    no animation, or ``bone_only`` with no bone selected."""
    tl = state.timeline
    if tl is None:
        raise IkposeError("no animation: open a motion or start a new animation (Animation panel)")
    bones = None
    if bone_only:
        if state.effector is None:
            raise IkposeError("Shift+I keys the selected bone: select one first")
        bones = frozenset({state.effector})
    old = tl.anim.key_at(tl.frame)
    interp = old.interpolation if old is not None else Interpolation.SMOOTH
    blend = old.blend if old is not None else (KEY_BLEND if tl.anim.base is not None else 0)
    if bones is not None and old is not None:
        # a bone keyed onto an existing key joins it (whole stays whole)
        bones = None if old.bones is None else old.bones | bones
    q = _state(state.pose)
    if old is not None and bones is not None:
        from ikpose.anim.model import bone_mask

        m = bone_mask(state.skeleton, {state.effector})
        q = np.where(m, q, old.state)
    anim = tl.anim.with_key(Key(tl.frame, q, bones, interp, blend))
    if undo:
        state.push_undo(f"key frame {tl.frame}")
    _set_anim(state, anim)
    tl.shown = _state(state.pose)
    state.status = f"keyed frame {tl.frame}" + (f" ({state.effector})" if bone_only else "")


def delete_key(state: AppState, frame: int | None = None, now: float = 0.0) -> bool:
    tl = state.timeline
    if tl is None:
        return False
    f = tl.frame if frame is None else int(frame)
    if tl.anim.key_at(f) is None:
        state.status = f"no key on frame {f}"
        return False
    state.push_undo(f"delete key {f}")
    _set_anim(state, tl.anim.without_key(f))
    show(state, tl.frame)
    state.status = f"deleted the key on frame {f}"
    return True


def move_key(state: AppState, src: int, dst: int, now: float = 0.0) -> None:
    """Move the key on frame ``src`` to ``dst`` (clamped into the range; nothing without a key
    on ``src``). Raises :class:`IkposeError` onto another key."""
    tl = state.timeline
    if tl is None or tl.anim.key_at(src) is None:
        return
    dst = int(np.clip(int(dst), tl.anim.first, tl.anim.last))
    if dst == src:
        return
    if tl.anim.key_at(dst) is not None:
        raise IkposeError(f"frame {dst} has a key already")
    key = tl.anim.key_at(src)
    state.push_undo(f"move key {src} -> {dst}")
    _set_anim(state, tl.anim.without_key(src).with_key(replace(key, frame=dst)))
    show(state, tl.frame)


def set_key(state: AppState, frame: int, *, interpolation=None, blend: int | None = None, now: float = 0.0) -> None:
    """A key's interpolation (step / linear / smooth) or blend (frames); nothing without a key
    on ``frame``. Raises :class:`IkposeError` for a value the key cannot take."""
    tl = state.timeline
    key = None if tl is None else tl.anim.key_at(frame)
    if key is None:
        return
    try:
        new = replace(key, interpolation=Interpolation(interpolation) if interpolation is not None else
                      key.interpolation, blend=int(blend) if blend is not None else key.blend)
    except IkposeError:
        raise
    except ValueError as exc:  # an unknown interpolation name
        raise IkposeError(f"key {frame}: {exc}") from exc
    anim = tl.anim.with_key(new)
    state.push_undo(f"key {frame}")
    _set_anim(state, anim)
    show(state, tl.frame)


def set_option(state: AppState, *, onion: bool | None = None, auto_key: bool | None = None,
               loop: bool | None = None) -> None:
    tl = state.timeline
    if tl is None:
        return
    if onion is not None:
        tl.onion = bool(onion)
    if auto_key is not None:
        tl.auto_key = bool(auto_key)
        tl.shown = _state(state.pose)
    if loop is not None:
        tl.loop = bool(loop)
    state.touch()


# ---------------------------------------------------------------------------------- constraints


def add_plant(state: AppState, bone: str | None, until: int, blend: int = PLANT_BLEND, now: float = 0.0) -> None:
    """Plant ``bone`` (default the selected one) from the current frame to frame ``until``.
    Raises :class:`IkposeError` (no animation or bone; a plant overlapping another on the bone)."""
    tl = state.timeline
    bone = bone or state.effector
    if tl is None or bone is None:
        raise IkposeError("plant: select a foot (or a hand) first" if tl is not None else "no animation")
    a, b = sorted((tl.frame, int(until)))
    try:
        anim = tl.anim.with_constraint(Constraint("plant", bone, (a, b), int(blend)))
    except IkposeError as exc:
        raise AnimationError(f"plant {bone}: {exc}") from exc
    state.push_undo(f"plant {bone}")
    _set_anim(state, anim)
    show(state, tl.frame)
    state.status = f"{bone} planted on frames {a}..{b}"


def add_goal(state: AppState, bone: str | None, until: int, blend: int = PLANT_BLEND, now: float = 0.0) -> None:
    """Hold ``bone``'s end (default the selected bone) at its handle's target, or where it is now
    without one, from the current frame to frame ``until``: a goal constraint. Raises
    :class:`IkposeError` (no animation or bone; a constraint overlapping another on the bone)."""
    tl = state.timeline
    bone = bone or state.effector
    if tl is None or bone is None:
        raise IkposeError("goal: select a bone first" if tl is not None else "no animation")
    handle = state.handle_for(bone)
    if handle is not None and handle.target is not None:
        target = tuple(float(v) for v in handle.target)
    else:
        target = tuple(float(v) for v in state.fk().ends[state.skeleton.index(bone)])
    a, b = sorted((tl.frame, int(until)))
    try:
        anim = tl.anim.with_constraint(Constraint("goal", bone, (a, b), int(blend), target))
    except IkposeError as exc:
        raise AnimationError(f"goal {bone}: {exc}") from exc
    state.push_undo(f"goal {bone}")
    _set_anim(state, anim)
    show(state, tl.frame)
    state.status = f"{bone} held at its target on frames {a}..{b}"


def remove_constraint(state: AppState, index: int) -> None:
    tl = state.timeline
    if tl is None or not 0 <= index < len(tl.anim.constraints):
        return
    state.push_undo("delete constraint")
    _set_anim(state, tl.anim.without_constraint(index))
    show(state, tl.frame)


def set_constraint_blend(state: AppState, index: int, blend: int, now: float = 0.0) -> None:
    """Constraint ``index``'s blend (frames; nothing without one). Raises :class:`IkposeError`
    for a blend it cannot take."""
    tl = state.timeline
    if tl is None or not 0 <= index < len(tl.anim.constraints):
        return
    cons = list(tl.anim.constraints)
    cons[index] = replace(cons[index], blend=int(blend))
    anim = replace(tl.anim, constraints=tuple(cons), warnings=())
    state.push_undo("constraint blend")
    _set_anim(state, anim)
    show(state, tl.frame)


# ---------------------------------------------------------------------------------- undo, state file


def snapshot(state: AppState):
    """What an undo step keeps of the timeline: ``(anim, frame, path)`` or None."""
    tl = state.timeline
    return None if tl is None else (tl.anim, tl.frame, tl.path)


def restore(state: AppState, snap) -> None:
    """Back to a :func:`snapshot` (the pose is the undo step's own, not re-shown)."""
    if snap is None:
        state.timeline = None
        return
    anim, frame, path = snap
    tl = state.timeline
    if tl is None or tl.anim.skeleton is not anim.skeleton:
        state.timeline = Timeline.of(anim, frame, path)
    else:
        tl.anim, tl.path = anim, path
        tl.cache.update(anim)
        tl.frame = frame
    state.timeline.playing = False
    state.timeline.shown = _state(state.pose)


def timeline_json(state: AppState) -> dict | None:
    """The state file's ``"timeline"`` object (None without an animation)."""
    tl = state.timeline
    if tl is None:
        return None
    a = tl.anim
    return {"frame": tl.frame, "first": a.first, "last": a.last, "fps": a.fps, "playing": tl.playing,
            "loop": tl.loop, "onion": tl.onion, "auto_key": tl.auto_key, "keys": tl.key_frames,
            "interpolations": [k.interpolation.value for k in a.keys], "blends": [k.blend for k in a.keys],
            "constraints": [_constraint_json(c) for c in a.constraints],
            "base": a.base_path, "path": tl.path, "rebaked": tl.cache.rebaked}


def _constraint_json(c: Constraint) -> dict:
    d = {"kind": c.kind.value, "bone": c.bone, "frames": list(c.frames), "blend": c.blend}
    if c.target is not None:
        d["target"] = [float(v) for v in c.target]
    return d
