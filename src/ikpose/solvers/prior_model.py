"""The learned pose prior's data: a Gaussian mixture over a skeleton's rotation dofs (trained
from CMU mocap by ``scripts/train_prior.py``) and its training frames (the table of the
whole-body solve's kNN start, :func:`ikpose.posing.prior.knn_start`), read with numpy only (no
scikit-learn, no torch at run time).

The score of a pose is SMPLify's max-mixture negative log-likelihood over the model's dofs
``x (d,)`` (radians): ``min_k c_k + |A_k (x - mu_k)|^2 / 2`` with ``A_k (d, d)`` lower
triangular (``A_k^T A_k`` the precision) and ``c_k = -log pi_k + log det Sigma_k / 2``.
"""

from __future__ import annotations

import json
import os
import weakref
from dataclasses import dataclass, field
from functools import cached_property, lru_cache
from pathlib import Path

import numpy as np

from ikpose.errors import IKInputError

DATA = Path(__file__).resolve().parent / "data"
#: the model ikpose uses: trained on all eight subjects of the CMU library
DEFAULT = DATA / "cmu_prior.npz"
#: the evaluation's model: trained on six subjects, two held out (its metadata names them)
EVAL = DATA / "cmu_prior_eval.npz"
#: environment variable choosing the model: ``eval`` (:data:`EVAL`), a path to an ``.npz``, or unset (:data:`DEFAULT`)
ENV = "IKPOSE_PRIOR_MODEL"


@dataclass(frozen=True, eq=False)
class PriorModel:
    """``dof_names (d,)`` the dofs it scores (``"bone.rx"``), ``means (K, d)``, ``factors (K, d, d)``
    (lower triangular ``A_k``), ``constants (K,)``, ``weights (K,)``; ``rep_names (r,)`` and
    ``rep_dofs (N, r)``: the training frames for the kNN start (every non-root dof, radians;
    stored as float16); ``meta``; ``net``: the body network's arrays (:meth:`body`)."""

    dof_names: tuple
    means: np.ndarray
    factors: np.ndarray
    constants: np.ndarray
    weights: np.ndarray
    rep_names: tuple = ()
    rep_dofs: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    meta: dict = field(default_factory=dict)
    net: dict = field(default_factory=dict, repr=False)  # the body network's arrays (net_*; empty: none)
    _indices: dict = field(default_factory=dict, repr=False)  # {id(skeleton): (weakref, dof indices)}

    def __repr__(self) -> str:  # (short and unique per loaded model: a compiled problem's key)
        return f"PriorModel({self.meta.get('file', '?')}, K={self.n_components}, d={self.n_dofs}, id={id(self):x})"

    @property
    def n_components(self) -> int:
        return len(self.constants)

    @property
    def n_dofs(self) -> int:
        return len(self.dof_names)

    @cached_property
    def packed(self) -> np.ndarray:
        """``[scale (0 here), c_min, c (K), mu (K*d), A (K*d*d)]``: the kernel's ``pr_f``
        (:mod:`ikpose.solvers.kernels.prior_term`) but for the scale."""
        return np.concatenate([[0.0, float(np.min(self.constants))], self.constants, self.means.ravel(),
                               self.factors.ravel()])

    def why_not(self, skel) -> str | None:
        """One line saying why the prior cannot score ``skel`` (None: it can): the dofs it was
        trained on must all be there (CMU's bone names and dofs)."""
        missing = [n for n in self.dof_names if skel.dof_index(n) is None]
        if not missing:
            return None
        return (f"the learned prior is off: the skeleton lacks {len(missing)} of the {self.n_dofs} CMU dofs "
                f"it was trained on (e.g. {', '.join(missing[:3])})")

    def dof_indices(self, skel) -> np.ndarray:
        """``(d,)`` the skeleton's dof index of each model dof (read-only; kept per skeleton while
        it lives); IKInputError if one is missing."""
        hit = self._indices.get(id(skel))
        if hit is not None and hit[0]() is skel:
            return hit[1]
        why = self.why_not(skel)
        if why is not None:
            raise IKInputError(why)
        out = np.asarray([skel.dof_index(n) for n in self.dof_names], dtype=np.int64)
        out.setflags(write=False)
        if len(self._indices) >= 32:
            self._indices.clear()
        self._indices[id(skel)] = (weakref.ref(skel), out)
        return out

    @property
    def net_bones(self) -> tuple:
        """The body network's input bones (empty: the model has none)."""
        return tuple(str(b) for b in self.net.get("net_in", ()))

    @property
    def net_dofs(self) -> tuple:
        """The dofs the body network gives."""
        return tuple(str(n) for n in self.net.get("net_out", ()))

    def body(self, x: np.ndarray) -> np.ndarray:
        """``(b,)`` the body network's :attr:`net_dofs` at ``x (3 x bones + 3,)``: the
        :attr:`net_bones`' ends in the root's frame over the skeleton's height, then the world's up
        direction in the root's frame (an MLP: ReLU layers, standardised inputs and outputs)."""
        n = self.net
        h = (np.asarray(x, float) - n["net_mu"]) / n["net_sd"]
        layers = sum(1 for k in n if k.startswith("net_W"))
        for i in range(layers):
            h = h @ n[f"net_W{i}"] + n[f"net_b{i}"]
            if i < layers - 1:
                h = np.maximum(h, 0.0)
        return n["net_ym"] + n["net_ys"] * h

    def nll(self, x: np.ndarray) -> np.ndarray:
        """Max-mixture negative log-likelihood (without the ``d/2 log 2 pi``) of ``x (..., d)``."""
        x = np.asarray(x, dtype=float)
        z = np.einsum("kij,...kj->...ki", self.factors, x[..., None, :] - self.means)
        return np.min(self.constants + 0.5 * np.sum(z * z, axis=-1), axis=-1)

    def component(self, x: np.ndarray) -> np.ndarray:
        """The component with the lowest NLL at each ``x (..., d)``."""
        x = np.asarray(x, dtype=float)
        z = np.einsum("kij,...kj->...ki", self.factors, x[..., None, :] - self.means)
        return np.argmin(self.constants + 0.5 * np.sum(z * z, axis=-1), axis=-1)


