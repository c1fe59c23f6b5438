r"""Standard ↔ modified (Craig) DH: the same arm written in the other convention, with the proof.

A DH table is a product of elementary motions.  Standard row i is
Rot_z(θ_i) Trans_z(d_i) Trans_x(a_i) Rot_x(α_i); modified row i is
Rot_x(α_{i−1}) Trans_x(a_{i−1}) Rot_z(θ_i) Trans_z(d_i).  Trans_x and Rot_x
commute (one axis), so the standard chain regroups into modified rows

    [Rz(θ1) Tz(d1)] [Tx(a1) Rx(α1) Rz(θ2) Tz(d2)] ⋯ [Tx(a_{n−1}) Rx(α_{n−1}) Rz(θn) Tz(dn)] [Tx(an) Rx(αn)]

with row i = (α_{i−1}, a_{i−1}, θ_i, d_i), α_0 = a_0 = 0.  The last bracket is a
fixed transform the modified table cannot hold: the **tool** transform,
T0^n(standard) = T0^n(modified) · T_tool.  Going back, a leading fixed
Rx(α_0) Tx(a_0) of the modified table becomes a **base** transform,
T0^n(modified) = T_base · T0^n(standard).  The spec has no tool or base field,
so they are returned as matrices.

Frame k of the two tables is attached to the same link k but sits elsewhere:
standard frame k at the distal end of link k (on joint axis k+1), modified
frame k at its proximal joint (on axis k).  In general

    original frame k = T_base · converted frame k · G_k,

with G_k a fixed Tx/Rx transform; a link's centre of mass and inertia tensor
are re-expressed with it (r' = R r + p, I' = R I Rᵀ for G_k = (R, p)), so the
dynamics of the converted robot are the same.  Extra bodies get their chains
regrouped the same way (G_k in front), gravity is rotated into a moved base.

>>> from app.model import load_robot
>>> conversion = convert_convention(load_robot("planar-2r"), "modified")
>>> [row["a"] for row in conversion.spec["joints"]], conversion.tool[0, 3], conversion.same_T
(['0', 'l1'], l2, True)
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass

import numpy
import sympy

from app.model.expressions import MAX_CELL_LENGTH
from app.model.numbers import NumberStyle
from app.model.robot import MODIFIED, STANDARD, DHRow, Motion, Robot
from app.model.spec import SpecError, robot_from_spec
from app.symbolic.derivation import dh_table_latex
from app.symbolic.kinematics import compose_motions, link_transforms, rot_x, trans_x
from app.symbolic.notation import Notation, expression_text
from app.symbolic.simplify import canonical_polynomial, textbook_form

NUMERIC_POINTS = 5
NUMERIC_TOLERANCE = 1e-9
_NAMES = {STANDARD: "standard", MODIFIED: "modified (Craig)"}
_SHORT = {STANDARD: "std", MODIFIED: "mod"}


class ConversionError(ValueError):
    """A robot that cannot be written in the other convention as a valid spec."""


@dataclass
class Conversion:
    """A robot in the other convention: original frame k = base · converted frame k · G_k (k = 0..n)."""

    original: Robot
    converted: Robot
    spec: dict  # the converted robot's canonical spec
    base: sympy.Matrix | None  # T0^n(original) = base · T0^n(converted) · tool
    tool: sympy.Matrix | None
    frame_transforms: list[sympy.Matrix]  # G_0 … G_n
    explanation: str
    steps: list[dict]
    same_T: bool
    symbolic_proof: bool
    numeric_error: float


def _x_part(a: sympy.Expr, alpha: sympy.Expr) -> list[Motion]:
    return [m for m in (Motion("Tx", a), Motion("Rx", alpha)) if m.value != 0]


def _matrix(motions: list[Motion]) -> sympy.Matrix:
    result = sympy.eye(4)
    for m in motions:
        result = result * (trans_x(m.value) if m.kind == "Tx" else rot_x(m.value))
    return result.applyfunc(sympy.expand)


def regroup(motions: list[Motion], convention: str) -> list[DHRow]:
    """A product of elementary motions as DH rows of ``convention`` (for body chains).

    Motions about or along one axis commute, so runs about z merge into (θ, d) and runs about x into (a, α);
    a standard row is a z-run then an x-run, a modified row an x-run then a z-run.  All-zero rows are dropped.
    """
    runs: list[tuple[str, dict]] = []
    for motion in motions:
        if motion.value == 0:
            continue
        axis = motion.axis
        if not runs or runs[-1][0] != axis:
            runs.append((axis, {}))
        cells = runs[-1][1]
        cells[motion.kind] = cells.get(motion.kind, sympy.Integer(0)) + motion.value
    first, second = ("z", "x") if convention == STANDARD else ("x", "z")
    rows = []
    index = 0
    while index < len(runs):
        pair = {first: {}, second: {}}
        if runs[index][0] == first:
            pair[first] = runs[index][1]
            index += 1
        if index < len(runs) and runs[index][0] == second:
            pair[second] = runs[index][1]
            index += 1
        z, x = pair["z"], pair["x"]
        row = DHRow(a=x.get("Tx", sympy.Integer(0)), alpha=x.get("Rx", sympy.Integer(0)),
                    d=z.get("Tz", sympy.Integer(0)), theta=z.get("Rz", sympy.Integer(0)))
        if any(cell != 0 for cell in row.cells()):
            rows.append(row)
    return rows


def _plan(robot: Robot, to: str):
    """New rows, base and tool motions, and G_k (as motions) for k = 0..n."""
    rows = [joint.row for joint in robot.joints]
    n = len(rows)
    zero = sympy.Integer(0)
    if to == MODIFIED:  # row i = (a_{i-1}, α_{i-1}, d_i, θ_i); Tx(a_n) Rx(α_n) left over: the tool
        new_rows = [DHRow(a=rows[i - 1].a if i else zero, alpha=rows[i - 1].alpha if i else zero, d=rows[i].d, theta=rows[i].theta)
                    for i in range(n)]
        base: list[Motion] = []
        tool = _x_part(rows[-1].a, rows[-1].alpha)
        G = [[]] + [_x_part(row.a, row.alpha) for row in rows]
    else:  # row i = (a, α of row i+1, d_i, θ_i); Rx(α_0) Tx(a_0) of row 1 moves in front: the base
        new_rows = [DHRow(a=rows[i + 1].a if i + 1 < n else zero, alpha=rows[i + 1].alpha if i + 1 < n else zero, d=rows[i].d, theta=rows[i].theta)
                    for i in range(n)]
        base = [m for m in (Motion("Rx", rows[0].alpha), Motion("Tx", rows[0].a)) if m.value != 0]
        tool = []
        inverse = lambda r: [m for m in (Motion("Rx", -r.alpha), Motion("Tx", -r.a)) if m.value != 0]  # noqa: E731
        G = [inverse(rows[0])] + [inverse(rows[k]) for k in range(1, n)] + [[]]
    return new_rows, base, tool, G


def _cell(expr: sympy.Expr, style: NumberStyle) -> str:
    """A spec cell: exact, unless that is too long for a cell (then with 17-digit decimals, e.g. cos(0.3)² = 0.9126…)."""
    expr = sympy.sympify(expr)
    text = expression_text(expr, style)
    if len(text) <= MAX_CELL_LENGTH and not (expr.is_number and len(text) > 40):
        return text
    return expression_text(expr.evalf(17), style)


def _inertial_spec(mass: sympy.Expr, com, inertia, style: NumberStyle) -> dict:
    return {"mass": _cell(mass, style), "com": [_cell(c, style) for c in com],
            "inertia": [[_cell(inertia[i, j], style) for j in range(3)] for i in range(3)]}


def _re_express(G: sympy.Matrix, com, inertia) -> tuple[list[sympy.Expr], sympy.Matrix]:
    """com' = R com + p, I' = R I Rᵀ for G = (R, p): the same inertial data in the other frame of the link."""
    R, p = G[:3, :3], G[:3, 3]
    new_com = (R * sympy.Matrix(com) + p).applyfunc(textbook_form)
    new_inertia = (R * sympy.Matrix(inertia) * R.T).applyfunc(textbook_form)
    return list(new_com), new_inertia


def convert_convention(robot: Robot, to: str) -> Conversion:
    """``robot`` in the convention ``to`` ("standard" or "modified"), with its fixed transforms and the proof."""
    if to not in (STANDARD, MODIFIED):
        raise ConversionError(f"convention must be 'standard' or 'modified', not {to!r}")
    q = set(robot.joint_variables)
    notation = Notation.of(robot)
    n = robot.dof
    if robot.convention == to:
        new_rows, base, tool, G = [j.row for j in robot.joints], [], [], [[] for _ in range(n + 1)]
    else:
        new_rows, base, tool, G = _plan(robot, to)
    G_matrices = [_matrix(motions) for motions in G]
    base_matrix, tool_matrix = _matrix(base), _matrix(tool)

    spec = {key: value for key, value in robot.spec.items() if key not in ("joints", "links", "bodies", "gravity")}
    spec["convention"] = to
    if robot.convention != to:
        note = f"[{to} DH, converted by dhlab from the {robot.convention} DH table] "
        spec["description"] = (note + robot.description)[:2000]
    spec["joints"] = [{**raw, **_row_spec(row, robot.numbers)} for raw, row in zip(robot.spec["joints"], new_rows)]
    g = base_matrix[:3, :3].T * sympy.Matrix(robot.gravity)
    spec["gravity"] = [_cell(textbook_form(c), robot.numbers) for c in g]
    link_steps = []
    bodies = []
    if robot.links is not None:
        links = []
        for k, link in enumerate(robot.links, start=1):
            Gk = G_matrices[k]
            if Gk == sympy.eye(4):
                links.append(_inertial_spec(link.mass, link.com, link.inertia, robot.numbers))
            elif not Gk.free_symbols & q:
                com, inertia = _re_express(Gk, link.com, link.inertia)
                links.append(_inertial_spec(link.mass, com, inertia, robot.numbers))
                link_steps.append(_step(
                    f"Link {k} in its new frame",
                    rf"r'_{{c{k}}} = R\, r_{{c{k}}} + p = {notation.matrix_latex(sympy.Matrix(com))},\quad "
                    rf"I'_{{{k}}} = R\, I_{{{k}}} R^T = {notation.matrix_latex(inertia)},\quad "
                    rf"G_{{{k}}} = \begin{{bmatrix}} R & p \\ 0 & 1 \end{{bmatrix}} = {notation.matrix_latex(Gk)}",
                ))
            else:  # G_k moves with the joints (a coupled a or α): the link's mass rides on an extra body instead
                zero = sympy.zeros(3, 3)
                links.append(_inertial_spec(sympy.Integer(0), [0, 0, 0], zero, robot.numbers))
                chain = regroup(G[k], to)
                bodies.append({"name": f"link {k}", "frame": k, "chain": [_row_spec(r, robot.numbers) for r in chain],
                               **_inertial_spec(link.mass, link.com, link.inertia, robot.numbers)})
                link_steps.append(_step(
                    f"Link {k} rides on an extra body",
                    rf"G_{{{k}}} = {notation.matrix_latex(Gk)} \text{{ depends on the joint variables, so link {k}'s mass and inertia "
                    rf"move to a body at frame {k} with this chain}}",
                ))
        spec["links"] = links
    for body in robot.bodies:
        chain = regroup(G[body.frame] + [m for row in body.chain for m in row.motions(robot.convention)], to)
        bodies.append({"name": body.name, "frame": body.frame, "chain": [_row_spec(r, robot.numbers) for r in chain],
                       **_inertial_spec(body.inertial.mass, body.inertial.com, body.inertial.inertia, robot.numbers)})
    spec["bodies"] = bodies
    try:
        converted = robot_from_spec(spec)
    except SpecError as error:
        raise ConversionError(f"the robot in {to} DH is not a valid spec: {error}") from None

    original_frames, converted_frames = _frames(robot), _frames(converted)
    difference = (original_frames[-1] - base_matrix * converted_frames[-1] * tool_matrix).applyfunc(sympy.expand)
    reduced = [canonical_polynomial(entry) for entry in difference]
    symbolic_proof = all(r is not None and r == 0 for r in reduced)
    error = _numeric_error(robot, original_frames, converted_frames, base_matrix, G_matrices)
    same_T = error <= NUMERIC_TOLERANCE and (symbolic_proof or all(r is None or r == 0 for r in reduced))
    explanation = _explanation(robot.convention, to)
    steps = _steps(robot, converted, notation, base_matrix if base else None, tool_matrix if tool else None,
                   G_matrices, explanation, link_steps, symbolic_proof, error)
    return Conversion(
        original=robot, converted=converted, spec=converted.spec,
        base=base_matrix if base else None, tool=tool_matrix if tool else None,
        frame_transforms=G_matrices, explanation=explanation, steps=steps,
        same_T=same_T, symbolic_proof=symbolic_proof, numeric_error=error,
    )


def _row_spec(row: DHRow, style: NumberStyle) -> dict:
    return {key: _cell(getattr(row, key), style) for key in ("a", "alpha", "d", "theta")}


def _frames(robot: Robot) -> list[sympy.Matrix]:
    """T0^1 … T0^n, composed from the elementary motions."""
    return compose_motions(robot.motions_to_frame(robot.dof), [4 * k for k in range(1, robot.dof + 1)]).frames


def _numeric_error(robot: Robot, original: list[sympy.Matrix], new: list[sympy.Matrix], base: sympy.Matrix, G: list[sympy.Matrix]) -> float:
    """max |original frame k − base · converted frame k · G_k| over every frame and a few random configurations."""
    n = robot.dof
    # each side evaluated on its own, then multiplied as numbers: not the symbolic difference again
    sides = [*original, *new, base, *G[1:]]
    symbols = sorted(set().union(*(m.free_symbols for m in sides)), key=lambda s: s.name)
    evaluate = sympy.lambdify(symbols, [list(m) for m in sides], modules="math")

    def checks(*point) -> list[float]:
        matrices = [numpy.array(m, dtype=float).reshape(4, 4) for m in evaluate(*point)]
        old, converted, B, transforms = matrices[:n], matrices[n:2 * n], matrices[2 * n], matrices[2 * n + 1:]
        return [float(numpy.max(numpy.abs(old[k] - B @ converted[k] @ transforms[k]))) for k in range(n)]

    rng = random.Random(0)
    limits = {j.variable: j.limits for j in robot.joints}
    worst = 0.0
    for _ in range(NUMERIC_POINTS):
        point = []
        for s in symbols:
            if s in limits:
                point.append(rng.uniform(*limits[s]))
            else:
                point.append(robot.parameters.get(s.name, rng.uniform(0.5, 1.5)))
        try:
            values = checks(*point)
        except (ValueError, TypeError, ZeroDivisionError, OverflowError):  # outside a cell's domain (sqrt, acos)
            continue
        worst = max([worst] + [v for v in values if math.isfinite(v)])
    return worst


def _explanation(source: str, to: str) -> str:
    if source == to:
        return f"The robot is already in {_NAMES[to]} DH: nothing moves."
    if to == MODIFIED:
        return ("Craig's A_i moves the twist and offset of row i to the next row: modified row i holds a_{i-1}, alpha_{i-1} "
                "(the standard a, alpha of row i-1; 0 for row 1) with d_i, theta_i, because Trans_x and Rot_x commute and the "
                "standard chain regroups as [Rz(theta1) Tz(d1)] [Tx(a1) Rx(alpha1) Rz(theta2) Tz(d2)] ... [Tx(an) Rx(alphan)]; "
                "the last bracket is the fixed tool transform T_tool = Tx(a_n) Rx(alpha_n).")
    return ("The standard A_i takes the twist and offset of the next row back: standard row i holds the a_i, alpha_i that the "
            "modified table keeps in row i+1 (0 for row n) with d_i, theta_i; the modified chain regroups as "
            "[Rx(alpha0) Tx(a0)] [Rz(theta1) Tz(d1) Tx(a1) Rx(alpha1)] ... [Rz(thetan) Tz(dn)], and the first bracket is the "
            "fixed base transform T_base = Rx(alpha_0) Tx(a_0).")


def _step(title: str, latex: str) -> dict:
    return {"title": title, "latex": latex}


def _steps(robot, converted, notation, base, tool, G, explanation, link_steps, symbolic_proof, error) -> list[dict]:
    n = robot.dof
    source, to = robot.convention, converted.convention
    std = r"\mathrm{Rot}_{z,\theta_{%s}}\,\mathrm{Trans}_{z,d_{%s}}"
    steps = [_step(f"DH table ({source} convention)", dh_table_latex(robot, notation))]
    if source == to:
        steps.append(_step("Nothing to convert", rf"\text{{{explanation}}}"))
    elif to == MODIFIED:
        chain = r"\,".join(
            ["[" + std % (1, 1) + "]"]
            + [rf"[\mathrm{{Trans}}_{{x,a_{{{i}}}}}\,\mathrm{{Rot}}_{{x,\alpha_{{{i}}}}}\," + std % (i + 1, i + 1) + "]" for i in range(1, min(n, 3))]
            + ([r"\cdots"] if n > 3 else [])
            + [rf"[\mathrm{{Trans}}_{{x,a_{{{n}}}}}\,\mathrm{{Rot}}_{{x,\alpha_{{{n}}}}}]"]
        )
        steps.append(_step(
            "Craig's A_i moves the twist and offset of row i to the next row",
            r"A_1 \cdots A_n = " + chain + r"\quad\text{(Trans}_x\text{ and Rot}_x\text{ commute): modified row } i = "
            r"(a_{i-1}, \alpha_{i-1}, d_i, \theta_i),\; a_0 = \alpha_0 = 0"
            + (r"\text{; the last bracket is the tool transform}" if tool is not None
               else rf"\text{{; here }}a_{{{n}}} = \alpha_{{{n}}} = 0\text{{, so the last bracket is the identity: no tool transform}}"),
        ))
    else:
        steps.append(_step(
            "The standard A_i takes the twist and offset back from the next row",
            r"A_1 \cdots A_n = [\mathrm{Rot}_{x,\alpha_0}\,\mathrm{Trans}_{x,a_0}]\,[\mathrm{Rot}_{z,\theta_1}\,\mathrm{Trans}_{z,d_1}\,"
            r"\mathrm{Trans}_{x,a_1}\,\mathrm{Rot}_{x,\alpha_1}] \cdots [\mathrm{Rot}_{z,\theta_n}\,\mathrm{Trans}_{z,d_n}]"
            r"\quad\text{: standard row } i = (a_i, \alpha_i, d_i, \theta_i) \text{ from modified rows } i \text{ and } i+1"
            + (r"\text{; the first bracket is the base transform}" if base is not None
               else r"\text{; here }a_0 = \alpha_0 = 0\text{, so the first bracket is the identity: no base transform}"),
        ))
    steps.append(_step(f"DH table ({to} convention)", dh_table_latex(converted, notation)))
    for i, (A, B) in enumerate(zip(link_transforms(robot), link_transforms(converted)), start=1):
        steps.append(_step(f"A_{i} in both conventions", rf"A_{{{i}}}^{{\mathrm{{{_SHORT[source]}}}}} = {notation.matrix_latex(A)},\quad "
                                                         rf"A_{{{i}}}^{{\mathrm{{{_SHORT[to]}}}}} = {notation.matrix_latex(B)}"))
    if tool is not None:
        steps.append(_step("Fixed tool transform", rf"T_{{\mathrm{{tool}}}} = \mathrm{{Trans}}_{{x,a_{{{n}}}}}\,\mathrm{{Rot}}_{{x,\alpha_{{{n}}}}} = "
                                                   + notation.matrix_latex(tool)
                                                   + rf",\quad T_0^{{{n}}}(\mathrm{{{_SHORT[source]}}}) = T_0^{{{n}}}(\mathrm{{{_SHORT[to]}}})\,T_{{\mathrm{{tool}}}}"))
    if base is not None:
        steps.append(
            _step(
                "Fixed base transform",
                r"T_{\mathrm{base}} = \mathrm{Rot}_{x,\alpha_0}\,\mathrm{Trans}_{x,a_0} = "
                + notation.matrix_latex(base)
                + rf",\quad T_0^{{{n}}}(\mathrm{{{_SHORT[source]}}}) = T_{{\mathrm{{base}}}}\,T_0^{{{n}}}(\mathrm{{{_SHORT[to]}}})",
            )
        )
    if source != to:
        lines = []
        for k in range(1, n + 1):
            lhs = rf"T_0^{{{k}}}(\mathrm{{{_SHORT[source]}}})"
            rhs = (r"T_{\mathrm{base}}\," if base is not None else "") + rf"T_0^{{{k}}}(\mathrm{{{_SHORT[to]}}})"
            if G[k] != sympy.eye(4):
                rhs += r"\," + notation.matrix_latex(G[k])
            lines.append(f"{lhs} &= {rhs}")
        where = "standard frame k sits at the distal end of link k (on axis k+1), modified frame k at its proximal joint (axis k)"
        steps.append(
            _step(
                "Which frame is which",
                r"\begin{aligned}" + r" \\ ".join(lines) + r"\end{aligned}" + rf"\quad\text{{both frames }} k \text{{ ride on link }} k\text{{: {where}}}",
            )
        )
    steps += link_steps
    product = (
        (r"T_{\mathrm{base}}\," if base is not None else "") + rf"T_0^{{{n}}}(\mathrm{{{_SHORT[to]}}})" + (r"\,T_{\mathrm{tool}}" if tool is not None else "")
    )
    how = (
        r"\text{symbolically (expanded, reduced modulo } s^2 + c^2 = 1\text{)}"
        if symbolic_proof
        else r"\text{numerically only (a cell is not a polynomial in sines and cosines)}"
    )
    steps.append(
        _step(
            "The same arm",
            rf"T_0^{{{n}}}(\mathrm{{{_SHORT[source]}}}) - {product} = 0\;{how},\quad "
            rf"\max |\Delta| = {sympy.latex(sympy.Float(error, 3))} \text{{ at {NUMERIC_POINTS} random configurations, every frame}}",
        )
    )
    return steps


def conversion_answer(robot: Robot, to: str) -> dict:
    """The /api/convert answer: {"robot": converted spec, "tool", "base" (Matrix or null), "steps", "same_T"}."""
    conversion = convert_convention(robot, to)
    notation = Notation.of(robot)
    return {
        "robot": conversion.spec,
        "tool": notation.matrix(conversion.tool) if conversion.tool is not None else None,
        "base": notation.matrix(conversion.base) if conversion.base is not None else None,
        "steps": conversion.steps,
        "same_T": conversion.same_T,
    }


def conversion_task(robot: Robot, to: str) -> dict:
    """In a derivation worker: the /api/convert answer; any failure comes back as a ValueError (a 422)."""
    try:
        return conversion_answer(robot, to)
    except ConversionError:
        raise
    except MemoryError:
        raise
    except Exception as error:  # noqa: BLE001 - reported to the client with this message
        raise ValueError(f"the conversion failed: {type(error).__name__}: {error}") from None
