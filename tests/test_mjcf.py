"""MuJoCo export: the MJCF text (no MuJoCo needed) and simulations that settle.

The simulation tests need the optional extra (``pip install "tiso[mujoco]"``)
and are skipped without it; ``.ci/run`` installs it.
"""

from __future__ import annotations

import dataclasses
import sys
import warnings
import xml.etree.ElementTree as ET

import numpy as np
import pytest

import tiso
from tiso.exceptions import ModelError
from tiso.mjcf import (
    MujocoNotInstalled,
    MujocoResult,
    _remove_spin,
    simulate_mujoco,
    to_mjcf,
    write_mjcf,
)
from tiso.rotations import matrix_from_euler_zyx, transform_from_pose

#: The quadruped's cables have no stiffness in the original; these tests give
#: every cable 1000 N/m (the 3D chain's default) so that it has rest lengths.
QUADRUPED_KAPPA = 1000.0
TOL_M, TOL_RAD = 1e-3, np.deg2rad(0.1)


def with_stiffness(robot: tiso.Robot, kappa: float) -> tiso.Robot:
    cables = [dataclasses.replace(c, stiffness=kappa) for c in robot.cables]
    return dataclasses.replace(robot, cables=cables)


def case(name: str, index: int):
    """(robot, pose, solution) for one pose of a built-in example."""
    ex = tiso.load_example(name)
    robot = ex.robot
    if np.isnan(robot.stiffness).any():
        robot = with_stiffness(robot, QUADRUPED_KAPPA)
    pose = ex.poses[index]
    with warnings.catch_warnings():  # spine2d-single's two pins share one x
        warnings.simplefilter("ignore", tiso.ReactionsNotUniqueWarning)
        return robot, pose, tiso.solve_inverse_statics(robot, pose, **ex.options)


def perturbed(robot: tiso.Robot, pose: np.ndarray, seed: int) -> np.ndarray:
    """`pose` with every free, unpinned body moved ~2 mm and turned ~0.6 deg."""
    rng = np.random.default_rng(seed)
    pinned = {int(robot.body_of_node[p]) for p in robot.pinned_nodes}
    start = np.array(pose, dtype=float)
    half = robot.pose_size // 2 if robot.dimension == 3 else 2
    for k, body in enumerate(robot.bodies):
        if not body.anchored and k not in pinned:
            start[k, :half] += rng.normal(0.0, 2e-3, half)
            start[k, half:] += rng.normal(0.0, 1e-2, robot.pose_size - half)
    return start


def parse(xml: str) -> ET.Element:
    return ET.fromstring(xml)


# ------------------------------------------------------------ export (no MuJoCo)
@pytest.mark.parametrize("name", ["spine2d-bending", "quadruped-bending"])
def test_export_has_every_body_tendon_mass_and_rest_length(name):
    robot, pose, sol = case(name, 0)
    root = parse(to_mjcf(robot, pose, sol.rest_lengths))
    bodies = {b.get("name"): b for b in root.iter("body")}
    assert list(bodies) == [b.name for b in robot.bodies]
    for body in robot.bodies:
        el = bodies[body.name]
        joints = el.findall("joint")
        if body.anchored:
            assert joints == [] and el.find("inertial") is None
            continue
        types = [j.get("type") for j in joints]
        assert types == (
            ["slide"] * 3 + ["ball"]
            if robot.dimension == 3
            else ["slide"] * 2 + ["hinge"]
        )
        inertial = el.find("inertial")
        assert inertial is not None
        assert float(inertial.get("mass")) == pytest.approx(body.node_masses.sum())
        a = body.local_coordinates
        com = (body.node_masses[:, None] * a).sum(axis=0) / body.node_masses.sum()
        got = np.array(inertial.get("pos").split(), dtype=float)[: robot.dimension]
        np.testing.assert_allclose(got, com, atol=1e-15)
        I6 = np.array(inertial.get("fullinertia").split(), dtype=float)
        I = np.diag(I6[:3])
        I[0, 1] = I[1, 0] = I6[3]
        I[0, 2] = I[2, 0] = I6[4]
        I[1, 2] = I[2, 1] = I6[5]
        assert np.linalg.eigvalsh(I).min() > 0  # regularised where degenerate
        sites = {s.get("name") for s in el.findall("site")}
        assert sites == {f"{body.name}.{n}" for n in body.node_names}
    tendons = root.find("tendon").findall("spatial")
    assert [t.get("name") for t in tendons] == list(robot.cable_names)
    for i, t in enumerate(tendons):
        lo, hi = (float(v) for v in t.get("springlength").split())
        assert lo == 0.0 and hi == sol.rest_lengths[i]  # exact round trip
        assert float(t.get("stiffness")) == robot.stiffness[i]
        ends = [s.get("site") for s in t.findall("site")]
        j, k = robot.cable_nodes[i]
        assert ends == [robot.node_names[j], robot.node_names[k]]
    g = np.array(root.find("option").get("gravity").split(), dtype=float)
    np.testing.assert_allclose(g[: robot.dimension], robot.gravity_vector)


