"""Verify inverse statics the other way round, and its robustness to errors.

:func:`verify_solution` takes the rest lengths that inverse statics gave for
each pose, lets the robot come to rest with them (forward statics, or a
damped MuJoCo simulation) from that pose, and reports per pose and body how
far it ended from the pose, which cables went slack and whether it rests
stably there. :func:`monte_carlo` does the same with the rest lengths
disturbed the way a real rig disturbs them (motor resolution, calibration
offsets, stiffness errors), many times over, and gives the distribution of
the pose error along the path, as in the paper's hardware test (its
Figs. 8-9); :func:`plot_pose_errors` and :func:`plot_mean_path` draw it.

Examples
--------
>>> import tiso
>>> ex = tiso.load_example("spine2d-hardware")
>>> traj = ex.solve()
>>> report = tiso.verify_solution(ex.robot, ex.poses[:3], traj.rest_lengths[:3])
>>> report.held, report.max_translation_error < 1e-6
(True, True)
"""

from __future__ import annotations

import functools
import math
import os
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ._typing import FloatArray
from .exceptions import ModelError, TensegrityError, UnitWarning, listed
from .forward import check_stiffness, pose_errors, solve_forward_statics
from .model import Robot
from .plan import per_cable
from .rotations import poses_from_transforms
from .workers import check_workers, contiguous_parts, in_parts, workers_for

__all__ = [
    "ENGINES",
    "MonteCarloResult",
    "PoseCheck",
    "VerifyReport",
    "monte_carlo",
    "offset_pose",
    "parse_noise",
    "plot_mean_path",
    "plot_pose_errors",
    "verification_data",
    "verify_solution",
    "write_pose_error_figures",
]

ENGINES = ("statics", "mujoco")
#: What needs the cables' stiffness, per engine (for the message of one without).
_NEEDS = {"statics": "forward statics", "mujoco": "the MuJoCo simulation"}
#: Default tolerances per engine: (translation in m, rotation in rad).
TOLERANCES = {"statics": (1e-6, 1e-6), "mujoco": (1e-3, float(np.deg2rad(0.1)))}
_INSTALL_HINT = 'the mujoco engine needs MuJoCo: pip install "tiso[mujoco]"'


def _mjcf() -> Any:
    """tiso.mjcf, imported on first use, with an install hint when it cannot be."""
    try:
        import mujoco  # noqa: F401

        from . import mjcf
    except ImportError as err:
        raise TensegrityError(f"{_INSTALL_HINT} ({err})") from None
    return mjcf


def _check_engine(engine: Any) -> str:
    if engine not in ENGINES:
        raise ModelError(f"`engine` must be one of {ENGINES}, got {engine!r}")
    return str(engine)


@dataclass(frozen=True, eq=False)
class PoseCheck:
    """How one pose held.

    Attributes
    ----------
    index : int
        The pose's index (in the trajectory it came from).
    held : bool
        Within the tolerances of the pose, at rest, stable, no problem.
    translation_error, rotation_error : ndarray, shape (num_bodies,)
        In m and rad (NaN where the pose could not be tried).
    slack_cables : tuple of str
    stable : bool or None
        Whether the pose is a strict minimum of the energy (None for MuJoCo,
        which reports whether the robot settled instead).
    min_eigenvalue : float
        Smallest eigenvalue of the reduced stiffness matrix in N/m (NaN for
        MuJoCo or a pose not tried).
    message : str
    result : ForwardSolution, MujocoResult or None
    """

    index: int
    held: bool
    translation_error: FloatArray
    rotation_error: FloatArray
    slack_cables: tuple[str, ...]
    stable: bool | None
    min_eigenvalue: float
    message: str
    result: Any = None

    def __repr__(self) -> str:
        return f"PoseCheck(pose {self.index}, held={self.held}, {self.message!r})"


@dataclass(frozen=True, eq=False)
class VerifyReport:
    """The outcome of :func:`verify_solution`, one :class:`PoseCheck` per pose.

    Attributes
    ----------
    robot_name : str
    body_names : tuple of str
        Every body (anchored ones have zero error).
    free_bodies : tuple of int
        Indices of the bodies that move.
    engine : str
    translation_tol, rotation_tol : float
        In m and rad.
    poses : tuple of PoseCheck
    """

    robot_name: str
    body_names: tuple[str, ...]
    free_bodies: tuple[int, ...]
    engine: str
    translation_tol: float
    rotation_tol: float
    poses: tuple[PoseCheck, ...]
    start_offset: tuple[float, float] = (0.0, 0.0)

    @property
    def held(self) -> bool:
        """Whether every pose held."""
        return all(p.held for p in self.poses)

    @property
    def failed(self) -> list[int]:
        """Indices of the poses that did not hold."""
        return [p.index for p in self.poses if not p.held]

    @property
    def translation_errors(self) -> FloatArray:
        """Shape (T, num_bodies), in m."""
        return np.array([p.translation_error for p in self.poses]).reshape(
            len(self.poses), -1
        )

    @property
    def rotation_errors(self) -> FloatArray:
        """Shape (T, num_bodies), in rad."""
        return np.array([p.rotation_error for p in self.poses]).reshape(
            len(self.poses), -1
        )

    @property
    def max_translation_error(self) -> float:
        """Largest translation error over poses and bodies, in m (NaN if none)."""
        e = self.translation_errors
        return float(np.nanmax(e)) if np.isfinite(e).any() else math.nan

    @property
    def max_rotation_error(self) -> float:
        """Largest rotation error over poses and bodies, in rad (NaN if none)."""
        e = self.rotation_errors
        return float(np.nanmax(e)) if np.isfinite(e).any() else math.nan

    def __repr__(self) -> str:
        return f"VerifyReport({self.summary()})"

    def summary(self) -> str:
        """One line: how many poses held and the largest errors."""
        T = len(self.poses)
        held = T - len(self.failed)
        return (
            f"{self.robot_name or 'robot'} ({self.engine}): {held}/{T} pose"
            f"{'s' if T != 1 else ''} held; largest error"
            f" {self.max_translation_error * 1e3:.3g} mm,"
            f" {math.degrees(self.max_rotation_error):.3g} deg"
            f" (tolerance {self.translation_tol * 1e3:.3g} mm,"
            f" {math.degrees(self.rotation_tol):.3g} deg)"
            + (
                f"; started {self.start_offset[0] * 1e3:.3g} mm and"
                f" {math.degrees(self.start_offset[1]):.3g} deg off every moving body"
                if any(self.start_offset)
                else ""
            )
        )

    def table(self) -> str:
        """One row per pose and moving body: errors, stability, slack cables."""
        width = max([len(self.body_names[k]) for k in self.free_bodies] + [4])
        stab = "settled" if self.engine == "mujoco" else "min eig N/m"
        lines = [
            f"{'pose':>4}  {'body':<{width}}  {'error mm':>10}  {'error deg':>10}"
            f"  {stab:>11}  {'held':<4}  slack cables"
        ]
        for p in self.poses:
            for row, k in enumerate(self.free_bodies):
                if self.engine == "mujoco":
                    st = (
                        ""
                        if p.result is None
                        else _settled_word(p.result, self.translation_tol)
                    )
                else:
                    st = (
                        ""
                        if math.isnan(p.min_eigenvalue)
                        else f"{p.min_eigenvalue:.4g}"
                    )
                first = row == 0
                lines.append(
                    f"{p.index if first else '':>4}  {self.body_names[k]:<{width}}"
                    f"  {p.translation_error[k] * 1e3:>10.3g}"
                    f"  {math.degrees(p.rotation_error[k]):>10.3g}"
                    f"  {st if first else '':>11}"
                    f"  {('yes' if p.held else 'NO') if first else '':<4}"
                    f"  {', '.join(p.slack_cables) if first else ''}"
                )
            if not p.held:
                lines.append(f"{'':>4}  {p.message}")
        return "\n".join(lines)


