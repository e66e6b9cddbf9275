"""Change notifications from the service to its viewers (the 3D studio, tests)."""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable
from typing import Any

logger = logging.getLogger(__name__)

#: Event listener: ``listener(topic, payload)``. Topics: "skills" (the list changed), "skill"
#: ({"id": ...}: a skill's model or via-points changed), "sim" (the scene or the active skill
#: changed), "generalizer" ({"id": ...}), "replay" ({"generalizer_id", "success", "tries", "details",
#: "execution_id"}), "notify" ({"title", "body", "level"}).
Listener = Callable[[str, dict[str, Any]], None]


class Events:
    """Synchronous publish/subscribe; a failing listener is logged, never raised to the caller."""

    def __init__(self) -> None:
        self._listeners: list[Listener] = []
        self._lock = threading.Lock()

    def subscribe(self, listener: Listener) -> None:
        """Call ``listener(topic, payload)`` after every change."""
        with self._lock:
            self._listeners.append(listener)

    def unsubscribe(self, listener: Listener) -> None:
        """Stop calling ``listener`` (no error if it was not subscribed)."""
        with self._lock:
            if listener in self._listeners:
                self._listeners.remove(listener)

    def publish(self, topic: str, payload: dict[str, Any]) -> None:
        """Tell every listener."""
        with self._lock:
            listeners = list(self._listeners)
        for listener in listeners:
            try:
                listener(topic, payload)
            except Exception:  # a broken viewer must not fail a REST call
                logger.exception("event listener %r failed on %s", listener, topic)
