"""Classroom-room load benchmark: one instructor at 30 Hz, 200 students in one room, on a live ``dhlab serve``.

    python benchmarks/bench_rooms.py                    # about 40 s
    python benchmarks/bench_rooms.py --json out.json    # also write the figures as JSON
    python benchmarks/bench_rooms.py --students 100 --seconds 5 --processes 1

The server runs in a subprocess (``python -m app.cli serve`` on 127.0.0.1 and a
free port, fresh temporary ``DHLAB_CACHE_DIR``, ``DHLAB_WARM=0``;
benchmarks/bench_api.py's ``Server``).  Students are ``websockets`` clients
(tests/classroom/load.py, permessage-deflate on, as browsers negotiate it) in
``--processes`` client subprocesses; the instructor, a *stalled* student (a
raw socket with a 2 KiB receive buffer that joins and then never reads) and
a *leaver* (disconnects halfway) complete the room.  Everything runs on this
one machine, so latencies compare epoch-ms timestamps of one clock:

* fan-out: the server's ``sent_at`` (when the room broadcast the state) → a
  student received it;
* end to end: the instructor sent the state (``view.t0``) → a student received it.

Baseline: the same run with one student alone in a room, in the same server
run.  Figures: each healthy student's updates/s (min over students), the
latencies p50/p95/p99/max over all deliveries, gaps in ``seq`` (dropped
states) for healthy students, how many got the final state, the server's CPU
time per second, the states conflated for slow members (GET
/api/rooms/{code}).  Targets (issue 6): ≥ 20 updates/s for every student,
p95 ≤ 100 ms, no gaps.  Reports, never fails on a missed target (exit status 1
only when the server cannot be started or the room cannot be set up).
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_api import HOST, Server, free_port, percentile  # noqa: E402

from tests.classroom import load  # noqa: E402

LOAD_SCRIPT = ROOT / "tests" / "classroom" / "load.py"
TARGET_RATE = 20.0
TARGET_P95_MS = 100.0


def cpu_seconds(pid: int) -> float:
    with open(f"/proc/{pid}/stat") as handle:
        fields = handle.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def summarize(logs: list[dict], sent: int, seconds: float) -> dict:
    """Figures over the healthy students' logs (dicts of StudentLog.summary())."""
    rates = []
    for log in logs:
        driven = len(log["end_to_end_ms"])
        span = (log["last_ms"] - log["first_ms"]) / 1000.0 if driven > 1 else 0.0
        rates.append((driven - 1) / span if span > 0 else 0.0)
    fanout = [v for log in logs for v in log["fanout_ms"]]
    e2e = [v for log in logs for v in log["end_to_end_ms"]]
    received = [len(log["end_to_end_ms"]) for log in logs]
    return {
        "students": len(logs),
        "rate_min": min(rates) if rates else 0.0,
        "rate_median": percentile(rates, 50),
        "fanout_p50": percentile(fanout, 50), "fanout_p95": percentile(fanout, 95), "fanout_p99": percentile(fanout, 99),
        "fanout_max": max(fanout) if fanout else float("nan"),
        "e2e_p50": percentile(e2e, 50), "e2e_p95": percentile(e2e, 95), "e2e_p99": percentile(e2e, 99),
        "e2e_max": max(e2e) if e2e else float("nan"),
        "gaps": sum(log["gaps"] for log in logs),
        "students_with_gaps": sum(1 for log in logs if log["gaps"]),
        "final": sum(1 for log in logs if log["final"]),
        "received_min": min(received) if received else 0, "sent": sent, "errors": [log["error"] for log in logs if log["error"]][:3],
        "deliveries": len(e2e), "seconds": seconds,
    }


async def one_student_baseline(url: str, seconds: float, rate: float, pad: int) -> dict:
    room = load.create_room(url)
    teacher = await load.instructor_connect(url, room)
    try:
        follower = asyncio.create_task(load.students_until(url, room["code"], ["alone"], time.time() + seconds + 60))
        await load.wait_for_students(teacher, 1, 30)
        sent = await load.drive(teacher, seconds, rate, pad=pad)
        logs = await follower
    finally:
        await teacher.close()
    return {"sent": sent, "figures": summarize([logs[0].summary()], sent["sent"], sent["seconds"])}


