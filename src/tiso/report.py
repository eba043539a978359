"""A self-contained HTML report of a solved trajectory.

One file that opens offline in any browser: plotly.js is embedded, and the
page makes no network request (no CDN, no web fonts, no MathJax). The
plotly.js embedded is one of its minified partial bundles, with only the
trace types the page draws (:mod:`tiso.assets`): 1.2 MB for a 2D robot,
1.8 MB for a 3D one, where the full plotly.js is 4.8 MB; numbers are
written to 8 significant digits. It holds

- a view of the robot (3D, or a plane for a 2D robot) with a pose slider;
  cables are coloured by tension on one colour scale shared by every pose,
  bars are black, and hovering a cable's midpoint shows its name, tension,
  force density and rest length;
- the tension, rest length and (when given) motor retraction of every cable
  over the trajectory, one line per cable;
- a summary table of the run and the messages of the poses that failed.

Examples
--------
>>> import tempfile, pathlib
>>> import tiso
>>> from tiso.report import write_report
>>> ex = tiso.load_example("spine2d-bending")
>>> traj = ex.solve()
>>> with tempfile.TemporaryDirectory() as tmp:
...     path = write_report(pathlib.Path(tmp) / "spine.html", ex.robot, traj,
...                         title=ex.name, summary=ex.summary)
...     "HB1" in path.read_text(encoding="utf-8")
True
"""

from __future__ import annotations

import functools
import gzip
import html
import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ._atomic import write_atomic
from ._typing import FloatArray
from .exceptions import ModelError
from .model import Robot
from .style import (
    BOUND_CODES,
    BOUND_COLORS,
    BOUND_NAMES,
    BOUND_STYLES,
    FAILED_CODE,
    NO_TENSION,
    NODE_STYLES,
    SET_MARKERS,
    axis_at,
    axis_title,
    axis_values,
    cable_styles,
    set_colors,
    sweep_margins,
    sweep_plane,
    sweep_range,
)
from .trajectory import STATUSES, TrajectorySolution

__all__ = ["write_report"]

#: Colour scale of the cable tensions (low to high).
TENSION_COLORSCALE = "Viridis"
#: Colour of a cable at a pose that was not solved (the figures' grey).
UNSOLVED_COLOR = "rgb({}, {}, {})".format(*(round(255 * c) for c in NO_TENSION[:3]))
#: The figures' line styles and markers in plotly's words: one visual language.
_DASH = {"-": "solid", "--": "dash", ":": "dot", "-.": "dashdot"}
_SYMBOL = {"o": "circle", "s": "square", "D": "diamond", "X": "x", "": "circle"}

# The page's div ids (stable, so that scripts and tests can find the plots).
ROBOT_DIV = "tiso-robot"
TENSIONS_DIV = "tiso-tensions"
REST_LENGTHS_DIV = "tiso-rest-lengths"
RETRACTIONS_DIV = "tiso-retractions"
BOUNDS_DIV = "tiso-bounds"
VERIFICATION_ERRORS_DIV = "tiso-verification-errors"
MONTE_CARLO_DIV = "tiso-monte-carlo"
#: Poses of a verification listed one by one in its table.
LISTED_VERIFIED_POSES = 20

#: The plotly.js version of the partial bundles in tiso.assets.
BUNDLED_PLOTLYJS_VERSION = "4.1.1"
#: Partial bundle by robot dimension: scatter (basic), scatter and scatter3d (gl3d).
_BUNDLES = {2: "plotly-basic.min.js.gz", 3: "plotly-gl3d.min.js.gz"}


@functools.lru_cache(maxsize=2)
def plotly_bundle(dimension: int) -> str:
    """The plotly.js source that the report of a `dimension`-D robot embeds.

    tiso's partial bundle of the trace types the report draws, when the
    installed plotly's plotly.js is of the same major version (its figures
    are written for it); otherwise the installed plotly's own full bundle.
    """
    import importlib.resources

    import plotly.offline

    installed = str(plotly.offline.get_plotlyjs_version())
    if installed.split(".")[0] != BUNDLED_PLOTLYJS_VERSION.split(".")[0]:
        return str(plotly.offline.get_plotlyjs())
    data = importlib.resources.files("tiso.assets").joinpath(_BUNDLES[dimension])
    return gzip.decompress(data.read_bytes()).decode("utf-8")


_PLOTLY_CONFIG: dict[str, Any] = {
    "displaylogo": False,
    "showSendToCloud": False,
    "typesetMath": False,
    "responsive": True,
    "toImageButtonOptions": {"format": "png", "scale": 2},
}

_CSS = """
body { font-family: system-ui, -apple-system, "Segoe UI", Helvetica, Arial,
       sans-serif; margin: 1.5rem auto; max-width: 1200px; padding: 0 1rem;
       color: #222; }
h1 { margin-bottom: 0.2rem; }
p.summary { margin-top: 0; color: #555; }
table.summary { border-collapse: collapse; margin: 0.5rem 0 1rem; }
table.summary th, table.summary td { border-bottom: 1px solid #ddd;
       padding: 0.25rem 0.8rem; text-align: left; }
table.summary th { font-weight: 600; }
table.summary td { font-variant-numeric: tabular-nums; }
ul.failed li { margin-bottom: 0.3rem; }
.note { color: #555; }
"""


def _fmt(x: float) -> str:
    """A number with four significant figures, or an em dash for NaN."""
    return "—" if not math.isfinite(x) else f"{x:.4g}"


def _values(a: ArrayLike) -> list[float | None]:
    """Plain floats for JSON to 8 significant digits (a drawing needs no
    more), with NaN as None (a gap in plotly)."""
    return [
        None if not math.isfinite(v) else float(f"{v:.8g}")
        for v in np.ravel(np.asarray(a, dtype=float)).tolist()
    ]


