"""One demonstration from a recording's arrays, checked against the studio's limits."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from app.io.demos import Demo
from app.io.recordings.errors import RecordingError
from app.limits import MAX_DEMO_STEPS, check_demonstration
from vmp.exceptions import ShapeError


def demonstration(name: str, times: npt.ArrayLike, values: npt.ArrayLike, where: str) -> Demo:
    """The demonstration ``(name, times, values)`` once its arrays pass the studio's checks.

    Args:
        name: The demonstration's name.
        times: (n,) time stamps in [s], strictly increasing.
        values: (n, d) values.
        where: What the messages name: the file with its episode, column or topic.

    Raises:
        RecordingError: Fewer than 2 or more than ``MAX_DEMO_STEPS`` samples, a value that is not
            finite, times that do not increase (the message names the sample), or a limit of
            :mod:`app.limits` exceeded.
    """
    t = np.asarray(times, dtype=float)
    y = np.asarray(values, dtype=float)
    if not 2 <= len(t) <= MAX_DEMO_STEPS:
        raise RecordingError(f"{where}: a demonstration needs 2 to {MAX_DEMO_STEPS} samples, got {len(t)}")
    bad = np.argwhere(~np.isfinite(y))
    if len(bad):
        row, column = (int(i) for i in bad[0])
        raise RecordingError(
            f"{where}: sample {row}, value {column} is {y[row, column]}, not a finite number"
        )
    steps = np.diff(t)  # (n - 1,)
    if not np.all(steps > 0):  # also catches NaN
        i = int(np.argmin(steps > 0))
        raise RecordingError(
            f"{where}: times must increase strictly, but sample {i + 1} at {t[i + 1]:.9g} s "
            f"follows sample {i} at {t[i]:.9g} s"
        )
    try:
        check_demonstration(where, t, y)
    except ShapeError as error:
        raise RecordingError(str(error)) from error
    return name, t, y
