"""Closed-form cases derived by hand, and the solver's checks and options."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import tiso

G = 9.81


def hanging_bar(mass_at=0.0, *, k=(1000.0, 1000.0), h=(1.0, 1.0), **cable_kw):
    """A 2D bar from (-1, 0) to (1, 0), point mass 2 kg at x = mass_at, held by two
    vertical cables to anchors straight above its ends."""
    frame = tiso.Body("frame", {"a": (-1.0, h[0]), "b": (1.0, h[1])}, anchored=True)
    bar = tiso.Body(
        "bar",
        {"l": (-1.0, 0.0), "m": (mass_at, 0.0), "r": (1.0, 0.0)},
        bars=[("l", "m"), ("m", "r")],
        masses={"m": 2.0},
    )
    cables = [
        tiso.Cable(
            "left", "frame.a", "bar.l", stiffness=k[0], **cable_kw.get("left", {})
        ),
        tiso.Cable(
            "right", "frame.b", "bar.r", stiffness=k[1], **cable_kw.get("right", {})
        ),
    ]
    return tiso.Robot([frame, bar], cables)


ZERO_2D = [[0, 0, 0], [0, 0, 0]]


def test_body_hanging_from_two_cables():
    """Lever rule: F_left = W (1 - a) / 2, F_right = W (1 + a) / 2."""
    for a in (0.0, 0.3, -0.7):
        sol = tiso.solve_inverse_statics(hanging_bar(a), ZERO_2D, objective="2-norm")
        W = 2.0 * G
        np.testing.assert_allclose(
            sol.tensions, [W * (1 - a) / 2, W * (1 + a) / 2], rtol=1e-12
        )
        np.testing.assert_allclose(sol.force_densities, sol.tensions / 1.0, rtol=1e-12)
        np.testing.assert_allclose(
            sol.rest_lengths, 1.0 - sol.tensions / 1000.0, rtol=1e-12
        )
        assert sol.relative_residual < 1e-12


def test_triangle_hanging_from_three_cables():
    """Three vertical cables at a triangle's corners carry the barycentric shares."""
    corners = np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    lam = np.array([0.2, 0.5, 0.3])
    com = lam @ corners
    frame = tiso.Body(
        "frame",
        {f"a{i}": tuple(c + [0, 0, 1.5]) for i, c in enumerate(corners)},
        anchored=True,
    )
    plate = tiso.Body(
        "plate",
        {**{f"c{i}": tuple(c) for i, c in enumerate(corners)}, "com": tuple(com)},
        masses={"com": 3.0},
    )
    robot = tiso.Robot(
        [frame, plate],
        [tiso.Cable(f"k{i}", f"frame.a{i}", f"plate.c{i}") for i in range(3)],
    )
    sol = tiso.solve_inverse_statics(robot, np.zeros((2, 6)), objective="2-norm")
    np.testing.assert_allclose(sol.tensions, lam * 3.0 * G, rtol=1e-12)
    np.testing.assert_allclose(sol.force_densities, lam * 3.0 * G / 1.5, rtol=1e-12)


def test_energy_objective_shares_load_by_stiffness():
    """min sum F^2 / (2 kappa) s.t. F1 + F2 = W gives springs in parallel: F_i = W k_i / sum k."""
    robot = hanging_bar(0.0, k=(300.0, 900.0))
    sol = tiso.solve_inverse_statics(robot, ZERO_2D, objective="2-norm")
    np.testing.assert_allclose(sol.tensions, [G, G])  # the moment fixes the split here
    # a particle hanging from two vertical cables: only the sum is fixed
    frame = tiso.Body("frame", {"a": (0.0, 1.0), "b": (0.0, 2.0)}, anchored=True)
    p = tiso.Body.point("p", (0.0, 0.0), mass=1.0)
    for k1, k2 in ((300.0, 900.0), (10.0, 1e6)):
        robot = tiso.Robot(
            [frame, p],
            [
                tiso.Cable("short", "frame.a", "p.p", stiffness=k1),
                tiso.Cable("long", "frame.b", "p.p", stiffness=k2),
            ],
        )
        sol = tiso.solve_inverse_statics(robot, ZERO_2D)
        np.testing.assert_allclose(
            sol.tensions, [G * k1 / (k1 + k2), G * k2 / (k1 + k2)], rtol=1e-9
        )
        sol2 = tiso.solve_inverse_statics(robot, ZERO_2D, objective="2-norm")
        # 2-norm: min q1^2 + q2^2 with q1 * 1 + q2 * 2 = W -> q = W (1, 2) / 5
        np.testing.assert_allclose(sol2.force_densities, [G / 5, 2 * G / 5], rtol=1e-12)
        w = np.array([4.0, 1.0])
        sol3 = tiso.solve_inverse_statics(robot, ZERO_2D, objective=w)
        # weights w: q_i = W l_i / w_i / sum(l^2 / w)
        ell = np.array([1.0, 2.0])
        np.testing.assert_allclose(
            sol3.force_densities, G * ell / w / np.sum(ell**2 / w), rtol=1e-12
        )


