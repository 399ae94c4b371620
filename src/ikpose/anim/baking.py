"""``bake(animation) -> Baked``: every frame of the range (or some of them) with keys, layers
and constraints applied, and how far each constrained bone ever is from where it should be."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ikpose.anim.layers import evaluate
from ikpose.anim.model import Animation
from ikpose.anim.solve import SolveStats, anchor, constrain, state_pose
from ikpose.core.fk import forward_kinematics
from ikpose.core.skeleton import Pose


@dataclass(frozen=True)
class Slip:
    """Constraint ``index``: its ``kind``, ``bone``, ``frames`` and ``max_slip`` (raw units:
    the largest distance of its bone's end from its target over the frames of its range
    that were baked; 0.0 when none was)."""

    index: int
    kind: str
    bone: str
    frames: tuple
    max_slip: float

    def json(self) -> dict:
        return {"bone": self.bone, "kind": self.kind, "frames": list(self.frames), "max_slip": self.max_slip}


@dataclass(frozen=True, eq=False)
class Baked:
    """``frames (F,)``, ``states (F, n_dofs + 3)``, ``slips`` (one :class:`Slip` per
    constraint), ``time_ms`` (all of it), ``stats`` (the constraint solves)."""

    animation: Animation
    frames: np.ndarray
    states: np.ndarray
    slips: tuple
    time_ms: float
    stats: SolveStats
    targets: dict  # {constraint index: target (3,)}

    @property
    def poses(self) -> Pose:
        """The batched pose ``((F, 3), (F, n_dofs))``."""
        return Pose(self.states[:, -3:].copy(), self.states[:, :-3].copy())

    def motion(self, path: str = "baked"):
        """The frames as a :class:`~ikpose.formats.amc.Motion` (its frame numbers the animation's)."""
        from ikpose.formats.amc import Motion

        return Motion(str(path), self.frames.copy(), self.poses, True)


def bake(anim: Animation, frames=None) -> Baked:
    """Bake ``anim`` at ``frames`` (default: every frame of its range, in order)."""
    t0 = time.perf_counter()
    frames = anim.frames if frames is None else np.asarray(frames, dtype=np.int64)
    Q = evaluate(anim, frames)
    lo, hi = (int(frames.min()), int(frames.max())) if len(frames) else (0, -1)
    reaching = [i for i, c in enumerate(anim.constraints) if c.reach[0] <= hi and c.reach[1] >= lo]
    anchors = {}
    if reaching:
        first = np.array([anim.constraints[i].frames[0] for i in reaching], dtype=np.int64)
        Qa = evaluate(anim, first)
        anchors = {i: anchor(anim.skeleton, anim.constraints[i], Qa[k]) for k, i in enumerate(reaching)}
    out, stats = constrain(anim, frames, Q, anchors)
    slips = _slips(anim, frames, out, anchors)
    return Baked(anim, frames, out, slips, (time.perf_counter() - t0) * 1e3, stats,
                 {i: a.target for i, a in anchors.items()})


def _slips(anim: Animation, frames: np.ndarray, Q: np.ndarray, anchors: dict) -> tuple:
    skel = anim.skeleton
    held = np.zeros(len(frames), dtype=bool)
    for c in anim.constraints:
        held |= (frames >= c.frames[0]) & (frames <= c.frames[1])
    rows = np.flatnonzero(held)
    ends = None
    if len(rows):
        fk = forward_kinematics(skel, state_pose(Q[rows]))
        ends = np.asarray(fk.ends).reshape(len(rows), skel.n_bones, 3)
    out = []
    for i, c in enumerate(anim.constraints):
        slip = 0.0
        if ends is not None and i in anchors:
            inside = (frames[rows] >= c.frames[0]) & (frames[rows] <= c.frames[1])
            if inside.any():
                d = ends[inside, skel.index(c.bone)] - anchors[i].target
                slip = float(np.sqrt((d * d).sum(axis=1)).max())
        out.append(Slip(i, c.kind.value, c.bone, c.frames, slip))
    return tuple(out)
