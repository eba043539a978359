"""Why a pose has no tensions (tiso.diagnosis): kinds, cables, amounts and
messages of infeasible poses, the same on every route.

One diagnosis explains every infeasible pose: two relaxation LPs (HiGHS)
say which kind of constraint cannot be met, which cables' bounds must
give way and by how much. The report must be right by hand where it can
be worked out, must be a relaxation that works (relaxing the named bounds
by the amounts makes the pose feasible), and must be the same whichever
route found the pose infeasible: one pose by DAQP, Clarabel or the
kernel's Newton method, dense or sparse, a built problem, a trajectory
(the compiled route is compared in test_kernel.py). A backend's wrong
answer or wrong claim of infeasibility must never become the report.
"""

from __future__ import annotations

import dataclasses
import pickle
import warnings
from typing import Any

import numpy as np
import pytest

import tiso
from helpers import Reports, soft_and_stiff_particle
from test_properties import DIMS, SEEDS, make_case
from tiso import diagnosis, engine, solve
from tiso import kernel as K
from tiso.plan import plan_for
from tiso.problem import problem_from_work

pytestmark = pytest.mark.filterwarnings("ignore::tiso.ReactionsNotUniqueWarning")

G = 9.81


# --------------------------------------------------------------------------- helpers
def outcome(fn: Any, *args: Any, **kwargs: Any) -> tuple[Any, ...]:
    """What a solve gives: ("optimal", q), ("infeasible", kind, cables,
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


def same_outcome(
    got: tuple[Any, ...], want: tuple[Any, ...], rtol: float = 1e-9
) -> bool:
    if got[0] != want[0]:
        return False
    if got[0] == "optimal":
        return bool(np.abs(got[1] - want[1]).max() <= rtol * np.abs(want[1]).max())
    return got[1:] == want[1:]


ROUTES = {
    "default": lambda r, p, **o: tiso.solve_inverse_statics(r, p, **o),
    "problem": lambda r, p, tol=1e-9, **o: tiso.solve_problem(
        tiso.build_inverse_statics(r, p, **o), tol=tol
    ),
    "active-set": lambda r, p, **o: tiso.solve_inverse_statics(
        r, p, solver="active-set", **o
    ),
    "clarabel": lambda r, p, **o: tiso.solve_inverse_statics(
        r, p, solver="clarabel", **o
    ),
    "sparse": lambda r, p, **o: tiso.solve_inverse_statics(r, p, sparse=True, **o),
}


def every_route(
    robot: tiso.Robot, pose: Any, routes: Any = ROUTES, **opts: Any
) -> dict[str, tuple[Any, ...]]:
    """The outcome of each single-pose route."""
    return {name: outcome(fn, robot, pose, **opts) for name, fn in routes.items()}


def assert_one_outcome(
    outcomes: dict[str, tuple[Any, ...]], rtol: float = 1e-9
) -> tuple[Any, ...]:
    first = outcomes["default"]
    for name, got in outcomes.items():
        assert same_outcome(got, first, rtol), (name, got[:3], first[:3])
    return first


def relaxed(problem: tiso.StaticsProblem, found: diagnosis.Diagnosis) -> Any:
    """The problem with the reported bounds relaxed by the reported amounts
    (and, for a minimum force density, without the upper bounds, which that
    LP leaves out)."""
    idx, amounts = found.indices, found.amounts * (1 + 1e-6)
    if found.kind == "bounds":
        upper = problem.upper.copy()
        upper[idx] += amounts
        return dataclasses.replace(problem, upper=upper)
    assert found.kind == "min_force_density"
    lower = problem.lower.copy()
    lower[idx] -= amounts
    return dataclasses.replace(
        problem, lower=lower, upper=np.full(problem.num_cables, np.inf)
    )


def check_report(
    robot: tiso.Robot, pose: Any, opts: dict[str, Any], mp: pytest.MonkeyPatch
) -> tuple[Any, ...]:
    """The outcome of a pose on every route; for an infeasible one, that
    relaxing what it reports by the amounts it reports makes it feasible,
    and that the amounts are positive and the cables those named."""
    got = assert_one_outcome(every_route(robot, pose, **opts))
    if got[0] != "infeasible" or got[1] in ("bounds_conflict", "equilibrium"):
        return got
    with mp.context() as m:
        reports = Reports(m)
        outcome(tiso.solve_inverse_statics, robot, pose, **opts)
    found = reports.last
    assert found.kind == got[1]
    assert [robot.cable_names[i] for i in found.indices] == list(got[2])
    assert np.all(found.amounts > 0)
    problem = tiso.build_inverse_statics(robot, pose, **opts)
    fixed = outcome(tiso.solve_problem, relaxed(problem, found))
    assert fixed[0] == "optimal", fixed
    return got


def two_cable_particle() -> tiso.Robot:
    """A unit mass hanging from two anchors at 45 degrees: q = g / 2 each."""
    top = tiso.Body("frame", {"a": (-1.0, 1.0), "b": (1.0, 1.0)}, anchored=True)
    return tiso.Robot(
        [top, tiso.Body.point("p", (0.0, 0.0), mass=1.0)],
        [tiso.Cable("left", "frame.a", "p.p"), tiso.Cable("right", "frame.b", "p.p")],
    )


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


ORIGIN = np.zeros((2, 3))


# --------------------------------------------------------------------------- by hand
def test_two_cable_particle_needs_the_tension_it_lacks(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Each cable carries g / sqrt(2) N: with a limit of 2 N each needs
    g / sqrt(2) - 2 N more."""
    robot = two_cable_particle()
    opts = {"objective": "2-norm", "max_tension": 2.0}
    got = check_report(robot, ORIGIN, opts, monkeypatch)
    assert got[:3] == ("infeasible", "bounds", ("left", "right"))
    reports = Reports(monkeypatch)
    outcome(tiso.solve_inverse_statics, robot, ORIGIN, **opts)
    need = G / np.sqrt(2.0) - 2.0  # N; amounts are in N/m, over sqrt(2) m
    np.testing.assert_allclose(reports.last.amounts * np.sqrt(2.0), need, rtol=1e-12)
    assert got[3] == (
        "maximum tension cannot be met: with every cable at or above its minimum"
        " force density, cable(s) 'left', 'right' must exceed their limit (one"
        f" smallest relaxation, counted in tension: 'left' needs {need:.3g} N more,"
        f" 'right' needs {need:.3g} N more). Relax those limits (a higher"
        " max_tension, with stronger cables or actuators), lower"
        " min_force_density, or change the pose."
    )


