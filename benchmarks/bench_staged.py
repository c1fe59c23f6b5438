"""Staged answers: how soon the first part of /api/kinematics (A_i, T0^n, J with their steps) exists, against the
whole answer (with the singularity analysis: what a client waited for before staging), cold, in the same run.

    python benchmarks/bench_staged.py                 # a seeded random corpus of 24 tables and the 7-axis library arms
    python benchmarks/bench_staged.py --count 8       # a shorter corpus

Each figure is one cold run in a fresh Python process (imports done before the clock starts). The corpus: 2–7
joints, both conventions, R and P, twists from {0, ±π/2, π/3, π/4, π/6} (and a decimal up to 3 joints), a length and
an offset on every joint, a coupled elbow sometimes. The whole answer is capped at --whole-timeout (reported as
"> timeout"). The target (docs/speed.md, issue 12): the first part within 3 s cold at p95. The machine is usually shared
and loaded: the load average is printed, compare the two columns of one run. Never fails on a missed target.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

SNIPPET = """
    import json, time, sys
    sys.path.insert(0, {root!r})
    from app.model import load_robot, robot_from_spec
    from app.symbolic.derivation import derive_kinematics, run_stage
    source = json.loads({source!r})
    robot = load_robot(source) if isinstance(source, str) else robot_from_spec(source)
    start = time.perf_counter()
    {call}
    print(time.perf_counter() - start)
"""
CALLS = {"first part": 'run_stage("kinematics", "kinematics", robot)', "whole answer": "derive_kinematics(robot)"}
TWISTS = ["0", "pi/2", "-pi/2", "pi/3", "pi/4", "pi/6"]


def cold(source, what: str, timeout: float) -> float | None:
    code = textwrap.dedent(SNIPPET.format(root=str(ROOT), source=json.dumps(source), call=CALLS[what]))
    try:
        result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=timeout, check=True)
    except subprocess.TimeoutExpired:
        return None
    return float(result.stdout.strip().splitlines()[-1])


def corpus(count: int, seed: int = 12) -> list[dict]:
    rng = np.random.default_rng(seed)
    tables = []
    for index in range(count):
        n = int(rng.integers(2, 8))
        twists = TWISTS + (["0.3"] if n <= 3 else [])
        joints = []
        for i in range(1, n + 1):
            kind = "P" if rng.random() < 0.2 else "R"
            a, d = (f"{rng.uniform(-0.5, 0.5):.3f}" for _ in range(2))
            theta = (f"q{i} - q{i - 1}" if i == 2 and rng.random() < 0.2 else f"q{i}") + rng.choice(["", " + pi/2"])
            joints.append({"type": kind, "a": a, "alpha": str(rng.choice(twists)),
                           "d": f"q{i} + {d}" if kind == "P" else d, "theta": theta if kind == "R" else "pi/2"})
        tables.append({"name": f"random {index}", "convention": str(rng.choice(["standard", "modified"])), "joints": joints})
    return tables


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--count", type=int, default=24, help="random tables in the corpus")
    parser.add_argument("--whole-timeout", type=float, default=60.0, help="seconds before a whole answer is called off")
    args = parser.parse_args()
    with contextlib.suppress(OSError):
        print(f"load average before: {' '.join(f'{x:.2f}' for x in os.getloadavg())} on {os.cpu_count()} CPUs")
    sources: list = [robot_id for robot_id in ("panda", "kuka-iiwa14", "kinova-gen3") if (ROOT / "robots" / f"{robot_id}.yaml").exists()]
    sources += corpus(args.count)
    print(f"{'robot':28} {'joints':>6} {'first part':>12} {'whole answer':>14}")
    firsts, wholes = [], []
    for source in sources:
        first = cold(source, "first part", 600)
        whole = cold(source, "whole answer", args.whole_timeout)
        name = source if isinstance(source, str) else source["name"]
        joints = "" if isinstance(source, str) else len(source["joints"])
        print(f"{name:28} {joints!s:>6} {first:11.2f}s {f'> {args.whole_timeout:.0f} s' if whole is None else f'{whole:.2f} s':>14}", flush=True)
        firsts.append(first)
        wholes.append(args.whole_timeout if whole is None else whole)
    over = sum(1 for w in wholes if w >= args.whole_timeout)
    print(f"\nfirst part (A_i, T, J): p50 {np.percentile(firsts, 50):.2f} s, p95 {np.percentile(firsts, 95):.2f} s  [target p95 ≤ 3 s]")
    print(f"whole answer (the wait before staging): p50 {np.percentile(wholes, 50):.2f} s, p95 ≥ {np.percentile(wholes, 95):.2f} s"
          f" ({over} of {len(wholes)} over {args.whole_timeout:.0f} s)")


if __name__ == "__main__":
    main()
