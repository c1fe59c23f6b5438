"""How the suite shares a 2-core machine between its two xdist workers (``-n 2 --dist loadgroup
--no-loadscope-reorder``, pyproject.toml: the groups are handed out in the order set here, not largest first).

The browser tests (tests/page) form two groups, handed out first: one worker takes the large one, the other the
small one (``LATE_BROWSER``, files whose pages barely use the 3D view), so two Chromiums share the machine only for
the small group's few minutes (two for the whole run starved it and the pages' waits ran out).  Every other file
is a group of its own, so its module fixtures (a live server, the built-in robots' derivations) are built once;
the slowest (``SLOW_FIRST``) come first, so the run ends on short files and both workers finish together.
"""

from __future__ import annotations

from pathlib import Path

import pytest

BROWSER = Path(__file__).parent / "page"
LATE_BROWSER = {"test_checker_page.py", "test_conventions_page.py", "test_exports_page.py", "test_student_page.py",
                "test_urdf_page.py", "test_wide_results_page.py"}
# the slowest other files (about 0.5-3 minutes each on the 2-core machine), in that order
SLOW_FIRST = ["tests/api/test_api_fuzz.py", "tests/api/test_api_builtins.py", "tests/api/test_api_faults.py",
              "tests/symbolic/test_decimals.py", "tests/cli/test_cli.py", "tests/symbolic/test_conventions.py",
              "tests/symbolic/test_kinematics_properties.py", "tests/api/test_api_staged.py"]
ROOT = Path(__file__).parent.parent


def _rank(item) -> tuple[int, int]:
    if item.path.is_relative_to(BROWSER):
        return (0, 1 if item.path.name in LATE_BROWSER else 0)
    name = item.path.relative_to(ROOT).as_posix() if item.path.is_relative_to(ROOT) else ""
    return (1, SLOW_FIRST.index(name) if name in SLOW_FIRST else len(SLOW_FIRST))


def _group(item) -> str:
    if item.path.is_relative_to(BROWSER):
        return "browser-late" if item.path.name in LATE_BROWSER else "browser"
    return str(item.path)


def pytest_collection_modifyitems(config, items):
    items.sort(key=_rank)  # stable: the tests of a file keep their order
    for item in items:
        item.add_marker(pytest.mark.xdist_group(_group(item)))


@pytest.fixture
def prefix():
    """A key prefix of its own on the real Redis (tests/classroom/redis_support.py: skipped when none answers, a
    failure under CI=true), every key under it removed afterwards."""
    from tests.classroom.redis_support import REDIS_URL, remove_keys, require_redis, unique_prefix

    require_redis()
    value = unique_prefix()
    yield value
    remove_keys(REDIS_URL, value)
