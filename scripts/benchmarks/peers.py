"""Peers of the solver benchmark: ikpy and roboticstoolbox-python's ``ik_LM`` on the same
chain, targets and tolerance (helpers of ``scripts/bench_solvers.py``).

Both are built from the chain as a serial chain of revolute joints, read from ikpose's
public FK at the all-zero pose (every world frame is then the rest frame): joint ``j`` is
dof ``d_j`` turning about the world axis ``FKResult.axes[d_j]`` through the point
``FKResult.pivots[d_j]``, root first, a bone's dofs last-listed first (``dof rx ry rz`` is
``C Rz Ry Rx C^-1``: z is the outermost), and the tool point is the effector's end. A
peer's joint vector is then the chain's dofs themselves, so its start is the rest pose's
and its answer is an ikpose pose. Before timing, :func:`fk_check` compares a peer's FK with
ikpose's at random in-limit poses; a peer that disagrees is not timed.
"""

from __future__ import annotations

import importlib
import math
from dataclasses import dataclass

import numpy as np

import ikpose
from benchmarks.cases import Chain, Outcome, clock

#: a peer's FK must agree with ikpose's to this fraction of the tolerance, else it is not timed
FK_AGREEMENT = 1e-2


@dataclass(frozen=True)
class SerialChain:
    """``order (n,)`` the dof of each joint (root first), ``pivots``/``axes (n, 3)`` at the
    zero pose, ``tip (3,)`` the effector's end there, ``lower``/``upper (n,)`` the limits
    (unlimited: +-2 pi)."""

    order: np.ndarray
    pivots: np.ndarray
    axes: np.ndarray
    tip: np.ndarray
    lower: np.ndarray
    upper: np.ndarray


class PeerUnavailable(Exception):
    """Why a peer cannot run (not installed, chain it cannot model, FK disagrees)."""


def serial_chain(chain: Chain) -> SerialChain:
    """The chain as revolute joints (see module doc); PeerUnavailable for a chain with
    translation or length dofs (the peers here model revolute joints only)."""
    skel = chain.skel
    names = skel.dof_names()
    order = np.asarray(chain.dofs[::-1], dtype=np.int64)  # root first, a bone's last dof first
    bad = [names[d] for d in order if names[d].rsplit(".", 1)[1] not in ("rx", "ry", "rz")]
    if bad:
        raise PeerUnavailable(f"the chain has non-rotation dofs {bad}; the peers are built of revolute joints")
    zero = ikpose.Pose(np.asarray(chain.start.root_translation, dtype=float), np.zeros(skel.n_dofs))
    fk = ikpose.forward_kinematics(skel, zero)
    lim = np.asarray(skel.limits, dtype=float)[order]
    return SerialChain(order, np.asarray(fk.pivots)[order], np.asarray(fk.axes)[order],
                       np.asarray(fk.ends[chain.bone], dtype=float),
                       np.where(np.isfinite(lim[:, 0]), lim[:, 0], -2 * math.pi),
                       np.where(np.isfinite(lim[:, 1]), lim[:, 1], 2 * math.pi))


def ikpose_end(chain: Chain, sc: SerialChain, q: np.ndarray) -> np.ndarray:
    """ikpose's effector end for the peer joint vector ``q (n,)``."""
    dofs = np.array(chain.start.dofs, dtype=float)
    dofs[sc.order] = q
    fk = ikpose.forward_kinematics(chain.skel, ikpose.Pose(np.asarray(chain.start.root_translation, float), dofs))
    return np.asarray(fk.ends[chain.bone])


def fk_check(chain: Chain, sc: SerialChain, peer_end, n: int = 5, seed: int = 99) -> float:
    """Largest distance between ikpose's effector end and ``peer_end(q)`` at ``n`` random
    in-limit poses."""
    rng = np.random.default_rng(seed)
    worst = 0.0
    for _ in range(n):
        q = rng.uniform(np.maximum(sc.lower, -math.pi), np.minimum(sc.upper, math.pi))
        worst = max(worst, float(np.linalg.norm(peer_end(q) - ikpose_end(chain, sc, q))))
    return worst


