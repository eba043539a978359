"""verify_solution, monte_carlo, their pictures and the verify / export-mujoco commands."""

from __future__ import annotations

import itertools
import json
import re
import warnings
from pathlib import Path

import numpy as np
import pytest

import tiso
from tiso import workers
from tiso.cli import main
from tiso.verify import parse_noise, write_pose_error_figures

SPRING = 838.8575  # N/m


@pytest.fixture(scope="module")
def hardware():
    ex = tiso.load_example("spine2d-hardware")
    return ex, ex.solve()


def inverted_pendulum_example() -> tiso.Example:
    frame = tiso.Body("frame", {"a": (0.0, 1.0)}, anchored=True)
    bar = tiso.Body(
        "bar",
        {"bottom": (0.0, 0.0), "top": (0.0, 0.5)},
        bars=[("bottom", "top")],
        masses={"top": 1.0},
    )
    robot = tiso.Robot(
        [frame, bar],
        [tiso.Cable("c", "frame.a", "bar.bottom", stiffness=1e3)],
        name="inverted",
    )
    poses = np.zeros((2, 2, 3))
    poses[1, 1, 1] = -0.05
    return tiso.Example(
        "inverted",
        "a bar standing on its string",
        robot,
        poses,
        {"objective": "2-norm"},
    )


# ---------------------------------------------------------------- verify_solution
def test_verify_trajectory_holds(hardware):
    ex, traj = hardware
    report = tiso.verify_solution(ex.robot, ex.poses[::10], traj.rest_lengths[::10])
    assert report.held and report.failed == []
    assert report.engine == "statics" and report.translation_tol == 1e-6
    assert report.translation_errors.shape == (5, 2)
    assert report.max_translation_error <= 1e-6
    assert "5/5 poses held" in report.summary()
    # printed, the report and each pose's check are one line, not arrays
    assert repr(report) == f"VerifyReport({report.summary()})"
    assert repr(report.poses[0]).startswith("PoseCheck(pose 0, held=True, ")
    assert "array" not in repr(report.poses[0])
    table = report.table().splitlines()
    assert len(table) == 1 + 5 and "vertebra" in table[1]
    assert all(p.stable and p.min_eigenvalue > 0 for p in report.poses)


def test_verify_from_a_solution_without_stiffness():
    """quadruped: no stiffness of its own; rest lengths from tensions and a spring."""
    ex = tiso.load_example("quadruped-bending")
    traj = ex.solve()
    poses = ex.poses[[0, 19]]
    with pytest.raises(tiso.ModelError, match="needs a stiffness, and"):
        tiso.verify_solution(ex.robot, poses, traj.tensions[[0, 19]])
    sub = tiso.solve_trajectory(ex.robot, poses, **ex.options)
    report = tiso.verify_solution(
        ex.robot, poses, sub, stiffness=SPRING, pose_indices=[0, 19]
    )
    assert report.held, report.table()
    assert [p.index for p in report.poses] == [0, 19]


def test_verify_reports_unstable_and_failed_poses():
    ex = inverted_pendulum_example()
    traj = ex.solve()
    report = tiso.verify_solution(ex.robot, ex.poses, traj)
    assert not report.held and report.failed == [0, 1]
    assert all(p.stable is False for p in report.poses)
    assert "unstable" in report.table()
    # a pose whose inverse statics failed is reported, not tried
    u = traj.rest_lengths.copy()
    u[1] = np.nan
    report = tiso.verify_solution(ex.robot, ex.poses, u)
    assert "no rest lengths" in report.poses[1].message
    assert np.isnan(report.poses[1].translation_error).all()


def test_verify_a_disturbed_rest_length_fails(hardware):
    ex, traj = hardware
    u = traj.rest_lengths[:2].copy()
    u[1, 2] += 1e-3
    report = tiso.verify_solution(ex.robot, ex.poses[:2], u)
    assert report.failed == [1]
    assert report.poses[1].translation_error[1] > 1e-5
    loose = tiso.verify_solution(ex.robot, ex.poses[:2], u, translation_tol=0.05)
    assert loose.poses[1].translation_error[1] < 0.05
    assert loose.held == (loose.poses[1].rotation_error[1] <= 1e-6)


