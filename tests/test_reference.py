"""tiso reproduces the original's reference outputs, through both APIs."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import tiso
from conftest import REFERENCE_EXAMPLES, load_reference

RTOL = 1e-6


def assert_close(actual, expected, what):
    actual, expected = np.asarray(actual, float), np.asarray(expected, float)
    assert actual.shape == expected.shape, what
    scale = np.maximum(np.abs(expected), 1e-3 * np.abs(expected).max())
    err = np.max(np.abs(actual - expected) / scale)
    assert err <= RTOL, f"{what}: max relative error {err:.3g}"


def stacked(ref, key):
    return np.array([p[key] for p in ref["poses"]])


@pytest.fixture(params=list(REFERENCE_EXAMPLES), ids=list(REFERENCE_EXAMPLES.values()))
def case(request):
    ref = load_reference(request.param)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", tiso.ReactionsNotUniqueWarning)
        ex = tiso.load_example(REFERENCE_EXAMPLES[request.param])
        traj = ex.solve()
    return ref, ex, traj


def test_object_api_reproduces_reference(case):
    ref, ex, traj = case
    assert traj.success
    assert traj.num_poses == ref["num_poses"]
    assert_close(traj.force_densities, stacked(ref, "qOpt"), "force densities")
    assert_close(traj.tensions, stacked(ref, "fOpt"), "tensions")
    assert_close(traj.cable_lengths, stacked(ref, "cable_lengths"), "cable lengths")
    if "restLength_u" in ref["poses"][0]:
        assert_close(traj.rest_lengths, stacked(ref, "restLength_u"), "rest lengths")


def test_node_coordinates_match_reference(case):
    ref, ex, traj = case
    axes = ["x", "y", "z"][: ex.robot.dimension]
    X = np.stack([stacked(ref, a) for a in axes], axis=-1)
    np.testing.assert_allclose(traj.node_coordinates, X, atol=1e-12)


def test_paper_matrices_match_reference(case):
    """A_b and p_b by the paper's products, moments about the origin."""
    ref, ex, traj = case
    if ref["core_function"] == "invkin_core_3d_anchorless":
        pytest.skip("the original solves the particles with its nodal method (no A_b)")
    for t, pose in enumerate(ex.poses):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", tiso.ReactionsNotUniqueWarning)
            M = tiso.statics_matrices(ex.robot, pose)
        np.testing.assert_allclose(M.A_b, ref["poses"][t]["Ab"], atol=1e-12)
        np.testing.assert_allclose(M.p_b, ref["poses"][t]["pb"], atol=1e-12)
        np.testing.assert_allclose(M.p, ref["poses"][t]["p"], atol=1e-12)
        np.testing.assert_array_equal(M.C, ref["C"])


def test_active_bounds_match_reference(case):
    ref, ex, traj = case
    for t, p in enumerate(ref["poses"]):
        s = ex.robot.num_cables
        rows = np.array(p["active_inequality_rows_1based"], dtype=int) - 1
        # A_ineq is [L; -I] with rest-length rows, else -I
        offset = s if np.shape(p["A_ineq"])[0] == 2 * s else 0
        lower = sorted(int(r - offset) for r in rows if r >= offset)
        upper = sorted(int(r) for r in rows if r < offset)
        got_lower = [
            i for i, a in enumerate(traj.active_bounds[t]) if a == "min_force_density"
        ]
        got_upper = [
            i for i, a in enumerate(traj.active_bounds[t]) if a == "min_rest_length"
        ]
        assert got_lower == lower
        assert got_upper == upper


def _compat_call(ref, pose):
    C = np.array(ref["C"])
    prm = ref["parameters"]
    if ref["core_function"] == "invkin_core_3d_anchorless":
        # one free particle: a body of one node, anchors removed by w
        return tiso.compat.rbiso_3d(
            pose["x"],
            pose["y"],
            pose["z"],
            pose["px"],
            pose["py"],
            pose["pz"],
            C,
            ref["s"],
            1,
            w=ref["anchors_vec"],
            q_min=prm["q_min"],
        )
    kw = {"w": ref["w"], "q_min": prm["qMin"], "R": np.diag(pose["R_diag"])}
    if prm.get("uMin_constraint_used"):
        kw.update(kappa=prm["kappa"], u_min=prm["uMin"])
    if ref["dimension"] == 2:
        return tiso.compat.rbiso_2d(
            pose["x"], pose["y"], pose["px"], pose["py"], C, ref["s"], ref["b"], **kw
        )
    return tiso.compat.rbiso_3d(
        pose["x"],
        pose["y"],
        pose["z"],
        pose["px"],
        pose["py"],
        pose["pz"],
        C,
        ref["s"],
        ref["b"],
        **kw,
    )


@pytest.mark.parametrize("name", list(REFERENCE_EXAMPLES))
def test_compat_reproduces_reference(name):
    ref = load_reference(name)
    for pose in ref["poses"]:
        f, q, ell, Ab, pb = _compat_call(ref, pose)
        assert_close(q, pose["qOpt"], "q")
        assert_close(f, pose["fOpt"], "f")
        assert_close(ell, pose["cable_lengths"], "lengths")
        if "restLength_u" in pose:
            kappa = np.asarray(
                ref["parameters"].get("kappa", ref["parameters"].get("k")), float
            )
            assert_close(ell - f / kappa, pose["restLength_u"], "rest lengths")
        if "Ab" in pose and np.shape(pose["Ab"]) == Ab.shape:
            np.testing.assert_allclose(Ab, pose["Ab"], atol=1e-12)
            np.testing.assert_allclose(pb, pose["pb"], atol=1e-12)


def test_compat_rest_length_rows_only_with_kappa_and_u_min():
    """kappa alone adds no bound; kappa + u_min does, and can make a pose infeasible."""
    ref = load_reference("horizSpineMultiVert_2d")
    pose = ref["poses"][0]
    base = dict(w=ref["w"], q_min=0.5, R=np.diag(pose["R_diag"]))
    args = (pose["x"], pose["y"], pose["px"], pose["py"], np.array(ref["C"]), 16, 4)
    q0 = tiso.compat.rbiso_2d(*args, **base)[1]
    q1 = tiso.compat.rbiso_2d(*args, **base, kappa=ref["parameters"]["kappa"])[1]
    np.testing.assert_allclose(q0, q1, rtol=1e-12)
    with pytest.raises(tiso.InfeasibleError) as err:
        tiso.compat.rbiso_2d(
            *args, **base, kappa=ref["parameters"]["kappa"], u_min=0.15
        )
    assert err.value.kind in ("bounds", "bounds_conflict")


def test_compat_raises_where_original_reports_infeasible():
    """A statically determinate particle: q is fixed by equilibrium at 1 N/m."""
    C = np.array([[1, -1, 0], [1, 0, -1]])
    x, y = [0.0, -1.0, 1.0], [0.0, 1.0, 1.0]
    px, py = [0.0, 0.0, 0.0], [-2.0, 0.0, 0.0]
    f, q, *_ = tiso.compat.rbiso_2d(x, y, px, py, C, 2, 1, w=[1, 0, 0], q_min=0.5)
    np.testing.assert_allclose(q, [1.0, 1.0], rtol=1e-12)
    with pytest.raises(tiso.InfeasibleError, match="minimum force density") as err:
        tiso.compat.rbiso_2d(x, y, px, py, C, 2, 1, w=[1, 0, 0], q_min=5.0)
    assert err.value.kind == "min_force_density"
    assert set(err.value.cables) == {"cable 1", "cable 2"}
