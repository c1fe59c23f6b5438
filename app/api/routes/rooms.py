"""Classroom rooms over HTTP and websockets: a thin layer over :mod:`app.classroom`.

* ``POST /api/rooms`` starts a room (code, join URL, instructor token);
* ``GET /api/rooms/{code}`` tells whether it runs and who is in it;
* ``GET /api/rooms/{code}/qr.svg?base=<page origin>`` is the join URL as a QR code;
* ``/ws/room/{code}`` is a member's socket: ``join`` first, then the driver's
  ``state`` messages and the token holder's ``hand`` / ``take_back`` / ``end``.

Each message is parsed with the page session's rules (size cap, strict JSON),
states are validated here (the robot with the REST API's validation) before
the room broadcasts them, and every refusal is a ``problem`` message with an
RFC 9457 body.  A refusal that ends the connection (unknown room, wrong token,
full room, no join in time) is followed by close code 4000 + its status
(4404, 4403, 4503, 4408).  docs/rooms.md documents it all.
"""

from __future__ import annotations

import asyncio
import contextlib
import io
import json
import math
import re
from datetime import UTC, datetime
from typing import Any
from urllib.parse import urlsplit

import segno
from fastapi import APIRouter, Query, Request, WebSocket
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import Response
from pydantic import BaseModel, ConfigDict, Field

from app.api.problems import ProblemError, problem_body
from app.api.robot_input import robot_from_request
from app.api.routes.session import parse_message, receive_text
from app.api.schemas import problem_responses
from app.api.wire import wire_of
from app.classroom.rooms import TITLE_MAX, Member, Room, RoomError, RoomRegistry
from app.viewer.stage import RoomStage

router = APIRouter(tags=["rooms"])
JOIN_TIMEOUT_S = 30.0
CLOSE_TIMEOUT_S = 2.0
STEP_MAX = 200
VIEW_KEYS_MAX = 16
CAMERA_VECTORS = ("position", "look_at", "up")
HOST = re.compile(r"^(\[[0-9a-fA-F:.]+\]|[A-Za-z0-9.-]{1,253})(:[0-9]{1,5})?$")
ROBOT_MEMO = 4


def rooms_of(app) -> RoomRegistry:
    return app.state.rooms


def _iso(epoch_s: float) -> str:
    return datetime.fromtimestamp(epoch_s, UTC).isoformat(timespec="seconds").replace("+00:00", "Z")


def _unknown_room(code: str) -> ProblemError:
    return ProblemError(404, f"no room {code!r}: it has ended, the server restarted, or the code is mistyped",
                        [{"loc": ["path", "code"], "msg": "unknown room"}])


def _problem(error: RoomError) -> ProblemError:
    return ProblemError(error.status, error.detail, [{"loc": list(error.loc), "msg": error.detail}])


# -- REST -----------------------------------------------------------------------------------------------
class RoomRequest(BaseModel):
    """The optional body of POST /api/rooms."""

    model_config = ConfigDict(extra="forbid")
    title: str | None = Field(None, max_length=TITLE_MAX, description="shown to the students, e.g. 'Lecture 5: the Jacobian'")


@router.post("/api/rooms", status_code=201, summary="Start a classroom room", responses=problem_responses(400, 413, 422, 503))
async def create_room(request: Request, body: RoomRequest | None = None) -> dict[str, Any]:
    """A new room: its code, the join URL (relative: the page knows its origin), the instructor token
    (128 bits, shown only now) and when it ends at the latest.  The body (optional) may give a title."""
    registry = rooms_of(request.app)
    try:
        room = await registry.create(body.title if body is not None else None)
    except RoomError as error:
        raise _problem(error) from None
    code = room["code"]
    return {"code": code, "title": room["title"], "join_url": f"/?room={code}", "token": room["token"], "expires_at": _iso(room["expires"]),
            "idle_timeout_s": registry.idle_s, "qr_svg": f"/api/rooms/{code}/qr.svg", "socket": f"/ws/room/{code}"}


@router.get("/api/rooms/{code}", summary="Whether a room runs, and who is in it", responses=problem_responses(404, 503))
async def describe_room(code: str, request: Request) -> dict[str, Any]:
    info = await _describe(request, code)
    if info is None:
        raise _unknown_room(code)
    expires, idle_ends = info.pop("expires"), info.pop("idle_ends")
    return {**info, "join_url": f"/?room={info['code']}", "expires_at": _iso(expires),
            "idle_ends_at": _iso(idle_ends) if idle_ends is not None else None}


