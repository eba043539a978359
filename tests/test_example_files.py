"""The hand-written robot files in examples/ reproduce the nine built-in examples exactly.

Each ``examples/<name>.toml`` must load (``tiso.load``) to the same model as
``tiso.load_example(name)``: the same bodies, nodes, coordinates, bars,
masses, cables, supports and gravity (compared canonically through
``robot_to_dict``, which holds every number), the same poses and
calibration pose to 1e-15, the same solve options, and hence the same
results. The files must also validate against the schema and survive a
save/load round trip.
"""

from __future__ import annotations

import tomllib
import warnings
from pathlib import Path

import jsonschema
import numpy as np
import pytest

import tiso
from tiso.files import robot_schema, robot_to_dict

EXAMPLES_DIR = Path(__file__).resolve().parent.parent / "examples"
NAMES = tiso.EXAMPLE_NAMES


def path_of(name: str) -> Path:
    return EXAMPLES_DIR / f"{name}.toml"


def assert_same_options(a: dict, b: dict) -> None:
    assert a.keys() == b.keys()
    for key in a:
        if isinstance(b[key], str):
            assert a[key] == b[key], key
        else:
            np.testing.assert_array_equal(
                np.asarray(a[key]), np.asarray(b[key]), err_msg=key
            )


def assert_same_example(
    got: tiso.Example, want: tiso.Example, *, exact: bool = True
) -> None:
    """Model, poses, calibration and options equal."""
    assert robot_to_dict(got.robot) == robot_to_dict(want.robot)
    r, s = got.robot, want.robot
    # belt and braces: the derived arrays too
    assert r.node_names == s.node_names and r.cable_names == s.cable_names
    assert [b.anchored for b in r.bodies] == [b.anchored for b in s.bodies]
    for a, b in zip(r.bodies, s.bodies, strict=True):
        assert a.name == b.name and a.node_names == b.node_names and a.bars == b.bars
        np.testing.assert_array_equal(a.local_coordinates, b.local_coordinates)
        np.testing.assert_array_equal(a.node_masses, b.node_masses)
    for name in (
        "cable_nodes",
        "bar_nodes",
        "node_masses",
        "free_nodes",
        "load_vectors",
        "pinned_nodes",
        "gravity_vector",
    ):
        np.testing.assert_array_equal(getattr(r, name), getattr(s, name), err_msg=name)
    np.testing.assert_array_equal(r.stiffness, s.stiffness)  # NaN == NaN here
    assert r.reaction_groups == s.reaction_groups and r.frictionless == s.frictionless
    assert r.gravity == s.gravity and r.name == s.name
    # poses
    assert got.poses.shape == want.poses.shape
    if exact:
        np.testing.assert_array_equal(got.poses, want.poses)
    np.testing.assert_allclose(got.poses, want.poses, rtol=0, atol=1e-15)
    # calibration pose (the hardware rig only)
    if want.calibration_pose is None:
        assert got.calibration_pose is None
    else:
        assert got.calibration_pose is not None
        np.testing.assert_allclose(
            got.calibration_pose, want.calibration_pose, rtol=0, atol=1e-15
        )
    # timing (the hardware rig only)
    if want.times is None:
        assert got.times is None
    else:
        np.testing.assert_array_equal(got.times, want.times)
    assert_same_options(got.options, want.options)


def test_a_file_per_example():
    # examples/ may hold other robots too; each built-in example has its file
    assert {p.stem for p in EXAMPLES_DIR.glob("*.toml")} >= set(NAMES)


@pytest.mark.parametrize("name", NAMES)
def test_file_is_the_builtin_example(name):
    got = tiso.load(path_of(name))
    want = tiso.load_example(name)
    assert got.name == want.name == name
    assert got.summary == want.summary
    assert_same_example(got, want)
    assert got.num_poses == want.num_poses


@pytest.mark.parametrize("name", NAMES)
def test_file_solves_like_the_builtin_example(name):
    got = tiso.load(path_of(name))
    want = tiso.load_example(name)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", tiso.ReactionsNotUniqueWarning)
        a = got.solve()
        b = want.solve()
    assert a.success and b.success
    assert a.cable_names == b.cable_names
    assert a.status == b.status
    np.testing.assert_allclose(a.force_densities, b.force_densities, rtol=1e-12, atol=0)
    np.testing.assert_allclose(a.tensions, b.tensions, rtol=1e-12, atol=0)
    np.testing.assert_array_equal(a.cable_lengths, b.cable_lengths)
    np.testing.assert_allclose(
        a.rest_lengths, b.rest_lengths, rtol=1e-12, atol=0, equal_nan=True
    )
    if want.calibration_pose is not None:
        np.testing.assert_array_equal(got.calibration_lengths, want.calibration_lengths)


@pytest.mark.parametrize("name", NAMES)
def test_file_validates_against_schema(name):
    doc = tomllib.loads(path_of(name).read_text(encoding="utf-8"))
    jsonschema.Draft202012Validator(robot_schema()).validate(doc)
    assert doc["tiso"] == 1 and doc["name"] == name and doc["description"]


@pytest.mark.parametrize("suffix", [".toml", ".json"])
@pytest.mark.parametrize("name", NAMES)
def test_file_round_trips_through_save(name, suffix, tmp_path):
    first = tiso.load(path_of(name))
    out = tmp_path / f"{name}{suffix}"
    tiso.save(first, out)
    again = tiso.load(out)
    assert again.name == first.name and again.summary == first.summary
    assert_same_example(again, first)


def test_like_with_its_own_masses(tmp_path):
    """A body copied with `like` may give its own mass form instead of the copied one."""
    path = tmp_path / "like.toml"
    path.write_text(
        'tiso = 1\n[[bodies]]\nname = "a"\nanchored = true\nmass = 1.0\n'
        "nodes = { p = [0, 0], q = [1, 0] }\n"
        '[[bodies]]\nname = "b"\nlike = "a"\nmasses = { p = 2.0 }\n'
        '[[bodies]]\nname = "c"\nlike = "a"\n'
        '[[cables]]\nname = "c1"\nfrom = "a.p"\nto = "b.q"\n'
    )
    robot = tiso.load(path).robot
    assert list(robot.bodies[1].node_masses) == [2.0, 0.0]
    assert list(robot.bodies[2].node_masses) == [0.5, 0.5]
