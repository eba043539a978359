"""Reading MuJoCo models: tiso.from_mjcf, `tiso import-mujoco` and load() of .xml.

The hand-written models in tests/data/mjcf are in the style MuJoCo users
write tensegrities in (free bars with capsules and sites, two-site spatial
tendons with a dead band); make_models.py there wrote them, each in the pose
where its own rest lengths hold it.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
import pytest

import tiso
from tiso.cli import main
from tiso.mjcf import simulate_mujoco, to_mjcf
from tiso.mjcf_import import MjcfElementSkipped, read_mjcf

mujoco = pytest.importorskip("mujoco")

DATA = Path(__file__).parent / "data" / "mjcf"
MODELS = ["prism", "icosahedron", "column"]


def _solved(ex, c=0.0):
    return tiso.solve_inverse_statics(ex.robot, ex.poses[0], min_force_density=c)


# --------------------------------------------------------------- tiso's own
@pytest.mark.parametrize("name", tiso.EXAMPLE_NAMES)
def test_tisos_own_export_imports_back_to_the_same_robot_and_tensions(name):
    ex = tiso.load_example(name)
    r, pose = ex.robot, ex.poses[0]
    kappa = None if np.all(np.isfinite(r.stiffness)) else 1000.0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", tiso.ReactionsNotUniqueWarning)
        sol = tiso.solve_inverse_statics(r, pose, **ex.options)
        u = sol.cable_lengths - sol.tensions / (r.stiffness if kappa is None else kappa)
        with warnings.catch_warnings():
            warnings.simplefilter("error", MjcfElementSkipped)
            back = tiso.from_mjcf(to_mjcf(r, pose, u, stiffness=kappa))
        rb = back.robot
        again = tiso.solve_inverse_statics(rb, back.poses[0], **ex.options)
    assert rb.dimension == r.dimension
    assert rb.name == back.name == r.name  # (the model's name, MuJoCo 3 and 4)
    assert [b.name for b in rb.bodies] == [b.name for b in r.bodies]
    assert rb.cable_names == r.cable_names
    for b0, b1 in zip(r.bodies, rb.bodies, strict=True):
        assert b1.anchored == b0.anchored
        # the same nodes in the same frame (a point mass at the centre of
        # mass may be added, where no node is)
        assert b1.node_names[: len(b0.node_names)] == b0.node_names
        np.testing.assert_allclose(
            b1.local_coordinates[: len(b0.node_names)], b0.local_coordinates, atol=1e-12
        )
        assert b1.bars == b0.bars
        if not b0.anchored:  # (an anchored body's weight holds itself)
            assert b1.node_masses.sum() == pytest.approx(
                b0.node_masses.sum(), rel=1e-12
            )
    want_kappa = r.stiffness if kappa is None else np.full(r.num_cables, kappa)
    np.testing.assert_allclose(rb.stiffness, want_kappa, rtol=1e-12)
    assert [rb.node_names[i] for i in rb.pinned_nodes] == [
        r.node_names[i] for i in r.pinned_nodes
    ]
    assert rb.frictionless == r.frictionless
    assert rb.reaction_groups == r.reaction_groups
    np.testing.assert_allclose(back.rest_lengths, u, rtol=1e-12)
    np.testing.assert_allclose(
        again.tensions, sol.tensions, rtol=1e-9, atol=1e-9 * sol.tensions.max()
    )


# ------------------------------------------------------ hand-written models
@pytest.mark.parametrize("name", MODELS)
def test_import_solve_export_and_mujoco_holds_the_pose(name):
    ex = tiso.from_mjcf(DATA / f"{name}.xml")
    sol = _solved(ex)
    res = simulate_mujoco(ex.robot, ex.poses[0], sol.rest_lengths)
    assert res.settled
    assert res.held(translation_tol=1e-3)
    assert res.translation_error.max() <= 1e-3


@pytest.mark.parametrize("name", MODELS)
def test_the_models_own_rest_lengths_are_read(name):
    mj = read_mjcf(DATA / f"{name}.xml")
    m = mj.model
    for i, t in enumerate(mj.tendon_ids):
        assert mj.example.rest_lengths[i] == m.tendon_lengthspring[t, 1]
        assert mj.robot.stiffness[i] == m.tendon_stiffness[t]
    # the fixtures were written where their own rest lengths hold them
    fw = tiso.solve_forward_statics(
        mj.robot, mj.example.rest_lengths, mj.example.poses[0]
    )
    assert fw.held(translation_tol=1e-6)


def test_the_robot_is_named_after_the_model():
    ex = tiso.from_mjcf(DATA / "icosahedron.xml")  # (<mujoco model="icosahedron">)
    assert ex.robot.name == ex.name == "icosahedron"
    text = (DATA / "icosahedron.xml").read_text()
    unnamed = tiso.from_mjcf(text.replace(' model="icosahedron"', "", 1))
    assert unnamed.robot.name == "" and unnamed.name == "mjcf"


def test_masses_come_from_the_compiled_model():
    mj = read_mjcf(DATA / "prism.xml")  # masses from the capsules' density
    r, m = mj.robot, mj.model
    for k, body in enumerate(r.bodies):
        if body.anchored:
            continue
        bid = mj.body_ids[k]
        assert body.node_masses.sum() == pytest.approx(m.body_mass[bid], rel=1e-12)
        radius, half = m.geom_size[m.body_geomadr[bid], :2]
        volume = math.pi * radius**2 * 2 * half + 4 / 3 * math.pi * radius**3
        assert body.node_masses.sum() == pytest.approx(800 * volume, rel=1e-9)
    col = read_mjcf(DATA / "column.xml")  # per-geom masses, 0.05 + 0.02 i
    masses = {b.name: b.node_masses.sum() for b in col.robot.bodies}
    assert masses["s1b2"] == pytest.approx(0.09)
    assert masses["base"] == 0.0  # anchored: its weight holds itself


def test_save_as_toml_and_load_gives_the_same_robot(tmp_path):
    ex = tiso.from_mjcf(DATA / "column.xml")
    back = tiso.load(tiso.save(ex, tmp_path / "column.toml"))
    r, rb = ex.robot, back.robot
    assert rb.node_names == r.node_names and rb.cable_names == r.cable_names
    np.testing.assert_array_equal(rb.node_masses, r.node_masses)
    np.testing.assert_array_equal(rb.stiffness, r.stiffness)
    np.testing.assert_array_equal(rb.gravity_vector, r.gravity_vector)
    np.testing.assert_allclose(back.poses, ex.poses, atol=1e-15)
    a, b = _solved(ex), _solved(back)
    np.testing.assert_array_equal(a.tensions, b.tensions)


def test_load_reads_an_mjcf_file_and_the_cli_solves_it(capsys):
    ex = tiso.load(DATA / "icosahedron.xml")
    assert ex.robot.num_cables == 28
    assert main(["solve", str(DATA / "icosahedron.xml")]) == 0
    assert "solved 1/1 poses" in capsys.readouterr().out


def test_import_mujoco_writes_a_robot_file(tmp_path, capsys):
    out = tmp_path / "prism.toml"
    assert main(["import-mujoco", str(DATA / "prism.xml"), "-o", str(out)]) == 0
    assert "18 cables" in capsys.readouterr().out
    assert tiso.load(out).robot.num_cables == 18


def test_import_mujoco_writes_nothing_for_a_bad_model(tmp_path, capsys):
    bad = tmp_path / "bad.xml"
    bad.write_text("<mujoco><worldbody><body><freejoint/></body></worldbody>")
    out = tmp_path / "bad.toml"
    assert main(["import-mujoco", str(bad), "-o", str(out)]) == 1
    assert "MuJoCo cannot compile it" in capsys.readouterr().err
    assert not out.exists()


# ----------------------------------------------------------- hand-made XML
def _model(body="", tendons="", extra="", world=""):
    return f"""<mujoco model="m">
  <worldbody>
    <site name="w0" pos="0 0 1"/><site name="w1" pos="1 0 1"/><site name="w2" pos="0 1 1"/>
    {world}
    <body name="b" pos="0 0 0.5"><freejoint/>
      <geom type="sphere" size="0.05" mass="1"/>
      <site name="s0" pos="0.1 0 0"/><site name="s1" pos="0 0.1 0"/><site name="s2" pos="0 0 0.1"/>
      {body}
    </body>
  </worldbody>
  <tendon>
    <spatial name="t0" stiffness="100" springlength="0 0.4"><site site="w0"/><site site="s0"/></spatial>
    <spatial name="t1" stiffness="100" springlength="0 0.4"><site site="w1"/><site site="s1"/></spatial>
    <spatial name="t2" stiffness="100" springlength="0 0.4"><site site="w2"/><site site="s2"/></spatial>
    {tendons}
  </tendon>
  {extra}
