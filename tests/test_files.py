"""Robot files (TOML/JSON, format 1): located errors, round trips, units, fuzzing, CLI.

Every malformed-file case below is a small edit of one of the hand-written
robots in this module. A line of the edited text that ends with ``# HERE``
marks where the mistake is: for TOML, ``FileError.line`` must be one of the
marked lines (or None where no line is marked, e.g. a field that is missing
from the whole file).
"""

from __future__ import annotations

import copy
import csv
import errno
import json
import math
import os
import tomllib
import warnings
from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import tiso
import tiso.io
from tiso.cli import main
from tiso.files import example_to_dict, robot_to_dict

# --------------------------------------------------------------------------- robots
#: A box hanging from four cables below an anchored frame; two poses.
BASE = """\
tiso = 1
name = "hang"
description = "a box hanging from four cables"

[gravity]
g = 9.81

[[bodies]]
name = "frame"
anchored = true
nodes = { a = [-1.0, 1.0], b = [1.0, 1.0], c = [-0.5, 1.5], d = [0.5, 1.5] }

[[bodies]]
name = "box"
mass = 2.0
bars = [["left", "right"]]
nodes = { left = [-0.5, 0.0], right = [0.5, 0.0] }

[[cables]]
name = "west"
from = "frame.a"
to = "box.left"
stiffness = 1000.0

[[cables]]
name = "east"
from = "frame.b"
to = "box.right"
stiffness = 1000.0

[[cables]]
name = "cross1"
from = "frame.c"
to = "box.right"
stiffness = 1000.0

[[cables]]
name = "cross2"
from = "frame.d"
to = "box.left"
stiffness = 1000.0

[solve]
min_force_density = 0.5

[[motion.poses]]
box = [0.0, 0.0, 0.0]

[[motion.poses]]
box = [0.1, 0.0, 0.05]
"""

#: Three vertebrae (the first anchored) copied with `like`, a cable set, a
#: load and a pose generator.
CHAIN = """\
tiso = 1
name = "chain"

[[bodies]]
name = "v1"
anchored = true
mass = "495 g"
bars = [["center", "bottom"], ["center", "top"], ["center", "tip"]]
nodes = { center = [0, 0], bottom = ["4 in", "-4 in"], top = ["-4 in", "-4 in"], tip = [0, "4 in"] }

[[bodies]]
name = "v2"
like = "v1"

[[bodies]]
name = "v3"
like = "v1"

[[cable_sets]]
bodies = ["v1", "v2", "v3"]
stiffness = "4.79 lbf/in"
cables = [{ name = "HB", from = "bottom", to = "bottom" }, { name = "HT", from = "top", to = "top" }, { name = "SB", from = "tip", to = "bottom" }, { name = "ST", from = "tip", to = "top" }]

[loads]
"v3.tip" = [0, -1]

[solve]
objective = "energy"
min_force_density = 0.5
min_rest_length = "1 cm"

[motion.generator]
type = "bend_chain_2d"
step = ["6 in", 0]
angle0 = "-90 deg"
sweep_min = 0
sweep_max = "18 deg"
center = [0, 0]
num_poses = 3
num_bodies = 3
"""

#: Two vertebrae standing on two pins, moved by keyframes.
KEYS = """\
tiso = 1
name = "keys"

[[bodies]]
name = "v1"
mass = "495 g"
nodes = { center = [0, 0], bottom = ["4 in", "-4 in"], top = ["-4 in", "-4 in"], tip = [0, "4 in"] }

[[bodies]]
name = "v2"
like = "v1"

[[cable_sets]]
bodies = ["v1", "v2"]
stiffness = 838.85753965
cables = [{ name = "HB", from = "bottom", to = "bottom" }, { name = "HT", from = "top", to = "top" }, { name = "SB", from = "tip", to = "bottom" }, { name = "ST", from = "tip", to = "top" }]

[supports]
pinned = ["v1.bottom", "v1.top"]

[solve]
objective = "2-norm"
min_force_density = "0.5 N/m"

[motion]
steps = 3

[[motion.keyframes]]
at = 0.0
pose = { v1 = [0, 0, "-90 deg"], v2 = ["6 in", 0, "-90 deg"] }

[[motion.keyframes]]
at = 1.0
pose = { v1 = [0, 0, "-90 deg"], v2 = ["6 in", "0.5 in", "-85 deg"] }
"""

#: Unit strings everywhere (section 3 of the brief).
UNITS = """\
tiso = 1
name = "units"

[[bodies]]
name = "frame"
anchored = true
nodes = { a = ["-10 cm", "20 cm"], b = ["10 cm", "20 cm"], c = ["-5 cm", "30 cm"], d = ["5 cm", "30 cm"] }

[[bodies]]
name = "box"
mass = "2 kg"
nodes = { l = ["-5 cm", 0], r = ["5 cm", 0] }

[[cables]]
name = "west"
from = "frame.a"
to = "box.l"
stiffness = "4.79 lbf/in"
min_rest_length = "1 cm"

[[cables]]
name = "east"
from = "frame.b"
to = "box.r"
stiffness = "4.79 lbf/in"

[[cables]]
name = "cross1"
from = "frame.c"
to = "box.r"
stiffness = "4.79 lbf/in"

[[cables]]
name = "cross2"
from = "frame.d"
to = "box.l"
stiffness = "4.79 lbf/in"

[loads]
"box.l" = ["1 N", 0]

[solve]
min_force_density = "0.5 N/m"

[[motion.poses]]
box = [0, "-2 cm", "15 deg"]
"""

ROBOTS = {"BASE": BASE, "CHAIN": CHAIN, "KEYS": KEYS, "UNITS": UNITS}

HERE = "  # HERE"

quiet = pytest.mark.filterwarnings("ignore::tiso.ReactionsNotUniqueWarning")


def sub(text: str, old: str, new: str, nth: int | None = None) -> str:
    """Replace `old` (which must occur once, or the `nth` occurrence) by `new`."""
    count = text.count(old)
    if nth is None:
        assert count == 1, (old, count)
        return text.replace(old, new)
    assert count > nth, (old, count)
    at = -1
    for _ in range(nth + 1):
        at = text.index(old, at + 1)
    return text[:at] + new + text[at + len(old) :]


def edit(text: str, *pairs: tuple[str, str]) -> str:
    """Several :func:`sub` edits in turn."""
    for old, new in pairs:
        text = sub(text, old, new)
    return text


def marked_lines(text: str) -> set[int]:
    return {i + 1 for i, line in enumerate(text.splitlines()) if line.endswith(HERE)}


def as_json(toml_text: str) -> str:
    return json.dumps(tomllib.loads(toml_text), indent=1)


def write(
    tmp_path: Path, text: str, suffix: str = ".toml", name: str = "robot"
) -> Path:
    p = tmp_path / f"{name}{suffix}"
    p.write_text(text, encoding="utf-8")
    return p


@quiet
@pytest.mark.parametrize("name", list(ROBOTS))
def test_hand_written_robots_load_and_solve(tmp_path, name):
    ex = tiso.load(write(tmp_path, ROBOTS[name]))
    assert ex.solve().success


# --------------------------------------------------------------------------- malformed files
def _case(
    id: str,
    text: str,
    field: str | tuple[str, ...],
    *contains: str,
    suffix: str = ".toml",
    xfail: str | None = None,
) -> Any:
    marks = [pytest.mark.xfail(strict=True, reason=xfail)] if xfail else []
    return pytest.param(text, suffix, field, contains, id=id, marks=marks)


def _cable_sets_extra(text: str) -> str:
    return sub(
        text,
        "[loads]",
        '[[cable_sets]]\nbodies = ["v2", "v3"]\n'
        'cables = [{ name = "HB", from = "top", to = "bottom" }]'
        + HERE
        + "\n\n[loads]",
    )


