"""One arm in one viser scene: links, joint axes, DH frames, the manipulability ellipsoid, the tool gizmo.

What is drawn, in the base frame, under one node (:data:`ARM`) turned so that
gravity points down on screen (the planar arms, gravity −y, hang in a vertical
plane; a robot without gravity keeps its z up), above a floor grid:

* the links: every translation of the DH chain and of the extra bodies
  (:mod:`app.numeric.skeleton`), so a row's d and a show as the two legs of an L;
* each joint's axis where it acts: a cylinder along the axis of a revolute
  joint, a prism along the direction of a prismatic one (its length the current
  extension);
* the DH frames o_k x_k y_k z_k as labelled triads (toggle), the base and the
  end-effector frames always;
* the linear-velocity manipulability ellipsoid {v = J_v q̇ : ‖q̇‖ ≤ 1} at the
  tool: its axes are the left singular vectors of J_v and its radii the
  singular values (drawn at :data:`ELLIPSOID_SECONDS` s of motion);
* colours that turn from blue to warning-red as the arm nears a singular set;
* on request, the reachable workspace: tool positions of sampled configurations
  as a point cloud coloured by manipulability (viridis);
* on request, the DH frame assignment of an imported URDF (at q = 0): each joint
  axis as a long line, the normal between consecutive axes that placed each
  frame (coloured by its case: skew, parallel, intersecting, coincident) and
  the frames F_0 … F_n being placed, labelled ``F0`` … ``Fn``.

:meth:`ArmScene.poses` reads back what viser holds for each frame, which is
what it sends to the browser.
"""

from __future__ import annotations

import asyncio
import threading
from typing import Any

import numpy as np

from app.numeric.kinematics import ChainKinematics, chain_kinematics, frames_to_array, jacobian_from
from app.numeric.numeric_robot import NumericRobot
from app.numeric.skeleton import Skeleton

ARM = "/arm"  # the robot's nodes hang under this frame: base coordinates, turned by ArmScene.display
ELLIPSOID_SECONDS = 0.25  # the ellipsoid shows the tool velocities reachable in this time at unit joint speed
SAFE = np.array([59, 111, 216])  # link colour far from a singularity
WARNING = np.array([220, 38, 38])  # link colour at a singularity
AXIS_COLOR = (90, 98, 112)
PRISM_COLOR = (214, 137, 16)
ELLIPSOID_COLOR = (16, 163, 127)
# matplotlib's viridis at 33 evenly spaced points (dark purple → yellow), interpolated linearly: the workspace colours
VIRIDIS = np.array([(68, 1, 84), (71, 13, 96), (72, 24, 106), (72, 35, 116), (71, 45, 123), (69, 55, 129), (66, 64, 134),
                    (62, 73, 137), (59, 82, 139), (55, 91, 141), (51, 99, 141), (47, 107, 142), (44, 114, 142),
                    (41, 122, 142), (38, 130, 142), (35, 137, 142), (33, 145, 140), (31, 152, 139), (31, 160, 136),
                    (34, 167, 133), (40, 174, 128), (50, 182, 122), (63, 188, 115), (78, 195, 107), (94, 201, 98),
                    (112, 207, 87), (132, 212, 75), (152, 216, 62), (173, 220, 48), (194, 223, 35), (216, 226, 25),
                    (236, 229, 27), (253, 231, 37)], dtype=float)
ASSIGNMENT_AXIS_COLOR = (120, 120, 120)
NORMAL_COLORS = {"skew": (217, 70, 239), "parallel": (234, 88, 12), "intersecting": (22, 163, 74), "coincident": (100, 116, 139)}
WORKSPACE_POINT_SIZE = 0.009  # × the arm's characteristic length
WORKSPACE_COLOR_PERCENTILE = 95  # μ at this percentile of the samples is yellow (a 6-axis μ is skewed: a few large values)


