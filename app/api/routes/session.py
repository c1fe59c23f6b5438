"""The page's session websocket (``/ws/session``) and a read-only view of a session's 3D scene.

A thin layer over :class:`app.viewer.session.PageSession`: it parses and
validates each JSON message (the same rules and located RFC 9457 problems as
the REST API, answered as ``{"type": "problem", ...}`` messages), runs it,
and sends the reply.  Every send goes through one queue drained by one task,
so replies and the pushes viser's thread makes (gizmo drags) never
interleave.  docs/api.md documents the protocol.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import logging
import math
from typing import Any

from fastapi import APIRouter, Request, WebSocket, WebSocketDisconnect
from fastapi.concurrency import run_in_threadpool
from pydantic import ValidationError

from app.api.problems import ProblemError, problem_body
from app.api.robot_input import robot_from_request
from app.api.routes.evaluate import value_problems
from app.api.schemas import EvaluateRequest, problem_responses
from app.numeric.plots import MAX_WORKSPACE_SAMPLES
from app.viewer.session import PageSession

router = APIRouter(tags=["page"])
log = logging.getLogger("dhlab.session")
VIEWER_PATH = "/viser/"
MAX_STATES_HZ = 120.0  # states a page session evaluates a second at most (a page sends about 60 while dragging)
STATE_BURST = 6
OUTBOX_LIMIT = 64  # replies waiting for a page that does not read: then its messages wait unread too
DEFAULT_WORKSPACE_SAMPLES = 5000  # as POST /api/workspace


@router.websocket("/ws/session")
async def session_socket(websocket: WebSocket) -> None:
    await websocket.accept()
    hub = websocket.app.state.viewer
    limit = websocket.app.state.settings.max_body_bytes
    loop = asyncio.get_running_loop()
    outbox: asyncio.Queue[dict[str, Any] | None] = asyncio.Queue(OUTBOX_LIMIT)

    def offer(message: dict[str, Any]) -> None:
        if outbox.full():  # a page that does not read misses viser's pushes (a drag, a camera report), nothing else
            log.info("page session %s: a push dropped, the page is not reading", session.sid)
        else:
            outbox.put_nowait(message)

    def push(message: dict[str, Any]) -> None:  # callable from any thread
        loop.call_soon_threadsafe(offer, message)

    session = hub.open_session(push)
    pacing = [loop.time()]  # when this page's next state may be evaluated
    sender = asyncio.create_task(_drain(websocket, outbox))
    derivation: asyncio.Task | None = None
    await outbox.put({"type": "hello", "sid": session.sid, "viewer_path": VIEWER_PATH, "viewer_socket": f"/viser-ws/{session.sid}"})
    try:
        while True:
            reply = None
            text = ""
            try:
                text = await receive_text(websocket)
                if text is None:
                    break
                message = parse_message(text, limit)
                kind = message.get("type")
                if kind == "robot":
                    reply, robot = await _set_robot(session, message)
                    if derivation is not None:
                        derivation.cancel()
                    derivation = asyncio.create_task(_name_singular_sets(websocket, session, robot, push))
                elif kind == "state":
                    # evaluating and redrawing takes a millisecond or more: off the event loop, and at most
                    # MAX_STATES_HZ a second per page (a flood waits in its own socket, other pages never)
                    reply = await run_in_threadpool(_set_state, session, message)
                    await _pace(loop, pacing)
                elif kind == "view":
                    session.set_view(bool(message.get("frames", True)), bool(message.get("ellipsoid", True)))
                elif kind == "camera":
                    _set_camera(session, message)
                elif kind == "workspace":
                    reply = await _workspace(session, message)
                elif kind == "assignment":
                    reply = await _assignment(session, message)
                elif kind == "ik_solutions":
                    reply = await _ik_solutions(session, message)
                else:
                    raise ProblemError(
                        422,
                        "unknown message type; expected robot, state, view, camera, workspace, assignment or ik_solutions",
                        [{"loc": ["type"], "msg": f"unknown message type {kind!r}"}],
                    )
            except ProblemError as problem:
                reply = {"type": "problem", "request": _request_id(text), "problem": problem_body(problem.status, problem.detail, problem.errors)}
            if reply is not None:
                await outbox.put(reply)
    except WebSocketDisconnect:
        pass
    finally:
        if derivation is not None:
            derivation.cancel()
        hub.close_session(session)
        if outbox.full():
            sender.cancel()
        else:
            outbox.put_nowait(None)
        with contextlib.suppress(BaseException):
            await sender


@router.get("/api/sessions/{sid}/scene", tags=["page"], summary="What a page session's 3D view shows", responses=problem_responses(404, 422))
def scene_state(sid: str, request: Request, points: bool = False) -> dict[str, Any]:
    """The frame poses the session's viser client holds (and was sent), its robot and q, and the workspace point
    cloud (its size; with ``points=true`` its positions and colours).

    For tests and debugging; the session id is a random secret known to its page."""
    state = request.app.state.viewer.scene_state(sid, points)
    if state is None:
        raise ProblemError(404, "no page session with this id", [{"loc": ["sid"], "msg": "unknown or closed session"}])
    return state


async def receive_text(websocket: WebSocket) -> str | None:
    """The next text message; None when the socket closed; a 415 ProblemError for a binary frame."""
    message = await websocket.receive()
    if message["type"] == "websocket.disconnect":
        return None
    if message.get("text") is not None:
        return message["text"]
    raise ProblemError(415, "messages are JSON text frames", [{"loc": ["body"], "msg": "binary frame"}])


async def _pace(loop: asyncio.AbstractEventLoop, pacing: list[float]) -> None:
    """Wait for this page's next state slot: a page sending faster is read more slowly."""
    pacing[0] = max(pacing[0] + 1.0 / MAX_STATES_HZ, loop.time() - STATE_BURST / MAX_STATES_HZ)  # a short burst goes at once
    delay = pacing[0] - loop.time()
    if delay > 0:
        await asyncio.sleep(delay)


