"""The compiled path: what stays fixed for a robot and options, and the calls
into :mod:`tiso._kernel` for one pose or many.

A :class:`Structure` holds what depends only on the robot and the moment
reference (cable ends, where each column's nonzeros go, the reaction basis,
the independent rows) and remembers the last certified pose's active
bounds, so that repeated single-pose calls (a control loop) and the next
trajectory start from them. A :class:`Plan` adds one set of options (the
resolved per-cable limits and weights); plans are cached per structure,
the last :data:`MAX_PLANS` of them.

Everything here either returns an answer the kernel certified, or the
problem it built, or a nonzero status; then the caller takes the Python
path, which solves with DAQP or Clarabel and explains failures.
"""

from __future__ import annotations

import dataclasses
import functools
import threading
import time
import warnings
from collections import OrderedDict
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import _qp
from ._typing import FloatArray, IntArray
from .exceptions import ReactionsNotUniqueWarning
from .model import Robot
from .solve import (
    StaticsProblem,
    StaticsSolution,
    _cable_limits,
    _objective_weights,
    _resolve_bounds,
    _row_labels,
)
from .statics import _balance_pattern, _reaction_pattern

SOLVER_NAME = "active-set"

#: Labels by code: the source of an upper bound, and an active bound
#: (index -1 is the lower bound).
_UPPER = ("", "min_rest_length", "max_tension")
_ACTIVE = ("", "min_rest_length", "max_tension", "min_force_density")


@dataclass(eq=False)
class Structure:
    """What the kernel needs that depends only on the robot and the moment
    reference, and what it learns along the way (shared by every set of
    options: a design sweep over limits starts from the last bounds too)."""

    robot: Robot
    s: int
    m: int
    n: int
    d: int
    b: int
    pose_shape: tuple[int, int]
    ints: IntArray  # see _kernel.solve_poses; the weight-mode slot is per plan
    tail: FloatArray  # the floats after the per-cable ones
    entry_rows: IntArray
    use_points: bool
    pins: int
    reaction_rows: int  # equations of the reaction system
    reaction_unknowns: int
    kept: IntArray | None = None  # independent rows, from the first pose built
    guess: np.ndarray | None = None  # the last certified pose's active bounds
    plans: OrderedDict[Any, Plan | None] = field(default_factory=OrderedDict)
    labels: dict[bytes, tuple[str, ...]] = field(default_factory=dict)  # of _ACTIVE
    upper_labels: dict[bytes, tuple[str, ...]] = field(default_factory=dict)
    # one pose's shapes, and where its output's scalars start (the hot path
    # reads them)
    X_shape: tuple[int, int, int] = field(init=False)
    codes_shape: tuple[int, int] = field(init=False)
    c: int = field(init=False)  # where a pose's output row has its scalars
    width: int = field(init=False)  # of a pose's output row
    full_size: int = field(init=False)  # of the pose-0 arrays (see _full_parts)
    buffer_size: int = field(init=False)  # of one pose's output (solve_pose)

    def __post_init__(self) -> None:
        s, m = self.s, self.m
        self.c = 5 * s + m
        self.width = self.c + 7  # (_kernel.EXTRA_COLUMNS)
        self.full_size = m * s + m + 4 * s + (self.n + self.b) * self.d
        self.buffer_size = self.width + self.full_size + self.n * self.d
        self.X_shape = (1, self.n, self.d)
        self.codes_shape = (1, s + 1)

    def active_labels(
        self, codes: np.ndarray, names: tuple[str, ...]
    ) -> tuple[str, ...]:
        """Labels per cable of int8 codes, the first s of them (a pose's row
        may go on with its status); cached: few patterns recur."""
        cache = self.labels if names is _ACTIVE else self.upper_labels
        key = codes.tobytes()
        got = cache.get(key)
        if got is None:
            if len(cache) > 4096:
                cache.clear()
            row = codes.ravel()[: self.s].tolist()
            got = cache[key] = tuple([names[k] for k in row])
        return got


@dataclass(eq=False)
class Plan:
    """The kernel's inputs for one robot and set of options: the structure,
    and the resolved per-cable limits and weights (packed as
    :func:`tiso._kernel.solve_poses` takes them)."""

    structure: Structure
    ints: IntArray
    floats: FloatArray
    kappa: FloatArray
    c: FloatArray
    u: FloatArray
    f: FloatArray
    objective: str
    #: (kept, packed integers, work space in bytes, spare work spaces) of the
    #: last _pack, one tuple so that a thread never sees one call's packing
    #: with another's size
    packing: tuple[IntArray, IntArray, int, list[Any]] | None = None


