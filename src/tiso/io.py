"""Writing results: JSON with everything, CSV for spreadsheets and motor controllers.

A run's files are published as one set (:class:`tiso._atomic.Publication`:
staged under hidden names, then published by the folder's manifest
``tiso-manifest.json`` and renamed into place), so that an interrupted run
leaves the folder's old results or the new ones, never half a file nor a
mix of two runs, and tiso never deletes or overwrites a file it did not
write.
"""

from __future__ import annotations

import csv
import io as _io
import json
import math
import os
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from ._atomic import (
    Publication,
    check_output_folder,
    read_published,
    write_atomic,
    write_atomic_with,
)
from ._typing import FloatArray
from ._version import __version__
from .exceptions import ModelError, UnitWarning
from .files import example_from_dict
from .model import Robot
from .motors import MotorCommands
from .trajectory import TrajectorySolution

# check_output_folder, write_atomic and write_atomic_with live in tiso._atomic
# (below both this module and tiso.files); they stay here for `tiso.io` users.
__all__ = [
    "check_output_folder",
    "read_results",
    "read_verification",
    "results_to_dict",
    "write_atomic",
    "write_atomic_with",
    "write_results",
]


def _nan_to_none(a: Any) -> Any:
    """Nested lists with NaN replaced by None (JSON null)."""
    arr = np.asarray(a, dtype=float)
    return (
        [None if math.isnan(v) else float(v) for v in arr]
        if arr.ndim == 1
        else [_nan_to_none(r) for r in arr]
    )


