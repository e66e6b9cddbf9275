"""The machine's load, printed beside every benchmark table: a loaded machine slows peers unevenly."""

from __future__ import annotations

import os


def load_average() -> str:
    """``load average (1, 5, 15 min): a, b, c on N cores``, read now."""
    one, five, fifteen = os.getloadavg()
    return f"load average (1, 5, 15 min): {one:.2f}, {five:.2f}, {fifteen:.2f} on {os.cpu_count()} cores"