#: Option sets remembered per robot (least recently used dropped first).
MAX_PLANS = 32
_PRIMITIVE = frozenset((type(None), str, bool, int, float))


def _key(value: Any) -> Any:
    """A hashable stand-in for an option value (None, number, str or array)."""
    if type(value) in _PRIMITIVE:
        return (type(value).__name__, value)
    arr = np.asarray(value)
    return ("array", arr.dtype.str, arr.shape, arr.tobytes())


def plan_for(
    robot: Robot,
    objective: Any,
    min_force_density: Any,
    min_rest_length: Any,
    max_tension: Any,
    moment_reference: str,
) -> Plan | None:
    """The cached plan for these options; None where the kernel does not apply
    (a full weight matrix). Raises ModelError for bad options, as the Python
    path would."""
    global _LAST
    last = _LAST
    if (
        last[0] is robot
        and last[1] is moment_reference
        and last[2] is objective
        and last[3] is min_force_density
        and last[4] is min_rest_length
        and last[5] is max_tension
    ):  # the same objects as the call before, all immutable (a control loop)
        plan: Plan | None = last[6]
        return plan
    structures = _structures(robot)
    st = structures.get(moment_reference)
    if st is None:
        st = structures[moment_reference] = _structure(robot, moment_reference)
    raw = (objective, min_force_density, min_rest_length, max_tension)
    if (
        type(objective) in _PRIMITIVE
        and type(min_force_density) in _PRIMITIVE
        and type(min_rest_length) in _PRIMITIVE
        and type(max_tension) in _PRIMITIVE
    ):  # values, not objects: their own key (with their types: 1 == 1.0 == True)
        key: Any = (
            *raw, type(min_force_density), type(min_rest_length), type(max_tension)
        )  # fmt: skip
    else:
        try:
            key = tuple(_key(v) for v in raw)
        except (TypeError, ValueError):
            return None
    plans = st.plans
    if key in plans:
        plans.move_to_end(key)
        plan = plans[key]
    else:
        plan = _plan(st, *raw)
        plans[key] = plan
        if len(plans) > MAX_PLANS:
            plans.popitem(last=False)
    if type(key[0]) is not tuple:  # primitive options (not arrays): remembered
        _LAST = (robot, moment_reference, *raw, plan)
    return plan


#: The arguments and plan of the last call of plan_for with primitive options.
_LAST: tuple[Any, ...] = (None,) * 7


@functools.lru_cache(maxsize=64)  # robots are immutable and hash by identity
def _structures(robot: Robot) -> dict[str, Structure]:
    return {}


def _structure(robot: Robot, moment_reference: str) -> Structure:
    s, d, n = robot.num_cables, robot.dimension, robot.num_nodes
    pat = _balance_pattern(robot)
    nm = 1 if d == 2 else 3
    half = d + nm
    entry_rows = np.full((s, 2 * half), -1, dtype=np.int64)
    for end, (cols, _, _, rows, _) in enumerate(pat.ends):
        entry_rows[cols, end * half : (end + 1) * half] = rows
    free = robot.free_bodies
    row_of_body = np.full(robot.num_bodies, -1, dtype=np.int64)
    row_of_body[free] = np.arange(free.size)
    node_row = row_of_body[robot.body_of_node]
    P0 = robot.node_masses[:, None] * robot.gravity_vector[None, :] + robot.load_vectors
    pins = robot.pinned_nodes.astype(np.int64)
    if pins.size:
        basis, _, _, E_rows = _reaction_pattern(robot)
        E = np.zeros((0, pins.size * basis.shape[0])) if E_rows is None else E_rows
    else:
        basis, E = np.zeros((0, d)), np.zeros((0, 0))
    use_points = moment_reference == "body"
    header = [s, n, d, free.size, robot.num_bodies, pins.size, basis.shape[0]]
    header += [E.shape[0], 0, int(use_points), 0]
    ints = np.concatenate(
        [
            np.asarray(header, dtype=np.int64),
            robot.cable_nodes[:, 0],
            robot.cable_nodes[:, 1],
            node_row,
            pins,
            robot.body_of_node,
        ]
    ).astype(np.int64)
    local = robot._local_coordinates  # type: ignore[attr-defined]
    tail = np.concatenate(
        [
            np.asarray(robot.eta, dtype=float),
            np.ravel(P0),
            np.ravel(basis),
            np.ravel(E),
            np.ravel(local),
        ]  # fmt: skip
    ).astype(float)
    for a in (ints, tail, entry_rows):
        a.setflags(write=False)
    return Structure(
        robot=robot,
        s=s,
        m=pat.num_rows,
        n=n,
        d=d,
        b=int(free.size),
        pose_shape=(robot.num_bodies, robot.pose_size),
        ints=ints,
        tail=tail,
        entry_rows=entry_rows,
        use_points=use_points,
        pins=int(pins.size),
        reaction_rows=d + nm + E.shape[0],
        reaction_unknowns=int(pins.size * basis.shape[0]),
    )


