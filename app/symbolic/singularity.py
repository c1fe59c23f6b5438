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

import itertools
import math
import random
import time
from dataclasses import dataclass, field

import numpy as np
import symengine
import sympy

from app.model.robot import Motion, Robot
from app.symbolic.kinematics import ChainKinematics, chain_kinematics, geometric_jacobian
from app.symbolic.notation import Notation
from app.symbolic.simplify import FACTOR_SECONDS_PER_TERM, OutOfTime, TrigMatrix, check_deadline, factor_list_trig
from app.symbolic.user_scale import in_user_scale, typed_numbers

COMPLETE, PARTIAL = "complete", "partial"
MAX_FACTOR_TERMS = 4000  # beyond this many terms sympy's multivariate factor takes minutes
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
    status: str = COMPLETE  # COMPLETE, or PARTIAL when the deadline passed first
    unfinished: list[str] = field(default_factory=list)  # in words, what was not reached
    steps: list[tuple[str, str]] = field(default_factory=list)  # further derivation steps (title, LaTeX)


def nonzero_rows(J: sympy.Matrix) -> list[int]:
    return [i for i in range(J.rows) if any(entry != 0 for entry in J.row(i))]


def _elementary(kind: str, value) -> symengine.DenseMatrix:
    c, s = symengine.cos(value), symengine.sin(value)
    if kind == "Rz":
        rows = [[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]
    elif kind == "Rx":
        rows = [[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1]]
    elif kind == "Tz":
        rows = [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, value], [0, 0, 0, 1]]
    else:
        rows = [[1, 0, 0, value], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]
    return symengine.DenseMatrix(rows)


def _compose(motions: list[Motion], signs: int) -> tuple[list[tuple[list, list]], list[list]]:
    """(axis, point) of each motion and the origin after every fourth one, composing from the identity
    (``signs`` = −1: each motion inverted), in symengine for speed."""
    T = symengine.eye(4)
    twists, origins = [], [[symengine.Integer(0)] * 3]
    for count, motion in enumerate(motions, start=1):
        axis = 0 if motion.axis == "x" else 2
        twists.append(([T[i, axis] for i in range(3)], [T[i, 3] for i in range(3)]))
        if motion.value != 0:
            T = (T * _elementary(motion.kind, symengine.sympify(signs * motion.value))).expand()
        if count % 4 == 0:
            origins.append([T[i, 3] for i in range(3)])
    return twists, origins


def twists_in_frame(robot: Robot, k: int) -> tuple[list[tuple[Motion, list, list]], list[list]]:
    """Every elementary motion with its axis and a point on it, and the origins o_0 … o_n, all in DH frame
    k (symengine expressions).

    Motions after frame k compose forward from it; those before it compose
    backward (each motion inverted, in reverse order): an axis is written with
    the joints between it and frame k only, so q1 and q_n drop out of a middle frame.
    """
    motions = robot.motions_to_frame(robot.dof)
    K = 4 * k
    forward, after = _compose(motions[K:], 1)
    backward, before = _compose(list(reversed(motions[:K])), -1)
    twists = [(motions[K - 1 - i], axis, point) for i, (axis, point) in enumerate(backward)][::-1]
    twists += [(motion, axis, point) for motion, (axis, point) in zip(motions[K:], forward)]
    return twists, before[::-1] + after[1:]


def _size(entries) -> tuple[int, int]:
    """(nonzero entries, terms) of expanded symengine entries: the cost of a determinant grows with both."""
    nonzero = [entry for entry in entries if entry != 0]
    return len(nonzero), sum(len(entry.args) if isinstance(entry, symengine.Add) else 1 for entry in nonzero)


def _columns(moving, count: int, point=None) -> list[list]:
    """J_ω (point None) or J_v about ``point``: column j = Σ rate · (axis or axis × (point − on-axis point))."""
    columns = [[symengine.Integer(0)] * 3 for _ in range(count)]
    for column, rate, axis, at, rotation in moving:
        if point is None:
            if not rotation:
                continue
            v = axis
        elif rotation:
            r = [point[i] - at[i] for i in range(3)]
            v = [axis[1] * r[2] - axis[2] * r[1], axis[2] * r[0] - axis[0] * r[2], axis[0] * r[1] - axis[1] * r[0]]
        else:
            v = axis
        columns[column] = [a + rate * b for a, b in zip(columns[column], v)]
    return [[symengine.expand(e) for e in col] for col in columns]


