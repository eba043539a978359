"""A model report: sizes, the rank of the equilibrium rows, and whether the cables can hold each body.

>>> import tiso
>>> report = tiso.check_robot(tiso.load_example("spine2d-bending"))
>>> report.rank, report.redundancy, report.holds, report.poses_checked
(12, 4, True, 20)
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ._typing import FloatArray
from .engine import use_compiled
from .exceptions import InfeasibleError, ModelError, PoseError, SolverError
from .model import Robot
from .passive import check_passive_stiffness
from .plan import bar_bodies
from .problem import build_inverse_statics
from .robots import Example
from .solve import solve_inverse_statics
from .trajectory import NOT_SOLVED_WITH_MOTION, passive_indices, solve_trajectory

__all__ = ["BodyReport", "ModelReport", "check_robot"]


#: Largest robot whose equilibrium rows tiso check analyses (dense rank, O(s^3)).
DENSE_ANALYSIS_CABLES = 4000
#: Failing poses that :meth:`ModelReport.format` lists one by one.
LISTED_FAILURES = 10
#: Pose-cables solved at a time when every pose is checked (a chunk's results
#: are dropped but for its failures, so memory stays bounded).
CHECK_CHUNK_CABLES = 500_000


@dataclass(frozen=True)
class BodyReport:
    """One balanced body.

    Attributes
    ----------
    name : str
    num_nodes, num_cables : int
        Its nodes, and the cables attached to it.
    rank, full_rank : int
        Rank of its own force and moment rows, and the most they can have
        (3 in 2D, 6 in 3D; 5 for a bar in 3D, whose loaded nodes lie on a
        line, about which no cable can turn it: :func:`tiso.plan.bar_bodies`;
        d for a point body). Below full rank the body
        is a mechanism: some loads on it cannot be balanced by any cables.
    balanced : bool
        Whether cable forces of some sign can balance its actual loads.
    """

    name: str
    num_nodes: int
    num_cables: int
    rank: int
    full_rank: int
    balanced: bool


@dataclass(frozen=True)
class ModelReport:
    """What ``tiso check`` prints; see :func:`check_robot`.

    Attributes
    ----------
    name : str
    dimension, num_bodies, num_balanced, num_nodes, num_cables, num_bars : int
    eta : dict of str to int
        Nodes per balanced body.
    pose_index, num_poses : int
        The pose whose rows are analysed, and how many the motion has.
    rows, rank, redundancy : int
        Equilibrium rows, their rank, and s - rank (independent self-stress
        states: how much pretension the design can carry).
    bodies : list of BodyReport
    holds : bool
        Whether tensions within the bounds exist at every pose checked.
    message : str
        Why not, when they do not (the first failing pose's message).
    poses_checked : int
        How many poses were solved for the answer: every pose of the motion,
        or 1 when one pose was asked for.
    failed_poses : tuple of int
        The poses (0-based) at which no tensions within the bounds exist.
    failed_messages : tuple of str
        Why, one per failed pose (its status and message).
    passive : tuple of str
        The passive cables the motion was checked with (one rest length
        each for the whole motion: the motion is one problem).
    motion_message : str
        With passive cables, why the motion cannot be held (empty if it can).
    """

    name: str
    dimension: int
    num_bodies: int
    num_balanced: int
    num_nodes: int
    num_cables: int
    num_bars: int
    eta: dict[str, int]
    pose_index: int
    num_poses: int
    rows: int
    rank: int
    redundancy: int
    bodies: list[BodyReport] = field(default_factory=list)
    holds: bool = True
    message: str = ""
    poses_checked: int = 1
    failed_poses: tuple[int, ...] = ()
    failed_messages: tuple[str, ...] = ()
    passive: tuple[str, ...] = ()
    motion_message: str = ""

    def format(self) -> str:
        """The report as text, a line per fact."""
        lines = [
            f"{self.name}: {self.dimension}D, {self.num_bodies} bodies ({self.num_balanced} balanced,"
            f" {self.num_bodies - self.num_balanced} anchored), {self.num_nodes} nodes,"
            f" {self.num_cables} cables, {self.num_bars} bar{'' if self.num_bars == 1 else 's'}",
            "  eta (nodes per balanced body): "
            + ", ".join(f"{k} {v}" for k, v in self.eta.items()),
            f"  pose {self.pose_index} of {self.num_poses}: equilibrium rows {self.rows}, rank {self.rank},"
            f" redundancy s - rank = {self.redundancy}",
            f"  {'body':<16} {'nodes':>5} {'cables':>6} {'rank':>6}  loads balanced",
        ]
        for b in self.bodies:
            flag = "yes" if b.balanced else "NO"
            mech = (
                ""
                if b.rank == b.full_rank
                else "  (mechanism: some loads cannot be resisted)"
            )
            lines.append(
                f"  {b.name:<16} {b.num_nodes:>5} {b.num_cables:>6} {b.rank:>3}/{b.full_rank:<2}  {flag}{mech}"
            )
        if self.poses_checked == 1:
            if self.holds:
                lines.append("  tensions within the bounds exist at this pose: yes")
            else:
                lines.append(
                    f"  tensions within the bounds exist at this pose: NO: {self.message}"
                )
            return "\n".join(lines)
        T = self.poses_checked
        if self.passive:
            lines.append(
                f"  passive cables (one rest length each for all {T} poses):"
                f" {len(self.passive)}: {', '.join(self.passive)}"
            )
            if self.holds:
                lines.append("  the motion can be held with them: yes")
            else:
                lines.append(
                    f"  the motion can be held with them: NO: {self.motion_message}"
                )
            return "\n".join(lines)
        if self.holds:
            lines.append(f"  tensions within the bounds exist at every pose ({T}): yes")
            return "\n".join(lines)
        F = len(self.failed_poses)
        lines.append(
            f"  tensions within the bounds exist at every pose: NO, not at {F} of {T}"
            " poses:"
        )
        for t, msg in list(zip(self.failed_poses, self.failed_messages, strict=True))[
            :LISTED_FAILURES
        ]:
            lines.append(f"    pose {t}: {msg}")
        if F > LISTED_FAILURES:
            lines.append(
                f"    and {F - LISTED_FAILURES} more (tiso solve lists every pose)"
            )
        return "\n".join(lines)


def analyse_rows(
    robot: Robot, pose: Any, **options: Any
) -> tuple[FloatArray, int, list[BodyReport]]:
    """The equilibrium rows of one pose, analysed (no solve): the dense A_b,
    its rank and each balanced body's report. Options as for
    :func:`tiso.build_inverse_statics`."""
    problem = build_inverse_statics(robot, pose, **options)
    if robot.num_cables > DENSE_ANALYSIS_CABLES:
        raise ModelError(
            f"tiso check analyses the equilibrium rows densely, up to"
            f" {DENSE_ANALYSIS_CABLES} cables; this robot has {robot.num_cables} (solve it"
            " with tiso solve, which uses the sparse solver)"
        )
    A = problem.A_b.toarray() if hasattr(problem.A_b, "toarray") else problem.A_b
    rank = int(np.linalg.matrix_rank(A)) if A.size else 0
    free = robot.free_bodies
    b = free.size
    d = robot.dimension
    per = 3 if d == 2 else 6
    scale = np.abs(A).max(initial=0.0)
    # consistency of each body's rows, from the least-squares fit of all rows
    q_ls = np.linalg.lstsq(A, problem.p_b, rcond=None)[0]
    resid = np.abs(A @ q_ls - problem.p_b)
    tol = 1e-8 * max(
        np.abs(problem.p_b).max(initial=0.0),
        scale * np.abs(q_ls).max(initial=0.0),
        1e-300,
    )
    bodies = []
    bars = set(bar_bodies(robot))
    ends = robot.body_of_node[robot.cable_nodes]
    for k, body_index in enumerate(free):
        body = robot.bodies[body_index]
        rows = [a * b + k for a in range(per)]
        sub = A[rows]
        spread = body.local_coordinates - body.local_coordinates[0]
        point = float(np.abs(spread).max(initial=0.0)) == 0.0  # (nodes that coincide)
        bar = int(body_index) in bars
        bodies.append(
            BodyReport(
                name=body.name,
                num_nodes=len(body.node_names),
                num_cables=int(np.count_nonzero(np.any(ends == body_index, axis=1))),
                rank=int(np.linalg.matrix_rank(sub, tol=1e-10 * max(scale, 1e-300)))
                if sub.size
                else 0,
                full_rank=d if point else (per - 1 if bar else per),
                balanced=bool(np.all(resid[rows] <= tol)),
            )
        )
    return A, rank, bodies


def _analysed(
    example: Example, pose_index: int, every: bool, opts: dict[str, Any]
) -> tuple[int, tuple[Any, int, Any]]:
    """The pose whose equilibrium rows are analysed, and the analysis: pose
    `pose_index`, or (checking `every` pose) the first that can be formulated
    (one whose cables have a length; the others are reported per pose)."""
    first: PoseError | None = None
    for t in range(pose_index, example.num_poses if every else pose_index + 1):
        try:
            return t, analyse_rows(example.robot, example.poses[t], **opts)
        except PoseError as err:
            first = first or err
    lead = "no pose of the motion can be used; " if every else ""
    raise PoseError(f"{lead}pose {pose_index}: {first}") from None


def check_robot(
    example: Example, *, pose_index: int | None = None, **options: Any
) -> ModelReport:
    """Report on a robot and whether it can hold the poses of its motion.

    The equilibrium rows (their rank, each body's balance) are analysed at
    one pose; whether tensions within the bounds exist is checked at every
    pose of the motion (solved as :func:`tiso.solve_trajectory` solves it),
    or at the one pose asked for.

    Parameters
    ----------
    example : Example
        A robot with its motion and solve settings (e.g. from :func:`tiso.load`).
    pose_index : int, optional
        Check only this pose. Default: analyse the first pose that can be
        used (whose cables have a length) and check every pose.
    **options
        Override the example's solve settings.

    Raises
    ------
    ModelError
        If `pose_index` is out of range.
    """
    robot = example.robot
    T = example.num_poses
    every = pose_index is None
    if every:
        pose_index = 0
    if not (
        isinstance(pose_index, int)
        and not isinstance(pose_index, bool)
        and 0 <= pose_index < T
    ):
        raise ModelError(f"pose index must be in 0..{T - 1}, got {pose_index!r}")
    opts = {**example.options, **options}
    passive = opts.pop("passive", None)
    pose_index, (A, rank, bodies) = _analysed(example, pose_index, every, opts)
    pose = example.poses[pose_index]
    free = robot.free_bodies
    b = free.size
    d = robot.dimension
    failed: list[int] = []
    messages: list[str] = []
    indices = passive_indices(robot, passive)  # (checked: names, patterns)
    check_passive_stiffness(robot, indices)  # (one pose or many)
    held = tuple(robot.cable_names[i] for i in indices)  # (patterns expanded)
    motion_message = ""
    if every and T > 1 and held:  # the motion is one problem: solved whole
        traj = solve_trajectory(robot, example.poses, **opts, passive=list(held))
        held = traj.passive
        failed = list(traj.failed)
        own = [  # (a pose invalid on its own says why first)
            t
            for t in failed
            if traj.status[t] == "invalid"
            and not traj.messages[t].startswith(NOT_SOLVED_WITH_MOTION)
        ]
        first = (own or failed)[0] if failed else -1
        motion_message = traj.messages[first] if failed else ""
        messages = [f"{traj.status[t]}: {traj.messages[t]}" for t in failed]
    elif every and T > 1:
        # in chunks, keeping only the failures: memory stays bounded; each
        # chunk takes the route that the whole motion would take
        chunk = max(1, CHECK_CHUNK_CABLES // robot.num_cables)
        if T > chunk:
            opts["compiled"] = use_compiled(opts.get("compiled"), T, robot.num_cables)
        for a in range(0, T, chunk):
            traj = solve_trajectory(
                robot, example.poses[a : a + chunk], **opts, passive=list(held)
            )
            failed += [a + t for t in traj.failed]
            messages += [f"{traj.status[t]}: {traj.messages[t]}" for t in traj.failed]
    else:
        try:
            solve_inverse_statics(robot, pose, **opts)
        except (InfeasibleError, SolverError) as err:
            failed, messages = [pose_index], [str(err)]
    return ModelReport(
        name=example.name,
        dimension=d,
        num_bodies=robot.num_bodies,
        num_balanced=b,
        num_nodes=robot.num_nodes,
        num_cables=robot.num_cables,
        num_bars=robot.num_bars,
        eta={
            robot.bodies[i].name: int(e) for i, e in zip(free, robot.eta, strict=True)
        },
        pose_index=pose_index,
        num_poses=T,
        rows=int(A.shape[0]),
        rank=rank,
        redundancy=robot.num_cables - rank,
        bodies=bodies,
        holds=not failed,
        message=messages[0] if messages else "",
        poses_checked=T if every else 1,
        failed_poses=tuple(failed),
        failed_messages=tuple(messages),
        passive=held if every and T > 1 else (),
        motion_message=motion_message,
    )
