"""The visual language that the figures (:mod:`tiso.plot`), the animation
and the HTML report (:mod:`tiso.report`) share: how a cable at each bound is
drawn, the colours of the active-bounds chart, the colour and marker of each
cable in the tension charts, and the markers of plain, anchored and pinned
nodes."""

from __future__ import annotations

import colorsys
from typing import TYPE_CHECKING, Any

import numpy as np

from .exceptions import ModelError

if TYPE_CHECKING:
    from .model import Robot

__all__ = [
    "BOUND_CODES",
    "BOUND_COLORS",
    "BOUND_NAMES",
    "BOUND_STYLES",
    "FAILED_CODE",
    "NODE_STYLES",
    "NO_TENSION",
    "SET_COLORS",
    "SET_MARKERS",
    "SWEEP_FIGURES",
    "cable_sets",
    "cable_styles",
    "set_colors",
    "sweep_field",
    "sweep_range",
]

#: Codes of the image drawn by :func:`tiso.plot.plot_active_bounds`; a failed pose is 4.
BOUND_CODES = {"": 0, "min_force_density": 1, "min_rest_length": 2, "max_tension": 3}
FAILED_CODE = 4
BOUND_NAMES = {
    "": "no bound",
    "min_force_density": "at min. force density",
    "min_rest_length": "at min. rest length",
    "max_tension": "at max. tension",
}
#: line style and midpoint marker of a cable at each bound
BOUND_STYLES: dict[str, tuple[Any, str]] = {
    "": ("-", ""),
    "min_force_density": ("--", ""),
    "min_rest_length": (":", "o"),
    "max_tension": ("-.", "X"),
}
BOUND_COLORS = ("#f2f2f2", "tab:blue", "tab:orange", "tab:red", "0.35")
#: the colour of a cable without a tension (an unsolved pose)
NO_TENSION = (0.6, 0.6, 0.6, 1.0)
#: Colours of the cable sets (hex), after the original's plotCableTensions
#: (r g b m c y k: matplotlib's tab:red, tab:green, tab:blue, m, tab:cyan,
#: tab:olive, k, then tab:orange, tab:brown, tab:purple, tab:gray, tab:pink).
SET_COLORS = (
    "#d62728",
    "#2ca02c",
    "#1f77b4",
    "#bf00bf",
    "#17becf",
    "#bcbd22",
    "#000000",
    "#ff7f0e",
    "#8c564b",
    "#9467bd",
    "#7f7f7f",
    "#e377c2",
)
#: The markers of the cables within a set: matplotlib's name -> plotly's.
SET_MARKERS = {
    "s": "square",
    "o": "circle",
    "v": "triangle-down",
    "^": "triangle-up",
    "D": "diamond",
    "P": "cross",
    "X": "x",
    "*": "star",
    "<": "triangle-left",
    ">": "triangle-right",
    "h": "hexagon",
    "p": "pentagon",
}
#: One visual language for the figures, the animation and the report:
#: marker and colour of plain, anchored and pinned nodes (square and diamond,
#: which plotly's 3D scatter has too), by the gid of their markers.
NODE_STYLES = {
    "nodes": ("o", "#1f77b4"),
    "anchored_nodes": ("s", "#2ca02c"),
    "pinned_nodes": ("D", "#ff7f0e"),
}


def axis_values(ds: Any, name: str) -> tuple[Any, str]:
    """A sweep axis's values (shape (n,)) and unit as figures and summaries
    show them: angles in degrees, everything else as stored (SI)."""
    values, unit = np.asarray(ds[name].values), str(ds[name].attrs.get("units", ""))
    if unit == "rad":
        return np.degrees(values), "deg"
    return values, unit


def axis_title(ds: Any, name: str) -> str:
    """'name (unit)' of a sweep axis, for a figure's axis."""
    return f"{name} ({axis_values(ds, name)[1]})"


def axis_at(ds: Any, name: str, i: int, digits: int = 4) -> str:
    """'name = value unit' of index `i` on a sweep axis."""
    values, unit = axis_values(ds, name)
    return f"{name} = {float(values[i]):.{digits}g} {unit}".strip()


def sweep_plane(ds: Any) -> tuple[str, str, list[str], bool]:
    """The two axes a sweep's maps show (x, y: the last two pose axes, else
    the last two; for a list of points, the last two of its coordinates),
    the sweep's other axes, and whether it is a list of points. ValueError
    where the sweep has fewer than two axes to map."""
    dims = list(ds["status"].dims)
    if "point" in dims:
        names = [c for c in ds.coords if c != "point" and ds[c].dims == ("point",)]
        if len(names) < 2:
            raise ValueError(f"a map needs two pose axes; these points have {names}")
        return names[-1], names[-2], [d for d in dims if d != "point"], True
    if len(dims) < 2:
        raise ValueError(f"a map needs two axes; this sweep has {dims}")
    pose = [d for d in dims if ds[d].attrs.get("kind") == "pose"]
    order = pose if len(pose) >= 2 else dims
    x, y = order[-1], order[-2]
    return x, y, [d for d in dims if d not in (x, y)], False