MALFORMED = [
    # ---- wrong types
    _case(
        "table-is-string",
        sub(
            BASE,
            "nodes = { left = [-0.5, 0.0], right = [0.5, 0.0] }",
            'nodes = "two ends"' + HERE,
        ),
        "bodies[1].nodes",
        "'two ends'",
    ),
    _case(
        "top-level-table-is-string",
        sub(
            sub(BASE, "[gravity]\ng = 9.81\n", ""),
            'four cables"\n',
            'four cables"\ngravity = "down"' + HERE + "\n",
        ),
        "gravity",
        "'down'",
    ),
    _case(
        "cable-name-is-number",
        sub(BASE, 'name = "east"', "name = 5" + HERE),
        "cables[1].name",
        "5",
    ),
    _case(
        "body-name-is-number",
        sub(BASE, 'name = "box"', "name = 7" + HERE),
        "bodies[1].name",
        "7",
    ),
    _case(
        "node-reference-is-number",
        sub(BASE, 'from = "frame.b"', "from = 3" + HERE),
        "cables[1].from",
        "3",
    ),
    _case(
        "nodes-is-list",
        sub(
            BASE,
            "nodes = { left = [-0.5, 0.0], right = [0.5, 0.0] }",
            "nodes = [[-0.5, 0.0], [0.5, 0.0]]" + HERE,
        ),
        "bodies[1].nodes",
        "expected a table",
    ),
    _case(
        "anchored-is-string",
        sub(BASE, "anchored = true", 'anchored = "yes"' + HERE),
        "bodies[0].anchored",
        "'yes'",
    ),
    # ---- missing fields
    _case("no-tiso", sub(BASE, "tiso = 1\n", ""), "", "tiso = 1"),
    _case(
        "no-bodies",
        BASE[: BASE.index("[[bodies]]")] + BASE[BASE.index("[[cables]]") :],
        "",
        "'bodies' is missing",
    ),
    _case(
        "cable-without-to",
        sub(
            sub(BASE, 'to = "box.left"\n', "", nth=1),
            "[[cables]]\n",
            "[[cables]]" + HERE + "\n",
            nth=3,
        ),
        "cables[3]",
        "'to' is missing",
    ),
    _case(
        "no-cables",
        BASE[: BASE.index("[[cables]]")] + BASE[BASE.index("[solve]") :],
        "",
        "no cables",
    ),
    # ---- format version
    _case(
        "version-2",
        sub(BASE, "tiso = 1", "tiso = 2" + HERE),
        "tiso",
        "unsupported format version 2",
    ),
    _case(
        "version-string",
        sub(BASE, "tiso = 1", 'tiso = "1"' + HERE),
        "tiso",
        "unsupported format version '1'",
    ),
    # ---- unknown fields
    _case(
        "unknown-top-level-field",
        sub(BASE, "[gravity]", "[gravty]" + HERE),
        "gravty",
        "unknown field 'gravty'; did you mean 'gravity'?",
    ),
    _case(
        "unknown-top-level-key",
        sub(
            BASE,
            'description = "a box hanging from four cables"',
            'descripton = "a box hanging from four cables"' + HERE,
        ),
        "descripton",
        "unknown field 'descripton'; did you mean 'description'?",
    ),
    _case(
        "unknown-cable-field",
        sub(BASE, "stiffness = 1000.0", "stifness = 1000.0" + HERE, nth=0),
        "cables[0].stifness",
        "unknown field 'stifness'; did you mean 'stiffness'?",
    ),
    # ---- unknown names, with the closest-name suggestion
    _case(
        "cable-unknown-node",
        sub(BASE, 'to = "box.left"', 'to = "box.lft"' + HERE, nth=1),
        "cables[3].to",
        "body 'box' has no node 'lft'; did you mean 'box.left'?",
    ),
    _case(
        "cable-unknown-body",
        sub(BASE, 'from = "frame.b"', 'from = "frme.b"' + HERE),
        "cables[1].from",
        "unknown body 'frme'; did you mean 'frame'?",
    ),
    _case(
        "cable-reference-without-dot",
        sub(BASE, 'from = "frame.b"', 'from = "frame"' + HERE),
        "cables[1].from",
        "'frame'",
    ),
    _case(
        "pinned-unknown-node",
        sub(
            BASE, "[solve]", '[supports]\npinned = ["box.lefft"]' + HERE + "\n\n[solve]"
        ),
        "supports.pinned[0]",
        "body 'box' has no node 'lefft'; did you mean 'box.left'?",
    ),
    _case(
        "loads-unknown-node",
        sub(BASE, "[solve]", '[loads]\n"box.rigth" = [0, -1]' + HERE + "\n\n[solve]"),
        "loads.box.rigth",
        "body 'box' has no node 'rigth'; did you mean 'box.right'?",
    ),
    _case(
        "equal-reactions-unknown-node",
        sub(
            BASE,
            "[solve]",
            '[supports]\npinned = ["box.left", "box.right"]\nequal_reactions = [["box.left", "box.rihgt"]]'
            + HERE
            + "\n\n[solve]",
        ),
        "supports.equal_reactions[0][1]",
        "body 'box' has no node 'rihgt'; did you mean 'box.right'?",
    ),
    _case(
        "cable-set-unknown-body",
        sub(
            CHAIN, 'bodies = ["v1", "v2", "v3"]', 'bodies = ["v1", "v2", "v33"]' + HERE
        ),
        "cable_sets[0].bodies[2]",
        "unknown body 'v33'; did you mean 'v3'?",
    ),
    _case(
        "cable-set-unknown-node",
        sub(
            sub(CHAIN, '{ name = "HT", from = "top"', '{ name = "HT", from = "tpo"'),
            'to = "top" }]\n',
            'to = "top" }]' + HERE + "\n",
        ),
        "cable_sets[0].cables[1].from",
        "body 'v1' has no node 'tpo'; did you mean 'v1.top'",
    ),
    _case(
        "pose-unknown-body",
        sub(BASE, "box = [0.0, 0.0, 0.0]", "bx = [0.0, 0.0, 0.0]" + HERE),
        "motion.poses[0].bx",
        "unknown body 'bx'; did you mean 'box'?",
    ),
    _case(
        "keyframe-pose-unknown-body",
        sub(
            KEYS,
            'v2 = ["6 in", "0.5 in", "-85 deg"] }',
            'v22 = ["6 in", "0.5 in", "-85 deg"] }' + HERE,
        ),
        "motion.keyframes[1].pose.v22",
        "unknown body 'v22'; did you mean 'v2'?",
    ),
    # ---- duplicates
    _case(
        "duplicate-body-name",
        sub(BASE, 'name = "box"', 'name = "frame"' + HERE),
        "bodies[1].name",
        "duplicate body name 'frame'",
    ),
    _case(
        "duplicate-cable-name",
        sub(
            sub(BASE, 'name = "cross2"', 'name = "west"' + HERE),
            "[[cables]]\n",
            "[[cables]]" + HERE + "\n",
            nth=3,
        ),
        "cables[3]",
        "duplicate cable name 'west' (also at cables[0])",
    ),
    _case(
        "two-cable-sets-same-name",
        _cable_sets_extra(CHAIN),
        "cable_sets[1].cables[0]",
        "duplicate cable name 'HB1' (also at cable_sets[0].cables[0])",
    ),
    # ---- units
    _case(
        "stiffness-in-lbf",
        sub(BASE, "stiffness = 1000.0", 'stiffness = "4.79 lbf"' + HERE, nth=0),
        "cables[0].stiffness",
        "'4.79 lbf' is not a stiffness (N/m)",
    ),
    _case(
        "mass-in-parsecs",
        sub(BASE, "mass = 2.0", 'mass = "10 parsecs"' + HERE),
        "bodies[1].mass",
        "'10 parsecs' is not a mass (kg)",
    ),
    _case(
        "stiffness-in-parsecs",
        sub(BASE, "stiffness = 1000.0", 'stiffness = "10 parsecs"' + HERE, nth=2),
        "cables[2].stiffness",
        "'10 parsecs' is not a stiffness (N/m)",
    ),
    _case(
        "coordinate-abc",
        edit(
            BASE,
            ("nodes = { left = [-0.5, 0.0]", 'nodes = { left = ["abc", 0.0]'),
            ("right = [0.5, 0.0] }\n", "right = [0.5, 0.0] }" + HERE + "\n"),
        ),
        "bodies[1].nodes.left[0]",
        "cannot read 'abc' as a length (m)",
    ),
    _case(
        "min-force-density-in-kg",
        sub(BASE, "min_force_density = 0.5", 'min_force_density = "3 kg"' + HERE),
        "solve.min_force_density",
        "'3 kg' is not a force density (N/m)",
    ),
    _case(
        "empty-unit-string",
        sub(BASE, "g = 9.81", 'g = ""' + HERE),
        "gravity.g",
        "''",
    ),
    # ---- counts
    _case(
        "count-as-string",
        sub(CHAIN, "num_poses = 3", 'num_poses = "3"' + HERE),
        "motion.generator.num_poses",
        "integer",
        "got '3'",
    ),
    _case(
        "count-with-unit",
        sub(CHAIN, "num_bodies = 3", 'num_bodies = "3 bodies"' + HERE),
        "motion.generator.num_bodies",
        "integer",
        "got '3 bodies'",
    ),
    _case(
        "steps-as-string",
        sub(KEYS, "steps = 3", 'steps = "3"' + HERE),
        "motion.steps",
        "'3'",
    ),
    _case(
        "count-zero",
        sub(CHAIN, "num_poses = 3", "num_poses = 0" + HERE),
        "motion.generator.num_poses",
        "integer",
        "got 0",
    ),
    # ---- generators
    _case(
        "unknown-generator-type",
        sub(CHAIN, 'type = "bend_chain_2d"', 'type = "bend_chain"' + HERE),
        "motion.generator.type",
        "'bend_chain'",
    ),
    _case(
        "unknown-generator-parameter",
        edit(
            CHAIN,
            ("sweep_max =", "sweep_mx ="),
            ('"18 deg"\n', '"18 deg"' + HERE + "\n"),
        ),
        "motion.generator.sweep_mx",
        "unknown parameter 'sweep_mx' of bend_chain_2d; did you mean 'sweep_max'?",
    ),
    _case(
        "missing-generator-parameter",
        sub(
            sub(CHAIN, "center = [0, 0]\n", ""),
            "[motion.generator]",
            "[motion.generator]" + HERE,
        ),
        "motion.generator",
        "bend_chain_2d needs parameter 'center'",
    ),
    _case(
        "generator-wrong-number-of-bodies",
        sub(
            sub(CHAIN, "num_bodies = 3", "num_bodies = 4" + HERE),
            "[motion.generator]",
            "[motion.generator]" + HERE,
        ),
        "motion.generator",
        "bend_chain_2d makes poses of 4 bodies, but the robot has 3",
    ),
    _case(
        "two-motion-kinds",
        sub(
            CHAIN,
            "[motion.generator]",
            "[[motion.poses]]"
            + HERE
            + "\nv2 = [0, 0, 0]\nv3 = [0, 0, 0]\n\n[motion.generator]"
            + HERE,
        ),
        "motion",
        "give one of poses, keyframes or generator, not poses and generator",
    ),
    # ---- cables
    _case(
        "cable-inside-one-body",
        sub(
            sub(BASE, 'to = "box.right"', 'to = "frame.c"' + HERE, nth=0),
            "[[cables]]\n",
            "[[cables]]" + HERE + "\n",
            nth=1,
        ),
        "cables[1]",
        "cable 'east' joins two nodes of body 'frame'",
    ),
    _case(
        "cable-set-inside-one-body",
        edit(
            CHAIN,
            ('bodies = ["v1", "v2", "v3"]', 'bodies = ["v1", "v1"]'),
            ("[[cable_sets]]\n", "[[cable_sets]]" + HERE + "\n"),
            ('to = "top" }]\n', 'to = "top" }]' + HERE + "\n"),
        ),
        "cable_sets[0].cables[0]",
        "joins two nodes of body 'v1'",
    ),
    # ---- non-finite numbers
    _case(
        "nan-stiffness",
        sub(BASE, "stiffness = 1000.0", "stiffness = nan" + HERE, nth=1),
        "cables[1].stiffness",
        "must be finite",
    ),
    _case(
        "inf-coordinate",
        edit(
            BASE,
            ("a = [-1.0, 1.0]", "a = [-inf, 1.0]"),
            ("d = [0.5, 1.5] }\n", "d = [0.5, 1.5] }" + HERE + "\n"),
        ),
        "bodies[0].nodes.a[0]",
        "must be finite",
    ),
    _case(
        "inf-gravity",
        sub(BASE, "g = 9.81", "g = inf" + HERE),
        "gravity.g",
        "must be finite",
    ),
    _case(
        "nan-load",
        sub(CHAIN, '"v3.tip" = [0, -1]', '"v3.tip" = [0, nan]' + HERE),
        "loads.v3.tip[1]",
        "must be finite",
    ),
    _case(
        "nan-in-pose",
        sub(BASE, "box = [0.1, 0.0, 0.05]", "box = [0.1, nan, 0.05]" + HERE),
        "motion.poses[1].box[1]",
        "must be finite",
    ),
    _case(
        "nan-keyframe-time",
        sub(
            KEYS.replace(
                "[[motion.keyframes]]\n", "[[motion.keyframes]]" + HERE + "\n"
            ),
            "at = 1.0",
            "at = nan" + HERE,
        ),
        ("motion.keyframes", "motion.keyframes[1].at"),
        "finite",
    ),
    _case(
        "inf-keyframe-time",
        sub(
            KEYS.replace(
                "[[motion.keyframes]]\n", "[[motion.keyframes]]" + HERE + "\n"
            ),
            "at = 1.0",
            "at = inf" + HERE,
        ),
        ("motion.keyframes", "motion.keyframes[1].at"),
        "finite",
    ),
    _case(
        "nan-in-transform",
        sub(
            BASE,
            "box = [0.0, 0.0, 0.0]",
            "box = [[1.0, 0.0, 0.0], [0.0, 1.0, nan], [0.0, 0.0, 1.0]]" + HERE,
        ),
        "motion.poses[0].box",
        "finite",
    ),
    # ---- bodies and nodes
    _case(
        "empty-body",
        edit(
            BASE,
            ("nodes = { left = [-0.5, 0.0], right = [0.5, 0.0] }", "nodes = {}" + HERE),
            ('bars = [["left", "right"]]\n', ""),
        ),
        "bodies[1].nodes",
        "{}",
    ),
    _case(
        "node-with-4-coordinates",
        sub(BASE, "right = [0.5, 0.0] }", "right = [0.5, 0.0, 0.0, 1.0] }" + HERE),
        "bodies[1].nodes.right",
        "expected at most 3 entries",
    ),
    _case(
        "node-with-4-coordinates-in-nodes-table",
        sub(
            BASE,
            "nodes = { left = [-0.5, 0.0], right = [0.5, 0.0] }\n",
            "[bodies.nodes]\nleft = [-0.5, 0.0]\nright = [0.5, 0.0, 0.0, 1.0]"
            + HERE
            + "\n",
        ),
        "bodies[1].nodes.right",
        "expected at most 3 entries",
    ),
    _case(
        "node-with-1-coordinate",
        sub(BASE, "right = [0.5, 0.0] }", "right = [0.5] }" + HERE),
        "bodies[1].nodes.right",
        "expected at least 2 entries",
    ),
    _case(
        "mixed-2d-3d-nodes-in-a-body",
        sub(BASE, "right = [0.5, 0.0] }", "right = [0.5, 0.0, 0.0] }" + HERE),
        "bodies[1].nodes.right",
        "node 'right' has 3 coordinates (the body's other nodes have 2): every node"
        " needs 2 (2D) or 3 (3D) coordinates",
    ),
    _case(
        "mixed-2d-3d-bodies",
        sub(
            BASE,
            "nodes = { left = [-0.5, 0.0], right = [0.5, 0.0] }",
            "nodes = { left = [-0.5, 0.0, 0.0], right = [0.5, 0.0, 0.0] }" + HERE,
        ),
        "bodies[1].nodes",
        "3",
    ),
    _case(
        "mass-and-masses",
        edit(
            BASE,
            (
                "mass = 2.0\n",
                "mass = 2.0" + HERE + "\nmasses = { left = 1.0 }" + HERE + "\n",
            ),
            ('[[bodies]]\nname = "box"', "[[bodies]]" + HERE + '\nname = "box"'),
        ),
        "bodies[1]",
        "give `mass` or `masses`, not both",
    ),
    _case(
        "mass-at-unknown-node",
        sub(BASE, "mass = 2.0", 'mass = { value = 2.0, at = "lefft" }' + HERE),
        "bodies[1].mass.at",
        "unknown node 'lefft'; did you mean 'left'?",
    ),
    _case(
        "negative-mass",
        sub(BASE, "mass = 2.0", "mass = -2.0" + HERE),
        "bodies[1].mass",
        "-2",
    ),
    _case(
        "bar-unknown-node",
        sub(BASE, 'bars = [["left", "right"]]', 'bars = [["left", "rigt"]]' + HERE),
        ("bodies[1].bars", "bodies[1].bars[0]"),
        "'rigt'",
    ),
    _case(
        "like-later-body",
        sub(CHAIN, 'like = "v1"', 'like = "v3"' + HERE, nth=0),
        "bodies[1].like",
        "`like` names unknown body 'v3' (it must be an earlier body)",
    ),
    _case(
        "like-unknown-body",
        sub(CHAIN, 'like = "v1"', 'like = "v11"' + HERE, nth=1),
        "bodies[2].like",
        "`like` names unknown body 'v11'; did you mean 'v1'?",
    ),
    _case(
        "body-without-nodes",
        edit(
            sub(CHAIN, 'like = "v1"\n', "", nth=1),
            (
                '[[bodies]]\nname = "v3"\n',
                "[[bodies]]" + HERE + '\nname = "v3"' + HERE + "\n",
            ),
        ),
        "bodies[2]",
        "a body needs `nodes`",
    ),
    # ---- values the model rejects: still located
    _case(
        "negative-gravity",
        sub(BASE, "g = 9.81", "g = -9.81" + HERE),
        "gravity.g",
        "-9.81",
    ),
    _case(
        "zero-gravity-direction",
        sub(BASE, "g = 9.81", "g = 9.81\ndirection = [0, 0]" + HERE),
        "gravity.direction",
        "zero",
    ),
    _case(
        "pinned-twice",
        sub(
            BASE,
            "[solve]",
            '[supports]\npinned = ["box.left", "box.left"]' + HERE + "\n\n[solve]",
        ),
        ("supports.pinned", "supports.pinned[1]"),
        "twice",
    ),
    _case(
        "cable-end-with-two-dots",
        sub(BASE, 'from = "frame.a"', 'from = "frame.a.x"' + HERE),
        "cables[0].from",
        "expected 'body.node'",
        "'frame.a.x'",
    ),
    _case(
        "body-name-with-a-dot",
        sub(BASE, 'name = "box"', 'name = "box.1"' + HERE),
        "bodies[1].name",
        "without a dot",
        "'box.1'",
    ),
    _case(
        "pinned-node-without-a-dot",
        sub(BASE, "[solve]", '[supports]\npinned = ["boxleft"]' + HERE + "\n\n[solve]"),
        "supports.pinned[0]",
        "expected 'body.node'",
    ),
    _case(
        "node-with-four-coordinates",
        sub(BASE, "left = [-0.5, 0.0]", "left = [-0.5, 0.0, 1.0, 2.0]").replace(
            "nodes = { left = [-0.5, 0.0, 1.0, 2.0], right = [0.5, 0.0] }",
            "nodes = { left = [-0.5, 0.0, 1.0, 2.0], right = [0.5, 0.0] }" + HERE,
        ),
        "bodies[1].nodes.left",
        "at most 3",
    ),
    _case(
        "node-with-a-long-list",
        sub(
            BASE,
            "left = [-0.5, 0.0]",
            "left = [" + ", ".join(["0.5"] * 300) + "]",
        ).replace(
            "right = [0.5, 0.0] }",
            "right = [0.5, 0.0] }" + HERE,
        ),
        "bodies[1].nodes.left",
        "at most 3",
    ),
    _case(
        "empty-body-name",
        sub(BASE, 'name = "box"', 'name = ""' + HERE),
        "bodies[1].name",
        "empty",
    ),
    _case(
        "cable-set-negative-stiffness",
        sub(CHAIN, 'stiffness = "4.79 lbf/in"', 'stiffness = "-4.79 lbf/in"' + HERE),
        "cable_sets[0].stiffness",
        "stiffness must be finite and > 0",
    ),
    _case(
        "cable-set-negative-min-force-density",
        sub(
            CHAIN,
            'stiffness = "4.79 lbf/in"',
            'stiffness = "4.79 lbf/in"\nmin_force_density = -1' + HERE,
        ),
        "cable_sets[0].min_force_density",
        "min_force_density must be finite and ≥ 0",
    ),
    _case(
        "cable-in-set-zero-max-tension",
        sub(
            CHAIN,
            '{ name = "HT", from = "top", to = "top" }',
            '{ name = "HT", from = "top", to = "top", max_tension = 0 }',
            nth=None,
        ).replace('to = "top" }]\n', 'to = "top" }]' + HERE + "\n"),
        "cable_sets[0].cables[1].max_tension",
        "max_tension must be finite and > 0",
    ),
    _case(
        "cable-negative-stiffness",
        sub(BASE, "stiffness = 1000.0", "stiffness = -1000.0" + HERE, nth=2),
        "cables[2].stiffness",
        "stiffness must be finite and > 0",
    ),
    _case(
        "negative-solve-min-force-density",
        sub(BASE, "min_force_density = 0.5", "min_force_density = -1" + HERE),
        "solve.min_force_density",
        "-1",
    ),
    _case(
        "zero-max-tension",
        sub(
            BASE,
            "min_force_density = 0.5",
            "min_force_density = 0.5\nmax_tension = 0" + HERE,
        ),
        "solve.max_tension",
        "max_tension",
    ),
    _case(
        "objective-typo",
        sub(
            BASE,
            "min_force_density = 0.5",
            'min_force_density = 0.5\nobjective = "enrgy"' + HERE,
        ),
        "solve.objective",
        """'enrgy' is not valid here (expected "energy", "2-norm" or an array of""",
    ),
    _case(
        "objective-wrong-length",
        sub(
            BASE,
            "min_force_density = 0.5",
            "min_force_density = 0.5\nobjective = [1.0, 1.0]" + HERE,
        ),
        "solve.objective",
        "objective",
    ),
    _case(
        "node-prefix-unknown-body",
        sub(
            CHAIN,
            'stiffness = "4.79 lbf/in"',
            'stiffness = "4.79 lbf/in"\nnode_prefix = { v9 = "x" }' + HERE,
        ),
        "cable_sets[0].node_prefix.v9",
        "v9",
    ),
    _case(
        "transform-bad-bottom-row",
        sub(
            BASE,
            "box = [0.0, 0.0, 0.0]",
            "box = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [5.0, 5.0, 5.0]]" + HERE,
        ),
        "motion.poses[0].box",
        "transform",
    ),
    _case(
        "3d-generator-for-2d-robot",
        edit(
            CHAIN,
            (
                CHAIN[CHAIN.index('type = "bend_chain_2d"') :],
                'type = "arc_x_3d"'
                + HERE
                + "\nx0 = 0\nxf = 1\nheight = 1\nnum_bodies = 3\n",
            ),
            ("[motion.generator]", "[motion.generator]" + HERE),
        ),
        ("motion.generator", "motion.generator.type"),
        "3D",
    ),
    # ---- motion
    _case(
        "keyframes-decreasing",
        sub(
            KEYS.replace(
                "[[motion.keyframes]]\n", "[[motion.keyframes]]" + HERE + "\n"
            ),
            "at = 1.0",
            "at = -1.0" + HERE,
        ),
        ("motion.keyframes", "motion.keyframes[1].at"),
        "keyframe times `at` must increase",
    ),
    _case(
        "pose-missing-free-body",
        sub(
            sub(BASE, "box = [0.1, 0.0, 0.05]", "frame = [0.0, 0.0, 0.0]"),
            "[[motion.poses]]",
            "[[motion.poses]]" + HERE,
            nth=1,
        ),
        "motion.poses[1]",
        "no pose for bodies ['box']",
    ),
    _case(
        "transform-not-a-rotation",
        sub(
            BASE,
            "box = [0.0, 0.0, 0.0]",
            "box = [[2.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]" + HERE,
        ),
        "motion.poses[0].box",
        "rotation",
    ),
    _case(
        "transform-not-a-rotation-in-motion-table",
        sub(
            BASE,
            "[[motion.poses]]\nbox = [0.0, 0.0, 0.0]\n\n[[motion.poses]]\nbox = [0.1, 0.0, 0.05]\n",
            "[motion]\nposes = [\n  { box = [0.0, 0.0, 0.0] },\n  { box = [[2.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]] },"
            + HERE
            + "\n]\n",
        ),
        "motion.poses[1].box",
        "rotation",
    ),
    _case(
        "pose-wrong-length",
        sub(
            BASE,
            "[[motion.poses]]\nbox = [0.0, 0.0, 0.0]\n\n[[motion.poses]]\nbox = [0.1, 0.0, 0.05]\n",
            "[motion]\nposes = [{ box = [0.0, 0.0, 0.0, 0.0] }]" + HERE + "\n",
        ),
        "motion.poses[0].box",
        "[0.0, 0.0, 0.0, 0.0]",
    ),
    # ---- syntax, files
    _case(
        "invalid-toml",
        sub(BASE, "mass = 2.0", "mass = 2.0.0" + HERE),
        "",
        "not valid TOML",
    ),
    _case(
        "invalid-toml-unclosed-string",
        sub(BASE, 'name = "east"', 'name = "east' + HERE),
        "",
        "not valid TOML",
    ),
    # ---- JSON
    _case(
        "json-nodes-is-list",
        as_json(
            sub(
                BASE,
                "nodes = { left = [-0.5, 0.0], right = [0.5, 0.0] }",
                "nodes = [[-0.5, 0.0], [0.5, 0.0]]",
            )
        ),
        "bodies[1].nodes",
        "expected a table",
        suffix=".json",
    ),
    _case(
        "json-nan",
        sub(as_json(BASE), '"stiffness": 1000.0', '"stiffness": NaN', nth=0),
        "cables[0].stiffness",
        "must be finite",
        suffix=".json",
    ),
    _case(
        "json-infinity",
        sub(as_json(BASE), "1.5", "Infinity", nth=0),
        "bodies[0].nodes.c[1]",
        "must be finite",
        suffix=".json",
    ),
    _case(
        "json-unknown-node",
        as_json(sub(BASE, 'to = "box.left"', 'to = "box.lft"', nth=1)),
        "cables[3].to",
        "did you mean 'box.left'?",
        suffix=".json",
    ),
    _case(
        "json-version",
        sub(as_json(BASE), '"tiso": 1', '"tiso": 1.5'),
        "tiso",
        "unsupported format version 1.5",
        suffix=".json",
    ),
    _case(
        "json-top-level-list", "[1, 2]\n", "", "table/object at the top", suffix=".json"
    ),
]


