"""POST /api/kinematics and /api/dynamics: symbolic derivations in stages, run in guarded workers and cached;
an answer holds the parts that have arrived and the status of each (docs/contract.md, 'Staged answers')."""

from __future__ import annotations

from fastapi import APIRouter, Request
from starlette.concurrency import run_in_threadpool

from app.api.problems import ProblemError
from app.api.robot_input import robot_from_request
from app.api.schemas import DerivationRequest, DynamicsResponse, KinematicsResponse, problem_responses

router = APIRouter(prefix="/api", tags=["derivations"])
ERRORS = problem_responses(400, 404, 413, 422, 503, 504)


@router.post("/kinematics", response_model=KinematicsResponse, responses=ERRORS)
async def kinematics(body: DerivationRequest, request: Request) -> dict:
    """A_i, T0^n, the geometric Jacobian, det J with its factors and singular conditions, and every step; the
    singularity analysis under its own budget, with its status."""
    robot = await run_in_threadpool(robot_from_request, body.robot)  # parsing is CPU work: off the event loop
    return await request.app.state.workers.derive("kinematics", robot, budget=body.budget)


@router.post("/dynamics", response_model=DynamicsResponse, responses=ERRORS)
async def dynamics(body: DerivationRequest, request: Request) -> dict:
    """D(q), then the nonzero Christoffel symbols, C, V, φ, τ and every step, each part with its status (needs the
    robot's links)."""
    robot = await run_in_threadpool(robot_from_request, body.robot)  # parsing is CPU work: off the event loop
    if not robot.has_dynamics:
        raise ProblemError(
            422, "this robot has no links (masses and inertias), so it has no dynamics", [{"loc": ["links"], "msg": "links are required for dynamics"}]
        )
    return await request.app.state.workers.derive("dynamics", robot, budget=body.budget)
