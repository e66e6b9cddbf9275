"""LeRobot v3 datasets written with pyarrow read back as demonstrations, exactly, and bad ones refused."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from app.io.recordings import RecordingError, RecordingOptions, load_file
from app.io.recordings.lerobot import load_lerobot
from app.io.recordings.tree import DirectoryTree
from tests.app.io.writers import LeRobotEpisodes, lerobot_episodes, write_lerobot

LENGTHS = [12, 9, 15, 7, 11]


@pytest.fixture
def episodes() -> LeRobotEpisodes:
    return lerobot_episodes(LENGTHS, fps=10.0)


@pytest.fixture
def dataset(tmp_path: Path, episodes: LeRobotEpisodes) -> Path:
    return write_lerobot(tmp_path / "pick_cube", episodes, files=2)


def test_every_episode_becomes_a_demonstration_with_the_times_and_states_written(
    dataset: Path, episodes: LeRobotEpisodes
) -> None:
    assert len(list((dataset / "data/chunk-000").glob("file-*.parquet"))) == 2
    demos = load_file(dataset, RecordingOptions())
    assert [name for name, _, _ in demos] == [f"episode_{e:04d}" for e in range(len(LENGTHS))]
    for (_, t, y), stamps, states in zip(demos, episodes.timestamps, episodes.states, strict=True):
        assert t.dtype == np.float64 and y.shape == states.shape
        np.testing.assert_array_equal(t, stamps.astype(np.float64))
        np.testing.assert_array_equal(y, states.astype(np.float64))


def test_columns_elements_by_index_slice_and_name_episodes_in_the_order_asked_and_frame_times(
    dataset: Path, episodes: LeRobotEpisodes
) -> None:
    options = RecordingOptions.parse(
        columns=["observation.state[0:2]", "action[right]", "observation.state[gripper,0]"],
        episodes="4,1-2",
        time_base="frame",
    )
    demos = load_file(dataset, options)
    assert [name for name, _, _ in demos] == ["episode_0004", "episode_0001", "episode_0002"]
    for (_, t, y), e in zip(demos, [4, 1, 2], strict=True):
        state, action = episodes.states[e].astype(float), episodes.actions[e].astype(float)
        expected = np.column_stack([state[:, 0], state[:, 1], action[:, 1], state[:, 3], state[:, 0]])
        np.testing.assert_array_equal(y, expected)
        np.testing.assert_array_equal(t, np.arange(LENGTHS[e]) / 10.0)


def test_rows_of_an_episode_are_ordered_by_frame_index(tmp_path: Path, episodes: LeRobotEpisodes) -> None:
    root = write_lerobot(tmp_path / "d", episodes, files=1)
    path = root / "data/chunk-000/file-000.parquet"
    table = pq.read_table(path)
    pq.write_table(table.take(np.random.default_rng(1).permutation(table.num_rows)), path)  # shuffled rows
    (_, t, y), *_ = load_lerobot(DirectoryTree(root), ["observation.state"], [0])
    np.testing.assert_array_equal(y, episodes.states[0].astype(float))
    np.testing.assert_array_equal(t, episodes.timestamps[0].astype(float))


@pytest.mark.parametrize(
    ("options", "message"),
    [
        (
            {"columns": ["observation.velocity"]},
            r"has no column 'observation\.velocity'; its numeric columns: observation\.state, action$",
        ),
        ({"columns": ["observation.images.top"]}, r"has no numeric column 'observation\.images\.top'"),
        (
            {"columns": ["observation.state[4]"]},
            r"index 4 is out of range; 'observation\.state' has elements 0 to 3",
        ),
        (
            {"columns": ["observation.state[roll]"]},
            r"'roll' is neither an index nor an element's name \(its names: x, y, z, gripper\)",
        ),
        ({"columns": ["observation.state[0"]}, r"elements are picked as observation\.state\[0:3\]"),
        ({"episodes": "2,5"}, r"has no episode 5; its episodes: 0-4"),
        ({"episodes": "3-1"}, r"episode range '3-1' must run from a smaller index"),
        (
            {"time_base": "header"},
            r"the time base of a LeRobot dataset is one of \['timestamp', 'frame'\], got 'header'",
        ),
        ({"topic": "/pose"}, r"topic cannot be chosen for a LeRobot dataset"),
    ],
)
def test_bad_choices_are_refused_naming_what_there_is(
    dataset: Path, options: dict[str, object], message: str
) -> None:
    with pytest.raises(RecordingError, match=message):
        load_file(dataset, RecordingOptions.parse(**options))  # type: ignore[arg-type]


def rewrite(path: Path, column: str, values: pa.Array) -> None:
    table = pq.read_table(path)
    pq.write_table(table.set_column(table.column_names.index(column), column, values), path)


def test_an_ill_shaped_column_names_the_episode_and_the_frame(dataset: Path) -> None:
    path = dataset / "data/chunk-000/file-001.parquet"
    table = pq.read_table(path)
    actions = table["action"].to_pylist()
    actions[2] = [0.5]  # episode 3 (episodes 0-2 are in file 0), frame 2
    rewrite(path, "action", pa.array(actions, pa.list_(pa.float32())))
    assert table["episode_index"][2].as_py() == 3 and table["frame_index"][2].as_py() == 2
    with pytest.raises(
        RecordingError,
        match=r"episode 3 in 'data/chunk-000/file-001.parquet' .* column 'action' must hold 2 numbers per frame \(info.json's shape\), frame 2 holds 1",
    ):
        load_file(dataset, RecordingOptions(columns=("action",)))
    (demo,) = load_file(
        dataset, RecordingOptions(columns=("action",), episodes=(4,))
    )  # another episode reads
    assert demo[0] == "episode_0004"


def test_times_that_do_not_increase_name_the_episode_and_the_sample(dataset: Path) -> None:
    path = dataset / "data/chunk-000/file-000.parquet"
    stamps = pq.read_table(path)["timestamp"].to_numpy().copy()
    stamps[LENGTHS[0] + 4] = stamps[LENGTHS[0] + 3]  # episode 1, frame 4 repeats frame 3's time
    rewrite(path, "timestamp", pa.array(stamps, pa.float32()))
    with pytest.raises(
        RecordingError,
        match=r"episode 1 in .*: times must increase strictly, but sample 4 at 0\.300000012 s follows sample 3 at 0\.300000012 s",
    ):
        load_file(dataset, RecordingOptions())
    assert len(load_file(dataset, RecordingOptions(time_base="frame"))) == len(
        LENGTHS
    )  # frame indices do increase


def test_a_frame_file_missing_a_column_lists_the_columns_it_has(dataset: Path) -> None:
    path = dataset / "data/chunk-000/file-001.parquet"
    pq.write_table(pq.read_table(path).drop_columns(["action"]), path)
    with pytest.raises(
        RecordingError,
        match=r"'data/chunk-000/file-001.parquet' of .* has no column 'action'; its columns: observation\.state, timestamp",
    ):
        load_file(dataset, RecordingOptions(columns=("action",)))


def test_an_episode_record_disagreeing_with_the_frames_is_refused(dataset: Path) -> None:
    path = dataset / "meta/episodes/chunk-000/file-000.parquet"
    table = pq.read_table(path)
    rewrite(path, "length", pa.array([LENGTHS[0] + 1, *table["length"].to_pylist()[1:]], pa.int64()))
    with pytest.raises(
        RecordingError, match=r"episode 0 in .*: meta/episodes says 13 frames, the file holds 12"
    ):
        load_file(dataset, RecordingOptions(episodes=(0,)))


def test_other_versions_and_broken_metadata_are_refused(dataset: Path) -> None:
    info = json.loads((dataset / "meta/info.json").read_text())
    (dataset / "meta/info.json").write_text(json.dumps({**info, "codebase_version": "v2.1"}))
    with pytest.raises(RecordingError, match=r"codebase_version 'v2.1'; LeRobot datasets v3.x are read"):
        load_file(dataset, RecordingOptions())
    (dataset / "meta/info.json").write_text(json.dumps({**info, "fps": 0}))
    with pytest.raises(RecordingError, match=r"'fps' must be a number of frames per second > 0, got 0"):
        load_file(dataset, RecordingOptions())
    for template, message in [
        ("../../{chunk_index}/{file_index}.parquet", r"'\.\./\.\./0/0\.parquet' lies outside the dataset"),
        (
            "data/{video_key}/{chunk_index}/{file_index}.parquet",
            r"must name only \{chunk_index\} and \{file_index\}",
        ),
    ]:
        (dataset / "meta/info.json").write_text(json.dumps({**info, "data_path": template}))
        with pytest.raises(RecordingError, match=message):
            load_file(dataset, RecordingOptions())
    (dataset / "meta/info.json").write_text(json.dumps(info))
    for path in (dataset / "meta/episodes").rglob("*.parquet"):
        path.unlink()
    with pytest.raises(RecordingError, match=r"has no episode records in meta/episodes/"):
        load_file(dataset, RecordingOptions())
