"""A robot compiled for the numeric algorithms: its program of elementary motions and the model around it.

A leaf module: :mod:`app.numeric.compile` builds a :class:`Compiled` from a
:class:`~app.model.robot.Robot`; :mod:`app.numeric.kinematics`, ``batch``,
``metrics``, ``dynamics``, ``skeleton`` and the IK solvers run it.  Nothing
here imports them, so the algorithms import their model without a cycle.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import sympy

# The instruction set of a motion program: (code, argument) pairs, emitted by
# app.numeric.compile and run by app.numeric.kinematics.run_program (and app.numeric.batch.run_program_batch).
VAR_RZ, VAR_RX, VAR_TZ, VAR_TX = 0, 1, 2, 3  # variable motion, argument: index into v(q)
ROT_Z, ROT_X = 4, 5  # constant rotation, arguments: (cos, sin)
TRANS_Z, TRANS_X = 6, 7  # constant translation, argument: distance
RZ_QUARTER, RX_QUARTER = 8, 9  # constant ±π/2 rotation, argument: sin (±1)
RZ_HALF, RX_HALF = 10, 11  # constant π rotation
SAVE = 12  # the current frame is DH frame k (argument k, 1-based)
LOAD = 13  # restart from DH frame k (argument k; 0 = base) for a body branch
BODY = 14  # the current frame is the frame of extra body b (argument b)


@dataclass(frozen=True)
class MotionInfo:
    """One elementary motion of the tree, after parameter substitution.

    ``constant`` motions have a fixed ``value`` (a zero one is dropped from
    the program); the others have ``index``, their position in v(q).
    """

    where: str  # e.g. "joint 2, theta" or "body 'link 3', chain row 1, theta"
    kind: str  # "Rz" | "Tz" | "Tx" | "Rx"
    expr: sympy.Expr
    constant: bool
    value: float | None
    index: int | None


@dataclass(frozen=True)
class CompiledInertial:
    """One rigid body carrying mass: its numeric inertial data and where it hangs in the tree."""

    label: str
    frame_record: tuple[str, int]  # ("frame", k) for link k, ("body", b) for extra body b
    mass: float
    com: np.ndarray  # (3,) in the body's frame
    inertia: np.ndarray  # (3, 3) about the com, in the body's frame
    ancestors: tuple[int, ...]  # indices of the variable motions that move it


@dataclass(frozen=True)
class Compiled:
    """A robot with parameter values substituted, as a program of elementary motions.

    This is the immutable *model* of the robot (in the sense of Pinocchio's
    model/data split): every function of :mod:`app.numeric.kinematics`,
    :mod:`app.numeric.batch`, :mod:`app.numeric.metrics` and
    :mod:`app.numeric.dynamics` takes it first and returns its results,
    storing nothing, so one model may be shared between threads.

    ``program`` is a tuple of ``(code, argument)`` pairs.  The serial chain
    comes first (``program[:main_length]``, ending with ``SAVE n``); each extra
    body follows as ``LOAD k``, its chain's motions and ``BODY b``.  Variable
    motions are numbered in program order, so those of the serial chain are
    ``0 .. main_variables - 1``.
    """

    n: int
    joint_names: tuple[str, ...]
    joint_types: tuple[str, ...]
    limits: tuple[tuple[float, float], ...]
    parameters: dict[str, float]
    program: tuple[tuple[int, Any], ...]
    motions: tuple[MotionInfo, ...]  # every elementary motion in program order, constant ones included
    main_length: int
    main_variables: int
    variable_kinds: tuple[str, ...]  # "Rz" | "Rx" | "Tz" | "Tx" per variable motion
    variable_exprs: tuple[sympy.Expr, ...]
    variable_rotation: np.ndarray  # (M,) bool
    values: Callable[..., list[float]]  # v(q) with math, called as values(*q)
    values_numpy: Callable[..., list[Any]]  # the same for numpy arrays
    affine: bool
    G: np.ndarray | None  # (M, n) when constant
    G_function: Callable[..., list[float]] | None  # flat (M*n) otherwise
    G_numpy: Callable[..., list[Any]] | None
    H_function: Callable[..., list[float]] | None  # flat (M*n*n); None when affine
    main_constant_length: float  # Σ |constant translations| of the serial chain
    main_variable_translations: tuple[int, ...]  # variable translations of the serial chain
    motion_ancestors: tuple[tuple[int, ...], ...]  # per variable motion, ancestors and itself
    inertials: tuple[CompiledInertial, ...]  # empty when the robot has no links
    gravity: np.ndarray  # (3,) physical gravitational acceleration in the base frame
    has_dynamics: bool
    # index structures for the algorithms, derived once from the fields above (see _derived_fields)
    main_program: tuple[tuple[int, Any], ...]  # program[:main_length]: the serial chain
    main_rotation: tuple[bool, ...]  # per variable motion of the serial chain, True for a rotation
    jacobian_terms: tuple[tuple[tuple[int, float], ...], ...] | None  # per joint j, (m, G_mj) with G_mj ≠ 0 on the serial chain; None when G depends on q
    upstream: np.ndarray  # (main_variables, main_variables, 1) bool: [a, b] motion a is motion b or comes before it
    body_motions: np.ndarray  # (B, M) 1.0 where motion m moves inertial body b
    motion_ancestry: np.ndarray  # (M, M) 1.0 at [m, a] where motion a is motion m or one of its ancestors
    body_masses: np.ndarray  # (B,)
    com_in_body: np.ndarray  # (B, 3) centres of mass, each in its body's frame
    inertia_in_body: np.ndarray  # (B, 3, 3) inertia tensors about the com, body axes
    body_record_rows: np.ndarray  # (B,) int: the row of each body's frame in the stacked T0^1 … T0^n and body frames
    rows_in_use: tuple[int, ...]  # the rows of J that are not identically zero (app.numeric.metrics)
    task_rows: tuple[int, ...]  # the rows of J the singularity metrics use (app.numeric.metrics)
    home: tuple[float, ...] | None = None  # the spec's home configuration, if it gives one
