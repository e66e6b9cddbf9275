"""Setting a GUI value from the server without running its callbacks.

viser calls a GUI input's ``on_update`` callbacks synchronously when the server assigns its
``value`` (or changes a dropdown's options so that its value changes). The front end redraws its
panels from the service, and those redraws must not act as if the user had changed something.
:class:`Quiet` marks such assignments per thread; callbacks wrapped by :meth:`Quiet.wrap` skip.
"""

from __future__ import annotations

import contextlib
import threading
from collections.abc import Callable, Iterator
from typing import Any


class Quiet:
    """A per-thread "the server is assigning" flag."""

    def __init__(self) -> None:
        self._local = threading.local()

    @property
    def active(self) -> bool:
        """Whether this thread is inside :meth:`__call__`'s context."""
        return bool(getattr(self._local, "depth", 0))

    @contextlib.contextmanager
    def __call__(self) -> Iterator[None]:
        self._local.depth = getattr(self._local, "depth", 0) + 1
        try:
            yield
        finally:
            self._local.depth -= 1

    def assign(self, handle: Any, value: Any) -> None:
        """Set a GUI input's ``value`` quietly (its callbacks skip)."""
        with self():
            setattr(handle, "value", value)  # noqa: B010 (the stubs hide viser's setter from mypy)

    def wrap(self, callback: Callable[[Any], None]) -> Callable[[Any], None]:
        """``callback`` that does nothing while this thread assigns quietly."""

        def run(event: Any) -> None:
            if not self.active:
                callback(event)

        return run
