"""Sweeps on Dask: every point against solve_inverse_statics, streaming to
Zarr and resuming, and each bad input's error."""

from __future__ import annotations

import re
import time

import numpy as np
import pytest

import tiso

pytest.importorskip("dask")
pytest.importorskip("xarray")
pytest.importorskip("zarr")
distributed = pytest.importorskip("distributed")

from tiso import sweeps as S  # noqa: E402

GRID = {"v5.y": "-3cm:3cm:3", "v5.angle": "-20deg:20deg:3"}
DESIGNS = {"S*.stiffness": [800.0, 1200.0]}


@pytest.fixture(scope="module")
def client():
    # (its HTTP server on a free port: two test processes both asked for
    # 8787, and with no dashboard, None, the scheduler still serves there)
    with distributed.Client(
        processes=False, n_workers=1, threads_per_worker=2, dashboard_address=":0"
    ) as c:
        yield c


@pytest.fixture(scope="module")
def example():
    return tiso.load_example("spine2d-bending")


@pytest.fixture(scope="module")
def swept(client, example):
    return S.sweep(example, grid=GRID, designs=DESIGNS, client=client, block_points=4)


def test_every_point_is_the_single_pose_solve(swept, example):
    import dataclasses

    ds = swept
    assert ds["status"].dims == ("S*.stiffness", "v5.y", "v5.angle")
    assert set(np.unique(ds["status"].values)) == {0, 1}  # (a real map: both)
    names = example.robot.cable_names
    for i, k in enumerate(ds["S*.stiffness"].values):
        cables = [
            dataclasses.replace(c, stiffness=float(k)) if c.name.startswith("S") else c
            for c in example.robot.cables
        ]
        robot = dataclasses.replace(example.robot, cables=cables)
        for j, dy in enumerate(ds["v5.y"].values):
            for m, da in enumerate(ds["v5.angle"].values):
                pose = example.poses[0].copy()
                pose[4, 1] += dy
                pose[4, 2] += da
                point = ds.isel({"S*.stiffness": i, "v5.y": j, "v5.angle": m})
                try:
                    sol = tiso.solve_inverse_statics(robot, pose, **example.options)
                except tiso.InfeasibleError:
                    assert int(point["status"]) == 1
                    continue
                assert int(point["status"]) == 0
                F = sol.tensions
                np.testing.assert_allclose(
                    float(point["max_tension"]), F.max(), rtol=1e-9
                )
                assert (
                    names[int(point["max_tension_cable"])] == names[int(np.argmax(F))]
                )
                c = example.options["min_force_density"]
                np.testing.assert_allclose(
                    point["lower_margin"].values,
                    F - c * sol.cable_lengths,
                    rtol=1e-5,
                    atol=1e-4,
                )
                want = np.array([S.BOUND_CODES[a] for a in sol.active_bounds])
                np.testing.assert_array_equal(point["bound"].values, want)


def test_local_processes_give_the_same_map(swept, example):
    local = S.sweep(example, grid=GRID, designs=DESIGNS, block_points=4)
    for key in ("status", "max_tension", "max_tension_cable", "bound"):
        np.testing.assert_array_equal(local[key].values, swept[key].values)


