"""The compiled kernel equals the Python (DAQP) path, pose by pose.

``solve_trajectory(batch=True)`` (the default) and ``solve_inverse_statics``
(solver "auto") build, solve and certify each pose in the compiled kernel;
``batch=False`` and ``solver="daqp"`` take the Python path. Both must give
the same status for every pose and the same force densities to the
certificate's tolerance, including poses where the active bounds change and
poses that are infeasible.
"""

from __future__ import annotations

import copy
import dataclasses
import pickle
import threading
import warnings
from typing import Any

import numpy as np
import pytest

import tiso
from test_properties import DIMS, SEEDS, make_case, perturbed_trajectory
from tiso import _compiled, _kernel, statics, trajectory
from tiso.robots.chain import chain_example

RTOL = 1e-9


def rel_diff(a: np.ndarray, b: np.ndarray) -> float:
    """Largest difference relative to the largest entry of the reference."""
    return float(np.abs(a - b).max() / max(np.abs(b).max(), 1e-300))


def resample(poses: np.ndarray, T: int) -> np.ndarray:
    """T poses interpolated linearly along a trajectory's pose vectors."""
    s = np.linspace(0, len(poses) - 1, T)
    i = np.minimum(s.astype(int), len(poses) - 2)
    w = (s - i)[:, None, None]
    return (1 - w) * poses[i] + w * poses[i + 1]


def assert_same(fast: tiso.TrajectorySolution, slow: tiso.TrajectorySolution) -> None:
    assert fast.status == slow.status
    for t, st in enumerate(slow.status):
        if st == "optimal":
            assert rel_diff(fast.force_densities[t], slow.force_densities[t]) <= RTOL
            assert fast.active_bounds[t] == slow.active_bounds[t], t
        else:
            assert np.isnan(fast.force_densities[t]).all()
            assert fast.messages[t] == slow.messages[t]


@pytest.mark.parametrize("name", tiso.EXAMPLE_NAMES)
def test_examples_batched_equals_single_pose(name: str) -> None:
    ex = tiso.load_example(name)
    poses = resample(ex.poses, 60) if ex.num_poses > 1 else ex.poses
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", tiso.ReactionsNotUniqueWarning)
        fast = tiso.solve_trajectory(ex.robot, poses, batch=True, **ex.options)
        slow = tiso.solve_trajectory(ex.robot, poses, batch=False, **ex.options)
    assert_same(fast, slow)
    assert fast.success
    if ex.num_poses > 1:  # the batch did the work, not the fallback
        solvers = [fast.solutions[t].solver for t in range(len(poses))]
        assert solvers.count(_compiled.SOLVER_NAME) >= len(poses) // 2


@pytest.mark.parametrize("pinned", [False, True])
@pytest.mark.parametrize("dim", DIMS)
@pytest.mark.parametrize("seed", SEEDS[:5])
def test_random_trajectories_with_changing_and_infeasible_poses(
    seed: int, dim: int, pinned: bool
) -> None:
    case = make_case(seed, dim, pinned)
    rng = np.random.default_rng([seed, dim, int(pinned), 11])
    poses = perturbed_trajectory(case, rng, T=40)
    # tension limits at the first pose's tensions: along the walk some
    # cables hit them (active set changes), some poses cannot be held
    first = tiso.solve_inverse_statics(case.robot, poses[0], **case.opts)
    opts = {
        **case.opts,
        "min_rest_length": np.zeros(case.robot.num_cables),
        "max_tension": np.maximum(first.tensions * 1.02, 1e-3),
    }
    fast = tiso.solve_trajectory(case.robot, poses, batch=True, **opts)
    slow = tiso.solve_trajectory(case.robot, poses, batch=False, **opts)
    assert_same(fast, slow)
    for t in range(len(poses)):  # and each against a fresh single-pose solve
        try:
            single = tiso.solve_inverse_statics(case.robot, poses[t], **opts)
        except tiso.InfeasibleError:
            assert fast.status[t] == "infeasible"
            continue
        assert rel_diff(fast.force_densities[t], single.force_densities) <= RTOL


