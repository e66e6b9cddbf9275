"""The ``vmp-studio`` command line."""

from __future__ import annotations

from importlib import import_module
from pathlib import Path
from typing import Annotated

import typer

app = typer.Typer(help="VMP Studio: Via-points Movement Primitives for teaching robots by demonstration.")

BENCHMARKS = ("engine", "generalize", "sim", "studio")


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


@app.command()
def serve(
    host: Annotated[str, typer.Option(help="REST host; off loopback it needs --token.")] = "127.0.0.1",
    port: Annotated[int, typer.Option(help="REST port (landing page, /docs, /api).")] = 8000,
    viser_host: Annotated[
        str,
        typer.Option(help="3D studio host. viser has no authentication: keep loopback, use an SSH tunnel."),
    ] = "127.0.0.1",
    viser_port: Annotated[int, typer.Option(help="3D studio port.")] = 8080,
    db: Annotated[
        Path | None, typer.Option(help="SQLite file of the skill store (default: the user data dir).")
    ] = None,
    scene: Annotated[
        str, typer.Option(help="Scene at start: a name in scenes/humanoid or an MJCF path.")
    ] = "reach",
    token: Annotated[
        str | None, typer.Option(envvar="VMP_STUDIO_TOKEN", help="Bearer token of every REST call.")
    ] = None,
    seed: Annotated[bool, typer.Option(help="Seed an empty store with the example skills.")] = True,
    train_examples: Annotated[
        bool, typer.Option(help="Train the seeded hit-ball generalizer in the background.")
    ] = True,
) -> None:
    """Run the studio: REST API, 3D studio (viser) and the live MuJoCo simulation, in one process."""
    import logging

    import uvicorn
    from pydantic import ValidationError

    from app.main import create_app
    from app.settings import Settings

    options = {"host": host, "port": port, "viser_host": viser_host, "viser_port": viser_port, "scene": scene}
    options.update({"token": token, "seed_examples": seed, "train_examples": train_examples})
    if db is not None:
        options["db"] = db
    try:
        settings = Settings(**options)
    except ValidationError as error:
        raise typer.BadParameter("; ".join(e["msg"] for e in error.errors())) from error
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    typer.echo(
        f"VMP Studio: http://{host}:{port}  (API docs /docs), 3D studio http://{viser_host}:{viser_port}"
    )
    typer.echo(f"skill store: {settings.db}")
    uvicorn.run(create_app(settings), host=host, port=port, log_level="info")


@app.command("import-demos")
def import_demos(
    skill: Annotated[int, typer.Argument(help="Id of the skill that gets the demonstrations.")],
    file: Annotated[Path, typer.Argument(exists=True, dir_okay=False, help="A .json, .csv or .npz file.")],
    db: Annotated[
        Path | None, typer.Option(help="SQLite file of the skill store (default: the user data dir).")
    ] = None,
) -> None:
    """Add the demonstrations of a file to a skill (all or none), read as the upload route reads it."""
    from pydantic import ValidationError

    from app.errors import NotFoundError
    from app.io.demos import decode
    from app.service.events import Events
    from app.service.skills import Skills
    from app.store import Store, default_path
    from vmp.exceptions import VmpError

    store = Store(db or default_path())
    try:
        views = Skills(store, Events()).add_demonstrations(skill, decode(file.name, file.read_bytes()))
    except (VmpError, NotFoundError, ValidationError) as error:
        raise typer.BadParameter(str(error)) from error
    finally:
        store.close()
    for view in views:
        typer.echo(f"demonstration {view.id} {view.name!r}: {view.n_steps} samples, {view.duration:g} s")


def main() -> None:
    """Console-script entry point."""
    app()


if __name__ == "__main__":
    main()
