#!/usr/bin/env python
"""Benchmark the IK solvers: every method, the whole body, the batched
solver, FK, a new process's first solve, and the peers (ikpy, roboticstoolbox-python's
``ik_LM``, Blender's IK), measured in one run, interleaved, on the same chain and targets.

    python scripts/bench.py solvers -- [--skeleton ASF] [--targets N] [--quick] [--json FILE]
                                    [--no-peers] [--no-blender] [--blender PATH] [--cold]
                                    [--doc FILE]

* The chain: the effector (``--effector``, default lhand) to the root, the root's rotation
  included; targets are the effector's end in random in-limit poses of its dofs (fixed
  seed), tolerance 1e-3 x the chain's length, limits on, the rest pose as the start.
* Whole body: the same effector with the feet and the head pinned (``--pins``), root free;
  then also the feet's orientations held and a posture term toward the rest pose.
* Tables: median and p95 ms a solve, success %, median iterations, and the median's ratio
  to ikpose DLS in the same table (ratios within one run are what counts: the machine is
  shared). ``--json FILE`` writes one JSON object there (``-``: stdout, the tables then
  go to stderr).
* The numpy references (scripts/benchmarks/numpy_refs.py): a plain numpy CCD with the same limits and
  a numpy lock-step batched DLS (struct of arrays), each against ikpose in the same run.
* A full run writes its tables to ``docs/benchmarks.md`` (``--doc``), stamped with the
  commit, the date and the machine (its load at the start and the end).

Only ikpose's public face is used (see scripts/benchmarks/cases.py). Helpers: bench_cases
(problems, the interleaved loop), bench_peers (ikpy, roboticstoolbox), bench_blender and
bl_bench_ik (Blender), bench_batch, bench_fk_startup.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import sys
from pathlib import Path

import numpy as np

import ikpose
from benchmarks import cases, common

ROOT = Path(__file__).resolve().parents[2]

DEFAULT_SKELETON = common.mocap() / "cmu" / "16.asf"
FULL = {"targets": 200, "batch_sizes": [1, 100, 10000], "fk_loops": 30, "fk_number": 200, "fk_frames": 100_000,
        "startup_runs": 3, "numpy_ccd_targets": 40, "numpy_batch_sizes": [100, 10000]}
QUICK = {"targets": 8, "batch_sizes": [1, 16], "fk_loops": 5, "fk_number": 20, "fk_frames": 1000, "startup_runs": 1,
         "numpy_ccd_targets": 2, "numpy_batch_sizes": [16]}
DOC = ROOT / "docs" / "benchmarks.md"
#: the sections of this run, (title, body), in order (what --doc writes)
SECTIONS: list[tuple[str, str]] = []


def fmt(v, digits: int = 3) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "-"
    return f"{v:.{digits}g}" if abs(v) < 10 ** digits else f"{v:.0f}"


def markdown(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    return "\n".join(lines + ["| " + " | ".join(r) + " |" for r in rows])


def solve_table(results: dict, labels: dict, unsupported: dict) -> str:
    """Method / peer, median ms, p95 ms, success %, median iterations, ratio to DLS."""
    dls = results.get("dls", {}).get("median_ms")
    rows = []
    for key, s in results.items():
        ratio = s["median_ms"] / dls if dls else None
        rows.append([labels.get(key, key), fmt(s["median_ms"]), fmt(s["p95_ms"]), f"{100 * s['success']:.1f}",
                     fmt(s["median_iterations"]), fmt(ratio)])
    rows += [[labels.get(k, k), "-", "-", "-", "-", f"not run: {why}"] for k, why in unsupported.items()]
    return markdown(["method / peer", "median ms", "p95 ms", "success %", "median iterations", "x DLS (median)"], rows)


def run_case(case, keys: list[str], peers: list) -> tuple[dict, dict, dict, dict]:
    """Interleaved solves of every method (and peer) on ``case``: (stats, unsupported, facts,
    the methods' solvers by key)."""
    solvers = [cases.IkposeSolve(k, case) for k in keys]
    unsupported = {s.key: s.unsupported for s in solvers if s.unsupported}
    runnable = [s for s in solvers if not s.unsupported]
    if not runnable:
        return {}, unsupported, {}, {}
    first = runnable[0]
    facts = {"dofs": first.n_dofs, "unknowns": first.n_unknowns, "targets": len(case.targets)}
    outcomes = cases.interleave(runnable + list(peers), len(case.targets))
    return {k: cases.stats(v) for k, v in outcomes.items()}, unsupported, facts, {s.key: s for s in runnable}


def section(title: str, body: str, out) -> None:
    SECTIONS.append((title, body))
    print(f"\n## {title}\n\n{body}", file=out, flush=True)


def parse_args(argv):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--skeleton", default=str(DEFAULT_SKELETON), help="ASF (or BVH) skeleton (default: CMU 16.asf)")
    ap.add_argument("--effector", default="lhand", help="the chain's effector bone (default lhand)")
    ap.add_argument("--pins", default="lfoot,rfoot,head", help="whole body: pinned bones, feet first")
    ap.add_argument("--targets", type=int, default=None, help="targets per case (default 200; --quick 8)")
    ap.add_argument("--seed", type=int, default=2024)
    ap.add_argument("--posture-stiffness", type=float, default=0.01,
                    help="whole body with orientation: the Posture term's stiffness (default 0.01)")
    ap.add_argument("--quick", action="store_true", help="tiny sizes: a smoke run of every section")
    ap.add_argument("--json", metavar="FILE", nargs="?", const="-", default=None,
                    help="write one JSON object to FILE ('-' or no FILE: stdout, the tables then on stderr)")
    ap.add_argument("--doc", metavar="FILE", default=None,
                    help="write the tables there, stamped (scripts/bench.py solvers keeps docs/benchmarks.md)")
    ap.add_argument("--no-peers", action="store_true", help="skip ikpy, roboticstoolbox and Blender")
    ap.add_argument("--no-blender", action="store_true", help="skip Blender")
    ap.add_argument("--blender", default=None, help="the Blender executable (default: IKPOSE_BLENDER, then PATH)")
    ap.add_argument("--no-startup", action="store_true", help="skip the new-process first solve")
    ap.add_argument("--cold", action="store_true", help="also a first solve with an empty numba cache (a temp dir)")
    args = ap.parse_args(argv)
    if args.targets is not None and args.targets < 1:
        ap.error("--targets must be >= 1")
    return args


def machine() -> dict:
    import datetime

    import numba

    return {"load_average_start": list(os.getloadavg()), "cpus": os.cpu_count(), "cpu": common.machine()["cpu"],
            "host": platform.node(), "system": platform.platform(), "python": platform.python_version(),
            "numpy": np.__version__, "numba": numba.__version__, "ikpose": ikpose.__version__,
            "commit": common.commit(),
            "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")}


