"""Uploading demonstration files in the 3D studio: the "Upload demos" button and its action.

A real studio and front end (no browser). viser cannot assign an upload button's value from
the server, so :func:`upload` hands the file to the front end's worker as the button's callback
does (the browser test in ``tests/browser/test_studio.py`` clicks the button itself); the action
is also called directly.
"""

from __future__ import annotations

import io
import json
import warnings
from pathlib import Path

import numpy as np
import pytest

with warnings.catch_warnings():
    warnings.simplefilter("ignore", UserWarning)  # starlette's TestClient would rather use httpx2
    from fastapi.testclient import TestClient

from app.io.demos import DemoFileError
from app.main import create_app
from app.service import Studio
from app.service.views import SkillView
from app.settings import Settings
from app.studio.front import FrontEnd
from tests.support.waiting import wait_for

from .conftest import reach_demo

POSE_COLUMNS = "t,x,y,z,qw,qx,qy,qz"


def csv_bytes(t: np.ndarray, values: np.ndarray, header: str = POSE_COLUMNS) -> bytes:
    """A CSV file: the header, then one row per sample (times and values exactly round-trip)."""
    text = io.StringIO()
    np.savetxt(text, np.column_stack([t, values]), fmt="%.17g", delimiter=",", header=header, comments="")
    return text.getvalue().encode()


def upload(front: FrontEnd, name: str, data: bytes) -> tuple[str, str, str]:
    """Run the upload on the worker, errors shown, as the button does; the notification it leads to."""
    shown = len(front.notifier.history)
    front.worker.submit(front.notifier.guard, front.upload_demos, name, data)
    return wait_for(
        lambda: next(iter(list(front.notifier.history)[shown:]), None),
        timeout=10.0,
        message=lambda: f"no notification after uploading {name!r}: {list(front.notifier.history)}",
    )


def test_upload_stores_a_csv_demonstration(studio: Studio, front: FrontEnd, skill: SkillView) -> None:
    t, poses = reach_demo(80)
    poses[:, 2] += 0.02
    notice = upload(front, "higher reach.csv", csv_bytes(t, poses))

    assert notice == (
        "Demonstrations added",
        "1 demonstration(s), 80 samples, 2.00 s from 'higher reach.csv'",
        "success",
    )
    demos = studio.skills.demonstrations(skill.id)
    assert [(d.name, d.n_steps, d.duration) for d in demos] == [("demo", 100, 2.0), ("higher reach", 80, 2.0)]
    stored = studio.skills.demonstration(skill.id, demos[1].id)
    np.testing.assert_array_equal(stored.times, t)
    np.testing.assert_array_equal(stored.values, poses)


def test_upload_shows_a_bad_file_and_stores_nothing(
    studio: Studio, front: FrontEnd, skill: SkillView
) -> None:
    data = f"{POSE_COLUMNS}\n0,0,0,0,1,0,0,0\n1,0,abc,0,1,0,0,0\n".encode()
    notice = upload(front, "typo.csv", data)

    assert notice == ("Error", "'typo.csv': line 3, column 'y': 'abc' is not a number", "error")
    assert [d.name for d in studio.skills.demonstrations(skill.id)] == ["demo"]


def test_upload_of_other_columns_names_the_file_and_stores_nothing(
    studio: Studio, front: FrontEnd, skill: SkillView
) -> None:
    t, poses = reach_demo(20)
    data = csv_bytes(t, poses[:, :3], header="t,x,y,z")  # positions only: the skill needs poses
    with pytest.raises(
        DemoFileError, match=r"^'positions.csv': .*values must have 7 columns .* shape \(20, 3\)"
    ):
        front.upload_demos("positions.csv", data)
    assert len(studio.skills.demonstrations(skill.id)) == 1


def test_upload_of_a_json_file_is_all_or_none(studio: Studio, front: FrontEnd, skill: SkillView) -> None:
    t, poses = reach_demo(30)
    good = {"name": "good", "times": t.tolist(), "values": poses.tolist()}
    backwards = {"name": "backwards", "times": t[::-1].tolist(), "values": poses.tolist()}
    data = json.dumps({"demonstrations": [good, backwards]}).encode()
    with pytest.raises(
        DemoFileError, match=r"^'two.json': demonstration 1 \('backwards'\) times must increase"
    ):
        front.upload_demos("two.json", data)
    assert len(studio.skills.demonstrations(skill.id)) == 1

    views = front.upload_demos("two.json", json.dumps({"demonstrations": [good, good]}).encode())
    assert [(v.name, v.n_steps) for v in views] == [("good", 30), ("good", 30)]
    assert len(studio.skills.demonstrations(skill.id)) == 3
    assert front.notifier.history[-1] == (
        "Demonstrations added",
        "2 demonstration(s), 60 samples, 4.00 s from 'two.json'",
        "success",
    )