</mujoco>"""


def test_a_keyframe_gives_the_pose_and_an_unknown_one_is_named():
    xml = _model(extra='<keyframe><key name="up" qpos="0 0 0.6 1 0 0 0"/></keyframe>')
    assert tiso.from_mjcf(xml).poses[0][1][2] == pytest.approx(0.5)
    assert tiso.from_mjcf(xml, key="up").poses[0][1][2] == pytest.approx(0.6)
    with pytest.raises(tiso.ModelError, match="no keyframe 'down'.*its keyframes: up"):
        tiso.from_mjcf(xml, key="down")


def test_what_tiso_cannot_represent_is_refused_naming_every_element():
    xml = _model(
        body='<body name="arm" pos="0.2 0 0"><joint name="elbow" type="hinge"/>'
        '<geom type="sphere" size="0.02" mass="0.1"/><site name="a0"/></body>',
        tendons='<spatial name="via"><site site="w0"/><site site="s1"/><site site="s2"/></spatial>',
        extra='<equality><weld name="glue" body1="b"/></equality>'
        '<actuator><motor name="m" joint="elbow"/></actuator>',
    )
    with pytest.raises(tiso.ModelError) as err:
        tiso.from_mjcf(xml)
    text = str(err.value)
    for element in (
        "'arm'",
        "'elbow' (hinge)",
        "'via': passes 3 sites",
        "'glue'",
        "'m'",
    ):
        assert element in text
    with pytest.warns(MjcfElementSkipped) as caught:
        ex = tiso.from_mjcf(xml, skip_unsupported=True)
    said = " ".join(str(w.message) for w in caught)
    assert "'via'" in said and "'glue'" in said and "'m'" in said
    assert "via" not in ex.robot.cable_names


def test_a_tendon_that_moves_nothing_is_left_out_with_a_note():
    xml = _model(
        tendons='<spatial name="inner"><site site="s0"/><site site="s1"/></spatial>'
        '<spatial name="frame"><site site="w0"/><site site="w1"/></spatial>'
    )
    with pytest.warns(MjcfElementSkipped) as caught:
        ex = tiso.from_mjcf(xml)
    said = [str(w.message) for w in caught]
    assert any("'inner'" in s and "body 'b'" in s for s in said)
    assert any("'frame'" in s and "fixed world" in s for s in said)
    assert ex.robot.cable_names == ("t0", "t1", "t2")


def test_a_position_actuator_on_a_tendon_is_its_spring():
    xml = _model(
        tendons='<spatial name="t3"><site site="w1"/><site site="s2"/></spatial>',
        extra='<actuator><position name="drive" tendon="t3" kp="250" forcerange="-40 0"/>'
        "</actuator>"
        '<keyframe><key name="k" qpos="0 0 0.5 1 0 0 0" ctrl="0.7"/></keyframe>',
    )
    ex = tiso.from_mjcf(xml, key="k")
    i = ex.robot.cable_names.index("t3")
    assert ex.robot.cables[i].stiffness == 250
    assert ex.robot.cables[i].max_tension == 40
    assert ex.rest_lengths[i] == pytest.approx(0.7)


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("this is not xml", "MuJoCo cannot compile"),
        (
            _model(tendons='<spatial name="one"><site site="w0"/></spatial>'),
            "'one'",
        ),
        (
            _model(
                tendons='<spatial name="lost"><site site="w0"/><site site="nope"/></spatial>'
            ),
            "nope",
        ),
        (
            '<mujoco><worldbody><body name="z"><freejoint/>'
            '<inertial pos="0 0 0" mass="0" diaginertia="1 1 1"/></body></worldbody></mujoco>',
            "mass",
        ),
    ],
)
def test_bad_models_get_one_clear_error(tmp_path, text, words):
    path = tmp_path / "bad.xml"
    path.write_text(text)
    with pytest.raises(tiso.ModelError, match=words) as err:
        tiso.from_mjcf(path)
    assert str(path) in str(err.value)


def test_a_missing_file_is_named(tmp_path):
    with pytest.raises(tiso.FileError, match="no such file"):
        tiso.from_mjcf(tmp_path / "nothing.xml")


# ------------------------------------------------------------------- audit
CUBE = """tiso = 1
name = "cube-plate"
[[bodies]]
name = "frame"
anchored = true
nodes = { t1 = ["30 cm", "30 cm", "1 m"], t2 = ["-30 cm", "30 cm", "1 m"], t3 = ["-30 cm", "-30 cm", "1 m"], t4 = ["30 cm", "-30 cm", "1 m"], b1 = ["30 cm", "30 cm", 0], b2 = ["-30 cm", "30 cm", 0], b3 = ["-30 cm", "-30 cm", 0], b4 = ["30 cm", "-30 cm", 0] }
[[bodies]]
name = "plate"
nodes = { p1 = ["10 cm", "10 cm", "60 cm"], p2 = ["-10 cm", "10 cm", "60 cm"], p3 = ["-10 cm", "-10 cm", "60 cm"], p4 = ["10 cm", "-10 cm", "60 cm"] }
bars = [["p1", "p3"], ["p2", "p4"]]
mass = "1 kg"
[[cables]]
name = "U1"
from = "frame.t1"
to = "plate.p1"
stiffness = "500 N/m"
[[cables]]
name = "U2"
from = "frame.t2"
to = "plate.p2"
stiffness = "500 N/m"
[[cables]]
name = "U3"
from = "frame.t3"
to = "plate.p3"
stiffness = "500 N/m"
[[cables]]
name = "U4"
from = "frame.t4"
to = "plate.p4"
stiffness = "500 N/m"
[[cables]]
name = "D1"
from = "frame.b1"
to = "plate.p2"
stiffness = "500 N/m"
[[cables]]
name = "D2"
from = "frame.b2"
to = "plate.p1"
stiffness = "500 N/m"
[[cables]]
name = "D3"
from = "frame.b3"
to = "plate.p4"
stiffness = "500 N/m"
[[cables]]
name = "D4"
from = "frame.b4"
to = "plate.p3"
stiffness = "500 N/m"
[solve]
min_force_density = "1 N/m"
min_rest_length = "5 cm"
[motion]
keyframes = [
  { pose = { plate = [0, 0, 0, 0, 0, 0] } },
  { pose = { plate = ["2 cm", 0, "-3 cm", 0, 0, "5 deg"] } },
]
steps = 4
"""


def test_audit_holds_a_slow_mode_still_moving_well_within_the_tolerance(tmp_path):
    """A new user's plate in a cube frame, pose 2 exported with its rest
    lengths: let go off its pose, MuJoCo's plate still moved at 30 s, well
    within the tolerance and 0.0013 mm from the pose (it settles after 55
    s). The audit said "DO NOT hold"; forward statics called it stable."""
    from tiso.audit import audit
    from tiso.mjcf import write_mjcf

    (tmp_path / "cube.toml").write_text(CUBE)
    ex = tiso.load(tmp_path / "cube.toml")
    traj = tiso.solve_trajectory(ex.robot, ex.poses, **ex.options)
    xml = write_mjcf(ex.robot, ex.poses[2], traj.rest_lengths[2], tmp_path / "c.xml")
    report = audit(xml)
    assert report.held_statics
    assert report.held_mujoco, report


def test_audit_of_a_model_that_holds_its_pose(tmp_path, capsys):
    from tiso.audit import audit

    report = audit(DATA / "icosahedron.xml")
    assert report.ok and report.held_statics and report.held_mujoco
    assert report.self_stress_states == 1  # 28 cables, rank 27
    sol = _solved(tiso.from_mjcf(DATA / "icosahedron.xml"))
    np.testing.assert_allclose(
        report.tension_range[:, 1], sol.tensions, rtol=1e-9, atol=1e-12
    )
    assert main(["audit", str(DATA / "icosahedron.xml"), "--out", str(tmp_path)]) == 0
    assert "forward statics: hold" in capsys.readouterr().out
    rows = [
        r.split(",") for r in (tmp_path / "audit_cables.csv").read_text().splitlines()
    ]
    assert rows[0][:3] == ["cable", "model_rest_length_m", "tiso_rest_length_min_m"]
    assert len(rows) == 29 and all(len(r) == len(rows[0]) for r in rows)
    assert float(rows[1][1]) == report.model.example.rest_lengths[0]
    page = (tmp_path / "report.html").read_text()
    assert 'id="tiso-audit"' in page and "1 independent self-stress states" in page


def test_audit_of_a_qpos_log_reports_each_pose(tmp_path, capsys):
    from tiso.audit import audit

    mj = read_mjcf(DATA / "prism.xml")
    q0 = np.array(mj.model.qpos0)
    moved = q0.copy()
    moved[2] += 0.01  # bar0 lifted 1 cm: no tension-only equilibrium there
    log = np.array([q0, q0, moved])
    report = audit(DATA / "prism.xml", qpos=log, settle=False)
    assert tuple(report.solution.status[:2]) == ("optimal", "optimal")
    assert report.failed == [2] and not report.ok
    pushed = {n for n, ts in report.must_push.items() if 2 in ts}
    assert pushed  # the cables the diagnosis names at the lifted pose
    assert all(ts in ([], [2]) for ts in report.must_push.values())
    csv_log = tmp_path / "log.csv"
    csv_log.write_text(
        "time,"
        + ",".join(f"q{i}" for i in range(q0.size))
        + "\n"
        + "\n".join(
            f"{t}," + ",".join(repr(float(v)) for v in row) for t, row in enumerate(log)
        )
    )
    code = main(
        ["audit", str(DATA / "prism.xml"), "--qpos", str(csv_log), "--no-settle"]
    )
    assert code == 3
    assert "pose 2: infeasible" in capsys.readouterr().out
    np.savez(tmp_path / "log.npz", qpos=log[:, :5])
    assert (
        main(["audit", str(DATA / "prism.xml"), "--qpos", str(tmp_path / "log.npz")])
        == 1
    )
    assert f"rows of {q0.size} numbers" in capsys.readouterr().err


def test_a_model_that_cannot_hold_its_pose_exits_3(tmp_path, capsys):
    path = tmp_path / "hung.xml"
    path.write_text(_model())  # one body on three cables: it can turn
    assert main(["solve", str(path)]) == 3
    assert "infeasible" in capsys.readouterr().out
    assert main(["audit", str(path), "--no-settle"]) == 3


def test_audit_reports_a_creeping_mechanism_and_a_tendon_out_of_its_range(tmp_path):
    from tiso.audit import audit

    # a bar standing on one rope tied to its lower end: balanced, and unstable
    path = tmp_path / "inverted.xml"
    path.write_text("""<mujoco model="inverted">
  <worldbody>
    <site name="hook" pos="0 0 1"/>
    <body name="bar" pos="0 0 0.5"><freejoint/>
      <geom type="capsule" fromto="0 0 -0.2 0 0 0.2" size="0.01" mass="0.1"/>
      <site name="bottom" pos="0 0 -0.2"/><site name="top" pos="0 0 0.2"/>
    </body>
  </worldbody>
  <tendon>
    <spatial name="rope" stiffness="500" springlength="0 0.698038" range="0 0.65">
      <site site="hook"/><site site="bottom"/>
    </spatial>
  </tendon>