def _set_camera(session: PageSession, message: dict[str, Any]) -> None:
    """Point the tab's 3D camera (a student following a room sees the instructor's view)."""
    vectors = {}
    for name in ("position", "look_at", "up"):
        value = message.get(name)
        if value is None:
            continue
        if not (isinstance(value, list) and len(value) == 3 and all(_finite_number(v) for v in value)):
            raise ProblemError(422, f"{name} must be 3 finite numbers", [{"loc": [name], "msg": "expected [x, y, z]"}])
        vectors[name] = [float(v) for v in value]
    session.set_camera(**vectors)


MAX_ASSIGNMENT_FRAMES = 9  # frames 0 … n of at most 8 joints
NORMAL_CASES = ("skew", "parallel", "intersecting", "coincident")


def _vector(value: Any, loc: list) -> list[float]:
    if not (isinstance(value, list) and len(value) == 3 and all(_finite_number(v) and abs(v) < 1e6 for v in value)):
        raise ProblemError(422, f"{'.'.join(map(str, loc))} must be 3 finite numbers", [{"loc": loc, "msg": "expected [x, y, z]"}])
    return [float(v) for v in value]


def assignment_geometry(message: dict[str, Any]) -> dict[str, Any]:
    """The ``frames`` of a URDF import sent back by the page, checked: at most 8 axes and normals, 9 frames, finite numbers."""
    axes, normals, frames = message.get("axes"), message.get("normals"), message.get("frames")
    for name, value, most in (
        ("axes", axes, MAX_ASSIGNMENT_FRAMES - 1),
        ("normals", normals, MAX_ASSIGNMENT_FRAMES - 2),
        ("frames", frames, MAX_ASSIGNMENT_FRAMES),
    ):
        if not isinstance(value, list) or len(value) > most or (name != "normals" and not value):
            raise ProblemError(422, f"{name} must be a list of at most {most}", [{"loc": [name], "msg": f"expected at most {most} items"}])
    checked: dict[str, Any] = {"axes": [], "normals": [], "frames": []}
    for i, axis in enumerate(axes):
        if not isinstance(axis, dict):
            raise ProblemError(422, "each axis is {point, direction}", [{"loc": ["axes", i], "msg": "expected an object"}])
        direction = _vector(axis.get("direction"), ["axes", i, "direction"])
        norm = sum(v * v for v in direction) ** 0.5
        if norm < 1e-9:
            raise ProblemError(422, "an axis direction is zero", [{"loc": ["axes", i, "direction"], "msg": "zero vector"}])
        checked["axes"].append({"point": _vector(axis.get("point"), ["axes", i, "point"]), "direction": [v / norm for v in direction]})
    for i, normal in enumerate(normals):
        if not isinstance(normal, dict) or normal.get("case") not in NORMAL_CASES:
            raise ProblemError(422, "each normal is {case, start, end}", [{"loc": ["normals", i, "case"], "msg": f"one of {', '.join(NORMAL_CASES)}"}])
        checked["normals"].append(
            {"case": normal["case"], "start": _vector(normal.get("start"), ["normals", i, "start"]), "end": _vector(normal.get("end"), ["normals", i, "end"])}
        )
    for k, frame in enumerate(frames):
        if not (
            isinstance(frame, list)
            and len(frame) == 4
            and all(isinstance(row, list) and len(row) == 4 and all(_finite_number(v) and abs(v) < 1e6 for v in row) for row in frame)
        ):
            raise ProblemError(422, "each frame is a 4×4 matrix of finite numbers", [{"loc": ["frames", k], "msg": "expected 4×4 numbers"}])
        checked["frames"].append([[float(v) for v in row] for row in frame])
    return checked


