"""Feasibility maps and design sweeps, on one machine or a Dask cluster.

A sweep solves inverse statics at every point of a grid over body pose
coordinates (``"v2.y"``, ``"v2.angle"``) and design parameters
(``"S*.stiffness"``: a cable name or pattern and one of stiffness,
min_force_density, min_rest_length, max_tension; ``"v1.mass"``: a body's
mass; ``"v5.tip.load_y"``: a component of the extra force on a node, in N).
Every point is solved exactly by :func:`tiso.solve_trajectory` (each
block of points one batch, each design its own robot) and records its
status, its largest tension and the cable, the bound each cable is at, and
every cable's margin to its lower and upper bound in N.

The blocks run as Dask tasks: on the local machine's cores by default (no
setup), or on a cluster (`client`, or a scheduler address). With `out` the
result streams into a Zarr store, block by block: a sweep larger than
memory never is in memory whole, and an interrupted sweep resumes from the
blocks it finished. The result is an :class:`xarray.Dataset` over the
sweep's axes (and ``cable``).

Needs the ``sweep`` extra: ``pip install "tiso[sweep]"`` (dask, distributed,
xarray, zarr).
"""

from __future__ import annotations

import dataclasses
import itertools
import json
import math
import shutil
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ._typing import FloatArray
from .exceptions import InfeasibleError, ModelError, UnitWarning, did_you_mean, listed
from .model import Body, Robot, cable_indices
from .robots import Example
from .solve import solve_inverse_statics
from .style import axis_at
from .trajectory import solve_trajectory
from .units import TURN, is_bare_number, to_si
from .workers import compute_locally, import_dask, usable_cores

__all__ = ["Axis", "check_axes", "open_sweep", "parse_axis", "sweep"]

#: Points per Dask task by default (one batch of solve_trajectory each).
BLOCK_POINTS = 20_000
#: Status codes of the `status` variable.
STATUS_CODES = {"optimal": 0, "infeasible": 1, "invalid": 2, "solver_error": 3}
#: Codes of the `bound` variable: the bound a cable is at.
BOUND_CODES = {"": 0, "min_force_density": -1, "min_rest_length": 1, "max_tension": 2}
#: Codes of the `infeasible_kind` variable (with `explain`): 0 not
#: infeasible or not explained, 6 another kind.
KIND_CODES = {
    "equilibrium": 1,
    "min_force_density": 2,
    "bounds": 3,
    "bounds_conflict": 4,
    "reactions": 5,
}
CABLE_FIELDS = {
    "stiffness": ("stiffness", "N/m"),
    "min_force_density": ("force_density", "N/m"),
    "min_rest_length": ("length", "m"),
    "max_tension": ("force", "N"),
}
#: Design axes of an extra force on a node (N, world axes): BODY.NODE.load_x.
LOAD_FIELDS = ("load_x", "load_y", "load_z")
_COORDS = {
    2: {"x": 0, "y": 1, "angle": 2, "gamma": 2},
    3: {"x": 0, "y": 1, "z": 2, "phi_x": 3, "phi_y": 4, "phi_z": 5}
    | {"rx": 3, "ry": 4, "rz": 5},
}


@dataclass(frozen=True)
class Axis:
    """One axis of a sweep.

    Attributes
    ----------
    name : str
        ``"BODY.COORD"`` (a pose coordinate), ``"CABLES.FIELD"`` (a cable
        name or pattern and a field), ``"BODY.mass"`` or
        ``"BODY.NODE.load_x"`` (``load_y``, ``load_z``: a component of the
        extra force on a node, the robot's other loads kept).
    values : ndarray, shape (n,)
        In SI units (m, rad, N/m, N, kg).
    unit : str
    kind : str
        "pose" or "design".
    target : tuple
        ("pose", body, coordinate), ("cables", indices, field), ("mass",
        body) or ("load", node, component).
    """

    name: str
    values: FloatArray
    unit: str
    kind: str
    target: tuple[Any, ...]


