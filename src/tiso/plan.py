"""A robot and one set of solve options, as the pose kernel reads them.

:func:`plan_for` checks the options once (the per-cable limits, the
objective, the moment reference) and packs the robot's structure with
them into the rows that :mod:`tiso.kernel` takes (:attr:`Plan.SI`,
:attr:`Plan.SF`). A plan depends only on its inputs, which are immutable,
so plans are cached by value: a control loop or a trajectory pays for the
checks once.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from . import kernel as K
from ._typing import FloatArray, IntArray
from .exceptions import ModelError, require_stiffness
from .model import Robot, as_floats

__all__ = [
    "MOMENT_REFERENCES",
    "OBJECTIVES",
    "KernelRows",
    "Plan",
    "ProblemRows",
    "plan_for",
    "work_space",
]

OBJECTIVES = ("energy", "2-norm")
MOMENT_REFERENCES = ("body", "origin")
#: Labels of an upper bound's source, by the kernel's SRC code.
UPPER_SOURCES = ("", "min_rest_length", "max_tension")
#: Labels of an active bound, by the kernel's code (-1: the lower bound).
ACTIVE_LABELS = ("", "min_rest_length", "max_tension", "min_force_density")


class KernelRows:
    """What the kernel's rows SI and SF give, the same for a robot's
    :class:`Plan` and a given problem's :class:`ProblemRows`: sizes, the
    padded arrays of the compiled route and an output row's layout (each
    made once)."""

    SI: list[list[int]]
    SF: list[list[float]]
    weights: FloatArray

    @functools.cached_property
    def num_cables(self) -> int:
        """s."""
        return int(self.SI[K.SIZES][K.S_])

    @functools.cached_property
    def num_rows(self) -> int:
        """m, the equilibrium rows."""
        return int(self.SI[K.SIZES][K.M_])

    @functools.cached_property
    def diagonal(self) -> bool:
        """Whether the objective's weight is diagonal (the kernel's QP)."""
        return self.weights.ndim == 1

    @functools.cached_property
    def row_fields(self) -> tuple[slice, ...]:
        """Where an output row holds what (:func:`row_fields`)."""
        return row_fields(self.num_cables, self.num_rows)

    @functools.cached_property
    def scalars_at(self) -> int:
        """Where the scalars (status, residuals, ...) start in an output row."""
        return int(self.row_fields[-1].start)

    @functools.cached_property
    def output_width(self) -> int:
        """Entries of a pose's output row."""
        return K.output_width(self.num_cables, self.num_rows)

    @functools.cached_property
    def arrays(self) -> tuple[IntArray, FloatArray]:
        """SI and SF as padded 2D arrays (the compiled route's)."""
        return _padded(self.SI, np.int64), _padded(self.SF, np.float64)


