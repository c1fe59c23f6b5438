r"""The closed-form inverse kinematics as steps, in the robot's own symbols (Spong §4.3–4.5).

The same derivation as :mod:`app.numeric.ik_closed` (which finds the structure
and computes the numbers), written with the robot's DH cells kept symbolic:
the wrist centre o_c = o + R c, the shoulder equation A cos θ1 + B sin θ1 = C,
the law of cosines for the elbow, θ2, and the wrist's Euler angles from
R_3^6 = (R_0^3)ᵀ R, each step as LaTeX like the other derivations, with the
sets where a formula degenerates named.  Given the kinematics derivation's
singularity analysis, the step of each degenerate case also says which of its
singular sets that case is ("this is the wrist singularity s_5 = 0 found in the
kinematics derivation"), as :mod:`app.numeric.ik_sets` computes it; without it,
the step says that the analysis was not available.  An arm without a closed form
gets one step saying so.

>>> from app.model import load_robot
>>> steps = inverse_kinematics_steps(load_robot("articulated-6r-spherical-wrist"))
>>> [s["title"] for s in steps][:3]
['Kinematic decoupling: the wrist centre', 'Shoulder: θ1', 'Elbow: θ3 by the law of cosines']
>>> D = r"D = \frac{x_{w}^{2} + y_{w}^{2} - \left(l_{1}^{2} + l_{2}^{2}\right)}{2 l_{1} l_{2}}"   # the planar 2R's D
>>> inverse_kinematics_steps(load_robot("planar-2r"))[1]["latex"].startswith(D)
True
>>> arm_coefficients(load_robot("articulated-6r-spherical-wrist"))["law of cosines"]   # |u(θ3)|² = K + A c3 + B s3
(a2**2 + a3**2, 2*a2*a3, 0)
"""

from __future__ import annotations

from typing import Any

import sympy

from app.model.robot import Robot
from app.numeric.evaluate import compiled_robot
from app.numeric.ik_closed import (
    AXIS_2,
    BOOM,
    ELBOW,
    SHOULDER,
    WRIST,
    Cartesian,
    ParallelAxes,
    Planar,
    SphericalWrist,
    structure_of,
)
from app.symbolic.kinematics import rot_x, rot_z, trans_x, trans_z
from app.symbolic.notation import Notation, text_latex

_ELEMENTARY = {"Rz": rot_z, "Rx": rot_x, "Tz": trans_z, "Tx": trans_x}
E_Z = sympy.Matrix([0, 0, 1])


def _step(title: str, latex: str) -> dict:
    return {"title": title, "latex": latex}


def _simple(matrix: sympy.Matrix) -> sympy.Matrix:
    return matrix.applyfunc(lambda e: sympy.trigsimp(sympy.expand(e)))


def symbolic_chain(robot: Robot) -> tuple[list[sympy.Matrix], list[sympy.Symbol], list[tuple[sympy.Symbol, sympy.Expr]]]:
    """C_0 … C_n of the joint chain (app.numeric.ik_closed.joint_chain) with the DH cells symbolic, the symbols of the
    driven motions (q_i itself when θ_i = q_i or d_i = q_i, else θ_i or d_i), and each (symbol, its value in q)."""
    constants, current, symbols, offsets = [], sympy.eye(4), [], []
    q = robot.joint_variables
    for joint in robot.joints:
        driven = "Rz" if joint.type == "R" else "Tz"
        for motion in joint.row.motions(robot.convention):
            if motion.kind != driven:
                current = current * _ELEMENTARY[motion.kind](motion.value)
                continue
            constants.append(current)
            current = sympy.eye(4)
            if motion.value == q[joint.index - 1]:
                symbols.append(q[joint.index - 1])
            else:
                name = "theta" if joint.type == "R" else "d"
                symbols.append(sympy.Symbol(f"{name}_{joint.index}", real=True))
                offsets.append((symbols[-1], motion.value))
    constants.append(current)
    return constants, symbols, offsets


def _motion(kind: str, v: sympy.Expr) -> sympy.Matrix:
    return rot_z(v) if kind == "R" else trans_z(v)


