"""Singular configurations: det J, its factors and what each factor means (Spong §4.9).

The determinant does not depend on the point of the end effector at which J is
taken (moving the point multiplies J by a block matrix of determinant 1).  For a
6-joint arm we take J at the frame origin that zeroes most entries: at the
centre of a spherical wrist the top-right block vanishes and
det J = det J11 · det J22 (Spong eq. 4.95), the arm and wrist parts.

For n ≠ 6 the square part that carries the motion is the rows of J that are not
identically zero when there are n of them (a planar arm: x, y, ω_z), else the
position rows when there are n of those, else det(Jᵀ J) (whose zeros are
exactly the configurations where rank J < n).

>>> from app.model import load_robot
>>> result = jacobian_singularity(load_robot("planar-2r"))
>>> result.determinant, [str(f) for f in result.factors]
(l1*l2*sin(q2), ['sin(q2)'])
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass, field

import numpy as np
import sympy

from app.model.robot import Robot
from app.symbolic.kinematics import ChainKinematics, chain_kinematics, geometric_jacobian, linear_jacobian_at
from app.symbolic.notation import Notation
from app.symbolic.simplify import factor_list_trig, textbook_form, trig_determinant

ROW_NAMES = ["v_x", "v_y", "v_z", "\\omega_x", "\\omega_y", "\\omega_z"]


@dataclass
class SingularityResult:
    determinant: sympy.Expr
    factors: list[sympy.Expr]  # the distinct factors that depend on the joint variables
    multiplicities: list[int]  # the power of each factor in the determinant
    constant: sympy.Expr  # the product of the factors that do not
    method: str  # how the square part was chosen, for the derivation step
    square_part: sympy.Matrix
    reference: str  # the point at which J was taken
    conditions: list[dict] = field(default_factory=list)


def nonzero_rows(J: sympy.Matrix) -> list[int]:
    return [i for i in range(J.rows) if any(entry != 0 for entry in J.row(i))]


def _reference_point(robot: Robot, kinematics: ChainKinematics) -> tuple[int, sympy.Matrix]:
    """The frame origin o_k at which J_v has the most zero entries (the wrist centre of a spherical wrist)."""
    q = robot.joint_variables
    best_k, best_Jv, best_zeros = robot.dof, None, -1
    for k in range(robot.dof, -1, -1):
        point = kinematics.frames[k - 1][:3, 3] if k > 0 else sympy.zeros(3, 1)
        J_v = linear_jacobian_at(kinematics.twists, q, point)
        zeros = sum(1 for entry in J_v if entry == 0)
        if zeros > best_zeros:
            best_k, best_Jv, best_zeros = k, J_v, zeros
    return best_k, best_Jv


def jacobian_singularity(robot: Robot, kinematics: ChainKinematics | None = None, J: sympy.Matrix | None = None) -> SingularityResult:
    """det J (or of the square part carrying the motion), factored, with the singular conditions."""
    kinematics = kinematics or chain_kinematics(robot)
    J = geometric_jacobian(robot, kinematics) if J is None else J
    n = robot.dof
    q = robot.joint_variables
    reference = f"o_{{{n}}}"
    if n == 6:
        k, J_v = _reference_point(robot, kinematics)
        square = sympy.Matrix.vstack(J_v, J[3:, :])
        reference = f"o_{{{k}}}"
        if all(entry == 0 for entry in J_v[:, 3:]):
            blocks = [trig_determinant(J_v[:, :3], keep_products=True), trig_determinant(square[3:, 3:], keep_products=True)]
            method = (f"\\text{{J taken at }} o_{{{k}}} \\text{{, the wrist centre: the block }} J_{{12}} = 0"
                      f"\\text{{, so }} \\det J = \\det J_{{11}} \\cdot \\det J_{{22}}")
        else:
            blocks = [trig_determinant(square, keep_products=True)]
            method = f"\\det J \\text{{ of the 6×6 Jacobian taken at }} o_{{{k}}} \\text{{ (the point does not change the determinant)}}"
    else:
        rows = nonzero_rows(J)
        position_rows = [r for r in rows if r < 3]
        if len(rows) == n:
            square = J.extract(rows, list(range(n)))
            method = "\\text{rows } " + ", ".join(ROW_NAMES[r] for r in rows) + " \\text{ of J (the others are identically zero)}"
        elif len(position_rows) == n:
            square = J.extract(position_rows, list(range(n)))
            method = "\\text{the position rows } J_v \\text{ (the arm's translational part)}"
        else:
            square = (J.T * J).applyfunc(sympy.expand)
            method = "\\det(J^T J) \\text{, zero exactly where rank } J < n \\text{: no } n \\times n \\text{ part of J carries all the motion}"
        blocks = [trig_determinant(square, keep_products=True)]
    determinant = textbook_form(sympy.Mul(*blocks))
    constant, powers = sympy.Integer(1), {}
    for block in blocks:  # factoring each block alone is much cheaper than factoring their product
        block_constant, items = factor_list_trig(block)
        constant *= block_constant
        for factor, exponent in items:
            if factor.free_symbols & set(q):
                powers[factor] = powers.get(factor, 0) + exponent
            else:
                constant *= factor**exponent
    factors, multiplicities = list(powers), list(powers.values())
    result = SingularityResult(determinant, factors, multiplicities, constant, method, square, reference)
    result.conditions = [describe_factor(robot, kinematics, factor) for factor in factors]
    return result


def _solutions(factor: sympy.Expr, variable: sympy.Symbol, limits: tuple[float, float]) -> list[sympy.Expr]:
    if factor in (sympy.sin(variable), sympy.cos(variable)):
        solutions = [sympy.Integer(0)] if factor == sympy.sin(variable) else [sympy.pi / 2]
    elif factor.free_symbols != {variable} or sympy.count_ops(factor) > 30:
        return []  # sympy.solve can take minutes on quartics with symbolic coefficients: state the condition only
    else:
        solutions = None
    try:
        solutions = solutions if solutions is not None else sympy.solve(factor, variable)
    except (NotImplementedError, ValueError, TypeError):
        return []
    real = [s for s in solutions if s.is_real and not s.free_symbols]
    # sympy gives the principal solutions; add the periodic copies inside the joint limits
    extended = set()
    for s in real:
        value = float(s)
        for shift in range(-2, 3):
            candidate = s + shift * sympy.pi
            if limits[0] - 1e-3 <= value + shift * math.pi <= limits[1] + 1e-3 and sympy.simplify(factor.subs(variable, candidate)) == 0:
                extended.add(candidate)
    return sorted(extended, key=float)


def describe_factor(robot: Robot, kinematics: ChainKinematics, factor: sympy.Expr) -> dict:
    """{"latex", "description"} of the singular condition factor = 0."""
    notation = Notation(robot.joint_variables)
    variables = [q for q in robot.joint_variables if q in factor.free_symbols]
    latex = notation.latex(factor) + " = 0"
    if len(variables) == 1:
        joint = robot.joints[robot.joint_variables.index(variables[0])]
        solutions = _solutions(factor, variables[0], joint.limits)
        if solutions and factor != variables[0]:
            latex += r" \;\Leftrightarrow\; " + ", ".join(f"{notation.latex(variables[0])} = {notation.latex(s)}" for s in solutions)
    description = _geometric_meaning(robot, kinematics, factor, variables)
    return {"latex": latex, "description": description}


def _numeric_parameters(robot: Robot) -> dict[sympy.Symbol, float]:
    rng = random.Random(7)
    values = {}
    for s in robot.parameter_symbols():
        values[s] = robot.parameters.get(s.name, rng.uniform(0.5, 1.5))
    return values


def _point_on_zero_set(robot: Robot, factor: sympy.Expr, variables: list[sympy.Symbol], parameters: dict, widen: bool) -> dict | None:
    """A configuration with factor = 0, found by bisection along one joint variable."""
    rng = random.Random(11)
    raw = sympy.lambdify(robot.joint_variables, factor.subs(parameters), modules="math")

    def f(*q: float) -> float:
        try:
            value = complex(raw(*q))
        except (ValueError, ZeroDivisionError, OverflowError, TypeError):
            return math.nan  # outside the domain of acos/sqrt...: no sign change here
        return value.real if value.imag == 0 else math.nan

    for attempt in range(40):
        q = {joint.variable: rng.uniform(*joint.limits) for joint in robot.joints}
        variable = variables[attempt % len(variables)]
        joint = robot.joints[robot.joint_variables.index(variable)]
        lower, upper = joint.limits
        if widen:
            lower, upper = (-2 * math.pi, 2 * math.pi) if joint.type == "R" else (lower - 2.0, upper + 2.0)
        grid = np.linspace(lower, upper, 64)
        values = []
        for value in grid:
            q[variable] = value
            values.append(f(*[q[v] for v in robot.joint_variables]))
        for a, b, fa, fb in zip(grid[:-1], grid[1:], values[:-1], values[1:]):
            if math.isnan(fa) or math.isnan(fb):
                continue
            if fa == 0:
                q[variable] = a
                return q
            if fa * fb < 0:
                for _ in range(60):
                    middle = 0.5 * (a + b)
                    q[variable] = middle
                    fm = f(*[q[v] for v in robot.joint_variables])
                    if math.isnan(fm):
                        break
                    if fa * fm <= 0:
                        b = middle
                    else:
                        a, fa = middle, fm
                q[variable] = 0.5 * (a + b)
                return q
    return None


def _geometric_meaning(robot: Robot, kinematics: ChainKinematics, factor: sympy.Expr, variables: list[sympy.Symbol]) -> str:
    """Name the singularity in the book's words: compare the arm on the zero set of the factor with a generic pose."""
    parameters = _numeric_parameters(robot)
    names = ", ".join(v.name for v in variables)
    generic = f"rank J drops where this factor vanishes (depends on {names}): some end-effector velocities cannot be produced"
    config = _point_on_zero_set(robot, factor, variables, parameters, widen=False)
    suffix = ""
    if config is None:
        config = _point_on_zero_set(robot, factor, variables, parameters, widen=True)
        suffix = " (only outside the joint limits: this robot never reaches it)"
    if config is None:
        return generic
    rng = random.Random(3)
    generic_config = {joint.variable: rng.uniform(*joint.limits) for joint in robot.joints}
    geometry = _geometry_function(robot, kinematics, parameters)
    singular_facts = _geometric_facts(robot, geometry(config))
    generic_facts = set(_geometric_facts(robot, geometry(generic_config)))
    new = [fact for fact in singular_facts if fact not in generic_facts]
    return (new[0][1] if new else generic) + suffix