def _particle_pair(**kw):
    frame = tiso.Body("frame", {"a": (0.0, 1.0), "b": (0.0, 2.0)}, anchored=True)
    p = tiso.Body.point("p", (0.0, 0.0), mass=1.0)
    return tiso.Robot(
        [frame, p],
        [
            tiso.Cable(
                "short", "frame.a", "p.p", stiffness=300.0, **kw.get("short", {})
            ),
            tiso.Cable("long", "frame.b", "p.p", stiffness=900.0),
        ],
    )


def test_max_tension_binds():
    robot = _particle_pair(short={"max_tension": 1.0})
    sol = tiso.solve_inverse_statics(robot, ZERO_2D)
    np.testing.assert_allclose(sol.tensions, [1.0, G - 1.0], rtol=1e-12)
    assert sol.active_bounds == ("max_tension", "")


def test_min_rest_length_binds():
    # short cable: F <= k (l - u_min) = 300 (1 - 0.995) = 1.5 N < its share 2.45 N
    robot = _particle_pair(short={"min_rest_length": 0.995})
    sol = tiso.solve_inverse_statics(robot, ZERO_2D)
    np.testing.assert_allclose(sol.tensions, [1.5, G - 1.5], rtol=1e-10)
    np.testing.assert_allclose(sol.rest_lengths[0], 0.995, rtol=1e-12)
    assert sol.active_bounds == ("min_rest_length", "")


def test_min_force_density_binds_and_per_cable_value_wins():
    robot = _particle_pair(short={"min_force_density": 5.0})
    sol = tiso.solve_inverse_statics(robot, ZERO_2D, min_force_density=0.1)
    assert sol.force_densities[0] == pytest.approx(5.0, rel=1e-12)
    assert sol.force_densities[1] * 2 == pytest.approx(G - 5.0, rel=1e-12)
    assert sol.active_bounds == ("min_force_density", "")


def test_particle_examples_by_hand():
    """With the bound cables known, the rest follow from 3 force equations."""
    for name, fixed in (("particle-fourcable", [1]), ("particle-box", [3, 4, 5, 6, 7])):
        ex = tiso.load_example(name)
        c = ex.options["min_force_density"]
        X = ex.robot.node_coordinates(ex.poses[0])
        j, k = ex.robot.cable_nodes.T
        D = (X[k] - X[j]).T  # direction * length, from the particle to its anchors
        W = np.array([0.0, 0.0, ex.robot.node_masses[0] * G])
        free = [i for i in range(ex.robot.num_cables) if i not in fixed]
        q = np.full(ex.robot.num_cables, c, dtype=float)
        q[free] = np.linalg.solve(D[:, free], W - D[:, fixed] @ q[fixed])
        sol = tiso.solve_inverse_statics(ex.robot, ex.poses[0], **ex.options)
        np.testing.assert_allclose(sol.force_densities, q, rtol=1e-10)


def test_solution_checks_itself():
    ex = tiso.load_example("quadruped-bending")
    sol = tiso.solve_inverse_statics(ex.robot, ex.poses[3], **ex.options)
    assert sol.success and sol.status == "optimal"
    assert set(sol.checks) >= {"equality_residual", "bound_violation", "stationarity"}
    assert all(v <= 1e-6 for v in sol.checks.values())
    P = sol.problem
    q, lam, nu = sol.force_densities, sol.eq_multipliers, sol.bound_multipliers
    stationarity = P.weights * q + P.A_b.T @ lam + nu
    assert np.abs(stationarity).max() <= 1e-9 * np.abs(P.weights * q).max()
    assert np.all(nu[np.array(sol.active_bounds) == ""] == pytest.approx(0.0, abs=1e-9))
    assert np.all(nu[np.array(sol.active_bounds) == "min_force_density"] <= 1e-12)


