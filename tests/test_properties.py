"""Property tests of the inverse statics solve over random feasible robots.

Every case is drawn from a seeded ``numpy`` generator by :func:`random_robot`:
an anchored frame (or, for the rank-deficient variant, a free frame standing
on pinned feet) caging one to three free bodies of three to five nodes, each
body tied to the frame by two cables per cage corner (2D: 8, 3D: 16) and to
its neighbour by one to three cables. The cage gives force closure, so every
pose can be held with strictly positive force densities. On top of that
:func:`random_bounds` draws minimum force densities, minimum rest lengths and
tension limits that are active for some cables yet leave the problem
feasible; a draw that turns out infeasible is resampled, and
:func:`test_most_draws_are_feasible` checks that this is rare.

Properties:

1. equilibrium, also against the paper's own A_b (``statics_matrices``);
2. every bound holds;
3. optimality, confirmed by ``quadprog`` and by the KKT conditions with the
   solution's own multipliers;
4. invariance of the tensions under a rigid motion of the whole robot with
   gravity rotated along;
5. a planar robot embedded in 3D (also in a tilted plane) gives the 2D answer;
6. flipping cable ends changes nothing, reordering cables permutes the result;
7. a warm-started trajectory equals the per-pose solves;
8. DAQP and Clarabel agree (energy and 2-norm objectives);

and the rank-deficient cases (pinned feet and no anchored body; a planar
robot in 3D), a full (non-diagonal) weight matrix R, per-cable bounds given on
the cables, a robot 10 km from the origin, and a Hypothesis-driven variant.
The last two tests pin down defects found (and fixed) on the way.
"""

from __future__ import annotations

import dataclasses
import functools
import itertools
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest
import scipy.linalg
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

import tiso
from helpers import soft_and_stiff_particle

quadprog = pytest.importorskip("quadprog")

SEEDS = list(range(16))
DIMS = (2, 3)
RTOL = 1e-9  # equilibrium residuals
QTOL = 1e-8  # agreement of force densities between two routes to the same answer