def test_verify_bad_arguments(hardware):
    ex, traj = hardware
    with pytest.raises(tiso.ModelError, match="engine"):
        tiso.verify_solution(ex.robot, ex.poses, traj, engine="bullet")
    with pytest.raises(tiso.ModelError, match="single pose"):
        tiso.verify_solution(ex.robot, ex.poses[0], traj.rest_lengths[0])
    with pytest.raises(tiso.ModelError, match="shape"):
        tiso.verify_solution(ex.robot, ex.poses[:3], traj.rest_lengths[:2])


def test_mujoco_engine(hardware):
    pytest.importorskip("mujoco")
    pytest.importorskip("tiso.mjcf")
    ex, traj = hardware
    report = tiso.verify_solution(
        ex.robot, ex.poses[:1], traj.rest_lengths[:1], engine="mujoco"
    )
    assert report.engine == "mujoco" and report.translation_tol == 1e-3
    assert report.held, report.table()
    assert report.poses[0].stable is None


# ---------------------------------------------------------------- Monte Carlo
def test_monte_carlo_is_reproducible_and_sized(hardware):
    ex, traj = hardware
    poses, u = ex.poses[:4], traj.rest_lengths[:4]
    kw = {"resolution": 1e-4, "offset": 2e-4, "stiffness_error": 0.02, "samples": 3}
    a = tiso.monte_carlo(ex.robot, poses, u, seed=7, **kw)
    b = tiso.monte_carlo(ex.robot, poses, u, seed=7, **kw)
    c = tiso.monte_carlo(ex.robot, poses, u, seed=8, **kw)
    np.testing.assert_array_equal(a.translation_errors, b.translation_errors)
    assert not np.array_equal(a.translation_errors, c.translation_errors)
    assert a.translation_errors.shape == (3, 4, 2)
    assert a.errors.shape == a.poses.shape == (3, 4, 2, 3)
    assert a.translation_mean.shape == a.rotation_std.shape == (4, 2)
    assert a.held.all()
    assert np.all(a.translation_errors[:, :, 0] == 0)  # the frame does not move
    assert 1e-6 < a.translation_mean[:, 1].mean() < 1e-2
    # the signed components agree with the distances
    np.testing.assert_allclose(
        np.linalg.norm(a.errors[..., :2], axis=-1), a.translation_errors, atol=1e-15
    )
    assert a.node_error("vertebra.c").shape == (3, 4)
    assert "3 runs of 4 poses, seed 7" in a.summary()
    assert repr(a) == (
        "MonteCarloResult(spine2d-hardware (statics), 3 runs of 4 poses, seed 7,"
        " 100.0% at rest stably)"
    )


def test_verify_and_monte_carlo_show_a_bar_only_when_asked(hardware, capsys):
    """One step a pose (samples x poses for a Monte Carlo); nothing on
    stderr by default, or with None off a terminal."""
    ex, traj = hardware
    poses, u = ex.poses[:3], traj.rest_lengths[:3]
    report = tiso.verify_solution(ex.robot, poses, u, progress=True)
    assert "/3 [" in capsys.readouterr().err  # tqdm's bar, e.g. "1/3 [..., pose/s]"
    mc = tiso.monte_carlo(ex.robot, poses, u, offset=1e-4, samples=2, progress=True)
    assert "/6 [" in capsys.readouterr().err
    # the bar changes nothing
    assert report.held
    again = tiso.monte_carlo(ex.robot, poses, u, offset=1e-4, samples=2)
    np.testing.assert_array_equal(again.translation_errors, mc.translation_errors)
    tiso.verify_solution(ex.robot, poses, u, progress=None)  # not a terminal
    tiso.monte_carlo(ex.robot, poses, u, samples=1, progress=None)
    assert capsys.readouterr().err == ""


