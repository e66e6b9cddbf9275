"""Where the benchmarks print and save: the terminal as it is, wide plain text when piped, JSON.

rich sizes its output to the terminal, and to 80 columns when there is none (a CI log, ``| tee``,
a file), which cuts every table cell to "…". Piped output gets a width none of our tables reaches
and no colour; ``--out FILE`` keeps the figures as JSON beside the machine's load.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from rich.console import Console

from app.bench.load import load_average

#: Columns of piped output (the widest table, the engine benchmark's, is about 100).
PIPED_WIDTH = 200


def console() -> Console:
    """A console for a benchmark's tables: the terminal's own, or plain and :data:`PIPED_WIDTH` wide."""
    terminal = Console()
    if terminal.is_terminal:
        return terminal
    return Console(width=PIPED_WIDTH, no_color=True, highlight=False, soft_wrap=True)


def write_figures(path: Path, benchmark: str, figures: Mapping[str, Any]) -> None:
    """Write a benchmark's ``figures`` (nested mappings of numbers; NaN becomes null) as JSON."""
    report = {
        "benchmark": benchmark,
        "finished": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "load": load_average(),
        "figures": _finite(figures),
    }
    path.write_text(json.dumps(report, indent=2, allow_nan=False) + "\n")


def _finite(value: Any) -> Any:
    if isinstance(value, Mapping):
        return {str(key): _finite(item) for key, item in value.items()}
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value
