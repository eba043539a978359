"""Motors: actuators and timing in robot files, motor commands, motors.csv.

The hardware rig (``spine2d-hardware``) has a motor on every cable and an
80 s motion; the numbers are checked against hand computations
(theta = retraction g / r, tau = F r / g, counts rounded to the nearest).
"""

from __future__ import annotations

import copy
import csv
import dataclasses
import json
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

import tiso
from tiso.cli import main
from tiso.files import example_from_dict, robot_to_dict
from tiso.io import result_file_names, write_results

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
HARDWARE_TOML = EXAMPLES / "spine2d-hardware.toml"


@pytest.fixture(scope="module")
def hardware():
    ex = tiso.load_example("spine2d-hardware")
    return ex, ex.solve()


@pytest.fixture
def doc():
    """The hardware rig's file as parsed, without its actuators."""
    d = tomllib.loads(HARDWARE_TOML.read_text())
    for c in d["cables"]:
        c.pop("actuator")
    return d


def load_doc(d):
    return example_from_dict(copy.deepcopy(d), path="rig.toml")


def with_actuators(robot, **fields):
    """`robot` with every cable's actuator replaced by Actuator(**fields)."""
    act = tiso.Actuator(**fields)
    cables = [dataclasses.replace(c, actuator=act) for c in robot.cables]
    return dataclasses.replace(robot, cables=cables)


# ------------------------------------------------------------------ robot files
def test_actuator_fields_with_units(doc):
    doc["cables"][0]["actuator"] = {
        "spool_radius": "12 mm",
        "gear_ratio": 35,
        "counts_per_turn": 2048,
        "max_torque": "0.05 N*m",
        "max_speed": "8000 rpm",
    }
    doc["cables"][1]["actuator"] = {"spool_radius": 0.01, "max_torque": "50 mN m"}
    doc["cables"][2]["passive"] = True
    ex = load_doc(doc)
    a = ex.robot.cables[0].actuator
    assert a.spool_radius == 0.012 and a.gear_ratio == 35.0
    assert a.counts_per_turn == 2048 and type(a.counts_per_turn) is int
    assert a.max_torque == 0.05
    assert a.max_speed == pytest.approx(8000 * 2 * math.pi / 60, rel=1e-15)
    b = ex.robot.cables[1].actuator
    assert b.gear_ratio == 1.0 and b.counts_per_turn is None and b.max_speed is None
    assert b.max_torque == pytest.approx(0.05, rel=1e-15)
    assert ex.robot.passive.tolist() == [False, False, True, False]
    assert ex.robot.cables[2].actuator is None and ex.robot.cables[3].actuator is None


def test_hardware_file_matches_builder():
    got, want = tiso.load(HARDWARE_TOML), tiso.load_example("spine2d-hardware")
    assert robot_to_dict(got.robot) == robot_to_dict(want.robot)
    np.testing.assert_array_equal(got.times, want.times)
    np.testing.assert_array_equal(got.times, np.linspace(0, 80, 50))
    a = want.robot.cables[0].actuator
    assert (a.spool_radius, a.gear_ratio, a.counts_per_turn) == (0.01, 33.0, 2048)
    # the torque limit does not bind anywhere on the rig
    assert a.tension_limit == pytest.approx(183.81)


SET_DOC = {
    "tiso": 1,
    "name": "chain",
    "bodies": [
        {"name": "a", "anchored": True, "nodes": {"p": [0, 1], "q": [1, 1]}},
        {"name": "b", "mass": 1, "nodes": {"p": [0, 0], "q": [1, 0]}},
        {"name": "c", "mass": 1, "nodes": {"p": [0, -1], "q": [1, -1]}},
    ],
    "cable_sets": [
        {
            "bodies": ["a", "b", "c"],
            "stiffness": 1000,
            "actuator": {"spool_radius": "10 mm", "gear_ratio": 10, "max_speed": 100},
            "cables": [
                {"name": "L", "from": "p", "to": "p"},
                {
                    "name": "R",
                    "from": "q",
                    "to": "q",
                    "actuator": {"gear_ratio": 20, "counts_per_turn": 512},
                },
                {"name": "X", "from": "p", "to": "q", "passive": True},
            ],
        }
    ],
}