def test_upload_of_an_npz_file(studio: Studio, front: FrontEnd, skill: SkillView) -> None:
    t, poses = reach_demo(40)
    archive = io.BytesIO()
    np.savez(archive, times=t, values=poses)
    (view,) = front.upload_demos("Reach.NPZ", archive.getvalue())
    assert (view.name, view.n_steps, view.duration) == ("Reach", 40, 2.0)
    np.testing.assert_array_equal(studio.skills.demonstration(skill.id, view.id).values, poses)


def test_upload_of_a_json_file_off_the_format_says_where(front: FrontEnd) -> None:
    data = b'{"demonstrations": [{"name": "a", "times": [0, 1], "values": [[0], [1]], "speed": 2}]}'
    with pytest.raises(DemoFileError) as raised:
        front.upload_demos("extra.json", data)
    assert str(raised.value) == "'extra.json': demonstrations.0.speed: Extra inputs are not permitted"


def test_upload_larger_than_the_limit_is_refused(studio: Studio, front: FrontEnd, skill: SkillView) -> None:
    t, poses = reach_demo(20)
    data = csv_bytes(t, poses)
    front.max_upload_bytes = len(data) - 1
    with pytest.raises(DemoFileError) as raised:
        front.upload_demos("reach.csv", data)
    assert (
        str(raised.value) == f"'reach.csv': {len(data)} bytes; a file may have at most {len(data) - 1} bytes"
    )
    assert len(studio.skills.demonstrations(skill.id)) == 1

    front.max_upload_bytes = len(data)
    assert [v.n_steps for v in front.upload_demos("reach.csv", data)] == [20]


def test_upload_without_a_selected_skill_is_refused(
    studio: Studio, front: FrontEnd, skill: SkillView
) -> None:
    front.show_skill(None)
    t, poses = reach_demo(20)
    notice = upload(front, "reach.csv", csv_bytes(t, poses))
    assert notice == ("Error", "select a skill first", "error")
    assert len(studio.skills.demonstrations(skill.id)) == 1


def test_upload_button_accepts_demo_files_while_a_skill_is_selected(
    front: FrontEnd, skill: SkillView
) -> None:
    button = front.skill_panel.upload
    assert (button.label, button.mime_type, button.disabled) == (
        "Upload demos",
        ".json,.csv,.npz,.mcap,.zip",
        False,
    )
    front.show_skill(None)
    assert button.disabled
    front.show_skill(skill.id)
    assert not button.disabled


def test_served_front_end_takes_the_upload_limit_of_the_settings(tmp_path: Path) -> None:
    settings = Settings(
        db=tmp_path / "s.db", viser_port=0, simulate=False, seed_examples=False, max_upload_bytes=1234
    )
    app = create_app(settings)
    with TestClient(app):
        assert app.state.front.max_upload_bytes == 1234


def test_upload_of_a_ros2_recording_takes_the_picked_topic(
    studio: Studio, front: FrontEnd, skill: SkillView, tmp_path: Path
) -> None:
    from tests.app.io.writers import ros_topics, write_mcap

    topics = ros_topics(30)
    data = write_mcap(tmp_path / "session.mcap", topics).read_bytes()
    with pytest.raises(DemoFileError, match=r"/hand_pose"):  # two pose-or-joint topics: it must be picked
        front.upload_demos("session.mcap", data)
    (view,) = front.upload_demos("session.mcap", data, pick="/hand_pose")
    values = studio.skills.demonstration(skill.id, view.id).values
    assert view.n_steps == 30 and values.shape == (30, 7)
    np.testing.assert_allclose(values[0, :3], topics.poses[0, :3])  # [x, y, z, qw, qx, qy, qz]
    np.testing.assert_allclose(np.abs(values[0, 3]), np.abs(topics.poses[0, 6]))
    # joint angles become the skill's arm's hand poses: the recording must name that arm's joints
    with pytest.raises(
        DemoFileError, match=r"no joint 'right_shoulder_pitch_joint'; its joints: elbow, wrist"
    ):
        front.upload_demos("session.mcap", data, pick="/joint_states", joint_angles=True)
    assert len(studio.skills.demonstrations(skill.id)) == 2  # nothing stored by the refused uploads


def test_upload_of_joint_angles_to_a_position_skill_keeps_them_within_the_arms_ranges(
    studio: Studio, front: FrontEnd, skill: SkillView, tmp_path: Path
) -> None:
    from app.sim.scene import Scene
    from tests.app.io.test_recordings_kinematics import ARM, arm_mcap, arm_motion

    scene = Scene.load("reach")
    q = arm_motion(scene, 30)
    joints = studio.skills.create(
        "arm angles", {"kind": "position", "n_dims": q.shape[1]}, scene="reach", arm=ARM
    )
    front.select_skill(joints.id)
    data = arm_mcap(tmp_path / "arm.mcap", scene, q)[0].read_bytes()
    (view,) = front.upload_demos("arm.mcap", data, pick="/joint_states", joint_angles=True)
    np.testing.assert_array_equal(studio.skills.demonstration(joints.id, view.id).values, q)
