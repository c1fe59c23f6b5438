"""Compiled kernels: a robot's simplified symbolic results as machine code, one call per evaluate answer.

A kernel is built once per robot (in a derivation worker, :mod:`app.api.kernels`)
from its cached /api/kinematics and /api/dynamics answers, dhlab's own
simplified results, read back with the whitelisting parser
(:func:`app.model.expressions.parse_expression`):

* T0^i = A_1 ⋯ A_i (the answer's A-matrices), the geometric Jacobian J (6 × n,
  at o_n), ∂J/∂q_j (for the near-singular estimate of :mod:`app.numeric.metrics`);
* with links: D(q), C(q, q̇), φ(q) and τ = D q̈ + C q̇ + φ.

Inputs are (q, q̇, q̈, parameters): the parameter values stay inputs, so one
kernel serves every set of values.  The compiler is symengine's LLVM
``Lambdify`` with common-subexpression elimination, chosen by measurement
(``benchmarks/bench_core.py``: for the PUMA 560 the whole answer is one call of
about 2 µs; ``sympy.lambdify`` with ``math`` costs 8 µs for frames + J and 40 µs
for the dynamics).  The compiled function pickles (its machine code), so it is
built in a worker and travels to the process that serves requests.

Before a kernel is accepted it is compared with the direct algorithms of
:mod:`app.numeric` (which stay the reference) at random states; one that
disagrees, or a robot whose results cannot be compiled (closed chains and drive
trains, a failed derivation), keeps the direct path.

The registry here is per process: :func:`kernel_for` finds an installed kernel,
:func:`request_kernel` asks the listener that the serving layer registered
(:func:`listen`) to build one, once per robot.

>>> from app.model import load_robot
>>> from app.symbolic.derivation import derive_kinematics, derive_dynamics
>>> robot = load_robot("planar-2r")
>>> kernel = build_kernel(robot, derive_kinematics(robot), derive_dynamics(robot))
>>> out = kernel.run([0.0, 0.0], [0.0, 0.0], [0.0, 0.0], robot.parameters)
>>> float(out[kernel.frames.stop - 9]), float(out[kernel.jacobian][2])   # x of o_2 = l1 + l2, J_y1 = l1 + l2
(1.8, 1.8)
"""

from __future__ import annotations

import math
import threading
import weakref
from collections import OrderedDict
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np

from app.model.expressions import parse_expression
from app.model.robot import Robot

COMPILER = "symengine-llvm"
READ_BACK_LENGTH = 10_000_000  # dhlab's own results may be long (PUMA C entries: a few kB)
AGREEMENT = 1e-9  # a kernel is accepted when it matches the direct algorithms to this, relative to each block's scale
CHECK_STATES = 6
MAX_KERNELS = 64  # per process


@dataclass(frozen=True)
class Kernel:
    """One compiled function of (q, q̇, q̈, parameter values) and the layout of its flat output.

    Output blocks, in order: frames (the top 3 × 4 of each T0^i, row-major), J (6 × n),
    ∂J/∂q_j (n × 6 × n), then with dynamics D (n × n), C (n × n), φ (n), τ (n).
    """

    n: int
    parameters: tuple[str, ...]  # the parameter inputs, in order, after q, q̇, q̈
    has_dynamics: bool
    function: Any  # symengine LLVMDouble
    size: int

    @cached_property
    def frames(self) -> slice:
        return slice(0, 12 * self.n)

    @cached_property
    def jacobian(self) -> slice:
        return slice(12 * self.n, 18 * self.n)

    @cached_property
    def jacobian_derivative(self) -> slice:
        return slice(18 * self.n, 18 * self.n + 6 * self.n * self.n)

    def dynamics_block(self, index: int) -> slice:
        """Block ``index`` of D, C (n × n), φ, τ (n): 0, 1, 2, 3."""
        return self._dynamics_blocks[index]

    @cached_property
    def dynamics_starts(self) -> tuple[int, ...]:
        """Where D, C, φ and τ begin in the flat output."""
        return tuple(block.start for block in self._dynamics_blocks)

    @cached_property
    def _dynamics_blocks(self) -> tuple[slice, ...]:
        n = self.n
        start, blocks = 18 * n + 6 * n * n, []
        for size in (n * n, n * n, n, n):
            blocks.append(slice(start, start + size))
            start += size
        return tuple(blocks)

    def run_inputs(self, inputs: np.ndarray) -> np.ndarray:
        """The flat output for one float64 input vector (q, q̇, q̈, parameter values), as one native call."""
        out = np.empty(self.size)
        self.function.unsafe_real(inputs, out)  # unchecked: inputs is a fresh contiguous float64 array of the right size
        return out

    def run(self, q: Sequence[float], qd: Sequence[float], qdd: Sequence[float], values: Mapping[str, float]) -> np.ndarray:
        """The flat output at (q, q̇, q̈) with parameter ``values`` (checked sizes)."""
        n = self.n
        if not (len(q) == len(qd) == len(qdd) == n):
            raise ValueError(f"q, qd and qdd must each have {n} values")
        inputs = np.array([*q, *qd, *qdd, *(values[name] for name in self.parameters)], dtype=float)
        return self.run_inputs(inputs)


