"""FK speed and the first solve of a new process (helpers of ``scripts/bench_solvers.py``).

* :func:`fk_timings`: ``ikpose.forward_kinematics`` of one pose (microseconds a call, the
  median of repeated loops) and of a batched Pose of many frames (frames per second), the
  call the README documents for a motion (``forward_kinematics(skel, motion.poses)``).
* :func:`drag_frames`: the GUI's drag frame without the GUI: ``ikpose.drag_solve`` of the
  left hand round a circle with both feet pinned, every frame from the drag's start (the
  app's converge mode). The posing work is the frame's time less the solves' own
  ``time_ms`` (each DLS solve of the frame, summed by a wrapper on the solver's class).
* :func:`first_solve`: a fresh ``python -c`` that imports ikpose, loads the skeleton and
  solves one problem with DLS; its wall time from start to exit and, measured inside, from
  the import to the result. ``cold``: with ``NUMBA_CACHE_DIR`` pointed at an empty
  temporary folder, so the kernels compile from scratch and the real cache is untouched.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import ikpose
from benchmarks import common
from benchmarks.cases import Chain, random_dofs

SRC = Path(__file__).resolve().parents[2] / "src"


def fk_timings(chain: Chain, *, loops: int, number: int, frames: int, seed: int) -> dict:
    """One pose (us per call) and a motion of ``frames`` random in-limit poses (frames/s)."""
    skel = chain.skel
    rng = np.random.default_rng(seed)
    every = np.arange(skel.n_dofs)
    dofs = random_dofs(skel, every, max(number, frames), rng, chain.start.dofs)
    root = np.tile(np.asarray(chain.start.root_translation, dtype=float), (len(dofs), 1))
    poses = [ikpose.Pose(root[i].copy(), dofs[i].copy()) for i in range(number)]
    ikpose.forward_kinematics(skel, poses[0])  # compiled or loaded
    per_call = []
    for _ in range(loops):
        t0 = time.perf_counter()
        for p in poses:
            ikpose.forward_kinematics(skel, p)
        per_call.append((time.perf_counter() - t0) / number)
    motion = ikpose.Pose(root[:frames], dofs[:frames])
    ikpose.forward_kinematics(skel, motion[:2])
    per_motion, cpu = [], []
    for _ in range(max(3, loops // 5)):
        t0, c0 = time.perf_counter(), time.process_time()
        ikpose.forward_kinematics(skel, motion)
        per_motion.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)  # every thread's CPU: the rate an idle core would give
    return {"bones": int(skel.n_bones), "dofs": int(skel.n_dofs), "pose_us": 1e6 * float(np.median(per_call)),
            "motion_frames": int(frames),
            "motion_frames_per_s": frames / float(np.median(per_motion)),
            "motion_frames_per_cpu_s": frames / float(np.median(cpu)), "cores": len(os.sched_getaffinity(0))}


def drag_frames(skel, *, frames: int, chain: str = "root") -> dict:
    """``frames`` frames of a hand drag with both feet pinned: medians and p95 of the frame,
    of its solves and of the rest (the posing work), in ms."""
    rest = skel.rest_pose()
    hand = ikpose.forward_kinematics(skel, rest).ends[skel.index("lhand")]
    pins = tuple(ikpose.pin_handle(skel, rest, b) for b in ("lfoot", "rfoot"))
    radius = 0.15 * skel.height
    cls = type(ikpose.get_solver("dls"))
    spent = [0.0, 0]
    plain = cls.solve

    def timed_solve(self, *a, **k):
        res = plain(self, *a, **k)
        spent[0] += res.time_ms
        spent[1] += 1
        return res

    def task(i: int):
        a = 2 * np.pi * i / frames
        t = hand + radius * np.array([np.cos(a) - 1.0, np.sin(a), 0.3 * np.sin(a)])
        return ikpose.Task((ikpose.Handle("lhand", tuple(float(x) for x in t)),) + pins, chain=chain)

    cls.solve = timed_solve
    try:
        previous, walls, solves, count, converged = None, [], [], [], 0
        for i in range(-3, frames):  # three frames to start the drag (its build), then the frames timed
            spent[:] = [0.0, 0]
            t0 = time.perf_counter()
            res, _ = ikpose.drag_solve(skel, rest, previous, task(max(i, 0)), "dls")
            wall = (time.perf_counter() - t0) * 1e3
            previous = res.pose
            if i >= 0:
                walls.append(wall)
                solves.append(spent[0])
                count.append(spent[1])
                converged += bool(res.converged)
    finally:
        cls.solve = plain
    posing = np.array(walls) - np.array(solves)
    return {"frames": frames, "chain": chain, "frame_ms": float(np.median(walls)),
            "solve_ms": float(np.median(solves)), "posing_ms": float(np.median(posing)),
            "posing_p95_ms": float(np.percentile(posing, 95)), "solves_per_frame": float(np.mean(count)),
            "converged_pct": 100.0 * converged / frames}


_CODE = """
import json, sys, time
t0 = time.perf_counter()
import ikpose
a = json.loads(sys.argv[1])
skel = ikpose.load_skeleton(a["skeleton"])
problem = ikpose.IKProblem.build(skel, [ikpose.Goal(a["effector"], a["target"])],
                                 ikpose.IKSettings(tolerance=a["tolerance"], root_rotation=True))
