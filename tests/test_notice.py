"""Work that takes more than a second says so on stderr, once (tiso._notice)."""

from __future__ import annotations

import contextlib
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import tiso
from tiso._notice import said_if_slow
from tiso.robots.chain import chain_example
from tiso.solvers import sparse


def test_a_block_that_ends_in_time_says_nothing(
    capsys: pytest.CaptureFixture[str],
) -> None:
    with said_if_slow("working", "done", after=3600.0) as note:
        pass
    assert not note.said
    assert capsys.readouterr().err == ""


def test_a_slow_block_says_what_it_does_then_that_it_is_done(
    capsys: pytest.CaptureFixture[str],
) -> None:
    with said_if_slow("working", "done", after=0.0) as note:
        deadline = time.monotonic() + 60.0  # (a hang guard, not a speed check)
        while not note.said and time.monotonic() < deadline:
            time.sleep(0.01)
    assert note.said
    lines = capsys.readouterr().err.splitlines()
    assert lines[0] == "tiso: working..."
    assert lines[1].startswith("tiso: done (") and lines[1].endswith(" s)")
    assert len(lines) == 2


def test_a_block_that_raises_says_no_more(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(ValueError), said_if_slow("working", "done", after=0.0) as note:
        deadline = time.monotonic() + 60.0
        while not note.said and time.monotonic() < deadline:
            time.sleep(0.01)
        raise ValueError("stop")
    assert capsys.readouterr().err.splitlines() == ["tiso: working..."]


def notes_of(module: Any, monkeypatch: pytest.MonkeyPatch) -> list[str]:
    """What `module` puts under a note, recorded (nothing is printed)."""
    seen: list[str] = []

    @contextlib.contextmanager
    def recorded(doing: str, done: str, after: float = 1.0) -> Iterator[None]:
        seen.append(doing)
        yield None

    monkeypatch.setattr(module, "said_if_slow", recorded)
    return seen


def test_the_sparse_rows_are_ordered_under_a_note_once_per_plan(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """The ordering of a large robot's rows (over a second at 10,000
    bodies) runs under the note at its first solve, not at the next."""
    seen = notes_of(sparse, monkeypatch)
    ex = chain_example(60, dimension=3, num_poses=1)
    pose = np.asarray(ex.poses)[0]
    options = dict(ex.options, min_force_density=3.25)  # (a plan of its own)
    for _ in range(2):
        tiso.solve_inverse_statics(ex.robot, pose, sparse=True, **options)
    assert len(seen) == 1 and "ordering" in seen[0]


def test_reading_pints_units_is_under_a_note_once(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Importing pint and reading its definitions (about 1 s) runs under
    the note the first time a unit string is read in a process."""
    from tiso import units

    seen = notes_of(units, monkeypatch)
    units._registry.cache_clear()
    assert units.to_si("10 cm", "length", "x") == pytest.approx(0.1, rel=1e-15)
    assert units.to_si("2 in", "length", "x") == pytest.approx(0.0508, rel=1e-15)
    assert len(seen) == 1 and "pint" in seen[0]


def test_the_slow_commands_work_under_a_note(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str], tmp_path: Any
) -> None:
    """choose-actuated's trials, audit and (off a terminal, where no bar
    shows) verify's checks and Monte Carlo each run under a note."""
    from tiso import cli

    seen = notes_of(cli, monkeypatch)
    assert cli.main(["choose-actuated", "spine2d-hardware"]) == 0
    assert cli.main(
        ["verify", "spine2d-hardware", "--pose", "0", "--noise", "offset=1mm",
         "--samples", "2"]
    ) == 0  # fmt: skip
    mjcf = Path(__file__).parent / "data" / "mjcf" / "prism.xml"
    pytest.importorskip("mujoco")
    assert cli.main(["audit", str(mjcf), "--no-settle"]) == 0
    capsys.readouterr()
    expected = [
        "making each candidate cable passive in turn",
        "checking 1 pose(s) (statics)",
        "running the Monte Carlo (2 runs of 1 pose(s))",
        "auditing the model",
    ]
    assert len(seen) == len(expected)
    assert all(s.startswith(e) for s, e in zip(seen, expected, strict=True)), seen