def test_checks_and_runs_on_workers_are_the_same(hardware, capsys, monkeypatch):
    """The poses' checks, and the Monte Carlo's runs with their random
    errors, do not depend on the processes they run on; the bar is stepped
    as each part ends; a bad count is refused. (Every part on a worker of
    its own here: a worker's least share, MIN_CHECKS_PER_WORKER poses, set
    to one.)"""
    from tiso import verify

    ex, traj = hardware
    poses, u = ex.poses[:3], traj.rest_lengths[:3]
    kw = {"resolution": 1e-4, "offset": 2e-4, "stiffness_error": 0.02, "seed": 5}
    one = tiso.monte_carlo(ex.robot, poses, u, samples=3, **kw)
    report = tiso.verify_solution(ex.robot, poses, u)
    monkeypatch.setattr(verify, "MIN_CHECKS_PER_WORKER", 1)
    spread_over: list[int] = []  # (the engine's calls: really on workers)
    engine = workers.compute_locally

    def spy(tasks, workers, **kwargs):
        spread_over.append(workers)
        return engine(tasks, workers, **kwargs)

    monkeypatch.setattr(workers, "compute_locally", spy)
    two = tiso.monte_carlo(
        ex.robot, poses, u, samples=3, workers=2, progress=True, **kw
    )
    assert "/9 [" in capsys.readouterr().err
    fields = ("poses", "errors", "translation_errors", "rotation_errors")
    for name in (*fields, "node_errors", "held", "slack"):
        np.testing.assert_array_equal(getattr(two, name), getattr(one, name))
    assert one.translation_errors[:, :, 1].max() > 0  # (errors were made)
    spread = tiso.verify_solution(ex.robot, poses, u, workers=2, progress=True)
    assert "/3 [" in capsys.readouterr().err
    assert spread.table() == report.table()
    assert [c.index for c in spread.poses] == [0, 1, 2]
    assert spread_over == [2, 2]
    # a pose that is not tried (no rest lengths) is reported the same way
    gap = np.array(u, dtype=float)
    gap[1] = np.nan
    alone = tiso.monte_carlo(ex.robot, poses, gap, samples=2, **kw)
    spread_mc = tiso.monte_carlo(ex.robot, poses, gap, samples=2, workers=2, **kw)
    np.testing.assert_array_equal(
        spread_mc.translation_errors, alone.translation_errors
    )
    assert np.isnan(alone.translation_errors[:, 1]).all() and not alone.held[:, 1].any()
    checked = tiso.verify_solution(ex.robot, poses, gap, workers=2)
    assert checked.table() == tiso.verify_solution(ex.robot, poses, gap).table()
    assert not checked.poses[1].held
    for bad in (0, 1.5, True):
        with pytest.raises(tiso.ModelError, match="workers"):
            tiso.monte_carlo(ex.robot, poses, u, samples=2, workers=bad)
        with pytest.raises(tiso.ModelError, match="workers"):
            tiso.verify_solution(ex.robot, poses, u, workers=bad)


def test_a_worker_takes_its_least_share_of_poses() -> None:
    from tiso.verify import MIN_CHECKS_PER_WORKER as least
    from tiso.workers import contiguous_parts, workers_for

    assert workers_for(8, 20, least - 1, least) == 1  # (too few: this process)
    assert workers_for(8, 100, 2 * least, least) == 2
    assert workers_for(2, 100, 50 * least, least) == 2  # (no more than asked)
    assert workers_for(8, 3, 50 * least, least) == 3  # (no more than parts)
    # the parts cover every pose once, in order, within one of each other
    for T, k in ((0, 1), (7, 3), (20, 8), (100, 7)):
        parts = contiguous_parts(T, k)
        assert len(parts) == k and parts[0][0] == 0 and parts[-1][1] == T
        assert all(a[1] == b[0] for a, b in itertools.pairwise(parts))
        sizes = [b - a for a, b in parts]
        assert max(sizes) - min(sizes) <= 1


def test_monte_carlo_without_errors_gives_none(hardware):
    ex, traj = hardware
    mc = tiso.monte_carlo(ex.robot, ex.poses[:2], traj.rest_lengths[:2], samples=2)
    assert np.nanmax(mc.translation_errors) <= 1e-9