def load_prior_model(path: str | Path) -> PriorModel:
    """The model in ``path`` (an ``.npz`` written by ``scripts/train_prior.py``; its ``.json``
    beside it is the metadata)."""
    p = Path(path)
    try:
        with np.load(p, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except (OSError, ValueError) as exc:
        raise IKInputError(f"{p}: cannot read the prior model ({exc})") from None
    meta_path = p.with_suffix(".json")
    meta = json.loads(meta_path.read_text()) if meta_path.is_file() else {}
    meta["file"] = p.name
    factors = np.ascontiguousarray(arrays["factors"], dtype=float)
    K, d = arrays["means"].shape
    if factors.shape != (K, d, d) or len(arrays["dof_names"]) != d:
        raise IKInputError(f"{p}: the prior model's arrays do not fit together")
    return PriorModel(tuple(str(n) for n in arrays["dof_names"]), np.ascontiguousarray(arrays["means"], float),
                      factors, np.asarray(arrays["constants"], float), np.asarray(arrays["weights"], float),
                      tuple(str(n) for n in arrays.get("rep_names", ())),
                      np.asarray(arrays.get("rep_dofs", np.zeros((0, 0))), float), meta,
                      {k: (v if v.dtype.kind in "US" else np.asarray(v, float)) for k, v in arrays.items()
                       if k.startswith("net_")})


def default_prior_path() -> Path:
    """The model file in use: ``$IKPOSE_PRIOR_MODEL`` (``eval``: the six-subject model the
    evaluation and the held-out tests use) or the shipped eight-subject model."""
    choice = os.environ.get(ENV, "").strip()
    if not choice:
        return DEFAULT
    return EVAL if choice == "eval" else Path(choice)


def default_prior_model() -> PriorModel:
    """The model in use (:func:`default_prior_path`; loaded once per file)."""
    return _cached_model(default_prior_path())


@lru_cache(maxsize=4)
def _cached_model(path: Path) -> PriorModel:
    return load_prior_model(path)