def quaternion_wxyz(R: np.ndarray) -> np.ndarray:
    """The unit quaternion (w, x, y, z) of a rotation matrix (Shepperd's method, w ≥ 0).

    >>> quaternion_wxyz(np.diag([1.0, -1.0, -1.0])).round(6).tolist()   # half turn about x
    [0.0, 1.0, 0.0, 0.0]
    """
    trace = R[0, 0] + R[1, 1] + R[2, 2]
    if trace > 0.0:
        s = 2.0 * np.sqrt(1.0 + trace)
        w, x, y, z = 0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        s = 2.0 * np.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        w, x, y, z = (R[2, 1] - R[1, 2]) / s, 0.25 * s, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s
    elif R[1, 1] > R[2, 2]:
        s = 2.0 * np.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2])
        w, x, y, z = (R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s, 0.25 * s, (R[1, 2] + R[2, 1]) / s
    else:
        s = 2.0 * np.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1])
        w, x, y, z = (R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, 0.25 * s
    quaternion = np.array([w, x, y, z])
    quaternion /= np.linalg.norm(quaternion)
    return quaternion if quaternion[0] >= 0.0 else -quaternion


def rotation_taking_z_to(u: np.ndarray) -> np.ndarray:
    """A rotation matrix whose third column is the unit vector u (for cylinders and prisms along u).

    >>> rotation_taking_z_to(np.array([1.0, 0.0, 0.0]))[:, 2].tolist()
    [1.0, 0.0, 0.0]
    """
    u = u / np.linalg.norm(u)
    helper = np.array([1.0, 0.0, 0.0]) if abs(u[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, u)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(u, x), u])


def up_direction(gravity: np.ndarray) -> np.ndarray:
    """The unit vector against gravity (up on screen), +z when there is no gravity.

    >>> up_direction(np.array([0.0, -9.81, 0.0])).tolist(), up_direction(np.zeros(3)).tolist()
    ([0.0, 1.0, 0.0], [0.0, 0.0, 1.0])
    """
    g = np.asarray(gravity, dtype=float)
    norm = np.linalg.norm(g)
    return -g / norm + 0.0 if norm > 0 else np.array([0.0, 0.0, 1.0])  # + 0.0: no negative zeros