def results_to_dict(
    robot: Robot,
    traj: TrajectorySolution,
    *,
    poses: Any = None,
    retractions: Any = None,
    meta: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Everything about a solved trajectory as JSON-ready data (NaN -> null).

    Arrays are lists of T lists in the robot's cable (or node) order;
    `poses` in any form the solvers take (:meth:`Robot.check_poses`, pose
    by pose), written as pose vectors (T, num_bodies, 3|6).
    """
    out: dict[str, Any] = {
        "tiso_version": __version__,
        **(meta or {}),
        "dimension": robot.dimension,
        "num_poses": traj.num_poses,
        "cable_names": list(robot.cable_names),
        "node_names": list(robot.node_names),
        "body_names": [b.name for b in robot.bodies],
        "stiffness": [None if math.isnan(k) else float(k) for k in robot.stiffness],
        "solve_time": traj.solve_time,
        "setup_time": traj.setup_time,
        "status": list(traj.status),
        "messages": list(traj.messages),
        "force_densities": _nan_to_none(traj.force_densities),
        "tensions": _nan_to_none(traj.tensions),
        "cable_lengths": _nan_to_none(traj.cable_lengths),
        "rest_lengths": _nan_to_none(traj.rest_lengths),
        "active_bounds": [list(a) for a in traj.active_bounds],
        "equilibrium_residuals": _nan_to_none(traj.equilibrium_residuals),
        "node_coordinates": np.asarray(traj.node_coordinates).tolist(),
        "units": {
            "force_densities": "N/m",
            "tensions": "N",
            "cable_lengths": "m",
            "rest_lengths": "m",
            "node_coordinates": "m",
            "equilibrium_residuals": "N or N m",
            "stiffness": "N/m",
            "poses": "m, rad",
            "solve_time": "s",
            "setup_time": "s",
        },
    }
    if poses is not None:
        out["poses"] = _pose_vectors(robot, poses).tolist()
    if traj.times is not None:
        out["times"] = np.asarray(traj.times, dtype=float).tolist()
        out["units"]["times"] = "s"
    if traj.passive:  # (one rest length each for the whole motion)
        names = list(robot.cable_names)
        u = [float(traj.rest_lengths[0, names.index(n)]) for n in traj.passive]
        out["passive"] = {
            n: None if math.isnan(v) else v
            for n, v in zip(traj.passive, u, strict=True)
        }
        out["units"]["passive"] = "m (rest length)"
    if retractions is not None:
        out["retractions"] = _nan_to_none(retractions)
        out["units"]["retractions"] = "m"
    return out


#: motors.csv's quantities per actuated cable: column suffix -> (attribute, unit)
MOTOR_COLUMNS = {
    "motor_angle": ("angle", "rad"),
    "encoder_counts": ("counts", "counts"),
    "count_error": ("count_error", "m"),
    "motor_torque": ("torque", "N m"),
    "torque_margin": ("torque_margin", "N m"),
}


def _finite_or_none(a: Any) -> Any:
    """Nested lists with NaN and ±inf replaced by None (JSON null)."""
    arr = np.asarray(a, dtype=float)
    if arr.ndim == 0:
        return float(arr) if math.isfinite(float(arr)) else None
    if arr.ndim == 1:
        return [float(v) if math.isfinite(v) else None for v in arr]
    return [_finite_or_none(r) for r in arr]


def motors_to_dict(cmd: MotorCommands, first_pose: int = 0) -> dict[str, Any]:
    """The ``"motors"`` section of results.json: the motor commands with
    their units and, for a timed motion, the timing check (JSON-ready:
    null where a pose failed, where a cable has no encoder (counts) and
    where a motor has no torque limit (margins))."""
    counts = [
        [int(c) if ok else None for c, ok in zip(row, vrow, strict=True)]
        for row, vrow in zip(cmd.counts, cmd.valid, strict=True)
    ]
    out: dict[str, Any] = {
        "cable_names": list(cmd.cable_names),
        "actuators": {
            n: {
                "spool_radius": a.spool_radius,
                "gear_ratio": a.gear_ratio,
                "counts_per_turn": a.counts_per_turn,
                "max_torque": a.max_torque,
                "max_speed": a.max_speed,
            }
            for n, a in zip(cmd.cable_names, cmd.actuators, strict=True)
        },
        "motor_angles": _finite_or_none(cmd.angle),
        "encoder_counts": counts,
        "count_errors": _finite_or_none(cmd.count_error),
        "motor_torques": _finite_or_none(cmd.torque),
        "torque_margins": _finite_or_none(cmd.torque_margin),
        "units": {
            "spool_radius": "m",
            "max_torque": "N m (at the motor)",
            "max_speed": "rad/s (at the motor)",
            "motor_angles": "rad (at the motor; 0: rest length = calibration length)",
            "encoder_counts": "counts",
            "count_errors": "m (commanded minus wanted rest length)",
            "motor_torques": "N m (at the motor)",
            "torque_margins": "N m (max_torque - torque; null: no limit)",
        },
    }
    if cmd.times is not None:
        fast = cmd.too_fast
        out["times"] = [float(t) for t in cmd.times]
        out["timing"] = {
            "keeps_up": not fast,
            "summary": cmd.timing_line(),
            "speeds": _finite_or_none(cmd.speed),
            "too_fast": [
                {"pose": t + first_pose, "cables": list(c)} for t, c in fast.items()
            ],
            "min_duration": cmd.min_duration,
            "feasible_times": [float(t) for t in cmd.feasible_times],
        }
        out["units"].update(
            times="s",
            speeds="rad/s (segment from pose t to t + 1)",
            min_duration="s",
            feasible_times="s",
        )
    return out


def _motors_csv(cmd: MotorCommands, first: int = 0) -> str:
    """motors.csv: one row per pose, per actuated cable its motor columns
    (empty cells where a pose failed or a cable has no encoder; ``inf``
    margin where a motor has no torque limit)."""
    buf = _io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    timed = cmd.times is not None
    w.writerow(
        [
            "pose",
            "status",
            *(["time"] if timed else []),
            *(f"{n}.{k}" for n in cmd.cable_names for k in MOTOR_COLUMNS),
        ]
    )
    for t in range(cmd.num_poses):
        row: list[Any] = [t + first, cmd.status[t]]
        if cmd.times is not None:
            row.append(repr(float(cmd.times[t])))
        for i in range(cmd.num_motors):
            for attr, _ in MOTOR_COLUMNS.values():
                if attr == "counts":
                    row.append(str(int(cmd.counts[t, i])) if cmd.valid[t, i] else "")
                    continue
                v = float(getattr(cmd, attr)[t, i])
                row.append("" if math.isnan(v) else repr(v))
        w.writerow(row)
    return buf.getvalue()


def _motor_arrays(cmd: MotorCommands) -> dict[str, Any]:
    """results.npz's motor arrays."""
    arrays: dict[str, Any] = {
        "motor_cable_names": np.array(cmd.cable_names),
        "motor_angles": cmd.angle,
        "encoder_counts": cmd.counts,
        "encoder_valid": cmd.valid,
        "count_errors": cmd.count_error,
        "motor_torques": cmd.torque,
        "torque_margins": cmd.torque_margin,
    }
    if cmd.times is not None:
        arrays.update(
            times=cmd.times,
            motor_speeds=cmd.speed,
            min_duration=np.float64(cmd.min_duration),
            feasible_times=cmd.feasible_times,
        )
    return arrays


def _csv_table(
    names: list[str], values: np.ndarray, status: tuple[str, ...], first: int = 0
) -> str:
    buf = _io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["pose", "status", *names])
    for t, row in enumerate(values):
        w.writerow(
            [
                t + first,
                status[t],
                *("" if math.isnan(v) else repr(float(v)) for v in row),
            ]
        )
    return buf.getvalue()