def _plan(
    st: Structure,
    objective: Any,
    min_force_density: Any,
    min_rest_length: Any,
    max_tension: Any,
) -> Plan | None:
    robot = st.robot
    s = st.s
    names = robot.cable_names
    kappa = np.asarray(robot.stiffness, dtype=float).copy()
    c, u, f = _cable_limits(robot, min_force_density, min_rest_length, max_tension)
    _resolve_bounds(np.ones(s), kappa, c, u, f, names)  # the same errors
    weights, name = _objective_weights(objective, np.ones(s), kappa, names)
    if weights.ndim != 1:
        return None
    if isinstance(objective, str):
        mode, weights = (0 if objective == "energy" else 1), np.ones(s)
    else:
        mode = 2
    ints = st.ints.copy()
    ints[8] = mode
    floats = np.concatenate(
        [kappa, c, u, f, np.asarray(weights, dtype=float), st.tail]
    ).astype(float)
    for a in (kappa, c, u, f):
        a.setflags(write=False)  # (ints and floats are the kernel's, never shown)
    return Plan(st, ints, floats, kappa, c, u, f, name)


def _kernel() -> Any:
    global _KERNEL
    if _KERNEL is None:
        from . import _kernel as module

        _KERNEL = module
    return _KERNEL


_KERNEL: Any = None
_NONE = np.zeros((0, 0, 0))


def _run(
    plan: Plan,
    X: FloatArray,
    ext: FloatArray,
    tol: float,
    full: bool,
    poses: FloatArray | None = None,
    max_iterations: int | None = None,
    guess: np.ndarray | None = None,
    kept: IntArray | None = None,
    stop_at_failure: bool = False,
    chain: bool = True,
) -> tuple[FloatArray, np.ndarray, FloatArray, int]:
    """One kernel call: (out, codes, full, poses done), see _kernel.solve_poses.
    Starts from `guess` (default: the structure's last active bounds, updated
    in place)."""
    st = plan.structure
    T = X.shape[0]
    out = np.empty((T, st.width))
    codes = np.empty((T, st.s + 1), dtype=np.int8)
    F = np.empty(st.full_size if full else 0)
    if kept is None:
        kept = st.kept if st.kept is not None else _find_kept(plan, X, ext, poses)
    if guess is None:
        if st.guess is None:
            st.guess = np.zeros(st.s, dtype=np.int8)
        guess = st.guess
    K = _kernel()
    if max_iterations is None:
        max_iterations = K.MAX_ITERATIONS
    work = np.empty(K.work_bytes(plan.ints, kept), dtype=np.uint8)
    done = K.solve_poses(
        _NONE if poses is None else poses, X, ext, plan.ints, plan.floats,
        st.entry_rows, kept, guess, tol, max_iterations, stop_at_failure, chain,
        out, codes, F, work,
    )  # fmt: skip
    return out, codes, F, done


