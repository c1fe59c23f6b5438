"""Generated code from the symbolic results: a Python module (numpy) and C (a header and a source file).

The results are read back from the derivation answers (the contract's
``entries`` strings, simplified, in textbook form) — T0^n, J, D, C, φ, τ — and
the intermediate frames T0^k come from :func:`app.symbolic.kinematics.forward_kinematics`
(the same textbook-form products the derivation's steps show).  Each generated
function is one block of common subexpressions (:func:`app.symbolic.fast_functions.common_subexpressions`,
the CSE all of dhlab's generated code uses) followed by the outputs, printed by
sympy's own code printers (``PythonCodePrinter``, ``C99CodePrinter``).

Parameters stay symbolic in the generated code: the Python functions take
``params`` (a dict overriding ``DEFAULT_PARAMETERS``), the C functions a
pointer to a parameter struct (``NULL`` for the defaults of the spec).

>>> from app.model import load_robot
>>> from app.symbolic.derivation import derive_kinematics
>>> robot = load_robot("planar-2r")
>>> results = results_from_answers(robot, derive_kinematics(robot), robot_id="planar-2r")
>>> "def jacobian(q, params=None):" in python_module(results)
True
>>> header, source = c_sources(results)
>>> "void dhlab_planar_2r_jacobian(const double q[2], const dhlab_planar_2r_params *p, double J[12]);" in header
True
"""

from __future__ import annotations

import keyword
import re
from dataclasses import dataclass, field

import sympy
from sympy.printing.c import C99CodePrinter
from sympy.printing.pycode import PythonCodePrinter

from app import __version__
from app.model.expressions import ExpressionError, parse_expression
from app.model.robot import Robot
from app.symbolic.dynamics import acceleration_symbols, velocity_symbols
from app.symbolic.fast_functions import common_subexpressions, float_coefficients
from app.symbolic.kinematics import forward_kinematics

READ_BACK_LENGTH = 10_000_000  # dhlab's own results are longer than a spec cell
# Names the generated code uses itself (or calls): a robot symbol so named is renamed with a trailing _.
_PYTHON_OWN = {"math", "np", "numpy", "q", "qd", "qdd", "p", "params", "abs", "float", "len", "range", "dict", "sorted", "set"}
_C_OWN = {
    "q", "qd", "qdd", "p", "T", "J", "D", "C", "phi", "tau", "M_PI", "NULL", "sqrt", "pow", "fabs", "sin", "cos", "tan",
    "asin", "acos", "atan", "atan2", "main", "bool", "true", "false",
}


class ExportError(ValueError):
    """Results that cannot be exported (an answer that does not read back)."""


@dataclass(frozen=True)
class Results:
    """The symbolic results code is generated from."""

    robot: Robot
    robot_id: str
    frames: list[sympy.Matrix]  # T0^1 … T0^n
    jacobian: sympy.Matrix  # 6 × n
    D: sympy.Matrix | None = None
    C: sympy.Matrix | None = None
    phi: list[sympy.Expr] | None = None
    tau: list[sympy.Expr] | None = None
    missing: list[str] = field(default_factory=list)  # the dynamics parts that did not finish, in plain words

    @property
    def has_dynamics(self) -> bool:
        return self.D is not None


def _read(text: str) -> sympy.Expr:
    try:
        return parse_expression(text, max_length=READ_BACK_LENGTH)
    except ExpressionError as error:
        raise ExportError(f"a derived result does not read back: {error}") from None


def _matrix(answer: dict) -> sympy.Matrix:
    return sympy.Matrix([[_read(cell) for cell in row] for row in answer["entries"]])


def results_from_answers(robot: Robot, kinematics: dict, dynamics: dict | None = None, robot_id: str = "robot") -> Results:
    """The results of the /api/kinematics (and /api/dynamics) answers of ``robot``, as sympy objects."""
    frames = forward_kinematics(robot)[:-1] + [_matrix(kinematics["T"])]
    fields: dict = {}
    if dynamics is not None and dynamics.get("status", "complete") != "complete":
        # the functions need D, C, φ and τ together: a staged answer without them exports the kinematics only
        fields = {"missing": [note for part in dynamics["parts"] for note in part["unfinished"]]
                  or ["the dynamics did not finish"]}
    elif dynamics is not None:
        fields = {
            "D": _matrix(dynamics["D"]),
            "C": _matrix(dynamics["C"]),
            "phi": [_read(e["expr"]) for e in dynamics["phi"]],
            "tau": [_read(e["expr"]) for e in dynamics["tau"]],
        }
    return Results(robot=robot, robot_id=robot_id, frames=frames, jacobian=_matrix(kinematics["jacobian"]), **fields)


