"""Numbers with units in robot files: SI by default, or a string with a unit.

A unit string is checked against limits before pint reads it (at most 100
characters, exponents of at most 100, nothing past 10^1000 on the way, no
power of a power), since pint computes with exact fractions and
``"9**9**9 kg"`` would take it minutes.

``"4.79 lbf/in"``, ``"10 cm"`` and ``"15 deg"`` are converted with pint's
unit definitions to N/m, m and rad (``"0.05 N*m"``, ``"0.05 N m"`` and
``"50 mN·m"`` to N m, ``"8000 rpm"`` and ``"2 rad/s"`` to rad/s, ``"80 s"``
to s, ``"10 Hz"`` to 1/s), in exact rational arithmetic and rounded
once at the end (so ``"2.2 cm"`` is 0.022; angles involve pi, which is a
float). A bare number is taken in SI units (angles in radians).
"""

from __future__ import annotations

import functools
import math
import re
from typing import Any

from ._notice import said_if_slow
from .exceptions import ModelError, suggestion

__all__ = ["DIMENSIONS", "TURN", "is_bare_number", "to_si"]

#: One turn in rad: a bare angle (read in rad, as every bare number is SI)
#: beyond it gets a :class:`tiso.UnitWarning`, in a robot file, a sweep axis
#: or a saved file's "x rad" (it may have been meant in degrees).
TURN = 2 * math.pi

#: quantity kind -> (SI unit, words for messages)
DIMENSIONS = {
    "length": ("m", "a length (m)"),
    "angle": ("rad", "an angle (rad)"),
    "mass": ("kg", "a mass (kg)"),
    "force": ("N", "a force (N)"),
    "stiffness": ("N/m", "a stiffness (N/m)"),
    "force_density": ("N/m", "a force density (N/m)"),
    "acceleration": ("m/s**2", "an acceleration (m/s²)"),
    "torque": ("N*m", "a torque (N m)"),
    "angular_speed": ("rad/s", "an angular speed (rad/s)"),
    "time": ("s", "a time (s)"),
    "frequency": ("1/s", "a rate (1/s)"),
    "dimensionless": ("", "a plain number"),
}


@functools.cache
def _registry() -> Any:
    import fractions

    # (importing pint and reading its definitions: about 1 s, once a process)
    with said_if_slow("reading pint's unit definitions (once a session)", "units read"):
        import pint

        # exact rational arithmetic: "2.2 cm" is 0.022 and "4.79 lbf/in" is
        # the correctly rounded value of 4.79 * 4.4482216152605 / 0.0254 N/m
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
    elif isinstance(value, str) and is_bare_number(value):
        out = float(value)  # a number written as a string: SI
    elif isinstance(value, str):
        import pint

        problem = _beyond_limits(value)
        if problem:
            shown = repr(value) if len(value) <= 40 else repr(value[:40] + "…")
            raise ModelError(f"{where}: cannot read {shown} as {words}: {problem}")
        if kind == "angular_speed" and re.search(r"Hz|hertz", value):
            raise ModelError(
                f"{where}: {value!r} is ambiguous as {words}: pint reads 1 Hz as"
                " 1 rad/s, not one turn per second; write e.g. '60 rpm' or '6.28 rad/s'"
            )
        ureg = _registry()
        q = None
        try:
            q = ureg.Quantity(value.strip())
            if not isinstance(q, ureg.Quantity):  # a bare number in a string
                q = ureg.Quantity(q, "")
            out = float((q.to(unit) if unit else q.to("")).magnitude)
        except pint.errors.DimensionalityError:
            hint = ""
            if re.search(r"\dNm\b|\bNm\b", value):
                # (the user's number in the unit asked for: N/m for a
                # stiffness, N m for a torque)
                number = value.split("N")[0].strip() or "1"
                meant = {"N/m": f"'{number} N/m'", "N*m": f"'{number} N m'"}.get(
                    unit, "'N m' (a torque) or 'N/m' (a stiffness)"
                )
                hint = f" ('Nm' is nanometres: write {meant})"
            raise ModelError(
                f"{where}: {value!r} is not {words} (its unit is {_unit_of(q)}){hint}"
            ) from None
        except Exception as err:  # pint's parser raises many kinds: all mean unreadable
            reason = str(err) or type(err).__name__
            lower = value.lower()
            hint = ""
            if lower != value and unit:
                try:  # (e.g. 'RPM' for 'rpm')
                    ureg.Quantity(lower.strip()).to(unit)
                    hint = suggestion([lower])
                except Exception:
                    hint = ""
            raise ModelError(
                f"{where}: cannot read {value!r} as {words}: {reason}{hint}"
            ) from None
        if kind in ("angular_speed", "frequency"):
            # pint takes an angle as a plain number of radians, so '8000 1/min'
            # converts to rad/s as if each cycle were one radian, and '10 rpm'
            # to a rate of 2 pi times too many poses: refuse the mix-ups
            turns = re.search(r"rpm|rad|rev|deg|turn|cycle|°", value)
            if kind == "angular_speed" and not turns:
                raise ModelError(
                    f"{where}: {value!r} gives no angle: as {words} write e.g. '8000 rpm',"
                    " '8000 rev/min' or '837.8 rad/s' (pint would read 1/min as 1"
                    " rad per minute)"
                )
            if kind == "frequency" and turns:
                raise ModelError(
                    f"{where}: {value!r} is an angular speed, not {words}: write e.g."
                    " '10 Hz' or '10 1/s' (poses per second)"
                )
    else:
        raise ModelError(
            f"{where}: expected {words} (a number or a string with a unit), got {value!r}"
        )
    if not math.isfinite(out):
        raise ModelError(f"{where}: must be finite, got {value!r}")
    return out