def _check_inputs(
    robot: Robot, traj: TrajectorySolution, retractions: ArrayLike | None
) -> FloatArray | None:
    if not isinstance(robot, Robot):
        raise ModelError(f"`robot` must be a tiso.Robot, got {type(robot).__name__}")
    if not isinstance(traj, TrajectorySolution):
        raise ModelError(
            f"`traj` must be a tiso.TrajectorySolution, got {type(traj).__name__}"
        )
    if tuple(traj.cable_names) != tuple(robot.cable_names):
        raise ModelError(
            "`traj` was not solved for `robot`: its cables are"
            f" {list(traj.cable_names)}, the robot's are {list(robot.cable_names)}"
        )
    T, s = traj.num_poses, robot.num_cables
    want = (T, robot.num_nodes, robot.dimension)
    if traj.node_coordinates.shape != want:
        raise ModelError(
            f"`traj.node_coordinates` must have shape {want} for this robot,"
            f" got {traj.node_coordinates.shape}"
        )
    if retractions is None:
        return None
    try:
        r = np.asarray(retractions, dtype=float)
    except (TypeError, ValueError) as err:
        raise ModelError(f"`retractions` must be numbers, got {retractions!r}") from err
    if r.shape != (T, s):
        raise ModelError(f"`retractions` must have shape ({T}, {s}), got {r.shape}")
    return r


# ------------------------------------------------------------------ robot view
def _segments(points: FloatArray, pairs: Any) -> list[list[float | None]]:
    """Coordinates of line segments, separated by None, one list per axis."""
    out: list[list[float | None]] = [[] for _ in range(points.shape[1])]
    for a, b in pairs:
        for k in range(points.shape[1]):
            out[k] += _values([points[a, k], points[b, k]]) + [None]
    return out


def _axes_of(coords: Sequence[Any], d: int) -> dict[str, Any]:
    """Trace coordinate keys (x, y and, in 3D, z) from per-axis lists."""
    return {key: coords[k] for k, key in enumerate("xyz"[:d])}


def _cable_hover(
    name: str, status: str, F: float, q: float, u: float, ell: float, bound: str
) -> str:
    name = html.escape(name)
    if status != "optimal":
        return f"<b>{name}</b><br>not solved ({html.escape(status)})<br>length {_fmt(ell)} m"
    rest = f"{_fmt(u)} m" if math.isfinite(u) else "— (no stiffness)"
    text = (
        f"<b>{name}</b><br>tension {_fmt(F)} N<br>force density {_fmt(q)} N/m"
        f"<br>rest length {rest}<br>length {_fmt(ell)} m"
    )
    if bound:
        text += f"<br>at bound: {html.escape(bound)}"
    return text


def _pose_traces(
    robot: Robot,
    traj: TrajectorySolution,
    t: int,
    cmax: float,
) -> list[dict[str, Any]]:
    """The traces that change from pose to pose: cables, bars, nodes, midpoints."""
    import plotly.colors

    d = robot.dimension
    X = traj.node_coordinates[t]
    status = traj.status[t]
    F = traj.tensions[t]
    solved = (status == "optimal") & np.isfinite(F)
    scale = plotly.colors.sample_colorscale(
        TENSION_COLORSCALE, np.clip(np.where(solved, F, 0.0) / cmax, 0.0, 1.0).tolist()
    )
    traces: list[dict[str, Any]] = []
    bounds = traj.active_bounds[t] if status == "optimal" else ("",) * robot.num_cables
    for i, (a, b) in enumerate(robot.cable_nodes):
        color = scale[i] if solved[i] else UNSOLVED_COLOR
        style = BOUND_STYLES[bounds[i]][0] if solved[i] else "-"
        traces.append(
            {
                **_axes_of([_values(X[[a, b], k]) for k in range(d)], d),
                "line": {
                    "color": color,
                    "width": 4 if d == 3 else 3,
                    "dash": _DASH[style],
                },
            }
        )
    traces.append(_axes_of(_segments(X, robot.bar_nodes), d))
    traces.append(_axes_of([_values(X[:, k]) for k in range(d)], d))
    mid = 0.5 * (X[robot.cable_nodes[:, 0]] + X[robot.cable_nodes[:, 1]])
    hover = [
        _cable_hover(
            name,
            status,
            float(F[i]),
            float(traj.force_densities[t, i]),
            float(traj.rest_lengths[t, i]),
            float(traj.cable_lengths[t, i]),
            traj.active_bounds[t][i],
        )
        for i, name in enumerate(robot.cable_names)
    ]
    symbols = [
        _SYMBOL[BOUND_STYLES[bounds[i]][1]] if solved[i] else "circle"
        for i in range(robot.num_cables)
    ]
    traces.append(
        {
            **_axes_of([_values(mid[:, k]) for k in range(d)], d),
            "hovertext": hover,
            # NaN (null in JSON): a number array that plotly accepts as colours
            "marker": {"color": [float(f"{v:.8g}") for v in F], "symbol": symbols},
        }
    )
    return traces


def _pose_title(traj: TrajectorySolution, t: int) -> str:
    status = traj.status[t]
    if status != "optimal":
        return f"pose {t}: {status}"
    return f"pose {t}: largest tension {_fmt(float(np.nanmax(traj.tensions[t])))} N"


