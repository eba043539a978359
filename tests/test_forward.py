"""Forward statics: the round trip from inverse statics, derivatives, stability.

The round trip: for a pose, inverse statics gives tensions, hence rest lengths
u = l - F / kappa; forward statics with those rest lengths must bring the
robot back to the pose (1e-6 m and rad), or say why it cannot. It runs on
every pose of every built-in example (examples without stiffness get
4.79 lbf/in, the 2D spine's springs) and on the random robots of
test_properties. Independent checks: the equilibrium found satisfies the
paper's A_b q = p_b at its own pose; the gradient and Hessian agree with
finite differences; a particle's stiffness matrix has its closed form.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import tiso
from test_properties import CASE_IDS, CASES, make_case
from tiso import forward

SPRING = 838.8575  # N/m, 4.79 lbf/in
TOL = 1e-6  # m and rad


def example_rest_lengths(name: str) -> tuple[tiso.Example, np.ndarray, float | None]:
    """An example, the rest lengths inverse statics gives for each pose, its spring."""
    ex = tiso.load_example(name)
    k = SPRING if np.isnan(ex.robot.stiffness).any() else None
    kappa = forward.check_stiffness(ex.robot, k)
    u = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", tiso.ReactionsNotUniqueWarning)
        for pose in ex.poses:
            sol = tiso.solve_inverse_statics(ex.robot, pose, **ex.options)
            u.append(sol.cable_lengths - sol.tensions / kappa)
    return ex, np.array(u), k


def start_off(robot: tiso.Robot, pose: np.ndarray, shift: float) -> np.ndarray:
    """The pose with every free body moved by `shift` m and turned by `shift` rad."""
    p = np.array(pose, dtype=float)
    p[robot.free_bodies] += shift
    return p


# ------------------------------------------------------------------ round trip
@pytest.mark.parametrize("name", tiso.EXAMPLE_NAMES)
def test_round_trip_every_example_and_pose(name):
    ex, u, k = example_rest_lengths(name)
    worst = 0.0
    for t in range(ex.num_poses):
        f = tiso.solve_forward_statics(
            ex.robot, u[t], ex.poses[t], stiffness=k, target_pose=ex.poses[t]
        )
        assert f.held(TOL, TOL), f"pose {t}: {f.message}"
        assert f.stable and f.converged and not f.problems
        worst = max(worst, f.translation_error.max(), f.rotation_error.max())
    assert worst <= TOL


@pytest.mark.parametrize("name", tiso.EXAMPLE_NAMES)
def test_round_trip_from_a_start_off_the_pose(name):
    """1 cm and 0.01 rad off every free body (pins stay at the target)."""
    ex, u, k = example_rest_lengths(name)
    for t in sorted({0, ex.num_poses - 1}):
        start = start_off(ex.robot, ex.poses[t], 0.01)
        f = tiso.solve_forward_statics(
            ex.robot, u[t], start, stiffness=k, target_pose=ex.poses[t]
        )
        assert f.held(TOL, TOL), f"pose {t}: {f.message}"
        assert f.iterations > 0
        assert f.translation_error.max() < 1e-8 and f.rotation_error.max() < 1e-8


def test_3d_gimbal_lock_pose_is_no_problem():
    """spine3d-single's vertebrae sit at phi_y = pi/2, the Euler singularity."""
    ex, u, _ = example_rest_lengths("spine3d-single")
    start = np.array(ex.poses[0], dtype=float)
    start[1, 3:] += (0.05, -0.04, 0.03)
    f = tiso.solve_forward_statics(
        ex.robot, u[0], start, stiffness=SPRING, target_pose=ex.poses[0]
    )
    assert f.held(), f.message
    T = tiso.transform_from_pose(f.pose[1])
    np.testing.assert_allclose(T, f.transforms[1], atol=1e-9)