def _unit_of(q: Any) -> str:
    try:
        return format(q.units, "~")
    except Exception:  # pint cannot always format what it parsed
        return "?"


#: Limits on unit strings, checked before pint parses one (pint computes with
#: exact fractions: "9**9**9 kg" would take minutes and gigabytes).
MAX_UNIT_TEXT = 100  # characters
MAX_EXPONENT = 100  # |n| in x**n
MAX_MAGNITUDE = 1000  # a bound on |log10| of every intermediate value
_NAME_MAGNITUDE = 30  # |log10| of a unit with an SI prefix, at most (quetta)
_TOKEN = re.compile(
    r"\s*(?:(?P<num>(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)"
    r"|(?P<name>[^\W\d][\w²³¹⁰⁴⁵⁶⁷⁸⁹⁻]*|%|°|µ\w*|Å)"
    r"|(?P<op>\*\*|[-+*/^()·]))"
)


class _TooBig(Exception):
    """A unit string past the limits (the message says which)."""


def _beyond_limits(text: str) -> str:
    """Why pint must not be given `text`, or "" when it may be.

    Tokenises the string and bounds the size of every intermediate value
    without computing it: a number n is |log10 n| (its exponent at most
    400), a unit name 30 (the largest SI prefix), a product or quotient the
    sum of its factors, x**n (or x^n, n a plain number, |n| <= 100) the
    bound of x times |n|; a power of a power (``9**9**9``) is refused, as is
    any string whose bound passes 1000 or that is longer than 100
    characters, and any that is not a sum of products of numbers, unit
    names and powers (an unbalanced parenthesis, a trailing operator, ...).
    """
    if len(text) > MAX_UNIT_TEXT:
        return f"too long (at most {MAX_UNIT_TEXT} characters)"
    tokens: list[tuple[str, str]] = []
    pos, end = 0, len(text.rstrip())
    while pos < end:
        m = _TOKEN.match(text, pos)
        if m is None or m.end() == pos:
            return f"cannot read it at {text[pos : pos + 10]!r}"
        kind = m.lastgroup or "op"
        tokens.append((kind, m.group(kind)))
        pos = m.end()
    for kind, tok in tokens:
        _, _, exp = tok.lower().partition("e")
        if kind == "num" and exp and abs(int(exp)) > 400:
            return "a number too large or too small (exponent past 400)"
    try:
        _, rest = _sum(tokens, 0)
    except _TooBig as err:
        return str(err)
    except IndexError:
        rest = -1
    if rest != len(tokens):  # unbalanced, cut short, two operators in a row ...
        return "expected a number with a unit, such as '10 cm' or '4.79 lbf/in'"
    return ""