# --------------------------------------------------------------------- inputs
def _check_poses(robot: Robot, poses: Any) -> list[FloatArray]:
    """Transforms (num_bodies, d+1, d+1) per pose."""
    if isinstance(poses, Mapping):
        raise ModelError("`poses` must be a sequence of poses, got one mapping")
    try:
        arr = np.asarray(poses, dtype=float)
    except (TypeError, ValueError):
        arr = None
    single = (robot.num_bodies, robot.pose_size)
    if arr is not None and arr.shape == single:
        raise ModelError(
            f"`poses` is a single pose; pass a sequence of poses, shape (T, {single[0]},"
            f" {single[1]})"
        )
    if isinstance(poses, str) or not isinstance(poses, Sequence | np.ndarray):
        raise ModelError(f"`poses` must be a sequence of poses, got {poses!r}")
    return [robot.check_poses(p, name=f"poses[{t}]") for t, p in enumerate(poses)]


def _rest_lengths(
    robot: Robot, rest_lengths: Any, T: int, kappa: FloatArray
) -> tuple[FloatArray, list[str]]:
    """Rest lengths (T, s) and a note per pose for rows that are missing."""
    s = robot.num_cables
    notes = [""] * T
    if hasattr(rest_lengths, "tensions") and hasattr(rest_lengths, "cable_lengths"):
        sol = rest_lengths
        F = np.asarray(sol.tensions, dtype=float).reshape(-1, s)
        ell = np.asarray(sol.cable_lengths, dtype=float).reshape(-1, s)
        u = ell - F / kappa[None, :]
        status = getattr(sol, "status", None)
        messages = getattr(sol, "messages", None)
        if isinstance(status, tuple) and isinstance(messages, tuple):
            for t, st in enumerate(status):
                if st != "optimal" and t < T:
                    notes[t] = f"inverse statics {st}: {messages[t]}"
    else:
        try:
            u = np.asarray(rest_lengths, dtype=float)
        except (TypeError, ValueError) as err:
            raise ModelError(
                f"`rest_lengths` must be numbers or a solution, got {rest_lengths!r}"
            ) from err
        if u.shape == (s,) and T == 1:
            u = u[None]
    if u.shape != (T, s):
        raise ModelError(
            f"`rest_lengths` must have shape ({T}, {s}) (one row per pose), got {u.shape}"
        )
    for t in range(T):
        if not np.all(np.isfinite(u[t])) and not notes[t]:
            notes[t] = "no rest lengths for this pose"
    return u, notes


def _tolerances(
    engine: str, translation_tol: float | None, rotation_tol: float | None
) -> tuple[float, float]:
    t_default, r_default = TOLERANCES[engine]
    t = t_default if translation_tol is None else float(translation_tol)
    r = r_default if rotation_tol is None else float(rotation_tol)
    if not (t > 0 and r > 0 and math.isfinite(t) and math.isfinite(r)):
        raise ModelError(
            f"tolerances must be finite and > 0, got {translation_tol!r}, {rotation_tol!r}"
        )
    return t, r


def _settle(
    engine: str,
    robot: Robot,
    pose: FloatArray,
    u: FloatArray,
    kappa: FloatArray,
    external_forces: Any,
    tols: tuple[float, float],
    index: int,
    mujoco_options: Mapping[str, Any],
    start: FloatArray | None = None,
) -> PoseCheck:
    """Let the robot come to rest with rest lengths `u`, from `start`
    (default: `pose`, where it should rest)."""
    start = pose if start is None else start
    if engine == "statics":
        fwd = solve_forward_statics(
            robot,
            u,
            start,
            stiffness=kappa,
            external_forces=external_forces,
            target_pose=pose,
        )
        return PoseCheck(
            index=index,
            held=fwd.held(*tols),
            translation_error=fwd.translation_error,
            rotation_error=fwd.rotation_error,
            slack_cables=fwd.slack_cables,
            stable=fwd.stable,
            min_eigenvalue=fwd.min_eigenvalue,
            message=fwd.message,
            result=fwd,
        )
    if external_forces is not None:
        raise ModelError("the mujoco engine takes no `external_forces`")
    res = _mjcf().simulate_mujoco(
        robot,
        pose,
        u,
        target_pose=pose,
        start_pose=start,
        stiffness=kappa,
        **mujoco_options,
    )  # (the model and its pins at the pose; the bodies let go from `start`)
    return PoseCheck(
        index=index,
        held=bool(res.held(*tols)),
        translation_error=np.asarray(res.translation_error, dtype=float),
        rotation_error=np.asarray(res.rotation_error, dtype=float),
        slack_cables=tuple(res.slack_cables),
        stable=None,
        min_eigenvalue=math.nan,
        message=str(res.message),
        result=res,
    )


