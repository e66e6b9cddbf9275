"""A job whose module loads torch at import, as the experiments' modules do."""

from __future__ import annotations

import torch


def torch_threads(shared: None, job: int) -> int:
    """The thread count torch has while the job runs."""
    return torch.get_num_threads()