def test_cable_set_actuator_defaults_and_overrides():
    ex = example_from_dict(copy.deepcopy(SET_DOC))
    by = {c.name: c for c in ex.robot.cables}
    assert by["L1"].actuator.gear_ratio == 10 and by["L2"].actuator.max_speed == 100
    r = by["R1"].actuator  # its own fields override the set's, one by one
    assert (r.spool_radius, r.gear_ratio, r.counts_per_turn, r.max_speed) == (
        0.01,
        20.0,
        512,
        100.0,
    )
    # a passive cable of a motorised set has no motor
    assert by["X1"].passive and by["X1"].actuator is None


def _set(path, value):
    def change(d):
        obj = d
        for key in path[:-1]:
            obj = obj[key]
        obj[path[-1]] = value

    return change


def _drop_stiffness_and(change):
    def both(d):
        d["cables"][1].pop("stiffness")
        change(d)

    return both


ACT = ["cables", 0, "actuator"]
BAD_FILES = [
    (
        _set(ACT, {"spool_radius": 0.01, "counts_per_turn": 2048.5}),
        "cables[0].actuator.counts_per_turn",
        "whole number",
    ),
    (
        _set(ACT, {"spool_radius": 0.01, "counts_per_turn": "2048"}),
        "cables[0].actuator.counts_per_turn",
        "whole number",
    ),
    (
        _set(ACT, {"spool_radius": 0.01, "counts_per_turn": True}),
        "cables[0].actuator.counts_per_turn",
        "whole number",
    ),
    (
        _set(ACT, {"spool_radius": 0.01, "counts_per_turn": 0}),
        "cables[0].actuator.counts_per_turn",
        "at least 1",
    ),
    (
        _set(ACT, {"spool_radius": 0.01, "max_speed": 0}),
        "cables[0].actuator.max_speed",
        "> 0",
    ),
    (
        _set(ACT, {"spool_radius": 0.01, "max_speed": "10 Hz"}),
        "cables[0].actuator.max_speed",
        "rpm",
    ),
    (
        _set(ACT, {"spool_radius": 0.01, "max_torque": "1 kg"}),
        "cables[0].actuator.max_torque",
        "torque",
    ),
    (_set(ACT, {"spool_radius": "-1 mm"}), "cables[0].actuator.spool_radius", "> 0"),
    (
        _set(ACT, {"spool_radius": 0.01, "gear_ration": 3}),
        "cables[0].actuator.gear_ration",
        "did you mean 'gear_ratio'",
    ),
    (_set(ACT, {"gear_ratio": 3}), "cables[0].actuator", "spool_radius"),
    (_set(ACT, 3), "cables[0].actuator", "table"),
    (_set(["cables", 0, "passive"], "yes"), "cables[0].passive", "true or false"),
    (
        _drop_stiffness_and(_set(["cables", 1, "passive"], True)),
        "cables[1].passive",
        "stiffness",
    ),
    (
        lambda d: (
            _set(["cables", 0, "passive"], True)(d),
            _set(ACT, {"spool_radius": 0.01})(d),
        ),
        "cables[0].actuator",
        "passive",
    ),
    (_set(["motion", "times"], [0, 1, 2]), "motion.times", "50 poses"),
    (
        _set(["motion", "times"], [*range(25), 24, *range(26, 50)]),
        "motion.times[25]",
        "times[25] = 24 s after times[24] = 24 s",
    ),
    (
        _set(["motion", "times"], [*range(49), float("nan")]),
        "motion.times[49]",
        "finite",
    ),
    (_set(["motion", "times"], [*range(49), "49 kg"]), "motion.times[49]", "time"),
    (_set(["motion", "duration"], "0 s"), "motion.duration", "> 0"),
    (_set(["motion", "duration"], -80), "motion.duration", "> 0"),
    (_set(["motion", "rate"], 0), "motion.rate", "> 0"),
    (_set(["motion", "rate"], "-2 Hz"), "motion.rate", "> 0"),
    (
        lambda d: d["motion"].update(rate=2, duration=80),
        "motion.rate",
        "not duration and rate",
    ),
]


