"""The HTML report: one self-contained file, checked as text and in a real browser."""

from __future__ import annotations

import html
import os
import re
import shutil
import tempfile
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import plotly.offline
import pytest
from plotly.io.json import to_json_plotly

import tiso
from tiso.report import write_report

CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--headless=new",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--disable-quic",
]


class _Page(HTMLParser):
    """Tags with their attributes, and the summary table as {header: cell text}."""

    def __init__(self) -> None:
        super().__init__()
        self.tags: list[tuple[str, dict[str, str | None]]] = []
        self.summary: dict[str, str] = {}
        self._in_summary = False
        self._cell: str | None = None
        self._text = ""
        self._header = ""

    def handle_starttag(self, tag, attrs):
        self.tags.append((tag, dict(attrs)))
        if tag == "table" and dict(attrs).get("id") == "tiso-summary":
            self._in_summary = True
        if self._in_summary and tag in ("th", "td"):
            self._cell, self._text = tag, ""

    def handle_endtag(self, tag):
        if tag == "table":
            self._in_summary = False
        if self._in_summary and tag == self._cell:
            if tag == "th":
                self._header = self._text.strip()
            else:
                self.summary[self._header] = self._text.strip()
            self._cell = None

    def handle_data(self, data):
        if self._cell is not None:
            self._text += data


def _parse(text: str) -> _Page:
    page = _Page()
    page.feed(text)
    return page


def _number(cell: str) -> float:
    match = re.match(r"\s*([-+0-9.eE]+)", cell)
    assert match, f"no number in {cell!r}"
    return float(match.group(1))


@pytest.fixture(scope="module")
def solved():
    """Example name -> (example, trajectory), solved once for the module."""
    out = {}
    for name in ("spine2d-bending", "quadruped-bending"):
        ex = tiso.load_example(name)
        out[name] = (ex, ex.solve())
    ex = tiso.load_example("spine2d-bending")
    # a limit between the poses' largest tensions: the first half fails
    out["spine2d-bending-limited"] = (ex, ex.solve(max_tension=61.0))
    return out


@pytest.fixture(scope="module")
def reports(solved, tmp_path_factory):
    """Example name -> (example, trajectory, report path)."""
    folder = tmp_path_factory.mktemp("reports")
    out = {}
    for name, (ex, traj) in solved.items():
        path = write_report(
            folder / f"{name}.html", ex.robot, traj, title=name, summary=ex.summary
        )
        out[name] = (ex, traj, path)
    return out


# --------------------------------------------------------------- plain checks
@pytest.mark.parametrize("name", ["spine2d-bending", "quadruped-bending"])
def test_report_is_self_contained(reports, name):
    from tiso.report import plotly_bundle

    ex, traj, path = reports[name]
    text = path.read_text(encoding="utf-8")
    bundle = plotly_bundle(ex.robot.dimension)
    assert text.count(bundle) == 1  # plotly.js inline, once for every plot
    page = _parse(text)
    scripts = [attrs for tag, attrs in page.tags if tag == "script"]
    assert scripts and not any("src" in attrs for attrs in scripts)
    fetching = {"link", "img", "iframe", "object", "embed", "source", "audio", "video"}
    assert not [tag for tag, _ in page.tags if tag in fetching]
    assert not [
        (tag, attrs)
        for tag, attrs in page.tags
        if any(k in ("src", "href", "srcset", "data") for k in attrs)
    ]
    rest = text.replace(bundle, "")
    # the page itself (everything but plotly.js's own source) names no URL at all
    for needle in ("http:", "https:", "//cdn", "@import", "url(", "mathjax.js", "tex-"):
        assert needle not in rest.lower(), needle


#: the largest report of each example (MB), and of plotly.js in it: plotly.js
#: was 4.8 MB of every report (5.0 to 5.3 MB) before issue 15
REPORT_MB = {"spine2d-bending": (1.6, 1.25), "quadruped-bending": (2.4, 1.8)}