def test_monte_carlo_error_grows_with_its_cause(hardware):
    ex, traj = hardware
    poses, u = ex.poses[:3], traj.rest_lengths[:3]
    small = tiso.monte_carlo(ex.robot, poses, u, offset=1e-4, samples=4, seed=1)
    large = tiso.monte_carlo(ex.robot, poses, u, offset=1e-3, samples=4, seed=1)
    # same draws, ten times the size: about ten times the error (nearly linear)
    ratio = large.translation_mean[:, 1] / small.translation_mean[:, 1]
    assert np.all((ratio > 7) & (ratio < 13)), ratio


def test_monte_carlo_resolution_is_a_bounded_rounding(hardware):
    """With resolution r, every rest length moves by at most r/2."""
    ex, traj = hardware
    u = traj.rest_lengths[:1]
    r = 1e-3
    mc = tiso.monte_carlo(ex.robot, ex.poses[:1], u, resolution=r, samples=6, seed=2)
    # the pose moves as the rest lengths do: bounded by the worst rounding
    f = tiso.solve_forward_statics(ex.robot, u[0] + r / 2, ex.poses[0])
    bound = 4 * np.linalg.norm(f.pose[1, :2] - ex.poses[0][1, :2])
    assert 0 < mc.translation_errors[:, 0, 1].max() <= bound


def test_monte_carlo_bad_arguments(hardware):
    ex, traj = hardware
    with pytest.raises(tiso.ModelError, match="samples"):
        tiso.monte_carlo(ex.robot, ex.poses[:1], traj.rest_lengths[:1], samples=0)
    with pytest.raises(tiso.ModelError, match="offset"):
        tiso.monte_carlo(ex.robot, ex.poses[:1], traj.rest_lengths[:1], offset=-1)
    with pytest.raises(tiso.ModelError, match="0.3"):
        tiso.monte_carlo(
            ex.robot, ex.poses[:1], traj.rest_lengths[:1], stiffness_error=0.5
        )


def test_the_settled_column_judges_at_the_reports_tolerance():
    from tiso.mjcf import MujocoResult
    from tiso.verify import _settled_word

    def result(settled: bool, motion: float) -> MujocoResult:
        zero = np.zeros(1)
        return MujocoResult(
            pose=np.zeros((1, 3)), translation_error=zero, rotation_error=zero,
            slack_cables=(), settled=settled, simulated_time=30.0, message="",
            motion=motion, motion_before=motion,
        )  # fmt: skip

    assert _settled_word(result(True, float("nan")), 1e-3) == "true"
    assert _settled_word(result(False, 0.15e-3), 1e-3) == "false"
    assert _settled_word(result(False, 0.15e-3), 2e-3) == "at rest"  # (as held)
    assert result(False, 0.15e-3).held(translation_tol=2e-3)


def test_parse_noise():
    assert parse_noise(["resolution=0.1mm", "offset=2 mm", "stiffness=5%"]) == {
        "resolution": pytest.approx(1e-4),
        "offset": pytest.approx(2e-3),
        "stiffness_error": pytest.approx(0.05),
    }
    with warnings.catch_warnings():  # (a bare millimetre in m: quiet)
        warnings.simplefilter("error", tiso.UnitWarning)
        assert parse_noise(["offset=0.001"]) == {"offset": 0.001}
        assert parse_noise(["offset=1 cm"]) == {"offset": pytest.approx(0.01)}
    # a bare number of a centimetre or more: perhaps meant in mm
    with pytest.warns(tiso.UnitWarning, match=r"offset=1 is read as 1 m .*offset=1mm"):
        assert parse_noise(["offset=1"]) == {"offset": 1.0}
    for bad in ("resolution", "speed=1", "offset=1 kg", "stiffness=x"):
        with pytest.raises(tiso.ModelError):
            parse_noise([bad])


