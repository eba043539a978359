"""The planar tensegrity spine (paper sec. V-A and VI; EXAMPLES.md 6.1).

A vertebra is a "Y" of three bars from its centre, turned by -pi/2 so that
its two legs point left (``bottom``, ``top``) and its tip points right.
Between consecutive vertebrae run four cables, in the original's C order:
HB (bottom to bottom), HT (top to top), SB (tip to next bottom) and ST (tip
to next top). The paper labels them HT, HB, SB, ST; the code's geometry
makes the first cable the bottom one, and the names here follow the code.
"""

from __future__ import annotations

import numpy as np

from ..generators import bend_chain_2d, bend_two_bodies_2d
from ..model import Actuator, Body, Cable, Robot
from ._example import Example

#: N/m per lbf/in, the original's conversion factor.
LBF_PER_IN = 175.126835
#: Cable stiffness of the simulated spine: 4.79 lbf/in in N/m.
KAPPA = 4.79 * LBF_PER_IN
BAR_END = 0.1016  # m (4 in)
VERTEBRA_MASS = 0.495  # kg
CABLE_SET = (
    ("HB", "bottom", "bottom"),
    ("HT", "top", "top"),
    ("SB", "tip", "bottom"),
    ("ST", "tip", "top"),
)


def vertebra(
    name: str,
    *,
    anchored: bool = False,
    e: float = BAR_END,
    mass: float = VERTEBRA_MASS,
) -> Body:
    """One Y-shaped vertebra, local frame as in the original (before its -pi/2 turn)."""
    return Body(
        name,
        {"center": (0.0, 0.0), "bottom": (e, -e), "top": (-e, -e), "tip": (0.0, e)},
        bars=[("center", "bottom"), ("center", "top"), ("center", "tip")],
        mass=mass,
        anchored=anchored,
    )


def build(
    num_vertebrae: int,
    *,
    anchor_first: bool = True,
    stiffness: float = KAPPA,
    **kw: object,
) -> Robot:
    """A chain of `num_vertebrae` vertebrae v1..vN with four cables per pair."""
    bodies = [
        vertebra(f"v{k}", anchored=anchor_first and k == 1)
        for k in range(1, num_vertebrae + 1)
    ]
    cables = [
        Cable(f"{label}{k}", f"v{k}.{a}", f"v{k + 1}.{b}", stiffness=stiffness)
        for k in range(1, num_vertebrae)
        for (label, a, b) in CABLE_SET
    ]
    return Robot(bodies, cables, **kw)  # type: ignore[arg-type]


def single() -> Example:
    """Two vertebrae standing on the tips of the left one (horizSpineExample_2d).

    Both vertebrae are balanced; the left one is pinned at its two leg tips and
    their reactions are pre-solved (not unique: both pins share one x, so the
    minimum-norm split is used, which is what the reference data hold; the
    cable tensions do not depend on the split). The stiffness is defined but,
    as in the original, no rest-length bound is used.
    """
    robot = build(
        2, anchor_first=False, pinned=["v1.bottom", "v1.top"], name="spine2d-single"
    )
    poses = np.array([[[0.0, 0.0, -np.pi / 2], [1.5 * BAR_END, 0.0, -np.pi / 2]]])
    return Example(
        "spine2d-single",
        "2D spine, two vertebrae, pinned left vertebra, one pose",
        robot,
        poses,
        {"objective": "2-norm", "min_force_density": 0.5},
        source="horizSpineExample_2d.m",
    )


def bending() -> Example:
    """Five vertebrae, the leftmost anchored, bending upward in 20 poses (horizSpineMultiVert_2d).

    Paper figures 3-4. Elastic-energy objective, c = 0.5 N/m, u_min = 0.01 m.
    """
    robot = build(5, name="spine2d-bending")
    poses = bend_chain_2d(
        (1.5 * BAR_END, 0.0), -np.pi / 2, 0.0, np.pi / 10, (0.0, 0.0), 20, 5
    )
    return Example(
        "spine2d-bending",
        "2D spine, five vertebrae bending (paper Figs. 3-4), 20 poses",
        robot,
        poses,
        {"objective": "energy", "min_force_density": 0.5, "min_rest_length": 0.01},
        source="horizSpineMultiVert_2d.m",
    )


