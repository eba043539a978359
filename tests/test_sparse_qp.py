"""The sparse QP adapter agrees with the dense one (tiso._qp.solve_qp)."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

import tiso
from tiso import _qp
from tiso._sparse_qp import solve_qp_sparse
from tiso.robots.chain import chain_example
from tiso.statics import body_points, external_loads


def sparse_chain_problem(num_bodies: int, dimension: int) -> tuple:
    """The chain's energy QP with a sparse A_b, from balance_matrix's arithmetic.

    Returns (weights, A_b, p_b, lower, upper, lengths).
    """
    ex = chain_example(num_bodies, dimension=dimension, num_poses=1)
    robot = ex.robot
    X = robot._coordinates_from_transforms(robot.check_poses(ex.poses[0]))
    P, _ = external_loads(robot, X, None)
    c = body_points(robot, X)
    d = robot.dimension
    b = robot.free_bodies.size
    row_of_body = np.full(robot.num_bodies, -1)
    row_of_body[robot.free_bodies] = np.arange(b)
    body = row_of_body[robot.body_of_node]
    j, k = robot.cable_nodes[:, 0], robot.cable_nodes[:, 1]
    delta = X[j] - X[k]
    s = delta.shape[0]
    nm = 1 if d == 2 else 3

    def cross(a: np.ndarray, f: np.ndarray) -> np.ndarray:
        if d == 2:
            return (a[:, 0] * f[:, 1] - a[:, 1] * f[:, 0])[:, None]
        return np.cross(a, f)

    rows, cols, vals = [], [], []
    for ends, sign in ((j, 1.0), (k, -1.0)):
        keep = body[ends] >= 0
        bk, ck = body[ends][keep], np.flatnonzero(keep)
        f = sign * delta[keep]
        mom = cross(X[ends[keep]] - c[bk], f)
        for a in range(d):
            rows.append(a * b + bk)
            cols.append(ck)
            vals.append(f[:, a])
        for a in range(nm):
            rows.append((d + a) * b + bk)
            cols.append(ck)
            vals.append(mom[:, a])
    A = sp.csr_array(
        sp.coo_array(
            (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
            shape=((d + nm) * b, s),
        )
    )
    kept = body >= 0
    p_f = np.zeros((d, b))
    p_m = np.zeros((nm, b))
    np.add.at(p_f.T, body[kept], P[kept])
    np.add.at(p_m.T, body[kept], cross(X[kept] - c[body[kept]], P[kept]))
    p = np.concatenate([p_f.ravel(), p_m.ravel()])
    L = np.linalg.norm(delta, axis=1)
    kappa = np.asarray(robot.stiffness, dtype=float)
    return L**2 / kappa, A, p, np.full(s, 0.5), np.full(s, np.inf), L


def dense(A: object) -> np.ndarray:
    return A.toarray() if sp.issparse(A) else np.asarray(A)  # type: ignore[union-attr]


def both(P, A, b, lb, ub, **kw):  # type: ignore[no-untyped-def]
    ref = _qp.solve_qp(P, dense(A), b, lb, ub, **kw)
    res = solve_qp_sparse(P, sp.csr_array(A), b, lb, ub, **kw)
    return ref, res


def assert_kkt(P, A, b, lb, ub, res, tol=1e-7):  # type: ignore[no-untyped-def]
    """Stationarity and multiplier signs in the caller's units."""
    x, lam, nu = res.x, res.eq_multipliers, res.bound_multipliers
    A = sp.csr_array(A)
    eq_scale = max(np.abs(b).max(), (abs(A) @ np.abs(x)).max())
    assert np.abs(A @ x - b).max() <= 1e-9 * eq_scale
    assert np.all(x >= lb - 1e-9 * np.abs(x).max())
    assert np.all(x <= ub + 1e-9 * np.abs(x).max())
    scale = np.abs(P * x).max() + (abs(A).T @ np.abs(lam)).max()
    np.testing.assert_allclose(P * x + A.T @ lam + nu, 0.0, atol=tol * scale)
    xs = np.abs(x).max()
    at_lo = x - lb <= 1e-6 * xs
    at_up = ub - x <= 1e-6 * xs
    assert np.all(nu[~at_lo & ~at_up] == pytest.approx(0.0, abs=tol * scale))
    assert np.all(nu[at_lo & ~at_up] <= tol * scale)
    assert np.all(nu[at_up & ~at_lo] >= -tol * scale)


