"""Trajectories (tiso.trajectory): the batched pass equals pose by pose.

``solve_trajectory`` formulates and certifies every pose on the kernel's
lanes (DAQP per pose, each from the previous pose's active bounds) and
leaves the poses it does not certify to the single-pose loop;
``batch=False`` takes every pose through that loop. Both must give the
same status, force densities, active bounds and messages, on poses where
the active bounds change and on poses that fail; and the counts in the
warnings must not depend on the route. (The compiled route is compared in
test_kernel.py.)
"""

from __future__ import annotations

import os
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import tiso
from helpers import rel_diff, resample
from test_properties import DIMS, SEEDS, make_case, perturbed_trajectory
from tiso import trajectory, workers
from tiso.plan import plan_for
from tiso.robots.chain import chain_example

RTOL = 1e-9


def assert_same(fast: tiso.TrajectorySolution, slow: tiso.TrajectorySolution) -> None:
    assert fast.status == slow.status
    for t, st in enumerate(slow.status):
        if st == "optimal":
            assert rel_diff(fast.force_densities[t], slow.force_densities[t]) <= RTOL
            assert fast.active_bounds[t] == slow.active_bounds[t], t
        else:
            assert np.isnan(fast.force_densities[t]).all()
            assert fast.messages[t] == slow.messages[t]


class Calls:
    """Count the poses the batched pass leaves to the single-pose loop."""

    def __init__(self, mp: pytest.MonkeyPatch) -> None:
        self.count = 0
        real = trajectory._solve_one

        def spy(*args: Any, **kwargs: Any) -> Any:
            self.count += 1
            return real(*args, **kwargs)

        mp.setattr(trajectory, "_solve_one", spy)


