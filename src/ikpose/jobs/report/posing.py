"""The report's posing section: the four posing tasks (:mod:`ikpose.jobs.posing_tasks`) by each
method, with the posing aids and without them (the bare methods the rest of the report
compares), and what an animator would call wrong with each pose."""

from __future__ import annotations

from ikpose.core.skeleton import Skeleton
from ikpose.errors import IKInputError
from ikpose.jobs.posing_tasks import TASKS, measure
from ikpose.solvers.methods import get_method


def run_posing(skel: Skeleton, keys, *, progress=None) -> dict:
    """``{task: {"on"|"off": {method: measures dict}}}`` (tasks the skeleton cannot do left out)."""
    out: dict = {}
    for t in TASKS:
        for aids in (True, False):
            for k in keys:
                try:
                    m = measure(skel, t, k, aids=aids)
                except IKInputError as exc:
                    if not get_method(k).limbs_only:
                        raise
                    out.setdefault(t, {}).setdefault("n/a", {})[f"{k}/{'on' if aids else 'off'}"] = str(exc)
                    continue
                if m is None:
                    break
                d = {f: getattr(m, f) for f in ("reached", "error", "min_flex", "trunk_turn", "head_move",
                                                "root_turn", "pin_slip", "pin_tilt", "loop_drift", "iterations")}
                d["wrong"] = m.natural()
                out.setdefault(t, {}).setdefault("on" if aids else "off", {})[k] = d
                if progress:
                    progress(f"posing {t} / {k} / aids {'on' if aids else 'off'}")
    return out


def write_posing(doc, res: dict) -> None:
    """The section: one table per task, every method with the aids on and off."""
    posing = res.get("posing")
    if not posing:
        return
    labels = res["config"]["labels"]
    doc.h(2, "Natural posing: with and without the posing aids")
    doc.p("The tasks an animator does first, from the rest pose, with each method: **aids on** is how the app "
          "poses (limb chains, preferred angles, automatic poles, a posture pull toward the start, no "
          "hyperextension, the hips placed by a drag), **aids off** the bare method as in the sections above "
          "but on the same limb chains. Min flex: the smallest knee/elbow flexion among the limbs that moved "
          "(negative: bent backward); loop drift: the largest dof change after a drag round a circle back "
          "to the start. CCD and FABRIK cannot use poles or a posture, so their aids are the preferred angles "
          "and the limits alone.")
    names = {"hand-up": "a hand above the head", "foot-forward": "a foot forward, the other pinned",
             "touch-head": "a hand on the top of the head",
             "crouch": "a crouch: hips down a quarter of the leg, both feet pinned and flat"}
    head = ["method", "aids", "reached", "min flex (deg)", "spine turn (deg)", "head moved (% height)",
            "loop drift (deg)", "what is wrong"]
    for t, by in posing.items():
        doc.h(3, names.get(t, t))
        rows = []
        for aids in ("on", "off"):
            for k, d in by.get(aids, {}).items():
                flex = "-" if d["min_flex"] == float("inf") else f"{d['min_flex']:.0f}"
                rows.append([labels.get(k, k), aids, "yes" if d["reached"] else "no", flex,
                             f"{d['trunk_turn']:.1f}", f"{100 * d['head_move']:.1f}", f"{d['loop_drift']:.1f}",
                             "; ".join(d["wrong"]) or "natural"])
        for ka, why in by.get("n/a", {}).items():
            k, aids = ka.rsplit("/", 1)
            rows.append([labels.get(k, k), aids, "n/a: not a two-bone limb", "-", "-", "-", "-", why])
        doc.table(head, rows)