def _robot_figure(robot: Robot, traj: TrajectorySolution) -> Any:
    import plotly.graph_objects as go

    d, s, T = robot.dimension, robot.num_cables, traj.num_poses
    finite = traj.tensions[np.isfinite(traj.tensions)]
    cmax = float(finite.max()) if finite.size and finite.max() > 0 else 1.0
    Scatter = go.Scatter3d if d == 3 else go.Scatter
    trace_type = "scatter3d" if d == 3 else "scatter"
    first = _pose_traces(robot, traj, 0, cmax)

    traces: list[Any] = []
    for i, name in enumerate(robot.cable_names):
        traces.append(
            Scatter(
                **first[i],
                mode="lines",
                name=html.escape(name),
                hoverinfo="skip",
                showlegend=False,
            )
        )
    traces.append(
        Scatter(
            **first[s],
            mode="lines",
            name="bars",
            line={"color": "black", "width": 7 if d == 3 else 5},
            hoverinfo="skip",
            showlegend=False,
        )
    )
    anchored = ~np.asarray(robot.free_nodes)
    pinned = np.zeros(robot.num_nodes, dtype=bool)
    pinned[robot.pinned_nodes] = True
    kind = np.where(pinned, "pinned", np.where(anchored, "anchored", ""))
    gids = np.where(
        pinned, "pinned_nodes", np.where(anchored, "anchored_nodes", "nodes")
    ).tolist()
    traces.append(
        Scatter(
            **first[s + 1],
            mode="markers",
            name="nodes",
            text=[
                html.escape(n) + (f" ({k})" if k else "")
                for n, k in zip(robot.node_names, kind, strict=True)
            ],
            hovertemplate="%{text}<extra></extra>",
            marker={
                "size": 4 if d == 3 else 8,
                "color": [NODE_STYLES[g][1] for g in gids],
                "symbol": [_SYMBOL[NODE_STYLES[g][0]] for g in gids],
                "line": {"color": "black", "width": 1 if d == 2 else 0},
            },
            showlegend=False,
        )
    )
    traces.append(
        Scatter(
            **{k: v for k, v in first[s + 2].items() if k != "marker"},
            mode="markers",
            name="cable midpoints",
            hovertemplate="%{hovertext}<extra></extra>",
            marker={
                "color": first[s + 2]["marker"]["color"],
                "symbol": first[s + 2]["marker"]["symbol"],
                "colorscale": TENSION_COLORSCALE,
                "cmin": 0.0,
                "cmax": cmax,
                "size": 4 if d == 3 else 8,
                "line": {"color": "white", "width": 0 if d == 3 else 1},
                "showscale": True,
                "colorbar": {"title": {"text": "tension (N)"}},
            },
            showlegend=False,
        )
    )
    frames = []
    for t in range(T):
        frames.append(
            go.Frame(
                name=f"pose {t}",
                data=[
                    {"type": trace_type, **trace}
                    for trace in _pose_traces(robot, traj, t, cmax)
                ],
                traces=list(range(s + 3)),
                layout={"title": {"text": _pose_title(traj, t)}},
            )
        )

    X = traj.node_coordinates.reshape(-1, d)
    X = X[np.all(np.isfinite(X), axis=1)]
    lo, hi = X.min(axis=0), X.max(axis=0)
    span = float(max((hi - lo).max(), 1e-9))
    lo, hi = lo - 0.05 * span, hi + 0.05 * span
    ranges = [[float(lo[k]), float(hi[k])] for k in range(d)]

    animate = {
        "mode": "immediate",
        "frame": {"duration": 0, "redraw": True},
        "transition": {"duration": 0},
    }
    steps = [
        {
            "label": str(t) if traj.status[t] == "optimal" else f"{t}✗",
            "method": "animate",
            "args": [[f"pose {t}"], animate],
        }
        for t in range(T)
    ]
    layout: dict[str, Any] = {
        "title": {"text": _pose_title(traj, 0)},
        "height": 640,
        "margin": {"l": 10, "r": 10, "t": 50, "b": 10},
        "hovermode": "closest",
        "template": "plotly_white",
        "sliders": [
            {
                "active": 0,
                "currentvalue": {"prefix": "pose ", "visible": True},
                "pad": {"t": 20, "b": 10},
                "len": 0.9,
                "x": 0.1,
                "steps": steps,
            }
        ],
        "updatemenus": [
            {
                "type": "buttons",
                "direction": "left",
                "showactive": False,
                "x": 0.0,
                "y": 0.0,
                "xanchor": "left",
                "yanchor": "top",
                "pad": {"t": 45},
                "buttons": [
                    {
                        "label": "▶",
                        "method": "animate",
                        "args": [
                            None,
                            {
                                **animate,
                                "frame": {"duration": 250, "redraw": True},
                                "fromcurrent": True,
                            },
                        ],
                    },
                    {
                        "label": "❚❚",
                        "method": "animate",
                        "args": [[None], animate],
                    },
                ],
            }
        ],
    }
    axis_titles = ["x (m)", "y (m)", "z (m)"]
    if d == 3:
        spans = [r[1] - r[0] for r in ranges]
        biggest = max(spans)
        layout["scene"] = {
            "camera": {"eye": {"x": 0.9, "y": -1.25, "z": 0.6}},
            "aspectmode": "manual",
            "aspectratio": dict(zip("xyz", [v / biggest for v in spans], strict=True)),
            **{
                f"{key}axis": {"range": ranges[k], "title": {"text": axis_titles[k]}}
                for k, key in enumerate("xyz")
            },
        }
    else:
        layout["xaxis"] = {"range": ranges[0], "title": {"text": axis_titles[0]}}
        layout["yaxis"] = {
            "range": ranges[1],
            "title": {"text": axis_titles[1]},
            "scaleanchor": "x",
            "scaleratio": 1,
        }
    return go.Figure(data=traces, frames=frames, layout=layout)