@pytest.mark.filterwarnings("ignore::tiso.ReactionsNotUniqueWarning")
@pytest.mark.parametrize("name", tiso.EXAMPLE_NAMES)
def test_examples_batched_equal_pose_by_pose(
    name: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    ex = tiso.load_example(name)
    poses = resample(np.asarray(ex.poses), 60) if ex.num_poses > 1 else ex.poses
    calls = Calls(monkeypatch)
    fast = tiso.solve_trajectory(ex.robot, poses, batch=True, **ex.options)
    assert calls.count == 0  # the batch did the work, not the fallback
    slow = tiso.solve_trajectory(ex.robot, poses, batch=False, **ex.options)
    assert calls.count == len(poses)
    assert_same(fast, slow)
    assert fast.success
    assert {fast.solutions[t].solver for t in range(len(poses))} == {"daqp"}
    assert {slow.solutions[t].solver for t in range(len(poses))} == {"daqp"}


def walk_options(case: Any, poses: np.ndarray) -> dict[str, Any]:
    """Tension limits at the first pose's tensions (2% looser): along the
    walk some cables hit them (the active bounds change), some poses cannot
    be held."""
    first = tiso.solve_inverse_statics(case.robot, poses[0], **case.opts)
    return {
        **case.opts,
        "min_rest_length": np.zeros(case.robot.num_cables),
        "max_tension": np.maximum(first.tensions * 1.02, 1e-3),
    }


@pytest.mark.parametrize("pinned", [False, True])
@pytest.mark.parametrize("dim", DIMS)
@pytest.mark.parametrize("seed", SEEDS[:5])
def test_random_trajectories_with_changing_and_infeasible_poses(
    seed: int, dim: int, pinned: bool
) -> None:
    case = make_case(seed, dim, pinned)
    rng = np.random.default_rng([seed, dim, int(pinned), 11])
    poses = perturbed_trajectory(case, rng, T=40)
    opts = walk_options(case, poses)
    fast = tiso.solve_trajectory(case.robot, poses, batch=True, **opts)
    slow = tiso.solve_trajectory(case.robot, poses, batch=False, **opts)
    cold = tiso.solve_trajectory(case.robot, poses, warm_start=False, **opts)
    assert_same(fast, slow)
    assert_same(cold, slow)
    for t in range(len(poses)):  # and each against a fresh single-pose solve
        try:
            single = tiso.solve_inverse_statics(case.robot, poses[t], **opts)
        except tiso.InfeasibleError as err:
            assert fast.status[t] == "infeasible"
            assert fast.messages[t] == str(err)
            continue
        assert rel_diff(fast.force_densities[t], single.force_densities) <= RTOL
        assert fast.active_bounds[t] == single.active_bounds


def test_random_trajectories_exercise_changes_and_failures() -> None:
    """The cases above are not trivial: bounds change and some poses fail."""
    changes = failures = 0
    for seed in SEEDS[:5]:
        for dim in DIMS:
            case = make_case(seed, dim, False)
            rng = np.random.default_rng([seed, dim, 0, 11])
            poses = perturbed_trajectory(case, rng, T=40)
            traj = tiso.solve_trajectory(
                case.robot, poses, batch=True, **walk_options(case, poses)
            )
            ok = [t for t in range(40) if traj.status[t] == "optimal"]
            changes += len({traj.active_bounds[t] for t in ok}) > 1
            failures += len(traj.failed) > 0
    assert changes >= 3 and failures >= 2, (changes, failures)


@pytest.mark.parametrize(
    ("name", "limit"), [("spine2d-hardware", 1.0), ("quadruped-bending", 7.1)]
)
def test_infeasible_poses_are_proven_in_the_batch(
    name: str, limit: float, monkeypatch: pytest.MonkeyPatch
) -> None:
    """DAQP says "infeasible" without a proof; the kernel's Newton method on
    the batch's lanes gives one (a Farkas certificate; the tension limits
    here are above every cable's lower bound, so the bounds do not cross),
    so no pose goes to the single-pose loop and its diagnosis LP until a
    message is read, and the messages are the single-pose ones."""
    from tiso import kernel

    ex = tiso.load_example(name)
    poses = np.asarray(ex.poses)[:12]
    opts = {**ex.options, "max_tension": limit}
    single, lanes = [], []
    real_single, real_kernel = trajectory.solve_pose, kernel.solve_pose
    monkeypatch.setattr(
        trajectory,
        "solve_pose",
        lambda *a, **k: single.append(1) or real_single(*a, **k),
    )
    monkeypatch.setattr(
        kernel, "solve_pose", lambda *a, **k: lanes.append(1) or real_kernel(*a, **k)
    )
    traj = tiso.solve_trajectory(ex.robot, poses, **opts)
    assert single == [] and len(lanes) >= 1  # (the lanes' Newton method ran)
    assert traj.status == ("infeasible",) * 12
    for t in (0, 11):
        with pytest.raises(tiso.InfeasibleError) as err:
            tiso.solve_inverse_statics(ex.robot, poses[t], **opts)
        assert traj.messages[t] == str(err.value)
        assert not traj.messages[t].startswith("bounds conflict")


@pytest.mark.parametrize("compiled", [None, True])
def test_a_pose_whose_unlimited_cables_stay_free_is_proven_by_a_step(
    compiled: bool | None, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A prism whose hanging and guy cables may pull 2 N and its other
    cables any amount: its dual iterates grow with the unlimited cables' A^T z
    positive (their bound infinite), so no iterate is a Farkas proof, and
    each pose went on to the single-pose loop and its LPs (57 ms a pose on
    the lanes); a Newton step proves it (kernel.farkas of the step), and the
    messages are the single-pose ones."""
    import dataclasses

    from tiso import kernel

    ex = tiso.from_mjcf(Path(__file__).parent / "data" / "mjcf" / "prism.xml")
    cables = [
        dataclasses.replace(
            c, max_tension=2.0 if c.name.startswith(("hang", "guy")) else None
        )
        for c in ex.robot.cables
    ]
    robot = dataclasses.replace(ex.robot, cables=cables)
    poses = np.repeat(np.asarray(ex.poses)[:1], 3, axis=0)
    single: list[int] = []
    real = trajectory.solve_pose
    monkeypatch.setattr(
        trajectory, "solve_pose", lambda *a, **k: single.append(1) or real(*a, **k)
    )
    traj = tiso.solve_trajectory(robot, poses, **ex.options, compiled=compiled)
    assert traj.status == ("infeasible",) * 3 and single == []
    with pytest.raises(tiso.InfeasibleError) as err:
        tiso.solve_inverse_statics(robot, poses[0], **ex.options)
    assert traj.messages[0] == str(err.value)
    assert "maximum tension cannot be met" in traj.messages[0]
    # without the step's proof, the single-pose loop: what the test guards
    monkeypatch.setattr(kernel, "STEP_PROOF", np.inf)
    tiso.solve_trajectory(robot, poses, **ex.options)
    assert len(single) >= 3  # (each pose at least once)


def test_workers_none_means_the_cores_this_process_may_use(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """workers=None counts the cores of the process's affinity (a container
    or taskset may give fewer than the machine has), not the machine's."""
    import os

    if not hasattr(os, "sched_getaffinity"):
        pytest.skip("no CPU affinity on this system")
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {3})
    monkeypatch.setattr(os, "cpu_count", lambda: 64)
    assert workers.check_workers(None) == 1
    assert workers.check_workers(5) == 5


