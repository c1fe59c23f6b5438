"""POST /api/simulate, /api/sweep, /api/workspace: simulated motion and plot data (docs/simulation.md).

* ``/api/simulate`` is CPU-heavy (seconds), so it runs in the guarded worker
  pool (:meth:`app.api.workers.Workers.run_task`), never on the
  event loop: the shared queue limit (503), and a time limit (the derivation
  limit, ``DHLAB_DERIVE_TIMEOUT``, 20 s by default) checked inside the
  integration (504; the worker stays up) with the pool's hard limit 10 s above
  it.  The dynamics terms come from code generated from the robot's cached
  /api/dynamics answer (:mod:`app.symbolic.answer_functions`, compiled once per
  worker process and robot, about 10× faster) when that answer is cached;
  otherwise from the direct algorithms, while the derivation is started in the
  background.  The answer says which ``path`` answered.
* ``/api/sweep`` and ``/api/workspace`` are batch numerics (milliseconds):
  plain routes in the thread pool, like /api/evaluate.
"""

from __future__ import annotations

import math
import time
from collections import OrderedDict
from typing import Any, Literal

from fastapi import APIRouter, Request
from fastapi.responses import JSONResponse
from pydantic import BaseModel, ConfigDict, Field
from starlette.concurrency import run_in_threadpool

from app.api.problems import ProblemError
from app.api.robot_input import robot_from_request
from app.api.schemas import Integer, Number, RobotInput, problem_responses
from app.model.robot import Robot
from app.model.spec import spec_key
from app.numeric import plots
from app.numeric.evaluate import compiled_robot
from app.numeric.simulation import DEFAULT_OMEGA_N, simulate_motion

router = APIRouter(prefix="/api", tags=["simulation"])

MAX_DURATION = 10.0  # s
MIN_DT, MAX_DT = 1e-4, 1e-2  # s
MAX_SAMPLE_RATE = 240.0  # Hz
MAX_OMEGA_N = 50.0  # rad/s
HARD_LIMIT_MARGIN = 10.0  # s the pool's own time limit lies above the simulation's
GENERATED_PER_WORKER = 16  # compiled robots kept in each worker process
Vector = list[Number]


class SimulateRequest(BaseModel):
    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [
        {"robot": "puma560", "q": [0, -0.5, 1.2, 0, 0.3, 0], "mode": "free", "duration": 3},
        {"robot": "planar-2r", "q": [0.3, 1.2], "mode": "pd", "target": [0.8, -0.4], "duration": 4, "sample_rate": 60},
    ]})
    robot: RobotInput
    q: Vector = Field(min_length=1, max_length=8, description="initial joint values (rad for R, m for P), one per joint")
    qd: Vector | None = Field(default=None, max_length=8, description="initial joint velocities (default 0)")
    mode: Literal["free", "pd", "computed_torque"] = Field(default="free", description="free (τ = 0), pd (PD with gravity compensation) or computed_torque")
    target: Vector | None = Field(default=None, max_length=8, description="q* for pd and computed_torque, within the joint limits")
    duration: Number = Field(default=2.0, gt=0, le=MAX_DURATION, description=f"simulated seconds, at most {MAX_DURATION:g}")
    dt: Number = Field(default=1e-3, ge=MIN_DT, le=MAX_DT, description="integration step (RK4), shortened to divide the sample interval")
    sample_rate: Number = Field(default=60.0, gt=0, le=MAX_SAMPLE_RATE, description="samples per second in the answer")
    omega_n: Number = Field(default=DEFAULT_OMEGA_N, gt=0, le=MAX_OMEGA_N, description="natural frequency of the controllers, rad/s")


class Energy(BaseModel):
    kinetic: list[float]
    potential: list[float]
    total: list[float]


class Gains(BaseModel):
    kp: list[float]
    kd: list[float]
    omega_n: float


class SimulateResponse(BaseModel):
    t: list[float]
    q: list[list[float]]
    qd: list[list[float]]
    tau: list[list[float]]
    energy: Energy
    path: Literal["generated", "direct"]
    compute_seconds: float
    cpu_seconds: float
    compile_seconds: float
    mode: str
    dt: float
    steps: int
    sample_rate: float
    gains: Gains | None
    warnings: list[str]


class SweepRequest(BaseModel):
    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [{"robot": "planar-2r", "q": [0.3, 1.2], "joint": 2, "steps": 100}]})
    robot: RobotInput
    q: Vector = Field(min_length=1, max_length=8, description="the configuration; the swept joint's value is ignored")
    joint: Integer = Field(ge=1, le=8, description="the joint to sweep, 1-based")
    steps: Integer = Field(default=100, ge=2, le=plots.MAX_SWEEP_STEPS, description="values from the lower to the upper limit")


