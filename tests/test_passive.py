"""Passive cables: one rest length for a whole motion, solved as one QP.

The answers are compared with an independent formulation (cvxpy over the
poses' own StaticsProblems, with one rest-length variable per passive
cable) and checked in forward statics; the certificate is shown to refuse
a wrong answer.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import tiso
from tiso import passive as P
from tiso.plan import plan_for
from tiso.solvers import Result
from tiso.trajectory import batch_coordinates


def stiff_quadruped(kappa: float = 1000.0) -> tuple[tiso.Robot, np.ndarray, dict]:
    """quadruped-bending with a stiffness on every cable (the original has none)."""
    ex = tiso.load_example("quadruped-bending")
    cables = [dataclasses.replace(c, stiffness=kappa) for c in ex.robot.cables]
    return dataclasses.replace(ex.robot, cables=cables), ex.poses, dict(ex.options)


def saddles(robot: tiso.Robot) -> list[str]:
    return [n for n in robot.cable_names if n.startswith("S")]


def reference(robot, poses, options, passive):
    """The coupled QP built independently: cvxpy over each pose's own
    StaticsProblem, q of a passive cable kappa (1 - u / l_t)."""
    cp = pytest.importorskip("cvxpy")
    names = robot.cable_names
    held = [names.index(n) for n in passive]
    u = cp.Variable(len(held))
    cost, cons = 0, []
    for pose in poses:
        pr = tiso.build_inverse_statics(robot, pose, **options, sparse=False)
        q = cp.Variable(robot.num_cables)
        kappa, ell = pr.stiffness[held], pr.lengths[held]
        cons += [q[held] == cp.multiply(kappa, 1 - cp.multiply(u, 1 / ell))]
        cons += [pr.A_b @ q == pr.p_b, q >= pr.lower]
        finite = np.isfinite(pr.upper)
        cons += [q[finite] <= pr.upper[finite]]
        cost = cost + 0.5 * cp.sum(cp.multiply(pr.weights, cp.square(q)))
    scale = 1e-6  # (the objective is of order 1e7 N^2/m^2 here)
    prob = cp.Problem(cp.Minimize(scale * cost), cons)
    prob.solve(solver="CLARABEL")
    return prob.status, prob.value / scale, u.value


def objective(traj):
    """The motion's objective, sum_t 1/2 q_t^T R_t q_t, from each pose's problem."""
    return sum(
        0.5 * float(np.sum(traj.solutions[t].problem.weights * q**2))
        for t, q in enumerate(traj.force_densities)
    )


def test_saddles_passive_match_an_independent_formulation():
    robot, poses, options = stiff_quadruped()
    passive = saddles(robot)[:8]
    traj = tiso.solve_trajectory(robot, poses, **options, passive=passive)
    assert traj.success and traj.passive == tuple(passive)
    held = [robot.cable_names.index(n) for n in passive]
    u = traj.rest_lengths[:, held]
    assert np.all(u == u[0])  # one rest length, exactly
    # q of each passive cable follows from its rest length at every pose
    kappa = robot.stiffness[held]
    q = kappa * (1 - u[0] / traj.cable_lengths[:, held])
    np.testing.assert_allclose(traj.force_densities[:, held], q, rtol=1e-9, atol=1e-9)
    status, value, u_ref = reference(robot, poses, options, passive)
    assert status == "optimal"
    np.testing.assert_allclose(objective(traj), value, rtol=1e-7)
    np.testing.assert_allclose(u[0], u_ref, rtol=1e-6, atol=1e-7)


def test_passive_rest_lengths_hold_every_pose_in_forward_statics():
    robot, poses, options = stiff_quadruped()
    traj = tiso.solve_trajectory(robot, poses, **options, passive=saddles(robot))
    assert traj.success
    report = tiso.verify_solution(robot, poses, traj.rest_lengths)
    for check in report.poses:
        assert check.held and check.stable
        assert np.max(check.translation_error) <= 1e-6


def test_one_pose_with_passive_cables_is_the_plain_solve():
    # one pose: a passive cable's one rest length is just its rest length
    robot, poses, options = stiff_quadruped()
    traj = tiso.solve_trajectory(robot, poses[:1], **options, passive=saddles(robot))
    plain = tiso.solve_inverse_statics(robot, poses[0], **options)
    np.testing.assert_allclose(
        traj.force_densities[0], plain.force_densities, rtol=1e-8, atol=1e-8
    )


def test_the_certificate_refuses_a_wrong_answer():
    robot, poses, options = stiff_quadruped()
    plan = plan_for(robot, **options)
    X = batch_coordinates(plan, poses)
    held = np.array([robot.cable_names.index(n) for n in saddles(robot)[:4]])
    motion = P.formulate_motion(plan, X, None)
    C = P.coupled_qp(motion, held)
    from tiso.solvers import sparse

    res = sparse.solve(C.S, None, 1e-9, 30.0)
    assert res.status == "optimal"
    assert P.certify_motion(P.formulate_motion(plan, X, None), C, res, 1e-9)
    # the same rows, the multipliers of another answer: not optimal
    wrong = Result("optimal", "test", res.y, 1.5 * res.lam, res.iterations)
    assert P.certify_motion(P.formulate_motion(plan, X, None), C, wrong, 1e-9) is None
    # an answer off by a little: the rows do not balance
    y = res.y.copy()
    y[0] *= 1.001
    off = Result("optimal", "test", y, res.lam, res.iterations)
    assert P.certify_motion(P.formulate_motion(plan, X, None), C, off, 1e-9) is None


def test_coupling_stationarity_sees_a_wrong_sign():
    g = np.ones((1, 3))
    y = np.ones((1, 3))
    nu = np.full((1, 3), -0.5)  # mu = 1.5 > 0: right at the upper bound only
    no, yes = np.array([False]), np.array([True])
    free = P.coupling_stationarity(g, y, nu, no, no)
    at_up = P.coupling_stationarity(g, y, nu, no, yes)
    at_lo = P.coupling_stationarity(g, y, nu, yes, no)
    both = P.coupling_stationarity(g, y, nu, yes, yes)
    assert free > 0.1 and at_lo > 0.1 and at_up == 0.0 and both == 0.0


def test_an_infeasible_motion_names_the_cables_and_poses():
    robot, poses, options = stiff_quadruped()
    traj = tiso.solve_trajectory(
        robot, poses, objective="2-norm", min_force_density=25.0, max_tension=14.0,
        passive=saddles(robot),
    )  # fmt: skip
    assert set(traj.status) == {"infeasible"}
    msg = traj.messages[0]
    assert "16 passive cable(s)" in msg and "'HB1'" in msg and "pose" in msg
    assert "(`tiso choose-actuated`, in Python tiso.choose_actuated, suggests" in msg
    with pytest.raises(tiso.TrajectoryError, match="passive"):
        tiso.solve_trajectory(
            robot, poses, objective="2-norm", min_force_density=25.0,
            max_tension=14.0, passive=saddles(robot), strict=True,
        )  # fmt: skip


def test_passive_cables_that_no_forces_balance_say_so_once():
    ex = tiso.load_example("spine2d-bending")
    passive = ["SB1", "HT2", "HB1", "HB2", "HB3"]
    traj = tiso.solve_trajectory(ex.robot, ex.poses, **ex.options, passive=passive)
    msg = traj.messages[0]
    assert (
        "with the passive cables' rest lengths the same at every pose. No bound" in msg
    )
    assert msg.count("at every pose") == 1  # (said once)
    assert "Actuate some of them (`tiso choose-actuated`, in Python" in msg


def test_a_pose_infeasible_on_its_own_says_so():
    robot, poses, options = stiff_quadruped()
    # u_min above the cables' length at every pose: a bounds conflict
    traj = tiso.solve_trajectory(
        robot, poses[:3], **options, min_rest_length=0.5, passive=saddles(robot)[:2]
    )
    assert set(traj.status) == {"infeasible"}
    assert "bounds conflict" in traj.messages[0]


def test_robot_marks_passive_cables():
    robot, poses, options = stiff_quadruped()
    marked = [
        dataclasses.replace(c, passive=c.name in ("SRB1", "SLT2")) for c in robot.cables
    ]
    robot2 = dataclasses.replace(robot, cables=marked)
    traj = tiso.solve_trajectory(robot2, poses[:5], **options)
    assert traj.passive == ("SRB1", "SLT2") and traj.success
    none = tiso.solve_trajectory(robot2, poses[:5], **options, passive=[])
    assert none.passive == () and none.success


@pytest.mark.parametrize(
    ("passive", "match"),
    [
        (["SRB9"], "names no cable 'SRB9'; did you mean"),
        (["SRB1", "SRB1"], "twice"),
        ("SRB1", "list of cable names"),
    ],
)
def test_bad_passive_argument(passive, match):
    robot, poses, options = stiff_quadruped()
    with pytest.raises(tiso.ModelError, match=match):
        tiso.solve_trajectory(robot, poses[:2], **options, passive=passive)


def test_passive_cable_needs_stiffness():
    with pytest.raises(tiso.ModelError, match="passive cable needs a stiffness"):
        tiso.Cable("c", "a.x", "b.y", passive=True)
    ex = tiso.load_example("quadruped-bending")  # (no stiffness)
    with pytest.raises(tiso.ModelError, match="stiffness"):
        tiso.solve_trajectory(ex.robot, ex.poses[:2], **ex.options, passive=["SRB1"])


def test_a_file_passive_cable_takes_the_stiffness_given(tmp_path, capsys):
    """A robot file whose passive cable has no stiffness fails at its field,
    and reads with `stiffness=` (the CLI's --stiffness) given to the
    cables without one, before its cables are checked."""
    from tiso.cli import main

    ex = tiso.load_example("quadruped-bending")  # (no stiffness)
    path = tmp_path / "q.toml"
    tiso.save(ex, path)
    text = path.read_text()
    cable = '{name = "SRB1", from = "shoulder.v_right", to = "spine1.bottom"'
    assert cable in text
    path.write_text(text.replace(cable, cable + ", passive = true"))
    with pytest.raises(tiso.FileError, match="passive cable needs a stiffness"):
        tiso.load(path)
    got = tiso.load(path, stiffness=700.0)
    assert [c.stiffness for c in got.robot.cables] == [700.0] * len(ex.robot.cables)
    assert [c.name for c in got.robot.cables if c.passive] == ["SRB1"]
    with pytest.raises(
        tiso.ModelError, match="stiffness must be finite and > 0, got -1.0"
    ):
        tiso.load(path, stiffness=-1.0)
    assert main(["check", str(path), "--pose", "0"]) != 0  # (the file's error)
    err = capsys.readouterr().err
    assert "passive cable needs a stiffness" in err
    assert "or give the cables without one a stiffness with --stiffness N/m" in err
    assert main(["check", str(path), "--pose", "0", "--stiffness", "700"]) == 0
    assert "passive" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("times", "match"),
    [
        ([0.0, 1.0], r"one time per pose, shape \(3,\)"),
        (
            [0.0, 1.0, 1.0],
            r"must increase strictly: times\[2\] = 1 s after times\[1\] = 1 s",
        ),
        ([0.0, np.nan, 2.0], "finite"),
    ],
)
def test_bad_times(times, match):
    robot, poses, options = stiff_quadruped()
    with pytest.raises(tiso.ModelError, match=match):
        tiso.solve_trajectory(robot, poses[:3], **options, times=times)


def test_times_are_kept():
    robot, poses, options = stiff_quadruped()
    traj = tiso.solve_trajectory(robot, poses[:3], **options, times=[0, 0.5, 2])
    np.testing.assert_array_equal(traj.times, [0, 0.5, 2])


def test_choose_actuated_finds_a_minimal_certified_set():
    ex = tiso.load_example("spine2d-bending")
    choice = tiso.choose_actuated(ex.robot, ex.poses, **ex.options)
    assert choice.solution.success
    assert set(choice.passive) | set(choice.actuated) == set(ex.robot.cable_names)
    assert 0 < len(choice.passive) < ex.robot.num_cables
    assert choice.solution.passive == choice.passive
    # checked by solving: the set holds the motion, certified, and in statics
    again = tiso.solve_trajectory(
        ex.robot, ex.poses, **ex.options, passive=list(choice.passive)
    )
    assert again.success
    report = tiso.verify_solution(ex.robot, ex.poses, again.rest_lengths)
    assert all(c.held for c in report.poses)
    # minimal: every cable it left actuated was tried and refused
    refused = {n for n, kept in choice.tried if not kept}
    assert refused == set(choice.actuated)


def test_choose_actuated_bad_input():
    ex = tiso.load_example("spine2d-bending")
    with pytest.raises(tiso.ModelError, match="`candidates` names no cable 'XX'"):
        tiso.choose_actuated(ex.robot, ex.poses, candidates=["XX"], **ex.options)
    with pytest.raises(tiso.ModelError, match="give `candidates`"):
        tiso.choose_actuated(ex.robot, ex.poses, passive=["HB1"], **ex.options)


def test_choose_actuated_pattern_passes_over_cables_without_stiffness():
    import dataclasses

    ex = tiso.load_example("spine2d-bending")
    cables = [
        dataclasses.replace(c, stiffness=None) if c.name == "HB1" else c
        for c in ex.robot.cables
    ]
    robot = dataclasses.replace(ex.robot, cables=cables)
    poses = ex.poses[:3]
    options = {"objective": "2-norm", "min_force_density": 0.5}
    # named, it is an error; matched by a pattern, it is left actuated
    with pytest.raises(
        tiso.StiffnessError,
        match="a passive cable needs a stiffness, and 'HB1' has none",
    ):
        tiso.choose_actuated(robot, poses, candidates=["HB1", "HB2"], **options)
    choice = tiso.choose_actuated(robot, poses, candidates=["HB*"], **options)
    tried = [n for n, _ in choice.tried]
    assert "HB1" not in tried and "HB1" in choice.actuated
    assert set(tried) == {n for n in robot.cable_names if n.startswith("HB")} - {"HB1"}


def test_cli_check_with_passive_cables(capsys):
    from tiso.cli import EXIT_POSES_FAILED, main

    assert main(["check", "spine2d-bending", "--passive", "SB1,HT2"]) == 0
    out = capsys.readouterr().out
    assert "passive cables (one rest length each for all 20 poses): 2: SB1, HT2" in out
    assert "the motion can be held with them: yes" in out
    rc = main(
        ["check", "spine2d-bending", "--passive", "SB1,HT2,HB1", "--passive", "HB2,HB3"]
    )
    assert rc == EXIT_POSES_FAILED
    out = capsys.readouterr().out
    assert (
        "the motion can be held with them: NO: the motion cannot be held with 5" in out
    )
    assert main(["check", "spine2d-bending", "--passive", ""]) == 0  # (none)
    assert "passive cables" not in capsys.readouterr().out


def test_cli_choose_actuated(capsys):
    from tiso.cli import main

    assert main(["choose-actuated", "spine2d-bending"]) == 0
    out = capsys.readouterr().out
    assert "cables actuated" in out and "greedy heuristic" in out
    assert "--passive SB1," in out


def test_cli_choose_actuated_of_one_pose_names_no_motor(tmp_path, capsys):
    """One pose: every cable can keep its rest length, and the line of the
    actuated cables says so instead of standing empty."""
    import dataclasses

    from tiso.cli import main

    ex = tiso.load_example("spine2d-bending")
    one = dataclasses.replace(ex, poses=ex.poses[:1], times=None)
    path = tiso.save(one, tmp_path / "one.toml")
    assert main(["choose-actuated", str(path)]) == 0
    out = capsys.readouterr().out
    assert "  actuated: none (" in out and "0 of " in out


def test_cli_gives_a_stiffness_where_the_robot_has_none(capsys):
    """quadruped-bending and spine3d-single have no stiffness: --passive and
    choose-actuated say to give one with --stiffness, and with it they run."""
    from tiso.cli import main

    assert main(["check", "quadruped-bending", "--passive", "SRB1"]) == 1
    err = capsys.readouterr().err
    assert (
        "a passive cable needs a stiffness, and 'SRB1' has none (give it one with"
        " --stiffness N/m, e.g. 1000)" in err
    )
    assert main(["choose-actuated", "spine3d-single"]) == 1
    err = capsys.readouterr().err
    assert "a passive cable needs a stiffness, and no cable has one (give them" in err
    assert "--stiffness N/m" in err
    line = ["check", "spine3d-single", "--passive", "HB1", "--stiffness", "5 lbf/in"]
    assert main(line) == 0  # (one pose: a passive cable is any rest length)
    assert "tensions within the bounds exist at this pose: yes" in (
        capsys.readouterr().out
    )
    line = ["choose-actuated", "spine3d-single", "--candidates", "HB1,HT1"]
    assert main([*line, "--stiffness", "5 lbf/in"]) == 0
    out = capsys.readouterr().out
    assert "cables actuated" in out
    # the command it suggests runs as written (with the stiffness)
    suggested = out.split("try it with `tiso ")[1].split("`")[0]
    assert suggested.endswith(" --stiffness '5 lbf/in'")
    import shlex

    assert main(shlex.split(suggested)) == 0
    # a pattern that matches only cables without a stiffness says so too
    assert main(["choose-actuated", "spine3d-single", "--candidates", "H*"]) == 1
    assert "--stiffness N/m" in capsys.readouterr().err


def test_cli_candidates_by_pattern_pass_over_cables_without_stiffness(tmp_path, capsys):
    import dataclasses

    from tiso.cli import main

    ex = tiso.load_example("spine2d-bending")
    cables = [
        dataclasses.replace(c, stiffness=None) if c.name == "HB1" else c
        for c in ex.robot.cables
    ]
    mixed = dataclasses.replace(
        ex,
        robot=dataclasses.replace(ex.robot, cables=cables),
        poses=ex.poses[:3],
        options={"objective": "2-norm", "min_force_density": 0.5},
    )
    path = tiso.save(mixed, tmp_path / "mixed.toml")
    assert main(["choose-actuated", str(path), "--candidates", "HB*"]) == 0
    assert "HB1" in capsys.readouterr().out.splitlines()[1]  # (left actuated)
    assert main(["choose-actuated", str(path), "--candidates", "HB1,HB2"]) == 1
    err = capsys.readouterr().err
    assert err.startswith("tiso: error: a passive cable needs a stiffness, and 'HB1'")
    assert (
        "'HB1' has none (give it one with --stiffness N/m, e.g. 1000, or leave it"
        " out of the candidates)" in err
    )
    # an empty --candidates names the option, not the Python argument
    assert main(["choose-actuated", str(path), "--candidates", ""]) == 1
    assert "error: --candidates is empty: give one or more cable names" in (
        capsys.readouterr().err
    )


def test_passive_rest_lengths_and_actuated_inputs_hold_the_motion_in_mujoco():
    pytest.importorskip("mujoco")
    from tiso.mjcf import play_mujoco

    ex = tiso.load_example("spine2d-bending")
    passive = ["SB1", "HT2", "HT3", "HT4"]
    traj = tiso.solve_trajectory(ex.robot, ex.poses, **ex.options, passive=passive)
    assert traj.success
    every = [0, 10, 19]  # (the rest lengths are the whole motion's)
    played = play_mujoco(ex.robot, ex.poses[every], traj.rest_lengths[every])
    assert played.held()
    assert played.translation_error.max() < 1e-5  # m (MuJoCo's soft constraints)
    held = [ex.robot.cable_names.index(n) for n in passive]
    assert np.all(traj.rest_lengths[every][:, held] == traj.rest_lengths[0, held])


def test_the_passive_quadruped_example_file(capsys):
    from pathlib import Path

    from tiso.cli import main

    path = (
        Path(__file__).resolve().parent.parent / "examples" / "quadruped-passive.toml"
    )
    ex = tiso.load(path)
    assert int(ex.robot.passive.sum()) == 16
    traj = tiso.solve_trajectory(ex.robot, ex.poses, **ex.options)
    assert traj.success and len(traj.passive) == 16
    # a pattern picks the cables: all 16 saddle cables passive
    assert main(["check", str(path), "--passive", "S*"]) == 0
    assert "16: SRB1, SRT1, SLB1, SLT1" in capsys.readouterr().out
    assert main(["check", str(path), "--passive", "X*"]) == 1
    assert "--passive names no cable 'X*'" in capsys.readouterr().err
    # the same patterns in Python (one matcher for both)
    saddle = [n for n in ex.robot.cable_names if n.startswith("S")]
    pattern = tiso.solve_trajectory(
        ex.robot, ex.poses[:3], **ex.options, passive=["S*"]
    )
    named = tiso.solve_trajectory(ex.robot, ex.poses[:3], **ex.options, passive=saddle)
    assert pattern.passive == named.passive == tuple(saddle) and len(saddle) == 16
    np.testing.assert_array_equal(pattern.rest_lengths, named.rest_lengths)
    with pytest.raises(tiso.ModelError, match="`passive` names no cable 'X\\*'"):
        tiso.solve_trajectory(ex.robot, ex.poses[:3], **ex.options, passive=["X*"])


def test_results_json_names_the_passive_rest_lengths(tmp_path):
    import json

    robot, poses, options = stiff_quadruped()
    traj = tiso.solve_trajectory(
        robot, poses[:4], **options, passive=["SRB1", "SLT2"], times=[0, 1, 2, 3]
    )
    from tiso.io import write_results

    write_results(tmp_path, robot, traj)
    data = json.loads((tmp_path / "results.json").read_text())
    i = robot.cable_names.index("SLT2")
    assert data["passive"] == {
        "SRB1": traj.rest_lengths[0, robot.cable_names.index("SRB1")],
        "SLT2": traj.rest_lengths[0, i],
    }
    assert data["times"] == [0, 1, 2, 3] and data["units"]["times"] == "s"
    with np.load(tmp_path / "results.npz") as npz:  # (the NPZ names them too)
        assert list(npz["passive"]) == ["SRB1", "SLT2"]
    write_results(
        tmp_path / "none", robot, tiso.solve_trajectory(robot, poses[:2], **options)
    )
    with np.load(tmp_path / "none" / "results.npz") as npz:
        assert npz["passive"].shape == (0,)


def test_crossed_rest_length_bounds_are_infeasible_not_certified():
    # HT2's bounds leave its one rest length a range of -eps (crossed): a
    # clipped answer would break one bound by eps; the certificate refuses it
    ex = tiso.load_example("spine2d-bending")
    r, o, i = ex.robot, dict(ex.options), ex.robot.cable_names.index("HT2")
    base = tiso.solve_trajectory(r, ex.poses, **o, passive=["HT2"])
    u = base.rest_lengths[0, i]
    ell = base.cable_lengths[:, i]
    kappa = r.stiffness[i]
    for eps in (1e-11, 1e-9):
        fmax = np.full(r.num_cables, np.inf)
        fmax[i] = kappa * (ell.max() - u * (1 + eps / 2))
        c = np.full(r.num_cables, o["min_force_density"])
        c[i] = kappa * (1 - u * (1 - eps / 2) / ell.min())
        opts = {**o, "max_tension": fmax, "min_force_density": c}
        tr = tiso.solve_trajectory(r, ex.poses, **opts, passive=["HT2"])
        assert set(tr.status) == {"infeasible"}, eps
        assert "'HT2'" in tr.messages[0]


def test_a_pose_that_cannot_be_formulated_fails_the_motion():
    ex = tiso.load_example("spine2d-bending")
    n, d = ex.robot.num_nodes, ex.robot.dimension
    e = np.zeros((n, d))
    e[-1, 1] = e[-2, 1] = 1.7e308  # (forces that overflow)
    tr = tiso.solve_trajectory(
        ex.robot, ex.poses[:3], **ex.options, passive=["SB1"], external_forces=e
    )
    assert not tr.success and set(tr.status) == {"invalid"}
    assert np.isnan(tr.force_densities).all()


def test_check_with_no_passive_cables_overrides_the_robots():
    ex = tiso.load_example("spine2d-bending")
    cables = [dataclasses.replace(c, passive=c.name == "HB1") for c in ex.robot.cables]
    ex2 = dataclasses.replace(ex, robot=dataclasses.replace(ex.robot, cables=cables))
    assert not tiso.check_robot(ex2).holds  # (HB1 passive cannot hold it)
    report = tiso.check_robot(ex2, passive=[])
    assert report.holds and report.passive == ()


def test_motor_commands_leave_out_cables_passive_for_the_solve():
    ex = tiso.load_example("spine2d-hardware")
    traj = tiso.solve_trajectory(ex.robot, ex.poses, **ex.options, passive=["SB"])
    cmd = tiso.motor_commands(ex.robot, traj, ex.calibration_lengths)
    assert cmd.cable_names == ("HB", "HT", "ST")


def test_choose_actuated_without_stiffness_says_so():
    ex = tiso.load_example("quadruped-bending")  # (no stiffness)
    with pytest.raises(tiso.ModelError, match="needs a stiffness"):
        tiso.choose_actuated(ex.robot, ex.poses, **ex.options)
    ex = tiso.load_example("spine2d-bending")
    with pytest.raises(tiso.ModelError, match="list of cable names"):
        tiso.choose_actuated(ex.robot, ex.poses, candidates="HB1", **ex.options)


def test_cli_pose_with_passive_cables_is_refused(capsys):
    from pathlib import Path

    from tiso.cli import main

    path = (
        Path(__file__).resolve().parent.parent / "examples" / "quadruped-passive.toml"
    )
    assert main(["solve", str(path), "--pose", "5"]) == 1
    assert "the motion is one problem" in capsys.readouterr().err
    assert main(["check", "spine2d-bending", "--passive", "SB1", "--pose", "3"]) == 1
    assert "without --pose" in capsys.readouterr().err


def test_passive_motions_warn_of_reactions_that_are_not_unique():
    ex = tiso.load_example("spine2d-single")  # (two pinned nodes: not unique)
    poses = np.repeat(ex.poses, 2, axis=0)
    with pytest.warns(tiso.ReactionsNotUniqueWarning, match="not unique in 2 poses"):
        traj = tiso.solve_trajectory(ex.robot, poses, **ex.options, passive=["HB1"])
    assert traj.success


def motored_quadruped(
    kappa: float, max_torque: float
) -> tuple[tiso.Robot, np.ndarray, list[str]]:
    """stiff_quadruped(kappa) with its saddle cables passive (returned) and
    the others on motors of max_torque N m (gear ratio 2, spool radius
    0.01 m: max_torque x 200 N)."""
    robot, poses, _ = stiff_quadruped(kappa)
    motor = tiso.Actuator(spool_radius=0.01, gear_ratio=2.0, max_torque=max_torque)
    held = sorted(saddles(robot))
    cables = [
        c if c.name in held else dataclasses.replace(c, actuator=motor)
        for c in robot.cables
    ]
    return dataclasses.replace(robot, cables=cables), poses, held


def test_an_infeasible_motion_names_the_motors_whose_torque_limits_bind():
    # the case above, with the 14 N limit coming from the actuated cables'
    # motors (0.07 N m x 2 / 0.01 m) instead of max_tension
    robot, poses, held = motored_quadruped(1000.0, max_torque=0.07)
    traj = tiso.solve_trajectory(
        robot, poses, objective="2-norm", min_force_density=25.0, passive=held
    )
    assert set(traj.status) == {"infeasible"}
    msg = traj.messages[0]
    assert "the motor's torque limit for 'HB1', 'HB2'," in msg
    assert ": each max_torque 0.07 N m x gear ratio 2 / spool radius 0.01 m" in msg
    assert "= 14 N" in msg
    assert "beyond their upper limit (the tension limit)" in msg


def test_an_infeasible_motion_bound_by_rest_lengths_does_not_blame_the_motors():
    # soft cables (100 N/m) whose rest lengths >= 0 bind, on motors whose
    # torque limit (10 N m x 2 / 0.01 m = 2000 N) is far above that bound:
    # the message named the motors' torque limit as the limit that binds
    robot, poses, held = motored_quadruped(100.0, max_torque=10.0)
    traj = tiso.solve_trajectory(
        robot, poses, objective="2-norm", min_force_density=25.0,
        min_rest_length=0.0, passive=held,
    )  # fmt: skip
    assert set(traj.status) == {"infeasible"}
    msg = traj.messages[0]
    assert "beyond their upper limit (the minimum rest length)" in msg
    assert "'HB2' by up to" in msg and "torque limit" not in msg


def test_a_cable_name_is_taken_as_itself_before_as_a_pattern():
    from tiso.model import cable_indices

    names = ["c[1]", "c1", "HB1", "HB2"]
    assert cable_indices(names, ["c[1]"], "`x`") == [0]  # (the name, not c1)
    assert cable_indices(names, ["c[1]*"], "`x`") == [1]  # (a pattern: c1)
    assert cable_indices(names, ["HB2", "HB?", "HB1"], "`x`") == [3, 2]
    with pytest.raises(
        tiso.ModelError,
        match=r"`x` names no cable 'Z\*' \(the cables: 'c\[1\]', 'c1', 'HB1', 'HB2'\)$",
    ):
        cable_indices(names, ["Z*"], "`x`")
    many = [f"k{i}" for i in range(12)]
    with pytest.raises(tiso.ModelError, match=r"'k6', 'k7' and 4 more\)$"):
        cable_indices(many, ["Z*"], "`x`")


def test_review_fixes_for_stiffness_messages(tmp_path, capsys):
    """An empty candidate list says so (not "needs a stiffness, and  have
    none"); a one-pose `check --passive` asks for a stiffness as a motion
    does; verify FILE --stiffness solves the file with it (no hint to give
    what was given)."""
    import dataclasses

    from tiso.cli import main

    ex = tiso.load_example("spine2d-single")
    with pytest.raises(tiso.ModelError, match="`candidates` names no cable"):
        tiso.choose_actuated(ex.robot, ex.poses, candidates=[], **ex.options)
    # check_robot's passive names are checked before their stiffness
    bend = tiso.load_example("spine2d-bending")
    with pytest.raises(tiso.ModelError, match="`passive` names no cable 'nope'"):
        tiso.check_robot(bend, passive=["nope"])
    with pytest.raises(
        tiso.ModelError, match="`passive` must be a list of cable names"
    ):
        tiso.check_robot(bend, passive="HB1")
    assert main(["check", "quadruped-lattice", "--passive", "HB*"]) == 1
    err = capsys.readouterr().err
    assert "a passive cable needs a stiffness, and 'HB1', 'HB2'" in err
    assert "--stiffness N/m" in err
    assert (
        main(["check", "quadruped-lattice", "--passive", "HB*", "--stiffness", "1000"])
        == 0
    )
    capsys.readouterr()
    bend = tiso.load_example("spine2d-bending")
    cables = [
        dataclasses.replace(c, stiffness=None, min_rest_length=None)
        for c in bend.robot.cables
    ]
    bare = dataclasses.replace(
        bend, robot=dataclasses.replace(bend.robot, cables=cables), poses=bend.poses[:2]
    )
    path = tiso.save(bare, tmp_path / "bare.toml")
    assert main(["verify", str(path), "--pose", "0"]) == 1
    assert "give them one with --stiffness N/m" in capsys.readouterr().err
    assert main(["verify", str(path), "--pose", "0", "--stiffness", "1000"]) == 0
    assert "--stiffness N/m" not in capsys.readouterr().err