def test_random_trajectories_exercise_changes_and_failures() -> None:
    """The cases above are not trivial: bounds change and some poses fail."""
    changes = failures = 0
    for seed in SEEDS[:5]:
        for dim in DIMS:
            case = make_case(seed, dim, False)
            rng = np.random.default_rng([seed, dim, 0, 11])
            poses = perturbed_trajectory(case, rng, T=40)
            first = tiso.solve_inverse_statics(case.robot, poses[0], **case.opts)
            traj = tiso.solve_trajectory(
                case.robot,
                poses,
                batch=True,
                **{
                    **case.opts,
                    "min_rest_length": np.zeros(case.robot.num_cables),
                    "max_tension": np.maximum(first.tensions * 1.02, 1e-3),
                },
            )
            ok = [t for t in range(40) if traj.status[t] == "optimal"]
            changes += len({traj.active_bounds[t] for t in ok}) > 1
            failures += len(traj.failed) > 0
    assert changes >= 3 and failures >= 2, (changes, failures)


def test_lazy_solutions_are_certified_solutions() -> None:
    ex = tiso.load_example("spine2d-bending")
    traj = ex.solve(batch=True)
    sol = traj.solutions[7]
    assert sol.solver == _compiled.SOLVER_NAME
    assert sol.relative_residual < 1e-12
    assert sol.active_bounds == traj.active_bounds[7]
    np.testing.assert_array_equal(sol.force_densities, traj.force_densities[7])
    single = tiso.solve_inverse_statics(ex.robot, ex.poses[7], **ex.options)
    assert rel_diff(sol.bound_multipliers, single.bound_multipliers) <= 1e-7
    assert sol.checks["stationarity"] <= 1e-6
    assert traj.solutions[7] is sol  # built once
    assert len(traj.solutions[2:5]) == 3 and len(list(traj.solutions)) == 20
    copy = pickle.loads(pickle.dumps(traj))  # a closure inside, pickled as a tuple
    assert isinstance(copy.solutions, tuple) and len(copy.solutions) == 20
    np.testing.assert_array_equal(
        copy.solutions[7].force_densities, sol.force_densities
    )


def test_workers_split_the_trajectory(monkeypatch: pytest.MonkeyPatch) -> None:
    ex = chain_example(4, dimension=2, num_poses=30)
    monkeypatch.setattr(trajectory, "MIN_POSES_PER_WORKER", 10)
    one = tiso.solve_trajectory(ex.robot, ex.poses, batch=True, **ex.options)
    two = tiso.solve_trajectory(ex.robot, ex.poses, batch=True, workers=2, **ex.options)
    assert_same(two, one)
    assert two.solutions[29].problem.num_cables == 16
    with pytest.raises(tiso.ModelError, match="`workers`"):
        tiso.solve_trajectory(ex.robot, ex.poses, workers=0)
    with pytest.raises(tiso.ModelError, match="`batch`"):
        tiso.solve_trajectory(ex.robot, ex.poses, batch="yes")


def test_the_kernel_is_the_default() -> None:
    ex = tiso.load_example("spine2d-hardware")
    traj = ex.solve()
    assert all(s.solver == _compiled.SOLVER_NAME for s in traj.solutions)
    slow = tiso.solve_trajectory(ex.robot, ex.poses, batch=False, **ex.options)
    assert all(s.solver == "daqp" for s in slow.solutions)
    sol = tiso.solve_inverse_statics(ex.robot, ex.poses[3], **ex.options)
    assert sol.solver == _compiled.SOLVER_NAME
    ref = tiso.solve_inverse_statics(ex.robot, ex.poses[3], solver="daqp", **ex.options)
    assert ref.solver == "daqp"
    assert rel_diff(sol.force_densities, ref.force_densities) <= RTOL


@pytest.mark.parametrize("name", ["quadruped-bending", "spine3d-straight"])
def test_batch_coordinates_equal_single_pose(name: str) -> None:
    ex = tiso.load_example(name)
    X = trajectory.batch_coordinates(ex.robot, np.asarray(ex.poses))
    for t, pose in enumerate(ex.poses):
        np.testing.assert_allclose(
            X[t], ex.robot.node_coordinates(pose), rtol=0, atol=1e-15
        )