# --------------------------------------------------------------------------- helpers
def rel_diff(a: np.ndarray, b: np.ndarray) -> float:
    """max |a - b| relative to the size of the entries."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.abs(a - b).max() / max(np.abs(a).max(), np.abs(b).max(), 1e-300))


def rel_residual(A: np.ndarray, q: np.ndarray, p: np.ndarray) -> float:
    """max |A q - p| relative to the size of the terms."""
    scale = max(
        float(np.abs(p).max(initial=0.0)),
        float((np.abs(A) @ np.abs(q)).max(initial=0.0)),
        1e-300,
    )
    return float(np.abs(A @ q - p).max(initial=0.0)) / scale


def random_rotation(rng: np.random.Generator, d: int) -> np.ndarray:
    if d == 2:
        a = rng.uniform(-np.pi, np.pi)
        c, s = np.cos(a), np.sin(a)
        return np.array([[c, -s], [s, c]])
    return Rotation.random(random_state=rng).as_matrix()


def homogeneous(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    d = len(t)
    T = np.eye(d + 1)
    T[:d, :d] = R
    T[:d, d] = t
    return T


def default_gravity(d: int) -> np.ndarray:
    g = np.zeros(d)
    g[-1] = -1.0
    return g


# --------------------------------------------------------------------------- generator
def random_robot(
    rng: np.random.Generator, dimension: int, *, pinned: bool = False
) -> tuple[tiso.Robot, np.ndarray]:
    """A random compound robot and a pose of it (homogeneous transforms per body).

    A frame caging 1-3 free bodies of 3-5 nodes each. Around every free body
    the frame has a jittered square (2D) or cube (3D) of corner nodes, a bit
    more above than below, plus up to two random extra nodes; each of them
    is tied by cables to two distinct nodes of the body. Neighbouring free
    bodies share 1-3 cables. Masses, stiffnesses, node placement, cable
    direction (start/end) and body order are random; half the robots carry
    extra nodal loads.

    With ``pinned=True`` the frame is not anchored but has a mass and stands
    on its 2 (2D) or 3 (3D) lowest nodes, pinned and frictionless: a robot
    with no anchored body, whose A_b has dependent rows. Its loads then act
    along gravity only (frictionless feet cannot take a sideways load).
    """
    d = dimension
    nb = int(rng.integers(1, 4))
    if d == 2:
        corners = np.array([[1, 1], [-1, 1], [1, -1], [-1, -1]], float)
    else:
        corners = np.array(
            [[i, j, k] for i in (1, -1) for j in (1, -1) for k in (1, -1)], float
        )
    free: list[tiso.Body] = []
    poses: list[np.ndarray] = []
    frame_nodes: dict[str, np.ndarray] = {}
    pairs: list[tuple[str, str]] = []
    for k in range(nb):
        eta = int(rng.integers(3, 6))
        local = {f"n{j}": rng.uniform(-0.15, 0.15, d) for j in range(eta)}
        mass = float(rng.uniform(0.5, 3.0))
        if rng.random() < 0.5:
            body = tiso.Body(f"b{k}", local, bars=[("n0", "n1")], mass=mass)
        else:
            w = rng.uniform(0.1, 1.0, eta)
            body = tiso.Body(
                f"b{k}",
                local,
                masses={f"n{j}": float(mass * w[j] / w.sum()) for j in range(eta)},
            )
        free.append(body)
        center = np.zeros(d)
        center[0] = 0.8 * k
        center += rng.uniform(-0.05, 0.05, d)
        poses.append(homogeneous(random_rotation(rng, d), center))
        dirs = corners + rng.uniform(-0.3, 0.3, corners.shape)
        dirs[:, -1] += 0.2  # frame a little more above than below: gravity is held
        dirs = np.vstack([dirs, rng.normal(size=(int(rng.integers(0, 3)), d))])
        for i, u in enumerate(dirs):
            name = f"f{k}_{i}"
            frame_nodes[name] = center + rng.uniform(0.4, 0.7) * u / np.linalg.norm(u)
            for j in rng.choice(eta, size=2, replace=False):
                pairs.append((f"frame.{name}", f"b{k}.n{int(j)}"))
    for k in range(nb - 1):
        for _ in range(int(rng.integers(1, 4))):
            pairs.append(
                (
                    f"b{k}.n{int(rng.integers(len(free[k].node_names)))}",
                    f"b{k + 1}.n{int(rng.integers(len(free[k + 1].node_names)))}",
                )
            )
    seen: set[frozenset[str]] = set()
    cables = []
    for a, b in pairs:
        if frozenset((a, b)) in seen:
            continue
        seen.add(frozenset((a, b)))
        if rng.random() < 0.5:
            a, b = b, a
        cables.append(
            tiso.Cable(
                f"c{len(cables)}", a, b, stiffness=float(rng.uniform(200.0, 3000.0))
            )
        )
    kw: dict[str, Any] = {}
    if pinned:
        names = list(frame_nodes)
        low = np.argsort([frame_nodes[n][-1] for n in names])[: 2 if d == 2 else 3]
        kw["pinned"] = [f"frame.{names[i]}" for i in low]
        kw["frictionless"] = True
        frame = tiso.Body("frame", frame_nodes, mass=float(rng.uniform(1.0, 5.0)))
    else:
        frame = tiso.Body("frame", frame_nodes, anchored=True)
    if rng.random() < 0.5:
        loads = {}
        for k in range(nb):
            if rng.random() < 0.7:
                f = rng.normal(scale=3.0, size=d)
                if pinned:
                    f = f[-1] * np.eye(d)[-1]
                loads[f"b{k}.n0"] = f
        kw["loads"] = loads
    order = rng.permutation(nb + 1)
    bodies = [frame, *free]
    transforms = [np.eye(d + 1), *poses]
    robot = tiso.Robot([bodies[i] for i in order], cables, name="random", **kw)
    return robot, np.array([transforms[i] for i in order])


def random_bounds(
    rng: np.random.Generator, robot: tiso.Robot, pose: np.ndarray
) -> dict[str, np.ndarray] | None:
    """Per-cable c, u_min and max_tension, active for some cables; None if infeasible.

    c is drawn around the mean force density of the unbounded optimum, so
    it binds the slack cables; then about a quarter of the cables get a
    tension limit and another quarter a minimum rest length that allow 90% to
    130% of their tension at the optimum with c alone (never below c, nor
    below a tenth of the mean tension). The rest get u_min = 0 (rest length
    not negative) and no tension limit.
    """
    s = robot.num_cables
    q0 = tiso.solve_inverse_statics(robot, pose).force_densities
    c = rng.uniform(0.2, 1.0) * float(np.mean(q0)) * rng.uniform(0.5, 1.5, s)
    c[rng.random(s) < 0.2] = 0.0
    try:
        sol = tiso.solve_inverse_statics(robot, pose, min_force_density=c)
    except tiso.InfeasibleError:
        return None
    F, ell, kappa = sol.tensions, sol.cable_lengths, robot.stiffness
    allowed = np.maximum.reduce(
        [
            F * rng.uniform(0.9, 1.3, s),
            1.05 * c * ell,
            np.full(s, 0.1 * float(np.mean(F))),
        ]
    )
    # 0: tension limit, 1: rest length limit, 2 and 3: neither
    which = rng.integers(0, 4, s)
    f_max = np.where(which == 0, allowed, np.inf)
    u_min = np.where(which == 1, np.maximum(ell - allowed / kappa, 0.0), 0.0)
    opts = {"min_force_density": c, "min_rest_length": u_min, "max_tension": f_max}
    try:
        tiso.solve_inverse_statics(robot, pose, **opts)
    except tiso.InfeasibleError:
        return None
    return opts


@dataclass(frozen=True)
class Case:
    robot: tiso.Robot
    pose: np.ndarray
    opts: dict[str, np.ndarray]
    seed: int
    dimension: int
    pinned: bool
    rejected: int  # infeasible draws before this one

    def solve(self, **kw: Any) -> tiso.StaticsSolution:
        return tiso.solve_inverse_statics(self.robot, self.pose, **{**self.opts, **kw})


@functools.cache
def make_case(seed: int, dimension: int, pinned: bool = False) -> Case:
    """The first feasible (robot, pose, bounds) drawn from this seed."""
    rng = np.random.default_rng([seed, dimension, int(pinned)])
    for attempt in range(6):
        robot, pose = random_robot(rng, dimension, pinned=pinned)
        try:
            opts = random_bounds(rng, robot, pose)
        except tiso.InfeasibleError:  # infeasible even without bounds
            opts = None
        if opts is not None:
            return Case(robot, pose, opts, seed, dimension, pinned, attempt)
    raise AssertionError(
        f"no feasible draw in 6 tries (seed {seed}, {dimension}D, pinned={pinned})"
    )


@functools.cache
def base_solution(
    seed: int, dimension: int, pinned: bool = False
) -> tiso.StaticsSolution:
    return make_case(seed, dimension, pinned).solve()


CASES = [(s, d, p) for d in DIMS for p in (False, True) for s in SEEDS]
CASE_IDS = [f"{d}d-{'pinned' if p else 'anchored'}-{s}" for (s, d, p) in CASES]
case_params = pytest.mark.parametrize(("seed", "dim", "pinned"), CASES, ids=CASE_IDS)
PLANAR = [(s, p) for p in (False, True) for s in SEEDS]
planar_params = pytest.mark.parametrize(
    ("seed", "pinned"),
    PLANAR,
    ids=[f"{'pinned' if p else 'anchored'}-{s}" for (s, p) in PLANAR],
)


# --------------------------------------------------------------------------- the generator itself
def test_most_draws_are_feasible() -> None:
    cases = [make_case(*c) for c in CASES]
    rejected = sum(c.rejected for c in cases)
    assert rejected <= 0.2 * (len(cases) + rejected), (
        f"{rejected} infeasible draws for {len(cases)} cases"
    )


def test_bounds_are_exercised() -> None:
    """Across the cases, every kind of bound is active somewhere (else 2/3 test little)."""
    kinds: set[str] = set()
    for c in CASES:
        kinds.update(base_solution(*c).active_bounds)
    assert {"min_force_density", "min_rest_length", "max_tension"} <= kinds


# --------------------------------------------------------------------------- 1. equilibrium
@case_params
def test_equilibrium(seed: int, dim: int, pinned: bool) -> None:
    case = make_case(seed, dim, pinned)
    sol = base_solution(seed, dim, pinned)
    q = sol.force_densities
    assert sol.success
    assert sol.relative_residual <= RTOL
    assert rel_residual(sol.problem.A_b, q, sol.problem.p_b) <= RTOL
    # the paper's A_b, by its own matrix products, moments about the world origin
    M = tiso.statics_matrices(case.robot, case.pose)
    assert M.A_b.shape == sol.problem.A_b.shape
    assert rel_residual(M.A_b, q, M.p_b) <= RTOL
    # the paper's tensions are F = l q and the lengths agree
    np.testing.assert_allclose(M.lengths, sol.cable_lengths, rtol=1e-12)
    np.testing.assert_allclose(sol.tensions, sol.cable_lengths * q, rtol=1e-12)
    # moment_reference="origin" builds exactly the paper's A_b and gives the same q
    sol_o = case.solve(moment_reference="origin")
    np.testing.assert_allclose(
        sol_o.problem.A_b, M.A_b, rtol=1e-12, atol=1e-12 * np.abs(M.A_b).max()
    )
    np.testing.assert_allclose(
        sol_o.problem.p_b, M.p_b, rtol=1e-12, atol=1e-12 * np.abs(M.p_b).max()
    )
    assert rel_diff(sol_o.force_densities, q) <= QTOL


# --------------------------------------------------------------------------- 2. bounds
def check_bounds(sol: tiso.StaticsSolution, opts: dict[str, np.ndarray]) -> None:
    q, F, u, ell = (
        sol.force_densities,
        sol.tensions,
        sol.rest_lengths,
        sol.cable_lengths,
    )
    tiny = 1e-9
    assert np.all(q >= opts["min_force_density"] - tiny * np.abs(q).max())
    assert np.all(u >= opts["min_rest_length"] - tiny * ell.max())
    assert np.all(F <= opts["max_tension"] + tiny * np.abs(F).max())
    assert np.all(q > 0) or np.all(q >= -tiny * np.abs(q).max())
    # the labels of active bounds tell the truth
    for i, kind in enumerate(sol.active_bounds):
        if kind == "min_force_density":
            assert q[i] == pytest.approx(
                opts["min_force_density"][i], rel=1e-6, abs=1e-6 * np.abs(q).max()
            )
        elif kind == "max_tension":
            assert F[i] == pytest.approx(opts["max_tension"][i], rel=1e-6)
        elif kind == "min_rest_length":
            assert u[i] == pytest.approx(
                opts["min_rest_length"][i], rel=1e-6, abs=1e-6 * ell.max()
            )


@case_params
def test_bounds_hold(seed: int, dim: int, pinned: bool) -> None:
    check_bounds(base_solution(seed, dim, pinned), make_case(seed, dim, pinned).opts)


# --------------------------------------------------------------------------- 3. optimality
def independent_rows(A: np.ndarray, tol: float = 1e-10) -> np.ndarray:
    """Indices of a maximal set of linearly independent rows (QR with pivoting)."""
    _, R, piv = scipy.linalg.qr(A.T, mode="economic", pivoting=True)
    diag = np.abs(np.diag(R))
    rank = (
        int(np.count_nonzero(diag > tol * diag[0])) if diag.size and diag[0] > 0 else 0
    )
    return np.sort(piv[:rank])


def quadprog_solve(problem: tiso.StaticsProblem) -> np.ndarray:
    """The same QP solved by quadprog (Goldfarb-Idnani dual active set)."""
    W = problem.weights
    Rm = np.diag(W) if W.ndim == 1 else W
    dsc = 1.0 / np.sqrt(np.diag(Rm))  # q = dsc * y
    G = dsc[:, None] * Rm * dsc[None, :]
    A = problem.A_b * dsc[None, :]
    rn = np.abs(A).max(axis=1)
    nonzero = rn > 1e-12 * rn.max()
    A, b = A[nonzero] / rn[nonzero, None], problem.p_b[nonzero] / rn[nonzero]
    keep = independent_rows(A)
    A, b = A[keep], b[keep]
    s = problem.num_cables
    up = np.flatnonzero(np.isfinite(problem.upper))
    C = np.hstack([A.T, np.eye(s), -np.eye(s)[:, up]])
    rhs = np.concatenate([b, problem.lower / dsc, -problem.upper[up] / dsc[up]])
    y = quadprog.solve_qp(
        np.ascontiguousarray(G), np.zeros(s), np.ascontiguousarray(C), rhs, A.shape[0]
    )[0]
    return dsc * y


def check_optimal(sol: tiso.StaticsSolution) -> None:
    P = sol.problem
    q = sol.force_densities
    Rm = np.diag(P.weights) if P.weights.ndim == 1 else P.weights
    # a second, independent solver
    q_qp = quadprog_solve(P)
    assert rel_residual(P.A_b, q_qp, P.p_b) <= 1e-8  # the dropped rows were consistent
    assert rel_diff(q, q_qp) <= 1e-7
    obj_qp = 0.5 * q_qp @ Rm @ q_qp
    assert sol.objective_value == pytest.approx(obj_qp, rel=1e-9)
    # KKT with the solution's own multipliers: R q + A_b^T lam + nu = 0
    lam, nu = sol.eq_multipliers, sol.bound_multipliers
    assert lam.shape == (P.A_b.shape[0],) and nu.shape == q.shape
    Rq, ATl = Rm @ q, P.A_b.T @ lam
    scale = max(np.abs(Rq).max(), (np.abs(P.A_b.T) @ np.abs(lam)).max())
    assert np.abs(Rq + ATl + nu).max() <= 1e-7 * scale
    qs = np.abs(q).max()
    at_lo = q - P.lower <= 1e-7 * qs
    at_up = P.upper - q <= 1e-7 * qs
    big = 1e-6 * scale
    assert np.all(at_lo[nu < -big]), "nu < 0 off the lower bounds"
    assert np.all(at_up[nu > big]), "nu > 0 off the upper bounds"


@case_params
def test_optimal_against_quadprog_and_kkt(seed: int, dim: int, pinned: bool) -> None:
    check_optimal(base_solution(seed, dim, pinned))


@pytest.mark.parametrize("seed", SEEDS[:6])
@pytest.mark.parametrize("dim", DIMS)
def test_optimal_with_full_weight_matrix(seed: int, dim: int) -> None:
    """A random symmetric positive definite R (not diagonal), checked the same way."""
    case = make_case(seed, dim)
    rng = np.random.default_rng([seed, dim, 99])
    s = case.robot.num_cables
    B = rng.normal(size=(s, s))
    R = B @ B.T / s + np.diag(rng.uniform(0.5, 2.0, s))
    R = 0.5 * (R + R.T)
    try:
        sol = case.solve(objective=R)
    except tiso.InfeasibleError:  # cannot be: the feasible set does not depend on R
        pytest.fail("a change of objective made the problem infeasible")
    assert sol.problem.weights.shape == (s, s)
    check_optimal(sol)
    check_bounds(sol, case.opts)


# --------------------------------------------------------------------------- 4. rigid motion
def moved(
    robot: tiso.Robot, pose: np.ndarray, M: np.ndarray
) -> tuple[tiso.Robot, np.ndarray]:
    """The robot and pose after the rigid motion M ((d+1)x(d+1)), gravity and loads along."""
    d = robot.dimension
    R = M[:d, :d]
    g = (
        default_gravity(d)
        if robot.gravity_direction is None
        else np.asarray(robot.gravity_direction)
    )
    loads = (
        None
        if robot.loads is None
        else {k: R @ np.asarray(v) for k, v in robot.loads.items()}
    )
    new = dataclasses.replace(robot, gravity_direction=R @ g, loads=loads)
    return new, np.array([M @ T for T in pose])


@case_params
def test_rigid_motion_leaves_tensions(seed: int, dim: int, pinned: bool) -> None:
    case = make_case(seed, dim, pinned)
    sol = base_solution(seed, dim, pinned)
    rng = np.random.default_rng([seed, dim, int(pinned), 4])
    M = homogeneous(random_rotation(rng, dim), rng.uniform(-2.0, 2.0, dim))
    robot2, pose2 = moved(case.robot, case.pose, M)
    np.testing.assert_allclose(
        robot2.gravity_vector, M[:dim, :dim] @ case.robot.gravity_vector, atol=1e-12
    )
    np.testing.assert_allclose(
        robot2.cable_lengths(pose2), sol.cable_lengths, rtol=1e-12
    )
    sol2 = tiso.solve_inverse_statics(robot2, pose2, **case.opts)
    assert sol2.relative_residual <= RTOL
    assert rel_diff(sol2.tensions, sol.tensions) <= QTOL
    assert sol2.objective_value == pytest.approx(sol.objective_value, rel=1e-9)


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("dim", DIMS)
def test_rigid_motion_far_from_origin_anchored(seed: int, dim: int) -> None:
    """10 km away and turned, an anchored robot (about 1 m across) still solves."""
    case = make_case(seed, dim)
    sol = base_solution(seed, dim)
    rng = np.random.default_rng([seed, dim, 44])
    u = rng.normal(size=dim)
    M = homogeneous(random_rotation(rng, dim), 1e4 * u / np.linalg.norm(u))
    robot2, pose2 = moved(case.robot, case.pose, M)
    sol2 = tiso.solve_inverse_statics(robot2, pose2, **case.opts)
    assert rel_diff(sol2.tensions, sol.tensions) <= QTOL


def far_pinned_robot() -> tuple[tiso.Robot, tiso.Robot, Any]:
    """A cube frame on three frictionless feet caging a box by 16 cables, turned
    by R with gravity turned along, the pinned robot and its anchored twin, and
    its pose moved `offset` m along (0.6, 0.8, 0)."""
    corners = {
        f"k{i}": np.array(c, float)
        for i, c in enumerate(itertools.product((-1, 1), repeat=3))
    }
    feet = {"p0": (0.3, 0.0, -1.0), "p1": (-0.3, 0.3, -1.0), "p2": (-0.3, -0.3, -1.0)}
    box = tiso.Body(
        "box", {f"n{i}": 0.2 * c for i, c in enumerate(corners.values())}, mass=2.0
    )
    cables = [
        tiso.Cable(
            f"c{i}_{j}", f"frame.k{i}", f"box.n{j}", stiffness=500.0 + 100 * i + 37 * j
        )
        for i in range(8)
        for j in (i ^ 1, i ^ 2)
    ]
    R = Rotation.from_rotvec([0.4, -0.3, 0.2]).as_matrix()
    g = R @ [0.0, 0.0, -1.0]
    pinned = tiso.Robot(
        [tiso.Body("frame", {**corners, **feet}, mass=5.0), box],
        cables,
        pinned=["frame.p0", "frame.p1", "frame.p2"],
        frictionless=True,
        gravity_direction=g,
    )
    anchored = tiso.Robot(
        [tiso.Body("frame", {**corners, **feet}, anchored=True), box],
        cables,
        gravity_direction=g,
    )

    def pose(offset: float) -> list[np.ndarray]:
        t = offset * np.array([0.6, 0.8, 0.0])
        return [homogeneous(R, t), homogeneous(R, t + R @ [0.02, -0.01, 0.03])]

    return pinned, anchored, pose


def test_pinned_robot_near_origin() -> None:
    """The robot of the next test is fine near the origin, and equals its anchored twin."""
    pinned, anchored, pose = far_pinned_robot()
    q = tiso.solve_inverse_statics(
        pinned, pose(0.0), min_force_density=1.0
    ).force_densities
    qa = tiso.solve_inverse_statics(
        anchored, pose(0.0), min_force_density=1.0
    ).force_densities
    assert rel_diff(q, qa) <= QTOL
    qa_far = tiso.solve_inverse_statics(
        anchored, pose(1e4), min_force_density=1.0
    ).force_densities
    assert rel_diff(qa_far, qa) <= QTOL


def test_pinned_robot_far_from_origin() -> None:
    pinned, anchored, pose = far_pinned_robot()
    q0 = tiso.solve_inverse_statics(
        pinned, pose(0.0), min_force_density=1.0
    ).force_densities
    q = tiso.solve_inverse_statics(
        pinned, pose(1e4), min_force_density=1.0
    ).force_densities  # SolverError
    assert rel_diff(q, q0) <= QTOL


# --------------------------------------------------------------------------- 5. planar robot in 3D
def embed_3d(robot: tiso.Robot, pose: np.ndarray) -> tuple[tiso.Robot, np.ndarray]:
    """The planar robot with z = 0 added, 3D poses rotating about z only, gravity -y."""
    assert robot.dimension == 2
    bodies = [
        tiso.Body(
            b.name,
            {
                n: (*xy, 0.0)
                for n, xy in zip(b.node_names, b.local_coordinates, strict=True)
            },
            bars=b.bars,
            masses=dict(zip(b.node_names, map(float, b.node_masses), strict=True)),
            anchored=b.anchored,
        )
        for b in robot.bodies
    ]
    loads = (
        None
        if robot.loads is None
        else {k: (*np.asarray(v), 0.0) for k, v in robot.loads.items()}
    )
    robot3 = tiso.Robot(
        bodies,
        robot.cables,
        gravity=robot.gravity,
        gravity_direction=(0.0, -1.0, 0.0),
        loads=loads,
        pinned=robot.pinned,
        frictionless=robot.frictionless,
    )
    poses = []
    for T in pose:
        x, y, gamma = tiso.pose_from_transform(T)
        poses.append([x, y, 0.0, 0.0, 0.0, gamma])  # (x, y, z, phi_x, phi_y, phi_z)
    return robot3, np.array(poses)


@planar_params
def test_planar_robot_in_3d(seed: int, pinned: bool) -> None:
    case = make_case(seed, 2, pinned)
    sol = base_solution(seed, 2, pinned)
    robot3, pose3 = embed_3d(case.robot, case.pose)
    np.testing.assert_array_equal(robot3.node_coordinates(pose3)[:, 2], 0.0)
    np.testing.assert_allclose(
        robot3.node_coordinates(pose3)[:, :2],
        case.robot.node_coordinates(case.pose),
        atol=1e-12,
    )
    sol3 = tiso.solve_inverse_statics(robot3, pose3, **case.opts)
    assert rel_diff(sol3.force_densities, sol.force_densities) <= QTOL
    assert sol3.relative_residual <= RTOL
    # the out-of-plane rows (Fz, Mx, My) are identically zero: A_b is rank deficient
    M3 = tiso.statics_matrices(robot3, pose3)
    b = case.robot.free_bodies.size
    out_of_plane = np.r_[2 * b : 3 * b, 3 * b : 5 * b]
    np.testing.assert_array_equal(M3.A_b[out_of_plane], 0.0)
    np.testing.assert_array_equal(M3.p_b[out_of_plane], 0.0)
    M2 = tiso.statics_matrices(case.robot, case.pose)
    assert np.linalg.matrix_rank(M3.A_b) == np.linalg.matrix_rank(M2.A_b)
    assert rel_residual(M3.A_b, sol3.force_densities, M3.p_b) <= RTOL
    check_optimal(sol3)


@planar_params
def test_planar_robot_in_tilted_plane(seed: int, pinned: bool) -> None:
    """The same, after a random 3D rigid motion: the zero rows become rounding noise."""
    case = make_case(seed, 2, pinned)
    sol = base_solution(seed, 2, pinned)
    robot3, pose3 = embed_3d(case.robot, case.pose)
    rng = np.random.default_rng([seed, int(pinned), 5])
    M = homogeneous(random_rotation(rng, 3), rng.uniform(-2.0, 2.0, 3))
    robot3, pose3 = moved(robot3, tiso.Robot.check_poses(robot3, pose3), M)
    sol3 = tiso.solve_inverse_statics(robot3, pose3, **case.opts)
    assert rel_diff(sol3.force_densities, sol.force_densities) <= QTOL
    assert sol3.relative_residual <= RTOL
    check_optimal(sol3)


# --------------------------------------------------------------------------- 6. cable order and sign
@case_params
def test_cable_flip_and_reorder(seed: int, dim: int, pinned: bool) -> None:
    case = make_case(seed, dim, pinned)
    sol = base_solution(seed, dim, pinned)
    rng = np.random.default_rng([seed, dim, int(pinned), 6])
    s = case.robot.num_cables
    # flip the ends of a random half of the cables (the rows of C change sign)
    flip = rng.random(s) < 0.5
    cables = [
        dataclasses.replace(c, start=c.end, end=c.start) if f else c
        for c, f in zip(case.robot.cables, flip, strict=True)
    ]
    flipped = dataclasses.replace(case.robot, cables=cables)
    sol_f = tiso.solve_inverse_statics(flipped, case.pose, **case.opts)
    assert rel_diff(sol_f.force_densities, sol.force_densities) <= QTOL
    # the paper's C: only the sign of a flipped cable's row could change, and A_b does not
    np.testing.assert_allclose(
        tiso.statics_matrices(flipped, case.pose).A_b,
        tiso.statics_matrices(case.robot, case.pose).A_b,
        rtol=1e-12,
        atol=1e-12,
    )
    # reorder: the result is permuted the same way
    perm = rng.permutation(s)
    reordered = dataclasses.replace(
        case.robot, cables=[case.robot.cables[i] for i in perm]
    )
    opts = {k: v[perm] for k, v in case.opts.items()}
    sol_p = tiso.solve_inverse_statics(reordered, case.pose, **opts)
    assert sol_p.cable_names == tuple(sol.cable_names[i] for i in perm)
    assert rel_diff(sol_p.force_densities, sol.force_densities[perm]) <= QTOL
    assert sol_p.active_bounds == tuple(sol.active_bounds[i] for i in perm)


@case_params
def test_bounds_on_cables_equal_bounds_in_call(
    seed: int, dim: int, pinned: bool
) -> None:
    """Per-cable bounds set on the Cable objects override the call's and give the same q."""
    case = make_case(seed, dim, pinned)
    sol = base_solution(seed, dim, pinned)
    o = case.opts
    cables = [
        dataclasses.replace(
            c,
            min_force_density=float(o["min_force_density"][i]),
            min_rest_length=float(o["min_rest_length"][i]),
            max_tension=float(o["max_tension"][i])
            if np.isfinite(o["max_tension"][i])
            else None,
        )
        for i, c in enumerate(case.robot.cables)
    ]
    robot = dataclasses.replace(case.robot, cables=cables)
    # the call's defaults are overridden wherever a cable has its own value
    sol2 = tiso.solve_inverse_statics(
        robot, case.pose, min_force_density=123.0, min_rest_length=5.0
    )
    assert rel_diff(sol2.force_densities, sol.force_densities) <= 1e-12


