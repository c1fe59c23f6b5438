"""Export buttons: LaTeX, Markdown, Python and C downloads of the current robot (GET for a built-in, POST for a spec)."""

from __future__ import annotations

from .support import SCREENSHOTS
from .test_page import open_page, wait_for_robot

TIMEOUT = 60_000


def downloaded(page, click) -> tuple[str, str]:
    with page.expect_download(timeout=TIMEOUT) as info:
        click()
    download = info.value
    return download.suggested_filename, open(download.path(), encoding="utf-8").read()


def body(text: str, comment: str) -> str:
    """The text after the generator's leading comment lines (what made the file)."""
    lines = text.splitlines()
    while lines and (not lines[0].strip() or lines[0].lstrip().startswith(comment)):
        lines.pop(0)
    return "\n".join(lines)


def test_export_downloads(page):
    requests = []
    page.on("request", lambda r: requests.append((r.method, r.url)) if "/api/" in r.url and "export" in r.url else None)
    open_page(page, "#robot=planar-2r")
    wait_for_robot(page, "Planar 2R", 2)

    name, text = downloaded(page, lambda: page.click(".export-button[data-format=tex]"))
    assert name.endswith(".tex") and body(text, "%").startswith("\\documentclass")
    name, text = downloaded(page, lambda: page.click(".export-button[data-format=md]"))
    assert name.endswith(".md") and body(text, "<!--").startswith("#")
    assert all(method == "GET" and "/api/robots/planar-2r/export" in url for method, url in requests)

    # an edited robot is sent as a spec (POST /api/export)
    page.evaluate("window.dhlab.state.modified = true")
    name, text = downloaded(page, lambda: page.click(".export-button[data-format=python]"))
    assert name.endswith(".py") and "import numpy" in text and "def forward_kinematics" in text
    assert requests[-1][0] == "POST" and requests[-1][1].endswith("/api/export")

    page.click(".export-button[data-format=c]")
    links = page.locator(".export-file")
    links.nth(1).wait_for(timeout=TIMEOUT)
    name, text = downloaded(page, lambda: links.nth(0).click())
    assert name.endswith(".h") and "#ifndef DHLAB_PLANAR_2R_H" in text
    name, text = downloaded(page, lambda: links.nth(1).click())
    assert name.endswith(".c") and "#include" in text
    page.locator("#export-bar").screenshot(path=str(SCREENSHOTS / "exports-c.png"))
    assert page.errors == []
