"""What a solve returns (tiso.solution, tiso.problem): complete, frozen,
copyable and picklable, whichever route made it.

A StaticsSolution and its StaticsProblem are frozen dataclasses with
every field set; a TrajectorySolution builds each pose's solution (and an
infeasible pose's message) when first read, and pickles or copies as if
every one were built.
"""

from __future__ import annotations

import copy
import dataclasses
import pickle
import threading

import numpy as np
import pytest

import tiso
from helpers import rel_diff


def assert_same_problem(got: tiso.StaticsProblem, ref: tiso.StaticsProblem) -> None:
    for f in dataclasses.fields(ref):
        a, b = getattr(got, f.name), getattr(ref, f.name)
        if f.name == "build_time":
            continue
        if isinstance(b, np.ndarray):
            np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12, err_msg=f.name)
        else:
            assert a == b, f.name


# --------------------------------------------------------------------------- one pose
@pytest.mark.parametrize("solver", ["auto", "active-set", "clarabel"])
def test_solutions_have_every_field_and_are_frozen(solver: str) -> None:
    ex = tiso.load_example("quadruped-bending")
    sol = tiso.solve_inverse_statics(ex.robot, ex.poses[0], solver=solver, **ex.options)
    names = {f.name for f in dataclasses.fields(sol)}
    assert set(vars(sol)) == names
    assert sol.solver == {"auto": "daqp"}.get(solver, solver)
    np.testing.assert_allclose(sol.tensions, sol.force_densities * sol.cable_lengths)
    assert sol.eq_multipliers.shape == (30,) and sol.bound_multipliers.shape == (32,)
    for f in ("force_densities", "tensions", "cable_lengths", "rest_lengths"):
        assert getattr(sol, f).shape == (32,), f
    assert len(sol.active_bounds) == 32 and sol.cable_names == ex.robot.cable_names
    assert set(sol.checks) == {"equality_residual", "bound_violation", "stationarity"}
    for name in ("tensions", "status", "problem"):
        with pytest.raises(dataclasses.FrozenInstanceError):
            setattr(sol, name, None)
        with pytest.raises(dataclasses.FrozenInstanceError):
            delattr(sol, name)
    with pytest.raises(dataclasses.FrozenInstanceError):
        sol.problem.objective = "x"  # type: ignore[misc]
    assert sol.success and sol.status == "optimal" and sol.objective_value > 0
    assert f"solver={sol.solver!r}" in repr(sol) and "32 cables" in repr(sol)
    assert "StaticsProblem(32 cables, 30 equilibrium rows" in repr(sol.problem)


@pytest.mark.parametrize("how", ["pickle", "copy", "deepcopy", "replace"])
def test_solutions_copy_and_pickle_whole(how: str) -> None:
    ex = tiso.load_example("spine2d-bending")
    sol = tiso.solve_inverse_statics(ex.robot, ex.poses[3], **ex.options)
    if how == "pickle":
        got = pickle.loads(pickle.dumps(sol))
    elif how == "copy":
        got = copy.copy(sol)
    elif how == "deepcopy":
        got = copy.deepcopy(sol)
    else:
        got = dataclasses.replace(sol, iterations=99)
        assert got.iterations == 99
    assert type(got) is tiso.StaticsSolution
    for f in dataclasses.fields(sol):
        a, b = getattr(got, f.name), getattr(sol, f.name)
        if isinstance(b, np.ndarray):
            np.testing.assert_array_equal(a, b, err_msg=f.name)
        elif f.name == "problem":
            assert_same_problem(a, b)
        elif f.name != "iterations":
            assert a == b, f.name
    if how in ("pickle", "deepcopy"):
        assert not np.shares_memory(got.force_densities, sol.force_densities)


