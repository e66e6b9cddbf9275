"""What every experiment shares: a progress bar, a results table beside the thesis, JSON, a plot.

An experiment module exposes ``run(seed: int, out: Path, quick: bool, progress: ProgressCallback | None)
-> Report``; the CLI and the service find it through :data:`EXPERIMENTS` and call
:func:`run_experiment`, which runs it and then :func:`write`.
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field
from datetime import UTC, datetime
from importlib import import_module
from pathlib import Path
from typing import Any, Protocol

from matplotlib.figure import Figure
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from app.batch import current
from app.torch_threads import one_torch_thread as one_torch_thread  # the experiments' import

#: Called with the fraction of an experiment done, in (0, 1], increasing; an exception it raises
#: (e.g. a cancelled job) stops the experiment and propagates to the caller.
ProgressCallback = Callable[[float], None]


@dataclass(frozen=True)
class Experiment:
    """A registered experiment.

    Attributes:
        module: Module under ``app.experiments`` that defines ``run(seed, out, quick, progress)``.
        summary: One line: the thesis figure it reproduces and what it compares.
    """

    module: str
    summary: str


#: Every experiment by its command-line name.
EXPERIMENTS: dict[str, Experiment] = {
    "loo-em": Experiment(
        "loo_em", "fig. 4.2: LOO-EM vs EM, a mixture of two MLP experts on a two-branch mapping"
    ),
    "polynomial": Experiment(
        "polynomial", "fig. 4.5: KR, LWR, GPR, SVR and MDNs from polynomial coefficients to VMP weights"
    ),
    "one-obstacle": Experiment(
        "one_obstacle",
        "fig. 4.1/4.4: GPR vs NLL-only and entropy MDNs past one obstacle, multiple modes and models",
    ),
    "random-obstacles": Experiment(
        "random_obstacles", "fig. 4.6: MDN with entropy and failure costs vs GPR/SVR among three random discs"
    ),
    "failure-ablation": Experiment(
        "failure_ablation", "sec. 4.3.4: which form of the failure cost helps on random obstacles"
    ),
    "docking": Experiment(
        "docking", "fig. 4.7: docking success against the number of samples, NLL vs entropy MDN"
    ),
    "hit-ball": Experiment(
        "hit_ball", "fig. 4.9: hit a ball to a target in MuJoCo, MDN vs GPR/SVR/uniform by samples"
    ),
    "compliant-wiping": Experiment(
        "compliant_wiping",
        "fig. 5.13-5.14: compliant wiping recovers from a push with two force models, not one",
    ),
    "discriminator": Experiment(
        "discriminator",
        "sec. 6.2.2 (future work): a success discriminator ranks the MDN's modes and samples on random obstacles",
    ),
    "discriminator-hit-ball": Experiment(
        "discriminator_hit_ball",
        "sec. 6.2.2 (future work): the success discriminator on hit-ball, every check a MuJoCo rollout",
    ),
    "improve": Experiment(
        "improve",
        "sec. 6.2.2 (future work): CMA-ES and PI^BB improve the MDN's failed hit-ball modes; the results refit the MDN",
    ),
    "planner": Experiment(
        "planner",
        "sec. 6.2.1 (future work): one demonstrated VMP with via-points placed round the random obstacles",
    ),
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
        author: The value the thesis author's published code gives, or None.
    """

    method: str
    metric: str
    ours: float
    thesis: float | None = None
    note: str = ""
    author: float | None = None


@dataclass
class Report:
    """Results of one experiment run."""

    name: str
    seed: int
    quick: bool
    rows: list[Row] = field(default_factory=list)
    data: dict[str, Any] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    figure: Figure | None = None  # written as plot.png
    #: Wall time of the run in [s] and the machine it ran on (set by :func:`run_experiment`).
    wall_seconds: float | None = None
    machine: dict[str, Any] = field(default_factory=dict)

    def add(
        self,
        method: str,
        metric: str,
        ours: float,
        thesis: float | None = None,
        note: str = "",
        author: float | None = None,
    ) -> None:
        self.rows.append(Row(method, metric, float(ours), thesis, note, author))


class Advance(Protocol):
    """Marks ``n`` more steps of a progress bar done."""

    def __call__(self, n: int = 1) -> None: ...


