"""Waiting in tests for what answers in its own time (threads, servers, pages, replicas): one helper for every package.

>>> wait_for(lambda: 42, timeout=1.0)
42
"""

from __future__ import annotations

import asyncio
import time
from collections.abc import Callable
from typing import Any


def wait_for(predicate: Callable[[], Any], timeout: float = 10.0, what: str = "a condition", *, interval: float = 0.02) -> Any:
    """The first truthy value of ``predicate()``, asked every ``interval`` s; AssertionError after ``timeout`` s."""
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout} s waiting for {what}")
        time.sleep(interval)


async def wait_for_async(predicate: Callable[[], Any], timeout: float = 10.0, what: str = "a condition", *, interval: float = 0.05) -> Any:
    """:func:`wait_for` inside an event loop: the loop runs on while it waits."""
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout} s waiting for {what}")
        await asyncio.sleep(interval)
