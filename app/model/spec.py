"""Load and validate a robot spec (docs/contract.md, "Robot spec") into a :class:`Robot`.

A spec comes as a dict (JSON body), a YAML or JSON file, or a built-in id.
Every problem is collected with its location, a JSON path such as
``("joints", 1, "theta")`` (0-based, like the JSON document), and a message in
the textbook's 1-based numbering that a student understands:

>>> spec = {"joints": [{"type": "R", "a": "l1", "theta": "q1"},
...                    {"type": "R", "a": "l2", "theta": "q1"}]}
>>> try:
...     robot_from_spec(spec)
... except SpecError as error:
...     print(error.problems[0].loc, error.problems[0].msg)
('joints', 1, 'theta') theta of revolute joint 2 must contain its joint variable q2

Defaults (documented in docs/spec.md): ``convention`` standard; ``q`` of joint i
is ``q{i}``; a missing cell is ``"0"``, except θ of an R joint and d of a P
joint, which default to the joint variable; ``limits`` ±π for R and [0, 1] for
P; ``gravity`` ``["0", "0", "-g"]``; ``g`` = 9.81 when used and not given.
"""

from __future__ import annotations

import copy
import functools
import json
import math
import os
import threading
from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import sympy

from app.model.expressions import ExpressionError, check_name, parse_expression, symbol, typed_forms
from app.model.numbers import cell_text, typed_style
from app.model.robot import CONVENTIONS, STANDARD, Body, DHRow, Inertial, Joint, Robot
from app.model.yaml_io import YAMLError, read_yaml

MAX_JOINTS = 8
MAX_BODIES = 8
MAX_CHAIN_ROWS = 8
MAX_PARAMETERS = 200
MAX_LIMIT = 1e4
DEFAULT_GRAVITY = ["0", "0", "-g"]
STANDARD_GRAVITY = 9.81
TOP_LEVEL_KEYS = {"name", "description", "convention", "joints", "parameters", "links", "bodies", "gravity", "home", "id"}
JOINT_KEYS = {"type", "q", "a", "alpha", "d", "theta", "limits"}
ROW_KEYS = ("a", "alpha", "d", "theta")
INERTIAL_KEYS = {"mass", "com", "inertia"}
BODY_KEYS = INERTIAL_KEYS | {"name", "frame", "chain"}
TIME_DERIVATIVE_SUFFIXES = ("_dot", "_ddot")


@dataclass(frozen=True)
class Problem:
    loc: tuple[str | int, ...]
    msg: str

    def where(self) -> str:
        """The location as a JSON path: ``joints[1].theta``."""
        text = ""
        for part in self.loc:
            text += f"[{part}]" if isinstance(part, int) else (f".{part}" if text else str(part))
        return text or "robot"


class SpecError(ValueError):
    """A spec that cannot be used; ``problems`` lists each problem and where it is."""

    def __init__(self, problems: list[Problem]):
        self.problems = problems
        super().__init__("; ".join(f"{p.where()}: {p.msg}" for p in problems))


class UnknownRobot(LookupError):
    """A robot id that is neither built in nor a file."""


def robots_directory() -> Path:
    """Where the built-in robot YAML files live (``DHLAB_ROBOTS_DIR`` overrides)."""
    configured = os.environ.get("DHLAB_ROBOTS_DIR")
    if configured:
        return Path(configured)
    return _default_robots_directory()


@functools.lru_cache(maxsize=1)
def _default_robots_directory() -> Path:
    return Path(__file__).resolve().parents[2] / "robots"  # resolve() asks the file system: once, not per request


def builtin_robot_ids() -> list[str]:
    return list(_builtin_ids(robots_directory()))


@functools.lru_cache(maxsize=8)
def _builtin_ids(directory: Path) -> tuple[str, ...]:
    return tuple(sorted(path.stem for path in directory.glob("*.yaml")))


def builtin_spec(robot_id: str) -> dict[str, Any]:
    """The raw spec of a built-in robot (a fresh copy: callers may change it)."""
    if robot_id not in builtin_robot_ids():
        raise UnknownRobot(f"unknown robot {robot_id!r}; built-in robots: {', '.join(builtin_robot_ids())}")
    return copy.deepcopy(_read_builtin(robot_id))


