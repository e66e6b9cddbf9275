"""Small least-recently-used caches for the compiled models' reusable parts (thread-safe)."""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Hashable
from typing import Generic, TypeVar

import numpy as np

_V = TypeVar("_V")


class LRU(Generic[_V]):
    """At most ``size`` values by key; a lookup makes its entry the most recent.

    Copies of a model share their caches and may be evaluated in different threads, so every
    operation holds the cache's lock.

    Args:
        size: Entries kept (>= 1); storing one more drops the least recently used.
    """

    def __init__(self, size: int) -> None:
        self.size = size
        self._items: OrderedDict[Hashable, _V] = OrderedDict()
        self._lock = threading.Lock()

    def get(self, key: Hashable) -> _V | None:
        """The value stored under ``key``, or None."""
        with self._lock:
            value = self._items.get(key)
            if value is not None:
                self._items.move_to_end(key)
            return value

    def put(self, key: Hashable, value: _V) -> _V:
        """Store ``value`` under ``key`` and return it."""
        with self._lock:
            self._items[key] = value
            self._items.move_to_end(key)
            if len(self._items) > self.size:
                self._items.popitem(last=False)
            return value

    def clear(self) -> None:
        """Drop every entry."""
        with self._lock:
            self._items.clear()

    def __len__(self) -> int:
        return len(self._items)


class PhaseLRU(Generic[_V]):
    """An :class:`LRU` keyed by a tag and the contents of a 1-D array of phases.

    A long phase grid is not hashed: its size and end points pick the entry, and a byte
    comparison with the stored grid confirms it (a viewer re-queries the same 1000 phases on
    every redraw).

    Args:
        size: Entries kept (>= 1).
    """

    def __init__(self, size: int) -> None:
        self._lru: LRU[tuple[bytes, _V]] = LRU(size)

    @staticmethod
    def _key(tag: Hashable, x: np.ndarray) -> Hashable:
        return (tag, x.size, float(x[0]), float(x[-1])) if x.size else (tag, 0)

    def get(self, tag: Hashable, x: np.ndarray) -> _V | None:
        """The value stored for ``tag`` and phases equal to ``x``, or None."""
        entry = self._lru.get(self._key(tag, x))
        return entry[1] if entry is not None and entry[0] == x.tobytes() else None

    def put(self, tag: Hashable, x: np.ndarray, value: _V) -> _V:
        """Store ``value`` for ``tag`` and ``x`` (replacing another grid with the same key) and return it."""
        self._lru.put(self._key(tag, x), (x.tobytes(), value))
        return value

    def clear(self) -> None:
        """Drop every entry."""
        self._lru.clear()