def assert_same_optimum(ref, res, unique_multipliers: bool):  # type: ignore[no-untyped-def]
    assert ref.status == res.status == "optimal", (ref.message, res.message)
    np.testing.assert_allclose(res.x, ref.x, rtol=0, atol=1e-9 * np.abs(ref.x).max())
    if unique_multipliers:
        scale = np.abs(ref.bound_multipliers).max()
        np.testing.assert_allclose(
            res.bound_multipliers, ref.bound_multipliers, rtol=0, atol=1e-8 * scale
        )
    assert res.checks["equality_residual"] <= 1e-9
    assert res.checks["bound_violation"] <= 1e-9
    assert res.rank == ref.rank


# ---------------------------------------------------------------------- chains
@pytest.mark.parametrize(
    ("num_bodies", "dimension"), [(10, 2), (50, 2), (120, 2), (10, 3), (60, 3)]
)
def test_chain_agrees_with_dense(num_bodies: int, dimension: int) -> None:
    ex = chain_example(num_bodies, dimension=dimension, num_poses=1)
    pb = tiso.build_inverse_statics(ex.robot, ex.poses[0], **ex.options)
    args = (pb.weights, pb.A_b, pb.p_b, pb.lower, pb.upper)
    ref, res = both(*args, relax_weights=pb.lengths)
    # the 2D chain's free cables have full row rank (unique multipliers);
    # the 3D chain's optimum is dual degenerate
    assert_same_optimum(ref, res, unique_multipliers=dimension == 2)
    assert_kkt(*args, res)


def test_sparse_builder_is_build_inverse_statics() -> None:
    ex = chain_example(7, dimension=3, num_poses=1)
    pb = tiso.build_inverse_statics(ex.robot, ex.poses[0], **ex.options)
    P, A, b, lb, ub, L = sparse_chain_problem(7, 3)
    np.testing.assert_allclose(A.toarray(), dense(pb.A_b), atol=1e-15)
    np.testing.assert_allclose(b, pb.p_b, atol=1e-15)
    np.testing.assert_allclose(P, pb.weights)
    np.testing.assert_allclose(L, pb.lengths)


@pytest.mark.parametrize("dimension", [2, 3])
def test_warm_start_gives_the_same_answer(dimension: int) -> None:
    P, A, b, lb, ub, L = sparse_chain_problem(40, dimension)
    cold = solve_qp_sparse(P, A, b, lb, ub, relax_weights=L)
    ws = np.where(cold.x - lb <= 1e-9 * lb, -1.0, 0.0)
    warm = solve_qp_sparse(P, A, b, lb, ub, relax_weights=L, warm_start=ws)
    assert warm.status == "optimal"
    np.testing.assert_allclose(warm.x, cold.x, rtol=0, atol=1e-9 * cold.x.max())
    # a wrong warm start still gives the optimum
    wrong = solve_qp_sparse(P, A, b, lb, ub, warm_start=-np.ones(lb.size))
    np.testing.assert_allclose(wrong.x, cold.x, rtol=0, atol=1e-9 * cold.x.max())


def test_banded_and_sparse_lu_agree() -> None:
    P, A, b, lb, ub, L = sparse_chain_problem(30, 3)
    band = solve_qp_sparse(P, A, b, lb, ub, banded=True)
    lu = solve_qp_sparse(P, A, b, lb, ub, banded=False)
    assert band.status == lu.status == "optimal"
    np.testing.assert_allclose(band.x, lu.x, rtol=0, atol=1e-9 * band.x.max())


