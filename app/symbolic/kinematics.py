"""Symbolic forward kinematics and the geometric Jacobian (Spong ch. 3 and 4).

One function per textbook concept: :func:`dh_transform` (A_i), :func:`forward_kinematics`
(T0^i), :func:`relative_transform` (T_i^j), :func:`geometric_jacobian` (J).

Products of DH matrices are composed from elementary motions: while consecutive
z axes stay parallel (α = 0) the angles add up, so a run of rows is written
directly with c_{234}, s_{234}; this gives the book's sum-of-angles form
without any trigonometric simplification afterwards.

>>> from app.model import load_robot
>>> kin = chain_kinematics(load_robot("planar-2r"))
>>> kin.frames[-1][0, 3]
l1*cos(q1) + l2*cos(q1 + q2)
"""

from __future__ import annotations

from dataclasses import dataclass

import symengine
import sympy

from app.model.robot import STANDARD, DHRow, Motion, Robot
from app.symbolic.simplify import sum_of_angles


def rot_z(theta: sympy.Expr) -> sympy.Matrix:
    c, s = sympy.cos(theta), sympy.sin(theta)
    return sympy.Matrix([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])


def rot_x(alpha: sympy.Expr) -> sympy.Matrix:
    c, s = sympy.cos(alpha), sympy.sin(alpha)
    return sympy.Matrix([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1]])


def trans_z(d: sympy.Expr) -> sympy.Matrix:
    return sympy.Matrix([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, d], [0, 0, 0, 1]])


def trans_x(a: sympy.Expr) -> sympy.Matrix:
    return sympy.Matrix([[1, 0, 0, a], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])


_ELEMENTARY = {"Rz": rot_z, "Rx": rot_x, "Tz": trans_z, "Tx": trans_x}


def dh_transform(a, alpha, d, theta, convention: str = STANDARD) -> sympy.Matrix:
    """A_i, Spong eq. (3.10): Rot_z(θ) Trans_z(d) Trans_x(a) Rot_x(α); modified (Craig eq. 3.6):
    Rot_x(α_{i-1}) Trans_x(a_{i-1}) Rot_z(θ_i) Trans_z(d_i).

    >>> from sympy import pi, symbols
    >>> q1, d1 = symbols("q1 d1", real=True)
    >>> dh_transform(0, pi/2, d1, q1)
    Matrix([
    [cos(q1), 0,  sin(q1),  0],
    [sin(q1), 0, -cos(q1),  0],
    [      0, 1,        0, d1],
    [      0, 0,        0,  1]])
    """
    result = sympy.eye(4)
    for motion in DHRow(a, alpha, d, theta).motions(convention):
        result = result * _ELEMENTARY[motion.kind](motion.value)
    return result.applyfunc(sympy.expand)


@dataclass
class MotionTwist:
    """Where an elementary motion acts, in the base frame: its unit axis and a point on it."""

    motion: Motion
    axis: sympy.Matrix  # 3×1
    point: sympy.Matrix  # 3×1


@dataclass
class ChainKinematics:
    """The frames of a chain of motions and the twist of each motion (the model/data split of Pinocchio)."""

    frames: list[sympy.Matrix]  # T0^k at each requested checkpoint
    twists: list[MotionTwist]


class _Composer:
    """Multiplies elementary motions, keeping runs about parallel z axes as one planar transform."""

    def __init__(self) -> None:
        self.product = sympy.eye(4)
        self.reset_group()

    def reset_group(self) -> None:
        self.angle = sympy.Integer(0)
        self.x = self.y = self.z = sympy.Integer(0)

    def group(self) -> sympy.Matrix:
        c, s = sympy.cos(self.angle), sympy.sin(self.angle)
        return sympy.Matrix([[c, -s, 0, self.x], [s, c, 0, self.y], [0, 0, 1, self.z], [0, 0, 0, 1]])

    def current(self) -> sympy.Matrix:
        return (self.product * self.group()).applyfunc(sympy.expand)

    def twist(self, motion: Motion) -> MotionTwist:
        rotation = self.product[:3, :3]
        point = sympy.expand(self.product * sympy.Matrix([self.x, self.y, self.z, 1]))[:3, 0]
        if motion.axis == "z":
            axis = rotation[:, 2]
        else:
            axis = (rotation * sympy.Matrix([sympy.cos(self.angle), sympy.sin(self.angle), 0])).applyfunc(sympy.expand)
        return MotionTwist(motion, axis, point)

    def apply(self, motion: Motion) -> None:
        value = motion.value
        if value == 0:
            return
        if motion.kind == "Rz":
            self.angle += value
        elif motion.kind == "Tz":
            self.z += value
        elif motion.kind == "Tx":
            self.x += value * sympy.cos(self.angle)
            self.y += value * sympy.sin(self.angle)
        else:  # Rx leaves the plane of the run: fold the run into the product
            self.product = (self.product * self.group() * rot_x(value)).applyfunc(sympy.expand)
            self.reset_group()


def compose_motions(motions: list[Motion], checkpoints: list[int] | None = None) -> ChainKinematics:
    """T0 after each checkpoint (a count of motions; default: the end) and every motion's twist."""
    checkpoints = [len(motions)] if checkpoints is None else checkpoints
    composer = _Composer()
    frames: dict[int, sympy.Matrix] = {}
    twists = []
    for k, motion in enumerate(motions):
        if k in checkpoints:
            frames[k] = composer.current()
        twists.append(composer.twist(motion))
        composer.apply(motion)
    if len(motions) in checkpoints:
        frames[len(motions)] = composer.current()
    return ChainKinematics(frames=[frames[k] for k in checkpoints], twists=twists)


