"""Waiting for a condition in tests that drive threads, processes or a browser."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any, TypeVar

T = TypeVar("T")

DEFAULT_TIMEOUT = 30.0


def wait_for(
    predicate: Callable[[], T],
    timeout: float = DEFAULT_TIMEOUT,
    interval: float = 0.05,
    message: str | Callable[[], str] = "condition was not met",
    page: Any = None,
) -> T:
    """Poll ``predicate`` until it returns something truthy and return that value.

    Raises ``AssertionError`` with ``message`` (and the timeout) when it never does;
    ``message`` may be a callable, evaluated only then, to report the last state seen.
    Exceptions raised by the predicate propagate at once. Pass ``page`` when the
    predicate depends on Playwright events (console messages, websocket frames): the
    sync API only delivers them while it is inside a call, so the wait then sleeps
    with ``page.wait_for_timeout`` instead of ``time.sleep``.
    """
    deadline = time.monotonic() + timeout
    while True:
        result = predicate()
        if result:
            return result
        if time.monotonic() >= deadline:
            text = message() if callable(message) else message
            raise AssertionError(f"{text} (waited {timeout:.1f} s)")
        if page is not None:
            page.wait_for_timeout(interval * 1000.0)
        else:
            time.sleep(interval)
