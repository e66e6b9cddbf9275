"""The ``vmp-studio`` command line."""

from __future__ import annotations

import os
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from importlib import import_module
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, cast

import typer

from app.batch import BACKENDS, RAY_ADDRESS_ENV, Backend, BatchError, make_backend, use
from app.bench.output import write_figures
from app.experiments.report import EXPERIMENTS
from app.experiments.results_page import PAGE, RUNS, run_missing, write_page

if TYPE_CHECKING:  # imported by the commands themselves (they load MuJoCo, SQLAlchemy)
    from app.service.exports import ExportFormat, MotionKind
    from app.store import Store

app = typer.Typer(
    help="VMP Studio: Via-points Movement Primitives for teaching robots by demonstration.",
    rich_markup_mode="markdown",
)

#: Benchmark name -> what it measures (each is ``app.bench.<name>.run``).
BENCHMARKS: dict[str, str] = {
    "engine": "fit, generate, condition and sample: our VMP against ProMP/DMP peers and the numpy floor",
    "generalize": "MDN training time and query latency, LOO-EM against plain EM",
    "recordings": "load a 50-episode LeRobot v3 dataset (300 frames, 14-D state) from disk into demonstrations",
    "human": "quality on real human drawings (LASA): held-out error against ProMP, far via-point, new goal",
    "sim": "real-time factor of the two-arm humanoid under task-space IK, and rollout rate",
    "studio": "drag-to-redraw time, REST generate latency and throughput, memory of a live studio",
    "shared": "8 clients x 200 mixed requests on one and two studio processes sharing a PostgreSQL database: "
    "p50/p99, lost writes",
}

#: Environment variable holding the REST bearer token (read when neither option gives one).
TOKEN_ENV = "VMP_STUDIO_TOKEN"
#: What ``--db`` takes.
DB_HELP = (
    "The skill store: an SQLite file (default: studio.sqlite3 in the user data dir) or a "
    "postgresql://USER@HOST/DATABASE URL, which several studio processes may share."
)


def choices(summaries: Mapping[str, str]) -> str:
    """A markdown list of ``name: summary`` lines (just the name where the summary is empty)."""
    return "\n".join(
        f"* {name}: {summary}" if summary else f"* {name}" for name, summary in summaries.items()
    )


def experiment_summaries() -> dict[str, str]:
    """Every experiment's name and one-line summary."""
    return {name: experiment.summary for name, experiment in EXPERIMENTS.items()}


#: ``--backend``: where batch work (rollouts, training sets) runs.
BackendOption = Annotated[
    str,
    typer.Option(
        help="Where batch work runs: "
        + "; ".join(f"{name}: {summary}" for name, summary in BACKENDS.items())
        + ". Results are the same bit for bit."
    ),
]
#: ``--ray-address``: the Ray cluster of ``--backend ray``.
RayAddressOption = Annotated[
    str | None,
    typer.Option(
        metavar="ADDRESS",
        help=f"With --backend ray: the cluster's HOST:PORT (what `ray start --head` prints), "
        f"ray://HOST:PORT or auto. Default: the environment variable {RAY_ADDRESS_ENV}, else a new "
        "local Ray instance.",
    ),
]


@contextmanager
def batch_backend(name: str, ray_address: str | None) -> Iterator[Backend]:
    """The backend chosen on the command line, connected and current while the block runs.

    Raises:
        typer.BadParameter: An unknown backend, a malformed address or one nobody answers at.
    """
    try:
        chosen = make_backend(name, ray_address, os.environ)
        chosen.connect()
    except BatchError as error:
        raise typer.BadParameter(str(error)) from error
    try:
        with use(chosen):
            yield chosen
    finally:
        chosen.close()


@app.callback()
def _root() -> None:
    """Teach, correct and generalise movement primitives."""


