"""The arm as line segments: every translation of the DH chain and of the extra bodies, for drawing.

A DH row translates along z_{i−1} by d_i and then along x_i by a_i (standard
convention; the modified convention along x_{i−1} by a_{i−1} and then z_i by
d_i), so the segments between the frame origins show the book's d and a
directly: a row with both draws an L.  Closed chains (the five-bar's
extra bodies) are drawn from their parent frame along their own rows.

The segments come from the robot's own motion program
(:mod:`app.numeric.compile`) with a marker after every translation: the
positions are those :func:`~app.numeric.kinematics.run_program` computes,
never a second implementation of the transforms.

>>> from app.model import load_robot
>>> from app.numeric.compile import compile_robot
>>> skeleton = Skeleton(compile_robot(load_robot("planar-2r")))
>>> skeleton.segments([0.0, 0.0]).round(6).tolist()   # base → o1 → o2 along x: l1 = 1, l2 = 0.8
[[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]], [[1.0, 0.0, 0.0], [1.8, 0.0, 0.0]]]
"""

from __future__ import annotations

from typing import Any

import numpy as np

from app.numeric.kinematics import check_vector, motion_values, run_program
from app.numeric.program import BODY, LOAD, TRANS_X, TRANS_Z, VAR_TX, VAR_TZ, Compiled

_TRANSLATIONS = {TRANS_X, TRANS_Z, VAR_TX, VAR_TZ}
_MIN_LENGTH = 1e-9


class Skeleton:
    """The segments of one compiled robot, evaluated at any configuration with :meth:`segments`."""

    def __init__(self, model: Compiled):
        self._model = model
        program: list[tuple[int, Any]] = [(BODY, -1)]  # the base origin starts the first polyline
        starts = [0]  # indices (into the recorded points) where a new polyline begins
        marks = 1
        for code, arg in model.program:
            if code == BODY:
                continue  # the bodies' own frames are not needed here
            program.append((code, arg))
            if code == LOAD:
                starts.append(marks)
                program.append((BODY, -1))
                marks += 1
            elif code in _TRANSLATIONS:
                program.append((BODY, -1))
                marks += 1
        self._program = tuple(program)
        self._pairs = [(i - 1, i) for i in range(1, marks) if i not in starts]

    def points(self, q: Any) -> np.ndarray:
        """The recorded positions, (marks, 3), in the base frame."""
        values = motion_values(self._model, check_vector(q, self._model.n, "q"))
        _, _, recorded = run_program(self._program, values)
        return np.asarray(recorded, dtype=float).reshape(-1, 4, 4)[:, :3, 3]

    def segments(self, q: Any) -> np.ndarray:
        """The non-degenerate segments, (k, 2, 3): each translation of the chain and bodies at q."""
        points = self.points(q)
        pairs = np.array(self._pairs, dtype=int).reshape(-1, 2)
        segments = points[pairs]
        lengths = np.linalg.norm(segments[:, 1] - segments[:, 0], axis=1)
        return segments[lengths > _MIN_LENGTH]
