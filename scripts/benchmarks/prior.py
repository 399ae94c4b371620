"""The learned prior's check: whole bodies from a few points on held-out CMU subjects.

For frames of the subjects the shipped model did not train on (its metadata names them): start
from the frame's root (position and rotation; every other dof 0), give the true world positions
of ``lhand rhand lfoot rfoot head`` as goals and solve the whole body (``ikpose solve SKEL --amc
START.amc --goal ... --chain root --root none --prior --json``, run here in-process through the
same posing call; ``--cli N`` also runs the real command on N frames per subject and checks it
agrees). MPJPE: the mean distance of every bone end from the true pose's, in cm (CMU's
0.056444 m per unit), against the bare and the default-aids solves (no prior) and the kNN start
alone (:func:`ikpose.posing.prior.knn_start`, no solve); also with 3 points (hands, head) and 6
(plus the root, free).

    python scripts/bench.py prior [--quick] [-- --frames 40 --cli 2] [--render docs/prior_poses.png]

``--render``: two held-out frames per subject from the side (truth | prior | bare), offscreen
(EGL), as in docs/prior.md.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from ikpose import load_motion, load_skeleton
from ikpose.core.fk import forward_kinematics
from ikpose.core.skeleton import Pose
from ikpose.posing import Handle, RootMotion, Task, solve_task
from ikpose.posing.prior import knn_start
from ikpose.solvers.prior_model import ENV, default_prior_model

ROOT = Path(__file__).resolve().parents[2]

FIVE = ("lhand", "rhand", "lfoot", "rfoot", "head")
THREE = ("lhand", "rhand", "head")
CM_PER_UNIT = 5.6444


def default_library() -> Path:
    if os.environ.get("IKPOSE_LIBRARY"):
        return Path(os.environ["IKPOSE_LIBRARY"])
    for up in (ROOT.parent, ROOT.parent.parent):
        if (up / "shared" / "cmu-library").is_dir():
            return up / "shared" / "cmu-library"
    return ROOT.parent / "shared" / "cmu-library"


def held_out_frames(library: Path, subject: str, count: int, seed: int = 0):
    """``(skeleton, [(trial name, frame index, Pose)])``: ``count`` frames spread evenly over the
    subject's trials (every trial's frames pooled, then taken at equal steps)."""
    skel = load_skeleton(library / f"{subject}.asf")
    pool = []
    for f in sorted(library.glob(f"{subject}_*.amc")):
        poses = load_motion(f, skel).poses
        for i in range(0, len(poses.dofs), 10):
            pool.append((f.name, i, Pose(poses.root_translation[i].copy(), poses.dofs[i].copy())))
    idx = np.linspace(0, len(pool) - 1, count).round().astype(int)
    return skel, [pool[i] for i in idx]


def start_pose(skel, true: Pose) -> Pose:
    start = Pose(true.root_translation.copy(), np.zeros(skel.n_dofs))
    root = skel.dof_slice(0)
    start.dofs[root] = true.dofs[root]
    return start


def mpjpe_cm(skel, a: Pose, b: Pose) -> float:
    ea, eb = forward_kinematics(skel, a).ends, forward_kinematics(skel, b).ends
    return float(np.linalg.norm(ea - eb, axis=1).mean() * skel.metres_per_unit * 100)


def task_for(skel, true: Pose, bones, *, prior: float, root_goal: bool) -> Task:
    fk = forward_kinematics(skel, true)
    handles = [Handle(b, tuple(fk.ends[skel.index(b)])) for b in bones]
    if root_goal:
        handles.append(Handle("root", tuple(fk.starts[0])))
    return Task(handles=tuple(handles), root=RootMotion.BOTH if root_goal else RootMotion.NONE, chain="root",
                prior=prior)


def violations(skel, pose: Pose) -> int:
    lo, hi = skel.limits[:, 0], skel.limits[:, 1]
    return int(np.sum((pose.dofs < lo - 1e-9) | (pose.dofs > hi + 1e-9)))


def one(skel, true: Pose, bones, *, root_goal=False):
    """Every variant on one frame: ``{name: (mpjpe cm, worst goal cm, violations, ms)}``."""
    start = start_pose(skel, true)
    out = {}
    for name, aids, prior in (("bare", False, 0.0), ("aids", True, 0.0), ("prior", True, 1.0)):
        task = task_for(skel, true, bones, prior=prior, root_goal=root_goal)
        t0 = time.perf_counter()
        res, built = solve_task(skel, start, task, "dls", aids=aids)
        wall = (time.perf_counter() - t0) * 1e3
        pos = [float(e) for e, g in zip(res.errors, built.problem.terms, strict=True) if hasattr(g, "target")]
        out[name] = (mpjpe_cm(skel, res.pose, true), max(pos) * CM_PER_UNIT, violations(skel, res.pose),
                     res.time_ms, wall)
    fk = forward_kinematics(skel, true)
    near = knn_start(skel, start, {skel.index(b): fk.ends[skel.index(b)] for b in bones})
    out["knn"] = (mpjpe_cm(skel, near if near is not None else start, true), float("nan"), 0, 0.0, 0.0)
    return out


def cli_check(skel_path: Path, skel, true: Pose) -> float:
    """Run the real ``ikpose solve ... --chain root --root none --prior --json``; returns its MPJPE."""
    from ikpose.formats.amc import pose_from_json, save_amc

    fk = forward_kinematics(skel, true)
    with tempfile.TemporaryDirectory() as tmp:
        amc = Path(tmp) / "START.amc"
        save_amc(amc, skel, start_pose(skel, true))
        cmd = [sys.executable, "-m", "ikpose", "solve", str(skel_path), "--amc", str(amc)]
        for b in FIVE:
            cmd += ["--goal", b, *[repr(float(v)) for v in fk.ends[skel.index(b)]]]
        cmd += ["--chain", "root", "--root", "none", "--prior", "--json"]
        env = dict(os.environ, PYTHONPATH=str(ROOT / "src"))
        out = json.loads(subprocess.run(cmd, capture_output=True, text=True, check=True, env=env).stdout)
    return mpjpe_cm(skel, pose_from_json(skel, out["pose"]), true)


def evaluate(library: Path, subjects, frames: int, cli: int = 0, setups=("5", "3", "6")) -> dict:
    res = {}
    for sub in subjects:
        skel, items = held_out_frames(library, sub, frames)
        for setup in setups:
            bones = THREE if setup == "3" else FIVE
            rows = [one(skel, true, bones, root_goal=setup == "6") for _, _, true in items]
            agg = {}
            for name in rows[0]:
                a = np.asarray([r[name] for r in rows], dtype=float)
                worst = float(np.nanmax(a[:, 1])) if np.isfinite(a[:, 1]).any() else float("nan")
                agg[name] = {"mpjpe_cm": float(a[:, 0].mean()), "worst_goal_cm": worst,
                             "violations": int(a[:, 2].sum()), "median_ms": float(np.median(a[:, 3])),
                             "median_wall_ms": float(np.median(a[:, 4]))}
            res[(sub, setup)] = agg
        if cli:
            got = [cli_check(library / f"{sub}.asf", skel, true) for _, _, true in items[:cli]]
            ins = [one(skel, true, FIVE)["prior"][0] for _, _, true in items[:cli]]
            res[(sub, "cli")] = {"cli_mpjpe_cm": got, "in_process_mpjpe_cm": ins}
    return res


def table(res: dict) -> str:
    lines = ["| subject | points | bare cm | aids cm | kNN start alone cm | prior cm | prior/bare | worst goal cm | "
             "violations | median ms (solver / call) |", "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for (sub, setup), agg in res.items():
        if setup == "cli":
            continue
        b, a, n, p = agg["bare"], agg["aids"], agg["knn"], agg["prior"]
        lines.append(f"| {sub} | {setup} | {b['mpjpe_cm']:.2f} | {a['mpjpe_cm']:.2f} | {n['mpjpe_cm']:.2f} | "
                     f"{p['mpjpe_cm']:.2f} | {p['mpjpe_cm'] / b['mpjpe_cm']:.2f} | {p['worst_goal_cm']:.3f} | "
                     f"{p['violations']} | {p['median_ms']:.2f} / {p['median_wall_ms']:.2f} |")
    return "\n".join(lines)


def render(library: Path, subjects, out: Path, frames: int = 40, picks=(9, 30)) -> None:
    """Rows of subjects, panels ``truth | prior | bare`` for the frames ``picks`` of the
    ``frames`` spread over each subject (five points), seen from the character's side."""
    import math

    from PIL import Image

    from ikpose.render.frames import FrameRenderer, Panel, clip_camera, scene_points

    rows = []
    fr = FrameRenderer(300 * 2 * 3, 340)
    try:
        for sub in subjects:
            skel, items = held_out_frames(library, sub, frames)
            tiles = []
            for j in picks:
                true = items[j][2]
                fk = forward_kinematics(skel, true)
                goals = [fk.ends[skel.index(b)] for b in FIVE]
                poses = [("truth", true)]
                for name, aids, prior in (("prior", True, 1.0), ("bare", False, 0.0)):
                    task = task_for(skel, true, FIVE, prior=prior, root_goal=False)
                    poses.append((name, solve_task(skel, start_pose(skel, true), task, "dls", aids=aids)[0].pose))
                side = fk.R_world[0] @ np.array([1.0, 0.0, 0.0])
                cam = clip_camera(skel, scene_points(skel, [p for _, p in poses]), 300 / 340,
                                  yaw=math.atan2(side[0], side[2]) + 0.3, pitch=0.12)
                panels = [Panel(skel, p, targets=[(g, "pin") for g in goals] if n != "truth" else (),
                                title=f"{sub} {n}" + ("" if n == "truth" else f" {mpjpe_cm(skel, p, true):.1f}cm"))
                          for n, p in poses]
                tiles.append((panels, cam, float(fk.ends[:, 1].min())))
            # one camera per frame: render each frame's three panels, then put the frames side by side
            imgs = []
            for panels, cam, floor in tiles:
                one = FrameRenderer(300 * 3, 340, ctx=fr.ctx)
                try:
                    imgs.append(one.render(panels, cam, grid_y=floor))
                finally:
                    one.release()
            rows.append(np.concatenate(imgs, axis=1))
    finally:
        fr.release()
    Image.fromarray(np.concatenate(rows, axis=0)).save(out)


