"""Malformed models and arguments: each raises a tiso error that names the culprit.

Every case is its own test (or its own ``pytest.param`` with an id) and checks
both the exception class and that the message names the offending field or
argument.
"""

from __future__ import annotations

import re
from typing import Any

import numpy as np
import pytest

import tiso
from tiso import compat

NAN, INF = float("nan"), float("inf")


# --------------------------------------------------------------------------- models
# A planar frame anchored by three nodes, and a free two-node box (1 kg) held
# by four cables: two from above, two from below. At POSE every cable is
# 1.118 m long and the solve is feasible (q = [5.905, 5.905, c, c] with c = 1).
FRAME_NODES = {"a": (-1.0, 1.0), "b": (1.0, 1.0), "c": (0.0, -1.0)}
BOX_NODES = {"l": (-0.5, 0.0), "r": (0.5, 0.0)}
POSE = np.zeros((2, 3))


def frame(anchored: bool = True) -> tiso.Body:
    return tiso.Body("frame", FRAME_NODES, anchored=anchored)


def box(**kw: Any) -> tiso.Body:
    return tiso.Body("box", BOX_NODES, **{"bars": [("l", "r")], "mass": 1.0, **kw})


def cables(stiffness: float | None = 100.0) -> list[tiso.Cable]:
    ends = [
        ("left", "a", "l"),
        ("right", "b", "r"),
        ("low_l", "c", "l"),
        ("low_r", "c", "r"),
    ]
    return [
        tiso.Cable(n, f"frame.{j}", f"box.{k}", stiffness=stiffness) for n, j, k in ends
    ]


def robot(**kw: Any) -> tiso.Robot:
    return tiso.Robot([frame(), box()], cables(), **kw)


def free_robot(**kw: Any) -> tiso.Robot:
    """The same robot with no anchored body (for pinned nodes)."""
    return tiso.Robot([frame(anchored=False), box()], cables(), **kw)


def robot_3d() -> tiso.Robot:
    """A triangle held between two anchored triangles by twelve cables."""
    frame3 = tiso.Body(
        "frame",
        {
            "a": (-1.0, -1.0, 1.0),
            "b": (1.0, -1.0, 1.0),
            "c": (0.0, 1.0, 1.0),
            "d": (-1.0, -1.0, -1.0),
            "e": (1.0, -1.0, -1.0),
            "f": (0.0, 1.0, -1.0),
        },
        anchored=True,
    )
    tri = tiso.Body(
        "tri",
        {"p": (-0.5, -0.5, 0.0), "q": (0.5, -0.5, 0.0), "r": (0.0, 0.5, 0.0)},
        mass=1.0,
    )
    ends = ["ap", "bq", "cr", "dp", "eq", "fr", "aq", "br", "cp", "dr", "ep", "fq"]
    return tiso.Robot(
        [frame3, tri],
        [
            tiso.Cable(f"k{i}", f"frame.{e[0]}", f"tri.{e[1]}")
            for i, e in enumerate(ends)
        ],
    )


@pytest.fixture(scope="module")
def rob() -> tiso.Robot:
    return robot()


def test_baseline_model_solves(rob: tiso.Robot) -> None:
    sol = tiso.solve_inverse_statics(rob, POSE, min_force_density=1.0)
    np.testing.assert_allclose(sol.force_densities, [5.905, 5.905, 1.0, 1.0], rtol=1e-6)


# --------------------------------------------------------------------------- Body
def test_compat_takes_matlab_shaped_inputs(tmp_path: Any) -> None:
    """What scipy.io.loadmat gives without squeeze_me: every number a 1 x 1
    matrix, every vector n x 1, and C sparse as MATLAB keeps it."""
    import scipy.io
    import scipy.sparse as sp

    path = tmp_path / "spine.mat"
    mat = {**BASE_2D, "kappa": np.full(4, 500.0), "u_min": 0.01}
    scipy.io.savemat(path, mat)
    got = scipy.io.loadmat(path)
    assert got["s"].shape == (1, 1) and got["kappa"].shape == (1, 4)
    args = {k: got[k] for k in mat}
    args["kappa"] = args["kappa"].T  # (4 x 1, a column as MATLAB writes it)
    args["C"] = sp.csc_matrix(args["C"])
    want = compat.rbiso_2d(**{**BASE_2D, "kappa": 500.0, "u_min": 0.01})
    for a, b in zip(compat.rbiso_2d(**args), want, strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-12)
    # eta of one body as loadmat gives it, 1 x 1 (b = 1): a vector of one
    kept = int(np.sum(BASE_3D["w"]))  # (nnz(w): the one body's nodes)
    np.testing.assert_allclose(
        compat.rbiso_3d(**{**BASE_3D, "eta": np.array([[kept]])})[1],
        compat.rbiso_3d(**BASE_3D)[1],
        rtol=1e-12,
    )
    with pytest.raises(tiso.ModelError, match="`s` must be an integer"):
        compat.rbiso_2d(**{**BASE_2D, "s": np.array([[None]], dtype=object)})


def test_compat_names_pairs_of_node_numbers_given_as_c() -> None:
    pairs = np.array([[1, 4], [2, 5], [3, 4], [3, 5], [4, 5]])  # (1-based ends)
    with pytest.raises(tiso.ModelError, match="looks like pairs of node numbers"):
        compat.rbiso_2d(**{**BASE_2D, "C": pairs})


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        pytest.param(
            {"nodes": {}},
            r"body 'box': `nodes` must be a non-empty mapping",
            id="empty-body",
        ),
        pytest.param(
            {"nodes": [(0.0, 0.0)]},
            r"body 'box': `nodes` must be a non-empty mapping",
            id="nodes-not-mapping",
        ),
        pytest.param(
            {"nodes": {"l": (NAN, 0.0)}},
            r"node 'l' coordinates must be finite",
            id="node-nan",
        ),
        pytest.param(
            {"nodes": {"l": (0.0, INF)}},
            r"node 'l' coordinates must be finite",
            id="node-inf",
        ),
        pytest.param(
            {"nodes": {"l": "ab"}},
            r"node 'l' coordinates must be numbers",
            id="node-not-numbers",
        ),
        pytest.param(
            {"nodes": {"l": [[0.0, 1.0], [2.0, 3.0]]}},
            r"node 'l' coordinates must have a 1-D vector",
            id="node-2d-array",
        ),
        pytest.param(
            {"nodes": {"l": (1.0,)}},
            r"body 'box': every node needs 2 \(2D\) or 3 \(3D\) coordinates, got lengths \[1\]",
            id="node-1-coordinate",
        ),
        pytest.param(
            {"nodes": {"l": (1.0, 2.0, 3.0, 4.0)}},
            r"every node needs 2 \(2D\) or 3 \(3D\) coordinates, got lengths \[4\]",
            id="node-4-coordinates",
        ),
        pytest.param(
            {"nodes": {"l": (0.0, 0.0), "r": (1.0, 0.0, 0.0)}},
            r"body 'box': every node needs .* got lengths \[2, 3\]",
            id="nodes-mixed-2d-3d",
        ),
        pytest.param(
            {"name": "bo.x"},
            r"body name 'bo.x' must not contain '\.'",
            id="body-name-dot",
        ),
        pytest.param(
            {"name": ""}, r"body name must be a non-empty string", id="body-name-empty"
        ),
        pytest.param(
            {"name": 3},
            r"body name must be a non-empty string, got 3",
            id="body-name-not-str",
        ),
        pytest.param(
            {"nodes": {"l.1": (0.0, 0.0)}},
            r"body 'box': node name 'l.1' must not contain '\.'",
            id="node-name-dot",
        ),
        pytest.param(
            {"nodes": {"": (0.0, 0.0)}},
            r"body 'box': node name must be a non-empty string",
            id="node-name-empty",
        ),
        pytest.param(
            {"bars": [("l", "rr")]},
            r"body 'box': bars\[0\] names unknown node 'rr'; did you mean 'r'\?",
            id="bar-unknown-node",
        ),
        pytest.param(
            {"bars": [("l", "r"), ("r", "r")]},
            r"body 'box': bars\[1\] joins node 'r' to itself",
            id="bar-node-to-itself",
        ),
        pytest.param(
            {"bars": [("l", "r", "l")]},
            r"body 'box': bars\[0\] must be a pair of node names",
            id="bar-not-pair",
        ),
        pytest.param(
            {"bars": ["lr"]},
            r"body 'box': bars\[0\] must be a pair of node names, got 'lr'",
            id="bar-string",
        ),
        pytest.param(
            {"mass": 1.0, "masses": {"l": 1.0}},
            r"body 'box': give `mass` or `masses`, not both",
            id="mass-and-masses",
        ),
        pytest.param(
            {"mass": None, "masses": {"lft": 1.0}},
            r"body 'box': masses names unknown node 'lft'; did you mean 'l'",
            id="masses-unknown-node",
        ),
        pytest.param(
            {"mass": None, "masses": [1.0, 2.0]},
            r"body 'box': `masses` must map node names to kg",
            id="masses-not-mapping",
        ),
        pytest.param(
            {"mass": -1.0},
            r"body 'box': mass must be finite and ≥ 0, got -1",
            id="mass-negative",
        ),
        pytest.param({"mass": NAN}, r"body 'box': mass must be finite", id="mass-nan"),
        pytest.param({"mass": INF}, r"body 'box': mass must be finite", id="mass-inf"),
        pytest.param(
            {"mass": "heavy"},
            r"body 'box': mass must be a number, got 'heavy'",
            id="mass-not-number",
        ),
        pytest.param(
            {"mass": None, "masses": {"r": -2.0}},
            r"body 'box': mass of node 'r' must be finite and ≥ 0",
            id="masses-negative",
        ),
        pytest.param(
            {"mass": None, "masses": {"r": NAN}},
            r"body 'box': mass of node 'r' must be finite",
            id="masses-nan",
        ),
        pytest.param(
            {"bars": None},
            r"body 'box': `?bars`?",
            id="bars-none",
        ),
    ],
)
def test_body_rejects(kwargs: dict[str, Any], match: str) -> None:
    args = {"name": "box", "nodes": BOX_NODES, "mass": 1.0, **kwargs}
    with pytest.raises(tiso.ModelError, match=match):
        tiso.Body(**args)


