"""Numbers with units in robot files: SI by default, or a string with a unit.

``"4.79 lbf/in"``, ``"10 cm"`` and ``"15 deg"`` are converted with pint's
unit definitions to N/m, m and rad, in exact rational arithmetic and rounded
once at the end (so ``"2.2 cm"`` is 0.022; angles involve pi, which is a
float). A bare number is taken in SI units (angles in radians).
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
    import fractions

    import pint

    # exact rational arithmetic: "2.2 cm" is 0.022 and "4.79 lbf/in" is the
    # correctly rounded value of 4.79 * 4.4482216152605 / 0.0254 N/m
    return pint.UnitRegistry(non_int_type=fractions.Fraction)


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
        q = None
        try:
            q = ureg.Quantity(value.strip())
            if not isinstance(q, ureg.Quantity):  # a bare number in a string
                q = ureg.Quantity(q, "")
            out = float((q.to(unit) if unit else q.to("")).magnitude)
        except pint.errors.DimensionalityError:
            raise ModelError(
                f"{where}: {value!r} is not {words} (its unit is"
                f" {format(q.units, '~') if q is not None else '?'})"
            ) from None
        except Exception as err:  # pint's parser raises many kinds: all mean unreadable
            reason = str(err) or type(err).__name__
            raise ModelError(
                f"{where}: cannot read {value!r} as {words}: {reason}"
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