class SweepResponse(BaseModel):
    joint: int
    variable: str
    limits: list[float]
    values: list[float]
    manipulability: list[float]
    smallest_singular_value: list[float]
    condition_number: list[float]
    singular_values: list[list[float]]
    singular: list[bool]
    singular_throughout: bool


class WorkspaceRequest(BaseModel):
    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [{"robot": "puma560", "samples": 5000, "seed": 1}]})
    robot: RobotInput
    samples: Integer = Field(default=5000, ge=1, le=plots.MAX_WORKSPACE_SAMPLES, description="random configurations within the joint limits")
    seed: Integer = Field(default=0, ge=0, le=2**32 - 1, description="the same seed gives the same configurations")


class WorkspaceResponse(BaseModel):
    samples: int
    seed: int
    positions: list[list[float]]
    manipulability: list[float]
    bounds: dict[str, list[float]]


# --------------------------------------------------------------------------- worker side

_generated: OrderedDict[str, Any] = OrderedDict()  # per worker process: spec key -> GeneratedTerms


def _generated_terms(robot: Robot, key: str, answer: dict[str, Any]):
    """The generated D, C q̇, φ of ``robot``, compiled on first use in this process: (terms, seconds spent compiling)."""
    terms = _generated.get(key)
    if terms is not None:
        _generated.move_to_end(key)
        return terms, 0.0
    from app.symbolic.answer_functions import dynamics_terms_function

    started = time.perf_counter()
    terms = dynamics_terms_function(robot, answer)
    _generated[key] = terms
    while len(_generated) > GENERATED_PER_WORKER:
        _generated.popitem(last=False)
    return terms, time.perf_counter() - started


def run_simulation(robot: Robot, request: dict[str, Any], answer: dict[str, Any] | None, limit: float) -> dict[str, Any]:
    """In a worker: simulate (:func:`app.numeric.simulation.simulate_motion`) and answer in the response's shape.

    ``answer`` holds D, C and φ of the cached /api/dynamics answer (generated path) or is None (direct path).
    Past ``limit`` seconds: :class:`app.numeric.dynamics.SimulationTimeLimit`, a TimeoutError (504).
    """
    deadline = time.monotonic() + limit
    terms, compile_seconds, path = None, 0.0, "direct"
    if answer is not None:
        terms, compile_seconds = _generated_terms(robot, spec_key(robot), answer)
        path = "generated"
    motion = simulate_motion(
        compiled_robot(robot), request["q"], request["qd"], request["mode"], request["target"],
        request["duration"], request["dt"], request["sample_rate"], request["omega_n"],
        terms=terms, path=path, deadline=deadline,
    )
    gains = motion.gains
    return {
        "t": motion.t.tolist(),
        "q": motion.q.tolist(),
        "qd": motion.qd.tolist(),
        "tau": motion.tau.tolist(),
        "energy": {"kinetic": motion.kinetic.tolist(), "potential": motion.potential.tolist(), "total": motion.total.tolist()},
        "path": motion.path,
        "compute_seconds": motion.compute_seconds,
        "cpu_seconds": motion.cpu_seconds,
        "compile_seconds": compile_seconds,
        "mode": motion.mode,
        "dt": motion.sampling.dt,
        "steps": motion.sampling.steps,
        "sample_rate": motion.sampling.rate,
        "gains": None if gains is None else {"kp": gains.kp.tolist(), "kd": gains.kd.tolist(), "omega_n": gains.omega_n},
        "warnings": motion.warnings,
    }


# --------------------------------------------------------------------------- routes


def _vector_problems(robot: Robot, name: str, vector: list[float] | None) -> list[dict]:
    if vector is None:
        return []
    if len(vector) != robot.dof:
        return [{"loc": [name], "msg": f"{name} must have {robot.dof} values (one per joint), got {len(vector)}"}]
    return [{"loc": [name, i], "msg": f"{name}[{i}] must be a finite number"} for i, v in enumerate(vector) if not math.isfinite(v)]


def _raise(problems: list[dict]) -> None:
    if problems:
        detail = problems[0]["msg"] if len(problems) == 1 else f"{len(problems)} problems in the values"
        raise ProblemError(422, detail, problems)


