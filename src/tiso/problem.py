r"""The inverse statics QP of one pose, as plain arrays.

The problem (paper sec. IV) is

.. math::

    q_s^* = \arg\min_{q_s} \tfrac12 q_s^\top R q_s \quad\text{s.t.}\quad
    A_b q_s = p_b,\quad c \le q_s,\quad
    L q_s \le K(\ell - u_{min}),\quad L q_s \le F_{max},

where every inequality is a bound on one cable's force density, so the QP
has equality rows plus simple bounds. :func:`build_inverse_statics` forms
it with the pose kernel (:mod:`tiso.kernel`), the one formulation every
solve uses, and returns it without solving.

Examples
--------
>>> import tiso
>>> ex = tiso.load_example("spine2d-single")
>>> problem = tiso.build_inverse_statics(ex.robot, ex.poses[0], **ex.options)
>>> problem.A_b.shape, problem.upper_source[:2]
((6, 4), ('', ''))
"""

from __future__ import annotations

import dataclasses
import threading
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from . import kernel as K
from ._typing import FloatArray
from .engine import formulate_pose
from .exceptions import (
    InfeasibleError,
    ModelError,
    PoseError,
    ReactionsNotUniqueWarning,
)
from .model import Robot, as_floats
from .plan import UPPER_SOURCES, Plan, plan_for

__all__ = [
    "DeferredProblem",
    "StaticsProblem",
    "build_inverse_statics",
    "check_external_forces",
]

#: From this many cables on, problems are built and solved sparse by default.
SPARSE_MIN_CABLES = 200


@dataclass(frozen=True, eq=False, repr=False)
class StaticsProblem:
    """The inverse statics QP of one pose, in plain arrays (no solver involved).

    Attributes
    ----------
    A_b : ndarray or scipy.sparse.csr_array, shape (rows, s)
        Equilibrium rows: forces of every balanced body along each axis, then
        moments (about `moment_points`, or the world origin if None). Sparse
        for large problems (see `sparse` of :func:`build_inverse_statics`).
    p_b : ndarray, shape (rows,)
        In N and N m.
    weights : ndarray, shape (s,) or (s, s)
        The objective's R: its diagonal, or the full matrix.
    lower, upper : ndarray, shape (s,)
        Bounds on the force densities in N/m (upper may be inf).
    upper_source : tuple of str, length s
        Which limit sets each upper bound: "min_rest_length", "max_tension"
        or "" (none).
    lengths : ndarray, shape (s,)
        Cable lengths in m.
    stiffness : ndarray, shape (s,)
        kappa in N/m, NaN where a cable has none.
    min_force_density, min_rest_length, max_tension : ndarray, shape (s,)
        The per-cable bounds as resolved (NaN / inf where absent).
    cable_names, row_labels : tuple of str
    objective : str
    coordinates : ndarray, shape (n, d), or None
    loads : ndarray, shape (n, d), or None
        External forces on the nodes in N (gravity, loads, reactions).
    moment_points : ndarray, shape (b, d), or None
    reactions_unique : bool or None
        Whether the pinned reactions were unique (None: no pinned nodes).
    build_time : float
        Seconds spent building.
    """

    A_b: Any  # ndarray, or scipy.sparse.csr_array for a sparse problem
    p_b: FloatArray
    weights: FloatArray
    lower: FloatArray
    upper: FloatArray
    upper_source: tuple[str, ...]
    lengths: FloatArray
    stiffness: FloatArray
    min_force_density: FloatArray
    min_rest_length: FloatArray
    max_tension: FloatArray
    cable_names: tuple[str, ...]
    row_labels: tuple[str, ...]
    objective: str
    coordinates: FloatArray | None = None
    loads: FloatArray | None = None
    moment_points: FloatArray | None = None
    reactions_unique: bool | None = None
    build_time: float = 0.0

    @property
    def num_cables(self) -> int:
        """s."""
        return int(self.lengths.size)

    def __repr__(self) -> str:
        rows, s = self.A_b.shape
        return (
            f"StaticsProblem({s} cables, {rows} equilibrium rows, objective={self.objective!r},"
            f" {int(np.isfinite(self.upper).sum())} upper bounds)"
        )


