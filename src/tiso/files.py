"""Robot files: a robot, its loads, solve settings and motion in one TOML or JSON file.

The format (version 1) is documented in ``docs/robot-files.md`` and by its
JSON Schema (``tiso schema``), which is also what validates a file. Every
number is SI unless written as a string with a unit (``"4.79 lbf/in"``).
Errors name the file, the field path (``cables[3].to``) and, for TOML, the
line.

>>> import tiso, tempfile, pathlib
>>> ex = tiso.load_example("spine2d-hardware")
>>> path = pathlib.Path(tempfile.mkdtemp()) / "rig.toml"
>>> _ = tiso.save(ex, path)
>>> again = tiso.load(path)
>>> again.robot.cable_names, again.num_poses
(('HB', 'HT', 'SB', 'ST'), 50)
"""

from __future__ import annotations

import collections
import json
import math
import re
import tomllib
import warnings
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from . import generators
from ._atomic import write_atomic
from ._typing import FloatArray
from .exceptions import (
    FileError,
    ModelError,
    StiffnessError,
    UnitWarning,
    did_you_mean,
    listed,
)
from .model import Actuator, Body, Cable, Robot, _check_optional_positive
from .robots import Example
from .rotations import check_rotation_matrix, pose_from_transform
from .units import TURN, is_bare_number, to_si

__all__ = [
    "FileError",
    "FORMAT_VERSION",
    "load",
    "save",
    "robot_schema",
    "example_to_dict",
]

FORMAT_VERSION = 1
#: the most poses a file may ask for (a guard against typos like 1e9 steps)
MAX_POSES = 1_000_000
#: the deepest nesting of tables and arrays a robot file may have (the format
#: itself needs 7: motion.poses[t].body[row][column])
MAX_DEPTH = 32
_TOO_DEEP = f"nested too deeply (a robot file has at most {MAX_DEPTH} levels of tables and arrays)"


def robot_schema() -> dict[str, Any]:
    """The JSON Schema of robot files (format 1), as a dict."""
    import importlib.resources  # (imports email, zipfile ...: only when asked)

    text = (
        importlib.resources.files("tiso.schema")
        .joinpath("robot-1.json")
        .read_text(encoding="utf-8")
    )
    out: dict[str, Any] = json.loads(text)
    return out


# ----------------------------------------------------------------------------- paths
def _field(path: Sequence[Any]) -> str:
    out = ""
    for p in path:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else str(p))
    return out


_HEADER = re.compile(r"^\s*(\[\[?)\s*([^\]]+?)\s*\]\]?")
_ASSIGN = re.compile(
    r'^\s*((?:"[^"]*"|[A-Za-z0-9_-]+)(?:\s*\.\s*(?:"[^"]*"|[A-Za-z0-9_-]+))*)\s*='
)


def _split_key(key: str) -> tuple[str, ...]:
    parts = re.findall(r'"([^"]*)"|([A-Za-z0-9_-]+)', key)
    return tuple(a or b for a, b in parts)


def _depth_change(line: str) -> int:
    """Net bracket depth of a line, ignoring strings and comments."""
    depth, quote = 0, ""
    for ch in line:
        if quote:
            if ch == quote:
                quote = ""
        elif ch in "\"'":
            quote = ch
        elif ch == "#":
            break
        elif ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
    return depth


def toml_line_map(text: str) -> dict[tuple[Any, ...], int]:
    """Field path -> line (1-based) of a TOML document, as far as a line scan can tell.

    Knows tables and arrays of tables (dotted too, and nested in arrays of
    tables), keys, and the elements of multi-line arrays one per line.
    """
    out: dict[tuple[Any, ...], int] = {}
    counters: dict[tuple[str, ...], int] = {}
    table: tuple[Any, ...] = ()

    def resolve(keys: tuple[str, ...]) -> tuple[Any, ...]:
        path: list[Any] = []
        for n in range(1, len(keys) + 1):
            path.append(keys[n - 1])
            if keys[:n] in counters and n < len(keys):
                path.append(counters[keys[:n]])
        return tuple(path)

    lines = text.splitlines()
    n = 0
    while n < len(lines):
        line = lines[n]
        m = _HEADER.match(line)
        if m and not _ASSIGN.match(line):
            keys = _split_key(m.group(2))
            if m.group(1) == "[[":
                counters[keys] = counters.get(keys, -1) + 1
                table = (*resolve(keys), counters[keys])
            else:
                table = resolve(keys)
            out.setdefault(table, n + 1)
            n += 1
            continue
        a = _ASSIGN.match(line)
        if a:
            key = (*table, *_split_key(a.group(1)))
            out.setdefault(key, n + 1)
            depth = _depth_change(line[a.end() :])
            index = 0
            while depth > 0 and n + 1 < len(lines):  # a multi-line array or table
                n += 1
                stripped = lines[n].lstrip()
                if depth == 1 and stripped[:1] in "[{\"'0123456789-+" and stripped[:1]:
                    out.setdefault((*key, index), n + 1)
                    index += 1
                depth += _depth_change(lines[n])
        n += 1
    return out


def _find_line(text: str, path: Sequence[Any]) -> int | None:
    """Line of a field in a TOML file (1-based): of the field itself or of the
    nearest enclosing table or key that a line scan can find; None if none."""
    known = toml_line_map(text)
    for n in range(len(path), 0, -1):
        prefix = tuple(path[:n])
        line = known.get(prefix)
        if line is None:  # e.g. [motion.generator] but no [motion]: first line inside
            inside = [v for k, v in known.items() if k[:n] == prefix]
            line = min(inside) if inside else None
        if line is not None:
            return line
    return None


