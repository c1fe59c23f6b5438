"""How the suite shares a 2-core machine between its two xdist workers (``-n 2 --dist loadgroup
--no-loadscope-reorder``, pyproject.toml: the groups are handed out in the order set here, not largest first).

Most browser tests (tests/page) form one group, run by one worker, and come first, so the other worker takes
everything else meanwhile: two Chromiums with their live servers and viser's software WebGL at once for the
whole run starved the machine, and the pages' waits ran out.  A few browser files (``LATE_BROWSER``) form a
second group that comes last, so the worker that finishes the rest takes it while the first group ends.  Every other file is a group of its own, so its module fixtures (a
live server, the built-in robots' derivations) are built once.
"""

from __future__ import annotations

from pathlib import Path

import pytest

BROWSER = Path(__file__).parent / "page"
# browser files run last, by the worker that finishes the rest first: the browser tests alone take longer than
# everything else (about 26 against 16 minutes on the 2-core machine), so one worker cannot take them all; these
# overlap the first group only for its last minutes
LATE_BROWSER = {"test_checker_page.py", "test_conventions_page.py", "test_exports_page.py", "test_student_page.py",
                "test_urdf_page.py", "test_wide_results_page.py"}


def pytest_collection_modifyitems(config, items):
    browser = [item for item in items if item.path.is_relative_to(BROWSER) and item.path.name not in LATE_BROWSER]
    late = [item for item in items if item.path.is_relative_to(BROWSER) and item.path.name in LATE_BROWSER]
    rest = [item for item in items if not item.path.is_relative_to(BROWSER)]
    items[:] = browser + rest + late
    for item in browser:
        item.add_marker(pytest.mark.xdist_group("browser"))
    for item in late:
        item.add_marker(pytest.mark.xdist_group("browser-late"))
    for item in rest:
        item.add_marker(pytest.mark.xdist_group(str(item.path)))