@pytest.mark.parametrize("name", ["spine2d-bending", "quadruped-bending"])
def test_report_is_small(reports, name):
    # one minified plotly.js bundle of only the trace types the page draws
    # (scatter in 2D; scatter and scatter3d in 3D), and numbers to 8 digits
    from tiso.report import BUNDLED_PLOTLYJS_VERSION, plotly_bundle

    ex, traj, path = reports[name]
    page, js = REPORT_MB[name]
    bundle = plotly_bundle(ex.robot.dimension)
    assert len(bundle.encode()) < js * 1e6
    assert path.stat().st_size < page * 1e6, path.stat().st_size
    header = bundle[:200]
    assert "plotly.js" in header and f"v{BUNDLED_PLOTLYJS_VERSION}" in header
    assert len(plotly.offline.get_plotlyjs()) > 4e6  # what it was


def test_plotly_bundle_is_plotlys_own_for_another_major_version(monkeypatch):
    # figures made by a plotly whose plotly.js is of another major version get
    # that plotly.js in full, not tiso's partial bundle
    import functools

    import tiso.report as report

    monkeypatch.setattr(plotly.offline, "get_plotlyjs_version", lambda: "9.0.0")
    monkeypatch.setattr(
        report, "plotly_bundle", functools.lru_cache(report.plotly_bundle.__wrapped__)
    )
    assert report.plotly_bundle(2) == plotly.offline.get_plotlyjs()


@pytest.mark.parametrize("name", ["spine2d-bending", "quadruped-bending"])
def test_report_names_every_cable(reports, name):
    ex, traj, path = reports[name]
    text = path.read_text(encoding="utf-8")
    for cable in ex.robot.cable_names:
        assert f'"{cable}"' in text  # a trace (legend) name
        # its hover text, as plotly writes it into the page's script
        assert to_json_plotly(f"<b>{cable}</b>")[1:-1] in text
    assert html.escape(ex.summary) in text
    assert f"<title>{name}</title>" in text


@pytest.mark.parametrize(
    "name", ["spine2d-bending", "quadruped-bending", "spine2d-bending-limited"]
)
def test_summary_table_numbers(reports, name):
    ex, traj, path = reports[name]
    robot = ex.robot
    table = _parse(path.read_text(encoding="utf-8")).summary
    assert table["robot"] == robot.name
    assert table["poses"] == str(traj.num_poses)
    assert table["cables"] == str(robot.num_cables)
    assert _number(table["bodies"]) == robot.num_bodies
    solved = traj.status.count("optimal")
    assert table["solved poses"] == f"{solved} of {traj.num_poses}"
    for status in ("optimal", "infeasible", "invalid", "solver_error"):
        assert table[f"status {status}"] == str(traj.status.count(status))
    F = traj.tensions
    assert _number(table["largest tension"]) == pytest.approx(np.nanmax(F), rel=1e-3)
    t, i = np.unravel_index(np.nanargmax(F), F.shape)
    assert f"cable {robot.cable_names[i]}, pose {t}" in table["largest tension"]
    assert _number(table["smallest tension"]) == pytest.approx(np.nanmin(F), rel=1e-3)
    assert _number(table["largest residual"]) == pytest.approx(
        np.nanmax(traj.equilibrium_residuals), rel=1e-3
    )
    assert _number(table["solve time"]) == pytest.approx(traj.solve_time, rel=1e-3)


def test_redrawn_report_shows_the_saved_solve_and_setup_times(tmp_path, capsys):
    # `tiso plot DIR` draws the report from results.json: the times are the run's
    import json

    from tiso.cli import main

    out = tmp_path / "res"
    assert main(["run", "spine2d-single", "--out", str(out)]) == 0
    data = json.loads((out / "results.json").read_text(encoding="utf-8"))
    assert main(["plot", str(out)]) == 0
    table = _parse((out / "report.html").read_text(encoding="utf-8")).summary
    assert _number(table["solve time"]) == pytest.approx(data["solve_time"], rel=1e-3)
    assert "per pose" in table["solve time"]
    assert _number(table["setup time"]) == pytest.approx(data["setup_time"], rel=1e-3)
    # results of a tiso that kept no times: said so, not "0 s"
    for key in ("solve_time", "setup_time"):
        del data[key]
    (out / "results.json").write_text(json.dumps(data), encoding="utf-8")
    (out / "tiso-manifest.json").unlink(missing_ok=True)  # the folder is edited
    assert main(["plot", str(out)]) == 0
    table = _parse((out / "report.html").read_text(encoding="utf-8")).summary
    assert table["solve time"] == "not recorded"
    assert table["setup time"] == "not recorded"