@pytest.mark.parametrize(("text", "suffix", "field", "contains"), MALFORMED)
def test_malformed_file(tmp_path, text, suffix, field, contains):
    p = write(tmp_path, text, suffix)
    with pytest.raises(tiso.FileError) as err:
        tiso.load(p)
    e = err.value
    msg = str(e)
    assert e.path == str(p)
    assert str(p) in msg
    fields = field if isinstance(field, tuple) else (field,)
    assert e.field in fields, msg
    if e.field:
        assert f": {e.field}: " in msg, msg
    for part in contains:
        assert part in msg, msg
    assert "\n" not in msg
    # what is expected, in words: never a raw schema pattern or a huge value
    assert "^[" not in msg and "does not match" not in msg, msg
    assert len(msg) < 400, msg
    if suffix == ".toml":
        lines = marked_lines(text)
        if lines:
            assert e.line in lines, (e.line, sorted(lines), msg)
            assert f"{p}:{e.line}: " in msg
        else:
            assert e.line is None, msg


def test_invalid_json_has_the_parser_line(tmp_path):
    text = as_json(BASE)
    lines = text.splitlines()
    k = next(i for i, line in enumerate(lines) if '"mass"' in line)
    lines[k] = lines[k].replace("2.0,", "2.0,,")
    p = write(tmp_path, "\n".join(lines), ".json")
    with pytest.raises(tiso.FileError) as err:
        tiso.load(p)
    assert err.value.line == k + 1
    assert "not valid JSON" in str(err.value) and f"{p}:{k + 1}: " in str(err.value)