def _not_tried(robot: Robot, index: int, message: str) -> PoseCheck:
    nan = np.full(robot.num_bodies, np.nan)
    return PoseCheck(index, False, nan, nan.copy(), (), None, math.nan, message)


def verify_solution(
    robot: Robot,
    poses: Any,
    rest_lengths: Any,
    *,
    stiffness: float | ArrayLike | None = None,
    external_forces: ArrayLike | None = None,
    engine: str = "statics",
    translation_tol: float | None = None,
    rotation_tol: float | None = None,
    pose_indices: Sequence[int] | None = None,
    mujoco_options: Mapping[str, Any] | None = None,
    progress: bool | None = False,
    workers: int | None = 1,
    start_offset: float | tuple[float, float] | None = None,
) -> VerifyReport:
    """Check that the rest lengths of every pose hold the robot in that pose.

    For each pose, the robot starts at the pose (or `start_offset` off it)
    with the given rest lengths and comes to rest
    (:func:`tiso.solve_forward_statics`, or MuJoCo with ``engine="mujoco"``);
    the pose holds when it rests stably within the tolerances of the pose.

    Parameters
    ----------
    robot : Robot
    poses : sequence of poses, shape (T, num_bodies, 3|6)
        Each as accepted by :meth:`Robot.check_poses`.
    rest_lengths : array-like, shape (T, s), or TrajectorySolution
        Rest lengths in m; from a solution they are l - F / kappa with the
        stiffness below (so robots without stiffness can be checked too), and
        poses that failed there are reported as not held.
    stiffness : float or array-like, shape (s,), optional
        kappa in N/m for cables without their own; see
        :func:`tiso.forward.check_stiffness`.
    external_forces : array-like, shape (n, d), optional
        Extra constant nodal forces in N (statics engine only).
    engine : {"statics", "mujoco"}, optional
    translation_tol, rotation_tol : float, optional
        In m and rad; default 1e-6 and 1e-6 (statics), 1 mm and 0.1 degree
        (mujoco).
    pose_indices : sequence of int, optional
        The poses' own indices, for the report (default 0..T-1).
    mujoco_options : mapping, optional
        Keyword arguments for :func:`tiso.mjcf.simulate_mujoco`.
    progress : bool or None, optional
        A progress bar on stderr (one step a pose; with workers, a part's
        poses as it ends): True always, None only where stderr is a
        terminal and the check lasts over a second, False (default) never.
    workers : int or None, optional
        Processes to spread the poses over (default 1; None: one per CPU
        core this process may use), each with :data:`MIN_CHECKS_PER_WORKER`
        poses at least; the same checks for any number.
    start_offset : float or (float, float), optional
        Start each pose off it (:func:`offset_pose`): every moving body
        moved by this many m along each axis and each of its pose angles
        changed by this many rad (the second number; one number: no turn),
        so that the check shows the pose is found again, not only kept.
        Default None: the engine's, :data:`MUJOCO_START_OFFSET` (0.5 mm,
        0.2 deg) for MuJoCo, where a run started exactly at an unstable
        balance stays there, and 0 for statics, which judges stability by
        the stiffness matrix. 0 starts exactly at the pose. The Monte Carlo
        starts at the pose.

    Returns
    -------
    VerifyReport

    Raises
    ------
    ModelError
        For malformed arguments or a cable without stiffness.
    TensegrityError
        For the mujoco engine when MuJoCo is not installed.
    """
    engine = _check_engine(engine)
    tols = _tolerances(engine, translation_tol, rotation_tol)
    workers = check_workers(workers)
    offset = _start_offset(start_offset, engine)
    kappa = check_stiffness(robot, stiffness, needs=_NEEDS[engine])
    transforms = _check_poses(robot, poses)
    T = len(transforms)
    u, notes = _rest_lengths(robot, rest_lengths, T, kappa)
    indices = list(range(T)) if pose_indices is None else [int(i) for i in pose_indices]
    if len(indices) != T:
        raise ModelError(f"`pose_indices` must have {T} entries, got {len(indices)}")
    if engine == "mujoco":
        _mjcf()
    trial = _Trial(
        robot, engine, transforms, u, notes, kappa, external_forces, tols,
        indices, dict(mujoco_options or {}), offset,
    )  # fmt: skip
    to_settle = sum(not note for note in notes)
    k = workers_for(workers, T, to_settle, MIN_CHECKS_PER_WORKER)
    # (on workers about 4 parts a worker: the slow poses spread)
    parts = contiguous_parts(T, min(T, 4 * k))
    done = in_parts(
        functools.partial(_check_poses_in, trial), parts, [b - a for a, b in parts],
        k, progress,
    )  # fmt: skip
    checks = [check for part in done for check in part]
    return VerifyReport(
        robot_name=robot.name,
        body_names=tuple(b.name for b in robot.bodies),
        free_bodies=tuple(int(k) for k in robot.free_bodies),
        engine=engine,
        translation_tol=tols[0],
        rotation_tol=tols[1],
        poses=tuple(checks),
        start_offset=offset,
    )


#: Where a MuJoCo check starts by default: this far off the pose (m along
#: each axis, rad about each pose angle, :func:`offset_pose`). A simulation
#: started exactly at a balance point stays there, stable or not (an
#: inverted bar on one rope was "held"); from a start this far off, a
#: mechanism or an unstable balance shows. The statics engine starts at the
#: pose: its stability is the stiffness matrix's.
MUJOCO_START_OFFSET = (5e-4, math.radians(0.2))


def offset_pose(
    robot: Robot, pose: Any, translation: float, rotation: float = 0.0
) -> FloatArray:
    """`pose` with every moving body moved by `translation` m along each
    axis and each of its pose angles (gamma in 2D; the ZYX Euler angles
    phi_x, phi_y, phi_z in 3D) changed by `rotation` rad; anchored bodies
    stay.

    Returns
    -------
    ndarray, shape (num_bodies, 3|6)
        Pose vectors.
    """
    vectors = robot.pose_vectors(pose)
    d = robot.dimension
    moving = robot.free_bodies
    vectors[moving, :d] += translation
    vectors[moving, d:] += rotation
    return vectors


