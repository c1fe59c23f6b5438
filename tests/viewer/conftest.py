"""Fixtures shared by the viewer tests."""

from __future__ import annotations

import pytest

from app.viewer.hub import ViewerHub


@pytest.fixture(scope="module")
def hub():
    """A running viser hub for one test module (its viser server on a free local port)."""
    hub = ViewerHub()
    hub.start()
    yield hub
    hub.stop()