@pytest.mark.parametrize(("change", "field", "words"), BAD_FILES)
def test_bad_motor_fields(doc, change, field, words):
    doc["motion"].pop("duration", None)
    change(doc)
    with pytest.raises(tiso.FileError) as err:
        load_doc(doc)
    assert err.value.field == field, str(err.value)
    assert words in str(err.value)


def test_errors_have_lines(tmp_path):
    text = HARDWARE_TOML.read_text().replace(
        "counts_per_turn = 2048", "counts_per_turn = 2048.5", 1
    )
    path = tmp_path / "rig.toml"
    path.write_text(text)
    with pytest.raises(tiso.FileError) as err:
        tiso.load(path)
    line = text.splitlines()[err.value.line - 1]
    assert "2048.5" in line and "cables[0].actuator.counts_per_turn" in str(err.value)


def test_timing_fields(doc):
    doc["motion"].pop("duration", None)
    assert load_doc(doc).times is None
    doc["motion"]["rate"] = "10 Hz"
    np.testing.assert_array_equal(load_doc(doc).times, np.arange(50) / 10)
    doc["motion"]["rate"] = 4
    np.testing.assert_array_equal(load_doc(doc).times, np.arange(50) / 4)
    doc["motion"].pop("rate")
    doc["motion"]["duration"] = "1.5 min"
    np.testing.assert_array_equal(load_doc(doc).times, np.linspace(0, 90, 50))
    doc["motion"].pop("duration")
    doc["motion"]["times"] = [*(0.5 * t for t in range(49)), "25 s"]
    np.testing.assert_array_equal(
        load_doc(doc).times, [*(0.5 * t for t in range(49)), 25.0]
    )


@pytest.mark.parametrize("suffix", [".toml", ".json"])
def test_save_load_round_trip(tmp_path, suffix):
    ex = example_from_dict(copy.deepcopy(SET_DOC))
    ex = dataclasses.replace(ex, times=np.array([0.25]))
    path = tiso.save(ex, tmp_path / f"robot{suffix}")
    again = tiso.load(path)
    assert robot_to_dict(again.robot) == robot_to_dict(ex.robot)
    for a, b in zip(again.robot.cables, ex.robot.cables, strict=True):
        assert a.passive == b.passive
        if b.actuator is None:
            assert a.actuator is None
        else:
            assert dataclasses.asdict(a.actuator) == dataclasses.asdict(b.actuator)
    np.testing.assert_array_equal(again.times, [0.25])
    hw = tiso.load_example("spine2d-hardware")
    again = tiso.load(tiso.save(hw, tmp_path / f"hw{suffix}"))
    assert robot_to_dict(again.robot) == robot_to_dict(hw.robot)
    np.testing.assert_array_equal(again.times, hw.times)


# ------------------------------------------------------------------ motor commands
def test_motor_commands_by_hand(hardware):
    ex, traj = hardware
    cmd = tiso.motor_commands(ex.robot, traj, ex.calibration_lengths)
    assert cmd.cable_names == ex.robot.cable_names
    np.testing.assert_array_equal(cmd.times, ex.times)  # (ex.solve() is timed)
    r, g, N = 0.01, 33.0, 2048
    retraction = traj.retractions(ex.calibration_lengths)
    np.testing.assert_allclose(cmd.angle, retraction * g / r, rtol=1e-14)
    want = np.rint(retraction * g / r / (2 * np.pi) * N).astype(np.int64)
    np.testing.assert_array_equal(cmd.counts, want)
    assert cmd.counts.dtype == np.int64 and cmd.valid.all()
    # the rounding's rest-length error: commanded minus wanted, under half a count
    commanded_u = ex.calibration_lengths - cmd.counts * 2 * np.pi / N * r / g
    np.testing.assert_allclose(
        cmd.count_error, commanded_u - traj.rest_lengths, rtol=0, atol=1e-15
    )
    assert np.abs(cmd.count_error).max() <= np.pi * r / (g * N) * (1 + 1e-9)
    np.testing.assert_allclose(cmd.torque, traj.tensions * r / g, rtol=1e-14)
    np.testing.assert_allclose(cmd.torque_margin, 0.0557 - cmd.torque, rtol=1e-14)
    assert (cmd.torque_margin > 0).all()  # the limit binds nowhere
    untimed = tiso.motor_commands(
        ex.robot, tiso.solve_trajectory(ex.robot, ex.poses, **ex.options),
        ex.calibration_lengths,
    )  # fmt: skip
    assert untimed.times is None
    with pytest.raises(tiso.ModelError, match="`times`"):
        _ = untimed.speed
    with pytest.raises(tiso.ModelError, match="`times`"):
        _ = untimed.min_duration
    assert "4 motors" in repr(cmd)