def _inverse(T: sympy.Matrix) -> sympy.Matrix:
    R, p = T[:3, :3], T[:3, 3]
    return sympy.Matrix(sympy.BlockMatrix([[R.T, -R.T * p], [sympy.zeros(1, 3), sympy.ones(1, 1)]]))


def _apply(T: sympy.Matrix, p: sympy.Matrix) -> sympy.Matrix:
    return T[:3, :3] * p + T[:3, 3]


def _wrist_centre(C: list[sympy.Matrix]) -> sympy.Matrix:
    """The point where axes 4 and 5 meet (axis 6 passes through it too), in the frame after Z_3."""
    F4, F5 = C[3], C[3] * C[4]
    p4, u4, p5, u5 = F4[:3, 3], F4[:3, 2], F5[:3, 3], F5[:3, 2]
    cosine = sympy.trigsimp((u4.T * u5)[0])
    lam = sympy.trigsimp((((p5 - p4).T * u4)[0] - ((p5 - p4).T * u5)[0] * cosine) / (1 - cosine**2))
    return _simple(p4 + lam * u4)


def _cos_sin_coefficients(expr: sympy.Expr, angle: sympy.Symbol) -> tuple[sympy.Expr, sympy.Expr, sympy.Expr]:
    """(K, A, B) with expr = K + A cos(angle) + B sin(angle)."""
    c, s = sympy.Symbol("_c"), sympy.Symbol("_s")
    poly = sympy.expand(sympy.expand_trig(expr).subs({sympy.cos(angle): c, sympy.sin(angle): s}))
    poly = sympy.expand(poly.subs(s**2, 1 - c**2))
    A, B = poly.coeff(c, 1).coeff(s, 0), poly.coeff(s, 1).coeff(c, 0)
    K = sympy.expand(poly - A * c - B * s)
    return sympy.trigsimp(K), sympy.trigsimp(A), sympy.trigsimp(B)


def arm_coefficients(robot: Robot) -> dict[str, Any]:
    """The symbolic pieces of the derivation for a six-axis arm with a spherical wrist after an elbow
    (what the steps show): the wrist centre c in the tool frame, the shoulder's (A, B, C) in the wrist
    centre's coordinates x_c, y_c, z_c, the law of cosines |u(θ3)|² = K + A cos θ3 + B sin θ3, the
    forearm u(θ3) and the wrist centre in the plane of axis 2 (θ2 = atan2 of it − atan2 of u)."""
    C, v, _ = symbolic_chain(robot)
    boom = robot.joints[2].type == "P"
    centre = _wrist_centre(C)
    tool = _simple(_apply(_inverse(C[3] * C[4] * C[5] * C[6]), centre))
    xc, yc, zc = sympy.symbols("x_c y_c z_c", real=True)
    p = _simple(_apply(_inverse(C[0]), sympy.Matrix([xc, yc, zc])))
    n = _simple(C[1][:3, 2])
    u = _simple(_apply(C[2] * _motion("P" if boom else "R", v[2]), centre))
    height = sympy.trigsimp(u[2] + (n.T * C[1][:3, 3])[0])
    shoulder = (sympy.expand(n[0] * p[0] + n[1] * p[1]), sympy.expand(n[0] * p[1] - n[1] * p[0]), sympy.expand(height - n[2] * p[2]))
    plane = _simple(_apply(_inverse(C[1]) * rot_z(-v[0]), p))  # the wrist centre seen from the frame of axis 2
    reach = sympy.expand(u[0] ** 2 + u[1] ** 2)
    parts = {"centre in tool": tool, "shoulder": shoulder, "forearm": u, "plane": plane}
    if boom:  # |u(d3)|² = a d3² + b d3 + c
        parts["boom"] = tuple(sympy.expand(reach).coeff(v[2], k) for k in (2, 1, 0))
    else:
        parts["law of cosines"] = _cos_sin_coefficients(reach, v[2])
    return parts


def _without_lift(robot: Robot, C: list[sympy.Matrix], v: list[sympy.Symbol]) -> tuple[list[sympy.Matrix], list[sympy.Symbol]]:
    """C_0 … C_m and the symbols of the revolute joints alone (a lift at 0: the two constants around its Z multiplied),
    as :class:`app.numeric.ik_closed.Planar` has them."""
    kinds = [joint.type for joint in robot.joints]
    if "P" not in kinds:
        return C, v
    k = kinds.index("P")
    return [*C[:k], C[k] * C[k + 1], *C[k + 2:]], [*v[:k], *v[k + 1:]]


