"""Inverse statics along a trajectory of poses.

Built on the single-pose solve: every pose is solved and verified with the
same certificate, warm-started from the previous pose's active bounds, by
the compiled kernel (:mod:`tiso._kernel`) or pose by pose with
:func:`tiso.solve_problem`. A pose that fails does not stop the run: its
status says why.

Examples
--------
>>> import tiso
>>> ex = tiso.load_example("spine2d-bending")
>>> traj = tiso.solve_trajectory(ex.robot, ex.poses, **ex.options)
>>> traj.force_densities.shape, traj.success
((20, 16), True)
"""

from __future__ import annotations

import os
import time
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import partial
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from . import _compiled
from ._qp import SOLVERS
from ._typing import FloatArray, IntArray
from .exceptions import (
    InfeasibleError,
    ModelError,
    PoseError,
    ReactionsNotUniqueWarning,
    SolverError,
    TrajectoryError,
)
from .model import Robot
from .solve import (
    SPARSE_MIN_CABLES,
    StaticsSolution,
    _build_from_coordinates,
    _check_time_limit,
    _solve_uncertified,
    check_external_forces,
    check_tol,
    solution_from_arrays,
    solve_problem,
)

__all__ = ["TrajectorySolution", "solve_trajectory"]

STATUSES = ("optimal", "infeasible", "invalid", "solver_error")


@dataclass(frozen=True, eq=False, repr=False)
class TrajectorySolution:
    """Results of every pose of a trajectory, stacked on a leading time axis.

    Rows of poses that failed are NaN.

    Attributes
    ----------
    cable_names : tuple of str, length s
    force_densities, tensions, cable_lengths, rest_lengths : ndarray, shape (T, s)
        In N/m, N, m, m. Rest lengths are NaN where a cable has no stiffness.
        Cable lengths are filled in for every valid pose, failed or not.
    node_coordinates : ndarray, shape (T, n, d)
        In m.
    status : tuple of str, length T
        "optimal", "infeasible", "invalid" (the pose itself is unusable, e.g.
        a zero-length cable) or "solver_error".
    messages : tuple of str, length T
    active_bounds : tuple of tuple of str, shape (T, s)
    equilibrium_residuals : ndarray, shape (T,)
        max |A_b q - p_b| per pose in N or N m (NaN where failed).
    solutions : sequence of StaticsSolution or None, length T
        None where a pose failed; the solutions of poses solved in a batch
        are assembled when first looked at.
    solve_time : float
        Seconds for the whole trajectory.
    """

    cable_names: tuple[str, ...]
    force_densities: FloatArray
    tensions: FloatArray
    cable_lengths: FloatArray
    rest_lengths: FloatArray
    node_coordinates: FloatArray
    status: tuple[str, ...]
    messages: tuple[str, ...]
    active_bounds: tuple[tuple[str, ...], ...]
    equilibrium_residuals: FloatArray
    solutions: Sequence[StaticsSolution | None]
    solve_time: float

    @property
    def num_poses(self) -> int:
        """T."""
        return len(self.status)

    def __repr__(self) -> str:
        counts = {s: self.status.count(s) for s in STATUSES if s in self.status}
        return (
            f"TrajectorySolution({self.num_poses} poses, {len(self.cable_names)} cables,"
            f" status {counts}, {self.solve_time * 1e3:.1f} ms)"
        )

    @property
    def failed(self) -> list[int]:
        """Indices of the poses that were not solved."""
        return [t for t, s in enumerate(self.status) if s != "optimal"]

    @property
    def success(self) -> bool:
        """Whether every pose was solved."""
        return not self.failed

    def retractions(self, calibration_lengths: ArrayLike) -> FloatArray:
        """Motor retraction of every cable relative to a calibration pose, in m.

        The retraction is ``l0 - u``: how much shorter than its length at the
        calibration pose (where it was attached slack, rest length = length)
        the cable's rest length must be. Positive means retracted. This is the
        original tiso's ``stretchOptAdj = F/kappa + len0 - l`` (there in cm).

        Parameters
        ----------
        calibration_lengths : array-like, shape (s,)
            Cable lengths at the calibration pose, in m.

        Returns
        -------
        ndarray, shape (T, s)
        """
        try:
            l0 = np.asarray(calibration_lengths, dtype=float)
        except (TypeError, ValueError) as err:
            raise ModelError(
                f"`calibration_lengths` must be numbers, got {calibration_lengths!r}"
            ) from err
        if l0.shape == (len(self.cable_names),) and not np.all(np.isfinite(l0)):
            raise ModelError(f"`calibration_lengths` must be finite, got {l0.tolist()}")
        if l0.shape != (len(self.cable_names),):
            raise ModelError(
                f"`calibration_lengths` must have shape ({len(self.cable_names)},), got {l0.shape}"
            )
        return l0[None, :] - self.rest_lengths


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