@pytest.mark.parametrize(("seed", "dim", "pinned"), CASES, ids=CASE_IDS)
def test_round_trip_random_robots(seed, dim, pinned):
    """Back to the pose, or a stated reason why not (checked to be true)."""
    case = make_case(seed, dim, pinned)
    sol = case.solve()
    f = tiso.solve_forward_statics(
        case.robot, sol.rest_lengths, case.pose, target_pose=case.pose
    )
    assert f.converged, f.message
    if f.held(TOL, TOL):
        start = np.array(case.pose)
        for k in case.robot.free_bodies:
            start[k, :dim, dim] += 2e-3
        g = tiso.solve_forward_statics(
            case.robot, sol.rest_lengths, start, target_pose=case.pose
        )
        assert g.held(TOL, TOL), g.message
        return
    assert f.problems, f.message
    text = "; ".join(f.problems)
    if "lift off" in text:
        # the pre-solved reactions really pull: some pin's upward reaction < 0
        up = -case.robot.gravity_vector / np.linalg.norm(case.robot.gravity_vector)
        R = sol.problem.loads - tiso.statics.gravity_loads(case.robot)
        R = R - case.robot.load_vectors
        assert (R[case.robot.pinned_nodes] @ up).min() < 0
    else:
        assert "unstable" in text or "marginal" in text, text
        assert not f.stable


def test_random_robots_mostly_hold():
    """The round trip above is not vacuous: anchored random robots hold."""
    held = 0
    anchored = [c for c in CASES if not c[2]]
    for seed, dim, pinned in anchored:
        case = make_case(seed, dim, pinned)
        f = tiso.solve_forward_statics(
            case.robot, case.solve().rest_lengths, case.pose, target_pose=case.pose
        )
        held += f.held()
    assert held >= 0.9 * len(anchored)


def test_unstable_random_pose_really_falls():
    """A pose reported unstable runs away from a 1 mm nudge along its soft mode."""
    case = make_case(12, 3, False)
    sol = case.solve()
    f = tiso.solve_forward_statics(
        case.robot, sol.rest_lengths, case.pose, target_pose=case.pose
    )
    assert not f.stable and f.min_eigenvalue < 0
    mode = f.motion_basis[:, 0]
    start = np.array([tiso.pose_from_transform(T) for T in case.pose])
    for i, k in enumerate(case.robot.free_bodies):
        start[k, :3] += 1e-3 * mode[6 * i : 6 * i + 3] / np.linalg.norm(mode)
    g = tiso.solve_forward_statics(
        case.robot, sol.rest_lengths, start, target_pose=case.pose
    )
    assert g.translation_error.max() > 1e-2


# -------------------------------------------------------- independent checks
@pytest.mark.parametrize(
    "name", ["spine2d-hardware", "spine2d-bending", "spine3d-straight", "particle-box"]
)
def test_disturbed_rest_lengths_move_the_pose_to_an_equilibrium(name):
    """1 mm on one cable moves the robot; where it goes, A_b q = p_b holds."""
    ex, u, k = example_rest_lengths(name)
    t = ex.num_poses // 2
    u1 = u[t].copy()
    u1[0] += 1e-3
    f = tiso.solve_forward_statics(
        ex.robot, u1, ex.poses[t], stiffness=k, target_pose=ex.poses[t]
    )
    assert f.converged and f.stable
    assert 1e-6 < f.translation_error.max() < 1e-2
    assert not f.held()
    problem = tiso.build_inverse_statics(ex.robot, f.pose, objective="2-norm")
    np.testing.assert_allclose(problem.lengths, f.cable_lengths, rtol=1e-9)
    q = f.tensions / f.cable_lengths
    residual = np.abs(problem.A_b @ q - problem.p_b).max()
    assert residual <= 1e-8 * max(np.abs(problem.p_b).max(), f.tensions.max())
    # the tensions are the springs' own
    np.testing.assert_allclose(
        f.tensions, f.stiffness * np.maximum(f.cable_lengths - u1, 0), rtol=1e-12
    )


