"""The Via-points folder's departure line and the recording notification of "Record a demonstration here"."""

from __future__ import annotations

from app.service.views import DepartureView
from app.studio.panels import departure_text
from app.studio.readouts import taught_text


def test_the_departure_line_names_the_peak_and_offers_recording_past_the_threshold() -> None:
    assert departure_text(None, True) == ""
    near = departure_text(DepartureView(1.23, 0.5, 0.0, 3.0), True)
    assert near == (
        "Departure from the demonstrations: **1.2 σ** (at phase 0.50) · 0% of the motion outside the ±2σ band"
    )
    far = departure_text(DepartureView(4.56, 0.42, 0.31, 3.0), True)
    assert far.startswith("Departure from the demonstrations: **4.6 σ** (at phase 0.42) · 31% of the motion")
    assert "**⚠ Beyond 3 σ**" in far and "Record a demonstration here" in far
    assert departure_text(DepartureView(1.23, 0.5, 0.0, 3.0), True, live=True).startswith(
        "Departure from the demonstrations (dragging, positions): **1.2 σ**"
    )
    position = departure_text(DepartureView(4.56, 0.42, 0.31, 3.0), False)
    assert "Upload a demonstration" in position and "task-space skills only" in position


def test_a_recording_made_to_refit_says_so() -> None:
    assert taught_text(31, 1.04, 2.0, refit=True).endswith("Refitting the skill with it.")
    assert taught_text(31, 1.04, 2.0).endswith("Not fitted yet: press Fit from demos.")