def test_duplicate_node_names_cannot_be_expressed() -> None:
    # Nodes are a mapping, so a duplicate node name cannot reach tiso: a dict
    # literal keeps the last value. Checked here so the behaviour is on record.
    body = tiso.Body("box", dict([("l", (0.0, 0.0)), ("l", (1.0, 0.0))]))
    assert body.node_names == ("l",)


# --------------------------------------------------------------------------- Cable
@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        pytest.param(
            {"stiffness": 0.0},
            r"cable 'c': stiffness must be finite and > 0, got 0",
            id="stiffness-zero",
        ),
        pytest.param(
            {"stiffness": -5.0},
            r"cable 'c': stiffness must be finite and > 0",
            id="stiffness-negative",
        ),
        pytest.param(
            {"stiffness": NAN},
            r"cable 'c': stiffness must be finite",
            id="stiffness-nan",
        ),
        pytest.param(
            {"stiffness": INF},
            r"cable 'c': stiffness must be finite",
            id="stiffness-inf",
        ),
        pytest.param(
            {"stiffness": "stiff"},
            r"cable 'c': stiffness must be a number",
            id="stiffness-not-number",
        ),
        pytest.param(
            {"min_force_density": -1.0},
            r"cable 'c': min_force_density must be finite and ≥ 0",
            id="min-force-density-negative",
        ),
        pytest.param(
            {"min_force_density": NAN},
            r"cable 'c': min_force_density must be finite",
            id="min-force-density-nan",
        ),
        pytest.param(
            {"stiffness": 1.0, "min_rest_length": -0.1},
            r"cable 'c': min_rest_length must be finite and ≥ 0",
            id="min-rest-length-negative",
        ),
        pytest.param(
            {"min_rest_length": 0.1},
            r"min_rest_length needs a stiffness, and 'c' has none",
            id="min-rest-length-without-stiffness",
        ),
        pytest.param(
            {"max_tension": 0.0},
            r"cable 'c': max_tension must be finite and > 0, got 0",
            id="max-tension-zero",
        ),
        pytest.param(
            {"max_tension": -3.0},
            r"cable 'c': max_tension must be finite and > 0",
            id="max-tension-negative",
        ),
        pytest.param(
            {"max_tension": NAN},
            r"cable 'c': max_tension must be finite",
            id="max-tension-nan",
        ),
        pytest.param(
            {"name": "le.ft"},
            r"cable name 'le.ft' must not contain '\.'",
            id="name-dot",
        ),
        pytest.param(
            {"name": ""}, r"cable name must be a non-empty string", id="name-empty"
        ),
    ],
)
def test_cable_rejects(kwargs: dict[str, Any], match: str) -> None:
    args = {"name": "c", "start": "frame.a", "end": "box.l", **kwargs}
    with pytest.raises(tiso.ModelError, match=match):
        tiso.Cable(**args)


# --------------------------------------------------------------------------- Robot
def _extra(*extra: tiso.Cable) -> list[tiso.Cable]:
    return cables() + list(extra)


