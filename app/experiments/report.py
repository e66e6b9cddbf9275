"""What every experiment shares: a progress bar, a results table beside the thesis, JSON, a plot.

An experiment module exposes ``run(seed: int, out: Path, quick: bool) -> Report``; the CLI finds
it through :data:`EXPERIMENTS`, calls it and then :func:`write`.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field
from importlib import import_module
from pathlib import Path
from typing import Any

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

# name -> module under app.experiments that defines run(seed, out, quick) -> Report
EXPERIMENTS: dict[str, str] = {
    "loo-em": "loo_em",
    "polynomial": "polynomial",
    "one-obstacle": "one_obstacle",
    "random-obstacles": "random_obstacles",
    "failure-ablation": "failure_ablation",
    "docking": "docking",
    "hit-ball": "hit_ball",
    "compliant-wiping": "compliant_wiping",
}


@dataclass
class Row:
    """One line of the results table.

    Attributes:
        method: What was measured (e.g. "MDN entropy, 100 demos").
        metric: The quantity (e.g. "success rate").
        ours: Our value.
        thesis: The thesis's value, or None where it reports none.
        note: Anything a reader needs to interpret the line.
    """

    method: str
    metric: str
    ours: float
    thesis: float | None = None
    note: str = ""


@dataclass
class Report:
    """Results of one experiment run."""

    name: str
    seed: int
    quick: bool
    rows: list[Row] = field(default_factory=list)
    data: dict[str, Any] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    figure: Any = None  # a matplotlib Figure, written as plot.png

    def add(self, method: str, metric: str, ours: float, thesis: float | None = None, note: str = "") -> None:
        self.rows.append(Row(method, metric, float(ours), thesis, note))


@contextmanager
def progress(description: str, total: int) -> Iterator[Any]:
    """A rich progress bar; yields a callable ``advance(n=1)``."""
    with Progress(
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        transient=False,
    ) as bar:
        task = bar.add_task(description, total=total)
        yield lambda n=1: bar.advance(task, n)


def write(report: Report, out: Path, console: Console | None = None) -> Path:
    """Print the table, write ``results.json`` and ``plot.png`` (if a figure exists) to ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    console = console or Console()
    table = Table(title=f"{report.name} (seed {report.seed}{', quick' if report.quick else ''})")
    for column in ("method", "metric", "ours", "thesis", "note"):
        table.add_column(column, justify="right" if column in ("ours", "thesis") else "left")
    for row in report.rows:
        thesis = "-" if row.thesis is None else f"{row.thesis:.3g}"
        table.add_row(row.method, row.metric, f"{row.ours:.3g}", thesis, row.note)
    console.print(table)
    for note in report.notes:
        console.print(f"- {note}")
    payload = {
        "name": report.name,
        "seed": report.seed,
        "quick": report.quick,
        "rows": [asdict(row) for row in report.rows],
        "data": report.data,
        "notes": report.notes,
    }
    (out / "results.json").write_text(json.dumps(payload, indent=2))
    if report.figure is not None:
        report.figure.savefig(out / "plot.png", dpi=120, bbox_inches="tight")
    return out / "results.json"


def run_experiment(
    name: str, seed: int, out: Path, quick: bool, progress: Callable[[float], None] | None = None
) -> Report:
    """Run the registered experiment ``name`` and write its outputs; ``progress(fraction)`` is told."""
    if name not in EXPERIMENTS:
        raise KeyError(f"unknown experiment {name!r}; choose one of {sorted(EXPERIMENTS)}")
    module = import_module(f"app.experiments.{EXPERIMENTS[name]}")
    report: Report = module.run(seed=seed, out=out, quick=quick)
    write(report, out)
    if progress is not None:
        progress(1.0)
    return report