def cheapest_jacobian(robot: Robot, deadline: float | None = None) -> tuple[sympy.Matrix, int, int]:
    """(J, k, j): J written in DH frame k about the origin o_j, the pair with the fewest nonzero entries
    and terms.  det J is the same in every frame (both blocks turn by R with det R = 1) and about every
    point (v → v + ω × r is block-triangular with identity blocks).  Built in symengine (fast expansion).

    >>> from app.model import load_robot
    >>> J, k, j = cheapest_jacobian(load_robot("puma560"))
    >>> (k, j), sorted({str(s) for s in J.free_symbols})
    ((3, 4), ['q2', 'q3', 'q4', 'q5'])
    """
    q = robot.joint_variables
    rates = []  # per motion: (column, ∂value/∂q_column) where nonzero
    for motion in robot.motions_to_frame(robot.dof):
        derivatives = [(column, sympy.diff(motion.value, v)) for column, v in enumerate(q) if motion.value.has(v)]
        rates.append([(column, symengine.sympify(rate)) for column, rate in derivatives if rate != 0])
    best = None
    for k in range(robot.dof + 1):
        twists, origins = twists_in_frame(robot, k)
        moving = [(column, rate, axis, point, motion.is_rotation)
                  for (motion, axis, point), motion_rates in zip(twists, rates) for column, rate in motion_rates]
        angular = _columns(moving, len(q))
        angular_size = _size([e for col in angular for e in col])
        for j, point in enumerate(origins):
            linear = _columns(moving, len(q), point)
            size = _size([e for col in linear for e in col])
            key = (size[0] + angular_size[0], size[1] + angular_size[1])
            if best is None or key < best[0]:
                best = (key, k, j, linear, angular)
            check_deadline(deadline)
    _, k, j, linear, angular = best
    names = {s.name: s for s in robot.symbols()}
    entries = [[_to_sympy(col[i], names) for col in linear] for i in range(3)]
    entries += [[_to_sympy(col[i], names) for col in angular] for i in range(3)]
    return sympy.Matrix(entries), k, j


def _to_sympy(expr, names: dict[str, sympy.Symbol]) -> sympy.Expr:
    value = sympy.sympify(expr)
    return value.xreplace({s: names[s.name] for s in value.free_symbols if s.name in names})


def diagonal_blocks(matrix: sympy.Matrix) -> list[tuple[tuple[int, ...], tuple[int, ...]]] | None:
    """Split a square matrix into the diagonal blocks of a block-triangular form: [(rows, columns)],
    det = ± Π det(block).  None when a set of rows vanishes on too many columns (det ≡ 0)."""
    rows, columns = tuple(range(matrix.rows)), tuple(range(matrix.cols))
    return _split(matrix, rows, columns)


def _split(matrix, rows, columns):
    for size in range(1, len(columns)):
        for subset in itertools.combinations(columns, size):
            others = [c for c in columns if c not in subset]
            inside = tuple(r for r in rows if all(matrix[r, c] == 0 for c in others))
            if len(inside) > size:
                return None  # more rows than columns in a block: those rows are dependent
            if len(inside) == size:
                rest_rows = tuple(r for r in rows if r not in inside)
                first, second = _split(matrix, inside, subset), _split(matrix, rest_rows, tuple(others))
                return None if first is None or second is None else first + second
    return [(rows, columns)]


def _block_name(rows: tuple[int, ...], columns: tuple[int, ...]) -> str:
    return ("rows " + ", ".join(ROW_NAMES[r] for r in rows) + " × joints " + ", ".join(str(c + 1) for c in columns))