def test_missing_file(tmp_path):
    p = tmp_path / "nowhere" / "robot.toml"
    with pytest.raises(tiso.FileError) as err:
        tiso.load(p)
    assert str(p) in str(err.value) and "no such file" in str(err.value)
    assert err.value.line is None and err.value.field == ""


def test_file_error_is_a_model_error():
    assert issubclass(tiso.FileError, tiso.ModelError)
    assert issubclass(tiso.FileError, tiso.TensegrityError)


def test_malformed_cases_are_distinct_edits():
    # unique ids; every TOML edit changes its robot and, but for the syntax
    # errors, is still TOML, so that the error is tiso's and not the parser's
    ids = [p.id for p in MALFORMED]
    assert len(ids) == len(set(ids))
    for p in MALFORMED:
        text, suffix = p.values[0], p.values[1]
        if suffix == ".toml":
            assert text not in ROBOTS.values(), p.id
            if not p.id.startswith("invalid-toml"):
                tomllib.loads(text)


# Crashes that long fuzzing campaigns found (minimal reproductions; `was` says
# how each crashed before it was fixed). Loading and solving the first pose
# must raise nothing but tiso's own errors.
def _crash(
    id: str, text: str, was: str, suffix: str = ".toml", fixed: bool = True
) -> Any:
    marks = [] if fixed else [pytest.mark.xfail(strict=True, reason=was)]
    return pytest.param(text, suffix, id=id, marks=marks)


_PINT = "pint raised {} for this unit string and units.to_si did not catch it"
KNOWN_CRASHES = [
    _crash(
        "unit-open-paren",
        sub(BASE, "g = 9.81", 'g = "("'),
        _PINT.format("tokenize.TokenError"),
    ),
    _crash(
        "unit-unbalanced-paren",
        sub(BASE, "a = [-1.0, 1.0]", 'a = ["1 m)", 1.0]'),
        _PINT.format("tokenize.TokenError"),
    ),
    _crash(
        "unit-trailing-operator",
        sub(BASE, "mass = 2.0", 'mass = "1 kg +"'),
        _PINT.format("AssertionError"),
    ),
    _crash(
        "unit-lone-quote",
        sub(BASE, "mass = 2.0", 'mass = "\'"'),
        _PINT.format("AssertionError"),
    ),
    _crash(
        "unit-lone-dot",
        sub(BASE, "mass = 2.0", 'mass = "."'),
        _PINT.format("AssertionError"),
    ),
    _crash(
        "unit-control-character",
        sub(BASE, "mass = 2.0", 'mass = "\\u0002"'),
        _PINT.format("AssertionError"),
    ),
    _crash(
        "unit-division-by-zero",
        sub(BASE, "mass = 2.0", 'mass = "1/0 kg"'),
        _PINT.format("ZeroDivisionError"),
    ),
    _crash(
        "unit-int-overflow",
        sub(BASE, "mass = 2.0", 'mass = "10**400 kg"'),
        _PINT.format("OverflowError"),
    ),
    _crash(
        "huge-steps",
        sub(KEYS, "steps = 3", "steps = 1000000000000000000000000000000"),
        "keyframes `steps` had no upper bound: np.linspace raised ValueError (Maximum allowed size exceeded)",
    ),
    _crash(
        "huge-num-poses",
        sub(CHAIN, "num_poses = 3", "num_poses = 1000000000000000000000000000000"),
        "generator counts had no upper bound: np.zeros raised ValueError (Maximum allowed dimension exceeded)",
    ),
    _crash(
        "huge-mass",
        sub(BASE, "mass = 2.0", "mass = 1e308"),
        "a mass of 1e308 kg loaded, then solving raised scipy's ValueError (array must not contain infs or NaNs) from _qp.py",
    ),
    _crash(
        "huge-gravity",
        sub(BASE, "g = 9.81", "g = 1e308"),
        "g = 1e308 loaded, then solving raised scipy's ValueError (array must not contain infs or NaNs) from _qp.py",
    ),
    _crash(
        "huge-coordinate-3d",
        sub(
            json.dumps(example_to_dict(tiso.load_example("particle-box"))),
            "[0.15, 0.2, 0.7",
            "[1e308, 0.2, 0.7",
        ),
        "a pose at 1e308 m loaded, then solving raised scipy's ValueError (linprog: c must not contain inf/nan) from _qp._diagnose",
        suffix=".json",
    ),
]


@pytest.mark.parametrize(("text", "suffix"), KNOWN_CRASHES)
def test_known_crash_is_a_clean_error(tmp_path, text, suffix):
    _exercise(write(tmp_path, text, suffix))


def _deep_toml(depth: int) -> str:
    return sub(
        BASE,
        "nodes = { left = [-0.5, 0.0], right = [0.5, 0.0] }",
        "nodes = { left = " + "[" * depth + "]" * depth + ", right = [0.5, 0.0] }",
    )


def _deep_json(depth: int) -> str:
    doc = json.loads(as_json(BASE))
    text = json.dumps(doc)
    return text.replace('"left": [-0.5, 0.0]', '"left": ' + "[" * depth + "]" * depth)


@pytest.mark.parametrize(
    ("text", "suffix"),
    [
        (_deep_toml(3000), ".toml"),  # beyond the parser's recursion
        (_deep_json(3000), ".json"),
        (_deep_json(200), ".json"),  # parses, but no robot file is so deep
        (_deep_toml(200), ".toml"),
    ],
    ids=["toml-3000", "json-3000", "json-200", "toml-200"],
)
@pytest.mark.parametrize("command", ["check", "solve"])
def test_deeply_nested_file_is_one_clear_error(tmp_path, capsys, text, suffix, command):
    p = write(tmp_path, text, suffix)
    with pytest.raises(tiso.FileError, match="nested too deeply") as err:
        tiso.load(p)
    assert len(str(err.value)) < 300
    assert main([command, str(p)]) == 1
    captured = capsys.readouterr()
    assert captured.err.count("\n") == 1 and "nested too deeply" in captured.err
    assert "Traceback" not in captured.err and "RecursionError" not in captured.err


def test_deeply_nested_dict_is_refused_where_it_is():
    from tiso.files import example_from_dict

    doc = tomllib.loads(BASE)
    deep: list = []
    for _ in range(100):
        deep = [deep]
    doc["bodies"][1]["nodes"]["left"] = deep
    with pytest.raises(tiso.FileError, match="nested too deeply") as err:
        example_from_dict(doc)
    assert err.value.field == "bodies[1].nodes.left"


def _many_poses(count: int, bad: str | None = None, at: int = -1) -> str:
    """BASE with `count` explicit poses (the box swinging), one of them `bad`."""
    head = BASE[: BASE.index("[[motion.poses]]")]
    rows = []
    for t in range(count):
        pose = f"[{0.01 * np.sin(t):.6f}, {-0.001 * t:.6f}, {0.02 * np.cos(t):.6f}]"
        rows.append(f"  {{ box = {bad if t == at and bad else pose} }},")
    return head + "[motion]\nposes = [\n" + "\n".join(rows) + "\n]\n"


