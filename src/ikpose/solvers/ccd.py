"""Cyclic coordinate descent (``ccd``), ASF joints as successive hinges.

One iteration is one sweep over the active dofs from the effector end toward the root: bones
in descending topological index (every bone after all its descendants), and within a bone
its ``l`` dof, rotation slots 0 (applied first), 1, 2, then ``tx ty tz``. Each dof is a hinge about its current world axis ``a`` through
its bone's start ``p``. With that order no update changes the axis or pivot of a dof still to
be visited, so axes and pivots come from one kinematics evaluation per sweep and only the
effector points are rotated along (plain Python floats: far cheaper than numpy for these
tiny updates).

Several goals: for each hinge, the angle minimising the weighted sum of squared distances of
*all goals downstream of it* (pins included) is exact in closed form:
``phi = atan2(sum_j w_j a . (r_j x t_j), sum_j w_j (r_j . t_j - (a . r_j)(a . t_j)))`` with
``r_j = e_j - p`` and ``t_j = target_j - p``. With one goal this is the textbook CCD rotation
(joint-to-effector turned toward joint-to-target, projected on the hinge plane).

Each update is clipped to ``max_angle`` (if set) and then into the dof's limits, so limits
hold after every update. Root translation, if active, moves by the weighted mean residual
after each sweep.
"""

from __future__ import annotations

import math

import numpy as np

from ikpose.core.skeleton import DofKind
from ikpose.solvers.base import Solver


class CCDSolver(Solver):
    name = "ccd"

    def _plan(self, problem):
        return problem.memo("ccd_plan", lambda: self._build_plan(problem))

    @staticmethod
    def _build_plan(problem):
        skel = problem.skeleton
        lay = skel.layout
        act = problem.active
        # within a bone: its l (stretch) dof first, since its axis is the bone's direction,
        # which the bone's own rotations change; then the rotations (pivot: the bone's
        # start); then tx ty tz, which move that start but keep their axes (parent frame)
        slot = [int(np.flatnonzero(lay.rot_slot_dof[lay.bone[d]] == d)[0]) if lay.kind[d] <= 2
                else (-1 if lay.kind[d] == int(DofKind.L) else 3) for d in act]
        order = sorted(range(len(act)), key=lambda i: (-int(lay.bone[act[i]]), slot[i]))
        moves = problem.model.moves  # (g, k)
        goals_of = [tuple(int(j) for j in np.flatnonzero(moves[:, i])) for i in range(len(act))]
        rot = [bool(lay.kind[d] <= 2) for d in act]
        return order, goals_of, rot

    def iterate(self, problem, q, st):
        order, goals_of, rot = self._plan(problem)
        s = problem.settings
        E, axes, pivots = problem.model.axes_pivots(q)
        e = E.tolist()
        A = axes.tolist()
        P = pivots.tolist()
        T = problem.targets.tolist()
        W = problem.weights.tolist()
        lo = problem.lower.tolist()
        hi = problem.upper.tolist()
        k = len(problem.active)
        x = q[problem.unknowns].tolist()
        max_angle = s.max_angle
        atan2, cos, sin = math.atan2, math.cos, math.sin
        for i in order:
            gl = goals_of[i]
            if not gl:
                continue
            ax, ay, az = A[i]
            px, py, pz = P[i]
            if not rot[i]:
                # translation / length dof: move along the axis by the weighted mean projection
                num = den = 0.0
                for j in gl:
                    ej, tj, w = e[j], T[j], W[j]
                    num += w * (ax * (tj[0] - ej[0]) + ay * (tj[1] - ej[1]) + az * (tj[2] - ej[2]))
                    den += w
                new = min(max(x[i] + num / den, lo[i]), hi[i])
                dlt = new - x[i]
                x[i] = new
                for j in gl:
                    ej = e[j]
                    e[j] = [ej[0] + dlt * ax, ej[1] + dlt * ay, ej[2] + dlt * az]
                continue
            num = den = 0.0
            for j in gl:
                ej, tj, w = e[j], T[j], W[j]
                rx, ry, rz = ej[0] - px, ej[1] - py, ej[2] - pz
                tx, ty, tz = tj[0] - px, tj[1] - py, tj[2] - pz
                ar = ax * rx + ay * ry + az * rz
                at = ax * tx + ay * ty + az * tz
                den += w * (rx * tx + ry * ty + rz * tz - ar * at)
                num += w * (ax * (ry * tz - rz * ty) + ay * (rz * tx - rx * tz) + az * (rx * ty - ry * tx))
            if num == 0.0:
                continue
            phi = atan2(num, den)
            if max_angle is not None:
                phi = max(-max_angle, min(max_angle, phi))
            old = x[i]
            new = min(max(old + phi, lo[i]), hi[i])
            phi = new - old
            if phi == 0.0:
                continue
            x[i] = new
            c, sn = cos(phi), sin(phi)
            c1 = 1.0 - c
            for j in gl:
                ej = e[j]
                vx, vy, vz = ej[0] - px, ej[1] - py, ej[2] - pz
                av = (ax * vx + ay * vy + az * vz) * c1
                e[j] = [
                    px + vx * c + (ay * vz - az * vy) * sn + ax * av,
                    py + vy * c + (az * vx - ax * vz) * sn + ay * av,
                    pz + vz * c + (ax * vy - ay * vx) * sn + az * av,
                ]
        if problem.model.root_translation:
            sw = sum(W)
            for c3 in range(3):
                shift = sum(W[j] * (T[j][c3] - e[j][c3]) for j in range(len(W))) / sw
                x[k + c3] = x[k + c3] + shift
                for j in range(len(W)):
                    e[j][c3] += shift
        qn = q.copy()
        qn[problem.unknowns] = x
        return qn, np.array(e)
