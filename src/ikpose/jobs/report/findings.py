"""Sentences the report writes from its own numbers: what a table shows, and where its
outliers come from (the largest single-iteration jumps near a singular pose, the time spent
at unreachable targets). Every figure in them is read from the run's results; a sentence is
only written when its numbers say so."""

from __future__ import annotations

from ikpose.solvers.methods import get_method

#: a single-iteration change above this (degrees) is called out and explained
BIG_JUMP_DEG = 45.0
#: an unreachable solve costing this many times a reachable one per iteration is explained
SLOW_FACTOR = 2.0


def _num(v: float) -> str:
    return f"{v:.0f}" if abs(v) >= 10 else f"{v:.2g}"


def _max_dtheta_deg() -> float | None:
    import math

    from ikpose.solvers import IKSettings

    v = IKSettings().max_dtheta
    return math.degrees(v) if v else None


def singular_findings(res: dict) -> list[str]:
    """The largest single-iteration jumps of the near-singular solves, and why they happen."""
    labels = res["config"]["labels"]
    out = []
    worst: dict = {}
    for e, er in res["effectors"].items():
        for key, m in er["methods"].items():
            for case in ("inside", "beyond"):
                c = m["singular"][case]
                j = c.get("max_jump")
                if j is not None and c["max_jump_deg"] > worst.get(key, (0.0,))[0]:
                    worst[key] = (c["max_jump_deg"], e, case, j)
    if not worst:
        return out
    cap = _max_dtheta_deg()
    for key, (deg, e, case, j) in sorted(worst.items(), key=lambda kv: -kv[1][0]):
        if deg < BIG_JUMP_DEG:
            continue
        why = []
        if j["restart"]:
            why.append("it is a restart: the error had stalled and the solver started again from a seeded perturbation")
        if j["nudge"]:
            why.append("the step includes the 0.1 rad nudge off the singular pose")
        if j["at_limit"]:
            why.append("the dof stopped at its joint limit")
        solver = get_method(key).solver
        if solver == "ccd" and not j["restart"]:
            why.append("CCD turns each joint straight to the angle that is best for that joint alone, in one update "
                       "with no cap on its size (the `max_angle` option sets one), so from a straight limb, where "
                       "the best angle is far from the start, it swings a long way at once")
        elif cap is not None and deg > cap + 1e-6 and not j["restart"] and not j["nudge"]:
            why.append(f"more than the {cap:.1f} degree step cap, because the cap applies to each dof's step and the "
                       "limits' projection moved this one again")
        out.append(f"**{labels[key]}**: its largest single-iteration change is {_num(deg)} degrees, on `{j['dof']}` "
                   f"(from {_num(j['from_deg'])} to {_num(j['to_deg'])}) in iteration {j['iteration']} of the `{e}` "
                   f"solve with the target {'just inside' if case == 'inside' else 'just beyond'} reach"
                   + (": " + "; ".join(why) if why else "") + ".")
    small = [labels[k] for k, v in worst.items() if v[0] < BIG_JUMP_DEG]
    if out and small and cap is not None:
        most = max(worst[k][0] for k, v in worst.items() if v[0] < BIG_JUMP_DEG)
        out.append(f"{', '.join(small)} never changed a dof by more than {_num(most)} degrees in one iteration "
                   f"here (their steps are capped at `max_dtheta` = {cap:.1f} degrees per dof).")
    return out


