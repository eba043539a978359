"""The nine examples of the original tiso, as built-in robots with their motions.

>>> import tiso
>>> [e.name for e in tiso.list_examples()][:3]
['spine2d-single', 'spine2d-bending', 'spine2d-hardware']
"""

from __future__ import annotations

from collections.abc import Callable

from ..exceptions import ModelError, did_you_mean
from . import particle, quadruped, spine_2d, spine_3d
from ._example import Example

__all__ = ["Example", "list_examples", "load_example", "EXAMPLE_NAMES"]


def _registry() -> dict[str, Callable[[], Example]]:
    return {
        "spine2d-single": spine_2d.single,
        "spine2d-bending": spine_2d.bending,
        "spine2d-hardware": spine_2d.hardware,
        "spine3d-single": spine_3d.single,
        "spine3d-straight": spine_3d.straight,
        "quadruped-lattice": quadruped.lattice,
        "quadruped-bending": quadruped.bending,
        "particle-box": particle.box,
        "particle-fourcable": particle.fourcable,
    }


EXAMPLE_NAMES = (
    "spine2d-single",
    "spine2d-bending",
    "spine2d-hardware",
    "spine3d-single",
    "spine3d-straight",
    "quadruped-lattice",
    "quadruped-bending",
    "particle-box",
    "particle-fourcable",
)


def load_example(name: str) -> Example:
    """Build one of the original's examples by name (see :data:`EXAMPLE_NAMES`).

    Raises
    ------
    ModelError
        For an unknown name (the message lists the valid ones).
    """
    reg = _registry()
    if isinstance(name, str) and name.lower() in reg:
        name = name.lower()
    if name not in reg:
        raise ModelError(
            f"unknown example {name!r}{did_you_mean(str(name), reg, n=1)}"
            f" (choose from {', '.join(reg)})"
        )
    ex = reg[name]()
    ex.poses.setflags(write=False)
    return ex


def list_examples() -> list[Example]:
    """All nine examples, in the order of the original's documentation."""
    return [load_example(n) for n in EXAMPLE_NAMES]
