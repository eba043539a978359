"""Pictures of robots, their cable tensions and their motions (matplotlib).

matplotlib is imported inside the functions, so ``import tiso`` does not
import it and never selects a backend. ``plot_*`` functions draw into the
Axes they are given (a new figure is made when `ax` is None) and return it;
nothing here calls ``plt.show()``. Functions that write files make their own
figures without pyplot and write atomically.

Every artist that stands for a part of the robot has a ``gid``, so a picture
can be inspected: ``"cable:<name>"`` and ``"bar:<i>"`` for the lines,
``"nodes"``, ``"anchored_nodes"`` and ``"pinned_nodes"`` for the node
markers, ``"node_label:<i>"`` and ``"cable_label:<name>"`` for the labels.

Examples
--------
>>> import tiso
>>> from tiso.plot import plot_robot
>>> ex = tiso.load_example("spine2d-bending")
>>> traj = ex.solve()
>>> ax = plot_robot(ex.robot, traj.solutions[-1])
>>> len(ax.lines) == ex.robot.num_cables + ex.robot.num_bars
True
>>> import matplotlib.pyplot as plt
>>> plt.close(ax.figure)
"""

from __future__ import annotations

import os
import shutil
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ._atomic import write_atomic_with
from ._typing import FloatArray
from .exceptions import ModelError, listed
from .model import Robot
from .style import (
    BOUND_CODES,
    BOUND_COLORS,
    BOUND_NAMES,
    BOUND_STYLES,
    FAILED_CODE,
    NO_TENSION,
    NODE_STYLES,
    SWEEP_FIGURES,
    axis_at,
    axis_title,
    axis_values,
    cable_sets,
    cable_styles,
    sweep_field,
    sweep_plane,
    sweep_range,
)

__all__ = [
    "BOUND_CODES",
    "animate",
    "cable_sets",
    "paper_figures",
    "plot_active_bounds",
    "plot_robot",
    "plot_tensions",
]

_QUANTITIES = {
    "tensions": "tension (N)",
    "force_densities": "force density (N/m)",
    "rest_lengths": "rest length (m)",
    "retractions": "retraction (m)",
}
#: points between a 3D axis's label and its tick labels (matplotlib's 4 overlaps)
_LABEL_PAD_3D = 16.0
_CABLE_RED = "tab:red"
_FRAME_SIZE = (6.4, 4.8)


# --------------------------------------------------------------------- helpers
def _rgba(color: Any) -> tuple[float, float, float, float]:
    from matplotlib.colors import to_rgba

    r, g, b, a = to_rgba(color)
    return (r, g, b, a)


def _check_coordinates(robot: Robot, X: Any, what: str) -> FloatArray:
    try:
        arr = np.asarray(X, dtype=float)
    except (TypeError, ValueError) as err:
        raise ModelError(f"`{what}` must be numbers, got {type(X).__name__}") from err
    want = (robot.num_nodes, robot.dimension)
    if arr.shape != want:
        raise ModelError(f"`{what}` must have shape {want}, got {arr.shape}")
    return arr


def _coordinates_or_pose(robot: Robot, X: Any) -> FloatArray:
    """Node coordinates (n, d) as given, or those of a pose of the bodies."""
    want = (robot.num_nodes, robot.dimension)
    arr: Any = None
    if not isinstance(X, Mapping):
        try:
            arr = np.asarray(X, dtype=float)
        except (TypeError, ValueError):
            arr = None
    if arr is not None and arr.shape == want:
        return _check_coordinates(robot, arr, "coordinates")
    try:
        return robot.node_coordinates(X)  # a pose: vectors, transforms or a mapping
    except ModelError as err:
        got = f"shape {arr.shape}" if arr is not None else type(X).__name__
        raise ModelError(
            "`coordinates_or_solution` must be node coordinates in m, shape"
            f" {want}, a pose of the {robot.num_bodies} bodies (shape"
            f" ({robot.num_bodies}, {robot.pose_size}), or as Robot.check_poses"
            " takes it), or a solution (from tiso.solve_inverse_statics, or"
            f" traj.solutions[t]); got {got} ({err})"
        ) from None


def _check_per_cable(robot: Robot, values: Any, what: str) -> FloatArray:
    try:
        arr = np.asarray(values, dtype=float)
    except (TypeError, ValueError) as err:
        raise ModelError(f"`{what}` must be numbers, got {values!r}") from err
    if arr.shape != (robot.num_cables,):
        raise ModelError(
            f"`{what}` must have shape ({robot.num_cables},), got {arr.shape}"
        )
    return arr


def _check_bounds(robot: Robot, active_bounds: Any) -> tuple[str, ...]:
    if active_bounds is None:
        return ("",) * robot.num_cables
    if isinstance(active_bounds, str):
        raise ModelError(
            f"`active_bounds` must be a sequence of one entry per cable, got {active_bounds!r}"
        )
    out = tuple("" if a is None else a for a in active_bounds)
    if len(out) != robot.num_cables:
        raise ModelError(
            f"`active_bounds` must have {robot.num_cables} entries (one per cable),"
            f" got {len(out)}"
        )
    for i, a in enumerate(out):
        if a not in BOUND_CODES:
            raise ModelError(
                f"active_bounds[{i}] must be one of {sorted(BOUND_CODES)}, got {a!r}"
            )
    return out


def _check_traj(robot: Robot, traj: Any) -> None:
    names = getattr(traj, "cable_names", None)
    if names is None or not hasattr(traj, "tensions"):
        raise ModelError(
            f"`traj` must be a tiso.TrajectorySolution, got {type(traj).__name__}"
        )
    if tuple(names) != robot.cable_names:
        raise ModelError(
            "`traj` does not belong to `robot`: its cables are"
            f" {listed(names, 4)}, the robot's {listed(robot.cable_names, 4)}"
        )


def _new_axes(dimension: int) -> Any:
    import matplotlib.pyplot as plt

    fig = plt.figure()
    return fig.add_subplot(projection="3d" if dimension == 3 else None)


