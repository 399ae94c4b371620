"""Train the learned pose prior shipped with ikpose (``src/ikpose/solvers/data/cmu_prior.npz``).

A Gaussian mixture (full covariances) over the body's rotation dofs of CMU subjects, fitted with
scikit-learn (a training-time dependency only: ikpose reads the saved arrays with numpy), plus the
training frames themselves (de-duplicated, float16) as the table of the k-nearest-neighbour start of
a whole-body solve (:func:`ikpose.posing.prior.knn_start`), and a small network (an MLP) from
five points to the body's dofs for that start. Two models: ``cmu_prior`` (every
subject: the one ikpose uses) and ``cmu_prior_eval`` (six subjects, 02 and 127 held out: the
evaluation's, ``scripts/bench.py prior``, and the held-out tests'). Reproducible: the data files
are named with their git blob ids (checked), the seed is fixed, and sklearn's fit is
deterministic for a given seed (a second run writes byte-identical files).

    python scripts/train_prior.py [--library ../shared/cmu-library] [--components 24] [--seed 0] [--dedup-deg 1]
                                  [--held-out 02,127] [--only all|eval] [--out DIR]

Install scikit-learn into the venv first (``python -m pip install scikit-learn``).
"""

from __future__ import annotations

import argparse
import hashlib
import io
import json
import re
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from ikpose import load_motion, load_skeleton  # noqa: E402
from ikpose.formats.textio import atomic_write_bytes, atomic_write_text  # noqa: E402

SUBJECTS = ("02", "03", "09", "16", "17", "49", "127", "135")
HELD_OUT = ("02", "127")
#: dofs left out of the prior: CMU's wrists, hands, thumbs and fingers are mostly noise (their
#: values leave the ASF limits in most frames and wrap round by whole turns)
LEFT_OUT = re.compile(r"^(root|[lr]wrist|[lr]hand|[lr]thumb|[lr]fingers)\.")
#: every 4th frame of the 120 fps clips (30 fps): neighbouring frames add nothing
STRIDE = 4
VERSION = 3
OUT = ROOT / "src" / "ikpose" / "solvers" / "data"


def default_library() -> Path:
    """IKPOSE_LIBRARY, else ``shared/cmu-library`` beside the checkout (or one level up: a worktree)."""
    import os

    if os.environ.get("IKPOSE_LIBRARY"):
        return Path(os.environ["IKPOSE_LIBRARY"])
    for up in (ROOT.parent, ROOT.parent.parent):
        if (up / "shared" / "cmu-library").is_dir():
            return up / "shared" / "cmu-library"
    return ROOT.parent / "shared" / "cmu-library"


def blob_id(path: Path) -> str:
    """git's blob id of a file (``git hash-object``)."""
    data = path.read_bytes()
    return hashlib.sha1(b"blob %d\0" % len(data) + data).hexdigest()


def listed_blobs(library: Path) -> dict[str, str]:
    """``{file name: blob id}`` from the library's SOURCES.md."""
    out = {}
    for line in (library / "SOURCES.md").read_text().splitlines():
        m = re.match(r"^\|\s*(\S+\.(?:asf|amc))\s*\|.*\|\s*([0-9a-f]{40})\s*\|\s*$", line)
        if m:
            out[m.group(1)] = m.group(2)
    return out


def load_subject(library: Path, subject: str, blobs: dict, stride: int = STRIDE):
    """``(skeleton, dofs (frames, n_dofs) clipped into the ASF limits, files [(name, blob)])``."""
    asf = library / f"{subject}.asf"
    files = [asf] + sorted(library.glob(f"{subject}_*.amc"))
    used = []
    for f in files:
        bid = blob_id(f)
        if blobs.get(f.name) != bid:
            raise SystemExit(f"{f}: blob {bid} is not the one SOURCES.md lists ({blobs.get(f.name)})")
        used.append((f.name, bid))
    skel = load_skeleton(asf)
    frames = [load_motion(f, skel).poses.dofs[::stride] for f in files[1:]]
    dofs = np.clip(np.concatenate(frames), skel.limits[:, 0], skel.limits[:, 1])
    return skel, dofs, used


def prior_dofs(names: list[str]) -> list[str]:
    return [n for n in names if not LEFT_OUT.match(n)]


def fit(x: np.ndarray, components: int, seed: int, reg: float):
    from sklearn.mixture import GaussianMixture

    gm = GaussianMixture(components, covariance_type="full", reg_covar=reg, random_state=seed, n_init=1,
                         max_iter=300, init_params="kmeans")
    gm.fit(x)
    return gm