def test_hardware_keeps_up_in_80_s(hardware):
    ex, traj = hardware
    cmd = tiso.motor_commands(ex.robot, traj, ex.calibration_lengths, times=ex.times)
    assert cmd.speed.shape == (49, 4) and cmd.keeps_up and cmd.too_fast == {}
    np.testing.assert_array_equal(cmd.feasible_times, ex.times)
    speed = np.abs(np.diff(cmd.angle, axis=0)) / np.diff(ex.times)[:, None]
    np.testing.assert_allclose(cmd.speed, speed, rtol=1e-14)
    assert 0 < cmd.min_duration < 80
    assert cmd.timing_line().startswith("every motor keeps up (fastest ")


def test_no_encoder_and_no_torque_limit(hardware):
    ex, traj = hardware
    robot = with_actuators(ex.robot, spool_radius=0.02, gear_ratio=5)
    cmd = tiso.motor_commands(robot, traj, ex.calibration_lengths)
    assert not cmd.valid.any() and (cmd.counts == 0).all()
    assert np.isnan(cmd.count_error).all()
    assert np.isposinf(cmd.torque_margin).all()
    np.testing.assert_allclose(
        cmd.angle, traj.retractions(ex.calibration_lengths) * 5 / 0.02, rtol=1e-14
    )


def test_failed_poses_have_no_commands():
    ex = tiso.load_example("spine2d-hardware")
    traj = ex.solve(max_tension=11.0)
    assert traj.failed == [48, 49]
    cmd = tiso.motor_commands(ex.robot, traj, ex.calibration_lengths, times=ex.times)
    assert not cmd.valid[48:].any() and cmd.valid[:48].all()
    assert (cmd.counts[48:] == 0).all()
    for name in ("angle", "count_error", "torque", "torque_margin"):
        assert np.isnan(getattr(cmd, name)[48:]).all(), name
    assert np.isnan(cmd.speed[47:]).all() and np.isfinite(cmd.speed[:47]).all()
    assert cmd.keeps_up


def test_too_fast_min_duration_and_feasible_times(hardware):
    ex, traj = hardware
    robot = with_actuators(
        ex.robot, spool_radius=0.01, gear_ratio=33, counts_per_turn=2048, max_speed=5.0
    )
    cmd = tiso.motor_commands(robot, traj, ex.calibration_lengths, times=ex.times)
    fast = cmd.too_fast
    assert fast and not cmd.keeps_up
    frac = cmd.speed / 5.0
    assert list(fast) == [int(t) for t in np.flatnonzero((frac > 1).any(axis=1))]
    for t, cables in fast.items():
        assert cables == tuple(
            n for n, f in zip(robot.cable_names, frac[t], strict=True) if f > 1
        )
    assert cmd.min_duration > 80
    line = cmd.timing_line()
    assert "too fast for" in line and f"{cmd.min_duration:.4g} s (asked 80 s)" in line

    # stretched uniformly to min_duration, every motor keeps up, the worst at its limit
    stretched = ex.times * cmd.min_duration / 80
    again = tiso.motor_commands(robot, traj, ex.calibration_lengths, times=stretched)
    assert again.speed_fraction.max() == pytest.approx(1.0, abs=1e-9)
    assert (again.speed_fraction <= 1 + 1e-9).all()
    assert again.min_duration == pytest.approx(cmd.min_duration, rel=1e-12)

    # the slowest-needed timing: only the too-fast segments are stretched, to the limit
    feasible = cmd.feasible_times
    assert feasible[0] == ex.times[0] and (np.diff(feasible) > 0).all()
    third = tiso.motor_commands(robot, traj, ex.calibration_lengths, times=feasible)
    assert (third.speed_fraction <= 1 + 1e-9).all()
    for t in range(49):
        if t in fast:
            assert third.speed_fraction[t].max() == pytest.approx(1.0, abs=1e-9)
        else:
            assert np.diff(feasible)[t] == pytest.approx(
                np.diff(ex.times)[t], rel=1e-12
            )
    assert feasible[-1] < cmd.min_duration + 1e-9  # never slower than stretching all