@dataclass(frozen=True, eq=False)
class Plan(KernelRows):
    """A robot with resolved options, in the kernel's layout.

    Attributes
    ----------
    robot : Robot
    moment_reference : {"body", "origin"}
    objective : str
        "energy", "2-norm" or "weights".
    weights : ndarray, shape (s,) or (s, s)
        Given weights (ones for the named objectives).
    stiffness, min_force_density, min_rest_length, max_tension : ndarray, shape (s,)
        Per cable, as resolved (NaN / inf where absent).
    SI, SF : list of list
        The kernel's integer and float rows (see :mod:`tiso.kernel`).
    scratch : list
        Work space of the compiled route, reused from call to call (a
        buffer is taken out while in use, so threads never share one).
    notes : dict
        What is made once per plan: a warning's text, the sparse solver's
        ordering of the rows.
    labels : dict
        Active-bound labels by code pattern (few recur).
    """

    robot: Robot
    moment_reference: str
    objective: str
    weights: FloatArray
    stiffness: FloatArray
    min_force_density: FloatArray
    min_rest_length: FloatArray
    max_tension: FloatArray
    SI: list[list[int]]
    SF: list[list[float]]
    scratch: list[Any] = field(default_factory=list, repr=False)
    notes: dict[Any, Any] = field(default_factory=dict, repr=False)
    labels: dict[bytes, tuple[str, ...]] = field(default_factory=dict, repr=False)

    def __getstate__(self) -> dict[str, Any]:
        """The fields (for a worker process): neither the work space nor
        what is derived, which the worker makes as the parent did (so that
        its arrays have the same flags, and the compiled kernel the same
        signature)."""
        state = {f.name: getattr(self, f.name) for f in fields(self)}
        state.update(scratch=[], notes={}, labels={})
        return state

    @functools.cached_property
    def axial_rows(self) -> tuple[tuple[tuple[int, ...], tuple[int, ...]], ...]:
        """The rows (forces, moments) of each balanced body that is a bar
        (:func:`bar_bodies`): no cable force has a moment about its line,
        so one combination of these rows is zero in every pose (see
        :meth:`tiso.solve.Pose.scaled`, which leaves out one dependent row)."""
        robot = self.robot
        b = int(robot.free_bodies.size)
        row_of = {int(k): row for row, k in enumerate(robot.free_bodies.tolist())}
        return tuple(
            (
                tuple(a * b + row_of[k] for a in range(3)),
                tuple(3 * b + c * b + row_of[k] for c in range(3)),
            )
            for k in bar_bodies(robot)
        )

    @functools.cached_property
    def pose_shape(self) -> tuple[int, int]:
        """(bodies, pose size): the shape of one pose of pose vectors."""
        return (self.robot.num_bodies, self.robot.pose_size)

    @functools.cached_property
    def row_labels(self) -> tuple[str, ...]:
        """What each equilibrium row balances, in row order."""
        robot = self.robot
        names = [robot.bodies[k].name for k in robot.free_bodies]
        axes = ["x", "y"] if robot.dimension == 2 else ["x", "y", "z"]
        moments = ["M"] if robot.dimension == 2 else ["Mx", "My", "Mz"]
        return tuple(
            [f"force F{a} on body {n!r}" for a in axes for n in names]
            + [f"moment {m} on body {n!r}" for m in moments for n in names]
        )


def _padded(rows: list[list[Any]], dtype: Any) -> Any:
    width = max(1, max(len(r) for r in rows))
    out = np.zeros((len(rows), width), dtype=dtype)
    for k, r in enumerate(rows):
        out[k, : len(r)] = r
    out.setflags(write=False)
    return out


def work_space(
    plan: Plan | ProblemRows, lanes: int | None, dense: bool = True
) -> tuple[Any, ...]:
    """The kernel's work rows: lists of floats (lanes None) or arrays of
    shape (rows, size, lanes); the dense QP's normal matrix only where
    `dense`."""
    lengths = K.work_sizes(plan.SI, dense)
    counts = (K.WS_ROWS, K.WE_ROWS, K.WM_ROWS, K.WN_ROWS, K.WMM_ROWS, K.WR_ROWS)
    if lanes is None:
        W: list[Any] = [
            [[0.0] * size for _ in range(rows)]
            for rows, size in zip(counts, lengths, strict=False)
        ]
        W.append([[False] * lengths[-1] for _ in range(K.WB_ROWS)])
        return tuple(W)
    W = [
        np.zeros((rows, size, lanes))
        for rows, size in zip(counts, lengths, strict=False)
    ]
    W.append(np.zeros((K.WB_ROWS, lengths[-1], lanes), dtype=bool))
    return tuple(W)


# ------------------------------------------------------------------- options
def per_cable(
    value: Any,
    s: int,
    name: str,
    *,
    default: float,
    allow_inf: bool = False,
    allow_nan: bool = False,
) -> FloatArray:
    """Broadcast a scalar or (s,) array; None gives `default`."""
    if value is None:
        return np.full(s, default)
    try:
        arr = as_floats(value, f"`{name}`")
    except ModelError:
        if np.iscomplexobj(value):
            raise
        raise ModelError(
            f"`{name}` must be a number or shape ({s},), got {value!r}"
        ) from None
    except (TypeError, ValueError) as err:
        raise ModelError(
            f"`{name}` must be a number or shape ({s},), got {value!r}"
        ) from err
    if arr.ndim == 0:
        if np.isnan(arr) and allow_nan:
            raise ModelError(
                f"`{name}` must be a number or None (no bound), got nan (NaN is"
                f" allowed only inside an array of shape ({s},), where it leaves"
                " that cable without the bound)"
            )
        arr = np.full(s, float(arr))
    if arr.shape != (s,):
        raise ModelError(
            f"`{name}` must be a scalar or have shape ({s},), got shape {arr.shape}"
        )
    if (not allow_nan and np.any(np.isnan(arr))) or (
        not allow_inf and np.any(np.isinf(arr))
    ):
        what = " or ".join(
            w for w, ok in (("NaN", allow_nan), ("inf", allow_inf)) if not ok
        )
        raise ModelError(f"`{name}` must not contain {what}, got {arr.tolist()}")
    return arr


