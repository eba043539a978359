"""Pictures: what is drawn matches the robot and its solution, not just that it runs."""

from __future__ import annotations

import dataclasses
import shutil
import subprocess
import sys
import warnings

import matplotlib
import matplotlib.pyplot as plt
import numpy as np
import pytest
from matplotlib.colors import to_hex, to_rgba
from PIL import Image

import tiso
from tiso.plot import (
    BOUND_CODES,
    animate,
    cable_sets,
    paper_figures,
    plot_active_bounds,
    plot_robot,
    plot_tensions,
)

BOUND_STYLE = {
    "": "-",
    "min_force_density": "--",
    "min_rest_length": ":",
    "max_tension": "-.",
}


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


@pytest.fixture(scope="module")
def spine():
    ex = tiso.load_example("spine2d-bending")
    return ex, ex.solve()


@pytest.fixture(scope="module")
def quadruped():
    ex = tiso.load_example("quadruped-bending")
    return ex, ex.solve()


def by_gid(artists, prefix):
    """Artists whose gid starts with `prefix`, keyed by the rest of the gid."""
    return {
        a.get_gid()[len(prefix) :]: a
        for a in artists
        if (a.get_gid() or "").startswith(prefix)
    }


def colorbar_axes(fig):
    return [a for a in fig.axes if a.get_label() == "<colorbar>"]


def body_pair(robot, i):
    j, k = robot.cable_nodes[i]
    return frozenset((int(robot.body_of_node[j]), int(robot.body_of_node[k])))


# ------------------------------------------------------------------ plot_robot
@pytest.mark.parametrize("name", ["spine", "quadruped"])
def test_plot_robot_draws_one_line_per_cable_and_bar(name, request):
    ex, traj = request.getfixturevalue(name)
    robot = ex.robot
    ax = plot_robot(robot, traj.solutions[-1])
    assert (ax.name == "3d") == (robot.dimension == 3)
    assert len(ax.lines) == robot.num_cables + robot.num_bars
    cables = by_gid(ax.lines, "cable:")
    bars = by_gid(ax.lines, "bar:")
    assert set(cables) == set(robot.cable_names)
    assert set(bars) == {str(i) for i in range(robot.num_bars)}
    # the lines join the right nodes of the pose drawn
    X = traj.node_coordinates[-1]
    for i, name_ in enumerate(robot.cable_names):
        data = np.array(
            cables[name_].get_data_3d()
            if robot.dimension == 3
            else cables[name_].get_xydata().T
        )
        j, k = robot.cable_nodes[i]
        np.testing.assert_allclose(data[:, 0], X[j])
        np.testing.assert_allclose(data[:, -1], X[k])
    for i, (j, k) in enumerate(robot.bar_nodes):
        line = bars[str(i)]
        data = np.array(
            line.get_data_3d() if robot.dimension == 3 else line.get_xydata().T
        )
        np.testing.assert_allclose(data.T, X[[j, k]])
        assert to_rgba(line.get_color()) == to_rgba("k")
        assert line.get_linewidth() > max(c.get_linewidth() for c in cables.values())


@pytest.mark.parametrize("name", ["spine", "quadruped"])
def test_cable_colours_follow_the_tensions(name, request):
    ex, traj = request.getfixturevalue(name)
    robot, F = ex.robot, traj.tensions[-1]
    ax = plot_robot(robot, traj.solutions[-1], cmap="viridis")
    cmap = matplotlib.colormaps["viridis"]
    lut = cmap(np.linspace(0, 1, cmap.N))
    cables = by_gid(ax.lines, "cable:")
    position = np.array(
        [
            np.argmin(np.abs(lut - to_rgba(cables[n].get_color())).sum(axis=1))
            for n in robot.cable_names
        ]
    )
    top = int(np.argmax(F))
    assert to_rgba(cables[robot.cable_names[top]].get_color()) == pytest.approx(
        cmap(1.0)
    )
    order = np.argsort(F, kind="stable")
    assert np.all(np.diff(position[order]) >= 0)  # monotone in the tension
    np.testing.assert_allclose(position / (cmap.N - 1), F / F.max(), atol=1.5 / cmap.N)
    (cax,) = colorbar_axes(ax.figure)
    assert cax.get_ylim() == pytest.approx((0.0, F.max()))
    assert cax.get_ylabel() == "tension (N)"


