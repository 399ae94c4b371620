"""The two-bone limb solve in closed form (numpy only; the solver class is
:mod:`ikpose.solvers.two_bone`).

From the current pose's FK: the upper joint ``P`` (hip, shoulder), the middle joint ``M``
(knee, elbow) and the point ``X`` that must reach the target (the goal bone's end; with an
orientation goal on the ankle or wrist, that joint, the target moved back by the turned
offset). The triangle ``P-M-X`` is the actual one (``X`` may lie off the lower bone's axis).

1. **Middle joint**: the lower joint's dofs turn ``X`` about ``M`` until ``|X - P|`` is the
   target's distance (clamped to what the limb reaches). A one-dof hinge about any axis
   ``k``: ``|X - P|^2 = A + B cos d + C sin d`` in the hinge's change ``d``, solved exactly
   (both roots, each put inside the limits by whole turns, else clamped). More dofs: the
   law of cosines about the bend plane's normal, mapped onto the dofs by the exact Euler
   decomposition in their axis order (three dofs) or the best fit (fewer), clamped.
2. **Swivel and swing**: the upper joint turns ``X`` onto the line to the target (the
   shortest turn), then about that line by the swivel: the pole's (the plane of the pole
   term's three points contains the pole point, the middle joint on its side: a sinusoid
   in the swivel, solved exactly), else the one that keeps the knee's side. The turn is
   mapped onto the upper joint's dofs the same way.

Each candidate (hinge root x swivel) is scored: distance to the target first, then the pole's
side, then the change of the dofs; the first candidate that is exact and within its limits is
taken at once.
"""

from __future__ import annotations

import math

import numpy as np

from ikpose.core.mirror_fit import fit_angles
from ikpose.core.rotations import rotation_about
from ikpose.solvers.two_bone_plan import Joint, LimbPlan

_TWO_PI = 2.0 * math.pi


