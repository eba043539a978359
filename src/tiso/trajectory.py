"""Inverse statics along a trajectory of poses.

Every pose is formulated and certified by the pose kernel (the one
formulation and certificate of :mod:`tiso.kernel`), in one vectorised pass
over the poses, each solved from the previous pose's active bounds: by
DAQP pose after pose (the numpy route), or by the kernel's own Newton
method compiled (:mod:`tiso.engine`). A pose neither certifies goes
through the single-pose loop of :func:`tiso.solve_problem`'s backends.
A pose that fails does not stop the run: its status says why, and the
message of an infeasible pose is explained when first read.

Examples
--------
>>> import tiso
>>> ex = tiso.load_example("spine2d-bending")
>>> traj = tiso.solve_trajectory(ex.robot, ex.poses, **ex.options)
>>> traj.force_densities.shape, traj.success
((20, 16), True)
"""

from __future__ import annotations

import itertools
import time
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from . import kernel as K
from ._notice import progress_bar
from ._typing import FloatArray
from .engine import Output, formulate_pose, run_poses, use_compiled
from .exceptions import (
    InfeasibleError,
    ModelError,
    PoseError,
    ReactionsNotUniqueWarning,
    SolverError,
    TrajectoryError,
    listed,
)
from .model import Robot, as_floats, cable_indices
from .motors import check_times
from .passive import solve_motion
from .plan import Plan, plan_for, row_slice
from .problem import (
    SPARSE_MIN_CABLES,
    check_external_forces,
    problem_from_work,
)
from .solution import STATUSES, StaticsSolution, TrajectorySolution
from .solve import (
    Pose,
    active_labels,
    check_solver,
    check_time_limit,
    check_tol,
    formulated_pose,
    solution_from_row,
    solve_pose,
)
from .workers import (
    check_workers,
    compute_locally,
    contiguous_parts,
    import_dask,
    step_by_parts,
    workers_for,
)

__all__ = ["TrajectorySolution", "solve_trajectory"]


def _check_trajectory(poses: Any) -> list[Any]:
    """Split a trajectory into its poses (each is checked when it is solved)."""
    if isinstance(poses, str | bytes | Mapping) or not isinstance(
        poses, Sequence | np.ndarray
    ):
        raise ModelError(
            f"`poses` must be a sequence of poses (e.g. shape (T, bodies, 3|6)),"
            f" got {type(poses).__name__}"
        )
    items = list(poses)
    if not items:
        raise ModelError("`poses` is empty: a trajectory needs at least one pose")
    return items


def _looks_like_one_pose(robot: Robot, poses: Any) -> bool:
    try:
        robot.check_poses(poses)
    except ModelError:
        return False
    return True


def _forces_at(ext: FloatArray | None, t: int | slice) -> FloatArray | None:
    """The extra nodal forces of pose(s) t: constant (n, d) or per pose (T, n, d)."""
    return ext if ext is None or ext.ndim == 2 else ext[t]


#: Fewest poses per worker process worth the cost of starting it.
MIN_POSES_PER_WORKER = 2000
#: How the message of a pose of a motion with passive cables begins where
#: the pose is fine on its own but the motion, one problem, has a pose that
#: is not (those say why themselves).
NOT_SOLVED_WITH_MOTION = "not solved: the motion is one problem with passive cables"


def _chunks(T: int, workers: int) -> list[tuple[int, int]]:
    return contiguous_parts(T, workers_for(workers, T, T, MIN_POSES_PER_WORKER))


def _coordinates(
    plan: Plan, poses: Any, items: list[Any], compiled: bool = False
) -> FloatArray:
    """Node coordinates of every pose, shape (T, n, d); one vectorised (or
    `compiled`) pass for an array of pose vectors, else pose by pose."""
    robot = plan.robot
    nb, p, d = robot.num_bodies, robot.pose_size, robot.dimension
    arr = None
    if isinstance(poses, np.ndarray) or (
        isinstance(poses, Sequence) and not isinstance(poses[0], Mapping)
    ):
        try:
            arr = as_floats(poses, "`poses`")
        except ModelError:
            raise
        except (TypeError, ValueError):
            arr = None
    if arr is not None and arr.ndim == 2 and arr.shape[1] == nb * p:
        arr = arr.reshape(len(arr), nb, p)
    if arr is not None and arr.shape[1:] == (nb, p) and np.isfinite(arr).all():
        return batch_coordinates(plan, arr, compiled=compiled)
    X = np.empty((len(items), robot.num_nodes, d))
    for t, pose in enumerate(items):
        X[t] = robot._coordinates_from_transforms(
            robot.check_poses(pose, name=f"poses[{t}]")
        )
    return X


