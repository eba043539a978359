"""The visual language that the figures (:mod:`tiso.plot`), the animation
and the HTML report (:mod:`tiso.report`) share: how a cable at each bound is
drawn, the colours of the active-bounds chart, and the markers of plain,
anchored and pinned nodes."""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = [
    "BOUND_CODES",
    "BOUND_COLORS",
    "BOUND_NAMES",
    "BOUND_STYLES",
    "FAILED_CODE",
    "NODE_STYLES",
    "NO_TENSION",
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