def _check_axes(ax: Any, dimension: int) -> Any:
    if ax is None:
        return _new_axes(dimension)
    is_3d = getattr(ax, "name", "") == "3d"
    if dimension == 3 and not is_3d:
        raise ModelError(
            "a 3D robot needs a 3D Axes (e.g. fig.add_subplot(projection='3d')),"
            f" got a {getattr(ax, 'name', type(ax).__name__)!r} Axes"
        )
    if dimension == 2 and is_3d:
        raise ModelError("a 2D robot needs a 2D Axes, got a 3D Axes")
    return ax


def _draw_robot(
    ax: Any,
    robot: Robot,
    X: FloatArray,
    cable_colors: Sequence[Any],
    *,
    active_bounds: Sequence[str] | None = None,
    labels: bool = False,
    label_cables: Sequence[int] | None = None,
    bar_color: Any = "k",
    node_color: Any = NODE_STYLES["nodes"][1],
    markers: bool = True,
    gid_prefix: str = "",
    zorder: float = 2.0,
) -> None:
    """Draw bars, cables and nodes of one pose into `ax` (no legend or colorbar)."""
    d = robot.dimension
    bounds = active_bounds if active_bounds is not None else ("",) * robot.num_cables
    lw_bar = 3.0 if d == 2 else 2.5
    for i, (j, k) in enumerate(robot.bar_nodes):
        pts = X[[j, k]].T
        ax.plot(
            *pts,
            color=bar_color,
            linewidth=lw_bar,
            solid_capstyle="round",
            zorder=zorder,
            gid=f"{gid_prefix}bar:{i}",
        )
    for i, (j, k) in enumerate(robot.cable_nodes):
        a, b = X[j], X[k]
        pts = np.array([a, 0.5 * (a + b), b]).T
        style, marker = BOUND_STYLES[bounds[i]]
        ax.plot(
            *pts,
            color=cable_colors[i],
            linestyle=style,
            linewidth=1.6,
            marker=marker or None,
            markevery=[1],
            markersize=6,
            markerfacecolor="white" if marker == "o" else cable_colors[i],
            zorder=zorder + 1,
            gid=f"{gid_prefix}cable:{robot.cable_names[i]}",
        )
    if not markers:
        return
    kw: dict[str, Any] = {"depthshade": False} if d == 3 else {}
    ax.scatter(
        *X.T,
        s=18,
        color=node_color,
        edgecolors="k",
        linewidths=0.5,
        zorder=zorder + 2,
        gid=f"{gid_prefix}nodes",
        **kw,
    )
    special = (
        (np.flatnonzero(~robot.free_nodes), "anchored_nodes"),
        (np.asarray(robot.pinned_nodes, dtype=int), "pinned_nodes"),
    )
    for nodes, gid in special:
        marker, color = NODE_STYLES[gid]
        if gid == "anchored_nodes":  # a pinned node is drawn as pinned
            nodes = np.setdiff1d(nodes, robot.pinned_nodes)
        if nodes.size:
            ax.scatter(
                *X[nodes].T,
                s=50,
                marker=marker,
                color=color,
                edgecolors="k",
                linewidths=0.6,
                zorder=zorder + 3,
                gid=f"{gid_prefix}{gid}",
                **kw,
            )
    if labels:
        span = float(np.ptp(X, axis=0).max()) or 1.0
        off = np.full(d, 0.015 * span)
        for j in range(robot.num_nodes):
            ax.text(
                *(X[j] + off),
                str(j),
                fontsize=8,
                color="k",
                zorder=zorder + 4,
                gid=f"{gid_prefix}node_label:{j}",
            )
        which = range(robot.num_cables) if label_cables is None else label_cables
        for i in which:
            j, k = robot.cable_nodes[i]
            mid = 0.5 * (X[j] + X[k]) + off
            ax.text(
                *mid,
                robot.cable_names[i],
                fontsize=8,
                color=_rgba(cable_colors[i])[:3],
                zorder=zorder + 4,
                gid=f"{gid_prefix}cable_label:{robot.cable_names[i]}",
            )


def _finish_axes(ax: Any, dimension: int) -> None:
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    if dimension == 3:
        from matplotlib.ticker import MaxNLocator

        ax.set_zlabel("z (m)")
        ax.set_aspect("equal")
        for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
            axis.set_major_locator(MaxNLocator(nbins=4))
            axis.labelpad = _LABEL_PAD_3D  # clear of the tick labels
    else:
        ax.set_aspect("equal", adjustable="datalim")


def _legend_handles(
    robot: Robot, bounds: Sequence[str], *, with_nodes: bool = True
) -> list[Any]:
    from matplotlib.lines import Line2D

    handles: list[Any] = []
    for kind in ("min_force_density", "min_rest_length", "max_tension"):
        if kind in bounds:
            style, marker = BOUND_STYLES[kind]
            handles.append(
                Line2D(
                    [],
                    [],
                    color="0.3",
                    linestyle=style,
                    marker=marker or None,
                    markerfacecolor="white" if marker == "o" else "0.3",
                    label=BOUND_NAMES[kind],
                )
            )
    anchored = np.setdiff1d(np.flatnonzero(~robot.free_nodes), robot.pinned_nodes)
    for gid, present, label in (
        ("anchored_nodes", anchored.size > 0, "anchored node"),
        ("pinned_nodes", robot.pinned_nodes.size > 0, "pinned node"),
    ):
        if with_nodes and present:
            marker, color = NODE_STYLES[gid]
            handles.append(
                Line2D(
                    [],
                    [],
                    linestyle="",
                    marker=marker,
                    color=color,
                    markeredgecolor="k",
                    label=label,
                )
            )
    return handles


def _tension_colors(
    tensions: FloatArray, norm: Any, cmap: Any
) -> list[tuple[float, float, float, float]]:
    """Colour of every cable: its tension on `cmap`, grey where NaN."""
    return [_rgba(cmap(norm(F))) if np.isfinite(F) else NO_TENSION for F in tensions]


def _tension_norm(values: ArrayLike, vmax: float | None = None) -> Any:
    from matplotlib.colors import Normalize

    if vmax is not None:
        return Normalize(vmin=0.0, vmax=vmax)
    arr = np.asarray(values, dtype=float)
    top = float(np.nanmax(arr)) if np.isfinite(arr).any() else 0.0
    return Normalize(vmin=0.0, vmax=top if top > 0 else 1.0)


