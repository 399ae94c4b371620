"""The report's DCC section (Blender's IK against ikpose's methods): its table and the
sentences that say what this run's numbers show, computed from ``results.json``'s ``dcc``."""

from __future__ import annotations

#: success rates within this many points of the best count as "reached most"
TIE = 1e-9


def _pct(v: float) -> str:
    return f"{100 * v:.0f}%"


def _deg(v: float) -> str:
    return f"{v:.1f}" if v < 100 else f"{v:.0f}"


def _ms(v: float) -> str:
    return f"{v:.2g}" if v < 10 else f"{v:.0f}"


def _names(keys, labels) -> str:
    names = [f"**{labels[k]}**" for k in keys]
    return names[0] if len(names) == 1 else ", ".join(names[:-1]) + " and " + names[-1]


def _where(deg: float, where: str) -> str:
    return _deg(deg) + (f" (`{where}`)" if deg > 0.01 else "")


def _up_to(label: str, deg: float, where: str) -> str:
    return f"**{label}** up to {_deg(deg)} degrees (`{where}`)"


def table_rows(dcc: dict, problem: str, height: float) -> list[list[str]]:
    labels = dcc["labels"]
    rows = []
    for key in dcc["methods"]["ikpose"] + dcc["methods"]["blender"]:
        s = dcc["results"][problem][key]["summary"]
        rows.append([labels[key], _pct(s["success_rate"]), f"{100 * s['error_median'] / height:.2g}",
                     f"{100 * s['error_max'] / height:.2g}", _deg(s["angle_change_median_deg"]),
                     _pct(s["violating_share"]),
                     _where(s["violation_max_deg"], s["violation_max_where"]),
                     _where(s["off_axis_max_deg"], s["off_axis_max_where"]),
                     _ms(s["ms_median"])])
    return rows


HEAD = ["method", "reached (within tolerance)", "error median (% height)", "error max (% height)",
        "angle change median (deg)", "solves outside ASF limits", "worst limit excess (deg)",
        "worst off-axis rotation (deg)", "ms per solve (median)"]


def findings(dcc: dict, problem: str) -> list[str]:
    """What one problem's numbers show."""
    labels = dcc["labels"]
    res = dcc["results"][problem]
    ik, bl = dcc["methods"]["ikpose"], dcc["methods"]["blender"]
    keys = ik + bl
    S = {k: res[k]["summary"] for k in keys}
    out = []
    best = max(S[k]["success_rate"] for k in keys)
    top = [k for k in keys if S[k]["success_rate"] >= best - TIE]
    worst = min(keys, key=lambda k: S[k]["success_rate"])
    out.append(f"Reached most: {_names(top, labels)} ({_pct(best)} of the targets within the tolerance); "
               f"least: **{labels[worst]}** ({_pct(S[worst]['success_rate'])}).")
    # moved least: among the methods that reached as many as the best, else among all
    pool = top if len(top) > 1 else keys
    least = min(pool, key=lambda k: S[k]["angle_change_median_deg"])
    most = max(pool, key=lambda k: S[k]["angle_change_median_deg"])
    among = "of those" if pool is top else "of all"
    a_lo, a_hi = S[least]["angle_change_median_deg"], S[most]["angle_change_median_deg"]
    if a_hi - a_lo < 0.05 * max(a_hi, 1e-9) or _deg(a_lo) == _deg(a_hi):
        line = (f"Joint movement ({among}, median over the solves of the summed joint rotation from the start pose): "
                f"about the same for all, {_deg(a_lo)}-{_deg(a_hi)} degrees.")
    else:
        line = (f"Moved the joints least ({among}, median over the solves of the summed joint rotation from the start "
                f"pose): **{labels[least]}**, {_deg(a_lo)} degrees; most: **{labels[most]}**, {_deg(a_hi)}.")
    lower = [k for k in keys if k not in pool and S[k]["angle_change_median_deg"] < S[least]["angle_change_median_deg"]]
    if lower:
        line += (f" {_names(lower, labels)} moved less still, but reached fewer targets.")
    out.append(line)
    stuck = [k for k in keys if S[k].get("misses") and S[k].get("miss_at_limit_count", 0) >= max(2, S[k]["misses"] / 2)]
    if stuck:
        parts = []
        for k in stuck:
            lim, start = S[k]["miss_at_limit_deg"], S[k]["miss_at_limit_start_deg"]
            part = (f"of **{labels[k]}**'s {S[k]['misses']} misses, {S[k]['miss_at_limit_count']} end with "
                    f"`{S[k]['miss_at_limit_dof']}` at its limit, {_deg(lim)} degrees")
            if abs(lim - start) <= 10.0:
                part += (f" (it starts at {_deg(start)}, {_deg(abs(lim - start))} degrees away: the solve turned it "
                         "into the limit and it stayed there)")
            parts.append(part)
        out.append("Stuck against a joint limit: " + "; ".join(parts) + ".")
    inside = [k for k in keys if S[k]["violation_max_deg"] <= 0.01]
    outside = sorted((k for k in keys if S[k]["violation_max_deg"] > 0.01), key=lambda k: -S[k]["violation_max_deg"])
    if outside:
        parts = [f"**{labels[k]}** in {_pct(S[k]['violating_share'])} of the solves, by up to "
                 f"{_deg(S[k]['violation_max_deg'])} degrees (`{S[k]['violation_max_where']}`)" for k in outside]
        out.append("Outside the ASF joint limits (Blender's pose converted back to ASF dofs): " + "; ".join(parts)
                   + (f". Within them in every solve: {_names(inside, labels)}." if inside else "."))
    else:
        out.append("Every method kept every solve within the ASF joint limits.")
    off = sorted((k for k in keys if S[k]["off_axis_max_deg"] > 0.01), key=lambda k: -S[k]["off_axis_max_deg"])
    if off:
        out.append("Rotation about axes the ASF joint does not have (Blender's IK locks the missing axes, but it turns "
                   "a joint with two free axes by a swing about one axis in their plane, which differs from the "
                   "ASF's two Euler angles by a twist): " + "; ".join(
                       _up_to(labels[k], S[k]["off_axis_max_deg"], S[k]["off_axis_max_where"]) for k in off) + ".")
    fastest = min(keys, key=lambda k: S[k]["ms_median"])
    std = bl[0] if bl else None
    if std is not None and ik:
        ik_ms = [S[k]["ms_median"] for k in ik]
        lo, hi = min(ik_ms), max(ik_ms)
        lead = (f"**{labels[std]}** was the fastest" if fastest == std else
                f"fastest **{labels[fastest]}** ({_ms(S[fastest]['ms_median'])} ms median); **{labels[std]}**")
        out.append(f"Time per solve: {lead}, {_ms(S[std]['ms_median'])} ms median, {lo / S[std]['ms_median']:.1f}-"
                   f"{hi / S[std]['ms_median']:.1f}x less than ikpose's methods ({_ms(lo)}-{_ms(hi)} ms; Blender's is "
                   "compiled C++ and its time is one whole depsgraph evaluation of the armature).")
    return out