def _png_markers(ax):
    """gid -> (marker path vertices, face colour) of the node markers of a plot."""
    out = {}
    for c in ax.collections:
        gid = c.get_gid() or ""
        if gid in ("nodes", "anchored_nodes", "pinned_nodes"):
            out[gid] = (c.get_paths()[0].vertices, tuple(c.get_facecolor()[0]))
    return out


@pytest.mark.parametrize(
    "name", ["spine2d-bending", "quadruped-bending", "spine2d-bending-limited"]
)
def test_report_and_figures_speak_one_visual_language(solved, name):
    # the same node markers and colours, and the same line style for a cable
    # at a bound, in robot.png and in the report
    import matplotlib.pyplot as plt
    from matplotlib.colors import to_hex
    from matplotlib.markers import MarkerStyle

    from tiso.plot import plot_robot
    from tiso.report import _robot_figure

    ex, traj = solved[name]
    robot = ex.robot
    t = next(t for t, s in enumerate(traj.status) if s == "optimal")
    ax = plot_robot(robot, traj.solutions[t])
    png = _png_markers(ax)
    fig = _robot_figure(robot, traj)
    nodes = next(tr for tr in fig.data if tr.name == "nodes")
    anchored = ~robot.free_nodes
    pinned = np.zeros(robot.num_nodes, dtype=bool)
    pinned[robot.pinned_nodes] = True
    plotly_of = {"s": "square", "D": "diamond", "o": "circle"}
    kinds = (("anchored_nodes", anchored & ~pinned), ("pinned_nodes", pinned))
    for gid, mask in kinds:
        if not mask.any():
            assert gid not in png
            continue
        verts, face = png[gid]

        def path_of(m):
            style = MarkerStyle(m)
            return style.get_path().transformed(style.get_transform()).vertices

        marker = next(
            m
            for m in plotly_of
            if path_of(m).shape == verts.shape and np.allclose(path_of(m), verts)
        )
        for j in np.flatnonzero(mask):
            assert nodes.marker.symbol[j] == plotly_of[marker]
            assert nodes.marker.color[j] == to_hex(face)
    free = ~anchored & ~pinned
    assert {nodes.marker.color[j] for j in np.flatnonzero(free)} == {
        to_hex(png["nodes"][1])
    }
    plt.close(ax.figure)
    # cables: the figures' line style of each bound, pose by pose
    dash_of = {"-": "solid", "--": "dash", ":": "dot", "-.": "dashdot"}
    png_style = {
        "": "-",
        "min_force_density": "--",
        "min_rest_length": ":",
        "max_tension": "-.",
    }
    frames = {f.name: f for f in fig.frames}
    for t in range(traj.num_poses):
        cables = frames[f"pose {t}"].data[: robot.num_cables]
        for i, tr in enumerate(cables):
            if traj.status[t] == "optimal":
                bound = traj.active_bounds[t][i]
                assert tr.line.dash == dash_of[png_style[bound]], (t, i, bound)
            else:  # grey and solid, as the animation draws an unsolved pose
                assert tr.line.dash == "solid"
                assert tr.line.color == "rgb(153, 153, 153)"


@pytest.mark.parametrize(
    "name", ["spine2d-bending", "quadruped-bending", "spine2d-bending-limited"]
)
def test_bounds_chart_shows_every_cable_at_every_pose(solved, name):
    # as bounds.png: which bound each cable is at in each pose, failed poses apart
    from tiso.plot import BOUND_CODES
    from tiso.report import _bounds_figure

    ex, traj = solved[name]
    s, T = ex.robot.num_cables, traj.num_poses
    fig = _bounds_figure(ex.robot, traj)
    seen = np.full((s, T), -1)
    for tr in fig.data:
        code = tr.meta["code"]
        xs, ys = list(tr.x), list(tr.y)
        for k in range(0, len(xs), 3):  # segments: start, end, gap
            assert xs[k + 2] is None and ys[k] == ys[k + 1]
            lo, hi = xs[k] + 0.5, xs[k + 1] - 0.5
            for p in range(int(round(lo)), int(round(hi)) + 1):
                assert seen[int(ys[k]), p] == -1  # each cell once
                seen[int(ys[k]), p] = code
    want = np.array(
        [
            [
                4 if t in traj.failed else BOUND_CODES[traj.active_bounds[t][i]]
                for t in range(T)
            ]
            for i in range(s)
        ]
    )
    np.testing.assert_array_equal(seen, want)
    assert list(fig.layout.yaxis.ticktext) == list(ex.robot.cable_names)