def planar_coefficients(robot: Robot) -> dict[str, Any]:
    """The planar 2R/3R pieces (a SCARA's with its lift at 0): the point the first two revolute joints place (the tool,
    or the last revolute axis) in the tool frame, the law of cosines |u(θ_b)|² = K + A cos θ_b + B sin θ_b and u(θ_b),
    the second link seen from the first axis."""
    C, v = _without_lift(robot, *symbolic_chain(robot)[:2])
    n = len(v)
    in_tool = sympy.zeros(3, 1) if n == 2 else _simple(_apply(_inverse(C[3]), sympy.zeros(3, 1)))
    u = _simple(_apply(C[1] * rot_z(v[1]), C[2][:3, 3]))
    return {"point in tool": in_tool, "law of cosines": _cos_sin_coefficients(sympy.expand(u[0] ** 2 + u[1] ** 2), v[1]), "link": u}


def lift_equation(robot: Robot) -> tuple[sympy.Symbol, sympy.Expr] | None:
    """A SCARA's lift: (d_k, its value u·o − u·o(0)) for the target's position o = (o_x, o_y, o_z), with u its axis in
    the base frame and o(0) the tool's position at every joint 0 (u·o does not change as the parallel axes turn); None
    without a lift.

    >>> from app.model import load_robot
    >>> lift_equation(load_robot("scara"))   # z3 points down (α2 = π): the quill descends from the height d1
    (q3, d1 - o_z)
    """
    C, v, _ = symbolic_chain(robot)
    kinds = [joint.type for joint in robot.joints]
    if "P" not in kinds:
        return None
    k = kinds.index("P")
    frames = _frames_at_zero(C)
    axis, o = frames[k][:3, 2], sympy.Matrix(sympy.symbols("o_x o_y o_z", real=True))
    return v[k], sympy.simplify(sympy.expand((axis.T * (o - frames[-1][:3, 3]))[0]))


def _frames_at_zero(C: list[sympy.Matrix]) -> list[sympy.Matrix]:
    """C_0, C_0 C_1, …, C_0 ⋯ C_n: with every joint at 0, the frame before each Z_i (its z the joint's axis) and last the
    tool's (as :func:`app.numeric.ik_closed.axis_frames` and ``chain_pose`` at 0)."""
    frames = [C[0]]
    for Ci in C[1:]:
        frames.append(frames[-1] * Ci)
    return frames


def _pose_symbols() -> tuple[sympy.Matrix, sympy.Matrix]:
    """R = [r_ij] and o = (o_x, o_y, o_z): the target pose T in symbols."""
    r = sympy.Matrix(3, 3, lambda i, j: sympy.Symbol(f"r_{i + 1}{j + 1}", real=True))
    return r, sympy.Matrix(sympy.symbols("o_x o_y o_z", real=True))


