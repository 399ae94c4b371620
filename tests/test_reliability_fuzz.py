"""The attack, kept in the suite. Seeded, grammar-aware mutants of the shared
ASF and AMC files (:mod:`mutants`) go through ``ikpose info``, ``fk`` and ``solve`` (in-process,
through ``ikpose.cli.main.main``); mutants of the shared BVH through its reader and FK and
through ``info``, ``fk``, ``solve`` and ``export``; JSON-aware mutants of a task file (huge and
long numbers, NaN, deep nesting, wrong types, escapes, long names) through ``solve --task``
(and ``--save-task``). Every run must exit 0 with finite output (strict JSON, no ``null``
where a number is promised), or 2 with exactly one line on stderr naming the file (and, where
it names a line, one the file has), free of terminal escapes and short; never a traceback, a
numpy overflow warning or a hang (``signal.alarm`` per run). About a minute in all."""

from __future__ import annotations

import contextlib
import io
import json
import random
import re
import signal
import warnings

import numpy as np
import pytest

from conftest import AMC_PAIRS, ASF_FILES, MOCAP, need_mocap
from ikpose.cli.main import main
from ikpose.errors import BvhError
from mutants import mutate, mutate_json

pytestmark = pytest.mark.slow  # a sweep: seeded mutants of every shared file

#: mutants per seed group; groups are separate tests so that a failure names its seed
MUTANTS_PER_GROUP = 90
GROUPS = range(6)
RUN_SECONDS = 20  # a run taking longer is a hang
#: JSON keys whose null is the documented "none" (an unlimited side of a joint limit, the
#: root's parent), not a number gone missing
NULL_ALLOWED = {"limits_deg", "parent", "warnings"}


class Hang(Exception):
    pass


def _alarm(signum, frame):
    raise Hang()


def run_cli(argv: list[str]) -> tuple[object, str, str]:
    """(exit status | "hang" | "traceback", stdout, stderr) of one in-process run."""
    out, err = io.StringIO(), io.StringIO()
    old = signal.signal(signal.SIGALRM, _alarm)
    signal.alarm(RUN_SECONDS)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err), warnings.catch_warnings():
            warnings.simplefilter("error", RuntimeWarning)  # an overflow is a bug, not a warning
            try:
                rc = main(argv)
            except SystemExit as exc:
                rc = exc.code
    except Hang:
        return "hang", out.getvalue(), err.getvalue()
    except BaseException as exc:  # noqa: BLE001 - exactly what must never happen
        import traceback

        return "traceback", out.getvalue(), "".join(traceback.format_exception(exc))
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)
    return rc, out.getvalue(), err.getvalue()


def _strict(text: str):
    def refuse(name):
        raise ValueError(f"non-finite JSON constant {name}")

    return json.loads(text, parse_constant=refuse)


def missing_numbers(obj, key=None, allowed=NULL_ALLOWED) -> list[str]:
    """Where a JSON value that should be a number is null or not finite."""
    if key in allowed:
        return []
    if obj is None:
        return [str(key)]
    if isinstance(obj, float) and not np.isfinite(obj):
        return [str(key)]
    if isinstance(obj, dict):
        return [m for k, v in obj.items() for m in missing_numbers(v, k, allowed)]
    if isinstance(obj, list):
        return [m for v in obj for m in missing_numbers(v, key, allowed)]
    return []


def check_run(argv, rc, out, err, mutated, n_lines, effector, null_allowed=NULL_ALLOWED) -> str | None:
    """Why this run breaks the contract, or None."""
    if rc in ("hang", "traceback"):
        return f"{rc}: {err.strip()[-800:]}"
    if rc == 0:
        if "--json" in argv:
            try:
                bad = missing_numbers(_strict(out), allowed=null_allowed)
            except ValueError as exc:
                return f"exit 0 with bad JSON: {exc}"
            if bad:
                return f"exit 0 with null / non-finite numbers at {sorted(set(bad))[:5]}"
        elif re.search(r"\bnan\b", out):
            return "exit 0 with nan in the text"
        return None
    if rc != 2:
        return f"exit {rc}: {err.strip()[-300:]}"
    lines = err.strip().splitlines()
    if len(lines) != 1:
        return f"exit 2 with {len(lines)} lines on stderr: {err.strip()[-500:]}"
    line = lines[0]
    if "\x1b" in line or "\x9b" in line or len(line) > 2500:
        return f"exit 2 with terminal escapes or {len(line)} characters on stderr: {line[:300]!r}"
    if str(mutated) not in line and effector not in line:  # or an error about the effector or its target
        return f"exit 2 without naming the file: {line}"
    m = re.search(re.escape(str(mutated)) + r":(\d+):", line)
    if m and not 1 <= int(m.group(1)) <= n_lines + 1:
        return f"exit 2 naming line {m.group(1)} of a {n_lines}-line file: {line}"
    return None


