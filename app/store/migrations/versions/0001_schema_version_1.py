"""Schema version 1: the tables as the first studio wrote them (ids without AUTOINCREMENT).

Databases reach it only by being stamped (see :mod:`app.store.migrations`); new ones are created
at the newest revision.

Revision ID: 0001
Revises: none
"""

revision = "0001"
down_revision = None


def upgrade() -> None:
    """Nothing: the baseline."""