#: the cross-split check's pairs of held-out subjects (every subject held out once)
SPLITS = ("02_127", "03_49", "09_135", "16_17")


def cross_splits(library: Path, out: Path, splits, frames: int) -> int:
    """Train (unless there) a six-subject model per split of held-out subjects and run the
    five-point check on both: the prior's MPJPE per subject, and the mean and spread."""
    rows, got = [], []
    for split in splits:
        held = split.split("_")
        model = out / split / "cmu_prior_eval.npz"
        if not model.is_file():
            subprocess.run([sys.executable, str(ROOT / "scripts" / "train_prior.py"), "--only", "eval", "--held-out",
                            ",".join(held), "--out", str(model.parent), "--library", str(library)], check=True,
                           env=dict(os.environ, PYTHONPATH=str(ROOT / "src")), stdout=subprocess.DEVNULL)
        os.environ[ENV] = str(model)  # (each model has its own compiled problems and kNN tables)
        res = evaluate(library, held, frames, setups=("5",))
        for sub in held:
            p, b, n = (res[(sub, "5")][k] for k in ("prior", "bare", "knn"))
            got.append(p["mpjpe_cm"])
            rows.append(f"| {split.replace('_', ', ')} | {sub} | {b['mpjpe_cm']:.2f} | {n['mpjpe_cm']:.2f} | "
                        f"**{p['mpjpe_cm']:.2f}** | {p['mpjpe_cm'] / b['mpjpe_cm']:.2f} | {p['worst_goal_cm']:.3f} | "
                        f"{p['violations']} | {p['median_wall_ms']:.2f} |")
        print(rows[-2] + "\n" + rows[-1], flush=True)
    print(f"{frames} frames per subject, five points")
    print("| held out | subject | bare cm | kNN start alone cm | prior cm | prior / bare | worst goal cm | "
          "limit violations | median ms (whole call) |\n|---|---|---:|---:|---:|---:|---:|---:|---:|")
    print("\n".join(rows))
    print(f"mean {np.mean(got):.2f} cm, standard deviation {np.std(got):.2f}, worst {np.max(got):.2f} "
          f"(subject by subject, {len(got)} subjects)")
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--library", type=Path, default=default_library())
    ap.add_argument("--frames", type=int, default=40, help="frames per held-out subject")
    ap.add_argument("--quick", action="store_true", help="6 frames per subject, five points only")
    ap.add_argument("--cli", type=int, default=0, help="also run the real CLI on this many frames per subject")
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument("--render", type=Path, default=None, help="write the held-out poses picture here (PNG) and stop")
    ap.add_argument("--cross", type=Path, default=None, metavar="DIR",
                    help="the cross-split check instead: train a six-subject model per split into DIR (needs "
                         "scikit-learn) and report five points on each split's two held-out subjects")
    ap.add_argument("--splits", default=",".join(SPLITS), help="the --cross splits (pairs of held-out subjects)")
    args = ap.parse_args(argv)
    if not (args.library / "SOURCES.md").is_file():
        print(f"the CMU library is not at {args.library} (set IKPOSE_LIBRARY)")
        return 2
    if args.cross is not None:
        return cross_splits(args.library, args.cross, args.splits.split(","), 24 if args.quick else args.frames)
    os.environ[ENV] = "eval"  # the six-subject model: its held-out subjects are unseen (and so for --cli)
    subjects = default_prior_model().meta.get("held_out_subjects", ["02", "127"])
    if args.render is not None:
        render(args.library, subjects, args.render, args.frames)
        print(f"wrote {args.render}")
        return 0
    frames = 6 if args.quick else args.frames
    res = evaluate(args.library, subjects, frames, args.cli, ("5",) if args.quick else ("5", "3", "6"))
    print(f"held-out subjects {', '.join(subjects)}; {frames} frames each")
    print(table(res))
    for (sub, setup), v in res.items():
        if setup == "cli":
            print(f"subject {sub}: real CLI {np.round(v['cli_mpjpe_cm'], 3).tolist()} cm, in-process "
                  f"{np.round(v['in_process_mpjpe_cm'], 3).tolist()} cm")
    if args.json is not None:
        args.json.write_text(json.dumps({f"{k[0]}/{k[1]}": v for k, v in res.items()}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