def _find_kept(
    plan: Plan, X: FloatArray, ext: FloatArray, poses: FloatArray | None
) -> IntArray:
    """Positions of independent rows (-1: dependent), from one pose's scaled A_b
    (as tiso._qp does), remembered in the structure; every row is still
    checked by the certificate. A pose that cannot be assembled keeps every
    row (and leaves the choice to a later pose); one with conflicting bounds
    is assembled (and its rows are what the compiled diagnosis needs)."""
    st = plan.structure
    every = np.arange(st.m, dtype=np.int64)
    _, codes, F, _ = _run(
        plan, X[:1], ext[:1], 1e-9, True, None if poses is None else poses[:1],
        0, np.zeros(st.s, dtype=np.int8), every,
    )  # fmt: skip
    if codes[0, st.s] not in (_kernel().UNSOLVED, _kernel().BOUNDS_CONFLICT):
        return every  # (not assembled)
    A, b, lower, upper, w = _full_parts(plan, F)[:5]
    st.kept = _independent_rows(st.m, w, A, b, lower, upper)
    return st.kept


def _independent_rows(m: int, *problem: FloatArray) -> IntArray:
    """Position of each of the m rows among the independent rows that
    tiso._qp keeps for (weights, A_b, p_b, lower, upper), -1 if dropped."""
    with np.errstate(all="ignore"):
        S = _qp._Scaled(*problem)
    kept = np.full(m, -1, dtype=np.int64)
    kept[np.sort(S.keep)] = np.arange(S.keep.size)
    return kept


def _full_parts(plan: Plan, F: FloatArray) -> tuple[FloatArray, ...]:
    """Views of the kernel's pose-0 arrays: A_b, p_b, lower, upper, weights,
    upper-bound source, loads, moment points."""
    st = plan.structure
    s, m, n, d = st.s, st.m, st.n, st.d
    o = m * s
    q = o + m
    return (
        F[:o].reshape(m, s),
        F[o:q],
        F[q : q + s],
        F[q + s : q + 2 * s],
        F[q + 2 * s : q + 3 * s],
        F[q + 3 * s : q + 4 * s],
        F[q + 4 * s : q + 4 * s + n * d].reshape(n, d),
        F[q + 4 * s + n * d :].reshape(st.b, d),
    )


def coordinates(robot: Robot, poses: FloatArray) -> FloatArray:
    """Node coordinates (T, n, d) of finite pose vectors (T, bodies, 3|6)."""
    X = np.empty((poses.shape[0], robot.num_nodes, robot.dimension))
    local = np.ascontiguousarray(robot._local_coordinates, dtype=np.float64)  # type: ignore[attr-defined]
    _kernel().pose_coordinates(
        np.ascontiguousarray(poses, dtype=np.float64), local, robot.body_of_node, X,
        np.empty((poses.shape[1], 3, 3)),
    )  # fmt: skip
    return X


def solve_pose(
    robot: Robot,
    pose: Any,
    plan: Plan,
    ext: FloatArray | None,
    tol: float,
    t0: float,
) -> tuple[StaticsSolution | None, StaticsProblem | None]:
    """One pose through the kernel: (solution, problem) if it was certified;
    (None, problem) if the kernel built the problem but left it unsolved or
    found conflicting bounds (the caller solves it with solve_problem, which
    also explains infeasibility);
    (None, None) if the pose could not be built (the Python path raises the
    right error).

    This is the hot path of a control loop, written for a few microseconds:
    the solution's arrays are views of the kernel's output, and its problem
    (A_b, bounds, labels) is assembled from the kernel's copy when first
    read (:class:`_KernelProblem`).
    """
    st = plan.structure
    E = _NO_LOADS if ext is None else np.ascontiguousarray(ext, dtype=np.float64)
    if not (
        type(pose) is np.ndarray
        and pose.dtype == np.float64
        and pose.shape == st.pose_shape
        and pose.flags.c_contiguous
    ):
        arr = None
        if not isinstance(pose, Mapping):
            try:
                arr = np.asarray(pose, dtype=float)
            except (TypeError, ValueError):
                arr = None
        if arr is None or not (
            arr.shape == st.pose_shape
            or (arr.ndim == 1 and arr.size == st.pose_shape[0] * st.pose_shape[1])
        ):  # transforms, or a mapping of them
            buf, codes, t1 = _solve_coordinates(robot, pose, plan, E, tol)
            return _result(plan, buf, codes, t0, t1)
        pose = np.ascontiguousarray(arr).reshape(st.pose_shape)
    kept = st.kept
    if kept is None:  # (every row, without remembering, if this pose is invalid)
        kept = _find_kept(
            plan, np.empty(st.X_shape), E[None] if E.size else _NONE, pose[None]
        )
    guess = st.guess
    if guess is None:
        guess = st.guess = np.zeros(st.s, dtype=np.int8)
    buf = np.empty(st.buffer_size)
    t1 = time.perf_counter()
    packing = plan.packing
    if packing is None or packing[0] is not kept:
        packing = _pack(plan, kept)
    spare = packing[3]
    try:  # (list.pop and append are atomic: each call has its own)
        work, codes = spare.pop()
    except IndexError:
        work = np.empty(packing[2], dtype=np.uint8)
        codes = np.empty(st.codes_shape, dtype=np.int8)
    K = _KERNEL or _kernel()
    K.solve_pose(pose, E, packing[1], plan.floats, guess, tol, buf, codes, work)
    got = _result(plan, buf, codes, t0, t1)
    spare.append((work, codes))  # (_result keeps neither)
    return got


