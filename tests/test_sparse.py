"""The sparse path (tiso.solvers.sparse) agrees with the dense one.

Problems of many cables are built with a sparse A_b and solved by the
semismooth Newton method on sparse matrices (an interior point gives its
start); its answers pass the same certificate, and its infeasible
problems get the same report, as the dense path's (DAQP). Chains of
vertebrae are the long, badly scaled cases: the answer must be exact for
the small cables at the tip as for the large ones at the base.
"""

from __future__ import annotations

import dataclasses
import tracemalloc
from typing import Any

import numpy as np
import pytest
import scipy.sparse as sp

import tiso
from helpers import Reports
from tiso import solve
from tiso import solvers as backends
from tiso.plan import problem_rows
from tiso.robots.chain import chain_example
from tiso.solvers import sparse


# --------------------------------------------------------------------------- helpers
def outcome(fn: Any, *args: Any, **kwargs: Any) -> tuple[Any, ...]:
    try:
        sol = fn(*args, **kwargs)
    except tiso.InfeasibleError as err:
        return ("infeasible", err.kind, tuple(err.cables), str(err))
    except tiso.TensegrityError as err:
        return (type(err).__name__, str(err))
    return ("optimal", sol)


def chain_problem(
    num_bodies: int, dimension: int, sparse_: bool = True, **extra: Any
) -> tiso.StaticsProblem:
    """A chain's energy QP, as build_inverse_statics makes it."""
    ex = chain_example(num_bodies, dimension=dimension, num_poses=1)
    return tiso.build_inverse_statics(
        ex.robot, ex.poses[0], sparse=sparse_, **{**ex.options, **extra}
    )


def dense_copy(problem: tiso.StaticsProblem) -> tiso.StaticsProblem:
    return dataclasses.replace(problem, A_b=sp.csr_array(problem.A_b).toarray())


def assert_kkt(problem: tiso.StaticsProblem, sol: tiso.StaticsSolution) -> None:
    """Equilibrium, bounds, stationarity and multiplier signs in the
    caller's units, each against its own terms."""
    P, A, b = problem.weights, sp.csr_array(problem.A_b), problem.p_b
    lb, ub = problem.lower, problem.upper
    x, lam, nu = sol.force_densities, sol.eq_multipliers, sol.bound_multipliers
    own = np.abs(b) + abs(A) @ np.abs(x)
    assert np.all(np.abs(A @ x - b) <= 1e-9 * np.maximum(own, own.max() * 1e-12))
    assert np.all(x >= lb - 1e-12 * np.abs(lb)) and np.all(x <= ub + 1e-12 * np.abs(ub))
    scale = np.abs(P * x) + abs(A).T @ np.abs(lam)
    stat = P * x + A.T @ lam + nu
    assert np.all(np.abs(stat) <= 1e-9 * np.maximum(scale, scale.max() * 1e-12))
    xs = np.abs(x).max()
    at_lo = x - lb <= 1e-9 * np.maximum(np.abs(lb), xs)
    at_up = ub - x <= 1e-9 * np.maximum(np.abs(ub), xs)
    tol = 1e-9 * scale.max()
    assert np.all(np.abs(nu[~at_lo & ~at_up]) <= tol)
    assert np.all(nu[at_lo & ~at_up] <= tol)
    assert np.all(nu[at_up & ~at_lo] >= -tol)


def both(problem: tiso.StaticsProblem, **kw: Any) -> tuple[Any, Any]:
    """(sparse, dense) outcomes of one problem."""
    assert sp.issparse(problem.A_b)
    return outcome(tiso.solve_problem, problem, **kw), outcome(
        tiso.solve_problem, dense_copy(problem), **kw
    )


def assert_same_optimum(res: Any, ref: Any, unique_multipliers: bool) -> None:
    assert res[0] == ref[0] == "optimal", (res[:2], ref[:2])
    a, b = res[1], ref[1]
    assert a.solver == "sparse" and b.solver == "daqp"
    q = b.force_densities
    np.testing.assert_allclose(
        a.force_densities, q, rtol=0, atol=1e-9 * np.abs(q).max()
    )
    assert a.active_bounds == b.active_bounds
    if unique_multipliers:
        nu = b.bound_multipliers
        np.testing.assert_allclose(
            a.bound_multipliers, nu, rtol=0, atol=1e-8 * np.abs(nu).max()
        )
    assert max(a.checks.values()) <= 1e-9


def same_report(
    problem: tiso.StaticsProblem, mp: pytest.MonkeyPatch, **kw: Any
) -> tuple[Any, ...]:
    """The sparse and dense reports of an infeasible problem are one:
    kind, cables, message and amounts."""
    with mp.context() as m:
        reports = Reports(m)
        res, ref = both(problem, **kw)
    assert res[0] == ref[0] == "infeasible", (res[:2], ref[:2])
    assert res[1:] == ref[1:]
    found = [f for f in reports.found if f is not None]
    if res[1] in ("bounds", "min_force_density"):
        a, b = found[0], found[-1]
        np.testing.assert_array_equal(a.indices, b.indices)
        np.testing.assert_allclose(a.amounts, b.amounts, rtol=1e-6)
    return res


# --------------------------------------------------------------------------- chains
@pytest.mark.parametrize(
    ("num_bodies", "dimension"),
    [(10, 2), (50, 2), (120, 2), (10, 3), (60, 3), (120, 3)],
)
def test_chain_agrees_with_dense(num_bodies: int, dimension: int) -> None:
    problem = chain_problem(num_bodies, dimension)
    res, ref = both(problem)
    # the 2D chain's free cables have full row rank (unique multipliers);
    # the 3D chain's optimum is dual degenerate
    assert_same_optimum(res, ref, unique_multipliers=dimension == 2)
    assert_kkt(problem, res[1])