def test_point_mass_body_gets_a_regularising_inertia():
    robot, pose, sol = case("quadruped-bending", 0)
    root = parse(to_mjcf(robot, pose, sol.rest_lengths))
    spine = next(b for b in root.iter("body") if b.get("name") == "spine1")
    I6 = np.array(spine.find("inertial").get("fullinertia").split(), dtype=float)
    # all of its 0.1 kg sits at its centre: the point masses alone give zero
    L = np.linalg.norm(robot.bodies[1].local_coordinates, axis=1).max()
    np.testing.assert_allclose(I6[:3], 1e-2 * 0.1 * L**2)


def test_pins_become_supports_or_ball_joints():
    robot, pose, sol = case("quadruped-bending", 0)
    root = parse(to_mjcf(robot, pose, sol.rest_lengths))
    pairs = root.find("contact").findall("pair")
    assert len(pairs) == 4 and {p.get("condim") for p in pairs} == {"1"}
    assert root.find("equality") is None
    robot, pose, sol = case("spine2d-single", 0)
    root = parse(to_mjcf(robot, pose, sol.rest_lengths))
    connects = root.find("equality").findall("connect")
    assert [c.get("name") for c in connects] == ["v1.bottom.pin", "v1.top.pin"]
    assert root.find("contact") is None


def test_stiffness_override_and_missing_stiffness():
    ex = tiso.load_example("quadruped-bending")
    pose = ex.poses[0]
    ell = ex.robot.cable_lengths(pose)
    with pytest.raises(
        ModelError,
        match="the MuJoCo model needs a stiffness, and no cable has one.*stiffness=",
    ):
        to_mjcf(ex.robot, pose, 0.9 * ell)
    root = parse(to_mjcf(ex.robot, pose, 0.9 * ell, stiffness=500.0))
    assert {t.get("stiffness") for t in root.iter("spatial")} == {"500.0"}
    with pytest.raises(ModelError, match=r"`stiffness` must be a number or have"):
        to_mjcf(ex.robot, pose, 0.9 * ell, stiffness=[1.0, 2.0])
    with pytest.raises(ModelError, match=r"`stiffness` must be finite and > 0"):
        to_mjcf(ex.robot, pose, 0.9 * ell, stiffness=-1.0)


@pytest.mark.parametrize(
    ("change", "match"),
    [
        (lambda u: u[:-1], r"`rest_lengths` must have shape \(16,\)"),
        (lambda u: np.where(np.arange(u.size) == 2, np.nan, u), "'SB1'.*no stiffness"),
        (lambda u: -u, r"`rest_lengths` must be finite and > 0, got 'HB1'"),
        (lambda u: [str(v) + "m" for v in u], "`rest_lengths` must be numbers"),
    ],
)
def test_bad_rest_lengths_are_named(change, match):
    robot, pose, sol = case("spine2d-bending", 0)
    with pytest.raises(ModelError, match=match):
        to_mjcf(robot, pose, change(sol.rest_lengths))