_NO_LOADS = np.zeros((0, 0))


def _pack(plan: Plan, kept: IntArray) -> tuple[IntArray, IntArray, int, list[Any]]:
    """(kept, packed, bytes, spare): the plan's integers with the
    structure's entry rows and the independent rows `kept` after them, as
    _kernel.solve_pose takes them, the size of its work space, and a list
    of (work space, codes) pairs that calls take and give back (one per
    thread at most); remembered in the plan until the independent rows
    change."""
    packed = np.concatenate([plan.ints, plan.structure.entry_rows.ravel(), kept])
    plan.packing = (kept, packed, int(_kernel().work_bytes(plan.ints, kept)), [])
    return plan.packing


def _solve_coordinates(
    robot: Robot, pose: Any, plan: Plan, E: FloatArray, tol: float
) -> tuple[FloatArray, np.ndarray, float]:
    """The kernel on a pose given as transforms, by its node coordinates
    (errors from check_poses): solve_pose's buffer, codes and start time."""
    st = plan.structure
    buf = np.empty(st.buffer_size)
    X = buf[st.width + st.full_size :].reshape(st.X_shape)
    X[0] = robot._coordinates_from_transforms(robot.check_poses(pose))
    t1 = time.perf_counter()
    out, codes, F, _ = _run(plan, X, E[None] if E.size else _NONE, tol, True)
    buf[: st.width] = out[0]
    buf[st.width : st.width + st.full_size] = F
    return buf, codes, t1


def _result(
    plan: Plan, buf: FloatArray, codes: np.ndarray, t0: float, t1: float
) -> tuple[StaticsSolution | None, StaticsProblem | None]:
    """solve_pose's answer from the kernel's output for one pose (buf: its
    row, the pose-0 arrays and the node coordinates)."""
    st = plan.structure
    s = st.s
    status = codes.item(s)
    K = _KERNEL or _kernel()
    if status != K.OK and status != K.UNSOLVED and status != K.BOUNDS_CONFLICT:
        return None, None  # (non-finite poses end here too: check_poses explains)
    eq_res, viol, stat, worst, relative, its, unique = buf[st.c : st.width].tolist()
    if unique == 1:
        _warn_not_unique(plan, 1, stacklevel=5)
    problem = object.__new__(_KernelProblem)
    problem.__dict__["_parts"] = (plan, buf, unique, t1 - t0)
    if status != K.OK:
        return None, problem
    sol: StaticsSolution = object.__new__(_KernelSolution)
    fields = {  # (a literal: half the cost of dict(...) at this size)
        "problem": problem,
        "_row": (buf, s, st.c),  # (the arrays: views made when first read)
        "active_bounds": st.active_labels(codes, _ACTIVE),
        "equilibrium_residual": worst,
        "relative_residual": relative,
        "checks": {
            "stationarity": stat,
            "equality_residual": eq_res,
            "bound_violation": viol,
        },
        "status": "optimal",
        "message": "optimal solution found and verified",
        "solver": SOLVER_NAME,
        "iterations": int(its),
        "solve_time": time.perf_counter() - t1,
        "build_time": t1 - t0,
    }
    object.__setattr__(sol, "__dict__", fields)  # (frozen: no update by field)
    return sol, problem


_PROBLEM_FIELDS = frozenset(f.name for f in dataclasses.fields(StaticsProblem))
_SOLUTION_FIELDS = tuple(f.name for f in dataclasses.fields(StaticsSolution))


