"""The ``vmp-studio`` command line."""

from __future__ import annotations

from importlib import import_module
from pathlib import Path
from typing import Annotated

import typer

app = typer.Typer(help="VMP Studio: Via-points Movement Primitives for teaching robots by demonstration.")

BENCHMARKS = ("engine", "generalize", "sim")


@app.callback()
def _root() -> None:
    """Teach, correct and generalise movement primitives."""


@app.command()
def bench(
    name: Annotated[str, typer.Argument(help=f"Benchmark to run: {', '.join(BENCHMARKS)}.")] = "engine",
    repeats: Annotated[int, typer.Option(min=3, help="Timed repetitions per case (medians).")] = 15,
    quick: Annotated[bool, typer.Option(help="Small sizes, for a smoke test.")] = False,
) -> None:
    """Time the engine against peers and baselines measured in the same run; prints medians and ratios."""
    if name not in BENCHMARKS:
        raise typer.BadParameter(f"unknown benchmark {name!r}; choose one of {list(BENCHMARKS)}")
    import_module(f"app.bench.{name}").run(repeats=repeats, quick=quick)


@app.command()
def experiment(
    name: Annotated[str, typer.Argument(help="Experiment to run.")],
    seed: Annotated[int, typer.Option(help="Seed of the demonstration generators and learners.")] = 0,
    out: Annotated[Path | None, typer.Option(help="Directory for results.json and plot.png.")] = None,
    quick: Annotated[bool, typer.Option(help="A small version (used by the tests).")] = False,
) -> None:
    """Reproduce one of the thesis's experiments; prints a table beside the thesis's figures."""
    from app.experiments.report import EXPERIMENTS, run_experiment

    if name not in EXPERIMENTS:
        raise typer.BadParameter(f"unknown experiment {name!r}; choose one of {sorted(EXPERIMENTS)}")
    run_experiment(name, seed, out or Path("results") / name, quick)


def main() -> None:
    """Console-script entry point."""
    app()