@pytest.mark.parametrize(
    ("bodies", "cable_list", "kwargs", "match"),
    [
        pytest.param(
            [],
            cables(),
            {},
            r"a robot needs at least one body, got none",
            id="no-bodies",
        ),
        pytest.param(
            [frame(), box()],
            [],
            {},
            r"a robot needs at least one cable, got none",
            id="no-cables",
        ),
        pytest.param(
            [frame(), "box"],
            cables(),
            {},
            r"bodies\[1\] must be a tiso\.Body, got str",
            id="body-not-Body",
        ),
        pytest.param(
            [frame(), box()],
            _extra(("x", "frame.a", "box.l")),
            {},
            r"cables\[4\] must be a tiso\.Cable, got tuple",
            id="cable-not-Cable",
        ),
        pytest.param(
            [frame(), tiso.Body("box", {"l": (0.0, 0.0, 0.0), "r": (1.0, 0.0, 0.0)})],
            cables(),
            {},
            r"every body must have the same dimension, got 'frame': 2D, 'box': 3D",
            id="mixed-2d-3d-bodies",
        ),
        pytest.param(
            [frame(), box(), box()],
            cables(),
            {},
            r"duplicate body name 'box'",
            id="duplicate-body",
        ),
        pytest.param(
            [frame(), box()],
            _extra(tiso.Cable("left", "frame.b", "box.l")),
            {},
            r"duplicate cable name 'left' \(at cables\[4\]\)",
            id="duplicate-cable",
        ),
        pytest.param(
            [frame(), box(anchored=True)],
            cables(),
            {},
            r"every body is anchored",
            id="every-body-anchored",
        ),
        pytest.param(
            [frame(), box()],
            _extra(tiso.Cable("inside", "box.l", "box.r")),
            {},
            r"cables\[4\] \('inside'\) joins two nodes of body 'box': a cable must join different bodies",
            id="cable-inside-free-body",
        ),
        pytest.param(
            [frame(), box()],
            _extra(tiso.Cable("inside", "frame.a", "frame.b")),
            {},
            r"cables\[4\] \('inside'\) joins two nodes of body 'frame'",
            id="cable-inside-anchored-body",
        ),
        pytest.param(
            [frame(), box()],
            _extra(tiso.Cable("self", "box.l", "box.l")),
            {},
            r"cables\[4\] \('self'\) starts and ends at the same node 'box\.l'",
            id="cable-node-to-itself",
        ),
        pytest.param(
            [frame(), box()],
            _extra(tiso.Cable("x", "frame.a", "box.lft")),
            {},
            r"cables\[4\] \('x'\)\.end: body 'box' has no node 'lft'; did you mean 'box\.l'",
            id="cable-unknown-node",
        ),
        pytest.param(
            [frame(), box()],
            _extra(tiso.Cable("x", "frme.a", "box.l")),
            {},
            r"cables\[4\] \('x'\)\.start: unknown body 'frme'; did you mean 'frame'\?",
            id="cable-unknown-body",
        ),
        pytest.param(
            [frame(), box()],
            _extra(tiso.Cable("x", "frame.a", "box")),
            {},
            r"cables\[4\] \('x'\)\.end: expected 'body\.node', got 'box'",
            id="cable-ref-no-dot",
        ),
        pytest.param(
            [frame(), box()],
            _extra(tiso.Cable("x", "frame.a", "box.l.r")),
            {},
            r"cables\[4\] \('x'\)\.end: expected 'body\.node', got 'box\.l\.r'",
            id="cable-ref-two-dots",
        ),
        pytest.param(
            [frame(), box()],
            cables(),
            {"gravity": -9.81},
            r"gravity must be finite and ≥ 0",
            id="gravity-negative",
        ),
        pytest.param(
            [frame(), box()],
            cables(),
            {"gravity": NAN},
            r"gravity must be finite",
            id="gravity-nan",
        ),
        pytest.param(
            [frame(), box()],
            cables(),
            {"gravity": "down"},
            r"gravity must be a number",
            id="gravity-not-number",
        ),
        pytest.param(
            [frame(), box()],
            cables(),
            {"gravity_direction": (NAN, -1.0)},
            r"gravity_direction must be finite",
            id="gravity-direction-nan",
        ),
        pytest.param(
            [frame(), box()],
            cables(),
            {"gravity_direction": (0.0, -INF)},
            r"gravity_direction must be finite",
            id="gravity-direction-inf",
        ),
        pytest.param(
            [frame(), box()],
            cables(),
            {"gravity_direction": (0.0, 0.0, -1.0)},
            r"gravity_direction must have shape \(2,\), got shape \(3,\)",
            id="gravity-direction-shape",
        ),
        pytest.param(
            [frame(), box()],
            cables(),
            {"gravity_direction": (0.0, 0.0)},
            r"gravity_direction must not be the zero vector",
            id="gravity-direction-zero",
        ),
        pytest.param(
            [frame(), box()],
            cables(),
            {"loads": {"box.l": (NAN, 0.0)}},
            r"loads\['box\.l'\] must be finite",
            id="loads-nan",
        ),
        pytest.param(
            [frame(), box()],
            cables(),
            {"loads": {"box.l": (0.0, INF)}},
            r"loads\['box\.l'\] must be finite",
            id="loads-inf",
        ),
        pytest.param(
            [frame(), box()],
            cables(),
            {"loads": {"box.l": (1.0, 2.0, 3.0)}},
            r"loads\['box\.l'\] must have shape \(2,\), got shape \(3,\)",
            id="loads-shape",
        ),
        pytest.param(
            [frame(), box()],
            cables(),
            {"loads": {"box.lft": (1.0, 0.0)}},
            r"loads\['box\.lft'\]: body 'box' has no node 'lft'; did you mean 'box\.l'",
            id="loads-unknown-node",
        ),
        pytest.param(
            [frame(), box()],
            cables(),
            {"loads": [(1.0, 0.0)]},
            r"`loads` must map node references to forces",
            id="loads-not-mapping",
        ),
        pytest.param(
            [frame(), box()],
            cables(),
            {"pinned": ["box.l"]},
            r"pinned nodes .* needs a robot without anchored bodies; anchor a body or pin nodes, not both",
            id="pinned-with-anchored-body",
        ),
        pytest.param(
            [frame(anchored=False), box()],
            cables(),
            {"pinned": "frame.a"},
            r"`pinned` must be a sequence of node references, got 'frame\.a'",
            id="pinned-string",
        ),
        pytest.param(
            [frame(anchored=False), box()],
            cables(),
            {"pinned": ["frame.a", "frame.a"]},
            r"`pinned` lists a node twice",
            id="pinned-twice",
        ),
        pytest.param(
            [frame(anchored=False), box()],
            cables(),
            {"pinned": ["frame.d"]},
            r"pinned\[0\]: body 'frame' has no node 'd'; did you mean",
            id="pinned-unknown-node",
        ),
        pytest.param(
            [frame(anchored=False), box()],
            cables(),
            {
                "pinned": ["frame.a", "frame.b"],
                "equal_reactions": [["frame.a", "frame.c"]],
            },
            r"equal_reactions\[0\] names 'frame\.c', which is not a pinned node",
            id="equal-reactions-not-pinned",
        ),
        pytest.param(
            [frame(anchored=False), box()],
            cables(),
            {"pinned": ["frame.a", "frame.b"], "equal_reactions": [["frame.a"]]},
            r"equal_reactions\[0\] must list at least two pinned nodes",
            id="equal-reactions-one-node",
        ),
        pytest.param(
            [frame(anchored=False), box()],
            cables(),
            {"pinned": ["frame.a", "frame.b"], "equal_reactions": ["frame.a"]},
            r"equal_reactions\[0\] must list at least two pinned nodes, got 'frame\.a'",
            id="equal-reactions-string",
        ),
        pytest.param(
            [frame(anchored=False), box()],
            cables(),
            {
                "pinned": ["frame.a", "frame.b"],
                "equal_reactions": [["frame.a", "frame.a"]],
            },
            r"equal_reactions\[0\]",
            id="equal-reactions-same-node-twice",
        ),
        pytest.param(
            [frame(), box()],
            None,
            {},
            r"cables",
            id="cables-none",
        ),
        pytest.param(
            None,
            cables(),
            {},
            r"bod(y|ies)",
            id="bodies-none",
        ),
    ],
)
def test_robot_rejects(
    bodies: Any, cable_list: Any, kwargs: dict[str, Any], match: str
) -> None:
    with pytest.raises(tiso.ModelError, match=match):
        tiso.Robot(bodies, cable_list, **kwargs)


def test_duplicate_body_message_indexes_bodies() -> None:
    with pytest.raises(
        tiso.ModelError, match=r"duplicate body name 'box' \(at bodies\[2\]\)"
    ):
        tiso.Robot([frame(), box(), box()], cables())


def test_unknown_body_lookup_suggests(rob: tiso.Robot) -> None:
    with pytest.raises(
        tiso.ModelError, match=r"unknown body 'bxo'; did you mean 'box'\?"
    ):
        rob.body_index("bxo")


def test_unknown_node_lookup_suggests(rob: tiso.Robot) -> None:
    with pytest.raises(
        tiso.ModelError, match=r"body 'box' has no node 'lft'; did you mean 'box\.l'"
    ):
        rob.node_index("box.lft")


def test_frictionless_pins_need_gravity() -> None:
    r = free_robot(
        pinned=["frame.a", "frame.b"],
        frictionless=True,
        gravity=0.0,
        loads={"box.l": (0.0, -1.0)},
    )
    with pytest.raises(
        tiso.ModelError, match=r"frictionless pinned nodes need gravity"
    ):
        tiso.build_inverse_statics(r, POSE, objective="2-norm")


# --------------------------------------------------------------------------- poses
def _transform(R2: Any) -> np.ndarray:
    T = np.eye(3)
    T[:2, :2] = R2
    return T


