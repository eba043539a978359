"""The compiled infeasibility diagnosis reports what the Python path does.

:func:`tiso._kernel_diagnose.diagnose` answers for small problems the
kernel left unsolved, and only where its report is the Python path's
(:func:`tiso.solve_problem` on a problem built in Python: DAQP, then the
diagnosis LPs by DAQP or HiGHS); elsewhere it answers "unknown". Here the
two are compared report by report (kind, cables in order, amounts, the
message), on the examples with tight limits, on random robots and through
the public functions; and the comparisons are shown to compare something
(most infeasible cases are answered in compiled code).
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np
import pytest

import tiso
from test_diagnose import random_variants
from test_properties import DIMS
from tiso import _compiled, _qp
from tiso import _kernel_diagnose as D
from tiso.solve import _format_amount

pytestmark = pytest.mark.filterwarnings("ignore::tiso.ReactionsNotUniqueWarning")


# --------------------------------------------------------------------------- helpers
def outcome(fn: Any, *args: Any, **kwargs: Any) -> tuple[Any, ...]:
    """What a solve gives: ("optimal", q) or ("infeasible", kind, cables,
    message) or the error's type and message."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # e.g. reactions not unique
        try:
            sol = fn(*args, **kwargs)
        except tiso.InfeasibleError as err:
            return ("infeasible", err.kind, tuple(err.cables), str(err))
        except tiso.TensegrityError as err:
            return (type(err).__name__, str(err))
    return ("optimal", sol.force_densities)


def python_path(robot: tiso.Robot, pose: Any, **opts: Any) -> tuple[Any, ...]:
    """outcome of solve_problem on the problem built in Python."""

    def solve() -> tiso.StaticsSolution:
        return tiso.solve_problem(tiso.build_inverse_statics(robot, pose, **opts))

    return outcome(solve)


def assert_same_outcome(got: tuple[Any, ...], want: tuple[Any, ...]) -> None:
    assert got[0] == want[0], (got, want)
    if got[0] == "optimal":
        np.testing.assert_allclose(got[1], want[1], rtol=1e-7, atol=1e-9)
    else:
        assert got[1:] == want[1:]


class Reports:
    """Spy on _compiled.diagnose: how many reports it gave (not None)."""

    def __init__(self, mp: pytest.MonkeyPatch):
        self.given = 0
        self.asked = 0
        real = _compiled.diagnose

        def spy(*args: Any) -> Any:
            got = real(*args)
            self.asked += 1
            self.given += got is not None
            return got

        mp.setattr(_compiled, "diagnose", spy)


def compiled_report(problem: tiso.StaticsProblem, tol: float = 1e-9) -> Any:
    """The compiled diagnosis of a problem built in Python, with the
    independent rows that tiso._qp would keep."""
    m, s = problem.A_b.shape
    kept = _compiled._independent_rows(
        m, problem.weights, problem.A_b, problem.p_b, problem.lower, problem.upper
    )
    idx = np.zeros(s, dtype=np.int64)
    amounts = np.zeros(s)
    code, count = D.diagnose(
        np.ascontiguousarray(problem.A_b), problem.p_b, problem.lower, problem.upper,
        problem.weights, problem.lengths, kept, tol, idx, amounts,
    )  # fmt: skip
    if code == D.UNKNOWN:
        return None
    assert 0 < count <= s
    kind = "bounds" if code == D.BOUNDS else "bounds_conflict"
    return kind, idx[:count], amounts[:count]


def reference(problem: tiso.StaticsProblem, tol: float = 1e-9) -> _qp.QPResult:
    """The Python path's QP result on the same problem."""
    return _qp.solve_qp(
        problem.weights, problem.A_b, problem.p_b, problem.lower, problem.upper,
        tol=tol, relax_weights=problem.lengths,
    )  # fmt: skip


