"""Index constants shared by the solver kernels and the Python side that packs their arrays.

The problem's tables (:data:`TABLES`: name, dtype, shape), term kinds, the columns of the
packed term arrays, the settings vector ``cfg`` and the carried solve state ``st`` (so that
:meth:`Solver.step` continues a solve exactly).
"""

import numpy as np

# -- the problem's tables: THE layout of the two blobs (kernels.bundle packs and unpacks it) ---
#: the sizes the shapes name, in the blob header's order: bones, dofs, bones FK evaluates, unknowns,
#: terms, terms + 1, pin pairs, CCD's unknowns, FABRIK's nodes, the learned prior's ints and floats
SIZES = ("nb", "n_dofs", "k", "n", "T", "T1", "npairs", "nccd", "nnodes", "npri", "nprf")
#: ``(name, dtype, shape)`` of every table the kernels read by name (``P.<name>``), in blob
#: order; int64 tables go into the int blob, float64 ones into the float blob
TABLES = (
    ("sk_i", np.int64, ("nb", 8)),  # the skeleton's packed ints (ikpose.core.kernels)
    ("order", np.int64, ("k",)),  # the bones FK evaluates, parents first
    ("anc", np.int64, ("nb", "nb")),  # anc[b, a]: a is b or an ancestor of b
    ("unk", np.int64, ("n",)),  # each unknown's entry in q
    ("unk_bone", np.int64, ("n",)),
    ("unk_kind", np.int64, ("n",)),  # U_ROT, U_TRANS, U_LEN, U_ROOT
    ("t_i", np.int64, ("T", 4)),  # kind, bones (TI_* columns)
    ("t_row", np.int64, ("T1",)),  # term t's rows: t_row[t]:t_row[t + 1]
    ("t_hard", np.int64, ("T",)),
    ("t_pin", np.int64, ("T",)),
    ("top", np.int64, ("T",)),  # the chain's top bone of a position term (-1: none)
    ("pairs", np.int64, ("npairs", 2)),  # (term, pinned term) whose targets the bones between bound
    ("ccd_order", np.int64, ("nccd",)),  # CCD: unknowns from the effector end toward the root
    ("node_bone", np.int64, ("nnodes",)),  # FABRIK's point tree
    ("node_term", np.int64, ("nnodes",)),
    ("node_parent", np.int64, ("nnodes",)),
    ("node_order", np.int64, ("nnodes",)),
    ("ori_node", np.int64, ("T",)),
    ("ori_pos", np.int64, ("T",)),
    ("sk_f", np.float64, ("nb", 22)),  # the skeleton's packed floats
    ("uscale", np.float64, ("n",)),  # raw = scaled * uscale
    ("lo", np.float64, ("n",)),  # the limits, scaled units
    ("hi", np.float64, ("n",)),
    ("t_w", np.float64, ("T",)),  # sqrt(weight)
    ("t_tol", np.float64, ("T",)),
    ("p_w", np.float64, ("n",)),  # the posture's weight per unknown (its reference travels like the targets)
    ("reach", np.float64, ("T",)),
    ("inner", np.float64, ("T",)),
    ("pair_len", np.float64, ("npairs",)),
    ("node_w", np.float64, ("nnodes",)),
    ("pr_i", np.int64, ("npri",)),  # the learned prior (empty: none): kernels.prior_term
    ("pr_f", np.float64, ("nprf",)),
)
TABLE_NAMES = tuple(t[0] for t in TABLES)
#: the blob header: the sizes (16 slots), then (offset, rows, columns) per table
HEADER = 16 + 3 * len(TABLES)

# -- goal term kinds (t_i[:, 0]) ------------------------------------------------------------
POSITION, ORIENTATION, AIM, POLE = 0, 1, 2, 3
PRIOR = 4  # the learned prior: its rows come from kernels.prior_term, not eval_terms
KIND_NAMES = ("position", "orientation", "aim", "pole", "prior")

# t_i columns: kind, bone 0, bone 1, bone 2 (pole: top bone, middle bone, effector bone)
TI_KIND, TI_B0, TI_B1, TI_B2 = 0, 1, 2, 3
N_TI = 4
# t_f columns
TF_TARGET = 0  # position target / aim point / pole point (3); orientation: rotation (9)
TF_AXIS = 3  # aim: the bone axis, rest frame (3)
TF_L_ORIENT = 9  # orientation: length scale of one radian
TF_L_AIM = 6
TF_L_POLE = 3
TF_EPS_POLE = 4
N_TF = 16

# -- unknown kinds (unk_kind) ---------------------------------------------------------------
U_ROT, U_TRANS, U_LEN, U_ROOT = 0, 1, 2, 3

# -- methods ---------------------------------------------------------------------------------
M_DLS, M_PINV, M_SDLS, M_CCD, M_FABRIK = 0, 1, 2, 3, 4

# -- stop reasons (match ikpose.solvers.result.StopReason) -----------------------------------
R_RUNNING, R_CONVERGED, R_MAX_ITERATIONS, R_STALLED, R_UNREACHABLE = 0, 1, 2, 3, 4

# -- cfg: the settings vector ----------------------------------------------------------------
C_METHOD = 0
C_NUMERIC = 1  # 1: finite-difference Jacobian
C_MAX_ITER = 2
C_TOL = 3  # position tolerance (raw units)
C_STALL_WINDOW = 4
C_STALL_RTOL = 5
C_STEP = 6
C_MAX_DELTA = 7
C_MAX_DTHETA = 8  # <= 0: off
C_RESTARTS = 9
C_FD_DELTA = 10
C_SVD_RCOND = 11
C_DAMPING = 12  # <= 0: adaptive
C_DAMPING_MIN = 13
C_MAX_ANGLE = 14  # CCD, <= 0: off
C_HEIGHT = 15
C_LIMITS = 16
C_ROOT_TRANS = 17  # 1: the root translation is among the unknowns
C_NUDGE = 18  # most singular-pose nudges per solve
C_SETTLE = 19  # 1: soft terms present: keep going after convergence while the objective drops
C_PRIORITY = 20  # 1: pins first, the other goals in their null space
C_LEAN = 21  # 1: hard position goals only, no posture, prior or priority (kernels.lean_dls)
N_CFG = 24

# -- st: the carried state -------------------------------------------------------------------
S_TOTAL = 0  # iterations so far
S_LAMBDA = 1
S_NUDGES = 2
S_RESTARTS = 3
S_SINCE = 4  # objective-history index of the last (re)start
S_BEST_ERR = 5  # error of the best pose seen (kept in best_q)
S_REASON = 6
S_STARTED = 7
S_NOBJ = 8  # number of objective values recorded
S_MOVE = 9  # largest change of a (scaled) unknown in the last accepted Jacobian step
S_OBJ = 16  # objective ring buffer starts here
OBJ_RING = 64
N_ST = S_OBJ + OBJ_RING