r = ikpose.get_solver("dls").solve(problem, skel.rest_pose())
print(json.dumps({"seconds": time.perf_counter() - t0, "converged": bool(r.converged),
                  "numba": "numba" in sys.modules}))
"""

_CLI = """
import json, sys, time
t0 = time.perf_counter()
from ikpose.cli.main import main
a = json.loads(sys.argv[1])
rc = main(["solve", a["skeleton"], "--goal", a["effector"], *map(str, a["target"]), "--root", "rotate",
           "--tolerance", str(a["tolerance"])])
print(json.dumps({"seconds": time.perf_counter() - t0, "converged": rc == 0, "numba": "numba" in sys.modules}))
"""


_PHASES = """
import json, sys, time
a = json.loads(sys.argv[1])
t = [time.perf_counter()]
import numpy
t.append(time.perf_counter())
import numba
t.append(time.perf_counter())
import ikpose
t.append(time.perf_counter())
from numba.core.registry import cpu_target
cpu_target.typing_context.refresh()
cpu_target.target_context.refresh()
t.append(time.perf_counter())
skel = ikpose.load_skeleton(a["skeleton"])
problem = ikpose.IKProblem.build(skel, [ikpose.Goal(a["effector"], a["target"])],
                                 ikpose.IKSettings(tolerance=a["tolerance"], root_rotation=True))
t.append(time.perf_counter())
solver = ikpose.get_solver("dls")
r = solver.solve(problem, skel.rest_pose())
t.append(time.perf_counter())
r = solver.solve(problem, skel.rest_pose())
t.append(time.perf_counter())
print(json.dumps([b - a for a, b in zip(t[:-1], t[1:])]))
"""
#: the steps of :data:`_PHASES`, in order
PHASES = ("import numpy", "import numba", "import ikpose", "numba's typing and target registries",
          "load the skeleton, build the problem (FK's kernel loaded)", "the first solve (run's cached code loaded)",
          "a second solve (the solve itself)")


def startup_phases(chain: Chain, *, runs: int, timeout: float = 600.0) -> dict:
    """Where a warm-cache JIT process's time goes before its first solve: each step's median
    seconds over ``runs`` fresh processes (:data:`PHASES`)."""
    arg = json.dumps({"skeleton": str(chain.skel.path), "effector": chain.effector,
                      "target": [float(v) for v in chain.targets[0]], "tolerance": chain.tolerance})
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(SRC), os.environ.get("PYTHONPATH", "")]).rstrip(os.pathsep)}
    env["IKPOSE_AOT"] = "0"  # the JIT's steps (the ahead-of-time kernels skip the registries and the cache load)
    samples = []
    for _ in range(runs):
        proc = subprocess.run([sys.executable, "-c", _PHASES, arg], capture_output=True, text=True, env=env,
                              timeout=timeout)
        if proc.returncode != 0:
            tail = " | ".join(proc.stderr.strip().splitlines()[-3:])
            return {"error": f"the subprocess failed (exit status {proc.returncode}): {tail}"}
        samples.append(json.loads(proc.stdout.strip().splitlines()[-1]))
    med = np.median(np.array(samples), axis=0)
    return {"runs": runs, "steps": {name: float(v) for name, v in zip(PHASES, med, strict=True)}}


def aot_build(*, cold: bool, timeout: float = 1200.0) -> dict:
    """Seconds to build the ahead-of-time kernels (``ikpose.solvers.aot.build``) in a fresh
    process, into a temporary folder (the real build is untouched). pycc compiles the kernels
    the entry points call through numba's JIT: with ``cold`` an empty numba cache (a new
    install), else the real one (warm: only the module itself is compiled)."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(SRC), os.environ.get("PYTHONPATH", "")]).rstrip(os.pathsep)}
    with tempfile.TemporaryDirectory(prefix="ikpose-bench-aot-") as tmp:
        if cold:
            env["NUMBA_CACHE_DIR"] = str(Path(tmp) / "numba")
        code = f"from pathlib import Path; from ikpose.solvers.aot import build; print(build(Path({tmp!r}) / 'aot'))"
        t0 = time.perf_counter()
        proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=timeout)
        wall = time.perf_counter() - t0
    if proc.returncode != 0:
        return {"error": " | ".join(proc.stderr.strip().splitlines()[-3:])}
    return {"build_s": float(proc.stdout.strip().splitlines()[-1]), "wall_s": wall}


