"""Driving a robot in MuJoCo with tiso's inputs: the actuated export and play_mujoco."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import tiso
from tiso.cli import main
from tiso.mjcf import play_mujoco, to_mjcf

mujoco = pytest.importorskip("mujoco")

DATA = Path(__file__).parent / "data" / "mjcf"


def _solved(name, poses, kappa=None):
    ex = tiso.load_example(name)
    traj = tiso.solve_trajectory(ex.robot, ex.poses[poses], **ex.options)
    assert traj.success
    k = ex.robot.stiffness if kappa is None else kappa
    return ex, ex.poses[poses], traj.cable_lengths - traj.tensions / k


def test_the_actuated_model_pulls_with_kappa_and_never_pushes():
    ex, poses, u = _solved("spine2d-bending", [0])
    model = mujoco.MjModel.from_xml_string(
        to_mjcf(ex.robot, poses[0], u[0], actuated=True)
    )
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)  # the key "pose": ctrl = u
    np.testing.assert_allclose(data.ctrl, u[0])
    mujoco.mj_forward(model, data)
    length = np.array(data.ten_length)
    kappa = ex.robot.stiffness
    # the actuator force is kappa (u - l): -tension, when stretched
    np.testing.assert_allclose(data.actuator_force, kappa * (u[0] - length), rtol=1e-9)
    data.ctrl[:] = length + 0.01  # every cable slack: no push
    mujoco.mj_forward(model, data)
    assert np.all(data.actuator_force == 0)


@pytest.mark.parametrize(
    ("name", "kappa"), [("spine2d-bending", None), ("quadruped-bending", 1000.0)]
)
def test_play_mujoco_follows_the_motion_open_loop(name, kappa):
    ex, poses, u = _solved(name, [0, 10, 19], kappa)
    played = play_mujoco(ex.robot, poses, u, stiffness=kappa)
    assert played.held()
    # printed, a playback and each pose's result are one line, not arrays
    assert repr(played).startswith("MujocoPlayback(3 poses, 3 held, ")
    assert repr(played.results[0]).startswith("MujocoResult(held=True, settled=True,")
    assert len(repr(played)) < 400 and "array" not in repr(played.results[0])
    assert " mm, max rotation error " in repr(played.results[0])  # (as its message)
    assert played.translation_error.shape == (3, ex.robot.num_bodies)
    assert played.translation_error.max() < 1e-3
    # the motion is real: from pose 0 to pose 19 the bodies move by centimetres
    moved = np.abs(poses[-1] - poses[0])[:, : ex.robot.dimension].max()
    assert moved > 0.01


def test_play_mujoco_on_an_imported_model():
    # a motion of the imported icosahedron: its hangers shortened step by step
    # (forward statics gives each pose), then tiso's rest lengths played back
    ex = tiso.from_mjcf(DATA / "icosahedron.xml")
    r = ex.robot
    hang = np.array([n.startswith("hang") for n in r.cable_names])
    poses = [ex.poses[0]]
    for step in (1, 2):
        u = ex.rest_lengths - 0.01 * step * hang
        fw = tiso.solve_forward_statics(r, u, poses[-1])
        assert fw.held(translation_tol=1, rotation_tol=1)  # (stable, converged)
        poses.append(fw.pose)
    traj = tiso.solve_trajectory(r, np.array(poses), min_force_density=1.0)
    assert traj.success
    played = play_mujoco(r, np.array(poses), traj.rest_lengths)
    assert played.held(), played.message
    assert np.abs(poses[-1] - poses[0])[:, :3].max() > 0.005


def test_export_mujoco_actuated_writes_the_motion_as_keyframes(tmp_path, capsys):
    out = tmp_path / "spine.xml"
    assert main(["export-mujoco", "spine2d-bending", "--actuated", "-o", str(out)]) == 0
    assert "20 poses as keyframes" in capsys.readouterr().out
    model = mujoco.MjModel.from_xml_path(str(out))
    assert model.nkey == 20 and model.nu == 16
    rows = (tmp_path / "spine.controls.csv").read_text().splitlines()
    assert rows[0].split(",")[1:] == list(
        tiso.load_example("spine2d-bending").robot.cable_names
    )
    assert len(rows) == 21
    # each keyframe imports back as its pose, with its rest lengths as ctrl
    ex = tiso.load_example("spine2d-bending")
    traj = ex.solve()
    back = tiso.from_mjcf(out, key="pose7")
    np.testing.assert_allclose(back.poses[0], ex.poses[7], atol=1e-12)
    np.testing.assert_allclose(back.rest_lengths, traj.rest_lengths[7], rtol=1e-12)
    np.testing.assert_allclose(
        [float(v) for v in rows[8].split(",")[1:]], traj.rest_lengths[7], rtol=1e-15
    )
    assert all(c.max_tension is None for c in back.robot.cables)


def test_a_motion_with_an_unsolved_pose_is_refused():
    ex, poses, u = _solved("spine2d-bending", [0, 1])
    u[1, 3] = np.nan
    with pytest.raises(tiso.ModelError, match="pose 1 are not all finite"):
        to_mjcf(ex.robot, poses[0], u[0], actuated=True, motion=(poses, u))
    with pytest.raises(tiso.ModelError, match=r"shape \(T, 16\)"):
        play_mujoco(ex.robot, poses, u[:, :3])


def _balance(path, key="tiso"):
    """The largest generalised force left over at the keyframe (contacts
    off: a statics problem has none), and the size of the weight terms."""
    model = mujoco.MjModel.from_xml_path(str(path))
    model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(
        model, data, mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, key)
    )
    mujoco.mj_forward(model, data)
    left = data.qfrc_actuator + data.qfrc_passive - data.qfrc_bias
    return float(np.abs(left).max()), float(np.abs(data.qfrc_bias).max())


@pytest.mark.parametrize("name", ["prism", "icosahedron", "column"])
def test_a_users_own_model_is_driven_unchanged(tmp_path, name, capsys):
    # the model's file is included, not rewritten; drives add to its springs
    model = tmp_path / f"{name}.xml"
    model.write_text((DATA / f"{name}.xml").read_text())
    out = tmp_path / "driven" / f"{name}-driven.xml"
    out.parent.mkdir()
    assert main(["export-mujoco", str(model), "--actuated", "-o", str(out)]) == 0
    assert "included unchanged" in capsys.readouterr().out
    assert f'<include file="../{name}.xml"/>' in out.read_text()
    left, weight = _balance(out)
    assert left <= 1e-8 * weight


def test_a_model_driven_by_its_own_actuators_gets_new_set_points(tmp_path, capsys):
    first = tmp_path / "spine.xml"
    assert (
        main(["export-mujoco", "spine2d-bending", "--actuated", "-o", str(first)]) == 0
    )
    again = tmp_path / "spine-pose7.xml"
    assert (
        main(
            [
                "export-mujoco",
                str(first),
                "--key",
                "pose7",
                "--actuated",
                "-o",
                str(again),
            ]
        )
        == 0
    )
    text = again.read_text()
    assert "<actuator>" not in text  # its own 16 position actuators drive it
    left, weight = _balance(again)
    assert left <= 1e-8 * weight


HUNG = """<mujoco model="hung">
  <worldbody>
    <site name="h1" pos="-0.2 0 0.5"/><site name="h2" pos="0.2 0 0.5"/><site name="h3" pos="0 0.3 0.5"/>
    <body name="bar"><freejoint/>
      <geom type="capsule" size="0.01" fromto="-0.2 0 0 0.2 0 0" mass="0.1"/>
      <site name="a" pos="-0.2 0 0"/><site name="b" pos="0.2 0 0"/>
    </body>
  </worldbody>
  <tendon>
    <spatial name="c1" stiffness="200" springlength="0 {u1}"><site site="h1"/><site site="a"/></spatial>
    <spatial name="c2"><site site="h2"/><site site="b"/></spatial>
    <spatial name="c3"><site site="h3"/><site site="a"/></spatial>
  </tendon>
  {actuators}
