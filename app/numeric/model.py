"""NumericRobot: a robot compiled once for fast numeric kinematics, metrics and dynamics.

Independent of :mod:`app.symbolic`: everything is computed directly from the
elementary motions of the DH table (:mod:`app.numeric.compile`), by

* :mod:`app.numeric.kinematics` — frames T0^i, the geometric Jacobian, batches;
* :mod:`app.numeric.metrics` — singular values, rank, manipulability,
  condition number, the near-singular flag and warnings;
* :mod:`app.numeric.dynamics` — D, C, φ, Newton–Euler τ, forward dynamics,
  simulation and energies.

>>> from app.model import load_robot
>>> robot = NumericRobot.from_robot(load_robot("puma560"))
>>> robot.n, robot.end_pose([0.0] * 6)[:3, 3].round(4)
(6, array([ 0.4521, -0.15  ,  0.4318]))
"""

from __future__ import annotations

from typing import Mapping

import numpy as np

from app.model.robot import Robot
from app.numeric.compile import Compiled, compile_robot
from app.numeric.dynamics import DynamicsMixin
from app.numeric.kinematics import KinematicsMixin
from app.numeric.metrics import MetricsMixin


class NumericRobot(KinematicsMixin, MetricsMixin, DynamicsMixin):
    """A :class:`~app.model.Robot` with numeric parameter values, compiled for evaluation at any q.

    Build it with :meth:`from_robot`.  Instances hold no per-call state, so
    one may be shared between threads and cached (:func:`app.numeric.evaluate.compiled_robot`).
    """

    def __init__(self, compiled: Compiled, name: str = ""):
        self._c = compiled
        self.name = name
        M = compiled.main_variables
        self._main_rotation = [bool(r) for r in compiled.variable_rotation[:M]]
        self._main_program = compiled.program[:compiled.main_length]
        self._upstream = np.triu(np.ones((M, M), dtype=bool))[:, :, None]
        # per joint j, the (motion, ∂v_m/∂q_j) pairs of the serial chain, when G is constant
        self._jacobian_columns = None
        if compiled.G is not None:
            self._jacobian_columns = [
                [(m, float(compiled.G[m, j])) for m in range(M) if compiled.G[m, j] != 0.0] for j in range(compiled.n)
            ]
        self._detect_rows()
        if compiled.has_dynamics:
            self._setup_dynamics()

    @classmethod
    def from_robot(cls, robot: Robot, parameters: Mapping[str, float] | None = None) -> "NumericRobot":
        """Compile ``robot`` with its parameter values, overridden by ``parameters``.

        Raises ValueError naming every symbol that has no value, and for
        parameters that are joint variables, unknown or not finite.

        >>> from app.model import load_robot
        >>> robot = NumericRobot.from_robot(load_robot("planar-2r"), {"l1": 2.0})
        >>> float(robot.end_pose([0.0, 0.0])[0, 3])   # l1 + l2
        2.8
        """
        return cls(compile_robot(robot, parameters), robot.name)

    @property
    def n(self) -> int:
        """The number of joints."""
        return self._c.n

    @property
    def joint_names(self) -> tuple[str, ...]:
        return self._c.joint_names

    @property
    def joint_types(self) -> tuple[str, ...]:
        return self._c.joint_types

    @property
    def limits(self) -> tuple[tuple[float, float], ...]:
        return self._c.limits

    @property
    def parameters(self) -> dict[str, float]:
        """The parameter values in use (the robot's, overridden by the caller's)."""
        return dict(self._c.parameters)

    @property
    def has_dynamics(self) -> bool:
        return self._c.has_dynamics

    @property
    def compiled(self) -> Compiled:
        """The compiled motion program (for code generation and tests)."""
        return self._c

    def __repr__(self) -> str:
        return f"NumericRobot({self.name!r}, n={self.n}, dynamics={self.has_dynamics})"
