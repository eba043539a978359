"""Exceptions raised by tiso.

Every error tiso raises on purpose derives from :class:`TensegrityError`, so a
caller (the command line among them) can tell a problem with the user's model
or pose from a bug.
"""

from __future__ import annotations

from typing import Any


class TensegrityError(Exception):
    """Base class for every error tiso raises on purpose."""


class ModelError(TensegrityError, ValueError):
    """A robot, pose or argument is malformed.

    The message names the field or argument, what was expected and what came.
    """


class PoseError(ModelError):
    """A pose cannot be used for this robot (e.g. a cable has zero length)."""


class InfeasibleError(TensegrityError):
    """No cable force densities hold the robot still under the given bounds.

    Attributes
    ----------
    kind : str
        Which constraint cannot be met: ``"equilibrium"`` (no cable forces of
        any sign balance the loads), ``"reactions"`` (the pinned nodes cannot
        balance the loads), ``"min_force_density"``, ``"bounds"`` (the
        minimum force density together with a rest-length or tension limit),
        or ``"bounds_conflict"`` (a cable's lower bound exceeds its upper).
    cables : list of str
        Names of the cables whose bounds would have to be relaxed, where known.
    problem : StaticsProblem or None
        The problem that could not be solved, for inspection.
    pose_index : int or None
        Index of the pose within a trajectory, where there is one.
    """

    def __init__(
        self,
        message: str,
        *,
        kind: str = "infeasible",
        cables: list[str] | None = None,
        problem: Any = None,
        pose_index: int | None = None,
    ) -> None:
        super().__init__(message)
        self.kind = kind
        self.cables = list(cables or [])
        self.problem = problem
        self.pose_index = pose_index


class SolverError(TensegrityError):
    """Every solver failed to return a solution that passes verification.

    This is not a statement that the problem is infeasible: it means tiso
    could not certify an answer, and so returns none.
    """


class TrajectoryError(TensegrityError):
    """One or more poses of a trajectory could not be solved (``strict=True``).

    Attributes
    ----------
    solution : TrajectorySolution
        The full result, with a status per pose.
    failed : list of int
        Indices of the poses that failed.
    """

    def __init__(self, message: str, *, solution: Any, failed: list[int]) -> None:
        super().__init__(message)
        self.solution = solution
        self.failed = failed


class ReactionsNotUniqueWarning(UserWarning):
    """The reactions at pinned nodes are not unique; the minimum-norm is used."""
