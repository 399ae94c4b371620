"""The solver benchmark cannot rot: ``scripts/bench.py solvers --quick`` on the bundled
skeleton (always there), no peers, tiny sizes, must finish and give a table row with numbers
for every method key in every section, and JSON that agrees."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

import ikpose
from conftest import ROOT
from ikpose.formats.resources import default_skeleton_path

BENCH = ROOT / "scripts" / "bench.py"


def sections(tables: str) -> dict[str, str]:
    """Markdown sections by the start of their title."""
    return {part.split("\n", 1)[0]: part for part in tables.split("\n## ")[1:]}


def row(section: str, key: str) -> list[str]:
    """The cells of the first row of ``section`` whose first cell is ``key``."""
    for line in section.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if line.startswith("|") and cells[0] == key:
            return cells
    raise AssertionError(f"no row for {key!r} in:\n{section}")


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    """``bench.py solvers --quick``, the one benchmark entry, as a contributor runs it."""
    out = tmp_path_factory.mktemp("bench") / "solvers.json"
    proc = subprocess.run([sys.executable, str(ROOT / "scripts" / "bench.py"), "solvers", "--quick", "--json", str(out),
                           "--", "--no-peers", "--targets", "4", "--skeleton", str(default_skeleton_path())],
                          capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return json.loads(out.read_text())["data"], proc.stdout


def test_quick_run_has_every_method_in_every_table(quick_run):
    report, tables = quick_run
    keys = [m.key for m in ikpose.methods()]
    found = sections(tables)
    chain = next(v for k, v in found.items() if k.startswith("Chain"))
    wb = next(v for k, v in found.items() if k.startswith("Whole body: "))
    held = next(v for k, v in found.items() if k.startswith("Whole body, feet"))
    batched = next(v for k, v in found.items() if k.startswith("Batched"))
    for key in keys:
        cells = row(chain, key)
        if key in report["chain"]["unsupported"]:  # a limbs-only method on a chain to the root
            assert ikpose.get_method(key).limbs_only and "not run:" in cells[5], cells
        else:
            assert float(cells[1]) > 0 and float(cells[2]) >= float(cells[1]), cells  # median ms, p95 ms
            assert 0 <= float(cells[3]) <= 100, cells
            stats = report["chain"]["results"][key]
            assert stats["n"] == 4 and 0 <= stats["success"] <= 1 and stats["median_ms"] > 0
        row(wb, key)
        row(held, key)  # numbers, or "not run: <why>" for a method that refuses those terms
        assert key in report["batched"]
        if "unsupported" not in report["batched"][key]:
            assert float(row(batched, key)[2].replace(",", "")) > 0  # solves/s
    assert float(row(chain, "dls")[5]) == 1.0  # the ratio column is against DLS
    for key, why in report["whole_body_held"]["unsupported"].items():
        assert "not run:" in row(held, key)[5] and why


def test_quick_run_reports_the_chain_fk_and_first_solve(quick_run):
    report, tables = quick_run
    skel = ikpose.load_skeleton(default_skeleton_path())
    assert report["chain"]["dofs"] == len(skel.chain_dofs("lhand"))  # the chain includes the root's rotation
    assert f"{report['chain']['dofs']} dofs" in tables
    assert report["fk"]["bones"] == skel.n_bones and report["fk"]["pose_us"] > 0
    assert math.isfinite(report["fk"]["motion_frames_per_s"])
    warm = report["first_solve"]["warm"]
    assert warm["converged"] and 0 < warm["in_process_s"] <= warm["wall_s"]
    assert "load average at the start" in tables and "load average at the end" in tables


def test_quick_run_measures_the_numpy_references(quick_run):
    report, tables = quick_run
    ref = next(v for k, v in sections(tables).items() if k.startswith("Against plain numpy"))
    ccd = row(ref, "CCD, one target at a time (median ms)")
    assert float(ccd[1]) > 0 and float(ccd[3]) > 0 and float(ccd[5]) > 0
    batch = report["numpy_references"]["batch"]
    assert batch and all(b["numpy"]["solves_per_s"] > 0 and b["ikpose"]["solves_per_s"] > 0 for b in batch.values())


def test_the_numpy_references_solve_the_chain():
    """The numpy lock-step DLS and CCD answer in ikpose's terms: a converged item's end, by
    ikpose's FK, is within the tolerance; most targets converge."""
    bench_cases, _, _ = _bench_modules()
    from benchmarks import numpy_refs as bench_numpy

    skel = ikpose.load_skeleton(default_skeleton_path())
    chain = bench_cases.make_chain(skel, "lhand", 12, 11)
    dls = bench_numpy.NumpyBatchDLS(chain)
    Q, converged, iterations = dls.solve(chain.targets)
    assert converged.mean() >= 0.75 and np.all(iterations <= bench_numpy.MAX_ITERATIONS)
    for i in np.flatnonzero(converged):
        assert dls.error(i, Q[i]) <= chain.tolerance
    ccd = bench_numpy.NumpyCCD(chain)
    outcomes = [ccd.solve(i) for i in range(4)]
    assert all(o.ok == (o.error <= chain.tolerance) for o in outcomes) and any(o.ok for o in outcomes)