def _start_offset(value: Any, engine: str) -> tuple[float, float]:
    """`start_offset` as (m, rad), each finite; None: the engine's default
    (:data:`MUJOCO_START_OFFSET` for MuJoCo, none for statics)."""
    if value is None:
        return MUJOCO_START_OFFSET if engine == "mujoco" else (0.0, 0.0)
    try:
        given = np.asarray(value, dtype=float).ravel()
    except (TypeError, ValueError):
        given = np.array([np.nan])
    if (
        isinstance(value, bool | str)
        or given.size not in (1, 2)
        or not np.all(np.isfinite(given))
    ):
        raise ModelError(
            f"`start_offset` must be a number of m, or (m, rad), finite; got {value!r}"
        )
    return float(given[0]), float(given[1]) if given.size == 2 else 0.0


# ----------------------------------------------------------------- Monte Carlo
@dataclass(frozen=True, eq=False)
class MonteCarloResult:
    """Pose errors over many disturbed runs of a trajectory (:func:`monte_carlo`).

    Attributes
    ----------
    robot_name : str
    body_names, node_names : tuple of str
    free_bodies : tuple of int
    dimension : int
    pose_indices : tuple of int
    target_poses : ndarray, shape (T, num_bodies, 3|6)
    poses : ndarray, shape (samples, T, num_bodies, 3|6)
        Where each run came to rest (NaN where it did not converge).
    errors : ndarray, shape (samples, T, num_bodies, 3|6)
        Signed pose errors: (dx, dy, dgamma), or (dx, dy, dz) and the rotation
        vector from the target orientation, m and rad.
    translation_errors, rotation_errors : ndarray, shape (samples, T, num_bodies)
        In m and rad.
    node_errors : ndarray, shape (samples, T, n)
        Distance of every node from its target position, in m.
    held : ndarray of bool, shape (samples, T)
        The run converged to a stable minimum with no problem (whatever the
        error).
    slack : ndarray of bool, shape (samples, T)
        Some cable went slack.
    resolution, offset, stiffness_error : ndarray, shape (s,)
        The error sizes used (m, m, fraction).
    samples, seed : int
    engine : str
    """

    robot_name: str
    body_names: tuple[str, ...]
    node_names: tuple[str, ...]
    free_bodies: tuple[int, ...]
    dimension: int
    pose_indices: tuple[int, ...]
    target_poses: FloatArray
    poses: FloatArray
    errors: FloatArray
    translation_errors: FloatArray
    rotation_errors: FloatArray
    node_errors: FloatArray
    held: Any
    slack: Any
    resolution: FloatArray
    offset: FloatArray
    stiffness_error: FloatArray
    samples: int
    seed: int
    engine: str

    def _stat(self, a: FloatArray, fn: Any) -> FloatArray:
        with np.errstate(invalid="ignore"):
            import warnings

            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                out: FloatArray = fn(a, axis=0)
        return out

    @property
    def translation_mean(self) -> FloatArray:
        """Mean translation error per pose and body, shape (T, num_bodies), m."""
        return self._stat(self.translation_errors, np.nanmean)

    @property
    def translation_std(self) -> FloatArray:
        """Standard deviation of the translation error, shape (T, num_bodies), m."""
        return self._stat(self.translation_errors, np.nanstd)

    @property
    def rotation_mean(self) -> FloatArray:
        """Mean rotation error per pose and body, shape (T, num_bodies), rad."""
        return self._stat(self.rotation_errors, np.nanmean)

    @property
    def rotation_std(self) -> FloatArray:
        """Standard deviation of the rotation error, shape (T, num_bodies), rad."""
        return self._stat(self.rotation_errors, np.nanstd)

    @property
    def error_mean(self) -> FloatArray:
        """Mean signed error per component, shape (T, num_bodies, 3|6)."""
        return self._stat(self.errors, np.nanmean)

    @property
    def error_std(self) -> FloatArray:
        """Standard deviation per component, shape (T, num_bodies, 3|6)."""
        return self._stat(self.errors, np.nanstd)

    def node_error(self, node: str) -> FloatArray:
        """Errors of one node (``"body.node"``), shape (samples, T), in m."""
        if node not in self.node_names:
            raise ModelError(
                f"unknown node {node!r} (nodes: {listed(self.node_names, 8)})"
            )
        out: FloatArray = self.node_errors[:, :, self.node_names.index(node)]
        return out

    def __repr__(self) -> str:
        held = float(self.held.mean()) if self.held.size else math.nan
        return (
            f"MonteCarloResult({self.robot_name or 'robot'} ({self.engine}),"
            f" {self.samples} run{'s' if self.samples != 1 else ''} of"
            f" {len(self.pose_indices)} pose{'s' if len(self.pose_indices) != 1 else ''},"
            f" seed {self.seed},"
            f" {held:.1%} at rest stably)"
        )

    def summary(self) -> str:
        """Per moving body: mean, standard deviation and largest error."""

        def mm(x: float) -> str:
            return f"{x * 1e3:.3g} mm"

        lines = [
            f"{self.robot_name or 'robot'} ({self.engine}): {self.samples} run"
            f"{'s' if self.samples != 1 else ''} of {len(self.pose_indices)} pose"
            f"{'s' if len(self.pose_indices) != 1 else ''}, seed {self.seed}; errors:"
            f" resolution {_describe(self.resolution, 1e3, 'mm')},"
            f" offset {_describe(self.offset, 1e3, 'mm')} (std),"
            f" stiffness {_describe(self.stiffness_error, 100, '%')} (std)"
        ]
        held = self.held.mean() if self.held.size else math.nan
        lines.append(f"  {held * 100:.1f}% of the runs rest stably")
        for k in self.free_bodies:
            t = self.translation_errors[:, :, k]
            r = self.rotation_errors[:, :, k]
            if not np.isfinite(t).any():
                lines.append(f"  {self.body_names[k]}: no run converged")
                continue
            lines.append(
                f"  {self.body_names[k]}: translation {mm(float(np.nanmean(t)))} mean,"
                f" {mm(float(np.nanstd(t)))} std, {mm(float(np.nanmax(t)))} max;"
                f" rotation {math.degrees(float(np.nanmean(r))):.3g} deg mean,"
                f" {math.degrees(float(np.nanstd(r))):.3g} deg std,"
                f" {math.degrees(float(np.nanmax(r))):.3g} deg max"
            )
        return "\n".join(lines)


