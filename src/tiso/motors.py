"""Motor commands: the rest lengths of a solved trajectory as motor angles,
encoder counts and torques, and a check that the motors keep up.

A cable with an :class:`~tiso.Actuator` is wound onto a spool of radius r
through a gear of ratio g (motor turns per spool turn). Motor angle zero
is rest length l0, the cable's length at the calibration pose (where it
was attached just taut; a solved pose there holds tension F, so its angle
is F/kappa g / r, not zero). To reach rest length u the motor turns by

    theta = (l0 - u) g / r        (rad, at the motor; positive = retracted)

and holds tension F with torque ``tau = F r / g`` (N m, at the motor). An
encoder of N counts per motor turn is sent ``round(theta N / (2 pi))``.

>>> import tiso
>>> ex = tiso.load_example("spine2d-hardware")
>>> traj = ex.solve()
>>> cmd = tiso.motor_commands(ex.robot, traj, ex.calibration_lengths, times=ex.times)
>>> cmd.cable_names, cmd.counts.shape, cmd.counts.dtype.name
(('HB', 'HT', 'SB', 'ST'), (50, 4), 'int64')
>>> bool(cmd.keeps_up)
True
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ._typing import BoolArray, FloatArray, IntArray
from .exceptions import ModelError
from .model import Actuator, Robot
from .solution import TrajectorySolution

__all__ = ["MotorCommands", "motor_commands"]


@dataclass(frozen=True, eq=False, repr=False)
class MotorCommands:
    """The motor commands of a solved trajectory, for its actuated cables.

    T is the number of poses and a the number of cables with an actuator
    (passive cables and cables without an actuator are left out), in the
    robot's cable order.

    Attributes
    ----------
    cable_names : tuple of str, length a
        The actuated cables.
    cable_indices : ndarray of int, shape (a,)
        Their indices among the robot's cables.
    actuators : tuple of Actuator, length a
    status : tuple of str, length T
        The solve status of each pose ("optimal" where solved).
    angle : ndarray, shape (T, a)
        Motor angle theta = (l0 - u) g / r in rad, at the motor (before the
        gear), zero at rest length l0, positive = cable wound in. NaN
        where the pose failed (or the cable has no stiffness, hence no rest
        length).
    counts : ndarray of int64, shape (T, a)
        Encoder counts ``round(theta N / (2 pi))`` (N = counts_per_turn;
        halves round to even). Integers for a controller: entries without a
        command (a failed pose, or a cable whose actuator has no
        counts_per_turn) are 0, which is *not* a command there; check
        `valid`.
    valid : ndarray of bool, shape (T, a)
        Where `counts` is a command: the pose was solved, the angle is
        finite and the actuator has an encoder.
    count_error : ndarray, shape (T, a)
        The rest-length error in m that rounding to whole counts causes:
        u_commanded - u = -(counts 2 pi / N - theta) r / g. Positive: the
        commanded cable is longer (slacker) than the solution's. At most half
        a count, pi r / (g N), in size; NaN where `valid` is False.
    torque : ndarray, shape (T, a)
        Motor torque tau = F r / g in N m that holds the tension F; NaN where
        the pose failed.
    torque_margin : ndarray, shape (T, a)
        max_torque - tau in N m (negative: over the limit); +inf for an
        actuator without a torque limit, NaN where the pose failed.
    times : ndarray, shape (T,), or None
        The time of each pose in s (strictly increasing), or None.

    Notes
    -----
    With `times`, the speed check (:attr:`speed`, :attr:`too_fast`,
    :attr:`min_duration`, :attr:`feasible_times`) compares the motor speed
    over each segment between poses t and t + 1 (the angle change over the
    time between them: the motors move at a constant speed from pose to pose)
    with each actuator's `max_speed`. Segments that touch a failed pose, and
    actuators without `max_speed`, are not checked. Without `times` those
    attributes raise :class:`ModelError`.
    """

    cable_names: tuple[str, ...]
    cable_indices: IntArray
    actuators: tuple[Actuator, ...]
    status: tuple[str, ...]
    angle: FloatArray
    counts: IntArray
    valid: BoolArray
    count_error: FloatArray
    torque: FloatArray
    torque_margin: FloatArray
    times: FloatArray | None = None
    _speed: FloatArray | None = field(default=None, repr=False)

    # ---------------------------------------------------------------- sizes
    @property
    def num_poses(self) -> int:
        """T."""
        return len(self.status)

    @property
    def num_motors(self) -> int:
        """a, the number of actuated cables."""
        return len(self.cable_names)

    @property
    def max_speed(self) -> FloatArray:
        """Each motor's speed limit in rad/s, shape (a,); inf where none."""
        return np.array(
            [math.inf if a.max_speed is None else a.max_speed for a in self.actuators],
            dtype=float,
        )

    @property
    def max_torque(self) -> FloatArray:
        """Each motor's torque limit in N m, shape (a,); inf where none."""
        return np.array(
            [
                math.inf if a.max_torque is None else a.max_torque
                for a in self.actuators
            ],
            dtype=float,
        )

    # ---------------------------------------------------------------- timing
    def _timed(self, what: str) -> tuple[FloatArray, FloatArray]:
        if self.times is None or self._speed is None:
            raise ModelError(
                f"{what} needs `times` (the time of each pose in s): pass"
                " motor_commands(..., times=...) or solve a timed trajectory"
            )
        return self.times, self._speed

    @property
    def speed(self) -> FloatArray:
        """Motor speed |theta(t+1) - theta(t)| / (t_{t+1} - t_t) in rad/s over
        each segment, shape (T - 1, a); NaN where a pose of the segment
        failed. (The direction is that of ``np.diff(angle, axis=0)``.)"""
        return self._timed("`speed`")[1]

    @property
    def speed_fraction(self) -> FloatArray:
        """`speed` / `max_speed`, shape (T - 1, a): above 1 is too fast; NaN
        where unchecked (a failed pose, or no speed limit)."""
        _, speed = self._timed("`speed_fraction`")
        limit = self.max_speed
        with np.errstate(invalid="ignore"):
            out: FloatArray = np.where(np.isfinite(limit), speed / limit, np.nan)
        return out

    @property
    def segment_durations(self) -> FloatArray:
        """The time between poses t and t + 1 in s, shape (T - 1,)."""
        times, _ = self._timed("`segment_durations`")
        out: FloatArray = np.diff(times)
        return out

    @property
    def needed_durations(self) -> FloatArray:
        """The shortest time each segment can take, in s, shape (T - 1,): its
        slowest motor's angle change over its speed limit (0 where nothing
        is checked)."""
        _, speed = self._timed("`needed_durations`")
        need = np.abs(np.diff(self.angle, axis=0)) / self.max_speed  # inf limit: 0
        need = np.where(np.isnan(need), 0.0, need)
        out: FloatArray = need.max(axis=1, initial=0.0)
        return out

    @property
    def too_fast(self) -> dict[int, tuple[str, ...]]:
        """The segments where some motor is faster than its `max_speed`:
        pose index t (the segment from pose t to t + 1) -> the cables whose
        motors are too fast there, in order. Empty if every motor keeps up;
        ``list(too_fast)`` is the pose indices."""
        frac = self.speed_fraction
        out: dict[int, tuple[str, ...]] = {}
        for t in np.flatnonzero(np.any(frac > 1.0, axis=1)):
            out[int(t)] = tuple(
                self.cable_names[i] for i in np.flatnonzero(frac[t] > 1.0)
            )
        return out

    @property
    def keeps_up(self) -> bool:
        """Whether every motor keeps up with the timing (needs `times`)."""
        return not self.too_fast

    @property
    def min_duration(self) -> float:
        """The shortest duration of the whole motion, in s, at which every
        motor keeps up when the whole timing is stretched (or shrunk)
        uniformly: the asked duration times the largest ratio of a
        segment's needed to its given duration (0 where nothing moves or no
        motor has a speed limit)."""
        times, _ = self._timed("`min_duration`")
        if times.size < 2:
            return 0.0
        ratio = float(np.max(self.needed_durations / self.segment_durations))
        return ratio * float(times[-1] - times[0])

    @property
    def feasible_times(self) -> FloatArray:
        """The slowest-needed timing, shape (T,), in s: each segment
        stretched only as much as its slowest motor needs (to exactly its
        speed limit), the others kept, ``times[0]`` kept. Equal to `times`
        where nothing is too fast."""
        times, _ = self._timed("`feasible_times`")
        extra = np.maximum(self.needed_durations - self.segment_durations, 0.0)
        out: FloatArray = times.copy()
        out[1:] += np.cumsum(extra)
        return out

    # ---------------------------------------------------------------- words
    def timing_line(self) -> str:
        """One line about the timing check, e.g. ``"every motor keeps up
        (fastest 63 % of its speed limit)"`` or ``"3 segments too fast for HB
        (poses 12–14); the motion needs at least 95.2 s (asked 80 s)"``."""
        times, _ = self._timed("timing_line()")
        frac = self.speed_fraction
        if not np.isfinite(frac).any():
            if not np.isfinite(self.max_speed).any():
                return "no motor has a speed limit (max_speed): nothing to check"
            return "no segment between two solved poses to check"
        fastest = float(np.nanmax(frac))
        fast = self.too_fast
        if not fast:
            percent = (
                f"{fastest * 100:.0f}" if fastest >= 0.1 else f"{fastest * 100:.2g}"
            )
            return f"every motor keeps up (fastest {percent} % of its speed limit)"
        cables = [n for n in self.cable_names if any(n in c for c in fast.values())]
        n = len(fast)
        asked = float(times[-1] - times[0])
        return (
            f"{n} segment{'s' if n != 1 else ''} too fast for {', '.join(cables)}"
            f" (pose{'s' if n != 1 else ''} {_ranges(list(fast))}); the motion needs"
            f" at least {self.min_duration:.4g} s (asked {asked:.4g} s)"
        )

    def __repr__(self) -> str:
        parts = [f"{self.num_motors} motors", f"{self.num_poses} poses"]
        ok = np.isfinite(self.angle)
        if ok.any():
            parts.append(
                f"angles {np.min(self.angle[ok]):.4g} to {np.max(self.angle[ok]):.4g} rad"
            )
        margin = self.torque_margin[np.isfinite(self.torque_margin)]
        if margin.size:
            parts.append(f"smallest torque margin {np.min(margin):.3g} N m")
        if self.times is not None:
            parts.append(self.timing_line())
        return f"MotorCommands({', '.join(parts)})"


