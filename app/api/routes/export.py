"""Exports (GET /api/robots/{id}/export, POST /api/export), convention conversion (POST /api/convert) and the page's
layout of wide steps (POST /api/layout, the exports' line breaking).

The derivations an export needs go through the derivation service (cached,
guarded workers, staged: the export waits until every part has ended and uses
the parts that exist, docs/contract.md "Staged answers"; 504 only when the
first part is over its limit, like /api/kinematics); building the
document or the code from them, and the conversion, run in the same worker
pool with the same time limit, counted against the same queue limit.

Answers: ``tex`` is ``application/x-tex``, ``md`` ``text/markdown``, ``python``
``text/x-python``, ``urdf`` ``application/xml`` (built from the table in a
thread: no derivation); ``c`` is JSON ``{"header", "source", "header_filename",
"source_filename"}`` (two files, and JSON keeps them apart without a zip).
Each comes with ``Content-Disposition: attachment; filename=…``.
"""

from __future__ import annotations

from typing import Any, Literal

from fastapi import APIRouter, Query, Request
from fastapi.responses import JSONResponse, Response
from pydantic import BaseModel, ConfigDict, Field, StrictBool
from starlette.concurrency import run_in_threadpool

from app.api.problems import ProblemError
from app.api.robot_input import robot_from_request
from app.api.schemas import Matrix, RobotInput, Step, problem_responses
from app.export import FORMATS, MEDIA_TYPES, Export, export_derivation, export_task, robot_slug
from app.export.layout import layout_task
from app.model.spec import builtin_robot_ids
from app.symbolic.conventions import conversion_task

router = APIRouter(tags=["export"])
ERRORS = problem_responses(400, 404, 413, 422, 503, 504)
Format = Literal[tuple(FORMATS)]


class ExportRequest(BaseModel):
    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [{"robot": "planar-2r", "format": "tex"}]})
    robot: RobotInput
    format: Format = Field(description="tex (LaTeX document), md (Markdown), python (numpy module), c (header and source) or urdf (the robot as a URDF)")
    dynamics: StrictBool = Field(default=True, description="include the dynamics (when the robot has links); false exports kinematics only")


class CSources(BaseModel):
    header: str
    source: str
    header_filename: str
    source_filename: str


class ConvertRequest(BaseModel):
    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [{"robot": "scara", "to": "standard"}]})
    robot: RobotInput
    to: Literal["standard", "modified"] = Field(description="the convention to write the robot in")


class ConvertResponse(BaseModel):
    robot: dict[str, Any] = Field(description="the converted robot spec")
    tool: Matrix | None = Field(description="T0^n(original) = base · T0^n(converted) · tool; null when not needed")
    base: Matrix | None
    steps: list[Step]
    same_T: bool


class LayoutItem(BaseModel):
    model_config = ConfigDict(extra="forbid")
    latex: str = Field(max_length=40000, description="a step's LaTeX, as a derivation answer gives it")
    fit: float = Field(gt=0, le=1, description="the column's width over the step's rendered width (pixels, as measured)")


class LayoutRequest(BaseModel):
    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [{"steps": [{"latex": "x = a + b + c", "fit": 0.5}]}]})
    steps: list[LayoutItem] = Field(min_length=1, max_length=200)


class LayoutResponse(BaseModel):
    steps: list[list[dict[str, Any]]] = Field(description='per step, its blocks: {"math": latex} or {"prose": [[kind, text]]}')


_TEXT = {"schema": {"type": "string"}}
EXPORT_RESPONSES = {
    200: {
        "description": "the export, as a file to save",
        "content": {
            MEDIA_TYPES["tex"]: _TEXT,
            MEDIA_TYPES["md"]: _TEXT,
            MEDIA_TYPES["python"]: _TEXT,
            MEDIA_TYPES["c"]: {"schema": CSources.model_json_schema()},
            MEDIA_TYPES["urdf"]: _TEXT,
        },
    },
    **ERRORS,
}


