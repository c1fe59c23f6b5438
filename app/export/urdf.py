"""A DH robot as a URDF file that standard parsers (urdfdom, yourdfpy, Pinocchio, Robotics Toolbox) load unchanged.

A URDF joint moves its child by M(q) *after* its fixed ``origin``: child =
parent · origin · M(q), with M a rotation about (or translation along) the
joint's axis.  Each DH row splits the same way around its joint motion
M_i = Rot_z(±q_i) or Trans_z(±q_i):

* modified:  A_i = [Rot_x(α_{i−1}) Trans_x(a_{i−1}) Rot_z(θ⁰_i) Trans_z(d⁰_i)] · M_i = K_i · M_i,
  so URDF link i is DH frame i and joint i's origin is K_i;
* standard:  A_i = M_i · [Rot_z(θ⁰_i) Trans_z(d⁰_i) Trans_x(a_i) Rot_x(α_i)] = M_i · K_i,
  so URDF link i is the frame F_{i−1} M_i (on axis i), joint i's origin is
  K_{i−1} (K_0 = I), and DH frame i = link i · K_i.

(θ⁰, d⁰: the constant parts of the cells; Rot_z and Trans_z commute, so
either cell may carry the joint variable.)  A fixed joint ends the chain at
the ``flange`` link, DH frame n, so T(base_link → flange) = T0^n.  Link i's
inertial is placed at its COM in frame i.  URDF's gravity is −z of the root:
when the robot's gravity points elsewhere in frame 0, a root link ``world``
holds frame 0 turned so that it does.  Joint variables must enter as ±q_i + c
in their own row only (a coupled drive has no URDF joint); extra bodies
(closed chains) have no URDF form either.

>>> from app.model import load_robot
>>> text = urdf_document(load_robot("planar-2r"))
>>> text.count("<joint "), 'name="world"' in text
(4, True)
"""

from __future__ import annotations

import math
from xml.sax.saxutils import quoteattr

import numpy as np
import sympy

from app.model.robot import STANDARD, Robot
from app.model.spec import Problem, SpecError
from app.numeric.compile import parameter_values


def _number(x: float) -> str:
    """The shortest text that reads back as the same double."""
    return repr(float(x))