def cable_sets(robot: Robot) -> list[tuple[tuple[int, int], list[int]]]:
    """Group the cables by the unordered pair of bodies they join.

    Parameters
    ----------
    robot : Robot

    Returns
    -------
    list of ((int, int), list of int)
        ``((body_a, body_b), cable_indices)`` for each set, in the order in
        which the sets first appear among the cables; ``body_a < body_b``.
    """
    groups: dict[tuple[int, int], list[int]] = {}
    for i, (j, k) in enumerate(robot.cable_nodes):
        a, b = int(robot.body_of_node[j]), int(robot.body_of_node[k])
        groups.setdefault((min(a, b), max(a, b)), []).append(i)
    return list(groups.items())


def set_colors(count: int) -> list[str]:
    """`count` colours (hex): :data:`SET_COLORS`, then hues spread around
    the colour circle."""
    colors = list(SET_COLORS[:count])
    extra = count - len(colors)
    for i in range(extra):
        r, g, b = colorsys.hsv_to_rgb((i + 0.5) / extra, 1.0, 1.0)
        colors.append(f"#{round(255 * r):02x}{round(255 * g):02x}{round(255 * b):02x}")
    return colors


def cable_styles(robot: Robot) -> tuple[list[str], list[str], list[int]]:
    """Colour (hex), marker (a key of :data:`SET_MARKERS`) and set index of
    every cable in the tension charts, the figures' and the report's alike:
    a colour a set (:func:`cable_sets`) and a marker a cable within it; one
    set alone, a colour a cable too."""
    sets = cable_sets(robot)
    alone = len(sets) == 1
    palette = set_colors(len(sets[0][1]) if alone else len(sets))
    markers = list(SET_MARKERS)
    colors = [""] * robot.num_cables
    shapes = [""] * robot.num_cables
    set_of = [0] * robot.num_cables
    for g, (_, members) in enumerate(sets):
        for j, i in enumerate(members):
            colors[i] = palette[j if alone else g]
            shapes[i] = markers[j % len(markers)]
            set_of[i] = g
    return colors, shapes, set_of


#: What each sweep figure shows: (title, colour bar unit), by the name
#: :func:`tiso.plot_sweep` and the figure files use.
SWEEP_FIGURES = {
    "status": ("feasible poses", ""),
    "max_tension": ("largest tension", "N"),
    "margin": ("smallest margin to a bound, off the bounds", "N"),
}


def sweep_field(ds: Any, what: str) -> Any:
    """The values a sweep's map of `what` shows, the figures and the
    report alike.

    Parameters
    ----------
    ds : xarray.Dataset
        A sweep (:func:`tiso.sweep`, :func:`tiso.open_sweep`).
    what : {"status", "max_tension", "margin"}
        A key of :data:`SWEEP_FIGURES`.

    Returns
    -------
    xarray.DataArray
        Over the sweep's dimensions: the status; or, where solved (else
        NaN), the largest tension or the smallest margin to a bound of the
        cables not at one, in N (a cable at its bound has a margin of zero
        to rounding at nearly every point of a sweep with a minimum force
        density: a map of it showed -1e-17 N).

    Raises
    ------
    ModelError
        For another `what`.
    """
    if what == "status":
        return ds["status"]
    if what == "max_tension":
        return ds["max_tension"].where(ds["status"] == 0)
    if what == "margin":
        lower, upper = sweep_margins(ds)
        return np.minimum(lower, upper).where(ds["status"] == 0)
    raise ModelError(f"`what` must be one of {sorted(SWEEP_FIGURES)}, got {what!r}")


def sweep_margins(ds: Any) -> tuple[Any, Any]:
    """The smallest margins to a lower and to an upper bound, in N, of the
    cables not at a bound (a cable at its bound has a margin of zero to
    rounding), over the sweep's dimensions: NaN where every cable is at
    one. What the margin map and the report's hover show."""
    off = ds["bound"] == 0
    lower = ds["lower_margin"].where(off).min(dim="cable")
    upper = ds["upper_margin"].where(off).min(dim="cable")
    return lower, upper


def sweep_range(ds: Any, what: str) -> tuple[float, float] | None:
    """The range of :func:`sweep_field` over the whole sweep (its maps'
    one colour scale, the figures' and the report's), or None where
    nothing is solved (or `what` is "status", which has two colours)."""
    if what == "status":
        return None
    every = np.asarray(sweep_field(ds, what).values, dtype=float)
    if not np.isfinite(every).any():
        return None
    return float(np.nanmin(every)), float(np.nanmax(every))