class _Bar:
    """A progress bar that records its steps."""

    def __init__(self, total: int, progress: Any) -> None:
        self.total, self.steps, self.closed = total, [], False
        self.mininterval = 0.1  # (tqdm's default)
        _BARS.append(self)

    def update(self, n: int) -> None:
        self.steps.append(n)

    def close(self) -> None:
        self.closed = True


_BARS: list[_Bar] = []


def test_workers_split_the_trajectory(monkeypatch: pytest.MonkeyPatch) -> None:
    ex = chain_example(4, dimension=2, num_poses=30)
    monkeypatch.setattr(trajectory, "MIN_POSES_PER_WORKER", 10)
    one = tiso.solve_trajectory(ex.robot, ex.poses, batch=True, **ex.options)
    monkeypatch.setattr(trajectory, "progress_bar", _Bar)
    _BARS.clear()
    two = tiso.solve_trajectory(
        ex.robot, ex.poses, batch=True, workers=2, progress=True, **ex.options
    )
    # the bar steps by each part as it ends, to the whole trajectory
    [bar] = _BARS
    assert bar.total == 30 and sorted(bar.steps) == [15, 15] and bar.closed
    assert bar.mininterval == 0.0  # (each part's step drawn as it ends)
    assert_same(two, one)
    assert two.solutions[29].problem.num_cables == 16
    np.testing.assert_array_equal(two.force_densities, one.force_densities)
    with pytest.raises(tiso.ModelError, match="`workers`"):
        tiso.solve_trajectory(ex.robot, ex.poses, workers=0)
    with pytest.raises(tiso.ModelError, match="`batch`"):
        tiso.solve_trajectory(ex.robot, ex.poses, batch="yes")


