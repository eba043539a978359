"""The nine examples of the original tiso, as built-in robots with their motions.

>>> import tiso
>>> [e.name for e in tiso.list_examples()][:3]
['spine2d-single', 'spine2d-bending', 'spine2d-hardware']
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from .._typing import FloatArray
from ..exceptions import ModelError
from ..model import Robot

__all__ = ["Example", "list_examples", "load_example", "EXAMPLE_NAMES"]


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
    """

    name: str
    summary: str
    robot: Robot
    poses: FloatArray
    options: dict[str, Any] = field(default_factory=dict)
    source: str = ""
    calibration_pose: FloatArray | None = None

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

        return solve_trajectory(self.robot, self.poses, **{**self.options, **overrides})


def _registry() -> dict[str, Callable[[], Example]]:
    from . import particle, quadruped, spine_2d, spine_3d

    return {
        "spine2d-single": spine_2d.single,
        "spine2d-bending": spine_2d.bending,
        "spine2d-hardware": spine_2d.hardware,
        "spine3d-single": spine_3d.single,
        "spine3d-straight": spine_3d.straight,
        "quadruped-lattice": quadruped.lattice,
        "quadruped-bending": quadruped.bending,
        "particle-box": particle.box,
        "particle-fourcable": particle.fourcable,
    }


EXAMPLE_NAMES = (
    "spine2d-single",
    "spine2d-bending",
    "spine2d-hardware",
    "spine3d-single",
    "spine3d-straight",
    "quadruped-lattice",
    "quadruped-bending",
    "particle-box",
    "particle-fourcable",
)


def load_example(name: str) -> Example:
    """Build one of the original's examples by name (see :data:`EXAMPLE_NAMES`).

    Raises
    ------
    ModelError
        For an unknown name (the message lists the valid ones).
    """
    reg = _registry()
    if isinstance(name, str) and name.lower() in reg:
        name = name.lower()
    if name not in reg:
        import difflib

        close = difflib.get_close_matches(str(name), reg, n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise ModelError(
            f"unknown example {name!r}{hint} (choose from {', '.join(reg)})"
        )
    ex = reg[name]()
    ex.poses.setflags(write=False)
    return ex


def list_examples() -> list[Example]:
    """All nine examples, in the order of the original's documentation."""
    return [load_example(n) for n in EXAMPLE_NAMES]
