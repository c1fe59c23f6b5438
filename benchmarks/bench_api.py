"""REST API benchmark: a real ``dhlab serve`` on loopback, figures with baselines measured in the same run.

    python benchmarks/bench_api.py                    # everything, about a minute (< 3 min)
    python benchmarks/bench_api.py --json out.json    # also write the figures as JSON
    python benchmarks/bench_api.py --quick            # fewer requests

The server runs in a subprocess (``python -m app.cli serve`` on 127.0.0.1 and a
free port) with a fresh temporary ``DHLAB_CACHE_DIR`` and ``DHLAB_WARM=0``, so
nothing is cached when it starts.  Clients are ``http.client`` connections
with keep-alive, one per thread (lighter than httpx, so the client steals
less CPU from the server on a small machine).  Figures:

* ``POST /api/evaluate`` for puma560 with random q, q̇, q̈ every request: first
  from the direct algorithms (one client, while the server derives and compiles
  the PUMA's kernel in a worker), then, once the replies' ``X-Dhlab-Evaluate-Path``
  header says ``compiled`` (the PUMA's derivations asked for first, as warming
  would), from the compiled kernel, the robot given by id and
  as an inline spec, at 1 and 8 concurrent clients: p50, p99 and requests/s.
  Baselines: the direct algorithms' p50 and ``GET /healthz`` measured the same way.
* ``POST /api/kinematics`` for articulated-6r-spherical-wrist: cold (never
  seen: the name carries a per-run nonce) against cached (the same request
  repeated).  Baseline: the cold request.
* Single-flight: 30 identical cold derivations at once (a planar-3r variant
  never seen, every symbol renamed so that sympy's caches in the workers do not
  help either) against one cold derivation of sibling variants, one before and
  one after.  The server's own count (``app.state.workers.computed``) is
  not exposed over HTTP, so two outside measures stand in for it: wall time
  (30 at once ≈ one derivation plus 30 cached answers, not 30 / workers
  derivations) and the CPU time of the worker processes (from /proc on Linux:
  ≈ one derivation's, not 30).

Targets: evaluate p50 ≤ 2 ms and p99 ≤ 20 ms (one client; with N clients in a
closed loop latency ≈ N / throughput, so no latency target there) and ≥ 1,000
requests/s; cached kinematics p50 ≤ 20 ms and ≥ 50× faster than cold; 30
identical cold requests cost one derivation.  The script reports and never
fails on a missed target (exit status 1 only when the server cannot be started
or a derivation request fails outright).  The server is always stopped, in a
``finally``.  ``--app MODULE:ATTR`` serves another ASGI app with uvicorn
instead of ``dhlab serve``, to compare a change against the same figures.
"""

from __future__ import annotations

import argparse
import contextlib
import copy
import http.client
import json
import os
import random
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
import uuid
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
HOST = "127.0.0.1"
DEADLINE_S = 170.0  # the whole run stays under 3 minutes
REQUEST_TIMEOUT_S = 60.0


# --------------------------------------------------------------------------- server


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((HOST, 0))
        return s.getsockname()[1]