def _geometry_function(robot: Robot, kinematics: ChainKinematics, parameters: dict):
    """Compile, once, q ↦ (each joint's axis and a point on it, the tool position) as numbers."""
    vectors = []
    for joint in robot.joints:
        twist = kinematics.twists[4 * (joint.index - 1) + _driven_motion(robot, joint)]
        vectors += [twist.axis, twist.point]
    vectors.append(kinematics.frames[-1][:3, 3])
    entries = [entry.subs(parameters) for vector in vectors for entry in vector]
    function = sympy.lambdify(robot.joint_variables, entries, modules="math")

    def evaluate(config: dict) -> tuple[list, np.ndarray]:
        try:
            values = np.array(function(*[config[q] for q in robot.joint_variables]), dtype=float).reshape(-1, 3)
        except (ValueError, ZeroDivisionError, OverflowError, TypeError):
            values = np.full((2 * robot.dof + 1, 3), np.nan)
        axes = [(joint.index, joint.type, values[2 * k], values[2 * k + 1]) for k, joint in enumerate(robot.joints)]
        return axes, values[-1]

    return evaluate


def _geometric_facts(robot: Robot, geometry: tuple[list, np.ndarray]) -> list[tuple[tuple, str]]:
    """Geometric facts about the arm at one configuration, most telling first: (key, sentence)."""
    axes, tool = geometry  # axes: (joint index, type, unit axis, point) of each joint's own motion
    n = robot.dof
    wrist_joints = [i for i, t, _, _ in axes[-3:] if t == "R"] if n == 6 else []
    wrist_centre = axes[-2][3] if len(wrist_joints) == 3 and _axes_meet(axes[-3:]) else None
    reference = wrist_centre if wrist_centre is not None else tool
    reference_name = "the wrist centre" if wrist_centre is not None else "the end effector"
    tolerance = 1e-6 * (1 + np.linalg.norm(tool))
    facts = []

    def parallel(u: np.ndarray, v: np.ndarray) -> bool:
        return np.linalg.norm(np.cross(u, v)) < 1e-6

    for a in range(n):
        for b in range(a + 1, n):
            ia, ta, ua, pa = axes[a]
            ib, tb, ub, pb = axes[b]
            if ta == tb == "R" and parallel(ua, ub) and np.linalg.norm(np.cross(ua, pb - pa)) < tolerance:
                kind = "wrist singularity" if ia in wrist_joints and ib in wrist_joints else "singularity"
                facts.append((("aligned", ia, ib), f"{kind}: axes {ia} and {ib} are aligned; θ{ia} and θ{ib} can no longer be told apart (only their sum or difference matters)"))
            elif ta != tb and parallel(ua, ub):
                prismatic, revolute = (ia, ib) if ta == "P" else (ib, ia)
                facts.append((("parallel", ia, ib), f"the axis of prismatic joint {prismatic} is parallel to the axis of joint {revolute}: their motions no longer span independent directions"))
    arm = axes[:-3] if wrist_centre is not None else axes
    for index, joint_type, axis, point in arm:
        if joint_type == "R" and np.linalg.norm(np.cross(axis, reference - point)) < tolerance:
            if not any(t == "R" for _, t, _, _ in axes[: index - 1]):
                facts.append((("on-axis", index), f"shoulder singularity: {reference_name} lies on the axis of joint {index} (the z{index - 1} axis); rotating joint {index} does not move it"))
            else:
                facts.append((("on-axis", index), f"{reference_name} lies on the axis of joint {index}; rotating that joint does not move it"))
    later_points = [(i, p) for i, t, _, p in axes] + [(n + 1, reference)]
    for a in range(n):
        ia, ta, ua, pa = axes[a]
        for b in range(a + 1, n):
            ib, tb, ub, pb = axes[b]
            if ta != "R" or tb != "R" or not parallel(ua, ub):
                continue
            for ic, pc in later_points:
                if ic <= ib:
                    continue
                # the links from axis a to axis b and on to point c lie on one line: stretched or folded
                d1 = pb - pa - np.dot(pb - pa, ua) * ua
                d2 = pc - pb - np.dot(pc - pb, ub) * ub
                if min(np.linalg.norm(d1), np.linalg.norm(d2)) > tolerance and np.linalg.norm(np.cross(d1, d2)) < tolerance * (np.linalg.norm(d1) + np.linalg.norm(d2)):
                    facts.append((("stretched", ia, ib), f"elbow singularity: the links between joints {ia} and {ib} and beyond are fully stretched or folded back (the boundary of the workspace)"))
                    break
    priority = {"aligned": 0, "on-axis": 1, "stretched": 2, "parallel": 3}
    return sorted(facts, key=lambda fact: priority[fact[0][0]])


def _driven_motion(robot: Robot, joint) -> int:
    """Offset, within the joint's four motions, of the motion its variable drives (θ or d)."""
    kinds = [m.kind for m in joint.row.motions(robot.convention)]
    return kinds.index("Rz" if joint.type == "R" else "Tz")


def _axes_meet(axes: list) -> bool:
    """Do the three (R) axes pass through one point (a spherical wrist)?"""
    (_, _, u1, p1), (_, _, u2, p2), (_, _, u3, p3) = axes
    centre = p2
    return all(np.linalg.norm(np.cross(u, centre - p)) < 1e-9 * (1 + np.linalg.norm(centre)) for u, p in ((u1, p1), (u3, p3)))
