"""After a server restart, a hall of pages reconnects spread over a window (exponential backoff, full jitter)."""

from __future__ import annotations

import time

from .support import free_port, live_server, local_only, scene_of, wait_until

PAGES = 8
# every `new WebSocket` of the page, stamped on the shared wall clock (performance.timeOrigin is per page)
RECORD_SOCKETS = """
window.__sockets = [];
const Original = window.WebSocket;
window.WebSocket = class extends Original {
  constructor(url, ...rest) {
    super(url, ...rest);
    window.__sockets.push({url: String(url), at: performance.timeOrigin + performance.now()});
  }
};
"""


def _session_attempts(page) -> list[float]:
    return [s["at"] for s in page.evaluate("window.__sockets") if s["url"].endswith("/ws/session")]


def test_pages_reconnect_after_a_restart_spread_over_a_window(browser, tmp_path):
    port = free_port()
    contexts, pages = [], []
    with live_server(tmp_path / "cache", warm=False, port=port) as url:
        for index in range(PAGES):
            context = browser.new_context(viewport={"width": 1000, "height": 700})
            local_only(context)
            if index:  # one 3D view is enough to see it reconnect: eight loading twice in software WebGL took minutes
                context.route("**/viser/**", lambda route: route.abort())
            context.add_init_script(RECORD_SOCKETS)
            page = context.new_page()
            page.goto(url + "/?robot=planar-2r")
            contexts.append(context)
            pages.append(page)
        for page in pages:
            page.wait_for_function("document.querySelector('#connection').textContent === 'live'", timeout=180_000)
        stopped = time.time() * 1000  # the server stops as the block ends
    with live_server(tmp_path / "cache", warm=False, port=port) as url:
        first_retries = []
        for page in pages:
            page.wait_for_function("window.__sockets.filter(s => s.url.endsWith('/ws/session')).length >= 2", timeout=180_000)
            first_retries.append(min(at for at in _session_attempts(page) if at >= stopped))
        for page in pages:  # every page is back
            page.wait_for_function("document.querySelector('#connection').textContent === 'live'", timeout=180_000)
        # the first page's 3D view is a client of the new server, showing that page's new session
        sid = pages[0].evaluate("window.dhlab.sid")
        wait_until(lambda: (scene := scene_of(url, sid))["connected"] and scene["frames"], timeout=120)
    for context in contexts:
        context.close()
    spread = max(first_retries) - min(first_retries)
    # a fixed schedule retries every page within a few ms of the others; full jitter over the first 1 s window
    # leaves all eight within 200 ms with probability 8 · 0.2^7 ≈ 1e-4
    assert spread > 200, sorted(round(t - stopped) for t in first_retries)
