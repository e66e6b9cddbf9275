"""Load clients that start together: the threads of the studio benchmarks' mixed loads."""

from __future__ import annotations

import threading
from collections.abc import Callable


def run_together(count: int, client: Callable[[int, threading.Barrier], None], what: str) -> None:
    """Run ``client(i, barrier)`` for i < ``count`` in as many threads and wait for them all.

    Each client calls ``barrier.wait()`` where its timed part starts, so the load begins at once;
    a client that fails aborts the barrier (the others must not wait for it).

    Raises:
        RuntimeError: Some clients failed (chained from the first error), naming ``what`` they were.
    """
    barrier = threading.Barrier(count)
    errors: list[BaseException] = []

    def run(i: int) -> None:
        try:
            client(i, barrier)
        except BaseException as error:
            errors.append(error)
            barrier.abort()

    pool = [threading.Thread(target=run, args=(i,)) for i in range(count)]
    for thread in pool:
        thread.start()
    for thread in pool:
        thread.join()
    if errors:
        raise RuntimeError(f"{len(errors)} {what} failed") from errors[0]
