"""Forward kinematics and the geometric Jacobian, numerically, from elementary motions.

A frame is kept as its three axes x, y, z and origin p in the base frame.
Post-multiplying by an elementary motion (Spong ch. 3, the DH transform
A_i = Rot_z(θ) Trans_z(d) Trans_x(a) Rot_x(α) built one factor at a time)
changes only a few of them:

* Rot_z(v): x' = c x + s y, y' = c y − s x;  Rot_x(v): y' = c y + s z, z' = c z − s y;
* Trans_z(v): p' = p + v z;  Trans_x(v): p' = p + v x.

The geometric Jacobian (Spong ch. 4) is assembled by the chain rule over the
motions: a motion m of value v_m(q) contributes the twist ξ_m (in the base
frame, referred to the tool point o_n) times ∂v_m/∂q_j to column j,

    J[:, j] = Σ_m G_mj ξ_m,   ξ_m = [u × (o_n − p); u] (rotation about the axis u through p),
                              ξ_m = [u; 0] (translation along u),

which reduces to the textbook columns [z_{i−1} × (o_n − o_{i−1}); z_{i−1}] and
[z_{i−1}; 0] for an ordinary DH table and is exact for coupled drives
(θ2 = q2 − q1 gives column 1 the twists of both rotations).

Every function takes the compiled model (:class:`~app.numeric.compile.Compiled`,
immutable, from :func:`~app.numeric.compile.compile_robot`) first.  One pass
over the serial chain, :func:`chain_kinematics`, gives a :class:`ChainKinematics`
that :func:`jacobian_from`, :func:`jacobian_derivative_from` and
:func:`app.numeric.metrics.metrics_from` share.

>>> from app.model import load_robot
>>> from app.numeric.compile import compile_robot
>>> model = compile_robot(load_robot("planar-2r"))
>>> T0_i, J = frames_and_jacobian(model, [0.0, 0.0])
>>> float(T0_i[-1, 0, 3]), J[1].tolist()   # x of o_2 = l1 + l2; ∂y/∂q = [l1 + l2, l2]
(1.8, [1.8, 0.8])
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np

from app.numeric.program import (  # the instruction set of a motion program, and the model it belongs to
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

_cos = math.cos
_sin = math.sin


def run_program(program: Sequence[tuple[int, Any]], vals: Sequence[float]):
    """Run a motion program with floats: the DH frames, the axis of each variable motion, the body frames.

    Returns ``(frames, axes, bodies)``: ``frames`` and ``bodies`` are flat
    lists of 16 floats a frame, the 4×4 transforms row by row
    (``frames[16 (k-1) : 16 k]`` is T0^k), and ``axes[m]`` is
    ``(u0, u1, u2, p0, p1, p2)``, the axis and a point of variable motion m in
    the base frame.

    >>> frames, axes, _ = run_program([(VAR_RZ, 0), (TRANS_X, 2.0), (SAVE, 1)], [math.pi / 2])
    >>> [round(v, 12) + 0.0 for v in frames]
    [0.0, -1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 2.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0]
    """
    x0 = y1 = z2 = 1.0
    x1 = x2 = y0 = y2 = z0 = z1 = p0 = p1 = p2 = 0.0
    frames: list[float] = []
    axes: list[tuple[float, ...]] = []
    bodies: list[float] = []
    for code, arg in program:
        if code == VAR_RZ:
            v = vals[arg]
            c = _cos(v)
            s = _sin(v)
            x0, x1, x2, y0, y1, y2 = c * x0 + s * y0, c * x1 + s * y1, c * x2 + s * y2, c * y0 - s * x0, c * y1 - s * x1, c * y2 - s * x2
            axes.append((z0, z1, z2, p0, p1, p2))
        elif code == SAVE:
            frames += (x0, y0, z0, p0, x1, y1, z1, p1, x2, y2, z2, p2, 0.0, 0.0, 0.0, 1.0)
        elif code == TRANS_X:
            p0 += arg * x0
            p1 += arg * x1
            p2 += arg * x2
        elif code == TRANS_Z:
            p0 += arg * z0
            p1 += arg * z1
            p2 += arg * z2
        elif code == RX_QUARTER:
            if arg > 0:
                y0, y1, y2, z0, z1, z2 = z0, z1, z2, -y0, -y1, -y2
            else:
                y0, y1, y2, z0, z1, z2 = -z0, -z1, -z2, y0, y1, y2
        elif code == VAR_TZ:
            v = vals[arg]
            axes.append((z0, z1, z2, p0, p1, p2))
            p0 += v * z0
            p1 += v * z1
            p2 += v * z2
        elif code == ROT_X:
            c, s = arg
            y0, y1, y2, z0, z1, z2 = c * y0 + s * z0, c * y1 + s * z1, c * y2 + s * z2, c * z0 - s * y0, c * z1 - s * y1, c * z2 - s * y2
        elif code == ROT_Z:
            c, s = arg
            x0, x1, x2, y0, y1, y2 = c * x0 + s * y0, c * x1 + s * y1, c * x2 + s * y2, c * y0 - s * x0, c * y1 - s * x1, c * y2 - s * x2
        elif code == RZ_QUARTER:
            if arg > 0:
                x0, x1, x2, y0, y1, y2 = y0, y1, y2, -x0, -x1, -x2
            else:
                x0, x1, x2, y0, y1, y2 = -y0, -y1, -y2, x0, x1, x2
        elif code == RZ_HALF:
            x0, x1, x2, y0, y1, y2 = -x0, -x1, -x2, -y0, -y1, -y2
        elif code == RX_HALF:
            y0, y1, y2, z0, z1, z2 = -y0, -y1, -y2, -z0, -z1, -z2
        elif code == VAR_RX:
            v = vals[arg]
            c = _cos(v)
            s = _sin(v)
            y0, y1, y2, z0, z1, z2 = c * y0 + s * z0, c * y1 + s * z1, c * y2 + s * z2, c * z0 - s * y0, c * z1 - s * y1, c * z2 - s * y2
            axes.append((x0, x1, x2, p0, p1, p2))
        elif code == VAR_TX:
            v = vals[arg]
            axes.append((x0, x1, x2, p0, p1, p2))
            p0 += v * x0
            p1 += v * x1
            p2 += v * x2
        elif code == LOAD:
            if arg == 0:
                x0 = y1 = z2 = 1.0
                x1 = x2 = y0 = y2 = z0 = z1 = p0 = p1 = p2 = 0.0
            else:
                x0, y0, z0, p0, x1, y1, z1, p1, x2, y2, z2, p2 = frames[16 * arg - 16:16 * arg - 4]
        elif code == BODY:
            bodies += (x0, y0, z0, p0, x1, y1, z1, p1, x2, y2, z2, p2, 0.0, 0.0, 0.0, 1.0)
        else:  # pragma: no cover - the compiler emits only the codes above
            raise AssertionError(f"unknown instruction {code}")
    return frames, axes, bodies


def twists_at(axes: Sequence[tuple[float, ...]], rotation: Sequence[bool], point: Sequence[float]) -> list[list[float]]:
    """ξ_m = [u × (o − p); u] for a rotation, [u; 0] for a translation, referred to the point o.

    >>> twists_at([(0.0, 0.0, 1.0, 0.0, 0.0, 0.0)], [True], (1.0, 0.0, 0.0))
    [[0.0, 1.0, 0.0, 0.0, 0.0, 1.0]]
    """
    o0, o1, o2 = point
    result = []
    for (u0, u1, u2, p0, p1, p2), rot in zip(axes, rotation):
        if rot:
            r0 = o0 - p0
            r1 = o1 - p1
            r2 = o2 - p2
            result.append([u1 * r2 - u2 * r1, u2 * r0 - u0 * r2, u0 * r1 - u1 * r0, u0, u1, u2])
        else:
            result.append([u0, u1, u2, 0.0, 0.0, 0.0])
    return result


def frames_to_array(frames: Sequence[float]) -> np.ndarray:
    """(k, 4, 4) homogeneous transforms from a flat list of 16 k floats (see :func:`run_program`).

    >>> frames_to_array([1.0, 0.0, 0.0, 5.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0])[0, 0]
    array([1., 0., 0., 5.])
    """
    return np.array(frames, dtype=float).reshape(-1, 4, 4)


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a × b over the last axis, broadcasting (faster than ``np.cross`` on small arrays).

    >>> cross(np.array([1.0, 0.0, 0.0]), np.array([[0.0, 1.0, 0.0]]))
    array([[0., 0., 1.]])
    """
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack((a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0), axis=-1)