def distinct_frames(x: np.ndarray, degrees: float) -> np.ndarray:
    """Indices of the frames of ``x (N, d)`` (radians, in time order) kept for the kNN table: a
    frame is dropped when no dof differs by more than ``degrees`` from the last frame kept (a
    person standing still adds nothing but weight to one pose)."""
    keep, last = [], None
    for i, row in enumerate(x):
        if last is None or np.abs(row - last).max() > np.radians(degrees):
            keep.append(i)
            last = row
    return np.asarray(keep, dtype=np.int64)


def train(args, held: tuple, name: str) -> None:
    """Fit the model on every subject but ``held`` and write ``args.out / name`` (.npz, .json)."""
    train = [s for s in SUBJECTS if s not in held]
    blobs = listed_blobs(args.library)
    t0 = time.perf_counter()
    xs, files, names = [], [], None
    for sub in train:
        skel, dofs, used = load_subject(args.library, sub, blobs)
        if names is None:
            names = skel.dof_names()
            keep = prior_dofs(names)
            cols = [names.index(n) for n in keep]
            body = [i for i, n in enumerate(names) if not n.startswith("root.")]
        elif skel.dof_names() != names:
            raise SystemExit(f"subject {sub}: other dofs than the first subject's")
        xs.append(dofs)
        files += used
        print(f"{name}: subject {sub}: {len(dofs)} frames")
    assert names is not None
    alldofs = np.concatenate(xs)
    x = alldofs[:, cols]
    print(f"{name}: {len(x)} training frames, {len(cols)} prior dofs ({time.perf_counter() - t0:.1f} s to load)")
    gm = fit(x, args.components, args.seed, args.reg)
    print(f"{name}: mixture of {args.components}: converged {gm.converged_}, mean log-likelihood {gm.score(x):.2f}")
    # the max-mixture NLL's pieces: residual_k = U_k^T (x - mu_k) (U_k the precision's upper Cholesky
    # factor, sklearn's precisions_cholesky_), constant_k = -log pi_k - log det U_k
    U = gm.precisions_cholesky_
    const = -np.log(gm.weights_) - np.log(np.abs(np.einsum("kii->ki", U))).sum(1)
    net = fit_body_net(args.library, train, blobs, args.seed, args.hidden)
    kept = distinct_frames(alldofs[:, body], args.dedup_deg)
    reps = alldofs[kept][:, body].astype(np.float16)
    print(f"{name}: kNN table: {len(reps)} of the {len(x)} training frames (float16)")
    args.out.mkdir(parents=True, exist_ok=True)
    body_names = [names[i] for i in body]
    path = args.out / f"{name}.npz"
    buf = io.BytesIO()
    np.savez_compressed(buf, dof_names=np.array(keep), means=gm.means_, factors=np.transpose(U, (0, 2, 1)).copy(),
                        constants=const, weights=gm.weights_, rep_names=np.array(body_names), rep_dofs=reps, **net)
    atomic_write_bytes(path, buf.getvalue())
    meta = {
        "model": "Gaussian mixture (full covariances) over the body's rotation dofs (radians, ASF Euler values "
                 "clipped into the ASF limits); max-mixture negative log-likelihood at run time",
        "version": VERSION, "seed": args.seed, "components": args.components, "reg_covar": args.reg,
        "stride": STRIDE, "training_frames": int(len(x)), "dofs": keep,
        "knn_table": {"frames": int(len(reps)), "dofs": len(body_names), "dtype": "float16",
                      "dedup_degrees": args.dedup_deg, "what": "the training frames (every non-root dof) for the "
                      "k-nearest-neighbour start of a whole-body solve"},
        "body_network": {"inputs": list(NET_BONES) + ["up"], "outputs": len(net["net_out"]),
                         "hidden": [args.hidden, args.hidden], "stride": NET_STRIDE, "epochs": 40, "dtype": "float32",
                         "what": "an MLP (ReLU) from the five points in the root's frame (over the height) and the "
                                 "world's up there to every non-root dof: the five-point whole-body start's spine, "
                                 "and a share of its limbs"},
        "train_subjects": train, "held_out_subjects": list(held),
        "use": "the evaluation's and the held-out tests' model (IKPOSE_PRIOR_MODEL=eval)" if held else
               "the model ikpose uses (every subject of the library)",
        "source": "CMU Graphics Lab Motion Capture Database, via ../shared/cmu-library (SOURCES.md: "
                  "maxxgx/motion-graphs at 45372d896ea84ca1b7f14b69f76d74f60106b8e3)",
        "files": [{"file": f, "blob": b} for f, b in files],
        "trainer": "scripts/train_prior.py (scikit-learn " + __import__("sklearn").__version__ + ")",
    }
    atomic_write_text(args.out / f"{name}.json", json.dumps(meta, indent=1) + "\n")
    print(f"wrote {path} ({path.stat().st_size / 1e6:.2f} MB) and {name}.json in {time.perf_counter() - t0:.1f} s")