def test_report_has_a_bounds_chart_and_a_verification_section(tmp_path, solved):
    ex = tiso.load_example("spine2d-hardware")
    traj = tiso.solve_trajectory(ex.robot, ex.poses[:4], **ex.options)
    path = write_report(tmp_path / "r.html", ex.robot, traj)
    text = path.read_text(encoding="utf-8")
    assert 'id="tiso-bounds"' in text
    # not verified: the report says how to verify
    assert 'id="tiso-verification"' in text and "tiso verify" in text
    from tiso.verify import verification_data

    report = tiso.verify_solution(ex.robot, ex.poses[:4], traj)
    mc = tiso.monte_carlo(ex.robot, ex.poses[:4], traj, offset=5e-4, samples=2)
    data = verification_data(report, mc)
    path = write_report(tmp_path / "v.html", ex.robot, traj, verification=data)
    text = path.read_text(encoding="utf-8")
    assert "4/4 poses held" in text
    assert 'id="tiso-verification-errors"' in text  # the largest error per pose
    assert 'id="tiso-monte-carlo"' in text and "2 runs" in text
    assert 'id="tiso-verification-table"' not in text  # every pose held
    # a pose that did not hold is listed with why
    data["poses"][2].update(held=False, message="unstable <here>", slack_cables=["HB"])
    path = write_report(tmp_path / "w.html", ex.robot, traj, verification=data)
    text = path.read_text(encoding="utf-8")
    assert "3/4 poses held" in text and 'id="tiso-verification-table"' in text
    assert "<td>2</td><td>NO</td>" in text and "unstable &lt;here&gt;" in text


def test_failed_poses_are_listed_with_their_messages(reports):
    ex, traj, path = reports["spine2d-bending-limited"]
    assert 0 < len(traj.failed) < traj.num_poses
    text = path.read_text(encoding="utf-8")
    items = re.findall(r"<li><b>pose (\d+)</b> \((\w+)\): (.*?)</li>", text, re.S)
    assert [int(t) for t, _, _ in items] == traj.failed
    for t, status, message in items:
        assert status == traj.status[int(t)]
        assert message == html.escape(traj.messages[int(t)])
    assert "Every pose was solved" not in text
    ok = reports["spine2d-bending"][2].read_text(encoding="utf-8")
    assert "Every pose was solved" in ok and "<li><b>pose" not in ok


def test_retractions_and_rest_lengths_are_charted_when_there_are_some(tmp_path):
    ex = tiso.load_example("spine2d-hardware")
    traj = ex.solve()
    retractions = traj.retractions(ex.calibration_lengths)
    with_r = write_report(tmp_path / "a.html", ex.robot, traj, retractions=retractions)
    text = with_r.read_text(encoding="utf-8")
    assert 'id="tiso-retractions"' in text and 'id="tiso-rest-lengths"' in text
    assert "<h1>spine2d-hardware</h1>" in text  # the title defaults to the robot's name
    without = write_report(tmp_path / "b.html", ex.robot, traj, title="rig <1>")
    text = without.read_text(encoding="utf-8")
    assert 'id="tiso-retractions"' not in text
    assert "<h1>rig &lt;1&gt;</h1>" in text
    # the quadruped's cables have no stiffness: no rest-length chart, a note instead
    quadruped = tiso.load_example("quadruped-bending")
    path = write_report(
        tmp_path / "c.html", quadruped.robot, quadruped.solve(), title="q"
    )
    text = path.read_text(encoding="utf-8")
    assert 'id="tiso-rest-lengths"' not in text
    assert "no rest lengths" in text


def test_bad_inputs_raise_and_leave_no_file(solved, tmp_path):
    ex, traj = solved["spine2d-bending"]
    other, _ = solved["quadruped-bending"]
    with pytest.raises(tiso.ModelError, match="not solved for `robot`"):
        write_report(tmp_path / "x.html", other.robot, traj)
    with pytest.raises(
        tiso.ModelError, match=r"`retractions` must have shape \(20, 16\)"
    ):
        write_report(tmp_path / "x.html", ex.robot, traj, retractions=np.zeros(16))
    with pytest.raises(tiso.ModelError, match="must be a tiso.TrajectorySolution"):
        write_report(tmp_path / "x.html", ex.robot, "traj")
    assert list(tmp_path.iterdir()) == []