def parallel_axes_coefficients(robot: Robot) -> dict[str, Any]:
    """The UR-family pieces (axes 2, 3, 4 parallel), in the target's symbols r_ij, o and the DH angles: the wrist
    point w on axis 6 (tool frame), the shoulder's (A, B, C) in w's coordinates, θ5's equation (A, B, C),
    θ6 = atan2(m) − atan2(a), the point of axis 4 in the plane of axis 2, and its law of cosines (K, A, B)."""
    C, v, _ = symbolic_chain(robot)
    t1, _, t3, t4, t5, t6 = v
    r, o = _pose_symbols()
    T = sympy.Matrix(sympy.BlockMatrix([[r, o], [sympy.zeros(1, 3), sympy.ones(1, 1)]]))
    in_tool = _simple(_apply(_inverse(C[6]), sympy.zeros(3, 1)))
    xw, yw, zw = sympy.symbols("x_w y_w z_w", real=True)
    p = _simple(_apply(_inverse(C[0]), sympy.Matrix([xw, yw, zw])))
    n = _simple(C[1][:3, 2])
    rest = C[2] * rot_z(t3) * C[3] * rot_z(t4) * C[4] * rot_z(t5) * C[5]
    height = sympy.trigsimp(sympy.expand(rest[2, 3] + (n.T * C[1][:3, 3])[0]))
    shoulder = (sympy.expand(n[0] * p[0] + n[1] * p[1]), sympy.expand(n[0] * p[1] - n[1] * p[0]), sympy.expand(height - n[2] * p[2]))
    before2 = C[0] * rot_z(t1) * C[1]
    sigma = C[2][2, 2] * C[3][2, 2]
    k = sympy.Matrix([0, 0, 1])
    f, g = C[4][:3, :3].T * k, C[5][:3, :3] * k
    d = _simple(before2[:3, :3].T * r * C[6][:3, :3].T * k)  # axis 6 seen from the frame of axis 2
    wrist = (sympy.expand(f[0] * g[0] + f[1] * g[1]), sympy.expand(f[1] * g[0] - f[0] * g[1]), sympy.expand(sigma * d[2] - f[2] * g[2]))
    m = _simple(C[5][:3, :3].T * rot_z(-t5)[:3, :3] * (sigma * f))
    a = _simple(C[6][:3, :3] * r.T * before2[:3, 2])
    after4 = T * _inverse(rot_z(t5) * C[5] * rot_z(t6) * C[6]) * _inverse(C[4])
    point4 = _apply(_inverse(before2), after4[:3, 3]).applyfunc(sympy.expand)  # long: expanded, not trigsimp'd
    u = _simple(_apply(C[2] * rot_z(t3), C[3][:3, 3]))
    return {"wrist point in tool": in_tool, "shoulder": shoulder, "wrist": wrist, "theta6": (m, a), "axis 4 point": point4,
            "law of cosines": _cos_sin_coefficients(sympy.expand(u[0] ** 2 + u[1] ** 2), t3), "forearm": u}


def parallel_axes_steps(robot: Robot) -> list[dict]:
    """Axes 2, 3, 4 parallel: θ1 from the wrist point's height along axis 2, θ5 from axis 6's direction, θ6, then the
    planar θ3 (law of cosines), θ2 and θ4 (Hawkins' solution of the UR arms, from the robot's own table)."""
    _, v, offsets = symbolic_chain(robot)
    t1, t3, t5 = v[0], v[2], v[4]
    notation = Notation(v, robot.numbers)
    latex = notation.latex
    parts = parallel_axes_coefficients(robot)
    r, o = _pose_symbols()
    point = _simple(o + r * parts["wrist point in tool"])
    steps = [_step("The wrist point on axis 6", "w = o + R\\,c,\\quad c = " + notation.matrix_latex(parts["wrist point in tool"])
                   + "\\;\\Rightarrow\\; \\begin{bmatrix} x_w \\\\ y_w \\\\ z_w \\end{bmatrix} = " + notation.matrix_latex(point))]
    A, B, Cc = parts["shoulder"]
    steps.append(_step("Shoulder: θ1 (w keeps its height along the parallel axes)",
                       f"{latex(A * sympy.cos(t1) + B * sympy.sin(t1))} = {latex(Cc)}\\;\\Rightarrow\\; "
                       f"\\theta_1 = \\operatorname{{atan2}}\\left({latex(B)}, {latex(A)}\\right) \\pm "
                       f"\\operatorname{{atan2}}\\left(\\sqrt{{{latex(A**2 + B**2 - Cc**2)}}}, {latex(Cc)}\\right)"))
    A5, B5, C5 = parts["wrist"]
    steps.append(_step("θ5: axis 6's direction along the parallel axes",
                       f"{latex(A5 * sympy.cos(t5) + B5 * sympy.sin(t5))} = {latex(C5)}\\quad\\text{{(two roots: the wrist up and down)}}"))
    m, a = parts["theta6"]
    steps.append(_step("θ6: the parallel axes seen from the tool",
                       f"\\theta_6 = \\operatorname{{atan2}}\\left({latex(m[1])}, {latex(m[0])}\\right) - "
                       f"\\operatorname{{atan2}}\\left({latex(a[1])}, {latex(a[0])}\\right)"
                       "\\quad\\text{(}s_5 = 0\\text{: axis 6 parallel to axes 2, 3, 4, θ6 is free)}"))
    p4 = parts["axis 4 point"]
    x4, y4 = sympy.symbols("x_4 y_4", real=True)
    K, A3, B3 = parts["law of cosines"]
    steps.append(_step("The point of axis 4, in the plane of the parallel axes",
                       f"x_4 = {latex(p4[0])},\\quad y_4 = {latex(p4[1])}"))
    steps.append(_step("Elbow: θ3 by the law of cosines", _law_of_cosines(latex, x4**2 + y4**2, K, A3, B3, t3, 3)
                       + "\\quad\\text{(elbow up and down)}"))
    u = parts["forearm"]
    steps.append(_step("θ2 and θ4", f"\\theta_2 = \\operatorname{{atan2}}\\left(y_4, x_4\\right) - "
                                    f"\\operatorname{{atan2}}\\left({latex(u[1])}, {latex(u[0])}\\right),\\quad "
                                    "\\theta_4 = \\text{the rest of the rotation about the parallel axes}"))
    return steps + _joint_variables(offsets, latex)


