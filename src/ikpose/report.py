"""The solver comparison report (``ikpose compare``): every method on the same problems.

:func:`run_comparison` computes everything (numbers only, no pictures) into a plain dict
(what ``results.json`` holds); :func:`write_report` draws the figures (matplotlib, Agg) and
the offscreen pictures, and writes ``report.md`` and ``report.html`` (same content) next to
them. Every number in the report comes from that run.

The problems, for each effector (default: a hand, a foot and the head, found by name, or
leaf bones for skeletons without those names); the chain is the effector up to the root,
the root's own dofs locked (the body does not tip over), start pose = rest pose:

* **reachable targets**: FK of random in-limit poses of the chain (seeded); success rate,
  iterations and milliseconds to converge (median, p95), error after each iteration;
* **rotation distribution**: mean |angle change| per joint from the effector up, over the
  converged solves (CCD is known to over-rotate the joints nearest the effector);
* **drag along a path**: consecutive targets on a smooth closed path (FK of a joint-space loop), each solve warm-started from the
  previous result: frame-to-frame dof change (jitter), mean and max;
* **near singular**: the rest pose of a limb is fully stretched; targets just beyond and
  just inside the reach along the limb: iterations, final error, largest single-iteration
  joint jump;
* **unreachable**: a target far beyond the reach: final error, reason, and the final pose.
"""

from __future__ import annotations

import html
import json
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from .errors import IkposeError
from .fk import forward_kinematics
from .offline import MethodSpec, method_color, method_keys, method_spec
from .skeleton import Pose, Skeleton

__all__ = ["CompareConfig", "default_effectors", "sample_targets", "run_comparison", "write_report",
           "drag_path", "problem_for"]


@dataclass
class CompareConfig:
    effectors: Sequence[str] = ()
    targets: int = 100
    seed: int = 0
    methods: Sequence[str] = ()
    max_iterations: int = 100
    drag_steps: int = 90
    strip_size: tuple = (200, 200)


# ----------------------------------------------------------------------------- problems


def default_effectors(skel: Skeleton) -> list[str]:
    """A hand, a foot and the head by name (left side preferred); otherwise leaf bones
    with the longest chains (distinct branches), up to three."""
    names = [n for n in skel.names[1:]]
    low = {n: n.lower() for n in names}
    out: list[str] = []

    def pick(words, avoid=()):
        cands = [n for n in names if any(w in low[n] for w in words) and not any(a in low[n] for a in avoid)
                 and n not in out and _movable(skel, n)]
        if not cands:
            return
        cands.sort(key=lambda n: (not (low[n].startswith("l") or "left" in low[n] or low[n].endswith("_l")), len(n)))
        out.append(cands[0])

    pick(("hand",), ("thumb", "finger", "index", "end"))
    pick(("foot", "ankle"), ("toe", "end"))
    pick(("head",), ("end", "top"))
    if len(out) < 3:
        leaves = [n for i, n in enumerate(skel.names) if i > 0 and len(skel.children(i)) == 0 and _movable(skel, n)]
        leaves.sort(key=lambda n: -len(skel.chain(n)))
        used = {int(b) for n in out for b in skel.chain(n)[:-1]}
        for n in leaves:
            if len(out) >= 3:
                break
            ch = {int(b) for b in skel.chain(n)[:2]}
            if n not in out and not (ch & used):
                out.append(n)
                used |= {int(b) for b in skel.chain(n)[:-1]}
    if not out:
        raise IkposeError(f"no bone of {skel.name or skel.path!r} has dofs to move")
    return out


def _movable(skel: Skeleton, bone: str) -> bool:
    dofs = [d for d in skel.chain_dofs(bone) if int(skel.layout.bone[d]) != 0]
    return len(dofs) > 0


def problem_for(skel: Skeleton, effector: str, spec: MethodSpec, max_iterations: int, target=None, *,
                chain_length: int | None = None):
    """The compiled problem of one effector and method (root dofs locked)."""
    from .solvers import Goal, IKProblem, IKSettings

    s = spec.settings(IKSettings(max_iterations=int(max_iterations), locked=(skel.names[0],),
                                 chain_length=chain_length))
    t = np.zeros(3) if target is None else np.asarray(target, float)
    return IKProblem.build(skel, [Goal(effector, tuple(float(v) for v in t))], s)


def _chain_dofs(skel: Skeleton, effector: str) -> np.ndarray:
    return np.asarray([d for d in skel.chain_dofs(effector) if int(skel.layout.bone[d]) != 0], dtype=np.int64)