def smallest_rotation(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The rotation matrix taking the unit vector a to the unit vector b about the axis a × b (Rodrigues); a half turn
    about an axis normal to a when b = −a.

    >>> np.round(smallest_rotation(np.array([0.0, 1.0, 0.0]), np.array([0.0, 0.0, 1.0])) @ [1.0, 1.0, 0.0], 12).tolist()
    [1.0, 0.0, 1.0]
    """
    axis, cosine = np.cross(a, b), float(np.dot(a, b))
    sine = float(np.linalg.norm(axis))
    if sine < 1e-12:
        if cosine > 0:
            return np.eye(3)
        normal = rotation_taking_z_to(a)[:, 0]  # any unit vector normal to a
        return 2.0 * np.outer(normal, normal) - np.eye(3)
    k = axis / sine
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + sine * K + (1.0 - cosine) * K @ K


def viridis(values: np.ndarray, low: float, high: float) -> np.ndarray:
    """RGB (uint8, one row per value) of viridis with ``low`` dark purple and ``high`` yellow (clipped outside).

    >>> viridis(np.array([0.0, 0.5, 1.0, 2.0]), 0.0, 1.0).tolist()
    [[68, 1, 84], [33, 145, 140], [253, 231, 37], [253, 231, 37]]
    """
    values = np.asarray(values, dtype=float)
    span = high - low
    x = np.clip((values - low) / span, 0.0, 1.0) if span > 0 else np.zeros_like(values)
    x = np.nan_to_num(x, nan=0.0)
    position = x * (len(VIRIDIS) - 1)
    lower = np.minimum(position.astype(int), len(VIRIDIS) - 2)
    weight = (position - lower)[:, None]
    return np.round((1.0 - weight) * VIRIDIS[lower] + weight * VIRIDIS[lower + 1]).astype(np.uint8)


def workspace_color_top(manipulability: np.ndarray) -> float:
    """The manipulability drawn yellow: the :data:`WORKSPACE_COLOR_PERCENTILE` th percentile of the samples (0 for none)."""
    values = np.asarray(manipulability, dtype=float)
    return float(np.percentile(values, WORKSPACE_COLOR_PERCENTILE)) if values.size else 0.0


def warning_color(severity: float) -> tuple[int, int, int]:
    """Blue at severity 0 (far from any singular set) to red at 1 (on one).

    >>> warning_color(0.0), warning_color(1.0)
    ((59, 111, 216), (220, 38, 38))
    """
    s = min(1.0, max(0.0, float(severity)))
    return tuple(int(round(c)) for c in (1.0 - s) * SAFE + s * WARNING)


class ArmScene:
    """The drawing of one NumericRobot in one viser ``SceneApi`` (a client's own scene)."""

    def __init__(self, scene: Any, arm: NumericRobot, q: Any, on_drag=None):
        self.scene = scene
        self.arm = arm
        self.skeleton = Skeleton(arm.compiled)
        self.show_frames = True
        self.show_ellipsoid = True
        self._on_drag = on_drag
        self._dragging = False
        self._gizmo_events = 0  # gizmo callbacks seen, in the order viser received their messages
        self._gizmo_delivered = 0  # the newest of them handed to on_drag (an older one arriving later is dropped)
        self._gizmo_lock = threading.Lock()
        self.workspace = None  # the reachable-workspace point cloud, when shown
        self.assignment: list[Any] = []  # the nodes of the DH frame assignment, when shown
        self._build(np.asarray(q, dtype=float))

    # -- construction -------------------------------------------------------------------------
    def _build(self, q: np.ndarray) -> None:
        scene = self.scene
        previous = dict(scene._handle_from_node_name)  # viser private (guarded in tests/viewer/test_scene_rebuild.py)
        scene.set_up_direction("+z")
        # base coordinates → the screen's: the smallest turn taking "up" (against gravity) to +z
        self.display = smallest_rotation(up_direction(self.arm.compiled.gravity), np.array([0.0, 0.0, 1.0]))
        scene.add_frame(ARM, show_axes=False, wxyz=quaternion_wxyz(self.display))
        frames = self.arm.frames(q)
        length = max(self.arm.characteristic_length(q), 0.1)
        self.length = length
        triad = 0.12 * length
        scene.add_grid("/floor", width=4 * length, height=4 * length, cell_size=length / 10, section_size=length / 2,
                       position=(0.0, 0.0, self._floor_height(q)))
        scene.add_frame(f"{ARM}/base", axes_length=1.6 * triad, axes_radius=triad / 14)
        scene.add_label(f"{ARM}/base/label", "0", position=(0.0, 0.0, -triad * 0.4))
        self.frames = []
        for k in range(1, self.arm.n + 1):
            last = k == self.arm.n
            handle = scene.add_frame(f"{ARM}/frames/{k}", axes_length=(1.6 if last else 1.0) * triad, axes_radius=triad / (14 if last else 20),
                                     origin_radius=triad / 8)
            scene.add_label(f"{ARM}/frames/{k}/label", str(k), position=(triad * 0.15, triad * 0.15, triad * 0.15))
            self.frames.append(handle)
        segments = self.skeleton.segments(q)
        self.links = scene.add_line_segments(f"{ARM}/links", points=segments, colors=SAFE.astype(np.uint8), thickness=0.02 * length,
                                             thickness_units="world")
        radius = 0.035 * length
        self.axes = []
        for m, rotation in enumerate(self.arm.compiled.main_rotation):
            if rotation:
                handle = scene.add_cylinder(f"{ARM}/axes/{m + 1}", radius=radius, height=4 * radius, color=AXIS_COLOR)
            else:
                handle = scene.add_box(f"{ARM}/axes/{m + 1}", dimensions=(1.4 * radius, 1.4 * radius, 1.0), color=PRISM_COLOR)
            self.axes.append(handle)
        self.ellipsoid = scene.add_icosphere(f"{ARM}/ellipsoid", radius=1.0, color=ELLIPSOID_COLOR, opacity=0.35, subdivisions=3,
                                             cast_shadow=False, receive_shadow=False)
        self.gizmo = scene.add_transform_controls(f"{ARM}/tool_gizmo", scale=0.45 * length, depth_test=False,
                                                  position=frames[-1][:3, 3], wxyz=quaternion_wxyz(frames[-1][:3, :3]))
        self.gizmo.on_update(self._gizmo_moved)
        self.update(q, severity=0.0)
        remove_unreplaced(scene, previous)

    @property
    def hangs(self) -> bool:
        """Turned on screen (gravity is not the base's −z): such an arm swings about its base and may hang below it."""
        return not np.allclose(self.display, np.eye(3))

    def _floor_height(self, q: np.ndarray) -> float:
        """On screen: just below the lowest point of the arm at its first pose, never above the base, and below its
        reach when it hangs."""
        points = self.skeleton.points(q) @ self.display.T
        lowest = min(0.0, points[:, 2].min(), -self.length if self.hangs else 0.0)
        return float(lowest) - 0.002

    # -- updates ------------------------------------------------------------------------------
    def update(self, q: Any, severity: float, move_gizmo: bool = True) -> None:
        """Redraw at q; ``severity`` in [0, 1] sets the warning colour."""
        q = np.asarray(q, dtype=float)
        chain = chain_kinematics(self.arm.compiled, q)
        frames = frames_to_array(chain.frames)
        J = jacobian_from(self.arm.compiled, chain)
        for handle, T in zip(self.frames, frames):
            handle.position = T[:3, 3]
            handle.wxyz = quaternion_wxyz(T[:3, :3])
            handle.visible = self.show_frames or handle is self.frames[-1]
        self.links.points = self.skeleton.segments(q)
        self.links.colors = np.array(warning_color(severity), dtype=np.uint8)
        self._update_axes(chain)
        self._update_ellipsoid(frames[-1], J)
        if move_gizmo and not self._dragging:
            self.gizmo.position = frames[-1][:3, 3]
            self.gizmo.wxyz = quaternion_wxyz(frames[-1][:3, :3])

    def _update_axes(self, chain: ChainKinematics) -> None:
        for handle, rotation, axis, value in zip(self.axes, self.arm.compiled.main_rotation, chain.axes, chain.values):
            handle.wxyz, handle.position, extent = self._axis_pose(rotation, axis, value)
            if extent is not None:
                handle.scale = (1.0, 1.0, extent)

    def _axis_pose(self, rotation: bool, axis, value: float) -> tuple[np.ndarray, np.ndarray, float | None]:
        """(wxyz, position, prism length or None) of a joint's axis marker: a cylinder on a revolute axis, a prism
        spanning the current extension of a prismatic one."""
        u, p = np.array(axis[:3]), np.array(axis[3:])
        wxyz = quaternion_wxyz(rotation_taking_z_to(u))
        if rotation:
            return wxyz, p, None
        return wxyz, p + 0.5 * value * u, max(abs(value), 0.02 * self.length)

    def _update_ellipsoid(self, T_tool: np.ndarray, J: np.ndarray) -> None:
        U, sigma, _ = np.linalg.svd(J[:3], full_matrices=True)
        radii = np.zeros(3)
        radii[: sigma.size] = sigma[:3]
        if np.linalg.det(U) < 0:
            U[:, 2] = -U[:, 2]
        self.ellipsoid.position = T_tool[:3, 3]
        self.ellipsoid.wxyz = quaternion_wxyz(U)
        self.ellipsoid.scale = tuple(float(r) for r in np.maximum(ELLIPSOID_SECONDS * radii, 1e-3 * self.length))
        self.ellipsoid.visible = self.show_ellipsoid

    def set_view(self, frames: bool, ellipsoid: bool) -> None:
        self.show_frames, self.show_ellipsoid = frames, ellipsoid
        for handle in self.frames[:-1]:
            handle.visible = frames
        self.ellipsoid.visible = ellipsoid

    # -- the reachable workspace ---------------------------------------------------------------
    def show_workspace(self, positions: np.ndarray, manipulability: np.ndarray) -> None:
        """Tool positions of sampled configurations as points coloured by manipulability (viridis from 0, dark purple, to
        :func:`workspace_color_top`, yellow, and above)."""
        self.clear_workspace()
        positions = np.asarray(positions, dtype=float).reshape(-1, 3)
        manipulability = np.asarray(manipulability, dtype=float).reshape(-1)
        colors = viridis(manipulability, 0.0, workspace_color_top(manipulability))
        self.workspace = self.scene.add_point_cloud(f"{ARM}/workspace", points=positions, colors=colors,
                                                    point_size=WORKSPACE_POINT_SIZE * self.length, point_shape="circle",
                                                    precision="float32", point_shading="flat")

    def clear_workspace(self) -> None:
        if self.workspace is not None:
            self.workspace.remove()
            self.workspace = None

    def workspace_state(self, points: bool = False) -> dict[str, Any] | None:
        """The point cloud as viser holds it: its size and point size, and with ``points`` its positions and colours."""
        cloud = self.workspace
        if cloud is None:
            return None
        positions = np.asarray(cloud.points, dtype=float)
        state: dict[str, Any] = {"points": int(positions.shape[0]), "point_size": float(cloud.point_size)}
        if points:
            state["positions"] = positions.tolist()
            state["colors"] = np.asarray(cloud.colors).astype(int).tolist()
        return state

    # -- the DH frame assignment of an imported URDF ----------------------------------------------
    def show_assignment(self, geometry: dict[str, Any]) -> None:
        """Draw ``geometry`` (the ``frames`` of a URDF import, in frame 0 at q = 0): axes, normals, frames."""
        self.clear_assignment()
        scene, length = self.scene, self.length
        reach = 1.5 * length
        axes = np.array([[np.asarray(a["point"]) - reach * np.asarray(a["direction"]),
                          np.asarray(a["point"]) + reach * np.asarray(a["direction"])] for a in geometry["axes"]], dtype=float)
        nodes = [scene.add_line_segments(f"{ARM}/assignment/axes", points=axes, colors=np.array(ASSIGNMENT_AXIS_COLOR, dtype=np.uint8),
                                         thickness=0.006 * length, thickness_units="world")]
        for i, normal in enumerate(geometry["normals"], start=1):
            segment = np.array([[normal["start"], normal["end"]]], dtype=float)
            if np.linalg.norm(segment[0, 1] - segment[0, 0]) < 1e-9:
                continue  # intersecting and coincident axes: the normal is a point, o_i itself
            nodes.append(scene.add_line_segments(f"{ARM}/assignment/normals/{i}", points=segment,
                                                 colors=np.array(NORMAL_COLORS[normal["case"]], dtype=np.uint8),
                                                 thickness=0.012 * length, thickness_units="world"))
        triad = 0.1 * length
        for k, F in enumerate(geometry["frames"]):
            F = np.asarray(F, dtype=float)
            nodes.append(scene.add_frame(f"{ARM}/assignment/frames/{k}", axes_length=triad, axes_radius=triad / 25,
                                         position=F[:3, 3], wxyz=quaternion_wxyz(F[:3, :3])))
            nodes.append(scene.add_label(f"{ARM}/assignment/frames/{k}/label", f"F{k}", position=(-0.2 * triad, -0.2 * triad, 0.0)))
        self.assignment = nodes

    def clear_assignment(self) -> None:
        for node in self.assignment:
            node.remove()
        self.assignment = []

    def assignment_state(self) -> dict[str, Any] | None:
        """What viser holds of the assignment: the axis segments and the frame origins (for tests)."""
        if not self.assignment:
            return None
        frames = [h for h in self.assignment if h.name.startswith(f"{ARM}/assignment/frames/") and not h.name.endswith("label")]
        return {"axes": np.asarray(self.assignment[0].points, dtype=float).tolist(),
                "normals": sum(1 for h in self.assignment if "/normals/" in h.name),
                "frame_origins": [[float(v) for v in h.position] for h in frames]}

    # -- the tool gizmo -------------------------------------------------------------------------
    async def _gizmo_moved(self, event: Any) -> None:
        """viser awaits an async callback in the order its messages came, right after it set the pose they carry;
        a plain one runs later in its thread pool, where an "update" can run after its drag's "end" and read the
        pose that "end" snapped back to the tool (TransformControlsEvent carries no pose of its own).

        The pose is read while the drag is marked as under way: once it is marked ended, the steps still running in
        their threads snap the gizmo back to the tool (:meth:`update`), and a snap landing in the read would make the
        target the tool's pose instead of the one dragged to."""
        if event.phase != "end":
            self._dragging = True
        T = np.eye(4)
        T[:3, :3] = rotation_from_wxyz(np.asarray(self.gizmo.wxyz, dtype=float))
        T[:3, 3] = np.asarray(self.gizmo.position, dtype=float)
        if event.phase == "end":
            self._dragging = False
        if self._on_drag is None:
            return
        self._gizmo_events += 1
        await asyncio.to_thread(self._deliver_drag, self._gizmo_events, T, event.phase)  # the steps stay off viser's loop

    def _deliver_drag(self, number: int, T: np.ndarray, phase: str) -> None:
        with self._gizmo_lock:
            if number < self._gizmo_delivered:
                return  # a newer pose of the gizmo was already handled: this one would move the arm back
            self._gizmo_delivered = number
            self._on_drag(T, phase)

    # -- what the client was sent ---------------------------------------------------------------
    def poses(self) -> dict[str, dict[str, list[float]]]:
        """Position and orientation (wxyz) of each DH frame as viser holds them for this client."""
        return {f"frame {k}": {"position": [float(v) for v in h.position], "wxyz": [float(v) for v in h.wxyz]}
                for k, h in enumerate(self.frames, start=1)}

    def gizmo_pose(self) -> dict[str, Any]:
        """The tool gizmo in the base frame, and the turn of the base frame on screen (``display_wxyz``)."""
        return {"position": [float(v) for v in self.gizmo.position], "wxyz": [float(v) for v in self.gizmo.wxyz],
                "scale": float(self.gizmo.scale), "display_wxyz": [float(v) for v in quaternion_wxyz(self.display)]}


def remove_unreplaced(scene: Any, previous: dict[str, Any]) -> None:
    """Remove the nodes of an earlier drawing (``previous``: viser's handles by name before it) that the new one
    did not create again, keeping the ancestors of new nodes and viser's world axes.

    A drawing replaces the earlier one node by node instead of after ``scene.reset()``: the browser keeps a
    node's pose across a remove and a create under the same name, and viser sends the pose of a replacement
    even when it is the default (an axis through the base) only while the old node still exists."""
    now = scene._handle_from_node_name
    created = [name for name, handle in now.items() if previous.get(name) is not handle]
    for name, handle in previous.items():
        if name == "/WorldAxes" or handle._impl.removed or now.get(name) is not handle:
            continue
        if any(other.startswith(name + "/") for other in created):
            continue
        handle.remove()


def rotation_from_wxyz(wxyz: np.ndarray) -> np.ndarray:
    """The rotation matrix of a unit quaternion (w, x, y, z).

    >>> R = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    >>> bool(np.allclose(rotation_from_wxyz(quaternion_wxyz(R)), R))
    True
    """
    w, x, y, z = wxyz / np.linalg.norm(wxyz)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])