def _law_of_cosines(latex, r2: sympy.Expr, K: sympy.Expr, A: sympy.Expr, B: sympy.Expr, angle: sympy.Symbol, index: int) -> str:
    """D = (r² − K)/A = cos θ with θ = atan2(±√(1 − D²), D) when B = 0 (Spong's form), else the general root."""
    if B == 0:
        return (f"D = \\frac{{{latex(r2)} - \\left({latex(K)}\\right)}}{{{latex(A)}}} = \\cos\\theta_{index},\\quad "
                f"\\theta_{index} = \\operatorname{{atan2}}\\left(\\pm\\sqrt{{1 - D^2}}, D\\right)")
    return (f"{latex(K + A * sympy.cos(angle) + B * sympy.sin(angle))} = {latex(r2)},\\quad "
            f"\\theta_{index} = \\operatorname{{atan2}}\\left({latex(B)}, {latex(A)}\\right) \\pm \\arccos\\frac{{{latex(r2)} - "
            f"\\left({latex(K)}\\right)}}{{\\sqrt{{{latex(A**2 + B**2)}}}}}")


def planar_steps(robot: Robot) -> list[dict]:
    """Planar 2R/3R and the SCARA: the point, the law of cosines for the elbow (up and down), the first angle, the last
    closing the rotation, and a SCARA's lift from the height."""
    C_all, v_all, offsets = symbolic_chain(robot)
    C, v = _without_lift(robot, C_all, v_all)
    a, b, *rest = [joint.index for joint in robot.joints if joint.type == "R"]
    notation = Notation(v_all, robot.numbers)
    latex = notation.latex
    parts = planar_coefficients(robot)
    r = sympy.Matrix(3, 3, lambda i, j: sympy.Symbol(f"r_{i + 1}{j + 1}", real=True))
    o = sympy.Matrix(sympy.symbols("o_x o_y o_z", real=True))
    x, y = sympy.symbols("x_w y_w", real=True)
    steps = []
    if rest:
        point = _simple(o + r * parts["point in tool"])
        steps.append(_step(f"The wrist point (axis {rest[0]})", "\\begin{bmatrix} x_w \\\\ y_w \\end{bmatrix} = "
                           + notation.matrix_latex(point[:2, :])))
    else:
        steps.append(_step("The target point", "x_w = o_x,\\quad y_w = o_y"))
    p = _simple(_apply(_inverse(C[0]), sympy.Matrix([x, y, 0])))
    K, A, B = parts["law of cosines"]
    r2 = p[0] ** 2 + p[1] ** 2
    steps.append(_step(f"Elbow: θ{b} by the law of cosines", _law_of_cosines(latex, r2, K, A, B, v[1], b)
                       + "\\quad\\text{(elbow up and down; } D = \\pm 1 \\text{: stretched or folded, one solution)}"))
    u = parts["link"]
    steps.append(_step(f"θ{a}", f"\\theta_{a} = \\operatorname{{atan2}}\\left({latex(p[1])}, {latex(p[0])}\\right) - "
                                f"\\operatorname{{atan2}}\\left({latex(u[1])}, {latex(u[0])}\\right)"))
    if rest:
        M = _simple((C[0] * rot_z(v[0]) * C[1] * rot_z(v[1]) * C[2])[:3, :3].T * r * C[3][:3, :3].T)
        steps.append(_step(f"θ{rest[0]}: the rest of the rotation about z",
                           f"\\theta_{rest[0]} = \\operatorname{{atan2}}\\left({latex(M[1, 0])}, {latex(M[0, 0])}\\right)"))
    lift = lift_equation(robot)
    if lift is not None:
        symbol, value = lift
        steps.append(_step(f"Lift: {symbol} from the height",
                           f"{latex(symbol)} = {latex(value)}\\quad\\text{{(one solution: turning about parallel axes leaves "
                           "the height)}"))
    return steps + _joint_variables(offsets, latex)