class _Reader:
    """Turns the parsed document into model objects, with located errors."""

    def __init__(self, doc: dict[str, Any], path: str, text: str, toml: bool):
        self.doc, self.path, self.text, self.toml = doc, path, text, toml
        #: bare angles of more than a turn: how many, and the first (field,
        #: value); see :meth:`warn_turns`
        self.turns = 0
        self.first_turn: tuple[str, float] = ("", 0.0)
        #: the stiffness (N/m) of the cables the file gives none, or None
        self.stiffness: float | None = None

    def fail(self, message: str, where: Sequence[Any] = ()) -> FileError:
        line = _find_line(self.text, where) if self.toml else None
        return FileError(message, path=self.path, field=_field(where), line=line)

    def q(self, value: Any, kind: str, where: Sequence[Any]) -> float:
        try:
            v = to_si(value, kind, _field(where))
        except ModelError as err:
            msg = str(err).split(": ", 1)[1] if ": " in str(err) else str(err)
            raise self.fail(msg, where) from None
        bare = not isinstance(value, str) or is_bare_number(value)  # ("30" too)
        if kind == "angle" and bare and abs(v) > TURN:
            self.turn(_field(where), v)
        return v

    def turn(self, field: str, v: float, count: int = 1) -> None:
        """Note `count` bare angles of more than a turn, the first at `field`."""
        if not self.turns:
            self.first_turn = (field, v)
        self.turns += count

    def warn_turns(self) -> None:
        """One UnitWarning for the file's bare angles of more than a turn
        (read in rad, as every bare number is SI; 30 may have meant 30 deg)."""
        if not self.turns:
            return
        field, v = self.first_turn
        n = self.turns
        more = f" (and {n - 1} more)" if n > 1 else ""
        warnings.warn(
            f"{self.path}: {field} = {v:g} is an angle of more than a turn{more},"
            f" read in rad as every bare number is: write '{v:g} deg' if degrees"
            f" were meant ('{v:g} rad' says rad and silences this)",
            UnitWarning,
            stacklevel=3,
        )

    def vec(
        self, value: Any, kinds: Sequence[str], where: Sequence[Any]
    ) -> list[float]:
        if not isinstance(value, list) or len(value) != len(kinds):
            raise self.fail(
                f"expected a list of {len(kinds)} numbers, got {value!r}", where
            )
        return [
            self.q(v, k, [*where, i])
            for i, (v, k) in enumerate(zip(value, kinds, strict=True))
        ]


# ----------------------------------------------------------------------------- load
def load(path: str | Path, *, stiffness: float | None = None) -> Example:
    """Read a robot file (``.toml`` or ``.json``), or a MuJoCo model
    (``.xml`` or ``.mjcf``, through :func:`tiso.from_mjcf`).

    Parameters
    ----------
    path : str or Path
        The file.
    stiffness : float, optional
        Stiffness (N/m) given to every cable the file gives none, before
        its cables are checked (a passive cable needs one).

    Returns
    -------
    Example
        The robot, its poses (one pose if the file has no motion: all bodies
        at the identity), the solve settings and the calibration pose.

    Raises
    ------
    FileError
        (a ModelError) naming the file, the field and, where possible, the line.
    """
    p = Path(path)
    name = str(path)
    from .mjcf import MJCF_SUFFIXES  # (the MuJoCo side, when first used)

    if p.suffix.lower() in MJCF_SUFFIXES:
        from .mjcf_import import from_mjcf

        return from_mjcf(p).with_stiffness(stiffness)
    try:
        text = p.read_text(encoding="utf-8-sig")  # a byte-order mark is no content
    except FileNotFoundError:
        raise FileError("no such file", path=name) from None
    except (OSError, UnicodeDecodeError) as err:
        raise FileError(f"cannot read it: {err}", path=name) from None
    toml = p.suffix.lower() != ".json"
    try:
        doc = tomllib.loads(text) if toml else json.loads(text)
    except RecursionError:  # the parsers recurse once per level
        raise FileError(_TOO_DEEP, path=name) from None
    except tomllib.TOMLDecodeError as err:
        m = re.search(r"line (\d+)", str(err))
        raise FileError(
            f"not valid TOML: {err}", path=name, line=int(m.group(1)) if m else None
        ) from None
    except json.JSONDecodeError as err:
        raise FileError(
            f"not valid JSON: {err.msg}", path=name, line=err.lineno
        ) from None
    if not isinstance(doc, dict):
        raise FileError("the file must hold a table/object at the top", path=name)
    return example_from_dict(doc, path=name, text=text, toml=toml, stiffness=stiffness)


def _check_depth(doc: Any, r: _Reader) -> None:
    """Refuse a document nested deeper than MAX_DEPTH (without recursing:
    level by level over the tables and arrays, skipping plain values)."""
    level: list[Any] = [doc]
    for _ in range(MAX_DEPTH + 1):
        below: list[Any] = []
        for obj in level:
            items = obj.values() if type(obj) is dict else obj
            below.extend(v for v in items if type(v) is dict or type(v) is list)
        if not below:
            return
        level = below
    raise r.fail(_TOO_DEEP, _deep_field(doc))


def _deep_field(doc: Any) -> list[Any]:
    """The field of a document nested too deeply: up to where the nesting of
    bare arrays starts (found depth first, without recursing)."""
    stack: list[tuple[Any, tuple[Any, ...]]] = [(doc, ())]
    while stack:
        obj, path = stack.pop()
        if len(path) > MAX_DEPTH:
            cut = next(
                (
                    i
                    for i in range(len(path) - 1)
                    if isinstance(path[i], int) and isinstance(path[i + 1], int)
                ),
                MAX_DEPTH,
            )
            return list(path[:cut])
        if isinstance(obj, dict):
            stack.extend((v, (*path, k)) for k, v in obj.items())
        elif isinstance(obj, list):
            stack.extend((v, (*path, i)) for i, v in enumerate(obj))
    return []  # pragma: no cover - only called for a document that is too deep


