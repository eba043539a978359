"""The fast infeasibility diagnosis (DAQP) reports what HiGHS's does.

:func:`tiso._qp._diagnose` solves two LPs; for small problems DAQP solves
them, and its answer is used only if it is certified optimal and settles
the report (else HiGHS solves them). Here the reference is the HiGHS path,
forced by setting ``DAQP_LP_MAX`` below every size, and the two must agree
in kind, cable indices (order included) and amounts, on the examples with
tight limits and on random robots. Wrong LP answers must be refused, and
the diagnosis then falls back to HiGHS. (How much faster it is is measured,
not tested.)
"""

from __future__ import annotations

import functools
import warnings
from collections.abc import Callable
from typing import Any

import daqp
import numpy as np
import pytest

import tiso
from test_properties import DIMS, SEEDS, make_case
from tiso import _qp

Inputs = tuple[Any, float, float]  # (_Scaled, tol, time_limit) of one diagnosis


# --------------------------------------------------------------------------- helpers
def diagnosis_inputs(robot: tiso.Robot, pose: np.ndarray, **opts: Any) -> Inputs | None:
    """What the Python path (solve_problem) passes to _diagnose; None if it
    never does. (solve_inverse_statics diagnoses most small problems in
    compiled code: see test_kernel_diagnose.py.)"""
    seen: list[Inputs] = []
    real = _qp._diagnose

    def spy(S: Any, tol: float, time_limit: float) -> Any:
        seen.append((S, tol, time_limit))
        return real(S, tol, time_limit)

    with pytest.MonkeyPatch.context() as mp, warnings.catch_warnings():
        warnings.simplefilter("ignore")  # e.g. reactions not unique
        mp.setattr(_qp, "_diagnose", spy)
        try:
            tiso.solve_problem(tiso.build_inverse_statics(robot, pose, **opts))
        except tiso.InfeasibleError:
            pass
    return seen[-1] if seen else None


def example_inputs(name: str, extra: dict[str, float]) -> Inputs:
    """diagnosis_inputs of an example's first pose with its options and `extra`."""
    ex = tiso.load_example(name)
    inputs = diagnosis_inputs(ex.robot, ex.poses[0], **{**ex.options, **extra})
    assert inputs is not None
    return inputs


def highs_calls(mp: pytest.MonkeyPatch) -> list[bool]:
    """Record each HiGHS LP (its ``upper`` flag) from now on."""
    calls: list[bool] = []
    real = _qp._relaxation_lp_highs

    def spy(S: Any, upper: bool, c: np.ndarray, time_limit: float) -> Any:
        calls.append(upper)
        return real(S, upper, c, time_limit)

    mp.setattr(_qp, "_relaxation_lp_highs", spy)
    return calls


def by_highs(inputs: Inputs) -> _qp.QPResult | None:
    """The diagnosis with HiGHS for both LPs (LP1 too where the QP without
    upper bounds would show that the lower bounds can be met)."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(_qp, "DAQP_LP_MAX", -1)
        mp.setattr(_qp, "_lower_bounds_met", lambda *args: False)
        return _qp._diagnose(*inputs)


def assert_same(got: _qp.QPResult | None, want: _qp.QPResult | None) -> None:
    if want is None:
        assert got is None
        return
    assert got is not None
    assert got.status == want.status == "infeasible"
    assert got.kind == want.kind
    np.testing.assert_array_equal(got.indices, want.indices)
    np.testing.assert_allclose(got.amounts, want.amounts, rtol=1e-9, atol=0.0)


def fast_and_reference(inputs: Inputs) -> tuple[_qp.QPResult | None, list[bool]]:
    """The diagnosis as it runs, checked against HiGHS's; and its HiGHS calls."""
    with pytest.MonkeyPatch.context() as mp:
        calls = highs_calls(mp)
        got = _qp._diagnose(*inputs)
    assert_same(got, by_highs(inputs))
    return got, calls


def two_cable_particle() -> tiso.Robot:
    """A point mass hanging from two anchors: one force density per cable."""
    top = tiso.Body("frame", {"a": (-1.0, 1.0), "b": (1.0, 1.0)}, anchored=True)
    return tiso.Robot(
        [top, tiso.Body.point("p", (0.0, 0.0), mass=1.0)],
        [tiso.Cable("left", "frame.a", "p.p"), tiso.Cable("right", "frame.b", "p.p")],
    )


