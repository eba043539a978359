"""Numbers that numpy would take but tiso must not (issue 15, items 14 and 15).

A tolerance the certificate cannot honour, a NaN meant as "no bound", a
complex pose, a mass written as a string or a boolean, forces on a body
that holds itself: each is refused with an error naming the argument (or,
for the forces, a warning naming the nodes), never solved as something else.
"""

from __future__ import annotations

import pickle
import warnings

import numpy as np
import pytest

import tiso
import tiso.solve
from tiso.plan import plan_for

NAN = float("nan")


@pytest.fixture(scope="module")
def hanging() -> tiso.Example:
    return tiso.load_example("particle-fourcable")


# ----------------------------------------------------------------- tolerance
@pytest.mark.parametrize("name", tiso.EXAMPLE_NAMES)
def test_every_example_is_certified_at_the_smallest_tol(name: str) -> None:
    """The range `tol` accepts is one the solver honours: every pose of
    every example at its floor."""
    ex = tiso.load_example(name)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", tiso.ReactionsNotUniqueWarning)
        sol = tiso.solve_trajectory(
            ex.robot, ex.poses, tol=tiso.solve.TOL_MIN, compiled=False, **ex.options
        )
    assert list(sol.status) == ["optimal"] * ex.num_poses
    assert np.all(sol.equilibrium_residuals <= 1e-9)  # N, N m


@pytest.mark.parametrize("tol", [1e-13, 1e-19, 0.0, 2e-4])
def test_a_tol_outside_the_range_is_refused_naming_the_range(tol: float) -> None:
    ex = tiso.load_example("spine2d-single")
    with pytest.raises(
        tiso.ModelError, match=r"`tol` must be a number in \[1e-12, 1e-4\]"
    ):
        tiso.solve_inverse_statics(ex.robot, ex.poses[0], tol=tol, **ex.options)
    with pytest.raises(tiso.ModelError, match=r"`tol` must be a number in \[1e-12"):
        tiso.solve_trajectory(ex.robot, ex.poses, tol=tol, **ex.options)


