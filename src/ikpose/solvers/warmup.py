"""Compile (or load from numba's disk cache) every kernel before it is needed.

numba compiles a kernel the first time it is called: about half a minute for the solver
kernels on a cold cache, a fraction of a second once they are cached on disk. ``setup.sh``
runs ``python -m ikpose.solvers.warmup`` after installing: it first builds the ahead-of-time
kernels (:mod:`ikpose.solvers.aot`), then warms the cache before first use; the GUI calls
:func:`start_in_background` and shows "compiling solvers (first run)" until :func:`ready`
(it never calls a kernel that is still compiling, so the window does not freeze). A cold
compile runs in a child process: LLVM compiling in the GUI's process, beside the software
OpenGL driver's own LLVM, can abort the process.
"""

from __future__ import annotations

import subprocess
import sys
import threading
import time

import numpy as np

_READY = threading.Event()
_STARTED: list = []
_LOCK = threading.Lock()
_ERROR: list[BaseException] = []


def _tiny_skeleton():
    from ikpose.formats.asf import parse_asf
    from ikpose.formats.asf_skeleton import compile_skeleton

    text = """:version 1.10
:name warmup
:units
  length 1
  angle deg
:root
  order TX TY TZ RX RY RZ
  axis XYZ
  position 0 0 0
  orientation 0 0 0
:bonedata
  begin
    name a
    direction 0 1 0
    length 1
    axis 0 0 0 XYZ
    dof rx ry rz
    limits (-90 90) (-90 90) (-90 90)
  end
  begin
    name b
    direction 0 1 0
    length 1
    axis 0 0 0 XYZ
    dof rx
    limits (0 150)
  end
:hierarchy
  begin
    root a
    a b
  end
"""
    return compile_skeleton(parse_asf(text, path="<warmup>"))


def warm_up() -> float:
    """Run every kernel a solve, a batch or FK uses once, on a tiny problem; returns the
    seconds it took. (The evaluation entry points for tests and tools compile on first use.)"""
    from ikpose.core.fk import PARALLEL_FRAMES, forward_kinematics
    from ikpose.core.skeleton import Pose
    from ikpose.solvers import Aim, Goal, IKProblem, IKSettings, Orientation, Pole, Posture, solve_batch
    from ikpose.solvers.methods import method_solver, methods

    t0 = time.perf_counter()
    with _LOCK:
        skel = _tiny_skeleton()
        pose = skel.rest_pose()
        forward_kinematics(skel, pose)
        for frames in (2, PARALLEL_FRAMES):  # the serial kernel and the threads' (fk_kernels.fk_frames)
            forward_kinematics(skel, Pose(np.zeros((frames, 3)), np.zeros((frames, skel.n_dofs))))
        goals = [Goal("b", (0.5, 1.5, 0.2)), Orientation("b", tuple(map(tuple, np.eye(3)))),
                 Aim("a", (0.0, 3.0, 1.0)), Pole("b", (0.0, 1.0, 2.0)), Posture()]
        prob = IKProblem.build(skel, goals, IKSettings(max_iterations=3))
        simple = IKProblem.build(skel, goals[:2], IKSettings(max_iterations=3))
        for m in methods():
            if m.limbs_only:  # closed forms over the kernels warmed here (the tiny chain is no limb)
                continue
            solver = method_solver(m.key)
            p = prob if all(isinstance(g, solver.supports) for g in prob.goals) else simple
            solver.solve(p, pose)
        solve_batch(simple, np.zeros((2, 1, 3)), pose)
    from ikpose.solvers.kernels import mark_warm

    mark_warm()
    _READY.set()
    return time.perf_counter() - t0


def ready() -> bool:
    """No background warm-up is still compiling (False only between
    :func:`start_in_background` and the end of its work; a caller that never started one
    compiles on first use)."""
    return not _STARTED or _READY.is_set()


def failed() -> BaseException | None:
    """The error of a background warm-up that failed, if any."""
    return _ERROR[0] if _ERROR else None


def start_in_background() -> threading.Thread:
    """Warm up on a daemon thread (the GUI's first frames need no solver): a cold cache is
    filled by a child ``python -m ikpose.solvers.warmup`` first, then the kernels load."""
    def work():
        try:
            from ikpose.solvers.kernels import cache_is_warm

            if not cache_is_warm():
                try:
                    subprocess.run([sys.executable, "-m", "ikpose.solvers.warmup"], stdout=subprocess.DEVNULL,
                                   stderr=subprocess.DEVNULL, timeout=900, check=False)
                except (OSError, subprocess.SubprocessError):
                    pass  # compile here, then
            warm_up()
        except BaseException as exc:  # reported by the app, never raised in a thread
            _ERROR.append(exc)
            _READY.set()

    _STARTED.append(True)
    t = threading.Thread(target=work, name="ikpose-warmup", daemon=True)
    t.start()
    return t


def main() -> int:
    """Build the ahead-of-time kernels (:mod:`ikpose.solvers.aot`: the serial solve and FK,
    about 15 s), then fill numba's cache (the batch kernels, and the JIT fallback)."""
    import os

    from ikpose.solvers import aot

    os.environ["IKPOSE_AOT"] = "0"  # this process warms the JIT's cache
    aot.main()
    print("ikpose: compiling the solver kernels (cached on disk after the first time)...", flush=True)
    print(f"ikpose: kernels ready in {warm_up():.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
