"""The batched trajectory path equals the single-pose path, pose by pose.

``solve_trajectory(batch=True)`` (the default for long trajectories) assembles every pose at once
and solves them with a batched active-set method; ``batch=False`` solves and
certifies each pose on its own. Both must give the same status for every
pose and the same force densities to the certificate's tolerance, including
poses where the active bounds change and poses that are infeasible.
"""

from __future__ import annotations

import pickle
import warnings

import numpy as np
import pytest

import tiso
from test_properties import DIMS, SEEDS, make_case, perturbed_trajectory
from tiso import _batch, statics, trajectory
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
        assert solvers.count("batch-active-set") >= len(poses) // 2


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
    assert sol.solver == "batch-active-set"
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


def test_batching_is_the_default_for_long_trajectories() -> None:
    ex = tiso.load_example("spine2d-hardware")
    short = ex.solve()
    long = tiso.solve_trajectory(ex.robot, resample(ex.poses, 120), **ex.options)
    assert all(s.solver != "batch-active-set" for s in short.solutions)
    assert sum(s.solver == "batch-active-set" for s in long.solutions) > 100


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
    probs = [tiso.build_inverse_statics(ex.robot, p, **ex.options) for p in ex.poses]
    A = np.stack([p.A_b for p in probs])
    stack = [np.stack([getattr(p, k) for p in probs]) for k in ("p_b", "weights")]
    lo = np.stack([p.lower for p in probs])
    up = np.stack([p.upper for p in probs])
    sols = [tiso.solve_problem(p) for p in probs]
    exact = np.stack([s.force_densities for s in sols])
    right = np.sign(sols[10].bound_multipliers).astype(int)
    right[np.abs(sols[10].bound_multipliers) < 1e-9] = 0
    rng = np.random.default_rng(3)
    solved = 0
    for k in range(20):  # the right guess with 0 to 7 entries changed at random
        guess = right.copy()
        flip = rng.choice(guess.size, size=k % 8, replace=False)
        guess[flip] = rng.integers(-1, 2, size=flip.size)
        res = _batch.solve_batch(A, *stack, lo, up, guess=guess, max_iterations=2)
        solved += int(res.solved.sum())
        for t in np.flatnonzero(res.solved):
            assert rel_diff(res.x[t], exact[t]) <= RTOL
        assert np.isnan(res.x[~res.solved]).all()
    assert 0 < solved < 20 * len(probs)  # some guesses fit, some do not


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
