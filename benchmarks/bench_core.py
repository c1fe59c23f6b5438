"""Core speed benchmark: symbolic derivations and numeric evaluation, with baselines measured in the same run.

    python benchmarks/bench_core.py            # everything (naive baselines capped by --naive-timeout)
    python benchmarks/bench_core.py --quick    # skip the slow naive baselines

Each symbolic figure is measured cold: in a fresh Python process (imports done
before the clock starts), so sympy's caches are empty.  Baselines:

* naive sympy: ``trigsimp`` per entry of T0^6, ``det`` of J at the tool then
  ``factor``; ``trigsimp`` per entry of D(q) built the textbook way;
* Robotics Toolbox for Python (``fkine`` + ``jacob0``, ``coriolis``, ``rne``) and
  Pinocchio (C++) for the numeric calls.

The compiled-kernel section measures the product's fast path
(:mod:`app.numeric.kernels`): the whole ``evaluate`` answer for the PUMA 560
with q̇ and q̈ from the direct algorithms and from the kernel, the kernel call
alone against Pinocchio (C++) doing FK, joint Jacobians, crba, the Coriolis
matrix, gravity and rnea, a batch of 10,000 FK + J, and the reply's JSON
encoding (orjson against the standard library).  The machine these figures
come from is usually shared and loaded: compare the ratios of one run.

Figures print as ``name: value (ratio against baseline)``.  Targets are in
docs/speed.md; this script never fails on a missed target, it reports.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import subprocess
import sys
import textwrap
import time
import timeit
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

COLD_SNIPPETS = {
    "kinematics": """
        from app.model import load_robot
        from app.symbolic.derivation import derive_kinematics
        robot = load_robot({robot!r})
        start = time.perf_counter()
        derive_kinematics(robot)
    """,
    "dynamics": """
        from app.model import load_robot
        from app.symbolic.derivation import derive_dynamics
        robot = load_robot({robot!r})
        start = time.perf_counter()
        derive_dynamics(robot)
    """,
    "inertia": """
        from app.model import load_robot
        from app.symbolic.dynamics import inertia_matrix
        robot = load_robot({robot!r})
        start = time.perf_counter()
        inertia_matrix(robot)
    """,
    "naive-kinematics": """
        import sympy
        from app.model import load_robot
        from app.symbolic.kinematics import dh_transform
        robot = load_robot({robot!r})
        start = time.perf_counter()
        T = sympy.eye(4)
        frames = []
        for joint in robot.joints:
            T = T * dh_transform(*joint.row.cells(), convention=robot.convention)
            frames.append(T)
        T = T.applyfunc(sympy.trigsimp)
        q = robot.joint_variables
        z = [sympy.Matrix([0, 0, 1])] + [F[:3, 2] for F in frames[:-1]]
        o = [sympy.zeros(3, 1)] + [F[:3, 3] for F in frames[:-1]]
        columns = [sympy.Matrix.vstack(z[i].cross(frames[-1][:3, 3] - o[i]), z[i]) for i in range(len(q))]
        J = sympy.Matrix.hstack(*columns)
        sympy.factor(sympy.trigsimp(J.det()))
    """,
    "naive-inertia": """
        import sympy
        from app.model import load_robot
        from app.symbolic.kinematics import dh_transform
        robot = load_robot({robot!r})
        start = time.perf_counter()
        q = robot.joint_variables
        D = sympy.zeros(len(q), len(q))
        T = sympy.eye(4)
        z, o = [sympy.Matrix([0, 0, 1])], [sympy.zeros(3, 1)]
        for i, (joint, link) in enumerate(zip(robot.joints, robot.links)):
            T = T * dh_transform(*joint.row.cells(), convention=robot.convention)
            R = T[:3, :3]
            pc = R * sympy.Matrix(link.com) + T[:3, 3]
            Jv = pc.jacobian(q)
            Jw = sympy.zeros(3, len(q))
            for k in range(i + 1):
                if robot.joints[k].type == "R":
                    Jw[:, k] = z[k]
            D += link.mass * Jv.T * Jv + Jw.T * R * sympy.Matrix(link.inertia) * R.T * Jw
            z.append(T[:3, 2]); o.append(T[:3, 3])
        D.applyfunc(sympy.trigsimp)
    """,
}


def cold(kind: str, robot: str, timeout: float) -> float | None:
    """Seconds for one cold run in a fresh process, or None when over ``timeout``."""
    body = textwrap.dedent(COLD_SNIPPETS[kind].format(robot=robot))
    code = f"import time, sys\nsys.path.insert(0, {str(ROOT)!r})\n" + body + "\nprint(time.perf_counter() - start)\n"
    try:
        result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=timeout, check=True)
    except subprocess.TimeoutExpired:
        return None
    return float(result.stdout.strip().splitlines()[-1])


def per_call(function, repeat: int = 5, number: int = 2000) -> float:
    """Best-of-``repeat`` seconds per call."""
    return min(timeit.repeat(function, repeat=repeat, number=number)) / number


def show(name: str, value: float | None, unit: str, baseline: float | None = None, baseline_name: str = "", target: str = "") -> dict:
    scale = {"s": 1.0, "ms": 1e3, "µs": 1e6}[unit]
    text = "> timeout" if value is None else f"{value * scale:.3g} {unit}"
    if baseline is not None and value is not None:
        text += f"  ({baseline / value:.1f}× faster than {baseline_name}: {baseline * scale:.3g} {unit})"
    elif baseline_name and value is not None and baseline is None:
        text += f"  ({baseline_name} did not finish: over the timeout)"
    if target:
        text += f"  [target {target}]"
    print(f"{name:58} {text}", flush=True)
    return {"name": name, "seconds": value, "baseline": baseline, "baseline_name": baseline_name}


def symbolic_section(naive_timeout: float, quick: bool) -> list[dict]:
    print("\n== symbolic (cold, fresh process) ==")
    rows = []
    naive = None if quick else cold("naive-kinematics", "articulated-6r-spherical-wrist", naive_timeout)
    rows.append(show("6R spherical wrist: kinematics + factored det J", cold("kinematics", "articulated-6r-spherical-wrist", 600), "s",
                     naive, "" if quick else f"naive trigsimp + det (timeout {naive_timeout:.0f} s)", "≤ 1 s"))
    for robot, target in (("planar-2r", "≤ 0.5 s"), ("planar-3r", "≤ 2 s")):
        naive = None if quick else cold("naive-inertia", robot, naive_timeout)
        rows.append(show(f"{robot}: full dynamics in textbook form", cold("dynamics", robot, 600), "s",
                         naive, "" if quick else "naive D with trigsimp", target))
    naive = None if quick else cold("naive-inertia", "puma560", naive_timeout)
    rows.append(show("puma560: symbolic D(q), numeric parameters", cold("inertia", "puma560", 600), "s",
                     naive, "" if quick else f"naive D with trigsimp (timeout {naive_timeout:.0f} s)", "≤ 60 s"))
    # the library's real arms with their published inertial data (the UR20's with full inertia tensors)
    for robot in ("ur5e", "ur20"):
        naive = None if quick else cold("naive-inertia", robot, naive_timeout)
        rows.append(show(f"{robot}: symbolic D(q), published inertial data", cold("inertia", robot, 600), "s",
                         naive, "" if quick else f"naive D with trigsimp (timeout {naive_timeout:.0f} s)", "≤ 20 s"))
        rows.append(show(f"{robot}: whole dynamics answer (D, c_ijk, C, V, φ, τ, steps)", cold("dynamics", robot, 900), "s"))
    rows.append(show("panda (7 axes, Craig DH, Gaz et al. tensors): symbolic D(q)", cold("inertia", "panda", 600), "s"))
    return rows


def numeric_section() -> list[dict]:
    from app.model import load_robot
    from app.numeric.numeric_robot import NumericRobot

    print("\n== numeric, puma560, per call ==")
    robot = NumericRobot.from_robot(load_robot("puma560"))
    rng = np.random.default_rng(1)
    q = rng.uniform(-1, 1, 6)
    qd = rng.uniform(-1, 1, 6)
    qdd = rng.uniform(-1, 1, 6)
    rows = []
    from app.symbolic.fast_functions import dynamics_function, kinematics_function

    direct_fk_j = per_call(lambda: robot.frames_and_jacobian(q))
    direct_dyn = per_call(lambda: robot.dynamics(q, qd, qdd), number=500)
    start = time.perf_counter()
    fast_kinematics = kinematics_function(load_robot("puma560"))
    kinematics_compile = time.perf_counter() - start
    start = time.perf_counter()
    fast_dynamics = dynamics_function(load_robot("puma560"))
    dynamics_compile = time.perf_counter() - start
    q_list, qd_list, qdd_list = list(q), list(qd), list(qdd)
    ours_fk_j = per_call(lambda: fast_kinematics(q_list))
    ours_svd = per_call(lambda: np.linalg.svd(np.array(fast_kinematics(q_list)[1]), compute_uv=False))
    ours_dyn = per_call(lambda: fast_dynamics(q_list, qd_list, qdd_list), number=500)
    print(f"{'generated code compiled once per robot (kinematics / dynamics)':58} {kinematics_compile:.2f} s / {dynamics_compile:.1f} s")

    rtb_fk_j = rtb_coriolis = rtb_rne = None
    try:
        import oracles

        spec = _puma_numeric()
        rtb = oracles.rtb_robot(spec)
        rtb_fk_j = per_call(lambda: (rtb.fkine(q), rtb.jacob0(q)), number=500)
        rtb_coriolis = per_call(lambda: rtb.coriolis(q, qd), number=20, repeat=3)
        rtb_rne = per_call(lambda: rtb.rne(q, qd, qdd), number=500)
        model, data, frame = oracles.pin_model(spec)
        import pinocchio as pin

        pin_fk_j = per_call(lambda: (pin.forwardKinematics(model, data, q), pin.computeJointJacobians(model, data, q)))
        pin_dyn = per_call(lambda: (pin.crba(model, data, q), pin.computeCoriolisMatrix(model, data, q, qd), pin.computeGeneralizedGravity(model, data, q), pin.rnea(model, data, q, qd, qdd)))
    except ImportError as error:  # the bench extra is not installed
        print(f"(baselines skipped: {error})")
        pin_fk_j = pin_dyn = None
    rows.append(show("frames + J (generated)", ours_fk_j, "µs", rtb_fk_j, "RTB fkine + jacob0", "≤ 10 µs, ≥ 10× RTB"))
    rows.append(show("frames + J (direct algorithm)", direct_fk_j, "µs", rtb_fk_j, "RTB fkine + jacob0"))
    rows.append(show("frames + J + singular values (generated)", ours_svd, "µs", rtb_fk_j, "RTB fkine + jacob0", "≤ 30 µs"))
    rows.append(show("D, C, gravity, τ together (generated)", ours_dyn, "µs", rtb_coriolis, "RTB coriolis alone", "≤ 100 µs"))
    rows.append(show("D, C, gravity, τ together (direct algorithm)", direct_dyn, "µs", rtb_coriolis, "RTB coriolis alone"))
    if rtb_rne:
        show("  (RTB rne alone, for scale)", rtb_rne, "µs")
    if pin_fk_j:
        print(f"{'Pinocchio C++ FK + joint Jacobians / our frames + J':58} {pin_fk_j * 1e6:.3g} µs: ours is {ours_fk_j / pin_fk_j:.1f}× slower [target ≤ 30×]")
        print(f"{'Pinocchio C++ crba + Coriolis + gravity + rnea / ours':58} {pin_dyn * 1e6:.3g} µs: ours is {ours_dyn / pin_dyn:.1f}× slower [target ≤ 30×]")

    Q = rng.uniform(-1, 1, (10_000, 6))
    batch = min(timeit.repeat(lambda: robot.batch_kinematics(Q), repeat=5, number=1))
    loop = direct_fk_j * 10_000
    rows.append(show("batch: 10,000 configurations, FK + J", batch, "ms", loop, "10,000 single calls", "≤ 20 ms"))
    return rows


def compiled_section() -> list[dict]:
    import orjson
    import symengine

    from app.model import load_robot
    from app.numeric import kernels
    from app.numeric.evaluate import evaluate
    from app.symbolic.derivation import derive_dynamics, derive_kinematics

    print("\n== compiled kernels (the evaluate fast path), puma560 ==")
    robot = load_robot("puma560")
    start = time.perf_counter()
    kinematics, dynamics_answer = derive_kinematics(robot), derive_dynamics(robot)
    derive_seconds = time.perf_counter() - start
    start = time.perf_counter()
    kernel = kernels.build_kernel(robot, kinematics, dynamics_answer)
    build_seconds = time.perf_counter() - start
    print(f"{'derivations (cached in the product) / kernel build and check':58} {derive_seconds:.1f} s / {build_seconds:.2f} s")
    rng = np.random.default_rng(2)
    q, qd, qdd = (rng.uniform(-1, 1, 6).tolist() for _ in range(3))
    key = kernels.robot_key(robot)
    kernels.forget(key)
    direct = per_call(lambda: evaluate(robot, q, qd, qdd), number=200)
    kernels.install(key, kernel)
    compiled = per_call(lambda: evaluate(robot, q, qd, qdd), number=2000)
    answer = evaluate(robot, q, qd, qdd)
    kernels.forget(key)
    inputs = np.array(q + qd + qdd + [robot.parameters[name] for name in kernel.parameters])
    call = per_call(lambda: kernel.run_inputs(inputs), number=20000)
    rows = [
        show("evaluate answer with qd, qdd (compiled kernel)", compiled, "µs", direct, "the direct algorithms", "≤ 60 µs"),
        show("kernel call: frames, J, dJ/dq, D, C, φ, τ", call, "µs"),
    ]
    try:
        import oracles
        import pinocchio as pin

        model, data, _ = oracles.pin_model(_puma_numeric())
        qa, qda, qdda = np.array(q), np.array(qd), np.array(qdd)

        def pinocchio_all():
            pin.forwardKinematics(model, data, qa)
            pin.computeJointJacobians(model, data, qa)
            pin.crba(model, data, qa)
            pin.computeCoriolisMatrix(model, data, qa, qda)
            pin.computeGeneralizedGravity(model, data, qa)
            pin.rnea(model, data, qa, qda, qdda)

        pin_all = per_call(pinocchio_all, number=20000)
        print(
            f"{'Pinocchio C++ FK + Jacobians + crba + Coriolis + gravity + rnea':58} {pin_all * 1e6:.3g} µs: the kernel is "
            f"{call / pin_all:.1f}× Pinocchio's time [target ≤ 3×]"
        )
        rows.append({"name": "pinocchio all terms", "seconds": pin_all, "baseline": None, "baseline_name": ""})
    except ImportError as error:
        print(f"(Pinocchio baseline skipped: {error})")
    inputs_symbols, outputs, _ = kernels.kernel_outputs(robot, kinematics, None)
    n = robot.dof
    fk_j = symengine.Lambdify(inputs_symbols, outputs[: 18 * n], backend="llvm", cse=True, real=True)
    Q = np.zeros((10_000, len(inputs_symbols)))
    Q[:, :n] = rng.uniform(-1, 1, (10_000, n))
    batch = min(timeit.repeat(lambda: fk_j(Q), repeat=5, number=1))
    rows.append(show("batch: 10,000 configurations, FK + J (LLVM kernel)", batch, "ms", call * 10_000, "10,000 full kernel calls", "≤ 5 ms"))
    stdlib_json = per_call(lambda: json.dumps(answer), number=5000)
    rows.append(show("the reply as JSON bytes (orjson)", per_call(lambda: orjson.dumps(answer), number=5000), "µs", stdlib_json, "json.dumps"))
    return rows


def _puma_numeric():
    """The built-in PUMA as the oracles' plain-number robot (its YAML has numeric cells only)."""
    import oracles

    from app.model import load_robot

    robot = load_robot("puma560")
    return oracles.NumericDHRobot(
        convention=robot.convention,
        types=[j.type for j in robot.joints],
        a=[float(j.row.a) for j in robot.joints],
        alpha=[float(j.row.alpha) for j in robot.joints],
        d=[float(j.row.d) for j in robot.joints],
        theta=[float(j.row.theta - j.variable) for j in robot.joints],
        mass=[float(link.mass) for link in robot.links],
        com=[[float(c) for c in link.com] for link in robot.links],
        inertia=[[[float(link.inertia[i, k]) for k in range(3)] for i in range(3)] for link in robot.links],
        gravity=[float(g.subs({s: robot.parameters[s.name] for s in g.free_symbols})) for g in robot.gravity],
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="skip the naive sympy baselines")
    parser.add_argument("--naive-timeout", type=float, default=120.0, help="seconds before a naive baseline is called off")
    parser.add_argument("--json", type=Path, help="also write the figures to this file")
    parser.add_argument("--compiled-only", action="store_true", help="only the compiled-kernel section")
    args = parser.parse_args()
    with contextlib.suppress(OSError):
        print(f"load average before: {' '.join(f'{x:.2f}' for x in os.getloadavg())} on {os.cpu_count()} CPUs")
    if args.compiled_only:
        rows = compiled_section()
    else:
        rows = symbolic_section(args.naive_timeout, args.quick) + numeric_section() + compiled_section()
    if args.json:
        args.json.write_text(json.dumps(rows, indent=2))


if __name__ == "__main__":
    main()