def test_explicit_poses_are_validated_as_arrays(tmp_path, monkeypatch):
    # 666,666 poses took 313 s to check, mostly validating every number of
    # every pose one by one: poses are checked as arrays, so neither the
    # schema nor the unit conversion sees them pose by pose
    import jsonschema

    import tiso.files as files

    T = 3000
    p = write(tmp_path, _many_poses(T))
    seen, conversions = [], [0]
    iter_errors = jsonschema.Draft202012Validator.iter_errors

    def spy(self, instance, *a, **k):
        if isinstance(instance, dict) and "tiso" in instance:  # the document
            seen.append(len(instance.get("motion", {}).get("poses", [])))
        return iter_errors(self, instance, *a, **k)

    to_si = files.to_si

    def counting(*a, **k):
        conversions[0] += 1
        return to_si(*a, **k)

    monkeypatch.setattr(jsonschema.Draft202012Validator, "iter_errors", spy)
    monkeypatch.setattr(files, "to_si", counting)
    ex = tiso.load(p)
    assert seen == [1]  # the schema saw one pose, for its shape
    assert conversions[0] < 50  # the robot's numbers, none of the poses'
    assert ex.poses.shape == (T, 2, 3)
    doc = tomllib.loads(p.read_text())
    expected = np.array([[[0, 0, 0], pose["box"]] for pose in doc["motion"]["poses"]])
    np.testing.assert_array_equal(ex.poses, expected)


@pytest.mark.parametrize(
    ("bad", "field", "contains"),
    [
        ("[0.1, nan, 0.0]", "motion.poses[1234].box[1]", "must be finite"),
        ('[0.1, "2 cm", true]', "motion.poses[1234].box[2]", "True"),
        (
            "[0.1, 0.2]",
            "motion.poses[1234].box",
            "is 3 numbers (x, y, angle), or a 3 x 3 transform; got 2",
        ),
        ('[0.1, "2 cm", "5 deg"]', None, None),  # units: read, pose by pose
    ],
)
def test_array_poses_still_locate_their_errors(tmp_path, bad, field, contains):
    p = write(tmp_path, _many_poses(2000, bad, at=1234))
    if field is None:
        ex = tiso.load(p)
        assert ex.poses[1234, 1].tolist() == [0.1, 0.02, float(np.deg2rad(5))]
        return
    with pytest.raises(tiso.FileError) as err:
        tiso.load(p)
    assert err.value.field == field and contains in str(err.value)


@pytest.mark.parametrize("suffix", [".toml", ".json"])
def test_a_byte_order_mark_is_read_past(tmp_path, suffix):
    # editors on Windows write a UTF-8 byte-order mark at the start
    text = BASE if suffix == ".toml" else as_json(BASE)
    plain = tiso.load(write(tmp_path, text, suffix, name="plain"))
    p = tmp_path / f"bom{suffix}"
    p.write_bytes(b"\xef\xbb\xbf" + text.encode("utf-8"))
    ex = tiso.load(p)
    assert example_to_dict(ex) == {**example_to_dict(plain), "name": "hang"}
    # and a mistake in it is still on its line
    p.write_bytes(
        b"\xef\xbb\xbf" + sub(BASE, 'to = "box.left"', 'to = "box.lft"', nth=0).encode()
    )
    if suffix == ".toml":
        with pytest.raises(tiso.FileError) as err:
            tiso.load(p)
        assert err.value.line == BASE.splitlines().index('to = "box.left"') + 1


def _far_node_robot() -> tiso.Robot:
    frame = tiso.Body(
        "frame",
        {"a": (-1.0, 1.0), "b": (1.0, 1.0), "far": (1e13, 0.0)},
        anchored=True,
    )
    bar = tiso.Body("bar", {"l": (-0.5, 0.0), "r": (0.5, 0.0)}, mass=2.0)
    return tiso.Robot(
        [frame, bar],
        [
            tiso.Cable("left", "frame.a", "bar.l"),
            tiso.Cable("right", "frame.b", "bar.r"),
            tiso.Cable("long", "frame.far", "bar.r"),
        ],
    )


def test_a_far_node_does_not_make_other_cables_zero_length():
    # lengths are compared with their own ends' coordinates, not with the
    # spread of the whole robot (1e13 m here)
    robot = _far_node_robot()
    X = robot.node_coordinates([[0, 0, 0], [0, 0, 0]])
    np.testing.assert_allclose(robot.check_cable_lengths(X)[:2], np.hypot(0.5, 1.0))
    X[robot.node_names.index("bar.l")] = X[robot.node_names.index("frame.a")]
    with pytest.raises(tiso.PoseError, match="'left' have zero length") as err:
        robot.check_cable_lengths(X)
    assert "'right'" not in str(err.value)


@pytest.mark.parametrize("compiled", [False, True])
def test_a_far_node_does_not_make_the_solver_call_other_cables_zero_length(compiled):
    # the pose kernel's zero-length rule is the model's: a length against
    # its own ends' coordinates
    robot = _far_node_robot()
    try:
        tiso.solve_inverse_statics(
            robot, [[0, 0, 0], [0, 0, 0]], objective="2-norm", compiled=compiled
        )
    except tiso.PoseError:  # (zero length is the one wrong answer)
        raise
    except tiso.TensegrityError:
        pass  # infeasible or badly scaled is an answer
    pose = np.zeros((2, 3))
    X = robot.node_coordinates(pose)
    pose[1, :2] = (
        X[robot.node_names.index("frame.a")] - X[robot.node_names.index("bar.l")]
    )
    with pytest.raises(tiso.PoseError, match="'left' have zero length") as err:
        tiso.solve_inverse_statics(robot, pose, objective="2-norm", compiled=compiled)
    assert "'right'" not in str(err.value)


# --------------------------------------------------------------------------- round trips
@quiet
@pytest.mark.parametrize("suffix", [".toml", ".json"])
@pytest.mark.parametrize("name", tiso.EXAMPLE_NAMES)
def test_round_trip_examples(tmp_path, name, suffix):
    ex = tiso.load_example(name)
    first = tiso.load(tiso.save(ex, tmp_path / f"a{suffix}"))
    second = tiso.load(tiso.save(first, tmp_path / f"b{suffix}"))
    for got in (first, second):
        assert robot_to_dict(got.robot) == robot_to_dict(ex.robot)
        assert got.poses.shape == ex.poses.shape
        assert np.array_equal(got.poses, ex.poses)
        assert example_to_dict(got) == example_to_dict(ex)
        if ex.calibration_pose is None:
            assert got.calibration_pose is None
        else:
            assert np.array_equal(got.calibration_pose, ex.calibration_pose)
        assert got.options.keys() == ex.options.keys()
        for key, value in ex.options.items():
            assert np.array_equal(np.asarray(got.options[key]), np.asarray(value)), key
    # the same text again: saving is deterministic
    assert (tmp_path / f"a{suffix}").read_text() == (
        tmp_path / f"b{suffix}"
    ).read_text()


@pytest.mark.parametrize("suffix", [".toml", ".json"])
@pytest.mark.parametrize("name", list(ROBOTS))
def test_round_trip_hand_written(tmp_path, name, suffix):
    ex = tiso.load(write(tmp_path, ROBOTS[name]))
    again = tiso.load(tiso.save(ex, tmp_path / f"again{suffix}"))
    assert robot_to_dict(again.robot) == robot_to_dict(ex.robot)
    assert np.array_equal(again.poses, ex.poses)
    assert example_to_dict(again) == example_to_dict(ex)


@pytest.mark.parametrize("name", list(ROBOTS))
def test_json_and_toml_of_a_file_agree(tmp_path, name):
    a = tiso.load(write(tmp_path, ROBOTS[name]))
    b = tiso.load(write(tmp_path, as_json(ROBOTS[name]), ".json"))
    assert example_to_dict(a) == example_to_dict(b)


def test_a_saved_toml_file_reads_like_a_hand_written_one(tmp_path):
    """One line a node, a bar list and a cable; the name first (tomli-w
    wrote every number on a line of its own: 117 lines for two vertebrae)."""
    text = tiso.save(tiso.load_example("spine2d-single"), tmp_path / "s.toml")
    lines = text.read_text().splitlines()
    assert lines[:3] == [
        "tiso = 1",
        'name = "spine2d-single"',
        'description = "2D spine, two vertebrae, pinned left vertebra, one pose"',
    ]
    assert lines[3] == "cables = ["
    assert (
        '    {name = "HB1", from = "v1.bottom", to = "v2.bottom",'
        " stiffness = 838.85753965}," in lines
    )
    assert (
        'bars = [["center", "bottom"], ["center", "top"], ["center", "tip"]]' in lines
    )
    assert "bottom = [0.1016, -0.1016]" in lines
    assert len(lines) <= 60  # (56 with tomlkit 0.15)


def test_save_refuses_non_finite(tmp_path):
    ex = tiso.load(write(tmp_path, BASE))
    bad = tiso.Example(ex.name, ex.summary, ex.robot, ex.poses * np.nan)
    with pytest.raises(tiso.ModelError, match="non-finite"):
        tiso.save(bad, tmp_path / "bad.toml")
    assert not list(tmp_path.glob("bad*")) and not list(tmp_path.glob(".bad*"))


# --------------------------------------------------------------------------- units
LBF_PER_IN = Fraction("4.4482216152605") / Fraction("0.0254")  # N/m, exactly
#: 15 deg in rad, correctly rounded (pint defines pi to 50 digits)
DEG_15 = float(
    Fraction("3.1415926535897932384626433832795028841971693993751") * 15 / 180
)


def test_units_convert_to_si(tmp_path):
    ex = tiso.load(write(tmp_path, UNITS))
    r = ex.robot
    frame, box = r.bodies
    assert frame.local_coordinates.tolist() == [
        [-0.1, 0.2],
        [0.1, 0.2],
        [-0.05, 0.3],
        [0.05, 0.3],
    ]
    assert box.local_coordinates.tolist() == [[-0.05, 0.0], [0.05, 0.0]]
    assert box.node_masses.tolist() == [1.0, 1.0]  # "2 kg" spread over two nodes
    west, *others = r.cables
    assert west.min_rest_length == 0.01
    assert all(c.min_rest_length is None for c in others)
    exact = float(Fraction("4.79") * LBF_PER_IN)
    for c in r.cables:
        assert c.stiffness == pytest.approx(exact, rel=1e-15, abs=0)
    assert r.load_vectors[r.node_names.index("box.l")].tolist() == [1.0, 0.0]
    assert ex.options == {"min_force_density": 0.5}
    assert ex.poses.shape == (1, 2, 3)
    assert ex.poses[0, 1].tolist() == [0.0, -0.02, DEG_15]
    traj = ex.solve()
    assert traj.success
    assert np.all(traj.tensions > 0)