def c_identifier(robot_id: str) -> str:
    """``planar-2r`` → ``planar_2r`` (a C and Python identifier)."""
    name = re.sub(r"[^A-Za-z0-9]+", "_", robot_id).strip("_").lower() or "robot"
    return name if not name[0].isdigit() else f"r{name}"


# ---------------------------------------------------------------------------
# what each generated function computes
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class _Function:
    name: str
    inputs: tuple[str, ...]  # of "q", "qd", "qdd"
    output: str  # the output array's name (C)
    shape: tuple[int, ...]
    outputs: list[sympy.Expr]  # row-major
    doc: str


def _functions(results: Results) -> list[_Function]:
    n = results.robot.dof
    frame_entries = [frame[r, c] for frame in results.frames for r in range(4) for c in range(4)]
    functions = [
        _Function("forward_kinematics", ("q",), "T", (n, 4, 4), frame_entries,
                  f"T0^1 ... T0^{n}: the homogeneous transform of each DH frame in the base frame (the last is T0^{n})."),
        _Function("jacobian", ("q",), "J", (6, n), list(results.jacobian),
                  f"The geometric Jacobian J(q), 6 x {n}, in the base frame, rows [v; w] of the origin of frame {n}."),
    ]
    if results.has_dynamics:
        functions += [
            _Function("inertia_matrix", ("q",), "D", (n, n), list(results.D), "The inertia matrix D(q) (kinetic energy K = 1/2 qd^T D qd)."),
            _Function(
                "coriolis_matrix",
                ("q", "qd"),
                "C",
                (n, n),
                list(results.C),
                "The Coriolis and centrifugal matrix C(q, qd), C_kj = sum_i c_ijk qd_i (Christoffel symbols).",
            ),
            _Function("gravity_vector", ("q",), "phi", (n,), list(results.phi), "The gravity terms phi(q) = dV/dq."),
            _Function(
                "joint_torques",
                ("q", "qd", "qdd"),
                "tau",
                (n,),
                list(results.tau),
                "The joint torques (forces at prismatic joints) tau = D(q) qdd + C(q, qd) qd + phi(q).",
            ),
        ]
    return functions


@dataclass(frozen=True)
class _Names:
    """Every symbol of the results and its identifier in the generated code."""

    inputs: dict[str, list[sympy.Symbol]]  # "q", "qd", "qdd" -> symbols
    parameters: list[sympy.Symbol]
    identifier: dict[sympy.Symbol, sympy.Symbol]


def _names(results: Results, own: set[str], reserved: set[str]) -> _Names:
    q = results.robot.joint_variables
    inputs = {"q": q, "qd": velocity_symbols(q), "qdd": acceleration_symbols(q)}
    found: set[sympy.Symbol] = set()
    for function in _functions(results):
        for e in function.outputs:
            found |= sympy.sympify(e).free_symbols
    variables = {s for group in inputs.values() for s in group}
    parameters = sorted((found - variables) | set(results.robot.parameter_symbols()), key=lambda s: s.name)
    taken = set(own) | set(reserved)
    identifier = {}
    for s in [*q, *inputs["qd"], *inputs["qdd"], *parameters]:
        name = s.name
        while name in taken or re.fullmatch(r"x+\d+", name):
            name += "_"
        taken.add(name)
        identifier[s] = sympy.Symbol(name, real=True)
    return _Names(inputs, parameters, identifier)


def _blocks(function: _Function, names: _Names):
    """(assignments, outputs) of one function: CSE'd, float coefficients, symbols renamed."""
    outputs = [float_coefficients(sympy.sympify(e)).xreplace(names.identifier) for e in function.outputs]
    return common_subexpressions(outputs)


def _used(assignments, outputs) -> set[sympy.Symbol]:
    used: set[sympy.Symbol] = set()
    for _, e in assignments:
        used |= e.free_symbols
    for e in outputs:
        used |= sympy.sympify(e).free_symbols
    return used


def _plain(text: str) -> str:
    """User text (a robot's name) for a comment or docstring: one line, ASCII, no comment ends, no escapes."""
    text = " ".join(text.split()).encode("ascii", "replace").decode("ascii")
    return text.replace("*/", "* /").replace("/*", "/ *").replace('"', "'").replace("\\", "/")


def _provenance(results: Results) -> list[str]:
    robot = results.robot
    variables = ", ".join(q.name for q in robot.joint_variables)
    return [
        f"{_plain(robot.name)} (robot id {results.robot_id}): {robot.dof} joint{'s' if robot.dof > 1 else ''} ({''.join(j.type for j in robot.joints)}), "
        f"{robot.convention} DH convention, joint variables {variables}.",
        f"Generated by dhlab {__version__} (sympy {sympy.__version__}) from the simplified symbolic derivation;",
        "common subexpressions eliminated. Do not edit: regenerate with `dhlab export`.",
        "Units: SI and radians. Matrices are row-major.",
    ]


