"""What the two-bone solver needs to know about a problem, worked out once per compiled
problem (:meth:`IKProblem.memo`): which limb each goal is on, its upper and lower segment
(:func:`ikpose.core.limbs.limb_segments`), the joints' rotation dofs in the order they are
applied, their limits (the problem's, so ``bounds`` count) and the goal terms of each limb.

A problem it cannot take raises :class:`~ikpose.errors.IKInputError` naming the bone.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ikpose.core.limbs import limb_of, limb_segments
from ikpose.errors import IKInputError
from ikpose.solvers.goals import Orientation, Pole, Position, Posture


@dataclass(frozen=True, eq=False)
class Joint:
    """One bone's rotation dofs: ``bone``, ``dofs (k,)`` in slot order (applied first
    first), ``axes`` their axis indices in the bone's ``C`` frame, ``slot_axes (k, 3)`` their
    rest-frame axes ``C e_k``, ``lo``/``hi (k,)`` limits, ``free (k,)`` whether the problem
    lets each move (locked dofs keep their value)."""

    bone: int
    dofs: np.ndarray
    axes: tuple
    slot_axes: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    free: np.ndarray

    @property
    def n(self) -> int:
        return len(self.dofs)

    @property
    def all_free(self) -> bool:
        return bool(np.all(self.free))


@dataclass(frozen=True, eq=False)
class LimbPlan:
    """One limb's solve: ``name`` (``"left leg"``), the ``upper``/``lower`` joints, the
    position term ``goal`` (index among the problem's terms) on ``bone``, an optional
    orientation term ``orient`` on ``end`` with its ``end_joint``, an optional ``pole`` term
    (``pole_mid``, ``pole_end``: the bones whose ends are the pole's middle point and the
    end of its line), the ``parent`` bones of the upper, lower and end bones."""

    name: str
    upper: Joint
    lower: Joint
    goal: int
    bone: int
    orient: int = -1
    end: int = -1
    end_joint: Joint | None = None
    pole: int = -1
    pole_mid: int = -1
    pole_end: int = -1

    @property
    def dofs(self) -> np.ndarray:
        parts = [self.upper.dofs, self.lower.dofs] + ([self.end_joint.dofs] if self.end_joint is not None else [])
        return np.concatenate(parts)


def _joint(problem, b: int) -> Joint:
    skel = problem.skeleton
    lay = skel.layout
    dofs = [int(d) for d in lay.rot_slot_dof[b] if d >= 0]
    index = {int(u): j for j, u in enumerate(problem.unknowns)}
    lo = np.array([problem.lower[index[d]] if d in index else skel.limits[d, 0] for d in dofs], dtype=float)
    hi = np.array([problem.upper[index[d]] if d in index else skel.limits[d, 1] for d in dofs], dtype=float)
    free = np.array([d in index for d in dofs], dtype=bool)
    axes = tuple(int(lay.kind[d]) % 3 for d in dofs)
    return Joint(b, np.asarray(dofs, dtype=np.int64), axes, np.array(lay.rot_slot_axis[b, :len(dofs)]), lo, hi, free)


def _dof_span(skel, bone: int) -> tuple[int, int]:
    sl = skel.dof_slice(bone)
    return sl.start, sl.stop


def _below(skel, bone: int, above: int) -> bool:
    """Whether ``bone`` is ``above`` or hangs below it."""
    return above in set(int(x) for x in skel.chain(bone))


def plan(problem) -> tuple[LimbPlan, ...]:
    """The limbs of ``problem`` and their terms; IKInputError for a problem two-bone cannot
    take (a goal off the legs and arms, above a knee or elbow, a chain that does not reach
    the hip or shoulder, two position goals on one limb, a pole or orientation without a
    position goal on its limb, an aim goal)."""
    skel = problem.skeleton
    names = skel.names
    found: dict[tuple, dict] = {}
    poles = []
    for t, g in enumerate(problem.terms):
        bones = problem.model.term_bones[t]
        b = int(bones[0])
        if isinstance(g, Posture):
            continue
        if not isinstance(g, (Position, Orientation, Pole)):
            raise IKInputError(f"two-bone cannot solve {type(g).__name__.lower()} goals ({names[b]}); use dls or sdls")
        limb = limb_of(skel, b)
        if limb is None or limb.kind not in ("leg", "arm"):
            raise IKInputError(f"two-bone solves legs and arms only: {names[b]} is not at or below a knee or elbow "
                               "(use dls for the spine, the head or the root)")
        seg = limb_segments(skel, limb)
        if seg is None:
            raise IKInputError(f"two-bone: the {limb.name} of {names[b]} has no upper and lower segment")
        upper, lower = seg
        if not _below(skel, b, lower):
            raise IKInputError(f"two-bone: {names[b]} is above the {limb.name}'s lower segment {names[lower]}")
        entry = found.setdefault((limb.effector, limb.junction), {"limb": limb, "seg": seg})
        if isinstance(g, Pole):
            poles.append((t, g, bones, entry))
            continue
        moving = set(int(x) for x in g.moving_bones(skel, bones, problem.settings.chain_length))
        if upper not in moving:
            raise IKInputError(f"two-bone: the chain of {names[b]} does not reach {names[upper]}, the {limb.name}'s "
                               "upper segment (give it chain 'limb' or longer)")
        own = set(int(x) for x in limb.chain)
        active = set(int(d) for d in problem.active)
        beyond = [x for x in sorted(moving - own) if any(d in active for d in range(*_dof_span(skel, x)))]
        if beyond:
            raise IKInputError(f"two-bone moves a leg or an arm only: the chain of {names[b]} runs on to "
                               f"{names[beyond[0]]} (give it chain 'limb', or use dls for a longer chain)")
        kind = "position" if isinstance(g, Position) else "orientation"
        if kind in entry:
            other = names[int(problem.model.term_bones[entry[kind]][0])]
            raise IKInputError(f"two-bone takes one {kind} goal per limb: {names[b]} and {other} are both on the "
                               f"{limb.name}")
        entry[kind] = t
    for t, g, bones, entry in poles:
        chain = g.limb_bones(skel, tuple(int(x) for x in bones))
        upper = entry["seg"][0]
        if chain[-1] != upper:
            raise IKInputError(f"two-bone: the pole of {names[int(bones[0])]} must run from {names[upper]}, the "
                               f"{entry['limb'].name}'s upper segment, not from {names[chain[-1]]}")
        if "pole" in entry:
            raise IKInputError(f"two-bone takes one pole per limb: the {entry['limb'].name} has two")
        mid = chain[len(chain) // 2] if len(chain) > 2 else chain[-1]
        entry["pole"] = (t, int(mid), int(chain[0]))
    out = []
    for entry in found.values():
        limb, (upper, lower) = entry["limb"], entry["seg"]
        if "position" not in entry:
            what = "an orientation" if "orientation" in entry else "a pole"
            raise IKInputError(f"two-bone: the {limb.name} has {what} goal but no position goal (two-bone places a "
                               "limb's end; add one, or use dls)")
        goal = entry["position"]
        bone = int(problem.model.term_bones[goal][0])
        up, low = _joint(problem, upper), _joint(problem, lower)
        for j in (up, low):
            if not np.any(j.free):
                raise IKInputError(f"two-bone: {names[j.bone]} has no rotation dof free to move (the {limb.name} "
                                   "cannot bend)")
        kw = {}
        if "orientation" in entry:
            t = entry["orientation"]
            end = int(problem.model.term_bones[t][0])
            ej = _end_joint(problem, end, lower, bone, limb.name)
            kw.update(orient=t, end=end, end_joint=ej)
        if "pole" in entry:
            t, mid, pend = entry["pole"]
            kw.update(pole=t, pole_mid=mid, pole_end=pend)
        out.append(LimbPlan(limb.name, up, low, goal, bone, **kw))
    return tuple(out)


def _end_joint(problem, end: int, lower: int, bone: int, limb: str) -> Joint:
    """The joint an orientation goal on ``end`` sets: ``end``'s own rotation dofs, else the
    nearest bone above it, below ``lower``, that has some."""
    skel = problem.skeleton
    names = skel.names
    if end == lower:
        raise IKInputError(f"two-bone: an orientation goal on {names[end]}, the {limb}'s lower segment, cannot be met "
                           "apart from its position (put it on the bone below: the wrist or the ankle)")
    for b in skel.chain(end):
        b = int(b)
        if b == lower:
            break
        j = _joint(problem, b)
        if j.n and np.any(j.free):
            if not (_below(skel, bone, b) or _below(skel, b, bone)):
                raise IKInputError(f"two-bone: the orientation goal on {names[end]} and the position goal on "
                                   f"{names[bone]} are on different branches of the {limb}")
            return j
    raise IKInputError(f"two-bone: nothing between {names[lower]} and {names[end]} can turn to meet the orientation "
                       f"goal on {names[end]}")