</mujoco>""")
    report = audit(path)
    assert report.solution.success  # tensions exist: 0.981 N, the weight
    assert report.tension_range[0, 1] == pytest.approx(0.1 * 9.81)
    assert report.held_statics is False and "unstable" in report.statics_message
    assert report.held_mujoco is False  # it falls over from a start 0.5 mm off
    assert report.out_of_range["rope"] == [0]  # 0.7 m against a range up to 0.65 m
    assert report.mechanisms == 4 and not report.ok
    assert main(["audit", str(path)]) == 3


def test_audit_names_the_cables_of_a_pose_it_cannot_hold(capsys):
    code = main(
        ["audit", str(DATA / "prism.xml"), "--min-force-density", "5", "--no-settle"]
    )
    assert code == 3
    out = capsys.readouterr().out
    assert "minimum force density cannot be met" in out and "'top0'" in out
    # with a unit, the same; a force is not a force density
    with_unit = ["audit", str(DATA / "prism.xml"), "--no-settle"]
    assert main([*with_unit, "--min-force-density", "5 N/m"]) == 3
    assert "'top0'" in capsys.readouterr().out
    assert main([*with_unit, "--min-force-density", "5 N"]) == 1
    assert "is not a force density" in capsys.readouterr().err


def test_audit_honours_an_actuators_force_limit(tmp_path):
    from tiso.audit import audit

    # c2 is a position actuator's cable, its pull capped at 0.1 N: with its
    # own set-point it would pull 6 N, so the model cannot hold the bar
    path = tmp_path / "capped.xml"
    path.write_text("""<mujoco model="capped">
  <worldbody>
    <site name="h1" pos="-0.2 0 0.5"/><site name="h2" pos="0.2 0 0.5"/>
    <body name="bar"><freejoint/>
      <geom type="capsule" size="0.01" fromto="-0.2 0 0 0.2 0 0" mass="0.1"/>
      <site name="a" pos="-0.2 0 0"/><site name="b" pos="0.2 0 0"/>
    </body>
  </worldbody>
  <tendon>
    <spatial name="c1" stiffness="200" springlength="0 0.49"><site site="h1"/><site site="a"/></spatial>
    <spatial name="c2"><site site="h2"/><site site="b"/></spatial>
  </tendon>
  <actuator><position name="p2" tendon="c2" kp="300" forcerange="-0.1 0"/></actuator>
  <keyframe><key name="k" qpos="0 0 0 1 0 0 0" ctrl="0.48"/></keyframe>