#: unit strings that made pint compute for minutes (9**9**9 has 370 million
#: digits) or overflow: refused by tiso's own limits before pint sees them
UNIT_BOMBS = [
    ("9**9**9 kg", "power"),
    ("9^9^9 kg", "power"),
    ("2 ** 3 ** 4 kg", "power"),
    ("2**-1000000 kg", "exponent"),
    ("kg**1000000", "exponent"),
    ("(kg**100)**100", "too large"),
    ("((9**100)**100)**100 kg", "too large"),
    ("1e999999 kg", "too large"),
    ("1" * 300 + " kg", "long"),
    ("(" * 60 + "1" + ")" * 60 + " kg", "long"),
    ("2 kg ** (3 ** 4)", "exponent"),
    ("2 kg @ 3", "cannot read"),
]


@pytest.mark.parametrize(("text", "why"), UNIT_BOMBS)
def test_unit_strings_past_the_limits_are_refused_before_pint(text, why, monkeypatch):
    import tiso.units as units

    def no_pint():
        raise AssertionError(f"pint was given {text!r}")

    monkeypatch.setattr(units, "_registry", no_pint)
    with pytest.raises(tiso.ModelError, match=why) as err:
        units.to_si(text, "mass", "bodies[1].mass")
    assert str(err.value).startswith("bodies[1].mass: ")
    assert len(str(err.value)) < 300


@pytest.mark.parametrize(
    ("text", "kind", "expected"),
    [
        ("(1/2) kg", "mass", 0.5),
        ("1/2 kg", "mass", 0.5),
        ("9.81 m/s**2", "acceleration", 9.81),
        ("9.81 m / s ^ 2", "acceleration", 9.81),
        ("2 kg*m/m", "mass", 2.0),
        ("1e3 g", "mass", 1.0),
        ("10**3 g", "mass", 1.0),
        ("1 (kg)", "mass", 1.0),
        ("-4 in", "length", -0.1016),
        ("4.79 lbf/in", "stiffness", float(Fraction("4.79") * LBF_PER_IN)),
        ("1 kg m**2 / m**2", "mass", 1.0),
    ],
)
def test_unit_strings_within_the_limits_still_read(text, kind, expected):
    from tiso.units import to_si

    assert to_si(text, kind, "x") == pytest.approx(expected, rel=1e-15)


def test_unit_bomb_in_a_file_is_one_clear_error(tmp_path, capsys):
    p = write(tmp_path, sub(BASE, "mass = 2.0", 'mass = "9**9**9 kg"'))
    assert main(["check", str(p)]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "bodies[1].mass" in err and "power" in err


def test_lbf_per_inch_is_exact(tmp_path):
    ex = tiso.load(write(tmp_path, UNITS))
    assert ex.robot.cables[0].stiffness == float(Fraction("4.79") * LBF_PER_IN)


@pytest.mark.parametrize(
    ("text", "kind", "expected"),
    [
        ("10 cm", "length", 0.1),
        ("-5 cm", "length", -0.05),
        ("15 deg", "angle", DEG_15),
        ("2 kg", "mass", 2.0),
        ("495 g", "mass", 0.495),
        ("1 N", "force", 1.0),
        ("0.5 N/m", "force_density", 0.5),
        ("9.81 m/s^2", "acceleration", 9.81),
        ("2.5", "length", 2.5),
        (3, "mass", 3.0),
    ],
)
def test_to_si_exact(text, kind, expected):
    from tiso.units import to_si

    assert to_si(text, kind, "x") == expected


# --------------------------------------------------------------------------- fuzzing
def _explicit_docs() -> list[dict[str, Any]]:
    docs = [tomllib.loads(t) for t in ROBOTS.values()]
    for name in ("spine2d-single", "particle-box", "spine3d-single"):
        docs.append(json.loads(json.dumps(example_to_dict(tiso.load_example(name)))))
    return docs


SEED_DOCS = _explicit_docs()
SEED_TEXTS = list(ROBOTS.values()) + [as_json(BASE)]

SPECIAL = [
    math.nan,
    math.inf,
    -math.inf,
    1e308,
    -1e308,
    10**30,
    -1,
    0,
    -0.0,
    1e-300,
    True,
    "",
    "nan",
    "inf m",
    "1e999 m",
    "-1 kg",
    "10 parsecs",
    None,
]

json_scalars = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-1000, 1000),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=8),
    st.sampled_from(SPECIAL),
)
json_values = st.recursive(
    json_scalars,
    lambda inner: st.one_of(
        st.lists(inner, max_size=4),
        st.dictionaries(st.text(max_size=6), inner, max_size=3),
    ),
    max_leaves=6,
)