def batch_coordinates(
    plan: Plan, poses: FloatArray, *, compiled: bool = False
) -> FloatArray:
    """World coordinates of every node for T poses, shape (T, n, d), by
    the kernel's own formulas, :func:`tiso.kernel.node_coordinates`:
    `compiled`, that function compiled, a pose at a time (a job on the
    compiled route; 10,000 quadruped poses in 3-5 ms, a third of the
    lanes' time); else for many poses the same function on numpy lanes
    (one pose a lane, a step a node), and for fewer poses than nodes (a long chain) each body's R by
    :func:`tiso.kernel.rotation_zyx` for every pose and body at once, then
    x = R a + t summed in the kernel's order. The two numpy routes give the
    same bits; compiled, cos and sin come from another library (equal to
    an ulp or so).

    Parameters
    ----------
    plan : Plan
        The robot's plan (:func:`tiso.plan.plan_for`).
    poses : ndarray, shape (T, num_bodies, 3|6)
        Finite pose vectors, R = Rz Ry Rx as for one pose.
    compiled : bool, optional
        By the compiled kernel (:mod:`tiso._numba`; default False).
    """
    robot = plan.robot
    arr = as_floats(poses, "`poses`")
    want = (robot.num_bodies, robot.pose_size)
    if arr.ndim != 3 or arr.shape[1:] != want:
        raise ModelError(
            f"`poses` must have shape (T, {want[0]}, {want[1]}), got {arr.shape}"
        )
    if not np.isfinite(arr).all():
        raise ModelError("`poses` must be finite")
    T, n, d = arr.shape[0], robot.num_nodes, robot.dimension
    if compiled:
        from . import _numba

        return _numba.node_coordinates(
            plan, arr.reshape(T, arr.shape[1] * arr.shape[2])
        ).reshape(T, n, d)
    if T >= n:  # (10,000 quadruped poses: 9-15 ms here, 37 ms below)
        lanes: FloatArray = np.empty((T, n * d))
        K.node_coordinates(plan.SI, plan.SF, arr.reshape(T, -1).T, lanes.T)
        return lanes.reshape(T, n, d)
    # (2 poses of a 1,000-body chain: 1.5-1.8 ms here, 54 ms on lanes; a
    # second form of kernel.node_coordinates, kept to its bits by a test)
    body, local = robot.body_of_node, robot._local_coordinates  # type: ignore[attr-defined]
    P = np.ascontiguousarray(arr.transpose(1, 2, 0))  # (bodies, p, T): rows
    if d == 2:  # R = [[c, -s], [s, c]], row by row
        c, s = K.cos(P[:, 2]), K.sin(P[:, 2])
        R: Any = (c, -s, s, c)
    else:
        R = K.rotation_zyx(P[:, 3], P[:, 4], P[:, 5])
    # each node's body's entries (n, T); x_i = R_i0 a_0 + ... + t_i, summed
    # in the kernel's order (kernel.node_coordinates: the same bits)
    R = [r[body] for r in R]
    t = P[body, :d]
    X = np.empty((n, d, T))
    for i in range(d):
        acc = R[d * i] * local[:, :1]
        for j in range(1, d):
            acc = acc + R[d * i + j] * local[:, j : j + 1]
        X[:, i] = acc + t[:, i]
    out: FloatArray = np.ascontiguousarray(X.transpose(2, 0, 1))
    return out


class _Lazy(Sequence[Any]):
    """A sequence whose entries are made when first read (a pose's
    solution, an infeasible pose's explanation); pickled or copied as the
    plain tuple of every entry."""

    def __init__(self, values: list[Any], make: Callable[[int], Any] | None) -> None:
        self._values = values
        self._make = make
        self._missing = [v is None for v in values]

    def __len__(self) -> int:
        return len(self._values)

    def __getitem__(self, index: Any) -> Any:
        if isinstance(index, slice):
            return tuple(self[i] for i in range(*index.indices(len(self))))
        t = range(len(self))[index]
        if self._missing[t] and self._make is not None:
            self._values[t] = self._make(t)
            self._missing[t] = False
        return self._values[t]

    def __eq__(self, other: object) -> bool:
        if isinstance(other, Sequence) and not isinstance(other, str):
            return tuple(self) == tuple(other)
        return NotImplemented

    def __hash__(self) -> int:
        return hash(tuple(self))

    def __repr__(self) -> str:
        return repr(tuple(self))

    def __reduce__(self) -> tuple[Any, ...]:
        return (tuple, (tuple(self),))