@pytest.mark.parametrize("solver", ["daqp", "clarabel"])
def test_each_solver_gives_the_exact_answer(solver):
    for name in ("spine2d-bending", "quadruped-bending", "spine3d-straight"):
        ex = tiso.load_example(name)
        ref = ex.solve()
        got = ex.solve(solver=solver)
        np.testing.assert_allclose(
            got.force_densities, ref.force_densities, rtol=1e-9, atol=1e-12
        )


def test_rank_deficient_equalities_are_handled():
    """No anchor: the global balance makes 6 of the quadruped's 30 rows dependent."""
    ex = tiso.load_example("quadruped-bending")
    P = tiso.build_inverse_statics(ex.robot, ex.poses[0], **ex.options)
    assert P.A_b.shape == (30, 32) and np.linalg.matrix_rank(P.A_b) == 24


def test_badly_scaled_problem():
    """kappa from 10 to 1e6 N/m and tensions from mN to kN in one robot."""
    frame = tiso.Body(
        "frame",
        {"a": (-1.0, 1.0), "b": (1.0, 1.0), "c": (0.0, 2.0), "d": (0.0, -1.0)},
        anchored=True,
    )
    heavy = tiso.Body(
        "heavy", {"l": (-0.5, 0.0), "r": (0.5, 0.0), "t": (0.0, 0.5)}, mass=100.0
    )
    light = tiso.Body("light", {"p": (3.0, 0.0), "q": (3.2, 0.0)}, mass=1e-4)
    far = tiso.Body(
        "far",
        {"x": (3.0, 1.0), "y": (3.2, 1.0), "z": (2.5, 0.0), "w": (3.7, 0.0)},
        anchored=True,
    )
    cables = [
        tiso.Cable("a", "frame.a", "heavy.l", stiffness=1e6),
        tiso.Cable("b", "frame.b", "heavy.r", stiffness=1e6),
        tiso.Cable("c", "frame.c", "heavy.t", stiffness=1e5),
        tiso.Cable("d", "frame.d", "heavy.t", stiffness=10.0),
        tiso.Cable("e", "far.x", "light.p", stiffness=10.0),
        tiso.Cable("f", "far.y", "light.q", stiffness=10.0),
        tiso.Cable("g", "far.z", "light.p", stiffness=10.0),
        tiso.Cable("h", "far.w", "light.q", stiffness=10.0),
    ]
    robot = tiso.Robot([frame, heavy, light, far], cables)
    sol = tiso.solve_inverse_statics(robot, np.zeros((4, 3)), min_force_density=1e-4)
    assert sol.tensions.max() > 500 and sol.tensions[4:].max() < 0.01
    assert sol.relative_residual < 1e-9


def test_infeasible_single_pose_raises_with_reason():
    robot = _particle_pair(short={"max_tension": 1.0})
    with pytest.raises(tiso.InfeasibleError, match="maximum tension") as err:
        tiso.solve_inverse_statics(robot, ZERO_2D, max_tension=2.0)
    # the minimal relaxation may put the whole 6.81 N excess on either cable
    assert (
        err.value.kind == "bounds"
        and err.value.cables
        and set(err.value.cables) <= {"short", "long"}
    )
    assert err.value.problem is not None
    # a sideways load that vertical cables cannot resist
    with pytest.raises(tiso.InfeasibleError, match="equilibrium cannot be met") as err:
        tiso.solve_inverse_statics(
            robot, ZERO_2D, external_forces=[[0, 0], [0, 0], [1.0, 0]]
        )
    assert err.value.kind == "equilibrium"
    assert "(most: 'p' along x)" in str(err.value)


def test_rest_length_conflict_named():
    robot = _particle_pair(short={"min_rest_length": 1.2})
    with pytest.raises(tiso.InfeasibleError, match="'short'") as err:
        tiso.solve_inverse_statics(robot, ZERO_2D, min_force_density=0.1)
    assert err.value.kind == "bounds_conflict"


