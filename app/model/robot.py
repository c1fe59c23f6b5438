"""The robot model: a validated DH table with its joints, links and bodies.

A :class:`Robot` is immutable and holds sympy expressions built by the safe
parser (:mod:`app.model.expressions`).  It knows nothing of how results are
derived; :mod:`app.symbolic` and :mod:`app.numeric` read it.

Every DH row is also a sequence of four elementary motions (docs/contract.md):

* standard:  A_i = Rot_z(θ_i) Trans_z(d_i) Trans_x(a_i) Rot_x(α_i)
* modified:  A_i = Rot_x(α_{i-1}) Trans_x(a_{i-1}) Rot_z(θ_i) Trans_z(d_i)

which is how both conventions, prismatic and revolute joints, coupled drives
and extra bodies share one kinematics code path.

>>> from app.model.spec import load_robot
>>> robot = load_robot("planar-2r")
>>> robot.dof, [str(q) for q in robot.joint_variables]
(2, ['q1', 'q2'])
>>> [m.kind for m in robot.joints[0].row.motions("standard")]
['Rz', 'Tz', 'Tx', 'Rx']
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import sympy

from app.model.numbers import AS_DECIMALS, NumberStyle

STANDARD = "standard"
MODIFIED = "modified"
CONVENTIONS = (STANDARD, MODIFIED)


@dataclass(frozen=True)
class Motion:
    """One elementary motion: a rotation (``Rz``, ``Rx``) or translation (``Tz``, ``Tx``) by ``value``."""

    kind: str
    value: sympy.Expr

    @property
    def is_rotation(self) -> bool:
        return self.kind[0] == "R"

    @property
    def axis(self) -> str:
        return self.kind[1]


@dataclass(frozen=True)
class DHRow:
    """One row of a DH table (in modified DH, ``a`` and ``alpha`` are a_{i-1} and α_{i-1})."""

    a: sympy.Expr
    alpha: sympy.Expr
    d: sympy.Expr
    theta: sympy.Expr

    def motions(self, convention: str) -> tuple[Motion, ...]:
        if convention == STANDARD:
            return (Motion("Rz", self.theta), Motion("Tz", self.d), Motion("Tx", self.a), Motion("Rx", self.alpha))
        return (Motion("Rx", self.alpha), Motion("Tx", self.a), Motion("Rz", self.theta), Motion("Tz", self.d))

    def cells(self) -> tuple[sympy.Expr, sympy.Expr, sympy.Expr, sympy.Expr]:
        return (self.a, self.alpha, self.d, self.theta)


@dataclass(frozen=True)
class Joint:
    """Joint i (1-based ``index``) of the serial chain and the DH row it drives."""

    index: int
    type: str  # "R" or "P"
    variable: sympy.Symbol
    row: DHRow
    limits: tuple[float, float]


@dataclass(frozen=True)
class Inertial:
    """Mass, centre of mass and inertia tensor about the centre of mass, all in one frame."""

    mass: sympy.Expr
    com: tuple[sympy.Expr, sympy.Expr, sympy.Expr]
    inertia: sympy.ImmutableMatrix


@dataclass(frozen=True)
class Body:
    """An extra rigid body at T0^frame · Π chain (closed chains, drive trains)."""

    name: str
    frame: int
    chain: tuple[DHRow, ...]
    inertial: Inertial


@dataclass(frozen=True)
class Robot:
    name: str
    description: str
    convention: str
    joints: tuple[Joint, ...]
    parameters: dict[str, float]
    links: tuple[Inertial, ...] | None
    bodies: tuple[Body, ...]
    gravity: tuple[sympy.Expr, sympy.Expr, sympy.Expr]
    spec: dict[str, Any] = field(compare=False, repr=False)
    home: tuple[float, ...] | None = None  # the spec's home configuration, if it gives one
    numbers: NumberStyle = AS_DECIMALS  # how its cells write numbers, and so how its results print

    @property
    def dof(self) -> int:
        return len(self.joints)

    @property
    def joint_variables(self) -> list[sympy.Symbol]:
        return [joint.variable for joint in self.joints]

    @property
    def has_dynamics(self) -> bool:
        return self.links is not None

    def motions_to_frame(self, k: int) -> list[Motion]:
        """The elementary motions from the base frame to DH frame k."""
        return [m for joint in self.joints[:k] for m in joint.row.motions(self.convention)]

    def inertial_bodies(self) -> list[tuple[str, list[Motion], Inertial]]:
        """Every rigid body that carries mass: (label, motions from the base to its frame, inertial)."""
        result = []
        if self.links is not None:
            for i, link in enumerate(self.links, start=1):
                result.append((f"link {i}", self.motions_to_frame(i), link))
        for body in self.bodies:
            motions = self.motions_to_frame(body.frame)
            motions += [m for row in body.chain for m in row.motions(self.convention)]
            result.append((body.name, motions, body.inertial))
        return result

    def symbols(self) -> set[sympy.Symbol]:
        """Every symbol used anywhere in the robot, joint variables included."""
        found: set[sympy.Symbol] = set()
        for joint in self.joints:
            for cell in joint.row.cells():
                found |= cell.free_symbols
        for _, motions, inertial in self.inertial_bodies():
            for motion in motions:
                found |= motion.value.free_symbols
            found |= inertial.mass.free_symbols | inertial.inertia.free_symbols
            for c in inertial.com:
                found |= c.free_symbols
        for g in self.gravity:
            found |= g.free_symbols
        return found

    def parameter_symbols(self) -> list[sympy.Symbol]:
        """Symbols that are not joint variables, sorted by name."""
        return sorted(self.symbols() - set(self.joint_variables), key=lambda s: s.name)
