"""The command line, called through main(argv) like a user would."""

from __future__ import annotations

import csv
import json
import subprocess
import sys

import numpy as np
import pytest

import tiso
from tiso.cli import build_parser, main


def test_run_and_solve_take_a_stiffness_for_the_cables_without_one(tmp_path, capsys):
    """quadruped-bending has no stiffness: no rest lengths, and the note says
    how to give one; with --stiffness the cables get it (rest lengths as the
    library computes them with it), on `run` and `solve` alike."""
    ex = tiso.load_example("quadruped-bending")
    assert main(["run", "quadruped-bending", "--out", str(tmp_path / "a")]) == 0
    assert "or here with --stiffness 1000)" in capsys.readouterr().out
    out = tmp_path / "b"
    assert (
        main(["run", "quadruped-bending", "--stiffness", "1000", "--out", str(out)])
        == 0
    )
    assert "no rest lengths" not in capsys.readouterr().out
    data = json.loads((out / "results.json").read_text())
    assert data["stiffness"] == [1000.0] * ex.robot.num_cables
    want = tiso.solve_trajectory(
        ex.robot.with_stiffness(1000.0), ex.poses, **ex.options
    )
    np.testing.assert_allclose(
        np.array(data["rest_lengths"], float), want.rest_lengths, rtol=1e-12
    )
    path = tiso.save(ex, tmp_path / "q.toml")
    assert main(["solve", str(path), "--pose", "3", "--stiffness", "4.79 lbf/in"]) == 0
    assert main(["solve", str(path), "--stiffness", "-1"]) == 1
    assert "--stiffness must be > 0" in capsys.readouterr().err


def test_run_and_solve_take_a_minimum_force_density(tmp_path, capsys):
    """--min-force-density (with a unit or in N/m) is the solve's c, as
    [solve] min_force_density would be: every cable at or above it, and
    results.json records it; a force is refused, naming the option."""
    out = tmp_path / "c"
    line = ["run", "quadruped-bending", "--out", str(out)]
    assert main([*line, "--min-force-density", "2 N/m"]) == 0
    data = json.loads((out / "results.json").read_text())
    assert data["options"]["min_force_density"] == 2.0
    q = np.array(data["force_densities"], float)
    assert np.all(q >= 2.0 * (1 - 1e-12)) and np.any(np.abs(q - 2.0) <= 1e-9)
    capsys.readouterr()
    assert main(["solve", "quadruped-bending", "--min-force-density", "2 N"]) == 1
    assert (
        "--min-force-density: '2 N' is not a force density" in capsys.readouterr().err
    )


def test_rest_lengths_of_zero_or_less_get_a_note_and_export_says_why(tmp_path, capsys):
    """Cables so soft (1 N/m) that their tension is more than stiffness x
    length need a rest length <= 0: the optimum as asked, which no cable
    can have. The run says so, naming the way out, and export-mujoco's
    refusal says why; at 1000 N/m there is no note."""
    out = tmp_path / "soft"
    assert (
        main(["run", "quadruped-bending", "--stiffness", "1", "--out", str(out)]) == 0
    )
    said = capsys.readouterr().out
    assert "need a rest length <= 0 at 20 of 20 pose(s)" in said
    assert "min_rest_length" in said
    data = json.loads((out / "results.json").read_text())
    assert np.nanmin(np.array(data["rest_lengths"], float)) <= 0
    assert main(["export-mujoco", str(out), "-o", str(tmp_path / "m.xml")]) == 1
    err = capsys.readouterr().err
    assert "a rest length <= 0" in err and "min_rest_length" in err
    assert not (tmp_path / "m.xml").exists()
    assert (
        main(["solve", "quadruped-bending", "--pose", "0", "--stiffness", "1000"]) == 0
    )
    assert "rest length <= 0" not in capsys.readouterr().out