def _combined_csv(
    names: list[str],
    tables: dict[str, np.ndarray],
    status: tuple[str, ...],
    first: int = 0,
) -> str:
    """One row per pose; per cable, one column per quantity (``HB1.tension``)."""
    buf = _io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    keys = list(tables)
    w.writerow(["pose", "status", *(f"{n}.{k}" for n in names for k in keys)])
    for t in range(len(status)):
        row: list[Any] = [t + first, status[t]]
        for i in range(len(names)):
            for k in keys:
                v = float(tables[k][t, i])
                row.append("" if math.isnan(v) else repr(v))
        w.writerow(row)
    return buf.getvalue()


def _pose_vectors(robot: Robot, poses: Any) -> FloatArray:
    """Poses, each in any form :meth:`Robot.check_poses` takes (pose
    vectors, transforms, a mapping of body name to pose), as pose vectors:
    shape (T, num_bodies, 3|6), in m and rad.

    Raises
    ------
    ModelError
        For a pose the robot cannot take (the message names the pose).
    """
    shape = (robot.num_bodies, robot.pose_size)
    try:
        arr = np.asarray(poses, dtype=float)
    except (TypeError, ValueError):
        arr = None
    if arr is not None and arr.ndim == 3 and arr.shape[1:] == shape:
        return arr
    return np.array(
        [robot.pose_vectors(p, f"poses[{t}]") for t, p in enumerate(poses)]
    ).reshape(-1, *shape)


def write_results(
    out_dir: str | os.PathLike[str],
    robot: Robot,
    traj: TrajectorySolution,
    *,
    poses: Any = None,
    retractions: Any = None,
    meta: dict[str, Any] | None = None,
    inputs: dict[str, Any] | None = None,
    first_pose: int = 0,
    motors: MotorCommands | None = None,
) -> list[Path]:
    """Write the results of a trajectory into `out_dir`, published as one set.

    * ``results.json``: everything (arrays as lists of T lists in cable order,
      null for NaN), with `meta` and, when given, the `inputs` (the robot
      file's content) that produced it;
    * ``results.csv``: one row per pose (0-based) with ``pose``, ``status``
      and, per cable, ``<cable>.tension``, ``.force_density``,
      ``.rest_length`` (when some cable has a stiffness) and ``.retraction``
      (when given); reads straight into pandas;
    * one CSV per quantity (``tensions.csv``, ``force_densities.csv``,
      ``cable_lengths.csv``, ``rest_lengths.csv``, ``retractions.csv``) with
      header ``pose,status,<cable names>``, for spreadsheets and controllers;
    * ``motors.csv`` (when `motors` is given, see :func:`tiso.motor_commands`):
      one row per pose with ``pose``, ``status``, ``time`` (a timed motion)
      and, per actuated cable, ``<cable>.motor_angle`` (rad, at the motor),
      ``.encoder_counts``, ``.count_error`` (m), ``.motor_torque`` (N m) and
      ``.torque_margin`` (N m, ``inf`` without a torque limit); results.json
      then has a ``"motors"`` section with their units and the timing check;
    * ``results.npz``: the same arrays for numpy;
    * ``tiso-manifest.json``: the files tiso wrote into the folder, with
      their SHA-256.

    Failed poses and cables without stiffness have empty cells (NaN in NPZ).
    `first_pose` is the index of the first pose written (``tiso solve --pose K``
    writes one pose, numbered K).

    The files are written under hidden names and published together
    (:class:`tiso._atomic.Publication`): :func:`read_results` reads either
    the folder's old results or all of the new ones, even if the run is
    killed while writing. tiso's own files of the old run that this one does
    not write again (results, figures and verification, all stale now) are
    removed; a file that tiso did not write is never removed, and one in the
    way of a new file is refused (a :class:`ModelError`, before anything is
    published).

    Returns
    -------
    list of Path
        The files written.
    """
    if poses is not None:  # (checked before the folder is made)
        poses = _pose_vectors(robot, poses)
    out = check_output_folder(out_dir)
    data = results_to_dict(robot, traj, poses=poses, retractions=retractions, meta=meta)
    if inputs is not None:
        data["inputs"] = inputs
    if motors is not None:
        data["motors"] = motors_to_dict(motors, first_pose)
    data["pose_indices"] = list(range(first_pose, first_pose + traj.num_poses))
    names = list(robot.cable_names)
    has_rest = not np.isnan(robot.stiffness).all()
    per_cable = {"tension": traj.tensions, "force_density": traj.force_densities}
    if has_rest:
        per_cable["rest_length"] = traj.rest_lengths
    if retractions is not None:
        per_cable["retraction"] = np.asarray(retractions, dtype=float)
    tables = {
        "tensions": traj.tensions,
        "force_densities": traj.force_densities,
        "cable_lengths": traj.cable_lengths,
    }
    if has_rest:  # no rest lengths without stiffness
        tables["rest_lengths"] = traj.rest_lengths
    if retractions is not None:
        tables["retractions"] = np.asarray(retractions, dtype=float)
    with Publication(out, replaces=OUTPUT_FILES) as pub:
        pub.write_text("results.json", json.dumps(data, indent=1) + "\n")
        pub.write_text(
            "results.csv", _combined_csv(names, per_cable, traj.status, first_pose)
        )
        for key, values in tables.items():
            pub.write_text(
                f"{key}.csv", _csv_table(names, values, traj.status, first_pose)
            )
        extra = {}
        if motors is not None:
            pub.write_text("motors.csv", _motors_csv(motors, first_pose))
            extra = _motor_arrays(motors)
        _write_npz(
            pub.path("results.npz"), robot, traj, tables, poses, first_pose, extra
        )
    return pub.files


