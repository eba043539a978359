"""Inverse statics along a trajectory of poses.

Built on the single-pose solve: every pose is solved and verified by
:func:`tiso.solve_problem`, warm-started from the previous pose's active
bounds. A pose that fails does not stop the run: its status says why.

Examples
--------
>>> import tiso
>>> ex = tiso.load_example("spine2d-bending")
>>> traj = tiso.solve_trajectory(ex.robot, ex.poses, **ex.options)
>>> traj.force_densities.shape, traj.success
((20, 16), True)
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ._typing import FloatArray
from .exceptions import (
    InfeasibleError,
    ModelError,
    PoseError,
    SolverError,
    TrajectoryError,
)
from .model import Robot
from .solve import (
    StaticsSolution,
    _build_from_coordinates,
    check_external_forces,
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
    solutions : tuple of StaticsSolution or None, length T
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
    solutions: tuple[StaticsSolution | None, ...]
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
        Start each pose from the previous pose's active bounds (default True).
    strict : bool, optional
        Raise :class:`TrajectoryError` at the end if any pose failed (the
        error carries the full solution). Default False: report per pose.
    progress : bool or None, optional
        Show a progress bar on stderr (tqdm): True always, None only when
        stderr is a terminal and the run takes more than about a second,
        False (default) never.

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
    s, n, d = robot.num_cables, robot.num_nodes, robot.dimension
    ext = check_external_forces(external_forces, [(n, d), (T, n, d)])
    q = np.full((T, s), np.nan)
    lengths = np.full((T, s), np.nan)
    coords = np.full((T, n, d), np.nan)
    res = np.full(T, np.nan)
    status: list[str] = []
    messages: list[str] = []
    active: list[tuple[str, ...]] = []
    solutions: list[StaticsSolution | None] = []
    previous: np.ndarray | None = None
    bar = _progress_bar(T, progress)
    for t, pose in enumerate(items):
        if bar is not None:
            bar.update(1)
        transforms = robot.check_poses(pose, name=f"poses[{t}]")
        coords[t] = robot._coordinates_from_transforms(transforms)
        lengths[t] = np.linalg.norm(
            coords[t][robot.cable_nodes[:, 0]] - coords[t][robot.cable_nodes[:, 1]],
            axis=1,
        )
        sol = None
        try:
            problem = _build_from_coordinates(
                robot,
                coords[t],
                objective=objective,
                min_force_density=min_force_density,
                min_rest_length=min_rest_length,
                max_tension=max_tension,
                external_forces=None
                if ext is None
                else (ext if ext.ndim == 2 else ext[t]),
                moment_reference=moment_reference,
                t0=time.perf_counter(),
            )
            sol = solve_problem(
                problem,
                solver=solver,
                tol=tol,
                warm_start=previous if warm_start else None,
                time_limit=time_limit,
            )
            status.append("optimal")
            messages.append(sol.message)
        except PoseError as err:
            status.append("invalid")
            messages.append(str(err))
        except InfeasibleError as err:
            err.pose_index = t
            status.append("infeasible")
            messages.append(str(err))
        except SolverError as err:
            status.append("solver_error")
            messages.append(str(err))
        solutions.append(sol)
        if sol is None:
            active.append(("",) * s)
            continue
        q[t] = sol.force_densities
        res[t] = sol.equilibrium_residual
        active.append(sol.active_bounds)
        previous = np.where(
            np.array([a == "min_force_density" for a in sol.active_bounds]),
            -1,
            np.where(
                np.array(
                    [a in ("min_rest_length", "max_tension") for a in sol.active_bounds]
                ),
                1,
                0,
            ),
        )
    if bar is not None:
        bar.close()
    kappa = np.asarray(robot.stiffness)
    F = q * lengths
    with np.errstate(invalid="ignore"):
        u = lengths - F / kappa[None, :]
    out = TrajectorySolution(
        cable_names=robot.cable_names,
        force_densities=q,
        tensions=F,
        cable_lengths=lengths,
        rest_lengths=u,
        node_coordinates=coords,
        status=tuple(status),
        messages=tuple(messages),
        active_bounds=tuple(active),
        equilibrium_residuals=res,
        solutions=tuple(solutions),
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
