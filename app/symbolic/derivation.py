"""Whole derivations with their steps, in the shapes of docs/contract.md (/api/kinematics, /api/dynamics).

Steps come in the order a student writes them: the table, each A_i, the
products T_0^i, the entries of T_0^n, the Jacobian column by column, det J and
its factors; then J_vc and J_ω of each body, D, every c_ijk from its formula,
C, V, φ and τ.

Each derivation runs in stages (:data:`STAGES`): A_i, T_0^n and J first, then
the singularity analysis under its own budget; D, then c_ijk, C, φ and τ.
Each stage gives its part of the answer (JSON, with its steps) and the sympy
state the next stage needs, so a worker pool can run them one by one and send
each part as it finishes; :func:`assemble` makes the answer from the parts
that exist, saying which did not finish (docs/contract.md, "Staged answers").

>>> from app.model import load_robot
>>> result = derive_kinematics(load_robot("planar-2r"))
>>> result["T"]["entries"][0][3]
'l1*cos(q1) + l2*cos(q1 + q2)'
>>> [f["latex"] for f in result["singularity"]["factors"]]
['s_{2}']
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import sympy

from app.model.robot import STANDARD, Robot
from app.symbolic.dynamics import (
    acceleration_symbols,
    body_jacobians,
    christoffel_symbols,
    coriolis_matrix,
    gravity_vector,
    inertia_matrix,
    joint_torques,
    mass_symbols,
    potential_energy,
    velocity_symbols,
)
from app.symbolic.kinematics import chain_kinematics, geometric_jacobian, link_transforms
from app.symbolic.notation import Notation, text_latex
from app.symbolic.simplify import sum_of_angles
from app.symbolic.singularity import jacobian_singularity

COMPLETE, PARTIAL, UNFINISHED, RUNNING = "complete", "partial", "unfinished", "running"
ENTRY_NAMES = [["r_{11}", "r_{12}", "r_{13}", "d_x"], ["r_{21}", "r_{22}", "r_{23}", "d_y"], ["r_{31}", "r_{32}", "r_{33}", "d_z"]]


def _step(title: str, latex: str) -> dict:
    return {"title": title, "latex": latex}


def dh_table_latex(robot: Robot, notation: Notation) -> str:
    """The DH table as a LaTeX array, joint variables starred as in the book."""
    if robot.convention == STANDARD:
        header = r"i & a_i & \alpha_i & d_i & \theta_i"
    else:
        header = r"i & a_{i-1} & \alpha_{i-1} & d_i & \theta_i"
    rows = []
    for joint in robot.joints:
        cells = []
        for key in ("a", "alpha", "d", "theta"):
            value = getattr(joint.row, key)
            text = notation.latex(value)
            if value.free_symbols & set(robot.joint_variables):
                text += "^{*}"
            cells.append(text)
        rows.append(f"{joint.index} & " + " & ".join(cells))
    return r"\begin{array}{c|cccc}" + header + r" \\ \hline " + r" \\ ".join(rows) + r"\end{array}"


def _is_uncoupled(robot: Robot) -> bool:
    """Each row uses only its own joint variable, with unit rate, and only in its driven cell."""
    for joint in robot.joints:
        driven = "theta" if joint.type == "R" else "d"
        for key in ("a", "alpha", "d", "theta"):
            cell = getattr(joint.row, key)
            used = cell.free_symbols & set(robot.joint_variables)
            if key == driven:
                if used != {joint.variable} or sympy.diff(cell, joint.variable) != 1:
                    return False
            elif used:
                return False
    return True


def kinematics_stage(robot: Robot, state=None, deadline=None) -> tuple[dict, tuple]:
    """Stage 1 of /api/kinematics: the table, A_i, T_0^i, the entries of T_0^n and J, with their steps."""
    notation = Notation.of(robot)
    n = robot.dof
    steps = [_step(f"DH table ({robot.convention} convention)", dh_table_latex(robot, notation))]
    if robot.convention == STANDARD:
        formula = r"A_i = \mathrm{Rot}_{z,\theta_i}\,\mathrm{Trans}_{z,d_i}\,\mathrm{Trans}_{x,a_i}\,\mathrm{Rot}_{x,\alpha_i}"
    else:
        formula = r"A_i = \mathrm{Rot}_{x,\alpha_{i-1}}\,\mathrm{Trans}_{x,a_{i-1}}\,\mathrm{Rot}_{z,\theta_i}\,\mathrm{Trans}_{z,d_i}"
    steps.append(_step("Each row gives a homogeneous transform", formula))
    A = link_transforms(robot)
    for i, A_i in enumerate(A, start=1):
        steps.append(_step(f"A_{i}", f"A_{{{i}}} = " + notation.matrix_latex(A_i)))

    kinematics = chain_kinematics(robot)
    frames = [frame.applyfunc(sum_of_angles) for frame in kinematics.frames]
    for i in range(2, n + 1):
        product = r" ".join(f"A_{{{k}}}" for k in range(1, i + 1))
        steps.append(_step(f"T_0^{i}", f"T_0^{{{i}}} = {product} = " + notation.matrix_latex(frames[i - 1])))
    T = frames[-1]
    entries = r" \\ ".join(
        f"{ENTRY_NAMES[r][c]} &= {notation.latex(T[r, c])}" for r in range(3) for c in range(4)
    )
    steps.append(_step(f"Entries of T_0^{n}", r"\begin{aligned}" + entries + r"\end{aligned}"))

    J = geometric_jacobian(robot, kinematics)
    steps += _jacobian_steps(robot, kinematics, frames, J, notation)
    fields = {
        "joint_variables": [q.name for q in robot.joint_variables],
        "A": [notation.matrix(A_i) for A_i in A],
        "T": notation.matrix(T),
        "jacobian": notation.matrix(J),
    }
    return _part(fields, steps), (kinematics, J)


def singularity_stage(robot: Robot, state: tuple, deadline: float | None = None) -> tuple[dict, None]:
    """Stage 2 of /api/kinematics: det J, its factors and the singular configurations, until ``deadline``
    (a ``time.monotonic()`` value) when the analysis can stop early and say what it did not reach."""
    kinematics, J = state
    notation = Notation.of(robot)
    singularity = jacobian_singularity(robot, kinematics, J, deadline=deadline)
    fields = {"singularity": {
        "expression": notation.expression(singularity.determinant),
        "factors": [notation.expression(f) for f in singularity.factors],
        "conditions": singularity.conditions,
    }}
    return _part(fields, _singularity_steps(singularity, notation), singularity.status, singularity.unfinished), None


def _jacobian_steps(robot: Robot, kinematics, frames, J: sympy.Matrix, notation: Notation) -> list[dict]:
    n = robot.dof
    standard = robot.convention == STANDARD
    steps = []
    if _is_uncoupled(robot):
        steps.append(_step(
            "Geometric Jacobian, column by column",
            r"J_i = \begin{bmatrix} z_{k} \times (o_{" + str(n) + r"} - o_{k}) \\ z_{k} \end{bmatrix}"
            r"\text{ (revolute)},\quad J_i = \begin{bmatrix} z_{k} \\ 0 \end{bmatrix}\text{ (prismatic)},\quad "
            + (r"k = i - 1" if standard else r"k = i \text{ (modified DH: joint } i \text{ turns about } z_i)"),
        ))
        for joint in robot.joints:
            k = joint.index - 1 if standard else joint.index
            twist = kinematics.twists[4 * (joint.index - 1) + (0 if standard else 2) + (0 if joint.type == "R" else 1)]
            z = twist.axis.applyfunc(sum_of_angles)
            o = frames[k - 1][:3, 3] if k > 0 else sympy.zeros(3, 1)  # the frames are in sum-of-angles form already
            column = J[:, joint.index - 1]
            if joint.type == "R":
                formula = rf"z_{{{k}}} \times (o_{{{n}}} - o_{{{k}}})"
            else:
                formula = rf"z_{{{k}}}"
            steps.append(_step(
                f"Column {joint.index} ({'revolute' if joint.type == 'R' else 'prismatic'})",
                rf"z_{{{k}}} = {notation.matrix_latex(z)},\; o_{{{k}}} = {notation.matrix_latex(o)},\; "
                rf"J_{{{joint.index}}} = \begin{{bmatrix}} {formula} \\ {f'z_{{{k}}}' if joint.type == 'R' else '0'} \end{{bmatrix}} = "
                + notation.matrix_latex(column),
            ))
    else:
        steps.append(_step(
            "Geometric Jacobian by differentiation (coupled drive)",
            r"J_v = \frac{\partial o_{" + str(n) + r"}}{\partial q},\quad "
            r"J_\omega = \sum_i \frac{\partial \theta_i}{\partial q}\, z_{i-1}"
            r"\text{: a DH angle that depends on several motor variables spreads over their columns}",
        ))
    steps.append(_step(f"J (6×{n}, base frame, [v; ω])", "J = " + notation.matrix_latex(J)))
    return steps


def _singularity_steps(singularity, notation: Notation) -> list[dict]:
    steps = [_step("Square part of J used for the determinant", singularity.method)]
    steps += [_step(title, latex) for title, latex in singularity.steps]  # the analysis's own (minors of a redundant arm, …)
    steps.append(_step("Determinant", r"\det = " + notation.latex(singularity.determinant)))
    parts = [notation.latex(singularity.constant)] if singularity.constant != 1 else []
    for factor, power in zip(singularity.factors, singularity.multiplicities):
        text = rf"\left({notation.latex(factor)}\right)" if factor.is_Add or (power > 1 and not factor.is_Symbol) else notation.latex(factor)
        parts.append(f"{text}^{{{power}}}" if power > 1 else text)
    factored = r" \cdot ".join(parts)
    steps.append(_step("Factored", r"\det = " + (factored or "1")))
    if singularity.conditions:
        lines = r" \\ ".join(rf"{c['latex']} & {text_latex(c['description'])}" for c in singularity.conditions)
        steps.append(_step("Singular configurations", r"\begin{array}{ll}" + lines + r"\end{array}"))
    else:
        steps.append(_step("Singular configurations", r"\text{none: the determinant never vanishes}"))
    return steps


def inertia_stage(robot: Robot, state=None, deadline=None) -> tuple[dict, tuple]:
    """Stage 1 of /api/dynamics: J_vc and J_ω of every body and the inertia matrix D(q) (Spong eq. 7.57)."""
    if not robot.has_dynamics:
        raise ValueError("this robot has no links (masses and inertias), so it has no dynamics")
    notation = Notation.of(robot)
    n = robot.dof
    steps = []
    bodies = body_jacobians(robot)
    for body in bodies:
        if body.mass == 0 and body.inertia.is_zero_matrix:
            continue
        name = body.label.replace("link ", "")
        sub = name if name.isdigit() else r"\mathrm{" + name.replace(" ", r"\ ") + "}"
        steps.append(_step(
            f"Jacobians of {body.label}",
            rf"J_{{v_{{c{sub}}}}} = {notation.matrix_latex(body.J_vc)},\quad J_{{\omega_{{{sub}}}}} = {notation.matrix_latex(body.J_w)}",
        ))
    steps.append(_step(
        "Kinetic energy",
        r"K = \tfrac12 \dot q^T D(q) \dot q,\quad D(q) = \sum_i \left[m_i J_{v_{ci}}^T J_{v_{ci}} + J_{\omega_i}^T R_i I_i R_i^T J_{\omega_i}\right]",
    ))
    D = inertia_matrix(robot, bodies)
    steps.append(_step("Inertia matrix D(q)", "D(q) = " + notation.matrix_latex(D)))
    entries = r" \\ ".join(f"d_{{{i + 1}{j + 1}}} &= {notation.latex(D[i, j])}" for i in range(n) for j in range(i, n))
    steps.append(_step("Entries of D", r"\begin{aligned}" + entries + r"\end{aligned}"))
    return _part({"D": notation.matrix(D)}, steps), (bodies, D)


def christoffel_stage(robot: Robot, state: tuple, deadline=None) -> tuple[dict, tuple]:
    """The nonzero Christoffel symbols c_ijk of D, each from its formula (Spong eq. 7.66)."""
    bodies, D = state
    notation = Notation.of(robot)
    q = robot.joint_variables
    christoffel = christoffel_symbols(D, q)
    steps = [_step(
        "Christoffel symbols",
        r"c_{ijk} = \tfrac12\left(\frac{\partial d_{kj}}{\partial q_i} + \frac{\partial d_{ki}}{\partial q_j} - \frac{\partial d_{ij}}{\partial q_k}\right)",
    )]
    nonzero = []
    for (i, j, k), value in christoffel.items():
        if value == 0:
            continue
        nonzero.append({"i": i, "j": j, "k": k, "expr": notation.expression(value)["expr"], "latex": notation.latex(value)})
        parts = [sympy.diff(D[k - 1, j - 1], q[i - 1]), sympy.diff(D[k - 1, i - 1], q[j - 1]), sympy.diff(D[i - 1, j - 1], q[k - 1])]
        shown = [notation.latex(p) for p in parts]
        steps.append(
            _step(
                f"c_{i}{j}{k}",
                rf"c_{{{i}{j}{k}}} = \tfrac12\left(\frac{{\partial d_{{{k}{j}}}}}{{\partial q_{i}}} + \frac{{\partial d_{{{k}{i}}}}}{{\partial q_{j}}} - \frac{{\partial d_{{{i}{j}}}}}{{\partial q_{k}}}\right)"
                rf" = \tfrac12\left(({shown[0]}) + ({shown[1]}) - ({shown[2]})\right) = {notation.latex(value)}",
            )
        )
    if not nonzero:
        steps.append(_step("All Christoffel symbols vanish", r"c_{ijk} = 0 \text{ for all } i, j, k: D \text{ is constant}"))
    return _part({"christoffel": nonzero}, steps), (bodies, D, christoffel)


def coriolis_stage(robot: Robot, state: tuple, deadline=None) -> tuple[dict, tuple]:
    """C with C_kj = Σ_i c_ijk q̇_i (Spong eq. 7.68)."""
    bodies, D, christoffel = state
    notation = Notation.of(robot)
    C = coriolis_matrix(christoffel, velocity_symbols(robot.joint_variables))
    steps = [_step("Coriolis and centrifugal matrix", r"C_{kj} = \sum_i c_{ijk}\dot q_i,\quad C = " + notation.matrix_latex(C))]
    return _part({"C": notation.matrix(C)}, steps), (bodies, D, C)


def gravity_stage(robot: Robot, state: tuple, deadline=None) -> tuple[dict, tuple]:
    """The potential energy V and the gravity terms φ_k = ∂V/∂q_k (Spong eq. 7.67)."""
    bodies, D, C = state
    notation = Notation.of(robot)
    q = robot.joint_variables
    V = potential_energy(robot, bodies)
    g = sympy.Matrix(robot.gravity)
    steps = [_step("Potential energy", rf"V = -\sum_i m_i\, g^T r_{{ci}},\; g = {notation.matrix_latex(g)},\quad V = {notation.latex(V)}")]
    phi = gravity_vector(V, q, mass_symbols(robot))
    steps.append(
        _step(
            "Gravity terms",
            r"\begin{aligned}"
            + r" \\ ".join(rf"\phi_{{{k + 1}}} = \frac{{\partial V}}{{\partial q_{{{k + 1}}}}} &= {notation.latex(phi[k])}" for k in range(robot.dof))
            + r"\end{aligned}",
        )
    )
    return _part({"V": notation.expression(V), "phi": [notation.expression(p) for p in phi]}, steps), (D, C, phi)


def torque_stage(robot: Robot, state: tuple, deadline=None) -> tuple[dict, None]:
    """τ_k = Σ_j d_kj q̈_j + Σ_ij c_ijk q̇_i q̇_j + φ_k, the Euler–Lagrange equations (Spong eq. 7.65)."""
    D, C, phi = state
    notation = Notation.of(robot)
    q = robot.joint_variables
    tau = joint_torques(D, C, phi, velocity_symbols(q), acceleration_symbols(q))
    steps = [
        _step(
            "Euler–Lagrange equations",
            r"\frac{d}{dt}\frac{\partial L}{\partial \dot q_k} - \frac{\partial L}{\partial q_k} = \tau_k,\; L = K - V"
            r"\;\Rightarrow\; \sum_j d_{kj}\ddot q_j + \sum_{i,j} c_{ijk}\dot q_i \dot q_j + \phi_k = \tau_k",
        )
    ]
    steps.append(
        _step("Joint torques", r"\begin{aligned}" + r" \\ ".join(rf"\tau_{{{k + 1}}} &= {notation.latex(tau[k])}" for k in range(robot.dof)) + r"\end{aligned}")
    )
    return _part({"tau": [notation.expression(t) for t in tau]}, steps), None


# ---------------------------------------------------------------------------------------------------------
# stages and the staged answer
# ---------------------------------------------------------------------------------------------------------

STAGES: dict[str, list[tuple[str, Callable]]] = {
    "kinematics": [("kinematics", kinematics_stage), ("singularity", singularity_stage)],
    "dynamics": [("D", inertia_stage), ("christoffel", christoffel_stage), ("C", coriolis_stage), ("phi", gravity_stage), ("tau", torque_stage)],
}
PART_TITLES = {
    "kinematics": "A_i, T_0^n and J",
    "singularity": "the singularity analysis (det J, its factors, the singular configurations)",
    "D": "the inertia matrix D(q)",
    "christoffel": "the Christoffel symbols c_ijk",
    "C": "the Coriolis matrix C",
    "phi": "V and the gravity terms φ",
    "tau": "the joint torques τ",
}
# what an answer holds in place of a part that has not arrived (a blank singularity keeps its fields)
EMPTY_FIELDS = {
    "singularity": {"singularity": {"expression": {"expr": "", "latex": ""}, "factors": [], "conditions": []}},
    "christoffel": {"christoffel": None},
    "C": {"C": None},
    "phi": {"V": None, "phi": None},
    "tau": {"tau": None},
}


def _part(fields: dict, steps: list[dict], status: str = COMPLETE, unfinished: list[str] | None = None) -> dict:
    """One stage's result, JSON throughout (it is cached and sent as is)."""
    return {"status": status, "fields": fields, "steps": steps, "unfinished": list(unfinished or [])}