def _colour_positions(lines, names, cmap):
    """Where on `cmap` (0..1) each named cable's colour lies."""
    lut = cmap(np.linspace(0, 1, cmap.N))
    return np.array(
        [
            np.argmin(np.abs(lut - to_rgba(lines[n].get_color())).sum(axis=1))
            for n in names
        ]
    ) / (cmap.N - 1)


def test_plot_robot_takes_the_top_of_its_colour_scale(spine):
    ex, traj = spine
    top = 2.0 * float(np.nanmax(traj.tensions))
    ax = plot_robot(ex.robot, traj.solutions[0], vmax=top)
    cmap = matplotlib.colormaps["viridis"]
    pos = _colour_positions(by_gid(ax.lines, "cable:"), ex.robot.cable_names, cmap)
    np.testing.assert_allclose(pos, traj.tensions[0] / top, atol=1.5 / cmap.N)
    (cax,) = colorbar_axes(ax.figure)
    assert cax.get_ylim() == pytest.approx((0.0, top))
    with pytest.raises(tiso.ModelError, match="vmax"):
        plot_robot(ex.robot, traj.solutions[0], vmax=-1.0)


@pytest.mark.parametrize("name", ["spine", "quadruped"])
def test_robot_png_panels_share_one_colour_scale(name, request):
    # robot.png: first and last pose; one colour means one tension in both
    from tiso.plot import _robot_figure

    ex, traj = request.getfixturevalue(name)
    robot = ex.robot
    fig = _robot_figure(robot, traj, title=ex.name)
    panels = [a for a in fig.axes if a.get_label() != "<colorbar>"]
    assert len(panels) == 2
    (cax,) = colorbar_axes(fig)  # one colour bar, below the panels
    top = float(np.nanmax(traj.tensions[[0, -1]]))
    assert cax.get_xlim() == pytest.approx((0.0, top))
    assert cax.get_xlabel() == "tension (N)"
    cmap = matplotlib.colormaps["viridis"]
    for ax, t in zip(panels, (0, traj.num_poses - 1), strict=True):
        pos = _colour_positions(by_gid(ax.lines, "cable:"), robot.cable_names, cmap)
        np.testing.assert_allclose(pos, traj.tensions[t] / top, atol=1.5 / cmap.N)


def test_3d_axis_labels_clear_the_tick_labels(quadruped):
    from tiso.plot import _robot_figure

    ex, traj = quadruped
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    fig = _robot_figure(ex.robot, traj, title=ex.name)
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    renderer = canvas.get_renderer()
    for ax in fig.axes:
        if ax.name != "3d":
            continue
        for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
            label = axis.label.get_window_extent(renderer)
            for tick in axis.get_major_ticks():
                if tick.label1.get_visible() and tick.label1.get_text():
                    box = tick.label1.get_window_extent(renderer)
                    assert not box.overlaps(label), (
                        axis.axis_name,
                        tick.label1.get_text(),
                    )


def test_coordinates_and_tensions_draw_the_same_as_a_solution(spine):
    ex, traj = spine
    sol = traj.solutions[3]
    ax1 = plot_robot(ex.robot, sol)
    ax2 = plot_robot(
        ex.robot,
        traj.node_coordinates[3],
        tensions=traj.tensions[3],
        active_bounds=traj.active_bounds[3],
    )
    for a, b in zip(ax1.lines, ax2.lines, strict=True):
        assert a.get_gid() == b.get_gid()
        assert to_rgba(a.get_color()) == to_rgba(b.get_color())
        assert a.get_linestyle() == b.get_linestyle()
        np.testing.assert_allclose(a.get_xydata(), b.get_xydata())


def test_without_tensions_cables_are_red_and_there_is_no_colorbar(spine):
    ex, traj = spine
    ax = plot_robot(ex.robot, traj.node_coordinates[0], colorbar=True)
    assert {to_rgba(c.get_color()) for c in by_gid(ax.lines, "cable:").values()} == {
        to_rgba("tab:red")
    }
    assert colorbar_axes(ax.figure) == []
    ax = plot_robot(ex.robot, traj.solutions[0], colorbar=False)
    assert colorbar_axes(ax.figure) == []