def result_file_names(
    robot: Robot, *, retractions: bool, motors: bool = False
) -> list[str]:
    """The files :func:`write_results` writes for `robot` (`motors`: with
    motor commands, motors.csv too)."""
    names = ["results.json", "results.csv", "tensions.csv", "force_densities.csv"]
    names.append("cable_lengths.csv")
    if not np.isnan(robot.stiffness).all():
        names.append("rest_lengths.csv")
    if retractions:
        names.append("retractions.csv")
    if motors:
        names.append("motors.csv")
    return [*names, "results.npz"]


def verification_text(data: dict[str, Any]) -> str:
    """The text of ``verification.json`` (from :func:`tiso.verify.verification_data`)."""
    return json.dumps({"tiso_version": __version__, **data}, indent=1) + "\n"


def read_verification(out_dir: str | os.PathLike[str]) -> dict[str, Any] | None:
    """The ``verification.json`` of a results folder, or None if it has none.

    Raises
    ------
    ModelError
        If it is there but cannot be read.
    """
    path = Path(out_dir) / "verification.json"
    try:
        data = json.loads(read_published(out_dir, "verification.json"))
    except FileNotFoundError:
        return None
    except (OSError, ValueError, RecursionError) as err:
        raise ModelError(f"cannot read {str(path)!r}: {err}") from None
    if not isinstance(data, dict) or not isinstance(data.get("poses"), list):
        raise ModelError(f"{str(path)!r} is not a verification written by tiso verify")
    return data


#: files that write_results may write
RESULT_FILES = (
    "results.json",
    "results.csv",
    "results.npz",
    "tensions.csv",
    "force_densities.csv",
    "cable_lengths.csv",
    "rest_lengths.csv",
    "retractions.csv",
    "motors.csv",
)
#: files that ``tiso verify --plot`` may write (stale once the results change)
VERIFY_FILES = (
    "verification.json",
    "pose_errors.png",
    "pose_errors.svg",
    "mean_path.png",
    "mean_path.svg",
)
#: files that tiso.write_figures may write
FIGURE_FILES = tuple(
    f"{stem}.{ext}"
    for stem in (
        "robot",
        "tensions",
        "force_densities",
        "rest_lengths",
        "retractions",
        "bounds",
    )
    for ext in ("png", "svg")
) + ("animation.gif", "report.html")


#: every file tiso writes into an output folder (all stale once the results change)
OUTPUT_FILES = RESULT_FILES + FIGURE_FILES + VERIFY_FILES