def _resolve(robot: Robot, name: str, where: str) -> tuple[str, str, tuple[Any, ...]]:
    """(kind, quantity kind, target) of an axis name."""
    if "." not in name:
        raise ModelError(
            f"{where}: {name!r} must be BODY.COORD (e.g. 'v2.y'), CABLES.FIELD (e.g."
            " 'S*.stiffness'), BODY.mass or BODY.NODE.load_y"
        )
    head, field = name.rsplit(".", 1)
    bodies = [b.name for b in robot.bodies]
    coords = _COORDS[robot.dimension]
    loads = LOAD_FIELDS[: robot.dimension]
    if field in loads:
        if head.count(".") != 1:
            raise ModelError(
                f"{where}: {name!r}: a load axis is BODY.NODE.{field} (e.g."
                f" 'v5.tip.{field}')"
            )
        node = robot.node_index(head, f"{where} {name}")
        if robot.bodies[int(robot.body_of_node[node])].anchored:
            raise ModelError(
                f"{where}: {name!r}: body {head.split('.')[0]!r} is anchored; a load"
                " on it holds nothing"
            )
        return "design", "force", ("load", node, loads.index(field))
    if field in coords:
        if head not in bodies:
            raise ModelError(
                f"{where}: {name!r} names no body {head!r} (bodies: {bodies})"
            )
        b = bodies.index(head)
        if robot.bodies[b].anchored:
            raise ModelError(f"{where}: body {head!r} is anchored; its pose is fixed")
        c = coords[field]
        kind = "angle" if (robot.dimension == 2 and c == 2) or c >= 3 else "length"
        return "pose", kind, ("pose", b, c)
    if field == "mass":
        if head not in bodies:
            raise ModelError(
                f"{where}: {name!r} names no body {head!r} (bodies: {bodies})"
            )
        return "design", "mass", ("mass", bodies.index(head))
    if field in CABLE_FIELDS:
        hits = cable_indices(robot.cable_names, [head], f"{where}: {name!r}")
        return "design", CABLE_FIELDS[field][0], ("cables", tuple(hits), field)
    # (the fields of what the head names: a body, a node, else cables)
    if head in bodies:
        what, choices = f"body {head!r}", sorted({*coords, "mass"})
    elif head.count(".") == 1:
        robot.node_index(head, f"{where} {name}")  # (one that exists)
        what, choices = f"node {head!r}", list(loads)
    else:
        try:
            cable_indices(robot.cable_names, [head], "")
        except ModelError:  # (neither a body nor a cable: say so, not a field)
            raise ModelError(
                f"{where}: {name!r}: {head!r} names no body or cable"
                f"{did_you_mean(head, [*bodies, *robot.cable_names], cutoff=0.5)}"
            ) from None
        what, choices = f"cables {head!r}", sorted(CABLE_FIELDS)
    raise ModelError(
        f"{where}: {name!r}: unknown field {field!r}{did_you_mean(field, choices, cutoff=0.5)}"
        f" (the fields of {what}: {', '.join(choices)})"
    )


def parse_axis(robot: Robot, spec: str, where: str = "--grid") -> Axis:
    """An axis from text: ``NAME=START:STOP:NUM`` (NUM points, both ends
    included) or ``NAME=V1,V2,...``, values with units (``-5cm:5cm:41``,
    ``-20deg:20deg:41``, ``400:1200:5``; SI without one)."""
    if "=" not in spec:
        raise ModelError(
            f"{where}: {spec!r} must be NAME=START:STOP:NUM or NAME=V1,V2,..."
        )
    name, text = (s.strip() for s in spec.split("=", 1))
    kind, qkind, target = _resolve(robot, name, where)
    if ":" in text:
        parts = text.split(":")
        if len(parts) != 3:
            raise ModelError(f"{where}: {text!r} must be START:STOP:NUM")
        try:
            num = int(parts[2])
        except ValueError:
            raise ModelError(
                f"{where}: NUM must be a whole number, got {parts[2]!r}"
            ) from None
        if num < 1:
            raise ModelError(f"{where}: {spec!r} is an empty range (NUM = {num})")
        written = [parts[0].strip(), parts[1].strip()]
        lo = to_si(written[0], qkind, f"{where} {name} start")
        hi = to_si(written[1], qkind, f"{where} {name} stop")
        values = np.linspace(lo, hi, num)
    else:
        written = [t.strip() for t in text.split(",") if t.strip()]
        if not written:
            raise ModelError(f"{where}: {spec!r} has no values")
        values = np.array([to_si(t, qkind, f"{where} {name}") for t in written])
    bare = [t for t in written if is_bare_number(t) and abs(float(t)) > TURN]
    if qkind == "angle" and bare:  # (as a robot file's: perhaps meant in deg)
        warnings.warn(
            f"{where} {name}: {bare[0]} is read as {bare[0]} rad, more than a turn"
            f" (a bare angle is in rad): for degrees write {bare[0]}deg",
            UnitWarning,
            stacklevel=2,
        )
    return _axis(name, values, kind, qkind, target)


def _axis(
    name: str, values: Any, kind: str, qkind: str, target: tuple[Any, ...]
) -> Axis:
    from .units import DIMENSIONS

    v = np.asarray(values, dtype=float).reshape(-1)
    if v.size == 0:
        raise ModelError(f"axis {name!r} has no values")
    if not np.all(np.isfinite(v)):
        raise ModelError(f"axis {name!r}: values must be finite")
    return Axis(name, v, DIMENSIONS[qkind][0], kind, target)


def _axes(robot: Robot, spec: Mapping[str, Any] | None, where: str) -> list[Axis]:
    out = []
    for name, values in (spec or {}).items():
        if isinstance(values, str):
            out.append(parse_axis(robot, f"{name}={values}", where))
            continue
        if isinstance(values, tuple):  # ((lo, hi, n) to a MATLAB user: linspace)
            raise ModelError(
                f"`{where}` axis {name!r}: give its values as a list or array (e.g."
                f" np.linspace(lo, hi, n)) or as text 'lo:hi:n', not a tuple"
                f" {values!r}"
            )
        kind, qkind, target = _resolve(robot, name, where)
        out.append(_axis(name, values, kind, qkind, target))
    return out