# ---------------------------------------------------------------------------
# Python
# ---------------------------------------------------------------------------


def python_module(results: Results) -> str:
    """A Python module (imports math and numpy only) with forward_kinematics, jacobian and, with dynamics,
    inertia_matrix, coriolis_matrix, gravity_vector and joint_torques."""
    printer = PythonCodePrinter({"fully_qualified_modules": True, "standard": "python3"})
    names = _names(results, _PYTHON_OWN, set(printer.reserved_words) | set(keyword.kwlist) | set(keyword.softkwlist))
    robot = results.robot
    functions = _functions(results)
    defaults = {s.name: float(robot.parameters[s.name]) for s in names.parameters if s.name in robot.parameters}
    listed = ", ".join(f.name for f in functions)
    doc = [*_provenance(results), "", f"Functions: {listed}.", ""]
    for f in functions:
        doc.append(f"{f.name}({', '.join(f.inputs)}, params=None) -> array{f.shape}: {f.doc}")
    if results.missing:
        doc += ["", "No dynamics functions: the derivation did not finish them (" + _plain("; ".join(results.missing)) + ")."]
    elif not results.has_dynamics:
        doc += ["", "The robot has no links (masses and inertias), so no dynamics functions were generated."]
    doc += [
        "",
        "q, qd, qdd: sequences of the n joint values, velocities, accelerations (rad or m).",
        "params: a dict overriding DEFAULT_PARAMETERS (the values of the spec) by name.",
    ]
    missing = [s.name for s in names.parameters if s.name not in defaults]
    if missing:
        doc.append(f"The spec gives no value for {', '.join(missing)}: pass them in params.")
    lines = ['"""' + "\n".join(doc).replace('"""', "'''").replace("\\", "\\\\") + '\n"""', "", "import math", "", "import numpy as np", ""]
    lines += [
        f"ROBOT_NAME = {robot.name!r}",
        f"ROBOT_ID = {results.robot_id!r}",
        f"CONVENTION = {robot.convention!r}",
        f"DOF = {robot.dof}",
        f"JOINT_VARIABLES = {tuple(q.name for q in robot.joint_variables)!r}",
        f"JOINT_TYPES = {tuple(j.type for j in robot.joints)!r}",
        f"PARAMETERS = {tuple(s.name for s in names.parameters)!r}",
        f"DEFAULT_PARAMETERS = {defaults!r}",
        "",
        "",
        "def _parameters(params):",
        "    values = dict(DEFAULT_PARAMETERS)",
        "    if params:",
        "        unknown = sorted(set(params) - set(PARAMETERS))",
        "        if unknown:",
        "            raise ValueError(f\"unknown parameter(s) {', '.join(unknown)}; known: {', '.join(PARAMETERS)}\")",
        "        values.update({name: float(value) for name, value in params.items()})",
        "    missing = [name for name in PARAMETERS if name not in values]",
        "    if missing:",
        "        raise ValueError(f\"no value for the parameter(s) {', '.join(missing)}: pass them in params\")",
        "    return values",
        "",
        "",
        "def _vector(values, name):",
        "    values = [float(v) for v in np.asarray(values, dtype=float).ravel()]",
        "    if len(values) != DOF:",
        '        raise ValueError(f"{name} must have {DOF} values (one per joint), got {len(values)}")',
        "    return values",
    ]
    for f in functions:
        lines += ["", ""] + _python_function(f, names, printer)
    return "\n".join(lines) + "\n"


def _python_function(f: _Function, names: _Names, printer: PythonCodePrinter) -> list[str]:
    assignments, outputs = _blocks(f, names)
    used = _used(assignments, outputs)
    args = ", ".join(f.inputs)
    body = [f"def {f.name}({args}, params=None):", f'    """{f.doc}"""']
    for kind in f.inputs:
        targets = [printer.doprint(names.identifier[s]) for s in names.inputs[kind]]
        body.append(f"    ({', '.join(targets)},) = _vector({kind}, {kind!r})")
    parameters = [s for s in names.parameters if names.identifier[s] in used]
    if parameters:
        body.append("    p = _parameters(params)")
        body += [f"    {printer.doprint(names.identifier[s])} = p[{s.name!r}]" for s in parameters]
    else:
        body.append("    _parameters(params)")
    body += [f"    {printer.doprint(symbol)} = {printer.doprint(value)}" for symbol, value in assignments]
    items = [printer.doprint(e) for e in outputs]
    body.append(f"    return np.array([{', '.join(items)}], dtype=float).reshape{f.shape!r}")
    return body


# ---------------------------------------------------------------------------
# C
# ---------------------------------------------------------------------------


