"""Fixtures for the REST API tests (tests/api).

Every app is built with ``warm_builtins=False`` and a temporary cache directory
(``tests/api/support.settings``), except the test of warming itself.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))


@pytest.fixture
def client(tmp_path):
    """A TestClient over a fresh app (2 workers, 60 s limit), its own cache directory."""
    from .support import open_client

    with open_client(tmp_path / "cache") as c:
        yield c