def _ranges(indices: Sequence[int]) -> str:
    """``[3, 12, 13, 14]`` (increasing) as ``"3, 12–14"``."""
    runs: list[list[int]] = []
    for i in indices:
        if runs and i == runs[-1][1] + 1:
            runs[-1][1] = i
        else:
            runs.append([i, i])
    return ", ".join(f"{a}" if a == b else f"{a}–{b}" for a, b in runs)


def check_times(times: Any, num_poses: int) -> FloatArray:
    """`times` as floats, shape (T,), finite and strictly increasing.

    Raises
    ------
    ModelError
        Naming `times`, for a wrong shape, a value that is not finite, or
        two times that do not increase.
    """
    try:
        arr = np.asarray(times, dtype=float)
    except (TypeError, ValueError) as err:
        raise ModelError(f"`times` must be numbers (s), got {times!r}") from err
    if np.asarray(times).dtype.kind in "bcUS":
        raise ModelError(f"`times` must be real numbers (s), got {times!r}")
    if arr.shape != (num_poses,):
        raise ModelError(
            f"`times` must have one time per pose, shape ({num_poses},), got shape"
            f" {arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        raise ModelError(f"`times` must be finite, got {arr.tolist()[:10]}")
    steps = np.flatnonzero(np.diff(arr) <= 0)
    if steps.size:
        i = int(steps[0]) + 1
        raise ModelError(
            f"`times` must increase strictly: times[{i}] = {arr[i]:g} s after"
            f" times[{i - 1}] = {arr[i - 1]:g} s"
        )
    out: FloatArray = arr.copy()
    out.setflags(write=False)
    return out


def motor_commands(
    robot: Robot,
    solution: TrajectorySolution,
    calibration_lengths: ArrayLike,
    *,
    times: ArrayLike | None = None,
) -> MotorCommands:
    """Motor angles, encoder counts and torques of a solved trajectory.

    Parameters
    ----------
    robot : Robot
        The robot that was solved; its cables with an actuator are covered
        (passive cables never have one).
    solution : TrajectorySolution
        The solved trajectory, T poses.
    calibration_lengths : array-like, shape (s,)
        Cable lengths l0 in m at the calibration pose: the rest lengths at
        motor angle zero (the cables attached just taut there;
        :attr:`Example.calibration_lengths`).
    times : array-like, shape (T,), optional
        The time of each pose in s, strictly increasing; default
        ``solution.times``. Needed for the speed check.

    Returns
    -------
    MotorCommands

    Raises
    ------
    ModelError
        If no cable has an actuator, the solution is of other cables,
        `calibration_lengths` is not (s,) finite numbers, or `times` is not
        (T,) finite, strictly increasing numbers.
    """
    if not isinstance(robot, Robot):
        raise ModelError(f"`robot` must be a tiso.Robot, got {type(robot).__name__}")
    if not isinstance(solution, TrajectorySolution):
        raise ModelError(
            f"`solution` must be a tiso.TrajectorySolution, got {type(solution).__name__}"
        )
    if tuple(solution.cable_names) != robot.cable_names:
        raise ModelError(
            "`solution` is of other cables than `robot`: "
            f"{list(solution.cable_names)} vs {list(robot.cable_names)}"
        )
    held = set(getattr(solution, "passive", ()))  # (passive for this solve)
    idx = np.array(
        [
            i
            for i, c in enumerate(robot.cables)
            if c.actuator is not None and c.name not in held
        ],
        dtype=np.int64,
    )
    if idx.size == 0:
        raise ModelError(
            "no cable of `robot` has an actuator: give cables"
            " actuator=tiso.Actuator(spool_radius, ...) (in a robot file,"
            ' `actuator = { spool_radius = "10 mm", ... }`)'
        )
    acts = tuple(robot.cables[i].actuator for i in idx)
    actuators: tuple[Actuator, ...] = tuple(a for a in acts if a is not None)
    T = solution.num_poses
    if times is None:
        times = solution.times
    checked = None if times is None else check_times(times, T)

    r = np.array([a.spool_radius for a in actuators])
    g = np.array([a.gear_ratio for a in actuators])
    cpt = np.array(
        [0 if a.counts_per_turn is None else a.counts_per_turn for a in actuators],
        dtype=np.int64,
    )
    solved = np.array([s == "optimal" for s in solution.status], dtype=bool)

    retraction = solution.retractions(calibration_lengths)[:, idx]  # (T, a), m
    angle = np.where(solved[:, None], retraction * g / r, np.nan)
    valid = np.isfinite(angle) & (cpt > 0)[None, :]
    turns = np.where(valid, angle, 0.0) * cpt / (2 * np.pi)
    counts = np.where(valid, np.rint(turns), 0.0).astype(np.int64)
    with np.errstate(divide="ignore", invalid="ignore"):
        commanded = counts * 2 * np.pi / cpt  # rad, at the motor
        count_error = np.where(valid, -(commanded - angle) * r / g, np.nan)
    tension = solution.tensions[:, idx]
    torque = np.where(solved[:, None], tension * r / g, np.nan)
    limit = np.array(
        [math.inf if a.max_torque is None else a.max_torque for a in actuators]
    )
    with np.errstate(invalid="ignore"):
        margin = np.where(np.isfinite(torque), limit - torque, np.nan)

    speed = None
    if checked is not None:
        with np.errstate(invalid="ignore"):
            speed = np.abs(np.diff(angle, axis=0)) / np.diff(checked)[:, None]
    for arr in (angle, counts, valid, count_error, torque, margin, speed):
        if arr is not None:
            arr.setflags(write=False)
    return MotorCommands(
        cable_names=tuple(robot.cable_names[i] for i in idx),
        cable_indices=idx,
        actuators=actuators,
        status=tuple(solution.status),
        angle=angle,
        counts=counts,
        valid=valid,
        count_error=count_error,
        torque=torque,
        torque_margin=margin,
        times=checked,
        _speed=speed,
    )