@pytest.mark.parametrize("how", ["pickle", "copy", "deepcopy", "replace", "repr"])
@pytest.mark.parametrize("route", ["default", "batched", "pose-by-pose"])
def test_the_problem_of_a_solution_is_the_built_problem(how: str, route: str) -> None:
    """Whichever route solved a pose, its solution's problem (copied,
    pickled, replaced or not) has every field of build_inverse_statics's."""
    ex = tiso.load_example("spine2d-bending")
    pose = ex.poses[3]
    ref = tiso.build_inverse_statics(ex.robot, pose, **ex.options)
    if route == "default":
        problem = tiso.solve_inverse_statics(ex.robot, pose, **ex.options).problem
    else:
        traj = tiso.solve_trajectory(
            ex.robot, ex.poses, batch=route == "batched", **ex.options
        )
        problem = traj.solutions[3].problem
    if how == "pickle":
        got = pickle.loads(pickle.dumps(problem))
        assert type(got) is tiso.StaticsProblem
    elif how == "copy":
        got = copy.copy(problem)
    elif how == "deepcopy":
        got = copy.deepcopy(problem)
    elif how == "replace":
        got = dataclasses.replace(problem, objective="custom")
        assert got.objective == "custom"
        got = dataclasses.replace(got, objective=ref.objective)
    else:
        assert "16 cables" in repr(problem)
        got = problem
    assert_same_problem(got, ref)
    # and a solve of it gives the same answer
    again = tiso.solve_problem(got)
    np.testing.assert_allclose(
        again.force_densities, tiso.solve_problem(ref).force_densities, rtol=1e-12
    )


def test_solutions_own_writable_arrays() -> None:
    ex = tiso.load_example("spine2d-bending")
    a = tiso.solve_inverse_statics(ex.robot, ex.poses[0], **ex.options)
    b = tiso.solve_inverse_statics(ex.robot, ex.poses[1], **ex.options)
    traj = ex.solve()
    c, d = traj.solutions[0], traj.solutions[1]
    for x, y in ((a, b), (c, d), (a, c)):
        for f in (
            "min_force_density",
            "min_rest_length",
            "max_tension",
            "stiffness",
            "A_b",
            "p_b",
            "lower",
            "upper",
        ):
            u, v = getattr(x.problem, f), getattr(y.problem, f)
            assert u.flags.writeable and not np.shares_memory(u, v), f
        assert not np.shares_memory(x.force_densities, y.force_densities)
    # writing into one problem changes no other, nor the next solve
    a.problem.stiffness[:] = 1.0
    again = tiso.solve_inverse_statics(ex.robot, ex.poses[0], **ex.options)
    np.testing.assert_array_equal(again.problem.stiffness, b.problem.stiffness)
    np.testing.assert_array_equal(again.force_densities, a.force_densities)


# --------------------------------------------------------------------------- trajectories
def test_lazy_solutions_are_certified_solutions() -> None:
    ex = tiso.load_example("spine2d-bending")
    traj = ex.solve()
    sol = traj.solutions[7]
    assert sol.solver == "daqp"
    assert sol.relative_residual < 1e-12
    assert max(sol.checks.values()) <= 1e-9
    assert sol.active_bounds == traj.active_bounds[7]
    np.testing.assert_array_equal(sol.force_densities, traj.force_densities[7])
    np.testing.assert_array_equal(sol.tensions, traj.tensions[7])
    np.testing.assert_array_equal(sol.rest_lengths, traj.rest_lengths[7])
    single = tiso.solve_inverse_statics(ex.robot, ex.poses[7], **ex.options)
    assert rel_diff(sol.force_densities, single.force_densities) <= 1e-12
    assert rel_diff(sol.bound_multipliers, single.bound_multipliers) <= 1e-7
    assert traj.solutions[7] is sol  # built once
    assert len(traj.solutions[2:5]) == 3 and len(list(traj.solutions)) == 20
    assert traj.solutions[-1] is traj.solutions[19]
    with pytest.raises(IndexError):
        traj.solutions[20]