def overall(dcc: dict) -> str:
    """One sentence across the problems: how each Blender solver did on each."""
    labels = dcc["labels"]
    probs = [p["key"] for p in dcc["problems"]]
    parts = []
    for k in dcc["methods"]["blender"] + dcc["methods"]["ikpose"]:
        rates = " / ".join(_pct(dcc["results"][p][k]["summary"]["success_rate"]) for p in probs)
        parts.append(f"{labels[k]} {rates}")
    return f"Targets reached within the tolerance ({' / '.join(probs)}): " + "; ".join(parts) + "."


def write_dcc(doc, res: dict) -> None:
    """The DCC section into ``doc`` (the report's document), or the note why there is none."""
    doc.h(2, "DCC comparison: Blender's IK on the same problems")
    dcc = res.get("dcc")
    if dcc is None:
        doc.p(res.get("dcc_note") or "No Blender was found, so this run has no DCC comparison "
              "(`ikpose compare --blender PATH` names one).")
        return
    h = res["height"]
    doc.p(f"Blender {dcc['blender_version']}, headless, ran its own IK on an armature built from the same skeleton "
          "(each bone's local axes the ASF joint axes, dofs as IK locks, the ASF limits as Blender IK limits, no pole "
          f"targets), from the same start pose ({dcc['start_pose']}), to the same {dcc['targets']} random reachable "
          f"targets per problem as ikpose's methods; success means within the tolerance, "
          f"{dcc['tolerance']:.3g} units (1e-4 of the height). Blender's poses are converted back to ASF dofs to "
          "measure them in ASF terms. Blender's Standard solver starts from the pose every evaluation; iTaSC is "
          "reset to the start before each target. Its methods: "
          + ", ".join(f"**{dcc['labels'][k]}** (`{k}`)" for k in dcc["methods"]["blender"]) + ".")
    doc.p(overall(dcc))
    for p in dcc["problems"]:
        doc.h(3, p["label"])
        doc.p("Chain: " + ", ".join(f"`{b}`" for b in p["chain"]) + ".")
        doc.table(HEAD, table_rows(dcc, p["key"], h))
        for line in findings(dcc, p["key"]):
            doc.p(line)
    for w in dcc.get("warnings", ()):
        doc.p(f"Note: {w}.")