def _describe(values: FloatArray, factor: float, unit: str) -> str:
    if values.size == 0:
        return f"0 {unit}"
    lo, hi = float(values.min()), float(values.max())
    if lo == hi:
        return f"{lo * factor:.3g} {unit}"
    return f"{lo * factor:.3g}-{hi * factor:.3g} {unit}"


def _per_cable(value: Any, s: int, name: str) -> FloatArray:
    """A size per cable (scalar or (s,)), finite and >= 0."""
    arr = per_cable(value, s, name, default=0.0)
    if np.any(arr < 0):
        raise ModelError(f"`{name}` must be finite and >= 0, got {value!r}")
    return arr


def monte_carlo(
    robot: Robot,
    poses: Any,
    rest_lengths: Any,
    *,
    resolution: float | ArrayLike = 0.0,
    offset: float | ArrayLike = 0.0,
    stiffness_error: float | ArrayLike = 0.0,
    samples: int = 100,
    seed: int = 0,
    stiffness: float | ArrayLike | None = None,
    external_forces: ArrayLike | None = None,
    engine: str = "statics",
    pose_indices: Sequence[int] | None = None,
    mujoco_options: Mapping[str, Any] | None = None,
    progress: bool | None = False,
    workers: int | None = 1,
) -> MonteCarloResult:
    """Run a trajectory open loop many times with disturbed rest lengths.

    Each run is one trial on a rig: every cable gets its own calibration
    offset and stiffness error, drawn once per run, and every commanded
    rest length is rounded to the motor's resolution. For each pose the
    robot comes to rest from the pose with the disturbed rest lengths, and
    the errors to the pose are recorded.

    Parameters
    ----------
    robot : Robot
    poses : sequence of poses, shape (T, num_bodies, 3|6)
    rest_lengths : array-like, shape (T, s), or TrajectorySolution
        The commanded rest lengths in m (see :func:`verify_solution`).
    resolution : float or array-like, shape (s,), optional
        Motor resolution in m: each commanded rest length is rounded to a grid
        of this spacing, whose phase is random per run and cable (an error
        uniform in +-resolution/2, correlated along the path as a real
        quantiser's). Default 0.
    offset : float or array-like, shape (s,), optional
        Standard deviation of a calibration offset of each rest length, in m,
        drawn once per run and cable (normal). Default 0.
    stiffness_error : float or array-like, shape (s,), optional
        Standard deviation of the relative error of each cable's stiffness,
        drawn once per run and cable (normal, at most 0.3). Default 0.
    samples : int, optional
        Number of runs (default 100).
    seed : int, optional
        Seed of the random generator: the same seed gives the same result.
    stiffness, external_forces, engine, pose_indices, mujoco_options
        As for :func:`verify_solution`.
    progress : bool or None, optional
        As for :func:`verify_solution` (one step a pose of a run: samples x
        T steps; with workers, T steps as each run ends).
    workers : int or None, optional
        Processes to spread the runs over (default 1; None: one per CPU
        core this process may use), each with :data:`MIN_CHECKS_PER_WORKER`
        poses of runs at least. The runs and their random errors are the
        same for any number of workers.

    Returns
    -------
    MonteCarloResult
    """
    engine = _check_engine(engine)
    workers = check_workers(workers)
    if not isinstance(samples, int) or isinstance(samples, bool) or samples < 1:
        raise ModelError(f"`samples` must be a positive integer, got {samples!r}")
    if not isinstance(seed, int) or isinstance(seed, bool):
        raise ModelError(f"`seed` must be an integer, got {seed!r}")
    s, nb = robot.num_cables, robot.num_bodies
    res = _per_cable(resolution, s, "resolution")
    off = _per_cable(offset, s, "offset")
    kerr = _per_cable(stiffness_error, s, "stiffness_error")
    if np.any(kerr > 0.3):
        raise ModelError(
            f"`stiffness_error` must be at most 0.3 (30%), got {kerr.max():.3g}"
        )
    kappa = check_stiffness(robot, stiffness, needs=_NEEDS[engine])
    transforms = _check_poses(robot, poses)
    T = len(transforms)
    u, notes = _rest_lengths(robot, rest_lengths, T, kappa)
    indices = list(range(T)) if pose_indices is None else [int(i) for i in pose_indices]
    if len(indices) != T:
        raise ModelError(f"`pose_indices` must have {T} entries, got {len(indices)}")
    if engine == "mujoco":
        _mjcf()
    rng = np.random.default_rng(seed)
    phase = rng.uniform(0.0, 1.0, (samples, s))
    offsets = rng.normal(0.0, 1.0, (samples, s)) * off
    factors = 1.0 + rng.normal(0.0, 1.0, (samples, s)) * kerr
    p = robot.pose_size
    target = np.array([poses_from_transforms(Tt) for Tt in transforms]).reshape(
        T, nb, p
    )
    targets_X = [robot._coordinates_from_transforms(Tt) for Tt in transforms]
    trial = _Trial(
        robot, engine, transforms, u, notes, kappa, external_forces,
        TOLERANCES[engine], indices, dict(mujoco_options or {}),
    )  # fmt: skip
    to_settle = samples * sum(not note for note in notes)
    k = workers_for(workers, samples, to_settle, MIN_CHECKS_PER_WORKER)
    runs = in_parts(
        functools.partial(_run, trial, res, targets_X),
        list(zip(phase, offsets, factors, strict=True)), [T] * samples, k, progress,
    )  # fmt: skip
    out_poses, errors, t_err, r_err, node_err, held, slack = (
        np.stack([run[j] for run in runs]) for j in range(7)
    )
    return MonteCarloResult(
        robot_name=robot.name,
        body_names=tuple(b.name for b in robot.bodies),
        node_names=robot.node_names,
        free_bodies=tuple(int(k) for k in robot.free_bodies),
        dimension=robot.dimension,
        pose_indices=tuple(indices),
        target_poses=target,
        poses=out_poses,
        errors=errors,
        translation_errors=t_err,
        rotation_errors=r_err,
        node_errors=node_err,
        held=held,
        slack=slack,
        resolution=res,
        offset=off,
        stiffness_error=kerr,
        samples=samples,
        seed=seed,
        engine=engine,
    )