# --------------------------------------------------------------------------- examples
EXAMPLES = [
    ("quadruped-bending", {"max_tension": 6.29}),
    ("spine2d-hardware", {"max_tension": 1.0}),
    ("particle-fourcable", {"max_tension": 2.0}),
]


@pytest.mark.parametrize(("name", "extra"), EXAMPLES, ids=[e[0] for e in EXAMPLES])
def test_examples_with_tight_limits_need_no_highs(
    name: str, extra: dict[str, float]
) -> None:
    inputs = example_inputs(name, extra)
    got, calls = fast_and_reference(inputs)
    assert got is not None and got.kind == "bounds"
    assert calls == []  # DAQP answered every LP


def largest_tension(ex: tiso.Example, pose: int) -> float:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sol = tiso.solve_inverse_statics(ex.robot, ex.poses[pose], **ex.options)
    return float(sol.tensions.max())


@pytest.mark.parametrize("name", tiso.EXAMPLE_NAMES)
def test_examples_agree_with_highs(name: str) -> None:
    """Each example at its first and last pose, with a tension limit at a
    fraction of the largest tension, or a minimum force density too high."""
    ex = tiso.load_example(name)
    compared = 0
    for k in sorted({0, len(ex.poses) - 1}):
        top = largest_tension(ex, k)
        c = ex.options.get("min_force_density", 1.0)
        for extra in (
            {"max_tension": 0.3 * top},
            {"max_tension": 0.7 * top},
            {"max_tension": 0.95 * top},
            {"min_force_density": 4.0 * c},
            {"min_force_density": 100.0},
        ):
            inputs = diagnosis_inputs(ex.robot, ex.poses[k], **{**ex.options, **extra})
            if inputs is not None:  # else feasible, or a bounds conflict
                fast_and_reference(inputs)
                compared += 1
    assert compared >= 1


def test_a_degenerate_optimum_goes_to_highs() -> None:
    """spine3d-straight at half its largest tension: the constraints with
    nonzero multipliers leave t free to move (zero multipliers on tight
    bounds pin it), so DAQP's answer to LP2 is not used."""
    ex = tiso.load_example("spine3d-straight")
    limit = 0.5 * largest_tension(ex, 0)
    inputs = diagnosis_inputs(
        ex.robot, ex.poses[0], **{**ex.options, "max_tension": limit}
    )
    assert inputs is not None
    got, calls = fast_and_reference(inputs)
    assert got is not None and got.kind == "bounds"
    assert calls == [True]  # LP1 by DAQP, LP2 by HiGHS


@pytest.mark.parametrize("c", [[10.0, 0.0], [0.0, 7.0], [6.0, 6.0]])
def test_unreachable_minimum_force_density_agrees_with_highs(c: list[float]) -> None:
    inputs = diagnosis_inputs(
        two_cable_particle(), np.zeros((2, 3)), objective="2-norm", min_force_density=c
    )
    assert inputs is not None
    got, calls = fast_and_reference(inputs)
    assert got is not None and got.kind == "min_force_density"
    assert calls == []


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


@functools.cache
def random_inputs(seed: int, dim: int, pinned: bool) -> tuple[Inputs, ...]:
    """The diagnoses of some infeasible variants of one random case."""
    out = []
    for robot, pose, opts in random_variants(seed, dim, pinned, 7):
        inputs = diagnosis_inputs(robot, pose, **opts)
        if inputs is not None:
            out.append(inputs)
    return tuple(out)


RANDOM = [(s, d, p) for d in DIMS for p in (False, True) for s in SEEDS]


@pytest.mark.parametrize(
    ("seed", "dim", "pinned"),
    RANDOM,
    ids=[f"{d}d-{'pinned' if p else 'anchored'}-{s}" for s, d, p in RANDOM],
)
def test_random_robots_agree_with_highs(seed: int, dim: int, pinned: bool) -> None:
    for inputs in random_inputs(seed, dim, pinned):
        fast_and_reference(inputs)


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


def test_random_particles_agree_with_highs() -> None:
    compared = 0
    for seed in range(40):
        robot, pose, opts = random_particle(seed)
        inputs = diagnosis_inputs(robot, pose, **opts)
        if inputs is not None:  # else feasible, or a bounds conflict
            fast_and_reference(inputs)
            compared += 1
    assert compared >= 20