def test_bad_arguments(hardware):
    ex, traj = hardware
    l0 = ex.calibration_lengths
    with pytest.raises(tiso.ModelError, match=r"`times`.*shape \(50,\)"):
        tiso.motor_commands(ex.robot, traj, l0, times=np.arange(49.0))
    with pytest.raises(tiso.ModelError, match=r"`times` must increase.*times\[3\]"):
        tiso.motor_commands(ex.robot, traj, l0, times=[0, 1, 2, 2, *range(4, 50)])
    with pytest.raises(tiso.ModelError, match="`times` must be finite"):
        tiso.motor_commands(ex.robot, traj, l0, times=[*range(49), np.inf])
    with pytest.raises(tiso.ModelError, match="`calibration_lengths`"):
        tiso.motor_commands(ex.robot, traj, l0[:3])
    plain = dataclasses.replace(
        ex.robot,
        cables=[dataclasses.replace(c, actuator=None) for c in ex.robot.cables],
    )
    with pytest.raises(tiso.ModelError, match="no cable .* has an actuator"):
        tiso.motor_commands(plain, traj, l0)
    # times default to the solution's own
    timed = dataclasses.replace(traj, times=ex.times)
    assert tiso.motor_commands(ex.robot, timed, l0).times is not None


def test_ranges():
    from tiso.motors import _ranges

    assert _ranges([3, 12, 13, 14, 20]) == "3, 12–14, 20"


