"""Every near-miss of the bearer token is refused: prefixes, suffixes, case, padding, other schemes."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
from fastapi.testclient import TestClient
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from app.main import create_app
from app.settings import Settings
from tests.app.api.conftest import BASE

TOKEN = "s3cret-Token_42"


def near_misses() -> st.SearchStrategy[str]:
    """Authorization header values that are close to ``Bearer TOKEN`` but not it."""
    edits = st.one_of(
        st.text(st.characters(min_codepoint=32, max_codepoint=126), min_size=1, max_size=3).map(
            lambda extra: TOKEN + extra
        ),
        st.integers(0, len(TOKEN) - 1).map(lambda n: TOKEN[:n]),
        st.integers(1, len(TOKEN) - 1).map(lambda n: TOKEN[n:]),
        st.integers(0, len(TOKEN) - 1).map(lambda i: TOKEN[:i] + TOKEN[i].swapcase() + TOKEN[i + 1 :]),
        st.integers(0, len(TOKEN) - 1).map(lambda i: TOKEN[:i] + TOKEN[i + 1 :]),
    )
    bearer = edits.filter(lambda token: token.strip() != TOKEN).map(lambda token: f"Bearer {token}")
    schemes = st.sampled_from(["Basic", "Token", "bearer:", "Bearer,"]).map(lambda s: f"{s} {TOKEN}")
    return st.one_of(bearer, schemes)


@pytest.fixture(scope="module")
def guarded(tmp_path_factory: pytest.TempPathFactory) -> Iterator[TestClient]:
    """A studio without simulation whose REST API needs ``Bearer TOKEN``."""
    db = tmp_path_factory.mktemp("token") / "studio.db"
    with TestClient(create_app(Settings(**{**BASE, "db": db, "simulate": False, "token": TOKEN}))) as client:
        yield client


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(header=near_misses())
def test_near_misses_of_the_token_are_all_refused(guarded: TestClient, header: str) -> None:
    client = guarded
    assert client.get("/api/skills", headers={"Authorization": header}).status_code == 401, header
    assert client.get("/api/skills", headers={"Authorization": f"Bearer {TOKEN}"}).status_code == 200