def check_vector(values: Any, n: int, name: str) -> list[float]:
    """``values`` as a list of n finite floats, or a ValueError that says what is wrong.

    >>> check_vector([0.1, 2], 2, "q")
    [0.1, 2.0]
    >>> check_vector([0.1], 2, "q")
    Traceback (most recent call last):
    ...
    ValueError: q must have 2 values (one per joint), got 1
    """
    if type(values) is list and len(values) == n:
        try:
            if all(type(v) is float for v in values) and math.isfinite(sum(values) * 0.0):
                return values
        except OverflowError:  # pragma: no cover
            pass
    if isinstance(values, np.ndarray):
        if values.ndim != 1:
            raise ValueError(f"{name} must be a vector of {n} numbers, got an array of shape {values.shape}")
        items = values.tolist()
    else:
        if isinstance(values, (str, bytes)) or not hasattr(values, "__len__"):
            raise ValueError(f"{name} must be a list of {n} numbers")
        items = list(values)
    if len(items) != n:
        raise ValueError(f"{name} must have {n} value{'s' if n != 1 else ''} (one per joint), got {len(items)}")
    result = []
    for i, value in enumerate(items, start=1):
        if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
            raise ValueError(f"{name}[{i}] must be a number, not {value!r}")
        number = float(value)
        if not math.isfinite(number):
            raise ValueError(f"{name}[{i}] must be a finite number, not {value!r}")
        result.append(number)
    return result