def cartesian_steps(robot: Robot) -> list[dict]:
    """Prismatic joints only: o = o_0 + Σ d_i u_i with constant axes u_i, solved for the d_i (one solution)."""
    C, v, offsets = symbolic_chain(robot)
    notation = Notation(v, robot.numbers)
    latex = notation.latex
    frames = _frames_at_zero(C)
    axes = [_simple(frame[:3, 2]) for frame in frames[:-1]]
    origin = _simple(frames[-1][:3, 3])
    o = sympy.Matrix(sympy.symbols("o_x o_y o_z", real=True))
    U = sympy.Matrix.hstack(*axes)
    position = _simple(origin + U * sympy.Matrix(v))
    steps = [_step("Position: o = o_0 + Σ d_i u_i (the axes u_i do not turn)",
                   "\\begin{bmatrix} o_x \\\\ o_y \\\\ o_z \\end{bmatrix} = " + notation.matrix_latex(position))]
    if len(v) == 3:
        solved = sympy.solve(list(position - o), v, dict=True)
        if solved:
            steps.append(_step("The joint values: one solution",
                               ",\\quad ".join(f"{latex(d)} = {latex(sympy.expand(solved[0][d]))}" for d in v)
                               + "\\quad\\text{(the axes are independent: no singular configuration)}"))
    else:
        steps.append(_step("The joint values: one solution", "d = U^{+}\\left(o - o_0\\right),\\quad U = "
                           + notation.matrix_latex(U)))
    return steps + _joint_variables(offsets, latex)


def _joint_variables(offsets: list[tuple[sympy.Symbol, sympy.Expr]], latex: Any) -> list[dict]:
    """The step giving each joint variable from its motion (θ_i = q_i − π/2 …), when a table has offsets."""
    if not offsets:
        return []
    return [_step("Joint variables", ",\\quad ".join(f"{latex(s)} = {latex(value)}" for s, value in offsets))]


# the step whose formula each degenerate case is about (the start of its title), per structure
_CASE_STEPS = {
    SphericalWrist: {SHOULDER: "Shoulder: θ1", ELBOW: "Elbow: θ3", BOOM: "Boom: d3", AXIS_2: "θ2", WRIST: "θ5, θ4, θ6"},
    ParallelAxes: {SHOULDER: "Shoulder: θ1", WRIST: "θ6:", ELBOW: "Elbow: θ3", AXIS_2: "θ2 and θ4"},
    Cartesian: {},
}
_CASES = {SHOULDER: "θ1's two roots meet or θ1 is free", ELBOW: "D = ±1, elbow up = elbow down", BOOM: "d3's two roots meet",
          AXIS_2: "the arm's point on axis 2, θ2 is free", WRIST: "s5 = 0"}


def _case_titles(structure: Any) -> dict[str, str]:
    """The start of the title of the step each degenerate case is about (a planar arm's in its joints' own numbers)."""
    if isinstance(structure, Planar):
        a, b = (i + 1 for i in structure.revolute[:2])
        return {ELBOW: f"Elbow: θ{b}", SHOULDER: f"θ{a}"}
    return _CASE_STEPS[type(structure)]


NOT_GIVEN = "the kinematics derivation's singularity analysis was not given to these steps"