@pytest.mark.parametrize(
    ("pose", "match"),
    [
        pytest.param(
            np.zeros((2, 4)),
            r"`pose` must have shape \(2, 3\) \(one 2D pose per body\) or \(6,\), got \(2, 4\)",
            id="shape-2x4",
        ),
        pytest.param(
            np.zeros((3, 3)),
            r"`pose` must have shape \(2, 3\) .* got \(3, 3\)",
            id="too-many-bodies",
        ),
        pytest.param(
            [[0.0, 0.0, 0.0]],
            r"`pose` must have shape \(2, 3\) .* got \(1, 3\)",
            id="too-few-bodies",
        ),
        pytest.param(
            np.zeros(7),
            r"`pose` must have shape \(2, 3\) .* or \(6,\), got \(7,\)",
            id="flat-wrong-length",
        ),
        pytest.param(None, r"`pose` must have shape \(2, 3\)", id="none"),
        pytest.param(
            [[0.0, 0.0, 0.0], [0.0, 0.0]],
            r"`pose` of body 'box' must be a pose of 3 numbers or a \(3, 3\) transform, got shape \(2,\)",
            id="ragged-entry",
        ),
        pytest.param(
            [[0.0, 0.0, 0.0], "abc"],
            r"`pose` of body 'box' must be numbers",
            id="entry-not-numbers",
        ),
        pytest.param(
            [[0.0, 0.0, 0.0], [0.0, NAN, 0.0]],
            r"`pose` of body 'box' must be finite",
            id="nan",
        ),
        pytest.param(
            [[0.0, 0.0, 0.0], [0.0, 0.0, INF]],
            r"`pose` of body 'box' must be finite",
            id="inf",
        ),
        pytest.param(
            [[0.0, 0.0, 0.0], [0.0, 0.0, -INF]],
            r"`pose` of body 'box' must be finite",
            id="minus-inf",
        ),
        pytest.param(
            {"frame": [0.0, 0.0, 0.0], "bxo": [0.0, 0.0, 0.0]},
            r"`pose` names unknown body 'bxo'; did you mean 'box'\?",
            id="mapping-unknown-body",
        ),
        pytest.param(
            {"frame": [0.0, 0.0, 0.0]},
            r"`pose` has no pose for bodies \['box'\]",
            id="mapping-missing-body",
        ),
        pytest.param(
            [np.eye(3), _transform([[2.0, 0.0], [0.0, 1.0]])],
            r"`pose` of body 'box'.* is not a rotation matrix",
            id="rotation-not-orthonormal",
        ),
        pytest.param(
            [np.eye(3), _transform([[1.0, 0.0], [0.0, -1.0]])],
            r"`pose` of body 'box'.* is not a rotation matrix \(orthonormal, det \+1\)",
            id="rotation-reflection",
        ),
        pytest.param(
            [np.eye(3), [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 0.0, 1.0]]],
            r"`pose` of body 'box': last row of a homogeneous transform",
            id="transform-last-row",
        ),
        pytest.param(
            [np.eye(3), _transform([[2.0, 0.0], [0.0, 1.0]])],
            r"^`pose` of body 'box' is not a rotation matrix",
            id="rotation-message-quoting",
        ),
    ],
)
def test_pose_rejects(rob: tiso.Robot, pose: Any, match: str) -> None:
    with pytest.raises(tiso.ModelError, match=match):
        tiso.build_inverse_statics(rob, pose)


def test_pose_3d_shape_and_rotation() -> None:
    r3 = robot_3d()
    with pytest.raises(
        tiso.ModelError,
        match=r"`pose` must have shape \(2, 6\) \(one 3D pose per body\) or \(12,\), got \(2, 3\)",
    ):
        tiso.build_inverse_statics(r3, np.zeros((2, 3)), objective="2-norm")
    T = np.eye(4)
    T[0, 1] = 0.1
    with pytest.raises(
        tiso.ModelError, match=r"`pose` of body 'tri'.* is not a rotation matrix"
    ):
        tiso.build_inverse_statics(r3, [np.eye(4), T], objective="2-norm")


def test_zero_length_cable_is_pose_error(rob: tiso.Robot) -> None:
    # box moved so that its node l sits on the frame's node a
    with pytest.raises(
        tiso.PoseError, match=r"cable\(s\) 'left' have zero length in this pose"
    ):
        tiso.build_inverse_statics(rob, [[0.0, 0.0, 0.0], [-0.5, 1.0, 0.0]])


# --------------------------------------------------------------------------- solve arguments
@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        pytest.param(
            {"external_forces": np.zeros((5, 3))},
            r"`external_forces` must have shape \(5, 2\), got \(5, 3\)",
            id="external-forces-shape",
        ),
        pytest.param(
            {"external_forces": np.full((5, 2), NAN)},
            r"`external_forces` must be finite",
            id="external-forces-nan",
        ),
        pytest.param(
            {"external_forces": np.full((5, 2), INF)},
            r"`external_forces` must be finite",
            id="external-forces-inf",
        ),
        pytest.param(
            {"external_forces": "push"},
            r"`external_forces` must be numbers",
            id="external-forces-not-numbers",
        ),
        pytest.param(
            {"min_force_density": np.ones(3)},
            r"`min_force_density` must be a scalar or have shape \(4,\), got shape \(3,\)",
            id="min-force-density-shape",
        ),
        pytest.param(
            {"min_rest_length": np.ones((4, 1))},
            r"`min_rest_length` must be a scalar or have shape \(4,\), got shape \(4, 1\)",
            id="min-rest-length-shape",
        ),
        pytest.param(
            {"max_tension": np.ones(5)},
            r"`max_tension` must be a scalar or have shape \(4,\), got shape \(5,\)",
            id="max-tension-shape",
        ),
        pytest.param(
            {"min_force_density": NAN},
            r"`min_force_density` must not contain NaN",
            id="min-force-density-nan",
        ),
        pytest.param(
            {"min_rest_length": [0.1, INF, 0.1, 0.1]},
            r"`min_rest_length` must not contain inf",
            id="min-rest-length-inf",
        ),
        pytest.param(
            {"max_tension": NAN},
            r"`max_tension` must not contain NaN",
            id="max-tension-nan",
        ),
        pytest.param(
            {"min_force_density": "abc"},
            r"`min_force_density` must be a number or shape \(4,\)",
            id="min-force-density-not-number",
        ),
        pytest.param(
            {"min_force_density": -1.0},
            r"min_force_density must be >= 0 \(cables only pull\), got -1\.0 \(for every cable\)$",
            id="min-force-density-negative",
        ),
        pytest.param(
            {"min_force_density": [0.0, 0.0, -1.0, 0.0]},
            r"min_force_density must be >= 0 .*got -1\.0 for cable 'low_l'",
            id="min-force-density-negative-one-cable",
        ),
        pytest.param(
            {"min_rest_length": -0.5},
            r"min_rest_length must be >= 0, got -0\.5 \(for every cable\)$",
            id="min-rest-length-negative",
        ),
        pytest.param(
            {"max_tension": 0.0},
            r"max_tension must be > 0, got 0\.0 \(for every cable\)$",
            id="max-tension-zero",
        ),
        pytest.param(
            {"max_tension": [1.0, 0.0, -1.0, 1.0]},
            r"max_tension must be > 0, got 0\.0 for cable 'right' \(and 1 more cable\)$",
            id="max-tension-two-cables",
        ),
        pytest.param(
            {"max_tension": [1.0, 1.0, -1.0, 1.0]},
            r"max_tension must be > 0, got -1\.0 for cable 'low_l'$",
            id="max-tension-negative-one-cable",
        ),
        pytest.param(
            {"objective": "enrgy"},
            r"`objective` must be one of \('energy', '2-norm'\) or an array of weights, got 'enrgy'",
            id="objective-unknown",
        ),
        pytest.param(
            {"objective": np.ones(3)},
            r"`objective` weights must have shape \(4,\) or \(4, 4\), got shape \(3,\)",
            id="objective-weights-shape",
        ),
        pytest.param(
            {"objective": np.eye(3)},
            r"`objective` weights must have shape \(4,\) or \(4, 4\), got shape \(3, 3\)",
            id="objective-matrix-shape",
        ),
        pytest.param(
            {"objective": [1.0, 1.0, NAN, 1.0]},
            r"`objective` weights must be finite and > 0",
            id="objective-weights-nan",
        ),
        pytest.param(
            {"objective": [1.0, 1.0, INF, 1.0]},
            r"`objective` weights must be finite and > 0",
            id="objective-weights-inf",
        ),
        pytest.param(
            {"objective": [1.0, 0.0, 1.0, 1.0]},
            r"`objective` weights must be finite and > 0",
            id="objective-weights-zero",
        ),
        pytest.param(
            {"objective": np.full((4, 4), NAN)},
            r"`objective` matrix R must be finite",
            id="objective-matrix-nan",
        ),
        pytest.param(
            {"objective": np.eye(4) + np.triu(np.full((4, 4), 0.1), 1)},
            r"`objective` matrix R must be symmetric",
            id="objective-not-symmetric",
        ),
        pytest.param(
            {"objective": -np.eye(4)},
            r"`objective` matrix R must be positive definite",
            id="objective-negative-definite",
        ),
        pytest.param(
            {"objective": np.ones((4, 4))},
            r"`objective` matrix R must be positive definite",
            id="objective-singular",
        ),
        pytest.param(
            {"solver": "gurobi"},
            r"`solver` must be one of \('auto', 'active-set', 'daqp', 'clarabel'\), got 'gurobi'",
            id="solver-unknown",
        ),
        pytest.param(
            {"tol": 0.0},
            r"`tol` must be a number in \[1e-12, 1e-4\] \(.*\), got 0\.0",
            id="tol-zero",
        ),
        pytest.param(
            {"tol": -1e-9},
            r"`tol` must be a number in \[1e-12, 1e-4\] \(.*\)",
            id="tol-negative",
        ),
        pytest.param(
            {"tol": 2.0},
            r"`tol` must be a number in \[1e-12, 1e-4\] \(.*\), got 2\.0",
            id="tol-too-big",
        ),
        pytest.param(
            {"tol": 1e-16},
            r"`tol` must be a number in \[1e-12, 1e-4\] \(.*double precision.*\), got 1e-16",
            id="tol-below-rounding",
        ),
        pytest.param(
            {"tol": NAN},
            r"`tol` must be a number in \[1e-12, 1e-4\] \(.*\), got nan",
            id="tol-nan",
        ),
        pytest.param(
            {"tol": "1e-9"},
            r"`tol` must be a number in \[1e-12, 1e-4\] \(.*\), got '1e-9'",
            id="tol-string",
        ),
        pytest.param(
            {"moment_reference": "world"},
            r"`moment_reference` must be one of \('body', 'origin'\), got 'world'",
            id="moment-reference-unknown",
        ),
        pytest.param(
            {"min_force_density": INF},
            r"min_force_density",
            id="min-force-density-inf",
        ),
        pytest.param(
            {"min_rest_length": INF},
            r"min_rest_length",
            id="min-rest-length-inf",
        ),
    ],
)
def test_solve_rejects(rob: tiso.Robot, kwargs: dict[str, Any], match: str) -> None:
    with pytest.raises(tiso.ModelError, match=match):
        tiso.solve_inverse_statics(rob, POSE, **kwargs)