def check_problem_shapes(problem: StaticsProblem) -> None:
    """ModelError naming the field of a StaticsProblem whose shape does not
    fit A_b's (m, s): p_b (m,), weights (s,) or (s, s), and per cable
    lower, upper, stiffness (s,) and upper_source (s names)."""
    shape = getattr(problem.A_b, "shape", None)
    if shape is None or len(shape) != 2:
        raise ModelError(f"the problem's A_b must be a 2-D matrix, got shape {shape}")
    m, s = shape
    wanted: list[tuple[str, Any, tuple[tuple[int, ...], ...]]] = [
        ("p_b", problem.p_b, ((m,),)),
        ("weights", problem.weights, ((s,), (s, s))),
        ("lower", problem.lower, ((s,),)),
        ("upper", problem.upper, ((s,),)),
        ("stiffness", problem.stiffness, ((s,),)),
    ]
    for name, value, shapes in wanted:
        got = np.shape(value)
        if got not in shapes:
            want = " or ".join(str(x) for x in shapes)
            raise ModelError(
                f"the problem's {name} must have shape {want} (A_b is {m} x {s}),"
                f" got {got}"
            )
    if len(problem.upper_source) != s:
        raise ModelError(
            f"the problem's upper_source must name {s} sources (one per cable),"
            f" got {len(problem.upper_source)}"
        )


