"""The ``vmp-studio`` command line."""

from __future__ import annotations

import typer

app = typer.Typer(help="VMP Studio: Via-points Movement Primitives for teaching robots by demonstration.")

BENCHMARKS = ("engine",)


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
    from app.bench.engine import run

    run(repeats=repeats, quick=quick)


def main() -> None:
    """Console-script entry point."""
    app()