# --------------------------------------------------------------------------- 7. trajectories
def perturbed_trajectory(
    case: Case, rng: np.random.Generator, T: int = 6
) -> np.ndarray:
    """A random walk of small rigid motions of every balanced body (anchors stay)."""
    d = case.dimension
    poses = [case.pose]
    for _ in range(T - 1):
        nxt = poses[-1].copy()
        for k, body in enumerate(case.robot.bodies):
            if body.anchored:
                continue
            if d == 2:
                dR = tiso.transform_from_pose([0, 0, rng.normal(scale=0.01)])[:2, :2]
            else:
                dR = Rotation.from_rotvec(rng.normal(scale=0.01, size=3)).as_matrix()
            step = homogeneous(dR, rng.normal(scale=0.002, size=d))
            nxt[k] = nxt[k] @ step
        poses.append(nxt)
    return np.array(poses)


@case_params
def test_trajectory_equals_single_poses(seed: int, dim: int, pinned: bool) -> None:
    case = make_case(seed, dim, pinned)
    rng = np.random.default_rng([seed, dim, int(pinned), 7])
    poses = perturbed_trajectory(case, rng)
    # rest-length limits of stiff cables are too sensitive to length for a
    # walk (1 mm moves a 3000 N/m cable's limit by 3 N): keep c and the
    # tension limits (10% looser), relax u_min to rest lengths >= 0
    opts = {
        **case.opts,
        "min_rest_length": np.zeros(case.robot.num_cables),
        "max_tension": 1.1 * case.opts["max_tension"],
    }
    traj = tiso.solve_trajectory(case.robot, poses, **opts)
    cold = tiso.solve_trajectory(case.robot, poses, warm_start=False, **opts)
    assert traj.status == cold.status
    assert traj.status[0] == "optimal"
    for t, pose in enumerate(poses):
        try:
            single = tiso.solve_inverse_statics(case.robot, pose, **opts)
        except tiso.InfeasibleError:
            assert traj.status[t] == "infeasible"
            continue
        except tiso.SolverError:
            assert traj.status[t] == "solver_error"
            continue
        assert traj.status[t] == "optimal"
        assert rel_diff(traj.force_densities[t], single.force_densities) <= RTOL
        assert rel_diff(cold.force_densities[t], single.force_densities) <= RTOL
        np.testing.assert_allclose(
            traj.tensions[t],
            single.tensions,
            rtol=0,
            atol=RTOL * np.abs(single.tensions).max(),
        )
    assert sum(s == "optimal" for s in traj.status) >= len(poses) // 2, traj.status


