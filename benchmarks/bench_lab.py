"""Lab benchmark: simulation and answer-check figures against a live ``dhlab serve``, each with its baseline
measured in the same run.

    python benchmarks/bench_lab.py                    # everything, 2–4 minutes on a loaded 2-core machine
    python benchmarks/bench_lab.py --json out.json    # also write the figures as JSON

The server runs as in ``bench_api.py`` (a subprocess on 127.0.0.1, a fresh
temporary cache, ``DHLAB_WARM=0``) with ``DHLAB_DERIVE_TIMEOUT=180`` so that the
slow baselines finish instead of answering 504.  Figures:

* **Answer check, cached derivation**: ``POST /api/check`` of T0^6 entries of
  ``articulated-6r-spherical-wrist`` (right answers from textbook.md and the
  printed solution's errors, alternately) after the robot's kinematics was
  derived once: p50.  Baseline: a cold check, the same request for a variant
  of the robot never seen (every symbol renamed, so neither the server's cache
  nor sympy's caches in the workers help): the check derives the value itself,
  as every check did before.  Target: p50 ≤ 200 ms.
* **Simulation**: ``POST /api/simulate`` of puma560, free fall for 5 s at
  1 kHz (``dt`` 1 ms, 50 samples a second so the step is not shortened):
  ``compute_seconds`` (inside the worker) on the generated path (D, C q̇, φ
  compiled from the cached /api/dynamics answer; the first request in each
  worker also compiles, reported apart) against the direct algorithms, the path
  of the very first request (the dynamics derivation was not cached yet).
  Target: ≤ 2 s of compute, i.e. CPU time of the worker (``cpu_seconds``:
  the wall time on an idle machine; on a loaded one the wall time,
  ``compute_seconds``, is reported too).  The two trajectories are compared
  (largest |Δq|).
* **Answer check on the PUMA's D(q)**: ``D[1,1]`` cached (the dynamics were
  derived for the simulation) against a cold check of a renamed variant.

The script reports and never fails on a missed target (exit status 1 only when
the server cannot be started or a request fails outright).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import statistics
import sys
import tempfile
import time
import uuid
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bench_api  # noqa: E402
from bench_api import Client, Report, Server, fetch_spec, free_port, percentile, post_json, print_header, renamed, run_and_write, tiny_spec  # noqa: E402

bench_api.REQUEST_TIMEOUT_S = 300.0  # the direct-path simulation and the PUMA's dynamics derivation take minutes when loaded

SIX_R = "articulated-6r-spherical-wrist"
# textbook.md problem 6: right entries of T0^6 without parameters (so they hold for renamed variants too) ...
RIGHT = {
    "T[1,1]": "c1*c5*c6*c234 - c1*s6*s234 - s1*s5*c6",
    "T[1,2]": "-c1*(c5*s6*c234 + c6*s234) + s1*s5*s6",
    "T[1,3]": "c1*s5*c234 + s1*c5",
    "T[2,2]": "-s1*c5*s6*c234 - s1*c6*s234 - c1*s5*s6",
    "T[3,1]": "c5*c6*s234 + s6*c234",
    "T[3,3]": "s5*s234",
}
# ... and the printed solution's errors
PRINTED = {
    "T[1,1]": "c1*c5*c6*c23 - c1*s6*s23 - s1*s5*s6",
    "T[1,2]": "-c1*(c5*s6*c23 + c6*s23) + s1*s5*s6",
    "T[1,3]": "c1*s5*c23 + s1*c5",
    "T[2,2]": "-s1*c5*c6*c234 - s1*c6*s234 - c1*s5*s6",
    "T[2,1]": "s1*c5*c6*c23 - s1*s6*s23 + c1*s5*s6",
}
PUMA_Q = [0.45, -0.45, 0.45, -0.45, 0.45, -0.45]


def checked(client: Client, robot, target: str, answer: str) -> tuple[float, dict]:
    elapsed, status, data = post_json(client, "/api/check", {"robot": robot, "target": target, "answer": answer})
    if status != 200:
        raise RuntimeError(f"check {target} answered {status}: {data[:300]!r}")
    return elapsed, json.loads(data)


def simulated(client: Client, body: dict) -> tuple[float, dict]:
    elapsed, status, data = post_json(client, "/api/simulate", body)
    if status != 200:
        raise RuntimeError(f"simulate answered {status}: {data[:300]!r}")
    return elapsed, json.loads(data)


def run(args: argparse.Namespace) -> dict:
    begin = time.perf_counter()
    nonce = uuid.uuid4().hex[:8]
    report = Report()
    results: dict = {}
    info: dict = {"nonce": nonce, "cpus": os.cpu_count()}
    with contextlib.suppress(OSError):
        info["loadavg_before"] = os.getloadavg()
    os.environ["DHLAB_DERIVE_TIMEOUT"] = "180"
    with tempfile.TemporaryDirectory(prefix="dhlab-bench-lab-") as cache_dir:
        server = Server(free_port(), cache_dir, args.workers)
        try:
            info["startup_s"] = server.wait_healthy()
            port = server.port
            client = Client(port)
            workers = args.workers or int(os.environ.get("DHLAB_WORKERS") or 2)
            with ThreadPoolExecutor(workers) as pool:  # every worker up (spawned, sympy imported) before timing
                list(pool.map(lambda i: post_json(Client(port), "/api/kinematics", {"robot": tiny_spec(f"{nonce}-{i}")}), range(workers)))

            # ---- answer check: cold (derives the value) against cached derivation
            arm = fetch_spec(client, SIX_R)
            arm.pop("id", None)
            cold = []
            for tag in ("a", "b"):
                variant = renamed(arm, f"{nonce}{tag}")
                elapsed, body = checked(client, variant, "T[1,1]", RIGHT["T[1,1]"])
                if not body["correct"]:
                    raise RuntimeError("the cold check judged a right answer wrong")
                cold.append(elapsed)
            derive_s, status, _ = post_json(client, "/api/kinematics", {"robot": variant})  # joins the background derivation
            if status != 200:
                raise RuntimeError(f"kinematics answered {status}")
            right, wrong = [], []
            for _round in range(args.rounds):
                for (target, answer), (wtarget, wanswer) in zip(RIGHT.items(), PRINTED.items()):
                    elapsed, body = checked(client, variant, target, answer)
                    if not body["correct"]:
                        raise RuntimeError(f"{target}: a right answer judged wrong")
                    right.append(elapsed)
                    elapsed, body = checked(client, variant, wtarget, wanswer)
                    if body["correct"]:
                        raise RuntimeError(f"{wtarget}: a printed error judged right")
                    wrong.append(elapsed)
            cold_s = statistics.fmean(cold)
            both = right + wrong
            results["check_6r"] = {"cold_s": cold, "kinematics_wait_s": derive_s, "right_p50_ms": percentile(right, 50) * 1e3,
                                   "wrong_p50_ms": percentile(wrong, 50) * 1e3, "p50_ms": percentile(both, 50) * 1e3,
                                   "p99_ms": percentile(both, 99) * 1e3, "checks": len(both)}
            report.add("check 6R T0^6 entry, cold (derives the value)", cold_s * 1e3, "ms",
                       note=f"mean of {len(cold)} renamed variants never seen: {', '.join(f'{c * 1e3:.0f}' for c in cold)} ms")
            report.add("check 6R T0^6 entry, cached derivation, p50", percentile(both, 50) * 1e3, "ms", cold_s * 1e3, "cold", 200.0,
                       note=f"{len(both)} checks, right and printed-wrong answers alternately")
            report.add("  right answers p50", percentile(right, 50) * 1e3, "ms", cold_s * 1e3, "cold")
            report.add("  printed errors p50 (with counterexample and hint)", percentile(wrong, 50) * 1e3, "ms", cold_s * 1e3, "cold")
            report.add("  p99", percentile(both, 99) * 1e3, "ms")

            # ---- simulation: puma560, 5 s free fall at 1 kHz, direct (first request) against generated
            body = {"robot": "puma560", "q": PUMA_Q, "mode": "free", "duration": 5.0, "dt": 1e-3, "sample_rate": 50}
            direct_wall, direct = simulated(client, body)
            if direct["path"] != "direct":
                raise RuntimeError(f"the first simulation took the {direct['path']} path")
            dynamics_s, status, _ = post_json(client, "/api/dynamics", {"robot": "puma560"})  # waits for the background derivation
            if status != 200:
                raise RuntimeError(f"dynamics answered {status}")
            runs = [simulated(client, body) for _ in range(args.simulations)]
            generated = [r for _, r in runs if r["path"] == "generated"]
            if not generated:
                raise RuntimeError("no simulation took the generated path")
            warm_pairs = [(w, r) for w, r in runs if r["path"] == "generated" and r["compile_seconds"] == 0.0] or \
                [(w, r) for w, r in runs if r["path"] == "generated"]
            warm_runs = [r for _, r in warm_pairs]
            warm = [r["cpu_seconds"] for r in warm_runs]
            warm_wall = [r["compute_seconds"] for r in warm_runs]
            compile_s = [r["compile_seconds"] for r in generated if r["compile_seconds"] > 0]
            best = min(warm)
            dq = max(abs(a - b) for ra, rb in zip(direct["q"], generated[-1]["q"]) for a, b in zip(ra, rb))
            results["simulate_puma"] = {"direct_cpu_s": direct["cpu_seconds"], "direct_compute_s": direct["compute_seconds"],
                                        "direct_wall_s": direct_wall, "dynamics_derivation_wait_s": dynamics_s,
                                        "generated_cpu_s": warm, "generated_compute_s": warm_wall,
                                        "generated_wall_s": [w for w, _ in runs], "compile_s": compile_s, "max_dq": dq,
                                        "steps": direct["steps"], "samples": len(direct["t"])}
            report.add("simulate puma560 5 s at 1 kHz, direct algorithms, CPU", direct["cpu_seconds"], "s",
                       note=f"{direct['steps']} RK4 steps (4 dynamics evaluations each) + {len(direct['t'])} samples; "
                            f"wall {direct['compute_seconds']:.1f} s; the first request, answered while the dynamics derivation "
                            f"ran ({dynamics_s:.0f} s more to wait for it)")
            report.add("simulate puma560 5 s at 1 kHz, generated, CPU", statistics.median(warm), "s", direct["cpu_seconds"],
                       "direct", 2.0, note=f"median of {len(warm)} (best {best:.2f} s); wall in the worker "
                       f"{statistics.median(warm_wall):.2f} s, request {statistics.median(w for w, _ in warm_pairs):.2f} s; "
                       f"largest |q_generated - q_direct| = {dq:.1e} rad")
            report.add("  wall time in the worker (loaded machine)", statistics.median(warm_wall), "s", direct["compute_seconds"], "direct")
            if compile_s:
                report.add("  one-time compile per worker (from the cached answer)", statistics.fmean(compile_s), "s",
                           note=f"{len(compile_s)} worker(s)")

            # ---- answer check of the PUMA's D[1,1]: cached against cold
            cached_d = [checked(client, "puma560", "D[1,1]", "1")[0] for _ in range(5)]
            puma = fetch_spec(client, "puma560")
            puma.pop("id", None)
            cold_d, body = checked(client, renamed(puma, f"{nonce}d"), "D[1,1]", "1")
            results["check_puma_d11"] = {"cached_s": cached_d, "cold_s": cold_d}
            report.add("check puma560 D[1,1] (a wrong answer), cold", cold_d * 1e3, "ms", note="a renamed variant: derives D(q) in the check")
            report.add("check puma560 D[1,1] (a wrong answer), cached derivation, p50", percentile(cached_d, 50) * 1e3, "ms",
                       cold_d * 1e3, "cold")
            info["elapsed_s"] = time.perf_counter() - begin
            with contextlib.suppress(OSError):
                info["loadavg_after"] = os.getloadavg()
            client.close()
        finally:
            server.stop()

    print_header("lab", info)
    report.print()
    return {"info": info, "figures": report.rows, "raw": results}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--json", metavar="PATH", help="also write the figures as JSON")
    parser.add_argument("--rounds", type=int, default=3, help="rounds of the cached 6R checks (each 5 right + 5 wrong)")
    parser.add_argument("--simulations", type=int, default=4, help="generated-path simulations after the direct one")
    parser.add_argument("--workers", type=int, help="DHLAB_WORKERS for the server (default: the environment's, else 2)")
    return run_and_write(run, parser.parse_args(argv), "bench_lab")


if __name__ == "__main__":
    sys.exit(main())
