"""Output folders: a run's files are published as one set, and tiso never
deletes or overwrites a file it did not write.

A run killed while it writes must leave a folder in which a reader (through
tiso) finds either the whole old run or the whole new one: the kills are
simulated in-process (an exception that skips every clean-up, as SIGKILL
does) at every step, and with a real SIGKILL in a child process.
"""

from __future__ import annotations

import csv
import io
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import tiso
import tiso._atomic as atomic
from tiso._atomic import MANIFEST, STAGE_PREFIX, Publication, read_manifest, resolve
from tiso.cli import main
from tiso.io import read_results

HANGING_BAR = Path(__file__).resolve().parents[1] / "examples" / "hanging-bar.toml"


def bar_file(folder: Path, steps: int) -> Path:
    """The README's hanging bar, lowered in `steps` poses."""
    text = HANGING_BAR.read_text(encoding="utf-8").replace(
        "steps = 5", f"steps = {steps}"
    )
    path = folder / f"bar{steps}.toml"
    path.write_text(text, encoding="utf-8")
    return path


def published(out: Path) -> dict[str, int]:
    """Every file of the folder's published run (as tiso's readers find it)
    -> how many poses it holds."""
    manifest = read_manifest(out)
    assert manifest is not None
    sizes = {}
    for name in manifest["files"]:
        data = resolve(out, name).read_bytes()
        if name.endswith(".json") and name != "verification.json":
            sizes[name] = json.loads(data)["num_poses"]
        elif name.endswith(".csv"):
            sizes[name] = len(list(csv.reader(io.StringIO(data.decode())))) - 1
        elif name.endswith(".npz"):
            with np.load(io.BytesIO(data)) as npz:
                sizes[name] = npz["tensions"].shape[0]
    return sizes


def leftovers(out: Path) -> list[str]:
    return sorted(p.name for p in out.iterdir() if p.name.startswith("."))


class Killed(BaseException):
    """A kill: no except or finally of tiso's may tidy up after it."""


@pytest.fixture
def old_run(tmp_path, capsys):
    """A folder holding a finished 5-pose run, and the 12-pose file to run next."""
    out = tmp_path / "res"
    assert main(["solve", str(bar_file(tmp_path, 5)), "--out", str(out)]) == 0
    assert set(published(out).values()) == {5}
    capsys.readouterr()
    return out, bar_file(tmp_path, 12)


# ----------------------------------------------------------- user's files
def test_a_users_own_figures_survive_a_run_without_plot(tmp_path, capsys):
    out = tmp_path / "res"
    out.mkdir()
    (out / "report.html").write_text("<p>my own notes</p>", encoding="utf-8")
    (out / "robot.png").write_bytes(b"\x89PNG my drawing")
    (out / "notes.txt").write_text("keep", encoding="utf-8")
    mine = {p.name: p.read_bytes() for p in out.iterdir()}
    assert main(["solve", str(HANGING_BAR), "--out", str(out)]) == 0
    assert {n: (out / n).read_bytes() for n in mine} == mine
    manifest = read_manifest(out)
    assert (
        "report.html" not in manifest["files"] and "results.json" in manifest["files"]
    )
    # again: the user's files are not tiso's to replace
    assert main(["solve", str(HANGING_BAR), "--out", str(out)]) == 0
    assert {n: (out / n).read_bytes() for n in mine} == mine
    # nor to overwrite with figures: refused before solving, one line
    capsys.readouterr()
    assert main(["solve", str(HANGING_BAR), "--out", str(out), "--plot"]) == 1
    captured = capsys.readouterr()
    assert "'report.html'" in captured.err and "'robot.png'" in captured.err
    assert "did not write" in captured.err and captured.err.count("\n") == 1
    assert "solved" not in captured.out
    assert {n: (out / n).read_bytes() for n in mine} == mine
    assert leftovers(out) == []
    assert main(["plot", str(out)]) == 1  # the same for `tiso plot`
    assert {n: (out / n).read_bytes() for n in mine} == mine


def test_stale_tiso_files_go_and_changed_ones_stay(tmp_path):
    out = tmp_path / "res"
    assert main(["run", "spine2d-single", "--out", str(out), "--plot"]) == 0
    assert (out / "report.html").exists() and (out / "bounds.png").exists()
    (out / "robot.svg").write_text("<svg>edited by hand</svg>", encoding="utf-8")
    assert main(["run", "spine2d-single", "--out", str(out)]) == 0
    # tiso's figures of the old results are stale and go; the edited one is the
    # user's now, stays, and is no longer listed as tiso's
    assert not (out / "report.html").exists() and not (out / "bounds.png").exists()
    assert (out / "robot.svg").read_text(
        encoding="utf-8"
    ) == "<svg>edited by hand</svg>"
    assert "robot.svg" not in read_manifest(out)["files"]
    assert leftovers(out) == []


def test_files_of_a_tiso_before_manifests_are_recognised(tmp_path):
    # a folder of an earlier tiso: no manifest; its results files carry
    # tiso's marks, so a new run replaces them (and no user's file)
    out = tmp_path / "res"
    assert main(["run", "spine2d-hardware", "--out", str(out)]) == 0
    (out / MANIFEST).unlink()
    (out / "mine.csv").write_text("a,b\n1,2\n", encoding="utf-8")
    assert main(["solve", str(HANGING_BAR), "--pose", "4", "--out", str(out)]) == 0
    assert not (out / "retractions.csv").exists()  # the rig's, stale and tiso's
    assert (out / "mine.csv").exists()
    assert set(published(out).values()) == {1}


