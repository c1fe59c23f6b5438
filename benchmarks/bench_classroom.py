"""A classroom loaded the way following pages load it: N = 50, 100, 200 students on a live ``dhlab serve``.

    python benchmarks/bench_classroom.py                     # N = 50, 100, 200; about 2 min
    python benchmarks/bench_classroom.py --students 200 --seconds 10 --processes 3 --json out.json

The server runs in a subprocess (benchmarks/bench_api.py's ``Server``: ``python
-m app.cli serve`` on 127.0.0.1, fresh cache, no warming at start-up); before the
first lecture the benchmark does what a lecture's server has done by then: the
PUMA's derivations and its compiled kernel (:func:`warm`).  Without that, the first minute's derivation work in the workers shares
the two cores with the lecture (10-s lectures right after a cold start: 13.6
updates/s, 12,000 gaps at N = 200; the same lecture after 30 s of baseline: 30/s).  The instructor (a
websockets client) drives the PUMA 560 at 30 Hz — q, the derivation step, the
camera and the view, as a driving page sends them.  The students are
tests/classroom/pages.py followers in ``--processes`` client subprocesses: each
holds its page session, the room socket (joined naming its session) and its 3D
view socket, and reads everything, as room.js, main.js and viewer.js do.  One
more page joins and never reads (stalled); one more page floods its own session
with 2,000 states a second in no room (``pages.FLOOD_HZ``).

Per student: updates/s (evaluated states received per second of driving, the
minimum over students), the lag from the room's ``sent_at`` to the moment the
student has both the numbers and the scene update that draws them (p50/p95 over
all states), gaps in seq, the final state; the server's CPU time per second
while driving.  Baseline: one follower alone in a room, in the same server run.
Targets (issue 13, this 2-core machine): 200 followers, each ≥ 25 updates/s,
p95 ≤ 100 ms, server ≤ 1 core.  Reports, never fails on a missed target.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import math
import os
import subprocess
import sys
import tempfile
import time
import urllib.parse
import urllib.request
from pathlib import Path

import websockets

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_api import HOST, Server, free_port, percentile, wait_for_kernel  # noqa: E402
from bench_rooms import cpu_seconds  # noqa: E402

from tests.classroom import load, pages  # noqa: E402

PAGES_SCRIPT = ROOT / "tests" / "classroom" / "pages.py"
RATE_HZ = 30.0
TARGET_RATE = 25.0
TARGET_P95_MS = 100.0
TARGET_CPU = 1.0
SETTLE_S = 4.0  # after the last join: the views move to the room's shared scene


def post(url: str, path: str, body: dict, timeout: float) -> None:
    request = urllib.request.Request(url + path, json.dumps(body).encode(), {"content-type": "application/json"})
    with urllib.request.urlopen(request, timeout=timeout) as response:
        response.read()


def warm(url: str, timeout: float = 600.0) -> tuple[float, bool]:
    """What a lecture's server has done before the lecture starts: the robot's kinematics and dynamics derived (the
    instructor's page shows them; ``dhlab serve`` warms the built-ins unless DHLAB_WARM=0, as here) and its compiled
    kernel, which a worker builds after the first evaluate (bench_api's ``wait_for_kernel``: until /api/evaluate says
    it answered compiled).  Seconds taken, and whether the kernel was ready within ``timeout``."""
    start = time.perf_counter()
    for kind in ("kinematics", "dynamics"):
        post(url, f"/api/{kind}", {"robot": pages.ROBOT}, timeout)
    evaluate = json.dumps({"robot": pages.ROBOT, "q": [0.0] * 6}).encode()
    compiled = wait_for_kernel(urllib.parse.urlsplit(url).port, lambda rng: ("POST", "/api/evaluate", evaluate), timeout) is not None
    return time.perf_counter() - start, compiled


def state_message(k: int, count: int) -> dict:
    """The k-th of ``count`` states a driving page sends: q along a smooth path, the step, the camera, the view."""
    t = k / RATE_HZ
    return {"type": "state", "q": [0.4 * math.sin(t + j) for j in range(6)], "step": pages.FINAL_STEP if k == count else k % 12,
            "camera": {"position": [1.2, -1.5 + 0.3 * math.sin(k // 3 / 10), 0.9], "look_at": [0, 0, 0.3], "up": [0, 0, 1]},  # reported at 10 Hz
            "view": {"frames": True, "ellipsoid": k % 90 < 45}}


async def drive(ws, seconds: float) -> dict:
    count = max(1, round(seconds * RATE_HZ))
    started_ms = time.time() * 1000.0 - 1.0  # the room stamps sent_at after this (same machine, same clock)
    start = time.perf_counter()
    for k in range(count + 1):
        delay = start + k / RATE_HZ - time.perf_counter()
        if delay > 0:
            await asyncio.sleep(delay)
        await ws.send(json.dumps(state_message(k, count)))
    elapsed = time.perf_counter() - start
    return {"sent": count + 1, "seconds": elapsed, "started_ms": started_ms}


async def drain(ws) -> None:
    try:
        async for _ in ws:
            pass
    except websockets.ConnectionClosed:
        pass


async def lecture(url: str, pid: int, students: int, processes: int, seconds: float, workdir: str, extras: bool) -> dict:
    room = load.create_room(url)
    code = room["code"]
    teacher = await load.instructor_connect(url, room)
    await teacher.send(json.dumps({"type": "state", "robot": pages.ROBOT, "q": [0.0] * 6, "view": {"frames": True, "ellipsoid": False}}))
    until = time.time() + seconds + 180
    outputs, children = [], []
    flood = None
    try:
        per = [students // processes + (1 if i < students % processes else 0) for i in range(processes)]
        for i, count in enumerate(per):
            out = os.path.join(workdir, f"pages-{students}-{i}.json")
            outputs.append(out)
            command = [sys.executable, str(PAGES_SCRIPT), "--url", url, "--code", code, "--students", str(count),
                       "--prefix", f"p{i}s", "--until", str(until), "--out", out] + (["--stalled"] if extras and i == 0 else [])
            children.append(subprocess.Popen(command, cwd=ROOT, env={**os.environ, "PYTHONPATH": str(ROOT)}))
        expected = students + (1 if extras else 0)
        joined = await load.wait_for_students(teacher, expected, 180)  # fewer on a starved machine: reported
        await asyncio.sleep(SETTLE_S)
        reader = asyncio.create_task(drain(teacher))
        if extras:
            flood = asyncio.create_task(pages.flooding_page(url, time.time() + seconds + 1))
        cpu_before, wall_before = cpu_seconds(pid), time.perf_counter()
        sent = await drive(teacher, seconds)
        cpu = (cpu_seconds(pid) - cpu_before) / (time.perf_counter() - wall_before)
        load_average = os.getloadavg()[0]
        await asyncio.sleep(1.0)
        await teacher.send(json.dumps({"type": "end"}))
        flooded = await flood if flood is not None else None
        for child in children:
            await asyncio.to_thread(child.wait, 120)
        cpu_all = cpu_seconds(pid) - cpu_before  # until every follower has the final state: all the work of the lecture
        reader.cancel()
    finally:
        await teacher.close()
        for child in children:
            if child.poll() is None:
                child.kill()
    logs = [entry for out in outputs for entry in json.load(open(out))]
    figures = summarize(logs, sent)
    return {"students": students, "joined": joined, "sent": sent, "server_cpu_per_s": cpu,
            "cpu_ms_per_state": 1000.0 * cpu_all / sent["sent"], "load_average": load_average, "flooded": flooded,
            # a starved server skips states (gaps) and spends less per room state: per state delivered compares fairly
            "cpu_ms_per_delivered": 1000.0 * cpu_all / max(1, figures["numbers"]), "figures": figures}


def summarize(logs: list[dict], sent: dict) -> dict:
    """Per student: the evaluated states of the drive it received, per second from the drive's first state to the
    later of the drive's end and the student's last arrival (so a student that falls behind counts its lag)."""
    rates = []
    start_ms, seconds = sent["started_ms"], sent["seconds"]
    for log in logs:
        arrivals = [sent_at + lag for sent_at, lag in log["numbers_lag_ms"] if sent_at >= start_ms]
        span = max(seconds, (max(arrivals) - start_ms) / 1000.0) if arrivals else seconds
        rates.append(len(arrivals) / span)
    driven = [(sent_at, lag) for log in logs for sent_at, lag in log["lag_ms"] if sent_at >= start_ms]
    lags = [lag for _, lag in driven]
    numbers_lags = [lag for log in logs for sent_at, lag in log["numbers_lag_ms"] if sent_at >= start_ms]
    by_second: dict[int, list[float]] = {}
    for sent_at, lag in driven:
        by_second.setdefault(int((sent_at - start_ms) // 1000), []).append(lag)
    return {
        "rate_min": min(rates) if rates else 0.0, "rate_median": percentile(rates, 50),
        "lag_p50": percentile(lags, 50), "lag_p95": percentile(lags, 95), "lag_max": max(lags) if lags else float("nan"),
        "numbers_lag_p95": percentile(numbers_lags, 95),
        "lag_p95_by_second": [round(percentile(by_second[k], 95)) for k in sorted(by_second)],
        "scenes_matched": sum(log["scenes"] for log in logs), "numbers": sum(log["numbers"] for log in logs),
        "plain": sum(log["plain"] for log in logs), "gaps": sum(log["gaps"] for log in logs),
        "final": sum(1 for log in logs if log["final"]), "count": len(logs), "sent": sent["sent"],
        "errors": [log["error"] for log in logs if log["error"]][:3],
    }


def print_report(results: list[dict], base: dict, args) -> None:
    b = base["figures"]
    print(f"\nclassroom of following pages: instructor at {RATE_HZ:g} Hz on {pages.ROBOT} for {args.seconds:g} s; "
          f"{args.processes} client processes; each student: page session + room socket + 3D view, all read")
    print(f"  baseline (1 follower alone): {b['rate_min']:.1f} updates/s, lag p50 {b['lag_p50']:.0f} ms p95 {b['lag_p95']:.0f} ms, "
          f"server CPU {base['server_cpu_per_s']:.2f} s/s, {base['cpu_ms_per_state']:.1f} ms per state")
    print(
        f"  {'N':>4} {'CPU ms/state':>12} {'/delivered':>10} {'upd/s min':>10} {'median':>7} {'lag p50':>8} {'p95':>6} {'max':>6} {'numbers p95':>12} {'CPU s/s':>8} "
        f"{'gaps':>5} {'final':>7} {'scenes':>7} {'plain':>6} {'load':>5}"
    )
    for r in results:
        f = r["figures"]
        print(
            f"  {r['students']:>4}{'' if r.get('joined', r['students']) >= r['students'] else '*'} {r['cpu_ms_per_state']:>12.1f} {r['cpu_ms_per_delivered']:>10.2f} {f['rate_min']:>10.1f} {f['rate_median']:>7.1f} {f['lag_p50']:>8.0f} {f['lag_p95']:>6.0f} "
            f"{f['lag_max']:>6.0f} {f['numbers_lag_p95']:>12.0f} {r['server_cpu_per_s']:>8.2f} {f['gaps']:>5} "
            f"{f['final']:>3}/{f['count']:<3} {f['scenes_matched'] / max(1, f['numbers']):>6.0%} {f['plain']:>6} {r['load_average']:>5.1f}"
        )
        print(f"       lag p95 in each second of the drive (ms): {f['lag_p95_by_second']}")
        if f["errors"]:
            print(f"       errors: {f['errors']}")
    short = [f"{r['students']} ({r['joined']} joined in 180 s, the stalled page included)" for r in results if r.get("joined", r["students"]) < r["students"]]
    if short:
        print("  * not every student joined: " + ", ".join(short))
    print(
        "  (CPU ms/state: the server's CPU time from the first state until every follower had the last, per room state; "
        f"× {RATE_HZ:g} Hz / 1000 = the cores the lecture needs when the machine gives them; /delivered: the same CPU "
        "time per evaluated state a follower received)"
    )
    print(
        "  (lag: room sent_at → the student has the numbers and the scene update; scenes: states whose scene update was "
        "matched — viser merges updates to one node within its ~60 Hz batch; plain: states that came without their "
        "evaluation; load: the machine's load average, other work included)"
    )
    if results and results[0].get("flooded"):
        flood = results[0]["flooded"]
        ended = f" (the server closed it: {flood['closed']})" if flood["closed"] else ""
        print(f"  a flooding page sent {flood['sent']} states on its own session meanwhile{ended}; a stalled page held its sockets unread")
    top = max(results, key=lambda r: r["students"])
    f = top["figures"]
    checks = [
        (f"{top['students']} followers ≥ {TARGET_RATE:g} updates/s", f["rate_min"] >= TARGET_RATE),
        (f"p95 ≤ {TARGET_P95_MS:g} ms", f["lag_p95"] <= TARGET_P95_MS),
        (f"server ≤ {TARGET_CPU:g} core", top["server_cpu_per_s"] <= TARGET_CPU),
        ("no gaps, everyone at the final state", f["gaps"] == 0 and f["final"] == f["count"]),
    ]
    print("  targets: " + "; ".join(f"{name}: {'met' if ok else 'MISSED'}" for name, ok in checks))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--students", type=int, nargs="+", default=[50, 100, 200])
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--processes", type=int, default=2)
    parser.add_argument("--json", help="also write the figures here")
    parser.add_argument("--url", help="a running server instead of a fresh one (its CPU is not measured)")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as workdir:
        server = None
        if args.url:
            url, pid = args.url, os.getpid()
        else:
            port = free_port()
            server = Server(port, os.path.join(workdir, "cache"), None)
            server.wait_healthy()
            url, pid = f"http://{HOST}:{port}", server.process.pid
        try:
            warmed, compiled = warm(url)
            print(f"warmed in {warmed:.1f} s: the robot's derivations, "
                  f"{'and its compiled kernel' if compiled else 'but NOT its compiled kernel (the direct path answers)'}", flush=True)
            base = asyncio.run(lecture(url, pid, 1, 1, args.seconds, workdir, extras=False))
            results = []
            for n in args.students:
                results.append(asyncio.run(lecture(url, pid, n, args.processes, args.seconds, workdir, extras=True)))
                f = results[-1]["figures"]
                print(
                    f"N={n}: {f['rate_min']:.1f} updates/s min, lag p95 {f['lag_p95']:.0f} ms, "
                    f"server CPU {results[-1]['server_cpu_per_s']:.2f} s/s, {results[-1]['cpu_ms_per_state']:.1f} ms per state",
                    flush=True,
                )
        finally:
            if server is not None:
                server.stop()
    print_report(results, base, args)
    if args.json:
        with open(args.json, "w") as handle:
            json.dump({"baseline": base, "results": results}, handle, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
