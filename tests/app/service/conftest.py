"""Fixtures of the service tests."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest

from app.service import Studio
from app.store import Store


@pytest.fixture
def studio(tmp_path: Path) -> Iterator[Studio]:
    """A studio on a fresh store without a simulation (modules that need one override it)."""
    store = Store(tmp_path / "s.db")
    studio = Studio(store, simulate=False)
    yield studio
    studio.close()
    store.close()