def test_small_disturbances_act_linearly():
    ex, u, _ = example_rest_lengths("spine2d-hardware")
    out = []
    for du in (1e-5, -1e-5, 2e-5):
        u1 = u[0].copy()
        u1[1] += du
        f = tiso.solve_forward_statics(ex.robot, u1, ex.poses[0])
        out.append(f.pose[1] - ex.poses[0][1])
    np.testing.assert_allclose(out[1], -out[0], rtol=1e-3, atol=1e-12)
    np.testing.assert_allclose(out[2], 2 * out[0], rtol=1e-3, atol=1e-12)


def test_particle_stiffness_matrix_closed_form():
    """One point mass: K = sum_i kappa e e^T + T/l (I - e e^T), in world axes."""
    ex, u, _ = example_rest_lengths("particle-fourcable")
    f = tiso.solve_forward_statics(ex.robot, u[0], ex.poses[0])
    X = f.node_coordinates
    K = np.zeros((3, 3))
    for i, (j, k) in enumerate(ex.robot.cable_nodes):
        e = (X[j] - X[k]) / f.cable_lengths[i]
        K += f.stiffness[i] * np.outer(e, e)
        K += f.tensions[i] / f.cable_lengths[i] * (np.eye(3) - np.outer(e, e))
    B = f.motion_basis  # (6, 3): translations only, a point has no spin
    assert B.shape == (6, 3)
    np.testing.assert_allclose(B @ f.stiffness_matrix @ B.T, np.pad(K, (0, 3))[:6, :6])
    np.testing.assert_allclose(f.stiffness_eigenvalues, np.linalg.eigvalsh(K))


@pytest.mark.parametrize(
    "name", ["spine2d-single", "spine2d-bending", "spine3d-single", "quadruped-lattice"]
)
def test_gradient_and_hessian_match_finite_differences(name):
    ex, u, k = example_rest_lengths(name)
    robot = ex.robot
    kappa = forward.check_stiffness(robot, k)
    loads = tiso.statics.gravity_loads(robot) + robot.load_vectors
    T0 = robot.check_poses(ex.poses[0])
    rng = np.random.default_rng(3)
    model = forward._Energy(robot, 0.98 * u[0], kappa, loads, T0, 0.2)
    z = rng.normal(scale=0.03, size=model.nz)  # some cables slacken, some rotate
    _, g, H, _ = model.derivatives(z)
    h = 1e-6
    E = np.eye(model.nz)
    g_fd = np.array(
        [(model.value(z + h * e) - model.value(z - h * e)) / (2 * h) for e in E]
    )
    H_fd = np.array(
        [
            (
                model.derivatives(z + h * e, False)[1]
                - model.derivatives(z - h * e, False)[1]
            )
            / (2 * h)
            for e in E
        ]
    )
    np.testing.assert_allclose(g, g_fd, atol=1e-7 * np.abs(g).max())
    np.testing.assert_allclose(H, H_fd, atol=1e-6 * np.abs(H).max())
    np.testing.assert_allclose(H, H.T, atol=1e-12 * np.abs(H).max())
    # the lower orders leave the higher derivatives out, nothing else
    full = model.kinematics(z)
    for order in (0, 1):
        X, J, H2, dX = model.kinematics(z, order=order)
        np.testing.assert_array_equal(X, full[0])
        np.testing.assert_array_equal(dX, full[3])
        assert H2 is None and (J is None) == (order == 0)
        if J is not None:
            np.testing.assert_array_equal(J, full[1])