# ------------------------------------------------------------- time charts
def _time_figure(
    robot: Robot,
    traj: TrajectorySolution,
    values: FloatArray,
    *,
    ylabel: str,
    unit: str,
) -> Any:
    import plotly.graph_objects as go

    T = traj.num_poses
    poses = list(range(T))
    colors, markers, _ = cable_styles(robot)  # (as the figures' tension charts)
    traces = [
        go.Scatter(
            x=poses,
            y=_values(values[:, i]),
            mode="lines+markers",  # (a marker a cable within a set)
            name=html.escape(name),
            line={"color": colors[i], "width": 2},
            marker={"size": 6 if T < 60 else 4, "symbol": SET_MARKERS[markers[i]]},
            hovertemplate=f"%{{fullData.name}}<br>pose %{{x}}<br>%{{y:.4g}} {unit}<extra></extra>",
        )
        for i, name in enumerate(robot.cable_names)
    ]
    shapes = [
        {
            "type": "rect",
            "xref": "x",
            "yref": "paper",
            "x0": t - 0.5,
            "x1": t + 0.5,
            "y0": 0,
            "y1": 1,
            "fillcolor": "rgba(200, 30, 30, 0.12)",
            "line": {"width": 0},
            "layer": "below",
        }
        for t in traj.failed
    ]
    layout = {
        "height": 460,
        "margin": {"l": 60, "r": 10, "t": 20, "b": 50},
        "template": "plotly_white",
        "hovermode": "closest",
        "xaxis": {"title": {"text": "pose"}, "range": [-0.5, T - 0.5]},
        "yaxis": {"title": {"text": ylabel}},
        "shapes": shapes,
        "legend": {"title": {"text": "cable"}},
    }
    return go.Figure(data=traces, layout=layout)


# ------------------------------------------------------------ active bounds
def _hex(color: str) -> str:
    """A colour of the figures (hex, a matplotlib name or a grey level) as hex."""
    names = {"tab:blue": "#1f77b4", "tab:orange": "#ff7f0e", "tab:red": "#d62728"}
    if color in names:
        return names[color]
    if color.startswith("#"):
        return color
    level = round(255 * float(color))  # "0.35": a grey
    return f"#{level:02x}{level:02x}{level:02x}"


def _bounds_figure(robot: Robot, traj: TrajectorySolution) -> Any:
    """As ``bounds.png``: which bound each cable is at in each pose; one trace
    per kind, a horizontal bar per run of poses (so the size grows with the
    runs, not with poses times cables)."""
    import plotly.graph_objects as go

    s, T = robot.num_cables, traj.num_poses
    codes = np.zeros((s, T), dtype=int)
    failed = set(traj.failed)
    for t, row in enumerate(traj.active_bounds):
        codes[:, t] = FAILED_CODE if t in failed else [BOUND_CODES[a] for a in row]
    names = {**{c: BOUND_NAMES[k] for k, c in BOUND_CODES.items()}, 4: "pose failed"}
    height = int(min(900, max(260, 22 * s + 110)))
    row_px = (height - 90) / max(s, 1)
    traces = []
    for code in range(len(BOUND_COLORS)):
        xs: list[float | None] = []
        ys: list[int | None] = []
        hover: list[str | None] = []
        for i in range(s):
            t = 0
            while t < T:
                if codes[i, t] != code:
                    t += 1
                    continue
                end = t
                while end + 1 < T and codes[i, end + 1] == code:
                    end += 1
                xs += [t - 0.5, end + 0.5, None]
                ys += [i, i, None]
                span = f"pose {t}" if end == t else f"poses {t}–{end}"
                label = f"{html.escape(robot.cable_names[i])}, {span}: {names[code]}"
                hover += [label, label, None]
                t = end + 1
        if not xs and code == FAILED_CODE:
            continue
        traces.append(
            go.Scatter(
                x=xs,
                y=ys,
                mode="lines",
                name=names[code],
                line={
                    "color": _hex(BOUND_COLORS[code]),
                    "width": max(2.0, 0.8 * row_px),
                },
                hovertext=hover,
                hoverinfo="text",
                meta={"code": code},
                showlegend=True,
            )
        )
    layout = {
        "height": height,
        "margin": {"l": 90, "r": 10, "t": 20, "b": 50},
        "template": "plotly_white",
        "hovermode": "closest",
        "xaxis": {"title": {"text": "pose"}, "range": [-0.5, T - 0.5]},
        "yaxis": {
            "tickmode": "array",
            "tickvals": list(range(s)),
            "ticktext": list(robot.cable_names),
            "autorange": "reversed",
            "range": [s - 0.5, -0.5],
        },
        "legend": {"title": {"text": "bound"}},
    }
    return go.Figure(data=traces, layout=layout)


