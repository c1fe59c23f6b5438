"""POST /api/ik: every solution of the inverse kinematics at a target pose (app.numeric.ik_closed)."""

from __future__ import annotations

from typing import Annotated, Literal

from fastapi import APIRouter
from fastapi.responses import JSONResponse
from pydantic import BaseModel, ConfigDict, Field

from app.api.problems import ProblemError
from app.api.robot_input import robot_from_request
from app.api.schemas import Number, RobotInput, problem_responses
from app.numeric.evaluate import compiled_robot
from app.numeric.ik_closed import inverse_kinematics_answer

router = APIRouter(prefix="/api", tags=["evaluate"])

Row = Annotated[list[Number], Field(min_length=4, max_length=4)]


class IKRequest(BaseModel):
    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [
        {"robot": "puma560", "q": [0.3, -0.4, 0.5, 0.6, 0.7, 0.8]},
        {"robot": "planar-2r", "T": [[1, 0, 0, 1.2], [0, 1, 0, 0.5], [0, 0, 1, 0], [0, 0, 0, 1]]},
    ]})
    robot: RobotInput
    T: list[Row] | None = Field(default=None, min_length=4, max_length=4, description="the target pose T0^n, 4 × 4 (give T or q)")
    q: list[Number] | None = Field(default=None, min_length=1, max_length=8, description="a configuration whose pose is the target (give T or q)")
    parameters: dict[str, Number] | None = Field(default=None, max_length=200, description="override parameter values")


class IKSolutionModel(BaseModel):
    q: list[float]
    branch: dict[str, str] = Field(description="shoulder right/left, elbow up/down (a boom forward/reversed), wrist flip/noflip; "
                                               "'singular' on a degenerate set; empty for the numeric method")
    within_limits: bool
    residual: float = Field(description="‖[Δp; Δφ]‖ over the robot's task rows at this q, by forward kinematics (m, rad)")


class IKResponse(BaseModel):
    T: list[list[float]]
    method: Literal["closed-form", "numeric"]
    structure: str
    degenerate: list[str] = Field(description="one note per degenerate set the target lies on (empty in general position)")
    solutions: list[IKSolutionModel]


@router.post("/ik", response_model=IKResponse, responses=problem_responses(400, 404, 413, 422))
def inverse_kinematics(body: IKRequest) -> JSONResponse:
    """Every configuration whose pose is T (or the pose of q): in closed form for a six-axis arm with a spherical wrist
    or with axes 2, 3, 4 parallel (the UR family) and for planar 2R/3R arms (kinematic decoupling, from the robot's own DH table), else damped least squares from many
    seeds with duplicates merged.  Each solution has its branch names, a joint-limits flag and its residual."""
    robot = robot_from_request(body.robot)
    if (body.T is None) == (body.q is None):
        message = "give exactly one of T (the target pose) and q (a configuration whose pose is the target)"
        raise ProblemError(422, message, [{"loc": ["body"], "msg": message}])
    try:
        arm = compiled_robot(robot, body.parameters)
        answer = inverse_kinematics_answer(arm, T=body.T, q=body.q)
    except ValueError as error:
        where = "T" if body.T is not None and str(error).startswith("T") else "q" if body.q is not None and str(error).startswith("q") else "body"
        raise ProblemError(422, str(error), [{"loc": [where], "msg": str(error)}]) from None
    return JSONResponse(answer)