@app.command(epilog="Benchmarks:\n\n" + choices(BENCHMARKS))
def bench(
    name: Annotated[
        str, typer.Argument(metavar="BENCHMARK", help="Benchmark to run (listed below).")
    ] = "engine",
    repeats: Annotated[
        int,
        typer.Option(min=3, help="Timed repetitions per case (medians); the human benchmark times nothing."),
    ] = 15,
    quick: Annotated[bool, typer.Option(help="Small sizes, for a smoke test.")] = False,
    out: Annotated[
        Path | None, typer.Option(help="Also write the figures and the machine's load to this JSON file.")
    ] = None,
    backend: BackendOption = "local",
    ray_address: RayAddressOption = None,
) -> None:
    """Measure the engine against peers and baselines in the same run; prints medians and ratios.

    Piped or written to a file, the tables are plain text wide enough not to cut a cell. The sim
    benchmark always times the local pool; with `--backend ray` it also times Ray.
    """
    if name not in BENCHMARKS:
        raise typer.BadParameter(f"unknown benchmark {name!r}; choose one of {sorted(BENCHMARKS)}")
    if name != "sim" and (backend != "local" or ray_address is not None):
        raise typer.BadParameter(f"--backend and --ray-address are for the sim benchmark, not {name!r}")
    module = import_module(f"app.bench.{name}")
    if name == "sim":
        with batch_backend(backend, ray_address) as chosen:
            figures = module.run(repeats=repeats, quick=quick, backend=chosen)
    else:
        figures = module.run(repeats=repeats, quick=quick)
    if out is not None:
        write_figures(out, name, figures)


@app.command(epilog="Experiments:\n\n" + choices(experiment_summaries()))
def experiment(
    name: Annotated[str, typer.Argument(metavar="EXPERIMENT", help="Experiment to run (listed below).")],
    seed: Annotated[int, typer.Option(help="Seed of the demonstration generators and learners.")] = 0,
    out: Annotated[Path | None, typer.Option(help="Directory for results.json and plot.png.")] = None,
    quick: Annotated[bool, typer.Option(help="A small version (used by the tests).")] = False,
    backend: BackendOption = "local",
    ray_address: RayAddressOption = None,
) -> None:
    """Reproduce one of the thesis's experiments; prints a table beside the thesis's figures."""
    from app.experiments.report import run_experiment

    if name not in EXPERIMENTS:
        raise typer.BadParameter(f"unknown experiment {name!r}; choose one of {sorted(EXPERIMENTS)}")
    with batch_backend(backend, ray_address) as chosen:
        typer.echo(f"batch work on {chosen.describe()}")
        run_experiment(name, seed, out or Path("results") / name, quick)


@app.command()
def results(
    runs: Annotated[
        Path, typer.Option(help="Directory of the runs: RUNS/EXPERIMENT/seed-K/results.json.")
    ] = RUNS,
    page: Annotated[Path, typer.Option(help="The markdown page to write.")] = PAGE,
    run: Annotated[
        bool, typer.Option("--run", help="First run, at full size, every experiment missing from RUNS.")
    ] = False,
    force: Annotated[
        bool, typer.Option("--force", help="With --run: rerun the experiments already there.")
    ] = False,
) -> None:
    """Write the results page: every experiment's table beside the thesis's, from its results.json."""
    if run:
        run_missing(runs, force)
    typer.echo(f"wrote {write_page(runs, page)}")


