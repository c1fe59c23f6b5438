"""Which singular set the arm is near, in the book's words, and how far it is (Spong §4.9).

The kinematics derivation factors det J and names each factor's zero set
("wrist singularity: axes 4 and 6 are aligned…").  Here each factor f(q) is
evaluated numerically and the first-order joint-space distance to its zero
set,

    d = |f(q)| / ‖∇f(q)‖,

tells how far the configuration is from that singular set: for f = s5 at
θ5 = 2° it is tan 2° ≈ 2.0°.  The nearest set within :data:`WARNING_DISTANCE`
is the one the page's banner names.  A prismatic coordinate d enters as d/L
(L the robot's length scale, as in the dimensionless Jacobian of
:mod:`app.numeric.metrics`), so one threshold serves both kinds of joint: a
set moved only by prismatic joints is named within 10° · L ≈ 0.17 L metres,
and the distance is reported in metres (the scaled distance times L).

>>> from app.model import load_robot
>>> robot = load_robot("planar-2r")
>>> singularity = {"factors": [{"expr": "sin(q2)", "latex": "s_{2}"}],
...                "conditions": [{"latex": "s_{2} = 0", "description": "elbow singularity: the arm is stretched"}]}
>>> sets = SingularSets.from_derivation(robot, singularity)
>>> near = sets.nearest([0.0, 0.03])
>>> near["title"], near["factor_latex"], round(near["distance"], 3), near["distance_unit"]
('elbow singularity', 's_{2}', 1.719, '°')
>>> sets.nearest([0.0, 1.5]) is None
True
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import sympy

from app.model.expressions import parse_expression
from app.model.robot import Robot

WARNING_DISTANCE = math.radians(10.0)  # joint-space distance below which the banner names the set
_READ_BACK_LENGTH = 100_000  # the factors are dhlab's own output, often longer than a cell


@dataclass(frozen=True)
class SingularSet:
    """One factor of det J, numerically, with the words that describe its zero set."""

    title: str
    description: str
    condition_latex: str
    factor_latex: str
    value: Callable[..., float]
    gradient: Callable[..., list[float]]
    unit: str  # "°" when only revolute joints move it, "m" when only prismatic, "" for a mix
    scale: tuple[float, ...]  # per joint: 1 for revolute, L for prismatic (∂f/∂(d/L) = L ∂f/∂d)

    def distance(self, q: Sequence[float]) -> tuple[float, float]:
        """(f(q), |f(q)| / ‖∇f(q)‖) in the scaled joint space (radians and d/L); inf where the gradient vanishes
        away from the set."""
        f = float(self.value(*q))
        norm = math.sqrt(sum((float(g) * k) ** 2 for g, k in zip(self.gradient(*q), self.scale)))
        if f == 0.0:
            return f, 0.0
        return f, abs(f) / norm if norm > 0.0 else math.inf


def split_description(description: str) -> tuple[str, str]:
    """'wrist singularity: axes 4 and 6 are aligned' → ('wrist singularity', 'axes 4 and 6 are aligned').

    >>> split_description("rank J drops where this factor vanishes")
    ('singular configuration', 'rank J drops where this factor vanishes')
    """
    head, separator, rest = description.partition(": ")
    if separator and "singularity" in head:
        return head, rest
    return "singular configuration", description


class SingularSets:
    """The singular sets of one robot with numeric parameter values."""

    def __init__(self, sets: list[SingularSet], length: float = 1.0, status: str = "complete", unfinished: Sequence[str] = ()):
        self.sets = sets
        self.length = length
        self.status = status  # the singularity analysis's: "complete", or "partial" (some factors not reached)
        self.unfinished = tuple(unfinished)  # in words, what it did not reach

    @classmethod
    def from_derivation(cls, robot: Robot, singularity: Mapping[str, Any], parameters: Mapping[str, float] | None = None,
                        length: float = 1.0) -> SingularSets:
        """From the ``singularity`` part of a /api/kinematics answer (factors and conditions, in order);
        ``length`` is the L that scales prismatic coordinates (the robot's characteristic length)."""
        values = {**robot.parameters, **(parameters or {})}
        q = robot.joint_variables
        kinds = {variable: joint.type for variable, joint in zip(q, robot.joints)}
        scale = tuple(length if joint.type == "P" else 1.0 for joint in robot.joints)
        sets = []
        for factor, condition in zip(singularity.get("factors", []), singularity.get("conditions", [])):
            expression = parse_expression(factor["expr"], max_length=_READ_BACK_LENGTH)
            expression = expression.subs({sympy.Symbol(name, real=True): value for name, value in values.items()})
            moving = [v for v in q if expression.has(v)]
            if not moving or expression.free_symbols - set(q):
                continue  # a constant factor, or one whose parameters have no value: no set to approach
            types = {kinds[v] for v in moving}
            unit = "°" if types == {"R"} else "m" if types == {"P"} else ""
            title, description = split_description(condition.get("description", ""))
            sets.append(SingularSet(
                title=title,
                description=description,
                condition_latex=condition.get("latex", ""),
                factor_latex=factor.get("latex", ""),
                value=sympy.lambdify(q, expression, "math"),
                gradient=sympy.lambdify(q, [sympy.diff(expression, v) for v in q], "math"),
                unit=unit,
                scale=scale,
            ))
        return cls(sets, length, singularity.get("status", "complete"), singularity.get("unfinished", ()))

    def nearest(self, q: Sequence[float], within: float = WARNING_DISTANCE) -> dict[str, Any] | None:
        """The nearest singular set within ``within`` (joint-space distance), for the banner; None if none."""
        best = None
        for singular_set in self.sets:
            value, distance = singular_set.distance(q)
            if distance < within and (best is None or distance < best[2]):
                best = (singular_set, value, distance)
        if best is None:
            return None
        singular_set, value, distance = best
        return {
            "title": singular_set.title,
            "description": singular_set.description,
            "condition_latex": singular_set.condition_latex,
            "factor_latex": singular_set.factor_latex,
            "factor_value": value,
            "distance": {"°": math.degrees(distance), "m": distance * self.length}.get(singular_set.unit, distance),
            "distance_unit": singular_set.unit,
            "severity": max(0.0, 1.0 - distance / within),
        }

    def vanishing(self, q: Sequence[float], within: float) -> list[int]:
        """The indices of the sets within ``within`` of q (joint-space distance, as :meth:`nearest`), nearest first."""
        distances = [(singular_set.distance(q)[1], index) for index, singular_set in enumerate(self.sets)]
        return [index for distance, index in sorted(distances) if distance <= within]
