"""Benchmark of the animation layer (suite ``anim``): baking long clips with plants, and the
timeline's playback and scrubbing.

1. **Both feet planted throughout**: a CMU walk (16_15 from the shared mocap, else a clip of
   the CMU library) looped in place (its root held over its first position) to 72,000 frames
   (10 minutes at 120 fps; ``--quick``: 7,200), both feet planted from the first frame to the
   last: every frame is a two-foot solve (position and flat orientation of each foot, limb
   chains, poles, hard limits). Reported: frames/s of solve time (inside ``solve_batch``) and
   of the whole bake (interpolation, anchors, grouping, blending, the slip check).
2. **Stance plants**: the same walk looped travelling on, each foot planted over each of its
   stance phases (foot speed under 0.4% of the height per frame) with 6-frame fades: the work
   a foot-skate clean-up hands the bake.
   Beside them, the reference the issue quotes, measured in the same process: ``solve_batch``
   with two foot *position* goals over the clip's frames from its first pose.
3. **Playback / scrub** on the bundled skeleton (docs/animation/walk.json) with two plants:
   the timeline's cost per shown frame while playing (baked frames from the cache), per
   scrubbed frame right after an edit (the edit's reach re-baked), and a cold bake of it.

``python scripts/bench_anim.py [--quick] [--json OUT.json]``; ``main(argv)`` returns 0.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from benchmarks import common
from ikpose.anim import Animation, Constraint, bake, load_animation
from ikpose.core.fk import forward_kinematics
from ikpose.core.skeleton import Pose
from ikpose.formats.amc import Motion
from ikpose.formats.loading import load_motion, load_skeleton

ROOT = common.ROOT

MOCAP = common.mocap()
LIBRARY = common.library()


def find_clip(mocap: Path, library: Path):
    """16_15 (a walk) of the shared mocap, else 16_21 of the CMU library, else None."""
    for folder, asf, amc in ((mocap / "cmu", "16.asf", "16_15.amc"), (library, "16.asf", "16_21.amc")):
        if (folder / asf).is_file() and (folder / amc).is_file():
            return folder / asf, folder / amc
    return None


def looped(motion: Motion, n: int, *, in_place: bool) -> Motion:
    """``motion`` repeated to ``n`` frames; ``in_place``: the root's horizontal position held
    at its first frame's, else each loop carried on from where the last one ended."""
    F = len(motion)
    idx = np.arange(n) % F
    rt = np.asarray(motion.poses.root_translation, float)[idx].copy()
    if in_place:
        rt[:, [0, 2]] = rt[0, [0, 2]]
    else:
        travel = rt[F - 1] - rt[0]
        travel[1] = 0.0
        rt += (np.arange(n) // F)[:, None] * travel
    dofs = np.asarray(motion.poses.dofs, float)[idx]
    return Motion(motion.path, np.arange(1, n + 1), Pose(rt, dofs), True)


def stance_ranges(skel, motion: Motion, bone: str, *, speed: float = 0.004, shortest: int = 24) -> list[tuple]:
    """Frame ranges (1-based, inclusive) where ``bone``'s end moves less than ``speed`` x height per frame."""
    ends = np.asarray(forward_kinematics(skel, motion.poses).ends)[:, skel.index(bone)]
    slow = np.r_[False, np.linalg.norm(np.diff(ends, axis=0), axis=1) < speed * skel.height, False]
    edges = np.flatnonzero(np.diff(slow.astype(int)))
    out = []
    for a, b in zip(edges[::2], edges[1::2], strict=True):
        if b - a >= shortest:
            out.append((int(a) + 1 + 6, int(b) - 6))  # room for the fades inside the stance
    return out


def bake_case(name: str, anim: Animation) -> dict:
    bake(Animation(anim.skeleton, anim.fps, anim.first, min(anim.last, anim.first + 50), base=anim.base,
                   constraints=tuple(c for c in anim.constraints if c.frames[1] <= anim.first + 50)))  # warm
    t0 = time.perf_counter()
    baked = bake(anim)
    total = time.perf_counter() - t0
    st = baked.stats
    slip = max((s.max_slip for s in baked.slips), default=0.0)
    return {"case": name, "frames": anim.n_frames, "constraints": len(anim.constraints),
            "frames_solved": st.frames_solved, "solve_s": st.solve_ms / 1e3, "total_s": total,
            "solve_fps": st.frames_solved / max(st.solve_ms / 1e3, 1e-9), "total_fps": anim.n_frames / total,
            "max_slip_of_height": slip / anim.skeleton.height}


def playback(quick: bool) -> dict:
    """The timeline on the bundled walk with two plants: per-frame costs (GL-free)."""
    from ikpose.app import commands as C
    from ikpose.app import timeline as T

    anim = load_animation(ROOT / "docs" / "animation" / "walk.json")
    anim = Animation(anim.skeleton, anim.fps, anim.first, anim.last, keys=anim.keys,
                     constraints=(Constraint("plant", "lfoot", (3, 12), 3), Constraint("plant", "rfoot", (23, 32), 3)),
                     skeleton_path=anim.skeleton_path)
    bake(anim)  # the kernels loaded
    t0 = time.perf_counter()
    cold = bake(anim)
    cold_s = time.perf_counter() - t0
    st = C.new_state(anim.skeleton, skeleton_path=anim.skeleton_path)
    T.start(st, anim)
    n = 600 if quick else 3000
    T.toggle_play(st)
    t0 = time.perf_counter()
    for _ in range(n):
        T.tick(st, 1.0 / 30.0)  # one animation frame per app frame
        st.fk()
    play_s = (time.perf_counter() - t0) / n
    st.timeline.playing = False
    m = 40 if quick else 200
    t0 = time.perf_counter()
    for k in range(m):  # an edit, then the next scrubbed frame: the edit's reach is re-baked
        f = 1 + (k * 7) % anim.n_frames
        T.show(st, f)
        st.pose.dofs[st.skeleton.dof_index("lhumerus.rx")] += 0.01
        T.insert_key(st, undo=False)
        T.show(st, f + 1)
        st.fk()
    edit_s = (time.perf_counter() - t0) / m
    t0 = time.perf_counter()
    for k in range(n):  # scrubbing across the range (cached)
        T.show(st, 1 + (k * 13) % anim.n_frames)
        st.fk()
    scrub_s = (time.perf_counter() - t0) / n
    return {"frames": anim.n_frames, "cold_bake_ms": cold_s * 1e3, "cold_solve_ms": cold.stats.solve_ms,
            "play_frame_ms": play_s * 1e3, "play_fps": 1.0 / play_s, "scrub_frame_ms": scrub_s * 1e3,
            "scrub_fps": 1.0 / scrub_s, "edit_then_scrub_ms": edit_s * 1e3, "edit_then_scrub_fps": 1.0 / edit_s}


def baseline(skel, motion: Motion, n: int) -> dict:
    """The issue's reference in this process: ``solve_batch`` with two foot position goals
    (limb chains) on ``n`` frames of the clip, all from its first frame's pose."""
    import ikpose
    from ikpose.solvers.goals import Position

    fk = forward_kinematics(skel, motion.poses)
    ends = np.asarray(fk.ends)
    lf, rf = skel.index("lfoot"), skel.index("rfoot")
    P = ikpose.IKProblem.build(skel, [Position("lfoot", tuple(ends[0, lf]), chain="limb"),
                                      Position("rfoot", tuple(ends[0, rf]), chain="limb")],
                               ikpose.IKSettings(chain_length="limb"))
    T = np.stack([ends[:, lf], ends[:, rf]], axis=1)[np.arange(n) % len(motion)]
    ikpose.solve_batch(P, T[:16], motion.poses[0])
    t0 = time.perf_counter()
    ikpose.solve_batch(P, T, motion.poses[0])
    return {"case": "baseline: solve_batch, two foot position goals from frame 1", "frames": n, "constraints": 2,
            "frames_solved": n, "solve_s": time.perf_counter() - t0, "total_s": time.perf_counter() - t0,
            "solve_fps": n / (time.perf_counter() - t0), "total_fps": n / (time.perf_counter() - t0),
            "max_slip_of_height": float("nan")}


def catmull_rom(kf: np.ndarray, vals: np.ndarray, frames: np.ndarray) -> np.ndarray:
    """Cardinal (Catmull-Rom) tangents, not clamped: the usual smooth curve that overshoots."""
    m = np.zeros_like(vals)
    m[1:-1] = (vals[2:] - vals[:-2]) / (kf[2:] - kf[:-2])[:, None]
    i = np.clip(np.searchsorted(kf, frames, side="right") - 1, 0, len(kf) - 2)
    h = (kf[i + 1] - kf[i]).astype(float)
    t = ((frames - kf[i]) / h)[:, None]
    t2, t3 = t * t, t * t * t
    return ((2 * t3 - 3 * t2 + 1) * vals[i] + (t3 - 2 * t2 + t) * h[:, None] * m[i] + (-2 * t3 + 3 * t2) * vals[i + 1]
            + (t3 - t2) * h[:, None] * m[i + 1])


def slerp_dofs(skel, kf: np.ndarray, vals: np.ndarray, frames: np.ndarray) -> np.ndarray:
    """Per-joint rotation slerp between keys (joints with ``dof rx ry rz``), back to their dofs."""
    from ikpose.core.rotations import axis_angle_matrix, euler_to_matrix, matrix_to_euler, rotation_vector

    out = np.zeros((len(frames), vals.shape[1]))
    i = np.clip(np.searchsorted(kf, frames, side="right") - 1, 0, len(kf) - 2)
    t = (frames - kf[i]) / (kf[i + 1] - kf[i])
    for col in range(0, vals.shape[1], 3):
        for r, (k, tt) in enumerate(zip(i, t, strict=True)):
            a, b = euler_to_matrix(vals[k, col:col + 3], "xyz"), euler_to_matrix(vals[k + 1, col:col + 3], "xyz")
            v = rotation_vector(a.T @ b)
            n = float(np.linalg.norm(v))
            m = a if n < 1e-12 else a @ axis_angle_matrix(v / n, tt * n)
            out[r, col:col + 3] = matrix_to_euler(m, "xyz")
    return out


def interpolation(skel, motion: Motion, every: int = 30, *, at_limits: bool = False) -> list[dict]:
    """Keys every ``every`` frames of a real clip (its 3-dof joints), the frames between
    rebuilt by each method: how far from the clip, overshoot of the keys around, frames out
    of the ASF limits, the velocity change across keys. ``at_limits``: every other key's
    values pushed onto the nearer limit (a pose keyed against its limits)."""
    from ikpose.anim.curves import interpolate

    cols = []
    for b in range(1, skel.n_bones):
        sl = skel.dof_slice(b)
        if skel.dof_tokens[b] == ("rx", "ry", "rz"):
            cols += list(range(sl.start, sl.stop))
    dofs = np.asarray(motion.poses.dofs, float)[:, cols]
    n = (len(dofs) - 1) // every * every + 1
    frames = np.arange(n, dtype=float)
    kf = np.arange(0, n, every)
    vals = dofs[kf].copy()
    lim = skel.limits[cols]
    if at_limits:
        near = np.where(np.abs(vals - lim[:, 0]) < np.abs(vals - lim[:, 1]), lim[:, 0], lim[:, 1])
        vals[1::2] = np.where(np.isfinite(near[1::2]), near[1::2], vals[1::2])
    lo, hi = np.minimum(lim[:, 0], vals.min(0)), np.maximum(lim[:, 1], vals.max(0))  # the keys' own values allowed
    methods = {"linear": lambda: interpolate(kf, vals, ["linear"] * len(kf), frames),
               "smooth (monotone cubic, auto-clamped)": lambda: interpolate(kf, vals, ["smooth"] * len(kf), frames),
               "Catmull-Rom cubic (unclamped)": lambda: catmull_rom(kf, vals, frames),
               "quaternion slerp per joint": lambda: slerp_dofs(skel, kf, vals, frames)}
    i = np.clip(np.searchsorted(kf, frames, side="right") - 1, 0, len(kf) - 2)
    klo, khi = np.minimum(vals[i], vals[i + 1]), np.maximum(vals[i], vals[i + 1])
    rows = []
    for name, f in methods.items():
        v = f()
        over = np.maximum(v - khi, klo - v)
        out_lim = (v < lo - 1e-9) | (v > hi + 1e-9)
        vel = np.diff(v, axis=0)
        jump = np.abs(vel[kf[1:-1]] - vel[kf[1:-1] - 1]).max()
        rows.append({"method": name, "rms_deg": float(np.degrees(np.sqrt(np.mean((v - dofs[:n]) ** 2)))),
                     "overshoot_deg": float(np.degrees(max(over.max(), 0.0))),
                     "frames_out_of_limits": int(out_lim.any(axis=1).sum()), "frames": n,
                     "velocity_jump_deg": float(np.degrees(jump))})
    return rows


def interp_table(rows: list[dict]) -> str:
    out = ["| method | rms from the clip (deg) | worst overshoot of its keys (deg) | frames out of limits | "
           "velocity change across a key (deg/frame) |", "|---|---:|---:|---:|---:|"]
    for r in rows:
        out.append(f"| {r['method']} | {r['rms_deg']:.2f} | {r['overshoot_deg']:.2f} | "
                   f"{r['frames_out_of_limits']} of {r['frames']} | {r['velocity_jump_deg']:.3f} |")
    return "\n".join(out)


def table(rows: list[dict]) -> str:
    head = "| case | frames | solved | solve s | solve frames/s | total s | total frames/s | max slip / height |"
    out = [head, "|---|---:|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        slip = "-" if r["max_slip_of_height"] != r["max_slip_of_height"] else f"{r['max_slip_of_height']:.1e}"
        out.append(f"| {r['case']} | {r['frames']:,} | {r['frames_solved']:,} | {r['solve_s']:.2f} | "
                   f"{r['solve_fps']:,.0f} | {r['total_s']:.2f} | {r['total_fps']:,.0f} | "
                   f"{slip} |")
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="7,200 frames instead of 72,000; fewer playback frames")
    ap.add_argument("--frames", type=int, default=None, metavar="N", help="frames of the long clip (a smoke run)")
    ap.add_argument("--json", default=None, metavar="OUT.json", help="write the numbers as JSON")
    ap.add_argument("--mocap", default=str(MOCAP), help="the shared mocap folder (default $IKPOSE_MOCAP)")
    ap.add_argument("--library", default=str(LIBRARY), help="the CMU library (default $IKPOSE_LIBRARY)")
    args = ap.parse_args(argv)
    n = args.frames if args.frames else (7200 if args.quick else 72000)
    out: dict = {"frames": n, "bakes": []}
    clip = find_clip(Path(args.mocap), Path(args.library))
    if clip is None:
        print(f"no CMU walk under {args.mocap} or {args.library}: the bake cases are skipped")
    else:
        skel = load_skeleton(clip[0])
        motion = load_motion(clip[1], skel)
        before = baseline(skel, motion, n)  # the load on a shared machine changes: the reference before and after
        still = looped(motion, n, in_place=True)
        both = (Constraint("plant", "lfoot", (1, n), 0), Constraint("plant", "rfoot", (1, n), 0))
        out["bakes"].append(bake_case(f"{Path(clip[1]).name} x{n // len(motion) + 1} in place, both feet planted "
                                      "throughout", Animation(skel, 120.0, 1, n, base=still, constraints=both)))
        walk = looped(motion, n, in_place=False)
        cons = []
        for bone in ("lfoot", "rfoot"):
            cons += [Constraint("plant", bone, r, 6) for r in stance_ranges(skel, walk, bone)]
        out["bakes"].append(bake_case(f"{Path(clip[1]).name} looped walking on, {len(cons)} stance plants",
                                      Animation(skel, 120.0, 1, n, base=walk, constraints=tuple(cons))))
        after = baseline(skel, motion, n)
        before["case"] += " (before the bakes)"
        after["case"] += " (after them)"
        out["bakes"] += [before, after]
        print(table(out["bakes"]))
        out["interpolation"] = interpolation(skel, motion)
        print(f"\nkeys every 30 frames of {Path(clip[1]).name} (its 3-dof joints), the frames between rebuilt:")
        print(interp_table(out["interpolation"]))
        out["interpolation_at_limits"] = interpolation(skel, motion, at_limits=True)
        print("\nthe same with every other key on its joints' limits:")
        print(interp_table(out["interpolation_at_limits"]))
    out["playback"] = p = playback(args.quick)
    print(f"\nbundled skeleton, walk.json ({p['frames']} frames) with two plants: cold bake {p['cold_bake_ms']:.1f} ms "
          f"(solve {p['cold_solve_ms']:.1f} ms)")
    print(f"  playback {p['play_frame_ms']:.3f} ms a frame ({p['play_fps']:,.0f} fps of timeline work); "
          f"scrubbing {p['scrub_frame_ms']:.3f} ms ({p['scrub_fps']:,.0f} fps); "
          f"an edit then the next frame {p['edit_then_scrub_ms']:.1f} ms ({p['edit_then_scrub_fps']:,.0f} fps)")
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