@dataclass
class _Outcome:
    """What the passes over a trajectory found, pose by pose."""

    rows: FloatArray  # kernel output rows (T, width)
    status: list[str]
    messages: list[str | None]  # None: explained when first read
    errors: dict[int, InfeasibleError]
    solutions: list[StaticsSolution | None]
    solver: list[str]


def _solve_range(
    plan: Plan,
    X: FloatArray,
    ext: FloatArray | None,
    solver: str,
    tol: float,
    time_limit: float,
    warm_start: bool,
    batch: bool,
    compiled: bool,
    bar: Any,
) -> tuple[_Outcome, int]:
    """Solve poses X (T, n, d); (outcome, poses whose reactions were not unique)."""
    T, s, m = X.shape[0], plan.num_cables, plan.num_rows
    width = K.output_width(s, m)
    o = plan.scalars_at
    fast = batch and plan.diagonal and solver in ("auto", "active-set", "daqp")
    outcome = _Outcome(
        rows=np.empty((0, width)) if fast else np.full((T, width), np.nan),
        status=[""] * T,
        messages=[""] * T,
        errors={},
        solutions=[None] * T,
        solver=[""] * T,
    )
    if fast:
        route_compiled = _kernel_solves(plan, solver, batch, compiled)
        out = run_poses(
            plan, X, ext, None, tol, compiled=route_compiled, chain=warm_start
        )
        outcome.rows = out.rows  # (the engine's own, written in place below)
        status = out.status
        label = "active-set" if route_compiled else "daqp"
    else:
        status = np.full(T, K.UNSOLVED)
        label = ""
    newton = out.newton if fast else np.zeros(T, bool)
    if solver == "daqp":  # (asked for: the Newton method's answers go to DAQP
        # pose by pose; its proofs of infeasibility stand whatever the solver)
        status = np.where(newton & (status == K.OK), K.UNSOLVED, status)
    ok = status == K.OK
    solved = np.flatnonzero(ok).tolist()
    if len(solved) == T:  # (the common case: every pose at once)
        outcome.status = ["optimal"] * T
        outcome.messages = ["optimal solution found and verified"] * T
        outcome.solver = ["active-set" if n else label for n in newton.tolist()]
    else:
        for t in solved:
            outcome.status[t] = "optimal"
            outcome.messages[t] = "optimal solution found and verified"
            outcome.solver[t] = "active-set" if newton[t] else label
    if bar is not None:
        bar.update(len(solved))
    *_, codes, _ = plan.row_fields
    last = -1  # the last pose solved before the one at hand: its guess
    for t in np.flatnonzero(~ok).tolist():
        if t > 0 and ok[t - 1]:
            last = t - 1
        previous = (
            np.sign(outcome.rows[last, codes]) if warm_start and last >= 0 else None
        )
        _solve_one(plan, X[t], _forces_at(ext, t), int(status[t]), outcome, t, solver, tol, time_limit, previous, compiled)  # fmt: skip
        if outcome.solutions[t] is not None:
            last = t
        if bar is not None:
            bar.update(1)
    # the poses formulated (an invalid pose has no reactions to speak of)
    # whose pinned reactions are not unique, solved or not
    valid = np.array([st != "invalid" for st in outcome.status], dtype=bool)
    not_unique = int(np.count_nonzero(valid & (outcome.rows[:, o + K.UNIQUE] == 0.0)))
    return outcome, not_unique