# ------------------------------------------------------------------ result files
def test_write_results_motor_files(tmp_path, hardware):
    ex, traj = hardware
    cmd = tiso.motor_commands(ex.robot, traj, ex.calibration_lengths, times=ex.times)
    files = write_results(
        tmp_path,
        ex.robot,
        traj,
        retractions=traj.retractions(ex.calibration_lengths),
        motors=cmd,
    )
    names = [f.name for f in files]
    assert "motors.csv" in names
    assert set(names) == set(result_file_names(ex.robot, retractions=True, motors=True))
    with open(tmp_path / "motors.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 50
    assert list(rows[0])[:3] == ["pose", "status", "time"]
    for n in ex.robot.cable_names:
        for k in (
            "motor_angle",
            "encoder_counts",
            "count_error",
            "motor_torque",
            "torque_margin",
        ):
            assert f"{n}.{k}" in rows[0]
    assert int(rows[7]["SB.encoder_counts"]) == cmd.counts[7, 2]
    assert float(rows[7]["SB.motor_angle"]) == cmd.angle[7, 2]
    assert float(rows[49]["time"]) == 80.0
    data = json.loads((tmp_path / "results.json").read_text())["motors"]
    assert data["units"]["motor_angles"].startswith("rad")
    assert data["timing"]["too_fast"] == [] and data["timing"]["keeps_up"]
    assert data["timing"]["min_duration"] == pytest.approx(cmd.min_duration)
    with np.load(tmp_path / "results.npz") as z:
        np.testing.assert_array_equal(z["encoder_counts"], cmd.counts)
        np.testing.assert_array_equal(z["feasible_times"], cmd.feasible_times)


def test_cli_reports_motors(tmp_path, capsys):
    assert main(["run", "spine2d-hardware", "--out", str(tmp_path / "a")]) == 0
    out = capsys.readouterr().out
    assert "motors: every motor keeps up (fastest" in out
    assert (tmp_path / "a" / "motors.csv").exists()
    # a motion far too fast for its motors
    text = HARDWARE_TOML.read_text().replace('duration = "80 s"', 'duration = "0.1 s"')
    path = tmp_path / "fast.toml"
    path.write_text(text)
    # (written in full; the exit status says that the motors cannot follow)
    assert main(["solve", str(path), "--out", str(tmp_path / "b")]) == 4
    out = capsys.readouterr().out
    assert "motors: " in out and "too fast for" in out and "(asked 0.1 s)" in out
    data = json.loads((tmp_path / "b" / "results.json").read_text())["motors"]
    assert data["timing"]["too_fast"] and data["timing"]["min_duration"] > 0.1
    # one pose: motor commands, no timing line
    assert main(["solve", str(path), "--pose", "3", "--out", str(tmp_path / "c")]) == 0
    assert "motors:" not in capsys.readouterr().out
    with open(tmp_path / "c" / "motors.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["pose"] for r in rows] == ["3"]


def test_no_motor_file_without_actuators(tmp_path):
    assert main(["run", "spine2d-single", "--out", str(tmp_path)]) == 0
    assert not (tmp_path / "motors.csv").exists()


@pytest.mark.parametrize(
    ("kind", "text", "match"),
    [
        ("angular_speed", "8000 1/min", "gives no angle"),
        ("frequency", "10 rpm", "is an angular speed"),
        ("torque", "0.05 Nm", "'Nm' is nanometres: write '0.05 N m'"),
        ("stiffness", "500 Nm", "'Nm' is nanometres: write '500 N/m'"),
        ("force", "2Nm", "write 'N m' \\(a torque\\) or 'N/m' \\(a stiffness\\)"),
        ("angular_speed", "8000 RPM", "did you mean '8000 rpm'"),
    ],
)
def test_unit_traps_are_refused(kind, text, match):
    from tiso.units import to_si

    with pytest.raises(tiso.ModelError, match=match):
        to_si(text, kind, "field")
    assert to_si("8000 rpm", "angular_speed", "f") == pytest.approx(
        8000 * 2 * np.pi / 60
    )


def test_actuators_without_a_calibration_pose_are_noted(tmp_path, capsys):
    import dataclasses

    from tiso.cli import main

    ex = tiso.load_example("spine2d-hardware")
    path = tmp_path / "nocal.toml"
    tiso.save(dataclasses.replace(ex, calibration_pose=None), path)
    assert main(["solve", str(path)]) == 0
    assert "no calibration pose" in capsys.readouterr().out
    # in Python, motor_commands says the same, not a shape ()
    nocal = tiso.load(path)
    assert nocal.calibration_lengths is None
    with pytest.raises(tiso.ModelError, match="this motion has none"):
        tiso.motor_commands(nocal.robot, nocal.solve(), nocal.calibration_lengths)


@pytest.mark.parametrize("compiled", [False, True])
def test_a_torque_limit_that_binds_is_named_in_the_message(compiled):
    ex = tiso.load_example("spine2d-hardware")
    free = tiso.solve_inverse_statics(ex.robot, ex.poses[0], **ex.options)
    top = float(np.max(free.tensions))
    # every motor holds 90 % of the largest tension: that cable cannot be held
    radius, gear = 0.01, 5.0
    torque = 0.9 * top * radius / gear
    robot = with_actuators(
        ex.robot, spool_radius=radius, gear_ratio=gear, max_torque=torque
    )
    with pytest.raises(tiso.InfeasibleError) as err:
        tiso.solve_inverse_statics(robot, ex.poses[0], **ex.options, compiled=compiled)
    text = str(err.value)
    assert "maximum tension cannot be met" in text
    assert "the motor's torque limit for" in text
    assert f"max_torque {torque:.4g} N m" in text and "gear ratio 5" in text
    assert f"= {0.9 * top:.4g} N" in text
    # a tension limit of the cable's own, below its motor's, is not the motor's
    own = tiso.solve_inverse_statics
    with pytest.raises(tiso.InfeasibleError) as err:
        own(robot, ex.poses[0], **{**ex.options, "max_tension": 0.5 * top})
    assert "motor's torque limit" not in str(err.value)
    # and a trajectory's message says it too
    traj = tiso.solve_trajectory(robot, ex.poses[:2], **ex.options, compiled=compiled)
    assert traj.status[0] == "infeasible"
    assert "the motor's torque limit for" in traj.messages[0]