# --------------------------------------------------------------------------- 8. the two solvers
@case_params
def test_daqp_and_clarabel_agree(seed: int, dim: int, pinned: bool) -> None:
    case = make_case(seed, dim, pinned)
    a = case.solve(solver="daqp")
    b = case.solve(solver="clarabel")
    assert a.solver == "daqp" and b.solver == "clarabel"
    assert rel_diff(a.force_densities, b.force_densities) <= QTOL
    assert a.objective_value == pytest.approx(b.objective_value, rel=1e-9)
    a2 = case.solve(solver="daqp", objective="2-norm")
    b2 = case.solve(solver="clarabel", objective="2-norm")
    assert rel_diff(a2.force_densities, b2.force_densities) <= QTOL
    check_optimal(a2)


# --------------------------------------------------------------------------- rank deficiency
@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("dim", DIMS)
def test_pinned_robot_has_dependent_rows(seed: int, dim: int) -> None:
    """No anchored body: the whole robot's balance is already used for the
    reactions, so the bodies' rows sum to zero (forces) and A_b loses rank."""
    case = make_case(seed, dim, pinned=True)
    sol = base_solution(seed, dim, True)
    assert all(not b.anchored for b in case.robot.bodies)
    assert sol.problem.reactions_unique is True
    M = tiso.statics_matrices(case.robot, case.pose)
    rows = M.A_b.shape[0]
    rank = np.linalg.matrix_rank(M.A_b)
    assert rank <= rows - (3 if dim == 2 else 6)
    # the dependent rows are consistent: forces on all bodies sum to zero, loads too
    b = case.robot.free_bodies.size
    forces = M.A_b[: dim * b].reshape(dim, b, -1).sum(axis=1)
    np.testing.assert_allclose(forces, 0.0, atol=1e-12 * np.abs(M.A_b).max())
    np.testing.assert_allclose(
        M.p_f.reshape(dim, b).sum(axis=1), 0.0, atol=1e-9 * np.abs(M.p_f).max()
    )
    # the ground reactions balance the whole robot
    loads = sol.problem.loads
    assert np.abs(loads.sum(axis=0)).max() <= 1e-9 * np.abs(loads).max()
    assert (
        sol.relative_residual <= RTOL
        and rel_residual(M.A_b, sol.force_densities, M.p_b) <= RTOL
    )
    # the same as with the frame anchored: its balance adds nothing
    frame = case.robot.bodies[case.robot.body_index("frame")]
    bodies = [
        dataclasses.replace(b_, anchored=True) if b_ is frame else b_
        for b_ in case.robot.bodies
    ]
    anchored = dataclasses.replace(
        case.robot, bodies=bodies, pinned=(), frictionless=False
    )
    sol_a = tiso.solve_inverse_statics(anchored, case.pose, **case.opts)
    assert rel_diff(sol_a.force_densities, sol.force_densities) <= QTOL


