"""The animation's frames before its constraints: keys interpolated, over the base clip or not.

Each state entry (a dof or a root coordinate) follows the keys that hold its bone (a whole
pose key holds every bone; a key of some bones holds only theirs); an entry no key holds
keeps the base's value, or the rest pose's without a base.

- **Without a base** the keys' values are interpolated (:mod:`ikpose.anim.curves`).
- **With a base** (a layered edit) each key's *edit* ``key - base`` at its frame (per dof
  value: a rotation offset in the dof's own angle, a root offset) is interpolated between
  the keys and eases to nothing over the first key's ``blend`` frames before it and the last
  key's ``blend`` frames after it; the frame is ``base + edit``. Frames outside every edit's
  reach are the base's own values, bit for bit (they are copied, not recomputed); key frames
  are the keys' values exactly. An edited value is kept within the limits widened to the
  base's own value (the base may sit outside its skeleton's limits; the edit never adds to that).

A rotation dof without limits (the root's turn, a free joint) moves the short way round: its
keys are unwrapped along the timeline (170 then -170 degrees passes 180, not 0) and an edit of
one is taken within half a turn.
"""

from __future__ import annotations

import numpy as np

from ikpose.anim.curves import ease, interpolate
from ikpose.anim.model import Animation, bone_mask


def base_states(anim: Animation, frames: np.ndarray) -> np.ndarray:
    """``(F, n_dofs + 3)``: the base's states at ``frames`` (the rest pose's without a base)."""
    skel = anim.skeleton
    frames = np.asarray(frames, dtype=np.int64)
    if anim.base is None:
        rest = skel.rest_pose()
        q = np.concatenate([np.asarray(rest.dofs, float), np.asarray(rest.root_translation, float)])
        return np.repeat(q[None], len(frames), axis=0)
    k = frames - int(anim.base.frame_numbers[0])
    p = anim.base.poses
    return np.concatenate([np.asarray(p.dofs, float)[k], np.asarray(p.root_translation, float)[k]], axis=1)


def key_groups(anim: Animation) -> list[tuple[np.ndarray, list]]:
    """``[(entries (n,) int, keys)]``: the state entries that share one set of keys."""
    skel = anim.skeleton
    if not anim.keys:
        return []
    masks = np.array([bone_mask(skel, k.bones) for k in anim.keys])  # (K, nq)
    patterns: dict[bytes, list[int]] = {}
    for e in range(masks.shape[1]):
        col = masks[:, e]
        if col.any():
            patterns.setdefault(col.tobytes(), []).append(e)
    out = []
    for pat, entries in patterns.items():
        sel = np.frombuffer(pat, dtype=bool)
        out.append((np.asarray(entries, dtype=np.int64), [k for k, s in zip(anim.keys, sel, strict=True) if s]))
    return out


def _free_turns(skel) -> np.ndarray:
    """``(n_dofs + 3,)`` bool: the rotation dofs without limits on either side."""
    rot = np.asarray(skel.layout.kind) <= 2
    free = rot & ~np.isfinite(skel.limits[:, 0]) & ~np.isfinite(skel.limits[:, 1])
    return np.concatenate([free, np.zeros(3, dtype=bool)])


def evaluate(anim: Animation, frames: np.ndarray | None = None) -> np.ndarray:
    """``(F, n_dofs + 3)``: the states at ``frames`` (default every frame of the range) with
    the keys applied and no constraint."""
    frames = anim.frames if frames is None else np.asarray(frames, dtype=np.int64)
    Q = base_states(anim, frames)
    skel = anim.skeleton
    lo = np.concatenate([skel.limits[:, 0], np.full(3, -np.inf)])
    hi = np.concatenate([skel.limits[:, 1], np.full(3, np.inf)])
    free = _free_turns(skel)
    for entries, keys in key_groups(anim):
        kf = np.array([k.frame for k in keys], dtype=np.int64)
        vals = np.array([k.state[entries] for k in keys])  # (K, n)
        kinds = [k.interpolation for k in keys]
        turns = free[entries]
        if anim.base is None:
            Q[:, entries] = interpolate(kf, vals, kinds, frames)
            if turns.any():  # free turns the short way round between keys; held as keyed outside them
                between = (frames > kf[0]) & (frames < kf[-1])
                cols = entries[turns]
                Q[np.ix_(between, cols)] = interpolate(kf, np.unwrap(vals[:, turns], axis=0), kinds,
                                                       frames[between])
            continue
        start, end = keys[0].frame - keys[0].blend, keys[-1].frame + keys[-1].blend
        touched = (frames >= start) & (frames <= end)
        if not touched.any():
            continue
        f = frames[touched]
        base_k = base_states(anim, kf)[:, entries]
        offset = vals - base_k
        offset[:, turns] = (offset[:, turns] + np.pi) % (2 * np.pi) - np.pi  # within half a turn
        edit = interpolate(kf, offset, kinds, f)  # (n_touched, n)
        w = np.ones(len(f))
        if keys[0].blend > 0:
            w = np.where(f < kf[0], ease((f - start) / keys[0].blend), w)
        if keys[-1].blend > 0:
            w = np.where(f > kf[-1], ease((end - f) / keys[-1].blend), w)
        w = np.where((f < kf[0]) & (keys[0].blend == 0), 0.0, w)
        w = np.where((f > kf[-1]) & (keys[-1].blend == 0), 0.0, w)
        b = Q[np.ix_(touched, entries)]
        v = b + w[:, None] * edit
        v = np.clip(v, np.minimum(lo[entries], b), np.maximum(hi[entries], b))
        Q[np.ix_(touched, entries)] = v
    _exact_keys(anim, frames, Q)
    return Q


def _exact_keys(anim: Animation, frames: np.ndarray, Q: np.ndarray) -> None:
    """Key frames hold their keys' values exactly (the keyed entries)."""
    if not anim.keys:
        return
    pos = {int(f): i for i, f in enumerate(frames)}
    for k in anim.keys:
        i = pos.get(k.frame)
        if i is not None:
            m = bone_mask(anim.skeleton, k.bones)
            Q[i, m] = k.state[m]