def test_a_folder_of_a_tiso_before_manifests_is_drawn_again(tmp_path, capsys):
    # figures of an earlier tiso (matplotlib's, beside tiso's results.json)
    # are tiso's; a report.html without tiso's mark is not
    out = tmp_path / "res"
    assert main(["run", "spine2d-single", "--out", str(out), "--plot"]) == 0
    (out / MANIFEST).unlink()
    assert main(["run", "spine2d-single", "--out", str(out), "--plot"]) == 0
    assert {"robot.png", "report.html", "results.json"} <= set(
        read_manifest(out)["files"]
    )
    (out / MANIFEST).unlink()
    (out / "report.html").write_text("<p>mine</p>", encoding="utf-8")
    capsys.readouterr()
    assert main(["run", "spine2d-single", "--out", str(out), "--plot"]) == 1
    assert "'report.html'" in capsys.readouterr().err
    assert (out / "report.html").read_text(encoding="utf-8") == "<p>mine</p>"


# ----------------------------------------------------------------- kills
@pytest.mark.parametrize("k", range(7))  # 6 text files, then the NPZ
def test_killed_while_staging_leaves_the_old_run(old_run, monkeypatch, k):
    # killed before the k-th file of the new run was written
    out, new = old_run
    write_text, calls = Publication.write_text, []

    def write(self, name, text):
        if len(calls) == k:
            raise Killed
        calls.append(name)
        write_text(self, name, text)

    monkeypatch.setattr(Publication, "write_text", write)
    monkeypatch.setattr(Publication, "abort", lambda self: None)  # no clean-up
    monkeypatch.setattr(tiso.io, "_write_npz", _kill_on_npz(k, calls))
    with pytest.raises(Killed):
        main(["solve", str(new), "--out", str(out)])
    monkeypatch.undo()
    assert set(published(out).values()) == {5}  # the whole old run
    ex, traj, _ = read_results(out)
    assert traj.num_poses == 5
    assert main(["solve", str(new), "--out", str(out)]) == 0  # and a new run works
    assert set(published(out).values()) == {12}
    assert leftovers(out) == []


def _kill_on_npz(k, calls):
    write_npz = tiso.io._write_npz

    def write(path, *args):
        if len(calls) >= k:
            raise Killed
        return write_npz(path, *args)

    return write


@pytest.mark.parametrize("k", range(7))  # 7 renames
def test_killed_while_publishing_leaves_the_new_run(old_run, monkeypatch, k):
    # killed after the manifest published the new run, before the k-th rename
    out, new = old_run
    rename, calls = atomic._rename, []

    def killing_rename(src, dst):
        if len(calls) == k:
            raise Killed
        calls.append(dst)
        rename(src, dst)

    monkeypatch.setattr(atomic, "_rename", killing_rename)
    with pytest.raises(Killed):
        main(["solve", str(new), "--out", str(out)])
    monkeypatch.undo()
    assert set(published(out).values()) == {12}  # the whole new run
    ex, traj, _ = read_results(out)
    assert traj.num_poses == 12
    assert read_manifest(out)["pending"]  # not finished: the next run finishes it
    atomic.recover(out)  # as the next run into the folder does first
    assert read_manifest(out)["pending"] == {}
    assert leftovers(out) == []
    for name in published(out):  # every file in place, all of the new run
        assert (out / name).exists()
    assert set(published(out).values()) == {12}


def test_a_reader_is_told_when_a_file_changed_after_tiso_wrote_it(old_run):
    out, _ = old_run
    data = json.loads((out / "results.json").read_text(encoding="utf-8"))
    data["tensions"][0][0] = 1e9
    (out / "results.json").write_text(json.dumps(data), encoding="utf-8")
    with pytest.raises(tiso.ModelError, match="not the file that tiso wrote"):
        read_results(out)


def test_a_manifest_may_not_reach_outside_its_folder(old_run, tmp_path):
    out, new = old_run
    victim = tmp_path / "victim.txt"
    victim.write_text("keep", encoding="utf-8")
    manifest = read_manifest(out)
    manifest["stale"] = {"../victim.txt": atomic.sha256_of(victim)}
    (out / MANIFEST).write_text(json.dumps(manifest), encoding="utf-8")
    assert main(["solve", str(new), "--out", str(out)]) == 1
    assert victim.read_text(encoding="utf-8") == "keep"


_KILL = """
import os, signal, sys
import tiso._atomic as atomic
from tiso.cli import main
from tiso._atomic import Publication

where, k = sys.argv[1], int(sys.argv[2])
count = [0]
def kill_at_k(real):
    def call(*args):
        if count[0] == k:
            os.kill(os.getpid(), signal.SIGKILL)
        count[0] += 1
        return real(*args)
    return call
if where == "rename":
    atomic._rename = kill_at_k(atomic._rename)
else:
    Publication.write_text = kill_at_k(Publication.write_text)
main(["solve", sys.argv[3], "--out", sys.argv[4]])
"""


@pytest.mark.parametrize(("where", "sees"), [("write", 5), ("rename", 12)])
def test_sigkill(old_run, where, sees):
    # a real kill: the folder is read by a fresh process's tiso afterwards
    out, new = old_run
    src = Path(tiso.__file__).resolve().parents[1]
    run = subprocess.run(
        [sys.executable, "-c", _KILL, where, "3", str(new), str(out)],
        env={"PYTHONPATH": str(src), "PATH": "/usr/bin:/bin", "MPLBACKEND": "Agg"},
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert run.returncode == -9, run.stderr
    assert set(published(out).values()) == {sees}
    assert read_results(out)[1].num_poses == sees
    assert main(["solve", str(new), "--out", str(out)]) == 0
    assert set(published(out).values()) == {12}
    assert leftovers(out) == []
    assert not list(out.glob(f"{STAGE_PREFIX}*"))