def test_energy_objective_needs_stiffness() -> None:
    r = tiso.Robot([frame(), box()], cables(stiffness=None))
    with pytest.raises(
        tiso.StiffnessError,
        match=r"objective 'energy' needs a stiffness, and no cable has one \(give them"
        r" a `stiffness` \(N/m\), or use objective = \"2-norm\" \(an argument, or in a"
        r" robot file's \[solve\]\)\)",
    ) as caught:
        tiso.build_inverse_statics(r, POSE)
    assert caught.value.cables == ["left", "right", "low_l", "low_r"]
    # some without one: named, five at most
    some = tiso.Robot([frame(), box()], cables(stiffness=None)[:2] + cables()[2:])
    with pytest.raises(
        tiso.StiffnessError, match=r"needs a stiffness, and 'left', 'right' have none"
    ):
        tiso.build_inverse_statics(some, POSE)


def test_min_rest_length_argument_needs_stiffness() -> None:
    r = tiso.Robot([frame(), box()], cables(stiffness=None))
    with pytest.raises(
        tiso.ModelError,
        match=r"min_rest_length needs a stiffness, and no cable has one",
    ):
        tiso.build_inverse_statics(r, POSE, objective="2-norm", min_rest_length=0.1)


@pytest.fixture(scope="module")
def problem(rob: tiso.Robot) -> tiso.StaticsProblem:
    return tiso.build_inverse_statics(rob, POSE)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        pytest.param(
            {"solver": "osqp"},
            r"`solver` must be one of .* got 'osqp'",
            id="solver-unknown",
        ),
        pytest.param(
            {"tol": 1.0},
            r"`tol` must be a number in \[1e-12, 1e-4\] \(.*\), got 1\.0",
            id="tol-one",
        ),
        pytest.param(
            {"warm_start": np.zeros(3)},
            r"`warm_start`",
            id="warm-start-shape",
        ),
        pytest.param(
            {"time_limit": -1.0},
            r"`time_limit`",
            id="time-limit-negative",
        ),
        pytest.param(
            {"time_limit": "3"},
            r"`time_limit` must be a number of seconds > 0, got '3'",
            id="time-limit-string",
        ),
        pytest.param(
            {"time_limit": True},
            r"`time_limit` must be a number of seconds > 0, got True",
            id="time-limit-bool",
        ),
    ],
)
def test_solve_problem_rejects(
    problem: tiso.StaticsProblem, kwargs: dict[str, Any], match: str
) -> None:
    with pytest.raises(tiso.ModelError, match=match):
        tiso.solve_problem(problem, **kwargs)


@pytest.mark.parametrize("solver", ["auto", "daqp"])
@pytest.mark.parametrize("limit", ["3", True, 0, -1.0, None])
def test_both_paths_reject_a_bad_time_limit(
    rob: tiso.Robot, solver: str, limit: Any
) -> None:
    # the compiled path (auto) and the Python path (daqp) alike
    with pytest.raises(tiso.ModelError, match=r"`time_limit` must be a number"):
        tiso.solve_inverse_statics(rob, POSE, solver=solver, time_limit=limit)


# --------------------------------------------------------------------------- infeasible
def test_min_rest_length_above_cable_length_is_bounds_conflict() -> None:
    cab = cables()
    cab[0] = tiso.Cable(
        "left", "frame.a", "box.l", stiffness=100.0, min_rest_length=2.0
    )
    r = tiso.Robot([frame(), box()], cab)
    with pytest.raises(
        tiso.InfeasibleError,
        match=r"bounds conflict: .* for cable\(s\) 'left' \(length 1\.118 m, u_min 2 m",
    ) as info:
        tiso.solve_inverse_statics(r, POSE)
    assert info.value.kind == "bounds_conflict"
    assert info.value.cables == ["left"]
    assert isinstance(info.value.problem, tiso.StaticsProblem)
    assert info.value.pose_index is None


def test_max_tension_below_minimum_force_density_is_bounds_conflict(
    rob: tiso.Robot,
) -> None:
    with pytest.raises(
        tiso.InfeasibleError,
        match=r"bounds conflict: .* for cable\(s\) 'left' \(length 1\.118 m, q <= 0\.8944"
        r" N/m\), 'right' .*: their max tension 1 N allows less than c = 50 N/m",
    ) as info:
        tiso.solve_inverse_statics(rob, POSE, min_force_density=50.0, max_tension=1.0)
    assert info.value.kind == "bounds_conflict"
    assert info.value.cables == ["left", "right", "low_l", "low_r"]


def test_bounds_conflicts_of_different_causes_are_said_per_cable(
    rob: tiso.Robot,
) -> None:
    with pytest.raises(tiso.InfeasibleError) as info:
        tiso.solve_inverse_statics(
            rob, POSE, min_force_density=50.0, max_tension=[1.0, 2.0, np.inf, np.inf]
        )
    assert str(info.value).startswith(
        "bounds conflict: the upper limit on the force density is below the minimum"
        " force density for cable(s) 'left' (max tension 1 N allows q <= 0.8944 N/m"
        " < c = 50 N/m); 'right' (max tension 2 N allows q <= 1.789 N/m < c = 50 N/m)."
    )
    assert info.value.cables == ["left", "right"]


def test_too_small_max_tension_is_bounds(rob: tiso.Robot) -> None:
    # holding the box needs 6.6 N in each upper cable
    with pytest.raises(
        tiso.InfeasibleError,
        match=r"maximum tension cannot be met: .*cable\(s\) 'left', 'right' must exceed",
    ) as info:
        tiso.solve_inverse_statics(rob, POSE, min_force_density=1.0, max_tension=2.0)
    assert info.value.kind == "bounds"
    assert info.value.cables == ["left", "right"]


def _particle() -> tiso.Robot:
    top = tiso.Body("frame", {"a": (-1.0, 1.0), "b": (1.0, 1.0)}, anchored=True)
    return tiso.Robot(
        [top, tiso.Body.point("p", (0.0, 0.0), mass=1.0)],
        [tiso.Cable("left", "frame.a", "p.p"), tiso.Cable("right", "frame.b", "p.p")],
    )


def test_unreachable_min_force_density_is_min_force_density() -> None:
    # the symmetric particle needs q = 4.905 N/m in both cables
    with pytest.raises(
        tiso.InfeasibleError,
        match=r"minimum force density cannot be met: .*cable\(s\) 'left'",
    ) as info:
        tiso.solve_inverse_statics(
            _particle(), POSE, objective="2-norm", min_force_density=[10.0, 0.0]
        )
    assert info.value.kind == "min_force_density"
    assert info.value.cables == ["left"]