def test_bad_options_are_named():
    robot, pose, sol = case("spine2d-bending", 0)
    with pytest.raises(ModelError, match="`damping` must be finite and > 0"):
        to_mjcf(robot, pose, sol.rest_lengths, damping=0.0)
    with pytest.raises(ModelError, match="`timestep` must be a number"):
        to_mjcf(robot, pose, sol.rest_lengths, timestep="fast")
    with pytest.raises(ModelError, match="`pose` must have shape"):
        to_mjcf(robot, pose[:2], sol.rest_lengths)
    with pytest.raises(ModelError, match="`robot` must be a tiso.Robot"):
        to_mjcf("spine2d-bending", pose, sol.rest_lengths)


def test_write_mjcf(tmp_path):
    robot, pose, sol = case("spine2d-bending", 3)
    path = write_mjcf(robot, pose, sol.rest_lengths, tmp_path / "spine.xml")
    assert path == tmp_path / "spine.xml"
    assert path.read_text() == to_mjcf(robot, pose, sol.rest_lengths)
    assert [p.name for p in tmp_path.iterdir()] == ["spine.xml"]  # no temporary left
    with pytest.raises(ModelError, match=r"must end in \.xml or \.mjcf, got '\.txt'"):
        write_mjcf(robot, pose, sol.rest_lengths, tmp_path / "spine.txt")
    with pytest.raises(ModelError, match="does not exist"):
        write_mjcf(robot, pose, sol.rest_lengths, tmp_path / "nope" / "spine.xml")
    (tmp_path / "dir.xml").mkdir()
    with pytest.raises(ModelError, match="is a folder"):
        write_mjcf(robot, pose, sol.rest_lengths, tmp_path / "dir.xml")
    with pytest.raises(ModelError, match="`rest_lengths`"):
        write_mjcf(robot, pose, sol.rest_lengths[:3], tmp_path / "bad.xml")
    assert not (tmp_path / "bad.xml").exists()


def test_missing_mujoco_names_the_extra(monkeypatch):
    robot, pose, sol = case("spine2d-bending", 0)
    monkeypatch.setitem(sys.modules, "mujoco", None)  # import fails
    with pytest.raises(
        MujocoNotInstalled, match=r'pip install "tiso\[mujoco\]"'
    ) as info:
        simulate_mujoco(robot, pose, sol.rest_lengths)
    assert isinstance(info.value, ImportError) and isinstance(info.value, ModelError)


def test_spin_of_a_bar_about_its_line_is_not_counted():
    bar = tiso.Body("bar", {"a": (-1.0, 0.0, 0.0), "b": (1.0, 0.0, 0.0)}, mass=1.0)
    frame = tiso.Body("frame", {"p": (0.0, 0.0, 1.0)}, anchored=True)
    robot = tiso.Robot([frame, bar], [tiso.Cable("c", "frame.p", "bar.a")])
    target = np.array([transform_from_pose(np.zeros(6))] * 2)
    final = target.copy()
    final[1, :3, :3] = matrix_from_euler_zyx([0.3, 0.0, 0.0])  # about the bar
    out = _remove_spin(robot, final, target)
    np.testing.assert_allclose(out[1], target[1], atol=1e-12)
    final[1, :3, :3] = matrix_from_euler_zyx([0.3, 0.0, 0.02])  # plus a real turn
    out = _remove_spin(robot, final, target)
    np.testing.assert_allclose(
        out[1, :3, :3], matrix_from_euler_zyx([0, 0, 0.02]), atol=1e-9
    )


# ------------------------------------------------------------- simulation
@pytest.fixture(scope="module")
def mujoco():
    return pytest.importorskip("mujoco")


