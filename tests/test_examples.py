"""The nine built-in examples give the original's results quoted in EXAMPLES.md.

Four of them are also checked in full against reference files in
test_reference.py; the values here are the ones the original's documentation
states (rounded as printed there).
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import tiso


@pytest.fixture(scope="module")
def solved():
    out = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", tiso.ReactionsNotUniqueWarning)
        for ex in tiso.list_examples():
            out[ex.name] = (ex, ex.solve())
    return out


def test_names_and_order():
    assert [e.name for e in tiso.list_examples()] == [
        "spine2d-single",
        "spine2d-bending",
        "spine2d-hardware",
        "spine3d-single",
        "spine3d-straight",
        "quadruped-lattice",
        "quadruped-bending",
        "particle-box",
        "particle-fourcable",
    ]


@pytest.mark.parametrize(
    "name, n, s, r, b, T",
    [
        ("spine2d-single", 8, 4, 6, 2, 1),
        ("spine2d-bending", 20, 16, 15, 4, 20),
        ("spine2d-hardware", 7, 4, 5, 1, 50),
        ("spine3d-single", 10, 8, 8, 1, 1),
        ("spine3d-straight", 25, 32, 20, 4, 1),
        ("quadruped-lattice", 37, 32, 32, 5, 1),
        ("quadruped-bending", 37, 32, 32, 5, 20),
        ("particle-box", 9, 8, 0, 1, 1),
        ("particle-fourcable", 5, 4, 0, 1, 1),
    ],
)
def test_sizes(solved, name, n, s, r, b, T):
    ex, traj = solved[name]
    robot = ex.robot
    assert (
        robot.num_nodes,
        robot.num_cables,
        robot.num_bars,
        robot.free_bodies.size,
    ) == (n, s, r, b)
    assert ex.num_poses == T and traj.success
    assert max(traj.equilibrium_residuals) < 1e-9


def test_spine2d_single(solved):
    _, traj = solved["spine2d-single"]
    np.testing.assert_allclose(
        traj.force_densities[0], [4.149565, 12.115363, 48.294783, 0.5], atol=1e-6
    )
    np.testing.assert_allclose(
        traj.tensions[0], [0.632394, 1.846381, 5.485913, 0.056796], atol=1e-6
    )
    np.testing.assert_allclose(
        traj.cable_lengths[0], [0.1524, 0.1524, 0.113592, 0.113592], atol=1e-6
    )
    # it equals the last cable set of the bending spine at t = 1
    _, bend = solved["spine2d-bending"]
    np.testing.assert_allclose(
        traj.force_densities[0], bend.force_densities[0, 12:], rtol=1e-7
    )


def test_spine2d_bending(solved):
    ex, traj = solved["spine2d-bending"]
    for t in range(20):
        at_c = [
            i for i, a in enumerate(traj.active_bounds[t]) if a == "min_force_density"
        ]
        assert at_c == [0, 4, 8, 15]  # HB of sets 1-3 and ST of set 4
        assert "min_rest_length" not in traj.active_bounds[t]
    t, i = np.unravel_index(np.argmax(traj.tensions), traj.tensions.shape)
    assert (t, ex.robot.cable_names[i]) == (0, "SB1")
    assert traj.tensions[t, i] == pytest.approx(65.32, abs=5e-3)
    assert traj.rest_lengths.min() == pytest.approx(0.0282, abs=5e-5)
    assert traj.rest_lengths.max() == pytest.approx(0.1682, abs=5e-5)
    slack = (ex.robot.stiffness * (traj.cable_lengths - 0.01) - traj.tensions).min()
    assert slack == pytest.approx(15.2, abs=0.05)


def test_spine2d_hardware(solved):
    ex, traj = solved["spine2d-hardware"]
    np.testing.assert_allclose(
        traj.force_densities[0], [6.243, 14.148, 42.255, 0.5], atol=5e-4
    )
    np.testing.assert_allclose(
        traj.tensions[0], [0.888, 3.672, 7.718, 0.067], atol=5e-4
    )
    np.testing.assert_allclose(
        traj.force_densities[-1], [0.5, 18.980, 83.445, 33.144], atol=5e-4
    )
    np.testing.assert_allclose(
        traj.tensions[-1], [0.130, 2.700, 11.214, 6.054], atol=5e-4
    )
    np.testing.assert_allclose(
        ex.calibration_lengths, [0.24980, 0.24981, 0.1524, 0.1524], atol=5e-6
    )
    retract = (
        traj.retractions(ex.calibration_lengths) * 100
    )  # cm, as the original prints
    np.testing.assert_allclose(retract[0], [10.870, -0.534, -2.852, 1.803], atol=5e-4)
    np.testing.assert_allclose(retract[-1], [-0.941, 11.077, 2.054, -2.889], atol=5e-4)
    offset = np.array([0.060002, 0.060002, 0.049652, 0.049652])
    assert (traj.rest_lengths - offset).min() == pytest.approx(0.0790, abs=5e-5)
    assert (
        ex.robot.stiffness * (traj.cable_lengths - 0.05) - traj.tensions
    ).min() == pytest.approx(74.7, abs=0.05)


def test_spine3d(solved):
    _, traj = solved["spine3d-single"]
    np.testing.assert_allclose(
        traj.force_densities[0],
        [1.977833, 1.323833, 1.650833, 1.650833, 1.481, 0.5, 1.481, 0.5],
        atol=1e-6,
    )
    np.testing.assert_allclose(
        traj.cable_lengths[0], [0.375] * 4 + [0.943729] * 4, atol=1e-6
    )
    _, straight = solved["spine3d-straight"]
    np.testing.assert_allclose(
        straight.force_densities[0, :8],
        [3.692, 12.848, 8.27, 8.27, 6.924, 3, 6.924, 3],
        atol=5e-4,
    )


def test_quadruped(solved):
    ex, traj = solved["quadruped-bending"]
    X = traj.node_coordinates[0]
    assert X[:, 0].max() - X[:, 0].min() == pytest.approx(0.947, abs=5e-4)
    loads = traj.solutions[0].problem.loads
    np.testing.assert_allclose(
        loads[ex.robot.pinned_nodes, 2], 7.338 * 9.81 / 4 - 0.0, rtol=1e-12
    )
    F = traj.tensions
    assert F[0].sum() == pytest.approx(175.9, abs=0.05)
    assert F[-1].sum() == pytest.approx(328.6, abs=0.05)
    names = np.array(ex.robot.cable_names)
    hb = np.char.startswith(names, "HB")
    ht = np.char.startswith(names, "HT")
    assert all(a == "min_force_density" for a in np.array(traj.active_bounds[0])[hb])
    assert F[0, hb] == pytest.approx(3.3, abs=0.05)
    assert (F[0, ht].min(), F[0, ht].max()) == pytest.approx((4.9, 6.7), abs=0.05)
    assert (F[-1, hb].min(), F[-1, hb].max()) == pytest.approx((18.5, 20.4), abs=0.05)
    assert all(a == "min_force_density" for a in np.array(traj.active_bounds[-1])[ht])
    lat, ltraj = solved["quadruped-lattice"]
    for prefix in ("HT", "HR", "HL"):
        np.testing.assert_allclose(
            ltraj.force_densities[0, np.char.startswith(names, prefix)],
            200.0,
            rtol=1e-9,
        )


def test_particles(solved):
    _, box = solved["particle-box"]
    np.testing.assert_allclose(
        box.force_densities[0], [20.76, 211.24, 28, 12, 12, 12, 12, 12], atol=5e-3
    )
    np.testing.assert_allclose(
        box.tensions[0],
        [15.431, 82.492, 24.289, 12.883, 13.430, 11.080, 14.462, 16.333],
        atol=5e-4,
    )
    _, four = solved["particle-fourcable"]
    np.testing.assert_allclose(
        four.force_densities[0], [42.799583, 1, 4.379958, 21.899792], atol=1e-6
    )
    np.testing.assert_allclose(
        four.tensions[0], [9.327953, 0.295804, 1.563958, 6.478046], atol=1e-6
    )
    np.testing.assert_allclose(
        four.rest_lengths[0], [0.186852, 0.292846, 0.346645, 0.277295], atol=1e-6
    )


def test_examples_are_frozen():
    ex = tiso.load_example("spine2d-bending")
    with pytest.raises(ValueError):
        ex.poses[0, 0, 0] = 1.0