class Server:
    """``dhlab serve`` in its own process group, stopped (SIGTERM, then SIGKILL of the group) in :meth:`stop`."""

    def __init__(self, port: int, cache_dir: str, workers: int | None, asgi_app: str | None = None):
        self.port = port
        env = dict(os.environ)
        env.update({"DHLAB_CACHE_DIR": cache_dir, "DHLAB_WARM": "0", "PYTHONUNBUFFERED": "1"})
        env.setdefault("DHLAB_DERIVE_TIMEOUT", "300")  # the PUMA's dynamics (for its evaluate kernel) on a loaded machine
        if workers is not None:
            env["DHLAB_WORKERS"] = str(workers)
        env["PYTHONPATH"] = str(ROOT) + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
        self.log = tempfile.TemporaryFile(mode="w+")
        command = ([sys.executable, "-m", "uvicorn", asgi_app, "--host", HOST, "--port", str(port), "--log-level", "warning"]
                   if asgi_app else [sys.executable, "-m", "app.cli", "serve", "--host", HOST, "--port", str(port)])
        self.process = subprocess.Popen(
            command,
            cwd=ROOT, env=env, stdout=self.log, stderr=subprocess.STDOUT, start_new_session=True,
        )

    def wait_healthy(self, timeout: float = 60.0) -> float:
        start = time.perf_counter()
        while time.perf_counter() - start < timeout:
            if self.process.poll() is not None:
                raise RuntimeError(f"the server exited with status {self.process.returncode}:\n{self.output()}")
            try:
                conn = http.client.HTTPConnection(HOST, self.port, timeout=2)
                conn.request("GET", "/healthz")
                response = conn.getresponse()
                response.read()
                conn.close()
                if response.status == 200:
                    return time.perf_counter() - start
            except OSError:
                pass
            time.sleep(0.1)
        raise RuntimeError(f"the server did not answer /healthz within {timeout:g} s:\n{self.output()}")

    def output(self) -> str:
        self.log.seek(0)
        return self.log.read()[-4000:]

    def worker_cpu_seconds(self) -> float | None:
        """utime + stime of every descendant of the server process (the derivation workers), from /proc."""
        try:
            ticks = os.sysconf("SC_CLK_TCK")
            children: dict[int, list[int]] = {}
            stats: dict[int, float] = {}
            for entry in os.listdir("/proc"):
                if not entry.isdigit():
                    continue
                try:
                    with open(f"/proc/{entry}/stat") as handle:
                        fields = handle.read().rsplit(")", 1)[1].split()
                except OSError:
                    continue
                pid, ppid = int(entry), int(fields[1])
                children.setdefault(ppid, []).append(pid)
                stats[pid] = (int(fields[11]) + int(fields[12])) / ticks
        except (OSError, ValueError, AttributeError):
            return None
        total, stack = 0.0, list(children.get(self.process.pid, []))
        while stack:
            pid = stack.pop()
            total += stats.get(pid, 0.0)
            stack.extend(children.get(pid, []))
        return total

    def stop(self) -> None:
        if self.process.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                self.process.send_signal(signal.SIGTERM)
            try:
                self.process.wait(timeout=15)
            except subprocess.TimeoutExpired:
                pass
        # the workers are in the server's process group (start_new_session): end any left behind
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.killpg(self.process.pid, signal.SIGKILL)
        with contextlib.suppress(subprocess.TimeoutExpired):
            self.process.wait(timeout=5)
        self.log.close()


# --------------------------------------------------------------------------- client


class Client:
    """One keep-alive HTTP/1.1 connection; reconnects if the server closed it."""

    def __init__(self, port: int):
        self.port = port
        self.conn: http.client.HTTPConnection | None = None

    def request(self, method: str, path: str, body: bytes | None = None) -> tuple[int, bytes, dict[str, str]]:
        headers = {"content-type": "application/json"} if body is not None else {}
        for attempt in range(2):
            if self.conn is None:
                self.conn = http.client.HTTPConnection(HOST, self.port, timeout=REQUEST_TIMEOUT_S)
            try:
                self.conn.request(method, path, body=body, headers=headers)
                response = self.conn.getresponse()
                data = response.read()
                return response.status, data, dict(response.getheaders())
            except (http.client.RemoteDisconnected, ConnectionResetError, BrokenPipeError):
                self.conn.close()
                self.conn = None
                if attempt:
                    raise
        raise AssertionError("unreachable")

    def close(self) -> None:
        if self.conn is not None:
            self.conn.close()


def percentile(values: list[float], p: float) -> float:
    """The p-th percentile with linear interpolation between closest ranks (numpy's default): the one definition
    every benchmark uses, so their p95 figures compare."""
    ordered = sorted(values)
    if not ordered:
        return float("nan")
    k = (len(ordered) - 1) * p / 100
    lo, hi = int(k), min(int(k) + 1, len(ordered) - 1)
    return ordered[lo] + (ordered[hi] - ordered[lo]) * (k - lo)


