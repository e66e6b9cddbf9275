"""Notifications to every browser tab, the event log that keeps them, and progress of long actions.

A GUI callback never raises into viser's threads: :meth:`Notifier.guard` runs the action and
shows any exception as a notification titled "Error" (the message as its body) to all clients.
What was shown is kept in :attr:`Notifier.history`, so tests can check it without a browser, and
the last :data:`EVENT_LOG_SIZE` results and errors stay in the GUI's "Event log" folder, newest
first and in full, after their notifications close. An action that takes a while runs inside
``with notifier.progress("Fitting from demos"):``, which shows a loading notification until it
ends; the action's own result notification then takes its place.
"""

from __future__ import annotations

import logging
import threading
import time
from collections import deque
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from datetime import datetime
from typing import Any, TypeVar

import viser

logger = logging.getLogger(__name__)

T = TypeVar("T")

#: Seconds before a notification closes itself (errors stay longer).
AUTO_CLOSE = 6.0
ERROR_AUTO_CLOSE = 12.0
#: The same notification again within this many seconds is not shown again (drag-update errors).
REPEAT_WINDOW = 2.0
#: Entries the "Event log" folder keeps.
EVENT_LOG_SIZE = 20
_MARKDOWN_SPECIAL = str.maketrans({c: f"\\{c}" for c in "\\`*_{}[]<>()#+-.!|~"})


@dataclass(frozen=True)
class LogEntry:
    """One result or error in the event log.

    Attributes:
        time: When it was shown (local time of the server).
        level: "info", "success", "warning" or "error".
        title: The notification's title.
        body: Its whole text.
    """

    time: datetime
    level: str
    title: str
    body: str

    def markdown(self) -> str:
        """The entry as a markdown paragraph: time, level, title in bold, then the full text."""
        head = f"{self.time:%H:%M:%S} · {self.level} · **{_escape(self.title)}**"
        return f"{head}  \n{_escape(self.body)}" if self.body else head


def _escape(text: str) -> str:
    """``text`` with markdown's special characters escaped, its line breaks kept."""
    return "  \n".join(line.translate(_MARKDOWN_SPECIAL) for line in text.splitlines())


class Progress:
    """A loading notification on every client, shown until :meth:`done`."""

    def __init__(self, server: viser.ViserServer, title: str, body: str) -> None:
        self.title, self.body = title, body
        self._handles: list[viser.NotificationHandle] = []
        for client in list(server.get_clients().values()):
            try:
                self._handles.append(
                    client.add_notification(title, body, loading=True, with_close_button=False)
                )
            except Exception:  # a client that just left
                logger.debug("progress notification to client %s failed", client.client_id, exc_info=True)

    def done(self) -> None:
        """Closes the loading notification (idempotent)."""
        handles, self._handles = self._handles, []
        for handle in handles:
            try:
                handle.remove()
            except Exception:  # its client left
                logger.debug("closing a progress notification failed", exc_info=True)


class Notifier:
    """Shows notifications on every connected client of ``server``."""

    def __init__(self, server: viser.ViserServer, keep: int = 100) -> None:
        self.server = server
        #: (title, body, level) of the notifications shown, newest last.
        self.history: deque[tuple[str, str, str]] = deque(maxlen=keep)
        #: What the "Event log" folder shows, newest last.
        self.log: deque[LogEntry] = deque(maxlen=EVENT_LOG_SIZE)
        self._lock = threading.Lock()
        self._last: tuple[str, str, float] = ("", "", -1e9)
        with server.gui.add_folder("Event log", order=90):
            self.log_view = server.gui.add_markdown("Results and errors appear here, newest first.")

    def notify(self, title: str, body: str = "", level: str = "info") -> None:
        """Show ``title``/``body`` to everyone; level "info", "success", "warning" or "error"."""
        colours: dict[str, Any] = {"success": "green", "warning": "yellow", "error": "red"}
        now = time.monotonic()
        with self._lock:
            self.history.append((title, body, level))
            repeated = self._last[:2] == (title, body) and now - self._last[2] < REPEAT_WINDOW
            self._last = (title, body, now)
            if not repeated:
                self.log.append(LogEntry(datetime.now(), level, title, body))
                self.log_view.content = "\n\n".join(entry.markdown() for entry in reversed(self.log))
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

    def start(self, title: str, body: str = "") -> Progress:
        """Shows a loading notification titled ``title`` until the returned handle's ``done()``."""
        return Progress(self.server, title, body)

    @contextmanager
    def progress(self, title: str, body: str = "") -> Iterator[Progress]:
        """Shows a loading notification titled ``title`` while the block runs, closed when it ends.

        Use it around any action that may take more than half a second; notify the result
        after the block (an exception propagates to :meth:`guard`, which shows it).
        """
        shown = self.start(title, body)
        try:
            yield shown
        finally:
            shown.done()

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
