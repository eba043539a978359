"""The paper's matrices, poses, generators and reactions against the original's helpers."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import tiso
from tiso import generators, statics
from tiso.robots import quadruped, spine_2d


def _coords(frame, state, p):
    a = np.asarray(frame, float).T
    state = np.asarray(state, float).reshape(-1, p)
    return np.hstack(
        [
            (a @ tiso.transform_from_pose(s)[:-1, :-1].T + s[: a.shape[1]]).T
            for s in state
        ]
    )


def test_coordinates_2d(core_cases):
    c = core_cases["getCoord_2d"]
    np.testing.assert_allclose(
        _coords(c["localFrame"], c["state"], 3), c["out"], atol=1e-15
    )


def test_coordinates_3d_zyx_convention(core_cases):
    c = core_cases["getCoord_3d"]
    np.testing.assert_allclose(
        _coords(c["localFrame"], c["state"], 6), c["out"], atol=1e-15
    )


def test_euler_round_trip():
    rng = np.random.default_rng(0)
    for _ in range(50):
        angles = rng.uniform([-np.pi, -1.5, -np.pi], [np.pi, 1.5, np.pi])
        R = tiso.matrix_from_euler_zyx(angles)
        np.testing.assert_allclose(tiso.euler_zyx_from_matrix(R), angles, atol=1e-12)
        pose = np.r_[rng.normal(size=3), angles]
        np.testing.assert_allclose(
            tiso.pose_from_transform(tiso.transform_from_pose(pose)), pose, atol=1e-12
        )
    # one matrix, and many: the same entries (one formula, the kernel's)
    many = rng.uniform(-np.pi, np.pi, (4, 2, 3))
    R = tiso.rotations.matrices_from_euler_zyx(many)
    assert R.shape == (4, 2, 3, 3)
    np.testing.assert_array_equal(R[3, 1], tiso.matrix_from_euler_zyx(many[3, 1]))
    np.testing.assert_allclose(
        R @ np.swapaxes(R, -1, -2), np.broadcast_to(np.eye(3), R.shape), atol=1e-15
    )
    for bad in ([0.1, 0.2], [[0.1, 0.2, 0.3]]):
        with pytest.raises(ValueError, match="shape"):
            tiso.matrix_from_euler_zyx(bad)


def test_equilibrium_and_moment_arm_matrices(core_cases):
    c = core_cases["get_A"]
    X = np.column_stack([c["x"], c["y"], c["z"]])
    C = np.array(c["C"], float)
    np.testing.assert_allclose(statics.equilibrium_matrix(C, X), c["out"], atol=1e-15)
    np.testing.assert_allclose(
        statics.moment_arm_matrix(X), core_cases["getB_3d"]["out"], atol=1e-15
    )
    ell = np.linalg.norm((C @ X)[: core_cases["getLen_3d"]["s"]], axis=1)
    np.testing.assert_allclose(ell, core_cases["getLen_3d"]["out"], atol=1e-15)
    # the older get_Ab: K A H and K B A H with eta = n / b
    K_tilde, K = statics.compounding_matrix([5, 5], 3)
    A = statics.equilibrium_matrix(C, X) @ statics.bar_removal_matrix(8, 8)
    Ab = np.vstack([K @ A, K @ statics.moment_arm_matrix(X) @ A])
    np.testing.assert_allclose(Ab, core_cases["get_Ab"]["out"], atol=1e-14)


def test_compounding_and_bar_removal(core_cases):
    c = core_cases["get_Kb"]
    K_tilde, K = statics.compounding_matrix(c["eta"], c["d"])
    np.testing.assert_array_equal(K_tilde, c["Kb"])
    np.testing.assert_array_equal(K, c["K"])
    h = core_cases["get_H"]
    np.testing.assert_array_equal(statics.bar_removal_matrix(h["s"], h["r"]), h["out"])


def test_connectivity_of_spine_chain(core_cases):
    robot = spine_2d.build(2, anchor_first=False)
    np.testing.assert_array_equal(
        statics.connectivity_matrix(robot), core_cases["get_C_2d_spine_b2"]["out"]
    )
    C3 = statics.connectivity_matrix(spine_2d.build(3, anchor_first=False))
    np.testing.assert_array_equal(C3[:8], core_cases["get_C_2d_spine_b3_noRb"]["out"])


def test_energy_weights_are_the_originals(core_cases):
    for key in ("getObj_PE", "getObj_PE_vec"):
        c = core_cases[key]
        ell, kappa = (
            np.asarray(c["len"], float),
            np.broadcast_to(np.asarray(c["kappa"], float), (c["s"],)),
        )
        from tiso.kernel import ENERGY, cable_weight

        w = cable_weight(ell, kappa, ENERGY, 0.0)
        np.testing.assert_allclose(np.diag(w), c["out"], rtol=1e-14)


@pytest.mark.parametrize(
    "key, call",
    [
        (
            "trajBendMultiBody_2d",
            lambda c: generators.bend_chain_2d(
                c["translation0"],
                c["rotation0"],
                c["minSweep"],
                c["maxSweep"],
                c["rotAxisPt"],
                c["numPts"],
                c["b"],
            ),
        ),
        (
            "trajBend2b_2d",
            lambda c: generators.bend_two_bodies_2d(
                c["translation0"],
                c["rotation0"],
                c["minSweep"],
                c["maxSweep"],
                c["rotAxisPt"],
                c["numPts"],
            ),
        ),
        (
            "trajArcX_MultiStep_3d",
            lambda c: generators.arc_x_steps_3d(
                c["x0"], c["xf"], c["h_t0"], c["h_tT"], c["b"], c["numPts"]
            ),
        ),
    ],
)
def test_trajectory_generators(core_cases, key, call):
    c = core_cases[key]
    out = np.asarray(c["out"], float)  # (states, T)
    got = call(c)
    np.testing.assert_allclose(got.reshape(got.shape[0], -1).T, out, atol=1e-14)


@pytest.mark.parametrize(
    "key", ["trajArcX_3d", "trajArcX_3d_h0", "trajArcX_3d_x0nonzero"]
)
def test_arc_generator_with_original_quirks(core_cases, key):
    c = core_cases[key]
    got = generators.arc_x_3d(c["x0"], c["xf"], c["h"], c["b"])
    np.testing.assert_allclose(got.reshape(-1), c["out"], atol=1e-14)


def test_straight_chain_generator(core_cases):
    c = core_cases["trajStraightMultiBody_3d"]
    got = generators.straight_chain_3d(c["translation"], c["rotation"], c["b"])
    np.testing.assert_allclose(got.reshape(-1), c["out"], atol=1e-15)


def test_direct_assembly_equals_paper_products():
    """The solver's assembly (the pose kernel, moments about the origin) is
    the paper's K W_f (B) A H."""
    for ex in tiso.list_examples():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", tiso.ReactionsNotUniqueWarning)
            for pose in ex.poses[:3]:
                M = tiso.statics_matrices(ex.robot, pose)
                problem = tiso.build_inverse_statics(
                    ex.robot, pose, objective="2-norm", moment_reference="origin"
                )
                np.testing.assert_allclose(problem.A_b, M.A_b, atol=1e-13)
                np.testing.assert_allclose(problem.p_b, M.p_b, atol=1e-13)