def test_writing_is_atomic(solved, tmp_path, monkeypatch):
    ex, traj = solved["spine2d-bending"]
    path = tmp_path / "report.html"
    path.write_text("old")
    assert write_report(str(path), ex.robot, traj) == path
    assert path.read_text(encoding="utf-8").startswith("<!doctype html>")
    assert [p.name for p in tmp_path.iterdir()] == ["report.html"]

    def fail(src, dst):
        raise OSError("disk full")

    path.write_text("old")
    monkeypatch.setattr(os, "replace", fail)
    with pytest.raises(OSError, match="disk full"):
        write_report(path, ex.robot, traj)
    assert path.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["report.html"]


# ------------------------------------------------------------ in the browser
@pytest.fixture(scope="module")
def browser():
    """Debian's chromium, headless, with a fresh profile, driven by playwright."""
    sync_api = pytest.importorskip(
        "playwright.sync_api", reason="playwright is not installed"
    )
    if not CHROMIUM.exists():
        pytest.skip(f"no chromium at {CHROMIUM} (Debian: apt-get install chromium)")
    profile = tempfile.mkdtemp(prefix="tiso-chromium-")
    with sync_api.sync_playwright() as p:
        context = p.chromium.launch_persistent_context(
            profile,
            executable_path=str(CHROMIUM),
            args=CHROMIUM_ARGS,
            headless=True,
            viewport={"width": 1280, "height": 900},
        )
        try:
            yield context
        finally:
            context.close()
            shutil.rmtree(profile, ignore_errors=True)


# what the page shows of the robot plot: every trace's coordinates, the slider's
# position and the midpoint markers' colours (the tensions)
_READ_ROBOT = """() => {
    const gd = document.getElementById('tiso-robot');
    const n = gd.data.length;
    return {
        coords: gd.data.map(t => [t.x, t.y, t.z === undefined ? null : t.z]),
        active: gd._fullLayout.sliders[0].active,
        tensions: gd.data[n - 1].marker.color,
        hover: gd.data[n - 1].hovertext,
        names: gd.data.map(t => t.name),
    };
}"""

# true once the drawn traces are those of the frame the slider points at
_SHOWS_ACTIVE_FRAME = """() => {
    const gd = document.getElementById('tiso-robot');
    const active = gd._fullLayout.sliders[0].active;
    if (active === 0) return false;
    const frame = gd._transitionData._frameHash['pose ' + active];
    return frame.data.every((t, k) =>
        JSON.stringify(t.x) === JSON.stringify(gd.data[k].x)
        && JSON.stringify(t.y) === JSON.stringify(gd.data[k].y));
}"""


def _midpoints(robot, traj, t):
    X = traj.node_coordinates[t]
    return 0.5 * (X[robot.cable_nodes[:, 0]] + X[robot.cable_nodes[:, 1]])


def _as_floats(values):
    return np.array([np.nan if v is None else v for v in values], dtype=float)


