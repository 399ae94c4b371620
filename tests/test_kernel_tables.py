"""The kernels' tables are read by name from one layout, and a solve never ends worse than
its start (the best pose seen is returned)."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import MOCAP, mocap_params
from ikpose import Goal, IKProblem, IKSettings, load_skeleton
from ikpose.core.fk import forward_kinematics
from ikpose.posing import Handle, Task, solve_task
from ikpose.solvers.bundle_pack import pack, table_slice
from ikpose.solvers.kernels import bundle
from ikpose.solvers.kernels.layout import HEADER, SIZES, TABLE_NAMES, TABLES
from ikpose.solvers.methods import method_solver


def _random_tables(seed: int) -> tuple[dict, dict]:
    rng = np.random.default_rng(seed)
    sizes = {k: int(rng.integers(1, 7)) for k in SIZES if k != "T1"}
    full = dict(sizes, T1=sizes["T"] + 1)
    tables = {}
    for name, dtype, shape in TABLES:
        dims = tuple(full[d] if isinstance(d, str) else d for d in shape)
        if np.dtype(dtype) == np.float64:
            tables[name] = rng.normal(size=dims)
        else:
            tables[name] = rng.integers(-5, 50, size=dims)
    return sizes, tables


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_unpack_gives_every_table_by_name(seed):
    sizes, tables = _random_tables(seed)
    ib, fb = pack(sizes, tables)
    P = bundle.unpack(ib, fb)
    assert P._fields == ("n_dofs",) + TABLE_NAMES
    assert P.n_dofs == sizes["n_dofs"]
    for name, _, shape in TABLES:
        got = getattr(P, name)
        assert got.ndim == len(shape), name
        np.testing.assert_array_equal(got.reshape(np.shape(tables[name])), tables[name], err_msg=name)
    # the Python side finds a table where the kernels do
    np.testing.assert_array_equal(fb[table_slice(ib, "p_w")], tables["p_w"])
    np.testing.assert_array_equal(ib[table_slice(ib, "t_row")], tables["t_row"])
    assert table_slice(ib, "sk_i").start == HEADER


def test_pack_refuses_a_table_of_the_wrong_shape():
    sizes, tables = _random_tables(3)
    tables["lo"] = np.zeros(sizes["n"] + 1)
    with pytest.raises(ValueError, match="table lo"):
        pack(sizes, tables)


CMU = sorted(MOCAP.glob("cmu/*.asf")) if MOCAP.is_dir() else []


def _straight_out(skel, hand: str, upper: str, distance: float) -> np.ndarray:
    """A target ``distance`` beyond the hand along the rest arm's line (rest is already the
    nearest pose to it, or nearly)."""
    fk = forward_kinematics(skel, skel.rest_pose())
    end, top = fk.ends[skel.index(hand)], fk.starts[skel.index(upper)]
    d = end - top
    return end + distance * d / np.linalg.norm(d)


@pytest.mark.parametrize("path", mocap_params(CMU))
@pytest.mark.parametrize("method", ["jacobian-analytic", "jacobian-numeric", "dls", "sdls"])
def test_an_unreachable_arm_target_never_ends_farther_than_the_start(path, method):
    skel = load_skeleton(path)
    rest = skel.rest_pose()
    target = _straight_out(skel, "lhand", "lhumerus", 500.0)
    start_err = float(np.linalg.norm(forward_kinematics(skel, rest).ends[skel.index("lhand")] - target))
    # the bare solver from the rest pose
    prob = IKProblem.build(skel, [Goal("lhand", tuple(target), chain="limb")], IKSettings())
    res = method_solver(method).solve(prob, rest)
    assert res.error <= start_err + 1e-9
    # the posing layer, whose aids seed a bent elbow first
    res2, _ = solve_task(skel, rest, Task((Handle("lhand", tuple(target), chain="limb"),)), method)
    assert res2.error <= start_err + 1e-9
