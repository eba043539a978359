"""The 3D tensegrity spine (EXAMPLES.md 6.2).

A vertebra is a tetrahedral cross of four bars from its centre. Between
consecutive vertebrae run eight cables in the original's order: HB, HT, HR,
HL (bottom, top, right (+y), left (-y) to the same node of the next vertebra)
and the saddles SRB, SRT, SLB, SLT (right or left to the next bottom or top).
"""

from __future__ import annotations

import numpy as np

from ..generators import straight_chain_3d
from ..model import Body, Cable, Robot
from ._example import Example

BAR_END = 0.5  # m
CABLE_SET = (
    ("HB", "bottom", "bottom"),
    ("HT", "top", "top"),
    ("HR", "right", "right"),
    ("HL", "left", "left"),
    ("SRB", "right", "bottom"),
    ("SRT", "right", "top"),
    ("SLB", "left", "bottom"),
    ("SLT", "left", "top"),
)
NODE_NAMES = ("center", "bottom", "top", "right", "left")


def horizontal_frame(e: float) -> dict[str, tuple[float, float, float]]:
    """The vertebra frame along x: bottom/top at the back, right/left at the front."""
    pts = [(0.0, 0.0, 0.0), (-e, 0.0, -e), (-e, 0.0, e), (e, e, 0.0), (e, -e, 0.0)]
    return dict(zip(NODE_NAMES, pts, strict=True))


def vertical_frame(e: float) -> dict[str, tuple[float, float, float]]:
    """The same vertebra standing up; turned by phi_y = pi/2 it is the horizontal frame."""
    pts = [(0.0, 0.0, 0.0), (e, 0.0, -e), (-e, 0.0, -e), (0.0, e, e), (0.0, -e, e)]
    return dict(zip(NODE_NAMES, pts, strict=True))


def vertebra(
    name: str,
    frame: dict[str, tuple[float, float, float]],
    *,
    mass: float = 0.1,
    anchored: bool = False,
) -> Body:
    """One vertebra: four bars from the centre, mass spread over its five nodes."""
    return Body(
        name,
        frame,
        bars=[("center", n) for n in NODE_NAMES[1:]],
        mass=mass,
        anchored=anchored,
    )


def cable_set(
    k: int,
    a: str,
    b: str,
    *,
    prefix_a: str = "",
    prefix_b: str = "",
    stiffness: float | None = None,
) -> list[Cable]:
    """The eight cables from vertebra `a` to `b` (body names), labelled with set `k`.

    `prefix_a` / `prefix_b` prefix the node names (the quadruped's shoulder and
    hip call their vertebra nodes ``v_center`` etc.).
    """
    return [
        Cable(
            f"{label}{k}",
            f"{a}.{prefix_a}{na}",
            f"{b}.{prefix_b}{nb}",
            stiffness=stiffness,
        )
        for (label, na, nb) in CABLE_SET
    ]


def build(
    num_vertebrae: int, frame: dict[str, tuple[float, float, float]], **kw: object
) -> Robot:
    """A chain v1..vN, v1 anchored, eight cables per pair."""
    bodies = [
        vertebra(f"v{k}", frame, anchored=k == 1) for k in range(1, num_vertebrae + 1)
    ]
    cables = [
        c for k in range(1, num_vertebrae) for c in cable_set(k, f"v{k}", f"v{k + 1}")
    ]
    return Robot(bodies, cables, **kw)  # type: ignore[arg-type]


def single() -> Example:
    """Two vertebrae, the first anchored, the second 3/4 of a bar end along x (horizSpineExample_3d).

    The vertical frame turned by phi_y = pi/2; 0.1 kg per vertebra; c = 0.5 N/m; 2-norm.
    """
    robot = build(2, vertical_frame(BAR_END), name="spine3d-single")
    poses = np.array(
        [[[0, 0, 0, 0, np.pi / 2, 0], [0.375, 0, 0, 0, np.pi / 2, 0]]], dtype=float
    )
    return Example(
        "spine3d-single",
        "3D spine, two vertebrae, one pose",
        robot,
        poses,
        {"objective": "2-norm", "min_force_density": 0.5},
        source="horizSpineExample_3d.m",
    )


def straight() -> Example:
    """Five vertebrae in a straight line, the first anchored (horizSpineMultiVert_3d).

    Horizontal frame, spacing 0.375 m, 0.1 kg per vertebra, c = 3 N/m, 2-norm.
    """
    robot = build(5, horizontal_frame(BAR_END), name="spine3d-straight")
    poses = straight_chain_3d((0.375, 0.0, 0.0), (0.0, 0.0, 0.0), 4)[None]
    return Example(
        "spine3d-straight",
        "3D spine, five vertebrae in a line, one pose",
        robot,
        poses,
        {"objective": "2-norm", "min_force_density": 3.0},
        source="horizSpineMultiVert_3d.m",
    )