#: Fewest poses to check (or poses of Monte Carlo runs) per worker process
#: worth starting it: a process costs about 0.3 s, a pose's forward statics
#: 10-50 ms (20 quadruped poses: 0.56 s on one process, 0.87 s on two).
MIN_CHECKS_PER_WORKER = 40


def _check_poses_in(trial: _Trial, part: tuple[int, int], step: Any) -> list[PoseCheck]:
    """The checks of poses a to b - 1 (`part`) of a :func:`verify_solution`
    trial; `step()` after each."""
    checks = []
    for t in range(*part):
        note = trial.notes[t]
        robot, index = trial.robot, trial.indices[t]
        checks.append(
            _not_tried(robot, index, note)
            if note
            else trial.settle(t, trial.u[t], trial.kappa)
        )
        if step is not None:
            step()
    return checks


@dataclass(frozen=True, eq=False)
class _Trial:
    """What every check of a :func:`verify_solution` or run of a
    :func:`monte_carlo` shares (a worker gets it whole)."""

    robot: Robot
    engine: str
    transforms: list[FloatArray]  # each pose's (nb, d + 1, d + 1)
    u: FloatArray  # (T, s), the commanded rest lengths
    notes: list[str]  # why a pose is not tried ("" where it is)
    kappa: FloatArray
    external_forces: Any
    tols: tuple[float, float]
    indices: list[int]
    mujoco_options: dict[str, Any]
    start_offset: tuple[float, float] = (0.0, 0.0)  # (m, rad; verify_solution)

    def settle(self, t: int, u: FloatArray, kappa: FloatArray) -> PoseCheck:
        """Pose t come to rest with rest lengths u and stiffness kappa, from
        the pose or `start_offset` off it."""
        start = None
        if any(self.start_offset):
            start = offset_pose(self.robot, self.transforms[t], *self.start_offset)
        return _settle(
            self.engine, self.robot, self.transforms[t], u, kappa,
            self.external_forces, self.tols, self.indices[t], self.mujoco_options,
            start,
        )  # fmt: skip


def _settled_word(result: Any, translation_tol: float) -> str:
    """A MuJoCo run in the table's `settled` column: true, "at rest" (it
    did not settle, but it still moves well within `translation_tol`, m,
    and not more and more: :meth:`tiso.mjcf.MujocoResult.at_rest`) or
    false."""
    if result.settled:
        return "true"
    return "at rest" if result.at_rest(translation_tol) else "false"


def _run(
    trial: _Trial, res: FloatArray, targets_X: list[FloatArray],
    errors_of_run: tuple[FloatArray, FloatArray, FloatArray], step: Any,
) -> tuple[FloatArray, ...]:  # fmt: skip
    """One run of a Monte Carlo, its errors (grid phase, offsets, stiffness
    factors) drawn beforehand: each pose with them, settled; (poses, errors,
    translation errors, rotation errors, node errors, held, slack), one row
    a pose. `res`: the motors' grid (s,); `targets_X`: each pose's node
    coordinates (n, d). `step()` after each pose."""
    phase, offset, factor = errors_of_run
    robot, engine = trial.robot, trial.engine
    T, nb, n, p = (
        len(trial.transforms),
        robot.num_bodies,
        robot.num_nodes,
        robot.pose_size,
    )
    poses = np.full((T, nb, p), np.nan)
    errors = np.full((T, nb, p), np.nan)
    t_err = np.full((T, nb), np.nan)
    r_err = np.full((T, nb), np.nan)
    node_err = np.full((T, n), np.nan)
    held = np.zeros(T, dtype=bool)
    slack = np.zeros(T, dtype=bool)
    k_i = trial.kappa * factor
    grid = res > 0
    o, spacing = phase * res, np.where(grid, res, 1.0)  # (the run's motor grid)
    for t in range(T):
        try:
            if trial.notes[t]:
                continue
            u_cmd = trial.u[t] + offset
            if grid.any():
                u_cmd = np.where(grid, o + res * np.round((u_cmd - o) / spacing), u_cmd)
            check = trial.settle(t, u_cmd, k_i)
            result = check.result
            held[t] = bool(
                result.converged and result.stable and not result.problems
                if engine == "statics"
                else result.at_rest(trial.tols[0])
            )
            slack[t] = bool(check.slack_cables)
            if engine == "statics" and not result.converged:
                continue
            final = (
                result.transforms
                if engine == "statics"
                else robot.check_poses(result.pose)
            )
            te, re, comp = pose_errors(final, trial.transforms[t])
            poses[t] = np.asarray(result.pose, dtype=float).reshape(nb, p)
            errors[t] = comp
            t_err[t], r_err[t] = te, re
            X = robot._coordinates_from_transforms(final)
            node_err[t] = np.linalg.norm(X - targets_X[t], axis=1)
        finally:
            if step is not None:
                step()  # (a pose of a run, done)
    return poses, errors, t_err, r_err, node_err, held, slack


# ------------------------------------------------------------------ noise specs
#: Names accepted by :func:`parse_noise`, with the kind of their value.
NOISE_KINDS = {"resolution": "length", "offset": "length", "stiffness": "fraction"}


#: A bare number (m) of at least this in a length of :func:`parse_noise`
#: gets a UnitWarning: a motor's resolution or offset of a centimetre or
#: more is more likely millimetres written without the unit.
BARE_LENGTH_NOTE = 0.01


def parse_noise(specs: Sequence[str]) -> dict[str, float]:
    """Read ``NAME=VALUE`` error sizes (the command line's ``--noise``).

    Names: ``resolution`` and ``offset`` (lengths, e.g. ``0.1mm``; a bare
    number is in m, and one of 1 cm or more gets a :class:`tiso.UnitWarning`)
    and ``stiffness`` (a fraction, ``0.05`` or ``5%``).

    Returns
    -------
    dict
        Keyword arguments for :func:`monte_carlo` (``resolution``,
        ``offset``, ``stiffness_error``).

    Raises
    ------
    ModelError
        For an unknown name or an unreadable value.
    """
    from .units import is_bare_number, to_si

    out: dict[str, float] = {}
    for spec in specs:
        name, sep, value = str(spec).partition("=")
        name = name.strip().lower()
        if not sep or name not in NOISE_KINDS:
            raise ModelError(
                f"--noise {spec!r}: expected NAME=VALUE with NAME one of"
                f" {', '.join(NOISE_KINDS)} (e.g. resolution=0.1mm)"
            )
        value = value.strip()
        if NOISE_KINDS[name] == "fraction":
            try:
                v = float(value[:-1]) / 100.0 if value.endswith("%") else float(value)
            except ValueError:
                raise ModelError(
                    f"--noise {spec!r}: {value!r} is not a fraction (e.g. 0.05 or 5%)"
                ) from None
        else:
            v = to_si(value, "length", f"--noise {name}")
            if math.isfinite(v) and v >= BARE_LENGTH_NOTE and is_bare_number(value):
                warnings.warn(
                    f"--noise {name}={value} is read as {v:g} m (a bare number is"
                    f" in m): for millimetres write {name}={value}mm",
                    UnitWarning,
                    stacklevel=2,
                )
        if not math.isfinite(v) or v < 0:
            raise ModelError(f"--noise {spec!r}: must be finite and >= 0")
        out["stiffness_error" if name == "stiffness" else name] = v
    return out


