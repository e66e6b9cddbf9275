"""Screenshots of the user guide (``static/guide.html``), taken by the browser tests as they run.

The guide shows what the tests assert, so its pictures stay true: a test calls
:func:`guide_shot` at the moment a step of the teaching session is visible. ``make guide`` runs
the browser tests one at a time with ``VMP_GUIDE_SHOTS=static/guide``, which writes the pictures
there (commit them with the guide); otherwise they go to a folder in the system's temporary
directory, so a plain test run leaves the repository untouched.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Any

#: Every picture of the guide: file stem -> what it shows (the guide's caption).
GUIDE_SHOTS: dict[str, str] = {
    "studio": "The 3D studio as it opens: the seeded reach skill, its start and goal gizmos, the panels",
    "create": "Manage skills: a new task-space skill named and given 15 kernels before Create skill",
    "upload": "Demonstrations uploaded from a file, the notification saying how many",
    "demos": "Both uploaded demonstrations drawn in the scene after Fit from demos",
    "record": "Recording a demonstration by dragging the hand: the live path and the indicator",
    "drag": "A via-point dragged along one arrow: the mean re-plans through it",
    "correct": "Stop and correct: the robot halted mid-motion, the hand gizmo above the hand",
    "plot": "The Plot folder: every dimension's mean and ±2σ against time, with the demonstrations",
    "replay": "A generalised motion replayed for a new target",
    "tasks": "Chapter 5 tasks: compliant wiping with its force models, the push tool on the hand",
}

#: Environment variable naming the folder the pictures are written to.
SHOTS_VARIABLE = "VMP_GUIDE_SHOTS"
#: Title of viser's toast about WebGL in software, closed before a picture is taken.
SOFTWARE_RENDERING_TOAST = "Software WebGL rendering detected"
#: A software-rendered full-page frame can take long to read back on a busy machine.
SCREENSHOT_TIMEOUT_MS = 120_000
#: JPEG quality of the pictures (full-page 1280x800 frames, about 100 kB each).
QUALITY = 80


def shots_folder() -> Path:
    """Where :func:`guide_shot` writes: ``$VMP_GUIDE_SHOTS``, or a folder in the temporary directory."""
    folder = Path(os.environ.get(SHOTS_VARIABLE) or Path(tempfile.gettempdir()) / "vmp-guide-shots")
    folder.mkdir(parents=True, exist_ok=True)
    return folder


def guide_shot(page: Any, name: str) -> Path:
    """Save the page as the guide's picture ``name`` (a key of :data:`GUIDE_SHOTS`); returns its path.

    Raises:
        KeyError: ``name`` is not a picture of the guide (add it to :data:`GUIDE_SHOTS` and the page).
    """
    if name not in GUIDE_SHOTS:
        raise KeyError(f"{name!r} is not a picture of the guide; known: {', '.join(GUIDE_SHOTS)}")
    path = shots_folder() / f"{name}.jpg"
    software_rendering = page.get_by_role("alert").filter(has_text=SOFTWARE_RENDERING_TOAST)
    if software_rendering.count():  # the test machine's note, not part of the studio
        software_rendering.get_by_role("button").first.click()
        software_rendering.wait_for(state="hidden")
    page.screenshot(path=str(path), type="jpeg", quality=QUALITY, timeout=SCREENSHOT_TIMEOUT_MS)
    return path