@functools.lru_cache(maxsize=64)
def _read_builtin(robot_id: str) -> dict[str, Any]:
    return read_yaml((robots_directory() / f"{robot_id}.yaml").read_text(encoding="utf-8"))


@functools.lru_cache(maxsize=64)
def _builtin_robot(robot_id: str) -> Robot:
    return robot_from_spec(_read_builtin(robot_id))


SPEC_CACHE_SIZE = 512
_robots_by_spec: OrderedDict[str, Robot] = OrderedDict()  # sorted JSON of a spec → its robot, least recent first
_robots_lock = threading.Lock()  # the API parses specs in its thread pool


def _spec_text(spec: Any) -> str | None:
    try:
        return json.dumps(spec, sort_keys=True, separators=(",", ":"), allow_nan=False)
    except (TypeError, ValueError):
        return None


def _remembered(text: str) -> Robot | None:
    with _robots_lock:
        robot = _robots_by_spec.get(text)
        if robot is not None:
            _robots_by_spec.move_to_end(text)
    return robot


def cached_robot_from_spec(spec: Any) -> Robot:
    """robot_from_spec, remembered by the spec's sorted JSON (a classroom sends the same specs again and again).

    Robots are immutable, so sharing them is safe; SpecError is not cached.  The last 512 specs are kept.
    """
    text = _spec_text(spec)
    if text is None:
        return robot_from_spec(spec)
    robot = _remembered(text)
    if robot is None:
        robot = robot_from_spec(json.loads(text))
        with _robots_lock:
            _robots_by_spec[text] = robot
            while len(_robots_by_spec) > SPEC_CACHE_SIZE:
                _robots_by_spec.popitem(last=False)
    return robot


def remembered_robot_from_spec(spec: Any) -> Robot | None:
    """The robot of a spec :func:`cached_robot_from_spec` has read before, or None: a lookup (tens of µs), never a
    parse, so an API route may call it on the event loop and send only a new spec to its thread pool.

    >>> spec = builtin_spec("planar-2r")
    >>> cached_robot_from_spec(spec) is remembered_robot_from_spec(spec)
    True
    """
    text = _spec_text(spec)
    return None if text is None else _remembered(text)


def read_spec_file(path: Path) -> dict[str, Any]:
    text = path.read_text(encoding="utf-8")
    try:
        data = json.loads(text) if path.suffix == ".json" else read_yaml(text)
    except (json.JSONDecodeError, YAMLError) as error:
        raise SpecError([Problem((), f"{path} is not valid {'JSON' if path.suffix == '.json' else 'YAML'}: {error}".splitlines()[0])]) from None
    return data


def load_robot(source: str | dict[str, Any] | Path) -> Robot:
    """A Robot from a built-in id, a path to a YAML/JSON file, or a spec dict."""
    if isinstance(source, dict):
        return robot_from_spec(source)
    text = str(source)
    if isinstance(source, str) and source in builtin_robot_ids():
        return _builtin_robot(source)
    path = Path(text)
    if path.suffix in (".yaml", ".yml", ".json") and path.is_file():
        return robot_from_spec(read_spec_file(path))
    raise UnknownRobot(f"unknown robot {text!r}: not a built-in id ({', '.join(builtin_robot_ids())}) nor a YAML/JSON file")


class _Collector:
    def __init__(self) -> None:
        self.problems: list[Problem] = []
        self.cells: list[tuple[bool, bool, sympy.Expr]] = []  # how each cell was typed, for the robot's NumberStyle

    def add(self, loc: tuple, msg: str) -> None:
        self.problems.append(Problem(tuple(loc), msg))

    def expression(self, value: Any, loc: tuple, default: str | None = None) -> sympy.Expr | None:
        if value is None:
            if default is None:
                self.add(loc, "is required")
                return None
            value = default
        if isinstance(value, bool) or not isinstance(value, (str, int, float)):
            self.add(loc, "must be an expression (a string or a number)")
            return None
        try:
            result = parse_expression(value)
        except ExpressionError as error:
            self.add(loc, str(error))
            return None
        self.cells.append((*typed_forms(value), result))
        return result

    def finite_number(self, value: Any, loc: tuple) -> float | None:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self.add(loc, "must be a number")
            return None
        if not math.isfinite(value):
            self.add(loc, "must be a finite number")
            return None
        return float(value)

    def unknown_keys(self, data: dict, allowed: set[str], loc: tuple) -> None:
        for key in data:
            if key not in allowed:
                self.add(loc + (key,), f"unknown key {key!r}; allowed: {', '.join(sorted(allowed))}")