# -- v(q) and its derivatives ---------------------------------------------------------------------
def motion_values(model: Compiled, q: list[float]) -> list[float]:
    """v(q): the value of every variable motion at q (validated floats), as a ValueError if not finite.

    >>> from app.model import load_robot
    >>> from app.numeric.compile import compile_robot
    >>> motion_values(compile_robot(load_robot("planar-2r-remote")), [0.5, 2.0])   # θ1 = q1, θ2 = q2 − q1
    [0.5, 1.5]
    """
    try:
        vals = model.values(*q)
    except (ValueError, ZeroDivisionError, OverflowError, TypeError) as error:
        raise ValueError(f"the DH table cannot be evaluated at q = {q}: {error}") from None
    try:
        finite = math.isfinite(sum(vals))
    except TypeError:  # a complex value
        finite = False
    if not finite and not all(isinstance(v, float) and math.isfinite(v) for v in vals):
        raise ValueError(f"the DH table is not finite at q = {q}")
    return vals


def motion_derivatives(model: Compiled, q: list[float]) -> np.ndarray:
    """G(q) = ∂v/∂q, (M × n): the chain-rule factors of the motions (constant when v is affine in q).

    >>> from app.model import load_robot
    >>> from app.numeric.compile import compile_robot
    >>> motion_derivatives(compile_robot(load_robot("planar-2r-remote")), [0.5, 2.0]).tolist()
    [[1.0, 0.0], [-1.0, 1.0]]
    """
    if model.G is not None:
        return model.G
    try:
        flat = model.G_function(*q)
    except (ValueError, ZeroDivisionError, OverflowError, TypeError) as error:
        raise ValueError(f"the derivatives of the DH table cannot be evaluated at q = {q}: {error}") from None
    G = np.array(flat, dtype=float).reshape(len(model.variable_exprs), model.n)
    if not np.all(np.isfinite(G)):
        raise ValueError(f"the derivatives of the DH table are not finite at q = {q}")
    return G


def motion_second_derivatives(model: Compiled, q: list[float]) -> np.ndarray | None:
    """H(q) = ∂²v/∂q∂q, (M × n × n), or None when every motion is affine in q.

    >>> from app.model import load_robot
    >>> from app.numeric.compile import compile_robot
    >>> model = compile_robot(load_robot({"joints": [{"type": "R", "theta": "q1**2 / 2"}]}))
    >>> motion_second_derivatives(model, [0.3]).tolist(), motion_second_derivatives(compile_robot(load_robot("planar-2r")), [0.0, 0.0])
    ([[[1.0]]], None)
    """
    if model.H_function is None:
        return None
    try:
        flat = model.H_function(*q)
    except (ValueError, ZeroDivisionError, OverflowError, TypeError) as error:
        raise ValueError(f"the second derivatives of the DH table cannot be evaluated at q = {q}: {error}") from None
    H = np.array(flat, dtype=float).reshape(len(model.variable_exprs), model.n, model.n)
    if not np.all(np.isfinite(H)):
        raise ValueError(f"the second derivatives of the DH table are not finite at q = {q}")
    return H