def _check_vmax(vmax: Any) -> float | None:
    if vmax is None:
        return None
    if (
        isinstance(vmax, bool)
        or not isinstance(vmax, int | float | np.floating | np.integer)
        or not np.isfinite(vmax)
        or vmax <= 0
    ):
        raise ModelError(f"`vmax` must be a tension > 0 in N, got {vmax!r}")
    return float(vmax)


# ------------------------------------------------------------------ plot_robot
def plot_robot(
    robot: Robot,
    coordinates_or_solution: Any,
    *,
    tensions: ArrayLike | None = None,
    active_bounds: Sequence[str] | None = None,
    ax: Any = None,
    labels: bool = False,
    cmap: Any = "viridis",
    colorbar: bool = True,
    title: str | None = None,
    vmax: float | None = None,
) -> Any:
    """Draw one pose of a robot: bars, nodes and cables coloured by tension.

    Bars are thick black lines and nodes blue dots; nodes of anchored bodies
    get a green square and pinned nodes (feet) an orange diamond
    (:data:`NODE_STYLES`, as in the HTML report). With
    tensions, each cable's colour is its tension on `cmap` from 0 to the
    largest tension (a colorbar labelled "tension (N)" shows the scale);
    without, cables are red. A cable at a bound is drawn dashed (minimum
    force density), dotted with a hollow circle at its middle (minimum rest
    length) or dash-dotted with a cross (maximum tension), and the legend
    names each kind present.

    Parameters
    ----------
    robot : Robot
    coordinates_or_solution : array-like, shape (n, d), a pose, or StaticsSolution
        Node coordinates in m; a pose of the bodies (shape (bodies, 3|6),
        transforms or a mapping, as :meth:`Robot.check_poses` takes it),
        drawn without tensions unless `tensions` is given; or a solution
        whose problem's coordinates, tensions and active bounds are drawn.
    tensions : array-like, shape (s,), optional
        Cable tensions in N (NaN draws a cable grey). Taken from the
        solution when one is given and this is None.
    active_bounds : sequence of str, length s, optional
        Per cable "", "min_force_density", "min_rest_length" or
        "max_tension". Taken from the solution when one is given.
    ax : matplotlib Axes, optional
        Where to draw; a 3D robot needs a 3D Axes. A new figure when None.
    labels : bool, optional
        Write node numbers (0-based global indices) and cable names.
    cmap : str or Colormap, optional
        Colormap of the tensions (default "viridis").
    colorbar : bool, optional
        Add a colorbar when tensions are drawn (default True).
    title : str, optional
    vmax : float, optional
        The tension in N at the top of the colour scale (default: the
        largest tension drawn). Give several plots the same `vmax` (and
        ``colorbar=False`` but one) so that one colour means one tension in
        all of them.

    Returns
    -------
    matplotlib Axes

    Raises
    ------
    ModelError
        If the coordinates, tensions or bounds do not fit the robot, or a
        3D robot is given a 2D Axes.
    """
    import matplotlib
    from matplotlib.cm import ScalarMappable

    d = robot.dimension
    problem = getattr(coordinates_or_solution, "problem", None)
    if problem is not None and hasattr(coordinates_or_solution, "tensions"):
        if problem.coordinates is None:
            raise ModelError("the solution's problem has no node coordinates to draw")
        X = _check_coordinates(robot, problem.coordinates, "solution coordinates")
        if tensions is None:
            tensions = coordinates_or_solution.tensions
        if active_bounds is None:
            active_bounds = coordinates_or_solution.active_bounds
    else:
        X = _coordinates_or_pose(robot, coordinates_or_solution)
    F = None if tensions is None else _check_per_cable(robot, tensions, "tensions")
    bounds = _check_bounds(robot, active_bounds)
    ax = _check_axes(ax, d)
    cm = matplotlib.colormaps[cmap] if isinstance(cmap, str) else cmap
    norm = _tension_norm(F if F is not None else [0.0], _check_vmax(vmax))
    colors: list[Any] = (
        [_CABLE_RED] * robot.num_cables if F is None else _tension_colors(F, norm, cm)
    )
    _draw_robot(ax, robot, X, colors, active_bounds=bounds, labels=labels)
    _finish_axes(ax, d)
    handles = _legend_handles(robot, bounds)
    if handles:
        ax.legend(handles=handles, loc="best", fontsize="small")
    if F is not None and colorbar:
        sm = ScalarMappable(norm=norm, cmap=cm)
        ax.figure.colorbar(
            sm, ax=ax, label="tension (N)", shrink=0.8, pad=0.15 if d == 3 else 0.05
        )
    if title is not None:
        ax.set_title(title)
    return ax


# ---------------------------------------------------------------- plot_tensions
def _quantity(
    traj: Any, quantity: str, calibration_lengths: ArrayLike | None
) -> FloatArray:
    if quantity not in _QUANTITIES:
        raise ModelError(
            f"`quantity` must be one of {', '.join(map(repr, _QUANTITIES))}, got {quantity!r}"
        )
    if quantity == "retractions":
        if calibration_lengths is None:
            raise ModelError(
                "quantity='retractions' needs `calibration_lengths` (cable lengths in m"
                " at the calibration pose, e.g. Example.calibration_lengths)"
            )
        values: FloatArray = traj.retractions(calibration_lengths)
        return values
    out: FloatArray = np.asarray(getattr(traj, quantity), dtype=float)
    return out