def _read(text: str):
    import symengine

    return symengine.sympify(parse_expression(text, max_length=READ_BACK_LENGTH))


def _matrix(block: Mapping[str, Any], rows: int, cols: int, what: str) -> list[list[Any]]:
    try:
        entries = block["entries"]
    except (KeyError, TypeError):
        raise ValueError(f"not a derivation answer: no {what} entries") from None
    if len(entries) != rows or any(len(row) != cols for row in entries):
        raise ValueError(f"the {what} of the answer is not {rows}×{cols}")
    return [[_read(e) for e in row] for row in entries]


def kernel_outputs(robot: Robot, kinematics: Mapping[str, Any], dynamics: Mapping[str, Any] | None):
    """(inputs, outputs, parameter names) of the kernel as symengine expressions, read back from the answers."""
    import symengine

    if robot.bodies:
        raise ValueError("closed chains and drive trains keep the direct algorithms")
    n = robot.dof
    q = [symengine.Symbol(v.name) for v in robot.joint_variables]
    qd = [symengine.Symbol(f"{v.name}_dot") for v in robot.joint_variables]
    qdd = [symengine.Symbol(f"{v.name}_ddot") for v in robot.joint_variables]
    if len(kinematics.get("A", ())) != n:
        raise ValueError("the kinematics answer does not have one A-matrix per joint")
    outputs: list[Any] = []
    T = symengine.eye(4)
    for A in kinematics["A"]:
        T = T * symengine.Matrix(_matrix(A, 4, 4, "A-matrix"))
        outputs += [T[r, c] for r in range(3) for c in range(4)]
    J = _matrix(kinematics.get("jacobian"), 6, n, "Jacobian")
    outputs += [J[r][c] for r in range(6) for c in range(n)]
    outputs += [symengine.diff(J[r][c], qj) for qj in q for r in range(6) for c in range(n)]
    if dynamics is not None:
        D = _matrix(dynamics.get("D"), n, n, "inertia matrix D")
        C = _matrix(dynamics.get("C"), n, n, "Coriolis matrix C")
        phi_items = dynamics.get("phi")
        if not isinstance(phi_items, list) or len(phi_items) != n:
            raise ValueError(f"the gravity vector of the answer does not have {n} entries")
        phi = [_read(item["expr"]) for item in phi_items]
        tau = [sum((D[k][j] * qdd[j] + C[k][j] * qd[j] for j in range(n)), phi[k]) for k in range(n)]
        outputs += [D[i][j] for i in range(n) for j in range(n)]
        outputs += [C[i][j] for i in range(n) for j in range(n)]
        outputs += phi + tau
    variables = set(q + qd + qdd)
    free: set[Any] = set()
    for e in outputs:
        free |= set(symengine.sympify(e).free_symbols)
    parameters = sorted((s for s in free - variables), key=str)
    return q + qd + qdd + parameters, outputs, tuple(str(s) for s in parameters)


def build_kernel(robot: Robot, kinematics: Mapping[str, Any], dynamics: Mapping[str, Any] | None = None) -> Kernel:
    """Compile the kernel of ``robot`` from its derivation answers and check it against the direct algorithms.

    ``dynamics`` is the /api/dynamics answer (None: a kernel of the kinematics only).  Raises ValueError when
    the results cannot be compiled or the compiled values disagree with :mod:`app.numeric` (see module docstring).
    """
    import symengine

    inputs, outputs, parameters = kernel_outputs(robot, kinematics, dynamics)
    try:
        function = symengine.Lambdify(inputs, outputs, backend="llvm", cse=True, real=True)
    except Exception as error:  # noqa: BLE001 - symengine raises plain RuntimeErrors for what it cannot compile
        raise ValueError(f"the results could not be compiled: {type(error).__name__}: {error}") from None
    kernel = Kernel(robot.dof, parameters, dynamics is not None, function, len(outputs))
    check_kernel(robot, kernel)
    return kernel