class _KernelSolution(StaticsSolution):
    """A :class:`~tiso.solve.StaticsSolution` of the compiled path, whose
    arrays are views of the kernel's output row, each made when first read
    (most callers read one or two; six views cost ~0.6 us at every call).

    It behaves as a StaticsSolution in every way (pickled or copied, it
    becomes one).
    """

    def __reduce__(self) -> tuple[Any, ...]:
        fields = {name: getattr(self, name) for name in _SOLUTION_FIELDS}
        return (_restore, (StaticsSolution, fields))

    def __setattr__(self, name: str, value: Any) -> None:
        raise dataclasses.FrozenInstanceError(f"cannot assign to field {name!r}")

    def __delattr__(self, name: str) -> None:
        raise dataclasses.FrozenInstanceError(f"cannot delete field {name!r}")


class _RowView:
    """An array field of _KernelSolution: its part of the output row
    (columns start s to stop s, stop None: the equality multipliers up to
    the scalars), made at the first read and kept in the instance (a
    non-data descriptor: the instance's own value wins after that)."""

    def __init__(self, name: str, start: int, stop: int | None):
        self.name, self.start, self.stop = name, start, stop

    def __get__(self, obj: Any, owner: Any = None) -> Any:
        if obj is None:
            return self
        buf, s, c = obj.__dict__["_row"]
        view = buf[self.start * s : c if self.stop is None else self.stop * s]
        # (setdefault is atomic: threads reading at once all get the first)
        return obj.__dict__.setdefault(self.name, view)


for _view in (
    _RowView("force_densities", 0, 1),
    _RowView("tensions", 1, 2),
    _RowView("rest_lengths", 2, 3),
    _RowView("cable_lengths", 3, 4),
    _RowView("bound_multipliers", 4, 5),
    _RowView("eq_multipliers", 5, None),
):
    setattr(_KernelSolution, _view.name, _view)


class _KernelProblem(StaticsProblem):
    """A :class:`~tiso.solve.StaticsProblem` of the compiled path, which
    assembles its fields from the kernel's output when one is first read
    (a control loop that reads only the tensions never pays for them).

    It behaves as a StaticsProblem in every way (pickled or copied, it
    becomes one).
    """

    def __reduce__(self) -> tuple[Any, ...]:
        return (_restore, (StaticsProblem, self._fields()))

    def __setattr__(self, name: str, value: Any) -> None:
        raise dataclasses.FrozenInstanceError(f"cannot assign to field {name!r}")

    def __delattr__(self, name: str) -> None:
        raise dataclasses.FrozenInstanceError(f"cannot delete field {name!r}")

    def _fields(self) -> dict[str, Any]:
        return {name: getattr(self, name) for name in _PROBLEM_FIELDS}


class _LazyField:
    """A field of _KernelProblem: assembled (all of them at once) when one
    is first read; set as usual (so that dataclasses.replace works)."""

    def __init__(self, name: str):
        self.name = name

    def __get__(self, obj: Any, owner: Any = None) -> Any:
        if obj is None:
            return self
        d = obj.__dict__
        if self.name not in d:
            with _ASSEMBLY:  # once, whichever thread reads first
                if self.name not in d:
                    parts = d.get("_parts")
                    if parts is None:
                        raise AttributeError(self.name)
                    d.update(_problem_fields(*parts))
                    del d["_parts"]
        return d[self.name]

    def __set__(self, obj: Any, value: Any) -> None:
        obj.__dict__[self.name] = value


_ASSEMBLY = threading.Lock()

for _name in _PROBLEM_FIELDS:  # (data descriptors: they win over class defaults)
    setattr(_KernelProblem, _name, _LazyField(_name))


def _restore(cls: Any, fields: dict[str, Any]) -> Any:
    return _new(cls, **fields)


def _problem_fields(
    plan: Plan, buf: FloatArray, unique: float, build_time: float
) -> dict[str, Any]:
    """The fields of a StaticsProblem from the kernel's output for one pose."""
    st = plan.structure
    s, o = st.s, st.width
    A, p_b, lower, upper, w, source, P, points = _full_parts(
        plan, buf[o : o + st.full_size]
    )
    return dict(
        A_b=A,
        p_b=p_b,
        weights=w,
        lower=lower,
        upper=upper,
        upper_source=st.active_labels(source.astype(np.int8), _UPPER),
        lengths=buf[3 * s : 4 * s],
        stiffness=plan.kappa.copy(),
        min_force_density=plan.c.copy(),
        min_rest_length=plan.u.copy(),
        max_tension=plan.f.copy(),
        cable_names=st.robot.cable_names,
        row_labels=_row_labels(st.robot),
        objective=plan.objective,
        coordinates=buf[o + st.full_size :].reshape(st.n, st.d),
        loads=P,
        moment_points=points if st.use_points else None,
        reactions_unique=None if not st.pins else bool(unique == 0),
        build_time=build_time,
    )