# ------------------------------------------------------------ for the report
def _floats(a: Any) -> Any:
    """Nested lists of floats, NaN as None (JSON null)."""
    arr = np.asarray(a, dtype=float)
    if arr.ndim == 0:
        v = float(arr)
        return None if math.isnan(v) else v
    return [_floats(x) for x in arr]


def verification_data(
    report: VerifyReport, monte_carlo: MonteCarloResult | None = None
) -> dict[str, Any]:
    """A verification as plain JSON-ready data: what the HTML report shows of
    it, and what ``tiso verify DIR --plot`` keeps in ``verification.json``.

    Per pose: its index, whether it held, the largest translation (m) and
    rotation (rad) error over the bodies, the slack cables, stability and
    message; with a Monte Carlo, per pose and moving body the mean and
    standard deviation of the translation and rotation errors.
    """
    moving = list(report.free_bodies)
    poses = []
    for p in report.poses:
        tr = np.asarray(p.translation_error, dtype=float)[moving]
        rot = np.asarray(p.rotation_error, dtype=float)[moving]
        poses.append(
            {
                "index": int(p.index),
                "held": bool(p.held),
                "translation_error": _floats(np.nanmax(tr))
                if np.isfinite(tr).any()
                else None,
                "rotation_error": _floats(np.nanmax(rot))
                if np.isfinite(rot).any()
                else None,
                "slack_cables": list(p.slack_cables),
                "stable": p.stable,
                "message": p.message,
            }
        )
    out: dict[str, Any] = {
        "robot_name": report.robot_name,
        "engine": report.engine,
        "translation_tol": report.translation_tol,
        "rotation_tol": report.rotation_tol,
        "start_offset": list(report.start_offset),
        "poses": poses,
        "monte_carlo": None,
        "units": {"errors": "m, rad", "tolerances": "m, rad", "start_offset": "m, rad"},
    }
    mc = monte_carlo
    if mc is not None:
        k = list(mc.free_bodies)
        out["monte_carlo"] = {
            "samples": mc.samples,
            "seed": mc.seed,
            "engine": mc.engine,
            "resolution": _floats(np.nanmax(mc.resolution, initial=0.0)),
            "offset": _floats(np.nanmax(mc.offset, initial=0.0)),
            "stiffness_error": _floats(np.nanmax(mc.stiffness_error, initial=0.0)),
            "pose_indices": [int(i) for i in mc.pose_indices],
            "bodies": [mc.body_names[j] for j in k],
            "translation_mean": _floats(mc.translation_mean[:, k]),
            "translation_std": _floats(mc.translation_std[:, k]),
            "rotation_mean": _floats(mc.rotation_mean[:, k]),
            "rotation_std": _floats(mc.rotation_std[:, k]),
        }
    return out


# ------------------------------------------------------------------ pictures
def _body_index(result: MonteCarloResult, body: str | None) -> int:
    if body is None:
        if not result.free_bodies:
            raise ModelError("the robot has no moving body")
        return result.free_bodies[0]
    if body not in result.body_names:
        raise ModelError(
            f"unknown body {body!r} (bodies: {', '.join(result.body_names)})"
        )
    return result.body_names.index(body)


def _component_labels(dimension: int) -> list[tuple[str, float, str]]:
    """(label, factor, unit) per pose component: mm and degrees."""
    deg = 180.0 / math.pi
    if dimension == 2:
        return [("x", 1e3, "mm"), ("y", 1e3, "mm"), ("γ", deg, "deg")]
    return [
        ("x", 1e3, "mm"),
        ("y", 1e3, "mm"),
        ("z", 1e3, "mm"),
        ("rotation about x", deg, "deg"),
        ("rotation about y", deg, "deg"),
        ("rotation about z", deg, "deg"),
    ]


def plot_pose_errors(
    result: MonteCarloResult, body: str | None = None, *, axes: Any = None
) -> Any:
    """The errors of one body's pose along the path: mean and one standard deviation.

    Like the paper's Fig. 9 (red: mean over the runs; pink band: one
    standard deviation), one panel per pose component.

    Parameters
    ----------
    result : MonteCarloResult
    body : str, optional
        Body name (default: the first moving body).
    axes : sequence of Axes, optional
        One per component (3 in 2D, 6 in 3D); a new figure when None.

    Returns
    -------
    ndarray of Axes
    """
    k = _body_index(result, body)
    labels = _component_labels(result.dimension)
    if axes is None:
        import matplotlib.pyplot as plt

        rows = len(labels)
        fig, axes = plt.subplots(
            rows, 1, sharex=True, figsize=(6.4, 1.9 * rows), layout="constrained"
        )
    axes = np.atleast_1d(np.asarray(axes, dtype=object))
    if axes.size != len(labels):
        raise ModelError(f"`axes` must hold {len(labels)} Axes, got {axes.size}")
    x = np.asarray(result.pose_indices)
    mean, std = result.error_mean[:, k], result.error_std[:, k]
    for c, (ax, (name, factor, unit)) in enumerate(zip(axes.flat, labels, strict=True)):
        m, sd = mean[:, c] * factor, std[:, c] * factor
        ax.fill_between(
            x, m - sd, m + sd, color="pink", alpha=0.8, lw=0, label="±1 std"
        )
        ax.plot(x, m, color="red", lw=1.5, label="mean")
        ax.axhline(0.0, color="0.6", lw=0.6)
        ax.set_ylabel(f"{name} error ({unit})")
    axes.flat[0].set_title(
        f"{result.robot_name or 'robot'}: {result.body_names[k]} pose error,"
        f" {result.samples} runs"
    )
    axes.flat[0].legend(loc="upper right", fontsize="small")
    axes.flat[-1].set_xlabel("pose")
    return axes