@pytest.mark.parametrize("name", ["quadruped-bending", "spine2d-single"])
def test_batched_reactions_equal_single_pose(name: str) -> None:
    ex = tiso.load_example(name)
    X = trajectory.batch_coordinates(ex.robot, np.asarray(ex.poses))
    P = np.broadcast_to(statics.gravity_loads(ex.robot), X.shape).copy()
    R, ok, unique, _ = statics.reactions(ex.robot, X, P)
    assert ok.all()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", tiso.ReactionsNotUniqueWarning)
        for t in range(len(X)):
            R1, u1 = statics.pinned_reactions(ex.robot, X[t], P[t])
            np.testing.assert_allclose(R[t], R1, rtol=0, atol=1e-12 * np.abs(R1).max())
            assert unique[t] == u1


def test_a_wrong_guess_never_gives_a_wrong_answer() -> None:
    """Whatever the guess, a pose is either certified and right, or left unsolved."""
    ex = tiso.load_example("spine2d-bending")
    sols = [
        tiso.solve_inverse_statics(ex.robot, p, solver="daqp", **ex.options)
        for p in ex.poses
    ]
    exact = np.stack([s.force_densities for s in sols])
    plan = _compiled.plan_for(ex.robot, "energy", 0.5, 0.01, None, "body")
    assert plan is not None
    poses = np.asarray(ex.poses)
    X = np.empty((len(poses), ex.robot.num_nodes, 2))
    right = _compiled.guess_from(sols[10])
    rng = np.random.default_rng(3)
    solved = 0
    for k in range(20):  # the right guess with 0 to 7 entries changed at random
        for t in range(len(poses)):
            guess = right.copy()
            flip = rng.choice(guess.size, size=k % 8, replace=False)
            guess[flip] = rng.integers(-1, 2, size=flip.size)
            out, codes, _, _ = _compiled._run(
                plan, X[t : t + 1], _compiled._NONE, 1e-9, False,
                poses[t : t + 1], max_iterations=2, guess=guess,
            )  # fmt: skip
            if codes[0, plan.structure.s] == _kernel.OK:
                solved += 1
                assert rel_diff(out[0, : plan.structure.s], exact[t]) <= RTOL
            else:
                assert codes[0, plan.structure.s] == _kernel.UNSOLVED
    assert 0 < solved < 20 * len(poses)  # some guesses fit, some do not


@pytest.mark.parametrize("name", tiso.EXAMPLE_NAMES)
def test_single_pose_kernel_equals_python_path(name: str) -> None:
    ex = tiso.load_example(name)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", tiso.ReactionsNotUniqueWarning)
        for pose in ex.poses[:5]:
            fast = tiso.solve_inverse_statics(ex.robot, pose, **ex.options)
            slow = tiso.solve_inverse_statics(
                ex.robot, pose, solver="daqp", **ex.options
            )
            assert fast.solver == _compiled.SOLVER_NAME
            assert rel_diff(fast.force_densities, slow.force_densities) <= RTOL
            assert fast.active_bounds == slow.active_bounds
            for f in ("tensions", "cable_lengths", "rest_lengths"):
                a, b = getattr(fast, f), getattr(slow, f)
                size = float(np.abs(np.nan_to_num(b)).max())
                np.testing.assert_allclose(a, b, rtol=1e-8, atol=1e-9 * size)
            assert fast.relative_residual <= 1e-12
            assert set(fast.checks) == set(slow.checks)
            assert max(fast.checks.values()) <= 1e-6
            # the multipliers may differ (dependent active constraints), but
            # they satisfy the same stationarity
            P, Q = fast.problem, slow.problem
            R = P.weights * fast.force_densities
            stat = R + P.A_b.T @ fast.eq_multipliers + fast.bound_multipliers
            assert np.abs(stat).max() <= 1e-7 * max(np.abs(R).max(), 1.0)
            for f in ("A_b", "p_b", "weights", "lower", "upper", "lengths",
                      "coordinates", "loads"):  # fmt: skip
                np.testing.assert_allclose(
                    getattr(P, f), getattr(Q, f), rtol=1e-12, atol=1e-12
                )
            for f in ("upper_source", "objective", "reactions_unique", "row_labels",
                      "cable_names"):  # fmt: skip
                assert getattr(P, f) == getattr(Q, f), f
            assert (P.moment_points is None) == (Q.moment_points is None)