@pytest.mark.parametrize("theta", [0.0, 1e-5, 0.4, 0.999, 1.001, 2.5, 3.1])
def test_rotation_vector_derivatives(theta):
    """exp([w]x) b and its first two derivatives, across the series/closed-form switch."""
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(int(theta * 1000))
    axis = rng.normal(size=3)
    w = theta * axis / np.linalg.norm(axis)
    B = rng.normal(size=(3, 3))
    moved, df, d2f = forward._rotate(w, B)
    np.testing.assert_allclose(B + moved, Rotation.from_rotvec(w).apply(B), atol=1e-14)
    h = 1e-6
    for a in range(3):
        e = h * np.eye(3)[a]
        fp, dfp, _ = forward._rotate(w + e, B)
        fm, dfm, _ = forward._rotate(w - e, B)  # (moves: f - b, b fixed)
        np.testing.assert_allclose(df[:, :, a], (fp - fm) / (2 * h), atol=1e-8)
        np.testing.assert_allclose(d2f[:, :, :, a], (dfp - dfm) / (2 * h), atol=1e-8)


def test_a_small_rotation_moves_a_point_without_cancellation():
    """The move exp([w]x) b - b of a tiny rotation is w x b to its own
    rounding, not to the rounding of b (as cos b + ... - b would be)."""
    b = np.array([[0.3, -1.2, 0.7]])
    for theta in (1e-12, 1e-9, 1e-6):
        w = theta * np.array([0.6, 0.0, 0.8])
        moved, _, _ = forward._rotate(w, b)
        al, be = np.sin(theta) / theta, 2.0 * np.sin(theta / 2) ** 2 / theta**2
        exact = al * np.cross(w, b[0]) + be * (np.dot(w, b[0]) * w - theta**2 * b[0])
        np.testing.assert_allclose(moved[0], exact, rtol=1e-14)


def test_rotation_of_each_row_by_its_own_vector():
    """One rotation vector per row (as the kinematics of every body at once
    use it), angles on both sides of the series/closed-form switch, equal
    to each row rotated on its own, derivatives included."""
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(7)
    theta = np.array([0.0, 1e-6, 0.5, 0.9999, 1.0001, 2.0, 3.0])
    axes = rng.normal(size=(theta.size, 3))
    W = theta[:, None] * axes / np.linalg.norm(axes, axis=1)[:, None]
    B = rng.normal(size=(theta.size, 3))
    moved, df, d2f = forward._rotate(W, B)
    np.testing.assert_allclose(B + moved, Rotation.from_rotvec(W).apply(B), atol=1e-14)
    for i in range(theta.size):
        mi, dfi, d2fi = forward._rotate(W[i], B[i : i + 1])
        np.testing.assert_allclose(moved[i], mi[0], rtol=0, atol=1e-14)
        np.testing.assert_allclose(df[i], dfi[0], rtol=0, atol=1e-14)
        np.testing.assert_allclose(d2f[i], d2fi[0], rtol=0, atol=1e-14)
    _, df_only, none = forward._rotate(W, B, order=1)
    assert none is None
    np.testing.assert_array_equal(df_only, df)
    move_only, *nones = forward._rotate(W, B, order=0)
    assert nones == [None, None]
    np.testing.assert_array_equal(move_only, moved)


def test_the_series_meet_the_closed_forms_at_the_switch():
    """alpha, beta and their derivatives in s = theta^2 by their series
    just below s = 1 and by the closed forms just above agree (each to
    rounding of its own size): no jump where the kinematics switch."""
    below, above = forward._exp_coefficients(np.array([1.0 - 1e-12, 1.0 + 1e-12])).T
    np.testing.assert_allclose(below, above, rtol=1e-9)
    # and the series at 0 are the limits: 1/1!, 1/2!, -1/3!, 2/5!, -1/4!, 2/6!
    at0 = forward._exp_coefficients(np.array([0.0]))[:, 0]
    np.testing.assert_allclose(at0, [1.0, 0.5, -1 / 6, 2 / 120, -1 / 24, 2 / 720])


# ------------------------------------------------------------------ not held
def pendulum(*, inverted: bool) -> tiso.Robot:
    """A bar hanging from one cable; inverted: the cable at its bottom, mass on top."""
    frame = tiso.Body("frame", {"a": (0.0, 1.0)}, anchored=True)
    top, bottom = (0.0, 0.5), (0.0, 0.0)
    bar = tiso.Body(
        "bar",
        {"bottom": bottom, "top": top},
        bars=[("bottom", "top")],
        masses={"top" if inverted else "bottom": 1.0},
    )
    end = "bar.bottom" if inverted else "bar.top"
    return tiso.Robot([frame, bar], [tiso.Cable("c", "frame.a", end, stiffness=1e3)])