def load(port: int, make_request, concurrency: int, total: int, max_seconds: float, warmup: int = 20) -> dict:
    """``total`` requests from ``concurrency`` threads (each its own connection), stopping early after ``max_seconds``."""
    latencies: list[float] = []
    errors: list[str] = []
    lock = threading.Lock()
    remaining = [total]
    stop_at = [0.0]
    barrier = threading.Barrier(concurrency + 1)

    def worker(seed: int) -> None:
        rng = random.Random(seed)
        client = Client(port)
        try:
            for _ in range(warmup):
                client.request(*make_request(rng))
            barrier.wait()
            while True:
                with lock:
                    if remaining[0] <= 0 or time.perf_counter() > stop_at[0]:
                        return
                    remaining[0] -= 1
                method, path, body = make_request(rng)
                t0 = time.perf_counter()
                try:
                    status, data, _ = client.request(method, path, body)
                except (OSError, http.client.HTTPException) as error:
                    status, data = 0, repr(error).encode()
                    client.close()
                    client = Client(port)
                elapsed = time.perf_counter() - t0
                with lock:
                    if status == 200:
                        latencies.append(elapsed)
                    else:
                        errors.append(f"{status}: {data[:200]!r}")
        finally:
            client.close()

    threads = [threading.Thread(target=worker, args=(i,), daemon=True) for i in range(concurrency)]
    for t in threads:
        t.start()
    stop_at[0] = time.perf_counter() + 3600
    barrier.wait(timeout=120)
    start = time.perf_counter()
    stop_at[0] = start + max_seconds
    for t in threads:
        t.join(timeout=max_seconds + REQUEST_TIMEOUT_S)
    wall = time.perf_counter() - start
    done = len(latencies)
    return {
        "requests": done,
        "errors": len(errors),
        "first_error": errors[0] if errors else None,
        "p50_ms": percentile(latencies, 50) * 1e3,
        "p99_ms": percentile(latencies, 99) * 1e3,
        "mean_ms": (statistics.fmean(latencies) * 1e3) if latencies else float("nan"),
        "rps": done / wall if wall > 0 else float("nan"),
        "wall_s": wall,
    }


def wait_for_kernel(port: int, make_request, limit: float) -> float | None:
    """Seconds until /api/evaluate answers from the compiled kernel (its X-Dhlab-Evaluate-Path header), None past ``limit``."""
    client, rng, start = Client(port), random.Random(1), time.perf_counter()
    try:
        while time.perf_counter() - start < limit:
            status, _, headers = client.request(*make_request(rng))
            if status == 200 and headers.get("x-dhlab-evaluate-path") == "compiled":
                return time.perf_counter() - start
            time.sleep(1.0)
    finally:
        client.close()
    return None


def post_json(client: Client, path: str, payload: dict) -> tuple[float, int, bytes]:
    body = json.dumps(payload).encode()
    t0 = time.perf_counter()
    status, data, _ = client.request("POST", path, body)
    return time.perf_counter() - t0, status, data


# --------------------------------------------------------------------------- figures


class Report:
    def __init__(self) -> None:
        self.rows: list[dict] = []

    def add(self, name: str, value: float, unit: str, baseline: float | None = None, baseline_name: str = "",
            target: float | None = None, target_kind: str = "max", note: str = "") -> None:
        ratio = value / baseline if baseline not in (None, 0) and baseline == baseline else None
        met = None
        if target is not None and value == value:
            met = value <= target if target_kind == "max" else value >= target
        self.rows.append({"figure": name, "value": value, "unit": unit, "baseline": baseline, "baseline_name": baseline_name,
                          "ratio": ratio, "target": target, "target_kind": target_kind, "met": met, "note": note})

    def print(self) -> None:
        def fmt(v: float | None, unit: str = "") -> str:
            if v is None or v != v:
                return "-"
            text = f"{v:.0f}" if abs(v) >= 100 else f"{v:.3g}" if abs(v) < 10 else f"{v:.1f}"
            return f"{text} {unit}".strip()

        table = [["figure", "value", "ratio vs baseline", "target", "met"]]
        for r in self.rows:
            ratio = f"{r['ratio']:.3g}x {r['baseline_name']}" if r["ratio"] is not None else "-"
            target = "-" if r["target"] is None else ("<= " if r["target_kind"] == "max" else ">= ") + fmt(r["target"], r["unit"])
            met = {None: "", True: "yes", False: "NO"}[r["met"]]
            table.append([r["figure"], fmt(r["value"], r["unit"]), ratio, target, met])
        widths = [max(len(row[c]) for row in table) for c in range(len(table[0]))]
        for i, row in enumerate(table):
            print("  ".join(cell.ljust(widths[c]) for c, cell in enumerate(row)).rstrip())
            if i == 0:
                print("  ".join("-" * w for w in widths))
        notes = [f"  {r['figure']}: {r['note']}" for r in self.rows if r["note"]]
        if notes:
            print("\nnotes:")
            print("\n".join(notes))


