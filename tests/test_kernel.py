"""The pose kernel (tiso.kernel) gives one answer on each of its three routes.

The kernel is one source that runs on Python floats (one pose:
:func:`tiso.engine.run_pose`), on numpy lanes over poses with DAQP per
pose (:func:`tiso.engine.run_poses`, ``compiled=False``) and compiled by
numba (``compiled=True``). The routes must agree: the same status for
every pose, the same force densities and active bounds where a pose is
solved, on the nine examples with random per-cable limits; and the public
functions must give the same solutions, errors and warnings whichever
route they take.

Every test of the compiled route is in this module and asks for the
module-scoped fixture ``compiled``, so that the suite compiles the kernel
once (about 25 s without numba's disk cache) and at a known point.
"""

from __future__ import annotations

import dataclasses
import math
import threading
import warnings
from typing import Any

import numpy as np
import pytest

import tiso
from helpers import rel_diff, resample
from tiso import engine, trajectory
from tiso import kernel as K
from tiso.plan import plan_for, work_space

pytestmark = pytest.mark.filterwarnings("ignore::tiso.ReactionsNotUniqueWarning")


# --------------------------------------------------------------------------- helpers
def example_poses(ex: tiso.Example, T: int = 20) -> np.ndarray:
    """An example's poses, a trajectory resampled to T."""
    poses = np.asarray(ex.poses, dtype=float)
    return resample(poses, T) if len(poses) > 1 else poses


def random_limits(
    ex: tiso.Example, sol: tiso.StaticsSolution, rng: np.random.Generator
) -> dict[str, Any]:
    """The example's options with random per-cable limits around a solution:
    c between half and all of the example's, a tension limit on about a
    third of the cables and a minimum rest length on a fifth (where they
    have a stiffness), each allowing 95% to 140% of the solution's tension
    (never below 1.2 c l). Along a trajectory some bind, some poses fail."""
    s = ex.robot.num_cables
    kappa = np.asarray(ex.robot.stiffness, dtype=float)
    ell, F = sol.cable_lengths, sol.tensions
    c = ex.options["min_force_density"] * rng.uniform(0.5, 1.0, s)
    allowed = np.maximum(F * rng.uniform(0.95, 1.4, s), 1.2 * c * ell)
    max_tension = np.where(rng.random(s) < 0.35, allowed, np.inf)
    has = np.isfinite(kappa) & (rng.random(s) < 0.2)
    u = ell - allowed / np.where(has, kappa, 1.0)
    min_rest_length = np.where(has & (u > 0), u, np.nan)
    return {
        **ex.options,
        "min_force_density": c,
        "max_tension": max_tension,
        "min_rest_length": min_rest_length,
    }


def scalar_rows(plan: Any, X: np.ndarray, guess: Any = None, **kw: Any) -> np.ndarray:
    """Output rows of poses X (T, n, d) on the scalar route, pose by pose."""
    return np.array([engine.run_pose(plan, x, None, guess, 1e-9, **kw)[0] for x in X])


def at_bound_error(plan: Any, row: np.ndarray) -> float:
    """How far the cables the kernel labels at a bound are from it,
    relative to the bound (to the largest |q| for bounds at zero)."""
    s = plan.num_cables
    q = row[:s]
    codes = row[K.OUT_CODES * s : (K.OUT_CODES + 1) * s]
    ell = row[K.OUT_ELL * s : (K.OUT_ELL + 1) * s]
    worst = 0.0
    for i in np.flatnonzero(codes).tolist():
        lo, up, _ = K.cable_bounds(
            float(ell[i]),
            float(plan.stiffness[i]),
            float(plan.min_force_density[i]),
            float(plan.min_rest_length[i]),
            float(plan.max_tension[i]),
        )
        b = lo if codes[i] < 0 else up
        size = abs(b) if b else float(np.abs(q).max())
        worst = max(worst, abs(q[i] - b) / size)
    return worst


@pytest.fixture(scope="module")
def compiled() -> None:
    """The compiled route, compiled (or loaded from numba's cache) once."""
    ex = tiso.load_example("spine2d-single")
    plan = plan_for(ex.robot, **ex.options)
    X = ex.robot.node_coordinates(ex.poses[0])[None]
    out = engine.run_poses(plan, X, None, None, 1e-9, compiled=True)
    assert out.status.tolist() == [K.OK]


# --------------------------------------------------------------------------- the routes agree
@pytest.mark.parametrize("name", tiso.EXAMPLE_NAMES)
def test_the_three_routes_agree_on_the_examples(name: str, compiled: None) -> None:
    """Scalar, lanes and compiled: the same status on every pose (scalar and
    compiled run the same Newton method), the same force densities (to
    1e-12) and active bounds where solved, each cable at a bound exactly
    at it; with the example's options and three draws of random limits."""
    ex = tiso.load_example(name)
    rng = np.random.default_rng(sum(map(ord, name)))
    poses = example_poses(ex)
    X = np.stack([ex.robot.node_coordinates(p) for p in poses])
    base = tiso.solve_inverse_statics(ex.robot, poses[0], **ex.options)
    solved = failed = 0
    draws = 4 if len(X) > 1 else 9
    for draw in range(draws):
        opts = ex.options if draw == 0 else random_limits(ex, base, rng)
        plan = plan_for(ex.robot, **opts)
        s, o = plan.num_cables, 6 * plan.num_cables + plan.num_rows
        rows = scalar_rows(plan, X)
        status = rows[:, o + K.STATUS].astype(int)
        lanes = engine.run_poses(plan, X, None, None, 1e-9, compiled=False)
        fast = engine.run_poses(plan, X, None, None, 1e-9, compiled=True, chain=False)
        assert fast.status.tolist() == status.tolist()
        ok = np.flatnonzero(status == K.OK)
        assert np.all(lanes.status[ok] == K.OK)  # DAQP solves what Newton solves
        for route in (lanes, fast):
            lengths = rows[:, K.OUT_ELL * s : (K.OUT_ELL + 1) * s]
            np.testing.assert_allclose(
                route.vector(K.OUT_ELL), lengths, rtol=1e-14, atol=0
            )
        for t in ok.tolist():
            q = rows[t, :s]
            codes = rows[t, K.OUT_CODES * s : (K.OUT_CODES + 1) * s]
            assert rel_diff(lanes.vector(K.OUT_Q)[t], q) <= 1e-12, (draw, t)
            np.testing.assert_allclose(fast.vector(K.OUT_Q)[t], q, rtol=1e-12, atol=0)
            assert lanes.vector(K.OUT_CODES)[t].tolist() == codes.tolist(), (draw, t)
            assert fast.vector(K.OUT_CODES)[t].tolist() == codes.tolist(), (draw, t)
            assert at_bound_error(plan, rows[t]) <= 1e-14, (draw, t)
            assert at_bound_error(plan, fast.rows[t]) <= 1e-14, (draw, t)
            assert rows[t, o + K.RELATIVE] <= 1e-12
        solved += ok.size
        failed += len(X) - ok.size
    assert solved >= len(X) // 2 + 3
    if len(X) > 1:  # the random limits bind along the walk, and some poses fail
        assert failed >= 1