def test_unbalanced_load_is_equilibrium() -> None:
    r = tiso.Robot(
        [
            tiso.Body("frame", {"a": (1.0, 0.0)}, anchored=True),
            tiso.Body.point("p", (0.0, 0.0), mass=1.0),
        ],
        [tiso.Cable("side", "frame.a", "p.p")],
    )
    with pytest.raises(
        tiso.InfeasibleError,
        match=r"equilibrium cannot be met: .*the loads do work along it \(most: 'p' along y\)",
    ) as info:
        tiso.solve_inverse_statics(r, POSE, objective="2-norm")
    assert info.value.kind == "equilibrium"
    assert info.value.cables == []


def test_single_pin_off_the_centre_of_mass_is_reactions() -> None:
    r = free_robot(pinned=["frame.a"])
    with pytest.raises(
        tiso.InfeasibleError,
        match=r"the pinned nodes \(frame\.a\) cannot balance the loads",
    ) as info:
        tiso.build_inverse_statics(r, POSE)
    assert info.value.kind == "reactions"


# --------------------------------------------------------------------------- trajectory
def test_trajectory_keeps_going_past_an_infeasible_pose(rob: tiso.Robot) -> None:
    # at pose 1 the box is lifted so that the upper cables (0.707 m) are
    # shorter than the minimum rest length of 1 m
    poses = np.zeros((3, 2, 3))
    poses[1, 1] = (0.0, 0.5, 0.0)
    traj = tiso.solve_trajectory(rob, poses, min_force_density=1.0, min_rest_length=1.0)
    assert traj.status == ("optimal", "infeasible", "optimal")
    assert traj.failed == [1]
    assert re.search(
        r"bounds conflict: .* for cable\(s\) 'left' .*'right'", traj.messages[1]
    )
    # one cause (the same u_min and c): said once, after the cables
    assert re.search(
        r"'left' \(length 0\.707\d* m, q <= -?[\d.e+-]+ N/m\), 'right' \(length"
        r" 0\.707\d* m, q <= -?[\d.e+-]+ N/m\): their u_min 1 m allows less than c = 1 N/m\.",
        traj.messages[1],
    ), traj.messages[1]
    assert traj.messages[1].count("u_min") == 1
    assert np.isnan(traj.force_densities[1]).all()
    assert np.isfinite(traj.force_densities[[0, 2]]).all()
    assert traj.solutions[1] is None and traj.solutions[2] is not None


def test_trajectory_strict_raises_with_failed_indices(rob: tiso.Robot) -> None:
    poses = np.zeros((3, 2, 3))
    poses[1, 1] = (-0.5, 1.0, 0.0)  # zero-length cable 'left'
    with pytest.raises(
        tiso.TrajectoryError,
        match=r"1 of 3 poses failed \(pose 1: cable\(s\) 'left' have zero length",
    ) as info:
        tiso.solve_trajectory(rob, poses, strict=True)
    assert info.value.failed == [1]
    assert info.value.solution.status[1] == "invalid"


@pytest.mark.parametrize(
    ("poses", "kwargs", "match"),
    [
        pytest.param(
            [],
            {},
            r"`poses` is empty: a trajectory needs at least one pose",
            id="empty-list",
        ),
        pytest.param(np.zeros((0, 2, 3)), {}, r"`poses` is empty", id="empty-array"),
        pytest.param(
            "poses", {}, r"`poses` must be a sequence of poses .* got str", id="string"
        ),
        pytest.param(
            {"frame": [0.0, 0.0, 0.0]},
            {},
            r"`poses` must be a sequence of poses .* got dict",
            id="mapping",
        ),
        pytest.param(
            3, {}, r"`poses` must be a sequence of poses .* got int", id="int"
        ),
        pytest.param(
            (p for p in np.zeros((2, 2, 3))),
            {},
            r"`poses` must be a sequence of poses .* got generator",
            id="generator",
        ),
        pytest.param(
            np.zeros((3, 2, 4)),
            {},
            r"`poses\[0\]` must have shape \(2, 3\)",
            id="pose-shape",
        ),
        pytest.param(
            np.zeros((2, 3)),
            {},
            r"`poses` is a single pose; a trajectory is a sequence of poses, shape \(T, 2, 3\)",
            id="single-pose-not-trajectory",
        ),
        pytest.param(
            [POSE, [[0.0, 0.0, 0.0], [NAN, 0.0, 0.0]]],
            {},
            r"`poses\[1\]` of body 'box' must be finite",
            id="pose-nan",
        ),
        pytest.param(
            np.zeros((3, 2, 3)),
            {"external_forces": np.zeros((2, 5, 2))},
            r"`external_forces` must have shape \(5, 2\) or \(3, 5, 2\), got \(2, 5, 2\)",
            id="external-forces-shape",
        ),
        pytest.param(
            np.zeros((2, 2, 3)),
            {"external_forces": np.r_[np.zeros((1, 5, 2)), np.full((1, 5, 2), NAN)]},
            r"`external_forces` must be finite",
            id="external-forces-nan-in-one-pose",
        ),
        pytest.param(
            np.zeros((2, 2, 3)),
            {"solver": "x"},
            r"`solver` must be one of",
            id="solver-unknown",
        ),
        pytest.param(
            np.zeros((2, 2, 3)),
            {"tol": 5},
            r"`tol` must be a number in \[1e-12, 1e-4\] \(.*\), got 5",
            id="tol",
        ),
        pytest.param(
            np.zeros((2, 2, 3)),
            {"objective": "x"},
            r"`objective` must be one of",
            id="objective-unknown",
        ),
        pytest.param(
            np.zeros((2, 2, 3)),
            {"external_forces": "push"},
            r"`external_forces`",
            id="external-forces-not-numbers",
        ),
    ],
)
def test_trajectory_rejects(
    rob: tiso.Robot, poses: Any, kwargs: dict[str, Any], match: str
) -> None:
    with pytest.raises(tiso.ModelError, match=match):
        tiso.solve_trajectory(rob, poses, **kwargs)


@pytest.fixture(scope="module")
def traj(rob: tiso.Robot) -> tiso.TrajectorySolution:
    return tiso.solve_trajectory(rob, np.zeros((2, 2, 3)))


@pytest.mark.parametrize(
    ("lengths", "match"),
    [
        pytest.param(
            np.ones(3),
            r"`calibration_lengths` must have shape \(4,\), got \(3,\)",
            id="too-short",
        ),
        pytest.param(
            np.ones((1, 4)),
            r"`calibration_lengths` must have shape \(4,\), got \(1, 4\)",
            id="2d",
        ),
        pytest.param(
            "abc",
            r"`calibration_lengths`",
            id="not-numbers",
        ),
        pytest.param(
            np.full(4, NAN),
            r"`calibration_lengths`",
            id="nan",
        ),
    ],
)
def test_retractions_rejects(
    traj: tiso.TrajectorySolution, lengths: Any, match: str
) -> None:
    with pytest.raises(tiso.ModelError, match=match):
        traj.retractions(lengths)


# --------------------------------------------------------------------------- examples
@pytest.mark.parametrize(
    ("name", "match"),
    [
        pytest.param(
            "spine2d-singel",
            r"unknown example 'spine2d-singel'; did you mean 'spine2d-single'\? \(choose from",
            id="typo",
        ),
        pytest.param(
            "zzzz",
            r"unknown example 'zzzz' \(choose from spine2d-single",
            id="unrelated",
        ),
    ],
)
def test_unknown_example(name: str, match: str) -> None:
    with pytest.raises(tiso.ModelError, match=match):
        tiso.load_example(name)


# --------------------------------------------------------------------------- compat 2D
# The frame/box robot in the original's arrays: nodes a, b, c (anchors), l, r;
# C rows: cables a-l, b-r, c-l, c-r, then the bar l-r.
X2 = np.array([-1.0, 1.0, 0.0, -0.5, 0.5])
Y2 = np.array([1.0, 1.0, -1.0, 0.0, 0.0])