def plot_tensions(
    traj: Any,
    robot: Robot,
    *,
    quantity: str = "tensions",
    calibration_lengths: ArrayLike | None = None,
    ax: Any = None,
) -> Any:
    """Plot one quantity of every cable over the poses of a trajectory.

    As the paper's Figs. 4 and 5 (the original's plotCableTensions): the x
    axis is the pose index (0-based), each set of cables between the same
    two bodies has one colour (red, green, blue, magenta, ... in the order
    the sets first appear) and each cable within its set one marker. The
    legend, above the axes, has one row per set. Failed poses are shaded.

    Parameters
    ----------
    traj : TrajectorySolution
    robot : Robot
        The robot `traj` was solved for.
    quantity : {"tensions", "force_densities", "rest_lengths", "retractions"}
        What to plot, in N, N/m, m and m. Retractions (``l0 - u``, see
        :meth:`TrajectorySolution.retractions`) need `calibration_lengths`.
    calibration_lengths : array-like, shape (s,), optional
        Cable lengths at the calibration pose, in m.
    ax : matplotlib Axes, optional
        A new figure when None.

    Returns
    -------
    matplotlib Axes

    Raises
    ------
    ModelError
        For an unknown quantity, missing calibration lengths, or a
        trajectory of another robot.
    """
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    _check_traj(robot, traj)
    values = _quantity(traj, quantity, calibration_lengths)
    if ax is None:
        ax = plt.figure(figsize=(7.0, 4.5)).add_subplot()
    T = values.shape[0]
    x = np.arange(T)
    colors, markers, _ = cable_styles(robot)
    handles: dict[int, Any] = {}
    for i, name in enumerate(robot.cable_names):
        (line,) = ax.plot(
            x,
            values[:, i],
            color=colors[i],
            marker=markers[i],
            markersize=5,
            linewidth=0.8,
            alpha=0.85,
            label=name,
            gid=f"cable:{name}",
        )
        handles[i] = line
    for t in getattr(traj, "failed", []):
        ax.axvspan(t - 0.5, t + 0.5, color="0.88", zorder=0, gid=f"failed:{t}")
    sets = cable_sets(robot)
    sizes = {len(m) for _, m in sets}
    if len(sizes) == 1 and len(sets) > 1:
        # one row per set: the legend fills column by column
        width = sizes.pop()
        order = [sets[g][1][j] for j in range(width) for g in range(len(sets))]
        ncol = width
    else:
        order = list(range(robot.num_cables))
        ncol = min(robot.num_cables, 8)
    ax.legend(
        handles=[handles[i] for i in order],
        ncol=ncol,
        loc="lower center",
        bbox_to_anchor=(0.5, 1.01),
        fontsize="x-small",
        frameon=False,
        columnspacing=1.0,
        handletextpad=0.3,
        borderaxespad=0.0,
    )
    ax.set_xlabel("pose index")
    ax.set_ylabel(_QUANTITIES[quantity])
    ax.set_xlim(-0.5, T - 0.5)
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.grid(True, alpha=0.3)
    return ax