@router.get("/api/rooms/{code}/qr.svg", summary="The room's join URL as a QR code (SVG)", response_class=Response,
            responses={200: {"content": {"image/svg+xml": {}}}, **problem_responses(404, 422, 503)})
async def room_qr(request: Request, code: str,
                  base: str | None = Query(None, description="the page's origin, e.g. https://dhlab.example.org "
                                           "(default: X-Forwarded-Proto/-Host, else the request's own)")) -> Response:
    info = await _describe(request, code)
    if info is None:
        raise _unknown_room(code)
    origin = _origin(request, base)
    url = f"{origin}/?room={info['code']}"
    qr = segno.make(url, error="m", micro=False)
    out = io.BytesIO()
    qr.save(out, kind="svg", scale=10, border=4, dark="#000", light="#fff", title=f"Join dhlab room {info['code']}")
    return Response(out.getvalue(), media_type="image/svg+xml",
                    headers={"cache-control": "private, max-age=3600", "x-join-url": url})


async def _describe(request: Request, code: str) -> dict[str, Any] | None:
    try:
        return await rooms_of(request.app).describe(code)
    except RoomError as error:  # the shared bus is unreachable
        raise _problem(error) from None


def _origin(request: Request, base: str | None) -> str:
    """The absolute origin for the join URL: ``base`` if given, else the proxy's forwarded scheme and host,
    else the request's.  It only builds a convenience URL (a spoofed Host misleads no one but the asker)."""
    if base is not None:
        origin = _valid_origin(base)
        if origin is None:
            raise ProblemError(422, "base must be an origin: http(s)://host[:port], no path, query or user",
                               [{"loc": ["query", "base"], "msg": "not an http(s) origin"}])
        return origin
    headers = request.headers
    scheme = headers.get("x-forwarded-proto", "").split(",")[0].strip() or request.url.scheme
    host = headers.get("x-forwarded-host", "").split(",")[0].strip() or headers.get("host", "")
    origin = _valid_origin(f"{scheme}://{host}")
    if origin is None:
        raise ProblemError(422, "cannot tell this server's address: pass base=<the page's origin>",
                           [{"loc": ["query", "base"], "msg": "required here"}])
    return origin


def _valid_origin(text: str) -> str | None:
    """``scheme://host[:port]`` if ``text`` is exactly an http(s) origin (a trailing slash allowed), else None."""
    if len(text) > 300:
        return None
    try:
        parts = urlsplit(text)
        parts.port  # noqa: B018 - raises ValueError for a bad port
    except ValueError:
        return None
    if parts.scheme not in ("http", "https") or parts.path not in ("", "/") or parts.query or parts.fragment:
        return None
    if "@" in parts.netloc or not HOST.match(parts.netloc):
        return None
    return f"{parts.scheme}://{parts.netloc.lower()}"


# -- the member's socket --------------------------------------------------------------------------------
@router.websocket("/ws/room/{code}")
async def room_socket(websocket: WebSocket, code: str) -> None:
    await websocket.accept()
    limit = websocket.app.state.settings.max_body_bytes
    try:
        room = await rooms_of(websocket.app).open(code)
    except RoomError as error:  # the shared bus is unreachable: 4503, the page tries again
        await _refuse(websocket, _problem(error), error.close_code)
        return
    if room is None:
        await _refuse(websocket, _unknown_room(code), 4404)
        return
    member = await _join(websocket, room, limit)
    if member is None:
        return
    member.wire = wire_of(websocket)  # fan-outs write the room's messages straight to the socket while it takes them
    sender = asyncio.create_task(_send_all(websocket, member))
    try:
        await _receive_all(websocket, room, member, limit)
    finally:
        with contextlib.suppress(RoomError):  # the bus is away: the sweep drops the member once it is back
            await room.leave(member)
        sender.cancel()


async def _join(websocket: WebSocket, room: Room, limit: int) -> Member | None:
    """Wait for a valid join; None when the socket was refused (and closed) or went away."""
    loop = asyncio.get_running_loop()
    deadline = loop.time() + JOIN_TIMEOUT_S
    while True:
        try:
            async with asyncio.timeout_at(deadline):
                text = await receive_text(websocket)
        except TimeoutError:
            await _refuse(websocket, ProblemError(408, "send a join message first", [{"loc": ["type"], "msg": "no join"}]), 4408)
            return None
        except ProblemError as problem:
            await _send_problem(websocket, problem, None)
            continue
        if text is None:
            return None
        try:
            message = _parse_message(text, limit)
            if message.get("type") != "join":
                raise ProblemError(422, "the first message is a join", [{"loc": ["type"], "msg": "expected 'join'"}])
            return await room.join(message.get("role"), message.get("token"), message.get("name"), _page_session(websocket, message))
        except ProblemError as problem:
            await _send_problem(websocket, problem, text)
        except RoomError as error:
            if error.status in (403, 404, 503):
                await _refuse(websocket, _problem(error), error.close_code, text)
                return None
            await _send_problem(websocket, _problem(error), text)