def test_springlength_dead_band_pulls_only_when_stretched(mujoco):
    """What the MJCF reference says of a two-value springlength, checked."""
    frame = tiso.Body("frame", {"p": (0.0, 0.0, 1.0)}, anchored=True)
    ball = tiso.Body("ball", {"p": (0.0, 0.0, 0.0)}, mass=2.0)
    robot = tiso.Robot([frame, ball], [tiso.Cable("c", "frame.p", "ball.p")])
    kappa, u = 100.0, 0.5
    for z, tension in ((0.0, kappa * (1.0 - u)), (0.6, 0.0)):  # lengths 1.0, 0.4
        pose = [np.zeros(6), [0.0, 0.0, z, 0.0, 0.0, 0.0]]
        model = mujoco.MjModel.from_xml_string(
            to_mjcf(robot, pose, [u], stiffness=kappa)
        )
        data = mujoco.MjData(model)
        mujoco.mj_forward(model, data)
        # vertical acceleration of the ball: -g plus the cable's pull over m
        assert data.qacc[2] == pytest.approx(-9.81 + tension / 2.0, rel=1e-9)


@pytest.mark.parametrize("name", ["spine2d-bending", "quadruped-bending"])
@pytest.mark.parametrize("index", [0, 19])
def test_exported_pose_is_held(mujoco, name, index):
    robot, pose, sol = case(name, index)
    res = simulate_mujoco(robot, pose, sol.rest_lengths)
    assert isinstance(res, MujocoResult)
    assert res.held(TOL_M, TOL_RAD), res.message
    assert res.settled and res.slack_cables == ()
    assert res.pose.shape == (robot.num_bodies, robot.pose_size)
    assert (
        res.translation_error.shape == res.rotation_error.shape == (robot.num_bodies,)
    )
    # and from a start a few mm and tenths of a degree away, it comes back
    start = perturbed(robot, pose, seed=index)
    moved = np.linalg.norm(start[:, :3] - pose[:, :3], axis=1).max()
    assert moved > 2 * TOL_M
    res = simulate_mujoco(robot, pose, sol.rest_lengths, start_pose=start)
    assert res.held(TOL_M, TOL_RAD), res.message


@pytest.mark.parametrize("name", ["spine2d-bending", "quadruped-bending"])
def test_longer_rest_lengths_move_the_pose(mujoco, name):
    robot, pose, sol = case(name, 0)
    # every cable 5 % longer
    res = simulate_mujoco(robot, pose, 1.05 * sol.rest_lengths, duration=5.0)
    assert not res.held(TOL_M, TOL_RAD)
    assert res.translation_error.max() > 20e-3, res.message
    # only the most tensioned cable 5 % longer
    u = sol.rest_lengths.copy()
    j = int(np.argmax(sol.tensions))
    u[j] *= 1.05
    res = simulate_mujoco(robot, pose, u, duration=5.0)
    assert not res.held(TOL_M, TOL_RAD)
    assert res.translation_error.max() > 2e-3, (robot.cable_names[j], res.message)


def test_far_too_long_rest_lengths_leave_cables_slack(mujoco):
    robot, pose, sol = case("spine2d-bending", 0)
    res = simulate_mujoco(robot, pose, 1.5 * sol.rest_lengths, duration=1.0)
    assert not res.held()
    assert len(res.slack_cables) >= 4 and set(res.slack_cables) <= set(
        robot.cable_names
    )
    assert "slack cables: HB1" in res.message
    assert res.simulated_time == pytest.approx(1.0, abs=0.02)


def test_target_pose_and_time_limit(mujoco):
    robot, pose, sol = case("spine2d-bending", 0)
    target = tiso.load_example("spine2d-bending").poses[19]
    res = simulate_mujoco(robot, pose, sol.rest_lengths, target_pose=target)
    np.testing.assert_allclose(
        res.translation_error,
        np.linalg.norm(target[:, :2] - pose[:, :2], axis=1),
        atol=1e-6,
    )
    res = simulate_mujoco(
        robot,
        pose,
        sol.rest_lengths,
        start_pose=perturbed(robot, pose, 5),
        duration=0.05,
    )
    assert not res.settled and "not settled within 0.05 s" in res.message
    # too short to tell whether it still moves: not at rest, not held
    assert np.isnan(res.motion) and not res.at_rest() and not res.held()
    with pytest.raises(ModelError, match="`duration` must be finite and > 0"):
        simulate_mujoco(robot, pose, sol.rest_lengths, duration=-1)
    with pytest.raises(ModelError, match="start_pose.*moves anchored body 'v1'"):
        simulate_mujoco(robot, pose, sol.rest_lengths, start_pose=pose + 0.01)