def test_max_tension_makes_a_chain_infeasible() -> None:
    ex = chain_example(12, dimension=2, num_poses=1)
    pb = tiso.build_inverse_statics(ex.robot, ex.poses[0], **ex.options)
    ok = solve_qp_sparse(pb.weights, pb.A_b, pb.p_b, pb.lower, pb.upper)
    upper = 0.8 * (ok.x * pb.lengths).max() / pb.lengths
    ref, res = both(
        pb.weights, pb.A_b, pb.p_b, pb.lower, upper, relax_weights=pb.lengths
    )
    assert ref.status == res.status == "infeasible"
    assert ref.kind == res.kind == "bounds"
    np.testing.assert_array_equal(res.indices, ref.indices)
    np.testing.assert_allclose(res.amounts, ref.amounts, rtol=1e-6)


def chain_qp(num_bodies: int, dimension: int) -> tuple:
    """(weights, A_b, p_b, lower, upper, lengths) of build_inverse_statics."""
    ex = chain_example(num_bodies, dimension=dimension, num_poses=1)
    pb = tiso.build_inverse_statics(ex.robot, ex.poses[0], **ex.options)
    return pb.weights, pb.A_b, pb.p_b, pb.lower, pb.upper, pb.lengths


@pytest.mark.parametrize("dimension", [2, 3])
def test_long_chain_is_solved(dimension: int) -> None:
    # the 3D optimum is dual degenerate: fewer cables are free than there are
    # rows, so the free columns' normal matrix is singular (but consistent)
    P, A, b, lb, ub, L = chain_qp(1000, dimension)
    assert sp.issparse(A)
    res = solve_qp_sparse(P, A, b, lb, ub, relax_weights=L, time_limit=20.0)
    assert res.status == "optimal", res.message
    assert max(res.checks.values()) <= 1e-9
    assert_kkt(P, A, b, lb, ub, res)


@pytest.mark.parametrize("dimension", [2, 3])
def test_very_long_chain_is_solved(dimension: int) -> None:
    # N = 10,000: the tip's normal-matrix pivots are ~1e-11 of the base's,
    # and the active-set polish fails; the interior-point iterate itself
    # certifies (solve ~0.3 s in 2D, ~1.2 s in 3D on 2 cores)
    P, A, b, lb, ub, L = chain_qp(10000, dimension)
    res = solve_qp_sparse(P, A, b, lb, ub, relax_weights=L, time_limit=20.0)
    assert res.status == "optimal", res.message
    assert max(res.checks.values()) <= 1e-9
    assert_kkt(P, A, b, lb, ub, res)


def test_long_chain_agrees_with_dense() -> None:
    # the dense adapter takes ~80 s at N = 300 (2 loaded cores) and ~8 s at
    # N = 120, whose optimum is dual degenerate as well
    P, A, b, lb, ub, L = chain_qp(120, 3)
    ref, res = both(P, A, b, lb, ub, relax_weights=L)
    assert_same_optimum(ref, res, unique_multipliers=False)
    assert_kkt(P, A, b, lb, ub, res)


def test_long_chain_max_tension_is_infeasible() -> None:
    P, A, b, lb, ub, L = chain_qp(1000, 3)
    ok = solve_qp_sparse(P, A, b, lb, ub, relax_weights=L)
    upper = 0.8 * (ok.x * L).max() / L
    res = solve_qp_sparse(P, A, b, lb, upper, relax_weights=L, time_limit=30.0)
    # the kind the dense path reports for the same construction (see
    # test_max_tension_makes_a_chain_infeasible, where both are compared)
    assert res.status == "infeasible"
    assert res.kind == "bounds"
    assert res.indices.size and np.all(res.amounts > 0)
    # relaxing the reported bounds by the reported amounts makes it feasible
    relaxed = upper.copy()
    relaxed[res.indices] += res.amounts * (1 + 1e-6)
    again = solve_qp_sparse(P, A, b, lb, relaxed, relax_weights=L)
    assert again.status == "optimal", again.message
    assert_kkt(P, A, b, lb, relaxed, again)


