"""Per-bone stiffness: how much the posture pull holds each bone where it was.

The defaults make the trunk stiffer than the limbs, as an animator expects: a hand handle
whose chain reaches the spine bends the arm first and the back only as much as it must.
Stiffness weights the :class:`~ikpose.solvers.goals.Posture` term per dof; 0 leaves a
bone free.
"""

from __future__ import annotations

import numpy as np

from ikpose.core.limbs import junctions, limb_segments, limbs
from ikpose.core.skeleton import Skeleton
from ikpose.errors import IKInputError

#: default stiffness of the trunk (the bones from the root to the highest junction) and the root
TRUNK = 4.0
#: of the neck and head, and of a limb's bones above its upper segment (clavicles, hip joints)
GIRDLE = 2.0
#: of every other bone (the limbs)
LIMB = 1.0


def default_stiffness(skel: Skeleton) -> dict[str, float]:
    """``{bone name: stiffness}`` for every bone with dofs (see the module constants)."""
    out = {skel.names[b]: LIMB for b in range(skel.n_bones)}
    junc = junctions(skel)
    for b in np.flatnonzero(junc):
        for x in skel.chain(int(b)):
            out[skel.names[int(x)]] = TRUNK
    for m in limbs(skel):
        if m.kind == "other":
            for b in m.chain:
                out[skel.names[b]] = GIRDLE
            continue
        seg = limb_segments(skel, m)
        if seg is not None:
            chain = list(m.chain)
            for b in chain[chain.index(seg[0]) + 1:]:
                out[skel.names[b]] = GIRDLE
    start = skel.layout.start
    return {n: v for n, v in out.items() if start[skel.index(n) + 1] > start[skel.index(n)]}


def stiffness_per_dof(skel: Skeleton, overrides: dict | None = None) -> np.ndarray:
    """``(n_dofs,)`` stiffness: the defaults with ``overrides`` ``{bone: value}`` on top."""
    table = default_stiffness(skel)
    for bone, v in (overrides or {}).items():
        try:
            skel.index(bone)
        except Exception:
            raise IKInputError(f"stiffness: no bone {bone!r} in the skeleton") from None
        if not (isinstance(v, (int, float)) and np.isfinite(v) and v >= 0):
            raise IKInputError(f"stiffness of {bone}: must be a number >= 0, not {v!r}")
        table[bone] = float(v)
    out = np.zeros(skel.n_dofs)
    for bone, v in table.items():
        out[skel.dof_slice(bone)] = v
    return out