def test_a_rest_length_limit_asks_for_what_moves_it(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """10 N/m cables of length sqrt(2) m with u_min = 1 m may carry
    q <= 10 (sqrt(2) - 1) / sqrt(2) = 2.93 N/m of the g / 2 each needs: the
    advice names what moves a rest-length limit, not the tension limit."""
    base = two_cable_particle()
    robot = tiso.Robot(
        base.bodies,
        [tiso.Cable(c.name, c.start, c.end, stiffness=10.0) for c in base.cables],
    )
    opts = {"objective": "2-norm", "min_rest_length": 1.0}
    got = check_report(robot, ORIGIN, opts, monkeypatch)
    assert got[:3] == ("infeasible", "bounds", ("left", "right"))
    assert got[3].startswith("minimum rest length cannot be met")
    assert got[3].endswith(
        " Relax those limits (stiffer cables or a smaller min_rest_length), lower"
        " min_force_density, or change the pose."
    )


@pytest.mark.parametrize(
    ("c", "cables"),
    [([10.0, 0.0], ["left"]), ([0.0, 7.0], ["right"]), ([6.0, 6.0], ["left", "right"])],
)
def test_an_unreachable_minimum_force_density_is_named(
    c: list[float], cables: list[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """The only equilibrium has q = g / 2 in both cables: each cable with
    c above that is short by c - g / 2."""
    robot = two_cable_particle()
    opts = {"objective": "2-norm", "min_force_density": c}
    got = check_report(robot, ORIGIN, opts, monkeypatch)
    assert got[:3] == ("infeasible", "min_force_density", tuple(cables))
    reports = Reports(monkeypatch)
    outcome(tiso.solve_inverse_statics, robot, ORIGIN, **opts)
    short = [c[robot.cable_names.index(n)] - G / 2 for n in cables]
    np.testing.assert_allclose(reports.last.amounts, short, rtol=1e-12)
    # each shortfall in tension (N), by the cable's length, and in N/m
    ell = robot.cable_lengths(ORIGIN)
    pairs = zip(cables, reports.last.amounts, strict=True)
    listed = ", ".join(
        f"{n!r} by {a * ell[robot.cable_names.index(n)]:.3g} N ({a:.3g} N/m)"
        for n, a in pairs
    )
    assert f"(one smallest shortfall, counted in tension: {listed})" in got[3]
    assert got[3].startswith("minimum force density cannot be met")


def test_an_amount_at_a_rounding_boundary_prints_the_same_everywhere() -> None:
    """Each cable short of g / sqrt(2) - 3.93171... = 3.005 N: whether that
    prints as 3 or 3.01 N depends on the last bits of the amount; every
    route must print the same."""
    robot = two_cable_particle()
    opts = {"objective": "2-norm", "max_tension": 3.9317175234400317}
    got = assert_one_outcome(every_route(robot, ORIGIN, **opts))
    assert got[:3] == ("infeasible", "bounds", ("left", "right"))
    for batch in (True, False):
        traj = tiso.solve_trajectory(robot, [ORIGIN] * 2, batch=batch, **opts)
        assert list(traj.messages) == [got[3]] * 2


@pytest.mark.parametrize("tol", [1e-12, 1e-9, 1e-6, 1e-4])
def test_the_report_is_the_same_at_every_tolerance(
    tol: float, monkeypatch: pytest.MonkeyPatch
) -> None:
    """'left' (limit 1.5 N) must balance 'right' (at least 2 N/m over 1 m):
    'left' needs 0.5 N more, at every tol."""
    opts: dict[str, Any] = {
        "objective": "2-norm",
        "min_force_density": [1.0, 1.0, 2.0],
        "max_tension": [np.inf, 1.5, np.inf],
        "tol": tol,
    }
    robot = three_cable_particle()
    got = assert_one_outcome(every_route(robot, ORIGIN, **opts))
    assert got[:3] == ("infeasible", "bounds", ("left",))
    assert "'left' needs 0.5 N more" in got[3]
    reports = Reports(monkeypatch)
    outcome(tiso.solve_inverse_statics, robot, ORIGIN, **opts)
    np.testing.assert_allclose(reports.last.amounts, [0.5], rtol=1e-12)


@pytest.mark.parametrize("tol", [1e-12, 1e-9])
def test_a_bound_missed_by_rounding_is_met(tol: float) -> None:
    """'up' must carry exactly m g: a minimum force density 1e-13 above that
    is met to rounding (the certificate's bounds, ROUNDING), so the report
    is the tension limit's, even at the tightest tolerance (1e-12: tighter
    ones are refused, see test_errors.py)."""
    opts: dict[str, Any] = {
        "objective": "2-norm",
        "min_force_density": [G * (1 + 1e-13), 1.0, 2.0],
        "max_tension": [np.inf, 1.5, np.inf],
        "tol": tol,
    }
    got = assert_one_outcome(every_route(three_cable_particle(), ORIGIN, **opts))
    assert got[:3] == ("infeasible", "bounds", ("left",))
    relaxed_opts = {**opts, "max_tension": np.inf}
    sol = tiso.solve_inverse_statics(three_cable_particle(), ORIGIN, **relaxed_opts)
    assert sol.active_bounds[0] == "min_force_density"
    assert abs(sol.force_densities[0] - G) <= 1e-12 * G


def test_no_forces_of_any_sign_balancing_the_loads_is_equilibrium() -> None:
    frame = tiso.Body("frame", {"l": (-1.0, 0.0), "r": (1.0, 0.0)}, anchored=True)
    robot = tiso.Robot(
        [frame, tiso.Body.point("p", (0.0, 0.0), mass=1.0)],
        [tiso.Cable("left", "frame.l", "p.p"), tiso.Cable("right", "frame.r", "p.p")],
    )
    got = assert_one_outcome(every_route(robot, ORIGIN, objective="2-norm"))
    assert got[:3] == ("infeasible", "equilibrium", ())
    assert got[3].startswith(
        "equilibrium cannot be met: no cable forces, of any sign, balance the loads."
        " The cables leave a motion of the bodies free, and the loads do work along"
        " it (most: 'p' along y): check that"
    )


def test_the_rows_of_an_unbalanced_motion_read_as_motions() -> None:
    from tiso.solve import _motion

    assert _motion("force Fz on body 'v2'") == "'v2' along z"
    assert _motion("moment My on body 'b.1'") == "'b.1' turning about y"
    assert _motion("moment M on body 'v2'") == "'v2' turning"  # (2D)
    assert _motion("row 3") == "row 3"  # (a given A_b's own labels)


@pytest.mark.parametrize("sparse", [False, True], ids=["dense", "sparse"])
def test_rows_off_by_the_same_amount_are_named_in_row_order(sparse: bool) -> None:
    """x = 1 and x = 3 (equilibrium rows 7 and 2) leave 1 each at the least-
    squares x = 2, x = 2 (row 5) nothing: rows 2 and 7, in row order, on
    either least-squares solver, wherever the rows sit in A."""
    import scipy.sparse as sp

    from tiso.solvers import Scaled

    A = np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 0.0]])
    for order in ([0, 1, 2], [2, 1, 0], [1, 2, 0]):
        kept = np.array([7, 5, 2])[order]
        S = Scaled(
            A=sp.csc_array(A[order]) if sparse else A[order],
            b=np.array([1.0, 2.0, 3.0])[order],
            lo=np.zeros(2), up=np.full(2, np.inf), P=None, kept=kept,
        )  # fmt: skip
        assert diagnosis._unbalanced_rows(S).tolist() == [2, 7]


