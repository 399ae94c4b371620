"""The report's figures (matplotlib, Agg): error curves, rotation along the chain, the drag
jitter, the near-singular solves. Each writes one small palette PNG."""

from __future__ import annotations

import numpy as np

from ikpose.errors import IkposeError
from ikpose.formats.textio import atomic_write
from ikpose.solvers.methods import method_colour


def _mpl():
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as exc:  # pragma: no cover
        raise IkposeError("ikpose compare needs matplotlib (pip install matplotlib)") from exc
    plt.rcParams.update(
        {
            "figure.constrained_layout.use": True,
            "font.size": 9,
            "axes.spines.top": False,
            "axes.spines.right": False,
            "axes.grid": True,
            "grid.alpha": 0.3,
            "legend.frameon": False,
            "figure.dpi": 100,
        }
    )
    return plt


def _rgb(key, i):
    return tuple(c / 255 for c in method_colour(key, i))


def _ls(key):
    """Numeric and analytic Jacobians give the same steps (to ~1e-6): dash one so both show."""
    return (0, (4, 2)) if key == "jacobian-numeric" else "-"


def _save(fig, path):
    """The figure as a palette PNG at ``path``, written atomically (a full disk leaves no file)."""
    import io

    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90, bbox_inches="tight")
    plt.close(fig)
    buf.seek(0)
    q = _shrink_png(buf)
    atomic_write(path, lambda f: q.save(f, format="PNG", optimize=True))


def _shrink_png(src, colors=256):
    """Plots are flat colours: a 256-colour palette PNG is a third of the size, unchanged to the eye."""
    from PIL import Image

    with Image.open(src) as im:
        return im.convert("RGB").quantize(colors=colors, method=Image.Quantize.FASTOCTREE, dither=Image.Dither.NONE)


def fig_curves(res, path):
    plt = _mpl()
    effs = list(res["effectors"])
    keys = res["config"]["methods"]
    cap = res["config"]["max_iterations"]
    h = res["height"]
    fig, axes = plt.subplots(1, len(effs), figsize=(3.6 * len(effs), 3.0), sharey=True, squeeze=False)
    for ax, e in zip(axes[0], effs, strict=False):
        for i, k in enumerate(keys):
            hist = res["effectors"][e]["methods"][k]["history"]
            L = cap + 1
            H = np.array([hh[:L] + [hh[-1]] * (L - len(hh)) for hh in hist]) / h
            H = np.maximum(H, 1e-9)
            x = np.arange(L)
            med = np.median(H, axis=0)
            ax.fill_between(
                x, np.percentile(H, 25, axis=0), np.percentile(H, 75, axis=0), color=_rgb(k, i), alpha=0.18, lw=0
            )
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


def fig_rotation(res, path):
    plt = _mpl()
    effs = list(res["effectors"])
    keys = res["config"]["methods"]
    fig, axes = plt.subplots(1, len(effs), figsize=(3.8 * len(effs), 3.1), squeeze=False)
    for ax, e in zip(axes[0], effs, strict=False):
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


def fig_drag(res, path):
    plt = _mpl()
    effs = list(res["effectors"])
    keys = res["config"]["methods"]
    fig, axes = plt.subplots(1, len(effs), figsize=(3.6 * len(effs), 2.8), sharey=True, squeeze=False)
    for ax, e in zip(axes[0], effs, strict=False):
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


def fig_singular(res, path):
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
            else:  # nearly constant curves: plain tick labels, never an offset such as "1e-14 + 1.79e-2"
                ax.ticklabel_format(axis="y", style="plain", useOffset=False)
                lo, hi = ax.get_ylim()
                mid = (lo + hi) / 2
                if hi - lo < 0.02 * abs(mid):
                    ax.set_ylim(mid - 0.01 * abs(mid) - 1e-12, mid + 0.01 * abs(mid) + 1e-12)
            ax.set_title(f"{e}: target {'just inside' if case == 'inside' else 'just beyond'} reach", fontsize=9)
            if row == 1:
                ax.set_xlabel("iteration")
        axes[0][0].set_ylabel("error / height")
        axes[1][0].set_ylabel("error / height")
    axes[0][-1].legend(fontsize=7.5)
    fig.suptitle("Near a singular (fully stretched) start pose", fontsize=10)
    _save(fig, path)