def inverse_kinematics_steps(robot: Robot, singularity: dict | None = None, unavailable: str | None = None) -> list[dict]:
    """The derivation as steps ({title, latex}); one step naming the method when there is no closed form here.

    ``singularity``: the ``singularity`` part of the robot's kinematics derivation, whose singular sets each degenerate
    case's step names; without it ``unavailable`` (or a default) says why they are not named.
    """
    arm = compiled_robot(robot)
    structure = structure_of(arm)
    if isinstance(structure, Cartesian):
        steps = cartesian_steps(robot)
    elif isinstance(structure, Planar):
        steps = planar_steps(robot)
    elif isinstance(structure, ParallelAxes):
        steps = parallel_axes_steps(robot)
    elif isinstance(structure, SphericalWrist):
        steps = spherical_wrist_steps(robot)
    else:
        text = "\\text{No closed form for this structure: damped least squares from many seeds (POST /api/ik).}"
        return [_step("Inverse kinematics", text)]
    return _name_singular_sets(steps, robot, arm, structure, singularity, unavailable or NOT_GIVEN)


def _name_singular_sets(steps: list[dict], robot: Robot, arm: Any, structure: Any, singularity: dict | None, unavailable: str) -> list[dict]:
    """Each degenerate case's step, with the singular sets of the kinematics derivation it arises on (app.numeric.ik_sets)."""
    from app.numeric.ik_sets import case_sets, sets_of

    sets = None if singularity is None else sets_of(robot, arm, singularity)
    found = {} if sets is None else case_sets(arm, sets)
    incomplete = "" if sets is None or sets.status == "complete" else f" (the singularity analysis is {sets.status})"
    boom = isinstance(structure, SphericalWrist) and structure.chain.kinds[2] == "P"
    for case, title in _case_titles(structure).items():
        if case == (ELBOW if boom else BOOM):
            continue
        step = next((step for step in steps if step["title"].startswith(title)), None)
        if step is None:  # pragma: no cover - every structure's steps have these titles
            continue
        first = structure.revolute[0] + 1 if isinstance(structure, Planar) else 1
        label = text_latex(f"({f'the target point on axis {first}, θ{first} is free' if isinstance(structure, Planar) and case == SHOULDER else _CASES[case]}: ")
        if sets is None:
            text = label + text_latex(f"which singular set of the kinematics derivation this is, is not known: {unavailable})")
        elif found.get(case):
            named = [sets.sets[index] for index in found[case]]
            text = (label + "\\text{this is the }" + "\\text{ or the }".join(
                text_latex(s.title) + "\\; " + (f"{s.factor_latex} = 0" if s.factor_latex else s.condition_latex) for s in named)
                + "\\text{ found in the kinematics derivation)}")
        else:
            text = label + text_latex(f"no singular set of the kinematics derivation gives it at its generic points{incomplete})")
        step["latex"] += "\\quad" + text
    return steps