def _validate(doc: dict[str, Any], r: _Reader) -> None:
    import jsonschema

    if "tiso" not in doc:
        raise r.fail(
            "missing the format version: put `tiso = 1` at the top of the file"
        )
    if doc.get("tiso") != FORMAT_VERSION:
        raise r.fail(
            f"unsupported format version {doc.get('tiso')!r} (this tiso reads {FORMAT_VERSION})",
            ["tiso"],
        )
    validator = jsonschema.Draft202012Validator(robot_schema())
    motion = doc.get("motion")
    if (
        isinstance(motion, dict)
        and isinstance(motion.get("poses"), list)
        and motion["poses"]
    ):
        # explicit poses are checked as arrays by _motion (and, where they are
        # not plain numbers, pose by pose, with located errors), not number by
        # number here: 666,666 poses took minutes in the schema
        doc = {**doc, "motion": {**motion, "poses": [{}]}}
    motion = doc.get("motion")
    if (
        isinstance(motion, dict)
        and isinstance(motion.get("times"), list)
        and motion["times"]
        and all(type(t) is int or type(t) is float for t in motion["times"])
    ):
        # plain numbers: checked as an array by _timing, not one by one here
        doc = {**doc, "motion": {**motion, "times": [0.0]}}
    errors = sorted(
        validator.iter_errors(doc),
        key=lambda e: (len(e.absolute_path), list(map(str, e.absolute_path))),
    )
    if not errors:
        return
    err = jsonschema.exceptions.best_match(errors)
    where = list(err.absolute_path)
    msg = err.message
    if err.validator == "additionalProperties":
        extra = re.findall(r"'([^']+)'", msg)
        allowed = list(err.schema.get("properties", {}))
        msg = (
            f"unknown field {extra[0]!r}"
            + (
                did_you_mean(extra[0], allowed, n=1)
                or f" (allowed: {', '.join(allowed)})"
            )
            if extra
            else msg
        )
        if extra:
            where = [*where, extra[0]]  # so that the line is the unknown key's
    elif err.validator == "required":
        msg = msg.replace("is a required property", "is missing")
    elif err.validator in ("oneOf", "anyOf"):
        msg = f"{_short(err.instance)} is not valid here"
        desc = err.schema.get("description")
        if desc:
            msg += f" (expected {desc})"
    else:
        msg = _in_words(err) or msg
    raise r.fail(msg, where)


#: what a pattern of the schema asks for, in words
_PATTERN_WORDS = {
    "^[^.]+\\.[^.]+$": "'body.node' (a body's name, a dot, one of its node names)",
    "^[^.]+$": "a name without a dot (a dot joins a body's and a node's names)",
}
_TYPE_WORDS = {
    "array": "a list",
    "object": "a table",
    "string": "a string",
    "number": "a number",
    "integer": "a whole number",
    "boolean": "true or false",
}


def _short(value: Any) -> str:
    """repr of a value from a file, cut short (a file's values can be huge)."""
    import reprlib

    short = reprlib.Repr()
    short.maxstring, short.maxother, short.maxlist, short.maxdict = 60, 60, 6, 4
    short.maxlevel = 3
    return short.repr(value)


def _in_words(err: Any) -> str:
    """A schema error as what is expected and what was found ("" to keep
    jsonschema's own message)."""
    got, v = err.instance, err.validator_value
    if err.validator == "pattern":
        want = _PATTERN_WORDS.get(v) or err.schema.get("description") or "other text"
        return f"expected {want}, got {_short(got)}"
    if err.validator == "type":
        kinds = v if isinstance(v, list) else [v]
        want = " or ".join(str(_TYPE_WORDS.get(str(k), k)) for k in kinds)
        return f"expected {want}, got {_short(got)}"
    if err.validator in ("minItems", "maxItems") and isinstance(got, list):
        bound = "at least" if err.validator == "minItems" else "at most"
        return (
            f"expected {bound} {v} entr{'y' if v == 1 else 'ies'}, got {len(got)}:"
            f" {_short(got)}"
        )
    if err.validator == "minimum" and not isinstance(got, bool):
        return f"expected at least {v}, got {_short(got)}"
    if err.validator in ("minLength", "minProperties") and v == 1:
        return f"must not be empty, got {_short(got)}"
    return ""


def example_from_dict(
    doc: dict[str, Any], *, path: str = "<dict>", text: str = "", toml: bool = False,
    stiffness: float | None = None,
) -> Example:  # fmt: skip
    """Build an :class:`Example` from a parsed robot file (see :func:`load`;
    `stiffness` (N/m) goes to the cables the file gives none)."""
    r = _Reader(doc, path, text, toml)
    r.stiffness = _check_optional_positive(stiffness, "stiffness", allow_zero=False)
    _check_depth(doc, r)
    _validate(doc, r)
    bodies = _bodies(r)
    d = bodies[0].dimension if bodies else 2
    nodes = {b.name: b.node_names for b in bodies}
    cables = _cables(r, nodes)
    gravity = doc.get("gravity", {})
    sup = doc.get("supports", {})
    for key in ("pinned",):
        for i, ref in enumerate(sup.get(key, [])):
            _check_ref(r, ref, nodes, ["supports", key, i])
    for gi, group in enumerate(sup.get("equal_reactions", [])):
        for i, ref in enumerate(group):
            _check_ref(r, ref, nodes, ["supports", "equal_reactions", gi, i])
    loads = {}
    for ref, f in doc.get("loads", {}).items():
        _check_ref(r, ref, nodes, ["loads", ref])
        loads[ref] = r.vec(f, ["force"] * d, ["loads", ref])
    g = r.q(gravity.get("g", 9.81), "acceleration", ["gravity", "g"])
    if g < 0:
        raise r.fail(
            f"g must be >= 0 (set its sense with `direction`), got {g}",
            ["gravity", "g"],
        )
    if "direction" in gravity:
        direction = r.vec(
            gravity["direction"], ["dimensionless"] * d, ["gravity", "direction"]
        )
        if not any(direction):
            raise r.fail(
                "the direction of gravity must not be zero", ["gravity", "direction"]
            )
    pins = sup.get("pinned", [])
    for i, ref in enumerate(pins):
        if ref in pins[:i]:
            raise r.fail(f"{ref!r} is pinned twice", ["supports", "pinned", i])
    try:
        robot = Robot(
            bodies,
            cables,
            gravity=g,
            gravity_direction=(
                r.vec(
                    gravity["direction"],
                    ["dimensionless"] * d,
                    ["gravity", "direction"],
                )
                if "direction" in gravity
                else None
            ),
            loads=loads or None,
            pinned=sup.get("pinned", ()),
            frictionless=sup.get("frictionless", False),
            equal_reactions=sup.get("equal_reactions", ()),
            name=doc.get("name", ""),
        )
    except FileError:
        raise
    except ModelError as err:
        raise r.fail(str(err)) from None
    options = _options(r, doc.get("solve", {}), robot.num_cables)
    poses, calibration = _motion(r, robot, doc.get("motion", {}))
    times = _timing(r, doc.get("motion", {}), len(poses))
    r.warn_turns()
    return Example(
        name=doc.get("name", Path(path).stem),
        summary=doc.get("description", ""),
        robot=robot,
        poses=poses,
        options=options,
        source=path,
        calibration_pose=calibration,
        times=times,
    )