def test_streams_to_zarr_and_resumes(tmp_path, client, example, swept):
    out = tmp_path / "map"
    first = S.sweep(
        example, grid=GRID, designs=DESIGNS, client=client, block_points=4, out=out
    )
    np.testing.assert_array_equal(first["status"].values, swept["status"].values)
    marks = sorted((out / "sweep.zarr.done").iterdir())
    assert len(marks) == len(S._blocks((2, 3, 3), 4))
    # an interrupted run: one block lost its mark (and its values)
    stamps = {m.name: m.stat().st_mtime_ns for m in marks}
    marks[1].unlink()
    import xarray as xr

    lost = S._blocks((2, 3, 3), 4)[1]
    store = out / "sweep.zarr"
    blank = (
        xr.open_zarr(store, consolidated=False)[["status"]]
        .isel(dict(zip(first["status"].dims, lost, strict=True)))
        .load()
    )
    blank["status"][:] = -1
    blank.drop_vars(list(blank.coords)).to_zarr(
        store, region=dict(zip(first["status"].dims, lost, strict=True)),
        consolidated=False, zarr_format=2,
    )  # fmt: skip
    assert (S.open_sweep(out)["status"] == -1).any()
    again = S.sweep(
        example, grid=GRID, designs=DESIGNS, client=client, block_points=4, out=out
    )
    # only the unfinished block was solved again; the others kept their marks
    after = {m.name: m.stat().st_mtime_ns for m in (out / "sweep.zarr.done").iterdir()}
    assert set(after) == set(stamps)
    assert [n for n in stamps if after[n] != stamps[n]] == [marks[1].name]
    np.testing.assert_array_equal(again["status"].values, swept["status"].values)
    assert first.attrs["points_resumed"] == 0
    assert again.attrs["points_resumed"] == 18 - np.prod(
        [s.stop - s.start for s in lost]
    )
    assert S.open_sweep(out)["status"].shape == (2, 3, 3)
    # xarray's own reader opens it as it is, without a warning (its layout
    # is consolidated), and reads what open_sweep does
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        direct = xr.open_zarr(store)
    np.testing.assert_array_equal(direct["status"].values, swept["status"].values)
    np.testing.assert_array_equal(
        direct["upper_margin"].values, S.open_sweep(out)["upper_margin"].values
    )


def test_summary_answers(swept):
    lines = S.summary(swept)
    assert lines[0].startswith("feasible: ")
    assert any(
        line.startswith("largest tension: ") and "cable" in line for line in lines
    )
    assert any(
        "largest feasible region" in line and "S*.stiffness" in line for line in lines
    )


def test_maps_are_drawn(tmp_path, swept):
    import matplotlib

    matplotlib.use("Agg")
    from tiso.plot import write_sweep_figures

    files = write_sweep_figures(tmp_path, swept)
    assert {f.name for f in files} >= {"sweep_status.png", "sweep_max_tension.svg"}


def test_the_margin_map_is_of_the_cables_off_their_bounds(swept):
    """A cable at its bound has a margin of zero to rounding: the map is of
    the others (it showed 0 to -1.4e-17 N over a whole sweep)."""
    from tiso.style import sweep_field

    got = sweep_field(swept, "margin")
    solved = (swept["status"] == 0).values
    low = swept["lower_margin"].values
    up = swept["upper_margin"].values
    off = swept["bound"].values == 0
    want = np.min(np.where(off, np.minimum(low, up), np.inf), axis=-1)
    np.testing.assert_allclose(got.values[solved], want[solved], rtol=0, atol=0)
    assert (swept["bound"].values[solved] != 0).any(axis=-1).all()  # (some at one)
    assert np.nanmin(got.values) > 1e-6  # (not the rounding of a bound)


def test_a_figures_panels_share_one_colour_scale(swept):
    """One colour is one tension in every panel of a figure (each panel had
    its own scale, so colours could not be compared across designs)."""
    import matplotlib
    import matplotlib.pyplot as plt

    matplotlib.use("Agg")
    from tiso.plot import _sweep_panels

    x, y, other = "v5.angle", "v5.y", ["S*.stiffness"]
    n = swept[other[0]].size
    fig = _sweep_panels(swept, "max_tension", x, y, other, list(range(n)))
    meshes = [a.collections[0] for a in fig.axes if a.get_title()]
    assert len(meshes) == n > 1
    limits = {m.get_clim() for m in meshes}
    assert len(limits) == 1
    top = float(swept["max_tension"].where(swept["status"] == 0).max())
    assert limits.pop()[1] == pytest.approx(top)
    plt.close(fig)