def _joint_variable_name(raw: dict, index: int, collector: _Collector, loc: tuple) -> str | None:
    name = raw.get("q", f"q{index}")
    try:
        check_name(name)
    except ExpressionError as error:
        collector.add(loc + ("q",), str(error))
        return None
    if name.endswith(TIME_DERIVATIVE_SUFFIXES):
        collector.add(loc + ("q",), f"{name!r} ends in _dot/_ddot, which names time derivatives")
        return None
    return name


def _limits(raw: Any, joint_type: str, collector: _Collector, loc: tuple) -> tuple[float, float]:
    default = (-math.pi, math.pi) if joint_type == "R" else (0.0, 1.0)
    if raw is None:
        return default
    if not isinstance(raw, (list, tuple)) or len(raw) != 2:
        collector.add(loc, "limits must be a list of two numbers [lower, upper]")
        return default
    lower = collector.finite_number(raw[0], loc + (0,))
    upper = collector.finite_number(raw[1], loc + (1,))
    if lower is None or upper is None:
        return default
    if lower >= upper:
        collector.add(loc, f"the lower limit {lower} must be below the upper limit {upper}")
        return default
    if max(abs(lower), abs(upper)) > MAX_LIMIT:
        collector.add(loc, f"limits must lie within ±{MAX_LIMIT:g} (radians or metres)")
        return default
    return (lower, upper)


def _dh_row(raw: dict, collector: _Collector, loc: tuple, defaults: dict[str, str]) -> DHRow | None:
    cells = {key: collector.expression(raw.get(key), loc + (key,), defaults.get(key, "0")) for key in ROW_KEYS}
    if any(cell is None for cell in cells.values()):
        return None
    return DHRow(**cells)


def _vector(raw: Any, collector: _Collector, loc: tuple, length: int = 3) -> tuple | None:
    if not isinstance(raw, (list, tuple)) or len(raw) != length:
        collector.add(loc, f"must be a list of {length} expressions")
        return None
    cells = [collector.expression(value, loc + (i,)) for i, value in enumerate(raw)]
    return None if any(c is None for c in cells) else tuple(cells)


def _inertial(raw: Any, collector: _Collector, loc: tuple, allowed: set[str]) -> Inertial | None:
    if not isinstance(raw, dict):
        collector.add(loc, "must be an object with mass, com and inertia")
        return None
    collector.unknown_keys(raw, allowed, loc)
    mass = collector.expression(raw.get("mass"), loc + ("mass",))
    com = _vector(raw.get("com", ["0", "0", "0"]), collector, loc + ("com",))
    inertia_raw = raw.get("inertia", [["0"] * 3] * 3)
    rows = None
    if isinstance(inertia_raw, (list, tuple)) and len(inertia_raw) == 3:
        rows = [_vector(row, collector, loc + ("inertia", i)) for i, row in enumerate(inertia_raw)]
    else:
        collector.add(loc + ("inertia",), "must be a 3×3 list of expressions")
    if mass is None or com is None or rows is None or any(r is None for r in rows):
        return None
    inertia = sympy.ImmutableMatrix(rows)
    for i in range(3):
        for j in range(i + 1, 3):
            if sympy.expand(inertia[i, j] - inertia[j, i]) != 0:
                collector.add(loc + ("inertia",), f"the inertia tensor must be symmetric (entry [{i + 1},{j + 1}] differs from [{j + 1},{i + 1}])")
                return None
    if mass.is_number and mass < 0:
        collector.add(loc + ("mass",), "mass must not be negative")
        return None
    return Inertial(mass=mass, com=com, inertia=inertia)


