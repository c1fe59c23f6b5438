"""Inverse-kinematics speed: every closed-form solution of a target pose, against Robotics Toolbox in the same run.

    python benchmarks/bench_ik.py            # PUMA 560, UR5e, articulated 6R, Stanford arm, planar 2R/3R, SCARA, Cartesian
    python benchmarks/bench_ik.py --repeat 200

For each arm, ``app.numeric.ik_closed.inverse_kinematics`` (all solutions,
branch names, limits, FK residuals) at 20 targets from random configurations
(asked once each before the clock starts, as a page dragging its target does:
after a model's first 8 targets its compiled solver of general position answers,
:mod:`app.numeric.ik_compiled`),
and in the same run Robotics Toolbox 1.5 on the same DH table (built by
tests/numeric/test_ik_closed.rtb_of): ``ikine_LM`` from a start 0.1 rad from one
solution (one solution per call), and for the PUMA its analytic ``ikine_a``
asked for all eight configurations.  Figures are the median time per target
(best of 3 rounds), and for the PUMA also the fastest single call (median over
the targets), the figure a shared machine disturbs least.  Then the derivation as steps (``app.symbolic.ik_steps``)
of each arm, cold: in a fresh Python process, imports done before the clock
starts (the issue's target: ≤ 5 s for a six-axis arm).  The target of issue 17 is ≤ 100 µs for all solutions; the
machine is usually shared and loaded (the load average is printed): compare the
ratios of one run.  This script reports and never fails on a missed target.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

TARGET_SECONDS = 100e-6
ARMS = ["puma560", "ur5e", "articulated-6r-spherical-wrist", "stanford", "planar-2r", "planar-3r", "scara", "cartesian-3p"]
MASKS = {"planar-2r": [1, 1, 0, 0, 0, 0], "planar-3r": [1, 1, 0, 0, 0, 1], "scara": [1, 1, 1, 0, 0, 1], "cartesian-3p": [1, 1, 1, 0, 0, 0]}  # the task rows


def per_call(function, items, repeat: int) -> float:
    """Median seconds per item, best of 3 rounds of ``repeat`` passes."""
    best = []
    for _ in range(3):
        times = []
        for item in items:
            start = time.perf_counter()
            for _ in range(repeat):
                function(item)
            times.append((time.perf_counter() - start) / repeat)
        best.append(statistics.median(times))
    return min(best)


def fastest_call(function, items, repeat: int) -> float:
    """Median over items of the fastest of ``repeat`` single calls: the figure least disturbed by other processes
    (a call that ran without being preempted), the nearest a shared machine gives to a quiet one."""
    fastest = []
    for item in items:
        best = float("inf")
        for _ in range(repeat):
            start = time.perf_counter()
            function(item)
            best = min(best, time.perf_counter() - start)
        fastest.append(best)
    return statistics.median(fastest)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=20)
    args = parser.parse_args()
    import roboticstoolbox as rtb

    from app.model import load_robot
    from app.numeric.ik_closed import inverse_kinematics
    from app.numeric.numeric_robot import NumericRobot
    from tests.numeric.test_ik_closed import rtb_of

    warnings.simplefilter("ignore")
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    rng = np.random.default_rng(17)
    for name in ARMS:
        robot = load_robot(name)
        arm, oracle = NumericRobot.from_robot(robot), rtb_of(robot)
        lower, upper = np.array(arm.limits).T
        targets = [arm.end_pose(rng.uniform(np.maximum(lower, -2.5), np.minimum(upper, 2.5)).tolist()) for _ in range(20)]
        counts = [len(inverse_kinematics(arm, T).solutions) for T in targets]
        ours = per_call(lambda T, arm=arm: inverse_kinematics(arm, T), targets, args.repeat)
        starts = {id(T): np.array(inverse_kinematics(arm, T).solutions[0].q) + 0.1 for T in targets}
        mask = MASKS.get(name, [1] * 6)
        theirs = per_call(lambda T, oracle=oracle, starts=starts, mask=mask: oracle.ikine_LM(T, q0=starts[id(T)], slimit=1, mask=mask,
                                                                                             joint_limits=False), targets, args.repeat)
        verdict = "meets" if ours <= TARGET_SECONDS else "misses"
        print(f"{name}: all solutions (mean {np.mean(counts):.1f}) {ours * 1e6:.0f} µs per target ({verdict} the 100 µs target); "
              f"RTB ikine_LM, one solution from 0.1 rad away: {theirs * 1e6:.0f} µs (ours / RTB = {ours / theirs:.2f}; "
              f"per solution {ours / np.mean(counts) / theirs:.2f})")
        if name == "puma560":
            puma = rtb.models.DH.Puma560()
            lift = np.eye(4)
            lift[2, 3] = puma.links[0].d  # RTB's PUMA stands on a 0.672 m pedestal; ours starts at the shoulder
            configs = ("lun", "luf", "ldn", "ldf", "run", "ruf", "rdn", "rdf")
            def all_eight(T, puma=puma, lift=lift, configs=configs):
                return [puma.ikine_a(lift @ T, config=c) for c in configs]
            analytic = per_call(all_eight, targets, args.repeat)
            print(f"  RTB ikine_a, all eight configurations: {analytic * 1e6:.0f} µs (ours / RTB = {ours / analytic:.3f})")
            ours_fastest = fastest_call(lambda T, arm=arm: inverse_kinematics(arm, T), targets, 10 * args.repeat)
            rtb_fastest = fastest_call(all_eight, targets, args.repeat)
            verdict = "meets" if ours_fastest <= TARGET_SECONDS else "misses"
            print(f"  fastest single call (the quiet-machine estimate): ours {ours_fastest * 1e6:.0f} µs ({verdict} the 100 µs target), "
                  f"RTB ikine_a x8 {rtb_fastest * 1e6:.0f} µs (ours / RTB = {ours_fastest / rtb_fastest:.3f})")
    cold_steps()


COLD_STEPS = """
import time
from app.model import load_robot
from app.symbolic.ik_steps import inverse_kinematics_steps
robot = load_robot({robot!r})
start = time.perf_counter()
inverse_kinematics_steps(robot)
print(time.perf_counter() - start)
"""


def cold_steps() -> None:
    import subprocess

    for name in ARMS:
        result = subprocess.run([sys.executable, "-c", COLD_STEPS.format(robot=name)], capture_output=True, text=True, cwd=ROOT, timeout=300, check=False)
        seconds = float(result.stdout.strip().splitlines()[-1]) if result.returncode == 0 else float("nan")
        verdict = "meets" if seconds <= 5.0 else "misses"
        print(f"{name}: the IK derivation as steps, cold: {seconds:.2f} s ({verdict} the 5 s target)")


if __name__ == "__main__":
    main()