def check_kernel(robot: Robot, kernel: Kernel, states: int = CHECK_STATES) -> None:
    """ValueError unless ``kernel`` matches the direct algorithms at random states within the joint limits."""
    from app.numeric.compile import compile_robot
    from app.numeric.dynamics import dynamics
    from app.numeric.kinematics import chain_kinematics, frames_to_array, jacobian_derivative_from, jacobian_from

    model = compile_robot(robot)
    missing = [name for name in kernel.parameters if name not in model.parameters]
    if missing:
        raise ValueError(f"the results use {', '.join(missing)}, which the robot gives no value")
    rng = np.random.default_rng(20261216)
    n = kernel.n
    for _ in range(states):
        q = [float(rng.uniform(max(lo, -math.pi), min(hi, math.pi))) for lo, hi in model.limits]
        qd, qdd = rng.uniform(-2, 2, n).tolist(), rng.uniform(-2, 2, n).tolist()
        out = kernel.run(q, qd, qdd, model.parameters)
        chain = chain_kinematics(model, q)
        reference = [
            (kernel.frames, frames_to_array(chain.frames)[:n, :3, :]),
            (kernel.jacobian, jacobian_from(model, chain)),
            (kernel.jacobian_derivative, jacobian_derivative_from(model, chain)),
        ]
        if kernel.has_dynamics:
            terms = dynamics(model, q, qd, qdd)
            reference += [(kernel.dynamics_block(i), value) for i, value in enumerate((terms.D, terms.C, terms.gravity, terms.tau))]
        for where, expected in reference:
            expected = np.asarray(expected, dtype=float).ravel()
            scale = 1.0 + float(np.abs(expected).max(initial=0.0))
            if not np.all(np.abs(out[where] - expected) <= AGREEMENT * scale):
                raise ValueError("the compiled results disagree with the direct algorithms")


# --------------------------------------------------------------------------- the registry (per process)

_lock = threading.Lock()
_kernels: OrderedDict[str, Kernel] = OrderedDict()
_requested: set[str] = set()
_listener: Callable[[Robot, str], None] | None = None
_keys: dict[int, tuple[weakref.ref, str]] = {}  # id(robot) -> (weak reference, spec key): robots are shared, immutable


def robot_key(robot: Robot) -> str:
    """The canonical spec key of ``robot`` (:func:`app.model.spec.spec_key`), remembered per robot object.

    >>> from app.model import load_robot
    >>> robot_key(load_robot("planar-2r")) == robot_key(load_robot("planar-2r"))
    True
    """
    entry = _keys.get(id(robot))
    if entry is not None and entry[0]() is robot:
        return entry[1]
    from app.model.spec import spec_key

    key = spec_key(robot)
    if len(_keys) > 4096:
        _keys.clear()
    _keys[id(robot)] = (weakref.ref(robot), key)
    return key


def kernel_for(key: str) -> Kernel | None:
    """The installed kernel of the robot with spec key ``key``, or None."""
    return _kernels.get(key)


def install(key: str, kernel: Kernel) -> None:
    """Make ``kernel`` the one of spec key ``key`` in this process (the oldest beyond :data:`MAX_KERNELS` go)."""
    with _lock:
        _kernels[key] = kernel
        _kernels.move_to_end(key)
        while len(_kernels) > MAX_KERNELS:
            old, _ = _kernels.popitem(last=False)
            _requested.discard(old)


def forget(key: str | None = None) -> None:
    """Drop the kernel of ``key`` (every kernel with None) and its request, so it may be asked for again."""
    with _lock:
        if key is None:
            _kernels.clear()
            _requested.clear()
        else:
            _kernels.pop(key, None)
            _requested.discard(key)


def listen(listener: Callable[[Robot, str], None] | None) -> None:
    """Register the function called (from any thread, once per robot) when a robot without a kernel is evaluated."""
    global _listener
    with _lock:
        _listener = listener
        _requested.intersection_update(_kernels)  # requests the previous listener left unfinished may be made again


def unlisten(listener: Callable[[Robot, str], None]) -> None:
    """Remove ``listener`` if it is the registered one (an app stopping while another one serves keeps that one's)."""
    if _listener == listener:
        listen(None)


def request_kernel(robot: Robot, key: str) -> None:
    """Ask the listener, if any, to build the kernel of ``robot``; once per key until :func:`forget`."""
    listener = _listener
    if listener is None or key in _requested:
        return
    with _lock:
        if key in _requested:
            return
        _requested.add(key)
    listener(robot, key)