def robot_from_spec(spec: Any) -> Robot:
    """Validate ``spec`` and build the Robot; raise SpecError listing every problem."""
    collector = _Collector()
    if not isinstance(spec, dict):
        raise SpecError([Problem((), "a robot spec must be an object (a JSON/YAML mapping)")])
    collector.unknown_keys(spec, TOP_LEVEL_KEYS, ())

    name = spec.get("name", "Unnamed robot")
    description = spec.get("description", "")
    for key, value in (("name", name), ("description", description)):
        if not isinstance(value, str) or len(value) > 2000:
            collector.add((key,), "must be a string of at most 2000 characters")
    convention = spec.get("convention", STANDARD)
    if convention not in CONVENTIONS:
        collector.add(("convention",), "convention must be 'standard' or 'modified'")
        convention = STANDARD

    raw_joints = spec.get("joints")
    if not isinstance(raw_joints, list) or not raw_joints:
        collector.add(("joints",), "a robot needs a list of at least one joint")
        raise SpecError(collector.problems)
    if len(raw_joints) > MAX_JOINTS:
        collector.add(("joints",), f"at most {MAX_JOINTS} joints are supported (this robot has {len(raw_joints)})")
        raise SpecError(collector.problems)

    # Joint variable names first: any cell may use any joint variable.
    variable_names: list[str | None] = []
    for i, raw in enumerate(raw_joints):
        if not isinstance(raw, dict):
            collector.add(("joints", i), f"joint {i + 1} must be an object with type, a, alpha, d, theta")
            variable_names.append(None)
            continue
        variable_names.append(_joint_variable_name(raw, i + 1, collector, ("joints", i)))
    seen: dict[str, int] = {}
    for i, name_ in enumerate(variable_names):
        if name_ is None:
            continue
        if name_ in seen:
            collector.add(("joints", i, "q"), f"joint {i + 1} uses the joint variable {name_}, already used by joint {seen[name_] + 1}")
        seen.setdefault(name_, i)

    joints: list[Joint] = []
    for i, raw in enumerate(raw_joints):
        loc = ("joints", i)
        if not isinstance(raw, dict):
            continue
        collector.unknown_keys(raw, JOINT_KEYS, loc)
        joint_type = raw.get("type", "R")
        if joint_type not in ("R", "P"):
            collector.add(loc + ("type",), f"type of joint {i + 1} must be 'R' (revolute) or 'P' (prismatic)")
            continue
        variable_name = variable_names[i]
        if variable_name is None:
            continue
        variable_cell = "theta" if joint_type == "R" else "d"
        row = _dh_row(raw, collector, loc, {variable_cell: variable_name})
        limits = _limits(raw.get("limits"), joint_type, collector, loc + ("limits",))
        if row is None:
            continue
        variable = symbol(variable_name)
        driven = getattr(row, variable_cell)
        if variable not in driven.free_symbols:
            kind = "revolute" if joint_type == "R" else "prismatic"
            collector.add(loc + (variable_cell,), f"{variable_cell} of {kind} joint {i + 1} must contain its joint variable {variable_name}")
            continue
        joints.append(Joint(index=i + 1, type=joint_type, variable=variable, row=row, limits=limits))

    home = _home(spec.get("home"), joints, len(raw_joints), collector)
    variables = {symbol(n) for n in variable_names if n}
    parameters = _parameters(spec.get("parameters", {}), variables, collector)
    links = _links(spec.get("links"), len(raw_joints), collector)
    bodies = _bodies(spec.get("bodies", []), len(raw_joints), collector)
    gravity = _vector(spec.get("gravity", DEFAULT_GRAVITY), collector, ("gravity",))
    if gravity is not None and any(g.free_symbols & variables for g in gravity):
        collector.add(("gravity",), "gravity must not depend on the joint variables")
    for label, inertial_loc, inertial in _inertials_with_locations(links, bodies):
        for part, value in (("mass", inertial.mass), ("com", sympy.Matrix(inertial.com)), ("inertia", inertial.inertia)):
            if value.free_symbols & variables:
                collector.add(inertial_loc + (part,), f"the {part} of {label} must not depend on the joint variables")
    _check_reserved_names(spec, raw_joints, joints, bodies, links, gravity, collector)
    if collector.problems:
        raise SpecError(collector.problems)

    robot = Robot(
        name=name, description=description, convention=convention, joints=tuple(joints),
        parameters=parameters, links=links, bodies=bodies, gravity=gravity, spec={}, home=home,
        numbers=typed_style(collector.cells),
    )
    if symbol("g") in robot.symbols() and "g" not in parameters:
        parameters["g"] = STANDARD_GRAVITY
    object.__setattr__(robot, "spec", canonical_spec(spec, robot))
    return robot


