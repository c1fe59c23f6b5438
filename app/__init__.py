"""dhlab: derive and explore manipulator kinematics and dynamics from DH tables."""

__version__ = "0.2.0"