def _page_session(websocket: WebSocket, message: dict[str, Any]) -> Any:
    """The page session a student's join names (``session``: the sid its /ws/session said hello with), if it is
    one of this process's: its states then come evaluated by the room's stage, and its 3D view shows the room's."""
    sid = message.get("session")
    if not isinstance(sid, str) or len(sid) > 64:
        return None
    return websocket.app.state.viewer.sessions.get(sid)


def stage_factory(app):
    """``RoomRegistry(stages=...)``: each room's stage in this process, over the app's viewer and derivations."""

    async def singular_sets(robot) -> dict[str, Any]:
        return (await app.state.workers.derive("kinematics", robot))["singularity"]

    def make(room: Room) -> RoomStage:
        return RoomStage(room.code, app.state.viewer, robot_from_request, singular_sets, room.refresh_staged)

    return make


async def _send_all(websocket: WebSocket, member: Member) -> None:
    """Send the member's outbox; once it closes (the room ended) close the socket, which ends the receive loop."""
    with contextlib.suppress(Exception):  # a send to a socket that has gone fails: the receive loop ends it
        async for text in member.texts():
            await websocket.send_text(text)
        await websocket.close(member.close_code)


async def _receive_all(websocket: WebSocket, room: Room, member: Member, limit: int) -> None:
    memo: dict[str, Any] = {}
    while True:
        text = None
        try:
            text = await receive_text(websocket)
            if text is None:
                return
            message = _parse_message(text, limit)
            await _handle(room, member, message, memo)
        except ProblemError as problem:
            member.reply(_problem_message(problem, text))
        except RoomError as error:  # after the room ended too: its sender still delivers the ended message
            member.reply(_problem_message(_problem(error), text))


async def _handle(room: Room, member: Member, message: dict[str, Any], memo: dict[str, Any]) -> None:
    kind = message.get("type")
    if kind == "state":
        await room.ensure_driver(member)  # before validating: nobody else makes the server compile specs
        await room.drive(member, await _state_fields(room, message, memo))
    elif kind == "follow":
        on = message.get("on")
        if not isinstance(on, bool):
            raise ProblemError(422, "on must be true or false", [{"loc": ["on"], "msg": "expected a boolean"}])
        await room.follow(member, on)
    elif kind == "hand":
        await room.hand(member, message.get("to"))
    elif kind == "take_back":
        await room.take_back(member)
    elif kind == "end":
        await room.close(member)
    elif kind == "ping":
        member.reply({"type": "pong", "request": _request_id(message)})
    elif kind == "join":
        raise ProblemError(409, "already joined", [{"loc": ["type"], "msg": "one join per socket"}])
    else:
        raise ProblemError(422, "unknown message type; expected state, follow, hand, take_back, end or ping",
                           [{"loc": ["type"], "msg": f"unknown message type {kind!r}"}])


# -- validating a state ---------------------------------------------------------------------------------
async def _state_fields(room: Room, message: dict[str, Any], memo: dict[str, Any]) -> dict[str, Any]:
    """The state fields of ``message``, validated; ProblemError 422 (or 404 for an unknown robot id)."""
    present = [key for key in ("robot", "q", "step", "camera", "view") if key in message]
    if not present:
        raise ProblemError(422, "a state has at least one of robot, q, step, camera, view", [{"loc": ["type"], "msg": "empty state"}])
    fields = {key: message[key] for key in present}
    errors: list[dict[str, Any]] = []
    robot = None
    if "robot" in fields:
        if not isinstance(fields["robot"], (str, dict)):
            raise ProblemError(422, "robot must be a spec object or a built-in robot id", [{"loc": ["robot"], "msg": "expected an object or a string"}])
        robot = await _robot(fields["robot"], memo)
    if fields.get("q") is not None:
        if robot is None:
            spec = await room.robot_spec()
            if spec is None:
                raise ProblemError(409, "send a robot before (or with) q", [{"loc": ["q"], "msg": "no robot yet"}])
            robot = await _robot(spec, memo)
        errors += _vector_problems(fields["q"], ["q"], robot.dof)
    if "step" in fields:
        errors += _step_problems(fields["step"])
    if fields.get("camera") is not None:
        errors += _camera_problems(fields["camera"])
    if fields.get("view") is not None:
        errors += _view_problems(fields["view"])
    if errors:
        raise ProblemError(422, errors[0]["msg"] if len(errors) == 1 else f"{len(errors)} problems in the state", errors)
    if fields.get("q") is not None:
        fields["q"] = [float(v) for v in fields["q"]]
    return fields