def test_kernel_solutions_have_every_field() -> None:
    ex = tiso.load_example("quadruped-bending")
    sol = tiso.solve_inverse_statics(ex.robot, ex.poses[0], **ex.options)
    assert sol.solver == _compiled.SOLVER_NAME
    # its arrays are views of one output row, each made when first read
    arrays = {"force_densities", "tensions", "rest_lengths", "cable_lengths"}
    arrays |= {"bound_multipliers", "eq_multipliers"}
    names = {f.name for f in dataclasses.fields(sol)}
    assert set(vars(sol)) == (names - arrays) | {"_row"}
    assert sol.tensions is sol.tensions
    np.testing.assert_allclose(sol.tensions, sol.force_densities * sol.cable_lengths)
    for name in arrays:
        assert getattr(sol, name).base is sol.force_densities.base
    assert set(vars(sol)) == names | {"_row"}
    assert sol.eq_multipliers.shape == (30,) and sol.bound_multipliers.shape == (32,)
    for name in ("tensions", "_row"):
        with pytest.raises(dataclasses.FrozenInstanceError):
            setattr(sol, name, None)
        with pytest.raises(dataclasses.FrozenInstanceError):
            delattr(sol, name)
    unread = tiso.solve_inverse_statics(ex.robot, ex.poses[1], **ex.options)
    for copied in (pickle.loads(pickle.dumps(unread)), copy.deepcopy(unread)):
        assert type(copied) is tiso.StaticsSolution
        assert set(vars(copied)) == names
        np.testing.assert_array_equal(copied.rest_lengths, unread.rest_lengths)
    replaced = dataclasses.replace(unread, iterations=99)
    assert replaced.iterations == 99
    np.testing.assert_array_equal(replaced.tensions, unread.tensions)
    # the problem is assembled when a field is first read, all fields at once
    problem = sol.problem
    assert isinstance(problem, tiso.StaticsProblem)
    assert set(vars(problem)) == {"_parts"}
    assert problem.loads is not None and problem.coordinates is not None
    assert set(vars(problem)) == {f.name for f in dataclasses.fields(problem)}
    with pytest.raises(dataclasses.FrozenInstanceError):
        sol.status = "x"  # type: ignore[misc]
    with pytest.raises(dataclasses.FrozenInstanceError):
        problem.objective = "x"  # type: ignore[misc]
    fresh = tiso.solve_inverse_statics(ex.robot, ex.poses[1], **ex.options).problem
    for name in ("note", "_parts", "A_b"):  # frozen as the Python path's, read or not
        with pytest.raises(dataclasses.FrozenInstanceError):
            setattr(fresh, name, None)
        with pytest.raises(dataclasses.FrozenInstanceError):
            delattr(fresh, name)
    assert fresh.A_b.shape == (30, 32)
    assert "active-set" in repr(sol) and sol.success and sol.objective_value > 0


def test_a_pose_just_inside_its_limits_stays_on_the_kernel() -> None:
    # from a review: a feasible pose whose Newton steps go slowly (the same
    # free set, the residual not halving) for a while before they converge
    ex = tiso.load_example("particle-box")
    f = [13.30040824056443, 58.61025693426017, 12.774763721218909, 6.495746713805517,
         6.870519101772338, 9.855919430257366, 10.29179035407026, 8.507747786366942]  # fmt: skip
    opts = {"objective": "2-norm", "min_force_density": 0.0, "max_tension": f}
    _compiled.forget(ex.robot)
    sol = tiso.solve_inverse_statics(ex.robot, ex.poses[0], **opts)
    ref = tiso.solve_inverse_statics(ex.robot, ex.poses[0], solver="daqp", **opts)
    assert sol.solver == _compiled.SOLVER_NAME
    q_ref = ref.force_densities
    np.testing.assert_allclose(
        sol.force_densities, q_ref, rtol=0, atol=1e-9 * np.abs(q_ref).max()
    )
    assert sol.active_bounds == ref.active_bounds