def _write_npz(
    path: Path,
    robot: Robot,
    traj: TrajectorySolution,
    tables: dict[str, Any],
    poses: Any,
    first_pose: int = 0,
    extra: dict[str, Any] | None = None,
) -> Path:
    arrays: dict[str, Any] = {k: np.asarray(v, dtype=float) for k, v in tables.items()}
    arrays.update(
        node_coordinates=np.asarray(traj.node_coordinates),
        equilibrium_residuals=np.asarray(traj.equilibrium_residuals),
        status=np.array(traj.status),
        active_bounds=np.array(traj.active_bounds, dtype=str).reshape(
            traj.num_poses, robot.num_cables
        ),
        cable_names=np.array(robot.cable_names),
        node_names=np.array(robot.node_names),
        body_names=np.array([b.name for b in robot.bodies]),
        pose_indices=np.arange(first_pose, first_pose + traj.num_poses),
        # (the cables of one rest length for the motion; empty without)
        passive=np.array(list(traj.passive), dtype=str),
    )
    if poses is not None:
        arrays["poses"] = np.asarray(poses, dtype=float)
    arrays.update(extra or {})

    with open(path, "wb") as fh:
        np.savez(fh, **arrays)
    return path


def _nan_array(values: Any) -> np.ndarray:
    return np.array(
        [[np.nan if v is None else v for v in row] for row in values], dtype=float
    ).reshape(len(values), -1)


def _seconds(value: Any) -> float:
    """A saved time in s, NaN when missing (or null)."""
    return math.nan if value is None else float(value)


def read_results_data(out_dir: str | os.PathLike[str]) -> dict[str, Any]:
    """The content of a results folder's ``results.json``, as read.

    Raises
    ------
    ModelError
        If there is none, or it cannot be read.
    """
    path = Path(out_dir) / "results.json"
    try:
        data = json.loads(read_published(out_dir, "results.json"))
    except FileNotFoundError:
        raise ModelError(
            f"{str(path)!r} does not exist: run `tiso run` or `tiso solve` with --out first"
        ) from None
    except (OSError, ValueError, RecursionError) as err:
        raise ModelError(f"cannot read {str(path)!r}: {err}") from None
    if not isinstance(data, dict) or "inputs" not in data:
        raise ModelError(
            f"{str(path)!r} has no `inputs` (the robot): it was not written by `tiso run`/`tiso solve`"
        )
    return data


def read_results(
    out_dir: str | os.PathLike[str],
) -> tuple[Any, TrajectorySolution, Any]:
    """Read back what :func:`write_results` wrote (for redrawing figures).

    Returns
    -------
    example : Example
        The robot, motion and settings that produced the results.
    traj : TrajectorySolution
        The saved results (without the per-pose solution objects); its
        `solve_time` and `setup_time` are NaN for results of a tiso that
        did not keep them.
    retractions : ndarray, shape (T, s), or None

    Raises
    ------
    ModelError
        If the folder has no readable ``results.json`` with its inputs.
    """
    path = Path(out_dir) / "results.json"
    data = read_results_data(out_dir)
    with warnings.catch_warnings():  # (said when the model was first read)
        warnings.simplefilter("ignore", UnitWarning)
        example = example_from_dict(data["inputs"], path=str(path))
    try:
        q = _nan_array(data["force_densities"])
        lengths = _nan_array(data["cable_lengths"])
        traj = TrajectorySolution(
            cable_names=tuple(data["cable_names"]),
            force_densities=q,
            tensions=_nan_array(data["tensions"]),
            cable_lengths=lengths,
            rest_lengths=_nan_array(data["rest_lengths"]),
            node_coordinates=np.asarray(data["node_coordinates"], dtype=float),
            status=tuple(data["status"]),
            messages=tuple(data["messages"]),
            active_bounds=tuple(tuple(a) for a in data["active_bounds"]),
            equilibrium_residuals=np.array(
                [np.nan if v is None else v for v in data["equilibrium_residuals"]],
                dtype=float,
            ),
            solutions=(None,) * len(data["status"]),
            # NaN: results of a tiso that did not keep the times
            solve_time=_seconds(data.get("solve_time")),
            setup_time=_seconds(data.get("setup_time")),
        )
        retractions = _nan_array(data["retractions"]) if "retractions" in data else None
    except (KeyError, TypeError, ValueError) as err:
        raise ModelError(f"{str(path)!r} is incomplete or damaged: {err!r}") from None
    if traj.cable_names != example.robot.cable_names:
        raise ModelError(
            f"{str(path)!r}: its results and its inputs name different cables"
        )
    return example, traj, retractions
