"""Work that was running when the last server stopped is marked failed when the store opens.

A server killed during a training or an execution never writes its outcome; without this, the
row stays "training" or "running" forever and the service refuses to train, delete or query it.
"""

from __future__ import annotations

from dataclasses import dataclass
from datetime import datetime, timezone

from sqlalchemy import select
from sqlalchemy.orm import Session

from app.store.models import Execution, Generalizer

#: Why a recovered row failed (its ``error``, or ``details["error"]`` of an execution).
INTERRUPTED = "interrupted: the server stopped during training"
INTERRUPTED_EXECUTION = "interrupted: the server stopped during the execution"


@dataclass(frozen=True)
class Recovered:
    """What :func:`fail_interrupted` changed.

    Attributes:
        generalizers: Ids of the generalizers that were "training" and are now "failed".
        executions: Ids of the executions that were "running" and are now "failure".
    """

    generalizers: tuple[int, ...]
    executions: tuple[int, ...]


def fail_interrupted(session: Session) -> Recovered:
    """Marks every generalizer still "training" and every execution still "running" as failed.

    Call it only while no other server uses the database: the store does when it opens an
    SQLite file (whose lock it holds) or a PostgreSQL database no other store has open.

    Args:
        session: A session inside the opening transaction.

    Returns:
        The ids of the rows changed.
    """
    generalizers = session.scalars(select(Generalizer).where(Generalizer.status == "training")).all()
    for generalizer in generalizers:
        generalizer.status, generalizer.error = "failed", INTERRUPTED
    executions = session.scalars(select(Execution).where(Execution.outcome == "running")).all()
    for execution in executions:
        execution.outcome = "failure"
        execution.details = {**execution.details, "error": INTERRUPTED_EXECUTION}
        execution.finished_at = datetime.now(timezone.utc)
    session.flush()
    return Recovered(tuple(g.id for g in generalizers), tuple(e.id for e in executions))