def test_moment_about_body_points_is_row_equivalent():
    ex = tiso.load_example("spine2d-bending")
    kw = ex.options
    a = tiso.build_inverse_statics(
        ex.robot, ex.poses[5], **kw, moment_reference="origin"
    )
    b = tiso.build_inverse_statics(ex.robot, ex.poses[5], **kw, moment_reference="body")
    assert not np.allclose(a.A_b, b.A_b)
    qa = tiso.solve_problem(a).force_densities
    qb = tiso.solve_problem(b).force_densities
    np.testing.assert_allclose(qa, qb, rtol=1e-10)
    # same row space
    assert np.linalg.matrix_rank(np.vstack([a.A_b, b.A_b])) == np.linalg.matrix_rank(
        a.A_b
    )


@pytest.mark.parametrize("key", ["belka_rxn_pose1", "belka_rxn_pose20"])
def test_quadruped_reactions(core_cases, key):
    c = core_cases[key]
    X = np.column_stack([c["x"], c["y"], c["z"]])
    robot = quadruped.build()
    pins = np.flatnonzero(c["pinned"])
    np.testing.assert_array_equal(np.sort(robot.pinned_nodes), pins)
    P = statics.gravity_loads(robot)
    np.testing.assert_allclose(P[:, 2], -np.asarray(c["m"]) * c["g"])
    # symmetric, frictionless: unique
    R, unique = statics.pinned_reactions(robot, X, P)
    ref = c["getFrictionlessRxnSymmetric_3d"]
    assert unique
    np.testing.assert_allclose(
        R, np.column_stack([ref["rx"], ref["ry"], ref["rz"]]), atol=1e-12
    )
    # frictionless without symmetry: not unique -> minimum norm (Octave's answer), with a warning
    loose = tiso.Robot(
        robot.bodies, robot.cables, pinned=list(robot.pinned), frictionless=True
    )
    with pytest.warns(tiso.ReactionsNotUniqueWarning, match="minimum-norm"):
        R2, unique2 = statics.pinned_reactions(loose, X, P)
    assert not unique2
    ref2 = c["getFrictionlessRxn_3d_octave_minnorm"]
    order = np.argsort(loose.pinned_nodes)
    np.testing.assert_allclose(
        R2[loose.pinned_nodes[order], 2], ref2["rz_v"], atol=1e-10
    )
    # with friction allowed, minimum norm (get_reaction_forces_3d under Octave)
    free = tiso.Robot(robot.bodies, robot.cables, pinned=list(robot.pinned))
    with pytest.warns(tiso.ReactionsNotUniqueWarning):
        R3, _ = statics.pinned_reactions(free, X, P)
    ref3 = c["get_reaction_forces_3d_octave_minnorm"]
    np.testing.assert_allclose(
        R3, np.column_stack([ref3["px"], ref3["py"], ref3["pz"]]), atol=1e-10
    )


def test_planar_reactions_minimum_norm(core_cases):
    c = core_cases["getRxn2d_horizSpineExample_2d"]
    X = np.column_stack([c["x"], c["y"]])
    robot = tiso.load_example("spine2d-single").robot
    with pytest.warns(tiso.ReactionsNotUniqueWarning):
        R, unique = statics.pinned_reactions(robot, X, statics.gravity_loads(robot))
    assert not unique
    np.testing.assert_allclose(
        R, np.column_stack([c["px_octave_minnorm"], c["py_octave_minnorm"]]), atol=1e-12
    )


def test_unbalanceable_pins_raise():
    """A single pin cannot hold a body whose weight is off the pin."""
    box = tiso.Body("box", {"a": (0.0, 0.0), "b": (1.0, 0.0)}, masses={"b": 1.0})
    other = tiso.Body("other", {"c": (0.0, 1.0), "d": (1.0, 1.0)})
    robot = tiso.Robot(
        [box, other],
        [tiso.Cable("k", "box.a", "other.c")],
        pinned=["box.a"],
        frictionless=True,
    )
    with pytest.raises(tiso.InfeasibleError, match="pinned nodes") as err:
        tiso.build_inverse_statics(robot, [[0, 0, 0], [0, 0, 0]], objective="2-norm")
    assert err.value.kind == "reactions"