def test_maps_show_angles_in_degrees_and_status_in_two_colours(swept):
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.colors import to_rgba

    from tiso.plot import plot_sweep

    # stored in SI (rad), as the axis's attributes say; shown in degrees
    assert swept["v5.angle"].attrs["units"] == "rad"
    ax = plot_sweep(swept, "status", at={"S*.stiffness": 1})
    assert ax.get_xlabel() == "v5.angle (deg)" and ax.get_ylabel() == "v5.y (m)"
    mesh = ax.collections[0]
    np.testing.assert_allclose(
        np.unique(mesh.get_coordinates()[..., 0]), [-30, -10, 10, 30], atol=1e-9
    )
    assert "S*.stiffness = 1200 N/m" in ax.get_title()
    # not solved grey, solved green (both are on this map), and a legend
    solved = (swept["status"].isel({"S*.stiffness": 1}) == 0).values.ravel()
    assert 0 < solved.sum() < solved.size
    faces = mesh.to_rgba(np.asarray(mesh.get_array()).ravel())
    assert {tuple(c) for c in faces[solved]} == {to_rgba("tab:green")}
    assert {tuple(c) for c in faces[~solved]} == {to_rgba("lightgrey")}
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert labels == ["not solved", "solved"]
    # so does the report's hover text, with the units
    from tiso.report import _sweep_figure

    fig = _sweep_figure(swept, {"S*.stiffness": 1}, "v5.angle", "v5.y", False, {})
    hover = [t for trace in fig.data for t in trace.hovertext]
    assert all(t.startswith("v5.angle = ") and " deg<br>v5.y = " in t for t in hover)
    assert any(t.startswith("v5.angle = -20 deg<br>") for t in hover)
    # the summary reads angles in degrees too
    where = [line for line in S.summary(swept) if line.startswith("largest tension")]
    assert "v5.angle = " in where[0] and " deg" in where[0] and " rad" not in where[0]


@pytest.mark.parametrize(
    ("grid", "match"),
    [
        ({"v9.y": "0:1:2"}, "names no body 'v9'"),
        ({"v2.q": "0:1:2"}, "unknown field 'q'"),
        (
            {"v2.angel": "0:1:2"},
            r"'angel'; did you mean 'angle'\? \(the fields of body",
        ),
        ({"v22.angel": "0:1:2"}, r"'v22' names no body or cable; did you mean 'v2'"),
        ({"v5.rz": "0:1:2"}, r"unknown field 'rz'"),  # (3D only; 2D crashed)
        (
            {"S*.stifness": "1:2:2"},
            r"did you mean 'stiffness'\? \(the fields of cables",
        ),
        ({"X*.stiffness": "1:2:2"}, r"names no cable 'X\*' \(the cables: 'HB1', "),
        ({"v2.y": "0:1:0"}, "empty range"),
        ({"v2.y": "-5deg:5deg:3"}, "length"),
        ({"v1.y": "0:1:2"}, "anchored"),
        ({"v5.nose.load_y": "0:1:2"}, "no node|v5.nose"),
        ({"v5.load_y": "0:1:2"}, "BODY.NODE.load_y"),
        ({"v5.tip.load_z": "0:1:2"}, "unknown field 'load_z'"),
        ({"v5.tip.load_y": "0m:1m:2"}, "force"),
        ({"v1.tip.load_y": "0:1:2"}, "anchored"),
        # ((lo, hi, n) to a MATLAB user: linspace, not three values)
        ({"v5.y": (-0.03, 0.03, 5)}, r"as a list or array .*not a tuple"),
    ],
)
def test_bad_axes(example, grid, match):
    with pytest.raises(tiso.ModelError, match=match):
        S.sweep(example, grid=grid)


def test_a_load_axis_is_the_robot_with_that_load(client, example):
    """BODY.NODE.load_y sets that component of the node's extra force, the
    robot's other loads kept; each point is the single-pose solve."""
    import dataclasses

    robot = dataclasses.replace(example.robot, loads={("v3", "tip"): [1.5, 0.0]})
    pose = np.asarray(example.poses[0], dtype=float)
    ds = S.sweep(
        robot, base_pose=pose,
        designs={"v5.tip.load_y": "-2N:2N:3", "v3.tip.load_y": [0.0, -1.0]},
        client=client, **example.options,
    )  # fmt: skip
    assert ds["v5.tip.load_y"].attrs["units"] == "N"
    for i, fy in enumerate(ds["v5.tip.load_y"].values):
        for j, fy3 in enumerate(ds["v3.tip.load_y"].values):
            loaded = dataclasses.replace(  # (v3.tip's x component kept)
                robot, loads={"v3.tip": [1.5, float(fy3)], "v5.tip": [0.0, float(fy)]}
            )
            sol = tiso.solve_inverse_statics(loaded, pose, **example.options)
            point = ds.isel({"v5.tip.load_y": i, "v3.tip.load_y": j})
            assert int(point["status"]) == 0
            np.testing.assert_allclose(
                float(point["max_tension"]), sol.tensions.max(), rtol=1e-9
            )
    assert (
        len(set(np.round(ds["max_tension"].values.ravel(), 6))) == 6
    )  # (loads matter)