def test_bound_marked_cables_are_those_in_active_bounds(spine):
    ex, traj = spine
    robot, sol = ex.robot, traj.solutions[-1]
    assert "min_force_density" in sol.active_bounds
    ax = plot_robot(robot, sol)
    cables = by_gid(ax.lines, "cable:")
    for name, kind in zip(robot.cable_names, sol.active_bounds, strict=True):
        assert cables[name].get_linestyle() == BOUND_STYLE[kind]
    texts = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "at min. force density" in texts
    assert "at min. rest length" not in texts and "at max. tension" not in texts


def test_every_bound_kind_has_its_style_and_legend_entry(spine):
    ex, traj = spine
    robot = ex.robot
    kinds = ["", "min_force_density", "min_rest_length", "max_tension"]
    bounds = [kinds[i % 4] for i in range(robot.num_cables)]
    ax = plot_robot(
        robot, traj.node_coordinates[0], tensions=traj.tensions[0], active_bounds=bounds
    )
    cables = by_gid(ax.lines, "cable:")
    styles = {(c.get_linestyle(), c.get_marker()) for c in cables.values()}
    assert len(styles) == 4  # four distinct looks
    for name, kind in zip(robot.cable_names, bounds, strict=True):
        assert cables[name].get_linestyle() == BOUND_STYLE[kind]
    marked = {n for n, c in cables.items() if c.get_linestyle() != "-"}
    assert marked == {n for n, b in zip(robot.cable_names, bounds, strict=True) if b}
    texts = [t.get_text() for t in ax.get_legend().get_texts()]
    for label in ("at min. force density", "at min. rest length", "at max. tension"):
        assert texts.count(label) == 1


def test_anchored_and_pinned_node_markers(spine, quadruped):
    ex, traj = spine
    ax = plot_robot(ex.robot, traj.solutions[0])
    collections = by_gid(ax.collections, "")
    assert len(collections["nodes"].get_offsets()) == ex.robot.num_nodes
    anchored = collections["anchored_nodes"].get_offsets()
    assert len(anchored) == int((~ex.robot.free_nodes).sum()) == 4
    np.testing.assert_allclose(anchored, traj.node_coordinates[0][~ex.robot.free_nodes])
    assert "pinned_nodes" not in collections

    ex, traj = quadruped
    ax = plot_robot(ex.robot, traj.solutions[0])
    collections = by_gid(ax.collections, "")
    assert (
        len(collections["pinned_nodes"].get_offsets())
        == len(ex.robot.pinned_nodes)
        == 4
    )
    assert "anchored_nodes" not in collections
    assert (
        collections["pinned_nodes"].get_paths()[0]
        != collections["nodes"].get_paths()[0]
    )
    texts = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "pinned node" in texts and "anchored node" not in texts


@pytest.mark.parametrize("name", ["spine", "quadruped"])
def test_labels_name_every_node_and_cable(name, request):
    ex, traj = request.getfixturevalue(name)
    robot = ex.robot
    ax = plot_robot(robot, traj.solutions[0], labels=True, title="a title")
    node_labels = by_gid(ax.texts, "node_label:")
    cable_labels = by_gid(ax.texts, "cable_label:")
    assert {t.get_text() for t in node_labels.values()} == {
        str(j) for j in range(robot.num_nodes)
    }
    assert {t.get_text() for t in cable_labels.values()} == set(robot.cable_names)
    assert ax.get_title() == "a title"
    assert by_gid(plot_robot(robot, traj.solutions[0]).texts, "node_label:") == {}


def test_equal_aspect_and_axis_labels(spine, quadruped):
    ax = plot_robot(spine[0].robot, spine[1].solutions[0])
    assert ax.get_aspect() == 1.0
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("x (m)", "y (m)")
    ax = plot_robot(quadruped[0].robot, quadruped[1].solutions[0])
    assert ax.get_aspect() == "equal" and ax.get_zlabel() == "z (m)"