def sample_targets(skel: Skeleton, effector: str, n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """``n`` reachable targets ``(n, 3)`` for ``effector``: FK of poses whose chain dofs are
    uniform within their limits (infinite limits: +-90 degrees), other dofs at rest; and
    those poses' dof vectors ``(n, n_dofs)``. Deterministic for a seed and effector."""
    rng = np.random.default_rng([int(seed), skel.index(effector)])
    sl = _chain_dofs(skel, effector)
    lo = np.clip(skel.limits[sl, 0], -math.pi / 2, math.pi / 2)
    hi = np.clip(skel.limits[sl, 1], -math.pi / 2, math.pi / 2)
    rest = skel.rest_pose()
    dofs = np.tile(rest.dofs, (n, 1))
    dofs[:, sl] = lo + (hi - lo) * rng.uniform(size=(n, len(sl)))
    poses = Pose(np.tile(rest.root_translation, (n, 1)), dofs)
    ends = forward_kinematics(skel, poses).ends[:, skel.index(effector)]
    return np.asarray(ends), dofs


def _pct(a, q):
    a = np.asarray(a, float)
    return float(np.percentile(a, q)) if len(a) else None


def _pivot_and_reach(skel: Skeleton, effector: str, problem) -> tuple[np.ndarray, float]:
    fk = forward_kinematics(skel, skel.rest_pose())
    tb = int(problem.top_bone[0])
    return fk.starts[tb], float(problem.reach[0])


def drag_path(skel: Skeleton, effector: str, steps: int, seed: int = 0) -> np.ndarray:
    """A smooth closed path of ``steps + 1`` reachable targets ``(steps + 1, 3)``: the
    effector positions along a loop in joint space, every chain dof swinging sinusoidally
    around the middle of its range (amplitude 30% of the range, seeded phases)."""
    rng = np.random.default_rng([int(seed), skel.index(effector), 7])
    sl = _chain_dofs(skel, effector)
    lo = np.clip(skel.limits[sl, 0], -math.pi / 2, math.pi / 2)
    hi = np.clip(skel.limits[sl, 1], -math.pi / 2, math.pi / 2)
    phase = rng.uniform(0, 2 * math.pi, len(sl))
    t = np.linspace(0.0, 2 * math.pi, steps + 1)
    rest = skel.rest_pose()
    dofs = np.tile(rest.dofs, (steps + 1, 1))
    dofs[:, sl] = (lo + hi) / 2 + 0.3 * (hi - lo) * np.sin(t[:, None] + phase)
    poses = Pose(np.tile(rest.root_translation, (steps + 1, 1)), dofs)
    return np.asarray(forward_kinematics(skel, poses).ends[:, skel.index(effector)])


def limb_chain_length(skel: Skeleton, effector: str) -> int:
    """Bones with dofs from the effector up to the first ball joint (3 rotational dofs),
    at least 2: the limb (hand to shoulder, foot to hip, head to the neck)."""
    n = 0
    for b in skel.chain(effector):
        b = int(b)
        if b == 0:
            break
        k = int(skel.layout.start[b + 1] - skel.layout.start[b])
        if k == 0:
            continue
        n += 1
        if k >= 3 and n >= 2:
            break
    return max(n, 1)


# ----------------------------------------------------------------------------- the run


def run_comparison(skel: Skeleton, config: CompareConfig, *, progress=None) -> dict:
    """Run every comparison; returns the results dict (JSON-ready)."""
    from .solvers import get_solver

    effectors = list(config.effectors) or default_effectors(skel)
    for e in effectors:
        skel.index(e)
    keys = list(config.methods) or method_keys()
    specs = [method_spec(k) for k in keys]
    if config.targets < 1:
        raise IkposeError(f"--targets must be >= 1, not {config.targets}")
    start = skel.rest_pose()
    height = None
    out: dict = {
        "skeleton": {"name": skel.name, "path": str(skel.path), "bones": skel.n_bones, "dofs": skel.n_dofs},
        "config": {"effectors": effectors, "targets": int(config.targets), "seed": int(config.seed),
                   "methods": [s.key for s in specs], "labels": {s.key: s.label for s in specs},
                   "max_iterations": int(config.max_iterations), "drag_steps": int(config.drag_steps),
                   "start_pose": "rest", "chain": "effector up to the root, root dofs locked"},
        "effectors": {},
    }
    total = len(effectors) * len(specs)
    done = 0
    for e in effectors:
        targets, target_dofs = sample_targets(skel, e, config.targets, config.seed)
        eres: dict = {"targets": targets.tolist(), "methods": {}}
        chain_bones = None
        for spec in specs:
            solver = get_solver(spec.solver)
            problem = problem_for(skel, e, spec, config.max_iterations, targets[0])
            height = problem.height
            if chain_bones is None:
                active = set(int(skel.layout.bone[d]) for d in problem.active)
                chain_bones = [int(b) for b in skel.chain(e) if int(b) in active]
                eres["chain"] = [skel.names[b] for b in chain_bones]
                eres["tolerance"] = problem.tolerance
                eres["reach"] = float(problem.reach[0])
            solver.solve(problem, start)  # warm-up (caches, first-call costs)
            conv, iters, ms, err, hist, reasons, dpb = [], [], [], [], [], [], []
            for t in targets:
                r = solver.solve(problem.with_targets(t[None]), start)
                conv.append(bool(r.converged))
                iters.append(int(r.iterations))
                ms.append(float(r.time_ms))
                err.append(float(r.error))
                hist.append([float(h) for h in r.history])
                reasons.append(r.reason.value)
                dq = np.abs(np.asarray(r.pose.dofs) - np.asarray(start.dofs))
                dpb.append([float(np.degrees(dq[skel.dof_slice(b)].sum())) for b in chain_bones])
            c = np.asarray(conv)
            it_c = np.asarray(iters)[c]
            ms_c = np.asarray(ms)[c]
            dpb_a = np.asarray(dpb)
            m = {
                "converged": conv, "iterations": iters, "time_ms": ms, "final_error": err, "reason": reasons,
                "history": hist,
                "summary": {
                    "success_rate": float(c.mean()),
                    "iterations_median": _pct(it_c, 50), "iterations_p95": _pct(it_c, 95),
                    "ms_median": _pct(ms_c, 50), "ms_p95": _pct(ms_c, 95),
                    "final_error_median": _pct(err, 50),
                },
                "rotation_per_joint_deg": (dpb_a[c].mean(axis=0).tolist() if c.any() else [None] * len(chain_bones)),
            }
            m["drag"] = _drag(skel, e, spec, solver, config)
            m["singular"] = _singular(skel, e, spec, solver, config)
            m["unreachable"] = _unreachable(skel, e, spec, solver, config)
            eres["methods"][spec.key] = m
            done += 1
            if progress:
                progress(done, total, f"{e} / {spec.key}")
        out["effectors"][e] = eres
    out["height"] = height
    return out


def _drag(skel, e, spec, solver, config) -> dict:
    p0 = problem_for(skel, e, spec, config.max_iterations)
    path = drag_path(skel, e, config.drag_steps, config.seed)
    pose = solver.solve(p0.with_targets(path[:1]), skel.rest_pose()).pose
    prev = np.asarray(pose.dofs)
    steps_deg, errs, conv = [], [], []
    for t in path[1:]:
        r = solver.solve(p0.with_targets(t[None]), pose)
        pose = r.pose
        q = np.asarray(pose.dofs)
        steps_deg.append(float(np.degrees(np.abs(q - prev).max())))
        errs.append(float(r.error))
        conv.append(bool(r.converged))
        prev = q
    s = np.asarray(steps_deg)
    return {"path": path.tolist(), "step_max_dof_change_deg": steps_deg, "error": errs,
            "jitter_mean_deg": float(s.mean()), "jitter_max_deg": float(s.max()),
            "converged_share": float(np.mean(conv))}


def _singular(skel, e, spec, solver, config) -> dict:
    """Targets along the stretched limb of the rest pose, just beyond and just inside reach."""
    p0 = problem_for(skel, e, spec, config.max_iterations, chain_length=limb_chain_length(skel, e))
    fk = forward_kinematics(skel, skel.rest_pose())
    pivot, reach = _pivot_and_reach(skel, e, p0)
    end = fk.ends[skel.index(e)]
    d = end - pivot
    dist = float(np.linalg.norm(d))
    d = d / dist if dist > 0 else np.array([0.0, -1.0, 0.0])
    out = {"rest_distance_over_reach": dist / reach if reach > 0 else None,
           "chain": [skel.names[int(b)] for b in skel.chain(e) if int(b) in set(int(skel.layout.bone[d]) for d in p0.active)]}
    for name, frac in (("beyond", 1.05), ("inside", 0.9)):
        t = pivot + frac * (reach if name == "beyond" else dist) * d
        problem = p0.with_targets(t[None])
        res, pose, jumps = None, skel.rest_pose(), []
        q_prev = np.asarray(pose.dofs)
        for _ in range(config.max_iterations):
            res = solver.step(problem, pose, iterations=1, state=res.state if res is not None else None)
            pose = res.pose
            q = np.asarray(pose.dofs)
            jumps.append(float(np.degrees(np.abs(q - q_prev).max())))
            q_prev = q
            if res.done:
                break
        out[name] = {"target_distance": frac, "relative_to": "reach" if name == "beyond" else "rest distance", "iterations": int(res.state.total_iterations),
                     "converged": bool(res.converged), "reason": res.reason.value, "final_error": float(res.error),
                     "max_jump_deg": float(max(jumps)) if jumps else 0.0, "history": [float(h) for h in res.history]}
    return out


def _unreachable(skel, e, spec, solver, config) -> dict:
    p0 = problem_for(skel, e, spec, config.max_iterations)
    pivot, reach = _pivot_and_reach(skel, e, p0)
    t = unreachable_target(skel, e, p0)
    r = solver.solve(p0.with_targets(t[None]), skel.rest_pose())
    best = float(np.linalg.norm(t - pivot) - reach)
    return {"target": t.tolist(), "final_error": float(r.error), "lower_bound": best, "reason": r.reason.value,
            "iterations": int(r.iterations), "time_ms": float(r.time_ms),
            "pose_dofs": np.asarray(r.pose.dofs).tolist()}


def unreachable_target(skel, e, problem) -> np.ndarray:
    """A target 1.25 x the reach from the chain's pivot, forward and up (+z, +y)."""
    pivot, reach = _pivot_and_reach(skel, e, problem)
    d = np.array([0.35, 0.5, 0.8])
    d /= np.linalg.norm(d)
    return pivot + 1.25 * reach * d


# ----------------------------------------------------------------------------- writing


def _fmt(v, digits=3):
    if v is None:
        return "-"
    if isinstance(v, float):
        if v == 0:
            return "0"
        if abs(v) >= 100:
            return f"{v:.0f}"
        return f"{v:.{digits}g}"
    return str(v)


class _Doc:
    """Markdown and HTML from one list of blocks."""

    def __init__(self):
        self.blocks: list = []

    def h(self, level, text):
        self.blocks.append(("h", level, text))

    def p(self, text):
        self.blocks.append(("p", text))

    def table(self, head, rows):
        self.blocks.append(("table", head, rows))

    def img(self, path, alt):
        self.blocks.append(("img", path, alt))

    def markdown(self) -> str:
        out = []
        for b in self.blocks:
            if b[0] == "h":
                out.append("#" * b[1] + " " + b[2])
            elif b[0] == "p":
                out.append(b[1])
            elif b[0] == "table":
                out.append("| " + " | ".join(b[1]) + " |")
                out.append("|" + "|".join("---" if i == 0 else "---:" for i in range(len(b[1]))) + "|")
                out += ["| " + " | ".join(str(c) for c in r) + " |" for r in b[2]]
            elif b[0] == "img":
                out.append(f"![{b[2]}]({b[1]})")
            out.append("")
        return "\n".join(out)

    def html(self, title) -> str:
        import re

        def inline(t):
            t = html.escape(t)
            t = re.sub(r"\*\*(.+?)\*\*", r"<b>\1</b>", t)
            return re.sub(r"`(.+?)`", r"<code>\1</code>", t)

        out = [f"<!doctype html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title>",
               "<style>body{font-family:system-ui,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;"
               "color:#222;line-height:1.45}table{border-collapse:collapse;margin:0.5em 0 1em}"
               "th,td{border:1px solid #ccc;padding:3px 9px;text-align:right}th:first-child,td:first-child"
               "{text-align:left}th{background:#f2f3f5}img{max-width:100%;border:1px solid #ddd}"
               "code{background:#f2f3f5;padding:0 3px}</style></head><body>"]
        for b in self.blocks:
            if b[0] == "h":
                out.append(f"<h{b[1]}>{inline(b[2])}</h{b[1]}>")
            elif b[0] == "p":
                out.append(f"<p>{inline(b[1])}</p>")
            elif b[0] == "table":
                out.append("<table><tr>" + "".join(f"<th>{inline(c)}</th>" for c in b[1]) + "</tr>")
                out += ["<tr>" + "".join(f"<td>{inline(str(c))}</td>" for c in r) + "</tr>" for r in b[2]]
                out.append("</table>")
            elif b[0] == "img":
                out.append(f"<p><img src='{html.escape(b[1])}' alt='{html.escape(b[2])}'></p>")
        out.append("</body></html>")
        return "\n".join(out)


def _mpl():
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as exc:  # pragma: no cover
        raise IkposeError("ikpose compare needs matplotlib (pip install matplotlib)") from exc
    plt.rcParams.update({"figure.constrained_layout.use": True, "font.size": 9, "axes.spines.top": False, "axes.spines.right": False,
                         "axes.grid": True, "grid.alpha": 0.3, "legend.frameon": False, "figure.dpi": 100})
    return plt


def _rgb(key, i):
    return tuple(c / 255 for c in method_color(key, i))


def _ls(key):
    """Numeric and analytic Jacobians give the same steps (to ~1e-6): dash one so both show."""
    return (0, (4, 2)) if key == "jacobian-numeric" else "-"


def _save(fig, path):
    fig.savefig(path, dpi=90, bbox_inches="tight")
    import matplotlib.pyplot as plt

    plt.close(fig)
    _shrink_png(path)


def _shrink_png(path, colors=256):
    """Plots are flat colours: a 256-colour palette PNG is a third of the size, unchanged to the eye."""
    from PIL import Image

    with Image.open(path) as im:
        q = im.convert("RGB").quantize(colors=colors, method=Image.Quantize.FASTOCTREE, dither=Image.Dither.NONE)
    q.save(path, optimize=True)


def _fig_curves(res, path):
    plt = _mpl()
    effs = list(res["effectors"])
    keys = res["config"]["methods"]
    cap = res["config"]["max_iterations"]
    h = res["height"]
    fig, axes = plt.subplots(1, len(effs), figsize=(3.6 * len(effs), 3.0), sharey=True, squeeze=False)
    for ax, e in zip(axes[0], effs):
        for i, k in enumerate(keys):
            hist = res["effectors"][e]["methods"][k]["history"]
            L = cap + 1
            H = np.array([hh[:L] + [hh[-1]] * (L - len(hh)) for hh in hist]) / h
            H = np.maximum(H, 1e-9)
            x = np.arange(L)
            med = np.median(H, axis=0)
            ax.fill_between(x, np.percentile(H, 25, axis=0), np.percentile(H, 75, axis=0), color=_rgb(k, i), alpha=0.18, lw=0)
            ax.plot(x, med, color=_rgb(k, i), lw=1.8, ls=_ls(k), label=res["config"]["labels"][k])
        ax.axhline(res["effectors"][e]["tolerance"] / h, color="0.4", lw=0.8, ls="--")
        ax.set_yscale("log")
        ax.set_xlim(0, min(cap, 60))
        ax.set_title(e)
        ax.set_xlabel("iteration")
    axes[0][0].set_ylabel("error / skeleton height")
    axes[0][-1].legend(loc="upper right", fontsize=8)
    fig.suptitle("Error against iteration: median and 25-75% band (dashed: tolerance)", fontsize=10)
    _save(fig, path)


def _fig_rotation(res, path):
    plt = _mpl()
    effs = list(res["effectors"])
    keys = res["config"]["methods"]
    fig, axes = plt.subplots(1, len(effs), figsize=(3.8 * len(effs), 3.1), squeeze=False)
    for ax, e in zip(axes[0], effs):
        chain = res["effectors"][e]["chain"]
        x = np.arange(len(chain))
        w = 0.8 / len(keys)
        for i, k in enumerate(keys):
            v = [np.nan if a is None else a for a in res["effectors"][e]["methods"][k]["rotation_per_joint_deg"]]
            ax.bar(x + (i - (len(keys) - 1) / 2) * w, v, w, color=_rgb(k, i), label=res["config"]["labels"][k])
        ax.set_xticks(x)
        ax.set_xticklabels(chain, rotation=45, ha="right", fontsize=7.5)
        ax.set_title(f"{e} (effector first)")
        ax.grid(axis="x", visible=False)
    axes[0][0].set_ylabel("mean |angle change| (deg)")
    axes[0][-1].legend(fontsize=7.5)
    fig.suptitle("How the rotation is distributed along the chain (converged solves)", fontsize=10)
    _save(fig, path)


def _fig_drag(res, path):
    plt = _mpl()
    effs = list(res["effectors"])
    keys = res["config"]["methods"]
    fig, axes = plt.subplots(1, len(effs), figsize=(3.6 * len(effs), 2.8), sharey=True, squeeze=False)
    for ax, e in zip(axes[0], effs):
        for i, k in enumerate(keys):
            s = res["effectors"][e]["methods"][k]["drag"]["step_max_dof_change_deg"]
            ax.plot(np.arange(1, len(s) + 1), s, color=_rgb(k, i), lw=1.3, ls=_ls(k), label=res["config"]["labels"][k])
        ax.set_yscale("log")
        ax.set_title(e)
        ax.set_xlabel("drag step")
    axes[0][0].set_ylabel("max dof change per step (deg)")
    axes[0][-1].legend(fontsize=7.5)
    fig.suptitle("Smoothness during a drag along a closed path (warm-started; lower is smoother)", fontsize=10)
    _save(fig, path)


def _fig_singular(res, path):
    plt = _mpl()
    effs = list(res["effectors"])
    keys = res["config"]["methods"]
    h = res["height"]
    fig, axes = plt.subplots(2, len(effs), figsize=(3.6 * len(effs), 4.8), squeeze=False)
    for col, e in enumerate(effs):
        for row, case in enumerate(("inside", "beyond")):
            ax = axes[row][col]
            for i, k in enumerate(keys):
                hh = np.maximum(np.asarray(res["effectors"][e]["methods"][k]["singular"][case]["history"]) / h, 1e-9)
                ax.plot(np.arange(len(hh)), hh, color=_rgb(k, i), lw=1.5, ls=_ls(k), label=res["config"]["labels"][k])
            if case == "inside":
                ax.set_yscale("log")
            ax.set_title(f"{e}: target {'just inside' if case == 'inside' else 'just beyond'} reach", fontsize=9)
            if row == 1:
                ax.set_xlabel("iteration")
        axes[0][0].set_ylabel("error / height")
        axes[1][0].set_ylabel("error / height")
    axes[0][-1].legend(fontsize=7.5)
    fig.suptitle("Near a singular (fully stretched) start pose", fontsize=10)
    _save(fig, path)


def _pictures(skel, res, outdir: Path, config: CompareConfig) -> dict:
    """Offscreen pictures: the unreachable poses, and strips of one solve per method."""
    from PIL import Image

    from .offline import FrameRenderer, clip_camera, plan_solve, solve_panels

    keys = res["config"]["methods"]
    specs = [method_spec(k) for k in keys]
    labels = res["config"]["labels"]
    effs = list(res["effectors"])
    files = {}
    e = effs[0]
    sw, sh = config.strip_size
    n = len(specs)
    # unreachable: one panel per method, final poses
    fr = FrameRenderer(sw * n, int(sh * 1.2), samples=4)
    try:
        t = np.asarray(res["effectors"][e]["methods"][keys[0]]["unreachable"]["target"])
        plan = plan_solve(skel, skel.rest_pose(), e, t, specs, settings=_base_settings(skel, config),
                          iterations_per_frame=config.max_iterations, hold=0)
        from .render.scene import split_viewports

        vp = split_viewports(fr.width, fr.height, n, gap=2)[0]
        poses = [tr.poses[-1] for tr in plan.tracks] + [skel.rest_pose()]
        pts = np.concatenate([np.r_[forward_kinematics(skel, p).ends] for p in poses] + [t[None]])
        cam = clip_camera(skel, pts, vp[2] / vp[3])
        fr.set_grid(skel, pts)
        img = fr.render(solve_panels(plan, plan.solve_frames - 1), cam,
                        grid_y=float(forward_kinematics(skel, skel.rest_pose()).ends[:, 1].min()))
        Image.fromarray(img).save(outdir / "unreachable.png", optimize=True)
        files["unreachable"] = "unreachable.png"
    finally:
        fr.release()
    # strips: the first reachable target, iterations 0, 1, 2, 4, 8 and the last, per method
    t = np.asarray(res["effectors"][e]["targets"][0])
    plan = plan_solve(skel, skel.rest_pose(), e, t, specs, settings=_base_settings(skel, config), hold=0)
    cols = [0, 1, 2, 4, 8]
    fr = FrameRenderer(sw, sh, samples=4)
    try:
        poses = [p for tr in plan.tracks for p in tr.poses]
        pts = np.r_[np.concatenate([forward_kinematics(skel, p).ends for p in poses]), t[None]]
        cam = clip_camera(skel, pts, sw / sh, lift=0.0)
        fr.set_grid(skel, pts)
        gy = float(forward_kinematics(skel, skel.rest_pose()).ends[:, 1].min())
        rows = []
        for i, tr in enumerate(plan.tracks):
            last = len(tr.poses) - 1
            ks = [k for k in cols if k < last] + [last]
            tiles = []
            for k in ks:
                p = solve_panels(plan, k)[i]
                p.title = f"it {tr.iterations[k]}" + (" (final)" if k == last else "")
                p.lines = [f"err {tr.errors[k] / res['height'] * 100:.2g}%"]
                tiles.append(fr.render([p], cam, grid_y=gy))
            while len(tiles) < len(cols) + 1:
                tiles.append(np.full_like(tiles[0], 245))
            rows.append(np.concatenate(tiles, axis=1))
        # method names in a left margin
        margin = 24 + max(int(fr.font(15).getlength(labels[k])) for k in keys)
        strip = np.full((len(rows) * sh, margin + rows[0].shape[1], 3), 250, np.uint8)
        for i, r in enumerate(rows):
            strip[i * sh:(i + 1) * sh, margin:] = r
        im = Image.fromarray(strip)
        from PIL import ImageDraw

        d = ImageDraw.Draw(im)
        f = fr.font(15)
        for i, k in enumerate(keys):
            d.rectangle([6, i * sh + sh // 2 - 14, 11, i * sh + sh // 2 + 14], fill=method_color(k, i))
            d.text((18, i * sh + sh // 2 - 10), labels[k], font=f, fill=(30, 30, 30))
        im.save(outdir / "strips.png", optimize=True)
        files["strips"] = "strips.png"
    finally:
        fr.release()
    return files


def _base_settings(skel, config):
    from .solvers import IKSettings

    return IKSettings(max_iterations=int(config.max_iterations), locked=(skel.names[0],))


def write_report(skel: Skeleton, res: dict, outdir, config: CompareConfig, *, pictures: bool = True) -> dict:
    """Write figures, ``report.md``, ``report.html`` and ``results.json`` into ``outdir``."""
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    keys = res["config"]["methods"]
    labels = res["config"]["labels"]
    effs = list(res["effectors"])
    h = res["height"]
    figs = {}
    for name, fn in (("curves", _fig_curves), ("rotation", _fig_rotation), ("drag", _fig_drag),
                     ("singular", _fig_singular)):
        fn(res, outdir / f"{name}.png")
        figs[name] = f"{name}.png"
    if pictures:
        figs.update(_pictures(skel, res, outdir, config))
    with open(outdir / "results.json", "w") as fh:
        json.dump(res, fh, separators=(",", ":"))
    c = res["config"]
    doc = _Doc()
    doc.h(1, f"IK solver comparison: {res['skeleton']['name'] or Path(res['skeleton']['path']).name}")
    doc.p(f"Generated by `ikpose compare` on {time.strftime('%Y-%m-%d')}: skeleton `{Path(res['skeleton']['path']).name}` "
          f"({res['skeleton']['bones']} bones, {res['skeleton']['dofs']} dofs, height {h:.3g} units); "
          f"effectors {', '.join(f'`{e}`' for e in effs)}; {c['targets']} random reachable targets per effector "
          f"(seed {c['seed']}); iteration cap {c['max_iterations']}; start pose: rest; chain: the effector up to the "
          f"root, root dofs locked; tolerance 1e-4 x height. Every number below was computed by this run "
          f"(raw numbers in `results.json`).")
    doc.p("Methods: " + ", ".join(f"**{labels[k]}** (`{k}`)" for k in keys) + ".")
    doc.h(2, "Reachable targets: success, iterations, time")
    doc.p("Targets are the effector positions of random poses with every chain dof uniform within its joint "
          "limits, so each is reachable. Iterations and milliseconds are over the converged solves.")
    head = ["effector", "method", "success", "iterations median", "iterations p95", "ms median", "ms p95",
            "final error median (% height)"]
    rows = []
    for e in effs:
        for k in keys:
            s = res["effectors"][e]["methods"][k]["summary"]
            rows.append([e, labels[k], f"{100 * s['success_rate']:.0f}%", _fmt(s["iterations_median"]),
                         _fmt(s["iterations_p95"]), _fmt(s["ms_median"]), _fmt(s["ms_p95"]),
                         _fmt(100 * s["final_error_median"] / h)])
    doc.table(head, rows)
    doc.h(2, "Error against iteration")
    doc.img(figs["curves"], "error against iteration")
    doc.h(2, "How the rotation is distributed along the chain")
    doc.p("Mean |angle change| from the start pose (sum over each joint's dofs, degrees), over the converged solves, "
          "joints listed from the effector up. CCD turns the joints nearest the effector most; the Jacobian "
          "methods spread the motion along the chain.")
    doc.img(figs["rotation"], "rotation per joint")
    head = ["effector", "method"] + ["share of rotation in the 2 joints nearest the effector"]
    rows = []
    for e in effs:
        for k in keys:
            v = res["effectors"][e]["methods"][k]["rotation_per_joint_deg"]
            if any(a is None for a in v) or sum(v) == 0:
                rows.append([e, labels[k], "-"])
            else:
                rows.append([e, labels[k], f"{100 * sum(v[:2]) / sum(v):.0f}%"])
    doc.table(head, rows)
    doc.h(2, "Smoothness during a drag")
    doc.p(f"The target moves along a smooth closed path of {c['drag_steps']} steps (the effector positions of a "
          "loop in joint space, every chain dof swinging through 60% of its range, so every step is reachable); "
          "each solve starts from the previous result, as in a drag in the GUI. Jitter = the largest dof change "
          "between consecutive steps.")
    head = ["effector", "method", "jitter mean (deg)", "jitter max (deg)", "steps converged"]
    rows = []
    for e in effs:
        for k in keys:
            d = res["effectors"][e]["methods"][k]["drag"]
            rows.append([e, labels[k], _fmt(d["jitter_mean_deg"]), _fmt(d["jitter_max_deg"]),
                         f"{100 * d['converged_share']:.0f}%"])
    doc.table(head, rows)
    doc.img(figs["drag"], "drag smoothness")
    doc.h(2, "Near singular (fully stretched) poses")
    doc.p("In the rest pose the limbs are straight: the Jacobian loses rank along the limb. Here only the limb "
          "moves (" + "; ".join(f"`{e}`: " + ", ".join(res["effectors"][e]["methods"][keys[0]]["singular"]["chain"])
                                for e in effs) + "). Targets on the limb's line, at 90% of the effector's current distance "
          "from the limb's root joint (reachable, the limb must fold) and at 105% of the limb's length (beyond reach). Max jump = the largest single-iteration "
          "dof change.")
    head = ["effector", "method", "inside: iterations", "inside: result", "inside: max jump (deg)",
            "beyond: final error (% height)", "beyond: result", "beyond: max jump (deg)"]
    rows = []
    for e in effs:
        for k in keys:
            s = res["effectors"][e]["methods"][k]["singular"]
            rows.append([e, labels[k], s["inside"]["iterations"], s["inside"]["reason"].replace("_", " "),
                         _fmt(s["inside"]["max_jump_deg"]), _fmt(100 * s["beyond"]["final_error"] / h),
                         s["beyond"]["reason"].replace("_", " "), _fmt(s["beyond"]["max_jump_deg"])])
    doc.table(head, rows)
    doc.img(figs["singular"], "singular")
    doc.h(2, "Unreachable targets")
    doc.p("A target 1.25 x the chain's reach from its pivot. The best possible error is the distance beyond "
          "reach (lower bound).")
    head = ["effector", "method", "final error (% height)", "lower bound (% height)", "result", "iterations", "ms"]
    rows = []
    for e in effs:
        for k in keys:
            u = res["effectors"][e]["methods"][k]["unreachable"]
            rows.append([e, labels[k], _fmt(100 * u["final_error"] / h), _fmt(100 * u["lower_bound"] / h),
                         u["reason"].replace("_", " "), u["iterations"], _fmt(u["time_ms"])])
    doc.table(head, rows)
    if "unreachable" in figs:
        doc.p(f"The final poses for `{effs[0]}` (amber: the target):")
        doc.img(figs["unreachable"], "unreachable poses")
    if "strips" in figs:
        doc.h(2, "The same solve under each method")
        doc.p(f"`{effs[0]}` to the first random target, from the rest pose: iterations 0, 1, 2, 4, 8 and the last.")
        doc.img(figs["strips"], "picture strips")
    doc.h(2, "Regenerate")
    doc.p(f"`ikpose compare {Path(res['skeleton']['path']).name} --targets {c['targets']} --seed {c['seed']} "
          f"--out DIR/` (or `python scripts/make_example_report.py` for the example in docs/).")
    (outdir / "report.md").write_text(doc.markdown())
    (outdir / "report.html").write_text(doc.html("ikpose solver comparison"))
    return figs