def test_the_random_cases_are_mostly_answered_by_daqp() -> None:
    """The comparisons above compare something: the random robots give many
    infeasible cases, of both kinds, and DAQP answers most of their LPs."""
    kinds: dict[str, int] = {}
    lps = fallbacks = 0
    inputs = [i for case in RANDOM for i in random_inputs(*case)]
    for seed in range(40):
        robot, pose, opts = random_particle(seed)
        found = diagnosis_inputs(robot, pose, **opts)
        if found is not None:
            inputs.append(found)
    for one in inputs:
        with pytest.MonkeyPatch.context() as mp:
            calls = highs_calls(mp)
            got = _qp._diagnose(*one)
        assert got is not None
        kinds[got.kind] = kinds.get(got.kind, 0) + 1
        lps += 1 if got.kind == "min_force_density" else 2
        fallbacks += len(calls)
    assert kinds.get("bounds", 0) >= 50 and kinds.get("min_force_density", 0) >= 10
    assert fallbacks <= 0.05 * lps


# --------------------------------------------------------------------------- the certificate
BIG = 1e30
NONE = np.zeros((0, 1))  # no rows


@pytest.mark.parametrize(
    ("f", "w", "lam", "certified"),
    [
        ([1.0], [1.0], [-1.0], True),  # min w s.t. w >= 1: w = 1, lam = -1
        ([1.0], [0.9], [-1.0], False),  # primal infeasible
        ([1.0], [2.0], [-1.0], False),  # feasible, not complementary (not optimal)
        ([1.0], [1.0], [-0.5], False),  # not stationary
        ([1.0], [1.0], [0.0], False),  # not stationary
        ([-1.0], [1.0], [1.0], False),  # min -w: unbounded; lam pushes on no bound
        ([1.0], [1.0 + 1e-9], [-1.0], False),  # off its bound by more than rounding
        ([1.0], [1.0 + 1e-13], [-1.0], True),  # off its bound by rounding only
    ],
)
def test_certificate_of_a_one_variable_lp(
    f: list[float], w: list[float], lam: list[float], certified: bool
) -> None:
    lo, up = np.array([1.0]), np.array([BIG])
    bound = _qp._lp_certificate(NONE, lo, up, np.array(f), np.array(w), np.array(lam))
    if certified:
        assert bound == pytest.approx(1.0)
    else:
        assert bound is None


def test_certificate_of_a_row() -> None:
    """min t1 + 2 t2 s.t. t >= 0, t1 + t2 = 1: t = (1, 0), the row's lam = -1,
    t2's bound lam = -1; the dual bound is the optimum 1."""
    C = np.array([[1.0, 1.0]])
    lo = np.array([0.0, 0.0, 1.0])
    up = np.array([BIG, BIG, 1.0])
    f = np.array([1.0, 2.0])
    good = np.array([0.0, -1.0, -1.0])
    check = _qp._lp_certificate
    assert check(C, lo, up, f, np.array([1.0, 0.0]), good) == pytest.approx(1.0)
    # the other vertex, with the multipliers of the optimum: not complementary
    assert check(C, lo, up, f, np.array([0.0, 1.0]), good) is None
    # the other vertex with its own (wrong-signed) multipliers: dual infeasible
    assert check(C, lo, up, f, np.array([0.0, 1.0]), np.array([1.0, 0.0, -2.0])) is None
    # not a finite answer
    assert check(C, lo, up, f, np.array([np.nan, 0.0]), good) is None


def quadruped_lp2() -> tuple[Inputs, np.ndarray, tuple[Any, ...], dict[str, Any]]:
    """The quadruped's diagnosis, its cost c, and the DAQP call of its LP2."""
    ex = tiso.load_example("quadruped-bending")
    inputs = diagnosis_inputs(
        ex.robot, ex.poses[0], **{**ex.options, "max_tension": 6.29}
    )
    assert inputs is not None
    S = inputs[0]
    c = S.relax / S.relax.max()
    seen: list[tuple[tuple[Any, ...], dict[str, Any]]] = []
    real = daqp.solve

    def spy(*args: Any, **kw: Any) -> Any:
        seen.append((args, kw))
        return real(*args, **kw)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(daqp, "solve", spy)
        assert _qp._relaxation_lp_daqp(S, True, c, inputs[1], inputs[2]) is not None
    return inputs, c, *seen[-1]