def test_sparse_is_the_papers_products() -> None:
    ex = chain_example(7, dimension=3, num_poses=1)
    problem = tiso.build_inverse_statics(
        ex.robot, ex.poses[0], sparse=True, moment_reference="origin", **ex.options
    )
    M = tiso.statics_matrices(ex.robot, ex.poses[0])
    assert sp.issparse(problem.A_b)
    np.testing.assert_allclose(problem.A_b.toarray(), M.A_b, atol=1e-15)
    np.testing.assert_allclose(problem.p_b, M.p_b, atol=1e-15)
    np.testing.assert_allclose(problem.lengths, M.lengths, rtol=1e-15)


@pytest.mark.parametrize(
    "dimension",
    [
        2,
        pytest.param(
            3,
            marks=pytest.mark.xfail(
                strict=True,
                reason="solvers/sparse.newton starts from the active bounds"
                " only: where the free cables' A_F is rank deficient at the"
                " optimum (the 3D chain) its first step's minimum-norm dual"
                " releases bounds the optimum holds, and it takes 8 steps"
                " (a start from the solution's multipliers is not plumbed)",
            ),
        ),
    ],
)
def test_warm_start_gives_the_same_answer(dimension: int) -> None:
    problem = chain_problem(40, dimension)
    cold = tiso.solve_problem(problem)
    warm = tiso.solve_problem(problem, warm_start=cold)
    wrong = tiso.solve_problem(problem, warm_start=-np.ones(problem.num_cables))
    assert warm.solver == "sparse"
    for sol in (warm, wrong):  # (a wrong start may be finished by another backend)
        q = cold.force_densities
        np.testing.assert_allclose(sol.force_densities, q, rtol=0, atol=1e-9 * q.max())
        assert sol.active_bounds == cold.active_bounds
    assert warm.iterations <= 3


def test_banded_and_sparse_lu_agree(monkeypatch: pytest.MonkeyPatch) -> None:
    problem = chain_problem(30, 3)
    band = tiso.solve_problem(problem)
    seen: list[bool] = []
    real = sparse.Normal.__init__

    def spy(self: Any, A: Any, *args: Any) -> None:
        real(self, A, *args)
        seen.append(self.banded)

    monkeypatch.setattr(sparse.Normal, "__init__", spy)
    monkeypatch.setattr(sparse, "BAND_LIMIT", -1)
    lu = tiso.solve_problem(problem)
    assert seen and not any(seen)
    assert band.solver == lu.solver == "sparse"
    q = band.force_densities
    np.testing.assert_allclose(lu.force_densities, q, rtol=0, atol=1e-9 * q.max())


