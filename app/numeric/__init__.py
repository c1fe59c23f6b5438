"""Direct numeric kinematics, singularity metrics and dynamics of DH robots (no symbolic derivation).

:class:`NumericRobot` compiles a robot once; :func:`evaluate` gives the
/api/evaluate answer, reusing compiled robots through :func:`compiled_robot`.
"""

from app.numeric.evaluate import compiled_robot, evaluate
from app.numeric.numeric_robot import NumericRobot

__all__ = ["NumericRobot", "compiled_robot", "evaluate"]
