"""A live ``dhlab serve`` on 127.0.0.1 and Debian's Chromium driven by Playwright (tests/page, benchmarks/bench_page.py)."""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import socket
import subprocess
import sys
import time
import urllib.request
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from tests.polling import wait_for

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update", "--no-first-run"]
SCREENSHOTS = Path(__file__).resolve().parents[2] / "tests" / "page" / "screenshots"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextlib.contextmanager
def live_server(cache_dir: Path, warm: bool = True, port: int | None = None) -> Iterator[str]:
    """``dhlab serve --port P`` in a subprocess with its own cache; yields the base URL once /healthz answers."""
    port = port or free_port()
    command = [shutil.which("dhlab") or "dhlab", "serve", "--port", str(port)]
    if shutil.which("dhlab") is None:  # not installed as a script: the same entry point through the module
        command = [sys.executable, "-c", "import sys; from app.cli import main; sys.exit(main())", "serve", "--port", str(port)]
    # serve this checkout (an editable install may point at another copy of the repository)
    root = str(Path(__file__).resolve().parents[2])
    env = {**os.environ, "DHLAB_CACHE_DIR": str(cache_dir), "DHLAB_WARM": "1" if warm else "0",
           "PYTHONPATH": os.pathsep.join(p for p in (root, os.environ.get("PYTHONPATH")) if p)}
    log = open(cache_dir.parent / f"server-{port}.log", "w")
    process = subprocess.Popen(command, env=env, stdout=log, stderr=subprocess.STDOUT)
    url = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + 60
        while True:
            if process.poll() is not None:
                raise RuntimeError(f"dhlab serve exited with {process.returncode}: {(cache_dir.parent / f'server-{port}.log').read_text()[-2000:]}")
            try:
                with urllib.request.urlopen(url + "/healthz", timeout=2) as answer:
                    if answer.status == 200:
                        break
            except OSError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.2)
        yield url
    finally:
        process.terminate()
        try:
            process.wait(timeout=20)
        except subprocess.TimeoutExpired:
            process.kill()
        log.close()


def launch_chromium(playwright):
    if not Path(CHROMIUM).exists():
        raise RuntimeError(f"{CHROMIUM} is missing: install Debian's chromium (apt-get install -y chromium), as .ci/run does")
    return playwright.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)


def local_only(context) -> None:
    """Abort every request that would leave 127.0.0.0/8."""
    def route(route_request):
        host = route_request.request.url.split("/")[2].split(":")[0] if "://" in route_request.request.url else ""
        if route_request.request.url.startswith(("data:", "blob:")) or host.startswith("127.") or host == "localhost":
            return route_request.continue_()
        return route_request.abort()

    context.route("**/*", route)


def get_json(url: str) -> dict:
    with urllib.request.urlopen(url, timeout=10) as answer:
        return json.loads(answer.read())


def scene_of(base_url: str, sid: str) -> dict:
    """What the server's viser holds (and sent) for that page session: frame poses, gizmo, camera."""
    return get_json(f"{base_url}/api/sessions/{sid}/scene")


def rotation_of(wxyz) -> np.ndarray:
    w, x, y, z = np.asarray(wxyz, dtype=float) / np.linalg.norm(wxyz)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def project(camera: dict, point) -> tuple[float, float]:
    """Pixel coordinates in the viewer of a world point, for viser's camera (OpenCV axes, vertical fov)."""
    R = rotation_of(camera["wxyz"])
    p = R.T @ (np.asarray(point, dtype=float) - np.asarray(camera["position"], dtype=float))
    focal = (camera["image_height"] / 2) / np.tan(camera["fov"] / 2)
    return camera["image_width"] / 2 + focal * p[0] / p[2], camera["image_height"] / 2 + focal * p[1] / p[2]


wait_until = wait_for  # the pages' name for it