def _factor_block(matrix: TrigMatrix, rows, columns, deadline, label: str, unfinished: list[str]):
    """(det polynomial or None, constant, [(factor, power)]) of one block, as far as the deadline allows."""
    try:
        det = matrix.minor(tuple(rows), tuple(columns), deadline)
    except OutOfTime:
        unfinished.append(f"{label}: its determinant was not reached within the time limit")
        return None, sympy.Integer(1), []
    terms = matrix.terms(det)
    if terms > MAX_FACTOR_TERMS or (deadline is not None and time.monotonic() + terms * FACTOR_SECONDS_PER_TERM > deadline):
        unfinished.append(f"{label}: its determinant has {terms} terms, not factored within the time limit")
        return det, sympy.Integer(1), [(matrix.to_expr(det), 1)] if det else []
    if not det:
        return det, sympy.Integer(0), []
    try:
        constant, items = matrix.factor(det, deadline)
    except OutOfTime:
        unfinished.append(f"{label}: its determinant was not factored within the time limit")
        return det, sympy.Integer(1), [(matrix.to_expr(det), 1)]
    return det, constant, items


def jacobian_singularity(robot: Robot, kinematics: ChainKinematics | None = None, J: sympy.Matrix | None = None,
                         deadline: float | None = None) -> SingularityResult:
    """det J (or of the square part carrying the motion), factored, with the singular conditions.

    ``deadline`` (a ``time.monotonic()`` value) bounds the work: what is reached by then is returned
    with ``status`` PARTIAL and the rest described in ``unfinished``; never raises for lack of time."""
    kinematics = kinematics or chain_kinematics(robot)
    J = geometric_jacobian(robot, kinematics) if J is None else J
    n = robot.dof
    q = robot.joint_variables
    rows = nonzero_rows(J)
    reference = f"o_{{{n}}}"
    position_rows = [r for r in rows if r < 3]
    frame = "\\text{J in the base frame}"
    if len(rows) > n and len(position_rows) == n:
        square = J.extract(position_rows, list(range(n)))
        method = "\\text{the position rows } J_v \\text{ (the arm's translational part)}"
    elif len(rows) == 6:
        square = J
        try:  # rank and det J do not depend on the frame or the point: take the cheapest
            square, k, j = cheapest_jacobian(robot, deadline)
            reference = f"o_{{{j}}}"
            frame = f"\\text{{J written in frame }} {k} \\text{{ about the origin }} o_{{{j}}}"
        except OutOfTime:
            pass
        method = frame + "\\text{ (the frame and the point do not change } \\det J)"
    else:
        square = J.extract(rows, list(range(n)))
        method = "\\text{rows } " + ", ".join(ROW_NAMES[r] for r in rows) + " \\text{ of J (the others are identically zero)}"
        frame = "\\text{J's rows } " + ", ".join(ROW_NAMES[r] for r in rows)
    try:
        check_deadline(deadline)
        matrix = TrigMatrix(square, q)
    except ValueError:
        matrix = None
    except OutOfTime:
        return _unreached(square, method, reference)
    if square.rows == square.cols:
        blocks = (diagonal_blocks(square) if square.rows > 3 else None) or [(tuple(range(square.rows)), tuple(range(square.cols)))]
        if len(blocks) > 1:
            method += ("\\text{; it is block-triangular, so }\\det J = "
                       + " \\cdot ".join(f"\\det J_{{{i + 1}{i + 1}}}" for i in range(len(blocks))))
        return _square_result(robot, kinematics, matrix, square, blocks, method, reference, deadline)
    return _rank_result(robot, kinematics, matrix, square, frame, reference, deadline)


def _unreached(square, method, reference) -> SingularityResult:
    note = f"det J: the {square.rows}×{square.cols} part of J was not expanded within the time limit"
    return SingularityResult(sympy.Symbol("det_J"), [], [], sympy.Integer(1), method, square, reference,
                             status=PARTIAL, unfinished=[note])