def _solve_one(
    plan: Plan,
    X: FloatArray,
    ext: FloatArray | None,
    status: int,
    outcome: _Outcome,
    t: int,
    solver: str,
    tol: float,
    time_limit: float,
    guess: Any,
    compiled: bool,
) -> None:
    """A pose the batched pass left: by the single-pose loop (every
    backend, the diagnosis), recorded in `outcome`."""
    t0 = time.perf_counter()
    if status in (K.INFEASIBLE, K.BOUNDS_CONFLICT):
        # proven by the kernel (a Farkas certificate, or bounds that cross):
        # explained when read
        outcome.status[t] = "infeasible"
        outcome.messages[t] = None
        return
    try:
        large = plan.diagonal and plan.num_cables >= SPARSE_MIN_CABLES
        pose = formulated_pose(
            plan, X, ext, large=large, compiled=compiled, t0=t0, warn=False
        )
        o = plan.scalars_at
        outcome.rows[t, o + K.UNIQUE] = pose.out[o + K.UNIQUE]
        sol = solve_pose(
            pose, solver=solver, tol=tol, warm_start=guess, time_limit=time_limit
        )
        s = plan.num_cables
        outcome.rows[t] = np.asarray(pose.out)
        outcome.rows[t, row_slice(s, plan.num_rows, K.OUT_ELL)] = pose.W[0][K.ELL][:s]
        outcome.status[t], outcome.messages[t] = "optimal", sol.message
        outcome.solutions[t] = sol
        outcome.solver[t] = sol.solver
    except PoseError as err:
        outcome.status[t], outcome.messages[t] = "invalid", str(err)
    except InfeasibleError as err:
        err.pose_index = t
        outcome.status[t], outcome.messages[t] = "infeasible", None
        outcome.errors[t] = err
    except SolverError as err:
        outcome.status[t], outcome.messages[t] = "solver_error", str(err)
    except ModelError as err:  # numbers that overflow in this pose
        outcome.status[t], outcome.messages[t] = "invalid", str(err)


def solve_trajectory(
    robot: Robot,
    poses: Any,
    *,
    objective: str | ArrayLike = "energy",
    min_force_density: float | ArrayLike | None = None,
    min_rest_length: float | ArrayLike | None = None,
    max_tension: float | ArrayLike | None = None,
    external_forces: ArrayLike | None = None,
    solver: str = "auto",
    tol: float = 1e-9,
    moment_reference: str = "body",
    warm_start: bool = True,
    strict: bool = False,
    time_limit: float = 30.0,
    progress: bool | None = False,
    batch: bool | None = None,
    workers: int | None = 1,
    compiled: bool | None = None,
    passive: Sequence[str] | None = None,
    times: ArrayLike | None = None,
) -> TrajectorySolution:
    """Solve inverse statics at every pose of a trajectory.

    Parameters
    ----------
    robot : Robot
    poses : array-like, shape (T, num_bodies, 3|6), or a sequence of poses
        Each pose as accepted by :meth:`Robot.check_poses`.
    objective, min_force_density, min_rest_length, max_tension, solver, tol, moment_reference, time_limit
        As for :func:`solve_inverse_statics` (the time limit is per solver call).
    external_forces : ndarray, shape (n, d) or (T, n, d), optional
        Extra nodal forces in N, constant or per pose.
    warm_start : bool, optional
        Start each pose from the previous pose's active bounds (default
        True). False: every pose from none.
    strict : bool, optional
        Raise :class:`TrajectoryError` at the end if any pose failed (the
        error carries the full solution). Default False: report per pose.
    progress : bool or None, optional
        Show a progress bar on stderr (tqdm): True always, None only when
        stderr is a terminal and the run takes more than about a second,
        False (default) never.
    batch : bool or None, optional
        Formulate and certify the poses in one vectorised pass (None, the
        default, or True); False: one pose at a time through the
        single-pose loop. Either way every answer passes the same
        certificate.
    workers : int or None, optional
        Processes to spread a long trajectory over (default 1; None: one per
        CPU core this process may use). Each solves a contiguous part of at
        least :data:`MIN_POSES_PER_WORKER` poses (the progress bar steps
        by a part as it ends).
    compiled : bool or None, optional
        Solve on the compiled route (the pose kernel compiled by numba,
        about 15 us a pose; compiled once per install): True, False, or
        None (default) for long jobs (:func:`tiso.engine.use_compiled`).
    passive : sequence of str, optional
        The cables that hold one rest length for the whole motion, by name
        or shell-style pattern (``["S*"]``) (None, the default: those the
        robot marks ``passive``; ``[]``: none). With
        any, the motion is solved as one problem (:mod:`tiso.passive`): the
        actuated cables' inputs at every pose and the passive cables' rest
        lengths together, least total objective, certified pose by pose and
        for the coupling; an infeasible motion gives every pose status
        "infeasible" and one message that names the cables and poses.
        `solver`, `warm_start`, `batch`, `workers` and `compiled` do not
        apply to it.
    times : array-like, shape (T,), optional
        The time of each pose in s, strictly increasing (a timed motion:
        see :func:`tiso.motor_commands`).

    Returns
    -------
    TrajectorySolution
    """
    t0 = time.perf_counter()
    items = _check_trajectory(poses)
    if _looks_like_one_pose(robot, poses) and not _looks_like_one_pose(robot, items[0]):
        raise ModelError(
            "`poses` is a single pose; a trajectory is a sequence of poses, shape"
            f" (T, {robot.num_bodies}, {robot.pose_size}): pass [pose], or use"
            " solve_inverse_statics"
        )
    T = len(items)
    n, d, s = robot.num_nodes, robot.dimension, robot.num_cables
    ext = check_external_forces(external_forces, [(n, d), (T, n, d)], robot)
    solver = check_solver(solver)
    tol = check_tol(tol)
    time_limit = check_time_limit(time_limit)
    workers = check_workers(workers)
    if batch not in (None, True, False):
        raise ModelError(f"`batch` must be True, False or None, got {batch!r}")
    plan = plan_for(
        robot,
        objective=objective,
        min_force_density=min_force_density,
        min_rest_length=min_rest_length,
        max_tension=max_tension,
        moment_reference=moment_reference,
    )
    held = passive_indices(robot, passive)
    timed = None if times is None else check_times(times, T)
    if held.size:
        X = _coordinates(plan, poses, items)
        return _solve_held(plan, X, ext, held, tol, time_limit, t0, strict, timed)
    go_compiled = use_compiled(compiled, T, s)
    batch_ = batch is not False and s < SPARSE_MIN_CABLES
    if _kernel_solves(plan, solver, True, go_compiled):  # (batched or not)
        from . import _numba

        _numba.ready(plan)  # (loaded, or compiled once per install: setup)
    # (poses that the compiled kernel solves as a batch: it makes their
    # coordinates too)
    kernel = _kernel_solves(plan, solver, batch_, go_compiled)
    X = _coordinates(plan, poses, items, compiled=kernel)
    t1 = time.perf_counter()
    args = (solver, tol, time_limit, warm_start, batch_, go_compiled)
    chunks = _chunks(T, workers)
    with warnings.catch_warnings():  # pose by pose solves warn once, below
        warnings.simplefilter("ignore", ReactionsNotUniqueWarning)
        bar = progress_bar(T, progress)
        try:
            if len(chunks) > 1:
                outcome, not_unique = _solve_parallel(plan, X, ext, args, chunks, bar)
            else:
                outcome, not_unique = _solve_range(
                    plan, X, ext, solver, tol, time_limit, warm_start, batch_,
                    go_compiled, bar,
                )  # fmt: skip
        finally:
            if bar is not None:
                bar.close()
    _warn_not_unique(not_unique)
    return _assemble(plan, X, ext, outcome, tol, time_limit, t0, t1, strict, timed)


