"""Teaching-page benchmark: page load and slider-to-readout latency in Debian's Chromium, baselines in the same run.

    python benchmarks/bench_page.py            # about a minute
    python benchmarks/bench_page.py --quick    # fewer samples
    python benchmarks/bench_page.py --json out.json

A live ``dhlab serve`` on 127.0.0.1 (fresh cache, built-ins warmed) and
headless Chromium via Playwright (tests/page/support.py).  Figures:

* page ready: from navigation start to ``document.body.dataset.ready`` (robot
  accepted by the server, sliders built, first numbers rendered), for
  planar-2r and puma560, each load in a fresh browser context (cold HTTP
  cache).  Baseline: loading a static file of the app (``/static/app.css``
  as a document) the same way.
* slider to readout: from a slider's ``input`` event to the numbers panel
  showing the new values (a MutationObserver on ``#numbers``), for puma560,
  p50 and p95 over N moves.  Includes the page's one-message-per-frame
  throttle, the session websocket round trip, the server's evaluation and
  scene update.  Baseline: a ``fetch('/healthz')`` round trip from the same
  page.
  Measured twice: with the 3D view (in headless Chromium viser renders with
  software WebGL on the page's main thread, since the iframe is same-origin,
  and that dominates) and with the 3D view's requests blocked (the page and
  the server alone, what a machine with a GPU approaches).
* slider to scene: from the ``input`` event to the server's viser holding the
  new frame poses (polled over the scene endpoint; coarse, ≥ 1 ms
  resolution) — viser then batches to the browser at ≈ 60 Hz.

Targets (issue 4): page ready ≤ 1.5 s on localhost; slider-to-readout
p95 ≤ 50 ms.  Reports, never fails on a missed target.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_api import percentile  # noqa: E402  (one percentile definition across the benchmarks)
from page.support import launch_chromium, live_server, local_only, scene_of  # noqa: E402

READY = "document.body.dataset.ready === '1'"

SLIDER_TO_READOUT = """async ([count, index]) => {
  const slider = document.querySelector(`#q-${index}`);
  const numbers = document.querySelector('#numbers');
  const low = Number(slider.min), high = Number(slider.max);
  const latencies = [];
  for (let i = 0; i < count; i++) {
    const rendered = new Promise((resolve) => {
      const observer = new MutationObserver(() => { observer.disconnect(); resolve(performance.now()); });
      observer.observe(numbers, {subtree: true, childList: true, characterData: true});
    });
    const start = performance.now();
    slider.value = low + (high - low) * (0.3 + 0.4 * ((i * 37) % 100) / 100);
    slider.dispatchEvent(new Event('input', {bubbles: true}));
    latencies.push((await rendered) - start);
    await new Promise((r) => setTimeout(r, 20));
  }
  return latencies;
}"""

FETCH_ROUND_TRIP = """async (count) => {
  const latencies = [];
  for (let i = 0; i < count; i++) {
    const start = performance.now();
    await (await fetch('/healthz', {cache: 'no-store'})).json();
    latencies.push(performance.now() - start);
  }
  return latencies;
}"""


def page_ready_ms(browser, url: str, ready: str | None) -> float:
    context = browser.new_context(viewport={"width": 1440, "height": 900})
    local_only(context)
    try:
        page = context.new_page()
        page.goto(url)
        if ready:
            page.wait_for_function(ready, timeout=60_000)
        return page.evaluate("performance.now()")
    finally:
        context.close()


def slider_to_scene_ms(browser, base: str, count: int) -> list[float]:
    context = browser.new_context(viewport={"width": 1440, "height": 900})
    local_only(context)
    try:
        page = context.new_page()
        page.goto(base + "/#robot=puma560")
        page.wait_for_function(READY, timeout=60_000)
        sid = page.evaluate("window.dhlab.sid")
        deadline = time.monotonic() + 30
        while "frame 6" not in scene_of(base, sid)["frames"]:  # the 3D client attaches a little after the page is ready
            if time.monotonic() > deadline:
                raise RuntimeError("the 3D view did not connect")
            time.sleep(0.1)
        latencies = []
        for i in range(count):
            before = scene_of(base, sid)["frames"]["frame 6"]["position"]
            value = -1.0 + 2.0 * ((i * 37) % 100) / 100
            start = time.perf_counter()
            page.evaluate("v => { const s = document.querySelector('#q-0'); s.value = v; s.dispatchEvent(new Event('input', {bubbles: true})); }", value)
            while scene_of(base, sid)["frames"]["frame 6"]["position"] == before and time.perf_counter() - start < 2:
                pass
            latencies.append(1000 * (time.perf_counter() - start))
        return latencies
    finally:
        context.close()


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    loads, moves = (3, 40) if args.quick else (8, 200)
    figures = {}
    from playwright.sync_api import sync_playwright

    with tempfile.TemporaryDirectory() as tmp, live_server(Path(tmp) / "cache") as base, sync_playwright() as playwright:
        browser = launch_chromium(playwright)
        page_ready_ms(browser, base + "/", READY)  # the first load compiles the default robot: not a figure
        for robot in ("planar-2r", "puma560"):
            page_ready_ms(browser, f"{base}/#robot={robot}", READY)
            samples = [page_ready_ms(browser, f"{base}/#robot={robot}", READY) for _ in range(loads)]
            figures[f"page ready {robot} (ms)"] = statistics.median(samples)
        figures["baseline: static file load (ms)"] = statistics.median(page_ready_ms(browser, base + "/static/app.css", None) for _ in range(loads))

        for label, with_3d in (("with the 3D view", True), ("3D view blocked", False)):
            context = browser.new_context(viewport={"width": 1440, "height": 900})
            local_only(context)
            if not with_3d:  # no viser client: the page alone, without headless Chromium's software WebGL on its main thread
                context.route("**/viser/**", lambda route: route.abort())
            page = context.new_page()
            page.goto(base + "/#robot=puma560")
            page.wait_for_function(READY, timeout=60_000)
            page.wait_for_timeout(3000)  # let the 3D view connect and draw before measuring
            readout = page.evaluate(SLIDER_TO_READOUT, [moves, 1])
            fetches = page.evaluate(FETCH_ROUND_TRIP, moves)
            context.close()
            figures[f"slider to readout p50, {label} (ms)"] = statistics.median(readout)
            figures[f"slider to readout p95, {label} (ms)"] = percentile(readout, 95)
            figures[f"baseline: fetch /healthz p50, {label} (ms)"] = statistics.median(fetches)
        scene = slider_to_scene_ms(browser, base, max(20, moves // 4))
        figures["slider to server scene p50 (ms)"] = statistics.median(scene)
        figures["slider to server scene p95 (ms)"] = percentile(scene, 95)
        browser.close()

    baseline_load = figures["baseline: static file load (ms)"]
    baseline_rtt = figures["baseline: fetch /healthz p50, 3D view blocked (ms)"]
    print(f"{'figure':42} {'value':>10}  ratio to baseline   target")
    for name, value in figures.items():
        if name.startswith("page ready"):
            ratio, target = value / baseline_load, ("≤ 1500 ms: " + ("met" if value <= 1500 else "MISSED"))
        elif name.startswith("slider to readout"):
            ratio = value / baseline_rtt
            target = ("≤ 50 ms: " + ("met" if value <= 50 else "MISSED")) if "p95" in name else ""
        elif name.startswith("slider to server"):
            ratio, target = value / baseline_rtt, ""
        else:
            ratio, target = 1.0, "(baseline)"
        print(f"{name:42} {value:10.1f}  {ratio:8.1f}×          {target}")
    if args.json:
        args.json.write_text(json.dumps(figures, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
