"""POST /api/evaluate: numbers at one configuration, fast (the numeric model is compiled once per robot)."""

from __future__ import annotations

from fastapi import APIRouter
from fastapi.responses import JSONResponse

from app.api.problems import ProblemError
from app.api.robot_input import robot_from_request
from app.api.schemas import EvaluateRequest, EvaluateResponse, problem_responses
from app.numeric.evaluate import evaluate as evaluate_numbers

router = APIRouter(prefix="/api", tags=["evaluate"])


@router.post("/evaluate", response_model=EvaluateResponse, response_model_exclude_none=True, responses=problem_responses(400, 404, 413, 422))
def evaluate(body: EvaluateRequest) -> JSONResponse:
    """Frames T0^i, T, J, singular values, rank, manipulability, condition number, the near-singular flag and
    warnings; and D, C, gravity, τ when the robot has links.  Never waits for a symbolic derivation."""
    robot = robot_from_request(body.robot)
    try:
        result = evaluate_numbers(robot, body.q, body.qd, body.qdd, body.parameters)
    except ValueError as error:
        raise ProblemError(422, str(error), [{"loc": ["body"], "msg": str(error)}]) from None
    # already plain floats of the documented shape: skip re-validating hundreds of numbers per request
    return JSONResponse(result)