def short_amc(path, frames: int = 10) -> str:
    """The header and the first ``frames`` frames of an AMC (mutants stay quick to solve)."""
    text = path.read_bytes().decode("utf-8", "replace")
    lines = text.split("\n")
    starts = [i for i, line in enumerate(lines) if line.strip().isdigit()]
    end = starts[frames] if len(starts) > frames else len(lines)
    return "\n".join(lines[:end]) + "\n"


@pytest.mark.parametrize("group", GROUPS)
def test_asf_and_amc_mutants_through_info_fk_and_solve(group, tmp_path, capfd):
    need_mocap()
    rng = random.Random(1200 + group)
    pairs = [(MOCAP / a, MOCAP / m) for a, m in AMC_PAIRS]
    failures = []
    for k in range(MUTANTS_PER_GROUP):
        if rng.random() < 0.45:
            asf, amc = rng.choice(pairs)
            asf_text, amc_text = None, short_amc(amc)
            amc_text, what = mutate(amc_text, rng, k)  # every kind of edit in every group
        else:
            asf = rng.choice(ASF_FILES)
            asf_text, what = mutate(asf.read_bytes().decode("utf-8", "replace"), rng, k)
            amc, amc_text = None, None
        asf_path = tmp_path / f"m{k}.asf"
        if asf_text is None:
            asf_path = asf
        else:
            asf_path.write_bytes(asf_text.encode("utf-8", "surrogatepass"))
        effector = "lhand" if rng.random() < 0.8 else "root"
        target = [str(rng.choice([-1e1, 5.0, 12.5, -3e0, 0.0])) for _ in range(3)]
        if amc_text is not None:
            amc_path = tmp_path / f"m{k}.amc"
            amc_path.write_bytes(amc_text.encode("utf-8", "surrogatepass"))
            mutated, n_lines = amc_path, amc_text.count("\n") + 1
            runs = [["fk", str(asf_path), "--amc", str(amc_path), "--all-frames", "--json"],
                    ["fk", str(asf_path), "--amc", str(amc_path), "--frame", "3", "--json"],
                    ["solve", str(asf_path), "--amc", str(amc_path), "--effector", effector, "--target", *target,
                     "--json", "--max-iterations", "30"]]
        else:
            mutated, n_lines = asf_path, asf_text.count("\n") + 1
            runs = [["info", str(asf_path), "--json"], ["info", str(asf_path)], ["fk", str(asf_path), "--json"]]
            runs += [["solve", str(asf_path), "--effector", effector, "--target", *target, "--json", "--solver", solver,
                      "--max-iterations", "30"] for solver in ("dls", rng.choice(["ccd", "jacobian"]))]
        for argv in runs:
            rc, out, err = run_cli(argv)
            why = check_run(argv, rc, out, err, mutated, n_lines, effector)
            if why:
                failures.append(f"seed {1200 + group} mutant {k} ({what}) {' '.join(argv[:1])}: {why}")
    captured = capfd.readouterr()
    lapack = [line for line in (captured.out + captured.err).splitlines() if "illegal value" in line]
    assert not failures, "\n".join(failures[:10])
    assert not lapack, lapack[:3]  # LAPACK complaining of NaN inputs (written past Python's stderr)


def short_bvh(text: str, frames: int = 20) -> str:
    """The hierarchy and the first ``frames`` motion lines, with the frame count to match."""
    head, motion = text.split("MOTION", 1)
    lines = motion.lstrip("\r\n").splitlines()
    rows = [line for line in lines[2:] if line.strip()][:frames]
    return head + f"MOTION\nFrames: {len(rows)}\n{lines[1]}\n" + "\n".join(rows) + "\n"


def test_bvh_mutants_through_the_reader_and_its_fk(tmp_path):
    m = need_mocap()
    from ikpose.formats.bvh_fk import bvh_fk
    from ikpose.formats.bvh_parse import read_bvh

    base = short_bvh((m / "bvh/imusim_16_15.bvh").read_bytes().decode("utf-8", "replace"))
    rng = random.Random(1212)
    failures = []
    for k in range(120):
        text, what = mutate(base, rng, k)
        path = tmp_path / f"m{k}.bvh"
        path.write_bytes(text.encode("utf-8", "surrogatepass"))
        old = signal.signal(signal.SIGALRM, _alarm)
        signal.alarm(RUN_SECONDS)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("error", RuntimeWarning)
                bvh = read_bvh(path)
                pos = np.asarray(bvh_fk(bvh))
                if not np.isfinite(pos).all():
                    failures.append(f"mutant {k} ({what}): non-finite positions")
        except BvhError as exc:
            if not str(exc).startswith(str(path)):
                failures.append(f"mutant {k} ({what}): error without the file: {exc}")
        except BaseException as exc:  # noqa: BLE001
            failures.append(f"mutant {k} ({what}): {type(exc).__name__}: {exc}")
        finally:
            signal.alarm(0)
            signal.signal(signal.SIGALRM, old)
    assert not failures, "\n".join(failures[:10])


