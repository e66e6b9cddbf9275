"""The departure of a primitive from its demonstrations (thesis sec. 6.2.1): what it measures."""

from __future__ import annotations

import numpy as np
import pytest

from tests.vmp.conftest import wavy_demos
from tests.vmp.test_taskspace import pose_demos
from vmp import quaternion as quat
from vmp.departure import STD_FLOOR, Band, demonstrated_band, departure, measure
from vmp.exceptions import ConfigError, ShapeError
from vmp.taskspace import PoseViaPoint, TaskSpaceVMP
from vmp.viapoint import ViaPoint
from vmp.vmp import VMP

PHASE = 0.5


@pytest.fixture
def model() -> VMP:
    return VMP(2, 15).fit(wavy_demos(8, independent=True))


def moved(band: Band, sigmas: float, dim: int = 0) -> ViaPoint:
    """A via-point at PHASE, ``sigmas`` of the band's standard deviations off its mean in dimension ``dim``."""
    at = int(np.argmin(np.abs(band.x - PHASE)))
    offset = np.zeros(band.mean.shape[1])
    offset[dim] = sigmas * band.std[at, dim]
    return ViaPoint(PHASE, band.mean[at] + offset)


def test_without_via_points_nothing_departs(model: VMP) -> None:
    found = departure(model)
    assert found.peak == 0.0 and found.outside == 0.0


def test_a_via_point_pushed_outwards_raises_the_departure_at_every_edit(model: VMP) -> None:
    band = demonstrated_band(model)
    steps = [0.5, 1.0, 1.5, 1.9, 2.1, 2.5, 3.0, 4.0]
    peaks, modes = [], []
    for sigmas in steps:
        mode = model.add_via_point(moved(band, sigmas))  # replaces the one at PHASE
        modes.append(mode)
        peaks.append(departure(model, band).peak)
    assert np.all(np.diff(peaks) > 0), peaks
    assert modes[:4] == ["conditioning"] * 4 and modes[-1] == "elementary"  # the band's edge is crossed
    # conditioning: the peak is the via-point's own distance in standard deviations (at its phase)
    for sigmas, peak in zip(steps[:4], peaks[:4], strict=True):
        assert peak == pytest.approx(sigmas, rel=0.02)


def test_the_via_point_departs_by_its_own_distance_and_the_share_counts_phases_outside(model: VMP) -> None:
    band = demonstrated_band(model)
    model.add_via_point(moved(band, 1.5))
    at = int(np.argmin(np.abs(band.x - PHASE)))
    own = np.abs(model.mean(band.x[at : at + 1])[0] - band.mean[at]) / band.std[at]
    inside = departure(model, band)
    assert own[0] == pytest.approx(1.5) and inside.peak == pytest.approx(1.5, rel=0.02)
    assert inside.outside == 0.0
    model.add_via_point(moved(band, 5.0))
    far = departure(model, band)
    mean, std = model.mean(band.x), band.std
    share = np.mean((np.abs(mean - band.mean) / std).max(axis=1) > 2.0)
    assert far.outside == pytest.approx(share) and 0.0 < far.outside < 1.0


def test_a_new_goal_is_a_new_task_not_a_bend(model: VMP) -> None:
    model.set_goal(model.goal + 0.8)
    assert departure(model).peak == 0.0


def test_the_measure_of_a_preview_mean_is_the_models(model: VMP) -> None:
    band = demonstrated_band(model)
    model.add_via_point(moved(band, 3.0, dim=1))
    assert measure(model.mean(band.x), band) == departure(model, band)


def test_one_demonstration_has_no_band_so_any_bend_reads_far() -> None:
    (t, y), *_ = wavy_demos(1)
    single = VMP(2, 15).fit([(t, y)])
    extent = np.ptp(single.mean(np.linspace(1, 0, 101)), axis=0).max()
    band = demonstrated_band(single)
    assert np.all(band.std == pytest.approx(STD_FLOOR * extent))
    single.add_via_point(ViaPoint(PHASE, single.mean([PHASE])[0] + [0.01 * extent, 0.0]))
    assert departure(single, band).peak == pytest.approx(10.0, rel=0.05)  # 1 % of the extent: 10 floors


def test_a_turned_pose_via_point_departs_by_its_angle_in_orientation_deviations() -> None:
    pose = TaskSpaceVMP(n_kernels=15).fit(pose_demos())
    band = demonstrated_band(pose)
    assert band.taskspace and band.std.shape == (101, 6)
    at = int(np.argmin(np.abs(band.x - PHASE)))
    mean = band.mean[at]
    peaks = []
    for angle in (0.05, 0.1, 0.2):
        turned = quat.multiply(mean[3:], quat.exp(np.array([0.0, 0.0, angle])))
        pose.add_via_point(PoseViaPoint(PHASE, orientation=turned))
        peaks.append(departure(pose, band).peak)
    assert np.all(np.diff(peaks) > 0)
    assert peaks[0] == pytest.approx(0.05 / band.std[at, 5], rel=0.02)  # its turn about z over that deviation


def test_bad_inputs_raise_named_errors(model: VMP) -> None:
    band = demonstrated_band(model)
    with pytest.raises(ShapeError, match="band's shape"):
        measure(np.zeros((10, 2)), band)
    with pytest.raises(ConfigError, match="n_sigma"):
        departure(model, band, n_sigma=0.0)
