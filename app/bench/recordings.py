"""The recordings benchmark: loading a LeRobot v3 dataset from disk into demonstrations.

A seeded dataset of 50 episodes x 300 frames with a 14-D ``observation.state`` and a 14-D
``action`` (a bimanual arm's size) at 50 fps is written with pyarrow into a temporary directory,
10 episodes per frame file as LeRobot packs them, and the same directory zipped. Timed:
``load_file`` of the directory (every episode, ``observation.state``, timestamp times) and
``decode_recording`` of the zip's bytes (a REST upload's path, after the upload itself). Each
case runs once as a warm-up, then ``repeats`` times interleaved; the table shows the medians
and the machine's load at the start and the end.
"""

from __future__ import annotations

import io
import json
import statistics
import tempfile
import time
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
from rich import box
from rich.table import Table

from app.bench.load import load_average
from app.bench.output import console as bench_console
from app.io.recordings import RecordingOptions, decode_recording, load_file


@dataclass(frozen=True)
class Sizes:
    """Episodes, frames per episode, state dimension and episodes per frame file."""

    episodes: int
    frames: int
    dims: int
    per_file: int


FULL = Sizes(episodes=50, frames=300, dims=14, per_file=10)
QUICK = Sizes(episodes=4, frames=50, dims=14, per_file=2)
FPS = 50
CASES = {"directory": "LeRobot v3 directory -> demonstrations", "zip": "the same zipped, from bytes"}


def write_dataset(root: Path, sizes: Sizes, seed: int = 0) -> None:
    """A LeRobot v3 dataset of seeded random-walk states and actions (float32) at ``root``."""
    rng = np.random.default_rng(seed)
    width, records, index = sizes.dims, [], 0
    for file, first in enumerate(range(0, sizes.episodes, sizes.per_file)):
        episodes = range(first, min(first + sizes.per_file, sizes.episodes))
        n = sizes.frames * len(episodes)
        state = np.cumsum(rng.normal(0, 0.01, (n, width)), axis=0).astype(np.float32)  # (n, dims)
        action = (state + rng.normal(0, 0.001, (n, width))).astype(np.float32)
        frames = np.tile(np.arange(sizes.frames), len(episodes))
        table = pa.table(
            {
                "observation.state": pa.FixedSizeListArray.from_arrays(pa.array(state.ravel()), width),
                "action": pa.FixedSizeListArray.from_arrays(pa.array(action.ravel()), width),
                "timestamp": pa.array((frames / FPS).astype(np.float32)),
                "frame_index": pa.array(frames),
                "episode_index": pa.array(np.repeat(np.array(episodes), sizes.frames)),
                "index": pa.array(np.arange(index, index + n)),
                "task_index": pa.array(np.zeros(n, np.int64)),
            }
        )
        _write(table, root / f"data/chunk-000/file-{file:03d}.parquet")
        for e in episodes:
            records.append(
                {"episode_index": e, "length": sizes.frames, "data/chunk_index": 0, "data/file_index": file}
            )
        index += n
    _write(pa.Table.from_pylist(records), root / "meta/episodes/chunk-000/file-000.parquet")
    vector = {"dtype": "float32", "shape": [width], "names": [f"joint_{i}" for i in range(width)]}
    info = {
        "codebase_version": "v3.0",
        "fps": FPS,
        "total_episodes": sizes.episodes,
        "total_frames": index,
        "data_path": "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet",
        "features": {"observation.state": vector, "action": vector},
    }
    (root / "meta/info.json").write_text(json.dumps(info))


def _write(table: pa.Table, path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    pq.write_table(table, path)


def _zipped(root: Path) -> bytes:
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as archive:
        for path in sorted(root.rglob("*")):
            if path.is_file():
                archive.write(path, path.relative_to(root).as_posix())
    return buffer.getvalue()


def run(repeats: int = 15, quick: bool = False) -> dict[str, float]:
    """Time both cases, print the table and return the medians in [ms].

    Args:
        repeats: Timed loads per case, interleaved (median reported) after a warm-up.
        quick: A small dataset, for a smoke test.
    """
    started = load_average()
    if repeats < 1:
        raise ValueError(f"repeats must be >= 1, got {repeats}")
    sizes, console = QUICK if quick else FULL, bench_console()
    with tempfile.TemporaryDirectory() as folder:
        root = Path(folder) / "dataset"
        write_dataset(root, sizes)
        archive = _zipped(root)
        loads = {
            "directory": lambda: load_file(root, RecordingOptions()),
            "zip": lambda: decode_recording("dataset.zip", archive, RecordingOptions()),
        }
        times: dict[str, list[float]] = {name: [] for name in loads}
        with console.status("loading the dataset"):
            for name, load in loads.items():
                demos = load()
                if len(demos) != sizes.episodes or demos[0][2].shape != (sizes.frames, sizes.dims):
                    raise RuntimeError(f"the {name} case read {len(demos)} episodes of {demos[0][2].shape}")
            for _ in range(repeats):
                for name, load in loads.items():
                    start = time.perf_counter()
                    load()
                    times[name].append(time.perf_counter() - start)
    medians = {name: 1e3 * statistics.median(values) for name, values in times.items()}
    table = Table(
        title=f"recordings benchmark: {sizes.episodes} episodes x {sizes.frames} frames, "
        f"{sizes.dims}-D state, {sizes.per_file} episodes per file",
        box=box.SIMPLE_HEAVY,
    )
    table.add_column("case", no_wrap=True)
    for header in ("median (ms)", "per episode (ms)", "repeats"):
        table.add_column(header, justify="right")
    for name, label in CASES.items():
        table.add_row(label, f"{medians[name]:.1f}", f"{medians[name] / sizes.episodes:.2f}", str(repeats))
    console.print(table)
    console.print(f"at the start: {started}")
    console.print(f"at the end: {load_average()}")
    return medians