def _require(module: str) -> str:
    """The version of an installed peer package; PeerUnavailable when it does not import."""
    try:
        return getattr(importlib.import_module(module), "__version__", "?")
    except ImportError as exc:
        raise PeerUnavailable(f"not installed ({exc}); pip install -e '.[bench]'") from None


class _Peer:
    key = ""
    label = ""

    def __init__(self, chain: Chain, sc: SerialChain):
        self.chain = chain
        self.sc = sc
        self.q0 = np.asarray(chain.start.dofs, dtype=float)[self.sc.order]
        self.fk_max_diff = fk_check(chain, self.sc, self.end)
        if not self.fk_max_diff <= FK_AGREEMENT * chain.tolerance:
            raise PeerUnavailable(f"its FK differs from ikpose's by {self.fk_max_diff:.3g} "
                                  f"(more than {FK_AGREEMENT:g} x the tolerance): the comparison would be meaningless")

    def outcome(self, i: int, ms: float, q: np.ndarray, iterations: float = math.nan) -> Outcome:
        """Target ``i``'s outcome, success by ikpose's FK of the answer ``q`` (the same
        yardstick for every peer)."""
        err = float(np.linalg.norm(ikpose_end(self.chain, self.sc, q) - self.chain.targets[i]))
        return Outcome(ms, err <= self.chain.tolerance, iterations, err)


class IkpyPeer(_Peer):
    """ikpy (scipy's least_squares on its own FK); it takes no distance tolerance, so it
    runs with its defaults and success is the final distance."""

    key = "ikpy"

    def __init__(self, chain: Chain):
        self.label = f"ikpy {_require('ikpy')}"
        from ikpy.chain import Chain as IkChain
        from ikpy.link import OriginLink, URDFLink

        sc = serial_chain(chain)
        links, previous = [OriginLink()], np.zeros(3)
        for j in range(len(sc.order)):
            links.append(URDFLink(name=f"j{j}", origin_translation=sc.pivots[j] - previous,
                                  origin_orientation=np.zeros(3), rotation=sc.axes[j],
                                  bounds=(float(sc.lower[j]), float(sc.upper[j]))))
            previous = sc.pivots[j]
        links.append(URDFLink(name="tip", origin_translation=sc.tip - previous, origin_orientation=np.zeros(3),
                              joint_type="fixed"))
        self.ik = IkChain(links, active_links_mask=[False] + [True] * len(sc.order) + [False])
        super().__init__(chain, sc)
        self.init = np.concatenate([[0.0], np.clip(self.q0, sc.lower + 1e-6, sc.upper - 1e-6), [0.0]])

    def end(self, q: np.ndarray) -> np.ndarray:
        return np.asarray(self.ik.forward_kinematics(np.concatenate([[0.0], q, [0.0]]))[:3, 3])

    def solve(self, i: int) -> Outcome:
        target = self.chain.targets[i]
        t0 = clock()
        sol = self.ik.inverse_kinematics(target, initial_position=self.init)
        ms = (clock() - t0) * 1e3
        return self.outcome(i, ms, np.asarray(sol[1:-1]))


def _frame(axis: np.ndarray) -> np.ndarray:
    """A rotation ``(3, 3)`` taking z to ``axis``."""
    z = axis / np.linalg.norm(axis)
    x = np.cross([0.0, 1.0, 0.0] if abs(z[1]) < 0.9 else [1.0, 0.0, 0.0], z)
    x /= np.linalg.norm(x)
    return np.stack([x, np.cross(z, x), z], axis=1)