#: The hardware rig's motors. From the paper (sec. VII): four brushless 30 W
#: DC motors from Maxon, one per cable, and the motion over 80 seconds.
#: Everything else is ASSUMED (the paper gives no part numbers): a 10 mm
#: spool, a 33:1 Maxon GP planetary gear, a 512-line quadrature encoder
#: (2048 counts per motor turn), 0.0557 N m continuous torque (a 30 W Maxon
#: EC-max class motor) and 8000 rpm (written 8000 / 60 * 2 pi rad/s, the
#: value pint gives for "8000 rpm"). The torque limit, 0.0557 * 33 / 0.01 =
#: 184 N of tension, is far above the rig's tensions, so it binds nowhere.
HARDWARE_ACTUATOR = Actuator(
    spool_radius=0.01,  # m (assumed)
    gear_ratio=33.0,  # (assumed)
    counts_per_turn=2048,  # (assumed)
    max_torque=0.0557,  # N m (assumed)
    max_speed=8000 / 60 * 2 * np.pi,  # rad/s, 8000 rpm (assumed)
)
#: The hardware motion's duration in s (from the paper: "over the course of
#: 80 seconds"); its 50 poses are evenly spaced from 0 to 80 s.
HARDWARE_DURATION = 80.0


def hardware() -> Example:
    """The hardware test rig: one vertebra on a fixed triangle, 50 poses (horizSpineHWTest_2d).

    Geometry in m as measured (2019). The vertebra's 0.655 kg sits at its
    centre of mass node ``c``; saddle cables are 25.4 lbf/in, horizontal ones
    4.79 lbf/in; c = 0.5 N/m, u_min = 0.05 m, 2-norm objective. The motion
    rotates the vertebra by -pi/8..pi/8 about (C_x + A_x, C_y) from a start
    one third of its width left of the calibration pose: the original's code
    takes the sum (its comment says halfway) and a third (its comment says
    half), and this example reproduces the code. Motor retractions are
    relative to the calibration pose (vertebra at (E_x - d1, E_y, 0)).

    Every cable has a motor (:data:`HARDWARE_ACTUATOR`: four Maxon motors
    as in the paper; spool, gear, encoder and limits assumed) and the 50
    poses take 80 s (the paper's duration), evenly spaced.
    """
    A, B, C = (-0.0656, 0.0), (-0.0656, 0.307), (0.1842, 0.1524)
    frame = Body(
        "frame", {"A": A, "B": B, "C": C}, bars=[("A", "C"), ("B", "C")], anchored=True
    )
    width = 0.1442
    vert = Body(
        "vertebra",
        {
            "c": (-0.0291, 0.0),
            "bb": (-width, -0.1524),
            "bt": (-width, 0.1524),
            "f": (0.1606, 0.0),
        },
        bars=[("c", "bb"), ("c", "bt"), ("c", "f")],
        masses={"c": 0.655},
    )
    k_h, k_s = 4.79 * LBF_PER_IN, 25.4 * LBF_PER_IN
    motor = HARDWARE_ACTUATOR
    cables = [
        Cable("HB", "frame.A", "vertebra.bb", stiffness=k_h, actuator=motor),
        Cable("HT", "frame.B", "vertebra.bt", stiffness=k_h, actuator=motor),
        Cable("SB", "frame.C", "vertebra.bb", stiffness=k_s, actuator=motor),
        Cable("ST", "frame.C", "vertebra.bt", stiffness=k_s, actuator=motor),
    ]
    robot = Robot([frame, vert], cables, name="spine2d-hardware")
    d1, E = 0.0082, (0.3366, 0.1524)
    calib = np.array([[0.0, 0.0, 0.0], [E[0] - d1, E[1], 0.0]])
    start = (E[0] - d1 - width / 3, E[1])
    center = (C[0] + A[0], C[1])
    poses = bend_two_bodies_2d(start, 0.0, -np.pi / 8, np.pi / 8, center, 50)
    return Example(
        "spine2d-hardware",
        "2D hardware rig, one vertebra, 50 poses, with motor retractions",
        robot,
        poses,
        {"objective": "2-norm", "min_force_density": 0.5, "min_rest_length": 0.05},
        source="horizSpineHWTest_2d.m",
        calibration_pose=calib,
        times=np.linspace(0.0, HARDWARE_DURATION, 50),
    )