def test_certificate_of_daqps_answer_and_of_wrong_ones() -> None:
    _, _, args, kw = quadruped_lp2()
    _, f, C, up, lo, _ = args
    w, fval, flag, info = daqp.solve(*args, **kw)
    assert flag == 1
    w, lam = np.asarray(w), np.asarray(info["lam"])
    w, _ = _qp._lp_face(C, lo, up, w, lam)
    bound = _qp._lp_certificate(C, lo, up, f, w, lam)
    assert bound is not None and bound > 0
    assert bound == pytest.approx(f @ w, rel=1e-10)  # the dual bound is the optimum
    n = w.size // 2
    more = w.copy()
    more[n:] += 0.1  # feasible (every t up), but not optimal
    assert _qp._lp_certificate(C, lo, up, f, more, lam) is None
    less = w.copy()
    less[n:] = 0.0  # optimal for t, but infeasible
    assert _qp._lp_certificate(C, lo, up, f, less, lam) is None
    assert _qp._lp_certificate(C, lo, up, f, w, 2.0 * lam) is None
    assert _qp._lp_certificate(C, lo, up, f, w, -lam) is None
    # the optimum of another LP (other costs), with its multipliers
    other = daqp.solve(args[0], f * np.linspace(0.5, 1.5, f.size), *args[2:], **kw)
    assert other[2] == 1
    assert (
        _qp._lp_certificate(
            C, lo, up, f, np.asarray(other[0]), np.asarray(other[3]["lam"])
        )
        is None
    )


def corrupt(kind: str) -> Callable[..., Any]:
    """daqp.solve returning a wrong answer of the given kind."""
    real = daqp.solve

    def wrong(H: Any, f: Any, *rest: Any, **kw: Any) -> Any:
        if kind == "raises":
            raise RuntimeError("backend crash")
        if kind == "other costs":
            return real(H, f * np.linspace(0.5, 1.5, f.size), *rest, **kw)
        x, fval, flag, info = real(H, f, *rest, **kw)
        if kind == "iteration limit":
            return x, fval, -4, info
        if kind == "no multipliers":
            return x, fval, flag, {**info, "lam": np.zeros_like(info["lam"])}
        if kind == "flipped multipliers":
            return x, fval, flag, {**info, "lam": -np.asarray(info["lam"])}
        if kind == "short answer":
            return np.asarray(x)[:-1], fval, flag, info
        raise AssertionError(kind)

    return wrong


@pytest.mark.parametrize(
    "kind",
    [
        "other costs",
        "iteration limit",
        "no multipliers",
        "flipped multipliers",
        "short answer",
        "raises",
    ],
)
@pytest.mark.parametrize(("name", "extra"), EXAMPLES, ids=[e[0] for e in EXAMPLES])
def test_a_wrong_daqp_answer_falls_back_to_highs(
    kind: str, name: str, extra: dict[str, float]
) -> None:
    inputs = example_inputs(name, extra)
    want = by_highs(inputs)
    met: list[bool] = []
    real = _qp._lower_bounds_met
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(daqp, "solve", corrupt(kind))
        mp.setattr(_qp, "_lower_bounds_met", lambda *a: met.append(real(*a)) or met[-1])
        calls = highs_calls(mp)
        got = _qp._diagnose(*inputs)
    # HiGHS solved both LPs, or LP2 alone where the QP of the lower bounds
    # (no costs to change; multipliers recovered by the certificate) proved
    # LP1's optimum zero
    assert calls == ([True] if met == [True] else [False, True])
    if kind in ("iteration limit", "short answer", "raises"):
        assert met == [False]  # such an answer never passes
    assert_same(got, want)


@pytest.mark.parametrize(("name", "extra"), EXAMPLES, ids=[e[0] for e in EXAMPLES])
def test_lp1_is_skipped_where_the_lower_bounds_can_be_met(
    name: str, extra: dict[str, float]
) -> None:
    # these cases break an upper bound: the QP without upper bounds proves
    # LP1's optimum zero, and the report is the one LP1 would have led to
    inputs = example_inputs(name, extra)
    S, tol, limit = inputs
    assert _qp._lower_bounds_met(S, tol, limit)
    lp1: list[bool] = []
    real = _qp._relaxation_lp
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(
            _qp,
            "_relaxation_lp",
            lambda S, upper, *rest: lp1.append(upper) or real(S, upper, *rest),
        )
        got = _qp._diagnose(*inputs)
    assert lp1 == [True]
    assert got is not None and got.kind == "bounds"
    assert_same(got, by_highs(inputs))


def test_lower_bounds_that_cannot_be_met_are_not_skipped() -> None:
    # a minimum force density the two cables cannot both have, with upper
    # bounds (else LP1 is not even tried): LP1 names the cable
    inputs = diagnosis_inputs(
        two_cable_particle(),
        np.zeros((2, 3)),
        objective="2-norm",
        min_force_density=[10.0, 0.0],
        max_tension=1e6,
    )
    assert inputs is not None
    assert not _qp._lower_bounds_met(*inputs)
    got = _qp._diagnose(*inputs)
    assert got is not None and got.kind == "min_force_density"


