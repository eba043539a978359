"""Exceptions raised by tiso.

Every error tiso raises on purpose derives from :class:`TensegrityError`, so a
caller (the command line among them) can tell a problem with the user's model
or pose from a bug.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Callable, Iterable, Sequence
from typing import Any


def listed(
    items: Iterable[Any],
    limit: int = 6,
    *,
    sep: str = ", ",
    fmt: Callable[[Any], str] = str,
) -> str:
    """The first `limit` of `items` formatted by `fmt` (str by default)
    and joined by `sep`, then " and N more" where there are more: ``"'a',
    'b' and 3 more"``. The one way a message lists what it cannot show in
    full; only the items shown are formatted (a pose's message may name
    few of 50,000 cables)."""
    items = list(items)
    more = f" and {len(items) - limit} more" if len(items) > limit else ""
    return sep.join(fmt(v) for v in items[:limit]) + more


def close_matches(
    name: str, choices: Iterable[str], n: int = 3, cutoff: float = 0.6
) -> list[str]:
    """The choices closest to `name`, best first (for a "did you mean" hint).

    Parameters
    ----------
    name : str
        What was given.
    choices : iterable of str
        What would have been accepted.
    n : int, optional
        The most matches to return.
    cutoff : float, optional
        How close, from 0 to 1, a choice must be to `name` to count (see
        :func:`difflib.get_close_matches`).

    Returns
    -------
    list of str
        At most `n` of `choices`; empty when none is close.
    """
    return difflib.get_close_matches(name, list(choices), n=n, cutoff=cutoff)


def suggestion(matches: Iterable[str], *, show: Callable[[str], str] = repr) -> str:
    """``"; did you mean 'a', 'b'?"`` for `matches`, or ``""`` for none.

    Parameters
    ----------
    matches : iterable of str
        The names to suggest, in order.
    show : callable, optional
        How each is written (quoted by default).

    Returns
    -------
    str
        The hint, to append to an error message.
    """
    shown = [show(m) for m in matches]
    return f"; did you mean {', '.join(shown)}?" if shown else ""


def did_you_mean(
    name: str,
    choices: Iterable[str],
    *,
    n: int = 3,
    cutoff: float = 0.6,
    show: Callable[[str], str] = repr,
) -> str:
    """``"; did you mean 'a', 'b'?"`` naming the choices close to `name`, or
    ``""`` where none is.

    Parameters
    ----------
    name, choices, n, cutoff
        As for :func:`close_matches`.
    show : callable, optional
        How each match is written (quoted by default).

    Returns
    -------
    str
        The hint, to append to an error message.

    Examples
    --------
    >>> did_you_mean("lenght", ["length", "angle"])
    "; did you mean 'length'?"
    >>> did_you_mean("mass", ["length", "angle"])
    ''
    """
    return suggestion(close_matches(name, choices, n=n, cutoff=cutoff), show=show)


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

    Notes
    -----
    Where the infeasibility was proven without saying why (a Farkas
    certificate), the explanation (a linear program, see
    :mod:`tiso.diagnosis`) runs when the message, `kind` or `cables` is
    first read, so that raising costs detection only.
    """

    def __init__(
        self,
        message: str | None = None,
        *,
        kind: str = "infeasible",
        cables: list[str] | None = None,
        problem: Any = None,
        pose_index: int | None = None,
        explain: Callable[[], tuple[str, str, list[str]]] | None = None,
    ) -> None:
        super().__init__(message)
        self._message = message
        self._kind = kind
        self._cables = list(cables or [])
        self._explain = explain
        self._problem = problem
        self.pose_index = pose_index

    @property
    def problem(self) -> Any:
        """The problem that could not be solved (built when first read,
        where it was not at hand)."""
        if callable(self._problem):
            self._problem = self._problem()
        return self._problem

    @problem.setter
    def problem(self, value: Any) -> None:
        self._problem = value

    def _explained(self) -> None:
        explain, self._explain = self._explain, None
        if explain is not None:
            self._message, self._kind, self._cables = explain()
            self.args = (self._message,)

    def __str__(self) -> str:
        self._explained()
        return str(self._message)

    @property
    def kind(self) -> str:
        """Which constraint cannot be met (see the class docstring)."""
        self._explained()
        return self._kind

    @kind.setter
    def kind(self, value: str) -> None:
        self._kind = value

    @property
    def cables(self) -> list[str]:
        """The cables whose bounds would have to be relaxed, where known."""
        self._explained()
        return self._cables

    @cables.setter
    def cables(self, value: list[str]) -> None:
        self._cables = list(value)

    def __reduce__(self) -> tuple[Any, ...]:
        self._explained()
        return (
            _infeasible,
            (self._message, self._kind, self._cables, self.problem, self.pose_index),
        )


