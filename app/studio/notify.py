"""Notifications to every browser tab, and the guard that turns a failed GUI action into one.

A GUI callback never raises into viser's threads: :meth:`Notifier.guard` runs the action and
shows any exception as a notification titled "Error" (the message as its body) to all clients.
What was shown is kept in :attr:`Notifier.history`, so tests can check it without a browser.
"""

from __future__ import annotations

import logging
import threading
import time
from collections import deque
from collections.abc import Callable
from typing import Any, TypeVar

import viser

logger = logging.getLogger(__name__)

T = TypeVar("T")

#: Seconds before a notification closes itself (errors stay longer).
AUTO_CLOSE = 6.0
ERROR_AUTO_CLOSE = 12.0
#: The same notification again within this many seconds is not shown again (drag-update errors).
REPEAT_WINDOW = 2.0


class Notifier:
    """Shows notifications on every connected client of ``server``."""

    def __init__(self, server: viser.ViserServer, keep: int = 100) -> None:
        self.server = server
        #: (title, body, level) of the notifications shown, newest last.
        self.history: deque[tuple[str, str, str]] = deque(maxlen=keep)
        self._lock = threading.Lock()
        self._last: tuple[str, str, float] = ("", "", -1e9)

    def notify(self, title: str, body: str = "", level: str = "info") -> None:
        """Show ``title``/``body`` to everyone; level "info", "success", "warning" or "error"."""
        colours: dict[str, Any] = {"success": "green", "warning": "yellow", "error": "red"}
        now = time.monotonic()
        with self._lock:
            self.history.append((title, body, level))
            repeated = self._last[:2] == (title, body) and now - self._last[2] < REPEAT_WINDOW
            self._last = (title, body, now)
        if repeated:
            return
        for client in list(self.server.get_clients().values()):
            try:
                client.add_notification(
                    title,
                    body,
                    auto_close_seconds=ERROR_AUTO_CLOSE if level == "error" else AUTO_CLOSE,
                    color=colours.get(level),
                )
            except Exception:  # a client that just left
                logger.debug("notification to client %s failed", client.client_id, exc_info=True)

    def error(self, error: BaseException | str) -> None:
        """Show an error (its message) as a notification titled "Error"."""
        message = str(error) or type(error).__name__
        if isinstance(error, KeyError) and error.args:
            message = str(error.args[0])
        self.notify("Error", message, "error")

    def guard(self, action: Callable[..., T], *args: Any, **kwargs: Any) -> T | None:
        """``action(*args, **kwargs)``, or None after showing its exception as an error."""
        try:
            return action(*args, **kwargs)
        except Exception as error:
            logger.info("studio action %s failed: %s", getattr(action, "__name__", action), error)
            self.error(error)
            return None

    def callback(self, action: Callable[..., Any], *args: Any, **kwargs: Any) -> Callable[[Any], None]:
        """A viser event callback that runs ``action(*args, **kwargs)`` under :meth:`guard`."""

        def run(_event: Any) -> None:
            self.guard(action, *args, **kwargs)

        return run