def objective_weights(
    objective: Any, kappa: FloatArray, names: Sequence[str], name: str = "objective"
) -> tuple[str, FloatArray]:
    """(objective name, given weights): "energy" (needs every stiffness),
    "2-norm", or weights of shape (s,) or (s, s) (symmetric positive
    definite; a diagonal matrix becomes its diagonal)."""
    s = kappa.size
    label = "`objective` matrix R" if name == "objective" else f"`{name}`"
    if isinstance(objective, str):
        if objective == "energy":
            require_stiffness(
                "objective 'energy'",
                names,
                kappa,
                alternative=(
                    ', or use objective = "2-norm" (an argument, or in a robot'
                    " file's [solve])"
                ),
            )
            return "energy", np.ones(s)
        if objective == "2-norm":
            return "2-norm", np.ones(s)
        raise ModelError(
            f"`objective` must be one of {OBJECTIVES} or an array of weights, got {objective!r}"
        )
    try:
        W = np.asarray(objective, dtype=float)
    except (TypeError, ValueError) as err:
        raise ModelError(
            f"`{name}` weights must be numbers, got {objective!r}"
        ) from err
    if W.shape == (s,):
        if not np.all(np.isfinite(W)) or np.any(W <= 0):
            raise ModelError(
                f"`{name}` weights must be finite and > 0, got {W.tolist()}"
            )
        return "weights", W.copy()
    if W.shape == (s, s):
        if not np.all(np.isfinite(W)):
            raise ModelError(f"{label} must be finite")
        if not np.allclose(W, W.T, rtol=1e-10, atol=1e-14 * np.abs(W).max()):
            raise ModelError(f"{label} must be symmetric")
        try:
            np.linalg.cholesky(W)
        except np.linalg.LinAlgError:
            raise ModelError(
                f"{label} must be positive definite (the optimum is then unique)"
            ) from None
        if np.count_nonzero(W - np.diag(np.diag(W))) == 0:
            return "weights", np.diag(W).copy()
        return "weights", W.copy()
    raise ModelError(
        f"`{name}` weights must have shape ({s},) or ({s}, {s}), got shape {W.shape}"
    )


@functools.lru_cache(maxsize=32)
def _own_limits(robot: Robot) -> FloatArray:
    """Each cable's own c, u_min and tension limit, shape (s, 3), NaN where unset."""
    own = np.array(
        [
            [
                np.nan if v is None else v
                for v in (cb.min_force_density, cb.min_rest_length, cb.max_tension)
            ]
            for cb in robot.cables
        ],
        dtype=float,
    ).reshape(robot.num_cables, 3)
    own.setflags(write=False)
    return own