def spherical_wrist_steps(robot: Robot) -> list[dict]:
    """Six axes, a spherical wrist after an elbow or a boom: the wrist centre, θ1, the elbow (or boom), θ2, the wrist."""
    C, v, offsets = symbolic_chain(robot)
    notation = Notation(v, robot.numbers)
    latex = notation.latex
    parts = arm_coefficients(robot)
    c = parts["centre in tool"]
    r = sympy.Matrix(3, 3, lambda i, j: sympy.Symbol(f"r_{i + 1}{j + 1}", real=True))
    o = sympy.Matrix(sympy.symbols("o_x o_y o_z", real=True))
    centre = _simple(o + r * c)
    steps = [_step("Kinematic decoupling: the wrist centre",
                   "o_c = o + R\\,c,\\quad c = " + notation.matrix_latex(c) + "\\;\\Rightarrow\\; "
                   "\\begin{bmatrix} x_c \\\\ y_c \\\\ z_c \\end{bmatrix} = " + notation.matrix_latex(centre))]
    A, B, Cc = parts["shoulder"]
    t1, t2, t3 = v[:3]
    steps.append(_step("Shoulder: θ1",
                       f"{latex(A * sympy.cos(t1) + B * sympy.sin(t1))} = {latex(Cc)}\\;\\Rightarrow\\; "
                       f"\\theta_1 = \\operatorname{{atan2}}\\left({latex(B)}, {latex(A)}\\right) \\pm "
                       f"\\operatorname{{atan2}}\\left(\\sqrt{{{latex(A**2 + B**2 - Cc**2)}}}, {latex(Cc)}\\right)"
                       "\\quad\\text{(shoulder right and left; the wrist centre on axis 1: } "
                       f"{latex(A)} = {latex(B)} = 0\\text{{, θ1 is free)}}"))
    p1 = parts["plane"]
    r2 = p1[0] ** 2 + p1[1] ** 2  # r² of the wrist centre in the plane of axis 2, left as a sum of squares
    if "boom" in parts:
        a, b, c3 = parts["boom"]
        if b == 0:  # d3 = ±√((r² − c)/a): Spong's d3 = √(r² + s²) and its negative
            root = f"\\pm {latex(sympy.sqrt(sympy.expand(r2 - c3) / a))}"
        else:
            root = (f"\\frac{{-\\left({latex(b)}\\right) \\pm \\sqrt{{{latex(b**2)} - 4 \\left({latex(a)}\\right)"
                    f"\\left({latex(c3)} - r^2\\right)}}}}{{2 \\left({latex(a)}\\right)}}")
        steps.append(_step("Boom: d3 from the reach",
                           f"|u(d_3)|^2 = r^2:\\quad {latex(a * t3**2 + b * t3 + c3)} = {latex(r2)}\\;\\Rightarrow\\; {latex(t3)} = {root}"
                           "\\quad\\text{(the boom forward and reversed: } d_3 < 0 \\text{ lies outside the limits)}"))
    else:
        K, A3, B3 = parts["law of cosines"]
        steps.append(_step("Elbow: θ3 by the law of cosines",
                           "|u(\\theta_3)|^2 = r^2:\\quad " + _law_of_cosines(latex, r2, K, A3, B3, t3, 3)
                           + "\\quad\\text{(elbow up and down; } D = \\pm 1 \\text{: stretched or folded, one solution)}"))
    u = parts["forearm"]
    steps.append(_step("θ2",
                       f"\\theta_2 = \\operatorname{{atan2}}\\left({latex(p1[1])}, {latex(p1[0])}\\right) - "
                       f"\\operatorname{{atan2}}\\left({latex(u[1])}, {latex(u[0])}\\right)"))
    t4, t5, t6 = v[3:]
    E = _simple((rot_z(t4) * C[4] * rot_z(t5) * C[5] * rot_z(t6))[:3, :3])
    R03 = (C[0] * rot_z(t1) * C[1] * rot_z(t2) * C[2] * rot_z(t3) * C[3])[:3, :3]  # the frame of axis 4
    # standard DH: the frame before Z_4 is frame 3; modified: frame 3 turned by the start of row 4 (R_x(α_3))
    left = "\\left(R_0^3\\right)^T R" if robot.convention == "standard" else "\\left(R_0^3 R_x(\\alpha_3)\\right)^T R"
    if C[6][:3, :3] != sympy.eye(3):
        left += "\\,R_{C_6}^T"
    steps.append(_step("Wrist: R_3^6 and its Euler angles",
                       f"M = {left},\\quad " + ("R_0^3" if robot.convention == "standard" else "R_0^3 R_x(\\alpha_3)") + " = " + notation.matrix_latex(_simple(R03)) + ",\\quad M = " + notation.matrix_latex(E)))
    steps.append(
        _step(
            "θ5, θ4, θ6",
            f"M_{{33}} = {latex(E[2, 2])}\\;\\Rightarrow\\;\\theta_5 \\text{{ (two roots: the wrist flip)}};\\quad "
            f"\\theta_4 \\text{{ from }} (M_{{13}}, M_{{23}}) = ({latex(E[0, 2])}, {latex(E[1, 2])}),\\quad "
            f"\\theta_6 \\text{{ from }} (M_{{31}}, M_{{32}}) = ({latex(E[2, 0])}, {latex(E[2, 1])})"
            "\\quad\\text{(}s_5 = 0\\text{: axes 4 and 6 aligned, only } \\theta_4 \\pm \\theta_6 \\text{ is determined)}",
        )
    )
    return steps + _joint_variables(offsets, latex)