def _home(raw: Any, joints: list[Joint], dof: int, collector: _Collector) -> tuple[float, ...] | None:
    """The optional home configuration: one number per joint, inside its limits."""
    if raw is None:
        return None
    if not isinstance(raw, (list, tuple)) or len(raw) != dof:
        collector.add(("home",), f"home must be a list of {dof} numbers, one per joint")
        return None
    values = [collector.finite_number(value, ("home", i)) for i, value in enumerate(raw)]
    if any(v is None for v in values):
        return None
    for joint in joints:
        value, (lower, upper) = values[joint.index - 1], joint.limits
        if not lower <= value <= upper:
            collector.add(("home", joint.index - 1), f"home value {value:g} of joint {joint.index} is outside its limits [{lower:g}, {upper:g}]")
    return tuple(values)


def _inertials_with_locations(links, bodies):
    for i, link in enumerate(links or ()):
        yield f"link {i + 1}", ("links", i), link
    for b, body in enumerate(bodies):
        yield f"body {body.name!r}", ("bodies", b), body.inertial


def _check_reserved_names(spec, raw_joints, joints, bodies, links, gravity, collector: _Collector) -> None:
    """Names ending in _dot/_ddot denote joint velocities and accelerations (docs/contract.md): not parameters."""
    cells: list[tuple[tuple, sympy.Expr]] = []
    for joint in joints:
        for key in ROW_KEYS:
            cells.append((("joints", joint.index - 1, key), getattr(joint.row, key)))
    for _label, loc, inertial in _inertials_with_locations(links, bodies):
        cells += [(loc + ("mass",), inertial.mass), (loc + ("com",), sympy.Matrix(inertial.com)), (loc + ("inertia",), inertial.inertia)]
    for b, body in enumerate(bodies):
        for r, row in enumerate(body.chain):
            cells += [(("bodies", b, "chain", r, key), getattr(row, key)) for key in ROW_KEYS]
    cells += [(("gravity",), sympy.Matrix(gravity))] if gravity is not None else []
    for loc, value in cells:
        for name in sorted(s.name for s in value.free_symbols if s.name.endswith(TIME_DERIVATIVE_SUFFIXES)):
            collector.add(loc, f"{name!r} ends in _dot/_ddot, which names a joint velocity or acceleration; rename the symbol")
    for name in (spec.get("parameters") or {}) if isinstance(spec.get("parameters"), dict) else ():
        if isinstance(name, str) and name.endswith(TIME_DERIVATIVE_SUFFIXES):
            collector.add(("parameters", name), f"{name!r} ends in _dot/_ddot, which names a joint velocity or acceleration")


def _parameters(raw: Any, variables: set, collector: _Collector) -> dict[str, float]:
    if raw is None:
        return {}
    if not isinstance(raw, dict):
        collector.add(("parameters",), "parameters must be an object mapping symbol names to numbers")
        return {}
    if len(raw) > MAX_PARAMETERS:
        collector.add(("parameters",), f"at most {MAX_PARAMETERS} parameters are supported")
        return {}
    values: dict[str, float] = {}
    for key, value in raw.items():
        loc = ("parameters", key)
        try:
            check_name(key)
        except ExpressionError as error:
            collector.add(loc, str(error))
            continue
        if symbol(key) in variables:
            collector.add(loc, f"{key} is a joint variable; give its value as q, not as a parameter")
            continue
        number = collector.finite_number(value, loc)
        if number is not None:
            values[key] = number
    return values