def test_plot_robot_draws_into_the_given_axes(spine, quadruped):
    fig, ax = plt.subplots()
    before = plt.get_fignums()
    assert plot_robot(spine[0].robot, spine[1].solutions[0], ax=ax) is ax
    assert plt.get_fignums() == before
    ax3 = plt.figure().add_subplot(projection="3d")
    assert plot_robot(quadruped[0].robot, quadruped[1].solutions[0], ax=ax3) is ax3


@pytest.mark.parametrize("name", ["spine", "quadruped"])
def test_plot_robot_takes_a_pose(name, request):
    # the first guess of a new user: the robot and a pose of its bodies
    ex, _ = request.getfixturevalue(name)
    robot, pose = ex.robot, ex.poses[-1]
    ax = plot_robot(robot, pose)
    X = robot.node_coordinates(pose)
    cables = by_gid(ax.lines, "cable:")
    for i, n in enumerate(robot.cable_names):
        data = np.array(
            cables[n].get_data_3d() if robot.dimension == 3 else cables[n].get_data()
        )
        j, k = robot.cable_nodes[i]
        np.testing.assert_allclose(data.T[[0, -1]], X[[j, k]])
        assert to_rgba(cables[n].get_color()) == to_rgba("tab:red")  # no tensions
    # as a mapping of body name to pose too
    named = {b.name: p for b, p in zip(robot.bodies, pose, strict=True)}
    ax2 = plot_robot(robot, named)
    for n in robot.cable_names:
        np.testing.assert_allclose(
            by_gid(ax2.lines, "cable:")[n].get_xydata(), cables[n].get_xydata()
        )


def test_plot_robot_says_what_it_takes(spine):
    ex, _ = spine
    with pytest.raises(tiso.ModelError) as err:
        plot_robot(ex.robot, np.zeros((4, 3)))
    msg = str(err.value)
    assert "(20, 2)" in msg and "(5, 3)" in msg and "solution" in msg, msg


def test_plot_robot_rejects_what_does_not_fit(spine, quadruped):
    ex, traj = spine
    with pytest.raises(tiso.ModelError, match="3D Axes"):
        plot_robot(
            quadruped[0].robot, quadruped[1].solutions[0], ax=plt.figure().add_subplot()
        )
    with pytest.raises(tiso.ModelError, match=r"shape \(20, 2\)"):
        plot_robot(ex.robot, np.zeros((3, 2)))
    with pytest.raises(tiso.ModelError, match=r"`tensions` must have shape \(16,\)"):
        plot_robot(ex.robot, traj.node_coordinates[0], tensions=[1.0, 2.0])
    with pytest.raises(tiso.ModelError, match="active_bounds"):
        plot_robot(ex.robot, traj.node_coordinates[0], active_bounds=["slack"] * 16)


# --------------------------------------------------------------- plot_tensions
@pytest.mark.parametrize("name", ["spine", "quadruped"])
def test_plot_tensions_legend_and_colours_group_by_body_pair(name, request):
    ex, traj = request.getfixturevalue(name)
    robot = ex.robot
    ax = plot_tensions(traj, robot)
    lines = by_gid(ax.lines, "cable:")
    assert len(lines) == robot.num_cables
    legend = ax.get_legend()
    assert sorted(t.get_text() for t in legend.get_texts()) == sorted(robot.cable_names)
    assert legend._ncols > 1  # compact: several columns
    names = robot.cable_names
    for i in range(robot.num_cables):
        np.testing.assert_allclose(lines[names[i]].get_ydata(), traj.tensions[:, i])
        np.testing.assert_array_equal(
            lines[names[i]].get_xdata(), np.arange(traj.num_poses)
        )
        for k in range(i + 1, robot.num_cables):
            same_pair = body_pair(robot, i) == body_pair(robot, k)
            same_colour = to_rgba(lines[names[i]].get_color()) == to_rgba(
                lines[names[k]].get_color()
            )
            assert same_pair == same_colour, (names[i], names[k])
            if same_pair:  # within a set, one marker per cable
                assert lines[names[i]].get_marker() != lines[names[k]].get_marker()
    # the paper's colours: sets red, green, blue, magenta from the first
    first = [lines[names[m[0]]].get_color() for _, m in cable_sets(robot)][:4]
    assert [to_hex(c) for c in first] == [
        to_hex(c) for c in ("tab:red", "tab:green", "tab:blue", "m")
    ]
    assert ax.get_xlabel() == "pose index" and ax.get_ylabel() == "tension (N)"