def check_axes(
    robot: Robot, axes: Sequence[Axis], how: str = "give each axis once"
) -> None:
    """Refuse an axis given twice, or two axes that set the same quantity
    (``S*.stiffness`` and ``SB1.stiffness`` both set SB1's): the values of
    the last would win without a word.

    Parameters
    ----------
    robot : Robot
        The robot the axes were parsed for (:func:`parse_axis`).
    axes : sequence of Axis
        As parsed, before `samples` or `points` merge pose axes into one.
    how : str, optional
        The way out, as the caller's user gives axes (the CLI: "give each
        --grid or --design axis once").

    Raises
    ------
    ModelError
        Naming the axes and what they both set.
    """
    names = [a.name for a in axes]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise ModelError(
            f"{'the axis' if len(twice) == 1 else 'each of the axes'}"
            f" {listed(map(repr, twice))} is given twice: {how}"
        )
    coords: dict[int, str] = {}  # (a coordinate by its first name: angle, not gamma)
    for word, c in _COORDS[robot.dimension].items():
        coords.setdefault(c, word)
    loads = LOAD_FIELDS[: robot.dimension]
    seen: dict[tuple[Any, ...], str] = {}
    for a in axes:
        t = a.target
        if t[0] == "cables":
            sets = [
                (("cables", i, t[2]), f"{robot.cable_names[i]}.{t[2]}") for i in t[1]
            ]
        elif t[0] == "pose":
            sets = [(t, f"{robot.bodies[t[1]].name}.{coords[t[2]]}")]
        elif t[0] == "mass":
            sets = [(t, f"{robot.bodies[t[1]].name}.mass")]
        else:
            sets = [(t, f"{robot.node_names[t[1]]}.{loads[t[2]]}")]
        for key, what in sets:
            if key in seen:
                raise ModelError(
                    f"the axes {seen[key]!r} and {a.name!r} both set {what}: give"
                    " each quantity one axis (the values of the last would win"
                    " without a word)"
                )
            seen[key] = a.name


def _point_axis(axes: Sequence[Axis], offsets: FloatArray) -> Axis:
    """One axis "point" over the rows of `offsets` (N, k), the k pose axes'
    offsets of each point."""
    n = offsets.shape[0]
    targets = [(a.target[1], a.target[2]) for a in axes]
    extra = (tuple(a.name for a in axes), tuple(a.unit for a in axes))
    return Axis(
        "point",
        np.arange(n, dtype=float),
        "",
        "pose",
        ("points", targets, offsets, *extra),
    )


def _designed(robot: Robot, axes: Sequence[Axis], values: Sequence[float]) -> Robot:
    """The robot with the design axes' values set."""
    cables = list(robot.cables)
    bodies = list(robot.bodies)
    loads: FloatArray | None = None
    for ax, v in zip(axes, values, strict=True):
        if ax.target[0] == "cables":
            for i in ax.target[1]:
                cables[i] = dataclasses.replace(cables[i], **{ax.target[2]: float(v)})
        elif ax.target[0] == "load":
            if loads is None:  # (the robot's own, by node: however they were named)
                loads = robot.load_vectors.copy()
            loads[ax.target[1], ax.target[2]] = float(v)
        else:
            b = bodies[ax.target[1]]
            bodies[ax.target[1]] = _with_mass(b, float(v))
    changed: dict[str, Any] = {"bodies": bodies, "cables": cables}
    if loads is not None:
        names = robot.node_names
        loaded = np.flatnonzero(np.any(loads != 0, axis=1))
        changed["loads"] = {names[j]: loads[j] for j in loaded}
    return dataclasses.replace(robot, **changed)


def _with_mass(body: Body, mass: float) -> Body:
    """The body with its total mass scaled to `mass` (kg), where it sits."""
    m = np.asarray(body.node_masses, dtype=float)
    total = float(m.sum())
    if total <= 0:
        raise ModelError(f"body {body.name!r} has no mass to scale")
    scaled = {
        n: float(v) * (mass / total)
        for n, v in zip(body.node_names, m, strict=True)
        if v
    }
    return dataclasses.replace(body, mass=None, masses=scaled)