</mujoco>"""


def _write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_motors_and_cables_without_stiffness_are_driven_by_their_tension(
    tmp_path, capsys
):
    # c2: no stiffness, no actuator (tiso adds a motor); c3: the model's own motor
    model = _write(
        tmp_path,
        "hung.xml",
        HUNG.format(
            u1="0.499",
            actuators='<actuator><motor name="m3" tendon="c3" gear="2"/></actuator>',
        ),
    )
    out = tmp_path / "hung-driven.xml"
    assert main(["export-mujoco", str(model), "--actuated", "-o", str(out)]) == 0
    text = out.read_text()
    assert '<motor name="tiso_c2" tendon="c2"' in text and "tiso_c3" not in text
    assert text.startswith('<mujoco model="hung (driven by tiso)">')
    left, weight = _balance(out)
    assert left <= 1e-9 * weight


def test_a_driven_model_of_a_name_with_quotes_is_well_formed(tmp_path, capsys):
    # (the model's name goes into the driven file's attributes, escaped)
    text = HUNG.format(u1="0.499", actuators="").replace(
        '<mujoco model="hung">', '<mujoco model="the &quot;hung&quot; &amp; bar">'
    )
    model = _write(tmp_path, "hung.xml", text)
    out = tmp_path / "hung-driven.xml"
    assert main(["export-mujoco", str(model), "--actuated", "-o", str(out)]) == 0
    driven = mujoco.MjModel.from_xml_path(str(out))
    from tiso.mjcf_import import model_name

    assert model_name(mujoco, driven) == 'the "hung" & bar (driven by tiso)'


def test_a_drive_that_cannot_hold_the_pose_says_why(tmp_path, capsys):
    model = _write(tmp_path, "hung.xml", HUNG.format(u1="0.499", actuators=""))
    before = model.read_bytes()
    for flags in (["--actuated"], []):  # (the plain export wrote over it)
        assert main(["export-mujoco", str(model), *flags, "-o", str(model)]) == 1
        assert "is the input file itself" in capsys.readouterr().err
        assert model.read_bytes() == before
    ranged = _write(
        tmp_path,
        "ranged.xml",
        HUNG.format(
            u1="0.499",
            actuators='<actuator><position name="p2" tendon="c2" kp="300" ctrlrange="0.2 0.45"/>'
            '<position name="p3" tendon="c3" kp="300"/></actuator>',
        ),
    )
    assert (
        main(
            ["export-mujoco", str(ranged), "--actuated", "-o", str(tmp_path / "r.xml")]
        )
        == 3
    )
    assert "outside its ctrlrange [0.2, 0.45]" in capsys.readouterr().out
    tight = _write(
        tmp_path, "tight.xml", HUNG.format(u1="0.4", actuators="")
    )  # c1 pulls 20 N
    code = main(
        ["export-mujoco", str(tight), "--actuated", "-o", str(tmp_path / "t.xml")]
    )
    assert code == 1 and not (tmp_path / "t.xml").exists()
    assert "own springs (c1) pull more than any equilibrium" in capsys.readouterr().err


def test_a_driven_file_that_does_not_load_where_it_is_is_not_left(tmp_path, capsys):
    # the model's mesh is found from its own folder, not from another one
    (tmp_path / "meshes").mkdir()
    (tmp_path / "meshes" / "tet.obj").write_text(
        "v 0 0 0\nv 0.02 0 0\nv 0 0.02 0\nv 0 0 0.02\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n"
    )
    text = (
        HUNG.format(u1="0.499", actuators="")
        .replace(
            "<worldbody>",
            '<compiler meshdir="meshes"/><asset><mesh name="tet" file="tet.obj"/></asset>\n'
            "  <worldbody>",
        )
        .replace(
            '<site name="a" pos="-0.2 0 0"/>',
            '<geom type="mesh" mesh="tet" pos="-0.2 0 0" mass="0"/>'
            '<site name="a" pos="-0.2 0 0"/>',
        )
    )
    model = _write(tmp_path, "meshed.xml", text)
    elsewhere = tmp_path / "out"
    elsewhere.mkdir()
    out = elsewhere / "meshed-driven.xml"
    assert main(["export-mujoco", str(model), "--actuated", "-o", str(out)]) == 1
    assert "write it next to the model" in capsys.readouterr().err
    assert not out.exists()
    beside = tmp_path / "meshed-driven.xml"
    assert main(["export-mujoco", str(model), "--actuated", "-o", str(beside)]) == 0
    left, weight = _balance(beside)
    assert left <= 1e-9 * weight


def test_simulate_mujoco_plays_a_trajectory_as_play_mujoco_does():
    ex, poses, u = _solved("spine2d-bending", [0, 19])
    played = tiso.simulate_mujoco(ex.robot, poses, u, trajectory=True)
    same = play_mujoco(ex.robot, poses, u)
    assert played.held() and played.message == same.message
    np.testing.assert_array_equal(played.translation_error, same.translation_error)
    with pytest.raises(tiso.ModelError, match="start_pose: for one pose"):
        tiso.simulate_mujoco(ex.robot, poses, u, trajectory=True, start_pose=poses[0])
