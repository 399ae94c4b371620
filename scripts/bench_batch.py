"""The batched solver against the serial one (helpers of ``scripts/bench_solvers.py``).

``ikpose.solve_batch(problem, targets, start, method=key)`` on the chain's targets at each
batch size B: B = 1 solves every target alone, B = 100 solves them 100 at a time, B =
10,000 solves them repeated to fill the batch. Right after each batched call the same
method solves the same targets one by one with the serial ``solve`` (timed solve by solve,
as in the chain's table), and the methods take turns call by call (A B C A B C), so the
two are measured under the same load. Per-solve time is the call's wall time over B; its
ratio to the serial per-solve time of the same targets says whether batching pays.
"""

from __future__ import annotations

import time

import numpy as np

import ikpose
from bench_cases import Chain, IkposeSolve


def batch_plan(n_targets: int, size: int) -> list[np.ndarray]:
    """Index arrays into the targets, one per call of batch ``size`` (at least every target once)."""
    calls = max(1, -(-n_targets // size))
    return [np.arange(c * size, (c + 1) * size) % n_targets for c in range(calls)]


def run_batches(chain: Chain, serial: dict[str, IkposeSolve], sizes: list[int]) -> dict:
    """``{key: {size: {"calls", "solves_per_s", "per_solve_ms", "serial_ms", "success"}}}``
    for every method of ``serial`` (its serial solver on the chain); for a method
    ``solve_batch`` refuses, ``{key: {"unsupported": why}}``."""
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
        solves = len(plan) * size
        for key in runnable:
            out[key][size] = {"calls": len(plan), "solves_per_s": solves / spent[key],
                              "per_solve_ms": 1e3 * spent[key] / solves, "serial_ms": 1e3 * spent_serial[key] / solves,
                              "success": float(np.concatenate(ok[key]).mean())}
    return out
