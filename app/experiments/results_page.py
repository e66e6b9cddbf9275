"""The results page: every experiment's tables beside the thesis's, generated from results.json.

Runs live in ``<runs>/<experiment>/seed-<k>/`` (``results.json`` and ``plot.png``, as written by
``vmp-studio experiment NAME --seed K --out <runs>/NAME/seed-K``); :func:`render` turns them into
one markdown page with, per experiment, a table whose columns are the seeds (ours), the
thesis's figure and the author's code's, then the notes, the settings, wall time and machine of
every run, and the plots. Every number on the page comes from a results.json.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from app.experiments.report import EXPERIMENTS, run_experiment

#: Where the runs and the page live in the repository.
RUNS, PAGE = Path("docs/results"), Path("docs/results.md")
#: Seeds of the page's runs: seed 0 for every experiment, and a fresh seed (new pool, test and
#: evaluation tasks) beside it where design choices were once made on seed 0's tasks.
SEEDS: dict[str, tuple[int, ...]] = {name: (0,) for name in EXPERIMENTS} | {"random-obstacles": (0, 1)}


@dataclass(frozen=True)
class Run:
    """One experiment run read from its directory.

    Attributes:
        name: The experiment's command-line name.
        seed: Its seed.
        directory: The directory holding results.json (and plot.png if it has one).
        results: The parsed results.json.
    """

    name: str
    seed: int
    directory: Path
    results: dict[str, Any]

    @property
    def plot(self) -> Path | None:
        path = self.directory / "plot.png"
        return path if path.exists() else None


def collect(runs: Path) -> list[Run]:
    """Every run under ``runs``, in the order of :data:`EXPERIMENTS`, then by seed.

    Raises:
        ValueError: A results.json is not an experiment's, or its name or seed disagrees with
            its directory (a run copied to the wrong place).
    """
    found = []
    for path in sorted(runs.glob("*/seed-*/results.json")):
        results = json.loads(path.read_text())
        name, seed_dir = path.parent.parent.name, path.parent.name
        if results.get("name") != name or f"seed-{results.get('seed')}" != seed_dir:
            raise ValueError(
                f"{path} holds experiment {results.get('name')!r} seed {results.get('seed')!r}, "
                f"but its directory says {name!r} {seed_dir!r}"
            )
        if name not in EXPERIMENTS:
            raise ValueError(f"{path}: unknown experiment {name!r}; known: {sorted(EXPERIMENTS)}")
        found.append(Run(name, int(results["seed"]), path.parent, results))
    order = list(EXPERIMENTS)
    return sorted(found, key=lambda run: (order.index(run.name), run.seed))


def _number(value: float | None) -> str:
    return "–" if value is None else f"{value:.3g}"


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def _table(runs: list[Run]) -> list[str]:
    """One row per (method, metric) over the seeds of one experiment."""
    seeds = [run.seed for run in runs]
    rows: dict[tuple[str, str], dict[str, Any]] = {}
    for run in runs:
        for row in run.results["rows"]:
            entry = rows.setdefault(
                (row["method"], row["metric"]),
                {"ours": {}, "thesis": row["thesis"], "author": row.get("author"), "note": row["note"]},
            )
            entry["ours"][run.seed] = row["ours"]
    header = ["method", "metric", *(f"seed {seed}" for seed in seeds), "thesis", "author's code", "note"]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for (method, metric), entry in rows.items():
        ours = [_number(entry["ours"].get(seed)) for seed in seeds]
        cells = [method, metric, *ours, _number(entry["thesis"]), _number(entry["author"]), entry["note"]]
        lines.append("| " + " | ".join(_cell(str(cell)) for cell in cells) + " |")
    return lines


def _run_line(run: Run) -> str:
    machine = run.results.get("machine") or {}
    wall = run.results.get("wall_seconds")
    parts = [f"seed {run.seed}", "quick size (not a headline)" if run.results["quick"] else "full size"]
    if wall is not None:
        parts.append(f"{wall / 60:.1f} min wall")
    if machine:
        parts.append(
            f"{machine.get('cpus')} CPUs, load {machine.get('load_average_before', float('nan')):.2f} before"
            f" and {machine.get('load_average_after', float('nan')):.2f} after, finished {machine.get('finished')}"
        )
        if machine.get("batch"):
            parts.append(f"batch work on {machine['batch']}")
        if machine.get("commit"):
            parts.append(f"code at {machine['commit']}")
    settings = run.results.get("data", {}).get("settings")
    line = "- " + ", ".join(parts)
    if settings:
        line += "; settings: " + ", ".join(f"`{key}={value}`" for key, value in settings.items())
    return line


def render(runs: list[Run], page: Path) -> str:
    """The markdown page for ``runs``; image links are relative to ``page``'s directory."""
    lines = [
        "# Results",
        "",
        "Generated by `vmp-studio results` from the runs' `results.json` (regenerate the runs with "
        "`make results`); no number on this page is typed by hand. *Thesis* is the figure printed in "
        "the thesis, *author's code* the figure of the thesis author's published code; a dash means "
        "neither reports one.",
        "",
    ]
    by_name: dict[str, list[Run]] = {}
    for run in runs:
        by_name.setdefault(run.name, []).append(run)
    for name, group in by_name.items():
        lines += [f"## {name}", "", EXPERIMENTS[name].summary + ".", "", *_table(group), ""]
        for run in group:
            lines.append(_run_line(run))
        lines.append("")
        for run in group:
            for note in run.results["notes"]:
                lines.append(f"- seed {run.seed}: {note}")
        lines.append("")
        for run in group:
            if run.plot is not None:
                link = Path(os.path.relpath(run.plot, page.parent)).as_posix()
                lines += [f"![{name}, seed {run.seed}]({link})", ""]
    return "\n".join(lines)


def run_missing(runs: Path = RUNS, force: bool = False) -> list[tuple[str, int]]:
    """Run every experiment of :data:`SEEDS` at full size into ``runs/<name>/seed-<k>`` unless it
    is there already (or ``force``); returns the (name, seed) pairs it ran."""
    ran = []
    for name, seeds in SEEDS.items():
        for seed in seeds:
            directory = runs / name / f"seed-{seed}"
            if force or not (directory / "results.json").exists():
                run_experiment(name, seed, directory, quick=False)
                ran.append((name, seed))
    return ran


def write_page(runs: Path = RUNS, page: Path = PAGE) -> Path:
    """Render every run under ``runs`` into ``page``; returns the page's path."""
    collected = collect(runs)
    if not collected:
        raise ValueError(f"no runs under {runs}: expected {runs}/<experiment>/seed-<k>/results.json")
    page.parent.mkdir(parents=True, exist_ok=True)
    page.write_text(render(collected, page))
    return page