def test_plot_tensions_of_one_body_pair_gives_each_cable_a_colour():
    """One set alone (two vertebrae): a colour a cable, not four lines in one
    red told apart by their markers only (a new user's trial)."""
    ex = tiso.load_example("spine2d-hardware")
    traj = tiso.solve_trajectory(ex.robot, ex.poses[:5], **ex.options)
    assert len(cable_sets(ex.robot)) == 1
    lines = by_gid(plot_tensions(traj, ex.robot).lines, "cable:")
    colours = {to_rgba(line.get_color()) for line in lines.values()}
    assert len(colours) == ex.robot.num_cables == 4


def test_cable_sets_are_body_pairs(quadruped):
    robot = quadruped[0].robot
    sets = cable_sets(robot)
    assert len(sets) == 4 and all(len(m) == 8 for _, m in sets)
    assert sorted(i for _, m in sets for i in m) == list(range(robot.num_cables))
    for (a, b), members in sets:
        assert all(body_pair(robot, i) == {a, b} for i in members)


def test_plot_tensions_other_quantities():
    ex = tiso.load_example("spine2d-hardware")
    traj = ex.solve()
    for quantity, values, label in (
        ("force_densities", traj.force_densities, "force density (N/m)"),
        ("rest_lengths", traj.rest_lengths, "rest length (m)"),
        ("retractions", traj.retractions(ex.calibration_lengths), "retraction (m)"),
    ):
        ax = plot_tensions(
            traj,
            ex.robot,
            quantity=quantity,
            calibration_lengths=ex.calibration_lengths,
        )
        assert ax.get_ylabel() == label
        lines = by_gid(ax.lines, "cable:")
        for i, name in enumerate(ex.robot.cable_names):
            np.testing.assert_allclose(lines[name].get_ydata(), values[:, i])
    with pytest.raises(tiso.ModelError, match="calibration_lengths"):
        plot_tensions(traj, ex.robot, quantity="retractions")
    with pytest.raises(tiso.ModelError, match="'tensions'"):
        plot_tensions(traj, ex.robot, quantity="forces")
    with pytest.raises(tiso.ModelError, match="does not belong"):
        plot_tensions(traj, tiso.load_example("spine2d-single").robot)


def failed_copy(traj, t, status="infeasible"):
    """`traj` with pose `t` marked failed, as solve_trajectory reports one."""
    s = len(traj.cable_names)
    nan = np.full(s, np.nan)
    arrays = {}
    for key in ("force_densities", "tensions", "rest_lengths"):
        a = getattr(traj, key).copy()
        a[t] = nan
        arrays[key] = a
    st = list(traj.status)
    st[t] = status
    ab = list(traj.active_bounds)
    ab[t] = ("",) * s
    sols = list(traj.solutions)
    sols[t] = None
    return dataclasses.replace(
        traj, status=tuple(st), active_bounds=tuple(ab), solutions=tuple(sols), **arrays
    )


def test_plot_tensions_shades_failed_poses(spine):
    ex, traj = spine
    ax = plot_tensions(failed_copy(traj, 5), ex.robot)
    assert set(by_gid(ax.patches, "failed:")) == {"5"}


# ---------------------------------------------------------- plot_active_bounds
def test_plot_active_bounds_image_matches(spine):
    ex, traj = spine
    robot = ex.robot
    rows = [list(r) for r in traj.active_bounds]
    rows[2][0] = "min_rest_length"
    rows[7][3] = "max_tension"
    edited = failed_copy(
        dataclasses.replace(traj, active_bounds=tuple(map(tuple, rows))), 11
    )
    ax = plot_active_bounds(edited, robot)
    (image,) = ax.images
    data = np.asarray(image.get_array())
    assert data.shape == (robot.num_cables, traj.num_poses)
    for t in range(traj.num_poses):
        for i in range(robot.num_cables):
            want = 4 if t == 11 else BOUND_CODES[edited.active_bounds[t][i]]
            assert data[i, t] == want
    assert data[0, 2] == 2 and data[3, 7] == 3 and (data[:, 11] == 4).all()
    assert (data == 1).any()
    # categorical colours: each code its own colour
    colours = {tuple(image.cmap(image.norm(c))) for c in range(5)}
    assert len(colours) == 5
    texts = [t.get_text() for t in ax.get_legend().get_texts()]
    assert texts == [
        "no bound",
        "at min. force density",
        "at min. rest length",
        "at max. tension",
        "pose failed",
    ]
    assert [t.get_text() for t in ax.get_yticklabels()] == list(robot.cable_names)