def assert_report_matches(got: Any, want: _qp.QPResult) -> None:
    """A compiled report equals the Python path's, to rounding in amounts."""
    assert want.status == "infeasible"
    kind, idx, amounts = got
    assert kind == want.kind
    np.testing.assert_array_equal(idx, want.indices)
    if kind == "bounds":
        np.testing.assert_allclose(amounts, want.amounts, rtol=1e-9, atol=0.0)


def random_tension_limits(
    ex: tiso.Example, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """A random pose of an example and per-cable tension limits around its
    tensions (between 0.5 and 1.1 of them), above the minimum force density."""
    pose = np.asarray(ex.poses)[rng.integers(len(ex.poses))]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        base = tiso.build_inverse_statics(ex.robot, pose, **ex.options)
        tensions = tiso.solve_problem(base).tensions
    floor = 1.01 * base.lower * base.lengths + 1e-9
    limits = np.maximum(tensions * rng.uniform(0.5, 1.1, tensions.size), floor)
    if rng.random() < 0.3:  # some cables without a limit
        limits[rng.random(limits.size) < 0.5] = np.inf
    return pose, limits


# --------------------------------------------------------------------------- LP by hand
def test_two_cable_particle_needs_the_tension_it_lacks() -> None:
    """A unit mass on two cables at 45 degrees: each carries g / sqrt(2) N,
    so with a limit of 2 N each needs g / sqrt(2) - 2 N more."""
    top = tiso.Body("frame", {"a": (-1.0, 1.0), "b": (1.0, 1.0)}, anchored=True)
    robot = tiso.Robot(
        [top, tiso.Body.point("p", (0.0, 0.0), mass=1.0)],
        [tiso.Cable("left", "frame.a", "p.p"), tiso.Cable("right", "frame.b", "p.p")],
    )
    problem = tiso.build_inverse_statics(
        robot, np.zeros((2, 3)), objective="2-norm", max_tension=2.0
    )
    got = compiled_report(problem)
    assert got is not None
    kind, idx, amounts = got
    need = 9.81 / np.sqrt(2.0) - 2.0  # N; amounts are in N/m, over sqrt(2) m
    assert kind == "bounds" and list(idx) == [0, 1]
    np.testing.assert_allclose(amounts * problem.lengths[idx], need, rtol=1e-12)
    assert_report_matches(got, reference(problem))


def three_cable_particle() -> tiso.Robot:
    """A point mass held by 'up' (vertical), 'left' and 'right' (horizontal)."""
    frame = tiso.Body(
        "frame", {"u": (0.0, 1.0), "l": (-1.0, 0.0), "r": (1.0, 0.0)}, anchored=True
    )
    return tiso.Robot(
        [frame, tiso.Body.point("p", (0.0, 0.0), mass=1.0)],
        [
            tiso.Cable("up", "frame.u", "p.p"),
            tiso.Cable("left", "frame.l", "p.p"),
            tiso.Cable("right", "frame.r", "p.p"),
        ],
    )


@pytest.mark.parametrize(
    ("tol", "c_up"),
    [(1e-18, 9.81 * (1 + 1e-13)), (1e-20, 1.0)],
    ids=["lower-bound-missed-by-1e-13", "exact-equilibrium"],
)
def test_a_tolerance_near_rounding_is_left_to_the_python_path(
    tol: float, c_up: float
) -> None:
    """At tol ~1e-18 the Python path's thresholds are at rounding level: the
    first case's lower bound (missed by 1e-13) is its "min_force_density",
    the second its "equilibrium" (the compiled diagnosis said "bounds" in
    both before it left tol below MIN_TOL to the Python path)."""
    opts: dict[str, Any] = {
        "objective": "2-norm",
        "tol": tol,
        "min_force_density": [c_up, 1.0, 2.0],
        "max_tension": [np.inf, 1.5, np.inf],
    }
    robot, pose = three_cable_particle(), np.zeros((2, 3))
    build = {k: v for k, v in opts.items() if k != "tol"}
    assert (
        compiled_report(tiso.build_inverse_statics(robot, pose, **build), tol) is None
    )
    want = outcome(
        lambda: tiso.solve_problem(
            tiso.build_inverse_statics(robot, pose, **build), tol=tol
        )
    )
    assert want[0] == "infeasible" and want[1] != "bounds"
    assert_same_outcome(outcome(tiso.solve_inverse_statics, robot, pose, **opts), want)


@pytest.mark.parametrize("tol", [D.MIN_TOL, 1e-9, 1e-6, 1e-4])
def test_the_compiled_diagnosis_answers_from_min_tol_on(tol: float) -> None:
    """'left' (limit 1.5 N) must balance 'right' (at least 2 N/m over 1 m):
    a "bounds" report, the Python path's, at every tol from MIN_TOL."""
    opts: dict[str, Any] = {
        "objective": "2-norm",
        "min_force_density": [1.0, 1.0, 2.0],
        "max_tension": [np.inf, 1.5, np.inf],
    }
    robot, pose = three_cable_particle(), np.zeros((2, 3))
    problem = tiso.build_inverse_statics(robot, pose, **opts)
    got = compiled_report(problem, tol)
    assert got is not None
    assert_report_matches(got, reference(problem, tol))
    np.testing.assert_allclose(got[2], [0.5], rtol=1e-12)  # 2 N - 1.5 N, over 1 m


@pytest.mark.parametrize("tol", [1e-4, 1e-6, 1e-12])
def test_random_limits_at_other_tolerances(tol: float) -> None:
    """The public path against the Python path at loose and tight tol (the
    QP margin and the thresholds scale with it)."""
    rng = np.random.default_rng([int(-np.log10(tol)), 5])
    compared = 0
    for name in ("spine2d-hardware", "quadruped-bending", "particle-box"):
        ex = tiso.load_example(name)
        for _ in range(6):
            pose, limits = random_tension_limits(ex, rng)
            opts = {**ex.options, "max_tension": limits, "tol": tol}
            build = {k: v for k, v in opts.items() if k != "tol"}
            want = outcome(
                lambda ex=ex, pose=pose, build=build: tiso.solve_problem(
                    tiso.build_inverse_statics(ex.robot, pose, **build), tol=tol
                )
            )
            got = outcome(tiso.solve_inverse_statics, ex.robot, pose, **opts)
            assert_same_outcome(got, want)
            compared += want[0] == "infeasible"
    assert compared >= 6


def test_an_amount_at_a_rounding_boundary_prints_the_same() -> None:
    """The two-cable particle short of 3.005 N per cable: the compiled amount
    is 3.0050000000000017, the Python path's 3.005; both print as 3 N."""
    top = tiso.Body("frame", {"a": (-1.0, 1.0), "b": (1.0, 1.0)}, anchored=True)
    robot = tiso.Robot(
        [top, tiso.Body.point("p", (0.0, 0.0), mass=1.0)],
        [tiso.Cable("left", "frame.a", "p.p"), tiso.Cable("right", "frame.b", "p.p")],
    )
    opts = {"objective": "2-norm", "max_tension": 3.9317175234400317}
    want = python_path(robot, np.zeros((2, 3)), **opts)
    assert "'left' needs 3 N more" in want[3]
    with pytest.MonkeyPatch.context() as mp:
        reports = Reports(mp)
        got = outcome(tiso.solve_inverse_statics, robot, np.zeros((2, 3)), **opts)
    assert reports.given == 1  # (the compiled report, printed)
    assert_same_outcome(got, want)


def test_amounts_that_differ_in_their_last_bits_print_the_same() -> None:
    a, b = 3.005, 3.0050000000000017  # (the Python and compiled amounts above)
    assert f"{a:.3g}" == "3" and f"{b:.3g}" == "3.01"  # the last bits decide
    assert _format_amount(a) == _format_amount(b) == "3"
    assert _format_amount(0.012345678) == "0.0123"


def test_conflicting_bounds_are_named_in_cable_order() -> None:
    ex = tiso.load_example("spine2d-bending")
    problem = tiso.build_inverse_statics(
        ex.robot, ex.poses[0], **{**ex.options, "min_rest_length": 0.15}
    )
    got = compiled_report(problem)
    assert got is not None and got[0] == "bounds_conflict"
    assert np.all(np.diff(got[1]) > 0)
    assert_report_matches(got, reference(problem))


def test_the_simplex_does_not_cycle_on_beales_lp() -> None:
    """Beale's (1955) LP, on which Dantzig's rule with the first row on ties
    cycles from the slack basis: min -3/4 x4 + 150 x5 - 1/50 x6 + 6 x7 with
    three rows; the optimum is -1/20 (x4 = 1/25, x6 = 1)."""
    T = np.array(
        [
            [0.25, -60.0, -1 / 25, 9.0],
            [0.5, -90.0, -1 / 50, 3.0],
            [0.0, 0.0, 1.0, 0.0],
        ]
    )
    cost = np.array([-0.75, 150.0, -1 / 50, 6.0])
    # columns 0-3: x4..x7; the slacks x1..x3 (4-6) are the basis, never re-entering
    xB = np.array([0.0, 0.0, 1.0])
    basis = np.array([4, 5, 6])
    basic = np.array([False] * 4 + [True] * 3)
    at_up = np.zeros(7, dtype=bool)
    U = np.full(7, np.inf)
    dj = cost.copy()
    assert D._simplex(T, xB, basis, basic, at_up, U, dj, 100, -1, np.empty(4)) == 0
    value = np.zeros(7)
    value[basis] = xB
    assert np.all(dj >= -1e-12)
    np.testing.assert_allclose(value[:4] @ cost, -0.05, rtol=1e-12)
    np.testing.assert_allclose(value[[0, 2]], [0.04, 1.0], rtol=1e-12)


def test_the_lp_constants_are_the_python_paths() -> None:
    """(copies: numba freezes a module's globals when it compiles)"""
    assert D.LP_TOL == _qp._LP_TOL
    assert D.LP_STRONG == _qp._LP_STRONG
    assert D.LP_ROUND == _qp._LP_ROUND


# --------------------------------------------------------------------------- examples
@pytest.mark.parametrize("name", tiso.EXAMPLE_NAMES)
def test_random_limits_on_the_examples(name: str) -> None:
    """Reports where given equal the Python path's; none where the problem is
    feasible; and most infeasible cases get one (except where the optimal
    relaxation is not unique: symmetric robots, which HiGHS decides)."""
    ex = tiso.load_example(name)
    rng = np.random.default_rng(sum(map(ord, name)))
    infeasible = answered = 0
    for _ in range(12):
        pose, limits = random_tension_limits(ex, rng)
        problem = tiso.build_inverse_statics(
            ex.robot, pose, **{**ex.options, "max_tension": limits}
        )
        got = compiled_report(problem)
        want = reference(problem)
        if want.status != "infeasible":
            assert got is None
            continue
        infeasible += 1
        if got is not None:
            answered += 1
            assert_report_matches(got, want)
    assert infeasible >= 4
    if name not in ("spine3d-single", "spine3d-straight", "quadruped-lattice"):
        assert answered >= 0.8 * infeasible


BENCHMARK_CASES = [
    ("spine2d-hardware", {"max_tension": 1.0}),
    ("particle-fourcable", {"max_tension": 2.0}),
    ("quadruped-bending", {"max_tension": 6.29}),
    ("spine2d-bending", {"min_rest_length": 0.15}),
]


@pytest.mark.parametrize(
    ("name", "extra"), BENCHMARK_CASES, ids=[c[0] for c in BENCHMARK_CASES]
)
def test_public_errors_equal_the_python_paths(
    name: str, extra: dict[str, float]
) -> None:
    """solve_inverse_statics raises the Python path's error (kind, cables,
    message), from the compiled report (spine2d-bending conflicts at every
    pose: its independent rows come from a conflicting one)."""
    ex = tiso.load_example(name)
    opts = {**ex.options, **extra}
    poses = np.asarray(ex.poses)[:3]
    with pytest.MonkeyPatch.context() as mp:
        reports = Reports(mp)
        for pose in poses:
            want = python_path(ex.robot, pose, **opts)
            assert want[0] == "infeasible"
            got = outcome(tiso.solve_inverse_statics, ex.robot, pose, **opts)
            assert_same_outcome(got, want)
    assert reports.asked == reports.given == len(poses)


def test_the_kernel_stops_at_a_proof_of_infeasibility() -> None:
    """A Farkas certificate ends the kernel's iterations on an infeasible
    pose in its first rounds (before the proof it went round for 16)."""
    ex = tiso.load_example("spine2d-hardware")
    opts = {**ex.options, "max_tension": 1.0}
    plan = _compiled.plan_for(
        ex.robot, opts["objective"], opts["min_force_density"],
        opts["min_rest_length"], opts["max_tension"], "body",
    )  # fmt: skip
    assert plan is not None
    pose = np.ascontiguousarray(ex.poses[0], dtype=float)
    _compiled.forget(ex.robot)  # (from no guess: no early exit but the proof's)
    sol, problem = _compiled.solve_pose(ex.robot, pose, plan, None, 1e-9, 0.0)
    assert sol is None and problem is not None
    buf = problem.__dict__["_parts"][1]
    assert buf[plan.structure.c + 5] <= 2  # iterations


def test_a_symmetric_optimum_is_left_to_the_python_path() -> None:
    """spine3d-straight at half its largest tension: the optimal relaxation
    is not unique, so the compiled diagnosis does not answer, and the public
    error is the Python path's (HiGHS's)."""
    ex = tiso.load_example("spine3d-straight")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        top = tiso.solve_inverse_statics(ex.robot, ex.poses[0], **ex.options)
    opts = {**ex.options, "max_tension": 0.5 * float(top.tensions.max())}
    problem = tiso.build_inverse_statics(ex.robot, ex.poses[0], **opts)
    assert compiled_report(problem) is None
    with pytest.MonkeyPatch.context() as mp:
        reports = Reports(mp)
        got = outcome(tiso.solve_inverse_statics, ex.robot, ex.poses[0], **opts)
    assert reports.asked == 1 and reports.given == 0
    assert_same_outcome(got, python_path(ex.robot, ex.poses[0], **opts))


def test_trajectory_reports_equal_single_poses() -> None:
    """A limit at the median of the poses' largest tensions: about half the
    poses fail, each with the message solve_problem gives it."""
    ex = tiso.load_example("spine2d-hardware")
    poses = np.asarray(ex.poses)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        free = tiso.solve_trajectory(ex.robot, poses, **ex.options)
    largest = [free.solutions[t].tensions.max() for t in range(len(poses))]
    opts = {**ex.options, "max_tension": float(np.median(largest))}
    with pytest.MonkeyPatch.context() as mp:
        reports = Reports(mp)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            traj = tiso.solve_trajectory(ex.robot, poses, **opts)
    assert 0 < len(traj.failed) < len(poses)
    assert reports.given >= 1
    for t in traj.failed:
        want = python_path(ex.robot, poses[t], **opts)
        assert traj.status[t] == want[0] == "infeasible"
        assert traj.messages[t] == want[3]


# --------------------------------------------------------------------------- random robots
RANDOM = [(s, d, p) for d in DIMS for p in (False, True) for s in range(8)]


def test_random_robots_give_the_python_paths_outcome() -> None:
    """Through solve_inverse_statics against the Python path, on random
    robots made infeasible by lower limits, higher minimum force densities
    or cut cables; the compiled diagnosis answers many of them."""
    compared = 0
    with pytest.MonkeyPatch.context() as mp:
        reports = Reports(mp)
        for case in RANDOM:
            for robot, pose, opts in random_variants(*case, 11):
                want = python_path(robot, pose, **opts)
                got = outcome(tiso.solve_inverse_statics, robot, pose, **opts)
                assert_same_outcome(got, want)
                compared += want[0] == "infeasible"
    assert compared >= 100
    assert reports.given >= 0.8 * compared  # (102 of 105 when written)