def test_an_unreachable_tol_says_which_tol_is_reached(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Below rounding no answer passes: a SolverError (not an infeasible
    pose) that says to which tolerance the best answer was certified."""
    monkeypatch.setattr(tiso.solve, "TOL_MIN", 1e-30)
    ex = tiso.load_example("quadruped-bending")
    with pytest.raises(tiso.SolverError, match=r"pass tol >= 1e-1[0-6]\b") as err:
        tiso.solve_inverse_statics(
            ex.robot, ex.poses[3], tol=1e-19, compiled=False, **ex.options
        )
    assert "not to tol=1e-19" in str(err.value)


def test_unsolved_message_names_the_reached_tol() -> None:
    text = tiso.solve.unsolved_message(
        ["daqp: answer failed verification"], 3e-13, 1e-14
    )
    assert text.endswith("pass tol >= 1e-12")
    assert "3.0e-13" in text
    bare = tiso.solve.unsolved_message(["sparse: no convergence"], float("inf"), 1e-9)
    assert "pass tol" not in bare and "sparse: no convergence" in bare


# ----------------------------------------------------------------- NaN bounds
def test_a_scalar_nan_min_rest_length_is_refused(hanging: tiso.Example) -> None:
    with pytest.raises(
        tiso.ModelError, match=r"`min_rest_length` must be a number or None"
    ):
        tiso.solve_inverse_statics(hanging.robot, hanging.poses[0], min_rest_length=NAN)
    with pytest.raises(tiso.ModelError, match=r"`min_rest_length`"):
        tiso.solve_trajectory(hanging.robot, hanging.poses, min_rest_length=NAN)


def test_nan_inside_a_min_rest_length_array_leaves_that_cable_unbounded(
    hanging: tiso.Example,
) -> None:
    robot = hanging.robot
    stiff = [c.stiffness is not None for c in robot.cables]
    if not all(stiff):
        pytest.skip("the example has cables without stiffness")
    u = np.full(robot.num_cables, NAN)
    sol = tiso.solve_inverse_statics(robot, hanging.poses[0], min_rest_length=u)
    free = tiso.solve_inverse_statics(robot, hanging.poses[0])
    np.testing.assert_allclose(sol.force_densities, free.force_densities, rtol=1e-12)


# ----------------------------------------------------------------- complex
@pytest.mark.parametrize("compiled", [False, True])
def test_a_complex_pose_is_refused(hanging: tiso.Example, compiled: bool) -> None:
    pose = np.asarray(hanging.poses[0])
    for given in (pose + 0j, (pose + 1e-3j).tolist()):
        with pytest.raises(tiso.ModelError, match=r"`pose` must be real numbers"):
            tiso.solve_inverse_statics(
                hanging.robot, given, compiled=compiled, **hanging.options
            )


def test_a_complex_entry_of_a_pose_mapping_is_refused() -> None:
    ex = tiso.load_example("spine2d-single")
    free = [b.name for b in ex.robot.bodies]
    pose = {name: np.asarray(p) for name, p in zip(free, ex.poses[0], strict=True)}
    pose[free[1]] = pose[free[1]] + 1j
    with pytest.raises(
        tiso.ModelError, match=rf"`pose` of body '{free[1]}' must be real"
    ):
        tiso.solve_inverse_statics(ex.robot, pose, **ex.options)


def test_complex_trajectories_forces_and_bounds_are_refused(
    hanging: tiso.Example,
) -> None:
    robot, poses = hanging.robot, np.asarray(hanging.poses)
    with pytest.raises(tiso.ModelError, match=r"`poses` must be real numbers"):
        tiso.solve_trajectory(robot, poses + 0j)
    forces = np.zeros((robot.num_nodes, robot.dimension), dtype=complex)
    with pytest.raises(tiso.ModelError, match=r"`external_forces` must be real"):
        tiso.solve_inverse_statics(robot, poses[0], external_forces=forces)
    with pytest.raises(tiso.ModelError, match=r"`min_force_density` must be real"):
        tiso.solve_inverse_statics(robot, poses[0], min_force_density=1 + 0j)


def test_strings_and_booleans_are_not_poses(hanging: tiso.Example) -> None:
    pose = np.asarray(hanging.poses[0])
    with pytest.raises(tiso.ModelError, match=r"`pose` must be numbers"):
        tiso.solve_inverse_statics(hanging.robot, pose.astype(str))
    with pytest.raises(tiso.ModelError, match=r"`pose` must be numbers"):
        tiso.solve_inverse_statics(hanging.robot, np.ones(pose.shape, dtype=bool))


# ----------------------------------------------------------------- masses
@pytest.mark.parametrize("mass", ["2", True, np.True_, 2 + 0j, b"2"])
def test_a_mass_must_be_a_number(mass: object) -> None:
    with pytest.raises(tiso.ModelError, match=r"body 'b': mass must be a number, got"):
        tiso.Body("b", {"a": (0.0, 0.0)}, mass=mass)  # type: ignore[arg-type]
    with pytest.raises(tiso.ModelError, match=r"mass of node 'a' must be a number"):
        tiso.Body("b", {"a": (0.0, 0.0)}, masses={"a": mass})  # type: ignore[dict-item]


@pytest.mark.parametrize("stiffness", ["100", False])
def test_a_stiffness_must_be_a_number(stiffness: object) -> None:
    with pytest.raises(tiso.ModelError, match=r"stiffness must be a number, got"):
        tiso.Cable("c", "f.a", "b.a", stiffness=stiffness)  # type: ignore[arg-type]


@pytest.mark.parametrize("mass", [2, 2.5, np.float64(2.0), np.int64(3)])
def test_real_masses_of_any_numeric_type_are_taken(mass: object) -> None:
    body = tiso.Body("b", {"a": (0.0, 0.0), "c": (1.0, 0.0)}, mass=mass)  # type: ignore[arg-type]
    assert body.node_masses.sum() == pytest.approx(float(mass))  # type: ignore[arg-type]


# ----------------------------------------------------------------- anchored loads
def _anchored_node(robot: tiso.Robot) -> tuple[int, str]:
    k = 0
    for body in robot.bodies:
        if body.anchored:
            return k, f"{body.name}.{body.node_names[0]}"
        k += len(body.node_names)
    raise AssertionError("no anchored body")


def test_loads_on_an_anchored_body_warn_naming_the_nodes(hanging: tiso.Example) -> None:
    robot = hanging.robot
    _, name = _anchored_node(robot)
    load = np.zeros(robot.dimension)
    load[-1] = -5.0
    with pytest.warns(tiso.LoadIgnoredWarning, match=rf"`loads`.*\['{name}'\]"):
        tiso.Robot(list(robot.bodies), list(robot.cables), loads={name: load})


@pytest.mark.parametrize("compiled", [False, True])
def test_external_forces_on_an_anchored_body_warn(
    hanging: tiso.Example, compiled: bool
) -> None:
    robot = hanging.robot
    j, name = _anchored_node(robot)
    forces = np.zeros((robot.num_nodes, robot.dimension))
    forces[j, -1] = -5.0
    with pytest.warns(tiso.LoadIgnoredWarning, match=rf"\['{name}'\]"):
        loaded = tiso.solve_inverse_statics(
            robot,
            hanging.poses[0],
            external_forces=forces,
            compiled=compiled,
            **hanging.options,
        )
    plain = tiso.solve_inverse_statics(robot, hanging.poses[0], **hanging.options)
    np.testing.assert_allclose(
        loaded.force_densities, plain.force_densities, rtol=1e-12
    )
    per_pose = np.zeros((len(hanging.poses), *forces.shape))
    per_pose[-1] = forces
    with pytest.warns(tiso.LoadIgnoredWarning, match=rf"\['{name}'\]"):
        tiso.solve_trajectory(robot, hanging.poses, external_forces=per_pose)


def test_forces_on_free_bodies_do_not_warn(hanging: tiso.Example) -> None:
    robot = hanging.robot
    forces = np.zeros((robot.num_nodes, robot.dimension))
    forces[0, 0] = 0.1  # node 0 is on the particle, a free body
    with warnings.catch_warnings():
        warnings.simplefilter("error", tiso.LoadIgnoredWarning)
        tiso.solve_inverse_statics(robot, hanging.poses[0], external_forces=forces)


# ----------------------------------------------------------------- plans
def test_a_plan_sent_to_a_worker_carries_no_work_space(hanging: tiso.Example) -> None:
    """A worker gets the plan's fields only, and makes its arrays (read-only,
    as the parent's: one compiled signature) itself."""
    plan = plan_for(hanging.robot)
    plan.scratch.append((np.zeros(10**5), np.zeros(1, dtype=bool)))
    plan.notes["x"] = "cached"
    copy = pickle.loads(pickle.dumps(plan))
    assert copy.scratch == [] and copy.notes == {}
    assert copy.SI == plan.SI
    for mine, theirs in zip(plan.arrays, copy.arrays, strict=True):
        assert not theirs.flags.writeable and not mine.flags.writeable
        np.testing.assert_array_equal(mine, theirs)
    plan.scratch.clear()
