"""Turn the ``robot`` field of a request (built-in id or spec) into a Robot, with problem details on failure."""

from __future__ import annotations

from typing import Any

from app.api.problems import ProblemError, spec_error
from app.model.robot import Robot
from app.model.spec import (
    SpecError,
    UnknownRobot,
    builtin_robot_ids,
    cached_robot_from_spec,
    load_robot,
    remembered_robot_from_spec,
)


def robot_from_request(robot: str | dict[str, Any]) -> Robot:
    try:
        if isinstance(robot, str):
            if robot not in builtin_robot_ids():
                raise UnknownRobot(f"unknown robot {robot!r}; built-in robots: {', '.join(builtin_robot_ids())}")
            return load_robot(robot)
        return cached_robot_from_spec(robot)
    except UnknownRobot as error:
        raise ProblemError(404, str(error), [{"loc": ["robot"], "msg": str(error)}]) from None
    except SpecError as error:
        raise spec_error(error) from None


def remembered_robot(robot: str | dict[str, Any]) -> Robot | None:
    """The robot of a request's ``robot`` field when that takes no parsing (a built-in id, a spec read before), else
    None: what a route may do on the event loop before it sends the rest to its thread pool."""
    if isinstance(robot, str):
        return robot_from_request(robot)
    return remembered_robot_from_spec(robot)