def _sum(tokens: list[tuple[str, str]], i: int) -> tuple[float, int]:
    """Bound of a sum of products, and the index after it."""
    total, i = _product(tokens, i)
    while i < len(tokens) and tokens[i] in (("op", "+"), ("op", "-")):
        more, i = _product(tokens, i + 1)
        total = _check(total + more + 1)
    return total, i


def _product(tokens: list[tuple[str, str]], i: int) -> tuple[float, int]:
    total, i = _power(tokens, i)
    while i < len(tokens):
        kind, tok = tokens[i]
        if (kind, tok) in (("op", "*"), ("op", "/"), ("op", "·")):
            i += 1
        elif not (kind in ("num", "name") or tok == "("):
            break  # juxtaposition ("2 kg") multiplies too
        more, i = _power(tokens, i)
        total = _check(total + more)
    return total, i


def _power(tokens: list[tuple[str, str]], i: int) -> tuple[float, int]:
    base, i = _atom(tokens, i)
    if i < len(tokens) and tokens[i] in (("op", "**"), ("op", "^")):
        n, i = _exponent(tokens, i + 1)
        if i < len(tokens) and tokens[i] in (("op", "**"), ("op", "^")):
            raise _TooBig("a power of a power (write the exponent as one number)")
        base = _check(base * abs(n))
    return base, i


def _exponent(tokens: list[tuple[str, str]], i: int) -> tuple[float, int]:
    """A plain exponent: [sign] number, or ([sign] number [/ number])."""
    paren = tokens[i] == ("op", "(")
    i += paren
    sign = 1.0
    while tokens[i] in (("op", "-"), ("op", "+")):
        sign = -sign if tokens[i][1] == "-" else sign
        i += 1
    kind, tok = tokens[i]
    if kind != "num":
        raise _TooBig("an exponent must be a plain number")
    n = sign * float(tok)
    i += 1
    if paren:
        if tokens[i] == ("op", "/") and tokens[i + 1][0] == "num":
            d = float(tokens[i + 1][1])
            n = n / d if d else n
            i += 2
        if tokens[i] != ("op", ")"):
            raise _TooBig("an exponent must be a plain number")
        i += 1
    if not abs(n) <= MAX_EXPONENT:
        raise _TooBig(f"an exponent of at most {MAX_EXPONENT} in size, got {n:g}")
    return n, i


def _atom(tokens: list[tuple[str, str]], i: int) -> tuple[float, int]:
    kind, tok = tokens[i]
    while (kind, tok) in (("op", "-"), ("op", "+")):
        i += 1
        kind, tok = tokens[i]
    if kind == "num":
        x = float(tok)
        return _check(abs(math.log10(x)) + 1 if x > 0 else 1.0), i + 1
    if kind == "name":
        return float(_NAME_MAGNITUDE), i + 1
    if tok == "(":
        inner, i = _sum(tokens, i + 1)
        if tokens[i] != ("op", ")"):
            raise IndexError
        return inner, i + 1
    raise IndexError  # an operator where a value should be: pint says so


def _check(bound: float) -> float:
    if bound > MAX_MAGNITUDE:
        raise _TooBig(
            f"too large a number or unit (past 10^{MAX_MAGNITUDE} on the way)"
        )
    return bound


def is_bare_number(text: str) -> bool:
    """Whether `text` is a number without a unit, which tiso reads in SI.

    Parameters
    ----------
    text : str
        A field's value as written, e.g. ``"0.5"`` or ``"5 mm"``.

    Returns
    -------
    bool
        True for ``"0.5"`` and ``"1e-3"``, False for ``"5 mm"``.
    """
    try:
        float(text)
    except ValueError:
        return False
    return True