# ------------------------------------------------------------------ a block
def _block_result(
    robot: Robot,
    base: FloatArray,
    pose_axes: Sequence[Axis],
    design_axes: Sequence[Axis],
    index: tuple[slice, ...],
    options: Mapping[str, Any],
) -> dict[str, np.ndarray]:
    """Solve the block `index` of the grid (one slice per axis, pose axes
    first): arrays shaped as the block (and cables last). With
    ``options["explain"]``, each infeasible point is also explained (the
    kind and the first cable of one smallest relaxation)."""
    options = dict(options)
    explain = bool(options.pop("explain", False))
    p_vals = [ax.values[sl] for ax, sl in zip(pose_axes, index, strict=False)]
    d_vals = [
        ax.values[sl]
        for ax, sl in zip(design_axes, index[len(pose_axes) :], strict=True)
    ]
    pshape = tuple(v.size for v in p_vals)
    dshape = tuple(v.size for v in d_vals)
    s = robot.num_cables
    P = int(np.prod(pshape)) if pshape else 1
    poses = np.repeat(base[None], P, axis=0)
    grids = np.meshgrid(*p_vals, indexing="ij") if p_vals else []
    for ax, g in zip(pose_axes, grids, strict=True):  # (offsets from the base)
        if ax.target[0] == "points":  # (rows of a list of points)
            rows = ax.target[2][g.ravel().astype(np.int64)]
            for j, (b, c) in enumerate(ax.target[1]):
                poses[:, b, c] += rows[:, j]
        else:
            poses[:, ax.target[1], ax.target[2]] += g.ravel()
    out = {
        "status": np.zeros((*dshape, P), np.int8),
        "max_tension": np.full((*dshape, P), np.nan),
        "max_tension_cable": np.full((*dshape, P), -1, np.int16),
        "bound": np.zeros((*dshape, P, s), np.int8),
        "lower_margin": np.full((*dshape, P, s), np.nan, np.float32),
        "upper_margin": np.full((*dshape, P, s), np.nan, np.float32),
    }
    if explain:
        out["infeasible_kind"] = np.zeros((*dshape, P), np.int8)
        out["relaxed_cable"] = np.full((*dshape, P), -1, np.int16)
    for dk, combo in enumerate(itertools.product(*d_vals)):
        at = np.unravel_index(dk, dshape) if dshape else ()
        designed = _designed(robot, design_axes, combo) if design_axes else robot
        traj = solve_trajectory(designed, poses, **options)
        F = traj.tensions
        ok = np.array([st == "optimal" for st in traj.status])
        out["status"][at] = [STATUS_CODES.get(st, 3) for st in traj.status]
        if ok.any():
            Fm = np.where(ok[:, None], F, -np.inf)
            j = np.argmax(Fm, axis=1)
            out["max_tension"][at] = np.where(ok, Fm[np.arange(P), j], np.nan)
            out["max_tension_cable"][at] = np.where(ok, j, -1)
            lo, up = _limits(designed, traj, options)
            out["lower_margin"][at] = np.where(ok[:, None], F - lo, np.nan)
            out["upper_margin"][at] = np.where(ok[:, None], up - F, np.nan)
            codes: dict[tuple[str, ...], list[int]] = {}  # (active sets repeat)
            out["bound"][at] = [
                codes.get(row)
                or codes.setdefault(row, [BOUND_CODES.get(a, 0) for a in row])
                for row in traj.active_bounds
            ]
        if explain:  # (one more solve of each infeasible point: its reason)
            names = designed.cable_names
            for t in np.flatnonzero(~ok).tolist():
                if traj.status[t] != "infeasible":
                    continue
                try:
                    solve_inverse_statics(designed, poses[t], **options)
                except InfeasibleError as err:
                    code = KIND_CODES.get(err.kind, len(KIND_CODES) + 1)
                    out["infeasible_kind"][at][t] = code
                    if err.cables:
                        out["relaxed_cable"][at][t] = names.index(err.cables[0])
    return {
        k: v.reshape(*dshape, *pshape, *v.shape[len(dshape) + 1 :])
        for k, v in out.items()
    }


def _limits(
    robot: Robot, traj: Any, options: Mapping[str, Any]
) -> tuple[FloatArray, FloatArray]:
    """Each pose's tension bounds (T, s) in N: c l below; the tightest of
    the tension limit and kappa (l - u_min) above (inf where none)."""
    from .plan import cable_limits

    c, u, f = cable_limits(
        robot,
        options.get("min_force_density"),
        options.get("min_rest_length"),
        options.get("max_tension"),
    )
    ell = traj.cable_lengths
    with np.errstate(invalid="ignore"):
        rest = np.where(np.isnan(u), np.inf, robot.stiffness * (ell - u))
    return c * ell, np.minimum(f, rest)