class RtbPeer(_Peer):
    """roboticstoolbox-python's C++ ``ETS.ik_LM`` (Levenberg-Marquardt) in its best honest
    setup on this chain: position only (``mask``), its tolerance ``E = 0.5 |e|^2 < 0.5 tol^2``
    (the same distance), the same start (the rest pose, inside the limits), its default 30
    iterations x 100 searches, and Sugihara's damping with ``k = 1e-4`` (on the CMU arm it
    was the fastest of Chan's k = 1 .. 1e-4, Wampler's and Sugihara's k = 1e-2 .. 1e-4, at
    100% success). ik_LM has no limits inside its iteration: with ``joint_limits`` it rejects
    an answer outside them and searches again from a random pose (about 10 searches a target
    on the CMU arm), which is where its time goes."""

    key = "rtb-ik_LM"
    joint_limits = True
    method = "sugihara"
    k = 1e-4

    def __init__(self, chain: Chain):
        self.label = f"roboticstoolbox {_require('roboticstoolbox')} ik_LM (limits: reject and search again)"
        from roboticstoolbox import ET

        sc = serial_chain(chain)
        ets, previous, undo = None, np.zeros(3), np.eye(4)
        for j in range(len(sc.order)):
            f = np.eye(4)
            f[:3, :3] = _frame(sc.axes[j])
            f[:3, 3] = sc.pivots[j] - previous
            const = undo @ f
            step = ET.SE3(const) * ET.Rz(jindex=j, qlim=[float(sc.lower[j]), float(sc.upper[j])])
            ets = step if ets is None else ets * step
            undo = np.eye(4)
            undo[:3, :3] = f[:3, :3].T
            previous = sc.pivots[j]
        last = np.eye(4)
        last[:3, 3] = sc.tip - previous
        self.ets = ets * ET.SE3(undo @ last)
        super().__init__(chain, sc)
        self.q0 = np.clip(self.q0, sc.lower, sc.upper)  # ikpose starts from the rest pose clamped into the limits
        self.mask = np.array([1.0, 1.0, 1.0, 0.0, 0.0, 0.0])
        self.goals = []
        for t in chain.targets:
            m = np.eye(4)
            m[:3, 3] = t
            self.goals.append(m)

    def end(self, q: np.ndarray) -> np.ndarray:
        return np.asarray(self.ets.eval(q))[:3, 3]

    def _ik(self, i: int):
        return self.ets.ik_LM(self.goals[i], q0=self.q0, mask=self.mask, joint_limits=self.joint_limits,
                              tol=0.5 * self.chain.tolerance ** 2, k=self.k, method=self.method)

    def solve(self, i: int) -> Outcome:
        t0 = clock()
        sol = self._ik(i)
        ms = (clock() - t0) * 1e3
        return self.outcome(i, ms, np.asarray(sol.q, dtype=float), float(sol.iterations))


class RtbNoLimitsPeer(RtbPeer):
    """:class:`RtbPeer` with ``joint_limits=False``: one search from the start, its answer
    not checked against the limits (the fastest ik_LM can be on this chain; the label says
    how many of its answers keep the limits, from one untimed pass over the targets)."""

    key = "rtb-ik_LM-no-limits"
    joint_limits = False

    def __init__(self, chain: Chain):
        super().__init__(chain)
        sc = self.sc
        inside = [np.all((q >= sc.lower - 1e-9) & (q <= sc.upper + 1e-9))
                  for q in (np.asarray(self._ik(i).q, dtype=float) for i in range(len(chain.targets)))]
        self.inside = float(np.mean(inside)) if inside else math.nan
        self.label = (f"roboticstoolbox {_require('roboticstoolbox')} ik_LM, joint_limits=False "
                      f"({100 * self.inside:.0f}% of its answers inside the limits)")


PEERS = (IkpyPeer, RtbPeer, RtbNoLimitsPeer)


def make_peers(chain: Chain, log) -> tuple[list, dict]:
    """The peers that can run on ``chain`` and, for each, its facts (version, FK check) or
    why it was skipped (printed)."""
    out, facts = [], {}
    for cls in PEERS:
        try:
            p = cls(chain)
        except PeerUnavailable as exc:
            log(f"peer {cls.key}: skipped: {exc}")
            facts[cls.key] = {"skipped": str(exc)}
            continue
        log(f"peer {p.label}: FK agrees with ikpose's to {p.fk_max_diff:.2g} (max over 5 random poses)")
        facts[cls.key] = {"label": p.label, "fk_max_diff": p.fk_max_diff}
        out.append(p)
    return out, facts
