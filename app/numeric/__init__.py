"""Direct numeric kinematics, singularity metrics and dynamics of DH robots (no symbolic derivation)."""

from app.numeric.model import NumericRobot

__all__ = ["NumericRobot"]