def _kernel_solves(plan: Plan, solver: str, batch: bool, compiled: bool) -> bool:
    """Whether the compiled kernel solves the poses (`batch`: as one
    batch; else one at a time, as the single-pose route does)."""
    return batch and compiled and plan.diagonal and solver in ("auto", "active-set")


def _warn_not_unique(poses: int) -> None:
    """The one warning of a trajectory whose pinned reactions are not unique."""
    if poses:
        warnings.warn(
            f"the reactions at the pinned nodes are not unique in {poses}"
            f" pose{'' if poses == 1 else 's'}; the minimum-norm reactions are used. Add equal_reactions or"
            " frictionless to make them unique.",
            ReactionsNotUniqueWarning,
            stacklevel=3,
        )


def passive_indices(robot: Robot, passive: Any) -> np.ndarray:
    """The passive cables' indices, sorted: the robot's own (`passive`
    None) or those named (names or patterns); ModelError for anything else."""
    if passive is None:
        return np.flatnonzero(robot.passive)
    if isinstance(passive, str) or not isinstance(passive, Sequence | np.ndarray):
        raise ModelError(f"`passive` must be a list of cable names, got {passive!r}")
    given = [str(name) for name in passive]
    if len(set(given)) != len(given):
        raise ModelError("`passive` names a cable twice")
    out = cable_indices(robot.cable_names, given, "`passive`")
    return np.array(sorted(out), dtype=np.int64)