async def _ik_solutions(session: PageSession, message: dict[str, Any]) -> dict[str, Any] | None:
    """Every IK solution at the session's target, the others drawn as ghosts (``show: false`` removes them)."""
    show = message.get("show", True)
    if not isinstance(show, bool):
        raise ProblemError(422, "show must be true or false", [{"loc": ["show"], "msg": "expected a boolean"}])
    if session.arm is None:
        raise ProblemError(409, "send a robot before IK solutions", [{"loc": ["type"], "msg": "no robot yet"}])
    body = await run_in_threadpool(session.show_ik_solutions, show)
    return None if body is None else {"type": "ik_solutions", **body}


async def _assignment(session: PageSession, message: dict[str, Any]) -> dict[str, Any]:
    """Draw an imported URDF's DH frame assignment in the tab's 3D view, or remove it (``clear: true``)."""
    if session.arm is None:
        raise ProblemError(409, "send a robot before a frame assignment", [{"loc": ["type"], "msg": "no robot yet"}])
    geometry = None if message.get("clear") is True else assignment_geometry(message)
    return {"type": "assignment", **await run_in_threadpool(session.show_assignment, geometry)}


async def _workspace(session: PageSession, message: dict[str, Any]) -> dict[str, Any] | None:
    """Show the robot's sampled workspace in the tab's 3D view (``samples``, ``seed`` as /api/workspace), or remove
    it (``clear: true``); the ``workspace`` reply, or None if the robot changed while sampling."""
    if session.robot is None:
        raise ProblemError(409, "send a robot before a workspace", [{"loc": ["type"], "msg": "no robot yet"}])
    clear = message.get("clear", False)
    if not isinstance(clear, bool):
        raise ProblemError(422, "clear must be true or false", [{"loc": ["clear"], "msg": "expected a boolean"}])
    if clear:
        return {"type": "workspace", **session.clear_workspace()}
    samples, seed = message.get("samples", DEFAULT_WORKSPACE_SAMPLES), message.get("seed", 0)
    problems = []
    if not _whole_number(samples) or not 1 <= samples <= MAX_WORKSPACE_SAMPLES:
        problems.append({"loc": ["samples"], "msg": f"samples must be a whole number from 1 to {MAX_WORKSPACE_SAMPLES}"})
    if not _whole_number(seed) or not 0 <= seed < 2**63:
        problems.append({"loc": ["seed"], "msg": "seed must be a whole number from 0 to 2**63 - 1"})
    if problems:
        raise ProblemError(422, problems[0]["msg"] if len(problems) == 1 else f"{len(problems)} problems in the workspace request", problems)
    summary = await run_in_threadpool(session.show_workspace, samples, seed)
    return None if summary is None else {"type": "workspace", **summary}