def _square_result(robot, kinematics, matrix, square, blocks, method, reference, deadline) -> SingularityResult:
    q = robot.joint_variables
    unfinished: list[str] = []
    if matrix is None and deadline is not None:  # not a trig polynomial (θ = sqrt(q1)): sympy's det has no bound
        unfinished.append("det J: the entries are not polynomials in cos/sin of the joint angles; not expanded")
        parts = []
    elif matrix is None:
        determinant = sympy.factor(square.det(method="berkowitz"))
        constant, items = factor_list_trig(determinant)
        parts = [(determinant, constant, items)]
    else:
        parts = []
        for index, (rows, columns) in enumerate(blocks):
            label = f"block {index + 1} ({_block_name(rows, columns)})" if len(blocks) > 1 else "det J"
            parts.append(_factor_block(matrix, rows, columns, deadline, label, unfinished))
        # the sign of the block permutation does not matter for the zero set; keep det's value exact
        sign = _permutation_sign([c for _, columns in blocks for c in columns], [r for rows, _ in blocks for r in rows])
        parts[0] = (parts[0][0], parts[0][1] * sign, parts[0][2])
    if not parts or any(det is None for det, _, _ in parts):  # a block not reached: det J stays a name
        determinant = sympy.Symbol("det_J")
    constant, powers = sympy.Integer(1), {}
    for _, block_constant, items in parts:
        constant *= block_constant
        for factor, exponent in items:
            if factor.free_symbols & set(q):
                powers[factor] = powers.get(factor, 0) + exponent
            else:
                constant *= factor**exponent
    factors, multiplicities = list(powers), list(powers.values())
    scaled = [in_user_scale(f, typed_numbers(robot)) for f in factors]  # 0.4318 c2 + …, not 4318 c2 + …
    factors = [f for _, f in scaled]
    constant /= sympy.Mul(*(scale**power for (scale, _), power in zip(scaled, multiplicities)))
    if parts and all(det is not None for det, _, _ in parts):
        determinant = constant * sympy.Mul(*(f**e for f, e in zip(factors, multiplicities)))
    result = SingularityResult(determinant, factors, multiplicities, constant, method, square, reference)
    result.conditions = [describe_factor(robot, kinematics, factor) for factor in factors]
    if unfinished:
        result.status, result.unfinished = PARTIAL, unfinished
    return result