# ------------------------------------------------------------- verification
def _verification_figures(data: Mapping[str, Any]) -> tuple[Any, Any]:
    """The largest pose error per pose and, with a Monte Carlo, the mean error
    of each moving body with one standard deviation."""
    import plotly.graph_objects as go

    poses = data["poses"]
    x = [p["index"] for p in poses]
    mm = [
        None if p["translation_error"] is None else p["translation_error"] * 1e3
        for p in poses
    ]
    deg = [
        None if p["rotation_error"] is None else math.degrees(p["rotation_error"])
        for p in poses
    ]
    errors = go.Figure(
        data=[
            go.Scatter(x=x, y=mm, mode="lines+markers", name="translation (mm)"),
            go.Scatter(
                x=x, y=deg, mode="lines+markers", name="rotation (deg)", yaxis="y2"
            ),
        ],
        layout={
            "height": 360,
            "margin": {"l": 60, "r": 60, "t": 20, "b": 50},
            "template": "plotly_white",
            "xaxis": {"title": {"text": "pose"}},
            "yaxis": {"title": {"text": "largest translation error (mm)"}},
            "yaxis2": {
                "title": {"text": "largest rotation error (deg)"},
                "overlaying": "y",
                "side": "right",
            },
        },
    )
    mc = data.get("monte_carlo")
    if not mc:
        return errors, None
    colors = set_colors(len(mc["bodies"]))
    traces = []
    px = mc["pose_indices"]

    def column_mm(rows: list[list[float | None]], j: int) -> FloatArray:
        out: FloatArray = np.array(
            [np.nan if r[j] is None else r[j] for r in rows], dtype=float
        )
        return 1e3 * out

    for j, name in enumerate(mc["bodies"]):
        mean = column_mm(mc["translation_mean"], j)
        std = column_mm(mc["translation_std"], j)
        traces += [
            go.Scatter(
                x=px + px[::-1],
                y=_values(mean + std) + _values((mean - std)[::-1]),
                fill="toself",
                fillcolor="rgba(200, 200, 200, 0.35)",
                line={"width": 0},
                hoverinfo="skip",
                showlegend=False,
                name=f"{html.escape(name)} ±1 std",
            ),
            go.Scatter(
                x=px,
                y=_values(mean),
                mode="lines+markers",
                line={"color": colors[j]},
                name=html.escape(name),
            ),
        ]
    montecarlo = go.Figure(
        data=traces,
        layout={
            "height": 400,
            "margin": {"l": 60, "r": 10, "t": 20, "b": 50},
            "template": "plotly_white",
            "xaxis": {"title": {"text": "pose"}},
            "yaxis": {"title": {"text": "mean translation error (mm)"}},
            "legend": {"title": {"text": "body (band: ±1 std)"}},
        },
    )
    return errors, montecarlo


def _verification_html(data: Mapping[str, Any] | None) -> str:
    if data is None:
        return (
            '<p class="note" id="tiso-verification">Not verified. <code>tiso verify'
            " DIR --plot</code> (add <code>--noise ...</code> for a Monte Carlo)"
            " checks that the solved rest lengths hold every pose and adds the"
            " result here.</p>"
        )
    poses = data["poses"]
    T = len(poses)
    held = sum(p["held"] for p in poses)
    tmax = [p["translation_error"] for p in poses if p["translation_error"] is not None]
    rmax = [p["rotation_error"] for p in poses if p["rotation_error"] is not None]
    largest = (
        f"; largest error {_fmt(max(tmax) * 1e3)} mm, {_fmt(math.degrees(max(rmax)))} deg"
        if tmax and rmax
        else ""
    )
    head = (
        f'<p id="tiso-verification"><b>{held}/{T} pose{"s" if T != 1 else ""} held</b>'
        f" ({html.escape(str(data['engine']))}{largest}; tolerance"
        f" {_fmt(data['translation_tol'] * 1e3)} mm,"
        f" {_fmt(math.degrees(data['rotation_tol']))} deg).</p>"
    )
    rows = []
    shown = [p for p in poses if not p["held"]]  # the poses that did not hold
    if not shown:
        return head
    for p in shown[:LISTED_VERIFIED_POSES]:
        te, re_ = p["translation_error"], p["rotation_error"]
        rows.append(
            f"<tr><td>{p['index']}</td><td>{'yes' if p['held'] else 'NO'}</td>"
            f"<td>{'—' if te is None else _fmt(te * 1e3)}</td>"
            f"<td>{'—' if re_ is None else _fmt(math.degrees(re_))}</td>"
            f"<td>{html.escape(', '.join(p['slack_cables'])) or '—'}</td>"
            f"<td>{html.escape(p['message']) if not p['held'] else ''}</td></tr>"
        )
    more = len(shown) - LISTED_VERIFIED_POSES
    table = (
        '<table class="summary" id="tiso-verification-table">\n<tr><th>pose</th>'
        "<th>held</th><th>error mm</th><th>error deg</th><th>slack cables</th>"
        "<th>why not</th></tr>\n" + "\n".join(rows) + "\n</table>"
    )
    if more > 0:
        table += f'\n<p class="note">and {more} more.</p>'
    return f"{head}\n{table}"


def _audit_html(data: Mapping[str, Any]) -> str:
    """The audit of a MuJoCo model (:meth:`tiso.AuditReport.to_dict`)."""
    own = data["own_rest_lengths"]

    def verdict(held: Any, text: str) -> str:
        if held is None:
            return f"not checked ({html.escape(text)})"
        return f"<b>{'hold' if held else 'DO NOT hold'}</b> the model's pose: {html.escape(text)}"

    T = int(data["num_poses"])
    failed = data["failed_poses"]
    head = (
        f'<ul id="tiso-audit"><li>{T - len(failed)}/{T} pose{"s" if T != 1 else ""}'
        " with certified least-energy tensions</li>"
        f"<li>{data['self_stress_states']} independent self-stress states,"
        f" {data['mechanisms']} mechanisms (at the model's pose)</li>"
        f"<li>the model's own rest lengths, in forward statics: {verdict(own['held_statics'], own['statics'])}</li>"
        f"<li>the model's own rest lengths, settled in MuJoCo: {verdict(own['held_mujoco'], own['mujoco'])}</li></ul>"
    )
    rows = []
    for c in data["cables"]:
        lo, hi, cap = c["min_tension_N"], c["max_tension_N"], c["limit_N"]
        own, ulo, uhi = (
            c["model_rest_length_m"],
            c["tiso_rest_length_min_m"],
            c["tiso_rest_length_max_m"],
        )
        tiso_u = (
            "—"
            if ulo is None
            else (_fmt(ulo) if ulo == uhi else f"{_fmt(ulo)}–{_fmt(uhi)}")
        )
        rows.append(
            f"<tr><td>{html.escape(c['name'] if 'name' in c else c['cable'])}</td>"
            f"<td>{'—' if own is None else _fmt(own)}</td><td>{tiso_u}</td>"
            f"<td>{'—' if lo is None else _fmt(lo)}</td><td>{'—' if hi is None else _fmt(hi)}</td>"
            f"<td>{'—' if cap is None else _fmt(cap)}</td>"
            f"<td>{len(c['saturated_poses'])}</td><td>{len(c['at_minimum_poses'])}</td>"
            f"<td>{len(c['must_push_poses'])}</td><td>{len(c['over_limit_poses'])}</td>"
            f"<td>{len(c['out_of_range_poses'])}</td></tr>"
        )
    table = (
        '<table class="summary" id="tiso-audit-table">\n<tr><th>cable</th>'
        "<th>model's rest length m</th><th>tiso's rest length m</th><th>min tension N</th>"
        "<th>max tension N</th><th>limit N</th><th>poses saturated</th>"
        "<th>poses at minimum</th><th>poses it must push</th>"
        "<th>poses over its limit</th><th>poses outside its length range</th></tr>\n"
        + "\n".join(rows)
        + "\n</table>"
    )
    return f"{head}\n{table}"