def test_examples_lists_one_line_each(capsys):
    assert main(["examples"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert [line.split()[0] for line in lines] == list(tiso.EXAMPLE_NAMES)


@pytest.mark.filterwarnings("ignore::tiso.ReactionsNotUniqueWarning")
@pytest.mark.parametrize("name", tiso.EXAMPLE_NAMES)
def test_run_writes_results(tmp_path, capsys, name):
    out = tmp_path / "res"
    assert main(["run", name, "--out", str(out)]) == 0
    text = capsys.readouterr().out
    ex = tiso.load_example(name)
    assert f"{ex.num_poses} pose" in text and f"{ex.robot.num_cables} cables" in text
    assert "largest tension" in text and "binding bounds" in text and " ms" in text
    data = json.loads((out / "results.json").read_text())
    T, s = ex.num_poses, ex.robot.num_cables
    for key in ("force_densities", "tensions", "cable_lengths", "rest_lengths"):
        assert np.shape(data[key]) == (T, s), key
    assert np.shape(data["node_coordinates"]) == (
        T,
        ex.robot.num_nodes,
        ex.robot.dimension,
    )
    assert data["status"] == ["optimal"] * T
    assert data["cable_names"] == list(ex.robot.cable_names)
    traj = ex.solve()
    np.testing.assert_allclose(data["tensions"], traj.tensions, rtol=1e-12)
    # (no stiffness at all: no rest lengths, and the summary says why)
    assert ("no rest lengths or motor commands: no cable has a stiffness" in text) == (
        np.isnan(ex.robot.stiffness).all()
    )
    if np.isnan(ex.robot.stiffness).all():
        assert all(v is None for row in data["rest_lengths"] for v in row)
    else:
        np.testing.assert_allclose(
            np.array(data["rest_lengths"], float), traj.rest_lengths, rtol=1e-12
        )
    with open(out / "tensions.csv", newline="") as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == ["pose", "status", *ex.robot.cable_names]
    assert len(rows) == T + 1
    np.testing.assert_allclose(
        np.array(rows[1][2:], float), traj.tensions[0], rtol=1e-15
    )
    assert ("retractions" in data) == (name == "spine2d-hardware")


def test_hardware_retractions_in_metres(tmp_path):
    assert main(["run", "spine2d-hardware", "--out", str(tmp_path)]) == 0
    data = json.loads((tmp_path / "results.json").read_text())
    r = np.array(data["retractions"])
    assert r.shape == (50, 4)
    np.testing.assert_allclose(r[0], [0.10870, -0.00534, -0.02852, 0.01803], atol=5e-6)
    assert (tmp_path / "retractions.csv").exists()


def test_user_errors_are_one_line(tmp_path, capsys):
    assert main(["run", "spine2d-bendin", "--out", str(tmp_path)]) == 1
    err = capsys.readouterr().err.strip()
    assert (
        err.count("\n") == 0
        and "no such file or example: 'spine2d-bendin'" in err
        and "did you mean 'spine2d-bending'?" in err
    )
    (tmp_path / "file").write_text("x")
    assert main(["run", "spine2d-single", "--out", str(tmp_path / "file")]) == 1
    assert "not a folder" in capsys.readouterr().err


def test_debug_shows_traceback(tmp_path):
    with pytest.raises(tiso.ModelError):
        main(["--debug", "run", "nope", "--out", str(tmp_path)])


def test_console_script_and_module():
    res = subprocess.run(
        [sys.executable, "-m", "tiso", "examples"],
        capture_output=True,
        text=True,
        check=True,
    )
    assert "quadruped-bending" in res.stdout
    res = subprocess.run(
        [sys.executable, "-m", "tiso", "run", "nope", "--out", "x"],
        capture_output=True,
        text=True,
    )
    assert res.returncode == 1 and "Traceback" not in res.stderr


def test_a_wrong_command_line_exits_2_as_help_says(capsys):
    """argparse's own errors (an unknown choice) exit with status 2, which
    `tiso --help` lists beside tiso's own 1, 3 and 4."""
    with pytest.raises(SystemExit) as stop:
        main(["run", "quadruped-bending", "--out", "x", "--solver", "gurobi"])
    assert stop.value.code == 2
    assert "invalid choice: 'gurobi'" in capsys.readouterr().err
    # an unknown option close to one of the command's is named
    for line, said in (
        (["run", "quadruped-bending", "--outdir", "x"],
         "required: --out/-o (--outdir: did you mean --out?)"),
        (["run", "quadruped-bending", "--out", "x", "--plott"],
         "unrecognized arguments: --plott (--plott: did you mean --plot?)"),
        (["sweep", "spine2d-bending", "--grids=v5.y=0:1:2"],
         "(--grids: did you mean --grid?)"),
    ):  # fmt: skip
        with pytest.raises(SystemExit) as stop:
            main(line)
        assert stop.value.code == 2
        assert said in capsys.readouterr().err
    # an unknown option after the command: the command's usage line, not tiso's
    with pytest.raises(SystemExit):
        main(["solve", "quadruped-bending", "--bogus"])
    err = capsys.readouterr().err
    assert err.startswith("usage: tiso solve ") and "tiso solve: error: " in err
    with pytest.raises(SystemExit):  # (before the command: tiso's own)
        main(["--bogus", "solve", "quadruped-bending"])
    assert capsys.readouterr().err.startswith("usage: tiso [")
    # run and verify read a MuJoCo model's keyframe too
    commands = build_parser().commands
    assert all("--key" in commands[c].options for c in ("run", "verify", "solve"))
    # where an option stands: tiso's own before the command, the command's after
    for line, said in (
        (["run", "quadruped-bending", "-o", "x", "--debug"],
         "(--debug goes before the command)"),
        (["run", "quadruped-bending", "-o", "x", "--vers"],
         "(--vers (--version) goes before the command)"),
        (["run", "quadruped-bending", "-o", "x", "--debg"],
         "(--debg: did you mean --debug (before the command)?)"),
        (["--plott", "run", "quadruped-bending", "-o", "x"],
         "(--plott: did you mean --plot (after the command)?)"),
    ):  # fmt: skip
        with pytest.raises(SystemExit):
            main(line)
        assert said in capsys.readouterr().err
    # a command that is not one: the close one, or where its job is
    for line, said in (
        (["rnu", "quadruped-bending"], "(rnu: did you mean run?)"),
        (["--debug", "report", "results"], "(report: `tiso plot DIR` draws the figures"),
        (["simulate", "x"], "(simulate: `tiso verify` checks"),
    ):  # fmt: skip
        with pytest.raises(SystemExit) as stop:
            main(line)
        assert stop.value.code == 2
        assert said in capsys.readouterr().err
    for line in (
        ["run", "quadruped-bending", "--out", "x", "--zzz"],
        ["verify", "x", "--runs", "3"],  # (not --noise: too far)
        ["xyzzy", "x"],
    ):
        with pytest.raises(SystemExit):
            main(line)
        assert "did you mean" not in capsys.readouterr().err
    help_text = " ".join(build_parser().format_help().split())
    for status in (
        "0 done",
        "1 an error",
        "2 the command line itself is wrong",
        "3 some pose",
        "4 every pose solved",
    ):
        assert status in help_text


def test_solver_benchmark_runs(capsys):
    """benchmarks/compare_solvers.py runs (it is not timed here)."""
    import runpy
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "benchmarks" / "compare_solvers.py"
    runpy.run_path(str(path), run_name="__main__")
    out = capsys.readouterr().out
    assert out.count("| quadruped-bending") == 2 and "infeasible case" in out


def test_results_files_are_readable_by_others(tmp_path):
    import os
    import stat

    old = os.umask(0o022)
    try:
        assert main(["run", "particle-box", "--out", str(tmp_path)]) == 0
    finally:
        os.umask(old)
    for f in tmp_path.iterdir():
        assert stat.S_IMODE(f.stat().st_mode) == 0o644, f.name
    assert not any(
        p.name.startswith(".") for p in tmp_path.iterdir()
    )  # no temp files left


def test_bad_output_folder_fails_before_solving(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["run", "quadruped-bending", "--out", str(blocker / "sub")]) == 1
    captured = capsys.readouterr()
    assert captured.out == ""  # nothing solved or printed
    assert (
        "cannot create output folder" in captured.err
        and "Not a directory" in captured.err
    )


def test_no_rest_lengths_file_without_stiffness(tmp_path):
    assert main(["run", "quadruped-lattice", "--out", str(tmp_path)]) == 0
    assert not (tmp_path / "rest_lengths.csv").exists()
    assert (
        "retractions"
        not in json.loads((tmp_path / "results.json").read_text())["units"]
    )


def test_example_names_are_case_insensitive(tmp_path):
    assert main(["run", "Spine2D-Single", "--out", str(tmp_path)]) == 0


def test_pipe_closed_early_still_writes_results(tmp_path):
    cmd = f"{sys.executable} -m tiso run quadruped-bending --out {tmp_path} | head -1"
    res = subprocess.run(cmd, shell=True, capture_output=True, text=True)
    assert res.stdout.startswith("quadruped-bending")
    assert "Broken pipe" not in res.stderr
    assert (tmp_path / "results.json").exists()


@pytest.mark.filterwarnings("ignore::tiso.ReactionsNotUniqueWarning")
@pytest.mark.parametrize("name", tiso.EXAMPLE_NAMES)
def test_run_file_equals_run_name(tmp_path, name):
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "examples" / f"{name}.toml"
    assert main(["run", name, "--out", str(tmp_path / "a")]) == 0
    assert main(["run", str(path), "--out", str(tmp_path / "b")]) == 0
    a = json.loads((tmp_path / "a" / "results.json").read_text())
    b = json.loads((tmp_path / "b" / "results.json").read_text())
    for key in (
        "tensions",
        "force_densities",
        "rest_lengths",
        "cable_lengths",
        "status",
    ):
        assert a[key] == b[key], key
    assert a.get("retractions") == b.get("retractions")


def test_run_with_plot_then_redraw(tmp_path, capsys):
    import os

    out = tmp_path / "res"
    assert main(["run", "spine2d-bending", "--out", str(out), "--plot"]) == 0
    expected = {
        "robot.png",
        "robot.svg",
        "tensions.png",
        "force_densities.png",
        "rest_lengths.png",
        "bounds.png",
        "animation.gif",
        "report.html",
    }
    assert expected <= {p.name for p in out.iterdir()}
    html = (out / "report.html").read_text()
    assert "HB1" in html and "spine2d-bending" in html
    os.utime(out / "tensions.png", ns=(0, 0))
    said = capsys.readouterr()  # seconds of drawing: said once, before it starts
    assert said.err.count("drawing the figures, the animation and report.html") == 1
    assert "(figures drawn in " in said.out
    assert main(["plot", str(out)]) == 0  # redrawn from results.json alone
    assert (out / "tensions.png").stat().st_mtime_ns != 0
    said = capsys.readouterr()
    assert "report.html" in said.out and "drawn in " in said.out
    assert said.err.count("drawing the figures") == 1


def test_plot_needs_results(tmp_path, capsys):
    assert main(["plot", str(tmp_path)]) == 1
    assert "results.json" in capsys.readouterr().err
    from pathlib import Path

    example = Path(__file__).resolve().parents[1] / "examples" / "hanging-bar.toml"
    assert main(["solve", str(example), "--plot"]) == 1
    assert "--plot needs --out" in capsys.readouterr().err


def test_one_pose_keeps_its_index_and_stale_files_go(tmp_path):
    from pathlib import Path

    example = Path(__file__).resolve().parents[1] / "examples" / "hanging-bar.toml"
    out = tmp_path / "res"
    assert main(["run", "spine2d-hardware", "--out", str(out)]) == 0
    assert (out / "retractions.csv").exists()
    assert main(["solve", str(example), "--pose", "4", "--out", str(out)]) == 0
    assert not (out / "retractions.csv").exists()  # the rig's, stale now
    with open(out / "tensions.csv", newline="") as fh:
        rows = list(csv.reader(fh))
    assert [r[0] for r in rows[1:]] == ["4"]
    assert json.loads((out / "results.json").read_text())["pose_indices"] == [4]
    assert list(np.load(out / "results.npz")["pose_indices"]) == [4]


def test_save_needs_a_known_suffix(tmp_path):
    with pytest.raises(tiso.ModelError, match=r"\.toml or \.json"):
        tiso.save(tiso.load_example("spine2d-single"), tmp_path / "robot.yaml")
    assert not list(tmp_path.iterdir())


def test_solve_without_out_says_how_to_save(capsys):
    assert main(["solve", "spine2d-bending"]) == 0
    assert "nothing written: --out DIR saves the results" in capsys.readouterr().out
    assert main(["solve", "spine2d-bending", "--pose", "3"]) == 0
    assert "nothing written" not in capsys.readouterr().out  # (its table is the answer)