def _rank_result(robot, kinematics, matrix, square, frame, reference, deadline) -> SingularityResult:
    """J not square (m task rows, n joints): rank J < min(m, n) exactly where all its maximal minors vanish.
    With n > m each minor is det J of the arm with the other joints locked; with n < m each is a choice
    of n rows.  The factors they all share are singular sets, and so are the places where single-joint
    factors of different minors vanish together and take every minor with them."""
    m, n = square.shape
    size = min(m, n)
    q = robot.joint_variables
    unfinished: list[str] = []
    if n > m:
        subsets = [(tuple(range(m)), columns) for columns in itertools.combinations(range(n), m)]
    else:
        subsets = [(chosen, tuple(range(n))) for chosen in itertools.combinations(range(m), n)]
    minors = []  # (name, constant, items, polynomials or None)
    for chosen_rows, columns in subsets:
        if n > m:
            locked = [c + 1 for c in range(n) if c not in columns]
            name = ",".join(map(str, locked))
            label = "the minor without joint" + ("s " if len(locked) > 1 else " ") + ", ".join(map(str, locked))
        else:
            name = ",".join(ROW_NAMES[r] for r in chosen_rows)
            label = "the minor of rows " + ", ".join(ROW_NAMES[r].replace("\\omega", "ω") for r in chosen_rows)
        if matrix is None:
            unfinished.append(f"{label}: not a trig polynomial, not expanded")
            continue
        sub = square.extract(list(chosen_rows), list(columns))
        blocks = (diagonal_blocks(sub) if size > 3 else None) or [(tuple(range(size)), tuple(range(size)))]
        constant, items, polys = sympy.Integer(1), {}, []
        for block_rows, block_columns in blocks:
            det, block_constant, block_items = _factor_block(
                matrix, tuple(chosen_rows[r] for r in block_rows), tuple(columns[c] for c in block_columns), deadline, label, unfinished)
            constant, polys = constant * block_constant, polys + [det]
            for f, e in block_items:
                items[f] = items.get(f, 0) + e
        minors.append((name, constant, list(items.items()), None if any(p is None for p in polys) else polys))
        if deadline is not None and time.monotonic() > deadline:
            break
    done = [entry for entry in minors if entry[3] is not None]
    if len(done) < len(subsets):
        unfinished.append(f"{len(done)} of the {len(subsets)} minors reached within the time limit")
    nonzero = [entry for entry in done if entry[1] != 0]
    shared = list(dict.fromkeys(f for f, _ in nonzero[0][2] if f.free_symbols & set(q)
                                and all(f in dict(e[2]) for e in nonzero[1:]))) if nonzero else []
    shown = {f: in_user_scale(f, typed_numbers(robot))[1] for f in shared}
    conditions = [describe_factor(robot, kinematics, shown[f]) for f in shared]
    factors = [shown[f] for f in shared]
    if len(done) == len(subsets) and nonzero:
        for together in _vanishing_together(robot, square, [e[2] for e in nonzero], shared, deadline, unfinished):
            together = [in_user_scale(f, typed_numbers(robot))[1] for f in together]
            expression = sympy.sqrt(sympy.Add(*(f**2 for f in together)))
            factors.append(expression)
            conditions.append(_describe_together(robot, kinematics, together))
    notation = Notation.of(robot)
    lines = []
    for name, constant, items, polys in minors:
        value = constant * sympy.Mul(*(f**e for f, e in items)) if polys is not None else None
        lines.append(f"M_{{\\hat{{{name}}}}} &= " + (notation.latex(value) if value is not None else "\\text{not reached}")
                     if n > m else f"M_{{{name}}} &= " + (notation.latex(value) if value is not None else "\\text{not reached}"))
    what = ("each is }\\det J\\text{ of the arm with the other joint(s) locked" if n > m
            else f"each takes {n} of the {m} rows")
    method = (frame + f"\\text{{: J is {m}×{n}, so rank J < {size} exactly where all {len(subsets)} of its {size}×{size} minors vanish; "
              + what + "}")
    title = (f"The {size}×{size} minors (a hat marks the locked joints)" if n > m else f"The {size}×{size} minors (by their rows)")
    steps = [(title, "\\begin{aligned}" + " \\\\ ".join(lines) + "\\end{aligned}")]
    if not factors and nonzero and not unfinished:
        steps.append(("Where the minors vanish together", "\\text{no factor is shared by every minor and no set of single-joint "
                      "conditions makes them all vanish (isolated configurations where they vanish together are not searched)}"))
    if shared:
        steps.append(("Factors every minor shares", ", ".join(notation.latex(shown[f]) for f in shared)))
    determinant = sympy.Mul(*shown.values()) if shared else sympy.Integer(1 if nonzero else 0)
    result = SingularityResult(determinant, factors, [1] * len(factors), sympy.Integer(1), method, square, reference,
                               conditions, steps=steps)
    if unfinished:
        result.status, result.unfinished = PARTIAL, unfinished
    return result


def _vanishing_together(robot, square, minor_items, shared, deadline: float | None = None, unfinished: list[str] | None = None,
                        size_limit: int = 3) -> list[list[sympy.Expr]]:
    """Sets of single-joint factors (s2, c3 …) whose zeros, taken together, make every minor vanish
    (checked at random values of the other joints); the smallest such sets only, those tried by ``deadline``."""
    q = robot.joint_variables
    candidates = []
    for items in minor_items:
        for f, _ in items:
            variables = [v for v in q if v in f.free_symbols]
            if len(variables) == 1 and f not in shared and f not in candidates and not (f.free_symbols - set(q)):
                candidates.append(f)
    for joint in robot.joints:  # the book's own conditions, s_k = 0 and c_k = 0, where no minor factors into them
        if joint.type == "R":
            candidates += [f for f in (sympy.sin(joint.variable), sympy.cos(joint.variable)) if f not in shared and f not in candidates]
    parameters = _numeric_parameters(robot)
    entries = sympy.lambdify(q, [e.subs(parameters) for e in square], modules="math")
    m, n = square.shape
    rng = random.Random(5)
    found: list[list[sympy.Expr]] = []
    variable_of = {f: next(v for v in q if v in f.free_symbols) for f in candidates}
    roots = {f: _solutions(f, variable_of[f], (-math.pi, math.pi)) for f in candidates}  # once each, not per combination
    for size in range(2, size_limit + 1):
        for together in itertools.combinations(candidates, size):
            if deadline is not None and time.monotonic() > deadline:
                if unfinished is not None:
                    unfinished.append("sets of single-joint conditions vanishing together: not all tried within the time limit")
                return found
            variables = [variable_of[f] for f in together]
            if len(set(variables)) < size or any(set(prior) <= set(together) for prior in found):
                continue
            choices = [roots[f] for f in together]
            if not all(choices):
                continue
            if all(_rank_drops(entries, q, dict(zip(variables, map(float, values))), m, n, rng)
                   for values in itertools.product(*choices)):
                found.append(list(together))
    return found