def test_interior_point_refines_its_shifted_fallback(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Where A D A^T will not factor unshifted, the interior point's steps
    are refined against it (as a 3D chain of 10,000 bodies needs): here
    every unshifted factorisation is made to fail; the steps are refined,
    none is left worse than the shifted solve alone, and the answer is the
    dense one."""
    problem = chain_problem(60, 3)
    real_factor, real_refined = sparse.Normal.factor, sparse._refined
    real_ipm = sparse.interior_point
    inside: list[bool] = []
    steps: list[tuple[float, float]] = []  # (unrefined, refined) residuals

    def factor(self: Any, w: Any, mu: float) -> Any:
        return None if mu == 0.0 else real_factor(self, w, mu)

    def refined(solve_: Any, A: Any, At: Any, w: Any, r: Any) -> Any:
        x = real_refined(solve_, A, At, w, r)
        if inside:

            def res(v: Any) -> float:
                return float(np.abs(r - A @ ((At @ v) * w)).max())

            steps.append((res(solve_(r)), res(x)))
        return x

    def ipm(*args: Any) -> Any:
        inside.append(True)
        try:
            return real_ipm(*args)
        finally:
            inside.pop()

    monkeypatch.setattr(sparse.Normal, "factor", factor)
    monkeypatch.setattr(sparse, "_refined", refined)
    monkeypatch.setattr(sparse, "interior_point", ipm)
    res, ref = both(problem)
    assert len(steps) > 4  # (its steps, each refined)
    assert all(after <= before for before, after in steps)
    # (and the refinement does something: a refinement that never ran, or
    # never helped, would pass the line above)
    assert sum(after < 0.5 * before for before, after in steps) >= len(steps) // 2
    assert_same_optimum(res, ref, unique_multipliers=False)


@pytest.mark.parametrize("dimension", [2, 3])
def test_the_band_is_the_normal_matrix_in_lapack_storage(dimension: int) -> None:
    # B w (the pattern's products, laid out once as CSR) against
    # A diag(w) A^T formed densely, rows in the pattern's order
    A = sp.csc_array(chain_problem(30, dimension).A_b)
    normal = sparse.Normal(A)
    assert normal.banded
    w = np.random.default_rng(3).uniform(0.5, 2.0, A.shape[1])
    u, k = normal.bandwidth, A.shape[0]
    ab = (normal._band @ w).reshape(u + 1, k)
    P = A.toarray()[normal.perm]
    N = (P * w) @ P.T
    want = np.zeros_like(ab)
    for j in range(k):
        for i in range(max(0, j - u), j + 1):
            want[u + i - j, j] = N[i, j]
    np.testing.assert_allclose(ab, want, rtol=1e-13, atol=1e-13 * np.abs(N).max())
    assert np.count_nonzero(N[np.abs(np.subtract.outer(range(k), range(k))) > u]) == 0
    # the layout is scipy's own for these entries (what it makes of them as
    # COO: rows in order, each row's columns sorted, no duplicates), so the
    # band's sums keep the order, and the bits, of that construction
    B = normal._band
    rows = np.repeat(np.arange(B.shape[0]), np.diff(B.indptr))
    made = sp.coo_array((B.data, (rows, B.indices)), shape=B.shape).tocsr()
    for part in ("indptr", "indices", "data"):
        np.testing.assert_array_equal(getattr(made, part), getattr(B, part))


def test_entries_given_twice_count_once_summed() -> None:
    # a CSC matrix with two entries at (1, 0): the band is that of their sum
    # (each pair of a column's entries was multiplied, the two apart too)
    data, rows, ptr = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0], [0, 1, 1, 2, 2, 3], [0, 3, 4, 6]
    twice = sp.csc_array((data, rows, ptr), shape=(4, 3))
    once = sp.csc_array(twice.toarray())
    w = np.array([1.0, 2.0, 0.5])
    np.testing.assert_array_equal(
        sparse.Normal(twice)._band @ w, sparse.Normal(once)._band @ w
    )


def test_a_matrix_with_entries_given_twice_is_left_as_it_was() -> None:
    twice = sp.csc_array(
        ([1.0, 2.0, 3.0, 4.0, 5.0, 6.0], [0, 1, 1, 2, 2, 3], [0, 3, 4, 6]), shape=(4, 3)
    )
    data, indptr = twice.data.copy(), twice.indptr.copy()
    sparse.Normal(twice)
    np.testing.assert_array_equal(twice.data, data)
    np.testing.assert_array_equal(twice.indptr, indptr)


def test_a_chain_of_many_cables_is_solved_sparse() -> None:
    problem = chain_problem(600, 3)
    assert sp.issparse(problem.A_b) and problem.num_cables == 4800
    sol = tiso.solve_problem(problem)
    assert sol.solver == "sparse"
    assert max(sol.checks.values()) <= 1e-9
    assert_kkt(problem, sol)


def test_a_long_2d_chain_is_solved() -> None:
    problem = chain_problem(1000, 2)
    sol = tiso.solve_problem(problem, time_limit=20.0)
    assert max(sol.checks.values()) <= 1e-9
    assert_kkt(problem, sol)


def assert_exact_on_every_row(sol: tiso.StaticsSolution) -> None:
    """The sparse backend's answer, every row balanced to 1e-9 of its own
    terms and every cable at or above its lower bound."""
    assert sol.solver == "sparse"
    assert max(sol.checks.values()) <= 1e-9
    problem = sol.problem
    q = sol.force_densities
    r = problem.A_b @ q - problem.p_b
    own = np.abs(problem.p_b) + abs(sp.csr_array(problem.A_b)) @ np.abs(q)
    assert np.all(np.abs(r) <= 1e-9 * own + 1e-300)
    assert np.all(q >= problem.lower * (1 - 1e-12))


@pytest.mark.parametrize("compiled", [False, True])
def test_a_long_3d_chain_is_certified(compiled: bool) -> None:
    """1,500 bodies, 12,000 cables: the rows' multipliers reach a
    million times the small cables' values. A cable near a bound by that
    scale was put on the bound, unbalancing the rows (SolverError after
    48 s); the compiled route recovered no multipliers the Newton method
    left short."""
    ex = chain_example(1500, dimension=3, num_poses=1)
    sol = tiso.solve_inverse_statics(
        ex.robot, ex.poses[0], compiled=compiled, time_limit=20.0, **ex.options
    )
    assert_exact_on_every_row(sol)


def test_a_chain_of_10000_bodies_is_certified() -> None:
    """2D, 40,000 cables: the interior point, its normal matrix shifted by
    1e-15 of its diagonal, stayed at a primal residual of 1e-6 for all its
    steps, and the Newton method from there crept (steps of 1e-13) for 200
    steps: SolverError after 100 s. Unshifted, the interior point
    converges in a dozen steps, and the active-set finish solves the
    equality QP of its bounds by the augmented system (A_F square here:
    the normal equations leave rows 1e-6 off)."""
    ex = chain_example(10000, dimension=2, num_poses=1)
    sol = tiso.solve_inverse_statics(
        ex.robot, ex.poses[0], compiled=False, time_limit=60.0, **ex.options
    )
    assert_exact_on_every_row(sol)


def test_building_a_chain_takes_memory_linear_in_its_length() -> None:
    peaks = []
    for n in (100, 400):
        ex = chain_example(n, dimension=2, num_poses=1)
        tiso.build_inverse_statics(ex.robot, ex.poses[0], **ex.options)  # (its plan)
        tracemalloc.start()
        try:
            tiso.build_inverse_statics(ex.robot, ex.poses[0], **ex.options)
            peaks.append(tracemalloc.get_traced_memory()[1])
        finally:
            tracemalloc.stop()
    assert peaks[1] <= 8 * peaks[0], peaks  # 4x the cables: 4x the memory


def test_a_sparse_problems_work_space_takes_memory_linear_in_its_length() -> None:
    """solve_problem's rows of a sparse StaticsProblem (plan.problem_rows)
    hold no dense normal matrix: the sparse backends never use it."""
    peaks = []
    for n in (100, 400):
        problem = chain_problem(n, 2)
        tracemalloc.start()
        try:
            problem_rows(problem)
            peaks.append(tracemalloc.get_traced_memory()[1])
        finally:
            tracemalloc.stop()
    assert peaks[1] <= 8 * peaks[0], peaks


@pytest.mark.parametrize("sparse_", [True, False])
def test_a_problems_rows_are_the_same_as_lists_and_as_flat_work(sparse_: bool) -> None:
    # the scalar route's lists and the compiled route's flat buffers of one
    # given problem hold the same numbers, row by row
    problem = chain_problem(12, 3, sparse_=sparse_)
    rows, lists, none = problem_rows(problem)
    same, flat, buffers = problem_rows(problem, compiled=True)
    assert none is None and buffers is not None
    assert same.SI == rows.SI and same.SF == rows.SF
    for k in range(3):  # WS, WE, WM: every row as long as the lists'
        for r, values in enumerate(lists[k]):
            np.testing.assert_array_equal(flat[k][r][: len(values)], values)


def test_a_large_sparse_problem_is_scaled_and_certified_compiled(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    from tiso import _numba

    problem = chain_problem(250, 3)  # (2,000 cables: the compiled route's size)
    monkeypatch.setenv("TISO_COMPILED", "0")
    floats = tiso.solve_problem(problem)
    monkeypatch.delenv("TISO_COMPILED")
    seen: list[int] = []
    real = _numba.prepare
    monkeypatch.setattr(_numba, "prepare", lambda *a: (seen.append(1), real(*a))[1])
    flat = tiso.solve_problem(problem)
    assert seen and flat.solver == floats.solver == "sparse"
    assert max(flat.checks.values()) <= 1e-9
    np.testing.assert_array_equal(flat.force_densities, floats.force_densities)
    assert flat.active_bounds == floats.active_bounds
    for field in ("bound_multipliers", "eq_multipliers", "rest_lengths", "tensions"):
        np.testing.assert_array_equal(getattr(flat, field), getattr(floats, field))


def test_recovering_the_multipliers_of_a_sparse_problem_stays_sparse() -> None:
    ex = chain_example(400, dimension=2, num_poses=1)
    problem = tiso.build_inverse_statics(ex.robot, ex.poses[0], **ex.options)
    A = sp.csc_array(problem.A_b)
    # the scaled problem of unit weights: columns by w^-1/2
    d = 1.0 / np.sqrt(problem.weights)
    S = backends.Scaled(
        A=sp.csc_array(A @ sp.diags_array(d)),
        b=problem.p_b,
        lo=problem.lower / d,
        up=problem.upper / d,
        P=None,
        kept=np.arange(A.shape[0]),
    )
    res = sparse.solve(S)
    assert res.status == "optimal"
    # (what Python allocates: the QP's own arrays are Clarabel's, in Rust,
    # which tracemalloc does not see; its inputs are the sparse A^T rows)
    tracemalloc.start()
    try:
        lam = solve.multipliers_by_least_squares(S, res.y, res.y, 1e-9)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert lam is not None
    dense_bytes = 8 * A.shape[0] * A.shape[1]  # 15 MB
    assert peak <= dense_bytes / 2, (peak, dense_bytes)
    # and they are multipliers: stationarity y + A^T lam + nu = 0 with nu
    # zero off the bounds and of the bound's sign on them, per cable
    nu = -(res.y + S.A.T @ lam)
    scale = np.maximum(np.abs(res.y), abs(S.A).T @ np.abs(lam))
    at_lo = res.y - S.lo <= 1e-9 * np.maximum(np.abs(S.lo), 1.0)
    at_up = S.up - res.y <= 1e-9 * np.maximum(np.abs(S.up), 1.0)
    off = ~(at_lo | at_up)
    assert at_lo.any() and off.any()
    assert np.all(np.abs(nu[off]) <= 1e-8 * scale[off])
    assert np.all(nu[at_lo & ~at_up] <= 1e-8 * scale[at_lo & ~at_up])
    assert np.all(nu[at_up & ~at_lo] >= -1e-8 * scale[at_up & ~at_lo])


# --------------------------------------------------------------------------- the cantilever
E = 0.1016


def cantilever(num: int = 200) -> tuple[tiso.Robot, np.ndarray]:
    """A long, heavy, straight 2D cantilever: num vertebrae of 0.495 kg,
    1.5 e apart, each tied to the last by four cables; 4 (num - 1) cables."""
    bodies = [
        tiso.Body(
            f"v{k}",
            {"center": (0, 0), "bottom": (-E, -E), "top": (-E, E), "tip": (E, 0)},
            mass=0.495,
            anchored=(k == 0),
        )
        for k in range(num)
    ]
    cables = []
    for k in range(1, num):
        a, b = f"v{k - 1}", f"v{k}"
        for name, start, end in (
            ("HB", "bottom", "bottom"),
            ("HT", "top", "top"),
            ("SB", "tip", "bottom"),
            ("ST", "tip", "top"),
        ):
            cables.append(
                tiso.Cable(f"{name}{k}", f"{a}.{start}", f"{b}.{end}", stiffness=838.86)
            )
    pose = np.array([[1.5 * E * k, 0.0, 0.0] for k in range(num)])
    return tiso.Robot(bodies, cables), pose


CANTILEVER = {"objective": "2-norm", "min_force_density": 3.0}


def test_the_cantilevers_tip_cable_is_at_its_bound_exactly() -> None:
    """The tip pair's ST199 carries the least: at c = 3 N/m to 1e-12 and
    labelled at the bound, on the default (sparse, >= 200 cables) path and
    the dense one, which agree; and every cable labelled at its bound is
    at it."""
    robot, pose = cantilever()
    i = robot.cable_names.index("ST199")
    sols = []
    for kw in ({}, {"sparse": False}):
        problem = tiso.build_inverse_statics(robot, pose, **CANTILEVER, **kw)
        assert sp.issparse(problem.A_b) == (kw == {})
        sol = tiso.solve_inverse_statics(robot, pose, **CANTILEVER, **kw)
        q = sol.force_densities
        assert abs(q[i] - 3.0) <= 1e-12 * 3.0, q[i]
        assert sol.active_bounds[i] == "min_force_density"
        at = [k for k, a in enumerate(sol.active_bounds) if a]
        assert len(at) >= 100
        np.testing.assert_allclose(q[at], 3.0, rtol=1e-12, atol=0)
        assert np.all(q >= 3.0 * (1 - 1e-12))
        assert max(sol.checks.values()) <= 1e-9
        sols.append(sol)
    a, b = sols
    assert a.active_bounds == b.active_bounds
    np.testing.assert_allclose(a.force_densities, b.force_densities, rtol=1e-12)


def test_the_sparse_backend_solves_the_cantilever() -> None:
    """solver="active-set" on a sparse problem is the sparse backend alone
    (no dense fallback): its active-set finish meets a held set whose rows
    cannot balance and stops, and the Newton method from the interior
    point's multipliers solves it, the tip's cable at its bound."""
    robot, pose = cantilever()
    sol = tiso.solve_inverse_statics(
        robot, pose, solver="active-set", sparse=True, **CANTILEVER
    )
    assert sol.solver == "sparse"
    i = robot.cable_names.index("ST199")
    assert abs(sol.force_densities[i] - 3.0) <= 1e-12 * 3.0
    assert max(sol.checks.values()) <= 1e-9


# --------------------------------------------------------------------------- multipliers' signs
def degenerate_problem(
    sign: float = 1.0,
) -> tuple[sparse.Scaled, np.ndarray, np.ndarray]:
    """Two rows, three cables at their lower bound 1 (cable 2 free, at its
    bound by chance): the optimum y = (1, 1, 1), whose multipliers z (rows)
    need only z0 + z1 = 1 on the free cable and z0, z1 <= 1 on the held:
    a family. z = (1.5, -0.5) balances the free cable but gives held cable
    0 the wrong sign. With sign -1 the mirror image: y = -1 at upper
    bounds -1, z = (-1.5, 0.5)."""
    A = sp.csc_array(np.array([[1.0, 0.0, 1.0], [0.0, 1.0, 1.0]]))
    y = np.full(3, sign)
    bound, none = np.full(3, sign), np.full(3, sign * np.inf)
    lo, up = (bound, none) if sign > 0 else (none, bound)
    S = sparse.Scaled(A, A @ y, lo, up, None, np.arange(2))
    return S, y, sign * np.array([1.5, -0.5])


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_held_cables_get_multipliers_of_the_right_sign(sign: float) -> None:
    S, y, z = degenerate_problem(sign)
    # (the scale of the shifts: the mean of A A^T's diagonal, here 4 / 2)
    assert sparse.Normal(S.A).base == 2.0
    A = S.A
    free = np.array([False, False, True])
    held = (~free, np.zeros(3, bool))[:: int(sign)]  # (at_lo, at_up)
    normal = sparse.Normal(A)
    signed = sparse.signed_multipliers(normal, y, z, free, *held, 1e-9, np.inf)
    assert signed is not None
    nu = A.T @ signed - y
    assert abs(nu[2]) <= 1e-14  # the free cable still balanced
    assert np.all(sign * nu[:2] <= 1e-14)  # held: nu <= 0 at lower, >= 0 at upper
    # cable 0's multiplier set to zero: z0 = y0, then z1 from the free cable
    np.testing.assert_allclose(signed, sign * np.array([1.0, 0.0]), atol=1e-14)


def test_multipliers_that_cannot_take_the_right_sign_are_refused() -> None:
    """y = (2, 1) on one row y0 + y1 = 3 is not optimal: held cable 1 needs
    z <= 1, free cable 0 needs z = 2; no z has both."""
    A = sp.csc_array(np.array([[1.0, 1.0]]))
    y = np.array([2.0, 1.0])
    z, normal = np.array([2.0]), sparse.Normal(A)
    signed = sparse.signed_multipliers(
        normal, y, z,
        np.array([True, False]), np.array([False, True]), np.zeros(2, bool),
        1e-9, np.inf,
    )  # fmt: skip
    assert signed is None


def random_family(seed: int) -> tuple[Any, ...]:
    """A random sparse A (k, s) and multipliers zs that balance the cables
    `equal` (nu = A^T zs - t = 0) and give the held ones the right sign,
    some at zero: lower bound (1), upper (2), both (3, either sign); and a
    start z0 away from zs."""
    rng = np.random.default_rng(seed)
    k = int(rng.integers(5, 40))
    s = int(rng.integers(k, 4 * k))
    diagonal = sp.csc_array(
        (np.ones(s), (np.arange(s) % k, np.arange(s))), shape=(k, s)
    )
    A = sp.csc_array(sp.random_array((k, s), density=0.2, rng=rng) + diagonal)
    kind = rng.integers(0, 4, size=s)
    ne = int(rng.integers(0, k))
    kind[:ne] = 0
    kind[ne:][kind[ne:] == 0] = 1
    equal, at_lo = kind == 0, (kind == 1) | (kind == 3)
    at_up = (kind == 2) | (kind == 3)
    zs = rng.normal(size=k)
    nu = np.zeros(s)
    some = rng.random(s) < 0.5
    nu[(kind == 1) & some] = -rng.random(int(((kind == 1) & some).sum()))
    nu[(kind == 2) & some] = rng.random(int(((kind == 2) & some).sum()))
    nu[kind == 3] = rng.normal(size=int((kind == 3).sum()))
    t = A.T @ zs - nu
    return A, t, zs + 3 * rng.normal(size=k), equal, at_lo, at_up


@pytest.mark.parametrize("seed", range(40))
def test_signed_multipliers_find_a_member_of_the_family(seed: int) -> None:
    """From a start of the wrong signs, multipliers that balance the
    `equal` cables and give every held cable its sign, to a tenth of tol of
    its own terms (a cable at both bounds takes either); where the start
    has them already, the start itself."""
    A, t, z0, equal, at_lo, at_up = random_family(seed)
    normal = sparse.Normal(A)
    z = sparse.signed_multipliers(normal, t, z0, equal, at_lo, at_up, 1e-9, np.inf)
    assert z is not None
    nu = A.T @ z - t
    band = sparse._band(normal.absAt, t, z, 1e-9)
    assert np.all(np.abs(nu[equal]) <= band[equal])
    only_lo, only_up = at_lo & ~at_up, at_up & ~at_lo
    assert np.all(nu[only_lo] <= band[only_lo])
    assert np.all(nu[only_up] >= -band[only_up])
    again = sparse.signed_multipliers(normal, t, z, equal, at_lo, at_up, 1e-9, np.inf)
    assert again is z


def test_signed_multipliers_without_equations_or_held_cables() -> None:
    """No cable to balance (only signs), and no held cable (only
    equations): both are one QP of a single kind of constraint."""
    A = sp.csc_array(np.array([[1.0, 0.0, 1.0], [0.0, 1.0, 1.0]]))
    normal = sparse.Normal(A)
    y = np.ones(3)
    lo = np.ones(3, bool)
    z = sparse.signed_multipliers(
        normal, y, np.array([5.0, 5.0]), np.zeros(3, bool), lo, ~lo, 1e-9, np.inf
    )
    assert z is not None and np.all(A.T @ z - y <= 1e-15)
    free = np.array([True, True, False])
    none = np.zeros(3, bool)
    z = sparse.signed_multipliers(
        normal, y, np.zeros(2), free, none, none, 1e-9, np.inf
    )
    assert z is not None
    np.testing.assert_allclose(z, [1.0, 1.0], rtol=1e-15)


def test_the_finish_holds_first_and_falls_back_where_that_cannot_balance() -> None:
    """One row y0 + y1 = 2, cable 0 held at its lower bound 0 with the
    wrong sign and cable 1 free beyond its upper bound 1.8 (y1 = 2; its
    lower one is 1.5): holding cable 1 first and freeing none leaves the row
    unbalanced, so the finish takes the usual update (free cable 0, hold
    cable 1) instead of stopping, and settles at y = (0.5, 1.5)."""
    A = sp.csc_array(np.array([[1.0, 1.0]]))
    S = sparse.Scaled(
        A, np.array([2.0]), np.array([0.0, 1.5]), np.array([np.inf, 1.8]), None,
        np.arange(1),
    )  # fmt: skip
    res = sparse.polish(S, sparse.Normal(A), np.array([-1, 0]), None, 1e-9, np.inf)
    assert res.status == "optimal"
    np.testing.assert_allclose(res.y, [0.5, 1.5], rtol=1e-15)


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_the_finish_repairs_the_signs_instead_of_freeing_cables(sign: float) -> None:
    """The active-set finish, from the optimum's held set and multipliers
    that give a held cable the wrong sign, settles in its first round with
    multipliers of the right sign (it used to free the cable and take
    another round; on a 3D chain of 10,000 bodies, 18 more rounds)."""
    S, y, z = degenerate_problem(sign)
    guess = np.array([-1, -1, 0]) * int(sign)
    res = sparse.polish(S, sparse.Normal(S.A), guess, z, 1e-9, np.inf)
    assert res.status == "optimal"
    assert res.iterations == 1
    np.testing.assert_allclose(res.y, y, atol=1e-14)
    nu = S.A.T @ (-res.lam) - res.y
    assert np.all(sign * nu[:2] <= 1e-14) and abs(nu[2]) <= 1e-14


def unbalanced_problem() -> sparse.Scaled:
    """Rows y0 = 1 and y0 + y1 = 2 + 1e-7, cable 1 held at its lower bound
    1 (y0 >= 0): held so, the rows cannot both balance."""
    A = sp.csc_array(np.array([[1.0, 0.0], [1.0, 1.0]]))
    b = np.array([1.0, 2.0 + 1e-7])
    return sparse.Scaled(
        A, b, np.array([0.0, 1.0]), np.full(2, np.inf), None, np.arange(2)
    )


def test_the_finish_stops_on_a_held_set_whose_rows_do_not_balance() -> None:
    """From multipliers (0.2, 0.8) the held set's answer y0 = 1 + 4e-8
    leaves both rows 2e-8 off with every multiplier of the right sign, so
    the finish meets the same set again: it stops (it used to return that
    y as optimal, for the certificate to reject), and the backend's Newton
    method solves the problem."""
    S = unbalanced_problem()
    res = sparse.polish(
        S, sparse.Normal(S.A), np.array([0, -1]), np.array([0.2, 0.8]), 1e-9, np.inf
    )
    assert res.status == "error" and res.y is None
    full = sparse.solve(S)
    assert full.status == "optimal"
    np.testing.assert_allclose(full.y, [1.0, 1.0 + 1e-7], rtol=1e-15)


@pytest.mark.parametrize("hint", [None, [-1e-7, 1 + 1e-7]])
def test_the_finish_frees_a_cable_where_the_rows_do_not_balance(hint: Any) -> None:
    """Cable 1 held at 1 leaves y0 = 1 + 4e-8 (the least squares) and both
    rows 2e-8 off, with cable 1's multiplier of the wrong sign. That is no optimum whatever the multipliers: the
    finish frees cable 1 and balances the rows (a review found the sign
    repair accepting the unbalanced y)."""
    S = unbalanced_problem()
    z0 = None if hint is None else np.array(hint)
    res = sparse.polish(S, sparse.Normal(S.A), np.array([0, -1]), z0, 1e-9, np.inf)
    assert res.status == "optimal"
    np.testing.assert_allclose(res.y, [1.0, 1.0 + 1e-7], rtol=1e-15)
    assert np.abs(S.b - S.A @ res.y).max() <= 1e-15


# --------------------------------------------------------------------------- infeasible chains
@pytest.mark.parametrize(
    ("num_bodies", "dimension", "factor"),
    [
        (12, 2, 0.8),
        (60, 2, 0.8),
        (60, 2, 0.5),
        (30, 3, 0.8),
        (30, 3, 1.01),
        (100, 3, 1.01),
    ],
)
def test_a_tension_limit_makes_a_chain_infeasible_the_same_way(
    num_bodies: int, dimension: int, factor: float, monkeypatch: pytest.MonkeyPatch
) -> None:
    problem = chain_problem(num_bodies, dimension)
    L = problem.lengths
    if factor > 1:  # just above what the minimum force density alone needs
        upper = factor * (problem.lower * L).max() / L
    else:  # below the feasible solution's largest tension
        upper = factor * tiso.solve_problem(problem).tensions.max() / L
    tight = dataclasses.replace(problem, upper=upper)
    res = same_report(tight, monkeypatch)
    assert res[1] == "bounds"


def test_random_limits_on_a_chain_report_the_same_way(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    rng = np.random.default_rng(7)
    problem = chain_problem(40, 3)
    tension = tiso.solve_problem(problem).tensions
    infeasible = 0
    for _ in range(6):
        upper = rng.uniform(0.3, 1.2, tension.size) * tension.max() / problem.lengths
        tight = dataclasses.replace(problem, upper=upper)
        res, ref = both(tight)
        assert res[0] == ref[0]
        if res[0] == "infeasible":
            infeasible += 1
            same_report(tight, monkeypatch)
        else:
            assert_same_optimum(res, ref, unique_multipliers=False)
    assert infeasible >= 3


def test_a_fixed_cable_reports_the_same_way(monkeypatch: pytest.MonkeyPatch) -> None:
    problem = chain_problem(30, 3)
    upper = 1.01 * (problem.lower * problem.lengths).max() / problem.lengths
    upper[0] = problem.lower[0]  # (cable 0 fixed at its lower bound)
    same_report(dataclasses.replace(problem, upper=upper), monkeypatch)


def test_a_long_chains_report_is_a_relaxation_that_works(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    problem = chain_problem(200, 3)
    L = problem.lengths
    upper = 0.8 * tiso.solve_problem(problem).tensions.max() / L
    reports = Reports(monkeypatch)
    res = outcome(tiso.solve_problem, dataclasses.replace(problem, upper=upper))
    assert res[:2] == ("infeasible", "bounds")
    found = reports.found[-1]
    assert found.indices.size and np.all(found.amounts > 0)
    relaxed = upper.copy()
    relaxed[found.indices] += found.amounts * (1 + 1e-6)
    again = tiso.solve_problem(dataclasses.replace(problem, upper=relaxed))
    assert again.solver == "sparse"
    assert_kkt(dataclasses.replace(problem, upper=relaxed), again)


def test_the_diagnosis_of_a_sparse_problem_prints_nothing(
    capfd: pytest.CaptureFixture[str],
) -> None:
    problem = chain_problem(30, 3)
    upper = 1.01 * (problem.lower * problem.lengths).max() / problem.lengths
    res = outcome(tiso.solve_problem, dataclasses.replace(problem, upper=upper))
    assert res[0] == "infeasible"
    out, err = capfd.readouterr()
    assert out == err == ""


# --------------------------------------------------------------------------- random problems
def make_problem(
    P: np.ndarray,
    A: Any,
    b: np.ndarray,
    lb: np.ndarray,
    ub: np.ndarray,
    lengths: np.ndarray | None = None,
) -> tiso.StaticsProblem:
    """A StaticsProblem of given arrays (diagonal weights P)."""
    s, m = lb.size, np.asarray(b).size
    return tiso.StaticsProblem(
        A_b=A,
        p_b=np.asarray(b, dtype=float),
        weights=np.asarray(P, dtype=float),
        lower=np.asarray(lb, dtype=float),
        upper=np.asarray(ub, dtype=float),
        upper_source=tuple("max_tension" if np.isfinite(u) else "" for u in ub),
        lengths=np.ones(s) if lengths is None else np.asarray(lengths, dtype=float),
        stiffness=np.full(s, np.nan),
        min_force_density=np.asarray(lb, dtype=float),
        min_rest_length=np.full(s, np.nan),
        max_tension=np.asarray(ub, dtype=float),
        cable_names=tuple(f"c{i}" for i in range(s)),
        row_labels=tuple(f"row {r}" for r in range(m)),
        objective="weights",
    )


def random_problem(rng: np.random.Generator, m: int = 20, s: int = 60) -> tuple:
    """A feasible sparse problem: b = A x_feas for x_feas above the bounds."""
    A = sp.random_array((m, s), density=0.15, rng=rng, format="csr")
    A = sp.csr_array(A + sp.eye_array(m, s))  # no empty rows, full row rank
    x_feas = rng.uniform(0.5, 2.0, s)
    P = rng.uniform(0.5, 3.0, s)
    return P, A, A @ x_feas, np.full(s, 0.4), np.full(s, np.inf), x_feas


@pytest.mark.parametrize("seed", range(6))
def test_random_problems_agree(seed: int, monkeypatch: pytest.MonkeyPatch) -> None:
    rng = np.random.default_rng(seed)
    P, A, b, lb, ub, _ = random_problem(rng)
    b = b + rng.normal(0, 1.0, b.size)  # move the optimum onto some bounds
    if seed % 2:  # upper bounds that bind
        ub = np.full(lb.size, np.inf)
        ub[::3] = 1.2
    problem = make_problem(P, A, b, lb, ub)
    res, ref = both(problem)
    if ref[0] == "infeasible":
        same_report(problem, monkeypatch)
        return
    assert_same_optimum(res, ref, unique_multipliers=False)
    assert_kkt(problem, res[1])


def test_the_random_problems_bind_bounds_and_fail() -> None:
    kinds: set[str] = set()
    failed = 0
    for seed in range(6):
        rng = np.random.default_rng(seed)
        P, A, b, lb, ub, _ = random_problem(rng)
        b = b + rng.normal(0, 1.0, b.size)
        if seed % 2:
            ub = np.full(lb.size, np.inf)
            ub[::3] = 1.2
        got = outcome(tiso.solve_problem, make_problem(P, A, b, lb, ub))
        if got[0] == "optimal":
            kinds |= set(got[1].active_bounds)
        else:
            failed += 1
    assert {"min_force_density", "max_tension"} <= kinds and failed < 6


def test_redundant_rows() -> None:
    rng = np.random.default_rng(7)
    P, A, b, lb, ub, _ = random_problem(rng)
    A2 = sp.csr_array(sp.vstack([A, A[[2, 5]] * 3.0, A[[0]] + A[[1]]]))
    b2 = np.concatenate([b, 3.0 * b[[2, 5]], b[[0]] + b[[1]]])
    problem = make_problem(P, A2, b2, lb, ub)
    res, ref = both(problem)
    assert_same_optimum(res, ref, unique_multipliers=False)
    assert_kkt(problem, res[1])
    alone = tiso.solve_problem(make_problem(P, A, b, lb, ub))
    q = alone.force_densities
    np.testing.assert_allclose(res[1].force_densities, q, rtol=0, atol=1e-9 * q.max())


def test_inconsistent_rows_are_equilibrium(monkeypatch: pytest.MonkeyPatch) -> None:
    rng = np.random.default_rng(8)
    P, A, b, lb, ub, _ = random_problem(rng)
    A2 = sp.csr_array(sp.vstack([A, A[[3]]]))
    b2 = np.concatenate([b, b[[3]] + 1.0])
    problem = make_problem(P, A2, b2, lb, ub)
    with monkeypatch.context() as m:
        reports = Reports(m)
        res, ref = both(problem)
    for got in (res, ref):
        assert got[:3] == ("infeasible", "equilibrium", ())
        assert "row 3" in got[3] and f"row {A.shape[0]}" in got[3]
    rows = [sorted(int(r) for r in f.indices) for f in reports.found if f is not None]
    assert rows == [[3, A.shape[0]]] * 2


def test_an_equilibrium_report_is_the_same_sparse_and_dense() -> None:
    rng = np.random.default_rng(8)
    P, A, b, lb, ub, _ = random_problem(rng)
    A2 = sp.csr_array(sp.vstack([A, A[[3]]]))
    b2 = np.concatenate([b, b[[3]] + 1.0])
    res, ref = both(make_problem(P, A2, b2, lb, ub))
    assert res == ref


def test_infeasible_by_lower_bounds(monkeypatch: pytest.MonkeyPatch) -> None:
    rng = np.random.default_rng(9)
    P, A, b, lb, ub, x_feas = random_problem(rng)
    # one row of ones fixes the total: lower bounds that exceed it
    A2 = sp.csr_array(sp.vstack([A, sp.csr_array(np.ones((1, lb.size)))]))
    b2 = np.concatenate([b, [x_feas.sum()]])
    lb2 = lb.copy()
    lb2[[4, 9, 30]] = x_feas.sum() / 2
    w = rng.uniform(1.0, 2.0, lb.size)
    res = same_report(make_problem(P, A2, b2, lb2, ub, lengths=w), monkeypatch)
    assert res[1] == "min_force_density"
    assert {"c4", "c9", "c30"} & set(res[2])


def test_infeasible_by_upper_bounds(monkeypatch: pytest.MonkeyPatch) -> None:
    rng = np.random.default_rng(10)
    P, A, b, lb, ub, x_feas = random_problem(rng)
    A2 = sp.csr_array(sp.vstack([A, sp.csr_array(np.ones((1, lb.size)))]))
    b2 = np.concatenate([b, [x_feas.sum()]])
    ub2 = np.full(lb.size, 0.45)
    w = rng.uniform(1.0, 2.0, lb.size)
    res = same_report(make_problem(P, A2, b2, lb, ub2, lengths=w), monkeypatch)
    assert res[1] == "bounds"


def test_bounds_conflict() -> None:
    rng = np.random.default_rng(11)
    P, A, b, lb, ub, _ = random_problem(rng)
    ub = np.full(lb.size, np.inf)
    ub[[3, 17]] = 0.1
    res, ref = both(make_problem(P, A, b, lb, ub))
    assert res == ref
    assert res[:3] == ("infeasible", "bounds_conflict", ("c3", "c17"))


def test_malformed_problems_are_model_errors() -> None:
    eye = sp.eye_array(3, format="csr")
    free = (np.ones(3), np.zeros(3), np.full(3, np.inf))
    with pytest.raises(tiso.ModelError, match="diagonal objective"):
        tiso.solve_problem(make_problem(np.eye(3), eye, *free))
    bad = make_problem(np.ones(3), eye, *free)
    for field, value in (
        ("p_b", np.array([1.0, np.nan, 1.0])),
        ("weights", np.array([1.0, np.inf, 1.0])),
    ):
        with pytest.raises(tiso.ModelError, match=f"the problem's {field}"):
            tiso.solve_problem(dataclasses.replace(bad, **{field: value}))


@pytest.mark.parametrize("dense", [False, True], ids=["sparse", "dense"])
@pytest.mark.parametrize(
    "field, value",
    [("p_b", np.ones(2)), ("p_b", np.arange(1.0, 5.0)), ("lower", np.zeros(2))],
    ids=["short-p_b", "long-p_b", "short-lower"],
)
def test_a_problem_of_mismatched_shapes_is_a_model_error(
    field: str, value: np.ndarray, dense: bool
) -> None:
    A = np.eye(3) if dense else sp.eye_array(3, format="csr")
    problem = make_problem(np.ones(3), A, np.ones(3), np.zeros(3), np.full(3, np.inf))
    with pytest.raises(tiso.ModelError, match=field):
        tiso.solve_problem(dataclasses.replace(problem, **{field: value}))


def test_one_blas_thread_while_solves_overlap_then_restored(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """The sparse backend holds BLAS to one thread while any of its solves
    runs, in any thread: the first solve in sets the limit and the last one
    out restores the process's own setting (with calls overlapping in two
    threads, a limit set and restored per call would restore the other's)."""
    import threading

    calls: list[str] = []

    class Limiter:
        def restore_original_limits(self) -> None:
            calls.append("restore")

    class Controller:
        def limit(self, limits: int, user_api: str) -> Limiter:
            calls.append(f"limit {limits} {user_api}")
            return Limiter()

    monkeypatch.setattr(sparse._one_thread, "controller", Controller())
    first_in, second_in, first_out = (threading.Event() for _ in range(3))
    seen: dict[str, list[str]] = {}

    @sparse.one_blas_thread
    def first() -> None:
        first_in.set()
        second_in.wait(5)

    @sparse.one_blas_thread
    def second() -> None:
        second_in.set()
        first_out.wait(5)
        seen["second, after the first left"] = list(calls)

    a = threading.Thread(target=first)
    a.start()
    first_in.wait(5)
    b = threading.Thread(target=second)
    b.start()
    a.join()
    first_out.set()
    b.join()
    assert seen["second, after the first left"] == ["limit 1 blas"]
    assert calls == ["limit 1 blas", "restore"]
    calls.clear()
    assert sparse.one_blas_thread(sparse.one_blas_thread(lambda: list(calls)))() == [
        "limit 1 blas"
    ]
    assert calls == ["limit 1 blas", "restore"]


def test_one_blas_thread_really_limits_blas() -> None:
    from threadpoolctl import threadpool_info

    def counts() -> list[int]:
        return [d["num_threads"] for d in threadpool_info() if d["user_api"] == "blas"]

    before = counts()
    if not before or max(before) == 1:  # (nothing to limit: the check could not fail)
        pytest.skip("no BLAS library here runs more than one thread")
    assert sparse.one_blas_thread(counts)() == [1] * len(before)
    assert counts() == before