@pytest.mark.parametrize("how", ["pickle", "deepcopy", "copy"])
def test_trajectory_solutions_pickle_and_copy_whole(how: str) -> None:
    """Lazy parts (solutions, an infeasible pose's message) are built for
    the copy, which is a plain TrajectorySolution of tuples."""
    ex = tiso.load_example("spine2d-hardware")
    poses = np.asarray(ex.poses)[:12]
    free = tiso.solve_trajectory(ex.robot, poses, **ex.options)
    limit = float(np.median(free.tensions.max(axis=1)))
    traj = tiso.solve_trajectory(
        ex.robot, poses, **{**ex.options, "max_tension": limit}
    )
    assert 0 < len(traj.failed) < len(poses)
    if how == "pickle":
        got = pickle.loads(pickle.dumps(traj))
    elif how == "deepcopy":
        got = copy.deepcopy(traj)
    else:
        got = copy.copy(traj)
    assert type(got) is tiso.TrajectorySolution
    assert got.status == traj.status and list(got.messages) == list(traj.messages)
    assert len(got.solutions) == len(poses)
    if how != "copy":
        assert isinstance(got.solutions, tuple) and isinstance(got.messages, tuple)
    for t in range(len(poses)):
        if traj.status[t] == "optimal":
            np.testing.assert_array_equal(
                got.solutions[t].force_densities, traj.solutions[t].force_densities
            )
        else:
            assert got.solutions[t] is None
            assert "maximum tension cannot be met" in got.messages[t]
    np.testing.assert_array_equal(got.force_densities, traj.force_densities)


def test_editing_a_trajectory_does_not_change_its_solutions() -> None:
    ex = tiso.load_example("spine2d-bending")
    traj = ex.solve()
    q5 = traj.force_densities[5].copy()
    traj.force_densities[5] *= 2
    traj.node_coordinates[5] += 1.0
    sol = traj.solutions[5]
    np.testing.assert_array_equal(sol.force_densities, q5)
    assert sol.relative_residual < 1e-12
    np.testing.assert_allclose(
        sol.problem.coordinates, ex.robot.node_coordinates(ex.poses[5]), atol=1e-15
    )


def test_threads_reading_one_trajectory_at_once_see_every_solution() -> None:
    ex = tiso.load_example("quadruped-bending")
    traj = ex.solve()
    ref = [
        tiso.solve_inverse_statics(ex.robot, p, **ex.options).force_densities
        for p in ex.poses
    ]
    names = [f.name for f in dataclasses.fields(tiso.StaticsProblem)]
    errors: list[BaseException] = []
    seen: dict[int, list[tiso.StaticsSolution]] = {}
    start = threading.Barrier(4)

    def read(k: int) -> None:
        start.wait()
        try:
            order = range(20)[::-1] if k % 2 else range(20)
            got = []
            for t in order:
                sol = traj.solutions[t]
                assert sol is not None
                for name in names[k:] + names[:k]:
                    getattr(sol.problem, name)
                got.append(sol)
                assert rel_diff(sol.force_densities, ref[t]) <= 1e-12
            seen[k] = got
        except BaseException as err:  # noqa: BLE001 - reported below
            errors.append(err)

    threads = [threading.Thread(target=read, args=(k,)) for k in range(4)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert errors == []
    assert sorted(seen) == [0, 1, 2, 3]
    # what is read afterwards is one solution per pose
    assert all(traj.solutions[t] is traj.solutions[t] for t in range(20))


def test_retractions_are_calibration_lengths_less_rest_lengths() -> None:
    ex = tiso.load_example("spine2d-bending")
    traj = ex.solve()
    l0 = traj.cable_lengths[0]
    np.testing.assert_allclose(traj.retractions(l0), l0[None] - traj.rest_lengths)
    with pytest.raises(tiso.ModelError, match="calibration_lengths"):
        traj.retractions(l0[:3])
    assert "20 poses" in repr(traj) and "16 cables" in repr(traj)
