"""LeRobot v3 datasets: each episode becomes a demonstration named ``episode_0007``.

Episode records (:mod:`app.io.recordings.lerobot_meta`) say which frame file holds each
episode; every frame file is read once, only the columns picked plus ``episode_index``,
``frame_index`` and ``timestamp``. An episode's rows are ordered by ``frame_index``; its times are
the ``timestamp`` column [s] or ``frame_index / fps``; its values are the picked elements of
the picked columns, side by side.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc

from app.io.demos import Demo
from app.io.recordings.checks import demonstration
from app.io.recordings.errors import RecordingError
from app.io.recordings.lerobot_meta import (
    EPISODE_COLUMNS,
    Info,
    Selection,
    episode_records,
    ranges,
    read_info,
    select,
)
from app.io.recordings.tree import DatasetTree

INFO = "meta/info.json"
EPISODES = "meta/episodes"
#: The column read when none is picked.
DEFAULT_COLUMN = "observation.state"


def load_lerobot(
    tree: DatasetTree,
    columns: Sequence[str] = (),
    episodes: Sequence[int] | None = None,
    time_base: str = "timestamp",
) -> list[Demo]:
    """The demonstrations of a LeRobot v3 dataset, one per episode, in the order of ``episodes``.

    Args:
        tree: The dataset's files.
        columns: Feature columns with optional elements (``observation.state[0:3]``, see
            :func:`~app.io.recordings.lerobot_meta.select`); empty: ``observation.state``.
        episodes: Episode indices; None for every episode.
        time_base: ``timestamp`` (the column, [s]) or ``frame`` (``frame_index / fps``).

    Returns:
        ``(episode_XXXX, times (n,) [s], values (n, d))`` per episode, d the elements picked.

    Raises:
        RecordingError: A missing or ill-shaped column (the message lists what there is), an
            episode the dataset lacks (with the ones it has), or times that do not increase.
    """
    info = read_info(tree.text(INFO), f"{INFO} of {tree.name!r}")
    picked = [select(spec, info, f"{tree.name!r}") for spec in columns or (DEFAULT_COLUMN,)]
    paths = [p for p in tree.files(EPISODES) if p.endswith(".parquet")]
    if not paths:
        raise RecordingError(
            f"{tree.name!r} has no episode records in {EPISODES}/ (LeRobot v3 keeps them there)"
        )
    records = episode_records((path, tree.table(path, list(EPISODE_COLUMNS))) for path in paths)
    chosen = list(records) if episodes is None else list(dict.fromkeys(episodes))
    missing = [e for e in chosen if e not in records]
    if missing:
        raise RecordingError(f"{tree.name!r} has no episode {missing[0]}; its episodes: {ranges(records)}")
    by_file: dict[tuple[int, int], list[int]] = {}
    for e in sorted(chosen):
        by_file.setdefault((records[e].chunk, records[e].file), []).append(e)
    demos: dict[int, Demo] = {}
    keys = list(dict.fromkeys(s.key for s in picked))
    for (chunk, file), indices in by_file.items():
        path = info.frame_file(chunk, file, f"{INFO} of {tree.name!r}")
        table = tree.table(path, ["episode_index", "frame_index", "timestamp", *keys])
        table = table.filter(
            pc.is_in(table["episode_index"], value_set=pa.array(indices, table["episode_index"].type))
        )
        for e in indices:
            rows = table.filter(pc.equal(table["episode_index"], e))
            rows = rows.take(pc.sort_indices(rows["frame_index"]))
            where = f"episode {e} in {path!r} of {tree.name!r}"
            if rows.num_rows != records[e].length:
                raise RecordingError(
                    f"{where}: meta/episodes says {records[e].length} frames, the file holds {rows.num_rows}"
                )
            demos[e] = _demo(e, rows, picked, info, time_base, where)
    return [demos[e] for e in chosen]


def _demo(
    episode: int, rows: pa.Table, picked: list[Selection], info: Info, time_base: str, where: str
) -> Demo:
    """One episode's demonstration from its rows, ordered by frame."""
    if time_base == "frame":
        times = _numbers(rows, "frame_index", 1, where)[:, 0] / info.fps
    else:
        times = _numbers(rows, "timestamp", 1, where)[:, 0]
    values = np.hstack([_numbers(rows, s.key, s.width, where)[:, list(s.elements)] for s in picked])  # (n, d)
    return demonstration(f"episode_{episode:04d}", times, values, where)


def _numbers(rows: pa.Table, key: str, width: int, where: str) -> np.ndarray:
    """(n, width) float64 values of the column ``key`` (a number or a list of ``width`` per row)."""
    column = rows[key].combine_chunks()
    if column.null_count:
        raise RecordingError(f"{where}: column {key!r} has {column.null_count} empty rows")
    if (
        pa.types.is_list(column.type)
        or pa.types.is_large_list(column.type)
        or pa.types.is_fixed_size_list(column.type)
    ):
        lengths = pc.list_value_length(column).to_numpy(zero_copy_only=False)
        if len(lengths) and not np.all(lengths == width):
            row = int(np.argmax(lengths != width))
            raise RecordingError(
                f"{where}: column {key!r} must hold {width} numbers per frame (info.json's shape), "
                f"frame {row} holds {lengths[row]}"
            )
        flat = column.flatten()
    elif width == 1:
        flat = column
    else:
        raise RecordingError(
            f"{where}: column {key!r} must hold lists of {width} numbers, it holds {column.type}"
        )
    if not (pa.types.is_integer(flat.type) or pa.types.is_floating(flat.type)):
        raise RecordingError(f"{where}: column {key!r} must hold numbers, it holds {flat.type}")
    return flat.to_numpy(zero_copy_only=False).astype(float).reshape(len(column), width)