def test_workers_report_infeasible_poses_with_their_index(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    ex = tiso.load_example("spine2d-hardware")
    poses = np.asarray(ex.poses)[:20]
    monkeypatch.setattr(trajectory, "MIN_POSES_PER_WORKER", 10)
    opts = {**ex.options, "max_tension": 1.0}
    one = tiso.solve_trajectory(ex.robot, poses, **opts)
    two = tiso.solve_trajectory(ex.robot, poses, workers=2, **opts)
    assert two.status == one.status == ("infeasible",) * 20
    assert list(two.messages) == list(one.messages)
    with pytest.raises(tiso.TrajectoryError) as err:
        tiso.solve_trajectory(ex.robot, poses, workers=2, strict=True, **opts)
    assert err.value.failed == list(range(20))
    assert "pose 0: maximum tension cannot be met" in str(err.value)


@pytest.mark.parametrize(
    "name", ["quadruped-bending", "spine3d-straight", "spine2d-bending"]
)
def test_batch_coordinates_equal_single_pose(name: str) -> None:
    """The kernel's coordinates on lanes against the model's own, from
    each pose's transforms (an independent route), in 2D and 3D."""
    ex = tiso.load_example(name)
    plan = plan_for(ex.robot, **ex.options)
    X = trajectory.batch_coordinates(plan, np.asarray(ex.poses))
    for t, pose in enumerate(ex.poses):
        np.testing.assert_allclose(
            X[t], ex.robot.node_coordinates(pose), rtol=0, atol=1e-15
        )
    # fewer poses than nodes and more: the two routes give the same bits
    many = np.concatenate(
        [np.asarray(ex.poses)] * (ex.robot.num_nodes // len(ex.poses) + 1)
    )
    few = np.asarray(ex.poses)[:2]
    assert len(many) >= ex.robot.num_nodes > len(few)
    np.testing.assert_array_equal(
        trajectory.batch_coordinates(plan, many)[: len(few)],
        trajectory.batch_coordinates(plan, few),
    )
    assert trajectory.batch_coordinates(plan, np.asarray(ex.poses)[:0]).shape == (
        0,
        ex.robot.num_nodes,
        ex.robot.dimension,
    )


def test_batch_coordinates_checks_its_input() -> None:
    ex = tiso.load_example("spine3d-straight")
    plan = plan_for(ex.robot, **ex.options)
    with pytest.raises(tiso.ModelError, match="shape"):
        trajectory.batch_coordinates(plan, np.zeros((4, 5, 3)))
    with pytest.raises(tiso.ModelError, match="shape"):
        trajectory.batch_coordinates(plan, np.zeros((4, 2, 6)))
    bad = np.zeros((4, 5, 6))
    bad[2, 1, 0] = np.nan
    with pytest.raises(tiso.ModelError, match="finite"):
        trajectory.batch_coordinates(plan, bad)


def test_a_loose_tolerance_still_solves_to_rounding() -> None:
    ex = tiso.load_example("spine3d-straight")
    rng = np.random.default_rng(0)
    poses = np.asarray(ex.poses[0]) + 1e-7 * rng.standard_normal((50, 5, 6))
    o: dict[str, Any] = {"objective": "2-norm", "min_force_density": 3.0, "tol": 1e-7}
    fast = tiso.solve_trajectory(ex.robot, poses, **o)
    slow = tiso.solve_trajectory(ex.robot, poses, batch=False, **o)
    assert fast.success and slow.success
    assert rel_diff(fast.force_densities, slow.force_densities) <= 1e-10
    assert np.nanmax(fast.equilibrium_residuals) <= 1e-12 * np.nanmax(fast.tensions)


def test_batched_trajectory_checks_options_even_with_pose_0_invalid() -> None:
    ex = tiso.load_example("spine2d-single")
    poses = np.repeat(ex.poses, 30, axis=0)
    poses[:, 1, 2] += np.linspace(0, 0.2, 30)
    poses[0, 1] = poses[0, 0]  # zero-length cables
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", tiso.ReactionsNotUniqueWarning)
        traj = tiso.solve_trajectory(ex.robot, poses, batch=True, **ex.options)
    assert traj.status[0] == "invalid" and traj.status.count("optimal") == 29
    assert "zero length" in traj.messages[0]
    with pytest.raises(tiso.ModelError, match="`objective` weights must have shape"):
        tiso.solve_trajectory(ex.robot, poses, batch=True, objective=np.ones(3))


@pytest.mark.parametrize(
    "batch",
    [
        True,
        False,
    ],
)
def test_the_warning_counts_the_valid_poses_whose_reactions_are_not_unique(
    batch: bool,
) -> None:
    """150 poses of spine2d-single (two pins: reactions not unique), pose 0
    invalid (zero-length cables): 149 poses counted, on either route."""
    ex = tiso.load_example("spine2d-single")
    poses = np.repeat(ex.poses, 150, axis=0)
    poses[:, 1, 2] += np.linspace(0, 0.2, 150)
    poses[0, 1] = poses[0, 0]
    with pytest.warns(tiso.ReactionsNotUniqueWarning) as seen:
        traj = tiso.solve_trajectory(ex.robot, poses, batch=batch, **ex.options)
    assert traj.status[0] == "invalid" and traj.status.count("optimal") == 149
    assert [str(w.message).split(";")[0] for w in seen] == [
        "the reactions at the pinned nodes are not unique in 149 poses"
    ]


@pytest.mark.parametrize(
    "batch",
    [
        True,
        False,
    ],
)
def test_the_warning_counts_infeasible_poses_whose_reactions_are_not_unique(
    batch: bool,
) -> None:
    ex = tiso.load_example("spine2d-single")
    poses = np.repeat(ex.poses, 20, axis=0)
    with pytest.warns(tiso.ReactionsNotUniqueWarning, match="not unique in 20 poses"):
        traj = tiso.solve_trajectory(
            ex.robot, poses, batch=batch, **dict(ex.options, max_tension=1e-3)
        )
    assert traj.status.count("infeasible") == 20
    assert traj.messages[7].startswith("bounds conflict")


def test_a_single_pose_is_not_a_trajectory() -> None:
    ex = tiso.load_example("spine2d-bending")
    with pytest.raises(tiso.ModelError, match="is a single pose"):
        tiso.solve_trajectory(ex.robot, ex.poses[0], **ex.options)
    with pytest.raises(tiso.ModelError, match="is empty"):
        tiso.solve_trajectory(ex.robot, [], **ex.options)


def test_external_forces_per_pose_equal_single_poses() -> None:
    ex = chain_example(4, dimension=3, num_poses=20)
    poses = np.asarray(ex.poses)
    n, d = ex.robot.num_nodes, ex.robot.dimension
    rng = np.random.default_rng(5)
    forces = np.zeros((len(poses), n, d))
    forces[:, -1] = rng.normal(scale=0.05, size=(len(poses), d))
    for batch in (True, False):
        traj = tiso.solve_trajectory(
            ex.robot, poses, external_forces=forces, batch=batch, **ex.options
        )
        for t in (0, 9, 19):
            if traj.status[t] != "optimal":
                continue
            single = tiso.solve_inverse_statics(
                ex.robot, poses[t], external_forces=forces[t], **ex.options
            )
            assert rel_diff(traj.force_densities[t], single.force_densities) <= RTOL
    assert traj.status.count("optimal") >= 10


@pytest.mark.skipif(not hasattr(os, "fork"), reason="needs os.fork")
def test_a_forked_child_solves_on_threads_after_its_parent_did(tmp_path) -> None:
    # dask's threaded scheduler keeps its pools for the process: a child
    # forked after the parent had solved on threads inherited pools without
    # threads and waited for ever (as the benchmark's forked workers did)
    ex = tiso.load_example("spine2d-bending")
    poses = resample(np.asarray(ex.poses), 2 * trajectory.MIN_POSES_PER_WORKER)
    kw = dict(ex.options, compiled=True, workers=2)
    assert len(trajectory._chunks(len(poses), 2)) == 2  # (the threads' path)
    parent = tiso.solve_trajectory(ex.robot, poses, **kw)
    out = tmp_path / "child.npy"
    pid = os.fork()
    if pid == 0:  # pragma: no cover - the child
        code = 1
        try:
            np.save(out, tiso.solve_trajectory(ex.robot, poses, **kw).force_densities)
            code = 0
        finally:
            os._exit(code)
    for _ in range(1200):  # a hang guard (two minutes), not a speed check
        done, status = os.waitpid(pid, os.WNOHANG)
        if done:
            break
        time.sleep(0.1)
    else:
        os.kill(pid, 9)
        os.waitpid(pid, 0)
        pytest.fail("the forked child did not finish its trajectory")
    assert os.waitstatus_to_exitcode(status) == 0
    np.testing.assert_array_equal(np.load(out), parent.force_densities)


def test_threads_of_two_overlapping_calls_leave_dask_as_it_was() -> None:
    # each call's thread pool goes to its own compute, not into dask's
    # process-wide config, where another thread's compute would pick it up
    # (and find it shut down once that call ended)
    import threading

    import dask

    ex = tiso.load_example("spine2d-bending")
    poses = resample(np.asarray(ex.poses), 2 * trajectory.MIN_POSES_PER_WORKER)
    kw = dict(ex.options, compiled=True, workers=2)
    out: list[Any] = []
    runs = [
        threading.Thread(
            target=lambda: out.append(tiso.solve_trajectory(ex.robot, poses, **kw))
        )
        for _ in range(2)
    ]
    for run in runs:
        run.start()
    for run in runs:
        run.join()
    assert [traj.success for traj in out] == [True, True]
    assert dask.config.get("pool", None) is None
    after = dask.compute(dask.delayed(sum)([1, 2]), scheduler="threads")
    assert after == (3,)


def test_the_warning_counts_one_pose_in_the_singular() -> None:
    ex = tiso.load_example("spine2d-single")
    with pytest.warns(tiso.ReactionsNotUniqueWarning, match=r"not unique in 1 pose;"):
        tiso.solve_trajectory(ex.robot, ex.poses[:1], **ex.options)


# ----------------------------------------------------------- the local engine
#: A barrier of two, inherited by the engine's forked processes.
_TWO: Any = None


def _meet(i: int) -> int:
    """Wait (up to a minute) until another task meets here: only possible
    where the two tasks run in two processes at once."""
    _TWO.wait(timeout=60)
    return os.getpid()


@pytest.mark.skipif(
    "fork" not in __import__("multiprocessing").get_all_start_methods(),
    reason="the barrier reaches the workers by fork",
)
def test_the_local_engine_gives_each_process_its_own_task() -> None:
    """Two tasks on two processes run at once, one in each (dask's default
    handed ready tasks to a process six at a time: both went to one, and
    this barrier would have broken there after its minute)."""
    import multiprocessing

    global _TWO
    _TWO = multiprocessing.get_context("fork").Barrier(2)
    delayed = workers.import_dask().delayed
    tasks = [delayed(_meet, pure=False)(i) for i in range(2)]
    pids = workers.compute_locally(tasks, 2)
    assert len(set(pids)) == 2 and os.getpid() not in pids