def test_unreachable_scheduler_fails_fast_and_writes_nothing(tmp_path, example):
    out = tmp_path / "never"
    t0 = time.perf_counter()
    with pytest.raises(tiso.ModelError, match="cannot be reached"):
        S.sweep(
            example, grid={"v5.y": "0:1cm:2"}, scheduler="tcp://127.0.0.1:9", out=out
        )
    assert time.perf_counter() - t0 < 30
    assert not out.exists()


def test_a_bare_angle_of_more_than_a_turn_gets_a_note(example):
    import warnings

    with pytest.warns(tiso.UnitWarning, match=r"-20 is read as -20 rad.*write -20deg"):
        S.parse_axis(example.robot, "v5.angle=-20:20:3")
    with warnings.catch_warnings():
        warnings.simplefilter("error", tiso.UnitWarning)
        S.parse_axis(example.robot, "v5.angle=-20deg:20deg:3")
        S.parse_axis(example.robot, "v5.angle=-0.3:0.3:3")
        S.parse_axis(example.robot, "v5.y=-20:20:3")  # (a length: no turn)


def test_the_report_hover_gives_the_margins_of_the_cables_off_a_bound(swept):
    """The report's hover and the margin map give the smallest margins of
    the cables not at a bound: those at one have a margin of zero to
    rounding, which said nothing."""
    from tiso.report import _sweep_figure
    from tiso.style import sweep_margins

    ds = swept
    at = dict(
        zip(ds["status"].dims, np.argwhere(ds["status"].values == 0)[0], strict=True)
    )
    point = ds.isel(at)
    off = point["bound"].values == 0
    assert off.any() and not off.all()  # (some cables at a bound, some not)
    lower = float(np.min(point["lower_margin"].values[off]))
    upper = float(np.min(point["upper_margin"].values[off]))
    assert lower > 1e-9 and np.min(point["lower_margin"].values) < 1e-9
    got = sweep_margins(point)
    assert float(got[0]) == lower and float(got[1]) == upper
    x, y = "v5.y", "v5.angle"
    index = {"S*.stiffness": int(at["S*.stiffness"])}
    fig = _sweep_figure(ds, index, x, y, False, {})
    hover = [
        t for trace in fig.data if trace.hovertext is not None for t in trace.hovertext
    ]
    want = f"margins off a bound: lower {lower:.3g} N, upper {upper:.3g} N"
    assert any(want in text for text in hover)


def test_plot_sweep_at_takes_checked_indices(swept):
    other = ["S*.stiffness"]  # (the fixture's axis besides the two mapped)
    n = swept[other[0]].size
    with pytest.raises(
        tiso.ModelError,
        match=rf"`at` takes an index .* 0..{n - 1} \(or -{n}..-1 from the end\); got 800",
    ):
        tiso.plot_sweep(swept, "margin", at={other[0]: 800})
    with pytest.raises(tiso.ModelError, match="`at` names 'nope', not one of"):
        tiso.plot_sweep(swept, "margin", at={"nope": 0})