def _monte_carlo_note(mc: Mapping[str, Any]) -> str:
    noise = ", ".join(
        f"{k} {_fmt(v * (1e3 if k != 'stiffness_error' else 100))}"
        f" {'mm' if k != 'stiffness_error' else '%'}"
        for k, v in (
            ("resolution", mc["resolution"]),
            ("offset", mc["offset"]),
            ("stiffness_error", mc["stiffness_error"]),
        )
        if v
    )
    return (
        f'<p class="note">{mc["samples"]} runs (seed {mc["seed"]},'
        f" {html.escape(str(mc['engine']))}) with rest-length errors"
        f" ({html.escape(noise) or 'none'}): the mean translation error of each"
        " moving body over the runs, with one standard deviation (as"
        " pose_errors.png).</p>"
    )


# ------------------------------------------------------------------ summary
def _argmax(a: FloatArray) -> tuple[int, ...] | None:
    if not np.isfinite(a).any():
        return None
    idx = np.unravel_index(int(np.nanargmax(a)), a.shape)
    return tuple(int(i) for i in idx)


def _summary_rows(robot: Robot, traj: TrajectorySolution) -> list[tuple[str, str]]:
    T = traj.num_poses
    anchored = sum(b.anchored for b in robot.bodies)
    solved = traj.status.count("optimal")
    rows = [
        ("robot", html.escape(robot.name) if robot.name else "—"),
        ("dimension", f"{robot.dimension}D"),
        ("poses", str(T)),
        ("cables", str(robot.num_cables)),
        (
            "bodies",
            f"{robot.num_bodies}" + (f" ({anchored} anchored)" if anchored else ""),
        ),
        ("nodes", str(robot.num_nodes)),
        ("bars", str(robot.num_bars)),
        ("solved poses", f"{solved} of {T}"),
    ]
    at = _argmax(traj.tensions)
    if at is None:
        rows.append(("largest tension", "—"))
    else:
        t, i = at
        rows.append(
            (
                "largest tension",
                f"{_fmt(float(traj.tensions[t, i]))} N"
                f" (cable {html.escape(robot.cable_names[i])}, pose {t})",
            )
        )
    with np.errstate(invalid="ignore"):
        low = np.where(np.isfinite(traj.tensions), traj.tensions, np.inf)
    if np.isfinite(low).any():
        t, i = (int(v) for v in np.unravel_index(int(np.argmin(low)), low.shape))
        rows.append(
            (
                "smallest tension",
                f"{_fmt(float(traj.tensions[t, i]))} N"
                f" (cable {html.escape(robot.cable_names[i])}, pose {t})",
            )
        )
    else:
        rows.append(("smallest tension", "—"))
    at = _argmax(traj.equilibrium_residuals)
    rows.append(
        (
            "largest residual",
            "—"
            if at is None
            else f"{_fmt(float(traj.equilibrium_residuals[at[0]]))} N or N·m"
            f" (pose {at[0]})",
        )
    )
    if math.isfinite(traj.solve_time):
        per = traj.solve_time / max(T, 1)
        rows.append(
            ("solve time", f"{_fmt(traj.solve_time)} s ({_fmt(per * 1e3)} ms per pose)")
        )
    else:
        rows.append(("solve time", "not recorded"))
    rows.append(
        (
            "setup time",
            f"{_fmt(traj.setup_time)} s"
            if math.isfinite(traj.setup_time)
            else "not recorded",
        )
    )
    for status in STATUSES:
        rows.append((f"status {status}", str(traj.status.count(status))))
    return rows


def _summary_html(robot: Robot, traj: TrajectorySolution) -> str:
    rows = "\n".join(
        f'<tr><th scope="row">{k}</th><td>{v}</td></tr>'
        for k, v in _summary_rows(robot, traj)
    )
    table = f'<table class="summary" id="tiso-summary">\n{rows}\n</table>'
    if traj.failed:
        items = "\n".join(
            f"<li><b>pose {t}</b> ({html.escape(traj.status[t])}):"
            f" {html.escape(traj.messages[t])}</li>"
            for t in traj.failed
        )
        failed = (
            f"<h3>Failed poses ({len(traj.failed)})</h3>\n"
            f'<ul class="failed" id="tiso-failed">\n{items}\n</ul>'
        )
    else:
        failed = '<p class="note" id="tiso-failed">Every pose was solved.</p>'
    return f"{table}\n{failed}"