# ------------------------------------------------------------ random problems
def random_problem(rng: np.random.Generator, m: int = 20, s: int = 60):  # type: ignore[no-untyped-def]
    """A feasible sparse problem: b = A x_feas for x_feas above the bounds."""
    A = sp.random_array((m, s), density=0.15, rng=rng, format="csr")
    A = sp.csr_array(A + sp.eye_array(m, s))  # no empty rows, full row rank
    x_feas = rng.uniform(0.5, 2.0, s)
    P = rng.uniform(0.5, 3.0, s)
    lb = np.full(s, 0.4)
    ub = np.full(s, np.inf)
    return P, A, A @ x_feas, lb, ub, x_feas


@pytest.mark.parametrize("seed", range(6))
def test_random_problems_agree(seed: int) -> None:
    rng = np.random.default_rng(seed)
    P, A, b, lb, ub, x_feas = random_problem(rng)
    b = b + rng.normal(0, 1.0, b.size)  # move the optimum onto some bounds
    if seed % 2:  # upper bounds that bind
        ub = np.full(lb.size, np.inf)
        ub[::3] = 1.2
    ref, res = both(P, A, b, lb, ub)
    if ref.status == "infeasible":
        assert res.status == "infeasible" and res.kind == ref.kind
        return
    assert_same_optimum(ref, res, unique_multipliers=False)
    assert_kkt(P, A, b, lb, ub, res)


def test_redundant_rows() -> None:
    rng = np.random.default_rng(7)
    P, A, b, lb, ub, _ = random_problem(rng)
    A2 = sp.csr_array(sp.vstack([A, A[[2, 5]] * 3.0, A[[0]] + A[[1]]]))
    b2 = np.concatenate([b, 3.0 * b[[2, 5]], b[[0]] + b[[1]]])
    ref, res = both(P, A2, b2, lb, ub)
    assert_same_optimum(ref, res, unique_multipliers=False)
    assert res.rank == A.shape[0]
    assert_kkt(P, A2, b2, lb, ub, res)


def test_inconsistent_rows_are_equilibrium() -> None:
    rng = np.random.default_rng(8)
    P, A, b, lb, ub, _ = random_problem(rng)
    A2 = sp.csr_array(sp.vstack([A, A[[3]]]))
    b2 = np.concatenate([b, b[[3]] + 1.0])
    ref, res = both(P, A2, b2, lb, ub)
    assert ref.status == res.status == "infeasible"
    assert ref.kind == res.kind == "equilibrium"
    assert set(res.indices) <= {3, A.shape[0]}


def test_infeasible_by_lower_bounds() -> None:
    rng = np.random.default_rng(9)
    P, A, b, lb, ub, x_feas = random_problem(rng)
    # one row of ones fixes the total: lower bounds that exceed it
    A2 = sp.csr_array(sp.vstack([A, sp.csr_array(np.ones((1, lb.size)))]))
    b2 = np.concatenate([b, [x_feas.sum()]])
    lb2 = lb.copy()
    lb2[[4, 9, 30]] = x_feas.sum() / 2
    w = rng.uniform(1.0, 2.0, lb.size)
    ref, res = both(P, A2, b2, lb2, ub, relax_weights=w)
    assert ref.status == res.status == "infeasible"
    assert ref.kind == res.kind == "min_force_density"
    np.testing.assert_array_equal(res.indices, ref.indices)
    np.testing.assert_allclose(res.amounts, ref.amounts, rtol=1e-6)


def test_infeasible_by_upper_bounds() -> None:
    rng = np.random.default_rng(10)
    P, A, b, lb, ub, x_feas = random_problem(rng)
    A2 = sp.csr_array(sp.vstack([A, sp.csr_array(np.ones((1, lb.size)))]))
    b2 = np.concatenate([b, [x_feas.sum()]])
    ub2 = np.full(lb.size, 0.45)
    w = rng.uniform(1.0, 2.0, lb.size)
    ref, res = both(P, A2, b2, lb, ub2, relax_weights=w)
    assert ref.status == res.status == "infeasible"
    assert ref.kind == res.kind == "bounds"
    np.testing.assert_array_equal(res.indices, ref.indices)
    np.testing.assert_allclose(res.amounts, ref.amounts, rtol=1e-6)


