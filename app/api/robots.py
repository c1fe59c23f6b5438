"""GET /api/robots and /api/robots/{id}: the built-in robots."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, HTTPException

from app.model.spec import UnknownRobot, builtin_robot_ids, builtin_spec, load_robot

router = APIRouter(prefix="/api/robots", tags=["robots"])


@router.get("")
def list_robots() -> list[dict[str, Any]]:
    result = []
    for robot_id in builtin_robot_ids():
        robot = load_robot(robot_id)
        result.append({"id": robot_id, "name": robot.name, "dof": robot.dof, "convention": robot.convention, "description": robot.description})
    return result


@router.get("/{robot_id}")
def get_robot(robot_id: str) -> dict[str, Any]:
    try:
        return builtin_spec(robot_id)
    except UnknownRobot as error:
        raise HTTPException(status_code=404, detail=str(error)) from None