def _infeasible(
    message: str, kind: str, cables: list[str], problem: Any, pose_index: int | None
) -> InfeasibleError:
    return InfeasibleError(
        message, kind=kind, cables=cables, problem=problem, pose_index=pose_index
    )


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


class LoadIgnoredWarning(UserWarning):
    """Forces were given on nodes of an anchored body, which holds itself:
    they change no tension and are left out."""


class StiffnessError(ModelError):
    """Cables without a stiffness where one is needed: the energy objective,
    a minimum rest length, a passive cable, forward statics, a MuJoCo model.

    Attributes
    ----------
    needs : str
        What needs a stiffness (``"a passive cable"``, ``"min_rest_length"``, ...).
    cables : list of str
        The cables without one.
    """

    def __init__(
        self,
        needs: str,
        cables: Iterable[str],
        total: int,
        *,
        how: str = "",
        alternative: str = "",
    ) -> None:
        """`total`: how many cables the robot has (all of them without one
        read "no cable has one"); `how`: how to give one (default: "give
        them a `stiffness` (N/m)"); `alternative`: another way out (", or
        use objective = "2-norm"")."""
        self.needs, self.cables, self.alternative = needs, list(cables), alternative
        n = len(self.cables)
        self.missing = (
            "no cable has one"
            if n == total
            else f"{listed(map(repr, self.cables), 5)} {'has' if n == 1 else 'have'} none"
        )
        super().__init__(self.saying(how or self.give("a `stiffness` (N/m)")))

    def give(self, way: str) -> str:
        """'give it WAY' (one cable) or 'give them WAY'."""
        return f"give {'it' if len(self.cables) == 1 else 'them'} {way}"

    def saying(self, how: str) -> str:
        """The message, with `how` to give the stiffness (the command line
        says its own option)."""
        return f"{self.needs} needs a stiffness, and {self.missing} ({how}{self.alternative})"


def require_stiffness(
    needs: str,
    names: Sequence[str],
    stiffness: Any,
    among: Iterable[Any] | None = None,
    **message: str,
) -> None:
    """StiffnessError where a cable of `among` (indices; default every
    cable) has no stiffness (NaN in `stiffness`, shape (s,), N/m); `message`: the
    error's `how` and `alternative`. The one check of every place that
    needs one."""
    indices = range(len(names)) if among is None else among
    missing = [names[int(i)] for i in indices if math.isnan(stiffness[int(i)])]
    if missing:
        raise StiffnessError(needs, missing, len(names), **message)


class UnitWarning(UserWarning):
    """A number in a robot file may not be in the unit meant: a bare angle
    of more than a turn is read in rad, and may have been meant in deg."""


class FileError(ModelError):
    """A robot file is malformed.

    Attributes
    ----------
    path : str
        The file.
    field : str
        Where in it, e.g. ``"cables[3].to"`` ("" for the whole file).
    line : int or None
        The line (TOML files, where it can be found).
    """

    def __init__(
        self, message: str, *, path: str, field: str = "", line: int | None = None
    ):
        where = f"{path}:{line}" if line else path
        text = f"{where}: {field}: {message}" if field else f"{where}: {message}"
        super().__init__(text)
        self.path, self.field, self.line, self.reason = path, field, line, message