def _solve_held(
    plan: Plan,
    X: FloatArray,
    ext: FloatArray | None,
    held: np.ndarray,
    tol: float,
    time_limit: float,
    t0: float,
    strict: bool,
    times: FloatArray | None,
) -> TrajectorySolution:
    """A motion with passive cables, as one problem (:mod:`tiso.passive`)."""
    t1 = time.perf_counter()
    T = X.shape[0]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ReactionsNotUniqueWarning)
        answer = solve_motion(plan, X, ext, held, tol=tol, time_limit=time_limit)
    o = plan.scalars_at
    if answer.status != "invalid":  # (every pose formulated: their reactions)
        _warn_not_unique(int(np.count_nonzero(answer.rows[:, o + K.UNIQUE] == 0.0)))
    outcome = _Outcome(
        rows=answer.rows,
        status=[answer.status] * T,
        messages=[answer.message] * T,
        errors={},
        solutions=[None] * T,
        solver=[answer.solver] * T,
    )
    if answer.status == "optimal":
        outcome.messages = ["optimal solution found and verified"] * T
    if answer.status == "infeasible":  # (explained when a message is first read)
        for t in range(T):
            outcome.messages[t] = None
            outcome.errors[t] = _motion_error(answer, t)
    if answer.status == "invalid":  # the poses that fail on their own say why
        bad = answer.poses
        own, _ = _solve_range(
            plan, X[bad], ext if ext is None or ext.ndim == 2 else ext[bad],
            "auto", tol, time_limit, False, True, False, None,
        )  # fmt: skip
        note = f"{NOT_SOLVED_WITH_MOTION}, and {answer.message}"
        outcome.messages = [note] * T
        for j, t in enumerate(bad):
            if own.status[j] in ("invalid", "infeasible"):  # (never its own "optimal":
                outcome.status[t] = own.status[
                    j
                ]  # that treats passive cables as actuated)
                outcome.messages[t] = own.messages[j]
                if j in own.errors:
                    own.errors[j].pose_index = t
                    outcome.errors[t] = own.errors[j]
    names = tuple(plan.robot.cable_names[i] for i in held)
    out = _assemble(
        plan, X, ext, outcome, tol, time_limit, t0, t1, strict, times, names
    )
    if answer.status == "optimal":  # (exactly the one rest length, not l - F/k)
        out.rest_lengths[:, held] = answer.rest_lengths[None, :]
    return out


def _motion_error(answer: Any, t: int) -> InfeasibleError:
    """Pose t's error of an infeasible motion (the motion's, explained once)."""

    def explain() -> tuple[str, str, list[str]]:
        done = answer.explained()
        return done.message, done.kind, list(done.cables)

    return InfeasibleError(explain=explain, pose_index=t)


def _solve_parallel(
    plan: Plan,
    X: FloatArray,
    ext: FloatArray | None,
    args: tuple[Any, ...],
    chunks: list[tuple[int, int]],
    bar: Any = None,
) -> tuple[_Outcome, int]:
    """Solve contiguous parts of the trajectory in workers: threads where
    the compiled kernel solves the poses (it runs without the GIL, so
    threads start at once and share the compiled code), processes
    elsewhere. `bar` (a progress bar, or None) steps by a part's poses as
    the part ends."""
    dask = import_dask()
    jobs = [(plan, X[a:b], _forces_at(ext, slice(a, b)), args) for a, b in chunks]
    solver, _, _, _, batch, compiled = args
    threads = _kernel_solves(plan, solver, batch, compiled)
    run = _solve_chunk_here if threads else _solve_chunk
    tasks = [dask.delayed(run, pure=False)(job) for job in jobs]
    done = step_by_parts(bar, [b - a for a, b in chunks])
    parts = list(compute_locally(tasks, len(chunks), threads=threads, on_done=done))
    offsets = [a for a, _ in chunks]
    errors: dict[int, InfeasibleError] = {}
    for (part, _), a in zip(parts, offsets, strict=True):
        for t, err in part.errors.items():
            err.pose_index = a + t
            errors[a + t] = err
    return (
        _Outcome(
            rows=np.concatenate([p.rows for p, _ in parts]),
            status=[v for p, _ in parts for v in p.status],
            messages=[v for p, _ in parts for v in p.messages],
            errors=errors,
            solutions=[v for p, _ in parts for v in p.solutions],
            solver=[v for p, _ in parts for v in p.solver],
        ),
        sum(k for _, k in parts),
    )