def aot_built() -> bool:
    """Whether this checkout's ahead-of-time kernels are built and fresh (a new process uses them)."""
    from ikpose.core import aot_loader

    return aot_loader.module() is not None


def first_solve(chain: Chain, *, runs: int, cold: bool, timeout: float = 1200.0, jit: bool = False,
                cli: bool = False) -> dict:
    """The first solve of ``runs`` fresh processes (warm cache; ``cold``: one process with an
    empty numba cache). Median seconds, wall and in-process, whether each converged and
    whether any imported numba. The processes use the ahead-of-time kernels when built,
    unless ``jit`` or ``cold``; ``cli``: ``ikpose solve SKEL --goal ...`` (its ``main``)."""
    arg = json.dumps({"skeleton": str(chain.skel.path), "effector": chain.effector,
                      "target": [float(v) for v in chain.targets[0]], "tolerance": chain.tolerance})
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(SRC), os.environ.get("PYTHONPATH", "")]).rstrip(os.pathsep)}
    if jit or cold:
        env["IKPOSE_AOT"] = "0"
    walls, inside, ok, numba = [], [], [], []
    with tempfile.TemporaryDirectory(prefix="ikpose-bench-numba-") as cache:
        if cold:
            env["NUMBA_CACHE_DIR"] = cache
        for _ in range(1 if cold else runs):
            t0 = time.perf_counter()
            proc = subprocess.run([sys.executable, "-c", _CLI if cli else _CODE, arg], capture_output=True, text=True,
                                  env=env, timeout=timeout)
            walls.append(time.perf_counter() - t0)
            if proc.returncode != 0:
                tail = " | ".join(proc.stderr.strip().splitlines()[-3:])
                return {"error": f"the subprocess failed (exit status {proc.returncode}): {tail}"}
            r = json.loads(proc.stdout.strip().splitlines()[-1])
            inside.append(r["seconds"])
            ok.append(r["converged"])
            numba.append(r["numba"])
    return {"runs": len(walls), "wall_s": float(np.median(walls)), "in_process_s": float(np.median(inside)),
            "converged": all(ok), "cold": cold, "numba": any(numba)}