def test_pictures(tmp_path, hardware):
    import matplotlib.pyplot as plt

    ex, traj = hardware
    mc = tiso.monte_carlo(
        ex.robot, ex.poses[:5], traj.rest_lengths[:5], offset=5e-4, samples=3
    )
    axes = tiso.plot_pose_errors(mc)
    assert len(axes) == 3 and axes[0].get_ylabel() == "x error (mm)"
    band = axes[0].collections[0].get_paths()[0].vertices
    assert np.ptp(band[:, 1]) > 0  # the standard deviation is drawn
    np.testing.assert_allclose(
        axes[0].lines[0].get_ydata(), mc.error_mean[:, 1, 0] * 1e3
    )
    plt.close(axes[0].figure)
    ax = tiso.plot_mean_path(mc)
    assert ax.get_xlabel() == "x (mm)"
    plt.close(ax.figure)
    with pytest.raises(tiso.ModelError, match="unknown body"):
        tiso.plot_pose_errors(mc, "tail")
    files = write_pose_error_figures(tmp_path, mc)
    assert sorted(f.name for f in files) == [
        "mean_path.png",
        "mean_path.svg",
        "pose_errors.png",
        "pose_errors.svg",
    ]
    assert all(f.stat().st_size > 1000 for f in files)


@pytest.fixture(scope="module")
def spine_mc():
    """A small Monte Carlo of the bending spine: four moving vertebrae."""
    ex = tiso.load_example("spine2d-bending")
    traj = ex.solve()
    return tiso.monte_carlo(
        ex.robot, ex.poses[:2], traj.rest_lengths[:2], offset=5e-4, samples=2
    )


def test_pose_error_figures_draw_every_moving_body(tmp_path, spine_mc):
    from tiso.verify import _pose_error_figures

    mc = spine_mc
    moving = [mc.body_names[k] for k in mc.free_bodies]
    assert len(moving) == 4
    errors, paths = _pose_error_figures(mc)
    titles = [ax.get_title() for ax in errors.axes if ax.get_title()]
    for name in moving:
        assert sum(f": {name} pose error" in t for t in titles) == 1, titles
    assert len(errors.axes) == 3 * len(moving)  # x, y, angle for each body
    panels = [ax.get_title() for ax in paths.axes if ax.has_data()]
    assert sorted(panels) == sorted(f"{mc.robot_name}: path of {n}" for n in moving)
    # each column is that body's errors
    k = mc.free_bodies[2]
    column = [ax for ax in errors.axes if moving[2] in ax.get_title()][0]
    np.testing.assert_allclose(
        column.lines[0].get_ydata(), mc.error_mean[:, k, 0] * 1e3
    )
    # one body when asked for, and the worst ones when there are many
    errors, paths = _pose_error_figures(mc, "v3")
    assert len(errors.axes) == 3
    errors, paths = _pose_error_figures(mc, max_bodies=2)
    assert len(errors.axes) == 6
    worst = np.argsort(-np.nanmax(mc.translation_mean[:, list(mc.free_bodies)], axis=0))
    shown = [moving[i] for i in sorted(worst[:2])]
    titles = [ax.get_title() for ax in errors.axes if ax.get_title()]
    assert all(any(f": {n} pose error" in t for t in titles) for n in shown), titles
    assert "2 of 4 moving bodies" in errors.get_suptitle()


# ---------------------------------------------------------------- command line
def test_cli_verify_example(capsys):
    assert main(["verify", "spine2d-single"]) == 0
    out = capsys.readouterr().out
    assert "1/1 pose held" in out and "v2" in out and "min eig" in out


def test_cli_verify_results_folder(tmp_path, capsys, monkeypatch):
    out = tmp_path / "res"
    assert main(["run", "spine2d-hardware", "--out", str(out)]) == 0
    capsys.readouterr()
    assert main(["verify", str(out), "--pose", "7"]) == 0
    text = capsys.readouterr().out
    assert "1/1 pose held" in text and "\n   7  vertebra" in text
    monkeypatch.setattr(tiso.verify, "MIN_CHECKS_PER_WORKER", 1)
    # (the default, one process per usable core, made two on any machine)
    monkeypatch.setattr(tiso.workers, "usable_cores", lambda: 2)
    code = main(
        [
            "verify",
            str(out),
            "--pose",
            "7",
            "--noise",
            "resolution=0.1mm",
            "--noise",
            "offset=0.2mm",
            "--samples",
            "3",
            "--seed",
            "4",
            "--plot",
        ]
    )
    assert code == 0
    text = capsys.readouterr().out
    assert "3 runs of 1 pose, seed 4" in text and "vertebra: translation" in text
    assert (out / "pose_errors.png").exists() and (out / "mean_path.svg").exists()
    # (those runs on two processes, each given any share; on one, the same)
    noise = ["--noise", "resolution=0.1mm", "--noise", "offset=0.2mm"]
    args = ["verify", str(out), "--pose", "7", *noise, "--samples", "3", "--seed", "4"]
    assert main([*args, "--workers", "1"]) == 0
    alone = capsys.readouterr().out
    assert [ln for ln in text.splitlines() if "translation" in ln] == [
        ln for ln in alone.splitlines() if "translation" in ln
    ]
    assert main(["verify", str(out), "--pose", "99"]) == 1


