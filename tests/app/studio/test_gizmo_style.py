"""Gizmo kinds look different, via-points are numbered and the selected one is highlighted, the hand
gizmo is drawn off the hand, the band is a translucent tube, and "Focus selection" aims at the selection.

Real studio and viser server (no browser): GUI changes are made by assigning GUI values, which runs
viser's callbacks as a browser's change would.
"""

from __future__ import annotations

import asyncio

import numpy as np
import pytest
import viser

from app.service import Studio
from app.service.views import SkillView
from app.skills import ViaPointRecord
from app.studio.camera_panel import FOCUS_DISTANCE
from app.studio.front import CAMERA_LOOK_AT, CAMERA_POSITION, FrontEnd
from app.studio.gizmo_style import HAND_OFFSET, HIGHLIGHT_SIZE, STYLES
from app.studio.trajectory_view import BAND_OPACITY

from .conftest import wait_until


def test_every_kind_has_its_own_colour_shape_and_label() -> None:
    looks = [(s.shape, s.size, s.scale) for s in STYLES.values()]
    assert len({s.colour for s in STYLES.values()}) == len(STYLES)
    assert len({s.label for s in STYLES.values()}) == len(STYLES)
    assert len(set(looks)) == len(STYLES)
    for style in STYLES.values():
        colour, size = style.highlighted()
        assert size == pytest.approx(HIGHLIGHT_SIZE * style.size)
        assert all(h >= c for h, c in zip(colour, style.colour, strict=True)) and colour != style.colour


def test_gizmos_carry_their_kind_s_marker_and_label(front: FrontEnd) -> None:
    styled = front.trajectory.styled
    assert set(styled) == {"start", "goal"}
    assert isinstance(styled["start"].marker, viser.IcosphereHandle)
    assert isinstance(styled["goal"].marker, viser.BoxHandle)
    for key in ("start", "goal"):
        assert styled[key].marker.name == f"/skill/gizmos/{key}/marker"
        assert styled[key].label.text == key
        assert styled[key].marker.color == STYLES[key].colour  # type: ignore[index]
        assert styled[key].handle.scale == STYLES[key].scale  # type: ignore[index]
    assert front.correction.gizmo.scale == STYLES["hand"].scale
    assert (
        front.tasks.leader.scale == STYLES["leader"].scale and front.tasks.push.scale == STYLES["push"].scale
    )
    assert front.generalize.marker.scale == STYLES["target"].scale


def test_via_points_are_numbered_from_the_start_and_the_selected_one_is_highlighted(
    studio: Studio, front: FrontEnd, skill: SkillView
) -> None:
    for phase in (0.3, 0.7):
        position = studio.skills.mean(skill.id, [phase])[0][:3]
        studio.skills.add_via_point(skill.id, ViaPointRecord(phase, tuple(position), source="api"))
    styled = front.trajectory.styled
    wait_until(lambda: {"via_0", "via_1"} <= set(styled), message="via-point gizmos drawn")
    assert [styled[k].label.text for k in ("via_0", "via_1")] == ["1", "2"]
    selected = front.via_panel.selected  # the first one added stays selected
    assert selected is not None and selected.phase == pytest.approx(0.3)
    bright, _ = STYLES["via"].highlighted()

    def highlighted() -> list[str]:
        return [k for k, g in styled.items() if g.highlighted]

    assert highlighted() == ["via_1"]
    assert styled["via_1"].marker.color == bright and styled["via_1"].marker.scale == HIGHLIGHT_SIZE
    assert styled["via_0"].marker.color == STYLES["via"].colour and styled["via_0"].marker.scale == 1.0
    first = next(label for label in front.via_panel.dropdown.options if label.startswith("1:"))
    front.via_panel.dropdown.value = first  # a browser's pick
    assert highlighted() == ["via_0"] and styled["via_1"].marker.color == STYLES["via"].colour
    position = studio.skills.mean(skill.id, [0.8])[0][:3]
    studio.skills.add_via_point(skill.id, ViaPointRecord(0.8, tuple(position), source="api"))
    wait_until(lambda: "via_2" in styled, message="third via-point drawn")
    assert [styled[k].label.text for k in ("via_0", "via_1", "via_2")] == ["1", "2", "3"]
    selected = front.via_panel.selected
    assert selected is not None and selected.phase == pytest.approx(0.7)
    assert highlighted() == ["via_1"]  # the same via-point (phase 0.7), now the second


