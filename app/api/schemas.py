"""Request and response models: the shapes of docs/contract.md, with examples for the OpenAPI schema."""

from __future__ import annotations

import re
from typing import Annotated, Any, Literal

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, Strict, WithJsonSchema

from app.api.spec_schema import ROBOT_INPUT_SCHEMA
from app.symbolic.checker import TARGET

TARGET_PATTERN = re.sub(r"\(\?P<\w+>", "(", TARGET.pattern)  # the checker's grammar, without Python's group names

Number = Annotated[float, Strict()]  # JSON numbers only: no booleans, no numeric strings


def _integral(value: Any) -> Any:
    """JSON Schema's integer includes 8.0; pydantic's strict int does not."""
    return int(value) if isinstance(value, float) and value.is_integer() else value


Integer = Annotated[int, BeforeValidator(_integral), Strict()]  # JSON integers (8 or 8.0): no booleans, no strings

EXAMPLE_SPEC: dict[str, Any] = {
    "name": "Planar 2R",
    "convention": "standard",
    "joints": [
        {"type": "R", "q": "q1", "a": "l1", "alpha": "0", "d": "0", "theta": "q1"},
        {"type": "R", "q": "q2", "a": "l2", "alpha": "0", "d": "0", "theta": "q2"},
    ],
    "parameters": {"l1": 1.0, "l2": 0.8},
}
RobotInput = Annotated[
    str | dict[str, Any],
    WithJsonSchema(ROBOT_INPUT_SCHEMA),
    Field(description="a built-in robot id (GET /api/robots) or a robot spec (docs/contract.md, 'Robot spec')", examples=["planar-2r", EXAMPLE_SPEC]),
]


class DerivationRequest(BaseModel):
    model_config = ConfigDict(
        extra="forbid", json_schema_extra={"examples": [{"robot": "planar-2r"}, {"robot": EXAMPLE_SPEC}, {"robot": "puma560", "budget": 2}]}
    )
    robot: RobotInput
    budget: Number | None = Field(
        default=None,
        ge=0,
        le=600,
        description="seconds the answer may wait, once the first part (A_i, T, J; D) is there, for the parts still "
        "running (default: until every part has ended within its own budget); the derivation goes on after "
        "the answer, so asking again gets more (docs/contract.md, 'Staged answers')",
    )


class EvaluateRequest(BaseModel):
    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [{"robot": "planar-2r", "q": [0.3, 1.2], "qd": [0.1, 0.0]}]})
    robot: RobotInput
    q: list[Number] = Field(min_length=1, max_length=8, description="joint values (rad for R, m for P), one per joint")
    qd: list[Number] | None = Field(default=None, max_length=8, description="joint velocities (default 0)")
    qdd: list[Number] | None = Field(default=None, max_length=8, description="joint accelerations (default 0)")
    parameters: dict[str, Number] | None = Field(default=None, max_length=200, description="override parameter values")
    christoffel: Annotated[bool, Strict()] = Field(default=False, description="also give every Christoffel symbol c_ijk at q (robots with links)")


class CheckRequest(BaseModel):
    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [{"robot": "planar-2r", "target": "T[1,4]", "answer": "l1*c1 + l2*c12"}]})
    robot: RobotInput
    target: str = Field(pattern=TARGET_PATTERN, max_length=40, description="A3[2,4], T[1,1], T0_3[1,1], J[1,2], det, D[1,2], c[1,2,1], V, phi[1] or tau[2]")
    answer: str = Field(max_length=200, description="the expression language plus textbook shorthand (c1, s23, c234, q1_dot)")


class Counterexample(BaseModel):
    q: dict[str, float]
    parameters: dict[str, float]
    expected: float
    answer: float


class Matrix(BaseModel):
    rows: int
    cols: int
    entries: list[list[str]]
    latex: str


class Expression(BaseModel):
    expr: str
    latex: str


class Step(BaseModel):
    title: str
    latex: str


class Condition(BaseModel):
    latex: str
    description: str