def test_cli_sweep_of_one_axis_and_an_axis_given_twice(tmp_path, capsys):
    from tiso.cli import main

    out = tmp_path / "m"
    two = [
        "sweep",
        "spine2d-bending",
        "--grid",
        "v5.y=-1cm:1cm:3",
        "--grid",
        "v5.x=-1cm:1cm:3",
    ]
    assert main([*two, "--out", str(out)]) == 0
    assert (out / "sweep_status.png").exists() and (out / "report.html").exists()
    capsys.readouterr()
    # one axis into the same folder: no maps, and the earlier ones named, kept
    assert (
        main(
            ["sweep", "spine2d-bending", "--grid", "v5.y=-3cm:3cm:5", "--out", str(out)]
        )
        == 0
    )
    said = capsys.readouterr()
    assert "no maps: a map needs two axes; this sweep has ['v5.y']" in said.out
    assert "drawing the maps" not in said.err
    # (an earlier sweep's files are named, and left: tiso cannot tell them
    # from the user's own)
    assert "sweep_status.png" in said.out and "are not this sweep's" in said.out
    assert (out / "sweep_status.png").exists()
    assert main(["plot", str(out)]) == 0
    assert "no maps" in capsys.readouterr().out
    twice = [
        "sweep",
        "spine2d-bending",
        "--grid",
        "v5.y=-3cm:3cm:5",
        "--grid",
        "v5.y=0:1cm:2",
    ]
    assert main(twice) == 1
    assert "the axis 'v5.y' is given twice" in capsys.readouterr().err
    # two axes that set the same cable's stiffness: refused, naming both
    both = ["sweep", "spine2d-bending", "--grid", "v5.y=-3cm:3cm:5"]
    both += ["--design", "S*.stiffness=800,900", "--design", "SB1.stiffness=700"]
    assert main(both) == 1
    assert (
        "the axes 'S*.stiffness' and 'SB1.stiffness' both set SB1.stiffness"
        in capsys.readouterr().err
    )


@pytest.mark.parametrize(
    ("grid", "designs", "points", "message"),
    [
        ({}, {"S*.stiffness": [800.0], "SB*.stiffness": [900.0]}, None,
         "'S*.stiffness' and 'SB*.stiffness' both set SB1.stiffness"),
        # (two names of one coordinate, before samples or points merge them)
        ({"v5.angle": [0.0, 0.1], "v5.gamma": [0.0, 0.2]}, {}, None,
         "'v5.angle' and 'v5.gamma' both set v5.angle"),
        ({}, {}, {"v5.angle": [0.0, 0.1], "v5.gamma": [0.0, 0.2]},
         "'v5.angle' and 'v5.gamma' both set v5.angle"),
        ({}, {"S*.min_force_density": [1.0], "SB1.stiffness": [900.0]}, None, None),
        ({"v5.y": [0.0, 0.01]}, {"v5.mass": [1.0]}, None, None),
        ({}, {"v5.mass": [1.0]}, {"v5.y": [0.0, 0.01], "v4.y": [0.0, 0.0]}, None),
    ],
)  # fmt: skip
def test_axes_that_set_the_same_quantity_are_refused(
    example, grid, designs, points, message
):
    """One quantity, one axis: where two set it, the last would win without
    a word. Axes of different quantities (another field, another body) are
    fine."""
    if message is None:
        S.check_axes(
            example.robot,
            S._axes(example.robot, {**grid, **(points or {})}, "grid")
            + S._axes(example.robot, designs, "designs"),
        )
        return
    with pytest.raises(tiso.ModelError, match=re.escape(message)):
        S.sweep(example, grid=grid, designs=designs, points=points)
    if grid:  # (and with samples drawn in the grid's ranges)
        with pytest.raises(tiso.ModelError, match=re.escape(message)):
            S.sweep(example, grid=grid, designs=designs, samples=4)


def test_cli_sweep(tmp_path, capsys):
    from tiso.cli import main

    out = tmp_path / "m"
    rc = main([
        "sweep", "spine2d-bending", "--grid", "v5.y=-1cm:1cm:3",
        "--design", "S*.stiffness=800,1200", "--out", str(out), "--summary",
    ])  # fmt: skip
    assert rc == 0
    text = capsys.readouterr().out
    assert "6 points" in text and "feasible: " in text
    assert (out / "sweep_status.png").exists()
    page = (out / "report.html").read_text()
    assert "tiso-sweep-0" in page  # (one map: v5.y against the stiffness)
    assert "feasible: " in page and "<script" in page
    (out / "report.html").unlink()
    assert main(["plot", str(out)]) == 0
    assert (out / "report.html").exists()
    # the same command again: every point was solved, none is again
    again = [
        "sweep", "spine2d-bending", "--grid", "v5.y=-1cm:1cm:3",
        "--design", "S*.stiffness=800,1200", "--out", str(out),
    ]  # fmt: skip
    assert main(again) == 0
    said = capsys.readouterr().out
    assert f"6 points, 6 of them already solved in {out} (resumed); 0 solved" in said
    assert main(["sweep", "spine2d-bending", "--grid", "S*.stiffness=1:2:2"]) == 1
    assert "give it in designs (--design)" in capsys.readouterr().err