async def _robot(spec: str | dict[str, Any], memo: dict[str, Any]):
    """The validated robot (the REST API's validation), remembered for this socket's next states."""
    key = spec if isinstance(spec, str) else json.dumps(spec, sort_keys=True)
    if key not in memo:
        robot = await run_in_threadpool(robot_from_request, spec)  # a new spec compiles for up to a few hundred ms
        if len(memo) >= ROBOT_MEMO:
            memo.pop(next(iter(memo)))
        memo[key] = robot
    return memo[key]


def _number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _vector_problems(value: Any, loc: list, length: int) -> list[dict[str, Any]]:
    if not isinstance(value, list) or len(value) != length:
        return [{"loc": loc, "msg": f"expected a list of {length} numbers"}]
    return [{"loc": [*loc, i], "msg": "expected a finite number"} for i, v in enumerate(value) if not _number(v)]


def _step_problems(step: Any) -> list[dict[str, Any]]:
    if step is None or (isinstance(step, str) and len(step) <= STEP_MAX) or (isinstance(step, int) and not isinstance(step, bool) and step >= 0):
        return []
    return [{"loc": ["step"], "msg": f"expected a step title (at most {STEP_MAX} characters) or index (≥ 0)"}]


def _camera_problems(camera: Any) -> list[dict[str, Any]]:
    if not isinstance(camera, dict):
        return [{"loc": ["camera"], "msg": "expected an object with position, look_at, up (and fov)"}]
    errors = [{"loc": ["camera", key], "msg": "unknown camera field; expected position, look_at, up or fov"}
              for key in camera if key not in (*CAMERA_VECTORS, "fov")]
    for key in CAMERA_VECTORS:
        if key in camera:
            errors += _vector_problems(camera[key], ["camera", key], 3)
    if "fov" in camera and not (_number(camera["fov"]) and 0 < camera["fov"] < math.pi):
        errors.append({"loc": ["camera", "fov"], "msg": "expected a vertical field of view in radians, in (0, π)"})
    return errors


def _view_problems(view: Any) -> list[dict[str, Any]]:
    if not isinstance(view, dict) or len(view) > VIEW_KEYS_MAX:
        return [{"loc": ["view"], "msg": f"expected an object of at most {VIEW_KEYS_MAX} settings"}]
    return [{"loc": ["view", key], "msg": "expected a boolean, a finite number, a short string or null"}
            for key, value in view.items()
            if not (len(key) <= 40 and (value is None or isinstance(value, bool) or _number(value) or (isinstance(value, str) and len(value) <= 100)))]


# -- sending and receiving ------------------------------------------------------------------------------
def _parse_message(text: str, limit: int) -> dict[str, Any]:
    """The page session's parsing rules (size cap, strict JSON, an object); deep nesting is malformed too."""
    try:
        return parse_message(text, limit)
    except RecursionError:
        raise ProblemError(400, "the message is not valid JSON", [{"loc": ["body"], "msg": "malformed JSON"}]) from None


def _request_id(message: dict[str, Any]) -> Any:
    """The message's ``request`` id, sent back with its answer: a short string or a finite number, else None."""
    value = message.get("request")
    if isinstance(value, str) and len(value) <= 100 or _number(value):
        return value
    return None


def _problem_message(problem: ProblemError, text: str | None) -> dict[str, Any]:
    request = None
    if text is not None and len(text) <= 64 * 1024:
        with contextlib.suppress(Exception):
            request = _request_id(json.loads(text))
    return {"type": "problem", "request": request, "problem": problem_body(problem.status, problem.detail, problem.errors)}


async def _send_problem(websocket: WebSocket, problem: ProblemError, text: str | None) -> None:
    """Before the join (no outbox yet): best effort, a socket that has gone is noticed at the next receive."""
    with contextlib.suppress(Exception):
        await websocket.send_text(json.dumps(_problem_message(problem, text)))


async def _refuse(websocket: WebSocket, problem: ProblemError, close_code: int, text: str | None = None) -> None:
    with contextlib.suppress(Exception):
        async with asyncio.timeout(CLOSE_TIMEOUT_S):
            await websocket.send_text(json.dumps(_problem_message(problem, text)))
            await websocket.close(close_code)
