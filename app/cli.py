"""The ``vmp-studio`` command line."""

from __future__ import annotations

from pathlib import Path

import typer

app = typer.Typer(help="VMP Studio: Via-points Movement Primitives for teaching robots by demonstration.")

BENCHMARKS = ("engine", "generalize")


@app.callback()
def _root() -> None:
    """Teach, correct and generalise movement primitives."""


@app.command()
def bench(
    name: str = typer.Argument("engine", help=f"Benchmark to run: {', '.join(BENCHMARKS)}."),
    repeats: int = typer.Option(15, min=3, help="Timed repetitions per case (the median is reported)."),
    quick: bool = typer.Option(False, help="Small sizes, for a smoke test."),
) -> None:
    """Time the engine against the peer library and the numpy floor; prints medians and ratios."""
    if name not in BENCHMARKS:
        raise typer.BadParameter(f"unknown benchmark {name!r}; choose one of {list(BENCHMARKS)}")
    from importlib import import_module

    import_module(f"app.bench.{name}").run(repeats=repeats, quick=quick)


@app.command()
def experiment(
    name: str = typer.Argument(..., help="Experiment to run (see the list below)."),
    seed: int = typer.Option(0, help="Seed of the demonstration generators and the learners."),
    out: Path = typer.Option(Path("results"), help="Directory for results.json and plot.png."),
    quick: bool = typer.Option(False, help="A small version (used by the tests)."),
) -> None:
    """Reproduce one of the thesis's experiments; prints a table beside the thesis's figures."""
    from app.experiments.report import EXPERIMENTS, run_experiment

    if name not in EXPERIMENTS:
        raise typer.BadParameter(f"unknown experiment {name!r}; choose one of {sorted(EXPERIMENTS)}")
    run_experiment(name, seed, out / name if out == Path("results") else out, quick)


def main() -> None:
    """Console-script entry point."""
    app()