</mujoco>""")
    no_key = audit(path, settle=False)  # ctrl 0 at qpos0: c2 has no rest length
    assert no_key.held_statics is None and "c2" in no_key.statics_message
    report = audit(path, key="k")
    assert report.model.robot.cables[1].max_tension == pytest.approx(0.1)
    assert report.held_statics is False and "c2 (" in report.statics_message
    assert report.held_mujoco is False  # the actuated settle caps c2 at 0.1 N
    assert not report.ok
    # the summary says which pose of the model was checked
    assert report.model.key == "k" and no_key.model.key is None
    assert "DO NOT hold the model's pose (keyframe 'k')" in report.format()


def test_key_and_skip_unsupported_work_on_every_command_that_reads_a_model(
    tmp_path, capsys
):
    path = tmp_path / "keyed.xml"
    path.write_text(
        _model(extra='<keyframe><key name="up" qpos="0 0 0.6 1 0 0 0"/></keyframe>')
    )
    assert main(["check", str(path), "--key", "up"]) == 3  # three cables cannot hold it
    assert "keyframe 'up'" in capsys.readouterr().out
    assert main(["solve", str(path), "--key", "nope"]) == 1
    assert "no keyframe 'nope'" in capsys.readouterr().err
    assert main(["solve", str(DATA.parent / "bar-prism.toml"), "--key", "up"]) == 1
    assert (
        "--key and --skip-unsupported are for MuJoCo models" in capsys.readouterr().err
    )


def test_pins_and_fixed_sites_together_are_refused_naming_both(tmp_path):
    xml = """<mujoco model="stand">
  <worldbody>
    <geom name="floor" type="plane" size="1 1 0.1"/>
    <site name="hook" pos="0.5 0 1"/>
    <body name="pole" pos="0 0 0.5"><freejoint/>
      <geom name="foot" type="sphere" size="0.02" pos="0 0 -0.5" mass="0.1"/>
      <geom type="capsule" fromto="0 0 -0.5 0 0 0.5" size="0.01" mass="0.5"/>
      <site name="top" pos="0 0 0.5"/><site name="bottom" pos="0 0 -0.5"/>
    </body>
  </worldbody>
  <contact><pair name="stand" geom1="floor" geom2="foot" condim="1"/></contact>
  <tendon><spatial name="guy" stiffness="100" springlength="0 0.5"><site site="hook"/><site site="top"/></spatial></tendon>