def run_stage(kind: str, name: str, robot: Robot, state: Any = None, budget: float | None = None) -> tuple[dict, Any]:
    """Run one stage of a derivation: its part of the answer and the state (sympy objects) the next stage needs.
    ``budget``: seconds the stage may take (a stage that can stop early, the singularity analysis, does)."""
    stage = dict(STAGES[kind])[name]
    deadline = time.monotonic() + budget if budget is not None else None
    return stage(robot, state, deadline)


def unfinished_part(name: str, reason: str) -> dict:
    """A part that did not arrive: ``reason`` says why, in a sentence a student understands."""
    return _part({}, [], UNFINISHED, [f"{PART_TITLES[name]}: {reason}"])


def assemble(kind: str, parts: dict[str, dict], running: bool = False) -> dict:
    """The /api/kinematics or /api/dynamics answer from the parts that exist (docs/contract.md, 'Staged answers').

    A part that has not arrived is ``running`` while ``running`` is true (the server is still computing it), else
    ``unfinished``; its fields stay present, empty (the singularity) or null (the dynamics after D), and a last step
    says what did not finish.

    >>> from app.model import load_robot
    >>> robot = load_robot("planar-2r")
    >>> first, _ = run_stage("kinematics", "kinematics", robot)
    >>> answer = assemble("kinematics", {"kinematics": first}, running=True)
    >>> answer["status"], answer["singularity"]["status"], answer["singularity"]["factors"]
    ('running', 'running', [])
    """
    answer: dict[str, Any] = {}
    steps: list[dict] = []
    summary = []
    notes: list[str] = []
    for name, _ in STAGES[kind]:
        part = parts.get(name)
        if part is None:
            status = RUNNING if running else UNFINISHED
            part = _part({}, [], status, [] if running else [f"{PART_TITLES[name]}: not reached (an earlier part did not finish)"])
        status = part["status"]
        fields = {**EMPTY_FIELDS.get(name, {}), **part["fields"]}
        answer.update(fields)
        steps += part["steps"]
        notes += part["unfinished"]
        summary.append({"name": name, "status": status, "unfinished": part["unfinished"]})
        if name == "singularity":
            answer["singularity"] = {**answer["singularity"], "status": status, "unfinished": part["unfinished"]}
    statuses = {entry["status"] for entry in summary}
    overall = COMPLETE if statuses == {COMPLETE} else RUNNING if RUNNING in statuses else PARTIAL
    if notes:
        steps.append(_step("Not finished within the budget", r"\begin{array}{l}" + r" \\ ".join(text_latex(note) for note in notes) + r"\end{array}"))
    answer["status"] = overall
    answer["parts"] = summary
    answer["steps"] = steps
    return answer


