"""Torch on one intra-op thread while small networks train or score.

The studio's and the experiments' networks are small (tens of inputs, hundreds of rows), where
torch's thread pool costs more than it gains, and on shared cores far more: measured on 2 cores
with other work running, 1000 steps of the success discriminator on 12 rows took 11-33 s with
torch's default 2 threads and 1.0-1.8 s with one; one second of compliant wiping with its models
took 5.5 s and 1.3 s.
"""

from __future__ import annotations

import threading
from collections.abc import Iterator
from contextlib import contextmanager

_users = 0
_threads = 1
_lock = threading.Lock()


@contextmanager
def one_torch_thread() -> Iterator[None]:
    """Run torch on one intra-op thread inside the block. The setting is process-wide: the first
    of overlapping blocks (in any thread) lowers it, the last restores it."""
    import torch  # here, not at import: the command line starts without torch

    global _users, _threads
    with _lock:
        if _users == 0:
            _threads = torch.get_num_threads()
            torch.set_num_threads(1)
        _users += 1
    try:
        yield
    finally:
        with _lock:
            _users -= 1
            if _users == 0:
                torch.set_num_threads(_threads)