def _rank_drops(entries, q, fixed: dict, m: int, n: int, rng: random.Random) -> bool:
    for _ in range(3):
        values = [fixed.get(v, rng.uniform(-math.pi, math.pi)) for v in q]
        try:
            J = np.array(entries(*values), dtype=float).reshape(m, n)
        except (ValueError, ZeroDivisionError, OverflowError, TypeError):
            return False
        singular = np.linalg.svd(J, compute_uv=False)
        if singular[-1] > 1e-9 * max(1.0, singular[0]):
            return False
    return True


def _describe_together(robot: Robot, kinematics: ChainKinematics, together: list[sympy.Expr]) -> dict:
    notation = Notation.of(robot)
    latex = ",\\; ".join(notation.latex(f) + " = 0" for f in together) + " \\text{ together}"
    parameters = _numeric_parameters(robot)
    rng = random.Random(3)
    config = {joint.variable: rng.uniform(*joint.limits) for joint in robot.joints}
    generic_config = dict(config)
    for f in together:
        variable = next(v for v in robot.joint_variables if v in f.free_symbols)
        solutions = _solutions(f, variable, (-math.pi, math.pi))
        config[variable] = float(solutions[0]) if solutions else config[variable]
    geometry = _geometry_function(robot, kinematics, parameters)
    generic_facts = set(_geometric_facts(robot, geometry(generic_config)))
    new = [fact for fact in _geometric_facts(robot, geometry(config)) if fact not in generic_facts]
    description = new[0][1] if new else "rank J drops where these factors vanish together: some end-effector velocities cannot be produced"
    return {"latex": latex, "description": description}


def _permutation_sign(columns: list[int], rows: list[int]) -> int:
    def sign(order):
        inversions = sum(1 for a, b in itertools.combinations(order, 2) if a > b)
        return -1 if inversions % 2 else 1
    return sign(columns) * sign(rows)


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
            if limits[0] - 1e-3 <= value + shift * math.pi <= limits[1] + 1e-3 and _vanishes_at(factor, variable, candidate):
                extended.add(candidate)
    return sorted(extended, key=float)


def _vanishes_at(factor: sympy.Expr, variable: sympy.Symbol, value: sympy.Expr) -> bool:
    """factor(value) = 0, decided at 60 digits: simplify() on a quartic's nested radicals can take minutes, and a
    shift by π either keeps a zero (the residual ~1e-60) or leaves a value of the coefficients' size.

    >>> q = sympy.Symbol("q")
    >>> _vanishes_at(sympy.sin(q) - sympy.cos(q), q, 5 * sympy.pi / 4), _vanishes_at(sympy.sin(q) - sympy.cos(q), q, 3 * sympy.pi / 4)
    (True, False)
    """
    return abs(sympy.N(factor.subs(variable, value), 60)) < sympy.Float(10) ** -40


def describe_factor(robot: Robot, kinematics: ChainKinematics, factor: sympy.Expr) -> dict:
    """{"latex", "description"} of the singular condition factor = 0."""
    notation = Notation.of(robot)
    variables = [q for q in robot.joint_variables if q in factor.free_symbols]
    latex = notation.latex(factor) + " = 0"
    if len(variables) == 1:
        joint = robot.joints[robot.joint_variables.index(variables[0])]
        solutions = _solutions(factor, variables[0], joint.limits)
        ratio = _typed_ratio(factor, variables[0], notation)
        if solutions and factor != variables[0]:
            latex += r" \;\Leftrightarrow\; " + ", ".join(f"{notation.latex(variables[0])} = {notation.latex(s, ratio)}" for s in solutions)
    description = _geometric_meaning(robot, kinematics, factor, variables)
    return {"latex": latex, "description": description}


