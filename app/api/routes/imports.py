"""URDF import (POST /api/import/urdf): the DH robot of a URDF chain, its frame assignment as steps, base and tool.

The XML is read (hardened, :mod:`app.model.urdf`) in a thread first, so a file
that is not a serial chain answers 422 with the located problems; the frame
assignment, the table's check and (for ``modified``) the conversion then run
in the derivation pool with its time and queue limits (504, 503).
"""

from __future__ import annotations

from typing import Any, Literal

from fastapi import APIRouter, Request
from pydantic import BaseModel, ConfigDict, Field
from starlette.concurrency import run_in_threadpool

from app.api.schemas import Matrix, Step, problem_responses
from app.model.urdf import read_urdf
from app.symbolic.frames import import_task

router = APIRouter(tags=["import"])
ERRORS = problem_responses(400, 413, 422, 503, 504)
EXAMPLE_URDF = ('<robot name="2R"><link name="base"/><link name="upper"/><link name="fore"/>'
                '<joint name="shoulder" type="revolute"><parent link="base"/><child link="upper"/><axis xyz="0 0 1"/>'
                '<limit lower="-3" upper="3"/></joint><joint name="elbow" type="revolute"><parent link="upper"/>'
                '<child link="fore"/><origin xyz="1 0 0"/><axis xyz="0 0 1"/><limit lower="-3" upper="3"/></joint></robot>')


class ImportRequest(BaseModel):
    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [{"urdf": EXAMPLE_URDF, "convention": "standard"}]})
    urdf: str = Field(min_length=1, description="the URDF document (XML text); no DTD, nothing it references is fetched")
    tip: str | None = Field(default=None, min_length=1, max_length=200,
                            description="the chain's last link (default: the end of the longest serial chain)")
    convention: Literal["standard", "modified"] = Field(default="standard", description="the DH convention of the table")


class AxisLine(BaseModel):
    point: list[float]
    direction: list[float]


class Normal(BaseModel):
    case: Literal["skew", "parallel", "intersecting", "coincident"]
    start: list[float]
    end: list[float]


class FrameGeometry(BaseModel):
    axes: list[AxisLine] = Field(description="each joint axis as a line (a point, a unit direction), in DH frame 0 at q = 0")
    normals: list[Normal] = Field(description="for each pair of consecutive axes, the normal that placed frame i (its case)")
    frames: list[list[list[float]]] = Field(description="the standard-DH frames 0…n as 4×4 matrices in DH frame 0 at q = 0")


class ImportResponse(BaseModel):
    robot: dict[str, Any] = Field(description="the DH robot spec (docs/contract.md, 'Robot spec')")
    base: Matrix | None = Field(description="T_URDF(q) = base · T0^n(q) · tool; null for the identity")
    tool: Matrix | None
    steps: list[Step]
    joints: list[str] = Field(description="the URDF joint of each DH row")
    tip: str = Field(description="the tip link of the chain")
    same_T: bool = Field(description="base · T0^n · tool equals the URDF chain's pose to 1e-9 at random configurations")
    max_deviation: float
    warnings: list[str] = Field(description="what was not read: file references (never fetched), joints held at zero")
    frames: FrameGeometry


@router.post("/api/import/urdf", response_model=ImportResponse, responses=ERRORS)
async def import_urdf(body: ImportRequest, request: Request) -> dict:
    """A URDF's serial chain as a DH table: Spong's frame assignment step by step, base and tool transforms."""
    await run_in_threadpool(read_urdf, body.urdf, body.tip)  # located 422s for what is not a serial chain
    service = request.app.state.workers
    return await service.run_task("import", import_task, (body.urdf, body.tip, body.convention),
                                  service.settings.derive_timeout, label="the URDF import")
