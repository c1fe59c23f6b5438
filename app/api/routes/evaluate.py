"""POST /api/evaluate: numbers at one configuration, fast (the numeric model is compiled once per robot)."""

from __future__ import annotations

import math

import orjson
from fastapi import APIRouter
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import Response

from app.api.problems import ProblemError
from app.api.robot_input import remembered_robot, robot_from_request
from app.api.schemas import EvaluateRequest, EvaluateResponse, problem_responses
from app.numeric.evaluate import evaluate as evaluate_numbers
from app.numeric.kernels import kernel_for, robot_key

router = APIRouter(prefix="/api", tags=["evaluate"])


@router.post("/evaluate", response_model=EvaluateResponse, response_model_exclude_none=True, responses=problem_responses(400, 404, 413, 422))
async def evaluate(body: EvaluateRequest) -> Response:
    """Frames T0^i, T, J, singular values, rank, manipulability, condition number, the near-singular flag and
    warnings; and D, C, gravity, τ when the robot has links.  Never waits for a symbolic derivation."""
    # a built-in id or a spec read before is a cached lookup; a new spec needs parsing (sympy): off the event loop
    robot = remembered_robot(body.robot)
    if robot is None:
        robot = await run_in_threadpool(robot_from_request, body.robot)
    problems = value_problems(robot, body)
    if problems:
        detail = problems[0]["msg"] if len(problems) == 1 else f"{len(problems)} problems in the values"
        raise ProblemError(422, detail, problems)
    # with the robot's compiled kernel the answer takes microseconds: on the loop; the direct algorithms
    # (and compiling the numeric model of a robot never seen) in the thread pool
    compiled = kernel_for(robot_key(robot)) is not None
    arguments = (robot, body.q, body.qd, body.qdd, body.parameters, body.christoffel)
    try:
        result = evaluate_numbers(*arguments) if compiled else await run_in_threadpool(evaluate_numbers, *arguments)
    except ValueError as error:
        raise ProblemError(422, str(error), [{"loc": ["body"], "msg": str(error)}]) from None
    # already plain finite floats of the documented shape: no re-validation, straight to JSON bytes (orjson)
    headers = {"X-Dhlab-Evaluate-Path": "compiled" if compiled else "direct"}  # for benchmarks and debugging
    return Response(orjson.dumps(result), media_type="application/json", headers=headers)


def value_problems(robot, body: EvaluateRequest) -> list[dict]:
    """Each wrong vector length, non-finite value or unusable parameter, with its location in the body."""
    problems = []
    for name in ("q", "qd", "qdd"):
        vector = getattr(body, name)
        if vector is None:
            continue
        if len(vector) != robot.dof:
            problems.append({"loc": [name], "msg": f"{name} must have {robot.dof} values (one per joint), got {len(vector)}"})
        problems += [{"loc": [name, i], "msg": f"{name}[{i}] must be a finite number"} for i, v in enumerate(vector) if not math.isfinite(v)]
    if not body.parameters:
        return problems
    variables = {q.name for q in robot.joint_variables}
    known = {s.name for s in robot.parameter_symbols()} | set(robot.parameters)  # walks every cell: only when needed
    for key, value in body.parameters.items():
        if key in variables:
            problems.append({"loc": ["parameters", key], "msg": f"{key} is a joint variable; give its value in q"})
        elif key not in known:
            problems.append({"loc": ["parameters", key], "msg": f"the robot has no parameter {key!r}"})
        elif not math.isfinite(value):
            problems.append({"loc": ["parameters", key], "msg": f"parameter {key} must be a finite number"})
    return problems
