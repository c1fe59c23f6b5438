"""NumericRobot: a robot compiled once for fast numeric kinematics, metrics and dynamics.

Independent of :mod:`app.symbolic`: everything is computed directly from the
elementary motions of the DH table.  The work is done by plain functions of
the compiled model (:class:`~app.numeric.compile.Compiled`, from
:func:`~app.numeric.compile.compile_robot`):

* :mod:`app.numeric.kinematics` — frames T0^i, the geometric Jacobian and its derivative;
* :mod:`app.numeric.batch` — tool pose, Jacobian and manipulability of N configurations;
* :mod:`app.numeric.metrics` — singular values, rank, manipulability,
  condition number, the near-singular flag and warnings;
* :mod:`app.numeric.dynamics` — D, C, φ, Newton–Euler τ, forward dynamics,
  simulation and energies.

:class:`NumericRobot` is a thin facade over them: each method is one call.

>>> from app.model import load_robot
>>> robot = NumericRobot.from_robot(load_robot("puma560"))
>>> robot.n, robot.end_pose([0.0] * 6)[:3, 3].round(4)
(6, array([ 0.4521, -0.15  ,  0.4318]))
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from app.model.robot import Robot
from app.numeric import batch as bat
from app.numeric import dynamics as dyn
from app.numeric import kinematics as kin
from app.numeric import metrics as met
from app.numeric.compile import Compiled, compile_robot


class NumericRobot:
    """A :class:`~app.model.Robot` with numeric parameter values, compiled for evaluation at any q.

    Build it with :meth:`from_robot`.  It holds only the immutable compiled
    model and the robot's name, so one may be shared between threads and
    cached (:func:`app.numeric.evaluate.compiled_robot`).
    """

    def __init__(self, compiled: Compiled, name: str = ""):
        self._model = compiled
        self.name = name

    @classmethod
    def from_robot(cls, robot: Robot, parameters: Mapping[str, float] | None = None) -> NumericRobot:
        """Compile ``robot`` with its parameter values, overridden by ``parameters``.

        Raises ValueError naming every symbol that has no value, and for
        parameters that are joint variables, unknown or not finite.

        >>> from app.model import load_robot
        >>> robot = NumericRobot.from_robot(load_robot("planar-2r"), {"l1": 2.0})
        >>> float(robot.end_pose([0.0, 0.0])[0, 3])   # l1 + l2
        2.8
        """
        return cls(compile_robot(robot, parameters), robot.name)

    # -- the compiled model ---------------------------------------------------------------------
    @property
    def compiled(self) -> Compiled:
        """The compiled model that every method passes to :mod:`app.numeric` functions."""
        return self._model

    @property
    def n(self) -> int:
        """The number of joints."""
        return self._model.n

    @property
    def joint_names(self) -> tuple[str, ...]:
        return self._model.joint_names

    @property
    def joint_types(self) -> tuple[str, ...]:
        return self._model.joint_types

    @property
    def limits(self) -> tuple[tuple[float, float], ...]:
        return self._model.limits

    @property
    def parameters(self) -> dict[str, float]:
        """The parameter values in use (the robot's, overridden by the caller's)."""
        return dict(self._model.parameters)

    @property
    def has_dynamics(self) -> bool:
        return self._model.has_dynamics

    @property
    def rows_in_use(self) -> tuple[int, ...]:
        """The rows of J that are not identically zero (:func:`app.numeric.metrics.detect_rows_in_use`)."""
        return self._model.rows_in_use

    @property
    def task_rows(self) -> tuple[int, ...]:
        """The rows of J the singularity metrics use (:func:`app.numeric.metrics.choose_task_rows`)."""
        return self._model.task_rows

    def __repr__(self) -> str:
        return f"NumericRobot({self.name!r}, n={self.n}, dynamics={self.has_dynamics})"

    # -- kinematics -----------------------------------------------------------------------------
    def frames(self, q: Any) -> np.ndarray:
        """T0^1 … T0^n, (n, 4, 4): :func:`app.numeric.kinematics.frames`."""
        return kin.frames(self._model, q)

    def end_pose(self, q: Any) -> np.ndarray:
        """T0^n, 4 × 4: :func:`app.numeric.kinematics.end_pose`."""
        return kin.end_pose(self._model, q)

    def jacobian(self, q: Any) -> np.ndarray:
        """The geometric Jacobian J(q), 6 × n: :func:`app.numeric.kinematics.jacobian`."""
        return kin.jacobian(self._model, q)

    def jacobian_derivative(self, q: Any) -> np.ndarray:
        """∂J/∂q_j, (n, 6, n): :func:`app.numeric.kinematics.jacobian_derivative`."""
        return kin.jacobian_derivative(self._model, q)

    def frames_and_jacobian(self, q: Any) -> tuple[np.ndarray, np.ndarray]:
        """(frames(q), jacobian(q)) from one pass: :func:`app.numeric.kinematics.frames_and_jacobian`."""
        return kin.frames_and_jacobian(self._model, q)

    def batch_kinematics(self, Q: Any) -> bat.BatchKinematics:
        """T0^n, J and manipulability of N configurations: :func:`app.numeric.batch.batch_kinematics`."""
        return bat.batch_kinematics(self._model, Q)

    # -- singularity metrics --------------------------------------------------------------------
    def characteristic_length(self, q: Any) -> float:
        """L(q), the length scale of the metrics: :func:`app.numeric.metrics.characteristic_length`."""
        return met.characteristic_length(self._model, q)

    def metrics(self, q: Any) -> met.JacobianMetrics:
        """All singularity measures at q: :func:`app.numeric.metrics.jacobian_metrics`."""
        return met.jacobian_metrics(self._model, q)

    def singular_values(self, q: Any) -> np.ndarray:
        """σ_1 ≥ … ≥ σ_k of the task rows of J(q) (the semi-axes of the manipulability ellipsoid, Spong ch. 4).

        >>> from app.model import load_robot
        >>> NumericRobot.from_robot(load_robot("planar-2r")).singular_values([0.0, 0.0]).round(6)
        array([1.969772, 0.      ])
        """
        return met.jacobian_metrics(self._model, q).singular_values

    def rank(self, q: Any) -> int:
        """Numerical rank of the task rows of J(q): singular values of the dimensionless J_n above 1e-9.

        >>> from app.model import load_robot
        >>> robot = NumericRobot.from_robot(load_robot("planar-2r"))
        >>> robot.rank([0.0, 0.0]), robot.rank([0.0, 1.0])
        (1, 2)
        """
        return met.jacobian_metrics(self._model, q).rank

    def manipulability(self, q: Any) -> float:
        """Yoshikawa's manipulability μ = √det(J_t J_tᵀ) = σ_1 ⋯ σ_k of the task rows (Yoshikawa 1985; Spong ch. 4).

        >>> import math
        >>> from app.model import load_robot
        >>> round(NumericRobot.from_robot(load_robot("planar-2r")).manipulability([0.0, math.pi / 2]), 12)   # l1 l2 |s2|
        0.8
        """
        return met.jacobian_metrics(self._model, q).manipulability

    def condition_number(self, q: Any) -> float:
        """κ = σ_1 / σ_k of the task rows, capped at 1e12 (so a singular J gives 1e12, not inf).

        >>> from app.model import load_robot
        >>> NumericRobot.from_robot(load_robot("planar-2r")).condition_number([0.0, 0.0])
        1000000000000.0
        """
        return met.jacobian_metrics(self._model, q).condition_number

    def near_singular(self, q: Any) -> bool:
        """True at a singular configuration or within about 5° of one (first-order estimate, :mod:`app.numeric.metrics`).

        >>> from app.model import load_robot
        >>> robot = NumericRobot.from_robot(load_robot("planar-2r"))
        >>> robot.near_singular([0.3, 0.05]), robot.near_singular([0.3, 1.0])
        (True, False)
        """
        return met.jacobian_metrics(self._model, q).near_singular

    def warnings(self, q: Any) -> list[str]:
        """Human-readable warnings at q: a singular or nearly singular J, joints outside their limits.

        >>> from app.model import load_robot
        >>> NumericRobot.from_robot(load_robot("planar-2r")).warnings([0.0, 0.02])
        ['near a singularity: about 1.1° from a singular configuration (smallest singular value 0.00812)']
        """
        return met.jacobian_metrics(self._model, q).warnings

    # -- dynamics -------------------------------------------------------------------------------
    def inertia_matrix(self, q: Any) -> np.ndarray:
        """D(q): :func:`app.numeric.dynamics.inertia_matrix`."""
        return dyn.inertia_matrix(self._model, q)

    def gravity_vector(self, q: Any) -> np.ndarray:
        """φ(q) = ∂V/∂q: :func:`app.numeric.dynamics.gravity_vector`."""
        return dyn.gravity_vector(self._model, q)

    def rnea(self, q: Any, qd: Any, qdd: Any, gravity: bool = True) -> np.ndarray:
        """τ = D q̈ + C q̇ + φ by Newton–Euler (``gravity=False`` leaves out φ): :func:`app.numeric.dynamics.rnea`."""
        return dyn.rnea(self._model, q, qd, qdd, gravity)

    def coriolis_matrix(self, q: Any, qd: Any) -> np.ndarray:
        """C(q, q̇), the Christoffel form: :func:`app.numeric.dynamics.coriolis_matrix`."""
        return dyn.coriolis_matrix(self._model, q, qd)

    def dynamics(self, q: Any, qd: Any = None, qdd: Any = None) -> dyn.DynamicsTerms:
        """D, C, φ and τ at one state (q̇, q̈ default to 0): :func:`app.numeric.dynamics.dynamics`."""
        return dyn.dynamics(self._model, q, qd, qdd)

    def forward_dynamics(self, q: Any, qd: Any, tau: Any) -> np.ndarray:
        """q̈ = D⁻¹ (τ − C q̇ − φ): :func:`app.numeric.dynamics.forward_dynamics`."""
        return dyn.forward_dynamics(self._model, q, qd, tau)

    def kinetic_energy(self, q: Any, qd: Any) -> float:
        """K = ½ q̇ᵀ D(q) q̇: :func:`app.numeric.dynamics.kinetic_energy`."""
        return dyn.kinetic_energy(self._model, q, qd)

    def potential_energy(self, q: Any) -> float:
        """V = −Σ_b m_b gᵀ r_cb: :func:`app.numeric.dynamics.potential_energy`."""
        return dyn.potential_energy(self._model, q)

    def simulate(
        self,
        q0: Any,
        qd0: Any,
        tau: Callable[[float, np.ndarray, np.ndarray], Any] | Sequence[float] | None = None,
        dt: float = 1e-3,
        steps: int = 1000,
    ) -> dyn.Simulation:
        """RK4 integration of D q̈ + C q̇ + φ = τ from (q0, q̇0): :func:`app.numeric.dynamics.simulate`."""
        return dyn.simulate(self._model, q0, qd0, tau, dt, steps)