def test_a_positive_relaxation_needs_a_positive_dual_bound() -> None:
    inputs, c, _, _ = quadruped_lp2()
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(_qp, "_lp_certificate", lambda *args: 0.0)
        assert _qp._relaxation_lp_daqp(inputs[0], True, c, *inputs[1:]) is None


# --------------------------------------------------------------------------- settled or not
def test_settled_needs_unique_relaxations() -> None:
    z = np.array([1.0, 2.0, 0.5, 0.0])  # x = (1, 2), t = (0.5, 0)
    idx = _qp._significant(z, 2, 1e-9)
    unique = np.zeros((0, 4))
    assert _qp._lp_settled(z, idx, unique, 1e-9)
    # x may move, t not: still settled
    assert _qp._lp_settled(z, idx, np.array([[0.0, 1.0, 0.0, 0.0]]), 1e-9)
    # t may move: another optimum may report otherwise
    moves = np.array([[0.0, 0.6, 0.8, 0.0]])
    assert not _qp._lp_settled(z, idx, moves, 1e-9)


def test_settled_refuses_a_relaxation_at_its_threshold() -> None:
    tol = 1e-9
    x = np.array([1.0, 1.0])
    clear = np.concatenate([x, [0.5, 1e-3]])
    assert _qp._lp_settled(
        clear, _qp._significant(clear, 2, tol), np.zeros((0, 4)), tol
    )
    # t_2 within rounding of 1e3 tol |x_2|: in or out depends on the last digits
    edge = np.concatenate([x, [0.5, 1e3 * tol * (1 + 1e-9)]])
    assert not _qp._lp_settled(
        edge, _qp._significant(edge, 2, tol), np.zeros((0, 4)), tol
    )
    # a small x_2 under the floor (1e-6 max |x|): fine while x is unique ...
    small = np.array([1e-8, 1.0, 1e-9, 0.5])
    idx = _qp._significant(small, 2, tol)
    assert _qp._lp_settled(small, idx, np.zeros((0, 4)), tol)
    # ... but another optimum may have another largest |x|, so another floor
    assert not _qp._lp_settled(small, idx, np.array([[0.0, 1.0, 0.0, 0.0]]), tol)


def test_settled_refuses_a_near_tie_at_a_rounding_boundary() -> None:
    """Relaxations over their largest are compared to 9 digits, ties in cable
    order: a tie next to a rounding boundary may be made or broken by the
    solvers' last digits."""
    tol = 1e-9
    unique = np.zeros((0, 6))

    def settled(t: list[float]) -> bool:
        z = np.concatenate([np.ones(3), t])
        return _qp._lp_settled(z, _qp._significant(z, 3, tol), unique, tol)

    assert settled([1.0, 0.5, 0.5])  # an exact tie, far from a boundary
    assert settled([1.0, 0.3000000005, 0.7])  # at a boundary, but no tie
    assert not settled([1.0, 0.3000000005, 0.3000000005])
    assert not settled([1.0, 0.3000000005 + 2e-12, 0.3000000005 - 2e-12])


# --------------------------------------------------------------------------- plumbing
def test_large_problems_go_to_highs() -> None:
    ex = tiso.load_example("spine2d-hardware")
    inputs = diagnosis_inputs(
        ex.robot, ex.poses[0], **{**ex.options, "max_tension": 1.0}
    )
    assert inputs is not None and inputs[0].n == 4
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(_qp, "DAQP_LP_MAX", 3)
        mp.setattr(daqp, "solve", corrupt("raises"))
        calls = highs_calls(mp)
        got = _qp._diagnose(*inputs)
    assert calls == [False, True]
    assert_same(got, by_highs(inputs))


def test_daqp_gets_the_time_limit() -> None:
    ex = tiso.load_example("particle-fourcable")
    inputs = diagnosis_inputs(
        ex.robot, ex.poses[0], **{**ex.options, "max_tension": 2.0}
    )
    assert inputs is not None
    S, tol, _ = inputs
    limits = []
    real = daqp.solve

    def spy(*args: Any, **kw: Any) -> Any:
        limits.append(kw["time_limit"])
        return real(*args, **kw)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(daqp, "solve", spy)
        assert _qp._diagnose(S, tol, 0.25) is not None
    assert limits == [0.25, 0.25]