def test_hand_built_pinned_robot() -> None:
    """A small fixed example: a free frame on two feet holding a box inside by five cables."""
    frame = tiso.Body(
        "frame",
        {"fl": (-1.0, 0.0), "fr": (1.0, 0.0), "tl": (-1.0, 2.0), "tr": (1.0, 2.0)},
        bars=[("fl", "tl"), ("fr", "tr"), ("tl", "tr")],
        mass=4.0,
    )
    box = tiso.Body(
        "box", {"l": (-0.3, 0.0), "r": (0.3, 0.0), "t": (0.0, 0.3)}, mass=2.0
    )
    cables = [
        tiso.Cable("a", "frame.tl", "box.l", stiffness=800.0),
        tiso.Cable("b", "frame.tr", "box.r", stiffness=900.0),
        tiso.Cable("c", "box.t", "frame.tl", stiffness=700.0),
        tiso.Cable("d", "frame.fl", "box.r", stiffness=600.0),
        tiso.Cable("e", "box.l", "frame.fr", stiffness=500.0),
    ]
    robot = tiso.Robot(
        [frame, box], cables, pinned=["frame.fl", "frame.fr"], frictionless=True
    )
    pose = [[0.0, 0.0, 0.0], [0.05, 1.0, 0.1]]
    sol = tiso.solve_inverse_statics(robot, pose, min_force_density=1.0)
    M = tiso.statics_matrices(robot, pose)
    assert M.A_b.shape == (6, 5) and np.linalg.matrix_rank(M.A_b) == 3
    assert sol.relative_residual <= RTOL
    assert rel_residual(M.A_b, sol.force_densities, M.p_b) <= RTOL
    assert np.all(sol.force_densities >= 1.0 - 1e-9)
    check_optimal(sol)
    a = tiso.solve_inverse_statics(robot, pose, min_force_density=1.0, solver="daqp")
    b = tiso.solve_inverse_statics(
        robot, pose, min_force_density=1.0, solver="clarabel"
    )
    assert rel_diff(a.force_densities, b.force_densities) <= QTOL