def c_sources(results: Results) -> tuple[str, str]:
    """(header, source) in C99: row-major double arrays, a parameter struct with the spec's defaults."""
    printer = C99CodePrinter()
    names = _names(results, _C_OWN, set(printer.reserved_words))
    robot = results.robot
    n = robot.dof
    prefix = f"dhlab_{c_identifier(results.robot_id)}"
    guard = prefix.upper() + "_H"
    struct = f"{prefix}_params"
    functions = _functions(results)
    field = {s: printer.doprint(names.identifier[s]) for s in names.parameters}
    comment = [f" * {line}" for line in _provenance(results)]
    comment += [
        " *",
        f" * Parameters: {struct} (fields in the order below); pass NULL for the spec's defaults",
        f" * ({prefix}_default_params).",
        " * Arrays: q, qd, qdd hold the n joint values, velocities, accelerations;",
        " * T holds T0^1 ... T0^n, 4x4 each: T0^k[r][c] = T[16*(k-1) + 4*r + c] (r, c 0-based);",
        " * J[6*n]: J[r][j] = J[n*r + j], rows [v; w]; D, C: n x n row-major; phi, tau: n.",
    ]
    if results.missing:
        comment.append(" * No dynamics functions: the derivation did not finish them (" + _plain("; ".join(results.missing)) + ").")
    elif not results.has_dynamics:
        comment.append(" * The robot has no links (masses and inertias): no dynamics functions.")
    header = [
        "/*",
        f" * {results.robot_id}.h",
        *comment,
        " */",
        f"#ifndef {guard}",
        f"#define {guard}",
        "",
        "#ifdef __cplusplus",
        'extern "C" {',
        "#endif",
        "",
        f"#define {prefix.upper()}_DOF {n}",
        "",
        "typedef struct {",
    ]
    for s in names.parameters:
        default = robot.parameters.get(s.name)
        note = f"default {default!r}" if default is not None else "no default in the spec: set it"
        header.append(f"    double {field[s]};  /* {s.name}, {note} */")
    if not names.parameters:
        header.append("    double unused;  /* the robot has no parameters */")
    header += [f"}} {struct};", "", f"extern const {struct} {prefix}_default_params;", ""]
    prototypes = []
    for f in functions:
        args = ", ".join(f"const double {kind}[{n}]" for kind in f.inputs)
        size = 1
        for extent in f.shape:
            size *= extent
        prototypes.append((f, f"void {prefix}_{f.name}({args}, const {struct} *p, double {f.output}[{size}])"))
        header += [f"/* {f.doc} */", prototypes[-1][1] + ";", ""]
    header += ["#ifdef __cplusplus", "}", "#endif", "", f"#endif /* {guard} */", ""]

    source = [
        "/*",
        f" * {results.robot_id}.c",
        *comment,
        " */",
        "#include <math.h>",
        "#include <stddef.h>",
        "",
        f'#include "{results.robot_id}.h"',
        "",
        "#ifndef M_PI",
        "#define M_PI 3.14159265358979323846",
        "#endif",
        "",
    ]
    defaults = []
    for s in names.parameters:
        value = robot.parameters.get(s.name)
        defaults.append(f"    {printer.doprint(sympy.Float(value)) if value is not None else 'NAN'},  /* {s.name} */")
    source += [f"const {struct} {prefix}_default_params = {{", *(defaults or ["    0.0"]), "};", ""]
    for f, prototype in prototypes:
        source += _c_function(f, prototype, names, printer, prefix) + [""]
    return "\n".join(header), "\n".join(source)


def _c_function(f: _Function, prototype: str, names: _Names, printer: C99CodePrinter, prefix: str) -> list[str]:
    assignments, outputs = _blocks(f, names)
    used = _used(assignments, outputs)
    body = [prototype, "{"]
    if any(names.identifier[s] in used for s in names.parameters):
        body.append(f"    if (p == NULL) p = &{prefix}_default_params;")
    else:
        body.append("    (void)p;")
    for kind in f.inputs:
        symbols = [s for s in names.inputs[kind] if names.identifier[s] in used]
        if not symbols:
            body.append(f"    (void){kind};")
        for i, s in enumerate(names.inputs[kind]):
            if s in symbols:
                body.append(f"    const double {printer.doprint(names.identifier[s])} = {kind}[{i}];")
    for s in names.parameters:
        if names.identifier[s] in used:
            body.append(f"    const double {printer.doprint(names.identifier[s])} = p->{printer.doprint(names.identifier[s])};")
    body += [f"    const double {printer.doprint(symbol)} = {printer.doprint(value)};" for symbol, value in assignments]
    body += [f"    {f.output}[{i}] = {printer.doprint(e)};" for i, e in enumerate(outputs)]
    body.append("}")
    return body
