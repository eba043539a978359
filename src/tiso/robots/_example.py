"""The Example type (``tiso.Example``): a robot with its motion and solve settings.

A module of its own, so that the builders (``spine_2d`` and the rest), which
make Examples, stand below the package's registry, which imports them; the
package hands it on as ``tiso.robots.Example``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._typing import FloatArray
from ..model import Robot

__all__ = ["Example"]


@dataclass(frozen=True, eq=False)
class Example:
    """A robot together with its motion and the solve settings of the original.

    Attributes
    ----------
    name : str
    summary : str
        One line.
    robot : Robot
    poses : ndarray, shape (T, num_bodies, 3|6)
        Body poses in m and rad.
    options : dict
        Keyword arguments for :func:`tiso.solve_trajectory` (objective and
        bounds as the original used them).
    source : str
        The original script.
    calibration_pose : ndarray, shape (num_bodies, 3|6), or None
        Pose at which motor retractions are zero (hardware rig only).
    rest_lengths : ndarray, shape (s,), or None
        The cables' rest lengths in m as the source sets them (an imported
        MuJoCo model's ``springlength``; NaN where it sets none), or None.
    times : ndarray, shape (T,), or None
        The time of each pose in s (a timed motion), or None.
    """

    name: str
    summary: str
    robot: Robot
    poses: FloatArray
    options: dict[str, Any] = field(default_factory=dict)
    source: str = ""
    calibration_pose: FloatArray | None = None
    rest_lengths: FloatArray | None = None
    times: FloatArray | None = None

    def __repr__(self) -> str:
        T = self.num_poses
        extra = "".join(
            f", {what}"
            for what, given in (
                ("timed", self.times is not None),
                ("rest lengths", self.rest_lengths is not None),
                ("calibration pose", self.calibration_pose is not None),
            )
            if given
        )
        options = ", ".join(
            f"{k!r}: "
            + (f"<array {np.shape(v)}>" if np.ndim(v) else repr(v))  # (one line)
            for k, v in self.options.items()
        )
        return (
            f"Example({self.name!r}, {T} pose{'s' if T != 1 else ''} of {self.robot!r},"
            f" options={{{options}}}{extra})"
        )

    def with_stiffness(self, stiffness: float | None) -> Example:
        """This example with its robot's :meth:`Robot.with_stiffness`
        (`stiffness` N/m to every cable that has none); this one where
        that changes nothing."""
        robot = self.robot.with_stiffness(stiffness)
        return self if robot is self.robot else dataclasses.replace(self, robot=robot)

    @property
    def num_poses(self) -> int:
        """T."""
        return int(self.poses.shape[0])

    @property
    def calibration_lengths(self) -> FloatArray | None:
        """Cable lengths at the calibration pose in m, shape (s,), or None."""
        if self.calibration_pose is None:
            return None
        return self.robot.cable_lengths(self.calibration_pose)

    def solve(self, **overrides: Any) -> Any:
        """Solve the whole motion with the original's settings (overridable).

        Returns
        -------
        TrajectorySolution
        """
        from ..trajectory import solve_trajectory

        timed = {} if self.times is None else {"times": self.times}
        return solve_trajectory(
            self.robot, self.poses, **{**self.options, **timed, **overrides}
        )
