"""Numbers with units in robot files: SI by default, or a string with a unit.

``"4.79 lbf/in"``, ``"10 cm"`` and ``"15 deg"`` are converted with pint's
exact unit definitions to N/m, m and rad (in floating point, so e.g.
``"2.2 cm"`` is 0.022000000000000002). A bare number is taken in SI units
(angles in radians).
"""

from __future__ import annotations

import functools
import math
from typing import Any

from .exceptions import ModelError

__all__ = ["DIMENSIONS", "to_si"]

#: quantity kind -> (SI unit, words for messages)
DIMENSIONS = {
    "length": ("m", "a length (m)"),
    "angle": ("rad", "an angle (rad)"),
    "mass": ("kg", "a mass (kg)"),
    "force": ("N", "a force (N)"),
    "stiffness": ("N/m", "a stiffness (N/m)"),
    "force_density": ("N/m", "a force density (N/m)"),
    "acceleration": ("m/s**2", "an acceleration (m/s²)"),
    "dimensionless": ("", "a plain number"),
}


@functools.cache
def _registry() -> Any:
    import pint

    return pint.UnitRegistry()


def to_si(value: Any, kind: str, where: str) -> float:
    """Convert a number or a unit string to a float in SI units.

    Parameters
    ----------
    value : int, float or str
        A number (already SI) or a string such as ``"10 cm"``.
    kind : str
        One of :data:`DIMENSIONS`.
    where : str
        The field path, for messages (e.g. ``"cables[3].stiffness"``).

    Raises
    ------
    ModelError
        For a bad unit, a unit of the wrong kind, or a value that is not finite.
    """
    unit, words = DIMENSIONS[kind]
    if isinstance(value, bool):
        raise ModelError(f"{where}: expected {words}, got {value!r}")
    if isinstance(value, int | float):
        out = float(value)
    elif isinstance(value, str) and _is_float(value):
        out = float(value)  # a number written as a string: SI
    elif isinstance(value, str):
        import pint

        ureg = _registry()
        try:
            q = ureg.Quantity(value.strip())
        except (
            pint.errors.PintError,
            ValueError,
            TypeError,
            AttributeError,
            SyntaxError,
            KeyError,
        ) as err:
            raise ModelError(
                f"{where}: cannot read {value!r} as {words}: {err}".rstrip()
            ) from None
        if not isinstance(q, ureg.Quantity):  # a bare number in a string
            q = ureg.Quantity(float(q), "")
        try:
            out = float(q.to(unit).magnitude) if unit else float(q.to("").magnitude)
        except pint.errors.DimensionalityError:
            raise ModelError(
                f"{where}: {value!r} is not {words} (its unit is {q.units:~})"
            ) from None
        except (TypeError, ValueError) as err:
            raise ModelError(
                f"{where}: cannot read {value!r} as {words}: {err}"
            ) from None
    else:
        raise ModelError(
            f"{where}: expected {words} (a number or a string with a unit), got {value!r}"
        )
    if not math.isfinite(out):
        raise ModelError(f"{where}: must be finite, got {value!r}")
    return out


def _is_float(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True