def _check_ref(
    r: _Reader, ref: Any, nodes: Mapping[str, Sequence[str]], where: Sequence[Any]
) -> None:
    parts = str(ref).split(".")
    if len(parts) != 2:
        raise r.fail(f"expected 'body.node', got {ref!r}", where)
    body, node = parts
    if body not in nodes:
        hint = did_you_mean(body, nodes) or f" (bodies: {', '.join(nodes)})"
        raise r.fail(f"unknown body {body!r}{hint}", where)
    if node not in nodes[body]:
        hint = (
            did_you_mean(node, nodes[body], show=lambda c: repr(f"{body}.{c}"))
            or f" (its nodes: {', '.join(nodes[body])})"
        )
        raise r.fail(f"body {body!r} has no node {node!r}{hint}", where)


def _bodies(r: _Reader) -> list[Body]:
    out: list[Body] = []
    raw_by_name: dict[str, dict[str, Any]] = {}
    seen: set[str] = set()
    for i, raw in enumerate(r.doc["bodies"]):
        where = ["bodies", i]
        name = raw["name"]
        if name in seen:
            raise r.fail(f"duplicate body name {name!r}", [*where, "name"])
        seen.add(name)
        spec = dict(raw)
        if "like" in raw:
            if raw["like"] not in raw_by_name:
                hint = (
                    did_you_mean(raw["like"], raw_by_name, n=1)
                    or " (it must be an earlier body)"
                )
                raise r.fail(
                    f"`like` names unknown body {raw['like']!r}{hint}", [*where, "like"]
                )
            base = raw_by_name[raw["like"]]
            copied: tuple[str, ...] = ("nodes", "bars", "mass", "masses")
            if "mass" in raw or "masses" in raw:  # its own masses replace these
                copied = ("nodes", "bars")
            spec = {**{k: v for k, v in base.items() if k in copied}, **raw}
            spec.pop("like")
        if "nodes" not in spec:
            raise r.fail("a body needs `nodes` (or `like` an earlier body)", where)
        raw_by_name[name] = spec
        counts = {
            n: len(v) if isinstance(v, list) else -1 for n, v in spec["nodes"].items()
        }
        common = collections.Counter(counts.values()).most_common(1)
        d = common[0][0] if common else 0  # (most nodes' count; the first's in a tie)
        # (the schema gives every body a node: where d is no count a node may
        # have, its nodes are the odd ones)
        odd = [n for n, c in counts.items() if c != d or c not in (2, 3)]
        if odd:
            got = counts[odd[0]]
            alike = [n for n in odd if counts[n] == got]  # (named together)
            one = len(alike) == 1
            named = f"node {alike[0]!r}" if one else f"nodes {listed(map(repr, alike))}"
            what = (
                f"{named} {'is not a list' if one else 'are not lists'} of coordinates"
                if got < 0
                else f"{named} {'has' if one else 'have'} {got}"
                f" coordinate{'s' if got != 1 else ''}"
            )
            others = f" (the body's other nodes have {d})" if d in (2, 3) else ""
            raise r.fail(
                f"{what}{others}: every node needs 2 (2D) or 3 (3D) coordinates",
                [*where, "nodes", odd[0]],
            )
        nodes = {
            n: r.vec(v, ["length"] * d, [*where, "nodes", n])
            for n, v in spec["nodes"].items()
        }
        masses: dict[str, float] | None = None
        mass: float | None = None
        if "mass" in spec and "masses" in spec:
            raise r.fail("give `mass` or `masses`, not both", where)
        if isinstance(spec.get("mass"), dict):
            at = spec["mass"]["at"]
            if at not in nodes:
                raise r.fail(
                    f"unknown node {at!r}{did_you_mean(at, nodes, n=1)}",
                    [*where, "mass", "at"],
                )
            masses = {at: r.q(spec["mass"]["value"], "mass", [*where, "mass", "value"])}
        elif "mass" in spec:
            mass = r.q(spec["mass"], "mass", [*where, "mass"])
        if "masses" in spec:
            masses = {
                n: r.q(v, "mass", [*where, "masses", n])
                for n, v in spec["masses"].items()
            }
        try:
            out.append(
                Body(
                    name,
                    nodes,
                    bars=[tuple(b) for b in spec.get("bars", [])],
                    masses=masses,
                    mass=mass,
                    anchored=bool(spec.get("anchored", False)),
                )
            )
        except ModelError as err:
            msg = re.sub(rf"^body {re.escape(repr(name))}: ", "", str(err))
            node = re.search(r"mass of node '([^']+)'", msg)
            if "bars[" in msg:
                field = [*where, "bars", int(re.search(r"bars\[(\d+)\]", msg).group(1))]  # type: ignore[union-attr]
            elif node:
                field = [
                    *where,
                    "mass" if "mass" in spec and "masses" not in spec else "masses",
                    node.group(1),
                ]
            elif msg.startswith("mass"):
                field = [*where, "mass"]
            else:
                field = where
            raise r.fail(msg, field) from None
    for i, b in enumerate(out):
        if b.dimension != out[0].dimension:
            raise r.fail(
                f"body {b.name!r} is {b.dimension}D but {out[0].name!r} is {out[0].dimension}D:"
                " every body needs the same number of coordinates",
                ["bodies", i, "nodes"],
            )
    return out


_BOUNDS = (
    ("stiffness", "stiffness"),
    ("min_force_density", "force_density"),
    ("min_rest_length", "length"),
    ("max_tension", "force"),
)


#: actuator field -> quantity kind (counts_per_turn, a whole number, apart)
_ACTUATOR_FIELDS = (
    ("spool_radius", "length"),
    ("gear_ratio", "dimensionless"),
    ("max_torque", "torque"),
    ("max_speed", "angular_speed"),
)