#: the body network's inputs: the goal bones of the five-point whole-body solve
NET_BONES = ("lhand", "rhand", "lfoot", "rfoot", "head")
#: its training frames: every 2nd (60 fps)
NET_STRIDE = 2


def net_samples(skel, dofs: np.ndarray, out_cols: list[int]) -> tuple[np.ndarray, np.ndarray]:
    """The body network's ``(inputs (N, 3 x bones + 3), outputs (N, b))`` of the frames ``dofs``
    posed on ``skel``: the bones' ends in the root's frame over the height, then the world's up
    (+y) in the root's frame; the body's dofs ``out_cols``."""
    from ikpose.core.fk import forward_kinematics
    from ikpose.core.skeleton import Pose

    d = np.clip(dofs, skel.limits[:, 0], skel.limits[:, 1])
    up = forward_kinematics(skel, Pose(np.zeros((len(d), 3)), d)).R_world[:, 0, 1, :]
    d0 = np.where(skel.layout.bone == 0, 0.0, d)
    ends = forward_kinematics(skel, Pose(np.zeros((len(d), 3)), d0)).ends
    x = np.concatenate([ends[:, skel.index(b)] for b in NET_BONES], axis=1) / skel.height
    return np.concatenate([x, up], axis=1), d[:, out_cols]


def fit_body_net(library: Path, train: list[str], blobs: dict, seed: int, hidden: int) -> dict:
    """The body network (arrays ``net_*``): an MLP (two ReLU layers of ``hidden``) from the five
    points and the up direction to every non-root dof, fitted with scikit-learn (40 epochs of
    Adam) on every 2nd frame of the ``train`` subjects, each posed on its own skeleton and on the
    next subject's (other proportions); inputs and outputs standardised (an output's spread
    floored at 0.05 rad: CMU's nearly still dofs)."""
    import warnings

    from sklearn.exceptions import ConvergenceWarning
    from sklearn.neural_network import MLPRegressor
    from threadpoolctl import threadpool_limits

    loaded = {s: load_subject(library, s, blobs, NET_STRIDE)[:2] for s in train}
    names = loaded[train[0]][0].dof_names()
    out_names = [n for n in names if not n.startswith("root.")]
    out_cols = [names.index(n) for n in out_names]
    xs, ys = [], []
    for i, s in enumerate(train):
        for other in (s, train[(i + 1) % len(train)]):
            x, y = net_samples(loaded[other][0], loaded[s][1], out_cols)
            xs.append(x)
            ys.append(y)
    x, y = np.concatenate(xs), np.concatenate(ys)
    mu, sd, ym, ys_ = x.mean(0), x.std(0) + 1e-6, y.mean(0), y.std(0) + 0.05
    net = MLPRegressor(hidden_layer_sizes=(hidden, hidden), alpha=1e-4, max_iter=40, random_state=seed,
                       batch_size=256, learning_rate_init=1e-3)
    with threadpool_limits(1), warnings.catch_warnings():  # one thread: the same sums, the same bytes
        warnings.simplefilter("ignore", ConvergenceWarning)
        net.fit((x - mu) / sd, (y - ym) / ys_)
    print(f"body network: {len(x)} samples, {net.n_iter_} epochs, loss {net.loss_:.4f}")
    out = {"net_in": np.array(NET_BONES), "net_out": np.array(out_names), "net_mu": mu, "net_sd": sd,
           "net_ym": ym, "net_ys": ys_}
    for i, (W, b) in enumerate(zip(net.coefs_, net.intercepts_, strict=True)):
        out[f"net_W{i}"], out[f"net_b{i}"] = W.astype(np.float32), b.astype(np.float32)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--library", type=Path, default=default_library())
    ap.add_argument("--components", type=int, default=24)
    ap.add_argument("--dedup-deg", type=float, default=1.0,
                    help="the kNN table drops a frame when no dof moved more than this since the last one kept")
    ap.add_argument("--reg", type=float, default=2e-3, help="added to every covariance's diagonal (rad^2)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--hidden", type=int, default=256, help="the body network's two hidden layers' width")
    ap.add_argument("--held-out", default=",".join(HELD_OUT), help="the evaluation model's held-out subjects")
    ap.add_argument("--only", choices=("all", "eval"), default=None, help="write only one of the two models")
    ap.add_argument("--out", type=Path, default=OUT)
    args = ap.parse_args(argv)
    held = tuple(s for s in args.held_out.split(",") if s)
    if args.only != "eval":
        train(args, (), "cmu_prior")
    if args.only != "all":
        train(args, held, "cmu_prior_eval")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