def unreachable_findings(res: dict) -> list[str]:
    """Why some methods take much longer at the unreachable targets than others."""
    labels = res["config"]["labels"]
    out = []
    for e, er in res["effectors"].items():
        rows = []
        for key, m in er["methods"].items():
            u, s = m["unreachable"], m["summary"]
            if not u["iterations"]:
                continue
            per_it = u["time_ms"] / u["iterations"]
            reach_per_it = None
            if s["ms_median"] and s["iterations_median"]:
                reach_per_it = s["ms_median"] / s["iterations_median"]
            rows.append((key, u, per_it, reach_per_it))
        if len(rows) < 2:
            continue
        fast = min(rows, key=lambda r: r[1]["time_ms"])
        slow = max(rows, key=lambda r: r[1]["time_ms"])
        if slow[1]["time_ms"] < SLOW_FACTOR * fast[1]["time_ms"]:
            continue
        key, u, per_it, reach = slow
        text = (f"At the unreachable `{e}` target **{labels[key]}** took {_num(u['time_ms'])} ms against "
                f"{_num(fast[1]['time_ms'])} ms for {labels[fast[0]]}: {u['iterations']} iterations (stopped: "
                f"{u['reason'].replace('_', ' ')}) at {per_it:.2g} ms each, against {fast[1]['iterations']} for "
                f"{labels[fast[0]]}")
        others = [r for r in rows if r is not slow and r[1]["time_ms"] >= SLOW_FACTOR * fast[1]["time_ms"]]
        if others:
            text += " (also slow: " + ", ".join(f"{labels[r[0]]} {_num(r[1]['time_ms'])} ms" for r in others) + ")"
        if reach and per_it > SLOW_FACTOR * reach:
            text += (f"; an iteration there costs {per_it / reach:.1f}x what it costs at a reachable target "
                     f"({reach:.2g} ms)")
            if get_method(key).solver == "jacobian":
                text += (", because beyond reach the linearised step overshoots: it is halved up to five times and "
                         "then the steepest-descent step is tried, each try a new evaluation of the chain")
                dls = next((r for r in rows if get_method(r[0]).solver == "dls"), None)
                if dls is not None and dls[3] and dls[2] < SLOW_FACTOR * dls[3]:
                    text += (f"; {labels[dls[0]]}, which raises its damping instead, paid {dls[2] / dls[3]:.1f}x its "
                             "reachable cost per iteration")
        out.append(text + ".")
    return out


def reachable_findings(res: dict) -> list[str]:
    """Which method reached most, and how the numeric and analytic Jacobians compare."""
    labels = res["config"]["labels"]
    out = []
    for e, er in res["effectors"].items():
        ms = er["methods"]
        rate = {k: m["summary"]["success_rate"] for k, m in ms.items()}
        best = max(rate.values())
        top = [labels[k] for k, v in rate.items() if v >= best - 1e-12]
        worst = min(rate, key=rate.get)
        fastest = min((k for k in ms if ms[k]["summary"]["ms_median"] is not None),
                      key=lambda k: ms[k]["summary"]["ms_median"], default=None)
        line = f"`{e}`: reached most: {', '.join(top)} ({100 * best:.0f}%)"
        if rate[worst] < best:
            line += f"; least: {labels[worst]} ({100 * rate[worst]:.0f}%)"
        if fastest is not None:
            line += f"; fastest to converge: {labels[fastest]} ({ms[fastest]['summary']['ms_median']:.2g} ms median)"
        out.append(line + ".")
        if "jacobian-analytic" in ms and "jacobian-numeric" in ms:
            a, n = ms["jacobian-analytic"], ms["jacobian-numeric"]
            same = sum(x == y for x, y in zip(a["iterations"], n["iterations"], strict=False))
            diff = max(abs(x - y) for x, y in zip(a["final_error"], n["final_error"], strict=False))
            t_a, t_n = a["summary"]["ms_median"], n["summary"]["ms_median"]
            text = (f"`{e}`: the numeric Jacobian took the same number of iterations as the analytic one in {same} of "
                    f"{len(a['iterations'])} solves, final errors differing by at most {diff:.2g} units")
            if t_a and t_n:
                text += f", and {t_n / t_a:.1f}x the time per solve ({t_n:.2g} against {t_a:.2g} ms median)"
            out.append(text + ".")
    return out


def rotation_findings(res: dict) -> list[str]:
    """Where each method puts the rotation along the chain (share in the two joints nearest
    the effector), from the run's numbers."""
    labels = res["config"]["labels"]
    out = []
    for e, er in res["effectors"].items():
        share = {}
        for k, m in er["methods"].items():
            v = m["rotation_per_joint_deg"]
            if v and None not in v and sum(v) > 0:
                share[k] = sum(v[:2]) / sum(v)
        if len(share) < 2:
            continue
        hi = max(share, key=share.get)
        lo = min(share, key=share.get)
        out.append(f"`{e}`: the two joints nearest the effector take {100 * share[hi]:.0f}% of **{labels[hi]}**'s "
                   f"rotation, the most of any method, and {100 * share[lo]:.0f}% of **{labels[lo]}**'s, the least.")
    return out
