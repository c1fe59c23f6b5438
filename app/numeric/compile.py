"""Compile a :class:`~app.model.Robot` into plain numbers and fast callables.

Everything that does not depend on q is done here, once per robot and set of
parameter values:

* parameter values are substituted (the robot's own ``parameters``,
  overridden by the caller's); a symbol without a value is an error that
  names it;
* every DH row becomes its four elementary motions (docs/contract.md: standard
  ``Rz(θ) Tz(d) Tx(a) Rx(α)``, modified ``Rx(α) Tx(a) Rz(θ) Tz(d)``); a motion
  whose value does not depend on q is *constant* and becomes a fixed
  instruction (a zero motion is dropped, a quarter or half turn is exact);
* the values v_m(q) of the other (*variable*) motions, their first
  derivatives G_mj = ∂v_m/∂q_j and second derivatives H_mjk = ∂²v_m/∂q_j∂q_k
  are compiled with ``sympy.lambdify`` (the expressions come from the safe
  parser of :mod:`app.model.expressions`, so no user text reaches it).  When
  every value is affine in q (the usual case, coupled drives such as
  θ2 = q2 − q1 included) G is a constant matrix and H is zero;
* the extra bodies of closed chains and drive trains become branches of a
  tree of motions that leave the serial chain at DH frame k.

The result, :class:`Compiled`, is a flat *program* of instructions that
:mod:`app.numeric.kinematics` runs with Python floats (one configuration) and
:mod:`app.numeric.batch` with numpy arrays (a batch of configurations), plus
the index structures the algorithms need at every call (the Jacobian's
chain-rule terms, the ancestry of motions and bodies, the inertial data as
arrays) and the rows of J the metrics use (:mod:`app.numeric.metrics`).

>>> from app.model import load_robot
>>> compiled = compile_robot(load_robot("planar-2r-remote"))
>>> [str(v) for v in compiled.variable_exprs], compiled.G.tolist()
(['q1', '-q1 + q2'], [[1.0, 0.0], [-1.0, 1.0]])
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import replace
from typing import Any

import numpy as np
import sympy

from app.model.expressions import symbol
from app.model.robot import Robot
from app.numeric.metrics import choose_task_rows, detect_rows_in_use
from app.numeric.program import (  # the instruction set of a motion program, and the model compiled here
    BODY,
    LOAD,
    ROT_X,
    ROT_Z,
    RX_HALF,
    RX_QUARTER,
    RZ_HALF,
    RZ_QUARTER,
    SAVE,
    TRANS_X,
    TRANS_Z,
    VAR_RX,
    VAR_RZ,
    VAR_TX,
    VAR_TZ,
    Compiled,
    CompiledInertial,
    MotionInfo,
)

VARIABLE_CODES = {"Rz": VAR_RZ, "Rx": VAR_RX, "Tz": VAR_TZ, "Tx": VAR_TX}
_QUARTER_TOLERANCE = 1e-15


def _sign(x: float) -> float:
    return 0.0 if x == 0 else math.copysign(1.0, x)


# sympy's derivatives of Abs (sign, DiracDelta) for the math and numpy printers.
_MATH_EXTRAS: dict[str, Callable[..., Any]] = {
    "sign": _sign,
    "DiracDelta": lambda *args: 0.0,
    "Heaviside": lambda x, h0=0.5: 0.0 if x < 0 else (1.0 if x > 0 else h0),
}
_NUMPY_EXTRAS: dict[str, Callable[..., Any]] = {
    "sign": np.sign,
    "DiracDelta": lambda x, *args: np.zeros_like(np.asarray(x, dtype=float)),
    "Heaviside": lambda x, h0=0.5: np.heaviside(x, h0),
}


def parameter_values(robot: Robot, parameters: Mapping[str, float] | None = None) -> dict[str, float]:
    """The robot's parameter values, overridden by ``parameters``.

    Raises ValueError for a joint variable, a name the robot does not use, or
    a value that is not a finite number.

    >>> from app.model import load_robot
    >>> parameter_values(load_robot("planar-2r"), {"l2": 0.5})["l2"]
    0.5
    >>> parameter_values(load_robot("planar-2r"), {"q1": 0.5})
    Traceback (most recent call last):
    ...
    ValueError: q1 is a joint variable; give its value in q, not as a parameter
    """
    values = dict(robot.parameters)
    if not parameters:
        return values
    variables = {v.name for v in robot.joint_variables}
    known = {s.name for s in robot.symbols()} | set(robot.parameters)
    for name, value in parameters.items():
        if name in variables:
            raise ValueError(f"{name} is a joint variable; give its value in q, not as a parameter")
        if name not in known:
            raise ValueError(f"the robot has no parameter {name!r} (its parameters: {', '.join(sorted(known - variables))})")
        if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
            raise ValueError(f"parameter {name} must be a number, not {value!r}")
        number = float(value)
        if not math.isfinite(number):
            raise ValueError(f"parameter {name} must be a finite number, not {value!r}")
        values[name] = number
    return values


def _substitution(robot: Robot, values: Mapping[str, float]) -> dict[sympy.Symbol, sympy.Expr]:
    missing = [s.name for s in robot.parameter_symbols() if s.name not in values]
    if missing:
        raise ValueError(
            "no numeric value for the parameter" + ("s " if len(missing) > 1 else " ") + ", ".join(missing)
            + "; give them in the robot's parameters or in the parameters of the request"
        )
    return {symbol(name): sympy.Float(value) for name, value in values.items()}


def _constant(expr: sympy.Expr, what: str) -> float:
    try:
        value = float(sympy.N(expr, 17))
    except (TypeError, ValueError):
        raise ValueError(f"{what} is not a real number ({expr})") from None
    if not math.isfinite(value):
        raise ValueError(f"{what} is not finite ({expr})")
    return value


def _rotation_instruction(kind: str, expr: sympy.Expr, value: float) -> tuple[int, Any] | None:
    """The instruction of a constant rotation; exact for multiples of π/2."""
    quarters = expr * 2 / sympy.pi if not expr.has(sympy.Float) else None
    k = None
    if quarters is not None and quarters.is_Integer:
        k = int(quarters) % 4
    else:
        ratio = value / (math.pi / 2)
        nearest = round(ratio)
        if abs(value - nearest * (math.pi / 2)) <= _QUARTER_TOLERANCE * max(1.0, abs(value)):
            k = nearest % 4
    on_z = kind == "Rz"
    if k == 0:
        return None
    if k in (1, 3):
        return (RZ_QUARTER if on_z else RX_QUARTER, 1.0 if k == 1 else -1.0)
    if k == 2:
        return (RZ_HALF if on_z else RX_HALF, None)
    return (ROT_Z if on_z else ROT_X, (math.cos(value), math.sin(value)))


def _lambdify(variables: list[sympy.Symbol], exprs: list[sympy.Expr], numpy: bool) -> Callable[..., list[Any]]:
    modules = [_NUMPY_EXTRAS, "numpy"] if numpy else [_MATH_EXTRAS, "math"]
    return sympy.lambdify(variables, list(exprs), modules=modules, cse=len(exprs) > 4)


def compile_robot(robot: Robot, parameters: Mapping[str, float] | None = None) -> Compiled:
    """Substitute parameter values and compile the motions of ``robot`` (see the module docstring).

    >>> from app.model import load_robot
    >>> c = compile_robot(load_robot("planar-2r"))
    >>> [code for code, _ in c.program]   # Rz(q1) Tx(l1) SAVE 1, Rz(q2) Tx(l2) SAVE 2
    [0, 7, 12, 0, 7, 12]
    >>> compile_robot(load_robot({"joints": [{"type": "R", "a": "L"}]}))
    Traceback (most recent call last):
    ...
    ValueError: no numeric value for the parameter L; give them in the robot's parameters or in the parameters of the request
    """
    values = parameter_values(robot, parameters)
    subs = _substitution(robot, values)
    q = robot.joint_variables
    qset = set(q)
    n = robot.dof

    program: list[tuple[int, Any]] = []
    motions: list[MotionInfo] = []
    kinds: list[str] = []
    exprs: list[sympy.Expr] = []
    ancestors_of: list[tuple[int, ...]] = []
    constant_length = 0.0
    variable_translations: list[int] = []
    saved: dict[int, tuple[int, ...]] = {0: ()}

    def emit(kind: str, value_expr: sympy.Expr, current: list[int], main: bool, where: str) -> None:
        nonlocal constant_length
        expr = value_expr.xreplace(subs)
        if expr.free_symbols - qset:
            raise ValueError(f"{where}: no numeric value for {', '.join(sorted(s.name for s in expr.free_symbols - qset))}")
        if not expr.free_symbols:
            value = _constant(expr, where)
            if kind[0] == "R":
                instruction = _rotation_instruction(kind, expr, value)
            else:
                if main:
                    constant_length += abs(value)
                instruction = None if value == 0 else ((TRANS_Z if kind == "Tz" else TRANS_X), value)
            if instruction is not None:
                program.append(instruction)
            motions.append(MotionInfo(where, kind, expr, True, value, None))
            return
        index = len(exprs)
        motions.append(MotionInfo(where, kind, expr, False, None, index))
        exprs.append(expr)
        kinds.append(kind)
        current.append(index)
        ancestors_of.append(tuple(current))
        if main and kind[0] == "T":
            variable_translations.append(index)
        program.append((VARIABLE_CODES[kind], index))

    names = {"Rz": "theta", "Rx": "alpha", "Tz": "d", "Tx": "a"}
    current: list[int] = []
    for joint in robot.joints:
        for motion in joint.row.motions(robot.convention):
            emit(motion.kind, motion.value, current, True, f"joint {joint.index}, {names[motion.kind]}")
        program.append((SAVE, joint.index))
        saved[joint.index] = tuple(current)
    main_length = len(program)
    main_variables = len(exprs)

    body_ancestors: list[tuple[int, ...]] = []
    for b, body in enumerate(robot.bodies):
        program.append((LOAD, body.frame))
        current = list(saved[body.frame])
        for r, row in enumerate(body.chain, start=1):
            for motion in row.motions(robot.convention):
                emit(motion.kind, motion.value, current, False, f"body {body.name!r}, chain row {r}, {names[motion.kind]}")
        program.append((BODY, b))
        body_ancestors.append(tuple(current))

    # v(q), G(q) = ∂v/∂q, H(q) = ∂²v/∂q²
    G_exprs = [[sympy.diff(e, qj) for qj in q] for e in exprs]
    affine = all(not g.free_symbols for row in G_exprs for g in row)
    values_fn = _lambdify(q, exprs, numpy=False)
    values_np = _lambdify(q, exprs, numpy=True)
    G_const = G_fn = G_np = H_fn = None
    if affine:
        G_const = np.array([[_constant(g, "a derivative") for g in row] for row in G_exprs], dtype=float).reshape(len(exprs), n)
        G_const.setflags(write=False)
    else:
        flat = [g for row in G_exprs for g in row]
        G_fn = _lambdify(q, flat, numpy=False)
        G_np = _lambdify(q, flat, numpy=True)
        H_fn = _lambdify(q, [sympy.diff(g, qk) for g in flat for qk in q], numpy=False)

    inertials: list[CompiledInertial] = []
    if robot.links is not None:
        items = [(f"link {i}", ("frame", i), link, saved[i]) for i, link in enumerate(robot.links, start=1)]
        items += [(body.name, ("body", b), body.inertial, body_ancestors[b]) for b, body in enumerate(robot.bodies)]
        for label, record, inertial, ancestors in items:
            def number(expr: sympy.Expr, what: str, label: str = label) -> float:
                expr = expr.xreplace(subs)
                if expr.free_symbols & qset:
                    raise ValueError(f"the {what} of {label} must not depend on the joint variables ({expr})")
                return _constant(expr, f"the {what} of {label}")

            mass = number(inertial.mass, "mass")
            if mass < 0:
                raise ValueError(f"the mass of {label} is negative ({mass})")
            com = np.array([number(c, "centre of mass") for c in inertial.com])
            tensor = np.array([[number(inertial.inertia[i, j], "inertia tensor") for j in range(3)] for i in range(3)])
            inertials.append(CompiledInertial(label, record, mass, com, (tensor + tensor.T) / 2, ancestors))
    gravity = np.array([_constant(g.xreplace(subs), "gravity") for g in robot.gravity])
    rotation = np.array([k[0] == "R" for k in kinds], dtype=bool)
    derived = _derived_fields(tuple(program[:main_length]), rotation, main_variables, G_const, n, tuple(ancestors_of), tuple(inertials))

    model = Compiled(
        n=n,
        joint_names=tuple(v.name for v in q),
        joint_types=tuple(j.type for j in robot.joints),
        limits=tuple((float(j.limits[0]), float(j.limits[1])) for j in robot.joints),
        parameters=values,
        program=tuple(program),
        motions=tuple(motions),
        main_length=main_length,
        main_variables=main_variables,
        variable_kinds=tuple(kinds),
        variable_exprs=tuple(exprs),
        variable_rotation=rotation,
        values=values_fn,
        values_numpy=values_np,
        affine=affine,
        G=G_const,
        G_function=G_fn,
        G_numpy=G_np,
        H_function=H_fn,
        main_constant_length=constant_length,
        main_variable_translations=tuple(variable_translations),
        motion_ancestors=tuple(ancestors_of),
        inertials=tuple(inertials),
        gravity=gravity,
        has_dynamics=robot.has_dynamics,
        home=robot.home,
        **derived,
        rows_in_use=(),  # placeholder: the rows are found by sampling J of this very model
        task_rows=(),
    )
    rows = detect_rows_in_use(model)
    return replace(model, rows_in_use=rows, task_rows=choose_task_rows(rows, n))


def _read_only(array: np.ndarray) -> np.ndarray:
    array.setflags(write=False)
    return array


def _derived_fields(
    main_program: tuple[tuple[int, Any], ...],
    rotation: np.ndarray,
    main_variables: int,
    G: np.ndarray | None,
    n: int,
    motion_ancestors: tuple[tuple[int, ...], ...],
    inertials: tuple[CompiledInertial, ...],
) -> dict[str, Any]:
    """The index structures of :class:`Compiled` that the kinematics and dynamics use at every call."""
    M, B, Mm = len(motion_ancestors), len(inertials), main_variables
    jacobian_terms = None
    if G is not None:
        jacobian_terms = tuple(tuple((m, float(G[m, j])) for m in range(Mm) if G[m, j] != 0.0) for j in range(n))
    body_motions = np.zeros((B, M))
    for b, item in enumerate(inertials):
        body_motions[b, list(item.ancestors)] = 1.0
    motion_ancestry = np.zeros((M, M))
    for m, ancestors in enumerate(motion_ancestors):
        motion_ancestry[m, list(ancestors)] = 1.0
    records = [(k - 1) if kind == "frame" else (n + k) for kind, k in (item.frame_record for item in inertials)]
    return dict(
        main_program=main_program,
        main_rotation=tuple(bool(r) for r in rotation[:Mm]),
        jacobian_terms=jacobian_terms,
        upstream=_read_only(np.triu(np.ones((Mm, Mm), dtype=bool))[:, :, None]),
        body_motions=_read_only(body_motions),
        motion_ancestry=_read_only(motion_ancestry),
        body_masses=_read_only(np.array([item.mass for item in inertials], dtype=float)),
        com_in_body=_read_only(np.array([item.com for item in inertials], dtype=float).reshape(B, 3)),
        inertia_in_body=_read_only(np.array([item.inertia for item in inertials], dtype=float).reshape(B, 3, 3)),
        body_record_rows=_read_only(np.array(records, dtype=np.intp)),
    )