def test_trajectory_reports_per_pose_and_keeps_going():
    robot = _particle_pair(short={"max_tension": 2.0})
    poses = [
        ZERO_2D,
        [[0, 0, 0], [0.5, 0, 0]],
        ZERO_2D,
    ]  # sideways: one cable would push
    traj = tiso.solve_trajectory(robot, poses, max_tension=[np.inf, 20.0])
    assert traj.status == ("optimal", "infeasible", "optimal")
    assert traj.failed == [1] and not traj.success
    assert (
        np.isnan(traj.force_densities[1]).all()
        and not np.isnan(traj.cable_lengths[1]).any()
    )
    assert "to push" in traj.messages[1] and "'short'" in traj.messages[1]
    np.testing.assert_allclose(traj.tensions[0], [2.0, G - 2.0], rtol=1e-12)
    with pytest.raises(tiso.TrajectoryError, match="1 of 3 poses failed") as err:
        tiso.solve_trajectory(robot, poses, max_tension=[np.inf, 20.0], strict=True)
    assert err.value.failed == [1]


def test_trajectory_equals_single_pose_solves():
    ex = tiso.load_example("spine2d-hardware")
    traj = ex.solve()
    for t in (0, 17, 49):  # batched or not, both are certified to tol = 1e-9
        sol = tiso.solve_inverse_statics(ex.robot, ex.poses[t], **ex.options)
        np.testing.assert_allclose(
            traj.force_densities[t], sol.force_densities, rtol=1e-9
        )


def test_rotation_matrix_pose_accepted():
    ex = tiso.load_example("spine3d-single")
    T = np.array([tiso.transform_from_pose(p) for p in ex.poses[0]])
    a = tiso.solve_inverse_statics(ex.robot, ex.poses[0], **ex.options)
    b = tiso.solve_inverse_statics(ex.robot, T, **ex.options)
    c = tiso.solve_inverse_statics(
        ex.robot, {"v1": ex.poses[0][0], "v2": T[1]}, **ex.options
    )
    np.testing.assert_allclose(a.force_densities, b.force_densities, rtol=1e-12)
    np.testing.assert_allclose(a.force_densities, c.force_densities, rtol=1e-12)


def test_anchored_bodies_may_be_left_out_of_a_mapping():
    robot = hanging_bar(0.3)
    a = tiso.solve_inverse_statics(robot, ZERO_2D, objective="2-norm")
    b = tiso.solve_inverse_statics(robot, {"bar": [0, 0, 0]}, objective="2-norm")
    np.testing.assert_allclose(a.tensions, b.tensions, rtol=1e-15)
    with pytest.raises(tiso.ModelError, match=r"no pose for bodies \['bar'\]"):
        tiso.solve_inverse_statics(robot, {"frame": [0, 0, 0]}, objective="2-norm")


def test_short_reprs():
    ex = tiso.load_example("spine2d-hardware")
    traj = ex.solve()
    assert repr(traj).startswith(
        "TrajectorySolution(50 poses, 4 cables, status {'optimal': 50}"
    )
    one = tiso.solve_trajectory(ex.robot, ex.poses[:1], **ex.options)
    assert repr(one).startswith("TrajectorySolution(1 pose, 4 cables")
    assert repr(traj.solutions[0]).startswith(
        "StaticsSolution(status='optimal', 4 cables"
    )
    assert repr(traj.solutions[0].problem).startswith(
        "StaticsProblem(4 cables, 3 equilibrium rows"
    )
    assert repr(ex.robot) == (
        "Robot('spine2d-hardware', 2D, 2 bodies (1 anchored), 7 nodes, 4 cables)"
    )
    assert repr(ex).startswith(
        "Example('spine2d-hardware', 50 poses of Robot('spine2d-hardware', 2D,"
    )
    assert repr(ex).endswith(", timed, calibration pose)")
    big = tiso.load_example("quadruped-bending")
    assert repr(big.robot) == (
        "Robot('quadruped-bending', 3D, 5 bodies, 37 nodes, 32 cables, 4 pinned nodes)"
    )
    assert len(repr(big)) < 300
    import dataclasses

    limits = {**big.options, "max_tension": np.full(32, 50.0)}
    shown = repr(dataclasses.replace(big, options=limits))
    assert shown.endswith("'max_tension': <array (32,)>})") and "\n" not in shown


def test_nan_in_min_rest_length_leaves_that_cable_free():
    robot = _particle_pair()
    sol = tiso.solve_inverse_statics(robot, ZERO_2D, min_rest_length=[0.995, np.nan])
    assert sol.active_bounds == ("min_rest_length", "")
    assert np.isinf(sol.problem.upper[1])