def test_kernel_problems_read_by_threads_at_once_see_every_field() -> None:
    ex = tiso.load_example("quadruped-bending")
    problems = [
        tiso.solve_inverse_statics(ex.robot, pose, **ex.options).problem
        for pose in ex.poses
    ]
    names = [f.name for f in dataclasses.fields(tiso.StaticsProblem)]
    errors: list[BaseException] = []
    start = threading.Barrier(4)

    def read(offset: int) -> None:
        start.wait()
        try:
            for P in problems:
                for name in names[offset:] + names[:offset]:
                    getattr(P, name)
        except BaseException as err:  # noqa: BLE001 - reported below
            errors.append(err)

    threads = [threading.Thread(target=read, args=(k,)) for k in range(4)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert errors == []
    assert all("_parts" not in vars(P) for P in problems)


@pytest.mark.parametrize("how", ["pickle", "copy", "deepcopy", "replace", "repr"])
def test_kernel_problems_before_their_first_read_act_as_problems(how: str) -> None:
    # every way of taking a problem apart or copying it sees every field,
    # equal to those of the Python path's problem for the same pose
    ex = tiso.load_example("spine2d-bending")
    pose = ex.poses[3]
    ref = tiso.build_inverse_statics(ex.robot, pose, **ex.options)
    problem = tiso.solve_inverse_statics(ex.robot, pose, **ex.options).problem
    assert set(vars(problem)) == {"_parts"}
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
    else:
        assert "16 cables" in repr(problem)
        got = problem
    for f in dataclasses.fields(ref):
        a, b = getattr(got, f.name), getattr(ref, f.name)
        if f.name in ("build_time", "objective"):
            continue
        if isinstance(b, np.ndarray):
            np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12, err_msg=f.name)
        else:
            assert a == b, f.name
    # and a solve of it gives the same answer
    again = tiso.solve_problem(got)
    np.testing.assert_allclose(
        again.force_densities,
        tiso.solve_problem(ref).force_densities,
        rtol=1e-9,
    )


def test_kernel_takes_every_pose_form_and_keeps_the_errors() -> None:
    ex = tiso.load_example("spine3d-straight")
    robot, pose = ex.robot, np.asarray(ex.poses[0])
    ref = tiso.solve_inverse_statics(robot, pose, solver="daqp", **ex.options)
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
        sol = tiso.solve_inverse_statics(robot, form, **ex.options)
        assert sol.solver == _compiled.SOLVER_NAME
        assert rel_diff(sol.force_densities, ref.force_densities) <= 1e-7
    bad = pose.copy()
    bad[1, 0] = np.nan
    with pytest.raises(tiso.ModelError, match="finite"):
        tiso.solve_inverse_statics(robot, bad, **ex.options)
    with pytest.raises(tiso.ModelError, match="shape"):
        tiso.solve_inverse_statics(robot, pose[:2], **ex.options)
    with pytest.raises(tiso.ModelError, match="`tol`"):
        tiso.solve_inverse_statics(robot, pose, tol=0.1, **ex.options)
    with pytest.raises(tiso.ModelError, match="`time_limit`"):
        tiso.solve_inverse_statics(robot, pose, time_limit=-1, **ex.options)
    with pytest.raises(tiso.ModelError, match="min_force_density"):
        tiso.solve_inverse_statics(robot, pose, min_force_density=-1.0)
    n, d = robot.num_nodes, robot.dimension
    push = np.zeros((n, d))
    push[-1, 2] = 0.5
    sol = tiso.solve_inverse_statics(robot, pose, external_forces=push, **ex.options)
    ref = tiso.solve_inverse_statics(
        robot, pose, external_forces=push, solver="daqp", **ex.options
    )
    assert sol.solver == _compiled.SOLVER_NAME
    assert rel_diff(sol.force_densities, ref.force_densities) <= RTOL