</mujoco>"""
    with pytest.raises(tiso.ModelError, match=r"contact pair 'stand'.*'guy'"):
        tiso.from_mjcf(xml)
    with pytest.warns(MjcfElementSkipped, match="pins"):
        ex = tiso.from_mjcf(xml, skip_unsupported=True)
    assert ex.robot.pinned_nodes.size == 0


def test_springs_that_push_and_force_actuators_get_a_note():
    xml = _model(
        tendons='<spatial name="spring" stiffness="50" springlength="0.3">'
        '<site site="w1"/><site site="s0"/></spatial>',
        extra='<actuator><motor name="pull" tendon="t0"/></actuator>',
    )
    with pytest.warns(MjcfElementSkipped) as caught:
        tiso.from_mjcf(xml)
    said = " ".join(str(w.message) for w in caught)
    assert "'spring': a spring that also pushes" in said
    assert "actuator 'pull' on tendon 't0' is not a position actuator" in said


def test_a_qpos_log_is_checked_before_it_is_used(tmp_path):
    from tiso.audit import audit, read_qpos_log

    mj = read_mjcf(DATA / "prism.xml")
    q = np.array(mj.model.qpos0)
    zero = q.copy()
    zero[3:7] = 0.0  # bar0's quaternion
    with pytest.raises(
        tiso.ModelError,
        match="row 0: the quaternion of the joint of body 'bar0' .* has norm 0, not 1",
    ):
        mj.poses_from_qpos(zero)
    path = tmp_path / "log.csv"
    path.write_text(
        "\n".join(",".join(["0"] + [repr(float(v)) for v in q]) for _ in range(2))
    )
    with pytest.raises(
        tiso.ModelError, match="needs a header row that names it 'time'"
    ):
        read_qpos_log(path, mj.model.nq)
    with pytest.raises(
        tiso.ModelError, match=r"unknown option\(s\) \['min_forcedensity'\]"
    ):
        audit(DATA / "prism.xml", min_forcedensity=1.0)


# ------------------------------------------------ after a review of the reader
def test_a_planar_model_with_a_body_turned_out_of_the_plane_is_refused():
    xml = """<mujoco><option gravity="0 -9.81 0"/>
  <worldbody><site name="w0" pos="-1 1 0"/><site name="w1" pos="1 1 0"/><site name="w2" pos="0 2 0"/>
    <body name="b" quat="0 1 0 0">
      <joint type="slide" axis="1 0 0"/><joint type="slide" axis="0 1 0"/>
      <joint type="hinge" axis="0 0 -1"/>
      <geom type="sphere" size="0.05" mass="1"/>
      <site name="s0" pos="-0.1 0 0"/><site name="s1" pos="0.1 0 0"/>
    </body>
  </worldbody>
  <tendon>
    <spatial name="t0" stiffness="100" springlength="0 1"><site site="w0"/><site site="s0"/></spatial>
    <spatial name="t1" stiffness="100" springlength="0 1"><site site="w1"/><site site="s1"/></spatial>
    <spatial name="t2" stiffness="100" springlength="0 1"><site site="w2"/><site site="s1"/></spatial>
  </tendon></mujoco>"""
    with pytest.raises(tiso.ModelError, match="body 'b': a planar model's body frames"):
        tiso.from_mjcf(xml)


def test_a_contact_pin_is_a_sphere_resting_on_a_plane_against_gravity():
    base = """<mujoco><worldbody><geom name="floor" type="plane" size="1 1 0.1"/>
    <body name="b" pos="0 0 0.5"><freejoint/>
      <geom name="foot" {foot} mass="1"/>
      <site name="s0" pos="0 0 -0.5"/><site name="s1" pos="0 0 0.5"/>
    </body>
    <body name="c" pos="0.5 0 1"><freejoint/><geom type="sphere" size="0.02" mass="0.1"/>
      <site name="sc"/></body></worldbody>
  <tendon><spatial name="t" stiffness="10" springlength="0 0.4">
    <site site="s1"/><site site="sc"/></spatial></tendon>
  <contact><pair name="p" geom1="floor" geom2="foot" condim="1"/></contact></mujoco>"""
    ok = tiso.from_mjcf(base.format(foot='type="sphere" size="0.01" pos="0 0 -0.49"'))
    assert [ok.robot.node_names[i] for i in ok.robot.pinned_nodes] == ["b.foot_p"]
    i = ok.robot.bodies[0].node_names.index("foot_p")
    np.testing.assert_allclose(ok.robot.bodies[0].local_coordinates[i], [0, 0, -0.49])
    for foot in (
        'type="capsule" fromto="0 0 -0.49 0.3 0 -0.3" size="0.01"',  # not a sphere
        'type="sphere" size="0.01" pos="0 0 -0.2"',  # 0.3 m above the floor
    ):
        with pytest.raises(tiso.ModelError, match="contact pair 'p'"):
            tiso.from_mjcf(base.format(foot=foot))


def test_audit_passes_each_solve_option_to_what_takes_it():
    from tiso.audit import audit

    report = audit(DATA / "icosahedron.xml", settle=False, tol=1e-10, solver="daqp")
    assert report.solution.success


def test_a_marker_site_on_a_bar_does_not_make_it_a_mechanism(tmp_path):
    from tiso.audit import audit

    text = (DATA / "prism.xml").read_text()
    marker = '<site name="bar0_mark" pos="0.05 0.05 0"/>'
    path = tmp_path / "marked.xml"
    path.write_text(
        text.replace('<site name="bar0_a"', marker + '\n      <site name="bar0_a"', 1)
    )
    report = audit(path, settle=False)
    assert "bar0_mark" in report.model.robot.bodies[1].node_names
    assert report.mechanisms == 0 and report.self_stress_states == 3
    assert all(b.full_rank == 5 for b in tiso.check_robot(report.model.example).bodies)


def test_a_motion_that_moves_an_anchored_body_is_refused():
    ex = tiso.load_example("spine2d-bending")
    traj = ex.solve()
    poses = ex.poses[:2].copy()
    poses[1][:, 1] += 0.05  # everything lifted, the anchored v1 too
    with pytest.raises(tiso.ModelError, match="anchored body 'v1'"):
        to_mjcf(
            ex.robot,
            poses[0],
            traj.rest_lengths[0],
            motion=(poses, traj.rest_lengths[:2]),
        )
    with pytest.raises(tiso.ModelError, match="anchored body 'v1'"):
        tiso.play_mujoco(ex.robot, poses, traj.rest_lengths[:2])


def test_actuators_are_read_with_their_gear_ctrlrange_and_springs():
    xml = _model(
        tendons='<spatial name="t3" stiffness="100" springlength="0 0.6">'
        '<site site="w1"/><site site="s2"/></spatial>'
        '<spatial name="t4"><site site="w2"/><site site="s0"/></spatial>',
        extra='<actuator><position name="a3" tendon="t3" kp="300" ctrlrange="0 0.5"/>'
        '<position name="a4" tendon="t4" kp="50" gear="-2" forcerange="0 10"/>'
        '<position name="a4b" tendon="t4" kp="1"/></actuator>'
        '<keyframe><key name="k" qpos="0 0 0.5 1 0 0 0" ctrl="0.9 -1.4 0"/></keyframe>',
    )
    with pytest.warns(MjcfElementSkipped) as caught:
        ex = tiso.from_mjcf(xml, key="k")
    said = " ".join(str(w.message) for w in caught)
    assert "a second actuator on tendon 't4'" in said and "'a4b'" in said
    r = ex.robot
    i3, i4 = r.cable_names.index("t3"), r.cable_names.index("t4")
    # t3: spring 100 with u 0.6, actuator 300 with ctrl clamped to 0.5
    assert r.cables[i3].stiffness == 400
    assert ex.rest_lengths[i3] == pytest.approx((100 * 0.6 + 300 * 0.5) / 400)
    # t4: gear -2: kappa = kp gear^2, u = ctrl / gear, the pull cap from the range's top
    assert r.cables[i4].stiffness == 200
    assert ex.rest_lengths[i4] == pytest.approx(0.7)
    assert r.cables[i4].max_tension == pytest.approx(20)


def test_more_bad_models_and_logs_get_clear_errors(tmp_path):
    from tiso.audit import read_qpos_log

    lonely = _model(
        world='<body name="lump" pos="0.3 0 0"><freejoint/>'
        '<geom type="sphere" size="0.02" mass="0.2"/></body>'
    )
    with pytest.raises(tiso.ModelError, match="body 'lump' has mass but no site"):
        tiso.from_mjcf(lonely)
    lift = _model().replace(
        '<body name="b" pos="0 0 0.5">', '<body name="b" pos="0 0 0.5" gravcomp="2">'
    )
    with pytest.raises(tiso.ModelError, match="gravcomp 2 > 1"):
        tiso.from_mjcf(lift)
    off = _model(extra='<option><flag gravity="disable"/></option>')
    assert tiso.from_mjcf(off).robot.gravity == 0.0
    empty = tmp_path / "empty.csv"
    empty.write_text("\n\n")
    with pytest.raises(tiso.ModelError, match="it has no rows"):
        read_qpos_log(empty, 7)