def _row(j: int, k: int, n: int = 5) -> np.ndarray:
    row = np.zeros(n)
    row[min(j, k)], row[max(j, k)] = 1.0, -1.0
    return row


C2 = np.array([_row(0, 3), _row(1, 4), _row(2, 3), _row(2, 4), _row(3, 4)])
W2 = np.array([0.0, 0.0, 0.0, 1.0, 1.0])
BASE_2D: dict[str, Any] = dict(
    x=X2,
    y=Y2,
    px=np.zeros(5),
    py=np.array([0.0, 0.0, 0.0, -4.905, -4.905]),
    C=C2,
    s=4,
    b=1,
    w=W2,
    q_min=1.0,
)


def _with(C: np.ndarray, i: int, row: list[float]) -> np.ndarray:
    out = C.copy()
    out[i] = row
    return out


def test_compat_2d_baseline() -> None:
    _, q, _, _, _ = compat.rbiso_2d(**BASE_2D)
    np.testing.assert_allclose(q, [5.905, 5.905, 1.0, 1.0], rtol=1e-6)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        pytest.param(
            {"x": X2[:4]}, r"`x` must have shape \(5,\), got \(4,\)", id="x-shape"
        ),
        pytest.param(
            {"C": C2[:4].T},
            r"`C` must be members x nodes, one column per node \(5, the length of the"
            r" coordinates\), got shape \(5, 4\): transposed\? pass C\.T",
            id="C-transposed",
        ),
        pytest.param(
            {"y": np.zeros((5, 2))},
            r"`y` must have shape \(5,\), got \(5, 2\)",
            id="y-shape",
        ),
        pytest.param(
            {"px": np.zeros(6)},
            r"`px` must have shape \(5,\), got \(6,\)",
            id="px-shape",
        ),
        pytest.param(
            {"py": np.zeros(4)},
            r"`py` must have shape \(5,\), got \(4,\)",
            id="py-shape",
        ),
        pytest.param(
            {"x": np.r_[NAN, X2[1:]]},
            r"`x` must be finite \(no NaN or inf\)",
            id="x-nan",
        ),
        pytest.param({"y": np.r_[INF, Y2[1:]]}, r"`y` must be finite", id="y-inf"),
        pytest.param(
            {"px": np.r_[0.0, 0.0, 0.0, NAN, 0.0]}, r"`px` must be finite", id="px-nan"
        ),
        pytest.param(
            {"py": np.r_[0.0, 0.0, 0.0, -INF, 0.0]}, r"`py` must be finite", id="py-inf"
        ),
        pytest.param({"x": "abc"}, r"`x` must be numbers", id="x-not-numbers"),
        pytest.param(
            {"C": C2[0]},
            r"`C` must be a 2-D matrix \(members x nodes\), got shape \(5,\)",
            id="C-1d",
        ),
        pytest.param(
            {"C": np.zeros((0, 5))},
            r"`C` must be a 2-D matrix .* got shape \(0, 5\)",
            id="C-empty",
        ),
        pytest.param({"C": "abc"}, r"`C` must be a numeric matrix", id="C-not-numbers"),
        pytest.param(
            {"C": np.hstack([C2, np.zeros((5, 1))])},
            r"`x` must have shape \(6,\), got \(5,\)",
            id="C-columns-vs-nodes",
        ),
        pytest.param(
            {"C": _with(C2, 1, [0, 1, 0, 0, 1])},
            r"`C` row 2 must have exactly one \+1 and one -1",
            id="C-row-two-plus",
        ),
        pytest.param(
            {"C": _with(C2, 2, [0, 0, 2, -2, 0])},
            r"`C` row 3 must have exactly one \+1 and one -1",
            id="C-row-twos",
        ),
        pytest.param(
            {"C": _with(C2, 0, [1, 1, 0, -1, 0])},
            r"`C` row 1 must have exactly one \+1 and one -1",
            id="C-row-three-entries",
        ),
        pytest.param(
            {"C": _with(C2, 4, [0, 0, 0, 0, 0])},
            r"`C` row 5 must have exactly one \+1 and one -1",
            id="C-row-zero",
        ),
        pytest.param(
            {"C": _with(C2, 0, [NAN, 0, 0, -1, 0])},
            r"`C` row 1 must have exactly one \+1 and one -1",
            id="C-nan",
        ),
        pytest.param(
            {"s": 6}, r"`s` must be in \[1, 5\], got 6", id="s-greater-than-m"
        ),
        pytest.param({"s": 0}, r"`s` must be in \[1, 5\], got 0", id="s-zero"),
        pytest.param(
            {"s": 2.5}, r"`s` must be an integer, got 2\.5", id="s-fractional"
        ),
        pytest.param({"s": True}, r"`s` must be an integer, got True", id="s-bool"),
        pytest.param({"s": "4"}, r"`s` must be an integer, got '4'", id="s-string"),
        pytest.param({"b": 0}, r"`b` must be >= 1, got 0", id="b-zero"),
        pytest.param(
            {"b": 2, "w": np.array([0.0, 0.0, 1.0, 1.0, 1.0])},
            r"the 3 kept nodes \(nnz\(w\)\) do not split into b = 2 equal bodies",
            id="h-not-divisible-by-b",
        ),
        pytest.param(
            {"w": np.array([0.0, 0.0, 0.0, 1.0, 0.5])},
            r"`w` must hold only 0 \(anchor\) and 1",
            id="w-fraction",
        ),
        pytest.param(
            {"w": np.array([0.0, 0.0, 0.0, 1.0, 2.0])},
            r"`w` must hold only 0 \(anchor\) and 1, got \[0\.0, 1\.0, 2\.0\]",
            id="w-two",
        ),
        pytest.param(
            {"w": np.array([0.0, 0.0, 1.0, 1.0])},
            r"`w` must have shape \(5,\), got \(4,\)",
            id="w-shape",
        ),
        pytest.param(
            {"w": np.array([0.0, 0.0, 0.0, 1.0, NAN])},
            r"`w` must be finite",
            id="w-nan",
        ),
        pytest.param(
            {"w": np.array([0.0, 0.0, 0.0, 0.0, 1.0])},
            r"cable\(s\) \[1, 3\] reach no balanced body",
            id="cable-reaches-no-body",
        ),
        pytest.param(
            {"q_min": -1.0},
            r"`q_min` must be a finite scalar >= 0, got -1\.0",
            id="q_min-negative",
        ),
        pytest.param(
            {"q_min": NAN},
            r"`q_min` must be a finite scalar >= 0, got nan",
            id="q_min-nan",
        ),
        pytest.param(
            {"q_min": INF},
            r"`q_min` must be a finite scalar >= 0, got inf",
            id="q_min-inf",
        ),
        pytest.param(
            {"q_min": np.ones(4)},
            r"`q_min` must be a finite scalar >= 0",
            id="q_min-vector",
        ),
        pytest.param(
            {"R": np.eye(3)},
            r"`R` must have shape \(4, 4\), got \(3, 3\)",
            id="R-shape",
        ),
        pytest.param(
            {"R": np.ones(4)},
            r"`R` must have shape \(4, 4\), got \(4,\)",
            id="R-vector",
        ),
        pytest.param({"R": "abc"}, r"`R` must be a numeric matrix", id="R-not-numbers"),
        pytest.param(
            {"R": np.eye(4) + np.triu(np.ones((4, 4)), 1)},
            r"`R` must be symmetric",
            id="R-not-symmetric",
        ),
        pytest.param(
            {"R": -np.eye(4)},
            r"`R` must be positive definite",
            id="R-not-positive-definite",
        ),
        pytest.param(
            {"R": np.diag([1.0, 1.0, 0.0, 1.0])},
            r"`R` must be positive definite",
            id="R-singular",
        ),
        pytest.param(
            {"kappa": 0.0}, r"`kappa` must be finite and > 0, got 0", id="kappa-zero"
        ),
        pytest.param(
            {"kappa": [1.0, 1.0, -1.0, 1.0]},
            r"`kappa` must be finite and > 0",
            id="kappa-negative",
        ),
        pytest.param({"kappa": NAN}, r"`kappa` must not contain NaN", id="kappa-nan"),
        pytest.param(
            {"kappa": INF}, r"`kappa` must not contain NaN or inf", id="kappa-inf"
        ),
        pytest.param(
            {"kappa": np.ones(3)},
            r"`kappa` must be a scalar or have shape \(4,\), got shape \(3,\)",
            id="kappa-shape",
        ),
        pytest.param(
            {"kappa": 100.0, "u_min": NAN},
            r"`u_min` must not contain NaN",
            id="u_min-nan",
        ),
        pytest.param(
            {"kappa": 100.0, "u_min": INF},
            r"`u_min` must not contain NaN or inf",
            id="u_min-inf",
        ),
        pytest.param(
            {"kappa": 100.0, "u_min": np.ones(3)},
            r"`u_min` must be a scalar or have shape \(4,\), got shape \(3,\)",
            id="u_min-shape",
        ),
        pytest.param(
            {"x": np.r_[-0.5, X2[1:]], "y": np.r_[0.0, Y2[1:]]},
            r"cable 1 has zero length: its end nodes coincide",
            id="zero-length-cable",
        ),
        pytest.param(
            {"kappa": 100.0, "u_min": -1.0},
            r"`u_min`",
            id="u_min-negative",
        ),
        pytest.param(
            {"R": np.full((4, 4), NAN)},
            r"`R`",
            id="R-nan",
        ),
        pytest.param(
            {"q_min": "x"},
            r"`q_min`",
            id="q_min-not-number",
        ),
    ],
)
def test_compat_2d_rejects(kwargs: dict[str, Any], match: str) -> None:
    with pytest.raises(tiso.ModelError, match=match):
        compat.rbiso_2d(**{**BASE_2D, **kwargs})