def _typed_ratio(factor: sympy.Expr, variable: sympy.Symbol, notation: Notation) -> dict[sympy.Expr, str]:
    """For a·sin q + b·cos q (a, b numbers), whose zeros are q = −atan(b/a) + kπ: atan(|b/a|) shown as the ratio
    of the two numbers as the user sees them, atan(0.4318 / 0.0203), not atan(4318/203)."""
    a, b = factor.coeff(sympy.sin(variable)), factor.coeff(sympy.cos(variable))
    if not (a.is_Rational and b.is_Rational and a != 0 and b != 0) or sympy.expand(factor - a * sympy.sin(variable) - b * sympy.cos(variable)) != 0:
        return {}
    return {sympy.atan(abs(b / a)): rf"\operatorname{{atan}}{{\left({notation.latex(abs(b))} / {notation.latex(abs(a))} \right)}}"}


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
    if new:
        return new[0][1] + suffix
    return (_coupled_wrist(robot, geometry(generic_config), variables) or generic) + suffix


def _coupled_wrist(robot: Robot, geometry: tuple[list, np.ndarray], variables: list[sympy.Symbol]) -> str | None:
    """Why a 6-axis arm's factor mixes arm and wrist joints: its last three axes do not meet in one point (an offset or
    60° wrist, as on Kinova's arms), so det J does not split into an arm factor and a wrist factor (Spong's
    decoupling, det J = det J₁₁ det J₂₂, needs a spherical wrist)."""
    axes, _ = geometry
    if robot.dof != 6 or any(t != "R" for _, t, _, _ in axes[-3:]) or _axes_meet(axes[-3:]):
        return None
    joints = {robot.joint_variables.index(v) + 1 for v in variables}
    if not (joints & {1, 2, 3} and joints & {4, 5, 6}):
        return None
    names = ", ".join(f"q{j}" for j in sorted(joints))
    return (f"coupled arm and wrist singularity: axes 4, 5 and 6 do not meet in one point, so the wrist does not decouple "
            f"from the arm and rank J drops where this one factor of {names} vanishes; some end-effector velocities "
            f"cannot be produced")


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
                facts.append(
                    (
                        ("parallel", ia, ib),
                        f"the axis of prismatic joint {prismatic} is parallel to the axis of joint {revolute}: their motions no longer span independent directions",
                    )
                )
    revolute = [(i, u, p) for i, t, u, p in axes if t == "R"]
    for start in range(len(revolute)):  # four or more parallel revolute axes move the tool in one plane only
        group = [i for i, u, _ in revolute if parallel(u, revolute[start][1])]
        if len(group) >= 4 and group[0] == revolute[start][0]:
            kind = "wrist singularity" if len(set(group) & set(i for i, _, _ in revolute[-3:])) >= 2 else "singularity"
            names = ", ".join(map(str, group[:-1])) + f" and {group[-1]}"
            facts.append(
                (
                    ("parallel-group", tuple(group)),
                    f"{kind}: axes {names} are parallel; together they only move the tool in one plane (three independent motions for {len(group)} joints)",
                )
            )
    if len(revolute) >= 2 and not parallel(revolute[0][1], revolute[1][1]):
        (ia, ua, pa), (ib, ub, _) = revolute[0], revolute[1]
        normal = np.cross(ua, ub) / np.linalg.norm(np.cross(ua, ub))
        points = [(reference_name, reference)]
        for (i, u, p), (j, v, r) in zip(revolute[2:], revolute[3:]):
            w = np.cross(u, v)
            if np.linalg.norm(w) > 1e-6 and abs(np.dot(r - p, w)) / np.linalg.norm(w) < tolerance:  # the axes meet
                t = np.linalg.lstsq(np.column_stack([u, -v]), r - p, rcond=None)[0]
                points.append((f"the point where axes {i} and {j} meet", p + t[0] * u))
        for name, point in points:
            if abs(np.dot(point - pa, normal)) < tolerance and np.linalg.norm(np.cross(ua, point - pa)) > tolerance:
                facts.append(
                    (
                        ("coplanar", ia, ib, name),
                        f"shoulder singularity: {name} lies in the plane through axis {ia} parallel to axis {ib}; joint {ia} moves it only along the direction joints {ib} and beyond also produce",
                    )
                )
    arm = axes[:-3] if wrist_centre is not None else axes
    for index, joint_type, axis, point in arm:
        if joint_type == "R" and np.linalg.norm(np.cross(axis, reference - point)) < tolerance:
            if not any(t == "R" for _, t, _, _ in axes[: index - 1]):
                facts.append(
                    (
                        ("on-axis", index),
                        f"shoulder singularity: {reference_name} lies on the axis of joint {index} (the z{index - 1} axis); rotating joint {index} does not move it",
                    )
                )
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
                if min(np.linalg.norm(d1), np.linalg.norm(d2)) > tolerance and np.linalg.norm(np.cross(d1, d2)) < tolerance * (
                    np.linalg.norm(d1) + np.linalg.norm(d2)
                ):
                    facts.append(
                        (
                            ("stretched", ia, ib),
                            f"elbow singularity: the links between joints {ia} and {ib} and beyond are fully stretched or folded back (the boundary of the workspace)",
                        )
                    )
                    break
    facts += _meeting_point_in_parallel_plane(axes, tolerance)
    priority = {"aligned": 0, "parallel-group": 1, "on-axis": 2, "stretched": 3, "parallel": 4, "coplanar": 5, "in-plane": 6}
    return sorted(facts, key=lambda fact: priority[fact[0][0]])


