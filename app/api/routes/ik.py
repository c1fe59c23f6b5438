"""POST /api/ik: every solution of the inverse kinematics at a target pose (app.numeric.ik_closed).

A target on a degenerate set also gets, for each degenerate case, the singular set of the kinematics derivation it is
(``degenerate_sets``, app.numeric.ik_sets): the derivation is taken from the cache or the job deriving it, waited for
at most :data:`SETS_WAIT` seconds (it goes on in the workers after that, so asking again names the sets).
"""

from __future__ import annotations

import asyncio
from typing import Annotated, Any, Literal

from fastapi import APIRouter, Request
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import JSONResponse
from pydantic import BaseModel, ConfigDict, Field, Strict

from app.api.problems import ProblemError
from app.api.robot_input import robot_from_request
from app.api.schemas import Number, RobotInput, Step, problem_responses
from app.model.robot import Robot
from app.numeric.evaluate import compiled_robot
from app.numeric.ik_closed import inverse_kinematics_answer
from app.numeric.per_arm import singular_sets_of
from app.symbolic.ik_steps import inverse_kinematics_steps

router = APIRouter(prefix="/api", tags=["evaluate"])
SETS_WAIT = 5.0  # s: how long a degenerate target's answer waits for the kinematics derivation's singular sets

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
    steps: Annotated[bool, Strict()] = Field(
        default=False,
        description="also the closed-form derivation as steps, in the robot's symbols (symbolic: in the worker pool, with the derivation time limit)",
    )


class IKNearest(BaseModel):
    solution: int = Field(description="its index in `solutions`")
    distance: float = Field(description="max over the joints of |q − q'| (rad or m; revolute angles modulo 2π)")
    merging: bool = Field(description="distance < 0.2: the two are merging, a singular set of the target is near")


class IKSolutionModel(BaseModel):
    q: list[float]
    branch: dict[str, str] = Field(
        description="shoulder right/left, elbow up/down (a boom forward/reversed), wrist flip/noflip; "
        "'singular' on a degenerate set; empty for the numeric method"
    )
    within_limits: bool
    residual: float = Field(description="‖[Δp; Δφ]‖ over the robot's task rows at this q, by forward kinematics (m, rad)")
    nearest: IKNearest | None = Field(description="the nearest other solution (null when there is none)")


class IKSingularSet(BaseModel):
    title: str = Field(description="as the page's banner names it, e.g. 'wrist singularity'")
    description: str
    condition_latex: str
    factor_latex: str


class IKDegenerateCase(BaseModel):
    note: str = Field(description="the note of `degenerate` this entry is about (same order)")
    case: Literal["shoulder", "elbow", "boom", "axis 2", "wrist", "unreachable"] = Field(description="the formula that degenerates")
    solutions: list[int] = Field(description="indices of the solutions that represent this case's reduced family")
    singular_sets: list[IKSingularSet] = Field(description="the singular sets of the kinematics derivation this case is")
    status: Literal["named", "none", "unavailable"]
    reason: str | None = Field(description="why no set is named (null when one is)")


class IKResponse(BaseModel):
    T: list[list[float]]
    method: Literal["closed-form", "numeric"]
    structure: str
    degenerate: list[str] = Field(description="one note per degenerate set the target lies on (empty in general position)")
    degenerate_sets: list[IKDegenerateCase] = Field(description="for each note of `degenerate`, the singular set of the kinematics derivation it is")
    solutions: list[IKSolutionModel]
    steps: list[Step] | None = Field(default=None, description='with "steps": true: the derivation (app.symbolic.ik_steps)')


def _solve(robot: Robot, body: IKRequest, singularity: dict[str, Any] | None = None, unavailable: str | None = None) -> dict[str, Any]:
    try:
        arm = compiled_robot(robot, body.parameters)
        sets = None if singularity is None else singular_sets_of(robot, arm, singularity)
        return inverse_kinematics_answer(arm, T=body.T, q=body.q, sets=sets, unavailable=unavailable)
    except ValueError as error:
        where = "T" if body.T is not None and str(error).startswith("T") else "q" if body.q is not None and str(error).startswith("q") else "body"
        raise ProblemError(422, str(error), [{"loc": [where], "msg": str(error)}]) from None


@router.post("/ik", response_model=IKResponse, response_model_exclude_none=True, responses=problem_responses(400, 404, 413, 422, 503, 504))
async def inverse_kinematics(body: IKRequest, request: Request) -> JSONResponse:
    """Every configuration whose pose is T (or the pose of q): in closed form, from the robot's own DH table, for a
    six-axis arm with a spherical wrist (kinematic decoupling) or with axes 2, 3, 4 parallel (the UR family), for
    planar 2R/3R arms, the SCARA family and Cartesian arms, else damped least squares from many seeds with duplicates
    merged.  Each solution has its branch names, a joint-limits flag and its residual."""
    robot = await run_in_threadpool(robot_from_request, body.robot)
    if (body.T is None) == (body.q is None):
        message = "give exactly one of T (the target pose) and q (a configuration whose pose is the target)"
        raise ProblemError(422, message, [{"loc": ["body"], "msg": message}])
    answer = await run_in_threadpool(_solve, robot, body)  # milliseconds (closed form) to a second (numeric seeds)
    degenerate = any(entry["status"] == "unavailable" for entry in answer["degenerate_sets"])
    named_steps = body.steps and answer["method"] == "closed-form"  # the steps of a closed form name the sets too
    singularity, unavailable = (await _singularity(request, robot)) if degenerate or named_steps else (None, None)
    if degenerate:
        answer = await run_in_threadpool(_solve, robot, body, singularity, unavailable)  # again, tied to the singular sets
    if body.steps:
        service = request.app.state.workers
        limit = service.settings.derive_timeout
        answer["steps"] = await service.run_task("ik-steps", inverse_kinematics_steps, (robot, singularity, unavailable), limit, "the inverse-kinematics steps")
    return JSONResponse(answer)


async def _singularity(request: Request, robot: Robot) -> tuple[dict[str, Any] | None, str | None]:
    """The ``singularity`` part of the robot's kinematics derivation (from the cache or the job deriving it, at most
    :data:`SETS_WAIT` s), or None and why not."""
    try:
        derivation = await asyncio.wait_for(request.app.state.workers.derive("kinematics", robot), SETS_WAIT)
    except TimeoutError:
        return None, (
            f"the kinematics derivation's singularity analysis did not arrive within {SETS_WAIT:g} s (it goes on in the background: ask again shortly)"
        )
    except ProblemError as error:
        return None, f"the kinematics derivation is not available: {error.detail}"
    except Exception as error:  # noqa: BLE001 - the solutions stand without it; the answer says why the sets are not named
        return None, f"the kinematics derivation failed: {error}"
    return derivation.get("singularity") or {}, None