def simulate_problems(robot: Robot, body: SimulateRequest) -> list[dict]:
    """Everything about the request that makes it unusable, with its location in the body."""
    if not robot.has_dynamics:
        return [{"loc": ["robot"], "msg": "this robot has no links (masses and inertias), so it cannot be simulated"}]
    problems = _vector_problems(robot, "q", body.q) + _vector_problems(robot, "qd", body.qd)
    if body.mode in ("pd", "computed_torque"):
        if body.target is None:
            problems.append({"loc": ["target"], "msg": f"mode {body.mode} needs a target (q*, one value per joint)"})
        else:
            target_problems = _vector_problems(robot, "target", body.target)
            problems += target_problems
            if not target_problems:
                for i, (value, joint) in enumerate(zip(body.target, robot.joints)):
                    lower, upper = joint.limits
                    if not lower <= value <= upper:
                        problems.append({"loc": ["target", i], "msg": f"target[{i}] = {value:g} is outside the limits [{lower:g}, {upper:g}] of joint {i + 1}"})
    return problems


@router.post("/simulate", response_model=SimulateResponse, responses=problem_responses(400, 404, 413, 422, 503, 504))
async def simulate(body: SimulateRequest, request: Request) -> JSONResponse:
    """Forward dynamics from (q, q̇) for ``duration`` seconds, RK4 with a fixed step: ``free`` (τ = 0), ``pd``
    (τ = K_p(q* − q) − K_d q̇ + φ(q), gains from the diagonal of D(q*)) or ``computed_torque``
    (τ = D(q)(K_p e − K_d q̇) + C q̇ + φ, critically damped at ω_n).  Samples of t, q, q̇, τ and the kinetic,
    potential and total energy at ``sample_rate``; joint limits are not enforced (a warning says when one is left)."""
    robot = await run_in_threadpool(robot_from_request, body.robot)
    _raise(simulate_problems(robot, body))
    service = request.app.state.workers
    answer = await service.lookup("dynamics", robot)
    if answer is None:
        service.prepare("dynamics", robot)
        label = ("the simulation (by the direct algorithms: the generated dynamics of this robot are still being "
                 "derived, try again in a minute)")
    else:
        answer = {key: answer[key] for key in ("D", "C", "phi")}
        label = "the simulation"
    limit = service.settings.derive_timeout
    values = body.model_dump(include={"q", "qd", "mode", "target", "duration", "dt", "sample_rate", "omega_n"})
    result = await service.run_task("simulate", run_simulation, (robot, values, answer, limit), limit + HARD_LIMIT_MARGIN, label, limit)
    return JSONResponse(result)


@router.post("/sweep", response_model=SweepResponse, responses=problem_responses(400, 404, 413, 422))
def sweep(body: SweepRequest) -> JSONResponse:
    """Sweep one joint (1-based) from its lower to its upper limit in ``steps`` values, the others fixed at q: the
    manipulability, smallest singular value, condition number (capped at 1e12) and all singular values of the task
    rows of J at each value (batch numerics), and which steps are singular (σ_min round-off, at most 1e-12 σ_1)."""
    robot = robot_from_request(body.robot)
    problems = _vector_problems(robot, "q", body.q)
    if body.joint > robot.dof:
        problems.append({"loc": ["joint"], "msg": f"joint must be from 1 to {robot.dof}"})
    _raise(problems)
    try:
        result = plots.joint_sweep(compiled_robot(robot), body.q, body.joint, body.steps)
    except ValueError as error:
        raise ProblemError(422, str(error), [{"loc": ["body"], "msg": str(error)}]) from None
    lower, upper = robot.joints[body.joint - 1].limits
    return JSONResponse({
        "joint": body.joint,
        "variable": robot.joint_variables[body.joint - 1].name,
        "limits": [float(lower), float(upper)],
        "values": result.values.tolist(),
        "manipulability": result.manipulability.tolist(),
        "smallest_singular_value": result.smallest_singular_value.tolist(),
        "condition_number": result.condition_number.tolist(),
        "singular_values": result.singular_values.tolist(),
        "singular": result.singular.tolist(),
        "singular_throughout": bool(result.singular.all()),
    })


@router.post("/workspace", response_model=WorkspaceResponse, responses=problem_responses(400, 404, 413, 422))
def workspace(body: WorkspaceRequest) -> JSONResponse:
    """``samples`` random configurations drawn uniformly within the joint limits (seeded): the tool positions
    (origin of T0^n, base frame) and the manipulability at each, with the bounding box of the positions."""
    robot = robot_from_request(body.robot)
    try:
        result = plots.workspace_sample(compiled_robot(robot), body.samples, body.seed)
    except ValueError as error:
        raise ProblemError(422, str(error), [{"loc": ["body"], "msg": str(error)}]) from None
    positions = result.positions
    return JSONResponse({
        "samples": body.samples,
        "seed": body.seed,
        "positions": positions.tolist(),
        "manipulability": result.manipulability.tolist(),
        "bounds": {"min": positions.min(axis=0).tolist(), "max": positions.max(axis=0).tolist()},
    })
