"""A problem compiled for the kernels: the bundle of arrays :mod:`ikpose.solvers.kernels` reads.

:class:`ChainModel` holds the skeleton's packed arrays, the bones FK must evaluate (the goal
bones and their ancestors), the ancestry table, the unknowns (active dofs and, optionally,
the three root-translation entries of the state ``q = [dofs, root translation]``) with their
kinds, scales and limits, the packed goal terms, the posture pull, the reach data, CCD's
visiting order and FABRIK's point tree. It also evaluates terms for tests and tools
(:meth:`residual`, :meth:`jacobian`, :meth:`numeric_jacobian`).
"""

from __future__ import annotations

import copy

import numpy as np

from ikpose.core.skeleton import DofKind, Skeleton
from ikpose.errors import IKInputError
from ikpose.solvers.bundle_pack import pack, table_slice
from ikpose.solvers.kernels.layout import N_TF, N_TI, ORIENTATION, POSITION, TABLES, U_LEN, U_ROOT, U_ROT, U_TRANS

#: the most bones a solve takes: the kernels' ancestry table is (bones, bones), 8 bytes an entry
#: in the packed blob (8192 bones: 0.5 GB); a skeleton beyond it is refused in one line
MAX_SOLVER_BONES = 8192
#: table name -> whether it lives in the float blob
_FLOAT_TABLES = {name: np.dtype(dtype) == np.float64 for name, dtype, _shape in TABLES}