def write_doc(path: Path, report: dict, argv: list[str]) -> None:
    """The run's tables as a markdown page, stamped with the commit, date and machine."""
    from ikpose.formats.textio import atomic_write_text

    m = report["machine"]
    lines = ["# Benchmarks", "",
             "Written by `scripts/bench_solvers.py` (do not edit by hand; run it again). Ratios are within this one "
             "run: the machine is shared, so absolute times move with its load.", "",
             f"- commit: {m['commit']}",
             f"- date: {m['date']}",
             f"- machine: {m['cpu']}, {m['cpus']} cpus ({m['system']}); python {m['python']}, numpy {m['numpy']}, "
             f"numba {m['numba']}",
             f"- load average (1, 5, 15 min) at the start: {', '.join(f'{v:.2f}' for v in m['load_average_start'])}; "
             f"at the end: {', '.join(f'{v:.2f}' for v in m.get('load_average_end', []))}",
             f"- command: `python scripts/bench.py solvers -- {' '.join(argv)}`".replace("  ", " "), ""]
    for title, body in SECTIONS:
        lines += [f"## {title}", "", body, ""]
    atomic_write_text(path, "\n".join(lines))


def main(argv=None) -> int:
    """Run the benchmark (``argv``: the command line's arguments), print its tables and
    write them (``--doc``, ``--json``); returns the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    args = parse_args(argv)
    SECTIONS.clear()
    out = sys.stderr if args.json == "-" else sys.stdout
    size = dict(QUICK if args.quick else FULL)
    if args.targets is not None:
        size["targets"] = args.targets

    def log(msg: str) -> None:
        print(msg, file=out, flush=True)

    report = {"machine": machine(), "sizes": size}
    log(f"# ikpose solver benchmark\n\nload average at the start: {report['machine']['load_average_start']} "
        f"({report['machine']['cpus']} cpus; python {report['machine']['python']}, numpy {np.__version__}, "
        f"numba {report['machine']['numba']})")
    if not Path(args.skeleton).is_file():
        print(f"bench_solvers: skeleton {args.skeleton} not found (pass --skeleton ASF)", file=sys.stderr)
        return 2
    try:
        skel = ikpose.load_skeleton(args.skeleton)
        chain = cases.make_chain(skel, args.effector, size["targets"], args.seed)
        pins = tuple(p.strip() for p in args.pins.split(",") if p.strip())
        body = cases.make_whole_body(chain, pins, args.seed)
        held = cases.make_whole_body(chain, pins, args.seed, orientation=True,
                                     posture_stiffness=args.posture_stiffness)
    except ikpose.IkposeError as exc:
        print(f"bench_solvers: {exc}", file=sys.stderr)
        return 2
    keys = [m.key for m in ikpose.methods()]
    labels = {}
    names = skel.dof_names()
    log(f"\nskeleton {args.skeleton}: {skel.n_bones} bones, {skel.n_dofs} dofs; chain {args.effector} -> "
        f"{skel.names[0]}: {len(skel.chain(chain.bone))} bones, {len(chain.dofs)} dofs "
        f"({', '.join(names[d] for d in chain.dofs)}), length {chain.length:.4g}, tolerance {chain.tolerance:.4g}; "
        f"{size['targets']} targets (seed {args.seed}); start: the rest pose; methods: {', '.join(keys)}")

    peers, peer_facts = [], {}
    if not args.no_peers:
        from benchmarks import peers as bench_peers

        peers, peer_facts = bench_peers.make_peers(chain, log)
        labels.update({p.key: p.label for p in peers})
    results, unsupported, facts, serial = run_case(chain, keys, peers)
    if facts.get("dofs") != len(chain.dofs):
        log(f"note: the problem moves {facts.get('dofs')} dofs, the chain has {len(chain.dofs)}")
    blender_facts = {}
    if not args.no_peers and not args.no_blender:
        from benchmarks import blender_peer as bench_blender

        outcomes, blender_facts = bench_blender.run_blender(chain, args.blender, log)
        if "skipped" in blender_facts:
            log(f"peer Blender: skipped: {blender_facts['skipped']}")
        labels.update(bench_blender.labels())
        results.update({k: cases.stats(v) for k, v in outcomes.items()})
    peer_facts["blender"] = blender_facts
    report["chain"] = {**facts, "effector": args.effector, "length": chain.length, "tolerance": chain.tolerance,
                       "dof_names": [names[d] for d in chain.dofs], "results": results, "unsupported": unsupported,
                       "peers": peer_facts}
    skipped = {k: f["skipped"] for k, f in peer_facts.items() if "skipped" in f}
    section(f"Chain: {args.effector} to the root ({len(chain.dofs)} dofs, limits on, tolerance "
            f"{chain.tolerance:.3g} = 1e-3 x chain length)", solve_table(results, labels, {**unsupported, **skipped}),
            out)
    if not args.no_peers:
        log("\nPeers: success is the final distance <= the tolerance (by ikpose's FK for ikpy and roboticstoolbox). "
            "ikpy takes no distance tolerance (its defaults). Blender: times measured inside Blender (IK on minus "
            "the same evaluation with the constraint muted), run after the others, not interleaved with them.")

    for key, case, title in (("whole_body", body, f"Whole body: {args.effector} + pins {', '.join(pins)}, root free"),
                             ("whole_body_held", held, f"Whole body, feet orientation held + posture "
                                                        f"(stiffness {args.posture_stiffness:g})")):
        res, uns, f, _ = run_case(case, keys, [])
        report[key] = {**f, "free_dofs_for_targets": [names[d] for d in case.dofs], "results": res,
                       "unsupported": uns}
        section(f"{title} ({f.get('dofs')} dofs + root translation)", solve_table(res, {}, uns), out)

    from benchmarks import batch as bench_batch

    batched = bench_batch.run_batches(chain, serial, size["batch_sizes"])
    for key, why in unsupported.items():  # a method that refuses the chain (limbs only) is not batched either
        batched.setdefault(key, {"unsupported": why})
    report["batched"] = batched
    section("Batched: ikpose.solve_batch (each call followed by the serial solve of the same targets)",
            bench_batch.table(batched, fmt, markdown), out)

    from benchmarks import startup as bench_fk_startup

    fk = bench_fk_startup.fk_timings(chain, loops=size["fk_loops"], number=size["fk_number"],
                                     frames=size["fk_frames"], seed=args.seed)
    report["fk"] = fk
    section("Forward kinematics", markdown(["what", "figure"], [
        [f"one pose ({fk['bones']} bones, {fk['dofs']} dofs)",
         f"{fk['pose_us']:.3g} us a call (median of {size['fk_loops']} loops of {size['fk_number']} calls)"],
        [f"motion ({fk['motion_frames']:,} frames, one batched Pose)", f"{fk['motion_frames_per_s']:,.0f} frames/s"]]),
        out)

    if not args.no_startup:
        starts = {"warm": bench_fk_startup.first_solve(chain, runs=size["startup_runs"], cold=False)}
        if args.cold:
            starts["cold"] = bench_fk_startup.first_solve(chain, runs=1, cold=True)
        report["first_solve"] = starts
        rows = [[k, "-", "-", "-", s["error"]] if "error" in s else
                [k, str(s["runs"]), f"{s['wall_s']:.3g}", f"{s['in_process_s']:.3g}", "yes" if s["converged"] else "no"]
                for k, s in starts.items()]
        section("First solve of a new process (python -c: import, load, build, solve)",
                markdown(["numba cache", "runs", "wall s (median)", "import to result s", "converged"], rows), out)

    from benchmarks import numpy_refs as bench_numpy

    ref = bench_numpy.run_references(chain, size["numpy_batch_sizes"], size["numpy_ccd_targets"])
    report["numpy_references"] = ref
    section("Against plain numpy (the same chain, limits and tolerance)", bench_numpy.tables(ref, fmt, markdown), out)

    if cases.MISSING_EXPORTS:
        log(f"\nnote: ikpose does not export {', '.join(sorted(cases.MISSING_EXPORTS))}; taken from ikpose.solvers")
    report["missing_exports"] = sorted(cases.MISSING_EXPORTS)
    report["machine"]["load_average_end"] = list(os.getloadavg())
    log(f"\nload average at the end: {report['machine']['load_average_end']}")
    doc = args.doc  # scripts/bench.py solvers writes docs/benchmarks.md; --doc FILE writes a page of its own
    if doc and doc != "-":
        write_doc(Path(doc), report, argv)
        log(f"tables written to {doc}")
    common.emit_json(args.json, report)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