def test_ball_joint_pins_hold_the_single_spine(mujoco):
    robot, pose, sol = case("spine2d-single", 0)
    start = perturbed(robot, pose, 1)
    res = simulate_mujoco(robot, pose, sol.rest_lengths, start_pose=start)
    assert res.held(TOL_M, TOL_RAD), res.message


def test_a_robot_still_moving_within_the_tolerance_is_at_rest():
    """held() is at rest and within the tolerances; at rest is settled, or
    nodes that moved by at most a tenth of the translation tolerance over
    the last second, and not more than 1.1 times as far as over the second
    before (a slow mode, which used to read "DO NOT hold" with its bodies
    0.0013 mm from the pose)."""
    one = np.zeros(1)

    def result(
        settled: bool, motion: float, error: float, before: float = 0.024e-3
    ) -> MujocoResult:
        return MujocoResult(
            pose=np.zeros((1, 3)), translation_error=one + error,
            rotation_error=one, slack_cables=(), settled=settled,
            simulated_time=30.0, message="", motion=motion, motion_before=before,
        )  # fmt: skip

    nan = float("nan")
    assert result(True, nan, 0.0, nan).held()
    assert result(False, 0.034e-3, 1.3e-6, 0.039e-3).held()  # (the trial's plate)
    assert not result(False, 0.11e-3, 1.3e-6, 0.2e-3).held()  # (moving too much)
    assert not result(False, 0.03e-3, 1.3e-6, 0.02e-3).held()  # (growing)
    assert not result(False, nan, 0.0, nan).held()  # (not measured)
    assert not result(False, 0.025e-3, 1.1e-3).held()  # (too far off)
    assert result(False, 0.025e-3, 1.1e-3).held(translation_tol=2e-3)
    assert not result(False, 0.025e-3, 1.3e-6).held(translation_tol=0.2e-3)


def test_a_windows_motion_does_not_depend_on_the_phase_it_ends_at():
    """A steady oscillation moves as far in every window (it is not dying
    out, nor growing); measured from a window's last sample it read
    between one and two amplitudes, and seemed to grow 40 % of the time."""
    from tiso.mjcf import _moved

    t = np.arange(0.0, 3.0, 0.01)
    X = np.stack([1e-5 * np.sin(2 * np.pi * t / 0.37), np.zeros_like(t)], -1)
    got = [_moved(X[k : k + 100, None, :]) for k in range(0, 200, 7)]
    np.testing.assert_allclose(got, 2e-5, rtol=1e-3)  # (peak to peak)


def test_a_run_that_does_not_settle_measures_its_last_two_seconds(mujoco):
    """Let go 2 mm off and given no time to settle (a velocity threshold it
    cannot reach), the spine's nodes still move after 2.5 s, less over the
    last second than over the one before; within the tolerance by then, it
    is at rest and held. Half a second is too short to tell."""
    robot, pose, sol = case("spine2d-bending", 0)
    start = perturbed(robot, pose, 5)
    res = simulate_mujoco(
        robot, pose, sol.rest_lengths, start_pose=start, duration=2.5,
        velocity_tol=1e-12,
    )  # fmt: skip
    assert not res.settled
    assert 0 < res.motion < res.motion_before
    assert "the nodes still moving, by up to" in res.message
    assert res.motion <= 0.1 * TOL_M and res.held()
    short = simulate_mujoco(
        robot, pose, sol.rest_lengths, start_pose=start, duration=0.5,
        velocity_tol=1e-12,
    )  # fmt: skip
    assert np.isnan(short.motion) and not short.held()
    assert "still moving" not in short.message