# --------------------------------------------------------------------------- regressions
def test_infeasible_by_a_tenth_of_a_percent_is_infeasible() -> None:
    """One equilibrium only (two cables, a point mass); its tension limit is 0.1%
    below the tension that equilibrium needs. A loose bound elsewhere (u_min = 0)
    once hid the violation and gave SolverError; it must raise InfeasibleError."""
    robot = soft_and_stiff_particle()
    pose = [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]
    # the only equilibrium: 6.937 N in each cable
    F = tiso.solve_inverse_statics(robot, pose).tensions
    limit = [F[0] * (1 - 1e-3), np.inf]
    with pytest.raises(tiso.InfeasibleError):
        tiso.solve_inverse_statics(robot, pose, max_tension=limit)
    with pytest.raises(tiso.InfeasibleError, match="maximum tension"):
        tiso.solve_inverse_statics(
            robot, pose, max_tension=limit, min_rest_length=[0.0, 0.0]
        )


# --------------------------------------------------------------------------- hypothesis
@settings(
    max_examples=15,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.filter_too_much, HealthCheck.too_slow],
)
@given(
    seed=st.integers(1000, 2**31),
    dim=st.sampled_from(DIMS),
    pinned=st.booleans(),
    scale=st.floats(0.0, 1.5),
)
def test_hypothesis_uniform_min_force_density(
    seed: int, dim: int, pinned: bool, scale: float
) -> None:
    """One scalar c (any size up to 1.5x the mean unbounded q): bounds, optimality, solvers."""
    rng = np.random.default_rng(seed)
    robot, pose = random_robot(rng, dim, pinned=pinned)
    try:
        q0 = tiso.solve_inverse_statics(robot, pose).force_densities
        c = scale * float(np.mean(q0))
        a = tiso.solve_inverse_statics(robot, pose, min_force_density=c, solver="daqp")
    except tiso.InfeasibleError:
        assume(False)
        return
    b = tiso.solve_inverse_statics(robot, pose, min_force_density=c, solver="clarabel")
    assert a.relative_residual <= RTOL and b.relative_residual <= RTOL
    assert np.all(a.force_densities >= c - 1e-9 * np.abs(a.force_densities).max())
    assert rel_diff(a.force_densities, b.force_densities) <= QTOL
    check_optimal(a)


def test_no_warnings_from_generator() -> None:
    """The random robots are well posed: unique reactions, no warnings."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for seed in SEEDS[:4]:
            for dim in DIMS:
                rng = np.random.default_rng([seed, dim, 1])
                robot, pose = random_robot(rng, dim, pinned=True)
                try:
                    tiso.solve_inverse_statics(robot, pose)
                except tiso.InfeasibleError:
                    pass