# ------------------------------------------------------------------ the page
def _figure_html(fig: Any, div_id: str) -> str:
    """A figure's div and script, without plotly.js (the page embeds it once)."""
    import plotly.io as pio

    return str(
        pio.to_html(
            fig,
            config=_PLOTLY_CONFIG,
            auto_play=False,
            include_plotlyjs=False,
            include_mathjax=False,
            full_html=False,
            div_id=div_id,
            default_height=f"{fig.layout.height}px",
        )
    )


def write_report(
    path: str | os.PathLike[str],
    robot: Robot,
    traj: TrajectorySolution,
    *,
    title: str | None = None,
    retractions: ArrayLike | None = None,
    summary: str | None = None,
    verification: Mapping[str, Any] | None = None,
    audit: Mapping[str, Any] | None = None,
) -> Path:
    """Write a self-contained HTML report of a solved trajectory.

    The file embeds plotly.js and makes no network request, so it opens
    offline. It shows the robot at every pose (a slider and a play button
    move through the poses; cables coloured by tension, hover a cable's
    midpoint for its tension, force density and rest length), the tension and
    rest length of every cable over the trajectory (and the retractions, when
    given), a summary table of the run and the messages of the failed poses.
    The file is written atomically (a temporary file in the same folder, then
    renamed), so a reader never sees half a report.

    Parameters
    ----------
    path : str or path-like
        The HTML file to write (its folder must exist); replaced if present.
    robot : Robot
    traj : TrajectorySolution
        A trajectory solved for `robot` (e.g. by :func:`tiso.solve_trajectory`).
    title : str, optional
        The page's heading; default the robot's name.
    retractions : array-like, shape (T, s), optional
        Motor retractions in m, e.g. ``traj.retractions(ex.calibration_lengths)``;
        charted when given.
    summary : str, optional
        One line under the heading, e.g. an example's ``summary``.
    verification : dict, optional
        A verification of the rest lengths, as
        :func:`tiso.verify.verification_data` makes it (``tiso verify DIR
        --plot`` keeps it in ``verification.json``); without one the
        section says how to get it.
    audit : dict, optional
        The audit of a MuJoCo model (:meth:`tiso.AuditReport.to_dict`), as
        a section of its own: the model's own rest lengths, self-stress
        states and mechanisms, and every cable's tension range.

    Returns
    -------
    Path
        `path`.

    Raises
    ------
    ModelError
        If `traj` was not solved for `robot`, or `retractions` has the wrong
        shape.
    """
    r = _check_inputs(robot, traj, retractions)
    path = Path(path)
    heading = title if title is not None else (robot.name or "tiso report")

    figures = [
        (
            "Robot",
            "Cables are coloured by tension (one scale for every pose; grey: the"
            " pose was not solved), bars are black; a cable at its minimum force"
            " density is dashed, at its minimum rest length dotted (a hollow"
            " circle at its middle), at its maximum tension dash-dotted (a cross)."
            " Anchored nodes are green squares, pinned nodes orange diamonds, as"
            " in the PNG figures. Move the slider to change the pose; hover a"
            " cable's midpoint for its values.",
            _robot_figure(robot, traj),
            ROBOT_DIV,
        ),
        (
            "Tensions",
            "Cable tension at every pose, in N. Shaded poses were not solved.",
            _time_figure(robot, traj, traj.tensions, ylabel="tension (N)", unit="N"),
            TENSIONS_DIV,
        ),
    ]
    if np.isfinite(traj.rest_lengths).any():
        figures.append(
            (
                "Rest lengths",
                "Cable rest length at every pose, in m (cables without a"
                " stiffness have none).",
                _time_figure(
                    robot, traj, traj.rest_lengths, ylabel="rest length (m)", unit="m"
                ),
                REST_LENGTHS_DIV,
            )
        )
    else:
        figures.append(
            (
                "Rest lengths",
                "No cable has a stiffness, so there are no rest lengths.",
                None,
                REST_LENGTHS_DIV,
            )
        )
    figures.append(
        (
            "Active bounds",
            "Which bound each cable is at in each pose, as in bounds.png (grey:"
            " the pose was not solved).",
            _bounds_figure(robot, traj),
            BOUNDS_DIV,
        )
    )
    if r is not None:
        figures.append(
            (
                "Retractions",
                "Motor retraction of every cable relative to the calibration"
                " pose, in m (positive: shorter than at calibration).",
                _time_figure(robot, traj, r, ylabel="retraction (m)", unit="m"),
                RETRACTIONS_DIV,
            )
        )

    parts = [
        "<!doctype html>",
        '<html lang="en">',
        "<head>",
        '<meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        '<meta name="generator" content="tiso">',
        f"<title>{html.escape(heading)}</title>",
        f"<style>{_CSS}</style>",
        # plotly.js, inline once (the page must open offline)
        f'<script type="text/javascript">{plotly_bundle(robot.dimension)}</script>',
        "</head>",
        "<body>",
        f"<h1>{html.escape(heading)}</h1>",
    ]
    if summary:
        parts.append(f'<p class="summary">{html.escape(summary)}</p>')
    parts += ["<h2>Summary</h2>", _summary_html(robot, traj)]
    if audit is not None:
        parts += ["<h2>Audit of the MuJoCo model</h2>", _audit_html(audit)]
    for name, note, fig, div_id in figures:
        parts += [f"<h2>{name}</h2>", f'<p class="note">{note}</p>']
        if fig is not None:
            parts.append(_figure_html(fig, div_id))
    parts += ["<h2>Verification</h2>", _verification_html(verification)]
    if verification is not None:
        errors, montecarlo = _verification_figures(verification)
        parts.append(_figure_html(errors, VERIFICATION_ERRORS_DIV))
        if montecarlo is not None:
            parts += [
                "<h3>Monte Carlo</h3>",
                _monte_carlo_note(verification["monte_carlo"]),
                _figure_html(montecarlo, MONTE_CARLO_DIV),
            ]
    parts += ["</body>", "</html>", ""]
    write_atomic(path, "\n".join(parts))
    return path