PartStatus = Literal["complete", "partial", "unfinished", "running"]


class Part(BaseModel):
    name: str = Field(description="kinematics, singularity; D, christoffel, C, phi, tau")
    status: PartStatus
    unfinished: list[str] = Field(description="what this part did not reach, in plain words")


class Singularity(BaseModel):
    expression: Expression = Field(description='det J; empty (expr "") while the analysis has not reached it')
    factors: list[Expression]
    conditions: list[Condition]
    status: PartStatus = Field(
        description="complete; partial (what it found, the rest in unfinished); unfinished (over its budget); running (still being derived: ask again)"
    )
    unfinished: list[str]


class KinematicsResponse(BaseModel):
    joint_variables: list[str]
    A: list[Matrix]
    T: Matrix
    jacobian: Matrix
    singularity: Singularity
    steps: list[Step]
    status: Literal["complete", "partial", "running"] = Field(description="complete when every part is; running while one is still being derived")
    parts: list[Part]


class Christoffel(BaseModel):
    i: int
    j: int
    k: int
    expr: str
    latex: str


class DynamicsResponse(BaseModel):
    D: Matrix
    christoffel: list[Christoffel] | None = Field(description="null until this part has arrived (see parts)")
    C: Matrix | None
    V: Expression | None
    phi: list[Expression] | None
    tau: list[Expression] | None
    steps: list[Step]
    status: Literal["complete", "partial", "running"]
    parts: list[Part]


class ChristoffelValue(BaseModel):
    i: int
    j: int
    k: int
    value: float


class EvaluateResponse(BaseModel):
    frames: list[list[list[float]]]
    T: list[list[float]]
    jacobian: list[list[float]]
    singular_values: list[float]
    rank: int
    manipulability: float
    condition_number: float
    near_singular: bool
    warnings: list[str]
    D: list[list[float]] | None = None
    C: list[list[float]] | None = None
    gravity: list[float] | None = None
    tau: list[float] | None = None
    christoffel: list[ChristoffelValue] | None = None


class CheckResponse(BaseModel):
    correct: bool
    expected: Expression
    answer: Expression
    difference: Expression
    counterexample: Counterexample | None
    hint: str


class RobotSummary(BaseModel):
    id: str
    name: str
    dof: int
    convention: str
    description: str


class RoomBusStatus(BaseModel):
    kind: Literal["memory", "redis"] = Field(description="where classroom rooms live: this process, or Redis shared by replicas")
    connected: bool = Field(description="false while Redis is unreachable (the replica reconnects by itself)")
    detail: str
    replica: str | None = Field(None, description="this replica's id among those sharing the rooms")


class CacheStatus(BaseModel):
    kind: Literal["memory", "sqlite", "redis"] = Field(
        description="where derivations are cached behind this process's memory: nowhere, SQLite (DHLAB_CACHE_DIR) or Redis (DHLAB_CACHE_REDIS_URL)"
    )
    connected: bool = Field(description="false while that store is unusable or unreachable (derivations are then kept in memory only)")
    detail: str


class Health(BaseModel):
    status: str = Field(description="'ok', or 'degraded' while the room bus or the derivation cache's store is unreachable")
    version: str
    room_bus: RoomBusStatus | None = None
    derivation_cache: CacheStatus | None = None


class ProblemItem(BaseModel):
    loc: list[str | int]
    msg: str


class ProblemDocument(BaseModel):
    type: str
    title: str
    status: int
    detail: str
    errors: list[ProblemItem]


PROBLEM_SCHEMA_REF = {"$ref": "#/components/schemas/ProblemDocument"}


def problem_responses(*statuses: int) -> dict[int | str, dict[str, Any]]:
    """OpenAPI entries for the problem documents a route can answer (the model puts ProblemDocument and
    ProblemItem into the components, so the reference resolves)."""
    return {status: {"model": ProblemDocument, "content": {"application/problem+json": {"schema": PROBLEM_SCHEMA_REF}}} for status in statuses}