def test_the_routes_exercise_every_kind_of_bound(compiled: None) -> None:
    """The comparisons above see every bound bind and every kind of failure."""
    kinds: set[int] = set()
    statuses: set[int] = set()
    for name in ("spine2d-bending", "quadruped-bending", "spine2d-hardware"):
        ex = tiso.load_example(name)
        rng = np.random.default_rng(sum(map(ord, name)))
        poses = example_poses(ex)
        X = np.stack([ex.robot.node_coordinates(p) for p in poses])
        base = tiso.solve_inverse_statics(ex.robot, poses[0], **ex.options)
        for _ in range(3):
            plan = plan_for(ex.robot, **random_limits(ex, base, rng))
            out = engine.run_poses(plan, X, None, None, 1e-9, compiled=True)
            statuses |= set(out.status.tolist())
            ok = out.status == K.OK
            kinds |= set(out.vector(K.OUT_CODES)[ok].ravel().astype(int).tolist())
    assert {-1, 2} <= kinds  # c, tension limit (u_min: the mixed stiffness cases)
    assert K.OK in statuses and len(statuses) > 1


@pytest.mark.parametrize("name", tiso.EXAMPLE_NAMES)
def test_compiled_single_poses_equal_the_default_route(
    name: str, compiled: None
) -> None:
    ex = tiso.load_example(name)
    for pose in ex.poses[:5]:
        fast = tiso.solve_inverse_statics(ex.robot, pose, compiled=True, **ex.options)
        slow = tiso.solve_inverse_statics(ex.robot, pose, **ex.options)
        assert fast.solver == "active-set" and slow.solver == "daqp"
        assert rel_diff(fast.force_densities, slow.force_densities) <= 1e-12
        assert fast.active_bounds == slow.active_bounds
        for f in ("tensions", "cable_lengths", "rest_lengths"):
            a, b = getattr(fast, f), getattr(slow, f)
            size = float(np.abs(np.nan_to_num(b)).max())
            np.testing.assert_allclose(a, b, rtol=1e-11, atol=1e-12 * size)
        assert fast.relative_residual <= 1e-12
        assert set(fast.checks) == set(slow.checks)
        assert max(fast.checks.values()) <= 1e-9
        # the multipliers may differ (dependent active constraints), but
        # they satisfy the same stationarity
        P, Q = fast.problem, slow.problem
        R = P.weights * fast.force_densities
        stat = R + P.A_b.T @ fast.eq_multipliers + fast.bound_multipliers
        assert np.abs(stat).max() <= 1e-9 * max(np.abs(R).max(), 1.0)
        ref = tiso.build_inverse_statics(ex.robot, pose, **ex.options)
        for prob in (P, Q):
            for f in dataclasses.fields(ref):
                a, b = getattr(prob, f.name), getattr(ref, f.name)
                if f.name == "build_time":
                    continue
                if isinstance(b, np.ndarray):
                    np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12)
                else:
                    assert a == b, f.name


def test_compiled_trajectories_equal_the_lanes_and_pose_by_pose(
    compiled: None,
) -> None:
    """With a tension limit at the median largest tension, about half the
    poses fail: the same statuses, messages and answers on every route."""
    ex = tiso.load_example("spine2d-hardware")
    poses = np.asarray(ex.poses)
    free = tiso.solve_trajectory(ex.robot, poses, **ex.options)
    opts = {**ex.options, "max_tension": float(np.median(free.tensions.max(axis=1)))}
    fast = tiso.solve_trajectory(ex.robot, poses, compiled=True, **opts)
    lanes = tiso.solve_trajectory(ex.robot, poses, compiled=False, **opts)
    slow = tiso.solve_trajectory(ex.robot, poses, batch=False, **opts)
    assert 0 < len(fast.failed) < len(poses)
    for other in (lanes, slow):
        assert fast.status == other.status
        assert list(fast.messages) == list(other.messages)
        assert fast.active_bounds == other.active_bounds
        ok = [t for t, st in enumerate(fast.status) if st == "optimal"]
        assert rel_diff(fast.force_densities[ok], other.force_densities[ok]) <= 1e-12
    solved = [t for t, st in enumerate(fast.status) if st == "optimal"]
    assert {fast.solutions[t].solver for t in solved} == {"active-set"}