async def _in_worker(request: Request, kind: str, label: str, function, args) -> Any:
    """Run ``function(*args)`` in the derivation pool: its time limit (504), its queue limit (503), 422 on ValueError."""
    service = request.app.state.workers
    return await service.run_task(kind, function, args, service.settings.derive_timeout, label=label)


async def _export(request: Request, robot_input: str | dict[str, Any], fmt: str, dynamics: bool) -> Response:
    robot = await run_in_threadpool(robot_from_request, robot_input)
    robot_id = robot_input if isinstance(robot_input, str) else robot_slug(robot.name)
    if fmt == "urdf":  # from the table alone; a spec URDF cannot hold is a located 422 (SpecError)
        export = await run_in_threadpool(export_derivation, robot, fmt, None, None, robot_id)
        return Response(export.text(), media_type=export.media_type,
                        headers={"content-disposition": f'attachment; filename="{export.filename}"'})
    service = request.app.state.workers
    kinematics = await service.derive("kinematics", robot)
    answers = await service.derive("dynamics", robot) if dynamics and robot.has_dynamics else None
    files = await _in_worker(request, "export", f"building the {fmt} export", export_task, (robot, fmt, kinematics, answers, robot_id))
    export = Export(fmt, files)
    headers = {"content-disposition": f'attachment; filename="{export.filename}"'}
    if fmt == "c":
        (header_name, header), (source_name, source) = files.items()
        body = {"header": header, "source": source, "header_filename": header_name, "source_filename": source_name}
        return JSONResponse(body, headers=headers)
    return Response(export.text(), media_type=export.media_type, headers=headers)


@router.get("/api/robots/{robot_id}/export", response_class=Response, responses=EXPORT_RESPONSES)
async def export_builtin(
    robot_id: str,
    request: Request,
    format: Format = Query(description="the document: " + ", ".join(FORMATS)),  # noqa: B008 (FastAPI reads the default)
    dynamics: bool = Query(default=True, description="include the dynamics (when the robot has links)"),
) -> Response:
    """The derivation of a built-in robot as a LaTeX document, Markdown, a Python module or C sources, or the robot as a URDF."""
    if robot_id not in builtin_robot_ids():
        message = f"unknown robot {robot_id!r}; built-in robots: {', '.join(builtin_robot_ids())}"
        raise ProblemError(404, message, [{"loc": ["path", "robot_id"], "msg": message}])
    return await _export(request, robot_id, format, dynamics)


@router.post("/api/export", response_class=Response, responses=EXPORT_RESPONSES)
async def export_spec(body: ExportRequest, request: Request) -> Response:
    """The derivation of any robot (a built-in id or a spec) as LaTeX, Markdown, Python or C, or the robot as a URDF."""
    return await _export(request, body.robot, body.format, body.dynamics)


@router.post("/api/convert", response_model=ConvertResponse, responses=ERRORS, tags=["conventions"])
async def convert(body: ConvertRequest, request: Request) -> dict:
    """The robot written in the other DH convention (standard ↔ modified), the fixed tool or base transform the
    other table cannot hold, the link data re-expressed in the new frames, and the proof that T0^n is the same."""
    robot = await run_in_threadpool(robot_from_request, body.robot)
    return await _in_worker(request, "conversion", "the conversion", conversion_task, (robot, body.to))


@router.post("/api/layout", response_model=LayoutResponse, responses=ERRORS, tags=["derivations"])
async def layout(body: LayoutRequest, request: Request) -> dict:
    """Steps too wide for the page's column, laid out to fit it (app.export.layout): long sums broken into aligned
    lines, a wide matrix entry by entry, a table of conditions as math and wrapping prose. In the worker pool, with
    the derivations' time and queue limits."""
    items = [(item.latex, item.fit) for item in body.steps]
    return {"steps": await _in_worker(request, "layout", "the layout", layout_task, (items,))}