def _solve_chunk_here(job: tuple[Any, ...]) -> tuple[_Outcome, int]:
    """A worker thread's part (warnings are the caller's: the filters are
    process-wide)."""
    plan, X, ext, args = job
    solver, tol, time_limit, warm_start, batch, compiled = args
    return _solve_range(
        plan, X, ext, solver, tol, time_limit, warm_start, batch, compiled, None
    )


def _solve_chunk(job: tuple[Any, ...]) -> tuple[_Outcome, int]:
    plan, X, ext, args = job
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ReactionsNotUniqueWarning)
        solver, tol, time_limit, warm_start, batch, compiled = args
        return _solve_range(
            plan, X, ext, solver, tol, time_limit, warm_start, batch, compiled, None
        )


def _assemble(
    plan: Plan,
    X: FloatArray,
    ext: FloatArray | None,
    outcome: _Outcome,
    tol: float,
    time_limit: float,
    t0: float,
    t1: float,
    strict: bool,
    times: FloatArray | None = None,
    passive: tuple[str, ...] = (),
) -> TrajectorySolution:
    robot = plan.robot
    T = X.shape[0]
    rows = outcome.rows
    q_, f_, ell_, u_, _, _, codes_, _ = plan.row_fields
    failed = np.array([st != "optimal" for st in outcome.status], dtype=bool)
    q, F = rows[:, q_].copy(), rows[:, f_].copy()
    u = rows[:, u_].copy()  # (the kernel's l - F / k)
    lengths = rows[:, ell_].copy()
    residuals = rows[:, plan.scalars_at + K.RESIDUAL].copy()
    for field in (q, F, u, residuals):
        field[failed] = np.nan
    codes = np.where(failed[:, None], 0.0, rows[:, codes_])
    # the labels of each run of poses with the same active bounds
    change = np.flatnonzero(np.any(codes[1:] != codes[:-1], axis=1)) + 1
    edges = [0, *change.tolist(), T]  # (T >= 1: _check_trajectory)
    active: list[tuple[str, ...]] = []
    for a, b in itertools.pairwise(edges):
        active += [active_labels(plan, codes[a])] * (b - a)
    per_pose = (time.perf_counter() - t1) / T
    errors = outcome.errors

    def error_of(t: int) -> InfeasibleError:
        err = errors.get(t)
        if err is None:  # proven infeasible by the kernel: explain now
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", ReactionsNotUniqueWarning)
                status, unique, W = formulate_pose(plan, X[t], _forces_at(ext, t))
                pose = Pose(
                    plan,
                    W,
                    status,
                    lambda: problem_from_work(plan, X[t], W, unique, sparse=False),
                )
                try:
                    solve_pose(
                        pose,
                        solver="auto",
                        tol=tol,
                        warm_start=None,
                        time_limit=time_limit,
                        proven=True,
                    )
                except InfeasibleError as found:
                    err = found
            assert err is not None
            err.pose_index = t
            errors[t] = err
        return err

    def message(t: int) -> str:
        return str(error_of(t))

    def solution(t: int) -> StaticsSolution | None:
        if outcome.status[t] != "optimal":
            return None
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ReactionsNotUniqueWarning)
            status, unique, W = formulate_pose(plan, X[t], _forces_at(ext, t))
            problem = problem_from_work(plan, X[t], W, unique, sparse=False)
        return solution_from_row(plan, rows[t], problem, outcome.solver[t], per_pose)

    out = TrajectorySolution(
        cable_names=robot.cable_names,
        force_densities=q,
        tensions=F,
        cable_lengths=lengths,
        rest_lengths=u,
        node_coordinates=X.copy(),
        status=tuple(outcome.status),
        messages=_Lazy(list(outcome.messages), message),  # type: ignore[arg-type]
        active_bounds=tuple(active),
        equilibrium_residuals=residuals,
        solutions=_Lazy(list(outcome.solutions), solution),
        solve_time=time.perf_counter() - t1,
        setup_time=t1 - t0,
        times=times,
        passive=passive,
    )
    if strict and out.failed:
        lines = listed(
            (f"pose {t}: {out.messages[t]}" for t in out.failed), 5, sep="; "
        )
        raise TrajectoryError(
            f"{len(out.failed)} of {T} poses failed ({lines})",
            solution=out,
            failed=out.failed,
        )
    return out


__all__ += ["STATUSES"]
_ = Output  # (the engine's output rows, read by name above)