# --------------------------------------------------------------------- animate
def test_animate_writes_a_gif_with_one_frame_per_pose(spine, tmp_path):
    ex, traj = spine
    path = animate(ex.robot, traj, tmp_path / "spine.gif", fps=10)
    assert path == tmp_path / "spine.gif"
    with Image.open(path) as im:
        assert im.format == "GIF"
        assert im.n_frames == traj.num_poses
        assert im.size == (512, 384)  # 6.4 x 4.8 in at 80 dpi
        assert im.info["duration"] == 100
    assert [p.name for p in tmp_path.iterdir()] == ["spine.gif"]


def test_animate_3d_and_failed_poses(quadruped, tmp_path):
    ex, traj = quadruped
    short = tiso.solve_trajectory(ex.robot, ex.poses[:3], **ex.options)
    path = animate(ex.robot, failed_copy(short, 1), str(tmp_path / "quad.gif"), dpi=40)
    with Image.open(path) as im:
        assert im.n_frames == 3 and im.size == (256, 192)
        frames = []
        for k in range(3):
            im.seek(k)
            frames.append(np.asarray(im.convert("RGB"), dtype=float))

    # the failed pose has no tension colours: its frame has fewer coloured pixels
    def coloured(a):
        return int((a.max(axis=2) - a.min(axis=2) > 60).sum())

    assert coloured(frames[1]) < coloured(frames[0])


def test_animation_titles_count_the_poses(tmp_path, monkeypatch):
    # "pose 9 of 9" for 10 poses read as ten poses numbered from 1 with one lost
    from matplotlib import animation

    ex = tiso.load_example("spine2d-hardware")
    traj = tiso.solve_trajectory(ex.robot, ex.poses[:3], **ex.options)
    titles = []
    grab = animation.PillowWriter.grab_frame

    def spy(self, **kw):
        titles.append(self.fig.axes[0].get_title())
        return grab(self, **kw)

    monkeypatch.setattr(animation.PillowWriter, "grab_frame", spy)
    animate(ex.robot, traj, tmp_path / "a.gif")
    assert titles == ["pose 0 of 3 (0–2)", "pose 1 of 3 (0–2)", "pose 2 of 3 (0–2)"]


def test_animate_is_atomic(spine, tmp_path, monkeypatch):
    ex, traj = spine
    target = tmp_path / "motion.gif"
    target.write_bytes(b"old")
    from matplotlib import animation

    calls = []

    def broken(self, **kwargs):
        calls.append(1)
        if len(calls) == 3:
            raise RuntimeError("disk full")
        return original(self, **kwargs)

    original = animation.PillowWriter.grab_frame
    monkeypatch.setattr(animation.PillowWriter, "grab_frame", broken)
    with pytest.raises(RuntimeError, match="disk full"):
        animate(ex.robot, traj, target)
    assert target.read_bytes() == b"old"
    assert [p.name for p in tmp_path.iterdir()] == ["motion.gif"]


def test_animate_mp4_needs_ffmpeg(spine, tmp_path, monkeypatch):
    ex, traj = spine
    import tiso.plot

    monkeypatch.setattr(tiso.plot.shutil, "which", lambda name: None)
    with pytest.raises(tiso.ModelError, match="ffmpeg"):
        animate(ex.robot, traj, tmp_path / "motion.mp4")
    with pytest.raises(tiso.ModelError, match=r"\.gif or \.mp4"):
        animate(ex.robot, traj, tmp_path / "motion.avi")
    with pytest.raises(tiso.ModelError, match="fps"):
        animate(ex.robot, traj, tmp_path / "motion.gif", fps=0)
    assert list(tmp_path.iterdir()) == []