def plot_mean_path(
    result: MonteCarloResult,
    body: str | None = None,
    *,
    ax: Any = None,
) -> Any:
    """The intended path of a body's origin and the mean path over the runs.

    Like the paper's Fig. 8: the target path dashed, the mean of the runs in
    red with one standard deviation as error bars, in the plane of the two
    world axes along which the path moves most.

    Parameters
    ----------
    result : MonteCarloResult
    body : str, optional
        Body whose origin is drawn (default: the first moving body).
    ax : Axes, optional

    Returns
    -------
    Axes
    """
    d = result.dimension
    k = _body_index(result, body)
    target = result.target_poses[:, k, :d]
    runs = result.poses[:, :, k, :d]
    with np.errstate(invalid="ignore"):
        import warnings

        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            mean = np.nanmean(runs, axis=0)
            std = np.nanstd(runs, axis=0)
    span = np.ptp(target, axis=0)
    a, b = sorted(np.argsort(span)[::-1][:2]) if d == 3 else (0, 1)
    if ax is None:
        import matplotlib.pyplot as plt

        _, ax = plt.subplots(layout="constrained")
    ax.plot(target[:, a] * 1e3, target[:, b] * 1e3, "k--", lw=1, label="intended")
    ax.errorbar(
        mean[:, a] * 1e3,
        mean[:, b] * 1e3,
        xerr=std[:, a] * 1e3,
        yerr=std[:, b] * 1e3,
        color="red",
        ecolor="pink",
        lw=1.2,
        label=f"mean of {result.samples} runs (±1 std)",
    )
    axis = "xyz"
    ax.set_xlabel(f"{axis[a]} (mm)")
    ax.set_ylabel(f"{axis[b]} (mm)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title(f"{result.robot_name or 'robot'}: path of {result.body_names[k]}")
    ax.legend(fontsize="small")
    return ax


#: Most moving bodies that the figures of :func:`write_pose_error_figures` draw.
MAX_DRAWN_BODIES = 6


def _drawn_bodies(
    result: MonteCarloResult, body: str | Sequence[str] | None, max_bodies: int
) -> tuple[list[int], str]:
    """The bodies to draw, and a note when only the worst of them are."""
    if body is not None:
        names = [body] if isinstance(body, str) else list(body)
        if not names:
            raise ModelError("`body` names no body")
        return [_body_index(result, n) for n in names], ""
    moving = list(result.free_bodies)
    if not moving:
        raise ModelError("the robot has no moving body")
    if not (isinstance(max_bodies, int) and max_bodies >= 1):
        raise ModelError(f"`max_bodies` must be an integer >= 1, got {max_bodies!r}")
    if len(moving) <= max_bodies:
        return moving, ""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # a body never converged
        worst = np.nanmax(result.translation_mean[:, moving], axis=0)
    worst = np.where(np.isfinite(worst), worst, np.inf)
    keep = sorted(moving[i] for i in np.argsort(-worst, kind="stable")[:max_bodies])
    return keep, (
        f"the {max_bodies} of {len(moving)} moving bodies with the largest mean"
        " translation error"
    )


def _pose_error_figures(
    result: MonteCarloResult,
    body: str | Sequence[str] | None = None,
    *,
    max_bodies: int = MAX_DRAWN_BODIES,
) -> tuple[Any, Any]:
    """The figures of ``pose_errors`` (a column per body) and ``mean_path``
    (a panel per body)."""
    from matplotlib.figure import Figure

    bodies, note = _drawn_bodies(result, body, max_bodies)
    names = [result.body_names[k] for k in bodies]
    rows, cols = len(_component_labels(result.dimension)), len(bodies)
    width = 6.4 if cols == 1 else 4.8 * cols
    fig = Figure(
        figsize=(width, 1.9 * rows + (0.4 if note else 0.0)), layout="constrained"
    )
    axes = fig.subplots(rows, cols, sharex=True, squeeze=False)
    for j, name in enumerate(names):
        plot_pose_errors(result, name, axes=axes[:, j])
    if note:
        fig.suptitle(note)
    across = min(cols, 3)
    down = -(-cols // across)
    fig2 = Figure(figsize=(5.0 * across + 1.4, 4.6 * down), layout="constrained")
    panels = fig2.subplots(down, across, squeeze=False).ravel()
    for ax, name in zip(panels, names, strict=False):
        plot_mean_path(result, name, ax=ax)
    for ax in panels[len(names) :]:
        fig2.delaxes(ax)
    if note:
        fig2.suptitle(note)
    return fig, fig2


def write_pose_error_figures(
    out_dir: str | os.PathLike[str],
    result: MonteCarloResult,
    body: str | Sequence[str] | None = None,
    *,
    max_bodies: int = MAX_DRAWN_BODIES,
) -> list[Path]:
    """Write ``pose_errors.png/.svg`` and ``mean_path.png/.svg`` into `out_dir`.

    ``pose_errors`` has a column per body (:func:`plot_pose_errors`) and
    ``mean_path`` a panel per body (:func:`plot_mean_path`): every moving
    body, or those named by `body`. A robot with more than `max_bodies`
    moving bodies gets the `max_bodies` with the largest mean translation
    error, as the figures' titles say.

    Returns
    -------
    list of Path
    """
    from ._atomic import Publication

    with Publication(out_dir) as pub:
        stage_pose_error_figures(pub, result, body, max_bodies=max_bodies)
    return pub.files


def stage_pose_error_figures(
    pub: Any,
    result: MonteCarloResult,
    body: str | Sequence[str] | None = None,
    *,
    max_bodies: int = MAX_DRAWN_BODIES,
) -> None:
    """Draw ``pose_errors`` and ``mean_path`` (PNG, SVG) into a publication."""
    fig, fig2 = _pose_error_figures(result, body, max_bodies=max_bodies)
    for stem, f in (("pose_errors", fig), ("mean_path", fig2)):
        for ext in ("png", "svg"):
            f.savefig(pub.path(f"{stem}.{ext}"), format=ext, dpi=150)