def _unknown_kinds(skel: Skeleton, unknowns: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    nd = skel.n_dofs
    bone = np.zeros(len(unknowns), dtype=np.int64)
    kind = np.zeros(len(unknowns), dtype=np.int64)
    for j, u in enumerate(unknowns):
        if u >= nd:
            bone[j], kind[j] = 0, U_ROOT
            continue
        bone[j] = skel.layout.bone[u]
        k = int(skel.layout.kind[u])
        kind[j] = U_ROT if k <= DofKind.RZ else (U_LEN if k == DofKind.L else U_TRANS)
    return bone, kind


class ChainModel:
    """The compiled arrays of one problem (see the module docstring): the blobs ``ib``,
    ``fb`` (written by :mod:`.bundle_pack`, unpacked by :mod:`.kernels.bundle`), and, kept
    apart so a drag or a batch can swap them, the term floats ``t_f (T, 16)`` (targets) and the posture's reference
    ``p_ref (n,)``."""

    def __init__(self, skel: Skeleton, term_rows: list, term_bones: list[tuple[int, ...]], unknowns: np.ndarray,
                 lower: np.ndarray, upper: np.ndarray, *, translation_scale: float, hard, tol, pinned,
                 posture_w: np.ndarray, posture_ref: np.ndarray, reach, inner, top, pairs, pair_len,
                 dims=None, prior=None):
        self.skel = skel
        self.term_bones = [tuple(b) for b in term_bones]
        nb = skel.n_bones
        if nb > MAX_SOLVER_BONES:  # refused before the (nb, nb) table is made: memory, not a kill by the OOM killer
            raise IKInputError(f"{skel.path}: {nb} bones are more than the solvers take ({MAX_SOLVER_BONES}): their "
                               f"ancestry table grows as the square of the bones ({8 * nb * nb / 1e9:.1f} GB here)")
        used = sorted({int(a) for bones in term_bones for b in bones for a in skel.chain(b)} | {0})
        self.order = np.asarray(used, dtype=np.int64)
        anc = np.zeros((nb, nb), dtype=np.uint8)
        for b in used:
            anc[b, skel.chain(b)] = 1
        self.anc = anc
        self.unknowns = np.asarray(unknowns, dtype=np.int64)
        self.unk_bone, self.unk_kind = _unknown_kinds(skel, self.unknowns)
        self.translation_scale = float(translation_scale)
        self.uscale = np.where(self.unk_kind == U_ROOT, self.translation_scale, 1.0)
        self.root_translation = bool(np.any(self.unk_kind == U_ROOT))
        t_i = np.asarray([row[0] for row in term_rows], dtype=np.int64).reshape(-1, N_TI)
        self.t_f = np.asarray([row[1] for row in term_rows], dtype=float).reshape(-1, N_TF)
        self.t_w = np.sqrt(np.asarray([row[2] for row in term_rows], dtype=float))
        self.terms: tuple = ()  # the GoalTerm objects, in row order (set by the problem)
        self.t_i = t_i
        rows = np.zeros(len(term_rows) + 1, dtype=np.int64)
        rows[1:] = np.cumsum([3] * len(term_rows) if dims is None else dims)  # a prior has more rows
        self.t_row = rows
        self.n_terms = len(term_rows)
        self.lower = np.asarray(lower, float) / self.uscale
        self.upper = np.asarray(upper, float) / self.uscale
        self.ccd_order = self._ccd_order()
        self.fab = self._fabrik_tree(term_bones)
        sk_i, sk_f = skel.packed
        pairs = np.asarray(pairs, np.int64).reshape(-1, 2)
        nodes = self.fab
        nbone = len(nodes[0])
        pr_i, pr_f = prior if prior is not None else (np.zeros(0, np.int64), np.zeros(0))
        self.p_ref = np.asarray(posture_ref, float).copy()  # scaled units; travels like the targets
        self.ib, self.fb = pack(
            {"nb": nb, "n_dofs": skel.n_dofs, "k": len(self.order), "n": len(self.unknowns), "T": len(term_rows),
             "npairs": len(pairs), "nccd": len(self.ccd_order), "nnodes": nbone,
             "npri": len(pr_i), "nprf": len(pr_f)},
            {"sk_i": sk_i, "order": self.order, "anc": anc, "unk": self.unknowns, "unk_bone": self.unk_bone,
             "unk_kind": self.unk_kind, "t_i": t_i, "t_row": rows, "t_hard": np.asarray(hard, bool),
             "t_pin": np.asarray(pinned, bool), "top": np.asarray(top, np.int64), "pairs": pairs,
             "ccd_order": self.ccd_order, "node_bone": nodes[0], "node_term": nodes[1], "node_parent": nodes[2],
             "node_order": nodes[3], "ori_node": nodes[5], "ori_pos": nodes[6],
             "sk_f": sk_f, "uscale": self.uscale, "lo": self.lower, "hi": self.upper, "t_w": self.t_w,
             "t_tol": np.asarray(tol, float), "p_w": np.asarray(posture_w, float),
             "reach": np.asarray(reach, float), "inner": np.asarray(inner, float),
             "pair_len": np.asarray(pair_len, float), "node_w": nodes[4], "pr_i": pr_i, "pr_f": pr_f})

    # -- plans ----------------------------------------------------------------------------
    def _ccd_order(self) -> np.ndarray:
        """Unknowns from the effector end toward the root: bones deepest first; within a bone
        its ``l`` dof, the rotation slots 0, 1, 2, then ``tx ty tz``."""
        lay = self.skel.layout
        keys = []
        for j, u in enumerate(self.unknowns):
            k = self.unk_kind[j]
            if k == U_ROOT:
                continue
            b = self.unk_bone[j]
            slot = int(np.flatnonzero(lay.rot_slot_dof[b] == u)[0]) if k == U_ROT else (-1 if k == U_LEN else 3)
            keys.append((-int(b), slot, j))
        return np.asarray([j for _, _, j in sorted(keys)], dtype=np.int64)

    def _fabrik_tree(self, term_bones):
        """FABRIK's points: pivots (starts of bones with a moving rotation) and the position
        goals' effector points, as a tree (parent, depth order, subtree weight)."""
        skel = self.skel
        pivots = {int(b) for b, k in zip(self.unk_bone, self.unk_kind, strict=False) if k == U_ROT}
        node_bone, node_term, node_parent = [], [], []
        index: dict[int, int] = {}

        parents = skel.parents

        def pivot_node(b: int) -> int:
            """The node of pivot bone b, created with its pivot ancestors (a walk up to the
            nearest node made before, no recursion: a chain may be thousands of bones deep)."""
            missing, parent, a = [], -1, b
            while a >= 0:
                if a in index:
                    parent = index[a]
                    break
                if a in pivots:
                    missing.append(a)
                a = int(parents[a])
            for a in reversed(missing):  # top down: a node's parent comes before it
                index[a] = len(node_bone)
                node_bone.append(a)
                node_term.append(-1)
                node_parent.append(parent)
                parent = index[a]
            return index[b]

        for t in range(self.n_terms):
            kind = int(self.t_i[t, 0])
            b = int(self.t_i[t, 1])
            first = next((int(a) for a in skel.chain(b) if int(a) in pivots), -1)
            if first < 0:
                continue
            p = pivot_node(first)
            if kind == POSITION:
                node_bone.append(b)
                node_term.append(t)
                node_parent.append(p)
        # an orientation goal on a bone with a position goal fixes where that bone's pivot must
        # be (the target end minus the end's offset turned by the target frame): the forward
        # pass then reaches for that point too
        ori_node = -np.ones(self.n_terms, dtype=np.int64)
        ori_pos = -np.ones(self.n_terms, dtype=np.int64)
        for t in range(self.n_terms):
            if int(self.t_i[t, 0]) != ORIENTATION:
                continue
            b = int(self.t_i[t, 1])
            first = next((int(a) for a in skel.chain(b) if int(a) in pivots), -1)
            pos = next(
                (u for u in range(self.n_terms) if int(self.t_i[u, 0]) == POSITION and int(self.t_i[u, 1]) == b), -1
            )
            if first >= 0:
                ori_node[t] = pivot_node(first)
                ori_pos[t] = pos
        n = len(node_bone)
        w = np.zeros(n)
        depth = np.zeros(n, dtype=np.int64)
        for k in range(n):  # a node's parent comes before it: one pass each way
            if node_parent[k] >= 0:
                depth[k] = depth[node_parent[k]] + 1
            if node_term[k] >= 0:
                w[k] += float(self.t_w[node_term[k]] ** 2)
        for k in range(n - 1, -1, -1):
            if node_parent[k] >= 0:
                w[node_parent[k]] += w[k]
        order = np.argsort(depth, kind="stable").astype(np.int64)
        return (np.asarray(node_bone, np.int64), np.asarray(node_term, np.int64), np.asarray(node_parent, np.int64),
                order, w, ori_node, ori_pos)

    # -- evaluating (tests, tools) --------------------------------------------------------
    def _eval(self, q, t_f, want_J):
        from ikpose.solvers.aot import entry

        evaluate_entry = entry("evaluate_entry")

        q = np.ascontiguousarray(q, dtype=float)
        m = int(self.t_row[-1])
        r = np.zeros(m)
        J = np.zeros((m, len(self.unknowns))) if want_J else np.zeros((0, 0))
        errs = np.zeros(self.n_terms)
        E = np.zeros((self.skel.n_bones, 3))
        evaluate_entry(self.ib, self.fb, t_f, self.p_ref, q, r, J, errs, E)
        return r, J, errs, E

    def residual(self, q) -> np.ndarray:
        """All terms' weighted residual rows ``(m,)`` at ``q`` (posture excluded)."""
        return self._eval(q, self.t_f, False)[0]

    def jacobian(self, q) -> np.ndarray:
        """The analytic Jacobian ``(m, n_unknowns)`` of :meth:`residual`."""
        return self._eval(q, self.t_f, True)[1]

    def errors(self, q) -> np.ndarray:
        """Each term's error ``(T,)``: distance, or radians."""
        return self._eval(q, self.t_f, False)[2]

    def positions(self, q) -> np.ndarray:
        """Each term's own bone's end ``(T, 3)``."""
        return self._eval(q, self.t_f, False)[3][self.t_i[:, 1]]

    def error(self, q, tol: float) -> float:
        """The solve's error measure at ``q``: the largest hard term's error in units of the
        position tolerance ``tol`` (angles scaled by ``tol / angle tolerance``), as the
        kernels' ``error_measure``."""
        errs = self.errors(q)
        hard = self.table("t_hard") != 0
        t_tol = self.table("t_tol")
        return float(np.max(errs[hard] * (tol / t_tol[hard]), initial=0.0))

    def table(self, name: str) -> np.ndarray:
        """Table ``name`` of :data:`~.kernels.layout.TABLES`, flat (a view of its blob)."""
        blob = self.fb if _FLOAT_TABLES[name] else self.ib
        return blob[table_slice(self.ib, name)]

    def numeric_jacobian(self, q, delta: float) -> np.ndarray:
        """Forward differences of :meth:`residual` (FK evaluated again per unknown)."""
        from ikpose.solvers.aot import entry

        numeric_entry = entry("numeric_entry")

        q = np.ascontiguousarray(q, dtype=float)
        r = self.residual(q)
        J = np.zeros((len(r), len(self.unknowns)))
        numeric_entry(self.ib, self.fb, self.t_f, self.p_ref, q, r, J, float(delta))
        return J

    def term_index(self, term) -> int:
        for t, tt in enumerate(self.terms):
            if tt is term:
                return t
        raise ValueError("the term is not part of this model's problem")

    def term_residual(self, term, q) -> np.ndarray:
        t = self.term_index(term)
        return self.residual(q)[self.t_row[t]:self.t_row[t + 1]]

    def term_jacobian(self, term, q) -> np.ndarray:
        t = self.term_index(term)
        return self.jacobian(q)[self.t_row[t]:self.t_row[t + 1]]

    def posture_ref(self, q: np.ndarray) -> np.ndarray:
        """The posture reference ``(n,)`` that is the state ``q (n_dofs + 3,)`` (the unknowns'
        values there, in the solver's scaled units)."""
        return np.asarray(q, dtype=float)[self.unknowns] / self.uscale

    def with_terms(self, terms: tuple, t_f: np.ndarray) -> ChainModel:
        """A view of this model with other term data (the same compilation)."""
        view = copy.copy(self)
        view.terms = terms
        view.t_f = t_f
        return view