# --------------------------------------------------------------- paper figures
def test_paper_figures(tmp_path):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # drawing the figures warns of nothing
        paths = paper_figures(tmp_path / "figures")
    assert len(paths) == 10 and len(set(paths)) == 10
    assert sorted(p.suffix for p in paths) == [".png"] * 5 + [".svg"] * 5
    assert sorted(p.name for p in (tmp_path / "figures").iterdir()) == sorted(
        p.name for p in paths
    )
    for k in range(1, 6):
        assert sum(p.name.startswith(f"fig{k}_") for p in paths) == 2
    for p in paths:
        if p.suffix == ".png":
            with Image.open(p) as im:
                pixels = np.asarray(im.convert("L"), dtype=float)
            assert pixels.var() > 0 and pixels.shape[0] > 200 and pixels.shape[1] > 200
        else:
            text = p.read_text()
            assert "<svg" in text and text.count("<path") > 10
    assert plt.get_fignums() == []  # no pyplot figures left open


def test_import_tiso_does_not_import_matplotlib():
    code = "import sys, tiso, tiso.plot; print('matplotlib' in sys.modules)"
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    )
    assert out.stdout.strip() == "False"


@pytest.mark.skipif(
    shutil.which("ffmpeg") is None,
    reason="ffmpeg is not installed (.ci/run installs it)",
)
def test_animate_mp4_with_ffmpeg(tmp_path):
    import subprocess

    ex = tiso.load_example("spine2d-bending")
    traj = ex.solve()
    path = animate(ex.robot, traj, tmp_path / "motion.mp4", fps=10)
    probe = subprocess.run(
        [
            "ffprobe",
            "-v",
            "error",
            "-count_frames",
            "-select_streams",
            "v:0",
            "-show_entries",
            "stream=nb_read_frames,width,height",
            "-of",
            "csv=p=0",
            str(path),
        ],
        capture_output=True,
        text=True,
        check=True,
    )
    width, height, frames = (int(v) for v in probe.stdout.strip().split(","))
    assert frames == traj.num_poses and width > 100 and height > 100
    assert [p.name for p in tmp_path.iterdir()] == ["motion.mp4"]


def test_a_tall_3d_robot_gets_narrow_panels_clear_of_the_colour_bar():
    """A plate in a tall frame (0.6 x 0.6 x 1 m): panels narrower than a
    wide robot's, and the colour bar clear of each panel's x label."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    from tiso.plot import _robot_figure

    c = [(0.3, 0.3), (-0.3, 0.3), (-0.3, -0.3), (0.3, -0.3)]
    frame = tiso.Body(
        "frame",
        {**{f"t{i}": (x, y, 1.0) for i, (x, y) in enumerate(c)},
         **{f"b{i}": (x, y, 0.0) for i, (x, y) in enumerate(c)}},
        anchored=True,
    )  # fmt: skip
    plate = tiso.Body(
        "plate", {f"p{i}": (x / 3, y / 3, 0.6) for i, (x, y) in enumerate(c)}, mass=1.0
    )
    cables = [tiso.Cable(f"U{i}", f"frame.t{i}", f"plate.p{i}") for i in range(4)]
    cables += [
        tiso.Cable(f"D{i}", f"frame.b{i}", f"plate.p{i ^ 1}") for i in range(4)
    ]  # (crossed below: b0-p1, b1-p0, b2-p3, b3-p2)
    robot = tiso.Robot([frame, plate], cables)
    poses = np.zeros((2, 2, 6))
    poses[1, 1, :3] = (0.02, 0.0, -0.03)
    traj = tiso.solve_trajectory(robot, poses, objective="2-norm")
    assert traj.success
    fig = _robot_figure(robot, traj)
    assert fig.get_size_inches()[0] < 2 * 6.4 + 1.0
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    renderer = canvas.get_renderer()
    (cax,) = colorbar_axes(fig)
    bar = cax.get_tightbbox(renderer)
    for ax in fig.axes:
        if ax.name == "3d":
            assert not ax.xaxis.label.get_window_extent(renderer).overlaps(bar)