def test_infeasible_single_pose_raises_the_python_paths_error() -> None:
    ex = tiso.load_example("spine2d-hardware")
    opts = dict(ex.options, max_tension=1.0)
    with pytest.raises(tiso.InfeasibleError) as fast:
        tiso.solve_inverse_statics(ex.robot, ex.poses[0], **opts)
    with pytest.raises(tiso.InfeasibleError) as slow:
        tiso.solve_inverse_statics(ex.robot, ex.poses[0], solver="daqp", **opts)
    assert str(fast.value) == str(slow.value)
    assert fast.value.kind == slow.value.kind


def test_plans_are_cached_and_remember_the_active_bounds() -> None:
    ex = tiso.load_example("quadruped-bending")
    o = ex.options
    a = _compiled.plan_for(
        ex.robot, o["objective"], o["min_force_density"], None, None, "body"
    )
    b = _compiled.plan_for(
        ex.robot, o["objective"], o["min_force_density"], None, None, "body"
    )
    c = _compiled.plan_for(
        ex.robot, o["objective"], np.full(32, 25.0), None, None, "body"
    )
    d = _compiled.plan_for(
        ex.robot, o["objective"], np.full(32, 25.0), None, None, "body"
    )
    assert a is b and c is d and a is not c
    assert a is not None and a.kappa.flags.writeable is False
    tiso.solve_inverse_statics(ex.robot, ex.poses[4], **o)
    sol = tiso.solve_inverse_statics(ex.robot, ex.poses[4], **o)
    assert sol.iterations == 1  # started from the previous call's bounds
    w = _compiled.plan_for(
        ex.robot, np.ones((32, 32)) + np.eye(32), 25.0, None, None, "body"
    )
    assert w is None  # a full weight matrix: the Python path


def test_batched_trajectory_warns_about_reactions_and_checks_options() -> None:
    """Even with pose 0 invalid: non-unique reactions warn, bad options raise."""
    ex = tiso.load_example("spine2d-single")
    poses = np.repeat(ex.poses, 150, axis=0)
    poses[:, 1, 2] += np.linspace(0, 0.2, 150)
    poses[0, 1] = poses[0, 0]  # zero-length cables
    with pytest.warns(tiso.ReactionsNotUniqueWarning, match="not unique in 149 poses"):
        traj = tiso.solve_trajectory(ex.robot, poses, batch=True, **ex.options)
    assert traj.status[0] == "invalid" and traj.status.count("optimal") == 149
    with pytest.raises(tiso.ModelError, match="`objective` weights must have shape"):
        tiso.solve_trajectory(ex.robot, poses, batch=True, objective=np.ones(3))


# ---- from a review of the kernel path: each of these once went wrong


def test_an_option_object_changed_in_place_is_read_again() -> None:
    class Limit:
        def __init__(self, v: np.ndarray) -> None:
            self.v = v

        def __array__(self, dtype: Any = None, copy: Any = None) -> np.ndarray:
            return np.asarray(self.v, dtype=dtype)

    ex = tiso.load_example("spine2d-bending")
    lim = Limit(np.full(16, 0.5))
    tiso.solve_inverse_statics(ex.robot, ex.poses[5], min_force_density=lim)
    lim.v[:] = 5.0
    sol = tiso.solve_inverse_statics(ex.robot, ex.poses[5], min_force_density=lim)
    assert sol.force_densities.min() >= 5.0 - 1e-9
    np.testing.assert_array_equal(sol.problem.min_force_density, 5.0)


def test_overflow_is_an_error_not_an_answer() -> None:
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
    pose = [[0, 0, 0], [0, 0, 0]]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # numpy's, on the Python path
        with pytest.raises(tiso.ModelError) as fast:
            tiso.solve_inverse_statics(robot, pose, objective="2-norm")
        with pytest.raises(tiso.ModelError) as slow:
            tiso.solve_inverse_statics(robot, pose, objective="2-norm", solver="daqp")
    assert str(fast.value) == str(slow.value)


def test_editing_a_trajectory_does_not_change_its_solutions() -> None:
    ex = tiso.load_example("spine2d-bending")
    traj = ex.solve()
    q5 = traj.force_densities[5].copy()
    traj.force_densities[5] *= 2
    traj.node_coordinates[5] += 1.0
    sol = traj.solutions[5]
    np.testing.assert_array_equal(sol.force_densities, q5)
    assert sol.relative_residual < 1e-12