def test_hand_gizmo_is_drawn_above_the_hand_and_its_drag_moves_the_hand(
    studio: Studio, front: FrontEnd
) -> None:
    pose = front.stop_and_correct()
    gizmo = front.correction.gizmo
    np.testing.assert_allclose(gizmo.position, pose[:3] + HAND_OFFSET, atol=1e-12)
    target = pose[:3] + np.array([0.0, 0.02, 0.03])
    gizmo.position = target + HAND_OFFSET  # where a browser drag leaves it
    asyncio.run(front.correction._on_update(viser.TransformControlsEvent(None, None, gizmo, "update")))
    wait_until(
        lambda: np.linalg.norm(studio.simulation().hand_pose()[:3] - target) < 3e-3,
        message="the hand followed the gizmo, HAND_OFFSET below it",
    )


def test_band_is_a_translucent_tube_and_a_live_drag_moves_only_the_mean(
    studio: Studio, front: FrontEnd, skill: SkillView
) -> None:
    band, drawing = front.trajectory.band, front.trajectory.drawing
    assert band is not None and drawing is not None and drawing.band is not None
    assert isinstance(band, viser.MeshHandle) and band.name == "/skill/band"
    assert band.opacity == BAND_OPACITY < 1.0
    np.testing.assert_array_equal(band.vertices, drawing.band.vertices.astype(np.float32))
    np.testing.assert_array_equal(band.faces, drawing.band.faces)
    before = np.array(band.vertices)
    mean_before = np.array(front.trajectory.mean.points)  # type: ignore[union-attr]
    k = drawing.index(0.5)
    moved = drawing.values[k][:3] + np.array([0.0, 0.0, 0.04])
    front.on_drag(skill.id, float(drawing.phase[k]), moved, drawing.values[k][3:7], "update")
    mean_now = np.array(front.trajectory.mean.points)  # type: ignore[union-attr]
    assert np.abs(mean_now - mean_before).max() > 0.01
    np.testing.assert_array_equal(front.trajectory.band.vertices, before)  # type: ignore[union-attr]
    front.on_drag(skill.id, float(drawing.phase[k]), moved, drawing.values[k][3:7], "end")
    wait_until(
        lambda: np.abs(np.asarray(front.trajectory.band.vertices) - before).max() > 0.01,  # type: ignore[union-attr]
        message="the stored drag redraws the band",
    )


def test_focus_looks_at_the_selected_via_point_else_the_middle_of_the_path(
    studio: Studio, front: FrontEnd, skill: SkillView
) -> None:
    direction = np.subtract(CAMERA_POSITION, CAMERA_LOOK_AT)
    direction /= np.linalg.norm(direction)
    drawing = front.trajectory.drawing
    assert drawing is not None and drawing.mean is not None
    middle = (drawing.mean.min(axis=0) + drawing.mean.max(axis=0)) / 2.0
    preset = front.view.focus()  # no via-point: the path's middle
    np.testing.assert_allclose(preset.look_at, middle, atol=1e-12)
    np.testing.assert_allclose(preset.position, middle + FOCUS_DISTANCE * direction, atol=1e-12)
    position = studio.skills.mean(skill.id, [0.4])[0][:3]
    studio.skills.add_via_point(skill.id, ViaPointRecord(0.4, tuple(position), source="api"))
    wait_until(lambda: "via_0" in front.trajectory.gizmos, message="via-point drawn")
    np.testing.assert_allclose(
        front.view.focus().look_at, front.trajectory.gizmos["via_0"].position, atol=1e-12
    )


def test_labels_hang_below_their_marker_however_the_gizmo_is_turned(front: FrontEnd) -> None:
    pose = front.stop_and_correct()  # the hand gizmo takes the hand's orientation
    for styled in (*front.trajectory.styled.values(), front.correction.styled):
        rotation = viser.transforms.SO3(np.asarray(styled.handle.wxyz)).as_matrix()  # R_world_gizmo
        below = rotation @ np.asarray(styled.label.position)
        np.testing.assert_allclose(below, [0.0, 0.0, -styled.style.label_drop], atol=1e-12)
    assert abs(float(np.asarray(pose[3:7]) @ (1.0, 0.0, 0.0, 0.0))) < 0.99  # really turned