def test_bounds_conflict() -> None:
    rng = np.random.default_rng(11)
    P, A, b, lb, ub, _ = random_problem(rng)
    ub = np.full(lb.size, np.inf)
    ub[[3, 17]] = 0.1
    ref, res = both(P, A, b, lb, ub)
    assert ref.kind == res.kind == "bounds_conflict"
    np.testing.assert_array_equal(res.indices, ref.indices)


def test_malformed_input() -> None:
    with pytest.raises(ValueError, match="`b` must have shape"):
        solve_qp_sparse(
            np.ones(3), sp.eye_array(3), np.ones(2), np.zeros(3), np.ones(3)
        )
    with pytest.raises(ValueError, match="`P` must be a vector"):
        solve_qp_sparse(np.eye(3), sp.eye_array(3), np.ones(3), np.zeros(3), np.ones(3))


# ----------------------------------------- the relaxation LP on the band
def reports_both_ways(
    monkeypatch: pytest.MonkeyPatch,
    P,
    A,
    b,
    lb,
    ub,
    L,  # type: ignore[no-untyped-def]
) -> tuple[_qp.QPResult, _qp.QPResult, int]:
    """The report with the banded LP, the report with HiGHS alone, and how
    many banded LPs gave an answer."""
    from tiso import _sparse_qp

    original = _sparse_qp._lp_banded
    answered = []

    def counted(*args, **kwargs):  # type: ignore[no-untyped-def]
        res = original(*args, **kwargs)
        answered.append(res is not None)
        return res

    monkeypatch.setattr(_sparse_qp, "_lp_banded", counted)
    fast = solve_qp_sparse(P, A, b, lb, ub, relax_weights=L)
    monkeypatch.setattr(_sparse_qp, "_lp_banded", lambda *a, **k: None)
    slow = solve_qp_sparse(P, A, b, lb, ub, relax_weights=L)
    monkeypatch.setattr(_sparse_qp, "_lp_banded", original)
    return fast, slow, sum(answered)


@pytest.mark.parametrize(
    ("num_bodies", "dimension", "factor"),
    [(60, 2, 0.8), (60, 2, 0.5), (30, 3, 0.8), (30, 3, 1.01), (100, 3, 1.01)],
)
def test_banded_relaxation_lp_reports_as_highs_alone(
    monkeypatch: pytest.MonkeyPatch, num_bodies: int, dimension: int, factor: float
) -> None:
    P, A, b, lb, ub, L = chain_qp(num_bodies, dimension)
    if factor > 1:  # just above what the minimum force density alone needs
        upper = factor * (lb * L).max() / L
    else:  # below the feasible solution's largest tension
        ok = solve_qp_sparse(P, A, b, lb, ub, relax_weights=L)
        upper = factor * (ok.x * L).max() / L
    fast, slow, answered = reports_both_ways(monkeypatch, P, A, b, lb, upper, L)
    assert answered == 1  # (the banded LP answered: HiGHS alone was not asked)
    assert fast.status == slow.status == "infeasible"
    assert fast.kind == slow.kind == "bounds"
    np.testing.assert_array_equal(fast.indices, slow.indices)
    np.testing.assert_allclose(fast.amounts, slow.amounts, rtol=1e-9)


