"""The batched solver against the serial one (helpers of ``scripts/bench_solvers.py``).

``ikpose.solve_batch(problem, targets, start, method=key)`` on the chain's targets at each
batch size B: B = 1 solves every target alone, B = 100 solves them 100 at a time, B =
10,000 solves them repeated to fill the batch. Right after each batched call the same
method solves the same targets one by one with the serial ``solve``, and the methods take
turns call by call (A B C A B C), so the two are measured under the same load. Every figure
is the wall time of public calls (``time.perf_counter`` around them; never a kernel's own
``time_ms``): per solve, the batched call's time over B, against two serial figures of the
same targets: ``solve`` of a problem built beforehand with the target (as in the chain's
table), and ``with_targets`` + ``solve`` (the target set inside the timed call, as
``solve_batch`` does it: it takes targets, not built problems). "x serial" is the batched
per-solve time over the serial one (below 1: batching pays).

    python scripts/bench_batch.py [--skeleton ASF] [--targets N] [--sizes 1,100,10000] [--quick]
                                  [--json FILE]

runs it alone (``main``), with the numpy lock-step batched DLS (scripts/bench_numpy.py) on the
same targets in the same run.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

import ikpose
from benchmarks import common
from benchmarks.cases import Chain, IkposeSolve, make_chain


def batch_plan(n_targets: int, size: int) -> list[np.ndarray]:
    """Index arrays into the targets, one per call of batch ``size`` (at least every target once)."""
    calls = max(1, -(-n_targets // size))
    return [np.arange(c * size, (c + 1) * size) % n_targets for c in range(calls)]


def run_batches(chain: Chain, serial: dict[str, IkposeSolve], sizes: list[int]) -> dict:
    """``{key: {size: {"calls", "solves_per_s", "per_solve_ms", "serial_ms", "serial_set_ms",
    "success"}}}`` for every method of ``serial`` (its serial solver on the chain;
    ``serial_set_ms``: with_targets + solve); for a method ``solve_batch`` refuses,
    ``{key: {"unsupported": why}}``."""
    problems, out = {}, {}
    for key in serial:
        problem = chain.problem(key)
        try:
            ikpose.solve_batch(problem, chain.targets[:1], chain.start, method=key)  # warm
        except ikpose.IkposeError as exc:
            out[key] = {"unsupported": str(exc)}
            continue
        problems[key] = problem
        out[key] = {}
    runnable = list(problems)
    for size in sizes:
        plan = batch_plan(len(chain.targets), size)
        spent = {k: 0.0 for k in runnable}
        spent_serial = {k: 0.0 for k in runnable}
        spent_set = {k: 0.0 for k in runnable}
        ok = {k: [] for k in runnable}
        for c, idx in enumerate(plan):
            targets = chain.targets[idx]
            for j in range(len(runnable)):
                key = runnable[(c + j) % len(runnable)]
                t0 = time.perf_counter()
                r = ikpose.solve_batch(problems[key], targets, chain.start, method=key)
                spent[key] += time.perf_counter() - t0
                ok[key].append(np.asarray(r.converged, dtype=bool))
                spent_serial[key] += 1e-3 * sum(serial[key].solve(int(i)).ms for i in idx)
                spent_set[key] += 1e-3 * sum(serial[key].solve_target(int(i)).ms for i in idx)
        solves = len(plan) * size
        for key in runnable:
            out[key][size] = {"calls": len(plan), "solves_per_s": solves / spent[key],
                              "per_solve_ms": 1e3 * spent[key] / solves, "serial_ms": 1e3 * spent_serial[key] / solves,
                              "serial_set_ms": 1e3 * spent_set[key] / solves,
                              "success": float(np.concatenate(ok[key]).mean())}
    return out


def table(batched: dict, fmt, markdown) -> str:
    """The batched table (markdown) of :func:`run_batches`' result."""
    rows = []
    for key, per in batched.items():
        if "unsupported" in per:
            rows.append([key, "-", "-", "-", "-", "-", "-", f"not run: {per['unsupported']}"])
            continue
        for b, s in per.items():
            rows.append([key, f"{b:,}", f"{s['solves_per_s']:,.0f}", fmt(s["per_solve_ms"]), fmt(s["serial_ms"]),
                         fmt(s["per_solve_ms"] / s["serial_ms"]), fmt(s["serial_set_ms"]),
                         fmt(s["per_solve_ms"] / s["serial_set_ms"]), f"{100 * s['success']:.1f}"])
    return markdown(["method", "batch", "solves/s", "ms per solve", "serial ms (solve)", "x serial",
                     "serial ms (with_targets + solve)", "x that", "success %"], rows)


def main(argv=None) -> int:
    """The batched solver alone: every method's ``solve_batch`` against its serial solve,
    and DLS against the numpy lock-step batch; prints the tables, returns the exit status."""
    from benchmarks import numpy_refs as bench_numpy
    from benchmarks.solvers import DEFAULT_SKELETON, fmt, markdown

    ap = argparse.ArgumentParser(description="ikpose.solve_batch against the serial solver and numpy")
    ap.add_argument("--skeleton", default=str(DEFAULT_SKELETON))
    ap.add_argument("--effector", default="lhand")
    ap.add_argument("--targets", type=int, default=200)
    ap.add_argument("--sizes", default="1,100,10000", help="batch sizes, comma separated")
    ap.add_argument("--seed", type=int, default=2024)
    ap.add_argument("--quick", action="store_true", help="8 targets, batches of 1 and 16")
    ap.add_argument("--json", metavar="FILE", default=None, help="also write the results as JSON ('-': stdout)")
    args = ap.parse_args(argv)
    sizes = [1, 16] if args.quick else [int(x) for x in args.sizes.split(",") if x.strip()]
    n = 8 if args.quick else args.targets
    if not Path(args.skeleton).is_file():
        print(f"bench_batch: skeleton {args.skeleton} not found (pass --skeleton ASF)", file=sys.stderr)
        return 2
    out = sys.stderr if args.json == "-" else sys.stdout
    print(f"load average at the start: {list(os.getloadavg())}", file=out)
    chain = make_chain(ikpose.load_skeleton(args.skeleton), args.effector, n, args.seed)
    serial = {}
    for m in ikpose.methods():
        s = IkposeSolve(m.key, chain)
        if not s.unsupported:
            s.solve(0)
            serial[m.key] = s
    batched = run_batches(chain, serial, sizes)
    print(f"\n## Batched: ikpose.solve_batch ({len(chain.dofs)} dofs, {n} targets)\n\n"
          f"{table(batched, fmt, markdown)}", file=out)
    ref = bench_numpy.run_references(chain, [s for s in sizes if s > 1] or sizes, 2 if args.quick else 20)
    print(f"\n## Against plain numpy\n\n{bench_numpy.tables(ref, fmt, markdown)}", file=out)
    print(f"\nload average at the end: {list(os.getloadavg())}", file=out)
    report = {"batched": batched, "numpy_references": ref}
    common.emit_json(args.json, report)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
