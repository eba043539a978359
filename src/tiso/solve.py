r"""Inverse statics for one pose: build the QP, solve it, check the answer.

The problem (paper sec. IV) is

.. math::

    q_s^* = \arg\min_{q_s} \tfrac12 q_s^\top R q_s \quad\text{s.t.}\quad
    A_b q_s = p_b,\quad c \le q_s,\quad
    L q_s \le K(\ell - u_{min}),\quad L q_s \le F_{max},

where every inequality is a bound on one cable's force density, so the QP
has equality rows plus simple bounds.

Examples
--------
>>> import tiso
>>> ex = tiso.load_example("spine2d-single")
>>> sol = tiso.solve_inverse_statics(ex.robot, ex.poses[0], **ex.options)
>>> sol.force_densities.round(6)
array([ 4.149565, 12.115363, 48.294783,  0.5     ])
>>> bool(sol.relative_residual < 1e-9)
True
"""

from __future__ import annotations

import functools
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike

from . import _qp
from ._typing import FloatArray
from .exceptions import InfeasibleError, ModelError, SolverError
from .model import Robot
from .statics import balance_matrix, body_points, external_loads

__all__ = [
    "StaticsProblem",
    "StaticsSolution",
    "build_inverse_statics",
    "solve_inverse_statics",
    "solve_problem",
]

OBJECTIVES = ("energy", "2-norm")
#: From this many cables on, problems are built and solved sparse by default.
SPARSE_MIN_CABLES = 200
#: A sparse problem the sparse solver could not certify is tried densely up to this size.
DENSE_FALLBACK_CABLES = 1500
MOMENT_REFERENCES = ("body", "origin")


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


@dataclass(frozen=True, eq=False, repr=False)
class StaticsSolution:
    """Optimal cable force densities for one pose, checked before return.

    Attributes
    ----------
    problem : StaticsProblem
    force_densities : ndarray, shape (s,)
        q in N/m.
    tensions : ndarray, shape (s,)
        F = l q in N.
    cable_lengths : ndarray, shape (s,)
        l in m.
    rest_lengths : ndarray, shape (s,)
        u = l - F / kappa in m; NaN where a cable has no stiffness.
    active_bounds : tuple of str, length s
        "min_force_density", "min_rest_length", "max_tension" or "".
    equilibrium_residual : float
        max |A_b q - p_b| in N (or N m).
    relative_residual : float
        The same, relative to the size of the terms.
    eq_multipliers, bound_multipliers : ndarray
        KKT multipliers (bound multipliers < 0 at a lower, > 0 at an upper bound).
    checks : dict
        The certificate: relative equality residual, bound violation and
        stationarity, each below the tolerance.
    status, message, solver : str
    iterations : int
    solve_time, build_time : float
        Seconds.
    """

    problem: StaticsProblem
    force_densities: FloatArray
    tensions: FloatArray
    cable_lengths: FloatArray
    rest_lengths: FloatArray
    active_bounds: tuple[str, ...]
    equilibrium_residual: float
    relative_residual: float
    eq_multipliers: FloatArray
    bound_multipliers: FloatArray
    checks: dict[str, float] = field(default_factory=dict)
    status: str = "optimal"
    message: str = "optimal solution found and verified"
    solver: str = ""
    iterations: int = 0
    solve_time: float = 0.0
    build_time: float = 0.0

    @property
    def cable_names(self) -> tuple[str, ...]:
        """Cable names in result order."""
        return self.problem.cable_names

    @property
    def success(self) -> bool:
        """Always True: a solution is only returned when verified."""
        return self.status == "optimal"

    def __repr__(self) -> str:
        bound = sum(1 for a in self.active_bounds if a)
        return (
            f"StaticsSolution(status={self.status!r}, {self.force_densities.size} cables,"
            f" largest tension {float(np.max(self.tensions)):.4g} N, {bound} at a bound,"
            f" residual {self.equilibrium_residual:.2g}, solver={self.solver!r},"
            f" {self.solve_time * 1e3:.2f} ms)"
        )

    @property
    def objective_value(self) -> float:
        """1/2 q^T R q."""
        R, q = self.problem.weights, self.force_densities
        return float(0.5 * (q @ (R * q) if R.ndim == 1 else q @ R @ q))