def _progress_bar(total: int, progress: bool | None) -> Any:
    if progress is False:
        return None
    import sys

    from tqdm import tqdm

    if progress is None and not sys.stderr.isatty():
        return None
    # delay: a bar appears only for runs longer than about a second
    return tqdm(total=total, unit="pose", delay=0.0 if progress else 1.0, leave=False)


def _forces_at(ext: FloatArray | None, t: int | slice) -> FloatArray | None:
    """The extra nodal forces of pose(s) t: constant (n, d) or per pose (T, n, d)."""
    return ext if ext is None or ext.ndim == 2 else ext[t]


def _check_workers(workers: Any) -> int:
    if workers is None:
        return os.cpu_count() or 1
    if (
        isinstance(workers, bool)
        or not isinstance(workers, int | np.integer)
        or workers < 1
    ):
        raise ModelError(
            f"`workers` must be a whole number >= 1 or None, got {workers!r}"
        )
    return int(workers)


#: Fewest poses per worker process worth the cost of starting it.
MIN_POSES_PER_WORKER = 2000


def _chunks(T: int, workers: int) -> list[tuple[int, int]]:
    k = max(1, min(workers, T // MIN_POSES_PER_WORKER))
    edges = np.linspace(0, T, k + 1).round().astype(int)
    return [(int(a), int(b)) for a, b in zip(edges[:-1], edges[1:], strict=True)]


def _solve_chunk(job: tuple[Any, ...]) -> _Outcome:
    robot, X, ext, (options, solver, tol, time_limit, warm_start, batch) = job
    return _solve_range(
        robot, X, ext, options, solver, tol, time_limit, warm_start, batch, None
    )


def _solve_parallel(
    robot: Robot,
    X: FloatArray,
    ext: FloatArray | None,
    args: tuple[Any, ...],
    chunks: list[tuple[int, int]],
) -> _Outcome:
    """Solve contiguous parts of the trajectory in worker processes."""
    from concurrent.futures import ProcessPoolExecutor

    jobs = [(robot, X[a:b], _forces_at(ext, slice(a, b)), args) for a, b in chunks]
    with ProcessPoolExecutor(max_workers=len(chunks)) as pool:
        parts = list(pool.map(_solve_chunk, jobs))
    return _Outcome(
        q=np.concatenate([p.q for p in parts]),
        eq_multipliers=np.concatenate([p.eq_multipliers for p in parts]),
        bound_multipliers=np.concatenate([p.bound_multipliers for p in parts]),
        checks=np.concatenate([p.checks for p in parts]),
        iterations=np.concatenate([p.iterations for p in parts]),
        residuals=np.concatenate([p.residuals for p in parts]),
        status=[s for p in parts for s in p.status],
        messages=[s for p in parts for s in p.messages],
        active=[a for p in parts for a in p.active],
        solutions=[s for p in parts for s in p.solutions],
        batched=np.concatenate([p.batched for p in parts]),
        lengths=np.concatenate([p.lengths for p in parts]),
    )


def _coordinates(robot: Robot, poses: Any, items: list[Any]) -> FloatArray:
    """Node coordinates of every pose, shape (T, n, d); one vectorised pass
    for an array of pose vectors, else pose by pose."""
    nb, p, d = robot.num_bodies, robot.pose_size, robot.dimension
    arr = None
    if isinstance(poses, np.ndarray) or (
        isinstance(poses, Sequence) and not isinstance(poses[0], Mapping)
    ):
        try:
            arr = np.asarray(poses, dtype=float)
        except (TypeError, ValueError):
            arr = None
    if arr is not None and arr.ndim == 2 and arr.shape[1] == nb * p:
        arr = arr.reshape(len(arr), nb, p)
    if arr is not None and arr.shape[1:] == (nb, p) and np.isfinite(arr).all():
        return batch_coordinates(robot, arr)
    X = np.empty((len(items), robot.num_nodes, d))
    for t, pose in enumerate(items):
        X[t] = robot._coordinates_from_transforms(
            robot.check_poses(pose, name=f"poses[{t}]")
        )
    return X


def batch_coordinates(robot: Robot, poses: FloatArray) -> FloatArray:
    """World coordinates of every node for T poses, shape (T, n, d).

    Parameters
    ----------
    poses : ndarray, shape (T, num_bodies, 3|6)
        Finite pose vectors, R = Rz Ry Rx as for one pose.
    """
    arr = np.asarray(poses, dtype=float)
    want = (robot.num_bodies, robot.pose_size)
    if arr.ndim != 3 or arr.shape[1:] != want:
        raise ModelError(
            f"`poses` must have shape (T, {want[0]}, {want[1]}), got {arr.shape}"
        )
    if not np.isfinite(arr).all():
        raise ModelError("`poses` must be finite")
    return _compiled.coordinates(robot, arr)


class _Solutions(Sequence[StaticsSolution | None]):
    """Per-pose solutions; those of the batched path are built when asked for."""

    def __init__(self, explicit: list[StaticsSolution | None], build: Any) -> None:
        self._explicit = explicit
        self._build = build

    def __len__(self) -> int:
        return len(self._explicit)

    def __getitem__(self, index: Any) -> Any:
        if isinstance(index, slice):
            return tuple(self[i] for i in range(*index.indices(len(self))))
        t = range(len(self))[index]
        if self._explicit[t] is None and self._build is not None:
            self._explicit[t] = self._build(t)
        return self._explicit[t]

    def __repr__(self) -> str:
        return f"<{len(self)} solutions>"

    def __reduce__(self) -> tuple[Any, ...]:
        # pickled (or deep-copied) as the plain tuple of every solution
        return (tuple, (tuple(self),))


def _warm_codes(sol: StaticsSolution) -> FloatArray:
    return np.array(
        [
            -1.0 if a == "min_force_density" else (1.0 if a else 0.0)
            for a in sol.active_bounds
        ]
    )


@dataclass
class _Outcome:
    q: FloatArray
    eq_multipliers: FloatArray
    bound_multipliers: FloatArray
    checks: FloatArray
    iterations: IntArray
    residuals: FloatArray
    status: list[str]
    messages: list[str]
    active: list[tuple[str, ...]]
    solutions: list[StaticsSolution | None]
    batched: np.ndarray
    lengths: FloatArray


def _solve_range(
    robot: Robot,
    X: FloatArray,
    ext: FloatArray | None,
    options: dict[str, Any],
    solver: str,
    tol: float,
    time_limit: float,
    warm_start: bool,
    batch: bool,
    bar: Any,
) -> _Outcome:
    """Solve poses X (T, n, d): batched where it certifies, else one by one."""
    T, s = X.shape[0], robot.num_cables
    m = int(robot.free_bodies.size * (3 if robot.dimension == 2 else 6))
    out = _Outcome(
        q=np.full((T, s), np.nan),
        eq_multipliers=np.full((T, m), np.nan),
        bound_multipliers=np.full((T, s), np.nan),
        checks=np.full((T, 3), np.nan),
        iterations=np.zeros(T, dtype=np.int64),
        residuals=np.full(T, np.nan),
        status=[""] * T,
        messages=[""] * T,
        active=[("",) * s] * T,
        solutions=[None] * T,
        batched=np.zeros(T, dtype=bool),
        lengths=np.full((T, s), np.nan),
    )
    state: dict[str, Any] = {"warm": None}
    weights = options["objective"]
    diagonal = isinstance(weights, str) or np.ndim(weights) == 1
    small = s < SPARSE_MIN_CABLES  # large problems are solved sparse, one by one
    plan = None
    if batch and solver == "auto" and diagonal and small:
        plan = _compiled.plan_for(
            robot,
            options["objective"],
            options["min_force_density"],
            options["min_rest_length"],
            options["max_tension"],
            options["moment_reference"],
        )

    def exact(t: int) -> None:
        sol = None
        try:
            problem = _build_from_coordinates(
                robot,
                X[t],
                external_forces=_forces_at(ext, t),
                t0=time.perf_counter(),
                **options,
            )
            solve = solve_problem if plan is None else partial(_solve_uncertified, plan)
            sol = solve(
                problem,
                solver=solver,
                tol=tol,
                warm_start=state["warm"] if warm_start else None,
                time_limit=time_limit,
            )
            out.status[t], out.messages[t] = "optimal", sol.message
        except PoseError as err:
            out.status[t], out.messages[t] = "invalid", str(err)
        except InfeasibleError as err:
            err.pose_index = t
            out.status[t], out.messages[t] = "infeasible", str(err)
        except SolverError as err:
            out.status[t], out.messages[t] = "solver_error", str(err)
        out.solutions[t] = sol
        if sol is not None:
            out.q[t] = sol.force_densities
            out.residuals[t] = sol.equilibrium_residual
            out.active[t] = sol.active_bounds
            state["warm"] = _warm_codes(sol)
        if bar is not None:
            bar.update(1)

    if plan is None:
        out.lengths = np.linalg.norm(
            X[:, robot.cable_nodes[:, 0]] - X[:, robot.cable_nodes[:, 1]], axis=2
        )
        for t in range(T):
            exact(t)
        return out
    with warnings.catch_warnings():  # pose by pose solves warn once, below
        warnings.simplefilter("ignore", ReactionsNotUniqueWarning)
        not_unique = _solve_compiled(plan, X, ext, tol, warm_start, exact, out, bar)
    if not_unique:
        warnings.warn(
            f"the reactions at the pinned nodes are not unique in {not_unique}"
            " poses; the minimum-norm reactions are used. Add equal_reactions or"
            " frictionless to make them unique.",
            ReactionsNotUniqueWarning,
            stacklevel=4,
        )
    return out


#: Poses per kernel call along a trajectory (the progress bar moves between).
BLOCK_POSES = 4096


def _solve_compiled(
    plan: _compiled.Plan,
    X: FloatArray,
    ext: FloatArray | None,
    tol: float,
    warm_start: bool,
    exact: Any,
    out: _Outcome,
    bar: Any,
) -> int:
    """Solve poses with the compiled kernel, each from the previous pose's
    active bounds; a pose it leaves unsolved is solved alone (and the kernel
    goes on from its bounds), as is every invalid one. Returns how many
    solved poses had reactions that were not unique."""
    st = plan.structure
    T, s, m = X.shape[0], st.s, st.m
    c = 5 * s + m
    not_unique = 0
    t = 0
    while t < T:
        stop = min(T, t + BLOCK_POSES)
        if ext is None:
            E = _compiled._NONE
        elif ext.ndim == 2:
            E = np.ascontiguousarray(ext)[None]
        else:
            E = np.ascontiguousarray(ext[t:stop])
        res, codes, _, done = _compiled._run(
            plan, X[t:stop], E, tol, False, stop_at_failure=True,
            guess=None if warm_start else np.zeros(s, dtype=np.int8),
            chain=warm_start,
        )  # fmt: skip
        res, codes = res[:done], codes[:done]
        out.lengths[t : t + done] = res[:, 3 * s : 4 * s]
        ok = codes[:, s] == 0
        rows = t + np.flatnonzero(ok)
        out.q[rows] = res[ok, :s]
        out.bound_multipliers[rows] = res[ok, 4 * s : 5 * s]
        out.eq_multipliers[rows] = res[ok, 5 * s : c]
        out.checks[rows] = res[ok, c : c + 3]
        out.residuals[rows] = res[ok, c + 3]
        out.iterations[rows] = res[ok, c + 5]
        out.batched[rows] = True
        # every pose built, certified or not (those left over warn, silenced)
        not_unique += int(np.count_nonzero(res[:, c + 6] == 1))
        if rows.size:  # runs of consecutive certified poses with equal bounds
            C = codes[:, :s]
            starts = np.ones(done, dtype=bool)
            starts[1:] = ~ok[:-1] | (C[1:] != C[:-1]).any(axis=1)
            starts &= ok
            ends = np.ones(done, dtype=bool)
            ends[:-1] = ~ok[1:] | starts[1:]
            ends &= ok
            for a, b in zip(
                np.flatnonzero(starts).tolist(),
                np.flatnonzero(ends).tolist(),
                strict=True,
            ):  # whole runs at once: no Python object per pose
                n_run = b + 1 - a
                label = st.active_labels(C[a], _compiled._ACTIVE)
                out.status[t + a : t + b + 1] = ["optimal"] * n_run
                out.messages[t + a : t + b + 1] = [
                    "optimal solution found and verified"
                ] * n_run
                out.active[t + a : t + b + 1] = [label] * n_run
        if bar is not None:
            bar.update(int(ok.sum()))
        for i in np.flatnonzero(~ok).tolist():  # invalid, or the one left unsolved
            exact(t + i)
            sol = out.solutions[t + i]
            if sol is not None and warm_start:
                _compiled.remember(plan, sol)
        t += done
    return not_unique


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
        True; the compiled kernel starts the first pose from those of the
        last pose it solved for this robot). False: every pose from none.
    strict : bool, optional
        Raise :class:`TrajectoryError` at the end if any pose failed (the
        error carries the full solution). Default False: report per pose.
    progress : bool or None, optional
        Show a progress bar on stderr (tqdm): True always, None only when
        stderr is a terminal and the run takes more than about a second,
        False (default) never.
    batch : bool or None, optional
        Solve the poses in one pass of the compiled kernel
        (:mod:`tiso._kernel`): each pose is built, solved by an active-set
        method started from the previous pose's active bounds, and passes
        the same certificate as a single pose; a pose it leaves unsolved is
        solved on its own (and the kernel goes on from its bounds), as is
        every invalid pose. False: one pose at a time on the Python path
        (DAQP, then Clarabel). None (default) or True: the kernel, for a
        diagonal objective, solver "auto" and robots below
        ``SPARSE_MIN_CABLES`` cables. Either way every answer passes the
        same certificate, and the kernel's are solved to rounding whatever
        the tolerance.
    workers : int or None, optional
        Processes to spread a long trajectory over (default 1; None: one per
        CPU core). Each solves a contiguous part of at least
        :data:`MIN_POSES_PER_WORKER` poses; no progress bar is shown then.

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
    n, d = robot.num_nodes, robot.dimension
    ext = check_external_forces(external_forces, [(n, d), (T, n, d)])
    if solver not in SOLVERS:
        raise ModelError(f"`solver` must be one of {SOLVERS}, got {solver!r}")
    tol = check_tol(tol)
    _check_time_limit(time_limit)
    workers = _check_workers(workers)
    X = _coordinates(robot, poses, items)
    options: dict[str, Any] = dict(
        objective=objective,
        min_force_density=min_force_density,
        min_rest_length=min_rest_length,
        max_tension=max_tension,
        moment_reference=moment_reference,
    )
    if batch not in (None, True, False):
        raise ModelError(f"`batch` must be True, False or None, got {batch!r}")
    if batch is None:
        batch = True
    args = (options, solver, tol, time_limit, warm_start, batch)
    chunks = _chunks(T, workers)
    if len(chunks) > 1:
        outcome = _solve_parallel(robot, X, ext, args, chunks)
    else:
        bar = _progress_bar(T, progress)
        try:
            outcome = _solve_range(
                robot, X, ext, options, solver, tol, time_limit, warm_start, batch, bar
            )
        finally:
            if bar is not None:
                bar.close()
    q = outcome.q
    lengths = outcome.lengths
    res = outcome.residuals
    status, messages, active = outcome.status, outcome.messages, outcome.active
    per_pose = (time.perf_counter() - t0) / T

    def build(t: int) -> StaticsSolution | None:
        if not outcome.batched[t]:
            return None
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ReactionsNotUniqueWarning)
            problem = _build_from_coordinates(
                robot,
                X[t],
                external_forces=_forces_at(ext, t),
                t0=time.perf_counter(),
                **options,
            )
        checks = dict(
            zip(
                ("equality_residual", "bound_violation", "stationarity"),
                outcome.checks[t].tolist(),
                strict=True,
            )
        )
        return solution_from_arrays(
            problem,
            q[t],
            outcome.eq_multipliers[t],
            outcome.bound_multipliers[t],
            checks=checks,
            solver=_compiled.SOLVER_NAME,
            iterations=int(outcome.iterations[t]),
            solve_time=per_pose,
            tol=tol,
        )

    solutions = _Solutions(outcome.solutions, build)
    # the lazily built solutions read q and X: give the caller copies to edit
    coords = X.copy()
    kappa = np.asarray(robot.stiffness)
    F = q * lengths
    with np.errstate(invalid="ignore"):
        u = lengths - F / kappa[None, :]
    out = TrajectorySolution(
        cable_names=robot.cable_names,
        force_densities=q.copy(),
        tensions=F,
        cable_lengths=lengths,
        rest_lengths=u,
        node_coordinates=coords,
        status=tuple(status),
        messages=tuple(messages),
        active_bounds=tuple(active),
        equilibrium_residuals=res,
        solutions=solutions,
        solve_time=time.perf_counter() - t0,
    )
    if strict and out.failed:
        lines = "; ".join(f"pose {t}: {out.messages[t]}" for t in out.failed[:5])
        raise TrajectoryError(
            f"{len(out.failed)} of {T} poses failed ({lines})",
            solution=out,
            failed=out.failed,
        )
    return out