# -- one pass over the serial chain -----------------------------------------------------------------
class ChainKinematics(NamedTuple):
    """The serial chain at one configuration, from one run of its motion program (:func:`chain_kinematics`)."""

    q: list[float]  # the configuration, validated
    values: list[float]  # v(q)
    frames: list[float]  # T0^1 … T0^n, 16 floats each, row by row (see run_program)
    axes: list[tuple[float, ...]]  # per variable motion of the chain: its axis u and a point p, base frame


def chain_kinematics(model: Compiled, q: Any) -> ChainKinematics:
    """Validate q and run the serial chain's motion program once: v(q), T0^1 … T0^n and the motion axes.

    >>> from app.model import load_robot
    >>> from app.numeric.compile import compile_robot
    >>> chain = chain_kinematics(compile_robot(load_robot("planar-2r")), [0.0, 0.0])
    >>> chain.values, chain.frames[3], chain.frames[16 + 3]   # x of o_1 = l1, x of o_2 = l1 + l2
    ([0.0, 0.0], 1.0, 1.8)
    """
    qv = check_vector(q, model.n, "q")
    vals = motion_values(model, qv)
    frames, axes, _ = run_program(model.main_program, vals)
    return ChainKinematics(qv, vals, frames, axes)


def jacobian_from(model: Compiled, chain: ChainKinematics) -> np.ndarray:
    """J = [J_v; J_ω] (6 × n) at o_n from one chain pass: column j = Σ_m G_mj ξ_m (module docstring).

    >>> from app.model import load_robot
    >>> from app.numeric.compile import compile_robot
    >>> model = compile_robot(load_robot("planar-2r-remote"))   # θ2 = q2 − q1: column 1 = ξ_1 − ξ_2
    >>> jacobian_from(model, chain_kinematics(model, [0.0, 0.0]))[[1, 5]]   # rows y, ω_z: [[l1, l2], [0, 1]]
    array([[1. , 0.8],
           [0. , 1. ]])
    """
    M = model.main_variables
    if M == 0:
        return np.zeros((6, model.n))
    frames = chain.frames
    tw = twists_at(chain.axes, model.main_rotation, (frames[-13], frames[-9], frames[-5]))
    columns = model.jacobian_terms
    if columns is None:  # G depends on q
        G = motion_derivatives(model, chain.q)[:M]
        return (G.T @ np.array(tw)).T
    cols = []
    for terms in columns:
        if len(terms) == 1:
            m, k = terms[0]
            cols.append(tw[m] if k == 1.0 else [k * x for x in tw[m]])
        else:
            col = [0.0] * 6
            for m, k in terms:
                t = tw[m]
                col = [a + k * b for a, b in zip(col, t)]
            cols.append(col)
    return np.array(cols, dtype=float).T


def jacobian_derivative_from(model: Compiled, chain: ChainKinematics) -> np.ndarray:
    """∂J/∂q_j for j = 1..n, an (n, 6, n) array, from one chain pass (see :func:`jacobian_derivative`).

    >>> from app.model import load_robot
    >>> from app.numeric.compile import compile_robot
    >>> model = compile_robot(load_robot("planar-2r"))
    >>> jacobian_derivative_from(model, chain_kinematics(model, [0.0, 0.0])).shape
    (2, 6, 2)
    """
    M, n = model.main_variables, model.n
    if M == 0:
        return np.zeros((n, 6, n))
    frames = chain.frames
    tw = np.array(twists_at(chain.axes, model.main_rotation, (frames[-13], frames[-9], frames[-5])))
    v, w = tw[:, :3], tw[:, 3:]
    wv = cross(w[:, None, :], v[None, :, :])  # [a, b] = ω_a × v_b
    ww = cross(w[:, None, :], w[None, :, :])  # [a, b] = ω_a × ω_b
    upstream = model.upstream  # [a, b]: motion a is motion b or comes before it
    P = np.empty((M, M, 6))  # P[a, b] = ∂ξ_b/∂v_a
    P[..., :3] = np.where(upstream, wv, np.swapaxes(wv, 0, 1))
    P[..., 3:] = np.where(upstream, ww, 0.0)
    G = motion_derivatives(model, chain.q)[:M]
    A = np.tensordot(G, P, axes=(0, 0))  # (j, b, x) = Σ_a G_aj P[a, b, x]
    dJ = np.tensordot(A, G, axes=(1, 0))  # (j, x, k) = Σ_b A[j, b, x] G_bk
    H = motion_second_derivatives(model, chain.q)
    if H is not None:
        dJ = dJ + np.einsum("bkj,bx->jxk", H[:M], tw)
    return dJ