def _whole_number(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _finite_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


async def _drain(websocket: WebSocket, outbox: asyncio.Queue) -> None:
    while (message := await outbox.get()) is not None:
        try:
            await websocket.send_text(json.dumps(message, allow_nan=False))
        except Exception:  # the page has gone; the receive loop ends the session
            return


def parse_message(text: str, limit: int) -> dict[str, Any]:
    if len(text) > limit:
        raise ProblemError(413, f"a message may have at most {limit} bytes", [{"loc": ["body"], "msg": "message too large"}])
    try:
        message = json.loads(text, parse_constant=_no_constant)
    except (ValueError, RecursionError):  # deep nesting within the size limit raises RecursionError
        raise ProblemError(400, "the message is not valid JSON", [{"loc": ["body"], "msg": "malformed JSON"}]) from None
    if not isinstance(message, dict):
        raise ProblemError(422, "a message is a JSON object with a type", [{"loc": ["body"], "msg": "expected an object"}])
    return message


def _no_constant(name: str) -> None:
    raise ValueError(f"{name} is not JSON")


def _request_id(text: str) -> Any:
    with contextlib.suppress(Exception):
        message = json.loads(text)
        return _echo(message.get("request", message.get("seq")))
    return None


def _echo(value: Any) -> Any:
    """The page's request id or seq as it is sent back, or None if it cannot be (inf or NaN is not JSON:
    sending it would fail in the sender task and silence the socket)."""
    try:
        json.dumps(value, allow_nan=False)
    except (ValueError, TypeError, RecursionError):
        return None
    return value


async def _set_robot(session: PageSession, message: dict[str, Any]):
    spec = message.get("robot")
    if not isinstance(spec, (str, dict)):
        raise ProblemError(422, "robot must be a spec object or a built-in robot id", [{"loc": ["robot"], "msg": "expected an object or a string"}])
    # parsing and compiling a new robot takes up to a few hundred ms: keep the event loop free for other tabs
    robot = await run_in_threadpool(robot_from_request, spec)
    info = await run_in_threadpool(session.set_robot, robot)
    return {"type": "robot", "request": _echo(message.get("request")), "robot": info}, robot


def _set_state(session: PageSession, message: dict[str, Any]) -> dict[str, Any]:
    if session.robot is None:
        raise ProblemError(409, "send a robot before a state", [{"loc": ["type"], "msg": "no robot yet"}])
    fields = {name: message[name] for name in ("q", "qd", "qdd") if message.get(name) is not None}
    try:
        body = EvaluateRequest(robot="session", **fields)
    except ValidationError as error:
        errors = [{"loc": list(item["loc"]), "msg": item["msg"]} for item in error.errors()]
        raise ProblemError(422, "the state does not match the schema", errors) from None
    problems = value_problems(session.robot, body)
    if problems:
        raise ProblemError(422, problems[0]["msg"] if len(problems) == 1 else f"{len(problems)} problems in the state", problems)
    try:
        numbers = session.set_state(body.q, body.qd, body.qdd)
    except ValueError as error:
        raise ProblemError(422, str(error), [{"loc": ["q"], "msg": str(error)}]) from None
    session.seq = _echo(message.get("seq"))
    return {"type": "numbers", "seq": session.seq, **numbers}


async def _name_singular_sets(websocket: WebSocket, session: PageSession, robot, push) -> None:
    """Fetch (usually from the cache) the robot's kinematics derivation and name its singular sets in the banner."""
    try:
        answer = await websocket.app.state.workers.derive("kinematics", robot)
        numbers = await run_in_threadpool(session.set_singularity, robot, answer["singularity"])
    except asyncio.CancelledError:
        raise
    except Exception as error:  # 504, 503 or an unusable derivation: the banner keeps the numeric estimate
        log.info("singular sets of %s not named: %s", robot.name, getattr(error, "detail", error))
        return
    if numbers is not None and session.seq is not None:  # before the page's first state there is nothing to refresh
        push({"type": "numbers", "seq": session.seq, "refresh": True, **numbers})
