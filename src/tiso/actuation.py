"""Which cables to actuate: a small set of motors for a motion.

Most tensegrity robots actuate only some of their cables; the others are
passive, each set once to one rest length that must serve every pose
(:mod:`tiso.passive`). :func:`choose_actuated` suggests a small actuated
set for a motion by a greedy heuristic, checked by solving: every cable
starts actuated, and each in turn is made passive where the motion can
still be held, those whose rest length varies least over the motion
first. The set it returns is certified (its motion solved, every pose and
the coupling); it is *minimal* (no single cable more can be made passive),
not necessarily the smallest there is.

Examples
--------
>>> import dataclasses, tiso
>>> ex = tiso.load_example("spine2d-bending")
>>> choice = tiso.choose_actuated(ex.robot, ex.poses, **ex.options)
>>> len(choice.actuated) < ex.robot.num_cables, choice.solution.success
(True, True)
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .exceptions import InfeasibleError, ModelError, StiffnessError
from .model import Robot, cable_indices
from .solution import TrajectorySolution
from .trajectory import solve_trajectory

__all__ = ["ActuationChoice", "choose_actuated"]


@dataclass(frozen=True, eq=False)
class ActuationChoice:
    """A set of cables to actuate for a motion, and its certified solution.

    Attributes
    ----------
    actuated, passive : tuple of str
        The cables with a motor, and those held at one rest length each.
    solution : TrajectorySolution
        The motion solved with that choice (certified, every pose held).
    rest_lengths : dict of str to float
        The passive cables' rest lengths in m.
    tried : tuple of (str, bool)
        Each cable tried as passive, in order, and whether it stayed so.
    """

    actuated: tuple[str, ...]
    passive: tuple[str, ...]
    solution: TrajectorySolution
    rest_lengths: dict[str, float] = field(default_factory=dict)
    tried: tuple[tuple[str, bool], ...] = ()

    def __repr__(self) -> str:
        return (
            f"ActuationChoice({len(self.actuated)} actuated, {len(self.passive)}"
            f" passive: {list(self.passive)})"
        )


def choose_actuated(
    robot: Robot,
    poses: Any,
    *,
    candidates: Sequence[str] | None = None,
    **options: Any,
) -> ActuationChoice:
    """Suggest a small set of cables to actuate for a motion (a greedy
    heuristic, checked by solving; see the module docstring).

    Parameters
    ----------
    robot : Robot
        Every cable that may be made passive needs a stiffness.
    poses : array-like, shape (T, num_bodies, 3|6)
        The motion.
    candidates : sequence of str, optional
        The cables that may be made passive, by name or shell-style
        pattern (``["S*"]``; a pattern passes over the cables without a
        stiffness) (default: every cable with a stiffness that the robot
        does not mark passive already; those it marks stay passive).
    **options
        For :func:`tiso.solve_trajectory` (objective, bounds, tol, ...).

    Returns
    -------
    ActuationChoice

    Raises
    ------
    InfeasibleError
        If the motion cannot be held even with every candidate actuated
        (the message is that of the first pose that fails).
    ModelError
        For a candidate that matches no cable, or names one that has no
        stiffness.
    """
    if "passive" in options:
        raise ModelError(
            "choose_actuated chooses the passive cables: give `candidates`,"
            " not `passive`"
        )
    options.pop("strict", None)  # (a trial that fails is an answer, not an error)
    if isinstance(candidates, str):
        raise ModelError(
            f"`candidates` must be a list of cable names, got {candidates!r}"
        )
    names = robot.cable_names
    fixed = [n for n, p in zip(names, robot.passive, strict=True) if p]
    idx = (
        list(range(len(names)))
        if candidates is None
        else cable_indices(names, candidates, "`candidates`")
    )
    among = [names[i] for i in idx]
    kappa = robot.stiffness
    pool: list[str] = []
    for i in idx:
        n = names[i]
        if not np.isfinite(kappa[i]):
            if candidates is not None and n in candidates:  # (named, not a pattern)
                raise StiffnessError(  # (in words the command line shares)
                    "a passive cable",
                    [n],
                    robot.num_cables,
                    alternative=", or leave it out of the candidates",
                )
            continue  # (passed over: no stiffness)
        if not robot.passive[i]:  # (idx has each cable once)
            pool.append(n)
    if not among:
        raise ModelError(
            "`candidates` names no cable: give one or more (or leave it out: every cable)"
        )
    if not np.isfinite(kappa[idx]).any():
        raise StiffnessError("a passive cable", among, robot.num_cables)
    if not pool:
        raise ModelError(
            "no cable can be made passive: every "
            + ("candidate" if candidates is not None else "cable")
            + " with a stiffness is passive already"
        )
    base = solve_trajectory(robot, poses, **options, passive=fixed)
    if not base.success:
        t = base.failed[0]
        raise InfeasibleError(
            f"the motion cannot be held even with every candidate cable actuated"
            f" (pose {t}: {base.messages[t]})"
        )
    # those whose rest length varies least over the motion first (ties in
    # cable order): the natural turnbuckles
    u = base.rest_lengths
    spread = {n: float(np.ptp(u[:, names.index(n)])) for n in pool}
    order = sorted(pool, key=lambda n: (round(spread[n], 12), names.index(n)))
    passive = list(fixed)
    best = base
    tried = []
    for n in order:
        trial = solve_trajectory(robot, poses, **options, passive=[*passive, n])
        kept = trial.success
        tried.append((n, kept))
        if kept:
            passive.append(n)
            best = trial
    passive_set = set(passive)
    chosen = tuple(n for n in names if n in passive_set)
    rest = {n: float(best.rest_lengths[0, names.index(n)]) for n in chosen}
    return ActuationChoice(
        actuated=tuple(n for n in names if n not in passive_set),
        passive=chosen,
        solution=best,
        rest_lengths=rest,
        tried=tuple(tried),
    )