def _new(cls: Any, **fields: Any) -> Any:
    """An instance of a frozen dataclass from all its fields, without the cost
    of its generated __init__ (one setattr per field)."""
    obj = object.__new__(cls)
    obj.__dict__.update(fields)
    return obj


def diagnose(plan: Plan, problem: StaticsProblem, tol: float) -> _qp.QPResult | None:
    """The compiled diagnosis (:func:`tiso._kernel_diagnose.diagnose`) of a
    dense problem of this plan that the kernel left unsolved: the Python
    path's report ("bounds" or "bounds_conflict"), or None where the Python
    path must decide (it is not sure, or the problem is of another kind)."""
    kept = plan.structure.kept
    A = problem.A_b
    if (
        kept is None
        or not isinstance(A, np.ndarray)
        or A.shape != (kept.size, plan.structure.s)
        or problem.weights.ndim != 1
    ):
        return None  # (the kernel's arrays unchecked: sizes must match)
    s = problem.num_cables
    idx = np.empty(s, dtype=np.int64)
    amounts = np.empty(s)
    from . import _kernel_diagnose as D  # (numba: not loaded by `import tiso`)

    code, count = D.diagnose(
        np.ascontiguousarray(A, dtype=np.float64), problem.p_b, problem.lower,
        problem.upper, problem.weights, problem.lengths, kept, tol, idx, amounts,
    )  # fmt: skip
    if code == D.UNKNOWN:
        return None
    bounds = code == D.BOUNDS
    return _qp.QPResult(
        status="infeasible",
        kind="bounds" if bounds else "bounds_conflict",
        indices=idx[:count],
        amounts=amounts[:count] if bounds else np.zeros(0),
        solver="simplex",
    )


def forget(robot: Robot) -> None:
    """Drop the active bounds every plan of this robot remembers, so that its
    next kernel call starts cold (for benchmarks and tests)."""
    for st in _structures(robot).values():
        st.guess = None


def guess_from(sol: StaticsSolution) -> np.ndarray:
    """-1/0/+1 per cable: the bounds of a solution that hold with a nonzero
    multiplier (weakly active bounds count as free)."""
    nu = sol.bound_multipliers
    big = np.abs(nu) > 1e-6 * max(float(np.abs(nu).max(initial=0.0)), 1e-300)
    act = np.array([a != "" for a in sol.active_bounds], dtype=bool)
    out: np.ndarray = np.where(act & big, np.sign(nu), 0).astype(np.int8)
    return out


def remember(plan: Plan, sol: StaticsSolution) -> None:
    """After the Python path solved a pose the kernel did not: start the next
    kernel call from its active bounds, and take more independent rows if
    this pose has more than the structure's (the first pose was degenerate)."""
    st = plan.structure
    st.guess = guess_from(sol)
    P = sol.problem
    if st.kept is not None and isinstance(P.A_b, np.ndarray):
        kept = _independent_rows(st.m, P.weights, P.A_b, P.p_b, P.lower, P.upper)
        if np.count_nonzero(kept >= 0) > np.count_nonzero(st.kept >= 0):
            st.kept = kept


def _warn_not_unique(plan: Plan, poses: int, stacklevel: int = 4) -> None:
    st = plan.structure
    warnings.warn(
        _not_unique_message(st.pins, st.reaction_rows, st.reaction_unknowns, poses),
        ReactionsNotUniqueWarning,
        stacklevel=stacklevel,
    )


@functools.lru_cache(maxsize=256)  # (a control loop warns at every call)
def _not_unique_message(pins: int, rows: int, unknowns: int, poses: int) -> str:
    what = (
        f"in {poses} poses"
        if poses > 1
        else f"({rows} independent equations for {unknowns} unknowns)"
    )
    return (
        f"the reactions at the {pins} pinned nodes are not unique {what}; the"
        " minimum-norm reactions are used. Add equal_reactions or frictionless to"
        " make them unique."
    )