@pytest.mark.parametrize(
    "name", ["quadruped-bending", "spine3d-straight", "spine2d-bending"]
)
def test_compiled_coordinates_equal_the_lanes(name: str, compiled: None) -> None:
    """A trajectory on the compiled route takes its node coordinates from
    the compiled kernel: those of the numpy lanes to an ulp, and those the
    trajectory reports and solved at."""
    ex = tiso.load_example(name)
    plan = plan_for(ex.robot, **ex.options)
    poses = np.asarray(ex.poses)
    got = trajectory.batch_coordinates(plan, poses, compiled=True)
    ref = trajectory.batch_coordinates(plan, poses)
    assert (
        got.shape == ref.shape == (len(poses), ex.robot.num_nodes, ex.robot.dimension)
    )
    np.testing.assert_allclose(got, ref, rtol=0, atol=4e-16 * np.abs(ref).max())
    traj = tiso.solve_trajectory(ex.robot, poses, compiled=True, **ex.options)
    np.testing.assert_array_equal(traj.node_coordinates, got)
    assert trajectory.batch_coordinates(plan, poses[:0], compiled=True).shape == (
        (0,) + ref.shape[1:]
    )


def test_compiled_trajectories_explain_proven_poses_when_read(
    compiled: None, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Poses the kernel proved infeasible cost no diagnosis until their
    message is read (once each); pickled, every message is there."""
    import pickle

    from tiso import solve

    calls: list[int] = []
    real = solve.diagnose

    def spy(*args: Any, **kwargs: Any) -> Any:
        calls.append(1)
        return real(*args, **kwargs)

    monkeypatch.setattr(solve, "diagnose", spy)
    ex = tiso.load_example("spine2d-hardware")
    poses = np.asarray(ex.poses)[:12]
    opts = {**ex.options, "max_tension": 1.0}
    traj = tiso.solve_trajectory(ex.robot, poses, compiled=True, **opts)
    assert traj.status == ("infeasible",) * 12 and calls == []
    first = traj.messages[3]
    assert len(calls) == 1 and traj.messages[3] == first
    assert len(calls) == 1
    got = pickle.loads(pickle.dumps(traj))
    assert len(calls) == 12
    lanes = tiso.solve_trajectory(ex.robot, poses, compiled=False, **opts)
    assert list(got.messages) == list(lanes.messages)
    assert got.messages[3] == first and got.solutions == (None,) * 12
    assert first.startswith("maximum tension cannot be met")


def test_compiled_trajectories_report_what_single_poses_do(compiled: None) -> None:
    """Random robots made infeasible (see test_diagnosis.py): a pose the
    compiled route proves infeasible gets the message, and a solved one the
    answer, of a single-pose solve."""
    from test_diagnosis import RANDOM, random_variants

    infeasible = 0
    for case in RANDOM[::4]:
        for robot, pose, opts in random_variants(*case, 11)[:3]:
            traj = tiso.solve_trajectory(robot, [pose, pose], compiled=True, **opts)
            try:
                sol = tiso.solve_inverse_statics(robot, pose, **opts)
            except tiso.InfeasibleError as err:
                infeasible += 1
                assert traj.status == ("infeasible",) * 2
                assert list(traj.messages) == [str(err)] * 2
                continue
            assert traj.status == ("optimal",) * 2
            assert rel_diff(traj.force_densities[1], sol.force_densities) <= 1e-9
    assert infeasible >= 10


def test_the_environment_picks_the_route(
    compiled: None, monkeypatch: pytest.MonkeyPatch
) -> None:
    ex = tiso.load_example("quadruped-bending")
    monkeypatch.setenv("TISO_COMPILED", "1")
    sol = tiso.solve_inverse_statics(ex.robot, ex.poses[2], **ex.options)
    traj = tiso.solve_trajectory(ex.robot, ex.poses[:4], **ex.options)
    assert sol.solver == "active-set"
    assert {traj.solutions[t].solver for t in range(4)} == {"active-set"}
    # asked for explicitly, the argument wins over the environment
    off = tiso.solve_inverse_statics(
        ex.robot, ex.poses[2], compiled=False, **ex.options
    )
    assert off.solver == "daqp"
    monkeypatch.setenv("TISO_COMPILED", "0")
    assert not engine.use_compiled(None, 10**9, 10**9)
    assert engine.use_compiled(True, 1, 1)
    monkeypatch.delenv("TISO_COMPILED")
    assert not engine.use_compiled(None, 1, 1)
    assert engine.use_compiled(None, engine.COMPILED_MIN_WORK, 1)
    with pytest.raises(tiso.ModelError, match="`compiled` must be True, False or None"):
        tiso.solve_inverse_statics(ex.robot, ex.poses[2], compiled="yes", **ex.options)


# --------------------------------------------------------------------------- the Newton method
def test_a_wrong_guess_never_gives_a_wrong_answer(compiled: None) -> None:
    """Whatever the guess of the active bounds, a pose is either certified
    and right, or left unsolved (two Newton steps allowed); the compiled
    route does what the scalar one does."""
    ex = tiso.load_example("spine2d-bending")
    plan = plan_for(ex.robot, **ex.options)
    X = np.stack([ex.robot.node_coordinates(p) for p in ex.poses])
    sols = [tiso.solve_inverse_statics(ex.robot, p, **ex.options) for p in ex.poses]
    exact = np.stack([sol.force_densities for sol in sols])
    row10 = engine.run_pose(plan, X[10], None, None, 1e-9)[0]
    right = np.sign(row10[K.OUT_CODES * 16 : (K.OUT_CODES + 1) * 16])
    rng = np.random.default_rng(3)
    o = 6 * plan.num_cables + plan.num_rows
    solved = 0
    for k in range(12):  # the right guess with 0 to 7 entries changed at random
        guess = right.copy()
        flip = rng.choice(guess.size, size=k % 8, replace=False)
        guess[flip] = rng.integers(-1, 2, size=flip.size)
        rows = scalar_rows(plan, X, guess, max_steps=2)
        fast = engine.run_poses(
            plan, X, None, guess, 1e-9, compiled=True, chain=False, max_steps=2
        )
        assert fast.status.tolist() == rows[:, o + K.STATUS].astype(int).tolist()
        for t in range(len(X)):
            if rows[t, o + K.STATUS] == K.OK:
                solved += 1
                assert rel_diff(rows[t, :16], exact[t]) <= 1e-12
                assert rel_diff(fast.vector(K.OUT_Q)[t], exact[t]) <= 1e-12
            else:
                assert rows[t, o + K.STATUS] == K.UNSOLVED
    assert 0 < solved < 12 * len(X)  # some guesses fit, some do not


def test_a_proof_of_infeasibility_ends_the_newton_method(compiled: None) -> None:
    """A Farkas certificate ends the Newton method in its first steps."""
    ex = tiso.load_example("spine2d-hardware")
    plan = plan_for(ex.robot, **{**ex.options, "max_tension": 1.0})
    X = np.stack([ex.robot.node_coordinates(p) for p in ex.poses[:5]])
    o = 6 * plan.num_cables + plan.num_rows
    rows = scalar_rows(plan, X)
    fast = engine.run_poses(plan, X, None, None, 1e-9, compiled=True, chain=False)
    assert rows[:, o + K.STATUS].tolist() == [K.INFEASIBLE] * 5
    assert fast.status.tolist() == [K.INFEASIBLE] * 5
    assert rows[:, o + K.STEPS].max() <= 2 and fast.scalar(K.STEPS).max() <= 2


def test_warm_starts_give_the_same_answers(compiled: None) -> None:
    """From the previous pose's bounds (a trajectory, or warm_start=) the
    answers are those from no guess; chained, the kernel needs one step
    where the bounds do not change. Without warm starts every pose takes
    as many steps as it does alone."""
    ex = tiso.load_example("quadruped-bending")
    plan = plan_for(ex.robot, **ex.options)
    X = np.stack([ex.robot.node_coordinates(p) for p in ex.poses])
    o = 6 * plan.num_cables + plan.num_rows
    cold_rows = scalar_rows(plan, X)
    for chain in (False, True):
        for compiled_route in (False, True):
            out = engine.run_poses(
                plan, X, None, None, 1e-9, compiled=compiled_route, chain=chain
            )
            assert out.status.tolist() == [K.OK] * len(X)
            for t in range(len(X)):
                q = cold_rows[t, : plan.num_cables]
                assert rel_diff(out.vector(K.OUT_Q)[t], q) <= 1e-12
    cold = engine.run_poses(plan, X, None, None, 1e-9, compiled=True, chain=False)
    warm = engine.run_poses(plan, X, None, None, 1e-9, compiled=True, chain=True)
    np.testing.assert_array_equal(cold.scalar(K.STEPS), cold_rows[:, o + K.STEPS])
    assert np.median(warm.scalar(K.STEPS)) == 1 < np.median(cold.scalar(K.STEPS))
    # the public functions: warm_start= a nearby solution, or a trajectory
    traj = tiso.solve_trajectory(ex.robot, ex.poses, warm_start=False, **ex.options)
    for t in (0, 5, 11):
        alone = tiso.solve_inverse_statics(ex.robot, ex.poses[t], **ex.options)
        assert traj.solutions[t].iterations == alone.iterations
    sol = tiso.solve_inverse_statics(ex.robot, ex.poses[4], **ex.options)
    for kw in ({}, {"solver": "active-set"}, {"compiled": True}):
        again = tiso.solve_inverse_statics(
            ex.robot, ex.poses[4], warm_start=sol, **kw, **ex.options
        )
        assert rel_diff(again.force_densities, sol.force_densities) <= 1e-12
        if kw:
            assert again.iterations == 1  # started from the right bounds
        nxt = tiso.solve_inverse_statics(
            ex.robot, ex.poses[5], warm_start=sol, **kw, **ex.options
        )
        ref = tiso.solve_inverse_statics(ex.robot, ex.poses[5], **ex.options)
        assert rel_diff(nxt.force_densities, ref.force_densities) <= 1e-12


def one_row_cholesky(M: list[float], k: int) -> list[float]:
    """The factor a row at a time, each sum in column order: the bits the
    kernel's two-rows-at-a-time factor must give."""
    L = [0.0] * (k * k)
    for j in range(k):
        acc = M[j * k + j]
        for c in range(j):
            acc = acc - L[j * k + c] * L[j * k + c]
        L[j * k + j] = math.sqrt(acc)
        for i in range(j + 1, k):
            acc = M[i * k + j]
            for c in range(j):
                acc = acc - L[i * k + c] * L[j * k + c]
            L[i * k + j] = acc / L[j * k + j]
    return L


def one_row_forward(L: list[float], k: int, r: list[float]) -> list[float]:
    """L x = r a row at a time, each sum in column order."""
    x = [0.0] * k
    for i in range(k):
        acc = r[i]
        for c in range(i):
            acc = acc - L[i * k + c] * x[c]
        x[i] = acc / L[i * k + i]
    return x


@pytest.mark.parametrize("k", range(1, 12))
def test_the_factor_and_solve_are_exact_in_every_size(k: int) -> None:
    """cholesky and cholesky_solve (which take rows two at a time, with a
    row left over for odd sizes) give the bits of one row at a time, meet
    numpy's factor and solve to rounding, and on lanes give each lane's
    bits."""
    rng = np.random.default_rng(k)
    lanes = 3
    A = rng.standard_normal((lanes, k, k + 2))
    M = A @ A.transpose(0, 2, 1)
    r = rng.standard_normal((lanes, k))
    Ls, xs = [], []
    for j in range(lanes):
        L, x = [0.0] * (k * k), [0.0] * k
        assert K.cholesky(M[j].ravel().tolist(), L, k, 0.0) is True
        K.cholesky_solve(L, k, r[j].tolist(), x)
        ref = one_row_cholesky(M[j].ravel().tolist(), k)
        assert np.array_equal(np.tril(np.reshape(L, (k, k))), np.reshape(ref, (k, k)))
        # x: the reference's forward half, then the back half (unchanged)
        y = one_row_forward(L, k, r[j].tolist())
        Lt = np.reshape(L, (k, k))
        back = [0.0] * k
        for i in range(k - 1, -1, -1):
            acc = y[i]
            for c in range(i + 1, k):
                acc = acc - Lt[c, i] * back[c]
            back[i] = acc / Lt[i, i]
        assert x == back
        factor = np.tril(np.reshape(L, (k, k)))
        np.testing.assert_allclose(
            factor, np.linalg.cholesky(M[j]), rtol=0, atol=1e-13 * k
        )
        np.testing.assert_allclose(
            x, np.linalg.solve(M[j], r[j]), rtol=1e-10, atol=1e-12
        )
        Ls.append(factor)
        xs.append(x)
    L = np.zeros((k * k, lanes))
    ok = K.cholesky(M.reshape(lanes, k * k).T.copy(), L, k, 0.0)
    assert np.all(ok)
    x = r.T.copy()
    K.cholesky_solve(L, k, x, x)  # (in place, as refined_solve calls it)
    for j in range(lanes):
        assert np.array_equal(np.tril(L[:, j].reshape(k, k)), Ls[j])
        assert np.array_equal(x[:, j], xs[j])


def test_the_lanes_formulation_equals_one_pose_at_a_time() -> None:
    """The loads with the pinned reactions, their uniqueness and the
    balance rows, formulated on lanes (every pose at once), equal the
    scalar formulation's (build_inverse_statics)."""
    for name in ("quadruped-bending", "spine2d-single", "spine3d-straight"):
        ex = tiso.load_example(name)
        plan = plan_for(ex.robot, **ex.options)
        poses = np.repeat(np.asarray(ex.poses), 3 if len(ex.poses) == 1 else 1, 0)
        X = np.stack([ex.robot.node_coordinates(p) for p in poses])
        T, n, d = X.shape
        W = work_space(plan, T)
        status, unique = K.formulate(
            plan.SI, plan.SF, X.reshape(T, n * d).T, [], W[0], W[1], W[2], W[3], W[5]
        )
        assert np.all(status == K.OK)
        unique = np.broadcast_to(unique, (T,))
        loads = W[3][K.PN][: n * d].T.reshape(T, n, d)
        for t in range(T):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", tiso.ReactionsNotUniqueWarning)
                P = tiso.build_inverse_statics(ex.robot, poses[t], **ex.options)
            size = np.abs(P.loads).max()
            np.testing.assert_allclose(loads[t], P.loads, rtol=0, atol=1e-13 * size)
            assert P.reactions_unique is (None if unique[t] < 0 else bool(unique[t]))
            np.testing.assert_allclose(
                W[2][K.PB][: plan.num_rows, t], P.p_b, rtol=0, atol=1e-13 * size
            )


# --------------------------------------------------------------------------- exactness
def mixed_stiffness_case(seed: int) -> tuple[tiso.Robot, np.ndarray, dict[str, Any]]:
    """A chain whose cables' stiffnesses span 7 orders of magnitude (1 N/m
    to 10 MN/m: energy weights l^2 / kappa as far apart), with random c,
    tension limits and minimum rest lengths, some of them binding."""
    from tiso.robots.chain import chain_example

    rng = np.random.default_rng(seed)
    ex = chain_example(6, dimension=2 + seed % 2, num_poses=3)
    s = ex.robot.num_cables
    kappa = 10.0 ** rng.uniform(0.0, 7.0, s)
    cables = [
        dataclasses.replace(c, stiffness=float(k))
        for c, k in zip(ex.robot.cables, kappa, strict=True)
    ]
    robot = dataclasses.replace(ex.robot, cables=cables)
    pose = np.asarray(ex.poses[1])
    q0 = tiso.solve_inverse_statics(robot, pose).force_densities
    for _ in range(30):
        c = np.where(rng.random(s) < 0.6, q0.mean() * rng.uniform(0.1, 1.0, s), 0.0)
        try:
            sol = tiso.solve_inverse_statics(robot, pose, min_force_density=c)
        except tiso.InfeasibleError:
            continue
        F, ell = sol.tensions, sol.cable_lengths
        allowed = np.maximum.reduce(
            [F * rng.uniform(0.9, 1.3, s), 1.05 * c * ell, np.full(s, 0.1 * F.mean())]
        )
        which = rng.integers(0, 4, s)
        u = ell - allowed / kappa
        opts = {
            "min_force_density": c,
            "max_tension": np.where(which == 0, allowed, np.inf),
            "min_rest_length": np.where((which == 1) & (u > 0), u, np.nan),
        }
        try:
            tiso.solve_inverse_statics(robot, pose, **opts)
        except tiso.InfeasibleError:
            continue
        return robot, pose, opts
    raise AssertionError(f"no feasible draw for seed {seed}")


def solution_at_bound_error(sol: tiso.StaticsSolution) -> float:
    """How far the cables labelled at a bound are from it, relative to the
    bound (to the largest |q| for a bound at zero)."""
    P, q = sol.problem, sol.force_densities
    worst = 0.0
    for i, label in enumerate(sol.active_bounds):
        if not label:
            continue
        b = P.lower[i] if label == "min_force_density" else P.upper[i]
        size = abs(b) if b else float(np.abs(q).max())
        worst = max(worst, abs(q[i] - b) / size)
    return worst


MIXED_SEEDS = [0, 3, 6, 9, 11]


@pytest.mark.parametrize("seed", MIXED_SEEDS)
def test_stiff_and_soft_cables_are_at_their_bounds_exactly(
    seed: int, compiled: None
) -> None:
    robot, pose, opts = mixed_stiffness_case(seed)
    kinds: set[str] = set()
    answers = []
    for kw in ({}, {"compiled": True}, {"sparse": True}, {"objective": "2-norm"}):
        sol = tiso.solve_inverse_statics(robot, pose, **opts, **kw)
        assert max(sol.checks.values()) <= 1e-9, (kw, sol.checks)
        assert solution_at_bound_error(sol) <= 1e-12, kw
        assert sol.relative_residual <= 1e-9
        kinds |= set(sol.active_bounds)
        if "objective" not in kw:
            answers.append(sol.force_densities)
    assert "min_force_density" in kinds
    for q in answers[1:]:
        assert rel_diff(q, answers[0]) <= 1e-9


def test_the_mixed_stiffness_cases_bind_upper_bounds() -> None:
    kinds: set[str] = set()
    for seed in MIXED_SEEDS:
        robot, pose, opts = mixed_stiffness_case(seed)
        for objective in ("energy", "2-norm"):
            sol = tiso.solve_inverse_statics(robot, pose, objective=objective, **opts)
            kinds |= set(sol.active_bounds)
    assert {"min_force_density", "max_tension", "min_rest_length"} <= kinds


NEWTON_STALLS = pytest.mark.xfail(
    strict=True,
    reason="on this case (stiffness over 7 orders) the kernel's semismooth"
    " Newton method (kernel.solve_qp) makes no progress from its first step:"
    " the row residual stays near 1 and the Armijo steps shrink, so"
    " solver='active-set' raises SolverError (the default route, DAQP, solves"
    " it exactly)",
)


@pytest.mark.parametrize(
    ("solver", "seed"),
    [
        ("active-set", 0),
        pytest.param("active-set", 3, marks=NEWTON_STALLS),
        ("clarabel", 0),
        ("clarabel", 3),
    ],
)
def test_every_solver_is_exact_on_stiff_and_soft_cables(seed: int, solver: str) -> None:
    robot, pose, opts = mixed_stiffness_case(seed)
    ref = tiso.solve_inverse_statics(robot, pose, **opts)
    sol = tiso.solve_inverse_statics(robot, pose, solver=solver, **opts)
    assert sol.solver == solver
    assert max(sol.checks.values()) <= 1e-9
    assert solution_at_bound_error(sol) <= 1e-12
    assert sol.active_bounds == ref.active_bounds
    # Clarabel's answer is finished by DAQP from the bounds it is at: exact
    # to rounding (the kernel's Newton method stops at tol; as a finish it
    # left q 1.4e-9 off here, with clarabel 0.11.1)
    limit = 1e-12 if solver == "clarabel" else 1e-9
    assert rel_diff(sol.force_densities, ref.force_densities) <= limit


def test_the_default_route_is_at_its_bounds_to_rounding() -> None:
    ex = tiso.load_example("spine2d-bending")
    rng = np.random.default_rng(sum(map(ord, "spine2d-bending")) + 1)
    poses = example_poses(ex, 10)
    base = tiso.solve_inverse_statics(ex.robot, poses[0], **ex.options)
    opts = random_limits(ex, base, rng)
    worst = 0.0
    for pose in poses:
        try:
            sol = tiso.solve_inverse_statics(ex.robot, pose, **opts)
        except tiso.InfeasibleError:
            continue
        assert sol.solver == "daqp"
        worst = max(worst, solution_at_bound_error(sol))
    assert worst <= 1e-12


@pytest.mark.parametrize("name", ["particle-box", "spine2d-single"])
@pytest.mark.parametrize("route", ["numpy", "compiled", "sparse"])
def test_a_far_upper_bound_does_not_snap_a_cable_to_its_lower_one(
    name: str, route: str, compiled: None
) -> None:
    """A free cable 1e-7 (relative) above its minimum force density, with a
    finite but far upper bound (a tension limit a million times the
    largest tension): the certificate's snap to a bound was scaled by the
    larger of the two bounds, put the cable on its lower one and left the
    rows 1e-8 off (SolverError on every route; found on a 3D chain of
    10,000 bodies). Each bound snaps by its own size now."""
    ex = tiso.load_example(name)
    pose = ex.poses[0]
    sol = tiso.solve_inverse_statics(ex.robot, pose, **ex.options)
    q, lower = sol.force_densities, sol.problem.lower
    i = int(np.argmax(q - lower))  # a free cable, well above its bound
    assert q[i] > 1.1 * lower[i]
    c = np.array(lower, dtype=float)
    c[i] = q[i] / (1 + 1e-7)  # (inactive: the optimum is unchanged)
    opts = {
        **ex.options, "min_force_density": c,
        "max_tension": float(sol.tensions.max()) * 1e6,
    }  # fmt: skip
    kw = {"compiled": route == "compiled", "sparse": route == "sparse"}
    got = tiso.solve_inverse_statics(ex.robot, pose, **kw, **opts)
    assert max(got.checks.values()) <= 1e-9
    assert rel_diff(got.force_densities, q) <= 1e-9
    assert got.force_densities[i] > c[i]  # (left free, not put on the bound)


# --------------------------------------------------------------------------- the public functions
def test_a_pose_just_inside_its_limits_stays_on_the_compiled_route(
    compiled: None,
) -> None:
    # from a review: a feasible pose whose Newton steps go slowly (the same
    # free set, the residual not halving) for a while before they converge
    ex = tiso.load_example("particle-box")
    f = [13.30040824056443, 58.61025693426017, 12.774763721218909, 6.495746713805517,
         6.870519101772338, 9.855919430257366, 10.29179035407026, 8.507747786366942]  # fmt: skip
    opts = {"objective": "2-norm", "min_force_density": 0.0, "max_tension": f}
    ref = tiso.solve_inverse_statics(ex.robot, ex.poses[0], **opts)
    for kw in ({"compiled": True}, {"solver": "active-set"}):
        sol = tiso.solve_inverse_statics(ex.robot, ex.poses[0], **kw, **opts)
        assert sol.solver == "active-set"
        q = ref.force_densities
        np.testing.assert_allclose(
            sol.force_densities, q, rtol=0, atol=1e-12 * np.abs(q).max()
        )
        assert sol.active_bounds == ref.active_bounds


def test_a_degenerate_pose_does_not_keep_later_poses_off_the_compiled_route(
    compiled: None,
) -> None:
    frame = tiso.Body(
        "frame",
        {"a1": [-1, 1], "a2": [1, 1], "a3": [0, -1], "a4": [0, 1]},
        anchored=True,
    )
    bar = tiso.Body("bar", {"l": [-0.1, 0], "m": [0, 0], "r": [0.1, 0]}, mass=1.0)
    ends = [(1, "l"), (2, "r"), (3, "m"), (4, "m")]
    robot = tiso.Robot(
        [frame, bar],
        [
            tiso.Cable(f"c{i}", f"frame.a{i}", f"bar.{n}", stiffness=500.0)
            for i, n in ends
        ],
    )
    o: dict[str, Any] = {"objective": "2-norm", "min_force_density": 0.0}
    try:  # concurrent lines of action: rank 2
        tiso.solve_inverse_statics(robot, [[0, 0, 0], [0, 0, 0]], compiled=True, **o)
    except tiso.InfeasibleError:
        pass
    poses = [[[0, 0, 0], [0.01 * k, 0.02, 0.05 * k]] for k in range(1, 6)]
    sols = [tiso.solve_inverse_statics(robot, p, compiled=True, **o) for p in poses]
    assert [s.solver for s in sols] == ["active-set"] * 5


def test_many_option_sets_stay_on_the_compiled_route(compiled: None) -> None:
    ex = tiso.load_example("spine2d-hardware")
    for k in range(40):  # more than the plan cache holds
        c = np.full(4, 0.5 + 0.01 * k)
        sol = tiso.solve_inverse_statics(
            ex.robot,
            ex.poses[0],
            compiled=True,
            **dict(ex.options, min_force_density=c),
        )
        assert sol.solver == "active-set"
        assert sol.force_densities.min() >= c[0] * (1 - 1e-15)
        assert "min_force_density" in sol.active_bounds


def test_every_pose_form_and_every_error_on_the_compiled_route(
    compiled: None,
) -> None:
    ex = tiso.load_example("spine3d-straight")
    robot, pose = ex.robot, np.asarray(ex.poses[0])
    ref = tiso.solve_inverse_statics(robot, pose, **ex.options)
    forms = [
        pose,
        pose.ravel(),
        pose.tolist(),
        {b.name: pose[k] for k, b in enumerate(robot.bodies)},
        robot.check_poses(pose),
        np.asfortranarray(pose),
        pose.astype(np.float32).astype(float),
    ]
    for form in forms:
        sol = tiso.solve_inverse_statics(robot, form, compiled=True, **ex.options)
        assert sol.solver == "active-set"
        assert rel_diff(sol.force_densities, ref.force_densities) <= 1e-7
    bad = pose.copy()
    bad[1, 0] = np.nan
    n, d = robot.num_nodes, robot.dimension
    push = np.zeros((n, d))
    push[-1, 2] = 0.5
    for kwargs in (
        {"pose": bad},
        {"pose": pose[:2]},
        {"tol": 0.1},
        {"time_limit": -1},
        {"min_force_density": -1.0},
        {"pose": bad, "min_force_density": -1.0},
        {"pose": bad, "tol": 5.0},
        {"pose": bad, "time_limit": -1},
        {"external_forces": np.zeros((2, 2))},
    ):
        args = {**ex.options, "pose": pose, **kwargs}
        with pytest.raises(tiso.ModelError) as fast:
            tiso.solve_inverse_statics(robot, compiled=True, **args)
        with pytest.raises(tiso.ModelError) as slow:
            tiso.solve_inverse_statics(robot, compiled=False, **args)
        assert str(fast.value) == str(slow.value)
    sol = tiso.solve_inverse_statics(
        robot, pose, external_forces=push, compiled=True, **ex.options
    )
    ref = tiso.solve_inverse_statics(robot, pose, external_forces=push, **ex.options)
    assert sol.solver == "active-set"
    assert rel_diff(sol.force_densities, ref.force_densities) <= 1e-12
    unpushed = tiso.solve_inverse_statics(robot, pose, **ex.options)
    assert rel_diff(ref.force_densities, unpushed.force_densities) > 1e-6


def test_infeasible_and_overflowing_poses_raise_the_same_on_every_route(
    compiled: None,
) -> None:
    ex = tiso.load_example("spine2d-hardware")
    opts = dict(ex.options, max_tension=1.0)
    errors = []
    for kw in ({"compiled": True}, {}, {"solver": "active-set"}, {"solver": "daqp"}):
        with pytest.raises(tiso.InfeasibleError) as err:
            tiso.solve_inverse_statics(ex.robot, ex.poses[0], **kw, **opts)
        errors.append((str(err.value), err.value.kind, err.value.cables))
    assert all(e == errors[0] for e in errors)
    s = 1e155
    frame = tiso.Body(
        "frame",
        {"left": [-0.5 * s, s], "right": [0.5 * s, s], "east": [s, 0], "west": [-s, 0]},
        anchored=True,
    )
    bar = tiso.Body("bar", {"l": [-0.4 * s, 0], "r": [0.4 * s, 0]}, mass=2.0)
    pairs = [("left", "l"), ("right", "r"), ("east", "r"), ("west", "l")]
    robot = tiso.Robot(
        [frame, bar],
        [tiso.Cable(a, f"frame.{a}", f"bar.{b}", stiffness=840.0) for a, b in pairs],
    )
    messages = set()
    for kw in ({"compiled": True}, {}, {"solver": "daqp"}):
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # (and no warning on the way)
            with pytest.raises(tiso.ModelError) as err:
                tiso.solve_inverse_statics(
                    robot, [[0, 0, 0], [0, 0, 0]], objective="2-norm", **kw
                )
        messages.add(str(err.value))
    assert len(messages) == 1 and "not finite" in messages.pop()
    for compiled_route in (True, False):
        traj = tiso.solve_trajectory(
            robot, [[[0, 0, 0], [0, 0, 0]]], objective="2-norm", compiled=compiled_route
        )
        assert traj.status == ("invalid",) and "not finite" in traj.messages[0]


# --------------------------------------------------------------------------- threads
def test_threads_solving_one_robot_at_once_get_every_pose_right(
    compiled: None,
) -> None:
    ex = tiso.load_example("quadruped-bending")
    poses = resample(np.asarray(ex.poses), 60)
    ref = [tiso.solve_inverse_statics(ex.robot, p, **ex.options) for p in poses]
    results: dict[int, list[np.ndarray]] = {}
    errors: list[BaseException] = []
    start = threading.Barrier(4)

    def solve(k: int) -> None:
        start.wait()
        try:
            order = range(len(poses))[::-1] if k % 2 else range(len(poses))
            got = [np.empty(0)] * len(poses)
            for t in order:
                sol = tiso.solve_inverse_statics(
                    ex.robot, poses[t], compiled=k < 2, **ex.options
                )
                got[t] = sol.force_densities
            results[k] = got
        except BaseException as err:  # noqa: BLE001 - reported below
            errors.append(err)

    threads = [threading.Thread(target=solve, args=(k,)) for k in range(4)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert errors == []
    assert sorted(results) == [0, 1, 2, 3]
    for got in results.values():
        for q, r in zip(got, ref, strict=True):
            assert rel_diff(q, r.force_densities) <= 1e-12


def test_threads_meeting_a_fresh_robot_and_an_invalid_pose_get_every_pose_right(
    compiled: None,
) -> None:
    # a fresh robot has no plan yet: threads build its plan at once, one of
    # them failing on an invalid pose in between
    ex = tiso.load_example("quadruped-bending")
    poses = resample(np.asarray(ex.poses), 16)
    ref = [tiso.solve_inverse_statics(ex.robot, p, **ex.options) for p in poses]
    bad = poses[0].copy()
    bad[1, 0] = np.nan
    options = ex.options
    errors: list[BaseException] = []
    for _ in range(5):
        fresh = tiso.load_example("quadruped-bending")
        start = threading.Barrier(3)

        def solve(k: int, robot: tiso.Robot, start: threading.Barrier) -> None:
            start.wait()
            try:
                for t in range(len(poses)):
                    if k == 0 and t % 4 == 0:
                        with pytest.raises(tiso.ModelError):
                            tiso.solve_inverse_statics(robot, bad, **options)
                    sol = tiso.solve_inverse_statics(
                        robot, poses[t], compiled=k == 1, **options
                    )
                    assert (
                        rel_diff(sol.force_densities, ref[t].force_densities) <= 1e-12
                    )
            except BaseException as err:  # noqa: BLE001 - reported below
                errors.append(err)

        threads = [
            threading.Thread(target=solve, args=(k, fresh.robot, start))
            for k in range(3)
        ]
        for th in threads:
            th.start()
        for th in threads:
            th.join()
    assert errors == []


# --------------------------------------------------------------------------- warnings
@pytest.mark.filterwarnings("default::tiso.ReactionsNotUniqueWarning")
@pytest.mark.parametrize(
    "how",
    [
        "build",
        "trajectory",
        "pinned_reactions",
        "solve",
        "solve-compiled",
    ],
)
def test_the_not_unique_warning_names_the_callers_line(
    how: str, compiled: None
) -> None:
    # (each call right here: the test's own caller is pytest)
    ex = tiso.load_example("spine2d-single")  # two pins: reactions not unique
    pose, o = ex.poses[0], ex.options
    with pytest.warns(tiso.ReactionsNotUniqueWarning, match="not unique") as seen:
        if how == "build":
            tiso.build_inverse_statics(ex.robot, pose, **o)
        elif how == "solve":
            tiso.solve_inverse_statics(ex.robot, pose, **o)
        elif how == "solve-compiled":
            tiso.solve_inverse_statics(ex.robot, pose, compiled=True, **o)
        elif how == "trajectory":
            tiso.solve_trajectory(ex.robot, [pose, pose], **o)
        else:
            X = ex.robot.node_coordinates(pose)
            tiso.pinned_reactions(ex.robot, X, np.zeros_like(X))
    assert [w.filename for w in seen] == [__file__]


def _columns(A: np.ndarray) -> tuple[list[Any], np.ndarray]:
    """The kernel's packed columns of A (k, s): SI with QP_START and
    QP_PACKED, and the entries svq."""
    from tiso import kernel as K

    SI: list[Any] = [None] * 12
    rows, vals, start = [], [], [0]
    for i in range(A.shape[1]):
        for r in np.flatnonzero(A[:, i]):
            rows.append(int(r))
            vals.append(float(A[r, i]))
        start.append(len(rows))
    SI[K.QP_START], SI[K.QP_PACKED] = np.array(start), np.array(rows)
    return SI, np.array(vals)


@pytest.mark.parametrize(
    ("A", "b", "lo", "up", "d", "proof"),
    [
        # feasible at y = (0, 1): a step's huge first entry must not make
        # cable B's A^T d (1, of its own terms 1) count as zero
        ([[-1.0, 0.0], [0.0, 1.0]], [0.0, 1.0], [0.0, 0.0], [1.0, np.inf],
         [1e12, 1.0], False),
        # y_A = 2 with y_A <= 1: proven
        ([[1.0]], [2.0], [0.0], [1.0], [1.0], True),
        # y_A + y_B = 2, y_A - y_B = 0 (y = (1, 1)), y_A <= 0.5, y_B unbounded:
        # d = (1, 1 - 1e-15) gives B an A^T d of +1e-15 of its terms 2: zero
        # to rounding (by its sign, B's infinite bound would void the proof)
        ([[1.0, 1.0], [1.0, -1.0]], [2.0, 0.0], [0.0, 0.0], [0.5, np.inf],
         [1.0, 1.0 - 1e-15], True),
    ],
)  # fmt: skip
def test_a_step_proves_infeasible_only_to_each_cables_own_rounding(
    A: Any, b: Any, lo: Any, up: Any, d: Any, proof: bool
) -> None:
    from tiso import kernel as K

    A_ = np.array(A)
    SI, svq = _columns(A_)
    h = A_.T @ np.array(d)
    k, s = A_.shape
    with np.errstate(invalid="ignore"):  # (as the lanes run: 0 * inf, not taken)
        got = K.farkas(
            SI, k, s, svq, b, d, h.tolist(), lo, up, 1e-9, K.ROUNDING, K.STEP_PROOF
        )
    assert bool(got) is proof