@contextmanager
def progress_bar(
    description: str, total: int, report_to: ProgressCallback | None = None, console: Console | None = None
) -> Iterator[Advance]:
    """A rich progress bar on a terminal, a line per tenth done otherwise (a log file, CI), that
    also reports its fraction done to ``report_to``.

    Args:
        description: The bar's label.
        total: Steps of the work (>= 1).
        report_to: Called with ``done / total`` after every advance; what it raises propagates.
        console: Where the bar or the lines go (default: standard output).

    Yields:
        ``advance(n)``: n more steps done.
    """
    if total < 1:
        raise ValueError(f"a progress bar needs total >= 1 steps, got {total}")
    console = console or Console()
    done = 0
    with _shown(description, total, console) as show:

        def advance(n: int = 1) -> None:
            nonlocal done
            done += n
            show(done, n)
            if report_to is not None:
                report_to(done / total)

        yield advance


@contextmanager
def _shown(description: str, total: int, console: Console) -> Iterator[Callable[[int, int], None]]:
    """``show(done, n)`` for a rich bar on a terminal, or for plain lines at every tenth done."""
    if console.is_terminal:
        columns = (
            TextColumn("[bold]{task.description}"),
            BarColumn(),
            MofNCompleteColumn(),
            TimeElapsedColumn(),
        )
        with Progress(*columns, console=console, transient=False) as bar:
            task = bar.add_task(description, total=total)
            yield lambda done, n: bar.advance(task, n)
        return
    started, tenths = time.perf_counter(), 0

    def line(done: int, n: int) -> None:
        nonlocal tenths
        if 10 * done // total > tenths:
            tenths = 10 * done // total
            elapsed = time.perf_counter() - started
            console.print(
                f"{description}: {done}/{total} after {elapsed:.0f} s", highlight=False, markup=False
            )

    yield line


def write(report: Report, out: Path, console: Console | None = None) -> Path:
    """Print the table, write ``results.json`` and ``plot.png`` (if a figure exists) to ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    console = console or Console()
    table = Table(title=f"{report.name} (seed {report.seed}{', quick' if report.quick else ''})")
    for column in ("method", "metric", "ours", "thesis", "author's code", "note"):
        table.add_column(column, justify="left" if column in ("method", "metric", "note") else "right")
    for row in report.rows:
        thesis = "-" if row.thesis is None else f"{row.thesis:.3g}"
        author = "-" if row.author is None else f"{row.author:.3g}"
        table.add_row(row.method, row.metric, f"{row.ours:.3g}", thesis, author, row.note)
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
        "wall_seconds": report.wall_seconds,
        "machine": report.machine,
    }
    (out / "results.json").write_text(json.dumps(payload, indent=2))
    if report.figure is not None:
        report.figure.savefig(out / "plot.png", dpi=120, bbox_inches="tight")
    return out / "results.json"


def _commit() -> str | None:
    """The source's git commit (with "+changes" if the work tree differs), or None outside git."""
    root = Path(__file__).resolve().parents[2]
    try:
        head = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], cwd=root, capture_output=True, text=True, check=True
        ).stdout.strip()
        changes = subprocess.run(
            ["git", "status", "--porcelain", "--", "app", "vmp"],
            cwd=root,
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return None
    return head + ("+changes" if changes else "")


def run_experiment(
    name: str, seed: int, out: Path, quick: bool, progress: ProgressCallback | None = None
) -> Report:
    """Run the registered experiment ``name`` and write its outputs to ``out``.

    Args:
        name: A key of :data:`EXPERIMENTS`.
        seed: Seed of the demonstration generators and learners.
        out: Directory for results.json and plot.png.
        quick: The small version (seconds instead of minutes).
        progress: Called with the fraction done while it runs, ending at 1.0; an exception it
            raises stops the run before anything is written.
    """
    if name not in EXPERIMENTS:
        raise KeyError(f"unknown experiment {name!r}; choose one of {sorted(EXPERIMENTS)}")
    module = import_module(f"app.experiments.{EXPERIMENTS[name].module}")
    started, load_before = time.perf_counter(), os.getloadavg()
    report: Report = module.run(seed=seed, out=out, quick=quick, progress=progress)
    report.wall_seconds = time.perf_counter() - started
    report.machine = {
        "cpus": os.cpu_count(),
        "load_average_before": load_before[0],
        "load_average_after": os.getloadavg()[0],
        "python": platform.python_version(),
        "commit": _commit(),
        "finished": datetime.now(UTC).isoformat(timespec="seconds"),
        "batch": current().describe(),  # where the batches ran: cpus is this machine's only
    }
    write(report, out)
    return report