def _rot(axis: str, angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    T = np.eye(4)
    i, j = (1, 2) if axis == "x" else (0, 1)
    T[i, i], T[i, j], T[j, i], T[j, j] = c, -s, s, c
    return T


def _trans(axis: str, distance: float) -> np.ndarray:
    T = np.eye(4)
    T["xyz".index(axis), 3] = distance
    return T


def rpy_of(R: np.ndarray) -> tuple[float, float, float]:
    """URDF's roll, pitch, yaw of a rotation R = Rot_z(yaw) Rot_y(pitch) Rot_x(roll).

    >>> from app.model.urdf import rpy_matrix
    >>> all(np.allclose(rpy_matrix(*rpy_of(rpy_matrix(*rpy))), rpy_matrix(*rpy))
    ...     for rpy in [(0.3, -1.2, 2.0), (0.3, math.pi / 2, 0.5), (0.3, -math.pi / 2, 0.5)])
    True
    """
    pitch = math.atan2(-R[2, 0], math.hypot(R[0, 0], R[1, 0]))
    if math.hypot(R[0, 0], R[1, 0]) < 1e-12:  # pitch ±π/2: only roll ∓ yaw is defined; take yaw = 0
        return math.atan2(-R[1, 2], R[1, 1]), pitch, 0.0
    return math.atan2(R[2, 1], R[2, 2]), pitch, math.atan2(R[1, 0], R[0, 0])


def _origin(T: np.ndarray) -> str:
    xyz = " ".join(_number(0.0 if abs(v) < 1e-15 else v) for v in T[:3, 3])
    rpy = " ".join(_number(0.0 if abs(v) < 1e-15 else v) for v in rpy_of(T[:3, :3]))
    return f'<origin xyz="{xyz}" rpy="{rpy}"/>'


def _value(expr: sympy.Expr, values: dict, where: tuple) -> float:
    number = expr.subs(values)
    if number.free_symbols:
        raise SpecError([Problem(where, f"{expr} has no numeric value for the URDF")])
    return float(number)


def _split_row(robot: Robot, index: int, values: dict) -> tuple[float, np.ndarray, str]:
    """Joint i's sign s (q enters its driven cell as s·q + c) and K_i, the row's transform with q removed."""
    joint = robot.joints[index]
    q = joint.variable
    driven = "theta" if joint.type == "R" else "d"
    others = set(robot.joint_variables) - {q}
    cells = {}
    for key in ("a", "alpha", "d", "theta"):
        cell = getattr(joint.row, key)
        where = ("joints", index, key)
        if cell.free_symbols & others or (key != driven and q in cell.free_symbols):
            raise SpecError([Problem(where, f"joint {index + 1}'s {key} couples joint variables: a URDF joint drives one cell of its own row")])
        if key == driven:
            slope = sympy.diff(cell, q)
            if slope.free_symbols & {q} or abs(abs(_value(slope, values, where)) - 1) > 1e-12:
                raise SpecError([Problem(where, f"joint {index + 1}'s {key} must be ±{q} + a constant to be a URDF joint")])
            sign = _value(slope, values, where)
            cells[key] = _value(cell.subs(q, 0), values, where)
        else:
            cells[key] = _value(cell, values, where)
    a, alpha, d, theta = cells["a"], cells["alpha"], cells["d"], cells["theta"]
    if robot.convention == STANDARD:
        K = _rot("z", theta) @ _trans("z", d) @ _trans("x", a) @ _rot("x", alpha)
    else:
        K = _rot("x", alpha) @ _trans("x", a) @ _rot("z", theta) @ _trans("z", d)
    return sign, K, joint.type


def _gravity_root(robot: Robot, values: dict) -> np.ndarray | None:
    """world → frame 0 turning the robot's gravity onto −z (None when it already is, or is zero)."""
    g = np.array([_value(c, values, ("gravity", k)) for k, c in enumerate(robot.gravity)])
    norm = float(np.linalg.norm(g))
    if norm < 1e-12:
        return None
    u, target = g / norm, np.array([0, 0, -1.0])
    v, c = np.cross(u, target), float(np.dot(u, target))
    if np.linalg.norm(v) < 1e-12:
        if c > 0:
            return None
        R = np.diag([1.0, -1.0, -1.0])  # half a turn about x
    else:
        K = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
        R = np.eye(3) + K + K @ K / (1 + c)  # Rodrigues: the smallest rotation taking u to −z
    T = np.eye(4)
    T[:3, :3] = R
    return T


def _inertial(robot: Robot, index: int, values: dict, placement: np.ndarray) -> str:
    link = robot.links[index]
    where = ("links", index)
    mass = _value(link.mass, values, where + ("mass",))
    com = np.array([_value(c, values, where + ("com", k)) for k, c in enumerate(link.com)])
    I = np.array([[_value(link.inertia[r, c], values, where + ("inertia", r, c)) for c in range(3)] for r in range(3)])
    T = placement @ _trans("x", com[0]) @ _trans("y", com[1]) @ _trans("z", com[2])
    entries = " ".join(f'{name}="{_number(I[r, c])}"' for name, (r, c) in
                       (("ixx", (0, 0)), ("ixy", (0, 1)), ("ixz", (0, 2)), ("iyy", (1, 1)), ("iyz", (1, 2)), ("izz", (2, 2))))
    return f'<inertial>{_origin(T)}<mass value="{_number(mass)}"/><inertia {entries}/></inertial>'


def urdf_document(robot: Robot, robot_id: str | None = None) -> str:
    """The URDF of ``robot`` (module docstring): links base_link, link_1 … link_n, flange (DH frame n)."""
    if robot.bodies:
        raise SpecError([Problem(("bodies",), "extra bodies (closed chains, drive trains) have no URDF form")])
    values = {sympy.Symbol(k, real=True): v for k, v in parameter_values(robot).items()}
    n = robot.dof
    splits = [_split_row(robot, i, values) for i in range(n)]
    name = quoteattr(robot_id or robot.name)
    lines = ['<?xml version="1.0"?>', f"<!-- {robot.convention} DH robot written by dhlab: base_link is DH frame 0, flange is frame {n} -->",
             f"<robot name={name}>"]
    world = _gravity_root(robot, values)
    if world is not None:
        lines += ['  <link name="world"/>',
                  f'  <joint name="world_joint" type="fixed"><parent link="world"/><child link="base_link"/>{_origin(world)}</joint>']
    standard = robot.convention == STANDARD
    # inertial placement of link i in URDF link i: standard F_i = L_i K_i, modified L_i = F_i
    placements = [K if standard else np.eye(4) for _, K, _ in splits]
    lines.append('  <link name="base_link"/>')
    for i in range(1, n + 1):
        inertial = _inertial(robot, i - 1, values, placements[i - 1]) if robot.links is not None else ""
        lines.append(f'  <link name="link_{i}">{inertial}</link>')
    lines.append('  <link name="flange"/>')
    for i, (sign, K, kind) in enumerate(splits, start=1):
        joint = robot.joints[i - 1]
        origin = (splits[i - 2][1] if i > 1 else np.eye(4)) if standard else K
        parent = "base_link" if i == 1 else f"link_{i - 1}"
        lower, upper = joint.limits
        urdf_type = "revolute" if kind == "R" else "prismatic"
        lines.append(f'  <joint name="joint_{i}" type="{urdf_type}"><parent link="{parent}"/><child link="link_{i}"/>{_origin(origin)}'
                     f'<axis xyz="0 0 {1 if sign > 0 else -1}"/>'
                     f'<limit lower="{_number(lower)}" upper="{_number(upper)}" effort="0" velocity="0"/></joint>')
    flange = splits[-1][1] if standard else np.eye(4)
    lines.append(f'  <joint name="flange_joint" type="fixed"><parent link="link_{n}"/><child link="flange"/>{_origin(flange)}</joint>')
    lines.append("</robot>")
    return "\n".join(lines) + "\n"
