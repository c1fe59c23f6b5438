"""POST /api/check: is a student's entry right?  Runs in the guarded worker pool, against the cached derivation of the
robot when there is one (else it derives the value and the derivation is started in the background)."""

from __future__ import annotations

from fastapi import APIRouter, Request
from starlette.concurrency import run_in_threadpool

from app.api.robot_input import robot_from_request
from app.api.schemas import CheckRequest, CheckResponse, problem_responses

router = APIRouter(prefix="/api", tags=["check"])


@router.post("/check", response_model=CheckResponse, responses=problem_responses(400, 404, 413, 422, 503, 504))
async def check(body: CheckRequest, request: Request) -> dict:
    """Compare an answer (expression language plus textbook shorthand: c1, s23, q1_dot) with dhlab's value of the
    target (A3[2,4], T[1,1], T0_3[1,1], J[1,2], det, D[1,2], c[1,2,1], V, phi[1], tau[2]): symbolically where cheap,
    always numerically at random points; a wrong answer gets a counterexample and a hint.  dhlab's value comes from
    the cached /api/kinematics or /api/dynamics answer of the robot when there is one (fast)."""
    robot = await run_in_threadpool(robot_from_request, body.robot)
    return await request.app.state.workers.check(robot, body.target, body.answer)
