"""Belka, the tensegrity quadruped (paper sec. V-B; EXAMPLES.md 6.3).

Five bodies: a shoulder (11 nodes: the shoulder block with its legs, then a
vertebra), three vertebrae, and a hip (a vertebra, then the hip block turned
by pi about z). Four sets of the eight 3D-spine cables join the vertebra
node groups. The head faces -x, +y is the robot's right, z is up. The feet
are pinned, frictionless, with equal reactions at the two front and at the
two rear feet (the original's symmetric pre-solve).
"""

from __future__ import annotations

import numpy as np

from ..generators import arc_x_3d, arc_x_steps_3d
from ..model import Body, Robot
from ._example import Example
from .spine_3d import NODE_NAMES, cable_set, horizontal_frame

BAR_END = 0.142  # m, CAD 2019-07-23
SHOULDER_MASS = 3.519  # kg, at the shoulder and hip centres of mass
VERTEBRA_MASS = 0.1  # kg, at each middle vertebra's centre
SHOULDER_OFFSET = 0.16  # m, shoulder block centre to vertebra centre (sh_v_conn)


def _shoulder_block() -> list[tuple[float, float, float]]:
    d, w, h, cx, cz = 0.032, 0.178, 0.275, 0.014, 0.008
    return [
        (-d, 0, 0),
        (-cx, 0, -cz),
        (-d, -w, 0),
        (-d, w, 0),
        (-d, -w, -h),
        (-d, w, -h),
    ]


def build(**kw: object) -> Robot:
    """The quadruped robot (no motion)."""
    v = horizontal_frame(BAR_END)
    sh = np.array(_shoulder_block(), dtype=float)
    sh_names = ["center", "com", "left_joint", "right_joint", "left_foot", "right_foot"]
    shoulder_nodes = {
        n: tuple(p + np.array([-SHOULDER_OFFSET, 0, 0]))
        for n, p in zip(sh_names, sh, strict=True)
    }
    shoulder_nodes.update({f"v_{n}": p for n, p in v.items()})
    c, s = np.cos(np.pi), np.sin(np.pi)
    Rz = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    hip_sh = sh @ Rz.T + np.array([SHOULDER_OFFSET, 0, 0])
    hip_names = [
        "center",
        "com",
        "right_joint",
        "left_joint",
        "right_foot",
        "left_foot",
    ]
    hip_nodes = {f"v_{n}": p for n, p in v.items()}
    hip_nodes.update({n: tuple(p) for n, p in zip(hip_names, hip_sh, strict=True)})
    vbars = [("v_center", f"v_{n}") for n in NODE_NAMES[1:]]
    shoulder = Body(
        "shoulder",
        shoulder_nodes,
        bars=[
            ("center", "v_center"),
            ("center", "com"),
            ("center", "left_joint"),
            ("center", "right_joint"),
            ("left_joint", "left_foot"),
            ("right_joint", "right_foot"),
            *vbars,
        ],
        masses={"com": SHOULDER_MASS},
    )
    hip = Body(
        "hip",
        hip_nodes,
        bars=[
            *vbars,
            ("v_center", "center"),
            ("center", "com"),
            ("center", "right_joint"),
            ("center", "left_joint"),
            ("right_joint", "right_foot"),
            ("left_joint", "left_foot"),
        ],
        masses={"com": SHOULDER_MASS},
    )
    spine = [
        Body(
            f"spine{k}",
            v,
            bars=[("center", n) for n in NODE_NAMES[1:]],
            masses={"center": VERTEBRA_MASS},
        )
        for k in (1, 2, 3)
    ]
    groups = [
        ("shoulder", "v_"),
        ("spine1", ""),
        ("spine2", ""),
        ("spine3", ""),
        ("hip", "v_"),
    ]
    cables = [
        c
        for k in range(4)
        for c in cable_set(
            k + 1,
            groups[k][0],
            groups[k + 1][0],
            prefix_a=groups[k][1],
            prefix_b=groups[k + 1][1],
        )
    ]
    return Robot(
        [shoulder, *spine, hip],
        cables,
        pinned=[
            "shoulder.left_foot",
            "shoulder.right_foot",
            "hip.right_foot",
            "hip.left_foot",
        ],
        frictionless=True,
        equal_reactions=[
            ["shoulder.left_foot", "shoulder.right_foot"],
            ["hip.right_foot", "hip.left_foot"],
        ],
        **kw,  # type: ignore[arg-type]
    )


def lattice() -> Example:
    """One exaggerated pose (back raised 3 cm) with c = 200 N/m, for NTRT (BelkaLatticeTensioning_3d).

    Poses come from the original's trajArcX_3d, whose vertex and angle quirks
    (EXAMPLES.md 9.11) are reproduced: with x0 = 0 the vertex is right and the
    body angle is minus the parabola's slope rather than its arctangent.
    """
    poses = arc_x_3d(0.0, 4 * BAR_END, 0.03, 5)[None]
    return Example(
        "quadruped-lattice",
        "quadruped, one exaggerated pose, c = 200 N/m",
        build(name="quadruped-lattice"),
        poses,
        {"objective": "2-norm", "min_force_density": 200.0},
        source="BelkaLatticeTensioning_3d.m",
    )


def bending() -> Example:
    """The back bending from raised 2.2 cm to lowered 2.2 cm in 20 poses (BelkaBendingTrajectory_3d).

    Paper Figs. 1 and 5; c = 25 N/m, 2-norm. The original names the heights
    back_h_min = +0.022 and back_h_max = -0.022 (swapped); the motion is as
    it ran, from raised to lowered. Poses come from trajArcX_3d with its
    quirks reproduced (see :func:`tiso.generators.arc_x_3d`).
    """
    poses = arc_x_steps_3d(0.0, 4 * BAR_END, 0.022, -0.022, 5, 20)
    return Example(
        "quadruped-bending",
        "quadruped, back bending (paper Figs. 1, 5), 20 poses",
        build(name="quadruped-bending"),
        poses,
        {"objective": "2-norm", "min_force_density": 25.0},
        source="BelkaBendingTrajectory_3d.m",
    )