def test_active_bounds_are_judged_relative_to_the_bound():
    """A cable 1e-6 (relative) above its bound is not reported as at the bound."""
    robot = _particle_pair()
    q0 = G / 5  # 2-norm answer of the short cable with no bound
    free = tiso.solve_inverse_statics(
        robot, ZERO_2D, objective="2-norm", min_force_density=[q0 * (1 - 1e-6), 0]
    )
    assert free.active_bounds == ("", "")
    held = tiso.solve_inverse_statics(
        robot, ZERO_2D, objective="2-norm", min_force_density=[q0 * (1 + 1e-6), 0]
    )
    assert held.active_bounds == ("min_force_density", "")
    assert held.bound_multipliers[0] < 0 and free.bound_multipliers[0] == pytest.approx(
        0, abs=1e-12
    )


def test_progress_bar_only_when_asked_or_on_a_terminal(capsys):
    ex = tiso.load_example("spine2d-hardware")
    ex.solve(progress=True)
    assert "pose" in capsys.readouterr().err  # tqdm's bar, e.g. "50/50 [..., pose/s]"
    ex.solve(progress=None)  # stderr is not a terminal under pytest
    ex.solve()
    assert capsys.readouterr().err == ""


def test_a_bar_of_two_nodes_in_3d_solves_on_every_backend():
    # a bar has no moment about its own line: one of its rows depends on the
    # others, which made DAQP report infeasible and HiGHS's presolve fail
    ex = tiso.load(Path(__file__).parent / "data" / "bar-prism.toml")
    for solver in ("daqp", "clarabel"):
        sol = tiso.solve_inverse_statics(ex.robot, ex.poses[0], solver=solver)
        assert sol.success
    sparse = tiso.solve_inverse_statics(ex.robot, ex.poses[0], sparse=True)
    np.testing.assert_allclose(sparse.tensions, sol.tensions, rtol=1e-7, atol=1e-9)
    report = tiso.check_robot(ex)
    assert all(b.full_rank == 5 and b.rank == 5 for b in report.bodies)


def test_an_infeasible_bar_pose_is_explained_by_its_cables():
    ex = tiso.load(Path(__file__).parent / "data" / "bar-prism.toml")
    with pytest.raises(tiso.InfeasibleError) as err:
        tiso.solve_inverse_statics(ex.robot, ex.poses[0], min_force_density=5.0)
    assert err.value.kind == "min_force_density"  # not "equilibrium"
    assert "top0" in str(err.value)


def test_a_cable_at_a_zero_lower_bound_is_exactly_at_it():
    # a backend's answer may be a rounding error below a bound of 0; the
    # certificate puts it on the bound where that moves no row by more than
    # tol/10 of its terms (a zero bound's own size says nothing)
    ex = tiso.load(Path(__file__).parent / "data" / "bar-prism.toml")
    for sparse in (False, True):
        sol = tiso.solve_inverse_statics(ex.robot, ex.poses[0], sparse=sparse)
        at = [i for i, a in enumerate(sol.active_bounds) if a == "min_force_density"]
        assert len(at) == 6
        assert np.all(sol.force_densities[at] == 0.0)
        assert np.all(sol.force_densities >= 0.0)


def test_import_tiso_loads_the_solver_only_and_every_name_resolves():
    # what solving does not need is imported when a name of it is first read
    code = (
        "import sys, tiso\n"
        "late = ('tiso.actuation', 'tiso.check', 'tiso.forward', 'tiso.plot',"
        " 'tiso.report', 'tiso.sweeps', 'tiso.verify', 'tiso.audit', 'tiso.mjcf',"
        " 'tiso.cli', 'tiso.files', 'numba', 'matplotlib', 'scipy.optimize', 'dask')\n"
        "print(sorted(m for m in late if m in sys.modules))\n"
        "mujoco_side = {'audit', 'mjcf', 'mjcf_import'}\n"
        "names = [n for n in tiso.__all__ if tiso._LAZY.get(n) not in mujoco_side]\n"
        "print([n for n in names if getattr(tiso, n, None) is None])\n"
        "print(tiso.verify.__name__, tiso.check_robot.__module__, tiso.io.__name__)\n"
        "print(callable(tiso.audit), 'plot' in dir(tiso))\n"  # (the function)
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    )
    assert out.stdout.split("\n")[:4] == [
        "[]",
        "[]",
        "tiso.verify tiso.check tiso.io",
        "True True",
    ]