def chain_kinematics(robot: Robot) -> ChainKinematics:
    """T0^1 … T0^n of the robot and the twists of all its motions."""
    return compose_motions(robot.motions_to_frame(robot.dof), [4 * i for i in range(1, robot.dof + 1)])


def link_transforms(robot: Robot) -> list[sympy.Matrix]:
    """A_1 … A_n, each from its DH row (Spong eq. 3.10 or Craig eq. 3.6)."""
    return [
        dh_transform(*joint.row.cells(), convention=robot.convention).applyfunc(sum_of_angles)
        for joint in robot.joints
    ]


def forward_kinematics(robot: Robot) -> list[sympy.Matrix]:
    """T0^i = A_1 ⋯ A_i for i = 1..n (Spong eq. 3.13), in sum-of-angles form.

    >>> from app.model import load_robot
    >>> forward_kinematics(load_robot("cartesian-3p"))[-1]
    Matrix([
    [ 0,  0, 1, d3],
    [-1,  0, 0, d2],
    [ 0, -1, 0, d1],
    [ 0,  0, 0,  1]])
    """
    return [frame.applyfunc(sum_of_angles) for frame in chain_kinematics(robot).frames]


def relative_transform(robot: Robot, i: int, j: int) -> sympy.Matrix:
    """T_i^j = A_{i+1} ⋯ A_j (frame j in frame i), 0 ≤ i < j ≤ n."""
    motions = [m for joint in robot.joints[i:j] for m in joint.row.motions(robot.convention)]
    return compose_motions(motions).frames[-1].applyfunc(sum_of_angles)


def _tidy(expr: sympy.Expr) -> sympy.Expr:
    """Derivatives of sum-of-angles expressions stay in that form: expand and combine, no Pythagoras needed."""
    return sum_of_angles(sympy.expand(expr))


def angular_jacobian(twists: list[MotionTwist], variables: list[sympy.Symbol]) -> sympy.Matrix:
    """J_ω: column j = Σ over rotations ∂(angle)/∂q_j · axis (z_{i-1} for an R joint, any coupling)."""
    columns = []
    for q in variables:
        column = sympy.zeros(3, 1)
        for twist in twists:
            if twist.motion.is_rotation:
                rate = sympy.diff(twist.motion.value, q)
                if rate != 0:
                    column += rate * twist.axis
        columns.append(column)
    return sympy.Matrix.hstack(*columns).applyfunc(_tidy) if columns else sympy.zeros(3, 0)


def linear_jacobian_at(twists: list[MotionTwist], variables: list[sympy.Symbol], point: sympy.Matrix) -> sympy.Matrix:
    """Linear velocity of the body point at ``point``: Σ ∂v/∂q_j · (axis × (point − o) or axis)."""
    columns = []
    for q in variables:
        column = sympy.zeros(3, 1)
        for twist in twists:
            rate = sympy.diff(twist.motion.value, q)
            if rate == 0:
                continue
            if twist.motion.is_rotation:
                column += rate * twist.axis.cross(point - twist.point)
            else:
                column += rate * twist.axis
        columns.append(column.applyfunc(sympy.expand))
    return sympy.Matrix.hstack(*columns)


def partial_derivatives(vector: sympy.Matrix, variables: list[sympy.Symbol]) -> sympy.Matrix:
    """∂vector/∂q (rows: the entries, columns: the variables), differentiated by symengine: on the long expanded
    sums of a 6- or 7-axis chain about ten times faster than sympy, and the same sympy expressions come back
    (symengine drops assumptions, so the symbols are put back by name); sympy's own diff where symengine cannot.

    >>> l, q = sympy.symbols("l q", real=True)
    >>> partial_derivatives(sympy.Matrix([l * sympy.cos(q), l * sympy.sin(q)]), [q])
    Matrix([
    [-l*sin(q)],
    [ l*cos(q)]])
    """
    symbols = {s for e in vector for s in e.free_symbols} | set(variables)
    back = {sympy.Symbol(s.name): s for s in symbols}
    functions = {type(f) for e in vector for f in e.atoms(sympy.Function)}
    if len(back) == len(symbols) and functions <= {sympy.sin, sympy.cos}:  # names unique; sympy writes d|x|/dx its way
        try:
            entries = [symengine.sympify(e) for e in vector]
            names = [symengine.Symbol(v.name) for v in variables]
            derivatives = [sympy.sympify(e.diff(v)).xreplace(back) for e in entries for v in names]
            return sympy.Matrix(len(entries), len(names), derivatives)
        except (RuntimeError, TypeError, ValueError, NotImplementedError, AttributeError, sympy.SympifyError):
            pass  # a function symengine does not know: sympy differentiates it
    return vector.jacobian(variables)


def geometric_jacobian(robot: Robot, kinematics: ChainKinematics | None = None) -> sympy.Matrix:
    """J (6×n, base frame, [v; ω]), Spong eq. (4.41): J_v = ∂o_n/∂q by differentiation, J_ω from the
    rotation rates, so a coupled drive such as θ2 = q2 − q1 gives the right columns.

    >>> from app.model import load_robot
    >>> geometric_jacobian(load_robot("planar-2r"))[:2, :]
    Matrix([
    [-l1*sin(q1) - l2*sin(q1 + q2), -l2*sin(q1 + q2)],
    [ l1*cos(q1) + l2*cos(q1 + q2),  l2*cos(q1 + q2)]])
    """
    kinematics = kinematics or chain_kinematics(robot)
    q = robot.joint_variables
    o_n = kinematics.frames[-1][:3, 3]
    J_v = partial_derivatives(o_n, q).applyfunc(_tidy)
    J_w = angular_jacobian(kinematics.twists, q)
    return sympy.Matrix.vstack(J_v, J_w)