def check_external_forces(
    value: Any, shapes: list[tuple[int, ...]], robot: Robot | None = None
) -> FloatArray | None:
    """Validate extra nodal forces (N): numbers, one of `shapes`, finite;
    warn where they fall on an anchored body of `robot`."""
    if value is None:
        return None
    try:
        arr = as_floats(value, "`external_forces`")
    except ModelError:
        raise
    except (TypeError, ValueError) as err:
        raise ModelError(f"`external_forces` must be numbers, got {value!r}") from err
    if arr.shape not in shapes:
        want = " or ".join(str(s) for s in shapes)
        raise ModelError(f"`external_forces` must have shape {want}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ModelError("`external_forces` must be finite")
    if robot is not None:
        robot.warn_anchored_loads(arr, "`external_forces`", stacklevel=4)
    return arr


def build_inverse_statics(
    robot: Robot,
    pose: Any,
    *,
    objective: str | ArrayLike = "energy",
    min_force_density: float | ArrayLike | None = None,
    min_rest_length: float | ArrayLike | None = None,
    max_tension: float | ArrayLike | None = None,
    external_forces: ArrayLike | None = None,
    moment_reference: str = "body",
    sparse: bool | None = None,
) -> StaticsProblem:
    """Build the inverse statics QP of one pose, without solving it.

    Parameters
    ----------
    robot : Robot
    pose : array-like or mapping
        One pose per body; see :meth:`Robot.check_poses`.
    objective : {"energy", "2-norm"} or ndarray, optional
        "energy" (default): the cables' elastic energy 1/2 q^T K^-1 L^2 q;
        "2-norm": 1/2 |q|^2; or weights, shape (s,) (a diagonal R) or (s, s)
        (a symmetric positive definite R).
    min_force_density : float or ndarray, shape (s,), optional
        c in N/m (default 0) for cables that have none of their own.
    min_rest_length : float or ndarray, shape (s,), optional
        u_min in m for cables that have none of their own; needs stiffness.
        NaN entries leave those cables without the bound.
    max_tension : float or ndarray, shape (s,), optional
        Largest tension in N for cables that have none of their own.
    external_forces : ndarray, shape (n, d), optional
        Extra forces on the nodes in N for this pose (added to the robot's).
    moment_reference : {"body", "origin"}, optional
        Take each body's moments about the mean of its nodes (default; the
        same solution, better conditioned) or about the world origin (the
        paper's A_b exactly).
    sparse : bool, optional
        A_b as a ``scipy.sparse.csr_array``, solved by the sparse solver,
        whose time and memory grow with the number of cables, not its
        square. Default: sparse from :data:`SPARSE_MIN_CABLES` cables on
        (never with a full weight matrix).

    Returns
    -------
    StaticsProblem

    Raises
    ------
    ModelError
        For a malformed pose or argument; PoseError (a ModelError) for a
        cable of zero length.
    InfeasibleError
        If the pinned nodes cannot balance the loads.
    """
    t0 = time.perf_counter()
    if sparse not in (None, True, False):
        raise ModelError(f"`sparse` must be True, False or None, got {sparse!r}")
    plan = plan_for(
        robot,
        objective=objective,
        min_force_density=min_force_density,
        min_rest_length=min_rest_length,
        max_tension=max_tension,
        moment_reference=moment_reference,
    )
    X = robot.node_coordinates(pose)
    extra = check_external_forces(
        external_forces, [(robot.num_nodes, robot.dimension)], robot
    )
    return formulated_problem(plan, X, extra, sparse=sparse, t0=t0)


def formulated_problem(
    plan: Plan,
    X: FloatArray,
    extra: FloatArray | None,
    *,
    sparse: bool | None = None,
    t0: float | None = None,
    warn: bool = True,
) -> StaticsProblem:
    """The StaticsProblem of node coordinates X (n, d), formulated by the
    kernel; raises as :func:`build_inverse_statics` does."""
    t0 = time.perf_counter() if t0 is None else t0
    status, unique, W = formulate_pose(plan, X, extra)
    check_formulation(plan, X, status, W)
    if unique == 0.0 and warn:
        warn_not_unique(plan, W)
    return problem_from_work(plan, X, W, unique, sparse=sparse, t0=t0)


def check_formulation(
    plan: Plan, X: FloatArray, status: int, W: tuple[Any, ...]
) -> None:
    """The error for a pose the kernel could not formulate (a zero length,
    pins that cannot balance the loads, numbers that overflow); nothing
    for OK and BOUNDS_CONFLICT (which the solve reports)."""
    robot = plan.robot
    if status == K.BAD_LENGTH:  # (the kernel's rule is Robot.check_cable_lengths's)
        robot.check_cable_lengths(
            np.asarray(X, dtype=float).reshape(-1, robot.dimension)
        )
        raise PoseError("a cable has zero length in this pose: its end nodes coincide")
    if status == K.BAD_REACTIONS:
        raise reactions_error(robot, X)
    if status == K.NOT_FINITE:
        raise ModelError(
            "the problem holds values that are not finite numbers: a coordinate,"
            " mass, load or stiffness is too large (or NaN)"
        )


def reactions_error(robot: Robot, X: FloatArray) -> InfeasibleError:
    """The error for pinned nodes that cannot balance the loads."""
    pins = robot.pinned_nodes
    names = ", ".join(robot.node_names[p] for p in pins)
    remedies = ["pin more nodes", "spread them out"]
    if robot.frictionless:
        remedies.append("allow friction")
    if robot.reaction_groups:
        remedies.append("drop or change equal_reactions")
    return InfeasibleError(
        f"the pinned nodes ({names}) cannot balance the loads: no reactions"
        f"{' against gravity' if robot.frictionless else ''}"
        f"{' with the equal_reactions groups' if robot.reaction_groups else ''} give zero"
        f" total force and moment; {', '.join(remedies[:-1])} or {remedies[-1]}",
        kind="reactions",
    )


def warn_not_unique(
    plan: Plan,
    W: tuple[Any, ...] | None,
    stacklevel: int = 4,
    coordinates: Callable[[], FloatArray] | None = None,
) -> None:
    """ReactionsNotUniqueWarning, with the rank of the reaction system that
    the kernel built (in W; else, once per plan, of the pose whose node
    coordinates `coordinates` gives)."""
    text = plan.notes.get("not unique")
    if text is None or W is not None:
        if W is None:
            assert coordinates is not None
            W = formulate_pose(plan, coordinates(), None)[2]
        s, n, d, b, m, ne, nb, v, nk, neq = K.sizes(plan.SI)
        kr, u, _ = K.reaction_sizes(d, v, nk, neq)
        G = np.asarray(W[5][K.GR][: kr * u]).reshape(kr, u)
        rank = int(np.linalg.matrix_rank(G))
        text = (
            f"the reactions at the {v} pinned nodes are not unique ({rank} independent"
            f" equations for {u} unknowns); the minimum-norm reactions are used."
            " Add equal_reactions or frictionless to make them unique."
        )
        plan.notes.setdefault("not unique", text)
    warnings.warn(text, ReactionsNotUniqueWarning, stacklevel=stacklevel)


def problem_from_work(
    plan: Plan,
    X: FloatArray,
    W: tuple[Any, ...],
    unique: float,
    *,
    sparse: bool | None = None,
    t0: float | None = None,
) -> StaticsProblem:
    """A StaticsProblem from the kernel's work rows of one formulated pose
    (lists, as :func:`tiso.engine.formulate_pose` leaves them)."""
    WS, WE, WM, WN = W[0], W[1], W[2], W[3]
    robot = plan.robot
    s, m, d = plan.num_cables, plan.num_rows, robot.dimension
    ne = int(plan.SI[K.SIZES][K.NE_])
    got = plan.notes.get("entries")
    if got is None:  # (A_b's pattern: each entry's row and column, once)
        rows_ = np.asarray(plan.SI[K.ENTRY_ROWS], dtype=np.int64)
        on_ = rows_ >= 0
        got = plan.notes["entries"] = (
            on_,
            rows_[on_],
            np.repeat(np.arange(s), ne)[on_],
        )
    on, rows, cols = got
    vals = np.asarray(WE[K.VALS][: s * ne], dtype=float)[on]
    use_sparse = (s >= SPARSE_MIN_CABLES) if sparse is None else sparse
    if use_sparse and plan.diagonal:
        import scipy.sparse as sp

        A: Any = sp.csr_array(sp.coo_array((vals, (rows, cols)), shape=(m, s)))
    else:
        A = np.zeros((m, s))
        A[rows, cols] = vals
    src = np.array(WS[K.SRC][:s], dtype=float).astype(np.int64)
    weights = plan.weights if plan.objective != "energy" else np.array(WS[K.WGT][:s])
    b = robot.free_bodies.size
    return StaticsProblem(
        A_b=A,
        p_b=np.array(WM[K.PB][:m], dtype=float),
        weights=np.array(weights, dtype=float),
        lower=np.array(WS[K.LO][:s], dtype=float),
        upper=np.array(WS[K.UP][:s], dtype=float),
        upper_source=tuple(UPPER_SOURCES[k] for k in src.tolist()),
        lengths=np.array(WS[K.ELL][:s], dtype=float),
        stiffness=plan.stiffness.copy(),
        min_force_density=plan.min_force_density.copy(),
        min_rest_length=plan.min_rest_length.copy(),
        max_tension=plan.max_tension.copy(),
        cable_names=robot.cable_names,
        row_labels=plan.row_labels,
        objective=plan.objective,
        coordinates=np.array(X, dtype=float),
        loads=np.array(WN[K.PN][: robot.num_nodes * d], dtype=float).reshape(-1, d),
        moment_points=np.array(WN[K.PTS][: b * d], dtype=float).reshape(b, d)
        if plan.moment_reference == "body"
        else None,
        reactions_unique=None if unique < 0 else bool(unique == 1.0),
        build_time=time.perf_counter()
        - (t0 if t0 is not None else time.perf_counter()),
    )


class DeferredProblem(StaticsProblem):
    """A StaticsProblem formulated when one of its fields is first read.

    The compiled route solves and certifies a pose without building its
    StaticsProblem (a control loop that reads only the tensions never pays
    for it); the problem is formulated again, by the same kernel on Python
    floats, when asked for. It is a StaticsProblem in every other way, and
    pickled or copied it becomes a plain one.
    """

    def __init__(self, make: Any = None, **fields: Any) -> None:
        if make is None:  # (dataclasses.replace: every field given)
            StaticsProblem.__init__(self, **fields)
        else:
            object.__setattr__(self, "_make", make)

    def _resolve(self) -> None:
        with _FORMULATING:
            make = self.__dict__.pop("_make", None)
            if make is not None:
                self.__dict__.update(_fields_of(make()))

    def __reduce__(self) -> tuple[Any, ...]:
        self._resolve()
        return (_plain, (_fields_of(self),))

    def __repr__(self) -> str:
        self._resolve()
        return StaticsProblem.__repr__(self)


class _Deferred:
    """A field of DeferredProblem: read, it formulates the problem first."""

    def __init__(self, name: str):
        self.name = name

    def __get__(self, obj: Any, owner: Any = None) -> Any:
        if obj is None:
            return self
        d = obj.__dict__
        if self.name not in d:
            obj._resolve()
        return d[self.name]

    def __set__(self, obj: Any, value: Any) -> None:
        obj.__dict__[self.name] = value


_FORMULATING = threading.Lock()
_FIELDS = tuple(f.name for f in dataclasses.fields(StaticsProblem))
for _name in _FIELDS:  # (data descriptors: they win over the class's defaults)
    setattr(DeferredProblem, _name, _Deferred(_name))


def _fields_of(problem: StaticsProblem) -> dict[str, Any]:
    return {name: problem.__dict__[name] for name in _FIELDS}


def _plain(fields: dict[str, Any]) -> StaticsProblem:
    return StaticsProblem(**fields)
