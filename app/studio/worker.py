"""One background thread that runs the front end's slow work in submission order.

Gizmo events arrive on viser's event loop in order; handing them to one :class:`Worker` keeps
that order (viser's thread pool does not) and keeps the event loop free. A burst of drag
updates coalesces: an item submitted with the same ``coalesce`` key as the newest pending one
replaces it, so a slow re-plan never builds a backlog, while "end" events (no key) always run.
"""

from __future__ import annotations

import logging
import threading
import time
from collections import deque
from collections.abc import Callable
from typing import Any

logger = logging.getLogger(__name__)

Item = tuple[object, Callable[..., Any], tuple[Any, ...]]


class Worker:
    """A daemon thread named ``name`` running submitted calls one at a time."""

    def __init__(self, name: str) -> None:
        self._items: deque[Item] = deque()
        self._cond = threading.Condition()
        self._closed = False
        self._busy = False
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self._thread.start()

    def submit(self, fn: Callable[..., Any], *args: Any, coalesce: object = None) -> None:
        """Run ``fn(*args)`` after everything submitted before (dropped once closed)."""
        with self._cond:
            if self._closed:
                return
            if coalesce is not None and self._items and self._items[-1][0] == coalesce:
                self._items[-1] = (coalesce, fn, args)
            else:
                self._items.append((coalesce, fn, args))
            self._cond.notify_all()

    def wait_idle(self, timeout: float = 10.0) -> bool:
        """Block until nothing is pending or running; False on timeout."""
        deadline = time.monotonic() + timeout
        with self._cond:
            while self._items or self._busy:
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    return False
                self._cond.wait(remaining)
        return True

    def close(self, timeout: float = 5.0) -> None:
        """Drop pending work, let the running call finish and end the thread."""
        with self._cond:
            self._closed = True
            self._items.clear()
            self._cond.notify_all()
        if self._thread is not threading.current_thread():
            self._thread.join(timeout)

    def _run(self) -> None:
        while True:
            with self._cond:
                while not self._items and not self._closed:
                    self._cond.wait()
                if self._closed:
                    self._cond.notify_all()
                    return
                _, fn, args = self._items.popleft()
                self._busy = True
            try:
                fn(*args)
            except Exception:  # the callers report their own errors; never end the thread
                logger.exception("front-end work %r failed", fn)
            finally:
                with self._cond:
                    self._busy = False
                    self._cond.notify_all()
