r"""The DH frame-assignment procedure (Spong, Hutchinson & Vidyasagar, §3.2–3.4) on a URDF chain, step by step.

Joint i's axis is a line in the base frame.  Frame i (i = 1 … n−1) lies on
axis i+1 (z_i along it) and is fixed by the pair of axes i, i+1:

* **skew**: the common normal is unique; o_i is its foot on axis i+1 and
  x_i points along it from axis i to axis i+1 (so a_i > 0);
* **parallel**: every normal is common; the one through o_{i−1} is taken,
  so d_i = 0; x_i points from axis i to axis i+1;
* **intersecting**: o_i is the intersection and x_i = ±z_{i−1}×z_i, the sign
  whose x_i is nearer x_{i−1}, so |θ_i's offset| ≤ π/2 (a_i = 0);
* **coincident**: o_i = o_{i−1} and x_i = x_{i−1} (a_i = d_i = 0, no θ offset).

Frame 0 (z_0 along axis 1) and frame n (z_n along axis n) are free up to the
conventions: o_0 is the foot of the URDF root's origin on axis 1 and o_n the
foot of the tip's origin on axis n, x_0 = x_1 and x_n = x_{n−1} at q = 0, so
θ_1 and θ_n have no offsets and a_n = α_n = 0.  Each z axis points along its
URDF joint's axis, so θ_i = q_i + offset (d_i = q_i + offset for prismatic).
The row of A_i = F_{i−1}⁻¹F_i at q = 0 is read off; what the table cannot
hold goes into two constant transforms, T_URDF(q) = base · T0^n(q) · tool.

>>> import math
>>> from app.model.urdf import read_urdf
>>> chain = read_urdf('''<robot name="2R"><link name="b"/><link name="u"/><link name="f"/><link name="t"/>
...  <joint name="shoulder" type="continuous"><parent link="b"/><child link="u"/><axis xyz="0 0 1"/></joint>
...  <joint name="elbow" type="revolute"><parent link="u"/><child link="f"/><origin xyz="1 0 0"/>
...    <axis xyz="0 0 1"/><limit lower="-2" upper="2"/></joint>
...  <joint name="flange" type="fixed"><parent link="f"/><child link="t"/><origin xyz="0.8 0 0"/></joint></robot>''')
>>> assignment = assign_frames(chain)
>>> [p.case for p in assignment.pairs], [tuple(round(v, 9) for v in row) for row in assignment.rows]
(['parallel'], [(1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 0.0)])
>>> bool(np.allclose(assignment.tool[:3, 3], [0.8, 0, 0]))
True
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass

import numpy as np
import sympy

from app.model.robot import STANDARD
from app.model.spec import robot_from_spec
from app.model.urdf import MOVABLE, UrdfChain, joint_motion, link_poses

PARALLEL = 1e-9  # |z_{i-1} × z_i| below this: the axes are parallel
DISTANCE = 1e-9  # metres: closer lines meet
SNAP = 1e-9  # angles this close to a multiple of π/12 are written exactly
DECIMALS = 10  # lengths and entries: what URDFs write (their own float noise, ~1e-12, goes)
CHECK_POINTS = 8


@dataclass(frozen=True)
class AxisPair:
    """How axes i and i+1 relate and where that put frame i (all in the URDF root frame, q = 0)."""

    case: str  # skew, parallel, intersecting, coincident
    foot_on_i: np.ndarray  # the common normal (or the chosen normal) from here …
    foot_on_next: np.ndarray  # … to here (= o_i)


@dataclass(frozen=True)
class Assignment:
    """DH frames F_0 … F_n of a URDF chain at q = 0 (root frame), its rows (a, α, d, θ at q = 0), base and tool."""

    chain: UrdfChain
    points: list[np.ndarray]  # a point of each joint axis
    directions: list[np.ndarray]  # its unit direction (the URDF axis)
    frames: list[np.ndarray]
    pairs: list[AxisPair]
    rows: list[tuple[float, float, float, float]]
    base: np.ndarray  # root → frame 0
    tool: np.ndarray  # frame n → tip link


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def _foot(point: np.ndarray, line_point: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """The foot of the perpendicular from ``point`` to the line."""
    return line_point + np.dot(point - line_point, direction) * direction


def _perpendicular_near(z: np.ndarray, hint: np.ndarray) -> np.ndarray:
    """The unit vector perpendicular to z nearest ``hint`` (or to the root's x, then y, axis)."""
    for v in (hint, np.array([1.0, 0, 0]), np.array([0, 1.0, 0])):
        w = v - np.dot(v, z) * z
        if np.linalg.norm(w) > 1e-6:
            return _unit(w)
    raise AssertionError("unreachable: x and y cannot both be parallel to z")


def _frame(origin: np.ndarray, x: np.ndarray, z: np.ndarray) -> np.ndarray:
    F = np.eye(4)
    F[:3, 0], F[:3, 2] = x, z
    F[:3, 1] = np.cross(z, x)
    F[:3, 3] = origin
    return F


def place_frame(origin: np.ndarray, z: np.ndarray, x: np.ndarray | None, point: np.ndarray, u: np.ndarray, scale: float) -> tuple[AxisPair, np.ndarray]:
    """Frame i from frame i−1 (origin on axis i, z along it, x or None) and axis i+1 (``point``, ``u``): Spong's rules.

    >>> pair, F = place_frame(np.zeros(3), np.array([0, 0, 1.0]), np.array([1.0, 0, 0]), np.array([0, 2.0, 5]), np.array([1.0, 0, 0]), 1)
    >>> pair.case, F[:3, 3].tolist(), F[:3, 0].tolist()
    ('skew', [0.0, 2.0, 5.0], [0.0, 1.0, 0.0])
    """
    tolerance = DISTANCE * max(1.0, scale)
    w = point - origin
    if np.linalg.norm(np.cross(z, u)) < PARALLEL:
        across = w - np.dot(w, z) * z
        if np.linalg.norm(across) < tolerance:
            x_new = x if x is not None else _perpendicular_near(z, np.array([1.0, 0, 0]))
            return AxisPair("coincident", origin, origin), _frame(origin, x_new, u)
        return AxisPair("parallel", origin, origin + across), _frame(origin + across, _unit(across), u)
    # closest points origin + s z and point + t u of the two lines
    b, d, e = np.dot(z, u), np.dot(z, w), np.dot(u, w)
    s = (d - b * e) / (1 - b * b)
    t = (b * d - e) / (1 - b * b)
    on_i, on_next = origin + s * z, point + t * u
    if np.linalg.norm(on_next - on_i) < tolerance:
        normal = _unit(np.cross(z, u))
        if x is not None and np.dot(normal, x) < -1e-12:
            normal = -normal
        return AxisPair("intersecting", on_i, on_i), _frame(on_i, normal, u)
    return AxisPair("skew", on_i, on_next), _frame(on_next, _unit(on_next - on_i), u)


def dh_row(A: np.ndarray) -> tuple[float, float, float, float]:
    """(a, α, d, θ) of A = Rot_z(θ) Trans_z(d) Trans_x(a) Rot_x(α) (Spong eq. 3.10), read off its entries.

    >>> [round(v, 9) for v in dh_row(np.array([[0, 0, 1, 0], [1, 0, 0, 2], [0, 1, 0, 3], [0, 0, 0, 1.0]]))]
    [2.0, 1.570796327, 3.0, 1.570796327]
    """
    theta = math.atan2(A[1, 0], A[0, 0])
    alpha = math.atan2(A[2, 1], A[2, 2])
    a = A[0, 3] * math.cos(theta) + A[1, 3] * math.sin(theta)
    return float(a), alpha, float(A[2, 3]), theta


def standard_transform(a: float, alpha: float, d: float, theta: float) -> np.ndarray:
    """A_i of a standard DH row, numerically (Spong eq. 3.10)."""
    ct, st, ca, sa = math.cos(theta), math.sin(theta), math.cos(alpha), math.sin(alpha)
    return np.array([[ct, -st * ca, st * sa, a * ct], [st, ct * ca, -ct * sa, a * st], [0, sa, ca, d], [0, 0, 0, 1.0]])


def assign_frames(chain: UrdfChain) -> Assignment:
    """Spong's DH frames on the chain's joint axes at q = 0 (the module's rules), the rows, base and tool."""
    poses = link_poses(chain)
    joints = chain.joints
    placements = [poses[j.parent] @ j.origin for j in joints]
    points = [P[:3, 3].copy() for P in placements]
    directions = [_unit(P[:3, :3] @ j.axis) for P, j in zip(placements, joints)]
    scale = max([1.0] + [float(np.linalg.norm(p)) for p in points])
    tip = poses[chain.tip]
    origin, z = _foot(np.zeros(3), points[0], directions[0]), directions[0]
    x = None
    frames, pairs = [], []
    for i in range(1, len(joints)):
        pair, F = place_frame(origin, z, x, points[i], directions[i], scale)
        pairs.append(pair)
        frames.append(F)
        origin, x, z = F[:3, 3], F[:3, 0], F[:3, 2]
    if x is None:  # one joint: x_1 toward the tip where it is off the axis, else the root's x
        x = _perpendicular_near(z, tip[:3, 3] - _foot(tip[:3, 3], origin, z))
    frames.append(_frame(_foot(tip[:3, 3], origin, z), x, z))
    first = frames[0]
    frames.insert(0, _frame(_foot(np.zeros(3), points[0], directions[0]), first[:3, 0], directions[0]))
    rows = []
    for i in range(1, len(frames)):
        A = np.linalg.inv(frames[i - 1]) @ frames[i]
        row = dh_row(A)
        if not np.allclose(standard_transform(*row), A, atol=1e-9 * scale):
            raise AssertionError(f"frame {i} is not a DH frame of frame {i - 1}")  # the rules above guarantee it
        rows.append(row)
    return Assignment(chain, points, directions, frames, pairs, rows, frames[0], np.linalg.inv(frames[-1]) @ tip)


# ---------------------------------------------------------------------------------------------- numbers as cells

_NICE = {0: "0", 1: "1", -1: "-1"}


def number_text(x: float) -> str:
    """A length or matrix entry as a spec cell: rounded to 10 decimals (what the URDF wrote, without float noise).

    >>> number_text(0.13585000000000003), number_text(-4.9e-13), number_text(2.0), number_text(1e-3)
    ('0.13585', '0', '2', '0.001')
    """
    value = round(float(x), DECIMALS)
    if value == 0:
        return "0"
    if value == int(value) and abs(value) < 1e6:
        return str(int(value))
    return f"{value:.{DECIMALS}f}".rstrip("0")


def angle_text(x: float) -> str:
    """An angle as a cell: a multiple of π/12 exactly when within 1e-9 rad of one, else its decimal value.

    >>> angle_text(1.57079632679), angle_text(-math.pi), angle_text(math.pi / 3), angle_text(0.3)
    ('pi/2', 'pi', 'pi/3', '0.3')
    """
    k = round(float(x) / (math.pi / 12))
    if abs(x - k * math.pi / 12) < SNAP:
        ratio = sympy.Rational(k, 12)
        if ratio == 1 or ratio == -1:
            return "pi"  # θ and α are angles: −π and π are the same rotation
        return sympy.sstr(ratio * sympy.pi).replace(" ", "")
    return number_text(x)


# --------------------------------------------------------------------------------------------------- the spec


def _link_inertials(assignment: Assignment) -> list[dict] | None:
    """Each DH link's mass, COM and inertia about the COM in DH frame i, from every URDF link rigid with it."""
    chain = assignment.chain
    index = {joint.name: i for i, joint in enumerate(chain.joints, start=1)}
    owners: dict[int, list[str]] = {}
    for link in chain.links:
        current = link
        while current in chain.tree and chain.tree[current].name not in index:
            current = chain.tree[current].parent
        owner = index[chain.tree[current].name] if current in chain.tree else 0
        owners.setdefault(owner, []).append(link)
    if not any(chain.links[link] is not None and chain.links[link].mass > 0 for k in range(1, len(index) + 1) for link in owners.get(k, [])):
        return None
    poses = link_poses(chain)
    result = []
    for k in range(1, len(index) + 1):
        to_frame = np.linalg.inv(assignment.frames[k])
        parts = []
        for link in owners.get(k, []):
            inertia = chain.links[link]
            if inertia is None or inertia.mass <= 0:
                continue
            T = to_frame @ poses[link] @ inertia.origin
            parts.append((inertia.mass, T[:3, 3], T[:3, :3] @ inertia.tensor @ T[:3, :3].T))
        mass = sum(m for m, _, _ in parts)
        com = sum((m * c for m, c, _ in parts), np.zeros(3)) / mass if mass > 0 else np.zeros(3)
        tensor = np.zeros((3, 3))
        for m, c, I in parts:
            r = c - com
            tensor += I + m * (np.dot(r, r) * np.eye(3) - np.outer(r, r))  # parallel-axis theorem
        tensor = (tensor + tensor.T) / 2
        result.append({"mass": number_text(mass), "com": [number_text(v) for v in com],
                       "inertia": [[number_text(v) for v in row] for row in tensor]})
    return result


def _gravity(base: np.ndarray) -> list[str]:
    """URDF's gravity, −g along the root's z, in DH frame 0."""
    cells = []
    for c in base[:3, :3].T @ np.array([0, 0, -1.0]):
        text = number_text(c)
        cells.append("0" if text == "0" else "g" if text == "1" else "-g" if text == "-1" else f"{text}*g")
    return cells


def standard_spec(assignment: Assignment) -> dict:
    """The standard-DH spec of the assignment: lengths as symbols a_i, d_i (values in ``parameters``), angles as cells."""
    chain = assignment.chain
    joints, parameters = [], {}
    for i, (joint, (a, alpha, d, theta)) in enumerate(zip(chain.joints, assignment.rows), start=1):
        q = f"q{i}"
        row = {"type": MOVABLE[joint.type], "q": q}
        a_text, d_text, theta_text = number_text(a), number_text(d), angle_text(theta)
        row["a"] = "0" if a_text == "0" else f"a{i}"
        if a_text != "0":
            parameters[f"a{i}"] = float(a_text)
        row["alpha"] = angle_text(alpha)
        d_cell = "0" if d_text == "0" else f"d{i}"
        if d_text != "0":
            parameters[f"d{i}"] = float(d_text)
        if row["type"] == "R":
            row["d"] = d_cell
            row["theta"] = q if theta_text == "0" else f"{q} + {theta_text}" if not theta_text.startswith("-") else f"{q} - {theta_text[1:]}"
        else:
            row["theta"] = theta_text
            row["d"] = q if d_cell == "0" else f"{q} + {d_cell}"
        if joint.limits is not None:
            row["limits"] = list(joint.limits)
        elif joint.type == "continuous":
            row["limits"] = [-math.pi, math.pi]
        joints.append(row)
    spec = {"name": chain.name, "description": f"imported from URDF: {chain.root} → {chain.tip}",
            "convention": STANDARD, "joints": joints, "parameters": parameters, "gravity": _gravity(assignment.base)}
    links = _link_inertials(assignment)
    if links is not None:
        spec["links"] = links
    return spec


# -------------------------------------------------------------------------------------------- checks and steps


def urdf_pose(chain: UrdfChain, q) -> np.ndarray:
    """The tip's pose in the root frame at q (the URDF's own forward kinematics)."""
    T = np.eye(4)
    values = dict(zip((j.name for j in chain.joints), q))
    for joint in chain.path:
        T = T @ joint.origin @ joint_motion(joint, values.get(joint.name, 0.0))
    return T


def random_configurations(chain: UrdfChain, count: int, seed: int = 15) -> list[list[float]]:
    rng = random.Random(seed)
    return [[rng.uniform(*(j.limits or ((-math.pi, math.pi) if j.type != "prismatic" else (-0.5, 0.5)))) for j in chain.joints]
            for _ in range(count)]


def deviation(chain: UrdfChain, robot, base: np.ndarray, tool: np.ndarray, points: int = CHECK_POINTS) -> float:
    """max |T_URDF(q) − base · T0^n(q) · tool| over random configurations within the limits."""
    from app.numeric.numeric_robot import NumericRobot

    numeric = NumericRobot.from_robot(robot)
    return max(float(np.abs(urdf_pose(chain, q) - base @ numeric.end_pose(q) @ tool).max())
               for q in random_configurations(chain, points))


def _text(name: str) -> str:
    """A URDF name inside KaTeX: \\text{…} with its special characters escaped."""
    escaped = "".join("\\" + c if c in "_#%&$" else c for c in name if c not in "\\{}^~")
    return rf"\text{{{escaped}}}"


def _vec(v) -> str:
    return r"\begin{bmatrix}" + r" \\ ".join(_num(x) for x in v) + r"\end{bmatrix}"


def _num(x: float) -> str:
    text = f"{float(x):.6g}"
    return "0" if text in ("0", "-0") else text.replace("e-0", "e-").replace("e", r"\!\times\!10^{") + ("}" if "e" in text else "")


def matrix_latex(M: np.ndarray) -> str:
    return r"\begin{bmatrix}" + r" \\ ".join(" & ".join(_num(x) for x in row) for row in M) + r"\end{bmatrix}"


def matrix_answer(M: np.ndarray) -> dict | None:
    """A constant 4×4 transform as a contract Matrix (entries exact to 12 decimals); None for the identity."""
    if np.allclose(M, np.eye(4), atol=10.0 ** -DECIMALS):
        return None
    return {"rows": 4, "cols": 4, "entries": [[number_text(x) for x in row] for row in M], "latex": matrix_latex(M)}


_CASE_RULE = {
    "skew": r"\text{skew: the common normal is unique; } o_{%(i)s} \text{ is its foot on axis %(j)s, } x_{%(i)s} \text{ points along it from axis %(k)s to axis %(j)s}",
    "parallel": r"\text{parallel: every normal is common; the one through } o_{%(p)s} \text{ is taken (so } d_{%(k)s} = 0\text{), } x_{%(i)s} \text{ from axis %(k)s to axis %(j)s}",
    "intersecting": r"\text{intersecting: } o_{%(i)s} \text{ is the intersection, } x_{%(i)s} = \pm z_{%(p)s} \times z_{%(i)s}\text{, the sign nearer } x_{%(p)s} \text{ (}|\theta\text{ offset}| \le \pi/2\text{)}",
    "coincident": r"\text{coincident: } o_{%(i)s} = o_{%(p)s},\; x_{%(i)s} = x_{%(p)s} \text{ (} a_{%(k)s} = d_{%(k)s} = 0 \text{, no } \theta \text{ offset)}",
}


def assignment_steps(assignment: Assignment, spec: dict, error: float) -> list[dict]:
    """The procedure as steps: the chain, the axes, each pair's case and frame, the rows, the table, base and tool."""
    from app.symbolic.derivation import dh_table_latex
    from app.symbolic.notation import Notation

    chain, n = assignment.chain, len(assignment.rows)
    folded = [j.name for j in chain.path if not j.movable]
    names = r",\; ".join(_text(j.name) for j in chain.joints)
    steps = [
        {
            "title": "The serial chain in the URDF",
            "latex": rf"{_text(chain.root)} \to {_text(chain.tip)}:\; n = {n} \text{{ joints }} ({names})"
            + (rf"\text{{; {len(folded)} fixed joint(s) folded into the neighbouring transforms}}" if folded else ""),
        }
    ]
    axes = r" \\ ".join(rf"\ell_{{{i}}}:\; {_vec(p)} + t\,{_vec(u)}" for i, (p, u) in enumerate(zip(assignment.points, assignment.directions), start=1))
    steps.append({"title": "Step 1: each joint axis as a line in the base (URDF root) frame, q = 0", "latex": r"\begin{gathered}" + axes + r"\end{gathered}"})
    F = assignment.frames
    steps.append(
        {
            "title": "Step 2: frame 0 (z_0 along axis 1)",
            "latex": rf"z_0 = {_vec(F[0][:3, 2])},\; o_0 = {_vec(F[0][:3, 3])} \text{{ (the foot of the root origin on axis 1)}},\; "
            rf"x_0 = x_1 \text{{ at }} q = 0 \text{{ so }} \theta_1 \text{{ has no offset}}",
        }
    )
    for i, pair in enumerate(assignment.pairs, start=1):
        rule = _CASE_RULE[pair.case] % {"i": i, "j": i + 1, "k": i, "p": i - 1}
        normal = rf",\; \text{{normal from }} {_vec(pair.foot_on_i)} \text{{ to }} {_vec(pair.foot_on_next)}" if pair.case in ("skew", "parallel") else ""
        steps.append(
            {
                "title": f"Step 3.{i}: axes {i} and {i + 1} are {pair.case}; frame {i}",
                "latex": rule + normal + rf",\; o_{{{i}}} = {_vec(F[i][:3, 3])},\; x_{{{i}}} = {_vec(F[i][:3, 0])},\; z_{{{i}}} = {_vec(F[i][:3, 2])}",
            }
        )
    steps.append(
        {
            "title": f"Step 4: frame {n} (the last one; z_{n} along axis {n})",
            "latex": rf"o_{{{n}}} = {_vec(F[n][:3, 3])} \text{{ (the foot of the tip origin on axis {n})}},\; x_{{{n}}} = x_{{{n - 1}}},\; z_{{{n}}} = z_{{{n - 1}}}"
            rf"\text{{ so }} a_{{{n}}} = \alpha_{{{n}}} = 0",
        }
    )
    for i, (a, alpha, d, theta) in enumerate(assignment.rows, start=1):
        steps.append(
            {
                "title": f"Step 5.{i}: row {i} read off A_{i} = F_{i - 1}⁻¹ F_{i} at q = 0",
                "latex": rf"a_{{{i}}} = {_num(a)} \text{{ (along }} x_{{{i}}}\text{{)}},\; \alpha_{{{i}}} = {_num(alpha)} \text{{ (}} z_{{{i - 1}}} \to z_{{{i}}} \text{{ about }} x_{{{i}}}\text{{)}},\; "
                rf"d_{{{i}}} = {_num(d)} \text{{ (along }} z_{{{i - 1}}}\text{{)}},\; \theta_{{{i}}} = {_num(theta)} \text{{ at }} q = 0 \text{{ (}} x_{{{i - 1}}} \to x_{{{i}}} \text{{ about }} z_{{{i - 1}}}\text{{)}}",
            }
        )
    robot = robot_from_spec(spec)
    notation = Notation.of(robot)
    steps.append({"title": "The DH table (standard)", "latex": dh_table_latex(robot, notation)})
    steps.append(
        {
            "title": "Base and tool: what the table cannot hold",
            "latex": rf"T_{{\mathrm{{URDF}}}}(q) = T_{{\mathrm{{base}}}}\, T_0^{{{n}}}(q)\, T_{{\mathrm{{tool}}}},\; T_{{\mathrm{{base}}}} = {matrix_latex(assignment.base)},\; "
            rf"T_{{\mathrm{{tool}}}} = {matrix_latex(assignment.tool)},\; \max|\Delta| = {_num(error)} \text{{ at {CHECK_POINTS} random configurations}}",
        }
    )
    return steps


def geometry(assignment: Assignment) -> dict:
    """The assignment for the 3D view, in DH frame 0 at q = 0: axes, common normals, DH frames."""
    to_zero = np.linalg.inv(assignment.base)

    def point(p):
        return [float(v) for v in (to_zero @ np.append(p, 1.0))[:3]]

    def direction(u):
        return [float(v) for v in to_zero[:3, :3] @ u]

    return {
        "axes": [{"point": point(p), "direction": direction(u)} for p, u in zip(assignment.points, assignment.directions)],
        "normals": [{"case": pair.case, "start": point(pair.foot_on_i), "end": point(pair.foot_on_next)} for pair in assignment.pairs],
        "frames": [(to_zero @ F).tolist() for F in assignment.frames],
    }


# ---------------------------------------------------------------------------------------------------- import

SAME_T_TOLERANCE = 1e-9


def _numeric_matrix(M: sympy.Matrix | None, parameters: dict) -> np.ndarray:
    if M is None:
        return np.eye(4)
    values = {sympy.Symbol(k, real=True): v for k, v in parameters.items()}
    return np.array(M.subs(values).evalf(), dtype=float)


def import_urdf(text: str, tip: str | None = None, convention: str = STANDARD) -> dict:
    """The ``POST /api/import/urdf`` answer: the DH robot of a URDF chain, base and tool, steps, joints, same_T."""
    from app.model.urdf import read_urdf
    from app.symbolic.conventions import convert_convention

    chain = read_urdf(text, tip)
    assignment = assign_frames(chain)
    spec = standard_spec(assignment)
    robot = robot_from_spec(spec)
    base, tool = assignment.base, assignment.tool
    steps = assignment_steps(assignment, spec, deviation(chain, robot, base, tool))
    if convention != STANDARD:
        conversion = convert_convention(robot, convention)
        spec, robot = conversion.spec, conversion.converted
        base = base @ _numeric_matrix(conversion.base, robot.parameters)
        tool = _numeric_matrix(conversion.tool, robot.parameters) @ tool
        steps += conversion.steps
    error = deviation(chain, robot, base, tool)
    return {
        "robot": spec,
        "base": matrix_answer(base),
        "tool": matrix_answer(tool),
        "steps": steps,
        "joints": [joint.name for joint in chain.joints],
        "tip": chain.tip,
        "same_T": error <= SAME_T_TOLERANCE,
        "max_deviation": error,
        "warnings": list(chain.warnings),
        "frames": geometry(assignment),
    }


def import_task(text: str, tip: str | None, convention: str) -> dict:
    """In a derivation worker: the import answer; failures come back as ValueError (a 422)."""
    try:
        return import_urdf(text, tip, convention)
    except MemoryError:
        raise
    except ValueError:
        raise
    except Exception as error:  # noqa: BLE001 - reported to the client with this message
        raise ValueError(f"the URDF import failed: {type(error).__name__}: {error}") from None
