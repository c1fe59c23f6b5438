"""One browser tab's page session: its robot, its configuration, its 3D scene and its singularity banner.

The page talks to its session over one websocket (``/ws/session``,
:mod:`app.api.routes.session`); the protocol is documented in docs/api.md
("The page's session websocket").  Each message from the page is answered
by :meth:`PageSession.handle` with the reply to send back:

* ``{"type": "robot", "request", "robot": spec or built-in id}`` → ``robot``
  (joint names, types, limits, whether it has dynamics) or ``problem``
  (RFC 9457 body, located in the spec);
* ``{"type": "state", "seq", "q", "qd", "qdd"}`` → ``numbers``: the
  /api/evaluate answer (the same function), the named singular set the arm is
  near (:mod:`app.numeric.singular_sets`) and a severity in [0, 1]; the 3D
  scene is redrawn at q;
* ``{"type": "view", "frames", "ellipsoid"}`` → nothing; toggles the scene;
* ``{"type": "workspace", "samples", "seed"}`` → ``workspace``: that many
  configurations drawn within the joint limits (:func:`app.numeric.plots.workspace_sample`),
  their tool positions drawn as a point cloud coloured by manipulability;
  ``{"type": "workspace", "clear": true}`` removes it (so does a new robot);
* ``{"type": "assignment", "axes", "normals", "frames"}`` (the ``frames`` of a
  URDF import, checked by the route) → ``assignment``: the DH frame assignment
  drawn in the 3D view; ``{"type": "assignment", "clear": true}`` removes it
  (so does a new robot);
* ``{"type": "ik_solutions", "show": true}`` → ``ik_solutions``: every
  inverse-kinematics solution (:func:`app.numeric.ik_closed.inverse_kinematics_answer`)
  for the current target (the gizmo's, when the last move was a drag; else the
  pose at q), which of them is q itself (``current``), and each other one drawn
  as a translucent ghost arm (:mod:`app.viewer.ghosts`); a click on a ghost
  pushes ``ik_pick`` with its index and q; ``"show": false`` removes the ghosts.
  Each degenerate case names the singular set of the kinematics derivation it is
  (``degenerate_sets``, :mod:`app.numeric.ik_sets`, the same sets as the banner);
  while the derivation has not arrived they are ``unavailable``, and when it
  arrives a fresh ``ik_solutions`` is pushed (with ``"refresh": true``).

Dragging the tool gizmo in the 3D view runs damped least squares
(:mod:`app.numeric.ik`) and pushes an ``ik`` message with the new q.

The viser client of the tab attaches with :meth:`attach` when its websocket
arrives (:mod:`app.viewer.hub`).  viser calls back from its own thread, so
the state is guarded by one lock, and pushes to the page go through
``push``, which the route makes thread-safe.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from app.model.robot import Robot
from app.numeric.evaluate import compiled_robot, evaluate
from app.numeric.ik import solve_toward
from app.numeric.ik_closed import inverse_kinematics_answer
from app.numeric.metrics import NEAR_SINGULAR_DISTANCE
from app.numeric.per_arm import home_of, singular_sets_of
from app.numeric.plots import workspace_sample
from app.numeric.singular_sets import WARNING_DISTANCE, SingularSets
from app.viewer.ghosts import SolutionGhosts, drawn_solution
from app.viewer.scene import ArmScene, workspace_color_top

Push = Callable[[dict[str, Any]], None]
SETS_PENDING = "the kinematics derivation's singular sets have not arrived yet (they are named when it does)"
CAMERA_REPORT_INTERVAL = 0.1  # s: camera reports to the page at most 10 a second


class PageSession:
    def __init__(self, sid: str, push: Push, draggable: bool = True):
        self.sid = sid
        self.push = push
        self.draggable = draggable  # a room's shared scene (app.viewer.stage) is moved by the room alone
        self.robot: Robot | None = None
        self.arm = None
        self.q = np.zeros(0)
        self.qd: list[float] | None = None
        self.qdd: list[float] | None = None
        self.singular_sets: SingularSets | None = None
        self.seq: Any = None  # the seq of the page's last state, echoed when the banner is refreshed
        self.client: Any = None
        self.scene: ArmScene | None = None
        self.show_frames = True
        self.show_ellipsoid = True
        self.workspace: dict[str, Any] | None = None  # the sampled workspace shown in the scene (kept across viewer reconnects)
        self.assignment: dict[str, Any] | None = None  # the DH frame assignment shown in the scene (likewise)
        self.ik_shown = False  # the page shows its IK solutions: ghosts are drawn
        self.ik_target: np.ndarray | None = None  # the gizmo's target when the last move was a drag (else the pose at q)
        self.ik_answer: dict[str, Any] | None = None  # the solutions last sent (their ghosts are drawn)
        self.ghosts: SolutionGhosts | None = None
        self._lock = threading.RLock()
        self._camera_reported = 0.0

    # -- the page's messages ----------------------------------------------------------------------
    def set_robot(self, robot: Robot) -> dict[str, Any]:
        """Make ``robot`` (validated) the session's robot at its home configuration; the ``robot`` reply."""
        arm = compiled_robot(robot)
        with self._lock:
            self.robot, self.arm = robot, arm
            self.q = np.array(home_of(arm))
            self.qd = self.qdd = None
            self.singular_sets = None
            self.seq = None
            self.workspace = None  # another robot's workspace means nothing for this one
            self.assignment = None
            self.ik_target = self.ik_answer = None
            self._rebuild_scene()
        return {
            "name": robot.name,
            "dof": robot.dof,
            "convention": robot.convention,
            "joints": [{"name": name, "type": kind, "limits": list(limits)}
                       for name, kind, limits in zip(arm.joint_names, arm.joint_types, arm.limits)],
            "has_dynamics": arm.has_dynamics,
            "parameters": dict(arm.parameters),
            "home": [float(v) for v in self.q],
        }

    def set_state(self, q: Any, qd: Any = None, qdd: Any = None) -> dict[str, Any]:
        """Move to (q, q̇, q̈): the numbers message body (without type and seq); ValueError for bad vectors."""
        with self._lock:
            if self.robot is None:
                raise ValueError("send a robot before a state")
            numbers = evaluate(self.robot, q, qd, qdd)  # validates the vectors, same answer as /api/evaluate
            self.q, self.qd, self.qdd = np.asarray(q, dtype=float), qd, qdd
            self.ik_target = None  # the target is the pose at q again
            return self._numbers_message(numbers)

    def set_view(self, frames: bool, ellipsoid: bool) -> None:
        with self._lock:
            self.show_frames, self.show_ellipsoid = bool(frames), bool(ellipsoid)
            if self.scene is not None:
                self.scene.set_view(self.show_frames, self.show_ellipsoid)

    def show_workspace(self, samples: int, seed: int = 0) -> dict[str, Any] | None:
        """Sample the robot's reachable workspace and draw it; the ``workspace`` reply body (None if the robot changed
        meanwhile).  ValueError before a robot or for a bad sample count (checked by the route first)."""
        with self._lock:
            if self.arm is None:
                raise ValueError("send a robot before a workspace")
            arm = self.arm
        sample = workspace_sample(arm, samples, seed)  # milliseconds of numpy, outside the lock
        values = sample.manipulability
        summary = {
            "shown": True,
            "samples": int(samples),
            "seed": int(seed),
            "points": int(sample.positions.shape[0]),
            "manipulability": {"min": float(values.min()), "max": float(values.max())},
            "color_range": [0.0, workspace_color_top(values)],  # viridis: dark purple at 0, yellow at and above the top
            "bounds": {"min": sample.positions.min(axis=0).tolist(), "max": sample.positions.max(axis=0).tolist()},
            "colormap": "viridis",
        }
        with self._lock:
            if self.arm is not arm:
                return None
            self.workspace = {"positions": sample.positions, "manipulability": values, "summary": summary}
            if self.scene is not None:
                self.scene.show_workspace(sample.positions, values)
        return summary

    def clear_workspace(self) -> dict[str, Any]:
        with self._lock:
            self.workspace = None
            if self.scene is not None:
                self.scene.clear_workspace()
        return {"shown": False, "points": 0}

    def show_assignment(self, geometry: dict[str, Any] | None) -> dict[str, Any]:
        """Draw (or, with None, remove) the DH frame assignment of the robot; the ``assignment`` reply body."""
        with self._lock:
            if self.arm is None:
                raise ValueError("send a robot before a frame assignment")
            self.assignment = geometry
            if self.scene is not None:
                if geometry is None:
                    self.scene.clear_assignment()
                else:
                    self.scene.show_assignment(geometry)
        return {"shown": geometry is not None}

    def show_ik_solutions(self, show: bool) -> dict[str, Any] | None:
        """Every IK solution at the current target, the other ones drawn as ghosts; the ``ik_solutions`` reply body
        (None if the robot changed or the solutions were hidden meanwhile).  ValueError before a robot."""
        with self._lock:
            if self.arm is None:
                raise ValueError("send a robot before IK solutions")
            self.ik_shown = bool(show)
            if not show:
                self.ik_answer = None
                if self.ghosts is not None:
                    self.ghosts.clear()
                return {"shown": False}
            arm, q, target = self.arm, [float(v) for v in self.q], self.ik_target
            sets = self.singular_sets
        while True:
            # milliseconds in closed form, up to a second for the numeric seeds: outside the lock (viser's drags go on)
            tie = {"sets": sets, "unavailable": None if sets is not None else SETS_PENDING}
            answer = inverse_kinematics_answer(arm, T=target, **tie) if target is not None else inverse_kinematics_answer(arm, q=q, **tie)
            with self._lock:
                if self.arm is not arm or not self.ik_shown:
                    return None
                if self.singular_sets is not sets and answer["degenerate_sets"]:  # the derivation's sets arrived meanwhile
                    sets = self.singular_sets  # (and set_singularity saw no answer to refresh): name them
                    continue
                current = drawn_solution(arm, list(self.q), [s["q"] for s in answer["solutions"]])
                self.ik_answer = {**answer, "current": current, "target": "gizmo" if target is not None else "q"}
                self._draw_ghosts()
                return {"shown": True, **self.ik_answer}

    def _draw_ghosts(self) -> None:
        if self.ghosts is None or self.ik_answer is None:
            return
        current = self.ik_answer["current"]
        others = [(i, s["q"]) for i, s in enumerate(self.ik_answer["solutions"]) if i != current]
        with self.client.atomic():
            self.ghosts.show(others)

    def _ghost_clicked(self, index: int) -> None:
        """A click on a ghost in the 3D view: the page takes that solution (as a click in its list would)."""
        with self._lock:
            answer = self.ik_answer
            if answer is None or not 0 <= index < len(answer["solutions"]):
                return
            q = list(answer["solutions"][index]["q"])
        self.push({"type": "ik_pick", "index": index, "q": q})

    def set_singularity(self, robot: Robot, singularity: dict[str, Any]) -> dict[str, Any] | None:
        """Use the derivation's named singular sets (if ``robot`` is still current); a fresh numbers body."""
        with self._lock:
            arm = self.arm if robot is self.robot else None
        if arm is None:
            return None
        sets = singular_sets_of(robot, arm, singularity)
        with self._lock:
            if robot is not self.robot:
                return None
            self.singular_sets = sets
            numbers = self._numbers_message(evaluate(self.robot, self.q, self.qd, self.qdd))
            waiting = self.ik_shown and self.ik_answer is not None and any(
                entry["status"] == "unavailable" for entry in self.ik_answer["degenerate_sets"])
        if waiting:  # the degenerate cases listed can now name their singular sets
            reply = self.show_ik_solutions(True)
            if reply is not None:
                self.push({"type": "ik_solutions", "refresh": True, **reply})
        return numbers

    # -- the numbers, the banner and the scene -----------------------------------------------------
    def _numbers_message(self, numbers: dict[str, Any]) -> dict[str, Any]:
        singularity, severity = self._singularity(numbers)
        if self.scene is not None:
            with self.client.atomic():  # one wake-up of viser's loop and one frame for the whole arm, not one per node
                self.scene.update(self.q, severity)
        return {"numbers": numbers, "singularity": singularity, "severity": severity}

    def _singularity(self, numbers: dict[str, Any]) -> tuple[dict[str, Any] | None, float]:
        """The named singular set nearby (from the derivation) or, until it is known, the numeric estimate."""
        if self.singular_sets is not None and self.singular_sets.sets:
            near = self.singular_sets.nearest(list(self.q))
            return near, (near["severity"] if near else 0.0)
        distance = self.arm.metrics(self.q).singularity_distance
        severity = max(0.0, 1.0 - distance / WARNING_DISTANCE) if math.isfinite(distance) else 0.0
        if not numbers["near_singular"] or distance > NEAR_SINGULAR_DISTANCE and numbers["rank"] >= len(numbers["singular_values"]):
            return None, severity
        warning = next((w for w in numbers["warnings"] if "singular" in w), "near a singularity: the Jacobian is close to losing rank")
        title, _, description = warning.partition(": ")
        return {
            "title": title,
            "description": description,
            "condition_latex": "",
            "factor_latex": "\\sigma_{min}",
            "factor_value": numbers["singular_values"][-1] if numbers["singular_values"] else 0.0,
            "distance": math.degrees(distance),
            "distance_unit": "°",
            "severity": severity,
        }, severity

    def _rebuild_scene(self) -> None:
        if self.client is None or self.arm is None:
            self.scene = self.ghosts = None
            return
        self.scene = ArmScene(self.client.scene, self.arm, self.q, on_drag=self._dragged if self.draggable else None)
        self.scene.set_view(self.show_frames, self.show_ellipsoid)
        if self.workspace is not None:
            self.scene.show_workspace(self.workspace["positions"], self.workspace["manipulability"])
        if self.assignment is not None:
            self.scene.show_assignment(self.assignment)
        self.ghosts = SolutionGhosts(self.client.scene, self.arm, self.scene.length, on_pick=self._ghost_clicked)
        if self.ik_shown:
            self._draw_ghosts()
        point_camera(self.client, self.scene)

    # -- the 3D client ------------------------------------------------------------------------------
    def attach(self, client: Any) -> None:
        with self._lock:
            self.client = client
            self._rebuild_scene()
        client.camera.on_update(self._camera_moved)
        self.push({"type": "viewer", "connected": True})

    def set_camera(self, position=None, look_at=None, up=None) -> None:
        """Point this tab's 3D camera (a student following a room sees what the instructor sees)."""
        with self._lock:
            if self.client is None:
                return
            camera = self.client.camera
            if up is not None:
                camera.up_direction = tuple(up)
            if position is not None:
                camera.position = tuple(position)
            if look_at is not None:
                camera.look_at = tuple(look_at)

    def _camera_moved(self, camera: Any) -> None:
        """Tell the page where its camera is (at most every CAMERA_REPORT_INTERVAL s): an instructor's page sends it to the room."""
        now = time.monotonic()
        if now - self._camera_reported < CAMERA_REPORT_INTERVAL:
            return
        self._camera_reported = now
        self.push({"type": "camera", "position": [float(v) for v in camera.position], "look_at": [float(v) for v in camera.look_at],
                   "up": [float(v) for v in camera.up_direction]})

    def detach(self, client: Any) -> None:
        with self._lock:
            if self.client is None or self.client.client_id != client.client_id:
                return
            self.client = self.scene = self.ghosts = None
        self.push({"type": "viewer", "connected": False})

    def scene_state(self, points: bool = False) -> dict[str, Any]:
        """What the tab's 3D client holds now: its frame poses and the workspace cloud (with ``points``, its
        positions and colours) (for tests and debugging)."""
        with self._lock:
            return {
                "connected": self.client is not None,
                "robot": self.robot.name if self.robot else None,
                "q": [float(v) for v in self.q],
                "frames": self.scene.poses() if self.scene is not None else {},
                "gizmo": self.scene.gizmo_pose() if self.scene is not None else None,
                "camera": camera_state(self.client) if self.client is not None else None,
                "workspace": self.scene.workspace_state(points) if self.scene is not None else None,
                "assignment": self.scene.assignment_state() if self.scene is not None else None,
                "ik_ghosts": self.ghosts.state() if self.ghosts is not None else [],
            }

    def _dragged(self, T_target: np.ndarray, phase: str) -> None:
        """The student dragged the tool gizmo: damped least squares toward it, then tell the page."""
        with self._lock:
            if self.arm is None or self.scene is None:
                return
            step = solve_toward(self.arm, self.q, T_target)
            self.ik_target = np.array(T_target, dtype=float)  # the IK solutions are for this target now
            self.q = step.q
            numbers = evaluate(self.robot, self.q, self.qd, self.qdd)
            message = self._numbers_message(numbers)  # at the end of a drag this also snaps the gizmo back to the tool
        self.push({"type": "ik", "q": [float(v) for v in step.q], **message, "ik": {
            "plain_speed": finite(step.plain_speed), "damped_speed": finite(step.damped_speed),
            "stalled": step.stalled, "residual": step.residual, "phase": phase}})


def finite(value: float, cap: float = 1e12) -> float:
    """JSON has no infinity: the plain inverse's speed at an exact singularity is reported as the cap."""
    return value if math.isfinite(value) and value < cap else cap


def camera_state(client: Any) -> dict[str, Any]:
    """The camera as the browser last reported it (OpenCV convention: +z forward, +y down; fov vertical, rad)."""
    camera = client.camera
    return {"position": [float(v) for v in camera.position], "wxyz": [float(v) for v in camera.wxyz], "fov": float(camera.fov),
            "image_width": int(camera.image_width), "image_height": int(camera.image_height)}


def point_camera(client: Any, scene: ArmScene) -> None:
    """Look at the arm from the front-right, a little above, at a distance that fits it (an arm that hangs, at the
    middle of its swing)."""
    length = scene.length
    client.camera.up_direction = (0.0, 0.0, 1.0)
    if scene.hangs:
        client.camera.position = (0.9 * length, -1.9 * length, 0.55 * length)
        client.camera.look_at = (0.0, 0.0, -0.1 * length)
    else:
        client.camera.position = (1.0 * length, -1.25 * length, 0.8 * length)
        client.camera.look_at = (0.0, 0.0, 0.15 * length)