BVH_GROUPS = range(2)
#: BVH states no units and no version: ``info --json`` has null there, as documented
BVH_NULL_ALLOWED = NULL_ALLOWED | {"units", "version"}
BVH_MUTANTS_PER_GROUP = 40


@pytest.mark.parametrize("group", BVH_GROUPS)
def test_bvh_mutants_through_info_fk_solve_and_export(group, tmp_path):
    m = need_mocap()
    base = short_bvh((m / "bvh/imusim_16_15.bvh").read_bytes().decode("utf-8", "replace"), frames=8)
    rng = random.Random(2000 + group)
    failures = []
    for k in range(BVH_MUTANTS_PER_GROUP):
        text, what = mutate(base, rng, k)
        path = tmp_path / f"m{k}.bvh"
        path.write_bytes(text.encode("utf-8", "surrogatepass"))
        n_lines = text.count("\n") + 1
        effector = rng.choice(["lhand", "rfoot", "head"])
        target = [str(rng.choice([-1e1, 5.0, 12.5, 0.0])) for _ in range(3)]
        runs = [["info", str(path), "--json"], ["fk", str(path), "--all-frames", "--json"],
                ["solve", str(path), "--effector", effector, "--target", *target, "--frame", "2", "--json",
                 "--solver", rng.choice(["dls", "ccd", "fabrik"]), "--max-iterations", "20"]]
        if k % 4 == 0:
            runs.append(["export", str(path), "--out", str(tmp_path / f"out{k}.bvh")])
        if k % 4 == 1:
            runs.append(["info", str(path)])
        for argv in runs:
            rc, out, err = run_cli(argv)
            why = check_run(argv, rc, out, err, path, n_lines, effector, BVH_NULL_ALLOWED)
            if why:
                failures.append(f"seed {2000 + group} mutant {k} ({what}) {argv[0]}: {why}")
    assert not failures, "\n".join(failures[:10])


def task_file_text() -> str:
    """A task file of the CMU 16 skeleton with every kind of handle and option in it."""
    import math

    from ikpose.posing.handles import Handle, RootMotion, Task
    from ikpose.posing.taskfile import task_text

    handles = (Handle("lhand", (10.0, 20.0, 5.0), pole=(12.0, 15.0, -8.0), twist=10.0),
               Handle("rfoot", (-3.1, 0.4, 1.2), pinned=True, orientation=np.eye(3).tolist()),
               Handle("head", None, aim=(0.0, 30.0, 40.0)),
               Handle("rhand", (-10.0, 18.0, 4.0), weight=2.0, chain=3))
    task = Task(handles, RootMotion.NONE, "limb", {"lowerback": 6.0}, {"ltibia.rx": math.radians(25)}, 1.0)
    return task_text(task, "16.asf")


TASK_GROUPS = range(2)
TASK_MUTANTS_PER_GROUP = 60


@pytest.mark.parametrize("group", TASK_GROUPS)
def test_task_file_mutants_through_solve(group, tmp_path):
    asf = need_mocap("cmu/16.asf")
    base = task_file_text()
    rng = random.Random(3000 + group)
    failures = []
    for k in range(TASK_MUTANTS_PER_GROUP):
        text, what = mutate_json(base, rng, k)
        path = tmp_path / f"t{k}.json"
        path.write_bytes(text.encode("utf-8", "surrogatepass"))
        n_lines = text.count("\n") + 1
        saved = tmp_path / f"saved{k}.json"
        argv = ["solve", str(asf), "--task", str(path), "--json", "--max-iterations", "20",
                "--solver", rng.choice(["dls", "jacobian", "sdls"])]  # methods that take every goal kind
        if k % 3 == 0:
            argv += ["--save-task", str(saved)]
        rc, out, err = run_cli(argv)
        why = check_run(argv, rc, out, err, path, n_lines, "\0")
        if not why and rc == 0 and saved.exists():
            try:
                _strict(saved.read_text())  # what --save-task wrote is strict JSON, read back the same
                from ikpose.posing.taskfile import load_task

                load_task(saved)
            except Exception as exc:  # noqa: BLE001
                why = f"--save-task wrote a file that does not read back: {type(exc).__name__}: {exc}"
        if why:
            failures.append(f"seed {3000 + group} mutant {k} ({what}): {why}")
    assert not failures, "\n".join(failures[:10])