@pytest.mark.parametrize(
    "name", ["spine2d-bending", "quadruped-bending", "spine2d-bending-limited"]
)
def test_report_in_a_browser(browser, reports, name, tmp_path):
    from PIL import Image

    ex, traj, path = reports[name]
    robot, d, s = ex.robot, ex.robot.dimension, ex.robot.num_cables
    url = path.resolve().as_uri()
    page = browser.new_page()
    console, errors, requests = [], [], []
    page.on("console", lambda m: console.append((m.type, m.text)))
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.on("request", lambda r: requests.append(r.url))
    try:
        page.goto(url, wait_until="load")
        page.wait_for_selector("#tiso-robot .main-svg", state="attached")
        page.wait_for_selector("#tiso-tensions .main-svg", state="attached")
        before = page.evaluate(_READ_ROBOT)

        # the first pose is drawn: midpoints where the solution's nodes are,
        # coloured by its tensions, with every cable's values on hover
        assert before["active"] == 0
        mid = _midpoints(robot, traj, 0)
        for k in range(d):
            np.testing.assert_allclose(_as_floats(before["coords"][-1][k]), mid[:, k])
        np.testing.assert_allclose(
            _as_floats(before["tensions"]), traj.tensions[0], equal_nan=True
        )
        assert before["names"][:s] == list(robot.cable_names)
        for cable, text in zip(robot.cable_names, before["hover"], strict=True):
            assert text.startswith(f"<b>{cable}</b>")
            if traj.status[0] == "optimal":
                assert " N<br>" in text and " N/m<br>" in text and "rest length" in text
            else:
                assert "not solved" in text
        assert page.locator("#tiso-robot .colorbar").count() == 1
        legend = page.locator("#tiso-tensions .legendtext").all_text_contents()
        assert legend == list(robot.cable_names)

        # hovering a cable's midpoint (2D: real mouse; a 3D scene is WebGL)
        page.locator("#tiso-robot").scroll_into_view_if_needed()
        if d == 2:
            xy = page.evaluate(
                """() => {
                    const gd = document.getElementById('tiso-robot');
                    const fl = gd._fullLayout, t = gd.data[gd.data.length - 1];
                    const box = gd.getBoundingClientRect();
                    return [box.left + fl.xaxis._offset + fl.xaxis.l2p(t.x[0]),
                            box.top + fl.yaxis._offset + fl.yaxis.l2p(t.y[0])];
                }"""
            )
            page.mouse.move(*xy)
            label = page.locator("#tiso-robot .hoverlayer .hovertext")
            label.wait_for(timeout=5000)
            assert robot.cable_names[0] in label.text_content()

        # moving the slider (a real click on its rail) draws another pose
        rail = page.locator("#tiso-robot .slider-rail-touch-rect").bounding_box()
        assert rail is not None
        page.mouse.click(
            rail["x"] + 0.75 * rail["width"], rail["y"] + rail["height"] / 2
        )
        page.wait_for_function(_SHOWS_ACTIVE_FRAME, timeout=10_000)
        after = page.evaluate(_READ_ROBOT)
        t = after["active"]
        assert 0 < t < traj.num_poses
        assert after["coords"] != before["coords"]
        mid = _midpoints(robot, traj, t)
        for k in range(d):
            np.testing.assert_allclose(_as_floats(after["coords"][-1][k]), mid[:, k])
        np.testing.assert_allclose(
            _as_floats(after["tensions"]), traj.tensions[t], equal_nan=True
        )

        shot = tmp_path / f"{name}.png"
        page.locator("#tiso-robot").screenshot(path=str(shot))
        page.screenshot(path=str(tmp_path / f"{name}-page.png"), full_page=True)
    finally:
        page.close()

    assert errors == []
    assert [text for kind, text in console if kind == "error"] == []
    assert [
        u for u in requests if u != url and not u.startswith(("data:", "blob:"))
    ] == []
    pixels = np.asarray(Image.open(shot).convert("RGB"), dtype=float)
    assert pixels.std() > 20
    assert len(np.unique(pixels.reshape(-1, 3), axis=0)) > 50


@pytest.mark.parametrize("name", ["spine2d-bending", "quadruped-bending"])
def test_tension_chart_colours_and_markers_are_the_figures(solved, name):
    """Each cable has one colour (and, within its body pair, one marker) in
    tensions.png and in the report's tension chart (a new user saw the two
    disagree)."""
    import matplotlib.pyplot as plt
    from matplotlib.colors import to_hex

    from tiso.plot import plot_tensions
    from tiso.report import _time_figure
    from tiso.style import SET_MARKERS

    ex, traj = solved[name]
    robot = ex.robot
    ax = plot_tensions(traj, robot)
    png = {line.get_gid(): line for line in ax.lines if line.get_gid()}
    fig = _time_figure(robot, traj, traj.tensions, ylabel="tension (N)", unit="N")
    assert [tr.name for tr in fig.data] == list(robot.cable_names)
    for tr in fig.data:
        line = png[f"cable:{tr.name}"]
        assert tr.line.color == to_hex(line.get_color())
        assert tr.marker.symbol == SET_MARKERS[line.get_marker()]
        assert "markers" in tr.mode
    plt.close(ax.figure)
    # told apart: no two cables share both colour and marker
    styles = {(tr.line.color, tr.marker.symbol) for tr in fig.data}
    assert len(styles) == robot.num_cables
    # the paper's colours, set by set: red, green, blue, magenta
    from tiso.plot import cable_sets

    paper = [to_hex(c) for c in ("tab:red", "tab:green", "tab:blue", "m")]
    firsts = [fig.data[m[0]].line.color for _, m in cable_sets(robot)][:4]
    assert firsts == paper[: len(firsts)]