def test_conflicting_bounds_are_named_in_cable_order() -> None:
    ex = tiso.load_example("spine2d-bending")
    opts = {**ex.options, "min_rest_length": 0.15}
    got = assert_one_outcome(every_route(ex.robot, ex.poses[0], **opts))
    assert got[1] == "bounds_conflict"
    order = [ex.robot.cable_names.index(n) for n in got[2]]
    assert order == sorted(order) and len(order) == 8
    assert "'SB1' (length 0.1136 m, q <= -268.9 N/m)" in got[3]
    assert got[3].endswith(  # (one cause for all: said once)
        " and 2 more: their u_min 0.15 m allows less than c = 0.5 N/m. Lower the"
        " minimum rest length or the minimum force density, or raise the tension limit."
    )


# --------------------------------------------------------------------------- examples
BENCHMARK_CASES = [
    ("spine2d-hardware", {"max_tension": 1.0}, ("SB", "HT")),
    ("particle-fourcable", {"max_tension": 2.0}, ("c1", "c4")),
    ("quadruped-bending", {"max_tension": 6.29}, None),
    ("spine2d-bending", {"min_rest_length": 0.15}, None),
]


@pytest.mark.parametrize(
    ("name", "extra", "cables"), BENCHMARK_CASES, ids=[c[0] for c in BENCHMARK_CASES]
)
def test_examples_with_tight_limits_report_the_same_on_every_route(
    name: str,
    extra: dict[str, float],
    cables: tuple[str, ...] | None,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    ex = tiso.load_example(name)
    opts = {**ex.options, **extra}
    poses = np.asarray(ex.poses)[:3]
    wants = [check_report(ex.robot, pose, opts, monkeypatch) for pose in poses]
    kind = "bounds_conflict" if "min_rest_length" in extra else "bounds"
    assert all(w[:2] == ("infeasible", kind) for w in wants)
    if cables is not None:
        assert wants[0][2] == cables
    for batch in (True, False):
        traj = tiso.solve_trajectory(ex.robot, poses, batch=batch, **opts)
        assert traj.status == ("infeasible",) * len(poses)
        assert list(traj.messages) == [w[3] for w in wants]


@pytest.mark.parametrize("name", tiso.EXAMPLE_NAMES)
def test_examples_with_limits_too_tight_or_too_high(
    name: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Each example at its first and last pose, with a tension limit at a
    fraction of the largest tension, or a minimum force density too high:
    one outcome on every route, and each report a relaxation that works."""
    ex = tiso.load_example(name)
    kinds = set()
    for k in sorted({0, len(ex.poses) - 1}):
        pose = ex.poses[k]
        top = float(
            tiso.solve_inverse_statics(ex.robot, pose, **ex.options).tensions.max()
        )
        c = ex.options["min_force_density"]
        for extra in (
            {"max_tension": 0.3 * top},
            {"max_tension": 0.7 * top},
            {"max_tension": 0.95 * top},
            {"min_force_density": 4.0 * c},
            {"min_force_density": 100.0},
        ):
            got = check_report(ex.robot, pose, {**ex.options, **extra}, monkeypatch)
            kinds.add(got[1] if got[0] == "infeasible" else got[0])
    assert "bounds" in kinds or "bounds_conflict" in kinds


def random_tension_limits(
    ex: tiso.Example, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """A random pose of an example and per-cable tension limits around its
    tensions (between 0.5 and 1.1 of them), above the minimum force density."""
    pose = np.asarray(ex.poses)[rng.integers(len(ex.poses))]
    base = tiso.build_inverse_statics(ex.robot, pose, **ex.options)
    tensions = tiso.solve_problem(base).tensions
    floor = 1.01 * base.lower * base.lengths + 1e-9
    limits = np.maximum(tensions * rng.uniform(0.5, 1.1, tensions.size), floor)
    if rng.random() < 0.3:  # some cables without a limit
        limits[rng.random(limits.size) < 0.5] = np.inf
    return pose, limits


@pytest.mark.parametrize("name", tiso.EXAMPLE_NAMES)
def test_random_limits_on_the_examples(
    name: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Every route gives the same outcome; an infeasible pose's report is a
    relaxation that works; a feasible pose is never diagnosed infeasible."""
    ex = tiso.load_example(name)
    rng = np.random.default_rng(sum(map(ord, name)))
    infeasible = 0
    for _ in range(6):
        pose, limits = random_tension_limits(ex, rng)
        opts = {**ex.options, "max_tension": limits}
        got = check_report(ex.robot, pose, opts, monkeypatch)
        infeasible += got[0] == "infeasible"
        if got[0] == "optimal":
            assert diagnose_pose(ex.robot, pose, **opts) is None
    assert infeasible >= 2


def diagnose_pose(
    robot: tiso.Robot, pose: Any, **opts: Any
) -> diagnosis.Diagnosis | None:
    """The diagnosis of one pose, asked directly (whatever its status)."""
    plan = plan_for(robot, **opts)
    X = robot.node_coordinates(pose)
    status, unique, W = engine.formulate_pose(plan, X, None)
    pose_ = solve.Pose(plan, W, status, lambda: problem_from_work(plan, X, W, unique))
    K.prepare(plan.SI, status, W[0], W[1], W[2], pose_.out)
    s = plan.num_cables
    return diagnosis.diagnose(
        pose_.scaled(noise=True),
        np.asarray(W[0][K.DCOL][:s]),
        np.asarray(W[0][K.ELL][:s]),
    )


@pytest.mark.parametrize("tol", [1e-4, 1e-6, 1e-12])
def test_random_limits_at_other_tolerances(
    tol: float, monkeypatch: pytest.MonkeyPatch
) -> None:
    rng = np.random.default_rng([int(-np.log10(tol)), 5])
    compared = 0
    for name in ("spine2d-hardware", "quadruped-bending", "particle-box"):
        ex = tiso.load_example(name)
        for _ in range(3):
            pose, limits = random_tension_limits(ex, rng)
            opts = {**ex.options, "max_tension": limits, "tol": tol}
            got = assert_one_outcome(every_route(ex.robot, pose, **opts))
            compared += got[0] == "infeasible"
    assert compared >= 3


def test_a_symmetric_optimal_relaxation_is_reported_the_same_everywhere(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """spine3d-straight at half its largest tension: the smallest relaxation
    is not unique (the robot is symmetric); every route reports the same one."""
    ex = tiso.load_example("spine3d-straight")
    top = tiso.solve_inverse_statics(ex.robot, ex.poses[0], **ex.options)
    opts = {**ex.options, "max_tension": 0.5 * float(top.tensions.max())}
    got = check_report(ex.robot, ex.poses[0], opts, monkeypatch)
    assert got[:2] == ("infeasible", "bounds")
    traj = tiso.solve_trajectory(ex.robot, ex.poses, **opts)
    assert traj.messages[0] == got[3]


def test_trajectory_reports_equal_single_poses() -> None:
    """A limit at the median of the poses' largest tensions: about half the
    poses fail, each with the message a single-pose solve gives it."""
    ex = tiso.load_example("spine2d-hardware")
    poses = np.asarray(ex.poses)
    free = tiso.solve_trajectory(ex.robot, poses, **ex.options)
    opts = {**ex.options, "max_tension": float(np.median(free.tensions.max(axis=1)))}
    traj = tiso.solve_trajectory(ex.robot, poses, **opts)
    assert 0 < len(traj.failed) < len(poses)
    for t in traj.failed:
        want = outcome(tiso.solve_inverse_statics, ex.robot, poses[t], **opts)
        assert traj.status[t] == want[0] == "infeasible"
        assert traj.messages[t] == want[3]


# --------------------------------------------------------------------------- random robots
def perturbed(
    case: Any, sol: tiso.StaticsSolution, rng: np.random.Generator, mode: int
) -> tuple[tiso.Robot, dict[str, np.ndarray]]:
    """A random case made infeasible (mostly): lower tension limits (mode 0),
    higher minimum force densities (1), or cables cut from the cage (2)."""
    opts = {k: np.array(v, dtype=float) for k, v in case.opts.items()}
    c, ell = opts["min_force_density"], sol.cable_lengths
    robot = case.robot
    if mode == 0:
        fin = np.isfinite(opts["max_tension"])
        opts["max_tension"][fin] = np.maximum(
            opts["max_tension"][fin] * rng.uniform(0.3, 0.95), 1.01 * c[fin] * ell[fin]
        )
    elif mode == 1:
        c *= rng.uniform(1.5, 4.0)
        opts["max_tension"] = np.maximum(opts["max_tension"], 1.01 * c * ell)
        opts["min_rest_length"][:] = 0.0
    else:
        keep = rng.random(c.size) < rng.uniform(0.5, 0.85)
        robot = tiso.Robot(
            list(robot.bodies),
            [cb for cb, k in zip(robot.cables, keep, strict=True) if k],
            name="cut",
            pinned=robot.pinned,
            frictionless=robot.frictionless,
            loads=robot.loads,
        )
        opts = {k: v[keep] for k, v in opts.items()}
        opts["min_force_density"] *= rng.uniform(0.5, 3.0)
    return robot, opts


def random_variants(
    seed: int, dim: int, pinned: bool, salt: int
) -> list[tuple[tiso.Robot, np.ndarray, dict[str, np.ndarray]]]:
    """Six infeasible (mostly) variants of one random case, drawn with
    `salt`: (robot, pose, options), less cut robots that are not robots."""
    case = make_case(seed, dim, pinned)
    sol = case.solve()
    rng = np.random.default_rng([seed, dim, int(pinned), salt])
    out = []
    for j in range(6):
        try:
            robot, opts = perturbed(case, sol, rng, j % 3)
        except tiso.ModelError:  # a cut robot that is not a robot
            continue
        out.append((robot, case.pose, opts))
    return out


def random_particle(seed: int) -> tuple[tiso.Robot, np.ndarray, dict[str, Any]]:
    """A point mass on d to d + 2 cables, with random c and tension limits."""
    rng = np.random.default_rng([seed, 99])
    d = 2 + seed % 2
    k = d + int(rng.integers(0, 3))
    dirs = rng.normal(size=(k, d))
    dirs[:, -1] += 0.8
    dirs *= rng.uniform(0.5, 1.5, (k, 1)) / np.linalg.norm(dirs, axis=1, keepdims=True)
    top = tiso.Body(
        "frame", {f"a{i}": tuple(u) for i, u in enumerate(dirs)}, anchored=True
    )
    point = tiso.Body.point("p", tuple(np.zeros(d)), mass=float(rng.uniform(0.5, 2.0)))
    cables = [
        tiso.Cable(
            f"c{i}", f"frame.a{i}", "p.p", stiffness=float(rng.uniform(100, 1000))
        )
        for i in range(k)
    ]
    c = rng.uniform(0.0, 10.0, k) * (rng.random(k) < 0.7)
    limit = np.where(rng.random(k) < 0.5, rng.uniform(1.0, 30.0, k), np.inf)
    opts = {
        "objective": "2-norm",
        "min_force_density": c,
        "max_tension": np.maximum(limit, 1.5 * 1.01 * c),
    }
    return tiso.Robot([top, point], cables), np.array([np.eye(d + 1)] * 2), opts


RANDOM = [(s, d, p) for d in DIMS for p in (False, True) for s in SEEDS]
QUICK = {k: ROUTES[k] for k in ("default", "problem")}


def test_random_robots_report_the_same_on_every_route(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Random robots made infeasible by lower limits, higher minimum force
    densities or cut cables, and random particles: every route gives the
    same outcome, every report is a relaxation that works; and the cases
    are mostly infeasible, of every kind."""
    cases = [v for case in RANDOM for v in random_variants(*case, 11)]
    cases += [random_particle(seed) for seed in range(40)]
    kinds: dict[str, int] = {}
    with monkeypatch.context() as mp:
        reports = Reports(mp)
        for robot, pose, opts in cases:
            reports.found.clear()
            got = assert_one_outcome(every_route(robot, pose, QUICK, **opts))
            if got[0] != "infeasible":
                continue
            kinds[got[1]] = kinds.get(got[1], 0) + 1
            if got[1] in ("bounds", "min_force_density"):
                found = reports.found[0]
                assert found is not None and found.kind == got[1]
                assert [robot.cable_names[i] for i in found.indices] == list(got[2])
                problem = tiso.build_inverse_statics(robot, pose, **opts)
                fixed = outcome(tiso.solve_problem, relaxed(problem, found))
                assert fixed[0] == "optimal", (got[:3], fixed)
    assert kinds.get("bounds", 0) >= 50, kinds
    assert kinds.get("min_force_density", 0) >= 10, kinds
    assert kinds.get("bounds_conflict", 0) >= 50, kinds


def test_some_random_robots_on_the_other_routes(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """The kernel's Newton method, Clarabel and the sparse path too, and
    the trajectories (batched and pose by pose), on a share of the cases."""
    compared = 0
    for case in RANDOM[::6]:
        for robot, pose, opts in random_variants(*case, 11)[:3]:
            got = assert_one_outcome(every_route(robot, pose, **opts))
            for batch in (True, False):
                traj = tiso.solve_trajectory(robot, [pose], batch=batch, **opts)
                if got[0] == "infeasible":
                    assert traj.status == ("infeasible",)
                    assert traj.messages[0] == got[3]
                else:
                    assert traj.status == ("optimal",)
            compared += got[0] == "infeasible"
    assert compared >= 6


# --------------------------------------------------------------------------- tiny infeasibility
def tiny_case(rel: float) -> tuple[tiso.Robot, dict[str, Any]]:
    """The soft-and-stiff particle (one equilibrium only) with a tension limit
    `rel` below the tension the equilibrium needs."""
    robot = soft_and_stiff_particle()
    F = tiso.solve_inverse_statics(robot, ORIGIN).tensions
    return robot, {"max_tension": [F[0] * (1 - rel), np.inf]}


@pytest.mark.parametrize("rel", [1e-2, 1e-3, 1e-5])
def test_a_small_infeasibility_is_explained(rel: float) -> None:
    robot, opts = tiny_case(rel)
    got = assert_one_outcome(every_route(robot, ORIGIN, **opts))
    assert got[:3] == ("infeasible", "bounds", ("a",))


@pytest.mark.parametrize("rel", [1e-6, 1e-8])
def test_a_tiny_infeasibility_is_infeasible_not_a_solver_error(
    rel: float, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Infeasible by more than the certificate accepts at tol 1e-9 (the
    answer at the limit would leave rel / 2 on a row): InfeasibleError,
    with the amount, on every route."""
    robot, opts = tiny_case(rel)
    got = assert_one_outcome(every_route(robot, ORIGIN, **opts))
    assert got[:3] == ("infeasible", "bounds", ("a",))
    reports = Reports(monkeypatch)
    outcome(tiso.solve_inverse_statics, robot, ORIGIN, **opts)
    need = opts["max_tension"][0] / (1 - rel) * rel  # N, over sqrt(2) m
    np.testing.assert_allclose(reports.last.amounts * np.sqrt(2.0), [need], rtol=1e-5)
    assert f"'a' needs {need:.3g} N more" in got[3]


def test_an_infeasibility_below_tol_gives_one_outcome_on_every_route() -> None:
    robot, opts = tiny_case(1e-10)
    got = assert_one_outcome(every_route(robot, ORIGIN, **opts))
    assert got[0] == "optimal"


@pytest.mark.parametrize("tol", [1e-12, 1e-9, 1e-6])
def test_the_certificate_decides_a_tiny_infeasibility(tol: float) -> None:
    """With 'a' at its limit, the rows are off by rel / 2 of their terms
    (Fx) and rel / 4 (Fy): a pose infeasible by 1.5 tol is within what the
    certificate accepts, solved on every route with 'a' at its limit; one
    infeasible by 3 tol is not, InfeasibleError on every route."""
    robot, opts = tiny_case(1.5 * tol)
    # (no exact answer exists: the routes' answers agree to what the
    # certificate accepts, a few tol, not to rounding)
    got = assert_one_outcome(
        every_route(robot, ORIGIN, tol=tol, **opts), rtol=max(10 * tol, 1e-9)
    )
    assert got[0] == "optimal"
    sol = tiso.solve_inverse_statics(robot, ORIGIN, tol=tol, **opts)
    assert sol.active_bounds[0] == "max_tension"
    assert sol.tensions[0] <= opts["max_tension"][0] * (1 + 1e-12)
    assert max(sol.checks.values()) <= tol
    robot, opts = tiny_case(3 * tol)
    got = assert_one_outcome(every_route(robot, ORIGIN, tol=tol, **opts))
    assert got[:3] == ("infeasible", "bounds", ("a",))


@pytest.mark.parametrize(("rel", "want"), [(1e-8, "infeasible"), (5e-10, "optimal")])
def test_a_relaxation_the_lp_could_hide_elsewhere_is_found(
    rel: float, want: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    """particle-box: seven cables at their minimum force density, 'c2' the
    only one above it. With c2's limit rel below its tension HiGHS, at its
    default feasibility tolerance (1e-7), met the limit and let another
    cable dip below its minimum instead: no relaxation seen, SolverError.
    Infeasible by 1e-8: c2's limit, on every route; by 5e-10: solved."""
    ex = tiso.load_example("particle-box")
    pose = ex.poses[0]
    F = tiso.solve_inverse_statics(ex.robot, pose, **ex.options).tensions
    top = F == F.max()
    opts = {**ex.options, "max_tension": np.where(top, F * (1 - rel), np.inf)}
    got = assert_one_outcome(every_route(ex.robot, pose, **opts))
    assert got[0] == want
    if want == "infeasible":
        assert got[1:3] == ("bounds", ("c2",))
        reports = Reports(monkeypatch)
        outcome(tiso.solve_inverse_statics, ex.robot, pose, **opts)
        problem = tiso.build_inverse_statics(ex.robot, pose, **opts)
        tension = reports.last.amounts * problem.lengths[top]
        np.testing.assert_allclose(tension, F[top] * rel, rtol=1e-3)


# --------------------------------------------------------------------------- lazy errors
def proven_pose(name: str, extra: dict[str, Any]) -> tuple[solve.Pose, Any]:
    """A pose of an example the kernel proves infeasible (a Farkas
    certificate), formulated, and its plan."""
    ex = tiso.load_example(name)
    plan = plan_for(ex.robot, **{**ex.options, **extra})
    X = ex.robot.node_coordinates(ex.poses[0])
    out, _ = engine.run_pose(plan, X, None, None, 1e-9)
    assert out[6 * plan.num_cables + plan.num_rows + K.STATUS] == K.INFEASIBLE
    status, unique, W = engine.formulate_pose(plan, X, None)
    built: list[int] = []

    def problem() -> tiso.StaticsProblem:
        built.append(1)
        return problem_from_work(plan, X, W, unique)

    return solve.Pose(plan, W, status, problem), built


@pytest.mark.parametrize(
    ("name", "extra"),
    [
        ("spine2d-hardware", {"max_tension": 1.0}),
        ("quadruped-bending", {"max_tension": 6.29}),
    ],
)
def test_an_error_from_a_proof_explains_itself_when_read(
    name: str, extra: dict[str, Any], monkeypatch: pytest.MonkeyPatch
) -> None:
    ex = tiso.load_example(name)
    opts = {**ex.options, **extra}
    want = outcome(tiso.solve_inverse_statics, ex.robot, ex.poses[0], **opts)
    assert want[0] == "infeasible"
    reports = Reports(monkeypatch)
    pose, built = proven_pose(name, extra)
    with pytest.raises(tiso.InfeasibleError) as caught:
        solve.solve_pose(
            pose, solver="auto", tol=1e-9, warm_start=None, time_limit=30.0, proven=True
        )
    err = caught.value
    assert reports.found == [] and built == []  # raising cost detection only
    assert err.kind == want[1]  # explained when first read ...
    assert len(reports.found) == 1
    assert err.cables == list(want[2]) and str(err) == want[3]
    assert err.args == (want[3],)
    assert len(reports.found) == 1  # ... once
    assert err.problem.num_cables == ex.robot.num_cables


def test_an_unread_error_from_a_proof_pickles_with_its_message(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    reports = Reports(monkeypatch)
    pose, _ = proven_pose("spine2d-hardware", {"max_tension": 1.0})
    with pytest.raises(tiso.InfeasibleError) as caught:
        solve.solve_pose(
            pose, solver="auto", tol=1e-9, warm_start=None, time_limit=30.0, proven=True
        )
    caught.value.pose_index = 7
    got = pickle.loads(pickle.dumps(caught.value))
    assert len(reports.found) == 1
    assert type(got) is tiso.InfeasibleError
    assert got.kind == "bounds" and got.cables == ["SB", "HT"]
    assert str(got).startswith("maximum tension cannot be met") and got.pose_index == 7
    assert got.problem.num_cables == 4
    assert str(got) == str(caught.value) and got.kind == caught.value.kind
    assert len(reports.found) == 1


def test_infeasible_errors_pickle() -> None:
    ex = tiso.load_example("spine2d-bending")
    with pytest.raises(tiso.InfeasibleError) as caught:
        tiso.solve_inverse_statics(
            ex.robot, ex.poses[0], **{**ex.options, "min_rest_length": 0.15}
        )
    got = pickle.loads(pickle.dumps(caught.value))
    assert (str(got), got.kind, got.cables) == (
        str(caught.value),
        "bounds_conflict",
        caught.value.cables,
    )
    np.testing.assert_array_equal(got.problem.upper, caught.value.problem.upper)


# --------------------------------------------------------------------------- the relaxations
def test_significant_relaxations_come_largest_first_ties_in_cable_order() -> None:
    x, lo, up = np.ones(5), np.zeros(5), np.full(5, np.inf)
    r = np.array([0.5, 1.0, 0.5, 0.0, 0.5 * (1 + 1e-12)])
    idx = diagnosis.significant(x, r, lo, up)
    assert idx.tolist() == [1, 0, 2, 4]  # ties to 9 digits in cable order
    r2 = np.array([0.3, 0.3000001, 0.0, 0.0, 0.0])
    assert diagnosis.significant(x, r2, lo, up).tolist() == [1, 0]


def test_a_relaxation_counts_beyond_the_bounds_rounding() -> None:
    """The certificate's rule (ROUNDING of the cable's size: its x or its
    bounds), whatever the tolerance; a cable near zero takes a floor at
    1e-3 of the largest |x|, so that the LP's rounding is not named, nor is
    a crossing within the rounding of the largest and LP_TOL of its own."""
    lo, up = np.zeros(2), np.full(2, np.inf)

    def sig(x: list[float], r: list[float], up: Any = up) -> list[int]:
        got = diagnosis.significant(np.array(x), np.array(r), lo, np.asarray(up))
        return got.tolist()

    assert K.ROUNDING == 1e-12
    assert sig([1.0, 1.0], [0.5, 0.99e-12]) == [0]
    assert sig([1.0, 1.0], [0.5, 1.01e-12]) == [0, 1]
    assert sig([1.0, 1.0], [0.5, 1.5e-12], up=[np.inf, 2.0]) == [0]  # (size 2)
    assert sig([1e-8, 1.0], [1e-9, 0.5]) == [1, 0]
    assert sig([1e-8, 1.0], [0.99e-15, 0.5]) == [1]
    assert sig([0.0, 0.0], [0.0, 0.0]) == []
    # beside a large relaxation, one within its rounding is not named (the
    # random case that scipy 1.17.1's HiGHS named on one route only: 1.5e-14 beside
    # 0.037, above the cable's own 8e-15)
    assert sig([0.06, 0.008], [0.037, 1.46e-14]) == [0]
    assert sig([0.06, 0.008], [0.037, 4e-14]) == [0, 1]
    # ... but a small cable's crossing far beyond its own rounding is named,
    # however small beside the largest (9e-13 is 9e-7 of this cable)
    lo2 = np.array([1.0, 1e-6 + 9e-13])
    got = diagnosis.significant(np.array([0.0, 1e-6]), np.array([1.0, 9e-13]), lo2, up)
    assert got.tolist() == [0, 1]
    # and a cable near zero crossed within the rounding of the largest is not
    assert sig([0.06, 0.0], [0.037, 1e-14]) == [0]


def test_a_feasible_problem_is_never_diagnosed_infeasible() -> None:
    """No relaxation beyond rounding (the LPs' rounding may leave some)."""
    for name in tiso.EXAMPLE_NAMES:
        ex = tiso.load_example(name)
        found = diagnose_pose(ex.robot, ex.poses[0], **ex.options)
        assert found is None or not found.significant, (name, found)


# --------------------------------------------------------------------------- the backends
def test_every_backend_and_the_diagnosis_get_the_time_limit(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    import clarabel
    import daqp
    import scipy.optimize

    limits: dict[str, list[float]] = {"daqp": [], "clarabel": [], "linprog": []}
    real_daqp, real_lp = daqp.solve, scipy.optimize.linprog
    real_solver = clarabel.DefaultSolver

    def spy_daqp(*args: Any, **kw: Any) -> Any:
        limits["daqp"].append(kw["time_limit"])
        return real_daqp(*args, **kw)

    def spy_lp(*args: Any, **kw: Any) -> Any:
        limits["linprog"].append(kw["options"]["time_limit"])
        return real_lp(*args, **kw)

    def spy_clarabel(*args: Any) -> Any:
        limits["clarabel"].append(args[-1].time_limit)
        return real_solver(*args)

    monkeypatch.setattr(daqp, "solve", spy_daqp)
    monkeypatch.setattr(scipy.optimize, "linprog", spy_lp)
    monkeypatch.setattr(clarabel, "DefaultSolver", spy_clarabel)
    ex = tiso.load_example("particle-fourcable")
    opts = {**ex.options, "max_tension": 2.0, "time_limit": 0.25}
    for solver in ("auto", "clarabel"):
        with pytest.raises(tiso.InfeasibleError):
            tiso.solve_inverse_statics(ex.robot, ex.poses[0], solver=solver, **opts)
    # DAQP: the pose, then (both solvers) the pose at the relaxation found
    assert limits == {"daqp": [0.25] * 3, "clarabel": [0.25], "linprog": [0.25] * 4}


def corrupt(kind: str) -> Any:
    """daqp.solve returning a wrong answer of the given kind."""
    import daqp

    real = daqp.solve

    def wrong(H: Any, f: Any, *rest: Any, **kw: Any) -> Any:
        if kind == "raises":
            raise RuntimeError("backend crash")
        x, fval, flag, info = real(H, f, *rest, **kw)
        if kind == "other answer":
            return np.asarray(x) * 1.01, fval, flag, info
        if kind == "iteration limit":
            return x, fval, -4, info
        if kind == "no multipliers":
            return x, fval, flag, {**info, "lam": np.zeros_like(info["lam"])}
        if kind == "flipped multipliers":
            return x, fval, flag, {**info, "lam": -np.asarray(info["lam"])}
        if kind == "short answer":
            return np.asarray(x)[:-1], fval, flag, info
        if kind == "infeasible":
            return x, fval, -1, info
        raise AssertionError(kind)

    return wrong


WRONG = [
    "other answer",
    "iteration limit",
    "no multipliers",
    "flipped multipliers",
    "short answer",
    "infeasible",
    "raises",
]


@pytest.mark.parametrize("kind", WRONG)
@pytest.mark.parametrize(
    ("name", "extra"),
    [
        ("quadruped-bending", {}),
        ("spine2d-hardware", {}),
        ("quadruped-bending", {"max_tension": 6.29}),
        ("spine2d-hardware", {"max_tension": 1.0}),
    ],
    ids=["quadruped", "spine2d", "quadruped-infeasible", "spine2d-infeasible"],
)
def test_a_wrong_backend_answer_never_becomes_the_answer(
    kind: str, name: str, extra: dict[str, Any], monkeypatch: pytest.MonkeyPatch
) -> None:
    """A wrong DAQP answer (or a false claim of infeasibility) fails the
    certificate or the diagnosis: the outcome is the one without it."""
    import daqp

    ex = tiso.load_example(name)
    opts = {**ex.options, **extra}
    want = outcome(tiso.solve_inverse_statics, ex.robot, ex.poses[0], **opts)
    monkeypatch.setattr(daqp, "solve", corrupt(kind))
    got = outcome(tiso.solve_inverse_statics, ex.robot, ex.poses[0], **opts)
    assert same_outcome(got, want, rtol=1e-9), (got[:3], want[:3])
    if got[0] == "optimal":
        sol = tiso.solve_inverse_statics(ex.robot, ex.poses[0], **opts)
        assert max(sol.checks.values()) <= 1e-9
        assert sol.solver in ("daqp", "clarabel")