def _meeting_point_in_parallel_plane(axes: list, tolerance: float) -> list[tuple[tuple, str]]:
    """Two parallel revolute axes a, b (not one line) whose plane holds the point where other axes meet (the Panda's
    shoulder, axes 1, 2, 3, in the plane of axes 4 and 6 when s5 = 0): rotations about a, b and about the axes
    through that point then share one plane's worth of motions, and rank J drops."""
    revolute = [(i, u, p) for i, t, u, p in axes if t == "R"]
    points: list[tuple[set[int], np.ndarray]] = []  # each point where two or more axes meet, with all the axes through it
    for (i, u, p), (j, v, r) in itertools.combinations(revolute, 2):
        w = np.cross(u, v)
        if np.linalg.norm(w) < 1e-6 or abs(np.dot(r - p, w)) / np.linalg.norm(w) > tolerance:
            continue
        t = np.linalg.lstsq(np.column_stack([u, -v]), r - p, rcond=None)[0]
        point = p + t[0] * u
        same = next((group for group, other in points if np.linalg.norm(other - point) < tolerance), None)
        if same is None:
            points.append(({i, j}, point))
        else:
            same |= {i, j}
    facts = []
    for (a, ua, pa), (b, ub, pb) in itertools.combinations(revolute, 2):
        normal = np.cross(ua, pb - pa)
        if np.linalg.norm(np.cross(ua, ub)) > 1e-6 or np.linalg.norm(normal) < tolerance:
            continue  # not parallel, or one line (named as aligned)
        normal /= np.linalg.norm(normal)
        for group, point in points:
            if not group & {a, b} and abs(np.dot(point - pa, normal)) < tolerance:
                names = ", ".join(map(str, sorted(group)[:-1])) + f" and {sorted(group)[-1]}"
                facts.append(
                    (
                        ("in-plane", a, b, tuple(sorted(group))),
                        f"singularity: axes {a} and {b} are parallel and their plane holds the point where axes {names} "
                        f"meet; some end-effector velocities cannot be produced",
                    )
                )
    return facts


def _driven_motion(robot: Robot, joint) -> int:
    """Offset, within the joint's four motions, of the motion its variable drives (θ or d)."""
    kinds = [m.kind for m in joint.row.motions(robot.convention)]
    return kinds.index("Rz" if joint.type == "R" else "Tz")


def _axes_meet(axes: list) -> bool:
    """Do the three (R) axes pass through one point (a spherical wrist)?"""
    (_, _, u1, p1), (_, _, u2, p2), (_, _, u3, p3) = axes
    centre = p2
    return all(np.linalg.norm(np.cross(u, centre - p)) < 1e-9 * (1 + np.linalg.norm(centre)) for u, p in ((u1, p1), (u3, p3)))