def test_explain_says_why_each_infeasible_point_is(client, example):
    ds = S.sweep(
        example, grid=GRID, designs={"S*.stiffness": [400.0]}, client=client,
        explain=True,
    )  # fmt: skip
    assert (ds["status"] == 1).all()  # (400 N/m holds no pose: see docs/sweeps.md)
    kinds = ds["infeasible_kind"].values
    assert (kinds > 0).all()
    pose = example.poses[0].copy()
    pose[4, 1] += float(ds["v5.y"].values[0])
    pose[4, 2] += float(ds["v5.angle"].values[0])
    import dataclasses

    cables = [
        dataclasses.replace(c, stiffness=400.0) if c.name.startswith("S") else c
        for c in example.robot.cables
    ]
    robot = dataclasses.replace(example.robot, cables=cables)
    with pytest.raises(tiso.InfeasibleError) as err:
        tiso.solve_inverse_statics(robot, pose, **example.options)
    point = ds.isel({"S*.stiffness": 0, "v5.y": 0, "v5.angle": 0})
    assert int(point["infeasible_kind"]) == S.KIND_CODES[err.value.kind]
    assert ds["cable"].values[int(point["relaxed_cable"])] == err.value.cables[0]
    assert any(line.startswith("why infeasible: ") for line in S.summary(ds))


def test_a_list_of_points_and_random_samples(client, example):
    pts = {"v5.y": [0.0, 0.01, -0.02], "v5.angle": [0.0, 0.1, -0.3]}
    ds = S.sweep(example, points=pts, client=client)
    assert ds["status"].dims == ("point",)
    np.testing.assert_array_equal(ds["v5.angle"].values, pts["v5.angle"])
    for k in range(3):
        pose = example.poses[0].copy()
        pose[4, 1] += pts["v5.y"][k]
        pose[4, 2] += pts["v5.angle"][k]
        try:
            sol = tiso.solve_inverse_statics(example.robot, pose, **example.options)
        except tiso.InfeasibleError:
            assert int(ds["status"][k]) == 1
        else:
            assert int(ds["status"][k]) == 0
            np.testing.assert_allclose(
                float(ds["max_tension"][k]), sol.tensions.max(), rtol=1e-9
            )
    drawn = S.sweep(example, grid=GRID, samples=20, seed=3, client=client)
    assert drawn["status"].shape == (20,)
    y = drawn["v5.y"].values
    assert y.min() >= -0.03 and y.max() <= 0.03 and np.unique(y).size == 20
    again = S.sweep(example, grid=GRID, samples=20, seed=3, client=client)
    np.testing.assert_array_equal(again["v5.y"].values, y)  # (the seed decides)


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        ({"points": {"v5.y": [0, 1], "v5.angle": [0]}}, "same length"),
        ({"samples": 5}, "give `grid`"),
        ({"grid": GRID, "points": {"v5.y": [0]}}, "not both"),
        ({"grid": {"S*.stiffness": "1:2:2"}}, "give it in designs"),
        ({"grid": GRID, "samples": 0}, "`samples` must be"),
    ],
)
def test_bad_points(example, kw, match):
    with pytest.raises(tiso.ModelError, match=match):
        S.sweep(example, **kw)


def test_rx_ry_rz_are_the_3d_rotation_axes_only():
    robot3 = tiso.load_example("spine3d-single").robot
    ax = S.parse_axis(robot3, "v2.rz=-5deg:5deg:3")
    assert ax.target == ("pose", 1, 5) and ax.unit == "rad"
    assert S.parse_axis(robot3, "v2.phi_z=0:1:2").target == ax.target
    robot2 = tiso.load_example("spine2d-bending").robot
    with pytest.raises(tiso.ModelError, match="unknown field 'rz'"):
        S.parse_axis(robot2, "v5.rz=0:1:2")