@app.command()
def serve(
    host: Annotated[str, typer.Option(help="REST host; off loopback it needs a token.")] = "127.0.0.1",
    port: Annotated[int, typer.Option(help="REST port (landing page, /docs, /api).")] = 8000,
    viser_host: Annotated[
        str,
        typer.Option(
            help="3D studio host. viser has no authentication: keep loopback and use an SSH tunnel; "
            "any other host needs --expose-viser."
        ),
    ] = "127.0.0.1",
    viser_port: Annotated[int, typer.Option(help="3D studio port.")] = 8080,
    expose_viser: Annotated[
        bool,
        typer.Option(
            "--expose-viser",
            help="Allow --viser-host off loopback: anyone who reaches that port can edit skills.",
        ),
    ] = False,
    db: Annotated[str | None, typer.Option(help=DB_HELP)] = None,
    scene: Annotated[
        str, typer.Option(help="Scene at start: a name in the bundled humanoid scenes or an MJCF path.")
    ] = "reach",
    token_file: Annotated[
        Path | None,
        typer.Option(
            help=f"File holding the bearer token every REST call must send (first line). Without it "
            f"and --token, the token is read from the environment variable {TOKEN_ENV}, if set."
        ),
    ] = None,
    token: Annotated[
        str | None,
        typer.Option(
            help="Deprecated: the token shows in the process list; use --token-file or the environment."
        ),
    ] = None,
    seed: Annotated[bool, typer.Option(help="Seed an empty store with the example skills.")] = True,
    train_examples: Annotated[
        bool, typer.Option(help="Train the seeded hit-ball generalizer in the background.")
    ] = True,
) -> None:
    """Run the studio: REST API, 3D studio (viser) and the live MuJoCo simulation, in one process."""
    import logging

    from pydantic import ValidationError

    from app.ports import PortInUseError, reserve
    from app.settings import Settings
    from app.store import Store, StoreError

    secret = read_token(token, token_file, os.environ)
    options = {"host": host, "port": port, "viser_host": viser_host, "viser_port": viser_port, "scene": scene}
    options.update({"token": secret, "seed_examples": seed, "train_examples": train_examples})
    options["expose_viser"] = expose_viser
    if db is not None:
        options["db"] = db
    try:
        settings = Settings(**options)
    except ValidationError as error:
        raise typer.BadParameter("; ".join(e["msg"] for e in error.errors())) from error
    try:  # before the store or the simulation start: a taken port fails at once, by name
        rest = reserve(host, port, viser_host, viser_port)
    except PortInUseError as error:
        typer.secho(f"cannot start: {error}", err=True, fg="red")
        raise typer.Exit(2) from error
    with rest:
        try:  # before the slow imports: a file in use or damaged is reported at once (the app checks again)
            Store(settings.db, max_bytes=settings.db_max_bytes).close()
        except StoreError as error:
            typer.secho(f"cannot start: {error}", err=True, fg="red")
            raise typer.Exit(1) from error

        from app.main import serve as serve_studio

        logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
        if expose_viser:
            typer.secho(
                f"WARNING: the 3D studio listens on {viser_host}:{viser_port} without authentication; "
                "anyone who can reach it can view and edit every skill",
                err=True,
                fg="yellow",
            )
        serve_studio(settings.model_copy(update={"port": rest.getsockname()[1]}), rest, typer.echo)


def open_store(db: str | Path) -> Store:
    """The store at ``db``; one that cannot be used ends the command with the reason (exit code 1)."""
    from app.store import Store, StoreError

    try:
        return Store(db)
    except StoreError as error:
        typer.secho(f"cannot open the store: {error}", err=True, fg="red")
        raise typer.Exit(1) from error


def read_token(flag: str | None, path: Path | None, environ: Mapping[str, str]) -> str | None:
    """The REST token from ``--token`` (deprecated, with a warning), ``--token-file`` or the environment.

    Raises:
        typer.BadParameter: If both options are given, or the file is unreadable or empty.
    """
    if flag is not None and path is not None:
        raise typer.BadParameter("give the token once: --token-file or --token, not both")
    if flag is not None:
        typer.secho(
            f"WARNING: --token is deprecated: other users see it in the process list; "
            f"use --token-file PATH or the environment variable {TOKEN_ENV}",
            err=True,
            fg="yellow",
        )
        return flag
    if path is None:
        return environ.get(TOKEN_ENV) or None
    try:
        lines = path.read_text().splitlines()
    except OSError as error:
        raise typer.BadParameter(f"cannot read the token file {path}: {error.strerror}") from error
    if not lines or not lines[0].strip():
        raise typer.BadParameter(f"the token file {path} is empty: put the token on its first line")
    return lines[0].strip()


IMPORT_EPILOG = """Kinds of FILE:

* a demonstration file: .json, .csv or .npz (no options);
* a LeRobot v3 dataset: its directory (meta/info.json, meta/episodes/, data/) or a .zip of it;
  one demonstration per episode;
* a ROS 2 recording: an .mcap file or a rosbag2 directory (metadata.yaml; sqlite3 or mcap
  storage) with a geometry_msgs/msg/PoseStamped topic (poses x, y, z, qw, qx, qy, qz) or a
  sensor_msgs/msg/JointState topic (joint positions).

Examples:

* vmp-studio import-demos 3 ./pick_cube --columns observation.state[0:3] --episodes 0-9
* vmp-studio import-demos 3 run.mcap --topic /hand_pose --segment 2:6.5 --segment 9:14
* vmp-studio import-demos 3 ./bag --topic /joint_states --forward-kinematics reach:right
"""