def fetch_spec(client: Client, robot_id: str) -> dict:
    status, data, _ = client.request("GET", f"/api/robots/{robot_id}")
    if status != 200:
        raise RuntimeError(f"GET /api/robots/{robot_id} answered {status}: {data[:300]!r}")
    return json.loads(data)


def variant(spec: dict, tag: str) -> dict:
    """The same robot under a name never seen before (the name is part of the content address)."""
    result = copy.deepcopy(spec)
    result.pop("id", None)
    result["name"] = f"{spec.get('name', 'robot')} [bench {tag}]"
    return result


def renamed(spec: dict, tag: str) -> dict:
    """The same robot with every symbol (parameters and joint variables) renamed ``<name>z<tag>``.

    A new name alone makes a new content address for the server's cache; renaming the symbols too
    keeps sympy's in-process caches in the workers from making a second derivation of the same
    structure cheaper than the first, so two variants are equally cold.
    """
    import re

    result = variant(spec, tag)
    names = set(result.get("parameters", {})) | {j.get("q", f"q{i}") for i, j in enumerate(result["joints"], start=1)}
    pattern = re.compile(r"\b(" + "|".join(sorted(map(re.escape, names), key=len, reverse=True)) + r")\b")

    def walk(value):
        if isinstance(value, str):
            return pattern.sub(lambda m: f"{m.group(1)}z{tag}", value)
        if isinstance(value, list):
            return [walk(v) for v in value]
        if isinstance(value, dict):
            return {k: walk(v) for k, v in value.items()}
        return value

    for key in ("joints", "links", "bodies", "gravity"):
        if key in result:
            result[key] = walk(result[key])
    for i, joint in enumerate(result["joints"], start=1):
        joint.setdefault("q", f"q{i}z{tag}")
    result["parameters"] = {f"{k}z{tag}": v for k, v in result.get("parameters", {}).items()}
    return result


def tiny_spec(tag: str) -> dict:
    return {"name": f"bench warm-up {tag}", "joints": [{"type": "R", "a": "l1", "theta": "q1"}], "parameters": {"l1": 1.0}}