POSE = [[0, 0, 0], [0, 0, 0]]


def test_hanging_pendulum_holds():
    r = pendulum(inverted=False)
    sol = tiso.solve_inverse_statics(r, POSE)
    f = tiso.solve_forward_statics(r, sol.rest_lengths, POSE, target_pose=POSE)
    assert f.held() and f.stable and f.min_eigenvalue > 0
    g = tiso.solve_forward_statics(r, sol.rest_lengths, [[0, 0, 0], [0.01, 0, 0.1]])
    np.testing.assert_allclose(g.pose, POSE, atol=1e-9)


def test_inverted_pendulum_is_unstable_not_held():
    """Inverse statics balances it; forward statics says it would fall."""
    r = pendulum(inverted=True)
    sol = tiso.solve_inverse_statics(r, POSE)
    assert sol.relative_residual < 1e-12
    f = tiso.solve_forward_statics(r, sol.rest_lengths, POSE, target_pose=POSE)
    assert f.translation_error.max() == 0  # it is an equilibrium ...
    assert not f.stable and not f.held()  # ... but not a stable one
    assert f.min_eigenvalue == pytest.approx(-9.81 * 0.5 / f.length_scale**2)
    assert "unstable" in f.message
    fallen = tiso.solve_forward_statics(
        r, sol.rest_lengths, [[0, 0, 0], [0, 0, 0.05]], target_pose=POSE
    )
    assert fallen.stable and fallen.rotation_error[1] == pytest.approx(np.pi)


def test_mechanism_is_not_a_strict_minimum():
    """A bar hung at its centre of mass by one cable turns freely."""
    frame = tiso.Body("frame", {"a": (0.0, 1.0)}, anchored=True)
    bar = tiso.Body(
        "bar", {"l": (-0.5, 0.0), "m": (0.0, 0.0), "r": (0.5, 0.0)}, masses={"m": 1.0}
    )
    r = tiso.Robot([frame, bar], [tiso.Cable("c", "frame.a", "bar.m", stiffness=1e3)])
    sol = tiso.solve_inverse_statics(r, POSE)
    f = tiso.solve_forward_statics(r, sol.rest_lengths, POSE, target_pose=POSE)
    assert not f.stable and not f.held()
    assert abs(f.min_eigenvalue) < 1e-9 and "mechanism" in f.message


def footed_robot(**kw):
    """A frame on two pinned feet with a point mass on three cables."""
    frame = tiso.Body(
        "frame",
        {"fl": (0.0, 0.0), "fr": (1.0, 0.0), "top": (0.5, 1.0), "tip": kw.pop("tip")},
        masses={"tip": 2.0},
    )
    pt = tiso.Body("p", {"p": (0.5, 0.5)}, mass=0.5)
    cables = [
        tiso.Cable("up", "frame.top", "p.p", stiffness=1e3),
        tiso.Cable("down", "frame.fl", "p.p", stiffness=1e3),
        tiso.Cable("side", "frame.fr", "p.p", stiffness=1e3),
    ]
    return tiso.Robot([frame, pt], cables, pinned=["frame.fl", "frame.fr"], **kw)


def test_pin_that_must_pull_lifts_off():
    """Mass outside the feet: inverse statics asks the left foot to pull down."""
    r = footed_robot(tip=(1.6, 0.5), frictionless=True)
    sol = tiso.solve_inverse_statics(r, POSE, min_force_density=1.0)
    f = tiso.solve_forward_statics(r, sol.rest_lengths, POSE, target_pose=POSE)
    assert f.translation_error.max() < 1e-9 and f.stable
    assert not f.held() and "lift off" in f.message and "frame.fl" in f.message
    np.testing.assert_allclose(f.reactions, sol.problem.loads[[0, 1]], atol=1e-9)
    inside = footed_robot(tip=(0.8, 0.5), frictionless=True)
    sol = tiso.solve_inverse_statics(inside, POSE, min_force_density=1.0)
    g = tiso.solve_forward_statics(inside, sol.rest_lengths, POSE, target_pose=POSE)
    assert g.held(), g.message