@app.command("import-demos", epilog=IMPORT_EPILOG)
def import_demos(
    skill: Annotated[int, typer.Argument(help="Id of the skill that gets the demonstrations.")],
    file: Annotated[
        Path,
        typer.Argument(
            exists=True,
            help="A .json, .csv or .npz file, a LeRobot v3 dataset (directory or .zip), an .mcap file "
            "or a rosbag2 directory (listed below).",
        ),
    ],
    db: Annotated[str | None, typer.Option(help=DB_HELP)] = None,
    columns: Annotated[
        list[str] | None,
        typer.Option(
            "--columns",
            metavar="COLUMN",
            help="LeRobot: a feature column, optionally some of its elements by index, slice or the "
            "names in info.json: observation.state, action[0:3], observation.state[x,y,z]. Repeat it "
            "to put columns side by side. Default: observation.state.",
        ),
    ] = None,
    episodes: Annotated[
        str | None,
        typer.Option(
            metavar="EPISODES",
            help="LeRobot: the episodes, as indices and inclusive ranges: 0,3,5-9. Default: all.",
        ),
    ] = None,
    time_base: Annotated[
        str | None,
        typer.Option(
            metavar="BASE",
            help="Where times come from. LeRobot: timestamp (the column, default) or frame "
            "(frame_index / fps). ROS: header (header stamps, default) or log (log time).",
        ),
    ] = None,
    topic: Annotated[
        str | None,
        typer.Option(
            metavar="TOPIC",
            help="ROS: the PoseStamped or JointState topic. Default: the recording's only such topic.",
        ),
    ] = None,
    segment: Annotated[
        list[str] | None,
        typer.Option(
            "--segment",
            metavar="START:END",
            help="ROS: a stretch in seconds after the recording's start (log time, both ends included; "
            "an empty side runs to the start or end), e.g. 2.5:8. Repeat it for several "
            "demonstrations. Default: the whole recording.",
        ),
    ] = None,
    joints: Annotated[
        str | None,
        typer.Option(
            metavar="NAMES",
            help="ROS JointState: the joints, by name, in the order of the demonstration's columns: "
            "shoulder,elbow,wrist. Default: all, in the recorded order.",
        ),
    ] = None,
    forward_kinematics: Annotated[
        str | None,
        typer.Option(
            metavar="SCENE:ARM",
            help="Map joint positions to that arm's hand poses by MuJoCo forward kinematics, e.g. "
            "reach:right (a bundled scene's name or an MJCF path); the columns are the arm's joints in "
            "robot.toml order (JointState: picked by those names unless --joints is given).",
        ),
    ] = None,
    joint_space: Annotated[
        str | None,
        typer.Option(
            metavar="SCENE:ARM",
            help="Keep joint positions as joint angles (a position skill over that arm's joints, n_dims = "
            "its joint count), each checked against its joint's range; columns as for --forward-kinematics.",
        ),
    ] = None,
) -> None:
    """Add the demonstrations of a file or recording to a skill (all or none), read as uploads are."""
    from pydantic import ValidationError

    from app.errors import NotFoundError
    from app.io.recordings import RecordingOptions, load_file
    from app.service.events import Events
    from app.service.skills import Skills
    from app.store import default_path
    from vmp.exceptions import VmpError

    try:
        options = RecordingOptions.parse(
            columns or (), episodes, time_base, topic, segment or (), joints, forward_kinematics, joint_space
        )
        demos = load_file(file, options)
    except (VmpError, ValidationError) as error:
        raise typer.BadParameter(str(error)) from error
    store = open_store(db or default_path())
    try:
        views = Skills(store, Events()).add_demonstrations(skill, demos)
    except (VmpError, NotFoundError, ValidationError) as error:
        raise typer.BadParameter(str(error)) from error
    finally:
        store.close()
    for view in views:
        typer.echo(f"demonstration {view.id} {view.name!r}: {view.n_steps} samples, {view.duration:g} s")


