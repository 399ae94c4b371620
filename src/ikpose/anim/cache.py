"""The baked frames of an animation kept for playback and scrubbing (the GUI's timeline).

:class:`BakeCache` holds every frame's state; an edit (a new :class:`Animation`) marks dirty
only the frames it can change (:func:`reach_of_change`), and the next read re-bakes just
those, in one batch. Playing back is then an array lookup per frame.
"""

from __future__ import annotations

import numpy as np

from ikpose.anim.baking import Baked, bake
from ikpose.anim.model import Animation


def _key_window(anim: Animation, frame: int) -> tuple[int, int]:
    """The frames a change of the key at ``frame`` can reach: from two keys before to two
    after (a smooth key's tangents use its neighbours); past the first or last key, the
    range's end without a base (the values hold there), the longest fade with one."""
    kf = sorted({k.frame for k in anim.keys} | {frame})
    i = kf.index(frame)
    fade = max((k.blend for k in anim.keys), default=0)
    lo = kf[i - 2] if i >= 2 else (anim.first if anim.base is None else kf[0] - fade)
    hi = kf[i + 2] if i + 2 < len(kf) else (anim.last if anim.base is None else kf[-1] + fade)
    return lo, hi


def reach_of_change(old: Animation | None, new: Animation) -> list[tuple[int, int]] | None:
    """Frame windows ``[(lo, hi)]`` where ``new`` may differ from ``old`` (None: all of it)."""
    if old is None or old.skeleton is not new.skeleton or old.base is not new.base or \
            (old.first, old.last, old.fps) != (new.first, new.last, new.fps):
        return None
    out = []
    before = {k.frame: k for k in old.keys}
    after = {k.frame: k for k in new.keys}
    for f in set(before) | set(after):
        a, b = before.get(f), after.get(f)
        if a is None or b is None or a.bones != b.bones or a.interpolation != b.interpolation or \
                a.blend != b.blend or not np.array_equal(a.state, b.state):
            for anim in (old, new):
                out.append(_key_window(anim, f))
    if old.constraints != new.constraints:
        gone = set(old.constraints) ^ set(new.constraints)
        out += [c.reach for c in gone]
    # a constraint whose anchor (first frame) moved holds its bone somewhere else
    for c in new.constraints:
        if any(lo <= c.frames[0] <= hi for lo, hi in out):
            out.append(c.reach)
    return out


class BakeCache:
    """Every frame of an animation, baked once and re-baked where edits reach."""

    def __init__(self, anim: Animation):
        self.anim = anim
        self.states = np.zeros((anim.n_frames, anim.skeleton.n_dofs + 3))
        self.dirty = np.ones(anim.n_frames, dtype=bool)
        self.last: Baked | None = None
        self.rebaked = 0  # frames baked so far (what the tests and the benchmark count)

    def update(self, anim: Animation) -> None:
        """Take the edited animation; mark the frames the edit reaches."""
        windows = reach_of_change(self.anim, anim)
        if windows is None:
            self.states = np.zeros((anim.n_frames, anim.skeleton.n_dofs + 3))
            self.dirty = np.ones(anim.n_frames, dtype=bool)
        else:
            f = anim.frames
            for lo, hi in windows:
                self.dirty |= (f >= lo) & (f <= hi)
        self.anim = anim

    def _clean(self) -> None:
        if self.dirty.any():
            rows = np.flatnonzero(self.dirty)
            self.last = bake(self.anim, self.anim.frames[rows])
            self.states[rows] = self.last.states
            self.rebaked += len(rows)
            self.dirty[:] = False

    def state(self, frame: int) -> np.ndarray:
        """``(n_dofs + 3,)`` the baked state at ``frame`` (clamped into the range)."""
        self._clean()
        k = int(np.clip(int(frame) - self.anim.first, 0, self.anim.n_frames - 1))
        return self.states[k]

    def all(self) -> np.ndarray:
        """``(F, n_dofs + 3)`` every frame, baked."""
        self._clean()
        return self.states