def cable_limits(
    robot: Robot, min_force_density: Any, min_rest_length: Any, max_tension: Any
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Per-cable c (N/m), u_min (m, NaN: none) and tension limit (N, inf:
    none), checked. A cable's own value wins over the argument, which wins
    over the default."""
    s = robot.num_cables
    names = robot.cable_names
    c = per_cable(min_force_density, s, "min_force_density", default=0.0)
    # NaN in a min_rest_length array leaves that cable without the bound
    u = per_cable(min_rest_length, s, "min_rest_length", default=np.nan, allow_nan=True)
    f = per_cable(max_tension, s, "max_tension", default=np.inf, allow_inf=True)
    own = _own_limits(robot)
    c = np.where(np.isnan(own[:, 0]), c, own[:, 0])
    u = np.where(np.isnan(own[:, 1]), u, own[:, 1])
    f = np.where(np.isnan(own[:, 2]), f, own[:, 2])
    motor = np.array(  # a motor's torque limit, tau gear / r, binds as well
        [
            math.inf if cb.actuator is None else cb.actuator.tension_limit
            for cb in robot.cables
        ]
    ).reshape(s)
    f = np.minimum(f, motor)
    check_limits(c, u, f, np.asarray(robot.stiffness, dtype=float), names)
    return c, u, f


def check_limits(
    c: FloatArray, u: FloatArray, f: FloatArray, kappa: FloatArray, names: Sequence[str]
) -> None:
    """ModelError for limits that no pose can use: c < 0, u_min < 0, u_min
    without a stiffness, a tension limit <= 0."""

    def refuse(what: str, values: FloatArray, bad: Any) -> None:
        """The error for the cables `bad` marks: the first one's value and name."""
        at = np.flatnonzero(bad)
        if at.size == len(names) > 1 and np.all(values == values[0]):
            raise ModelError(f"{what}, got {values[0]} (for every cable)")
        if at.size:
            i = int(at[0])
            k = at.size - 1
            more = f" (and {k} more cable{'s' if k != 1 else ''})" if k else ""
            raise ModelError(f"{what}, got {values[i]} for cable {names[i]!r}{more}")

    refuse("min_force_density must be >= 0 (cables only pull)", c, c < 0)
    has_u = ~np.isnan(u)
    refuse("min_rest_length must be >= 0", u, has_u & (u < 0))
    require_stiffness("min_rest_length", names, kappa, among=np.flatnonzero(has_u))
    refuse("max_tension must be > 0", f, f <= 0)


# --------------------------------------------------------------------- plans
_PRIMITIVE = frozenset((type(None), str, bool, int, float))


def _key(value: Any) -> Any:
    """A hashable stand-in for an option value (None, number, str or array)."""
    if type(value) in _PRIMITIVE:
        return (type(value).__name__, value)
    arr = np.asarray(value)
    return ("array", arr.dtype.str, arr.shape, arr.tobytes())


def plan_for(
    robot: Robot,
    *,
    objective: Any = "energy",
    min_force_density: Any = None,
    min_rest_length: Any = None,
    max_tension: Any = None,
    moment_reference: str = "body",
) -> Plan:
    """The plan of a robot and options (cached by their values).

    Raises
    ------
    ModelError
        For malformed options.
    """
    last = _LAST
    if (
        last[0] is robot
        and last[1] is objective
        and last[2] is min_force_density
        and last[3] is min_rest_length
        and last[4] is max_tension
        and last[5] is moment_reference
    ):  # the same objects as the call before (a control loop)
        plan: Plan = last[6]
        return plan
    if moment_reference not in MOMENT_REFERENCES:
        raise ModelError(
            f"`moment_reference` must be one of {MOMENT_REFERENCES}, got {moment_reference!r}"
        )
    try:
        key = (
            _key(objective),
            _key(min_force_density),
            _key(min_rest_length),
            _key(max_tension),
            moment_reference,
        )
    except (TypeError, ValueError):
        key = None  # (unhashable or not numbers: the checks below say why)
    if key is None:
        return _plan(robot, objective, min_force_density, min_rest_length, max_tension, moment_reference)  # fmt: skip
    plan = _cached_plan(robot, key, objective, min_force_density, min_rest_length, max_tension, moment_reference)  # fmt: skip
    if all(type(v) in _PRIMITIVE for v in (objective, min_force_density, min_rest_length, max_tension)):  # fmt: skip
        _remember(robot, objective, min_force_density, min_rest_length, max_tension, moment_reference, plan)  # fmt: skip
    return plan


#: The arguments (immutable ones only) and plan of the last call of plan_for.
_LAST: tuple[Any, ...] = (None,) * 7


def _remember(*last: Any) -> None:
    global _LAST
    _LAST = last


def _cached_plan(robot: Robot, key: Any, *args: Any) -> Plan:
    cache = _plans(robot)
    plan = cache.get(key)
    if plan is None:
        plan = _plan(robot, *args)
        if len(cache) >= 32:
            cache.pop(next(iter(cache)))
        cache[key] = plan
    return plan


def bar_bodies(robot: Robot) -> list[int]:
    """The balanced bodies of a 3D robot that act as bars: the nodes that
    take a force (a cable's end, a mass, a load, a pin) lie on one line,
    not all at one point. Such a body has no moment about that line (rank
    5 of 6); nodes that take no force (a marker site) do not count."""
    if robot.dimension != 3:
        return []
    local = np.asarray(robot._local_coordinates)  # type: ignore[attr-defined]
    loaded = np.zeros(robot.num_nodes, dtype=bool)
    loaded[robot.cable_nodes.ravel()] = True
    loaded |= robot.node_masses > 0
    loaded |= np.any(robot.load_vectors != 0, axis=1)
    loaded[robot.pinned_nodes] = True
    start = robot.node_starts
    out = []
    for body in robot.free_bodies.tolist():
        nodes = slice(start[body], start[body + 1])
        pts = local[nodes][loaded[nodes]]
        if len(pts) < 2:
            continue
        spread = pts - pts[0]
        size = float(np.abs(spread).max(initial=0.0))
        if size > 0.0 and np.linalg.matrix_rank(spread, tol=1e-12 * size) == 1:
            out.append(int(body))
    return out


@functools.lru_cache(maxsize=64)  # robots are immutable and hash by identity
def _plans(robot: Robot) -> dict[Any, Plan]:
    return {}


def _plan(
    robot: Robot,
    objective: Any,
    min_force_density: Any,
    min_rest_length: Any,
    max_tension: Any,
    moment_reference: str,
) -> Plan:
    kappa = np.asarray(robot.stiffness, dtype=float).copy()
    c, u, f = cable_limits(robot, min_force_density, min_rest_length, max_tension)
    name, weights = objective_weights(objective, kappa, robot.cable_names)
    SI, SF = structure_rows(robot, moment_reference)
    mode = {"energy": K.ENERGY, "2-norm": K.TWO_NORM}.get(name, K.GIVEN)
    SI[K.SIZES][K.MODE_] = mode
    diag = weights if weights.ndim == 1 else np.diag(weights)
    SF[K.KAPPA] = kappa.tolist()
    SF[K.C_MIN] = c.tolist()
    SF[K.U_MIN] = u.tolist()
    SF[K.F_MAX] = f.tolist()
    SF[K.WEIGHTS] = diag.tolist()
    for a in (kappa, c, u, f, weights):
        a.setflags(write=False)
    return Plan(robot, moment_reference, name, weights, kappa, c, u, f, SI, SF)


def structure_rows(
    robot: Robot, moment_reference: str
) -> tuple[list[list[int]], list[list[float]]]:
    """The kernel's rows for a robot (the options' rows left empty)."""
    s, n, d = robot.num_cables, robot.num_nodes, robot.dimension
    nm = 1 if d == 2 else 3
    half = d + nm
    free = robot.free_bodies
    b = int(free.size)
    row_of_body = np.full(robot.num_bodies, -1, dtype=np.int64)
    row_of_body[free] = np.arange(b)
    node_row = row_of_body[robot.body_of_node]
    entry_rows = np.full((s, 2, half), -1, dtype=np.int64)
    for end in range(2):
        k = node_row[robot.cable_nodes[:, end]]
        on = k >= 0
        for a in range(d):
            entry_rows[on, end, a] = a * b + k[on]
        for c in range(nm):
            entry_rows[on, end, d + c] = d * b + c * b + k[on]
    pins = robot.pinned_nodes.astype(np.int64)
    basis, E = np.zeros((0, d)), np.zeros((0, 0))
    if pins.size:
        if robot.frictionless:
            g = robot.gravity_vector
            if not np.any(g):
                raise ModelError(
                    "frictionless pinned nodes need gravity to define 'up'"
                )
            basis = (-g / np.linalg.norm(g))[None, :]  # each reaction is rho_k * up
        else:
            basis = np.eye(d)
        nb_ = basis.shape[0]
        v = pins.size
        pos = {int(p): i for i, p in enumerate(pins)}
        rows = []
        for group in robot.reaction_groups:
            first = pos[group[0]]
            for other in group[1:]:
                Er = np.zeros((nb_, v * nb_))
                Er[:, first * nb_ : (first + 1) * nb_] = np.eye(nb_)
                Er[:, pos[other] * nb_ : (pos[other] + 1) * nb_] = -np.eye(nb_)
                rows.append(Er)
        E = np.vstack(rows) if rows else np.zeros((0, v * nb_))
    header = [0] * 13
    header[K.S_], header[K.N_], header[K.D_], header[K.B_] = s, n, d, b
    header[K.NB_], header[K.V_] = robot.num_bodies, int(pins.size)
    header[K.NK_], header[K.NEQ_] = int(basis.shape[0]), int(E.shape[0])
    header[K.POINTS_] = int(moment_reference == "body")
    header[K.M_], header[K.NE_] = half * b, 2 * half
    # rows known dependent before any pose: a body whose nodes coincide has
    # no moments; where pinned reactions balance the whole robot, the last
    # body's rows follow from the others'
    dropped: set[int] = set()
    local = np.asarray(robot._local_coordinates)  # type: ignore[attr-defined]
    start = robot.node_starts
    for row, body in enumerate(free.tolist()):
        pts = local[start[body] : start[body + 1]]
        if np.ptp(pts, axis=0).max(initial=0.0) == 0.0:
            dropped.update(d * b + c * b + row for c in range(nm))
    if pins.size and b:
        dropped.update(a * b + b - 1 for a in range(half))
    is_kept = np.ones(half * b, dtype=bool)
    is_kept[list(dropped)] = False
    kept = np.flatnonzero(is_kept)
    position = np.full(half * b + 1, -1, dtype=np.int64)  # (the last: row -1)
    position[kept] = np.arange(kept.size)
    qp = position[entry_rows.reshape(s, 2 * half)]  # -1 -> position[-1] = -1
    header[K.MQ_] = int(kept.size)
    # each column's entries in kept rows, by row
    order = np.argsort(np.where(qp >= 0, qp, half * b), axis=1, kind="stable")
    valid = np.take_along_axis(qp >= 0, order, axis=1)
    flat = order + (2 * half) * np.arange(s)[:, None]
    entries = flat[valid]
    starts = np.concatenate([[0], np.cumsum(valid.sum(axis=1))])
    qp_rows = qp.ravel()
    SI: list[list[int]] = [[] for _ in range(12)]
    SI[K.SIZES] = header
    SI[K.CABLE_J] = robot.cable_nodes[:, 0].tolist()
    SI[K.CABLE_K] = robot.cable_nodes[:, 1].tolist()
    SI[K.NODE_ROW] = node_row.tolist()
    SI[K.BODY_OF_NODE] = robot.body_of_node.tolist()
    SI[K.PINS] = pins.tolist()
    SI[K.ENTRY_ROWS] = entry_rows.ravel().tolist()
    SI[K.QP_ROWS] = qp_rows.tolist()
    SI[K.KEPT] = kept.tolist()
    SI[K.QP_ENTRIES] = entries.tolist()
    SI[K.QP_START] = starts.tolist()
    SI[K.QP_PACKED] = qp_rows[entries].tolist()
    P0 = robot.node_masses[:, None] * robot.gravity_vector[None, :] + robot.load_vectors
    SF: list[list[float]] = [[] for _ in range(10)]
    SF[K.LOCAL] = np.ravel(robot._local_coordinates).tolist()  # type: ignore[attr-defined]
    SF[K.LOADS0] = np.ravel(P0).tolist()
    SF[K.ETA] = np.asarray(robot.eta, dtype=float).tolist()
    SF[K.BASIS] = np.ravel(basis).tolist()
    SF[K.EQUAL] = np.ravel(E).tolist()
    return SI, SF


@dataclass(frozen=True, eq=False)
class ProblemRows(KernelRows):
    """The kernel's rows of a given StaticsProblem (any A_b): what
    :class:`Plan` is for a robot, for :func:`tiso.solve_problem`."""

    SI: list[list[int]]
    SF: list[list[float]]
    weights: FloatArray
    objective: str
    labels: dict[bytes, tuple[str, ...]] = field(default_factory=dict, repr=False)

    #: No robot stands behind a given A_b (a Plan's robot names its motors).
    robot = None

    @property
    def axial_rows(self) -> tuple[()]:
        """None known for a given A_b (no robot); see :attr:`Plan.axial_rows`."""
        return ()


def row_slice(s: int, m: int, which: int) -> slice:
    """Where an output row of s cables and m rows (see :mod:`tiso.kernel`)
    holds the vector `which` (one of the kernel's OUT_* numbers: s
    entries; OUT_LAM, the rows' multipliers: m)."""
    if which == K.OUT_LAM:
        return slice(6 * s, 6 * s + m)
    return slice(which * s, (which + 1) * s)


@functools.lru_cache(maxsize=64)
def row_fields(s: int, m: int) -> tuple[slice, ...]:
    """Where an output row of s cables and m rows holds q, the tensions,
    cable lengths, rest lengths, the rows' multipliers, the bounds'
    multipliers, the bound codes and the scalars."""
    o = 6 * s + m
    order = (K.OUT_Q, K.OUT_F, K.OUT_ELL, K.OUT_U, K.OUT_LAM, K.OUT_NU, K.OUT_CODES)
    return tuple(row_slice(s, m, k) for k in order) + (slice(o, o + K.OUT_SCALARS),)


def problem_rows(
    problem: Any, compiled: bool = False
) -> tuple[ProblemRows, tuple[Any, ...], tuple[FloatArray, Any] | None]:
    """The kernel's rows and work space of a StaticsProblem: A_b's nonzeros
    column by column, p_b, the bounds and weights, filled in as the
    formulation would. The work space is Python lists, as the scalar route
    uses them, or with `compiled` views of flat buffers (returned too, for
    :func:`tiso._numba.prepare` and :func:`tiso._numba.certify`; None
    otherwise)."""
    A = problem.A_b
    m, s = A.shape
    sparse = hasattr(A, "tocsc")
    if sparse:  # (column by column, rows in order, each place once)
        C = A.tocsc()
        if not C.has_canonical_format:  # (the caller's matrix left as it was)
            C = C.copy()
            C.sum_duplicates()
        counts = np.diff(C.indptr)
        entry_rows, entry_vals = C.indices, C.data
    else:
        A = np.asarray(A, dtype=float)
        cols, entry_rows = np.nonzero(A.T)  # (column by column, rows in order)
        entry_vals = A[entry_rows, cols]
        counts = np.bincount(cols, minlength=s)
    starts = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    ne = max(1, int(counts.max(initial=0)))
    col = np.repeat(np.arange(s), counts)
    within = np.arange(starts[-1]) - np.repeat(starts[:-1], counts)
    entries = col * ne + within  # (each column's entries, left-justified)
    rows = np.full(s * ne, -1, dtype=np.int64)
    vals = np.zeros(s * ne)
    rows[entries], vals[entries] = entry_rows, entry_vals
    header = [0] * 13
    header[K.S_], header[K.M_], header[K.NE_], header[K.MQ_] = s, m, ne, m
    header[K.MODE_] = K.GIVEN
    SI: list[list[int]] = [[] for _ in range(12)]
    SI[K.SIZES] = header
    SI[K.ENTRY_ROWS] = rows.tolist()
    SI[K.QP_ROWS] = rows.tolist()
    SI[K.KEPT] = list(range(m))
    SI[K.QP_ENTRIES] = entries.tolist()
    SI[K.QP_START] = starts.tolist()
    SI[K.QP_PACKED] = rows[entries].tolist()
    weights = np.asarray(problem.weights, dtype=float)
    diag = weights if weights.ndim == 1 else np.diag(weights)
    SF: list[list[float]] = [[] for _ in range(10)]
    SF[K.KAPPA] = np.asarray(problem.stiffness, dtype=float).tolist()
    SF[K.WEIGHTS] = diag.tolist()
    rows_ = ProblemRows(SI, SF, weights, str(problem.objective))
    # (a sparse problem goes to the sparse backends, never to the kernel's
    # dense QP: no m * m normal matrix for it)
    flat = None
    if compiled:
        SIa = rows_.arrays[0]
        flat = K.flat_buffers(SIa, not sparse)
        W = K.flat_work(SIa, flat[0], flat[1], not sparse)
    else:
        W = work_space(rows_, None, dense=not sparse)

    def given(values: Any) -> Any:  # (lists on the scalar route)
        out = np.asarray(values, dtype=float)
        return out if compiled else out.tolist()

    WS, WE, WM = W[0], W[1], W[2]
    WE[K.VALS][: s * ne] = given(vals)
    WM[K.PB][:m] = given(problem.p_b)
    WS[K.LO][:s] = given(problem.lower)
    WS[K.UP][:s] = given(problem.upper)
    WS[K.SRC][:s] = given(
        [
            UPPER_SOURCES.index(x) if x in UPPER_SOURCES else 0
            for x in problem.upper_source
        ]
    )
    WS[K.WGT][:s] = given(diag)
    WS[K.ELL][:s] = given(problem.lengths)
    return rows_, W, flat