# ----------------------------------------------------------- plot_active_bounds
def plot_active_bounds(traj: Any, robot: Robot, *, ax: Any = None) -> Any:
    """Show which bound each cable is at in each pose, as a small image.

    Rows are cables (in robot order, first at the top) and columns poses
    (0-based). The image's values are the codes of :data:`BOUND_CODES`
    (0 none, 1 minimum force density, 2 minimum rest length, 3 maximum
    tension) and 4 for a pose that failed; its array has shape (s, T).

    Parameters
    ----------
    traj : TrajectorySolution
    robot : Robot
    ax : matplotlib Axes, optional
        A new figure when None.

    Returns
    -------
    matplotlib Axes
    """
    import matplotlib.pyplot as plt
    from matplotlib.colors import BoundaryNorm, ListedColormap
    from matplotlib.patches import Patch

    _check_traj(robot, traj)
    T, s = len(traj.active_bounds), robot.num_cables
    codes = np.zeros((s, T), dtype=int)
    failed = set(getattr(traj, "failed", []))
    for t, row in enumerate(traj.active_bounds):
        if t in failed:
            codes[:, t] = FAILED_CODE
            continue
        codes[:, t] = [BOUND_CODES[a] for a in row]
    if ax is None:
        ax = plt.figure(
            figsize=(max(4.0, 2.5 + 0.2 * T), max(3.0, 1 + 0.18 * s))
        ).add_subplot()
    cmap = ListedColormap(list(BOUND_COLORS))
    norm = BoundaryNorm(np.arange(-0.5, len(BOUND_COLORS)), cmap.N)
    ax.imshow(
        codes,
        cmap=cmap,
        norm=norm,
        aspect="auto",
        interpolation="nearest",
        gid="active_bounds",
    )
    ax.set_xticks(np.arange(T)[:: max(1, T // 20)])
    step = max(1, s // 40)
    ax.set_yticks(np.arange(s)[::step])
    ax.set_yticklabels(robot.cable_names[::step], fontsize="x-small")
    ax.set_xticks(np.arange(-0.5, T), minor=True)
    ax.set_yticks(np.arange(-0.5, s), minor=True)
    ax.grid(which="minor", color="white", linewidth=0.5)
    ax.tick_params(which="minor", length=0)
    ax.set_xlabel("pose index")
    ax.set_ylabel("cable")
    names = [BOUND_NAMES[k] for k in BOUND_CODES] + ["pose failed"]
    shown = list(range(len(BOUND_CODES))) + ([FAILED_CODE] if failed else [])
    ax.legend(
        handles=[
            Patch(facecolor=BOUND_COLORS[c], edgecolor="0.5", label=names[c])
            for c in shown
        ],
        loc="upper left",
        bbox_to_anchor=(1.01, 1.0),
        fontsize="small",
        frameon=False,
    )
    return ax


# ---------------------------------------------------------------------- files
def _atomic_write(path: Path, write: Callable[[str], None]) -> Path:
    """Call ``write(tmp)`` for a temporary file beside `path`, then move it there."""
    path.parent.mkdir(parents=True, exist_ok=True)
    return write_atomic_with(path, write)


def _save_figure(fig: Any, path: Path) -> Path:
    fmt = path.suffix.lstrip(".").lower()
    return _atomic_write(
        path, lambda tmp: fig.savefig(tmp, format=fmt, dpi=150, bbox_inches="tight")
    )


def _limits(coords: FloatArray) -> tuple[FloatArray, FloatArray]:
    flat = coords.reshape(-1, coords.shape[-1])
    flat = flat[np.isfinite(flat).all(axis=1)]
    if flat.size == 0:
        raise ModelError("the trajectory has no finite node coordinates to draw")
    lo, hi = flat.min(axis=0), flat.max(axis=0)
    pad = 0.05 * max(float((hi - lo).max()), 1e-9)
    return lo - pad, hi + pad


def _set_limits(ax: Any, lo: FloatArray, hi: FloatArray) -> None:
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    if lo.size == 3:
        ax.set_zlim(lo[2], hi[2])


def animate(
    robot: Robot,
    traj: Any,
    path: str | os.PathLike[str],
    *,
    fps: float = 10,
    dpi: float = 80,
) -> Path:
    """Write a trajectory as an animated GIF (or an MP4 with ffmpeg).

    Each frame is one pose, with cables coloured by tension on one colour
    scale for the whole trajectory (0 to the largest tension of any pose) and
    cables at a bound styled as in :func:`plot_robot`. A pose that failed is
    drawn with grey cables and its status in the title. Frames are 6.4 by
    4.8 inches, so ``512 x 384`` pixels at the default dpi of 80. The file is
    written to a temporary file in the same folder and then moved into
    place, so `path` is either the old file or the whole new one.

    Parameters
    ----------
    robot : Robot
    traj : TrajectorySolution
    path : str or path-like
        Ends in ``.gif`` (written with Pillow) or ``.mp4`` (needs ffmpeg).
    fps : float, optional
        Frames (poses) per second.
    dpi : float, optional
        Pixels per inch of the frames.

    Returns
    -------
    pathlib.Path

    Raises
    ------
    ModelError
        For another suffix, an MP4 without ffmpeg on the PATH, or a
        trajectory of another robot.
    """
    import matplotlib
    from matplotlib import animation
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.cm import ScalarMappable
    from matplotlib.figure import Figure

    out = Path(path)
    suffix = out.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise ModelError(f"`path` must end in .gif or .mp4, got {str(out)!r}")
    if suffix == ".mp4" and shutil.which("ffmpeg") is None:
        raise ModelError(
            "writing an .mp4 needs ffmpeg on the PATH, which was not found;"
            " install ffmpeg or write a .gif"
        )
    for what, value in (("fps", fps), ("dpi", dpi)):
        if not (isinstance(value, int | float) and np.isfinite(value) and value > 0):
            raise ModelError(f"`{what}` must be a positive number, got {value!r}")
    _check_traj(robot, traj)
    coords = np.asarray(traj.node_coordinates, dtype=float)
    if coords.shape[1:] != (robot.num_nodes, robot.dimension):
        raise ModelError(
            f"`traj.node_coordinates` must have shape (T, {robot.num_nodes},"
            f" {robot.dimension}), got {coords.shape}"
        )
    d, T = robot.dimension, coords.shape[0]
    lo, hi = _limits(coords)
    F_all = np.asarray(traj.tensions, dtype=float)
    norm = _tension_norm(F_all)
    cm = matplotlib.colormaps["viridis"]
    status = tuple(traj.status)

    fig = Figure(figsize=_FRAME_SIZE, dpi=dpi)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(projection="3d" if d == 3 else None)
    fig.colorbar(
        ScalarMappable(norm=norm, cmap=cm),
        ax=ax,
        label="tension (N)",
        shrink=0.8,
        pad=0.15 if d == 3 else 0.05,
    )

    # the axes (limits, labels, ticks) are the same in every frame: set once,
    # and each frame replaces only the robot, its legend and the title
    _set_limits(ax, lo, hi)
    _finish_axes(ax, d)
    if d == 2:
        ax.set_aspect("equal", adjustable="box")

    def frame(t: int) -> None:
        for artist in [*ax.lines, *ax.collections, *ax.texts]:
            artist.remove()
        legend = ax.get_legend()
        if legend is not None:
            legend.remove()
        ok = status[t] == "optimal"
        colors: list[Any] = (
            _tension_colors(F_all[t], norm, cm)
            if ok
            else [NO_TENSION] * robot.num_cables
        )
        bounds = traj.active_bounds[t] if ok else None
        _draw_robot(ax, robot, coords[t], colors, active_bounds=bounds)
        handles = _legend_handles(robot, bounds or (), with_nodes=False)
        if handles:
            ax.legend(handles=handles, loc="upper left", fontsize="x-small")
        ax.set_title(f"pose {t} of {T} (0–{T - 1})" + ("" if ok else f" ({status[t]})"))

    writers: Any = animation  # the stubs want an int fps; a float works
    writer = (
        writers.PillowWriter(fps=fps)
        if suffix == ".gif"
        else writers.FFMpegWriter(fps=fps)
    )

    def write(tmp: str) -> None:
        with writer.saving(fig, tmp, dpi):
            for t in range(T):
                frame(t)
                writer.grab_frame()

    return _atomic_write(out, write)


# --------------------------------------------------------------- paper figures
def paper_figures(out_dir: str | os.PathLike[str]) -> list[Path]:
    """Draw the paper's simulation figures from the built-in examples.

    Fig. 1: the quadruped (``quadruped-bending``) in its first (extension)
    and last (flexion) pose, cables coloured by tension on one scale.
    Fig. 2: the labelled two-vertebra spine (``spine2d-single``): blue
    nodes, black bars, red cables, node numbers and cable names.
    Fig. 3: the bending 2D spine (``spine2d-bending``), initial pose in grey
    and final pose with cables coloured by cable set, labelled in one set.
    Fig. 4 and Fig. 5: cable tensions over the motion of the 2D spine and
    of the quadruped (:func:`plot_tensions`).

    Parameters
    ----------
    out_dir : str or path-like
        Folder for the files (created if missing).

    Returns
    -------
    list of pathlib.Path
        ``fig1_quadruped_poses``, ``fig2_spine2d_labelled``,
        ``fig3_spine2d_bending``, ``fig4_spine2d_tensions`` and
        ``fig5_quadruped_tensions``, each as ``.png`` then ``.svg``.
    """
    import matplotlib
    from matplotlib.cm import ScalarMappable
    from matplotlib.figure import Figure

    from .robots import load_example

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths: list[Path] = []

    def save(fig: Any, stem: str) -> None:
        for ext in (".png", ".svg"):
            paths.append(_save_figure(fig, out / f"{stem}{ext}"))

    # Fig. 1: quadruped extension and flexion
    quad = load_example("quadruped-bending")
    qtraj = quad.solve()
    robot = quad.robot
    cm = matplotlib.colormaps["viridis"]
    ends = (0, qtraj.num_poses - 1)
    norm = _tension_norm(qtraj.tensions[list(ends)])
    fig = Figure(figsize=(6.4, 7.0), layout="constrained")
    axes = [fig.add_subplot(2, 1, k + 1, projection="3d") for k in range(2)]
    lo, hi = _limits(qtraj.node_coordinates[list(ends)])
    for ax, t, name in zip(axes, ends, ("extension", "flexion"), strict=True):
        _draw_robot(
            ax,
            robot,
            qtraj.node_coordinates[t],
            _tension_colors(qtraj.tensions[t], norm, cm),
            active_bounds=qtraj.active_bounds[t],
        )
        _set_limits(ax, lo, hi)
        _finish_axes(ax, 3)
        ax.view_init(elev=20, azim=-70)
        ax.set_title(f"{name} (pose {t})")
    axes[0].legend(
        handles=_legend_handles(
            robot, qtraj.active_bounds[0] + qtraj.active_bounds[-1]
        ),
        loc="upper left",
        fontsize="small",
    )
    fig.colorbar(
        ScalarMappable(norm=norm, cmap=cm),
        ax=axes,
        label="tension (N)",
        location="bottom",
        shrink=0.6,
        aspect=30,
    )
    save(fig, "fig1_quadruped_poses")

    # Fig. 2: the labelled two-vertebra spine
    single = load_example("spine2d-single")
    fig = Figure(figsize=(6.4, 4.0), layout="constrained")
    ax = fig.add_subplot()
    plot_robot(
        single.robot,
        single.robot.node_coordinates(single.poses[0]),
        ax=ax,
        labels=True,
        title="two-vertebra tensegrity spine",
    )
    save(fig, "fig2_spine2d_labelled")

    # Fig. 3: the bending 2D spine, initial pose grey
    bend = load_example("spine2d-bending")
    btraj = bend.solve()
    robot = bend.robot
    set_colors, _, _ = cable_styles(robot)
    fig = Figure(figsize=(6.4, 4.5), layout="constrained")
    ax = fig.add_subplot()
    first, last = 0, btraj.num_poses - 1
    grey = (0.7, 0.7, 0.7, 1.0)
    _draw_robot(
        ax,
        robot,
        btraj.node_coordinates[first],
        [grey] * robot.num_cables,
        bar_color=grey,
        node_color=grey,
        markers=True,
        gid_prefix="initial:",
        zorder=1.0,
    )
    _draw_robot(
        ax,
        robot,
        btraj.node_coordinates[last],
        set_colors,
        labels=True,
        label_cables=cable_sets(robot)[0][1],
        zorder=5.0,
    )
    _finish_axes(ax, 2)
    ax.legend(handles=_legend_handles(robot, ()), loc="upper left", fontsize="small")
    ax.set_title(f"bending 2D spine: pose {first} (grey) and pose {last}")
    save(fig, "fig3_spine2d_bending")

    # Fig. 4 and 5: tensions over the motions
    for traj, rob, stem in (
        (btraj, bend.robot, "fig4_spine2d_tensions"),
        (qtraj, quad.robot, "fig5_quadruped_tensions"),
    ):
        fig = Figure(figsize=(7.0, 4.8), layout="constrained")
        plot_tensions(traj, rob, ax=fig.add_subplot())
        save(fig, stem)
    return paths


def _panel_width(robot: Robot, traj: Any, shown: list[int]) -> float:
    """The width (in) of one panel of ``robot.png``: 6.4 for a 2D robot;
    for a 3D one, as wide as its box looks in matplotlib's default view
    (elevation 30 deg), between 3.6 and 6.4, so that a tall robot leaves
    no wide gap between its panels (its axes keep equal scales)."""
    if robot.dimension != 3:
        return 6.4
    X = np.asarray(traj.node_coordinates, dtype=float)[shown].reshape(-1, 3)
    sx, sy, sz = np.ptp(X, axis=0) if X.size else (1.0, 1.0, 1.0)
    across = 0.75 * (sx + sy)  # (the box's width on screen)
    tall = 0.87 * sz + 0.25 * (sx + sy)  # (its height: sides and top)
    ratio = across / tall if tall > 0 else 1.0
    return float(np.clip(4.2 * ratio + 1.2, 3.6, 6.4))


def _robot_figure(robot: Robot, traj: Any, *, title: str | None = None) -> Any:
    """The figure of ``robot.png``: the first solved pose and, for a
    trajectory, the last, cables coloured on one scale with one colour bar."""
    import matplotlib
    from matplotlib.cm import ScalarMappable
    from matplotlib.figure import Figure

    solved = [t for t, s in enumerate(traj.status) if s == "optimal"]
    shown = solved[:1] + (solved[-1:] if len(solved) > 1 else []) or [0]
    drawn = np.asarray(traj.tensions, dtype=float)[[t for t in shown if t in solved]]
    norm = _tension_norm(drawn)
    cmap = matplotlib.colormaps["viridis"]
    fig = Figure(
        figsize=(_panel_width(robot, traj, shown) * len(shown) + 1.0, 5.2),
        layout="constrained",
    )
    panels = []
    for k, t in enumerate(shown):
        ax = fig.add_subplot(
            1, len(shown), k + 1, projection="3d" if robot.dimension == 3 else None
        )
        plot_robot(
            robot,
            traj.node_coordinates[t],
            tensions=None if t not in solved else traj.tensions[t],
            active_bounds=None if t not in solved else traj.active_bounds[t],
            ax=ax,
            cmap=cmap,
            colorbar=False,
            vmax=norm.vmax,
            title=f"{title or robot.name or 'robot'}, pose {t}",
        )
        panels.append(ax)
    if drawn.size:
        fig.colorbar(
            ScalarMappable(norm=norm, cmap=cmap),
            ax=panels,
            label="tension (N)",
            location="bottom",
            shrink=0.5,
            aspect=40,
            # (clear of a 3D panel's x label, which the layout does not see)
            pad=0.13 if robot.dimension == 3 else 0.05,
        )
    return fig


def figure_file_names(robot: Robot, num_poses: int, *, retractions: bool) -> list[str]:
    """The files :func:`write_figures` writes for `robot` and `num_poses` poses."""
    stems = ["robot", "tensions", "force_densities"]
    if not np.isnan(np.asarray(robot.stiffness, dtype=float)).all():
        stems.append("rest_lengths")
    if retractions:
        stems.append("retractions")
    stems.append("bounds")
    names = [f"{stem}.{ext}" for stem in stems for ext in ("png", "svg")]
    if num_poses > 1:
        names.append("animation.gif")
    return [*names, "report.html"]


def write_figures(
    out_dir: str | os.PathLike[str],
    robot: Robot,
    traj: Any,
    *,
    retractions: ArrayLike | None = None,
    calibration_lengths: ArrayLike | None = None,
    title: str | None = None,
    summary: str | None = None,
    verification: Any = None,
) -> list[Path]:
    """Every picture of a solved trajectory, as ``tiso run --plot`` writes them.

    Into `out_dir`: ``robot.png``/``.svg`` (the first solved pose; the
    first and last for a trajectory), ``tensions``, ``force_densities``,
    ``rest_lengths`` (when some cable has a stiffness), ``retractions`` (when
    calibration lengths are given) and ``bounds`` as PNG and SVG,
    ``animation.gif`` (more than one pose) and the offline ``report.html``
    (with the `verification` section, as
    :func:`tiso.verify.verification_data` makes it, when given).

    The files are published as one set, as :func:`tiso.io.write_results`
    publishes its own: tiso's figures of an earlier drawing that this one
    does not draw again are removed, files that tiso did not write are never
    touched, and one in the way is refused.

    Returns
    -------
    list of Path
    """
    from matplotlib.figure import Figure

    from ._atomic import Publication
    from .io import FIGURE_FILES
    from .report import write_report

    _check_traj(robot, traj)
    with Publication(out_dir, replaces=FIGURE_FILES) as pub:

        def save(fig: Any, stem: str) -> None:
            for ext in ("png", "svg"):
                fig.savefig(
                    pub.path(f"{stem}.{ext}"), format=ext, dpi=150, bbox_inches="tight"
                )

        save(_robot_figure(robot, traj, title=title), "robot")
        quantities = ["tensions", "force_densities"]
        if not np.isnan(np.asarray(robot.stiffness, dtype=float)).all():
            quantities.append("rest_lengths")
        if calibration_lengths is not None:
            quantities.append("retractions")
        for quantity in quantities:
            fig = Figure(figsize=(8, 5), layout="constrained")
            plot_tensions(
                traj,
                robot,
                quantity=quantity,
                calibration_lengths=calibration_lengths,
                ax=fig.add_subplot(),
            )
            save(fig, quantity)
        fig = Figure(
            figsize=(8, max(3.0, 0.22 * robot.num_cables + 1.5)), layout="constrained"
        )
        plot_active_bounds(traj, robot, ax=fig.add_subplot())
        save(fig, "bounds")
        if traj.num_poses > 1:
            animate(robot, traj, pub.path("animation.gif"))
        write_report(
            pub.path("report.html"),
            robot,
            traj,
            title=title,
            retractions=retractions,
            summary=summary,
            verification=verification,
        )
    return pub.files


# -------------------------------------------------------------------- sweeps
def plot_sweep(
    ds: Any,
    what: str = "max_tension",
    *,
    x: str | None = None,
    y: str | None = None,
    at: Mapping[str, Any] | None = None,
    ax: Any = None,
    vmin: float | None = None,
    vmax: float | None = None,
) -> Any:
    """A feasibility map: one quantity of a sweep over two of its axes, as
    a heatmap with the feasible boundary drawn (where status changes from
    solved to not).

    Parameters
    ----------
    ds : xarray.Dataset
        A sweep (:func:`tiso.sweep` or :func:`tiso.open_sweep`).
    what : {"status", "max_tension", "margin"}
        Feasible or not; the largest tension (N); the smallest margin to
        any of its bounds of a cable not at one (N;
        :func:`tiso.style.sweep_field`).
    x, y : str, optional
        The axes to map (default: the last two pose axes, else the last two).
    at : mapping of str to int, optional
        The index at which every other axis is taken (default 0).
    ax : matplotlib Axes, optional
    vmin, vmax : float, optional
        The colour scale's ends, in the quantity's unit (default: this
        map's own range); the maps of one figure share the sweep's.

    Returns
    -------
    matplotlib Axes
    """
    import matplotlib.pyplot as plt

    dims = list(ds["status"].dims)
    try:
        dx, dy, _, points = sweep_plane(ds)
    except ValueError as err:
        if x is None or y is None:
            raise ModelError(str(err)) from None
        dx, dy, points = x, y, "point" in dims
    x, y = x or dx, y or dy
    if points:  # (a list of points: a scatter over two of its axes)
        return _plot_points(ds, what, x=x, y=y, at=at, ax=ax, vmin=vmin, vmax=vmax)
    for name, value in (("x", x), ("y", y)):
        if value not in dims:
            raise ModelError(
                f"`{name}` must be one of the sweep's axes {dims}, got {value!r}"
            )
    field = sweep_field(ds, what)
    index = _sweep_index(ds, at, [d for d in dims if d not in (x, y)])
    field = field.isel(index).transpose(y, x)
    solved = (ds["status"].isel(index).transpose(y, x) == 0).values
    if ax is None:
        _, ax = plt.subplots(figsize=(6, 4.5))
    X, Y = axis_values(ds, x)[0], axis_values(ds, y)[0]
    values = np.asarray(field.values, dtype=float)
    title, unit = SWEEP_FIGURES[what]
    if what == "status":  # (the colours of the points' scatter and the report)
        from matplotlib.colors import ListedColormap
        from matplotlib.patches import Patch

        colors = {"not solved": "lightgrey", "solved": "tab:green"}
        mesh = ax.pcolormesh(
            X,
            Y,
            solved.astype(float),
            cmap=ListedColormap(list(colors.values())),
            vmin=0.0,
            vmax=1.0,
            shading="nearest",
        )
        ax.legend(
            handles=[Patch(color=c, label=k) for k, c in colors.items()],
            loc="best",
            fontsize=8,
        )
    else:
        mesh = ax.pcolormesh(
            X, Y, np.ma.masked_invalid(values), cmap="viridis", shading="nearest",
            vmin=vmin, vmax=vmax,
        )  # fmt: skip
        ax.figure.colorbar(mesh, ax=ax, label=f"{title} ({unit})")
    if solved.any() and not solved.all() and min(solved.shape) > 1:
        ax.contour(X, Y, solved.astype(float), levels=[0.5], colors="k", linewidths=1.2)
    ax.set_xlabel(axis_title(ds, x))
    ax.set_ylabel(axis_title(ds, y))
    fixed = ", ".join(axis_at(ds, d, i) for d, i in index.items())
    share = solved.mean()
    ax.set_title(f"{title}: {share:.0%} feasible" + (f"\n({fixed})" if fixed else ""))
    return ax


def _point_axes(ds: Any) -> list[str]:
    return [c for c in ds.coords if c != "point" and ds[c].dims == ("point",)]


def _sweep_index(ds: Any, at: Any, others: list[str]) -> dict[str, int]:
    """`at` of :func:`plot_sweep`: the index on each of the sweep's axes
    `others` (default 0), each checked."""
    at = dict(at or {})
    unknown = [k for k in at if k not in others]
    if unknown:
        raise ModelError(
            f"`at` names {listed(map(repr, unknown))}, not one of the other axes"
            f" {others}"
        )
    index = {}
    for d in others:
        i, n = at.get(d, 0), int(ds[d].size)
        if (
            isinstance(i, bool)
            or not isinstance(i, int | np.integer)
            or not -n <= i < n
        ):
            shown, unit = axis_values(ds, d)
            values = listed(f"{float(v):.4g}" for v in np.asarray(shown))
            raise ModelError(
                f"`at` takes an index on each axis: {d!r} has {n} value(s)"
                f" ({values}{' ' + unit if unit else ''}), so 0..{n - 1} (or -{n}..-1"
                f" from the end); got {i!r}"
            )
        index[d] = int(i) % n
    return index


def _plot_points(
    ds: Any, what: str, *, x: str, y: str, at: Any, ax: Any,
    vmin: float | None = None, vmax: float | None = None,
) -> Any:  # fmt: skip
    """A sweep over a list of points: a scatter of two of its pose axes."""
    import matplotlib.pyplot as plt

    names = _point_axes(ds)
    for label, value in (("x", x), ("y", y)):
        if value not in names:
            raise ModelError(
                f"`{label}` must be one of the points' axes {names}, got {value!r}"
            )
    dims = list(ds["status"].dims)
    index = _sweep_index(ds, at, [d for d in dims if d != "point"])
    field = sweep_field(ds, what).isel(index)
    solved = (ds["status"].isel(index) == 0).values
    if ax is None:
        _, ax = plt.subplots(figsize=(6, 4.5))
    X, Y = axis_values(ds, x)[0], axis_values(ds, y)[0]
    title, unit = SWEEP_FIGURES[what]
    if what == "status":
        ax.scatter(X[solved], Y[solved], s=8, c="tab:green", label="solved")
        ax.scatter(X[~solved], Y[~solved], s=8, c="lightgrey", label="not solved")
        ax.legend(loc="best", fontsize=8)
    else:
        values = np.asarray(field.values, dtype=float)
        mesh = ax.scatter(
            X[solved], Y[solved], s=8, c=values[solved], cmap="viridis",
            vmin=vmin, vmax=vmax,
        )  # fmt: skip
        ax.scatter(X[~solved], Y[~solved], s=8, c="lightgrey")
        ax.figure.colorbar(mesh, ax=ax, label=f"{title} ({unit})")
    ax.set_xlabel(axis_title(ds, x))
    ax.set_ylabel(axis_title(ds, y))
    fixed = ", ".join(axis_at(ds, d, i) for d, i in index.items())
    ax.set_title(
        f"{title}: {solved.mean():.0%} feasible" + (f"\n({fixed})" if fixed else "")
    )
    return ax


def write_sweep_figures(out_dir: str | os.PathLike[str], ds: Any) -> list[Path]:
    """The sweep's maps (status, largest tension, smallest margin) over its
    last two pose axes, as PNG and SVG in `out_dir`, one panel per value of
    the first other axis (at most 6); written atomically."""
    import warnings

    out = Path(out_dir)
    try:
        x, y, rest, _ = sweep_plane(ds)
    except ValueError:  # (fewer than two axes: no map)
        return []
    panels = list(range(min(6, ds[rest[0]].size))) if rest else [None]
    with warnings.catch_warnings():  # (all-NaN margins where nothing is solved)
        warnings.simplefilter("ignore", RuntimeWarning)
        return _sweep_figures(out, ds, x, y, rest, panels)


def _sweep_panels(
    ds: Any, what: str, x: str, y: str, rest: list[str], panels: list[Any]
) -> Any:
    """The figure of one sweep map: a panel per value `panels` of the axis
    rest[0], on one colour scale (the sweep's range)."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(
        1, len(panels), figsize=(5.2 * len(panels), 4.2), squeeze=False
    )
    span = sweep_range(ds, what)
    scale = {} if span is None else {"vmin": span[0], "vmax": span[1]}
    for a, k in zip(axes[0], panels, strict=True):
        at = None if k is None else {rest[0]: k}
        plot_sweep(ds, what, x=x, y=y, at=at, ax=a, **scale)
    fig.tight_layout()
    return fig


def _sweep_figures(
    out: Path, ds: Any, x: str, y: str, rest: list[str], panels: list[Any]
) -> list[Path]:
    import matplotlib.pyplot as plt

    files = []
    for what in SWEEP_FIGURES:
        fig = _sweep_panels(ds, what, x, y, rest, panels)
        for fmt in ("png", "svg"):
            files.append(_save_figure(fig, out / _sweep_file(what, fmt)))
        plt.close(fig)
    return files


def _sweep_file(what: str, fmt: str) -> str:
    """The file of one sweep map (a key of SWEEP_FIGURES) in one format."""
    return f"sweep_{what}.{fmt}"


def sweep_file_names() -> list[str]:
    """The files :func:`write_sweep_figures` writes: a PNG and an SVG of
    each map, in :data:`tiso.style.SWEEP_FIGURES`' order."""
    return [_sweep_file(what, fmt) for what in SWEEP_FIGURES for fmt in ("png", "svg")]