@app.command("export")
def export(
    skill: Annotated[int, typer.Argument(help="Id of the skill to export.")],
    file_format: Annotated[
        str,
        typer.Option(
            "--format",
            help="csv, npz, json (task-space poses); joints-csv, joints-npz, joints-json (the arm's joint "
            "trajectory); mcap (ROS 2: poses and joints).",
        ),
    ] = "csv",
    rate: Annotated[float, typer.Option(help="Samples per second [Hz] over the skill's duration.")] = 100.0,
    kind: Annotated[str, typer.Option(help="mean, or sample (one motion drawn with --seed).")] = "mean",
    seed: Annotated[int, typer.Option(min=0, help="Seed of the sample.")] = 0,
    out: Annotated[
        Path | None, typer.Option(help="File to write (default: the export's own name, in this directory).")
    ] = None,
    db: Annotated[str | None, typer.Option(help=DB_HELP)] = None,
) -> None:
    """Export a skill's motion for a robot, as the export route makes it; prints the IK report of joints."""
    from app.errors import ConflictError, NotFoundError
    from app.service.events import Events
    from app.service.exports import Exports
    from app.service.skills import Skills
    from app.store import default_path
    from vmp.exceptions import VmpError

    store = open_store(db or default_path())
    try:
        exports = Exports(Skills(store, Events()))
        exported = exports.export(
            skill, cast("ExportFormat", file_format), rate, cast("MotionKind", kind), seed
        )
    except ConflictError as error:
        typer.secho(f"cannot export: {error}", err=True, fg="red")
        raise typer.Exit(1) from error
    except (VmpError, NotFoundError) as error:
        raise typer.BadParameter(str(error)) from error
    finally:
        store.close()
    path = out or Path(exported.file.filename)
    path.write_bytes(exported.file.content)
    typer.echo(f"wrote {path} ({len(exported.file.content)} bytes)")
    if exported.report is not None:
        status = "within tolerance" if exported.report.within_tolerance else "NOT within tolerance"
        typer.echo(f"IK {status}: {exported.report.summary()}")


robot_app = typer.Typer(help="Robots of your own: import a URDF as a studio robot.")
app.add_typer(robot_app, name="robot")


def _pairs(values: list[str], option: str) -> dict[str, str]:
    pairs = {}
    for value in values:
        key, sep, item = value.partition("=")
        if not sep or not key or not item:
            raise typer.BadParameter(f"{option} takes NAME=VALUE, got {value!r}")
        pairs[key] = item
    return pairs


@robot_app.command("import")
def robot_import(
    urdf: Annotated[Path, typer.Argument(exists=True, dir_okay=False, help="The robot's URDF file.")],
    out: Annotated[
        Path | None,
        typer.Option(
            help="Folder the robot's files go to (created). Default: your robots folder "
            "(VMP_STUDIO_ROBOTS, else the user data directory's robots/), where the studio lists it."
        ),
    ] = None,
    name: Annotated[
        str | None, typer.Option(help="The robot's name (default: the URDF file's), also its folder's.")
    ] = None,
    arm: Annotated[
        list[str] | None,
        typer.Option(help="NAME=LINK: an arm ending at LINK (repeatable; default: the arms found)."),
    ] = None,
    package_dir: Annotated[
        list[str] | None,
        typer.Option(
            help="PKG=FOLDER: where package://PKG/ meshes are (repeatable; default: a parent folder named PKG)."
        ),
    ] = None,
) -> None:
    """Compile a URDF through MuJoCo, propose its robot.toml and write a scene with a table.

    Meshes MuJoCo cannot read are converted with trimesh; every joint gets a position servo; each
    arm's hand is driven to a test target to check the result. In your robots folder it is one of
    the studio's robots (scene NAME/table, in "Robot and scene" and `POST /api/sim/scene`); anywhere
    else serve it with `vmp-studio serve --scene OUT/scene_table.xml`.
    """
    from app.sim.scene import SceneError, user_robots_dir
    from app.sim.urdf_import import REACHED, folder_name, import_urdf

    packages = {key: Path(folder) for key, folder in _pairs(package_dir or [], "--package-dir").items()}
    label = folder_name(name or urdf.stem)
    try:
        robot = import_urdf(
            urdf, out or user_robots_dir() / label, label, _pairs(arm or [], "--arm") or None, packages
        )
    except SceneError as error:
        raise typer.BadParameter(str(error)) from error
    typer.echo(f"{robot.folder}: robot.xml, robot.toml, scene_table.xml; {robot.converted} meshes converted")
    for found in robot.arms:
        error = robot.reach_errors[found.name]
        verdict = "reached" if error <= REACHED else "NOT reached"
        typer.echo(
            f"arm {found.name}: {len(found.joints)} joints to {found.tip}; test target {verdict} ({1e3 * error:.1f} mm off)"
        )
    typer.echo(f"imported and checked in {robot.seconds:.1f} s")
    if out is None:
        typer.echo(f"the studio lists it as scene {label}/table (Robot and scene, POST /api/sim/scene)")
    if robot.unreached:
        raise typer.Exit(1)


def main() -> None:
    """Console-script entry point."""
    app()


if __name__ == "__main__":
    main()
