"""Alembic's entry point: runs the migrations on the connection :mod:`app.store.migrations` passes."""

from alembic import context

from app.store.models import Base

connection = context.config.attributes["connection"]
context.configure(connection=connection, target_metadata=Base.metadata)
with context.begin_transaction():
    context.run_migrations()