def rot(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation ``(3, 3)`` by ``angle`` about unit ``axis`` (Rodrigues)."""
    x, y, z = axis
    c, s = math.cos(angle), math.sin(angle)
    t = 1.0 - c
    return np.array([[c + x * x * t, x * y * t - z * s, x * z * t + y * s],
                     [y * x * t + z * s, c + y * y * t, y * z * t - x * s],
                     [z * x * t - y * s, z * y * t + x * s, c + z * z * t]])


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a x b`` for two ``(3,)`` vectors (np.cross costs more than the arithmetic)."""
    a0, a1, a2 = a
    b0, b1, b2 = b
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def _unit(v: np.ndarray) -> tuple[np.ndarray, float]:
    n = math.sqrt(float(v @ v))
    return (v / n if n > 0.0 else v), n


def align(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The shortest rotation taking unit ``a`` to unit ``b``."""
    axis = cross(a, b)
    s = math.sqrt(float(axis @ axis))
    c = float(a @ b)
    if s < 1e-12:
        if c > 0.0:
            return np.eye(3)
        perp = cross(a, np.eye(3)[int(np.argmin(np.abs(a)))])
        return rot(_unit(perp)[0], math.pi)
    return rot(axis / s, math.atan2(s, c))


def _perp(v: np.ndarray, d: np.ndarray) -> np.ndarray:
    return v - float(v @ d) * d


def local_matrix(joint: Joint, t: np.ndarray) -> np.ndarray:
    """The joint's local rotation ``C M C^-1`` for its dof values ``t (k,)``."""
    out = np.eye(3)
    for s in range(joint.n):
        out = rot(joint.slot_axes[s], float(t[s])) @ out
    return out


def _into_limits(t: float, lo: float, hi: float, ref: float) -> float:
    """``t`` plus the whole turns that put it inside ``[lo, hi]`` (nearest ``ref`` if
    several do), else clamped to the nearer side."""
    best, cost = t, math.inf
    for k in (-2, -1, 0, 1, 2):
        v = t + k * _TWO_PI
        viol = max(lo - v, 0.0) + max(v - hi, 0.0)
        c = viol * 1e6 + abs(v - ref)
        if c < cost:
            best, cost = v, c
    return min(max(best, lo), hi)


def _branch_cost(t, joint: Joint, ref) -> tuple[list, float]:
    out, cost = [], 0.0
    for s in range(3):
        lo, hi = float(joint.lo[s]), float(joint.hi[s])
        best, bc = t[s], math.inf
        for k in (-1, 0, 1):
            v = t[s] + k * _TWO_PI
            c = (max(lo - v, 0.0) + max(v - hi, 0.0)) * 1e6 + abs(v - ref[s])
            if c < bc:
                best, bc = v, c
        out.append(min(max(best, lo), hi))
        cost += bc
    return out, cost


def _euler3(m, axes, ref, joint: Joint) -> list:
    """The exact decomposition ``m = R_c R_b R_a`` (scalars; the branch and turns by the
    limits, then nearest ``ref``), clamped. At gimbal lock the last angle keeps ``ref``'s."""
    a, b, c = axes
    sign = 1.0 if (a, b, c) in ((0, 1, 2), (1, 2, 0), (2, 0, 1)) else -1.0
    cos_b = math.hypot(m[c][b], m[c][c])
    beta = math.atan2(-sign * m[c][a], cos_b)
    if cos_b < 1e-9:
        gamma = float(ref[2])
        rest = (rotation_about(b, beta).T @ rotation_about(c, gamma).T @ np.asarray(m))
        i, j = (a + 1) % 3, (a + 2) % 3
        alpha = math.atan2(rest[j, i] - rest[i, j], rest[i, i] + rest[j, j])
        return _branch_cost([alpha, beta, gamma], joint, ref)[0]
    alpha = math.atan2(sign * m[c][b], m[c][c])
    gamma = math.atan2(sign * m[b][a], m[a][a])
    one, c1 = _branch_cost([alpha, beta, gamma], joint, ref)
    two, c2 = _branch_cost([alpha + math.pi, math.pi - beta, gamma + math.pi], joint, ref)
    return one if c1 <= c2 else two


def fit_joint(joint: Joint, c_local: np.ndarray, ref: np.ndarray, C: np.ndarray) -> np.ndarray:
    """Dof values ``(k,)`` whose local rotation is ``c_local`` (exact for three distinct axes,
    else the best fit), the branch and turns chosen by the limits and ``ref``; clamped; locked
    dofs keep ``ref``."""
    m = C.T @ c_local @ C
    axes = joint.axes
    if joint.n == 3 and len(set(axes)) == 3:
        t = np.array(_euler3(m.tolist(), axes, ref.tolist(), joint))
    elif joint.n == 1:
        i, j = (axes[0] + 1) % 3, (axes[0] + 2) % 3
        v = math.atan2(m[j, i] - m[i, j], m[i, i] + m[j, j])
        t = np.array([_into_limits(v, float(joint.lo[0]), float(joint.hi[0]), float(ref[0]))])
    else:
        t, _ = fit_angles(m, axes, ref, joint.lo, joint.hi)
        t = np.clip(t, joint.lo, joint.hi)
    return np.where(joint.free, t, ref) if not joint.all_free else t


def _sinusoid_roots(A: float, B: float, Cc: float, target: float) -> tuple[list[float], bool]:
    """Angles ``d`` with ``A + B cos d + C sin d = target`` (two roots), or the nearest
    extreme when none (second value False)."""
    R = math.hypot(B, Cc)
    phi = math.atan2(Cc, B)
    if R < 1e-300:
        return [0.0], abs(A - target) < 1e-12
    x = (target - A) / R
    if x >= 1.0:
        return [phi], x <= 1.0 + 1e-12
    if x <= -1.0:
        return [phi + math.pi], x >= -1.0 - 1e-12
    a = math.acos(x)
    return [phi + a, phi - a], True


class Frame:
    """The limb's points and frames in the start pose's FK (world)."""

    def __init__(self, skel, fk, lp: LimbPlan, q: np.ndarray):
        self.skel, self.lp = skel, lp
        R, S, E = fk.R_world, fk.starts, fk.ends
        up, low = lp.upper.bone, lp.lower.bone
        self.P, self.M = S[up], S[low]
        self.A_u, self.A_l = R[up], R[low]
        self.A_pu, self.A_pl = R[int(skel.parents[up])], R[int(skel.parents[low])]
        self.t_u, self.t_l = q[lp.upper.dofs], q[lp.lower.dofs]
        self.axes_l = fk.axes[lp.lower.dofs]
        self.E = E[lp.bone]
        self.end = lp.end_joint
        if self.end is not None:
            eb = self.end.bone
            self.J, self.A_e, self.A_pe = S[eb], R[eb], R[int(skel.parents[eb])]
            self.t_e = q[self.end.dofs]
            self.through_end = eb in set(int(x) for x in skel.chain(lp.bone))
            self.offset = self.A_e.T @ (self.E - self.J)  # the effector in the end bone's frame
        if lp.pole >= 0:
            self.X_m, self.W = E[lp.pole_mid], E[lp.pole_end]
            self.mid_below = low in set(int(x) for x in skel.chain(lp.pole_mid))
            self.end_below = low in set(int(x) for x in skel.chain(lp.pole_end))


def lower_candidates(fr: Frame, X: np.ndarray, dist: float) -> list[tuple[np.ndarray, np.ndarray, bool]]:
    """``(lower dof values, world turn about M, exact)`` that bring ``|X - P|`` to ``dist``."""
    joint = fr.lp.lower
    u, v = fr.M - fr.P, X - fr.M
    out = []
    free = np.flatnonzero(joint.free)
    if joint.n == 1 or len(free) == 1:
        s = int(free[0])
        k = fr.axes_l[s] / max(np.linalg.norm(fr.axes_l[s]), 1e-300)
        uk, vk = float(u @ k), float(v @ k)
        A = float(u @ u + v @ v) + 2.0 * uk * vk
        B = 2.0 * (float(u @ v) - uk * vk)
        Cc = 2.0 * float(u @ cross(k, v))
        roots, ok = _sinusoid_roots(A, B, Cc, dist * dist)
        for d in roots:
            t = fr.t_l.copy()
            t[s] = _into_limits(float(t[s]) + d, float(joint.lo[s]), float(joint.hi[s]), float(t[s]))
            out.append((t, rot(k, float(t[s] - fr.t_l[s])), ok and abs(t[s] - fr.t_l[s] - d) % _TWO_PI < 1e-9))
        return out
    a, b = math.sqrt(float(u @ u)), math.sqrt(float(v @ v))
    n, s = _unit(cross(u, v))
    g0 = math.atan2(s, float(u @ v))  # 0: straight
    cosg = (dist * dist - a * a - b * b) / max(2.0 * a * b, 1e-300)
    g = math.acos(min(1.0, max(-1.0, cosg)))
    if s < 1e-9 * max(a * b, 1e-300):  # straight: bend about the dof axis most across the limb
        uu = u / max(a, 1e-300)
        across = [fr.axes_l[j] - float(fr.axes_l[j] @ uu) * uu for j in free]
        n = _unit(max(across, key=lambda w: float(w @ w)))[0]
        g0 = 0.0
    C = fr.skel.C[joint.bone]
    for bend in (g, -g):
        t = fit_joint(joint, fr.A_pl.T @ rot(n, bend - g0) @ fr.A_l, fr.t_l, C)
        out.append((t, fr.A_pl @ local_matrix(joint, t) @ fr.A_l.T, True))
        if g < 1e-12:
            break
    return out


def _signed(a: np.ndarray, b: np.ndarray, d: np.ndarray) -> float:
    """The angle turning ``a`` to ``b`` about unit ``d`` (both across ``d``)."""
    return math.atan2(float(d @ cross(a, b)), float(a @ b))


def pole_cost(m: np.ndarray, w: np.ndarray, p: np.ndarray) -> float:
    """The pole term's error (radians): the angle between the middle point's and the pole's
    directions across the line ``0 -> w`` (all relative to the upper joint)."""
    wl, n = _unit(w)
    if n < 1e-300:
        return 0.0
    a, na = _unit(_perp(m, wl))
    b, nb = _unit(_perp(p, wl))
    if na < 1e-9 * n or nb < 1e-300:
        return 0.0  # straight: no plane (the pole term fades out too)
    return math.acos(min(1.0, max(-1.0, float(a @ b))))


def pole_swivel(d: np.ndarray, m1: np.ndarray, w1: np.ndarray, p: np.ndarray) -> float:
    """The turn about ``d`` that puts the pole ``p`` in the plane of ``0, m1, w1`` with the
    middle point on its side (a sinusoid in the turn: exact); else the plane through ``d``
    and the pole (Maya's rotate plane)."""
    n1 = cross(m1, w1)
    nd, dp = float(n1 @ d), float(d @ p)
    alpha = nd * dp
    roots, ok = _sinusoid_roots(alpha, float(n1 @ p) - alpha, -float(n1 @ cross(d, p)), 0.0)
    simple = _signed(_perp(m1, d), _perp(p, d), d)
    if not ok:
        return simple
    best = min(roots, key=lambda r: pole_cost(rot(d, r) @ m1, rot(d, r) @ w1, p))
    return best if pole_cost(rot(d, best) @ m1, rot(d, best) @ w1, p) < 1e-6 else simple


class Placed:
    """One candidate: dof values ``t_u``, ``t_l``, the world turns of the upper joint ``Q``
    (about ``P``) and the lower joint ``turn`` (about ``M``), the distance ``error`` of the
    placed point to its target, ``short`` (the middle joint could not give the distance: out
    of reach within the limits), ``pole`` (the pole's error, radians) and ``change``."""

    __slots__ = ("t_u", "t_l", "Q", "turn", "error", "short", "pole", "change", "psi")

    def key(self, tol: float) -> tuple:
        return (max(self.error - tol, 0.0), round(self.pole, 6), self.change)


#: swivels tried when none of the preferred ones fits the upper joint's limits
SCAN = 36


def _place_one(fr: Frame, X, Tx, dist, t_l, turn, psi_kind, pole_p, tol) -> Placed:
    lp = fr.lp
    m = fr.M - fr.P
    x = fr.M + turn @ (X - fr.M) - fr.P
    d, nt = _unit(Tx - fr.P)
    if nt < 1e-300:
        d = _unit(x)[0]
    Q0 = align(_unit(x)[0], d)
    psi = psi_kind if isinstance(psi_kind, float) else 0.0
    if psi_kind == "pole":
        m1 = Q0 @ ((fr.M + turn @ (fr.X_m - fr.M) if fr.mid_below else fr.X_m) - fr.P)
        w1 = Q0 @ ((fr.M + turn @ (fr.W - fr.M) if fr.end_below else fr.W) - fr.P)
        psi = pole_swivel(d, m1, w1, pole_p)
    elif psi_kind == "keep":
        x0 = _unit(X - fr.P)[0]
        s0 = _perp(m, x0)
        s_star, ns = _unit(_perp(s0, d))
        s1, n1 = _unit(_perp(Q0 @ m, d))
        if ns > 1e-9 * math.sqrt(float(m @ m)) and n1 > 1e-9 * math.sqrt(float(m @ m)):
            psi = _signed(s1, s_star, d)
    Q = rot(d, psi) @ Q0
    C = fr.skel.C[lp.upper.bone]
    t_u = fit_joint(lp.upper, fr.A_pu.T @ Q @ fr.A_u, fr.t_u, C)
    Q_ach = fr.A_pu @ local_matrix(lp.upper, t_u) @ fr.A_u.T
    out = Placed()
    out.t_u, out.t_l, out.Q, out.turn, out.psi = t_u, t_l, Q_ach, turn, psi
    xf = Q_ach @ x
    out.error = math.sqrt(float((fr.P + xf - Tx) @ (fr.P + xf - Tx)))
    out.short = abs(math.sqrt(float(x @ x)) - dist) > tol
    out.pole = 0.0
    if lp.pole >= 0:
        mm = Q_ach @ ((fr.M + turn @ (fr.X_m - fr.M) if fr.mid_below else fr.X_m) - fr.P)
        ww = Q_ach @ ((fr.M + turn @ (fr.W - fr.M) if fr.end_below else fr.W) - fr.P)
        out.pole = pole_cost(mm, ww, pole_p)
    out.change = float(np.sum(np.abs(t_u - fr.t_u)) + np.sum(np.abs(t_l - fr.t_l)))
    return out


def _short_side(joint: Joint, t: np.ndarray) -> float:
    """How far ``t`` lies on the short side of the joint's ranges (0 on the long side)."""
    out = 0.0
    for s in range(joint.n):
        lo, hi = float(joint.lo[s]), float(joint.hi[s])
        if math.isfinite(lo) and math.isfinite(hi) and lo < 0.0 < hi:
            v = float(t[s])
            if (hi >= -lo and v < 0.0) or (hi < -lo and v > 0.0):
                out += abs(v)
    return out


def place(fr: Frame, X: np.ndarray, Tx: np.ndarray, pole_p: np.ndarray | None, tol: float) -> Placed:
    """The best candidate placing point ``X`` (on the lower segment's side) at ``Tx``."""
    dist = math.sqrt(float((Tx - fr.P) @ (Tx - fr.P)))
    lows = lower_candidates(fr, X, dist)
    lows.sort(key=lambda c: (round(float(np.sum(np.abs(c[0] - fr.t_l))), 9), _short_side(fr.lp.lower, c[0])))
    kinds = (("pole",) if pole_p is not None else ()) + ("keep", "none")
    best: Placed | None = None
    for t_l, turn, _ in lows:
        for kind in kinds:
            c = _place_one(fr, X, Tx, dist, t_l, turn, kind, pole_p, tol)
            if c.error <= tol and c.pole < 1e-6 and best is None:
                return c
            if best is None or c.key(tol) < best.key(tol):
                best = c
    assert best is not None  # lower_candidates gives at least one candidate, and kinds is never empty
    if best.error > tol:  # the upper joint's limits: scan the swivel, then refine the best
        for t_l, turn, exact in lows:
            if not exact and not best.short:
                continue
            step = _TWO_PI / SCAN
            here = max((_place_one(fr, X, Tx, dist, t_l, turn, (k - SCAN // 2) * step, pole_p, tol)
                        for k in range(SCAN)), key=lambda c: tuple(-x for x in c.key(tol)))
            psi = here.psi
            for _ in range(12):
                step *= 0.5
                for cand in (psi - step, psi + step):
                    c = _place_one(fr, X, Tx, dist, t_l, turn, cand, pole_p, tol)
                    if c.key(tol) < here.key(tol):
                        here, psi = c, cand
                if here.error <= tol:
                    break
            if here.key(tol) < best.key(tol):
                best = here
            if best.error <= tol:
                break
    return best


def solve_limb(skel, fk, lp: LimbPlan, q: np.ndarray, target: np.ndarray, pole_p, R_target, tol: float):
    """Write the limb's dofs into ``q`` for the position ``target`` (and the orientation
    ``R_target (3, 3)`` of the end bone, the pole point ``pole_p``, both optional); returns
    whether the target lay out of the limb's reach (within its limits)."""
    fr = Frame(skel, fk, lp, q)
    end = fr.end
    through = end is not None and R_target is not None and fr.through_end
    X = fr.J if through else fr.E
    Tx = target - R_target @ fr.offset if through else np.asarray(target, dtype=float)
    for _ in range(3 if through else 1):
        c = place(fr, X, Tx, pole_p, tol)
        if end is None:
            break
        A_pe = c.Q @ c.turn @ fr.A_pe
        t_e = fit_joint(end, A_pe.T @ R_target, fr.t_e, skel.C[end.bone])
        q[end.dofs] = t_e
        if not through:
            break
        R_e = A_pe @ local_matrix(end, t_e)
        Tx = target - R_e @ fr.offset
        J = fr.P + c.Q @ (fr.M + c.turn @ (fr.J - fr.M) - fr.P)
        if math.sqrt(float((J + R_e @ fr.offset - target) @ (J + R_e @ fr.offset - target))) <= tol:
            break
    q[lp.upper.dofs] = c.t_u
    q[lp.lower.dofs] = c.t_l
    return c.short