# -- the textbook quantities at q -------------------------------------------------------------------
def frames(model: Compiled, q: Any) -> np.ndarray:
    """T0^1 … T0^n, an (n, 4, 4) array: the products A_1 ⋯ A_i of the DH matrices (Spong ch. 3).

    >>> from app.model import load_robot
    >>> from app.numeric.compile import compile_robot
    >>> model = compile_robot(load_robot("planar-2r"))
    >>> frames(model, [0.0, math.pi / 2])[:, :2, 3].round(12) + 0.0   # l1 = 1, l2 = 0.8
    array([[1. , 0. ],
           [1. , 0.8]])
    """
    return frames_to_array(chain_kinematics(model, q).frames)


def end_pose(model: Compiled, q: Any) -> np.ndarray:
    """T0^n = A_1 ⋯ A_n, the 4×4 pose of the last DH frame (Spong ch. 3).

    >>> from app.model import load_robot
    >>> from app.numeric.compile import compile_robot
    >>> end_pose(compile_robot(load_robot("planar-2r")), [0.0, 0.0])[:3, 3]
    array([1.8, 0. , 0. ])
    """
    return frames_to_array(chain_kinematics(model, q).frames[-16:])[0]


def jacobian(model: Compiled, q: Any) -> np.ndarray:
    """The geometric Jacobian J(q), 6 × n, [v; ω] in the base frame at o_n (Spong ch. 4).

    Column j = Σ_m ∂v_m/∂q_j ξ_m over the elementary motions (module
    docstring), so a coupled drive such as θ2 = q2 − q1 is exact.

    >>> from app.model import load_robot
    >>> from app.numeric.compile import compile_robot
    >>> model = compile_robot(load_robot("planar-2r"))
    >>> jacobian(model, [0.0, 0.0])[[0, 1, 5]]   # rows x, y, ω_z: [[0, 0], [l1 + l2, l2], [1, 1]]
    array([[0. , 0. ],
           [1.8, 0.8],
           [1. , 1. ]])
    """
    return jacobian_from(model, chain_kinematics(model, q))


def jacobian_derivative(model: Compiled, q: Any) -> np.ndarray:
    """∂J/∂q_j for j = 1..n, an (n, 6, n) array (the kinematic Hessian; J̇ = Σ_j ∂J/∂q_j q̇_j).

    With ξ = [v; ω] the twist of a motion at the tool point, a motion a
    moves the twist of motion b by ∂ξ_b/∂v_a = [ω_a × v_b; ω_a × ω_b]
    when a is b or comes before it (the axis of b is carried along) and
    by [ω_b × v_a; 0] when a comes after b (only the tool point moves);
    then ∂J[:, k]/∂q_j = Σ_ab G_aj G_bk ∂ξ_b/∂v_a + Σ_b H_bkj ξ_b.

    >>> from app.model import load_robot
    >>> from app.numeric.compile import compile_robot
    >>> model = compile_robot(load_robot("planar-2r"))
    >>> jacobian_derivative(model, [0.0, 0.0])[1][:2].round(12) + 0.0   # ∂J_v/∂q2 = −l2 [c12, c12; s12, s12]
    array([[-0.8, -0.8],
           [ 0. ,  0. ]])
    """
    return jacobian_derivative_from(model, chain_kinematics(model, q))


def frames_and_jacobian(model: Compiled, q: Any) -> tuple[np.ndarray, np.ndarray]:
    """(frames(q), jacobian(q)) from one pass over the chain.

    >>> from app.model import load_robot
    >>> from app.numeric.compile import compile_robot
    >>> T0_i, J = frames_and_jacobian(compile_robot(load_robot("planar-2r")), [0.3, -0.2])
    >>> T0_i.shape, J.shape
    ((2, 4, 4), (6, 2))
    """
    chain = chain_kinematics(model, q)
    return frames_to_array(chain.frames), jacobian_from(model, chain)
