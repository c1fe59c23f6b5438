"""The other inverse-kinematics solutions as translucent "ghost" arms in one viser scene.

Each ghost is one clickable mesh, a thin tube along every link segment of
the arm (:class:`app.numeric.skeleton.Skeleton`) at that solution's q, and a
small triad at its tool frame, under ``/arm/ik_ghosts/<index>`` (the base
frame, turned on screen like the arm itself).  The current configuration is
drawn as usual by :class:`app.viewer.scene.ArmScene`; a click on a ghost calls
``on_pick(index)`` (the session tells the page, which takes that solution).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from app.numeric.numeric_robot import NumericRobot
from app.numeric.skeleton import Skeleton
from app.viewer.scene import quaternion_wxyz

GHOST_ROOT = "/arm/ik_ghosts"
GHOST_COLOR = (124, 58, 237)  # violet: neither the arm's blue nor the warning red
GHOST_OPACITY = 0.3
TUBE_SIDES = 8
SAME_CONFIGURATION = 1e-3  # rad (m): a solution this close to q in every joint is the arm as drawn


def tube_mesh(segments: np.ndarray, radius: float, sides: int = TUBE_SIDES) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and triangles of an open prism of ``sides`` faces around each segment (k, 2, 3).

    Each segment contributes two rings of ``sides`` vertices, the first around
    its start and the second around its end, so the mean of each ring is the
    segment's end point (:func:`ring_centres` reads them back).

    >>> vertices, faces = tube_mesh(np.array([[[0.0, 0.0, 0.0], [0.0, 0.0, 1.0]]]), 0.1, sides=4)
    >>> vertices.shape, faces.shape, (ring_centres(vertices, 4).round(12) + 0.0).tolist()
    ((8, 3), (8, 3), [[0.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    """
    segments = np.asarray(segments, dtype=float).reshape(-1, 2, 3)
    angles = np.linspace(0.0, 2.0 * math.pi, sides, endpoint=False)
    vertices, faces = [], []
    for start, end in segments:
        axis = end - start
        axis /= np.linalg.norm(axis)
        helper = np.array([1.0, 0.0, 0.0]) if abs(axis[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        u = np.cross(axis, helper)
        u /= np.linalg.norm(u)
        v = np.cross(axis, u)
        ring = radius * (np.outer(np.cos(angles), u) + np.outer(np.sin(angles), v))
        base = len(vertices) * sides
        vertices += [start + ring, end + ring]
        for j in range(sides):
            a, b = base + j, base + (j + 1) % sides
            faces += [(a, b, b + sides), (a, b + sides, a + sides)]
    if not vertices:
        return np.zeros((0, 3)), np.zeros((0, 3), dtype=np.uint32)
    return np.vstack(vertices), np.array(faces, dtype=np.uint32)


def ring_centres(vertices: np.ndarray, sides: int = TUBE_SIDES) -> np.ndarray:
    """The centre of each ring of a :func:`tube_mesh`: the segments' end points, start and end in turn."""
    return np.asarray(vertices, dtype=float).reshape(-1, sides, 3).mean(axis=1)


def current_solution(q: Sequence[float], solutions: Sequence[Sequence[float]], kinds: Sequence[str]) -> int | None:
    """The index of the solution that is the configuration q itself (every joint within
    :data:`SAME_CONFIGURATION`, revolute angles modulo 2π), or None.

    >>> current_solution([0.1, 6.3], [[0.5, 0.0], [0.1, 0.0168]], ["R", "R"])
    1
    >>> current_solution([0.1, 0.2], [[0.5, 0.0]], ["R", "P"]) is None
    True
    """
    best, best_gap = None, SAME_CONFIGURATION
    for index, candidate in enumerate(solutions):
        gap = 0.0
        for value, other, kind in zip(q, candidate, kinds):
            difference = value - other
            if kind == "R":
                difference = math.remainder(difference, 2.0 * math.pi)
            gap = max(gap, abs(difference))
        if gap <= best_gap:
            best, best_gap = index, gap
    return best


def drawn_solution(arm: NumericRobot, q: Sequence[float], solutions: Sequence[Sequence[float]]) -> int | None:
    """The solution drawn as the arm itself: q's own (:func:`current_solution`) or, on a degenerate set where the
    list holds one representative of a family q belongs to (s5 = 0: θ6 = 0 is listed), the one whose links are
    where q's are (every segment end within 1e-9 of the arm's length), else None.

    >>> from app.model import load_robot
    >>> arm = NumericRobot.from_robot(load_robot("puma560"))
    >>> drawn_solution(arm, [0.3, -0.4, 0.5, 0.6, 0.0, 0.8], [[0.3, 1.6, 2.7, 0.0, 2.0, 1.4], [0.3, -0.4, 0.5, 1.4, 0.0, 0.0]])
    1
    """
    exact = current_solution(q, solutions, arm.joint_types)
    if exact is not None:
        return exact
    skeleton = Skeleton(arm.compiled)
    points = skeleton.points(list(q))
    tolerance = 1e-9 * max(1.0, arm.characteristic_length(list(q)))
    for index, candidate in enumerate(solutions):
        if np.abs(skeleton.points(list(candidate)) - points).max() <= tolerance:
            return index
    return None


class SolutionGhosts:
    """The ghost arms of one scene: :meth:`show` replaces them, :meth:`clear` removes them."""

    def __init__(self, scene: Any, arm: NumericRobot, length: float, on_pick: Callable[[int], None] | None = None):
        self.scene = scene
        self.arm = arm
        self.skeleton = Skeleton(arm.compiled)
        self.length = length
        self.on_pick = on_pick
        self.nodes: dict[int, tuple[Any, Any]] = {}  # solution index → (mesh, tool triad)

    def show(self, ghosts: Sequence[tuple[int, Sequence[float]]]) -> None:
        """Draw one ghost per (solution index, q)."""
        self.clear()
        radius, triad = 0.012 * self.length, 0.08 * self.length
        for index, q in ghosts:
            vertices, faces = tube_mesh(self.skeleton.segments(q), radius)
            mesh = self.scene.add_mesh_simple(f"{GHOST_ROOT}/{index}/links", vertices=vertices, faces=faces, color=GHOST_COLOR,
                                              opacity=GHOST_OPACITY, flat_shading=True, cast_shadow=False, receive_shadow=False)
            T = np.asarray(self.arm.end_pose(list(q)), dtype=float)
            tool = self.scene.add_frame(f"{GHOST_ROOT}/{index}/tool", axes_length=triad, axes_radius=triad / 20,
                                        position=T[:3, 3], wxyz=quaternion_wxyz(T[:3, :3]))
            if self.on_pick is not None:
                mesh.on_click(lambda _event, index=index: self.on_pick(index))
            self.nodes[index] = (mesh, tool)

    def clear(self) -> None:
        for mesh, tool in self.nodes.values():
            mesh.remove()
            tool.remove()
        self.nodes = {}

    def state(self) -> list[dict[str, Any]]:
        """What viser holds of each ghost: its solution index, the segment end points of its links (the ring centres of
        its tubes) and its tool frame (position, wxyz), for tests."""
        return [{"index": index, "points": ring_centres(mesh.vertices).tolist(),
                 "tool": {"position": [float(v) for v in tool.position], "wxyz": [float(v) for v in tool.wxyz]},
                 "opacity": mesh.opacity}
                for index, (mesh, tool) in sorted(self.nodes.items())]