def test_cli_verify_plot_adds_its_section_to_the_report(tmp_path, capsys):
    # `tiso verify DIR --plot` keeps its outcome in the folder: the report shows
    # it, and so does the report that `tiso plot DIR` redraws
    out = tmp_path / "res"
    assert (
        main(
            [
                "solve",
                str(_examples() / "spine2d-hardware.toml"),
                "--pose",
                "3",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    assert main(["verify", str(out), "--plot"]) == 0
    data = json.loads((out / "verification.json").read_text())
    assert data["poses"][0]["index"] == 3 and data["poses"][0]["held"]
    assert data["monte_carlo"] is None
    text = (out / "report.html").read_text(encoding="utf-8")
    assert "1/1 pose held" in text
    assert not (out / "pose_errors.png").exists()  # no Monte Carlo, no figure
    assert main(["plot", str(out)]) == 0
    assert "1/1 pose held" in (out / "report.html").read_text(encoding="utf-8")
    # new results: the verification of the old ones is gone
    assert (
        main(
            [
                "solve",
                str(_examples() / "spine2d-hardware.toml"),
                "--pose",
                "4",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    assert not (out / "verification.json").exists()


def _examples():
    return Path(__file__).resolve().parents[1] / "examples"


def test_cli_verify_needs_stiffness_and_takes_it(capsys):
    assert main(["verify", "quadruped-lattice"]) == 1
    assert "--stiffness" in capsys.readouterr().err
    assert main(["verify", "quadruped-lattice", "--stiffness", "4.79 lbf/in"]) == 0
    assert "1/1 pose held" in capsys.readouterr().out


def test_cli_verify_exits_3_when_a_pose_does_not_hold(tmp_path, capsys):
    path = tmp_path / "inverted.toml"
    tiso.save(inverted_pendulum_example(), path)
    assert main(["verify", str(path)]) == 3
    out = capsys.readouterr().out
    assert "0/2 poses held" in out and "unstable" in out and "NO" in out


def test_cli_verify_user_errors(tmp_path, capsys):
    assert main(["verify", "spine2d-single", "--noise", "speed=1"]) == 1
    assert main(["verify", "spine2d-single", "--plot"]) == 1  # no folder to write
    assert main(["verify", "spine2d-single", "--pose", "3"]) == 1
    assert main(["verify", str(tmp_path)]) == 1  # no results.json
    err = capsys.readouterr().err
    assert err.count("tiso: error:") == 4
    assert main(["verify", "spine2d-single", "--workers", "0"]) == 1
    assert "--workers must be at least 1, got 0" in capsys.readouterr().err


def test_cli_export_mujoco_from_a_results_folder(tmp_path, capsys):
    # verify takes a results folder; so does export-mujoco: the saved solution
    pytest.importorskip("tiso.mjcf")
    res = tmp_path / "res"
    assert main(["run", "spine2d-hardware", "--out", str(res)]) == 0
    from_file, from_dir = tmp_path / "a.xml", tmp_path / "b.xml"
    assert (
        main(["export-mujoco", "spine2d-hardware", "--pose", "3", "-o", str(from_file)])
        == 0
    )
    assert main(["export-mujoco", str(res), "--pose", "3", "-o", str(from_dir)]) == 0
    assert "pose 3" in capsys.readouterr().out
    # a model's --key cannot change a folder's saved poses: refused, not ignored
    for line in (["verify", str(res), "--key", "up"],
                 ["export-mujoco", str(res), "--key", "up", "-o", str(tmp_path / "c.xml")]):  # fmt: skip
        assert main(line) == 1
        assert "a results folder has its solved poses" in capsys.readouterr().err
    # the same model, its numbers to rounding (the folder's tensions come
    # from the trajectory's solve, the file's from a single pose's)
    number = r"-?\d+(?:\.\d*)?(?:e[-+]?\d+)?"
    a, b = from_dir.read_text(), from_file.read_text()
    assert re.sub(number, "#", a) == re.sub(number, "#", b)
    np.testing.assert_allclose(
        [float(v) for v in re.findall(number, a)],
        [float(v) for v in re.findall(number, b)],
        rtol=1e-9,
        atol=1e-12,
    )
    # a folder of one pose: that pose by default, and no other
    one = tmp_path / "one"
    rig = Path(__file__).resolve().parents[1] / "examples" / "spine2d-hardware.toml"
    assert main(["solve", str(rig), "--pose", "7", "--out", str(one)]) == 0
    assert main(["export-mujoco", str(one), "-o", str(tmp_path / "c.xml")]) == 0
    assert "pose 7" in capsys.readouterr().out
    assert (
        main(["export-mujoco", str(one), "--pose", "2", "-o", str(tmp_path / "d.xml")])
        == 1
    )
    assert "--pose 2 is not in" in capsys.readouterr().err


@pytest.mark.parametrize("command", ["verify", "export-mujoco"])
def test_cli_says_no_such_file_folder_or_example(tmp_path, capsys, command):
    argv = [command, str(tmp_path / "nosuchdir")] + (
        ["-o", str(tmp_path / "x.xml")] if command == "export-mujoco" else []
    )
    assert main(argv) == 1
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0
    assert f"no such file, folder or example: '{tmp_path / 'nosuchdir'}'" in err, err
    assert "unknown example" not in err


def test_cli_export_mujoco(tmp_path, capsys):
    pytest.importorskip("tiso.mjcf")
    path = tmp_path / "robot.xml"
    assert (
        main(["export-mujoco", "spine2d-hardware", "--pose", "3", "-o", str(path)]) == 0
    )
    assert "wrote" in capsys.readouterr().out
    text = path.read_text()
    assert text.lstrip().startswith("<mujoco")
    assert (
        main(["export-mujoco", "spine2d-hardware", "--pose", "50", "-o", str(path)])
        == 1
    )


@pytest.mark.parametrize("command", ["verify", "export-mujoco"])
def test_cli_help(command, capsys):
    with pytest.raises(SystemExit) as exc:
        main([command, "--help"])
    assert exc.value.code == 0
    assert "--pose" in capsys.readouterr().out


def test_results_folder_inputs_round_trip(tmp_path):
    """What tiso verify reads from a folder is what was solved."""
    out = tmp_path / "res"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert main(["solve", "examples/hanging-bar.toml", "--out", str(out)]) == 0
    data = json.loads((out / "results.json").read_text())
    ex = tiso.load("examples/hanging-bar.toml")
    np.testing.assert_allclose(data["poses"], ex.poses)
    assert main(["verify", str(out)]) == 0


def test_start_offset_finds_the_pose_again(capsys):
    """Started 1 cm and 0.01 rad off every moving body, forward statics
    comes back to each pose (errors tiny but not zero: it did move)."""
    from tiso.verify import offset_pose, verification_data, verify_solution

    ex = tiso.load_example("spine2d-bending")
    poses = np.asarray(ex.poses[:3])
    traj = tiso.solve_trajectory(ex.robot, poses, **ex.options)
    report = verify_solution(ex.robot, poses, traj, start_offset=(0.01, 0.01))
    assert report.held and report.start_offset == (0.01, 0.01)
    assert 0 < report.max_translation_error < 1e-9
    assert all(p.result.iterations > 0 for p in report.poses)
    assert "started 10 mm and 0.573 deg off every moving body" in report.summary()
    assert verification_data(report)["start_offset"] == [0.01, 0.01]
    # the start: moving bodies moved and turned, anchored ones where they are
    start = offset_pose(ex.robot, poses[0], 0.01, 0.02)
    moving = ex.robot.free_bodies
    anchored = [k for k in range(ex.robot.num_bodies) if k not in moving]
    np.testing.assert_allclose(
        start[moving] - poses[0][moving], [[0.01, 0.01, 0.02]] * len(moving), atol=1e-15
    )
    np.testing.assert_array_equal(start[anchored], poses[0][anchored])
    for bad in ("1 cm", (0.01, np.nan), (1, 2, 3), True):
        with pytest.raises(tiso.ModelError, match="`start_offset` must be"):
            verify_solution(ex.robot, poses, traj, start_offset=bad)
    # the command line: --start-offset LENGTH[,ANGLE]
    assert (
        main(
            [
                "verify",
                "spine2d-bending",
                "--pose",
                "0",
                "--start-offset",
                "1 cm,0.5 deg",
            ]
        )
        == 0
    )
    assert "started 10 mm and 0.5 deg off every moving body" in capsys.readouterr().out
    assert main(["verify", "spine2d-bending", "--start-offset", "1 cm,2,3"]) == 1
    assert "--start-offset must be LENGTH or LENGTH,ANGLE" in capsys.readouterr().err


INVERTED = """<mujoco model="inverted">
  <worldbody>
    <site name="hook" pos="0 0 0.5"/>
    <body name="bar" pos="0 0 0.2">
      <freejoint/>
      <geom type="capsule" fromto="0 0 -0.1 0 0 0.1" size="0.005" mass="0.1"/>
      <site name="lo" pos="0 0 -0.1"/><site name="hi" pos="0 0 0.1"/>
    </body>
  </worldbody>
  <tendon>
    <spatial name="rope" stiffness="1000" springlength="0 0.39902">
      <site site="hook"/><site site="lo"/>
    </spatial>
  </tendon>
</mujoco>
"""


def test_mujoco_checks_start_off_the_pose_so_an_unstable_balance_shows(
    tmp_path, capsys
):
    """A bar standing on the one rope that holds it up from below its
    centre is in balance, and unstable. MuJoCo started exactly there keeps
    it there ("held"); by default the MuJoCo check starts 0.5 mm and 0.2
    deg off, and the bar falls, as the statics engine's stiffness says."""
    pytest.importorskip("mujoco")
    from tiso.verify import MUJOCO_START_OFFSET

    path = tmp_path / "inverted.xml"
    path.write_text(INVERTED)
    out = tmp_path / "r"
    assert main(["solve", str(path), "--out", str(out)]) == 0
    assert "  binding bounds: none\n" in capsys.readouterr().out  # (one line)
    assert main(["verify", str(out)]) == 3  # (statics: unstable)
    assert "unstable" in capsys.readouterr().out
    assert main(["verify", str(out), "--engine", "mujoco"]) == 3
    said = capsys.readouterr().out
    assert "0/1 pose held" in said and "started 0.5 mm and 0.2 deg off" in said
    # started exactly at the pose, nothing moves: only with --start-offset 0
    assert main(["verify", str(out), "--engine", "mujoco", "--start-offset", "0"]) == 0
    assert "1/1 pose held" in capsys.readouterr().out
    assert MUJOCO_START_OFFSET == (5e-4, np.radians(0.2))
    # its drift, where nothing moved, names the bar, not the anchored world
    ex = tiso.load(path)
    sol = tiso.solve_inverse_statics(ex.robot, ex.poses[0], **ex.options)
    res = tiso.mjcf.simulate_mujoco(ex.robot, ex.poses[0], sol.rest_lengths)
    assert "largest drift 0 mm ('bar')" in res.message, res.message


@pytest.mark.filterwarnings("ignore::tiso.ReactionsNotUniqueWarning")
def test_start_offset_in_mujoco_pins_the_model_at_the_pose():
    """The MuJoCo model (and its pins) is built at the pose and the bodies
    let go from the offset start: the pose is found again (the review found
    the model built at the start, its pinned body held off the pose)."""
    pytest.importorskip("mujoco")
    from tiso.verify import verify_solution

    ex = tiso.load_example("spine2d-single")
    traj = tiso.solve_trajectory(ex.robot, ex.poses, **ex.options)
    report = verify_solution(
        ex.robot, ex.poses, traj, engine="mujoco", start_offset=(0.01, 0.0087)
    )
    assert report.held, report.table()
    assert report.max_translation_error < 1e-3