def test_a_degenerate_first_pose_does_not_keep_later_poses_off_the_kernel() -> None:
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
    o = dict(objective="2-norm", min_force_density=0.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:  # concurrent lines of action: rank 2
            tiso.solve_inverse_statics(robot, [[0, 0, 0], [0, 0, 0]], **o)
        except tiso.InfeasibleError:
            pass
    poses = [[[0, 0, 0], [0.01 * k, 0.02, 0.05 * k]] for k in range(1, 6)]
    sols = [tiso.solve_inverse_statics(robot, p, **o) for p in poses]
    assert sols[-1].solver == _compiled.SOLVER_NAME


def test_many_option_sets_stay_on_the_kernel_and_bounded() -> None:
    ex = tiso.load_example("spine2d-hardware")
    for k in range(_compiled.MAX_PLANS + 8):
        c = np.full(4, 0.5 + 0.01 * k)
        sol = tiso.solve_inverse_statics(
            ex.robot, ex.poses[0], **dict(ex.options, min_force_density=c)
        )
        assert sol.solver == _compiled.SOLVER_NAME
        assert sol.force_densities.min() >= c[0] - 1e-9
    st = _compiled._structures(ex.robot)["body"]
    assert len(st.plans) <= _compiled.MAX_PLANS


def test_a_loose_tolerance_still_solves_to_rounding() -> None:
    ex = tiso.load_example("spine3d-straight")
    rng = np.random.default_rng(0)
    poses = np.asarray(ex.poses[0]) + 1e-7 * rng.standard_normal((50, 5, 6))
    o = dict(objective="2-norm", min_force_density=3.0, tol=1e-7)
    fast = tiso.solve_trajectory(ex.robot, poses, **o)
    slow = tiso.solve_trajectory(ex.robot, poses, batch=False, **o)
    assert fast.success and slow.success
    assert rel_diff(fast.force_densities, slow.force_densities) <= 1e-10


def test_with_two_bad_arguments_the_python_paths_error_is_raised() -> None:
    ex = tiso.load_example("spine2d-bending")
    bad = np.array(ex.poses[0], dtype=float)
    bad[1, 0] = np.nan
    for kwargs in (dict(min_force_density=-1.0), dict(tol=5.0), dict(time_limit=-1)):
        with pytest.raises(tiso.ModelError) as fast:
            tiso.solve_inverse_statics(ex.robot, bad, **kwargs)
        with pytest.raises(tiso.ModelError) as slow:
            tiso.solve_inverse_statics(ex.robot, bad, solver="daqp", **kwargs)
        assert str(fast.value) == str(slow.value)


def test_reactions_warning_counts_poses_left_to_the_python_path() -> None:
    ex = tiso.load_example("spine2d-single")
    poses = np.repeat(ex.poses, 20, axis=0)
    with pytest.warns(tiso.ReactionsNotUniqueWarning, match="not unique in 20 poses"):
        traj = tiso.solve_trajectory(
            ex.robot, poses, **dict(ex.options, max_tension=1e-3)
        )
    assert traj.status.count("infeasible") == 20


def test_batch_coordinates_checks_its_input() -> None:
    ex = tiso.load_example("spine3d-straight")
    with pytest.raises(tiso.ModelError, match="shape"):
        trajectory.batch_coordinates(ex.robot, np.zeros((4, 5, 3)))
    with pytest.raises(tiso.ModelError, match="shape"):
        trajectory.batch_coordinates(ex.robot, np.zeros((4, 2, 6)))


def test_kernel_problems_own_writable_arrays() -> None:
    ex = tiso.load_example("spine2d-bending")
    a = tiso.solve_inverse_statics(ex.robot, ex.poses[0], **ex.options)
    b = tiso.solve_inverse_statics(ex.robot, ex.poses[1], **ex.options)
    for f in (
        "min_force_density",
        "min_rest_length",
        "max_tension",
        "stiffness",
        "A_b",
    ):
        x, y = getattr(a.problem, f), getattr(b.problem, f)
        assert x.flags.writeable and not np.shares_memory(x, y), f
    assert not np.shares_memory(a.force_densities, b.force_densities)


def test_warm_start_false_starts_every_pose_cold() -> None:
    ex = tiso.load_example("quadruped-bending")
    traj = tiso.solve_trajectory(ex.robot, ex.poses, warm_start=False, **ex.options)
    for t in (0, 5, 11):
        _compiled.forget(ex.robot)
        cold = tiso.solve_inverse_statics(ex.robot, ex.poses[t], **ex.options)
        assert traj.solutions[t].iterations == cold.iterations


def test_the_kernel_checks_the_size_of_its_work_space() -> None:
    ex = tiso.load_example("quadruped-bending")
    sol = tiso.solve_inverse_statics(ex.robot, ex.poses[0], **ex.options)
    plan = _compiled.plan_for(ex.robot, *(ex.options.get(k) for k in (
        "objective", "min_force_density", "min_rest_length", "max_tension"
    )), "body")  # fmt: skip
    assert plan is not None and plan.packing is not None
    st = plan.structure
    kept, packed, nbytes, _ = plan.packing
    need = _kernel.work_bytes(plan.ints, kept)
    assert need == nbytes > 0

    def run(size: int) -> np.ndarray:
        buf = np.empty(st.buffer_size)
        codes = np.empty(st.codes_shape, dtype=np.int8)
        work = np.full(size, 255, dtype=np.uint8)  # (it is zeroed inside)
        _kernel.solve_pose(
            ex.poses[0], _compiled._NO_LOADS, packed, plan.floats,
            np.zeros(st.s, dtype=np.int8), 1e-9, buf, codes, work,
        )  # fmt: skip
        assert codes[0, st.s] == _kernel.OK
        return buf[: st.s]

    np.testing.assert_array_equal(run(need), sol.force_densities)
    with pytest.raises(ValueError, match="work buffer too small"):
        run(need - 1)


def test_threads_solving_one_robot_at_once_get_every_pose_right() -> None:
    ex = tiso.load_example("quadruped-bending")
    poses = resample(ex.poses, 200)
    ref = [tiso.solve_inverse_statics(ex.robot, p, **ex.options) for p in poses]
    results: dict[int, list[np.ndarray]] = {}
    start = threading.Barrier(4)

    def solve(k: int) -> None:
        start.wait()
        order = range(len(poses))[::-1] if k % 2 else range(len(poses))
        got = [np.empty(0)] * len(poses)
        for t in order:
            sol = tiso.solve_inverse_statics(ex.robot, poses[t], **ex.options)
            got[t] = sol.force_densities
        results[k] = got

    threads = [threading.Thread(target=solve, args=(k,)) for k in range(4)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert sorted(results) == [0, 1, 2, 3]
    for got in results.values():
        for q, r in zip(got, ref, strict=True):
            assert rel_diff(q, r.force_densities) <= RTOL


def test_threads_meeting_a_fresh_robot_and_an_invalid_pose_get_every_pose_right() -> (
    None
):
    # before the robot has its independent rows, an invalid pose packs every
    # row for its call; the others pack the independent ones: each call must
    # use its own packing's work space
    ex = tiso.load_example("quadruped-bending")
    poses = resample(ex.poses, 40)
    ref = [tiso.solve_inverse_statics(ex.robot, p, **ex.options) for p in poses]
    bad = poses[0].copy()
    bad[1, 0] = np.nan  # (not assembled)
    options = ex.options
    errors: list[BaseException] = []
    for _ in range(20):
        fresh = tiso.load_example("quadruped-bending")  # (no rows chosen yet)
        start = threading.Barrier(3)

        def solve(k: int, robot: tiso.Robot, start: threading.Barrier) -> None:
            start.wait()
            try:
                for t in range(len(poses)):
                    if k == 0 and t % 4 == 0:
                        with pytest.raises(tiso.ModelError):
                            tiso.solve_inverse_statics(robot, bad, **options)
                    sol = tiso.solve_inverse_statics(robot, poses[t], **options)
                    assert rel_diff(sol.force_densities, ref[t].force_densities) <= RTOL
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