def derive_staged(kind: str, robot: Robot, budget: float | None = None, call: Callable | None = None) -> dict:
    """The whole answer of ``kind``, its stages run in order, the later ones within ``budget`` seconds from the start.

    ``call(name, state, seconds)`` runs one stage (default: :func:`run_stage` here, which cannot stop a stage
    that overruns; the CLI runs each in a process with a time limit) and raises ``TimeoutError`` when over.
    The first stage (A_i, T, J; D) is always waited for: without it there is no answer.
    """
    call = call or (lambda name, state, seconds: run_stage(kind, name, robot, state, seconds))
    started = time.monotonic()
    parts: dict[str, dict] = {}
    state = None
    for index, (name, _) in enumerate(STAGES[kind]):
        left = None if budget is None or index == 0 else budget - (time.monotonic() - started)
        if left is not None and left <= 0:
            parts[name] = unfinished_part(name, f"not started within the budget of {budget:g} s")
            break
        try:
            parts[name], state = call(name, state, left)
        except TimeoutError:
            parts[name] = unfinished_part(name, f"did not finish within the budget of {budget:g} s")
            break
        if parts[name]["status"] != COMPLETE and state is None:
            break
    return assemble(kind, parts)


def derive_kinematics(robot: Robot, budget: float | None = None) -> dict:
    """The /api/kinematics answer: A_i, T_0^n, J, det J with factors and conditions, and the steps."""
    return derive_staged("kinematics", robot, budget)


def derive_dynamics(robot: Robot, budget: float | None = None) -> dict:
    """The /api/dynamics answer: D, the nonzero c_ijk, C, V, φ, τ and the steps (Spong §7.4)."""
    return derive_staged("dynamics", robot, budget)