# --------------------------------------------------------------------------- build
def _per_cable(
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
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as err:
        raise ModelError(
            f"`{name}` must be a number or shape ({s},), got {value!r}"
        ) from err
    if arr.ndim == 0:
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


def _objective_weights(
    objective: Any,
    lengths: FloatArray,
    kappa: FloatArray,
    names: Sequence[str],
    name: str = "objective",
) -> tuple[FloatArray, str]:
    s = lengths.size
    label = "`objective` matrix R" if name == "objective" else f"`{name}`"
    if isinstance(objective, str):
        if objective == "energy":
            missing = [names[int(i)] for i in np.flatnonzero(np.isnan(kappa))]
            if missing:
                raise ModelError(
                    "objective 'energy' needs a stiffness for every cable; missing for"
                    f" {missing[:5]}{' ...' if len(missing) > 5 else ''} (give stiffness, or"
                    " use objective='2-norm')"
                )
            return lengths**2 / kappa, "energy"
        if objective == "2-norm":
            return np.ones(s), "2-norm"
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
        return W, "weights"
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
            return np.diag(W).copy(), "weights"
        return W, "weights"
    raise ModelError(
        f"`{name}` weights must have shape ({s},) or ({s}, {s}), got shape {W.shape}"
    )


def _resolve_bounds(
    lengths: FloatArray,
    kappa: FloatArray,
    c: FloatArray,
    u_min: FloatArray,
    f_max: FloatArray,
    names: Sequence[str],
) -> tuple[FloatArray, FloatArray, tuple[str, ...]]:
    if np.any(c < 0):
        i = int(np.flatnonzero(c < 0)[0])
        raise ModelError(
            f"min_force_density must be >= 0 (cables only pull), got {c[i]} for cable {names[i]!r}"
        )
    has_u = ~np.isnan(u_min)
    if np.any(u_min[has_u] < 0):
        raise ModelError(f"min_rest_length must be >= 0, got {u_min[has_u].min()}")
    need_k = has_u & np.isnan(kappa)
    if np.any(need_k):
        missing = [names[int(i)] for i in np.flatnonzero(need_k)]
        raise ModelError(
            f"min_rest_length needs a stiffness; cables without one: {missing[:5]}"
            f"{_more(missing, 5)}"
        )
    if np.any(f_max <= 0):
        raise ModelError(f"max_tension must be > 0, got {f_max[f_max <= 0].tolist()}")
    with np.errstate(invalid="ignore"):
        ub_u = np.where(has_u, kappa * (lengths - u_min) / lengths, np.inf)
    ub_f = f_max / lengths
    upper = np.minimum(ub_u, ub_f)
    source = np.where(
        ~np.isfinite(upper),
        "",
        np.where(ub_u <= ub_f, "min_rest_length", "max_tension"),
    )
    return c.copy(), upper, tuple(source.tolist())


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


def _cable_limits(
    robot: Robot, min_force_density: Any, min_rest_length: Any, max_tension: Any
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Per-cable c (N/m), u_min (m, NaN: none) and tension limit (N, inf: none).

    A cable's own value wins over the argument, which wins over the default.
    """
    s = robot.num_cables
    c = _per_cable(min_force_density, s, "min_force_density", default=0.0)
    # NaN in a min_rest_length array leaves that cable without the bound
    u = _per_cable(
        min_rest_length, s, "min_rest_length", default=np.nan, allow_nan=True
    )
    f = _per_cable(max_tension, s, "max_tension", default=np.inf, allow_inf=True)
    own = _own_limits(robot)
    c = np.where(np.isnan(own[:, 0]), c, own[:, 0])
    u = np.where(np.isnan(own[:, 1]), u, own[:, 1])
    f = np.where(np.isnan(own[:, 2]), f, own[:, 2])
    return c, u, f


@functools.lru_cache(maxsize=32)
def _row_labels(robot: Robot) -> tuple[str, ...]:
    names = [robot.bodies[k].name for k in robot.free_bodies]
    axes = ["x", "y"] if robot.dimension == 2 else ["x", "y", "z"]
    moments = ["M"] if robot.dimension == 2 else ["Mx", "My", "Mz"]
    return tuple(
        [f"force F{a} on body {n!r}" for a in axes for n in names]
        + [f"moment {m} on body {n!r}" for m in moments for n in names]
    )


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
        Build A_b as a ``scipy.sparse.csr_array`` and solve with the sparse
        solver, whose time and memory grow with the number of cables, not
        its square. Default: sparse from :data:`SPARSE_MIN_CABLES` cables on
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
    T = robot.check_poses(pose)
    X = robot._coordinates_from_transforms(T)
    return _build_from_coordinates(
        robot,
        X,
        objective=objective,
        min_force_density=min_force_density,
        min_rest_length=min_rest_length,
        max_tension=max_tension,
        external_forces=external_forces,
        moment_reference=moment_reference,
        sparse=sparse,
        t0=t0,
    )


def _build_from_coordinates(
    robot: Robot,
    X: FloatArray,
    *,
    objective: Any,
    min_force_density: Any,
    min_rest_length: Any,
    max_tension: Any,
    external_forces: Any,
    moment_reference: str,
    t0: float,
    sparse: bool | None = None,
) -> StaticsProblem:
    if moment_reference not in MOMENT_REFERENCES:
        raise ModelError(
            f"`moment_reference` must be one of {MOMENT_REFERENCES}, got {moment_reference!r}"
        )
    s, n, d = robot.num_cables, robot.num_nodes, robot.dimension
    names = robot.cable_names
    lengths = robot.check_cable_lengths(X)
    kappa = np.asarray(robot.stiffness)
    c, u, f = _cable_limits(robot, min_force_density, min_rest_length, max_tension)
    lower, upper, source = _resolve_bounds(lengths, kappa, c, u, f, names)
    weights, objective_name = _objective_weights(objective, lengths, kappa, names)

    extra = check_external_forces(external_forces, [(n, d)])
    P, unique = external_loads(robot, X, extra)
    points = body_points(robot, X) if moment_reference == "body" else None
    if sparse not in (None, True, False):
        raise ModelError(f"`sparse` must be True, False or None, got {sparse!r}")
    use_sparse = (s >= SPARSE_MIN_CABLES) if sparse is None else sparse
    A_b, p_b = balance_matrix(
        robot, X, P, moment_points=points, sparse=use_sparse and weights.ndim == 1
    )
    return StaticsProblem(
        A_b=A_b,
        p_b=p_b,
        weights=weights,
        lower=lower,
        upper=upper,
        upper_source=source,
        lengths=lengths,
        stiffness=kappa,
        min_force_density=c,
        min_rest_length=u,
        max_tension=f,
        cable_names=names,
        row_labels=_row_labels(robot),
        objective=objective_name,
        coordinates=X,
        loads=P,
        moment_points=points,
        reactions_unique=unique,
        build_time=time.perf_counter() - t0,
    )


def check_external_forces(
    value: Any, shapes: list[tuple[int, ...]]
) -> FloatArray | None:
    """Validate extra nodal forces (N): numbers, one of `shapes`, finite."""
    if value is None:
        return None
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as err:
        raise ModelError(f"`external_forces` must be numbers, got {value!r}") from err
    if arr.shape not in shapes:
        want = " or ".join(str(s) for s in shapes)
        raise ModelError(f"`external_forces` must have shape {want}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ModelError("`external_forces` must be finite")
    return arr


# --------------------------------------------------------------------------- solve
def solve_problem(
    problem: StaticsProblem,
    *,
    solver: str = "auto",
    tol: float = 1e-9,
    warm_start: FloatArray | None = None,
    time_limit: float = 30.0,
) -> StaticsSolution:
    """Solve a built problem and verify the answer.

    Parameters
    ----------
    problem : StaticsProblem
    solver : {"auto", "daqp", "clarabel"}, optional
        "auto" (default) tries DAQP, then Clarabel.
    tol : float, optional
        Relative tolerance of the verification (residual, bounds, KKT), at
        most 1e-4 (default 1e-9).
    warm_start : ndarray, shape (s,), optional
        -1/0/+1 per cable: the active bounds of a nearby pose.
    time_limit : float, optional
        Seconds allowed to each solver call.

    Raises
    ------
    InfeasibleError
        No force densities satisfy the constraints; the message says which.
    SolverError
        No solver returned a verified answer.
    """
    if solver not in _qp.SOLVERS:
        raise ModelError(f"`solver` must be one of {_qp.SOLVERS}, got {solver!r}")
    tol = check_tol(tol)
    _check_time_limit(time_limit)
    A_values = problem.A_b.data if sp.issparse(problem.A_b) else problem.A_b
    for what, arr in (
        ("A_b", A_values),
        ("p_b", problem.p_b),
        ("weights", problem.weights),
        ("lower", problem.lower),
        ("upper", np.nan_to_num(problem.upper, posinf=0.0)),
    ):
        if not np.all(np.isfinite(arr)):
            raise ModelError(
                f"the problem's {what} holds values that are not finite numbers: a"
                " coordinate, mass, load or stiffness is too large (or NaN)"
            )
    if warm_start is not None:
        warm_start = np.asarray(warm_start, dtype=float)
        if warm_start.shape != (problem.num_cables,):
            raise ModelError(
                f"`warm_start` must have shape ({problem.num_cables},), got {warm_start.shape}"
            )

    def dense(A: FloatArray) -> _qp.QPResult:
        return _qp.solve_qp(
            problem.weights,
            A,
            problem.p_b,
            problem.lower,
            problem.upper,
            solver=solver,
            warm_start=warm_start,
            tol=tol,
            time_limit=time_limit,
            relax_weights=problem.lengths,
        )

    if sp.issparse(problem.A_b):
        from ._sparse_qp import solve_qp_sparse

        if problem.weights.ndim != 1:
            raise ModelError(
                "a sparse problem needs a diagonal objective (weights (s,))"
            )
        res = solve_qp_sparse(
            problem.weights,
            problem.A_b,
            problem.p_b,
            problem.lower,
            problem.upper,
            warm_start=warm_start,
            tol=tol,
            time_limit=time_limit,
            relax_weights=problem.lengths,
        )
        if res.status == "error" and problem.num_cables <= DENSE_FALLBACK_CABLES:
            retry = dense(problem.A_b.toarray())
            res = retry if retry.status != "error" else res
    else:
        res = dense(problem.A_b)
    if res.status == "infeasible":
        raise _infeasible_error(problem, res)
    if res.status != "optimal":
        raise SolverError(f"no solver returned a verified solution ({res.message})")
    assert (
        res.x is not None
        and res.bound_multipliers is not None
        and res.eq_multipliers is not None
    )
    return solution_from_arrays(
        problem,
        res.x,
        res.eq_multipliers,
        res.bound_multipliers,
        checks=res.checks,
        solver=res.solver,
        iterations=res.iterations,
        solve_time=res.solve_time,
        tol=tol,
    )


def check_tol(tol: Any) -> float:
    """`tol` as a float in (0, 1e-4]; ModelError otherwise."""
    if type(tol) is float and 0 < tol <= 1e-4:
        return tol
    try:
        ok = 0 < float(tol) <= 1e-4
    except (TypeError, ValueError):
        ok = False
    if not ok or isinstance(tol, bool | str):
        raise ModelError(f"`tol` must be a number in (0, 1e-4], got {tol!r}")
    return float(tol)


def _check_time_limit(time_limit: Any) -> None:
    """ModelError unless `time_limit` is a number of seconds > 0."""
    if type(time_limit) is float and time_limit > 0:
        return
    try:
        limit_ok = float(time_limit) > 0 and not isinstance(time_limit, bool | str)
    except (TypeError, ValueError):
        limit_ok = False
    if not limit_ok:
        raise ModelError(
            f"`time_limit` must be a number of seconds > 0, got {time_limit!r}"
        )


def residuals(A_b: Any, p_b: FloatArray, q: FloatArray) -> tuple[float, float]:
    """max |A_b q - p_b| and the same relative to the size of the terms."""
    r = A_b @ q - p_b
    absA = abs(A_b) if sp.issparse(A_b) else np.abs(A_b)
    scale = max(
        float(np.abs(p_b).max(initial=0.0)),
        float((absA @ np.abs(q)).max(initial=0.0)),
        1e-300,
    )
    worst = float(np.abs(r).max(initial=0.0))
    return worst, worst / scale


def active_bound_codes(
    q: FloatArray, lower: FloatArray, upper: FloatArray, tol: float
) -> np.ndarray:
    """-1 at a lower, +1 at an upper bound, 0 off them; shape of q ((s,) or (T, s)).

    At a bound means within ten times the certificate's tolerance of it,
    relative to the bound itself, with a floor for bounds at zero.
    """
    floor = 1e-3 * np.maximum(np.abs(q).max(axis=-1, keepdims=True), 1e-300)
    with np.errstate(invalid="ignore"):
        at_lo = q - lower <= 10 * tol * np.maximum(np.abs(lower), floor)
        at_up = np.isfinite(upper) & (
            upper - q <= 10 * tol * np.maximum(np.abs(upper), floor)
        )
    return np.where(at_up, 1, np.where(at_lo, -1, 0)).astype(np.int8)


def solution_from_arrays(
    problem: StaticsProblem,
    q: FloatArray,
    eq_multipliers: FloatArray,
    bound_multipliers: FloatArray,
    *,
    checks: dict[str, float],
    solver: str,
    iterations: int,
    solve_time: float,
    tol: float,
) -> StaticsSolution:
    """A StaticsSolution from certified force densities and multipliers."""
    F = q * problem.lengths
    with np.errstate(invalid="ignore", divide="ignore"):
        u = problem.lengths - F / problem.stiffness
    worst, relative = residuals(problem.A_b, problem.p_b, q)
    codes = active_bound_codes(q, problem.lower, problem.upper, tol)
    source = problem.upper_source
    active = tuple(
        source[i] if c > 0 else ("min_force_density" if c < 0 else "")
        for i, c in enumerate(codes.tolist())
    )
    return StaticsSolution(
        problem=problem,
        force_densities=q,
        tensions=F,
        cable_lengths=problem.lengths,
        rest_lengths=u,
        active_bounds=active,
        equilibrium_residual=worst,
        relative_residual=relative,
        eq_multipliers=eq_multipliers,
        bound_multipliers=bound_multipliers,
        checks=checks,
        solver=solver,
        iterations=iterations,
        solve_time=solve_time,
        build_time=problem.build_time,
    )


def solve_inverse_statics(
    robot: Robot,
    pose: Any,
    *,
    objective: str | ArrayLike = "energy",
    min_force_density: float | ArrayLike | None = None,
    min_rest_length: float | ArrayLike | None = None,
    max_tension: float | ArrayLike | None = None,
    external_forces: ArrayLike | None = None,
    solver: str = "auto",
    tol: float = 1e-9,
    moment_reference: str = "body",
    time_limit: float = 30.0,
    sparse: bool | None = None,
) -> StaticsSolution:
    """Find the optimal cable force densities that hold one pose still.

    Takes the arguments of :func:`build_inverse_statics` and
    :func:`solve_problem` (`solver`, `tol`, `time_limit`). The solution returned has been verified:
    equilibrium residual, bounds and KKT optimality, each to `tol`.

    Raises
    ------
    InfeasibleError
        If no tensions exist; the message names the kind of constraint that
        cannot be met and, where it can, the cables.
    ModelError
        For malformed arguments.
    SolverError
        If no solver returned a verified answer.
    """
    t0 = time.perf_counter()
    if (
        solver == "auto"
        and (sparse is None or sparse is False)
        and robot.num_cables < SPARSE_MIN_CABLES
        and moment_reference in MOMENT_REFERENCES
    ):
        try:
            tol_ = check_tol(tol)
            _check_time_limit(time_limit)
            plan = _compiled.plan_for(
                robot,
                objective,
                min_force_density,
                min_rest_length,
                max_tension,
                moment_reference,
            )
            extra = None
            if plan is not None and external_forces is not None:
                extra = check_external_forces(
                    external_forces, [(robot.num_nodes, robot.dimension)]
                )
            if plan is not None:
                sol, problem = _compiled.solve_pose(robot, pose, plan, extra, tol_, t0)
        except ModelError:
            plan = None  # the Python path raises the error it meets first
        if plan is not None:
            if sol is not None:
                return sol
            if problem is not None:  # built but not certified
                sol = _solve_uncertified(plan, problem, tol=tol_, time_limit=time_limit)
            else:  # the pose could not be built: the Python path says why
                sol = _solve_inverse_statics(
                    robot, pose, objective, min_force_density, min_rest_length,
                    max_tension, external_forces, solver, tol_, moment_reference,
                    time_limit, sparse,
                )  # fmt: skip
            _compiled.remember(plan, sol)
            return sol
    return _solve_inverse_statics(
        robot, pose, objective, min_force_density, min_rest_length, max_tension,
        external_forces, solver, tol, moment_reference, time_limit, sparse,
    )  # fmt: skip


def _solve_uncertified(
    plan: _compiled.Plan, problem: StaticsProblem, **options: Any
) -> StaticsSolution:
    """A problem of a compiled plan that the kernel did not certify: raise
    the compiled diagnosis's report where it has one (the report
    solve_problem would give), else :func:`solve_problem` with `options`
    (DAQP, Clarabel, the LP diagnosis)."""
    report = _compiled.diagnose(plan, problem, options["tol"])
    if report is not None:
        raise _infeasible_error(problem, report)
    return solve_problem(problem, **options)


def _solve_inverse_statics(
    robot: Robot,
    pose: Any,
    objective: Any,
    min_force_density: Any,
    min_rest_length: Any,
    max_tension: Any,
    external_forces: Any,
    solver: str,
    tol: float,
    moment_reference: str,
    time_limit: float,
    sparse: bool | None,
) -> StaticsSolution:
    """The Python path: build the problem, then solve it with DAQP or Clarabel."""
    problem = build_inverse_statics(
        robot,
        pose,
        objective=objective,
        min_force_density=min_force_density,
        min_rest_length=min_rest_length,
        max_tension=max_tension,
        external_forces=external_forces,
        moment_reference=moment_reference,
        sparse=sparse,
    )
    return solve_problem(problem, solver=solver, tol=tol, time_limit=time_limit)


def _names(problem: StaticsProblem, idx: Any, limit: int = 6) -> str:
    idx = list(idx)
    out = ", ".join(repr(problem.cable_names[i]) for i in idx[:limit])
    return out + (f" and {len(idx) - limit} more" if len(idx) > limit else "")


def _more(idx: Any, shown: int) -> str:
    return f" and {len(idx) - shown} more" if len(idx) > shown else ""


def _infeasible_error(problem: StaticsProblem, res: _qp.QPResult) -> InfeasibleError:
    """The error that reports an infeasible problem's diagnosis."""
    return InfeasibleError(
        _infeasible_message(problem, res),
        kind=res.kind,
        cables=[problem.cable_names[i] for i in res.indices]
        if res.kind != "equilibrium"
        else [],
        problem=problem,
    )


def _format_amount(amount: float) -> str:
    """An amount as text, to 3 significant digits after rounding to 12: two
    answers that differ in their last bits (the compiled and the Python
    diagnosis) print the same at a boundary such as 3.005 (where the last
    bits would decide between 3 and 3.01), unless they differ there at the
    12th digit."""
    return f"{float(f'{amount:.12g}'):.3g}"


def _infeasible_message(problem: StaticsProblem, res: _qp.QPResult) -> str:
    if res.kind == "equilibrium":
        rows = (
            [problem.row_labels[i] for i in res.indices[:4]] if res.indices.size else []
        )
        where = f" ({'; '.join(rows)} cannot be balanced)" if rows else ""
        return (
            "equilibrium cannot be met: no cable forces, of any sign, balance the loads"
            f"{where}. The cables' lines of action cannot resist these loads in this pose:"
            " check that every free body is held by enough cables in different directions"
            " (in general at least 3 per body in 2D, 6 in 3D), and the loads and anchors."
        )
    if res.kind == "bounds_conflict":
        parts = []
        for i in res.indices[:6]:
            name = problem.cable_names[i]
            if problem.upper_source[i] == "min_rest_length":
                parts.append(
                    f"{name!r} (length {problem.lengths[i]:.4g} m, u_min"
                    f" {problem.min_rest_length[i]:.4g} m allows q <= {problem.upper[i]:.4g} N/m"
                    f" < c = {problem.lower[i]:.4g} N/m)"
                )
            else:
                parts.append(
                    f"{name!r} (max tension {problem.max_tension[i]:.4g} N allows q <="
                    f" {problem.upper[i]:.4g} N/m < c = {problem.lower[i]:.4g} N/m)"
                )
        more = _more(res.indices, 6)
        return (
            "bounds conflict: the upper limit on the force density is below the minimum"
            " force density for cable(s) "
            + "; ".join(parts)
            + more
            + ". Lower the minimum"
            " rest length or the minimum force density, or raise the tension limit."
        )
    if res.kind == "min_force_density":
        amounts = ", ".join(
            f"{problem.cable_names[i]!r} by {_format_amount(a)} N/m"
            for i, a in zip(res.indices[:6], res.amounts[:6], strict=False)
        ) + _more(res.indices, 6)
        return (
            "minimum force density cannot be met: holding this pose needs cable(s)"
            f" {_names(problem, res.indices)} below their minimum force density c or in"
            f" compression (one smallest shortfall, counted in tension: {amounts})."
            " Lower min_force_density for them, add cables, or change the pose."
        )
    if res.kind == "bounds":
        kinds = sorted({problem.upper_source[i] for i in res.indices})
        label = " and ".join(
            {
                "min_rest_length": "minimum rest length",
                "max_tension": "maximum tension",
            }[k]
            for k in kinds
            if k
        )
        amounts = ", ".join(
            f"{problem.cable_names[i]!r} needs {_format_amount(a * problem.lengths[i])} N more"
            for i, a in zip(res.indices[:6], res.amounts[:6], strict=False)
        ) + _more(res.indices, 6)
        return (
            f"{label or 'upper bound'} cannot be met: with every cable at or above its minimum"
            f" force density, cable(s) {_names(problem, res.indices)} must exceed their limit"
            f" (one smallest relaxation, counted in tension: {amounts}). Relax those limits (stiffer cables, smaller u_min, stronger"
            " actuators), lower min_force_density, or change the pose."
        )
    return f"infeasible ({res.kind or 'reason unknown'})"


from . import _compiled  # noqa: E402  (it builds on this module)