# ----------------------------------------------------------------- sweeps
SWEEP_DIV = "tiso-sweep-{}"


def _sweep_figure(
    ds: Any, index: Mapping[str, int], x: str, y: str, points: bool,
    scale: Mapping[str, float],
) -> Any:  # fmt: skip
    """One map: square markers coloured by the largest tension where solved
    (on the colour scale `scale`, plotly's cmin and cmax, or its own where
    empty), grey where not, the margins in the hover."""
    import plotly.graph_objects as go

    sel = ds.isel(dict(index))
    status = np.asarray(sel["status"].values)
    if points:
        X, Y = axis_values(ds, x)[0], axis_values(ds, y)[0]
    else:
        sel = sel.transpose(y, x, ...)
        status = np.asarray(sel["status"].values)
        gx, gy = np.meshgrid(axis_values(ds, x)[0], axis_values(ds, y)[0])
        X, Y = gx, gy
    tmax = np.asarray(sel["max_tension"].values, dtype=float)
    lower, upper = (np.asarray(m.values, dtype=float) for m in sweep_margins(sel))
    names = np.asarray(ds["cable"].values)
    cable = np.asarray(sel["max_tension_cable"].values)
    solved = (status == 0).ravel()
    X, Y, tmax, lower, upper, cable = (
        a.ravel() for a in (X, Y, tmax, lower, upper, cable)
    )
    ux, uy = axis_values(ds, x)[1], axis_values(ds, y)[1]
    texts = [
        f"{x} = {xv:.4g} {ux}<br>{y} = {yv:.4g} {uy}<br>"
        + (
            f"largest tension {t:.4g} N ({names[c]})<br>margins off a bound: lower {lo:.3g} N, upper {up:.3g} N"
            if ok
            else "not solved (infeasible or invalid)"
        )
        for xv, yv, t, c, lo, up, ok in zip(
            X, Y, tmax, cable, lower, upper, solved, strict=True
        )
    ]
    hover = np.array(texts, dtype=object)
    fig = go.Figure()
    fig.add_trace(
        go.Scatter(
            x=X[~solved], y=Y[~solved], mode="markers", name="not solved",
            marker={"symbol": "square", "color": "#d0d0d0", "size": 9},
            hovertext=hover[~solved], hoverinfo="text",
        )
    )  # fmt: skip
    fig.add_trace(
        go.Scatter(
            x=X[solved], y=Y[solved], mode="markers", name="solved",
            marker={"symbol": "square", "size": 9, "color": tmax[solved],
                    "colorscale": "Viridis", "colorbar": {"title": "N"}, **scale},
            hovertext=hover[solved], hoverinfo="text",
        )
    )  # fmt: skip
    fixed = ", ".join(axis_at(ds, d, i) for d, i in index.items())
    fig.update_layout(
        title=f"largest tension, {solved.mean():.0%} solved" + (f" ({fixed})" if fixed else ""),
        xaxis_title=axis_title(ds, x),
        yaxis_title=axis_title(ds, y),
        height=460, template="plotly_white",
        legend={"orientation": "h", "x": 0, "y": 1.02, "yanchor": "bottom"},
    )  # fmt: skip
    return fig


def write_sweep_report(
    path: str | os.PathLike[str],
    ds: Any,
    *,
    title: str | None = None,
    summary: Sequence[str] = (),
) -> Path:
    """Write a self-contained HTML page of a sweep's maps (offline: plotly.js
    inline): per value of the first other axis (at most 6), the largest
    tension over the last two pose axes, grey where not solved, each
    point's margins in its hover; `summary` lines on top. Written
    atomically.

    Parameters
    ----------
    path : str or path-like
    ds : xarray.Dataset
        A sweep (:func:`tiso.sweep`, :func:`tiso.open_sweep`).
    title : str, optional
    summary : sequence of str, optional
        Lines to show (e.g. :func:`tiso.sweeps.summary`).
    """
    path = Path(path)
    try:
        x, y, rest, points = sweep_plane(ds)
    except ValueError as err:
        raise ModelError(str(err)) from None
    panels = [{rest[0]: k} for k in range(min(6, ds[rest[0]].size))] if rest else [{}]
    heading = title or f"sweep of {ds.attrs.get('robot', 'a robot')}"
    parts = [
        "<!doctype html>",
        '<html lang="en">',
        "<head>",
        '<meta charset="utf-8">',
        '<meta name="generator" content="tiso">',
        f"<title>{html.escape(heading)}</title>",
        f"<style>{_CSS}</style>",
        f'<script type="text/javascript">{plotly_bundle(2)}</script>',
        "</head>",
        "<body>",
        f"<h1>{html.escape(heading)}</h1>",
    ]
    if summary:
        parts.append(
            "<ul>" + "".join(f"<li>{html.escape(s)}</li>" for s in summary) + "</ul>"
        )
    parts.append(
        '<p class="note">Each square is a point of the sweep: coloured by its largest'
        " tension where solved, grey where not. Hover for the cable and the smallest"
        " margins to a lower and an upper bound of the cables not at one, in N.</p>"
    )
    # (one colour scale on every map of the page: the sweep's range)
    span = sweep_range(ds, "max_tension")
    scale = {} if span is None else {"cmin": span[0], "cmax": span[1]}
    for k, index in enumerate(panels):
        parts.append(
            _figure_html(
                _sweep_figure(ds, index, x, y, points, scale), SWEEP_DIV.format(k)
            )
        )
    parts += ["</body>", "</html>", ""]
    write_atomic(path, "\n".join(parts))
    return path