def _links(raw: Any, dof: int, collector: _Collector) -> tuple[Inertial, ...] | None:
    if raw is None:
        return None
    if not isinstance(raw, list) or len(raw) != dof:
        collector.add(("links",), f"links must be a list with one entry per joint ({dof})")
        return None
    links = [_inertial(link, collector, ("links", i), INERTIAL_KEYS) for i, link in enumerate(raw)]
    return None if any(link is None for link in links) else tuple(links)


def _bodies(raw: Any, dof: int, collector: _Collector) -> tuple[Body, ...]:
    if raw is None:
        return ()
    if not isinstance(raw, list) or len(raw) > MAX_BODIES:
        collector.add(("bodies",), f"bodies must be a list of at most {MAX_BODIES} bodies")
        return ()
    bodies = []
    for b, item in enumerate(raw):
        loc = ("bodies", b)
        inertial = _inertial(item, collector, loc, BODY_KEYS)
        if not isinstance(item, dict):
            continue
        name = item.get("name", f"body {b + 1}")
        if not isinstance(name, str) or len(name) > 100:
            collector.add(loc + ("name",), "name must be a string of at most 100 characters")
        frame = item.get("frame", 0)
        if isinstance(frame, float) and frame.is_integer():
            frame = int(frame)  # JSON's 2.0 is the integer 2
        if isinstance(frame, bool) or not isinstance(frame, int) or not 0 <= frame <= dof:
            collector.add(loc + ("frame",), f"frame must be an integer from 0 (the base) to {dof}")
            continue
        chain_raw = item.get("chain", [])
        if not isinstance(chain_raw, list) or len(chain_raw) > MAX_CHAIN_ROWS:
            collector.add(loc + ("chain",), f"chain must be a list of at most {MAX_CHAIN_ROWS} DH rows")
            continue
        chain = []
        for r, row_raw in enumerate(chain_raw):
            if not isinstance(row_raw, dict):
                collector.add(loc + ("chain", r), "a chain row must be an object with a, alpha, d, theta")
                continue
            collector.unknown_keys(row_raw, set(ROW_KEYS), loc + ("chain", r))
            row = _dh_row(row_raw, collector, loc + ("chain", r), {})
            if row is not None:
                chain.append(row)
        if inertial is not None and len(chain) == len(chain_raw):
            bodies.append(Body(name=name, frame=frame, chain=tuple(chain), inertial=inertial))
    return tuple(bodies)


def canonical_spec(raw: dict[str, Any], robot: Robot) -> dict[str, Any]:
    """The spec with every default filled in, cells as parsed expressions written in the robot's number style
    (:mod:`app.model.numbers`: ``0.4318`` stays a decimal, ``1/2`` a fraction).

    Its sorted JSON is the content address of the robot (cache keys).
    """
    def _cell_text(expr: sympy.Expr) -> str:
        return cell_text(expr, robot.numbers)

    def inertial(item: Inertial) -> dict[str, Any]:
        return {
            "mass": _cell_text(item.mass),
            "com": [_cell_text(c) for c in item.com],
            "inertia": [[_cell_text(item.inertia[i, j]) for j in range(3)] for i in range(3)],
        }

    def row(r: DHRow) -> dict[str, str]:
        return {key: _cell_text(getattr(r, key)) for key in ROW_KEYS}

    spec: dict[str, Any] = {
        "name": robot.name,
        "description": robot.description,
        "convention": robot.convention,
        "joints": [
            {"type": j.type, "q": j.variable.name, **row(j.row), "limits": list(j.limits)} for j in robot.joints
        ],
        "parameters": dict(sorted(robot.parameters.items())),
        "gravity": [_cell_text(g) for g in robot.gravity],
        "bodies": [
            {"name": b.name, "frame": b.frame, "chain": [row(r) for r in b.chain], **inertial(b.inertial)}
            for b in robot.bodies
        ],
    }
    if robot.links is not None:
        spec["links"] = [inertial(link) for link in robot.links]
    if robot.home is not None:
        spec["home"] = list(robot.home)
    return spec


def spec_key(robot: Robot) -> str:
    """Sorted, compact JSON of the canonical spec."""
    return json.dumps(robot.spec, sort_keys=True, separators=(",", ":"))
