"""The robot model: safe expression parser, spec validation, built-in robots."""

from app.model.expressions import ExpressionError, parse_expression, symbol
from app.model.robot import Body, DHRow, Inertial, Joint, Motion, Robot
from app.model.spec import Problem, SpecError, UnknownRobot, builtin_robot_ids, load_robot, robot_from_spec

__all__ = [
    "Body", "DHRow", "ExpressionError", "Inertial", "Joint", "Motion", "Problem", "Robot", "SpecError",
    "UnknownRobot", "builtin_robot_ids", "load_robot", "parse_expression", "robot_from_spec", "symbol",
]