def test_pose_that_needs_friction_on_frictionless_pins():
    """A sideways load: held on fixed pins, not on frictionless ones."""
    r = footed_robot(tip=(0.8, 0.5), loads={"p.p": (3.0, 0.0)})
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", tiso.ReactionsNotUniqueWarning)
        sol = tiso.solve_inverse_statics(r, POSE, min_force_density=1.0)
    fixed = tiso.solve_forward_statics(r, sol.rest_lengths, POSE, target_pose=POSE)
    assert fixed.held(), fixed.message
    assert "friction coefficient" in fixed.message
    np.testing.assert_allclose(fixed.reactions.sum(axis=0)[0], -3.0)
    slippery = tiso.solve_forward_statics(
        r, sol.rest_lengths, POSE, target_pose=POSE, frictionless=True
    )
    assert not slippery.held()
    assert "needs friction" in slippery.message
    assert slippery.friction == pytest.approx(3.0)


def test_slack_and_negative_rest_lengths_are_reported():
    ex, u, _ = example_rest_lengths("spine2d-hardware")
    u1 = u[0].copy()
    u1[0] = 0.5  # longer than the cable: slack
    f = tiso.solve_forward_statics(ex.robot, u1, ex.poses[0])
    assert "HB" in f.slack_cables and f.tensions[0] == 0
    u2 = u[0].copy()
    u2[1] = -0.01
    g = tiso.solve_forward_statics(ex.robot, u2, ex.poses[0])
    assert not g.held() and "rest length ≤ 0" in g.message


def test_held_tolerances_and_without_target():
    ex, u, _ = example_rest_lengths("spine2d-hardware")
    u1 = u[0].copy()
    u1[0] += 1e-4
    f = tiso.solve_forward_statics(ex.robot, u1, ex.poses[0], target_pose=ex.poses[0])
    err = f.translation_error.max()
    assert not f.held() and f.held(translation_tol=2 * err, rotation_tol=1.0)
    g = tiso.solve_forward_statics(ex.robot, u1, ex.poses[0])
    assert np.isnan(g.translation_error).all() and g.held()
    assert "held=True" in repr(g)


def test_bad_arguments():
    ex, u, _ = example_rest_lengths("spine2d-hardware")
    with pytest.raises(tiso.ModelError, match="shape"):
        tiso.solve_forward_statics(ex.robot, u[0][:3], ex.poses[0])
    with pytest.raises(tiso.ModelError, match="finite"):
        tiso.solve_forward_statics(ex.robot, [np.nan] * 4, ex.poses[0])
    q = tiso.load_example("quadruped-lattice")
    with pytest.raises(tiso.ModelError, match="needs a stiffness, and"):
        tiso.solve_forward_statics(q.robot, np.ones(32), q.poses[0])
    with pytest.raises(tiso.ModelError, match="stiffness"):
        tiso.solve_forward_statics(ex.robot, u[0], ex.poses[0], stiffness=[1.0, 2.0])
    with pytest.raises(tiso.ModelError, match="tol"):
        tiso.solve_forward_statics(ex.robot, u[0], ex.poses[0], tol=0)
    with pytest.raises(tiso.ModelError, match="start_pose"):
        tiso.solve_forward_statics(ex.robot, u[0], [[0, 0]])
    with pytest.raises(tiso.ModelError, match="pinned_positions"):
        tiso.solve_forward_statics(
            q.robot, np.ones(32), q.poses[0], stiffness=SPRING, pinned_positions=[0]
        )