def test_missing_skeleton_is_one_line_and_exit_2(tmp_path):
    proc = subprocess.run([sys.executable, str(BENCH), "solvers", "--quick", "--", "--skeleton",
                           str(tmp_path / "none.asf")], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.strip().count("\n") == 0 and "none.asf" in proc.stderr and "Traceback" not in proc.stderr


def _bench_modules():
    """The benchmark's helper modules (scripts/benchmarks/), imported as bench.py imports them."""
    if str(ROOT / "scripts") not in sys.path:
        sys.path.insert(0, str(ROOT / "scripts"))
    from benchmarks import blender_peer, cases, peers

    return cases, peers, blender_peer


def _rotation(axis, angle):
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * k @ k


def test_the_peers_serial_chain_is_ikposes_chain():
    """The revolute chain the peers (ikpy, roboticstoolbox) are built from gives ikpose's FK:
    a product of rotations about the zero-pose axes through the zero-pose pivots."""
    cases, peers, _ = _bench_modules()
    skel = ikpose.load_skeleton(default_skeleton_path())
    chain = cases.make_chain(skel, "lhand", 2, 7)
    sc = peers.serial_chain(chain)
    assert sorted(sc.order.tolist()) == sorted(skel.chain_dofs("lhand").tolist())
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = rng.uniform(np.maximum(sc.lower, -math.pi), np.minimum(sc.upper, math.pi))
        R, t = np.eye(3), np.zeros(3)  # world transform x -> R x + t, joints root first
        for axis, pivot, angle in zip(sc.axes, sc.pivots, q, strict=False):
            Rj = _rotation(axis, angle)
            R, t = R @ Rj, R @ (pivot - Rj @ pivot) + t
        assert np.allclose(R @ sc.tip + t, peers.ikpose_end(chain, sc, q), atol=1e-9 * skel.height)


@pytest.mark.blender
def test_blender_peer_times_the_same_chain():
    """Blender builds the chain (FK within float32 of ikpose's) and solves every target with
    both of its solvers; each outcome has a time and its final distance."""
    from ikpose.jobs.blender.runner import find_blender

    if find_blender() is None:
        pytest.fail("Blender not found: scripts/setup.sh installs Debian's 'blender'; or set IKPOSE_BLENDER",
                    pytrace=False)
    cases, _, blender = _bench_modules()
    skel = ikpose.load_skeleton(default_skeleton_path())
    chain = cases.make_chain(skel, "lhand", 3, 5)
    outcomes, facts = blender.run_blender(chain, None, lambda msg: None)
    assert "skipped" not in facts, facts
    assert facts["fk_max_diff"] <= 1e-2 * chain.tolerance
    assert len(skel.rest_pose().dofs[skel.dof_slice(0)]) == 3  # the root turns, so the chain runs to it
    assert facts["chain_count"] == len(skel.chain("lhand")) + 1  # every bone, and the tip bone with the constraint
    assert set(outcomes) == {"blender-standard", "blender-itasc"}
    for solves in outcomes.values():
        assert len(solves) == 3
        assert all(math.isfinite(s.ms) and math.isfinite(s.error) and s.ok == (s.error <= chain.tolerance)
                   for s in solves)


def test_every_suite_of_the_entry_imports_and_takes_the_protocol():
    """``bench.py list`` names every suite; each suite's module imports (as bench.py imports it)
    and takes ``--quick`` and ``--json FILE`` (its ``--help`` shows both)."""
    proc = subprocess.run([sys.executable, str(BENCH), "list"], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    names = [line.split()[0] for line in proc.stdout.splitlines() if line.strip()]
    assert {"solvers", "batch", "core", "two-bone", "mirror", "big-motion", "gui", "record", "anim", "cleanup",
            "prior"} <= set(names)
    code = ("import sys, importlib, contextlib, io; sys.path.insert(0, sys.argv[1]); import bench\n"
            "for name, (mod, _) in bench.SUITES.items():\n"
            "    m = importlib.import_module(mod); out = io.StringIO()\n"
            "    with contextlib.redirect_stdout(out):\n"
            "        try: m.main(['--help'])\n"
            "        except SystemExit: pass\n"
            "    assert '--quick' in out.getvalue() and '--json' in out.getvalue(), name\n"
            "print('ok')\n")
    proc = subprocess.run([sys.executable, "-c", code, str(ROOT / "scripts")], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0 and proc.stdout.strip() == "ok", proc.stdout[-2000:] + proc.stderr[-2000:]