def _paths(obj: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    out = [prefix]
    if isinstance(obj, dict):
        for k, v in obj.items():
            out += _paths(v, (*prefix, k))
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            out += _paths(v, (*prefix, i))
    return out


def _get(doc: Any, path: tuple[Any, ...]) -> Any:
    for p in path:
        doc = doc[p]
    return doc


def _mutate(data: Any, doc: dict[str, Any]) -> None:
    paths = _paths(doc)
    path = data.draw(st.sampled_from(paths))
    target = _get(doc, path)
    parent = _get(doc, path[:-1]) if path else None
    op = data.draw(
        st.sampled_from(
            ["delete", "replace", "special", "duplicate", "shuffle", "string", "rename"]
        )
    )
    if op == "delete" and path:
        del parent[path[-1]]
    elif op == "replace" and path:
        parent[path[-1]] = data.draw(json_values)
    elif op == "special" and path:
        parent[path[-1]] = data.draw(st.sampled_from(SPECIAL))
    elif op == "duplicate" and isinstance(target, list) and target:
        i = data.draw(st.integers(0, len(target) - 1))
        target.insert(data.draw(st.integers(0, len(target))), copy.deepcopy(target[i]))
    elif op == "shuffle" and isinstance(target, list) and len(target) > 1:
        target[:] = data.draw(st.permutations(target))
    elif op == "string" and path and isinstance(target, str):
        parent[path[-1]] = data.draw(
            st.one_of(
                st.just(target + data.draw(st.sampled_from(["x", ".", " ", "1"]))),
                st.just(target[:-1]),
                st.text(max_size=8),
                st.sampled_from(
                    ["v1.center", "box.left", "frame.a", "10 cm", "v1", "box"]
                ),
            )
        )
    elif op == "rename" and isinstance(target, dict) and target:
        key = data.draw(st.sampled_from(sorted(target)))
        new = data.draw(st.sampled_from([key + "x", key[:-1], "", "a.b", key.upper()]))
        if new not in target:
            items = [(new if k == key else k, v) for k, v in target.items()]
            target.clear()
            target.update(items)
    else:  # nothing applicable: rename a node of some body (stale references)
        bodies = doc.get("bodies")
        if isinstance(bodies, list) and bodies and isinstance(bodies[0], dict):
            nodes = bodies[0].get("nodes")
            if isinstance(nodes, dict) and nodes:
                k = next(iter(nodes))
                nodes[k + "_renamed"] = nodes.pop(k)


def _exercise(path: Path) -> None:
    """Load and solve the first pose: only tiso's own errors may come out."""
    try:
        ex = tiso.load(path)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            tiso.solve_inverse_statics(ex.robot, ex.poses[0], **ex.options)
    except tiso.TensegrityError:
        pass


FUZZ = settings(
    max_examples=150,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)


@FUZZ
@given(data=st.data())
def test_mutated_documents_fail_cleanly(tmp_path, data):
    doc = copy.deepcopy(data.draw(st.sampled_from(SEED_DOCS)))
    for _ in range(data.draw(st.integers(1, 3))):
        _mutate(data, doc)
    suffix = data.draw(st.sampled_from([".toml", ".json"]))
    text = None
    if suffix == ".toml":
        import tomlkit

        try:
            text = tomlkit.dumps(doc)
        except (TypeError, ValueError):
            suffix = ".json"
    if text is None:
        text = json.dumps(doc)
    _exercise(write(tmp_path, text, suffix, name="fuzz"))


@FUZZ
@given(data=st.data())
def test_mutated_text_fails_cleanly(tmp_path, data):
    index = data.draw(st.integers(0, len(SEED_TEXTS) - 1))
    text = SEED_TEXTS[index]
    suffix = ".json" if index == len(SEED_TEXTS) - 1 else ".toml"
    chars = st.text(
        alphabet='"[]{}=.,\n#0123456789abcdefxyz -+_einfa', min_size=1, max_size=4
    )
    for _ in range(data.draw(st.integers(1, 4))):
        i = data.draw(st.integers(0, len(text)))
        op = data.draw(st.sampled_from(["delete", "insert", "replace"]))
        n = data.draw(st.integers(1, 3))
        if op == "delete":
            text = text[:i] + text[i + n :]
        elif op == "insert":
            text = text[:i] + data.draw(chars) + text[i:]
        else:
            text = text[:i] + data.draw(chars) + text[i + n :]
    _exercise(write(tmp_path, text, suffix, name="fuzz"))


# --------------------------------------------------------------------------- CLI
def one_pose(text: str = BASE) -> str:
    return text[: text.index("[[motion.poses]]", text.index("[[motion.poses]]") + 1)]


#: A free box held by two horizontal cables: they cannot hold its weight.
UNHOLDABLE = """\
tiso = 1
name = "sagging"

[[bodies]]
name = "frame"
anchored = true
nodes = { a = [-1.0, 0.0], b = [1.0, 0.0] }

[[bodies]]
name = "box"
mass = 1.0
nodes = { l = [-0.5, 0.0], r = [0.5, 0.0] }

[[cables]]
name = "left"
from = "frame.a"
to = "box.l"

[[cables]]
name = "right"
from = "frame.b"
to = "box.r"

[solve]
objective = "2-norm"
"""


def test_cli_solve_prints_a_cable_table(tmp_path, capsys):
    p = write(tmp_path, one_pose())
    assert main(["solve", str(p)]) == 0
    out = capsys.readouterr().out
    assert "1 pose," in out and "4 cables" in out
    ex = tiso.load(p)
    traj = ex.solve()
    table = {line.split()[0]: line.split() for line in out.splitlines()[-4:]}
    assert list(table) == ["west", "east", "cross1", "cross2"]
    for i, name in enumerate(ex.robot.cable_names):
        assert float(table[name][1]) == pytest.approx(traj.tensions[0, i], rel=1e-5)
        assert float(table[name][2]) == pytest.approx(
            traj.force_densities[0, i], rel=1e-5
        )
    assert "tension N" in out


def test_cli_solve_pose_selects_a_pose(tmp_path, capsys):
    p = write(tmp_path, BASE)
    ex = tiso.load(p)
    traj = ex.solve()
    assert main(["solve", str(p), "--pose", "1"]) == 0
    out = capsys.readouterr().out
    assert "1 pose," in out
    rows = {line.split()[0]: line.split() for line in out.splitlines()[-4:]}
    for i, name in enumerate(ex.robot.cable_names):
        assert float(rows[name][1]) == pytest.approx(traj.tensions[1, i], rel=1e-5)
    # and pose 0 differs from pose 1
    assert not np.allclose(traj.tensions[0], traj.tensions[1])


@pytest.mark.parametrize("k", ["2", "-3", "99"])
def test_cli_solve_pose_out_of_range(tmp_path, capsys, k):
    p = write(tmp_path, BASE)
    assert main(["solve", str(p), "--pose", k]) == 1
    captured = capsys.readouterr()
    err = captured.err.strip()
    assert len(err.splitlines()) == 1
    assert err.startswith("tiso: error: ") and "--pose" in err and "0..1" in err
    assert "Traceback" not in captured.err


def test_cli_solve_out_writes_results(tmp_path, capsys):
    p = write(tmp_path, BASE)
    out = tmp_path / "res"
    assert main(["solve", str(p), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "wrote" in text
    ex = tiso.load(p)
    traj = ex.solve()
    T, s = ex.num_poses, ex.robot.num_cables
    data = json.loads((out / "results.json").read_text())
    assert data["inputs"] == example_to_dict(ex)
    assert (
        tiso.files.example_from_dict(data["inputs"]).robot.cable_names
        == ex.robot.cable_names
    )
    np.testing.assert_allclose(data["tensions"], traj.tensions, rtol=1e-12)
    with open(out / "results.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == T
    for name in ex.robot.cable_names:
        for q in ("tension", "force_density", "rest_length"):
            assert f"{name}.{q}" in rows[0]
    assert [r["status"] for r in rows] == ["optimal"] * T
    for t in range(T):
        for i, name in enumerate(ex.robot.cable_names):
            assert float(rows[t][f"{name}.tension"]) == traj.tensions[t, i]
    with np.load(out / "results.npz") as npz:
        for key in ("tensions", "force_densities", "cable_lengths", "rest_lengths"):
            assert npz[key].shape == (T, s), key
        assert npz["tensions"].tolist() == traj.tensions.tolist()
        assert npz["cable_names"].tolist() == list(ex.robot.cable_names)
        assert npz["poses"].shape == (T, ex.robot.num_bodies, 3)
        assert npz["body_names"].tolist() == [b.name for b in ex.robot.bodies]
        assert npz["active_bounds"].tolist() == [list(a) for a in traj.active_bounds]
    assert not list(out.glob(".*"))  # no temporary files left


def test_write_results_takes_poses_in_every_form_the_solver_takes(tmp_path):
    """Poses as mappings of body name to pose (or transforms), as the
    solvers take them, are written as pose vectors (a new user's crash)."""
    ex = tiso.load_example("spine2d-bending")
    poses = np.asarray(ex.poses[:3])
    traj = tiso.solve_trajectory(ex.robot, poses, **ex.options)
    names = [b.name for b in ex.robot.bodies]
    mapped = [dict(zip(names, p, strict=True)) for p in poses]
    transforms = [[tiso.transform_from_pose(b) for b in p] for p in poses]
    for form in (mapped, transforms):
        out = tmp_path / f"res{len(list(tmp_path.iterdir()))}"
        tiso.io.write_results(out, ex.robot, traj, poses=form)
        data = json.loads((out / "results.json").read_text())
        np.testing.assert_allclose(data["poses"], poses, atol=1e-15)
        with np.load(out / "results.npz") as npz:
            np.testing.assert_allclose(npz["poses"], poses, atol=1e-15)
    bad = [*mapped[:2], {"nobody": [0, 0, 0]}]
    with pytest.raises(tiso.ModelError, match=r"`poses\[2\]` names unknown body"):
        tiso.io.write_results(tmp_path / "bad", ex.robot, traj, poses=bad)
    assert not (tmp_path / "bad").exists()


def test_cli_solve_out_with_pose(tmp_path, capsys):
    p = write(tmp_path, BASE)
    out = tmp_path / "res"
    assert main(["solve", str(p), "--pose", "1", "--out", str(out)]) == 0
    data = json.loads((out / "results.json").read_text())
    assert data["num_poses"] == 1 and data["pose_index"] == 1
    with np.load(out / "results.npz") as npz:
        assert npz["tensions"].shape == (1, 4)


def test_cli_check_reports_sizes_rank_redundancy(tmp_path, capsys):
    p = write(tmp_path, BASE)
    assert main(["check", str(p)]) == 0
    out = capsys.readouterr().out
    assert "valid robot file" in out
    assert "2 bodies (1 balanced, 1 anchored), 6 nodes, 4 cables, 1 bar" in out
    assert "rank 3" in out and "redundancy s - rank = 1" in out
    assert "pose 0 of 2" in out
    assert main(["check", str(p), "--pose", "1"]) == 0
    assert "pose 1 of 2" in capsys.readouterr().out


def test_cli_check_names_a_body_that_cannot_be_balanced(tmp_path, capsys):
    p = write(tmp_path, UNHOLDABLE)
    code = main(["check", str(p)])
    assert code != 0
    out = capsys.readouterr().out
    line = next(line for line in out.splitlines() if line.strip().startswith("box"))
    assert "NO" in line
    assert "rank" in out and "redundancy" in out
    assert "tensions within the bounds exist at this pose: NO" in out


#: BASE with a second pose far above the frame, where the cables would have to push
UNREACHABLE_POSE_1 = sub(BASE, "box = [0.1, 0.0, 0.05]", "box = [0.0, 3.0, 0.0]")


def test_cli_check_checks_every_pose(tmp_path, capsys):
    # pose 0 holds and pose 1 does not: the check must look at every pose
    p = write(tmp_path, UNREACHABLE_POSE_1)
    assert main(["check", str(p)]) == 3
    out = capsys.readouterr().out
    assert "every pose" in out and "NO" in out
    assert "1 of 2 poses" in out
    line = next(line for line in out.splitlines() if line.strip().startswith("pose 1:"))
    assert "infeasible" in line
    assert "pose 0:" not in out
    # one pose only, as asked
    assert main(["check", str(p), "--pose", "0"]) == 0
    out = capsys.readouterr().out
    assert "at this pose: yes" in out
    assert main(["check", str(p), "--pose", "1"]) == 3
    assert "at this pose: NO" in capsys.readouterr().out


def test_check_robot_reports_the_failing_poses(tmp_path):
    ex = tiso.load(write(tmp_path, UNREACHABLE_POSE_1))
    report = tiso.check_robot(ex)
    assert not report.holds
    assert report.poses_checked == 2
    assert list(report.failed_poses) == [1]
    assert "minimum force density" in report.failed_messages[0]
    assert report.message == report.failed_messages[0]
    one = tiso.check_robot(ex, pose_index=0)
    assert one.holds and one.poses_checked == 1 and one.failed_poses == ()
    # a file whose every pose holds
    report = tiso.check_robot(tiso.load(write(tmp_path, BASE)))
    assert report.holds and report.poses_checked == 2
    assert "at every pose (2): yes" in report.format()


def test_check_robot_in_chunks_keeps_the_pose_numbers(tmp_path, monkeypatch):
    import tiso.check

    poses = "".join(
        f"\n[[motion.poses]]\nbox = [0.0, {y}, 0.0]\n" for y in (0.0, 3.0, 0.0, 3.1)
    )
    ex = tiso.load(write(tmp_path, UNREACHABLE_POSE_1 + poses))
    whole = tiso.check_robot(ex)
    monkeypatch.setattr(tiso.check, "CHECK_CHUNK_CABLES", 8)  # two poses a chunk
    chunked = tiso.check_robot(ex)
    assert chunked.failed_poses == whole.failed_poses == (1, 3, 5)
    assert chunked.failed_messages == whole.failed_messages


def test_cli_check_lists_at_most_ten_failing_poses(tmp_path, capsys):
    poses = "".join(
        f"\n[[motion.poses]]\nbox = [0.0, {3.0 + 0.1 * t}, 0.0]\n" for t in range(12)
    )
    p = write(tmp_path, UNREACHABLE_POSE_1 + poses)
    assert main(["check", str(p)]) == 3
    out = capsys.readouterr().out
    assert "13 of 14 poses" in out
    listed = [line for line in out.splitlines() if line.strip().startswith("pose ")]
    assert len([line for line in listed if ": infeasible" in line]) == 10
    assert "and 3 more" in out


def test_cli_check_pose_out_of_range(tmp_path, capsys):
    p = write(tmp_path, BASE)
    assert main(["check", str(p), "--pose", "7"]) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "0..1 (or -2..-1 from the end), got 7" in err


def test_cli_pose_counts_from_the_end_as_python_does(capsys):
    for command in (["solve"], ["check"], ["verify"]):
        outputs = []
        for k in ("19", "-1"):
            assert main([*command, "spine2d-bending", "--pose", k]) in (0, 3)
            text = capsys.readouterr().out
            outputs.append(
                "\n".join(line for line in text.splitlines() if " in " not in line)
            )
        assert outputs[0] == outputs[1], command
    assert main(["solve", "spine2d-bending", "--pose", "-21"]) == 1
    assert "--pose must be in 0..19 (or -20..-1 from the end), got -21" in (
        capsys.readouterr().err
    )


def test_cli_pose_from_the_end_of_a_results_folder(tmp_path, capsys):
    res = tmp_path / "res"
    assert main(["run", "spine2d-bending", "--out", str(res)]) == 0
    capsys.readouterr()
    assert main(["verify", str(res), "--pose", "-1"]) == 0
    assert "1/1 pose held" in capsys.readouterr().out
    for flags in ([], ["--actuated"]):
        out = tmp_path / f"m{len(flags)}.xml"
        assert (
            main(["export-mujoco", str(res), "--pose", "-1", *flags, "-o", str(out)])
            == 0
        )
        assert "pose 19" in capsys.readouterr().out
        # (-2: not only the last pose, whose number happened to be found)
        assert (
            main(["export-mujoco", str(res), "--pose", "-2", *flags, "-o", str(out)])
            == 0
        )
        assert "pose 18" in capsys.readouterr().out
    assert main(["verify", str(res), "--pose", "-21"]) == 1
    assert "--pose -21 is not in" in capsys.readouterr().err


def test_cli_schema(capsys):
    assert main(["schema"]) == 0
    assert json.loads(capsys.readouterr().out) == tiso.robot_schema()


@quiet
def test_cli_run_with_a_file_path(tmp_path, capsys):
    p = write(tmp_path, CHAIN)
    out = tmp_path / "res"
    assert main(["run", str(p), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "3 poses" in text and "8 cables" in text
    data = json.loads((out / "results.json").read_text())
    assert data["cable_names"] == list(tiso.load(p).robot.cable_names)
    assert data["source"] == str(p)


@pytest.mark.parametrize("command", ["solve", "check", "run"])
def test_cli_malformed_file_is_one_line(tmp_path, capsys, command):
    p = write(tmp_path, sub(BASE, 'to = "box.left"', 'to = "box.lft"', nth=1))
    argv = [command, str(p)] + (
        ["--out", str(tmp_path / "res")] if command == "run" else []
    )
    assert main(argv) == 1
    captured = capsys.readouterr()
    err = captured.err.strip()
    assert len(err.splitlines()) == 1, captured.err
    assert err.startswith("tiso: error: ")
    assert str(p) in err and "cables[3].to" in err and "did you mean 'box.left'?" in err
    assert "Traceback" not in captured.err


def test_cli_missing_file_is_one_line(tmp_path, capsys):
    assert main(["solve", str(tmp_path / "nope.toml")]) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "no such file" in err


def test_cli_debug_raises(tmp_path):
    p = write(tmp_path, sub(BASE, 'to = "box.left"', 'to = "box.lft"', nth=1))
    with pytest.raises(tiso.FileError, match=r"cables\[3\]\.to"):
        main(["--debug", "solve", str(p)])


# --------------------------------------------------------------------------- atomic writes
def _leftovers(folder: Path) -> list[str]:
    return sorted(
        p.name for p in folder.iterdir() if p.name.startswith(".") or p.suffix == ".tmp"
    )


def test_results_npz_failing_midway_leaves_nothing(tmp_path, capsys, monkeypatch):
    p = write(tmp_path, BASE)
    out = tmp_path / "res"

    def broken_savez(fh, **arrays):
        fh.write(b"PK\x03\x04 half a zip")
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(tiso.io.np, "savez", broken_savez)
    assert main(["solve", str(p), "--out", str(out)]) == 1
    assert "No space left on device" in capsys.readouterr().err
    assert not (out / "results.npz").exists()
    assert _leftovers(out) == []
    # a run's files are published together: none of a run that failed
    assert not (out / "results.json").exists()


def test_results_npz_failing_keeps_the_old_file(tmp_path, capsys, monkeypatch):
    p = write(tmp_path, BASE)
    out = tmp_path / "res"
    assert main(["solve", str(p), "--out", str(out)]) == 0
    before = (out / "results.npz").read_bytes()

    def broken_savez(fh, **arrays):
        fh.write(b"garbage")
        raise KeyboardInterrupt

    monkeypatch.setattr(tiso.io.np, "savez", broken_savez)
    with pytest.raises(KeyboardInterrupt):
        main(["solve", str(p), "--pose", "1", "--out", str(out)])
    assert (out / "results.npz").read_bytes() == before
    assert _leftovers(out) == []


class _HalfWriter:
    """A text file that writes half of what it is given, then fails."""

    def __init__(self, fh: Any):
        self.fh = fh

    def __enter__(self) -> _HalfWriter:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.fh.close()

    def write(self, text: str) -> int:
        self.fh.write(text[: len(text) // 2])
        self.fh.flush()
        raise OSError(errno.ENOSPC, "No space left on device")


def _break_text_writes(monkeypatch) -> None:
    real = os.fdopen
    monkeypatch.setattr(
        tiso.io.os, "fdopen", lambda fd, *a, **k: _HalfWriter(real(fd, *a, **k))
    )


def test_results_json_failing_midway_keeps_the_old_file(tmp_path, capsys, monkeypatch):
    p = write(tmp_path, BASE)
    out = tmp_path / "res"
    assert main(["solve", str(p), "--out", str(out)]) == 0
    before = {f.name: f.read_bytes() for f in out.iterdir()}
    _break_text_writes(monkeypatch)
    assert main(["solve", str(p), "--pose", "1", "--out", str(out)]) == 1
    monkeypatch.undo()
    after = {f.name: f.read_bytes() for f in out.iterdir()}
    assert after == before
    assert _leftovers(out) == []


def test_results_json_dumps_failing_writes_nothing(tmp_path, capsys, monkeypatch):
    p = write(tmp_path, BASE)
    out = tmp_path / "res"

    def broken(*a, **k):
        raise OSError(errno.EIO, "input/output error")

    monkeypatch.setattr(tiso.io.json, "dumps", broken)
    assert main(["solve", str(p), "--out", str(out)]) == 1
    monkeypatch.undo()
    assert list(out.iterdir()) == []


def test_save_failing_midway_keeps_the_old_file(tmp_path, monkeypatch):
    ex = tiso.load(write(tmp_path, BASE))
    target = tmp_path / "saved.toml"
    tiso.save(ex, target)
    before = target.read_bytes()
    _break_text_writes(monkeypatch)
    with pytest.raises(OSError):
        tiso.save(tiso.load_example("spine2d-single"), target)
    monkeypatch.undo()
    assert target.read_bytes() == before
    assert _leftovers(tmp_path) == []
    assert tiso.load(target).robot.cable_names == ex.robot.cable_names


def test_save_failing_midway_leaves_no_new_file(tmp_path, monkeypatch):
    _break_text_writes(monkeypatch)
    with pytest.raises(OSError):
        tiso.save(tiso.load_example("spine2d-single"), tmp_path / "new.json")
    monkeypatch.undo()
    assert list(tmp_path.iterdir()) == []


def test_bare_angles_over_a_turn_warn_once(tmp_path, capsys):
    """A bare angle is read in rad; one of more than a turn (30, meant as
    30 deg?) gets one UnitWarning for the file, naming the first field and
    how many more; a unit string or a small angle gets none."""
    path = tmp_path / "robot.toml"
    path.write_text(
        BASE.replace("box = [0.1, 0.0, 0.05]", "box = [0.1, 0.0, 30]").replace(
            "box = [0.0, 0.0, 0.0]", "box = [0.0, 0.0, -12]"
        )
    )
    with pytest.warns(tiso.UnitWarning) as caught:
        ex = tiso.load(path)
    assert len(caught) == 1
    text = str(caught[0].message)
    assert "motion.poses[0].box[2] = -12" in text and "(and 1 more)" in text
    assert "'-12 deg'" in text
    np.testing.assert_allclose(ex.poses[1][1], [0.1, 0.0, 30.0])  # read in rad
    # the command line says it once, as a note
    assert main(["check", str(path)]) in (0, 3, 4)
    err = capsys.readouterr().err
    assert err.count("more than a turn") == 1 and "tiso: note:" in err
    # pose by pose (a unit elsewhere in the pose): the same note
    path.write_text(BASE.replace("box = [0.1, 0.0, 0.05]", 'box = ["10 cm", 0.0, 30]'))
    with pytest.warns(tiso.UnitWarning, match=r"poses\[1\]\.box\[2\] = 30 is"):
        tiso.load(path)
    # a quoted bare number is bare too
    path.write_text(BASE.replace("box = [0.1, 0.0, 0.05]", 'box = [0.1, 0.0, "30"]'))
    with pytest.warns(tiso.UnitWarning, match=r"poses\[1\]\.box\[2\] = 30 is"):
        tiso.load(path)
    for quiet in ('"30 deg"', '"30 rad"', "3"):
        path.write_text(
            BASE.replace("box = [0.1, 0.0, 0.05]", f"box = [0.1, 0.0, {quiet}]")
        )
        with warnings.catch_warnings():
            warnings.simplefilter("error", tiso.UnitWarning)
            tiso.load(path)


def test_check_reports_an_unusable_pose_per_pose(tmp_path, capsys):
    """A pose where a cable has zero length is one failed pose of `tiso
    check` (as `tiso solve` reports it), not the end of the check; the rows
    are analysed at the first pose that can be used."""
    p = write(tmp_path, BASE.replace("box = [0.0, 0.0, 0.0]", "box = [-0.5, 1.0, 0.0]"))
    assert main(["check", str(p)]) == 3
    out = capsys.readouterr().out
    assert "pose 1 of 2: equilibrium rows 3" in out
    assert "NO, not at 1 of 2 poses" in out
    assert "pose 0: invalid: cable(s) 'west' have zero length" in out
    # that pose alone: an error naming it
    assert main(["check", str(p), "--pose", "0"]) == 1
    assert "tiso: error: pose 0: cable(s) 'west' have zero length" in (
        capsys.readouterr().err
    )
    # no pose can be used: the first one's reason
    both = BASE.replace("box = [0.0, 0.0, 0.0]", "box = [-0.5, 1.0, 0.0]")
    p = write(
        tmp_path, both.replace("box = [0.1, 0.0, 0.05]", "box = [-0.5, 1.0, 0.0]")
    )
    assert main(["check", str(p)]) == 1
    assert (
        "tiso: error: no pose of the motion can be used; pose 0: cable(s) 'west'"
        in capsys.readouterr().err
    )


@pytest.mark.parametrize(
    ("pose", "field", "contains"),
    [
        (
            "box = [0.1, 0.0, 0.05, 0, 0, 0.1]",
            "motion.poses[1].box",
            "a body's pose in a 2D robot is 3 numbers (x, y, angle), or a 3 x 3"
            " transform; got 6",
        ),
        (
            "box = [0.1, 0.0]",
            "motion.poses[1].box",
            "is 3 numbers (x, y, angle)",
        ),
    ],
)
def test_pose_of_the_wrong_size_says_what_a_pose_is(tmp_path, pose, field, contains):
    p = write(tmp_path, BASE.replace("box = [0.1, 0.0, 0.05]", pose))
    with pytest.raises(tiso.FileError) as caught:
        tiso.load(p)
    assert caught.value.field == field and contains in str(caught.value)


def test_pose_list_of_the_wrong_length_says_what_came(tmp_path):
    text = BASE.replace(
        "[[motion.poses]]\nbox = [0.0, 0.0, 0.0]\n\n[[motion.poses]]\nbox = [0.1, 0.0, 0.05]\n",
        "[motion]\nposes = [[[0.1, 0.0, 0.05]]]\n",
    )
    assert text != BASE
    with pytest.raises(tiso.FileError) as caught:
        tiso.load(write(tmp_path, text))
    assert "or a list of 2 body poses; got a list of 1 (a list names every body" in (
        str(caught.value)
    )


def test_saved_angles_over_a_turn_say_rad_and_read_back_quietly(tmp_path):
    """tiso.save writes an angle of more than a turn as 'x rad' (its repr's
    digits: the same float back), so reading its own files (or a results
    folder's inputs) gives no UnitWarning."""
    path = write(
        tmp_path,
        BASE.replace("box = [0.1, 0.0, 0.05]", 'box = [0.1, 0.0, "7.123456789 rad"]'),
    )
    ex = tiso.load(path)
    again = tiso.save(ex, tmp_path / "again.toml")
    assert '"7.123456789 rad"' in again.read_text()
    with warnings.catch_warnings():
        warnings.simplefilter("error", tiso.UnitWarning)
        back = tiso.load(again)
        np.testing.assert_array_equal(np.asarray(back.poses), np.asarray(ex.poses))
        assert main(["run", str(again), "--out", str(tmp_path / "res")]) == 0
        # (the results folder keeps the model as read: it reads back quietly)
        assert tiso.io.read_results(tmp_path / "res")[0].num_poses == 2