# ----------------------------------------------------------------- the sweep
def _block_sizes(shape: tuple[int, ...], block_points: int) -> tuple[int, ...]:
    """The block shape: about `block_points` points, the last axes whole."""
    sizes = []
    left = max(1, block_points)
    for n in reversed(shape):
        k = max(1, min(n, left))
        sizes.append(k)
        left = max(1, left // n)
    return tuple(reversed(sizes))


def _blocks(shape: tuple[int, ...], block_points: int) -> list[tuple[slice, ...]]:
    """Blocks of the grid of about `block_points` points, last axes whole:
    each one Dask task, and one Zarr chunk (so that tasks never write into
    the same chunk)."""
    sizes = _block_sizes(shape, block_points)
    ranges = [range(0, n, k) for n, k in zip(shape, sizes, strict=True)]
    return [
        tuple(
            slice(a, min(a + k, n))
            for a, k, n in zip(starts, sizes, shape, strict=True)
        )
        for starts in itertools.product(*ranges)
    ]


def sweep(
    target: Robot | Example | str | Path,
    *,
    grid: Mapping[str, Any] | None = None,
    designs: Mapping[str, Any] | None = None,
    base_pose: Any = None,
    out: str | Path | None = None,
    client: Any = None,
    scheduler: str | None = None,
    block_points: int | None = None,
    progress: bool = False,
    explain: bool = False,
    points: Mapping[str, Any] | None = None,
    samples: int | None = None,
    seed: int = 0,
    **options: Any,
) -> Any:
    """Solve inverse statics over a grid of poses and designs (see the
    module docstring).

    Parameters
    ----------
    target : Robot, Example or path
        A robot (then `base_pose` is needed), an example, or a robot file.
    grid : mapping of str to values, optional
        Pose axes, each an offset from the base pose:
        ``{"v2.y": np.linspace(-0.05, 0.05, 41)}`` (SI) or
        ``{"v2.y": "-5cm:5cm:41"}``.
    designs : mapping of str to values, optional
        Design axes: ``{"S*.stiffness": [400, 800, 1200]}``, ``{"v1.mass":
        "1:3:5"}``, ``{"v5.tip.load_y": "-2N:2N:5"}`` (an extra force on a
        node, N).
    base_pose : array-like, shape (num_bodies, 3|6), optional
        The pose the grid varies (default: the example's first pose).
    out : path, optional
        A folder: the result streams into ``out/sweep.zarr`` block by block
        and an interrupted sweep resumes there. Default: in memory.
    client : dask.distributed.Client, optional
        Run the blocks on this cluster. Default: the local machine's cores.
    scheduler : str, optional
        A scheduler's address (``tcp://host:8786``) to connect to instead.
    block_points : int, optional
        Points per task (default: about four tasks per core, at most
        :data:`BLOCK_POINTS`).
    progress : bool, optional
        A progress bar on stderr.
    points : mapping of str to values, optional
        Pose offsets as a list of points instead of a grid: every axis the
        same length N (``{"v2.y": [...], "v2.angle": [...]}``). The result's
        pose dimension is then ``point``, with each axis a coordinate on it.
    samples : int, optional
        N random points, uniform within each `grid` axis's range (instead of
        the grid), from `seed`.
    explain : bool, optional
        Also say why each infeasible point is (variables
        ``infeasible_kind`` and ``relaxed_cable``: the kind, see
        :data:`KIND_CODES`, and the first cable of one smallest relaxation),
        at the cost of one more solve of each. Default: detection only.
    **options
        For :func:`tiso.solve_trajectory` (over the example's options).

    Returns
    -------
    xarray.Dataset
        Dimensions: the design axes, the pose axes, and ``cable``. Variables:
        ``status`` (int8: 0 optimal, 1 infeasible, 2 invalid, 3 solver
        error), ``max_tension`` (N) and ``max_tension_cable`` (index into
        ``cable``), ``bound`` (int8 per cable: 0 none, -1 min force density,
        1 min rest length, 2 max tension), ``lower_margin`` and
        ``upper_margin`` (N per cable: tension above its lower bound, below
        its upper; inf where none). With `out`, ``attrs["points_resumed"]``
        counts the points an earlier run had already solved (0 for a new
        sweep).
    """
    _dependencies()
    ex = _example(target, base_pose)
    robot = ex.robot
    pose_axes = _axes(robot, grid, "grid")
    design_axes = _axes(robot, designs, "designs")
    for ax in pose_axes:
        if ax.kind != "pose":
            raise ModelError(
                f"grid (--grid): {ax.name!r} is a design parameter: give it in"
                " designs (--design)"
            )
    for ax in design_axes:
        if ax.kind != "design":
            raise ModelError(
                f"designs (--design): {ax.name!r} is a pose coordinate: give it in"
                " grid (--grid)"
            )
    if points is not None and (samples is not None or pose_axes):
        raise ModelError("give `points`, or a `grid` (with `samples` or not), not both")
    # (before `samples` or `points` merge their axes into one, "point")
    given = [] if points is None else _axes(robot, points, "points")
    check_axes(robot, [*pose_axes, *given, *design_axes])
    if samples is not None:
        if isinstance(samples, bool) or not isinstance(samples, int) or samples < 1:
            raise ModelError(f"`samples` must be a whole number >= 1, got {samples!r}")
        if not pose_axes:
            raise ModelError(
                "`samples` draws within the `grid` axes' ranges: give `grid`"
            )
        rng = np.random.default_rng(seed)
        pose_axes = [_point_axis(pose_axes, np.column_stack([
            rng.uniform(a.values.min(), a.values.max(), samples) for a in pose_axes
        ]))]  # fmt: skip
    elif points is not None:
        if any(a.kind != "pose" for a in given):
            raise ModelError(
                "`points` are pose offsets (BODY.COORD); designs go in `designs`"
            )
        sizes = {a.values.size for a in given}
        if len(sizes) != 1:
            raise ModelError(
                f"every `points` axis must have the same length, got {sorted(sizes)}"
            )
        pose_axes = [_point_axis(given, np.column_stack([a.values for a in given]))]
    if not pose_axes and not design_axes:
        raise ModelError("a sweep needs at least one axis (`grid` or `designs`)")
    total = int(np.prod([a.values.size for a in (*pose_axes, *design_axes)]))
    if block_points is None:  # (about 4 tasks per core, at most BLOCK_POINTS each)
        block_points = min(BLOCK_POINTS, max(256, -(-total // (4 * usable_cores()))))
    if (
        isinstance(block_points, bool)
        or not isinstance(block_points, int)
        or block_points < 1
    ):
        raise ModelError(
            f"`block_points` must be a whole number >= 1, got {block_points!r}"
        )
    opts = {**ex.options, **options, **({"explain": True} if explain else {})}
    base = np.array(ex.poses[0] if base_pose is None else base_pose, dtype=float)
    if base.shape != (robot.num_bodies, robot.pose_size):
        raise ModelError(
            f"`base_pose` must be pose vectors, shape ({robot.num_bodies},"
            f" {robot.pose_size}), got {base.shape}"
        )
    shape = tuple(a.values.size for a in (*design_axes, *pose_axes))
    # blocks over (designs..., poses...): a task solves one design block
    # times one pose block
    blocks = _blocks(shape, block_points)
    nd = len(design_axes)

    def split(b: tuple[slice, ...]) -> tuple[slice, ...]:
        return (*b[nd:], *b[:nd])  # (pose slices first, as _block_result takes them)

    template = _template(robot, pose_axes, design_axes, opts)
    if client is None and scheduler is not None:
        client = _connect(scheduler)
    if out is None:
        results = _run(
            client,
            robot,
            base,
            pose_axes,
            design_axes,
            [split(b) for b in blocks],
            opts,
            progress,
        )
        ds = template.copy()
        for key in ds.data_vars:
            ds[key] = ds[key].copy(data=np.array(ds[key].values))
        for b, res in zip(blocks, results, strict=True):
            for key, arr in res.items():
                ds[key][b] = arr
        return ds
    return _run_to_zarr(
        client,
        robot,
        base,
        pose_axes,
        design_axes,
        blocks,
        split,
        opts,
        template,
        Path(out),
        progress,
        _block_sizes(shape, block_points),
    )


def _dependencies() -> None:
    """ModelError, saying what to install, where the sweep stack is missing."""
    try:
        import dask  # noqa: F401
        import xarray  # noqa: F401
        import zarr  # noqa: F401
    except ImportError as err:
        raise ModelError(
            f"sweeps need dask, xarray and zarr ({err.name} is missing): pip install"
            ' "tiso[sweep]"'
        ) from None


def _example(target: Any, base_pose: Any) -> Example:
    if isinstance(target, Example):
        return target
    if isinstance(target, Robot):
        if base_pose is None:
            raise ModelError(
                "a sweep of a Robot needs `base_pose` (or give an Example)"
            )
        pose = np.array(base_pose, dtype=float)
        return Example(target.name or "robot", "", target, pose[None])
    if isinstance(target, str | Path):
        from .files import load

        return load(target)
    raise ModelError(
        f"`target` must be a Robot, an Example or a robot file, got {target!r}"
    )


def _template(
    robot: Robot,
    pose_axes: Sequence[Axis],
    design_axes: Sequence[Axis],
    options: Mapping[str, Any],
) -> Any:
    """The result's Dataset, filled with its 'not solved' values."""
    import xarray as xr

    dims = [a.name for a in (*design_axes, *pose_axes)]
    shape = tuple(a.values.size for a in (*design_axes, *pose_axes))
    s = robot.num_cables
    coords: dict[str, Any] = {
        a.name: (a.name, a.values, {"units": a.unit, "kind": a.kind, **({"meaning": "offset from the base pose"} if a.kind == "pose" else {})})
        for a in (*design_axes, *pose_axes)
    }  # fmt: skip
    for a in pose_axes:
        if a.target[0] == "points":  # (each listed axis a coordinate on `point`)
            for j, (name, unit) in enumerate(
                zip(a.target[3], a.target[4], strict=True)
            ):
                coords[name] = (
                    "point",
                    a.target[2][:, j],
                    {
                        "units": unit,
                        "kind": "pose",
                        "meaning": "offset from the base pose",
                    },
                )
    coords["cable"] = ("cable", np.array(robot.cable_names, dtype=str))
    data = {
        "status": ((*dims,), np.full(shape, -1, np.int8), {"codes": json.dumps(STATUS_CODES), "not solved": -1}),
        "max_tension": ((*dims,), np.full(shape, np.nan), {"units": "N"}),
        "max_tension_cable": ((*dims,), np.full(shape, -1, np.int16), {"meaning": "index into cable, -1 where not solved"}),
        "bound": ((*dims, "cable"), np.zeros((*shape, s), np.int8), {"codes": json.dumps(BOUND_CODES)}),
        "lower_margin": ((*dims, "cable"), np.full((*shape, s), np.nan, np.float32), {"units": "N", "meaning": "tension minus its lower bound c l"}),
        "upper_margin": ((*dims, "cable"), np.full((*shape, s), np.nan, np.float32), {"units": "N", "meaning": "upper bound (tension limit, kappa (l - u_min)) minus tension; inf where none"}),
    }  # fmt: skip
    if options.get("explain"):
        data["infeasible_kind"] = (
            (*dims,),
            np.zeros(shape, np.int8),
            {"codes": json.dumps(KIND_CODES), "other": 6},
        )
        data["relaxed_cable"] = (
            (*dims,), np.full(shape, -1, np.int16),
            {"meaning": "index into cable of the first cable of one smallest relaxation; -1 none"},
        )  # fmt: skip
    attrs = {
        "robot": robot.name,
        "tiso": "sweep",
        "options": json.dumps(
            {
                k: v
                for k, v in options.items()
                if isinstance(v, int | float | str | bool | type(None))
            }
        ),
    }
    return xr.Dataset(data, coords=coords, attrs=attrs)


def _connect(address: str) -> Any:
    try:
        Client = _attr("distributed", "Client")
    except ImportError:
        raise ModelError(
            '--scheduler needs dask.distributed: pip install "tiso[sweep]"'
        ) from None
    try:
        return Client(address, timeout="5s")
    except (OSError, TimeoutError) as err:
        raise ModelError(
            f"--scheduler {address!r} cannot be reached within 5 s ({err})"
        ) from None


def _run(
    client: Any,
    robot: Robot,
    base: FloatArray,
    pose_axes: Sequence[Axis],
    design_axes: Sequence[Axis],
    blocks: list[tuple[slice, ...]],
    options: Mapping[str, Any],
    progress: bool,
) -> list[dict[str, np.ndarray]]:
    """Each block's result, computed as Dask tasks (locally: processes)."""
    tasks = [
        _block_task(robot, base, pose_axes, design_axes, b, options) for b in blocks
    ]
    return _compute(client, tasks, progress)


def _block_task(
    robot: Robot, base: FloatArray, pose_axes: Sequence[Axis],
    design_axes: Sequence[Axis], block: tuple[slice, ...], options: Mapping[str, Any],
) -> Any:  # fmt: skip
    """The Dask task of one block's result (:func:`_block_result`)."""
    dask = import_dask()
    return dask.delayed(_block_result, pure=True)(
        robot, base, pose_axes, design_axes, block, dict(options)
    )


def _run_to_zarr(
    client: Any,
    robot: Robot,
    base: FloatArray,
    pose_axes: Sequence[Axis],
    design_axes: Sequence[Axis],
    blocks: list[tuple[slice, ...]],
    split: Any,
    options: Mapping[str, Any],
    template: Any,
    out: Path,
    progress: bool,
    sizes: tuple[int, ...],
) -> Any:
    """Stream the blocks into out/sweep.zarr, each written by its task and
    marked done; blocks already done (an earlier, interrupted run of the
    same sweep) are not solved again."""

    out.mkdir(parents=True, exist_ok=True)
    store = out / "sweep.zarr"
    key = _spec_key(template, sizes)
    done = _done_blocks(store, key, len(blocks))
    if done is None:  # a new sweep: the store's layout and 'not solved' values
        template.attrs["spec"] = key
        template.attrs["blocks"] = json.dumps(
            [[[sl.start, sl.stop] for sl in b] for b in blocks]
        )
        encoding = {
            k: {"chunks": sizes + template[k].shape[len(sizes) :]}
            for k in template.data_vars
        }
        # (its layout consolidated, so that xr.open_zarr reads it without a
        # warning; the blocks write data only, which leaves that as it is)
        template.to_zarr(
            store, mode="w", consolidated=True, zarr_format=2, encoding=encoding
        )
        shutil.rmtree(_marks(store), ignore_errors=True)
        done = np.zeros(len(blocks), dtype=bool)
    todo = [i for i in range(len(blocks)) if not done[i]]
    dims = [a.name for a in (*design_axes, *pose_axes)]
    dask = import_dask()
    tasks = [
        dask.delayed(_write_block, pure=False)(
            str(store), dims, blocks[i], i,
            _block_task(robot, base, pose_axes, design_axes, split(blocks[i]), options),
        )
        for i in todo
    ]  # fmt: skip
    if tasks:
        _compute(client, tasks, progress)
    ds = open_sweep(out)
    ds.attrs["points_resumed"] = int(
        sum(
            math.prod(sl.stop - sl.start for sl in blocks[i])
            for i in np.flatnonzero(done)
        )
    )
    return ds


def _compute(client: Any, tasks: list[Any], progress: bool) -> list[Any]:
    """The tasks' results: on the cluster of `client`, else on this
    machine's cores (the one local engine)."""
    if client is None:
        return list(compute_locally(tasks, usable_cores(), progress=progress))
    futures = client.compute(tasks)
    if progress:
        _attr("distributed", "progress")(futures)
    return list(client.gather(futures))


def _attr(module: str, name: str) -> Any:
    """An attribute of an optional dependency, imported when first used."""
    import importlib

    return getattr(importlib.import_module(module), name)


def _spec_key(template: Any, sizes: tuple[int, ...]) -> str:
    """What identifies a sweep: its axes, cables, options and blocks."""
    parts = {
        "blocks": list(sizes),
        "axes": {
            k: template[k].values.tolist() for k in template.coords if k != "cable"
        },
        "cables": template["cable"].values.tolist(),
        "options": template.attrs.get("options", ""),
        "robot": template.attrs.get("robot", ""),
    }
    return json.dumps(parts, sort_keys=True)


def _done_blocks(store: Path, key: str, n: int) -> np.ndarray | None:
    """Which blocks an earlier run of the same sweep finished, or None
    (no store, or another sweep's: started afresh)."""
    if not store.exists():
        return None
    import zarr

    try:
        group = zarr.open_group(str(store), mode="r")
    except Exception:  # (not a store: written over)
        return None
    if group.attrs.get("spec") != key:
        return None
    marks = _marks(store)
    return np.array([(marks / f"{i}").exists() for i in range(n)], dtype=bool)


def _marks(store: Path) -> Path:
    """The folder of the finished blocks' marks, beside the store."""
    return store.with_name(store.name + ".done")


def _write_block(
    store: str,
    dims: list[str],
    block: tuple[slice, ...],
    i: int,
    result: dict[str, np.ndarray],
) -> int:
    """A task's last step: its block into the store, then its mark."""
    import xarray as xr

    data = {
        k: ((*dims, "cable") if v.ndim > len(dims) else tuple(dims), v)
        for k, v in result.items()
    }
    region = {d: sl for d, sl in zip(dims, block, strict=True)}
    xr.Dataset(data).to_zarr(store, region=region, consolidated=False, zarr_format=2)
    marks = _marks(Path(store))
    marks.mkdir(exist_ok=True)
    (marks / f"{i}").touch()
    return i


def open_sweep(folder: str | Path) -> Any:
    """The sweep in `folder` (``folder/sweep.zarr``), as an xarray.Dataset
    read lazily from disk."""
    _dependencies()
    import xarray as xr

    store = Path(folder) / "sweep.zarr"
    if not store.exists():
        raise ModelError(f"{folder}: no sweep.zarr (write one with tiso sweep --out)")
    return xr.open_zarr(store, consolidated=False)


def _at(ds: Any, dim: str, i: int) -> str:
    """'name = value unit' of index i on `dim` (a point: its coordinates)."""
    names = (
        [c for c in ds.coords if c != dim and ds[c].dims == (dim,)]
        if dim == "point"
        else [dim]
    )
    return ", ".join(axis_at(ds, n, i, digits=6) for n in names)


def summary(ds: Any) -> list[str]:
    """The answers people ask of a sweep, as lines: feasible fraction, the
    largest tension and where, and per design the feasible fraction."""
    status = np.asarray(ds["status"].values)
    solved = status == 0
    n = status.size
    lines = [f"feasible: {int(solved.sum())} of {n} points ({solved.mean():.1%})"]
    unsolved = int((status < 0).sum())
    if unsolved:
        lines.append(f"not solved yet: {unsolved} points (resume the sweep)")
    if solved.any():
        tmax = np.asarray(ds["max_tension"].values)
        flat = int(np.nanargmax(np.where(solved, tmax, -np.inf)))
        at = np.unravel_index(flat, status.shape)
        where = ", ".join(
            _at(ds, d, int(i)) for d, i in zip(ds["status"].dims, at, strict=True)
        )
        cable = str(ds["cable"].values[int(ds["max_tension_cable"].values[at])])
        lines.append(f"largest tension: {tmax[at]:.4g} N (cable {cable}) at {where}")
    if "infeasible_kind" in ds and (status == 1).any():
        kinds = np.asarray(ds["infeasible_kind"].values)[status == 1]
        names = {v: k for k, v in KIND_CODES.items()}
        counts = ", ".join(
            f"{names.get(int(k), 'other')} {int((kinds == k).sum())}"
            for k in np.unique(kinds)
            if k > 0
        )
        lines.append(f"why infeasible: {counts}")
    design_dims = [d for d in ds["status"].dims if ds[d].attrs.get("kind") == "design"]
    if design_dims:
        pose_dims = [d for d in ds["status"].dims if d not in design_dims]
        frac = (
            (ds["status"] == 0).mean(dim=pose_dims)
            if pose_dims
            else (ds["status"] == 0) * 1.0
        )
        best = np.unravel_index(int(np.argmax(frac.values)), frac.shape)
        label = ", ".join(
            axis_at(ds, d, int(i), digits=6)
            for d, i in zip(frac.dims, best, strict=True)
        )
        lines.append(
            f"largest feasible region: {float(frac.values[best]):.1%} of the poses, at {label}"
        )
    return lines