def main(argv=None) -> int:
    """FK and the first solve of a new process (``--cold``: also with an empty numba cache);
    prints the tables, returns the exit status."""
    import argparse

    from benchmarks.cases import make_chain
    from benchmarks.solvers import DEFAULT_SKELETON, markdown

    ap = argparse.ArgumentParser(description="FK speed and a new process's first solve")
    ap.add_argument("--skeleton", default=str(DEFAULT_SKELETON))
    ap.add_argument("--effector", default="lhand")
    ap.add_argument("--quick", action="store_true", help="small loops, one warm start")
    ap.add_argument("--cold", action="store_true", help="also one first solve with an empty numba cache")
    ap.add_argument("--json", metavar="FILE", default=None, help="also write the results as JSON ('-': stdout)")
    args = ap.parse_args(argv)
    if not Path(args.skeleton).is_file():
        print(f"bench_fk_startup: skeleton {args.skeleton} not found (pass --skeleton ASF)", file=sys.stderr)
        return 2
    out = sys.stderr if args.json == "-" else sys.stdout
    print(f"load average at the start: {list(os.getloadavg())}", file=out)
    chain = make_chain(ikpose.load_skeleton(args.skeleton), args.effector, 2, 2024)
    fk = fk_timings(chain, loops=5 if args.quick else 30, number=20 if args.quick else 200,
                    frames=1000 if args.quick else 100_000, seed=2024)
    print("\n## Forward kinematics\n\n" + markdown(["what", "figure"], [
        [f"one pose ({fk['bones']} bones, {fk['dofs']} dofs)", f"{fk['pose_us']:.3g} us a call"],
        [f"motion ({fk['motion_frames']:,} frames)", f"{fk['motion_frames_per_s']:,.0f} frames/s"],
        ["motion: frames per second of CPU (all threads; x cores = idle cores' rate)",
         f"{fk['motion_frames_per_cpu_s']:,.0f} "
         f"({fk['cores']} cores: {fk['cores'] * fk['motion_frames_per_cpu_s']:,.0f})"]]),
        file=out)
    drags = [drag_frames(chain.skel, frames=20 if args.quick else 200, chain=c) for c in ("root", "limb")]
    print("\n## A drag frame (posing work besides the solve)\n\n" + markdown(
        ["drag", "frames", "frame ms", "solves ms", "posing ms (median)", "posing ms (p95)", "solves a frame",
         "converged %"],
        [[f"lhand round a circle, both feet pinned, chain {d['chain']}", str(d["frames"]), f"{d['frame_ms']:.3g}",
          f"{d['solve_ms']:.3g}", f"{d['posing_ms']:.3g}", f"{d['posing_p95_ms']:.3g}",
          f"{d['solves_per_frame']:.3g}", f"{d['converged_pct']:.0f}"] for d in drags]), file=out)
    runs = 1 if args.quick else 3
    starts = {}
    if aot_built():
        starts["warm, ahead-of-time kernels"] = first_solve(chain, runs=runs, cold=False)
        starts["warm, ahead-of-time kernels, `ikpose solve`"] = first_solve(chain, runs=runs, cold=False, cli=True)
    starts["warm, JIT"] = first_solve(chain, runs=runs, cold=False, jit=True)
    starts["warm, JIT, `ikpose solve`"] = first_solve(chain, runs=runs, cold=False, jit=True, cli=True)
    if args.cold:
        starts["cold, JIT"] = first_solve(chain, runs=1, cold=True)
        builds = {"warm": aot_build(cold=False), "cold": aot_build(cold=True)}
        print("\n## Building the ahead-of-time kernels (python -m ikpose.solvers.aot)\n\n" + markdown(
            ["numba cache", "build s", "process wall s"],
            [[k, "-", b["error"]] if "error" in b else [k, f"{b['build_s']:.3g}", f"{b['wall_s']:.3g}"]
             for k, b in builds.items()]), file=out)
        starts["aot build"] = builds
    phases = startup_phases(chain, runs=1 if args.quick else 3)
    if "error" in phases:
        print(f"\n## Where a new process's time goes\n\n{phases['error']}", file=out)
    else:
        print(f"\n## Where a new process's time goes (JIT, warm cache, median of {phases['runs']})\n\n" + markdown(
            ["step", "seconds"], [[k, f"{v:.3g}"] for k, v in phases["steps"].items()]), file=out)
    rows = [[k, "-", "-", "-", s["error"], "-"] if "error" in s else
            [k, str(s["runs"]), f"{s['wall_s']:.3g}", f"{s['in_process_s']:.3g}", "yes" if s["converged"] else "no",
             "yes" if s["numba"] else "no"]
            for k, s in starts.items() if k != "aot build"]
    print("\n## First solve of a new process\n\n" + markdown(
        ["numba cache", "runs", "wall s (median)", "import to result s", "converged", "numba imported"], rows),
        file=out)
    print(f"\nload average at the end: {list(os.getloadavg())}", file=out)
    report = {"fk": fk, "drag": drags, "first_solve": starts, "phases": phases}
    common.emit_json(args.json, report)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