def _cable_kwargs(
    r: _Reader,
    raw: Mapping[str, Any],
    where: Sequence[Any],
    defaults: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """A cable's (or a cable set's) stiffness, bounds, `passive` and
    actuator fields, each checked where it is written: a set's bad value is
    the set's field, not its first cable's.

    The actuator is kept as a dict of SI fields (a cable's own fields
    override its set's one by one) and made an :class:`Actuator` by
    :func:`_cable_args`; ``_passive_at`` and ``_actuator_at`` say where the
    cable's `passive` and `actuator` were written, for messages.
    """
    out: dict[str, Any] = dict(defaults or {})
    for key, kind in _BOUNDS:
        if key in raw:
            v = r.q(raw[key], kind, [*where, key])
            try:
                _check_optional_positive(
                    v, key, allow_zero=key in ("min_force_density", "min_rest_length")
                )
            except ModelError as err:
                raise r.fail(str(err), [*where, key]) from None
            out[key] = v
    if "passive" in raw:
        out["passive"] = raw["passive"]  # a boolean (the schema says so)
        out["_passive_at"] = [*where, "passive"]
    if "actuator" in raw:
        own = _actuator_fields(r, raw["actuator"], [*where, "actuator"])
        out["actuator"] = {**out.get("actuator", {}), **own}
        out["_actuator_at"] = [*where, "actuator"]
    elif defaults and raw.get("passive") is True and "actuator" in out:
        # a cable of a motorised set marked passive has no motor
        out.pop("actuator")
        out.pop("_actuator_at", None)
    return out


def _actuator_fields(
    r: _Reader, raw: Mapping[str, Any], where: Sequence[Any]
) -> dict[str, Any]:
    """The fields of an ``actuator = {...}`` table in SI units, each checked
    (> 0; counts_per_turn a positive whole number) where it is written."""
    out: dict[str, Any] = {}
    for key, kind in _ACTUATOR_FIELDS:
        if key in raw:
            v = r.q(raw[key], kind, [*where, key])
            if not v > 0:
                raise r.fail(f"must be > 0, got {v:g}", [*where, key])
            out[key] = v
    if "counts_per_turn" in raw:
        v = raw["counts_per_turn"]
        if type(v) is not int or v <= 0:  # (the schema refuses most of these)
            raise r.fail(
                f"expected a positive whole number (encoder counts per motor turn), got {v!r}",
                [*where, "counts_per_turn"],
            )
        out["counts_per_turn"] = v
    return out


def _cable_args(
    r: _Reader, name: str, kw: Mapping[str, Any], where: Sequence[Any]
) -> dict[str, Any]:
    """Keyword arguments of :class:`Cable` from :func:`_cable_kwargs`'
    result: the actuator made, passive cables checked, errors located at
    the field that causes them."""
    out = dict(kw)
    passive_at = out.pop("_passive_at", list(where))
    actuator_at = out.pop("_actuator_at", list(where))
    fields = out.pop("actuator", None)
    if out.get("stiffness") is None and r.stiffness is not None:
        out["stiffness"] = r.stiffness  # (the caller's, e.g. --stiffness)
    if out.get("passive") and out.get("stiffness") is None:
        raise r.fail(
            "a passive cable needs a stiffness (its one rest length holds each pose"
            " through its stretch): give `stiffness`",
            passive_at,
        ) from StiffnessError("a passive cable", [name], 0)  # (what the CLI reads)
    if fields is not None:
        if out.get("passive"):
            raise r.fail(
                "a passive cable has no actuator: drop `actuator` or `passive = true`",
                actuator_at,
            )
        if "spool_radius" not in fields:
            raise r.fail(
                'an actuator needs `spool_radius` (the drum radius, e.g. "10 mm")',
                actuator_at,
            )
        try:
            out["actuator"] = Actuator(**fields)
        except ModelError as err:  # (the fields are checked: a guard)
            raise r.fail(str(err), actuator_at) from None
    return out


def _cables(r: _Reader, nodes: Mapping[str, Sequence[str]]) -> list[Cable]:
    out: list[Cable] = []
    names: dict[str, str] = {}

    def add(
        name: str, a: str, b: str, kw: dict[str, Any], where: Sequence[Any]
    ) -> None:
        if name in names:
            raise r.fail(
                f"duplicate cable name {name!r} (also at {names[name]})", where
            )
        names[name] = _field(where)
        for end, ref in (("from", a), ("to", b)):
            _check_ref(r, ref, nodes, [*where, end])
        if a.split(".")[0] == b.split(".")[0]:
            raise r.fail(
                f"cable {name!r} joins two nodes of body {a.split('.')[0]!r}: a cable must join different bodies",
                where,
            )
        args = _cable_args(r, name, kw, where)
        try:
            out.append(Cable(name, a, b, **args))
        except ModelError as err:
            # (a missing stiffness stays the cause: the CLI names --stiffness)
            cause = err if isinstance(err, StiffnessError) else None
            raise r.fail(re.sub(r"^cable '[^']*': ", "", str(err)), where) from cause

    for si, cset in enumerate(r.doc.get("cable_sets", [])):
        where = ["cable_sets", si]
        chain = cset["bodies"]
        for j, body in enumerate(chain):
            if body not in nodes:
                raise r.fail(
                    f"unknown body {body!r}{did_you_mean(body, nodes, n=1)}",
                    [*where, "bodies", j],
                )
        prefix = cset.get("node_prefix", {})
        for body in prefix:
            if body not in chain:
                raise r.fail(
                    f"node_prefix names {body!r}, which is not in this set's bodies",
                    [*where, "node_prefix", body],
                )
        set_kw = _cable_kwargs(r, cset, where)
        for k in range(1, len(chain)):
            a, b = chain[k - 1], chain[k]
            for ci, spec in enumerate(cset["cables"]):
                cw = [*where, "cables", ci]
                label = spec["name"]
                name = label.replace("{k}", str(k)) if "{k}" in label else f"{label}{k}"
                kw = _cable_kwargs(r, spec, cw, set_kw)
                add(
                    name,
                    f"{a}.{prefix.get(a, '')}{spec['from']}",
                    f"{b}.{prefix.get(b, '')}{spec['to']}",
                    kw,
                    cw,
                )
    for i, raw in enumerate(r.doc.get("cables", [])):
        where = ["cables", i]
        add(raw["name"], raw["from"], raw["to"], _cable_kwargs(r, raw, where), where)
    if not out:
        raise r.fail("the robot has no cables: add [[cables]] or [[cable_sets]]")
    return out


def _options(r: _Reader, raw: Mapping[str, Any], num_cables: int) -> dict[str, Any]:
    out: dict[str, Any] = {}
    if "objective" in raw:
        obj = raw["objective"]
        if isinstance(obj, str):
            out["objective"] = obj
        else:
            w = np.asarray(obj, dtype=float)
            if w.shape != (num_cables,) or not np.all(np.isfinite(w)) or np.any(w <= 0):
                raise r.fail(
                    f"objective weights must be {num_cables} finite numbers > 0 (one per"
                    f" cable), got {obj!r}",
                    ["solve", "objective"],
                )
            out["objective"] = w
    for key, kind, lowest in (
        ("min_force_density", "force_density", ">= 0"),
        ("min_rest_length", "length", ">= 0"),
        ("max_tension", "force", "> 0"),
    ):
        if key in raw:
            v = r.q(raw[key], kind, ["solve", key])
            if v < 0 or (lowest == "> 0" and v == 0):
                raise r.fail(f"must be {lowest}, got {v:g}", ["solve", key])
            out[key] = v
    return out


def _pose_array(r: _Reader, robot: Robot, raw: Any, where: Sequence[Any]) -> FloatArray:
    """One pose as pose vectors, shape (num_bodies, 3|6).

    Each body's entry is a pose vector (numbers or unit strings) or a
    homogeneous transform; anchored bodies left out of a table get zeros.
    """
    d, p = robot.dimension, robot.pose_size
    kinds = ["length"] * d + ["angle"] * (p - d)
    names = [b.name for b in robot.bodies]
    if isinstance(raw, dict):
        unknown = [k for k in raw if k not in names]
        if unknown:
            raise r.fail(
                f"unknown body {unknown[0]!r}{did_you_mean(unknown[0], names, n=1)}",
                [*where, unknown[0]],
            )
        missing = [b.name for b in robot.bodies if b.name not in raw and not b.anchored]
        if missing:
            raise r.fail(
                f"no pose for bodies {missing} (only anchored bodies may be left out)",
                where,
            )
        entries = [raw.get(n) for n in names]
    elif isinstance(raw, list) and len(raw) == robot.num_bodies:
        entries = list(raw)
    else:
        came = (
            f"a list of {len(raw)} (a list names every body, anchored ones too)"
            if isinstance(raw, list)
            else _short(raw)
        )
        raise r.fail(
            f"a pose is a table of body name -> pose, or a list of {robot.num_bodies}"
            f" body poses; got {came}",
            where,
        )
    out = np.zeros((robot.num_bodies, p))
    for k, e in enumerate(entries):
        w = [*where, names[k] if isinstance(raw, dict) else k]
        if e is None:
            continue
        if isinstance(e, list) and e and all(isinstance(row, list) for row in e):
            T = (
                np.asarray(e, dtype=float)
                if all(len(row) == d + 1 for row in e)
                else None
            )
            if T is None or T.shape != (d + 1, d + 1) or not np.all(np.isfinite(T)):
                raise r.fail(f"a transform must be {d + 1} x {d + 1} finite numbers", w)
            if not np.array_equal(T[d], np.eye(d + 1)[d]):
                raise r.fail(
                    f"the last row of a transform must be {np.eye(d + 1)[d].tolist()}",
                    w,
                )
            try:
                check_rotation_matrix(T[:d, :d], name="its rotation")
            except ValueError as err:
                raise r.fail(str(err), w) from None
            out[k] = pose_from_transform(T)
        else:
            if isinstance(e, list) and len(e) != p:
                coords = "x, y, angle" if d == 2 else "x, y, z, phi_x, phi_y, phi_z"
                raise r.fail(
                    f"a body's pose in a {d}D robot is {p} numbers ({coords}), or a"
                    f" {d + 1} x {d + 1} transform; got {len(e)}: {_short(e)}",
                    w,
                )
            out[k] = r.vec(e, kinds, w)
    return out


def _pose_columns(robot: Robot, raw: Any) -> FloatArray | None:
    """Explicit poses as one array, when every pose is a table of the same
    bodies, each a list of pose_size plain finite numbers (no units, no
    transforms); None otherwise (they are read pose by pose). Checked as
    arrays: a column per body, its types in one pass, then numpy."""
    import itertools

    if not isinstance(raw, list) or not raw or not isinstance(raw[0], dict):
        return None
    keys = raw[0].keys()
    if not keys or not all(type(p) is dict and p.keys() == keys for p in raw):
        return None
    names = [b.name for b in robot.bodies]
    if not set(keys) <= set(names) or any(
        b.name not in keys for b in robot.bodies if not b.anchored
    ):
        return None
    out = np.zeros((len(raw), robot.num_bodies, robot.pose_size))
    for key in keys:
        column = [p[key] for p in raw]
        if set(map(type, column)) != {list}:
            return None
        if not set(map(type, itertools.chain.from_iterable(column))) <= {int, float}:
            return None  # bool, str (a unit), list (a transform), ...
        try:
            values = np.array(column, dtype=float)
        except (ValueError, OverflowError):  # ragged, or an int too large
            return None
        if values.shape != (len(raw), robot.pose_size) or not np.isfinite(values).all():
            return None
        out[:, names.index(key)] = values
    return out


def _motion(
    r: _Reader, robot: Robot, raw: Mapping[str, Any]
) -> tuple[FloatArray, FloatArray | None]:
    where = ["motion"]
    kinds = [k for k in ("poses", "keyframes", "generator") if k in raw]
    if len(kinds) > 1:
        raise r.fail(
            f"give one of poses, keyframes or generator, not {' and '.join(kinds)}",
            where,
        )
    calibration = None
    if "calibration" in raw:
        calibration = _pose_array(r, robot, raw["calibration"], [*where, "calibration"])
    if not kinds:
        return np.zeros((1, robot.num_bodies, robot.pose_size)), calibration
    if "poses" in raw:
        fast = _pose_columns(robot, raw["poses"])
        if fast is not None:
            d = robot.dimension
            over = np.argwhere(np.abs(fast[:, :, d:]) > TURN)
            if len(over):  # (as r.q notes them, pose by pose)
                t, k, j = over[0]
                w = [*where, "poses", int(t), robot.bodies[k].name, d + int(j)]
                r.turn(_field(w), float(fast[t, k, d + j]), len(over))
            return fast, calibration
        poses = [  # units, transforms, or a mistake: pose by pose, located
            _pose_array(r, robot, p, [*where, "poses", t])
            for t, p in enumerate(raw["poses"])
        ]
        return np.array(poses), calibration
    if "keyframes" in raw:
        keys = raw["keyframes"]
        frames = []
        for i, kf in enumerate(keys):
            frames.append(
                _pose_array(r, robot, kf["pose"], [*where, "keyframes", i, "pose"])
            )
        at = np.array(
            [kf.get("at", float(i)) for i, kf in enumerate(keys)], dtype=float
        )
        for i in range(len(at)):
            if not np.isfinite(at[i]):
                raise r.fail(
                    "a keyframe time `at` must be finite",
                    [*where, "keyframes", i, "at"],
                )
            if i and at[i] <= at[i - 1]:
                raise r.fail(
                    f"keyframe times `at` must increase ({at[i - 1]:g} then {at[i]:g})",
                    [*where, "keyframes", i, "at"],
                )
        steps = int(raw.get("steps", len(keys)))
        if steps > MAX_POSES:
            raise r.fail(f"at most {MAX_POSES} poses, got {steps}", [*where, "steps"])
        times = np.linspace(at[0], at[-1], steps)
        F = np.array(frames)
        sampled = np.empty((steps, *F.shape[1:]))
        for idx in np.ndindex(*F.shape[1:]):
            sampled[(slice(None), *idx)] = np.interp(times, at, F[(slice(None), *idx)])
        return sampled, calibration
    return _generated(r, robot, raw["generator"]), calibration


def _timing(r: _Reader, raw: Mapping[str, Any], num_poses: int) -> FloatArray | None:
    """The time of each pose in s, shape (T,), from ``[motion]``'s one of
    `times` (explicit, strictly increasing), `duration` (poses evenly
    spaced from 0 to it) or `rate` (poses per second: pose t at t / rate);
    None for an untimed motion."""
    where = ["motion"]
    given = [k for k in ("times", "duration", "rate") if k in raw]
    if len(given) > 1:
        raise r.fail(
            f"give one of times, duration or rate, not {' and '.join(given)}",
            [*where, given[1]],
        )
    if not given:
        return None
    T = num_poses
    if "duration" in raw:
        duration = r.q(raw["duration"], "time", [*where, "duration"])
        if not duration > 0:
            raise r.fail(
                f"the duration must be > 0, got {duration:g} s", [*where, "duration"]
            )
        return np.linspace(0.0, duration, T)
    if "rate" in raw:
        rate = r.q(raw["rate"], "frequency", [*where, "rate"])
        if not rate > 0:
            raise r.fail(
                f"the rate (poses per second) must be > 0, got {rate:g}",
                [*where, "rate"],
            )
        return np.arange(T) / rate
    values = raw["times"]
    w = [*where, "times"]
    if len(values) != T:
        raise r.fail(
            f"expected one time per pose: the motion has {T} pose{'s' if T != 1 else ''},"
            f" got {len(values)} times",
            w,
        )
    if all(type(t) is int or type(t) is float for t in values):
        times = np.array(values, dtype=float)
    else:  # unit strings: one by one, located
        times = np.array([r.q(t, "time", [*w, i]) for i, t in enumerate(values)])
    bad = np.flatnonzero(~np.isfinite(times))
    if bad.size:
        raise r.fail(f"must be finite, got {values[bad[0]]!r}", [*w, int(bad[0])])
    steps = np.flatnonzero(np.diff(times) <= 0)
    if steps.size:
        i = int(steps[0]) + 1
        raise r.fail(
            f"times must increase strictly: times[{i}] = {times[i]:g} s after"
            f" times[{i - 1}] = {times[i - 1]:g} s",
            [*w, i],
        )
    return times


#: generator -> parameters: name -> kind ("length", "angle", "int", "dimensionless", or (kind, n) vectors)
GENERATORS: dict[str, dict[str, Any]] = {
    "bend_two_bodies_2d": {
        "start": ("length", 2),
        "angle0": "angle",
        "sweep_min": "angle",
        "sweep_max": "angle",
        "center": ("length", 2),
        "num_poses": "int",
    },
    "bend_chain_2d": {
        "step": ("length", 2),
        "angle0": "angle",
        "sweep_min": "angle",
        "sweep_max": "angle",
        "center": ("length", 2),
        "num_poses": "int",
        "num_bodies": "int",
        "ratio": "dimensionless",
    },
    "straight_chain_3d": {
        "step": ("length", 3),
        "rotation": ("angle", 3),
        "num_moving": "int",
    },
    "arc_x_3d": {
        "x0": "length",
        "xf": "length",
        "height": "length",
        "num_bodies": "int",
    },
    "arc_x_steps_3d": {
        "x0": "length",
        "xf": "length",
        "height0": "length",
        "height_final": "length",
        "num_bodies": "int",
        "num_poses": "int",
    },
}
_OPTIONAL = {"bend_chain_2d": {"ratio"}}


def _generated(r: _Reader, robot: Robot, raw: Mapping[str, Any]) -> FloatArray:
    where = ["motion", "generator"]
    kind = raw["type"]
    spec = GENERATORS[kind]
    unknown = [k for k in raw if k != "type" and k not in spec]
    if unknown:
        raise r.fail(
            f"unknown parameter {unknown[0]!r} of {kind}"
            + (
                did_you_mean(unknown[0], spec, n=1)
                or f" (parameters: {', '.join(spec)})"
            ),
            [*where, unknown[0]],
        )
    args: dict[str, Any] = {}
    for key, k in spec.items():
        if key not in raw:
            if key in _OPTIONAL.get(kind, set()):
                continue
            raise r.fail(
                f"{kind} needs parameter {key!r} (parameters: {', '.join(spec)})", where
            )
        w = [*where, key]
        if k == "int":
            v = raw[key]
            if not isinstance(v, int) or isinstance(v, bool) or not 1 <= v <= MAX_POSES:
                raise r.fail(f"expected an integer from 1 to {MAX_POSES}, got {v!r}", w)
            args[key] = raw[key]
        elif isinstance(k, tuple):
            args[key] = r.vec(raw[key], [k[0]] * k[1], w)
        else:
            args[key] = r.q(raw[key], k, w)
    gen_d = 2 if kind.endswith("_2d") else 3
    if gen_d != robot.dimension:
        raise r.fail(
            f"{kind} makes {gen_d}D poses, but the robot is {robot.dimension}D",
            [*where, "type"],
        )
    out = np.asarray(getattr(generators, kind)(**args), dtype=float)
    if out.ndim == 2:
        out = out[None]
    if out.shape[1:] != (robot.num_bodies, robot.pose_size):
        raise r.fail(
            f"{kind} makes poses of {out.shape[1]} bodies, but the robot has {robot.num_bodies}",
            where,
        )
    return out


# ----------------------------------------------------------------------------- save
def robot_to_dict(robot: Robot) -> dict[str, Any]:
    """A robot as a format-1 document (explicit bodies and cables, SI numbers)."""
    doc: dict[str, Any] = {"tiso": FORMAT_VERSION}
    if robot.name:
        doc["name"] = robot.name
    g = np.asarray(robot.gravity_vector)
    default_dir = np.zeros(robot.dimension)
    default_dir[-1] = -1.0
    grav: dict[str, Any] = {"g": float(robot.gravity)}
    if robot.gravity > 0 and not np.allclose(
        g / robot.gravity, default_dir, rtol=0, atol=0
    ):
        grav["direction"] = [float(v) for v in g / robot.gravity]
    doc["gravity"] = grav
    bodies = []
    for b in robot.bodies:
        body: dict[str, Any] = {"name": b.name}
        if b.anchored:
            body["anchored"] = True
        body["nodes"] = {
            n: [float(v) for v in c]
            for n, c in zip(b.node_names, b.local_coordinates, strict=True)
        }
        if b.bars:
            body["bars"] = [list(bar) for bar in b.bars]
        masses = {
            n: float(m)
            for n, m in zip(b.node_names, b.node_masses, strict=True)
            if m != 0
        }
        if masses:
            body["masses"] = masses
        bodies.append(body)
    doc["bodies"] = bodies
    cables = []
    for c in robot.cables:
        cab: dict[str, Any] = {"name": c.name, "from": _ref(c.start), "to": _ref(c.end)}
        for key, _ in _BOUNDS:
            v = getattr(c, key)
            if v is not None:
                cab[key] = float(v)
        if c.passive:
            cab["passive"] = True
        if c.actuator is not None:
            cab["actuator"] = _actuator_to_dict(c.actuator)
        cables.append(cab)
    doc["cables"] = cables
    sup: dict[str, Any] = {}
    if robot.pinned_nodes.size:
        sup["pinned"] = [robot.node_names[i] for i in robot.pinned_nodes]
        sup["frictionless"] = robot.frictionless
        if robot.reaction_groups:
            sup["equal_reactions"] = [
                [robot.node_names[i] for i in g] for g in robot.reaction_groups
            ]
        doc["supports"] = sup
    loads = {
        robot.node_names[j]: [float(v) for v in robot.load_vectors[j]]
        for j in np.flatnonzero(np.any(robot.load_vectors != 0, axis=1))
    }
    if loads:
        doc["loads"] = loads
    return doc


def _actuator_to_dict(act: Actuator) -> dict[str, Any]:
    """An actuator as its ``actuator = {...}`` table (SI numbers, only the
    fields that are set)."""
    out: dict[str, Any] = {
        "spool_radius": float(act.spool_radius),
        "gear_ratio": float(act.gear_ratio),
    }
    if act.counts_per_turn is not None:
        out["counts_per_turn"] = int(act.counts_per_turn)
    for key in ("max_torque", "max_speed"):
        v = getattr(act, key)
        if v is not None:
            out[key] = float(v)
    return out


def _ref(ref: Any) -> str:
    return ref if isinstance(ref, str) else f"{ref[0]}.{ref[1]}"


def example_to_dict(ex: Example) -> dict[str, Any]:
    """An example (robot, settings, motion) as a format-1 document."""
    doc = robot_to_dict(ex.robot)
    doc["name"] = ex.name
    if ex.summary:
        doc["description"] = ex.summary
    opts: dict[str, Any] = {}
    for k, v in ex.options.items():
        opts[k] = (
            v
            if isinstance(v, str)
            else (np.asarray(v, dtype=float).tolist() if np.ndim(v) else float(v))
        )
    if opts:
        doc["solve"] = opts
    names = [b.name for b in ex.robot.bodies]
    d = ex.robot.dimension

    def entry(p: Any) -> list[Any]:
        # (an angle of more than a turn says its unit, so that reading the
        # file back gives no UnitWarning; repr's digits read back exactly)
        return [
            f"{float(v)!r} rad"
            if j >= d and math.isfinite(v) and abs(v) > TURN
            else float(v)
            for j, v in enumerate(p)
        ]

    motion: dict[str, Any] = {
        "poses": [
            {n: entry(p) for n, p in zip(names, pose, strict=True)} for pose in ex.poses
        ]
    }
    if ex.calibration_pose is not None:
        motion["calibration"] = {
            n: entry(p) for n, p in zip(names, ex.calibration_pose, strict=True)
        }
    if ex.times is not None:
        motion["times"] = [float(t) for t in ex.times]
    doc["motion"] = motion
    return doc


def save(obj: Example | Robot, path: str | Path) -> Path:
    """Write a robot or an example to a ``.toml`` or ``.json`` file, atomically.

    The file holds every body, node, cable and pose explicitly in SI units,
    so :func:`load` gives back the same model exactly.
    """
    p = Path(path)
    if p.suffix.lower() not in (".toml", ".json"):
        raise ModelError(f"robot files end in .toml or .json, got {str(p)!r}")
    doc = example_to_dict(obj) if isinstance(obj, Example) else robot_to_dict(obj)
    if p.suffix.lower() == ".json":
        text = json.dumps(doc, indent=1) + "\n"
    else:
        text = _toml_text(doc)
    if any(isinstance(v, float) and not math.isfinite(v) for v in _floats(doc)):
        raise ModelError("cannot save a model with non-finite numbers")
    return write_atomic(p, text)


#: The order in which a written TOML file gives the document's keys (then
#: any others as they come; TOML puts plain values before any table).
_TOML_ORDER = ("tiso", "name", "description", "cables", "gravity", "bodies")


def _toml_text(doc: dict[str, Any]) -> str:
    """A document as TOML a person can read and edit (tomlkit): short
    arrays on one line, one cable a line (an inline table), the keys in
    :data:`_TOML_ORDER`."""
    import tomlkit

    out = tomlkit.document()
    for key in sorted(
        doc,
        key=lambda k: _TOML_ORDER.index(k) if k in _TOML_ORDER else len(_TOML_ORDER),
    ):
        value = doc[key]
        if key == "cables":
            rows = tomlkit.array()
            for cable in value:
                row = tomlkit.inline_table()
                row.update(cable)
                rows.append(row)
            value = rows.multiline(True)
        out[key] = value
    text: str = tomlkit.dumps(out)
    return text


def _floats(obj: Any) -> Any:
    if isinstance(obj, dict):
        for v in obj.values():
            yield from _floats(v)
    elif isinstance(obj, list):
        for v in obj:
            yield from _floats(v)
    elif isinstance(obj, float):
        yield obj