async def classroom(url: str, pid: int, students: int, processes: int, seconds: float, rate: float, workdir: str, pad: int, deflate: bool = True) -> dict:
    room = load.create_room(url)
    code = room["code"]
    teacher = await load.instructor_connect(url, room)
    stalled = await asyncio.to_thread(load.StalledStudent, url, code)
    until = time.time() + seconds + 120
    children, outputs = [], []
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    client_cpu_before = usage.ru_utime + usage.ru_stime
    try:
        per = [students // processes + (1 if i < students % processes else 0) for i in range(processes)]
        for i, count in enumerate(per):
            out = os.path.join(workdir, f"students{i}.json")
            outputs.append(out)
            command = [sys.executable, str(LOAD_SCRIPT), "--url", url, "--code", code, "--students", str(count),
                       "--prefix", f"p{i}s", "--until", str(until), "--out", out]
            if i == 0:
                command += ["--leaver", "leaver", "--leave-after", str(seconds / 2)]
            if not deflate:
                command.append("--no-deflate")
            children.append(subprocess.Popen(command, cwd=ROOT, env={**os.environ, "PYTHONPATH": str(ROOT)}))
        started = time.perf_counter()
        seen = await load.wait_for_students(teacher, students + 2, 120)
        join_s = time.perf_counter() - started
        if seen < students + 2:
            raise RuntimeError(f"only {seen} of {students + 2} students joined")
        info_before = await asyncio.to_thread(load.room_info, url, code)
        cpu_before, wall_before = cpu_seconds(pid), time.perf_counter()
        sent = await load.drive(teacher, seconds, rate, pad=pad)
        cpu = (cpu_seconds(pid) - cpu_before) / (time.perf_counter() - wall_before)
        load_average = os.getloadavg()[0]
        for child in children:
            await asyncio.to_thread(child.wait, seconds + 150)
        usage = resource.getrusage(resource.RUSAGE_CHILDREN)
        client_cpu = usage.ru_utime + usage.ru_stime - client_cpu_before
        info_after = await asyncio.to_thread(load.room_info, url, code)
    finally:
        stalled.close()
        await teacher.close()
        for child in children:
            if child.poll() is None:
                child.kill()
    per_process = [json.load(open(out)) for out in outputs]
    logs = [entry for entries in per_process for entry in entries]
    leaver = next(log for log in logs if log["name"] == "leaver")
    healthy = [log for log in logs if log is not leaver]
    by_process = [percentile([v for log in entries if log["name"] != "leaver" for v in log["fanout_ms"]], 95) for entries in per_process]
    return {
        "sent": sent,
        "join_s": join_s,
        "fanout_p95_by_process": by_process,
        "server_cpu_per_s": cpu,
        "client_cpu_s": client_cpu,
        "load_average": load_average,
        "figures": summarize(healthy, sent["sent"], sent["seconds"]),
        "leaver_states": len(leaver["end_to_end_ms"]),
        "leaver_final": leaver["final"],
        "members_before": info_before["students"],
        "members_after": info_after["students"],
        "conflated": info_after["conflated"],
    }


def print_report(base: dict, room: dict, args: argparse.Namespace) -> None:
    b, r = base["figures"], room["figures"]

    def ratio(x: float, y: float) -> str:
        return f"{x / y:5.2f}×" if y else "   n/a"

    print(
        f"\nclassroom room: 1 instructor at {args.rate:g} Hz for {args.seconds:g} s, {args.students} students "
        f"in {args.processes} client process(es) + 1 stalled + 1 leaving; baseline: 1 student alone"
    )
    print(
        f"  instructor sent {room['sent']['sent']} states at {room['sent']['rate_hz']:.1f} Hz "
        f"(baseline run {base['sent']['rate_hz']:.1f} Hz); {args.students + 2} joined in {room['join_s']:.2f} s"
    )
    rows = [
        ("updates/s per student, min", r["rate_min"], b["rate_min"], "/s"),
        ("updates/s per student, median", r["rate_median"], b["rate_median"], "/s"),
        ("fan-out latency p50", r["fanout_p50"], b["fanout_p50"], "ms"),
        ("fan-out latency p95", r["fanout_p95"], b["fanout_p95"], "ms"),
        ("fan-out latency p99", r["fanout_p99"], b["fanout_p99"], "ms"),
        ("fan-out latency max", r["fanout_max"], b["fanout_max"], "ms"),
        ("end-to-end latency p50", r["e2e_p50"], b["e2e_p50"], "ms"),
        ("end-to-end latency p95", r["e2e_p95"], b["e2e_p95"], "ms"),
        ("end-to-end latency p99", r["e2e_p99"], b["e2e_p99"], "ms"),
        ("end-to-end latency max", r["e2e_max"], b["e2e_max"], "ms"),
    ]
    print(f"  {'':34}{'200 room':>10}{'baseline':>10}{'ratio':>9}".replace("200", str(args.students)))
    for name, value, baseline, unit in rows:
        print(f"  {name:34}{value:8.1f}{unit:>2}{baseline:8.1f}{unit:>2}{ratio(value, baseline):>9}")
    own, own_base = room["sent"].get("own_ms") or [], base["sent"].get("own_ms") or []
    print(
        f"  the instructor's own copy back (its send → the broadcast it receives): p50 {percentile(own, 50):.1f} ms, "
        f"p95 {percentile(own, 95):.1f} ms (baseline run {percentile(own_base, 95):.1f} ms)"
    )
    print(
        f"  dropped states (seq gaps), healthy students: {r['gaps']} in {r['students_with_gaps']} students; "
        f"final state received by {r['final']}/{r['students']}; fewest states received {r['received_min']}/{r['sent']}"
    )
    print(
        f"  deliveries measured: {r['deliveries']}; server CPU {room['server_cpu_per_s']:.2f} s/s while driving; "
        f"student processes {room['client_cpu_s']:.1f} s CPU in all; load average {room['load_average']:.1f} at the end "
        f"(on {os.cpu_count()} CPUs, other work included); states conflated for slow members: {room['conflated']}"
    )
    print(
        "  fan-out p95 by client process: "
        + ", ".join(f"{v:.1f} ms" for v in room["fanout_p95_by_process"])
        + " (one process far above the others: that client process was short of CPU, not the server)"
    )
    print(
        f"  leaver got {room['leaver_states']} states before leaving; members {room['members_before']} before, "
        f"{room['members_after']} after (the stalled one stays)"
    )
    if r["errors"]:
        print(f"  student errors: {r['errors']}")
    checks = [
        (f"every student ≥ {TARGET_RATE:g} updates/s", r["rate_min"] >= TARGET_RATE),
        (f"fan-out p95 ≤ {TARGET_P95_MS:g} ms", r["fanout_p95"] <= TARGET_P95_MS),
        (f"end-to-end p95 ≤ {TARGET_P95_MS:g} ms", r["e2e_p95"] <= TARGET_P95_MS),
        ("no state dropped for healthy students", r["gaps"] == 0 and r["final"] == r["students"]),
    ]
    print("  targets: " + "; ".join(f"{name}: {'met' if ok else 'MISSED'}" for name, ok in checks))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--students", type=int, default=200)
    parser.add_argument("--processes", type=int, default=2)
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--rate", type=float, default=30.0)
    parser.add_argument("--pad", type=int, default=0, help="bytes of extra view settings in each state (default none: ~230-byte states)")
    parser.add_argument("--no-deflate", action="store_true", help="students do not offer permessage-deflate (to see its cost)")
    parser.add_argument("--json", help="write the figures here")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="dhlab-bench-rooms-") as workdir:
        port = free_port()
        server = Server(port, os.path.join(workdir, "cache"), workers=1)
        try:
            startup = server.wait_healthy()
            url = f"http://{HOST}:{port}"
            print(f"dhlab serve on {url} (healthy after {startup:.1f} s); machine: {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f}")
            base = asyncio.run(one_student_baseline(url, min(args.seconds, 5.0), args.rate, args.pad))
            room = asyncio.run(
                classroom(url, server.process.pid, args.students, args.processes, args.seconds, args.rate, workdir, args.pad, not args.no_deflate)
            )
        except Exception as error:  # noqa: BLE001 - reported, exit status 1
            print(f"bench_rooms: {type(error).__name__}: {error}\n{server.output()}", file=sys.stderr)
            return 1
        finally:
            server.stop()
    print_report(base, room, args)
    if args.json:
        for part in (base, room):
            part["sent"].pop("own_ms", None)
        with open(args.json, "w") as out:
            json.dump({"baseline": base, "room": room, "args": vars(args)}, out, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
