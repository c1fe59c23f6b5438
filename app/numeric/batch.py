"""Kinematics of N configurations at once: the motion program run on (N, 3) numpy arrays.

The same chain as :func:`app.numeric.kinematics.frames` and
:func:`app.numeric.kinematics.jacobian`, vectorised over configurations, for
workspace sampling and plots.

>>> from app.model import load_robot
>>> from app.numeric.compile import compile_robot
>>> batch_kinematics(compile_robot(load_robot("planar-3r")), np.zeros((4, 3))).jacobian.shape
(4, 6, 3)
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np

from app.numeric.kinematics import cross
from app.numeric.metrics import batch_manipulability
from app.numeric.program import (  # the instruction set of a motion program
    BODY,
    LOAD,
    ROT_X,
    ROT_Z,
    RX_HALF,
    RX_QUARTER,
    RZ_HALF,
    RZ_QUARTER,
    SAVE,
    TRANS_X,
    TRANS_Z,
    VAR_RX,
    VAR_RZ,
    VAR_TX,
    VAR_TZ,
    Compiled,
)


class BatchKinematics(NamedTuple):
    """Tool poses (N, 4, 4), geometric Jacobians (N, 6, n) and manipulability (N,) of N configurations."""

    T: np.ndarray
    jacobian: np.ndarray
    manipulability: np.ndarray


def run_program_batch(program: Sequence[tuple[int, Any]], vals: np.ndarray, stop: int):
    """:func:`~app.numeric.kinematics.run_program` vectorised over N configurations (``vals`` is (N, M)).

    Returns ``(X, Y, Z, P, axes)``: the tool frame's axes and origin, each
    (N, 3), and per variable motion of the serial chain the pair
    ``(u, p)`` of (N, 3) arrays.  Arrays are never modified in place.

    >>> X, Y, Z, P, axes = run_program_batch([(VAR_RZ, 0), (TRANS_X, 2.0), (SAVE, 1)], np.array([[0.0], [np.pi]]), 3)
    >>> P.round(12) + 0.0
    array([[ 2.,  0.,  0.],
           [-2.,  0.,  0.]])
    """
    N = vals.shape[0]
    X = np.broadcast_to(np.array([1.0, 0.0, 0.0]), (N, 3))
    Y = np.broadcast_to(np.array([0.0, 1.0, 0.0]), (N, 3))
    Z = np.broadcast_to(np.array([0.0, 0.0, 1.0]), (N, 3))
    P = np.zeros((N, 3))
    axes: list[tuple[np.ndarray, np.ndarray]] = []
    for code, arg in program[:stop]:
        if code == VAR_RZ or code == VAR_RX:
            v = vals[:, arg]
            c = np.cos(v)[:, None]
            s = np.sin(v)[:, None]
            if code == VAR_RZ:
                X, Y = c * X + s * Y, c * Y - s * X
                axes.append((Z, P))
            else:
                Y, Z = c * Y + s * Z, c * Z - s * Y
                axes.append((X, P))
        elif code == VAR_TZ or code == VAR_TX:
            u = Z if code == VAR_TZ else X
            axes.append((u, P))
            P = P + vals[:, arg][:, None] * u
        elif code == TRANS_X:
            P = P + arg * X
        elif code == TRANS_Z:
            P = P + arg * Z
        elif code == ROT_Z:
            c, s = arg
            X, Y = c * X + s * Y, c * Y - s * X
        elif code == ROT_X:
            c, s = arg
            Y, Z = c * Y + s * Z, c * Z - s * Y
        elif code == RZ_QUARTER:
            X, Y = (Y, -X) if arg > 0 else (-Y, X)
        elif code == RX_QUARTER:
            Y, Z = (Z, -Y) if arg > 0 else (-Z, Y)
        elif code == RZ_HALF:
            X, Y = -X, -Y
        elif code == RX_HALF:
            Y, Z = -Y, -Z
        elif code in (SAVE, LOAD, BODY):
            pass
        else:  # pragma: no cover
            raise AssertionError(f"unknown instruction {code}")
    return X, Y, Z, P, axes


def batch_kinematics(model: Compiled, Q: Any) -> BatchKinematics:
    """Tool pose T0^n, Jacobian J and manipulability of N configurations at once, vectorised with numpy.

    ``Q`` is (N, n).  The same motion program as
    :func:`~app.numeric.kinematics.frames` and
    :func:`~app.numeric.kinematics.jacobian`, run on (N, 3) arrays;
    manipulability σ_1 ⋯ σ_k of the task rows, via a determinant
    (:func:`~app.numeric.metrics.batch_manipulability`).

    >>> from app.model import load_robot
    >>> from app.numeric.compile import compile_robot
    >>> out = batch_kinematics(compile_robot(load_robot("planar-2r")), [[0.0, 0.0], [0.0, np.pi / 2]])
    >>> out.T.shape, out.jacobian.shape, out.manipulability.round(12)   # l1 l2 |sin q2|
    ((2, 4, 4), (2, 6, 2), array([0. , 0.8]))
    """
    Q = np.asarray(Q, dtype=float)
    if Q.ndim != 2 or Q.shape[1] != model.n:
        raise ValueError(f"Q must be an (N, {model.n}) array of configurations, got shape {Q.shape}")
    if not np.all(np.isfinite(Q)):
        raise ValueError("Q must contain finite numbers only")
    N = Q.shape[0]
    M = len(model.variable_exprs)
    cols = [Q[:, j] for j in range(model.n)]
    with np.errstate(all="ignore"):  # domain errors become NaN, refused below
        if model.affine:
            offsets = np.array([float(v) for v in model.values(*([0.0] * model.n))]) if M else np.zeros(0)
            vals = Q @ model.G.T + offsets
        else:
            vals = np.column_stack([np.broadcast_to(np.asarray(v, float), (N,)) for v in model.values_numpy(*cols)]) if M else np.zeros((N, 0))
    if not np.all(np.isfinite(vals)):
        raise ValueError("the DH table is not finite at some of the configurations")
    X, Y, Z, P, axes = run_program_batch(model.program, vals, model.main_length)
    T = np.zeros((N, 4, 4))
    T[:, :3, 0] = X
    T[:, :3, 1] = Y
    T[:, :3, 2] = Z
    T[:, :3, 3] = P
    T[:, 3, 3] = 1.0
    Mm = model.main_variables
    twists = []
    for (u, p), rot in zip(axes, model.main_rotation):
        twists.append((cross(u, P - p), u) if rot else (u, None))
    J = np.zeros((N, 6, model.n))
    if model.jacobian_terms is not None:
        for j, terms in enumerate(model.jacobian_terms):
            for m, k in terms:
                lin, ang = twists[m]
                J[:, :3, j] += lin if k == 1.0 else k * lin
                if ang is not None:
                    J[:, 3:, j] += ang if k == 1.0 else k * ang
    elif Mm:
        flat = [np.broadcast_to(np.asarray(g, float), (N,)) for g in model.G_numpy(*cols)]
        G = np.stack(flat, axis=-1).reshape(N, M, model.n)[:, :Mm]
        if not np.all(np.isfinite(G)):
            raise ValueError("the derivatives of the DH table are not finite at some of the configurations")
        for m, (lin, ang) in enumerate(twists):
            J[:, :3, :] += lin[:, :, None] * G[:, m, None, :]
            if ang is not None:
                J[:, 3:, :] += ang[:, :, None] * G[:, m, None, :]
    return BatchKinematics(T, J, batch_manipulability(J, model.task_rows))