def test_compat_2d_u_min_above_length_is_bounds_conflict() -> None:
    with pytest.raises(
        tiso.InfeasibleError,
        match=r"bounds conflict: .* for cable\(s\) 'cable 1' \(length 1\.118 m, q <="
        r" -347\.2 N/m\), .*: their u_min 5 m allows less than c = 1 N/m\.",
    ) as info:
        compat.rbiso_2d(**{**BASE_2D, "kappa": 100.0, "u_min": 5.0})
    assert info.value.kind == "bounds_conflict"
    assert info.value.cables == ["cable 1", "cable 2", "cable 3", "cable 4"]


def test_compat_2d_unbalanced_is_equilibrium() -> None:
    # only cable a-l (and the bar): the box cannot be held
    with pytest.raises(
        tiso.InfeasibleError, match=r"equilibrium cannot be met"
    ) as info:
        compat.rbiso_2d(**{**BASE_2D, "C": C2[[0, 4]], "s": 1})
    assert info.value.kind == "equilibrium"


# --------------------------------------------------------------------------- compat 3D
def _base_3d() -> dict[str, Any]:
    r3 = robot_3d()
    M = tiso.statics_matrices(r3, np.zeros((2, 6)))
    X, n = M.coordinates, r3.num_nodes
    return dict(
        x=X[:, 0],
        y=X[:, 1],
        z=X[:, 2],
        px=np.zeros(n),
        py=np.zeros(n),
        pz=np.r_[np.zeros(6), np.full(3, -9.81 / 3)],
        C=M.C,
        s=12,
        b=1,
        w=np.r_[np.zeros(6), np.ones(3)],
        q_min=0.5,
    )


BASE_3D = _base_3d()


def test_compat_3d_baseline() -> None:
    _, q, _, Ab, pb = compat.rbiso_3d(**BASE_3D)
    assert Ab.shape == (6, 12)
    np.testing.assert_allclose(Ab @ q, pb, atol=1e-9)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        pytest.param(
            {"z": BASE_3D["z"][:5]},
            r"`z` must have shape \(9,\), got \(5,\)",
            id="z-shape",
        ),
        pytest.param(
            {"pz": np.zeros(10)},
            r"`pz` must have shape \(9,\), got \(10,\)",
            id="pz-shape",
        ),
        pytest.param(
            {"z": np.r_[NAN, BASE_3D["z"][1:]]}, r"`z` must be finite", id="z-nan"
        ),
        pytest.param(
            {"pz": np.r_[INF, BASE_3D["pz"][1:]]}, r"`pz` must be finite", id="pz-inf"
        ),
        pytest.param(
            {"eta": [2]},
            r"`eta` must add up to the 3 kept nodes \(nnz\(w\)\), got sum 2",
            id="eta-sum",
        ),
        pytest.param(
            {"eta": [1, 2]}, r"`eta` must have shape \(1,\), got \(2,\)", id="eta-shape"
        ),
        pytest.param(
            {"eta": [0]},
            r"`eta` must hold positive integers, got \[0\.0\]",
            id="eta-zero",
        ),
        pytest.param(
            {"eta": [1.5, 1.5], "b": 2},
            r"`eta` must hold positive integers, got \[1\.5, 1\.5\]",
            id="eta-fractional",
        ),
        pytest.param({"eta": [NAN]}, r"`eta` must be finite", id="eta-nan"),
        pytest.param(
            {"b": 2},
            r"the 3 kept nodes \(nnz\(w\)\) do not split into b = 2 equal bodies; pass `eta`",
            id="h-not-divisible-by-b",
        ),
        pytest.param(
            {"s": 13}, r"`s` must be in \[1, 12\], got 13", id="s-greater-than-m"
        ),
        pytest.param(
            {"R": np.eye(12)[:, :11]},
            r"`R` must have shape \(12, 12\), got \(12, 11\)",
            id="R-shape",
        ),
    ],
)
def test_compat_3d_rejects(kwargs: dict[str, Any], match: str) -> None:
    with pytest.raises(tiso.ModelError, match=match):
        compat.rbiso_3d(**{**BASE_3D, **kwargs})


@pytest.mark.parametrize(
    "ref",
    [5, ("frame",), None, ("frame", 1)],
    ids=["int", "short-tuple", "none", "non-str"],
)
def test_cable_rejects_bad_end_reference(ref):
    with pytest.raises(
        tiso.ModelError,
        match=r"cable 'x': `start` must be 'body\.node' or \(body, node\)",
    ):
        tiso.Cable("x", ref, "box.l")


# --------------------------------------------------------------------------- hints
def test_did_you_mean_hint() -> None:
    from tiso.exceptions import close_matches, did_you_mean, suggestion

    names = ["length", "lengths", "angle"]
    assert did_you_mean("mass", names) == ""  # (none close)
    assert did_you_mean("lenght", names) == "; did you mean 'length', 'lengths'?"
    assert did_you_mean("lenght", names, n=1) == "; did you mean 'length'?"
    assert did_you_mean("ang", names) == "; did you mean 'angle'?"  # (ratio 0.75)
    assert did_you_mean("ang", names, cutoff=0.8) == ""
    assert did_you_mean("--outt", ["--out"], show=str) == "; did you mean --out?"
    assert did_you_mean("l", {"a": 1, "l2": 2}, show=lambda c: f"box.{c}!") == (
        "; did you mean box.l2!?"
    )
    assert close_matches("lenght", iter(names), n=1) == ["length"]
    assert suggestion([]) == "" and suggestion(["a", "b"]) == "; did you mean 'a', 'b'?"


def test_listed_names_what_it_cannot_show() -> None:
    from tiso.exceptions import listed

    assert listed([]) == ""
    assert listed(["a"]) == "a"
    assert listed(map(repr, "abcdef")) == "'a', 'b', 'c', 'd', 'e', 'f'"
    assert listed(map(repr, "abcdefgh")) == "'a', 'b', 'c', 'd', 'e', 'f' and 2 more"
    assert listed(range(5), 2, sep="; ") == "0; 1 and 3 more"


def test_a_long_list_of_zero_length_cables_says_how_many_more() -> None:
    """A zero-length cable set names five cables and counts the rest."""
    ex = tiso.load_example("particle-box")
    X = np.zeros((ex.robot.num_nodes, ex.robot.dimension))
    with pytest.raises(tiso.PoseError) as err:
        ex.robot.check_cable_lengths(X)
    assert ex.robot.num_cables == 8
    assert "'c1', 'c2', 'c3', 'c4', 'c5' and 3 more have zero length" in str(err.value)