def run(args: argparse.Namespace) -> dict:
    begin = time.perf_counter()
    nonce = uuid.uuid4().hex[:8]
    report = Report()
    info: dict = {"nonce": nonce, "cpus": os.cpu_count()}
    with contextlib.suppress(OSError):
        info["loadavg_before"] = os.getloadavg()
    n = 150 if args.quick else 600
    seconds = 4.0 if args.quick else 10.0

    with tempfile.TemporaryDirectory(prefix="dhlab-bench-cache-") as fresh_dir:
        cache_dir = args.cache_dir or fresh_dir
        server = Server(free_port(), cache_dir, args.workers, args.app)
        try:
            info["startup_s"] = server.wait_healthy()
            port = server.port
            client = Client(port)
            workers = args.workers or int(os.environ.get("DHLAB_WORKERS") or 2)

            # make sure every worker process is up (spawned, sympy imported) before timing derivations
            with ThreadPoolExecutor(workers) as pool:
                warm = list(pool.map(lambda i: post_json(Client(port), "/api/kinematics", {"robot": tiny_spec(f"{nonce}-{i}")}),
                                     range(workers)))
            if any(status != 200 for _, status, _ in warm):
                raise RuntimeError(f"warm-up derivation failed: {warm[0][1]} {warm[0][2][:300]!r}")

            puma = fetch_spec(client, "puma560")
            puma.pop("id", None)
            dof = len(puma["joints"])

            def healthz(rng):
                return "GET", "/healthz", None

            def evaluate_by(robot):
                def make(rng):
                    vec = lambda: [rng.uniform(-1.5, 1.5) for _ in range(dof)]  # noqa: E731
                    return "POST", "/api/evaluate", json.dumps({"robot": robot, "q": vec(), "qd": vec(), "qdd": vec()}).encode()
                return make

            # ---- evaluate: the direct algorithms (while the kernel is built in a worker), then the compiled kernel
            results: dict = {}
            first_path = Client(port).request(*evaluate_by("puma560")(random.Random(0)))[2].get("x-dhlab-evaluate-path")
            results["evaluate_direct_c1"] = load(port, evaluate_by("puma560"), 1, n, seconds)
            # the kernel is compiled from the cached derivations (warming does this when DHLAB_WARM is on)
            derive_started = time.perf_counter()
            for kind in ("kinematics", "dynamics"):
                _, status, data = post_json(client, f"/api/{kind}", {"robot": "puma560"})
                if status != 200:
                    raise RuntimeError(f"puma560 {kind} answered {status}: {data[:300]!r}")
            info["puma_derivations_s"] = time.perf_counter() - derive_started
            waited = wait_for_kernel(port, evaluate_by("puma560"), args.kernel_wait)
            info["kernel_wait_s"] = waited
            compiled = waited is not None
            for conc in (1, args.concurrency):
                base = load(port, healthz, conc, n, seconds)
                results[f"healthz_c{conc}"] = base
                for label, robot in (("id", "puma560"), ("spec", puma)):
                    results[f"evaluate_{label}_c{conc}"] = load(port, evaluate_by(robot), conc, n, seconds)
            direct = results["evaluate_direct_c1"]
            report.add("evaluate puma560 (by id), 1 client, direct algorithms p50", direct["p50_ms"], "ms",
                       note=f"first answer's path: {first_path}; before the PUMA's derivations were asked for "
                            f"({info['puma_derivations_s']:.1f} s) and its kernel compiled")
            path_note = "compiled kernel" if compiled else f"direct algorithms: no kernel within {args.kernel_wait:.0f} s"
            for conc in (1, args.concurrency):
                base = results[f"healthz_c{conc}"]
                report.add(f"GET /healthz p50, {conc} client(s)", base["p50_ms"], "ms", note="" if conc > 1 else "the baseline: HTTP + framework cost of a small answer (a sync route: the thread pool, and the stores asked whether they answer)")
                report.add(f"GET /healthz req/s, {conc} client(s)", base["rps"], "req/s")
                for label in ("id", "spec"):
                    r = results[f"evaluate_{label}_c{conc}"]
                    what = f"evaluate puma560 ({'by id' if label == 'id' else 'inline spec'}), {conc} client(s)"
                    # latency targets are for one client: with N clients in a closed loop p50 ≈ N / throughput
                    if conc == 1 and label == "id":
                        report.add(f"{what} p50", r["p50_ms"], "ms", direct["p50_ms"], "the direct algorithms p50", 2.0, note=path_note)
                    else:
                        report.add(
                            f"{what} p50",
                            r["p50_ms"],
                            "ms",
                            base["p50_ms"],
                            "healthz p50",
                            2.0 if conc == 1 else None,
                            note=""
                            if conc == 1 or label == "spec"
                            else f"no latency target at {conc} clients: in a closed loop latency ≈ clients / throughput",
                        )
                    report.add(f"{what} p99", r["p99_ms"], "ms", base["p99_ms"], "healthz p99", 20.0 if conc == 1 else None)
                    report.add(
                        f"{what} req/s",
                        r["rps"],
                        "req/s",
                        base["rps"],
                        "healthz req/s",
                        1000.0,
                        "min",
                        note=f"{r['errors']} errors: {r['first_error']}" if r["errors"] else "",
                    )
            if time.perf_counter() - begin - (info.get("kernel_wait_s") or 0.0) > DEADLINE_S - 60:
                raise RuntimeError("out of time before the derivation figures")

            # ---- kinematics: cold vs cached
            arm = variant(fetch_spec(client, "articulated-6r-spherical-wrist"), f"{nonce}-cold")
            cold_s, status, data = post_json(client, "/api/kinematics", {"robot": arm})
            if status != 200:
                raise RuntimeError(f"cold kinematics answered {status}: {data[:300]!r}")
            cold_answer = json.loads(data)
            cached = []
            for _ in range(20 if args.quick else 50):
                elapsed, status, data = post_json(client, "/api/kinematics", {"robot": arm})
                if status != 200 or json.loads(data) != cold_answer:
                    raise RuntimeError(f"cached kinematics answered {status} or a different answer")
                cached.append(elapsed)
            # the same by built-in id (a different content address: the built-in name)
            id_cold_s, status, _ = post_json(client, "/api/kinematics", {"robot": "articulated-6r-spherical-wrist"})
            cached_id = [post_json(client, "/api/kinematics", {"robot": "articulated-6r-spherical-wrist"})[0] for _ in range(20)]
            cached_p50 = percentile(cached, 50)
            results["kinematics"] = {
                "cold_s": cold_s,
                "cached_p50_ms": cached_p50 * 1e3,
                "cached_p99_ms": percentile(cached, 99) * 1e3,
                "by_id_cold_s": id_cold_s,
                "by_id_cached_p50_ms": percentile(cached_id, 50) * 1e3,
                "answer_bytes": len(data),
            }
            report.add("kinematics 6R cold (inline spec)", cold_s * 1e3, "ms", note="first request for a spec never seen: one derivation in a worker")
            report.add("kinematics 6R cached p50 (inline spec)", cached_p50 * 1e3, "ms", cold_s * 1e3, "cold", 20.0)
            report.add("kinematics 6R speed-up, cold / cached p50", cold_s / cached_p50, "x", target=50.0, target_kind="min")
            report.add(
                "kinematics 6R cached p50 (by id)",
                percentile(cached_id, 50) * 1e3,
                "ms",
                id_cold_s * 1e3,
                "cold by id",
                20.0,
                note="robot given as the built-in id: its YAML is read and validated again on every request",
            )

            # ---- single-flight: one cold derivation vs 30 identical ones at once
            # three variants of planar-3r with every symbol renamed, so each is equally cold (server cache and
            # sympy's caches in the workers): one alone before, 30 identical at once, one alone after
            planar = fetch_spec(client, "planar-3r")
            before_spec, many_spec, after_spec = (renamed(planar, f"{nonce}{k}") for k in "abc")

            def one_cold(spec: dict) -> tuple[float, float | None]:
                cpu_start = server.worker_cpu_seconds()
                elapsed, status, data = post_json(client, "/api/kinematics", {"robot": spec})
                cpu_end = server.worker_cpu_seconds()
                if status != 200:
                    raise RuntimeError(f"cold planar-3r kinematics answered {status}: {data[:300]!r}")
                return elapsed, (cpu_end - cpu_start) if cpu_start is not None and cpu_end is not None else None

            before_s, before_cpu = one_cold(before_spec)
            body = json.dumps({"robot": many_spec}).encode()
            barrier = threading.Barrier(args.identical)

            def identical(_):
                c = Client(port)
                c.conn = http.client.HTTPConnection(HOST, port, timeout=REQUEST_TIMEOUT_S)
                c.conn.connect()  # connections open before the clock starts
                barrier.wait(timeout=30)
                t0 = time.perf_counter()
                status, data, _ = c.request("POST", "/api/kinematics", body)
                c.close()
                return t0, time.perf_counter(), status, data

            cpu_start = server.worker_cpu_seconds()
            with ThreadPoolExecutor(args.identical) as pool:
                answers = list(pool.map(identical, range(args.identical)))
            cpu_end = server.worker_cpu_seconds()
            after_s, after_cpu = one_cold(after_spec)
            repeat = [post_json(client, "/api/kinematics", {"robot": many_spec})[0] for _ in range(20)]
            repeat_p50 = percentile(repeat, 50)
            wall = max(a[1] for a in answers) - min(a[0] for a in answers)
            statuses = sorted({a[2] for a in answers})
            distinct = len({a[3] for a in answers})
            one_s = (before_s + after_s) / 2
            cpu_one = (before_cpu + after_cpu) / 2 if before_cpu is not None and after_cpu is not None else None
            cpu_many = cpu_end - cpu_start if cpu_start is not None and cpu_end is not None else None
            serial = one_s * args.identical / workers
            results["single_flight"] = {
                "one_before_s": before_s,
                "one_after_s": after_s,
                "concurrent": args.identical,
                "wall_s": wall,
                "statuses": statuses,
                "distinct_answers": distinct,
                "worker_cpu_one_before_s": before_cpu,
                "worker_cpu_one_after_s": after_cpu,
                "worker_cpu_concurrent_s": cpu_many,
                "without_single_flight_s": serial,
                "cached_p50_s": repeat_p50,
            }
            report.add(
                "planar-3r cold kinematics, 1 request",
                one_s * 1e3,
                "ms",
                note=f"mean of one before ({before_s * 1e3:.0f} ms) and one after ({after_s * 1e3:.0f} ms), each a fresh variant",
            )
            report.add(
                f"planar-3r cold, {args.identical} identical at once (wall)",
                wall * 1e3,
                "ms",
                one_s * 1e3,
                "one request",
                (2 * one_s + args.identical * repeat_p50) * 1e3,
                note=f"statuses {statuses}, {distinct} distinct answer(s); without single-flight about "
                f"{args.identical}/{workers} x one = {serial * 1e3:.0f} ms; expected with single-flight: one derivation plus "
                f"{args.identical} cached answers = {(one_s + args.identical * repeat_p50) * 1e3:.0f} ms; target shown: "
                f"less than a second derivation more than that",
            )
            report.add("planar-3r cached p50 (same spec, repeated)", repeat_p50 * 1e3, "ms", one_s * 1e3, "one cold request")
            if cpu_one is not None and cpu_many is not None:
                report.add(
                    f"worker CPU, {args.identical} identical at once",
                    cpu_many * 1e3,
                    "ms",
                    cpu_one * 1e3,
                    "one derivation",
                    2 * cpu_one * 1e3,
                    note="utime+stime of the server's worker processes from /proc (10 ms ticks), standing in for "
                    "app.state.workers.computed: ratio ~1 means one derivation ran, ~30 means 30 ran",
                )
            info["elapsed_s"] = time.perf_counter() - begin
            with contextlib.suppress(OSError):
                info["loadavg_after"] = os.getloadavg()
            client.close()
        finally:
            server.stop()

    print_header("REST", info)
    report.print()
    print(
        "\nLatencies are client-side (request written to answer read) on loopback; client and server share the CPUs, "
        "so on a loaded machine every figure is pessimistic."
    )
    return {"info": info, "figures": report.rows, "raw": results}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--json", metavar="PATH", help="also write the figures as JSON")
    parser.add_argument("--quick", action="store_true", help="fewer requests (about 30 s)")
    parser.add_argument("--concurrency", type=int, default=8, help="concurrent clients for the load figures (default 8)")
    parser.add_argument("--identical", type=int, default=30, help="identical cold derivations at once (default 30)")
    parser.add_argument("--app", metavar="MODULE:ATTR", help="serve this ASGI app with uvicorn instead of 'dhlab serve' (to A/B a change)")
    parser.add_argument("--workers", type=int, help="DHLAB_WORKERS for the server (default: the environment's, else 2)")
    parser.add_argument(
        "--kernel-wait", type=float, default=600.0, help="seconds to wait for the PUMA's compiled kernel (a fresh cache derives its dynamics first: 30-230 s)"
    )
    parser.add_argument("--cache-dir", help="the server's DHLAB_CACHE_DIR (default: a fresh temporary one); a kept one skips the derivations")
    return run_and_write(run, parser.parse_args(argv), "bench_api", (threading.BrokenBarrierError,))


def print_header(kind: str, info: dict) -> None:
    """The line above a benchmark's table: the machine, its load before and after, the server's start-up and the run."""
    print(
        f"dhlab {kind} benchmark: server on {HOST}, {info['cpus']} CPUs, load average before "
        f"{' '.join(f'{x:.2f}' for x in info.get('loadavg_before', ()))}, after "
        f"{' '.join(f'{x:.2f}' for x in info.get('loadavg_after', ()))}; server start {info['startup_s']:.1f} s; "
        f"run {info['elapsed_s']:.0f} s\n"
    )


def run_and_write(run, args, name: str, failures: tuple[type[BaseException], ...] = ()) -> int:
    """A benchmark's main: run(args), a one-line message and exit 1 on a server failure, the figures as JSON with --json."""
    try:
        result = run(args)
    except (RuntimeError, OSError, *failures) as error:
        print(f"{name}: {error}", file=sys.stderr)
        return 1
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=2, default=float))
        print(f"\nwrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