def test_random_limits_on_a_chain_report_as_highs_alone(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    rng = np.random.default_rng(7)
    P, A, b, lb, ub, L = chain_qp(40, 3)
    ok = solve_qp_sparse(P, A, b, lb, ub, relax_weights=L)
    tension = ok.x * L
    used = 0
    for _ in range(6):
        upper = rng.uniform(0.3, 1.2, L.size) * tension.max() / L
        fast, slow, answered = reports_both_ways(monkeypatch, P, A, b, lb, upper, L)
        used += answered
        assert fast.status == slow.status
        assert fast.kind == slow.kind
        if fast.status == "infeasible" and fast.kind == "bounds":
            np.testing.assert_array_equal(fast.indices, slow.indices)
            np.testing.assert_allclose(fast.amounts, slow.amounts, rtol=1e-9)
    assert used >= 4


def test_the_lp_certificate_rejects_wrong_answers() -> None:
    from tiso._sparse_qp import _lp_certified

    # min x1 + 2 x2 s.t. x1 + x2 = 1, x >= 0: x = (1, 0), y = 1
    A = sp.csc_array(np.array([[1.0, 1.0]]))
    b, c = np.array([1.0]), np.array([1.0, 2.0])
    lb, ub = np.zeros(2), np.full(2, np.inf)
    assert _lp_certified(A, b, c, lb, ub, np.array([1.0, 0.0]), np.array([1.0]))
    # what HiGHS's crossover calls optimal from a start with wrong duals
    assert not _lp_certified(A, b, c, lb, ub, np.array([0.0, 0.0]), np.array([0.0]))
    # feasible, not optimal (x1's reduced cost 1 - y < 0 at its lower bound)
    assert not _lp_certified(A, b, c, lb, ub, np.array([0.0, 1.0]), np.array([2.0]))
    # optimal x, duals of the wrong sign
    assert not _lp_certified(A, b, c, lb, ub, np.array([1.0, 0.0]), np.array([3.0]))
    assert not _lp_certified(A, b, c, lb, ub, np.array([np.nan, 0.0]), np.array([1.0]))


def test_the_banded_relaxation_lp_prints_nothing(
    capfd: pytest.CaptureFixture[str],
) -> None:
    P, A, b, lb, ub, L = chain_qp(30, 3)
    res = solve_qp_sparse(P, A, b, lb, 1.01 * (lb * L).max() / L, relax_weights=L)
    assert res.status == "infeasible"
    out, err = capfd.readouterr()
    assert out == err == ""


def test_the_lp_certificate_at_upper_and_fixed_bounds() -> None:
    from tiso._sparse_qp import _lp_certified

    # min -2 x1 + x2 s.t. x1 - x2 = 0.5, 0 <= x1 <= 1, 0 <= x2 <= 2, that is
    # min -x1 - 0.5: x = (1, 0.5), y = -1 (x2 between its bounds: d2 = 1 + y
    # = 0; x1 at its upper bound: d1 = -2 - y = -1 <= 0)
    A = sp.csc_array(np.array([[1.0, -1.0]]))
    b, c = np.array([0.5]), np.array([-2.0, 1.0])
    lb, ub = np.zeros(2), np.array([1.0, 2.0])
    x = np.array([1.0, 0.5])
    assert _lp_certified(A, b, c, lb, ub, x, np.array([-1.0]))
    assert not _lp_certified(A, b, c, lb, ub, x, np.array([-0.5]))  # d2 != 0
    assert not _lp_certified(A, b, c, lb, ub, x, np.array([-3.0]))  # d1 > 0
    above = np.array([1.0 + 1e-6, 0.5 + 1e-6])  # (past x1's upper bound)
    assert not _lp_certified(A, b, c, lb, ub, above, np.array([-1.0]))
    # a fixed variable takes a reduced cost of either sign
    lb2, ub2 = np.array([1.0, 0.0]), np.array([1.0, 2.0])
    assert _lp_certified(A, b, np.array([5.0, 1.0]), lb2, ub2, x, np.array([-1.0]))
    assert _lp_certified(A, b, np.array([-5.0, 1.0]), lb2, ub2, x, np.array([-1.0]))


def test_a_fixed_relaxation_variable_leaves_the_lp_to_highs(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    P, A, b, lb, ub, L = chain_qp(30, 3)
    upper = 1.01 * (lb * L).max() / L
    upper[0] = lb[0]  # (cable 0 fixed at its lower bound)
    fast, slow, answered = reports_both_ways(monkeypatch, P, A, b, lb, upper, L)
    assert answered == 0
    assert fast.status == slow.status == "infeasible"
    assert fast.kind == slow.kind
    np.testing.assert_array_equal(fast.indices, slow.indices)
