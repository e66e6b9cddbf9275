"""The "Plot" folder: a uPlot chart of the drawn skill, its demonstrations and the playback position.

"Plot" picks the quantity: the mean of every dimension with its +-2 sigma band ("mean"), the
mean velocity per second ("velocity"; no band: the model gives none), or a task-space skill's
orientation as roll, pitch and yaw in degrees ("orientation"; no band: its sigma is of the
rotation vector). "Against" picks the x axis: time in [s] or the phase (drawn from 1 to 0). The
demonstrations used for fitting (:data:`MAX_DEMOS` at most) are drawn thin, time-normalised to
the skill's duration as the fit sees them. A vertical marker follows the playback of the skill
in the simulation, updated from the loop's snapshots at :data:`MARKER_HZ`.

:func:`plot_data` computes what is drawn (pure numpy); :class:`PlotPanel` owns the viser handles.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal, get_args

import numpy as np
import viser
import viser.uplot
from scipy.spatial.transform import Rotation

from app.service.views import DemonstrationData, Trajectory
from app.sim.loop import Snapshot

if TYPE_CHECKING:
    from app.studio.front import FrontEnd

Quantity = Literal["mean", "velocity", "orientation"]
Axis = Literal["time", "phase"]
QUANTITIES: tuple[Quantity, ...] = get_args(Quantity)
AXES: tuple[Axis, ...] = get_args(Axis)
#: Phases at which the chart is drawn.
N_PLOT = 201
#: Most demonstrations drawn behind the mean.
MAX_DEMOS = 20
#: Highest rate in [Hz] of the playback marker's updates.
MARKER_HZ = 4.0
#: The band is the mean +- this many standard deviations.
BAND_SIGMAS = 2.0
COLOURS = ("#d62728", "#2ca02c", "#1f77b4", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#17becf")
DEMO_STROKE = "rgba(90, 90, 110, 0.45)"
MARKER_STROKE = "#111111"
_MARKER_SCALE = "marker"


@dataclass(frozen=True)
class Curve:
    """One line of the chart: its label, (n,) values over the x axis, colour, width, dash."""

    label: str
    values: np.ndarray
    stroke: str
    width: float = 2.0
    dash: tuple[float, ...] = ()


@dataclass(frozen=True)
class PlotData:
    """What the chart shows.

    Attributes:
        title: The chart's title (quantity, units, axis).
        x: (n,) ascending x values (time in [s], or the phase).
        curves: The lines over ``x``.
        bands: Pairs (upper, lower) of indices into ``curves`` whose gap is filled.
        descending: Whether the x axis runs from high to low (the phase, 1 -> 0).
        phases: (n,) phase of each x value (where the playback marker goes).
    """

    title: str
    x: np.ndarray
    curves: tuple[Curve, ...]
    bands: tuple[tuple[int, int], ...]
    descending: bool
    phases: np.ndarray


def dimension_names(kind: str, quantity: Quantity, n_dims: int) -> tuple[str, ...]:
    """Labels of the plotted dimensions."""
    if quantity == "orientation":
        return ("roll", "pitch", "yaw")
    if kind == "taskspace":
        return ("x", "y", "z", "wx", "wy", "wz") if quantity == "velocity" else ("x", "y", "z")
    return tuple(f"y{k}" for k in range(n_dims))


def angles(quaternions: np.ndarray) -> np.ndarray:
    """(n, 3) roll, pitch, yaw in [deg] (extrinsic x-y-z, unwrapped) of (n, 4) w, x, y, z quaternions."""
    radians = Rotation.from_quat(np.asarray(quaternions, dtype=float), scalar_first=True).as_euler("xyz")
    return np.degrees(np.unwrap(radians, axis=0))


def _normalised(
    demo: DemonstrationData, phases: np.ndarray, quantity: Quantity, duration: float
) -> np.ndarray:
    """(n, k) a demonstration's quantity at ``phases``, its time normalised to ``duration``."""
    t, y = np.asarray(demo.times, dtype=float), np.asarray(demo.values, dtype=float)
    span = t[-1] - t[0]
    s = (t - t[0]) / span  # 0 -> 1 over the demonstration
    if quantity == "orientation":
        y = angles(y[:, 3:7])
    elif quantity == "velocity":
        y = np.gradient(y[:, :3] if y.shape[1] == 7 else y, t, axis=0) * (span / duration)
    elif y.shape[1] == 7:
        y = y[:, :3]
    target = 1.0 - phases
    return np.column_stack([np.interp(target, s, y[:, k]) for k in range(y.shape[1])])


def plot_data(
    trajectory: Trajectory,
    demos: Sequence[DemonstrationData],
    quantity: Quantity,
    axis: Axis,
    duration: float,
) -> PlotData:
    """The chart of ``quantity`` of a skill's ``trajectory`` (generated with velocity per second)
    against ``axis``, with the ``demos`` behind it.

    Raises:
        ValueError: "orientation" of a skill that is not a task-space skill.
    """
    kind = trajectory.kind
    if quantity == "orientation" and kind != "taskspace":
        raise ValueError(f"only a taskspace skill has an orientation to plot, this one is {kind!r}")
    order = slice(None, None, -1) if axis == "phase" else slice(None)  # x ascending
    phases = np.asarray(trajectory.phase, dtype=float)[order]
    x = phases if axis == "phase" else np.asarray(trajectory.time, dtype=float)[order]
    std: np.ndarray | None = None
    if quantity == "mean":
        values = trajectory.positions
        std = trajectory.std[:, : values.shape[1]]
        unit = "m" if kind == "taskspace" else ""
    elif quantity == "velocity":
        assert trajectory.velocity is not None, "generate the trajectory with its velocity"
        values = trajectory.velocity
        unit = "m/s, rad/s" if kind == "taskspace" else "per s"
    else:
        values = angles(trajectory.mean[:, 3:7])
        unit = "deg"
    values = np.asarray(values, dtype=float)[order]
    names = dimension_names(kind, quantity, values.shape[1])
    curves: list[Curve] = []
    bands: list[tuple[int, int]] = []
    for k, name in enumerate(names):
        colour = COLOURS[k % len(COLOURS)]
        curves.append(Curve(name, values[:, k], colour))
        if std is not None:
            spread = BAND_SIGMAS * np.asarray(std, dtype=float)[order, k]
            bands.append((len(curves), len(curves) + 1))
            curves.append(Curve(f"{name} +2σ", values[:, k] + spread, colour, 1.0, (4.0, 4.0)))
            curves.append(Curve(f"{name} -2σ", values[:, k] - spread, colour, 1.0, (4.0, 4.0)))
    used = [d for d in demos if not d.summary.excluded][:MAX_DEMOS]
    for number, demo in enumerate(used, start=1):
        demo_values = _normalised(demo, phases, quantity, duration)
        for k, name in enumerate(names[: demo_values.shape[1]]):
            curves.append(Curve(f"demo {number} {name}", demo_values[:, k], DEMO_STROKE, 1.0))
    what = {"mean": "mean ± 2σ", "velocity": "velocity", "orientation": "roll, pitch, yaw"}[quantity]
    title = f"{what}{f' ({unit})' if unit else ''} against {'time (s)' if axis == 'time' else 'phase'}"
    return PlotData(title, x, tuple(curves), tuple(bands), axis == "phase", phases)


def marker_values(phases: np.ndarray, phase: float) -> np.ndarray:
    """(n,) the marker series: 1 at the x value nearest to ``phase``, else 0 (a spike on its own
    0-1 scale, drawn from the chart's bottom to its top)."""
    values = np.zeros(len(phases))
    values[int(np.argmin(np.abs(phases - phase)))] = 1.0
    return values


class PlotPanel:
    """The "Plot" folder of the front end's skill."""

    def __init__(self, front: FrontEnd) -> None:
        self.front, gui = front, front.server.gui
        self.plot: viser.GuiUplotHandle | None = None
        self.data: PlotData | None = None
        self.marker_phase: float | None = None
        self._layout: tuple[object, ...] | None = None
        self._last_marker = 0.0
        self._follow: int | None = None  # the skill whose playback the marker follows
        self._lock = threading.Lock()
        with gui.add_folder("Plot", order=50) as self.folder:
            self.quantity = gui.add_dropdown("Plot", QUANTITIES, initial_value="mean")
            self.axis = gui.add_dropdown("Against", AXES, initial_value="time")
        self.quantity.on_update(front.callback(front.redraw))
        self.axis.on_update(front.callback(front.redraw))

    def show(
        self,
        trajectory: Trajectory | None,
        demos: Sequence[DemonstrationData],
        skill_id: int | None,
        duration: float,
    ) -> None:
        """Chart ``trajectory`` of skill ``skill_id`` with ``demos`` (None: hide the chart)."""
        if trajectory is None:
            with self._lock:
                self.data = None
                if self.plot is not None:
                    self.plot.visible = False
            return
        options = QUANTITIES if trajectory.kind == "taskspace" else QUANTITIES[:2]
        quiet = self.front.quiet
        with quiet():
            self.quantity.options = options
        if self.quantity.value not in options:
            quiet.assign(self.quantity, "mean")
        data = plot_data(trajectory, demos, self.quantity.value, self.axis.value, duration)
        sim = self.front.studio.simulation() if self.front.studio.has_simulation else None
        with self._lock:
            self.data, self._follow = data, skill_id if sim is not None and sim.skill_id == skill_id else None
            self._draw(data)

    def show_state(self, snapshot: Snapshot) -> None:
        """Loop thread: move the playback marker (at most :data:`MARKER_HZ`, never waiting)."""
        now = time.perf_counter()
        status = snapshot.status
        if now - self._last_marker < 1.0 / MARKER_HZ or status.leader_pose is not None:
            return
        if not 0.0 <= status.phase <= 1.0 or not self._lock.acquire(blocking=False):
            return
        try:
            self._last_marker = now
            data, plot = self.data, self.plot
            if data is None or plot is None or self._follow is None or status.phase == self.marker_phase:
                return
            self.marker_phase = float(status.phase)
            plot.data = (data.x, *(c.values for c in data.curves), marker_values(data.phases, status.phase))
        finally:
            self._lock.release()

    def _draw(self, data: PlotData) -> None:
        phase = 1.0 if self.marker_phase is None else self.marker_phase
        arrays = (data.x, *(c.values for c in data.curves), marker_values(data.phases, phase))
        layout = (
            data.title,
            data.descending,
            tuple((c.label, c.stroke, c.width, c.dash) for c in data.curves),
        )
        if self.plot is not None and layout == self._layout:
            self.plot.data = arrays
            self.plot.visible = True
            return
        if self.plot is not None:
            self.plot.remove()
        series = (
            viser.uplot.Series(label="time (s)" if not data.descending else "phase"),
            *(
                viser.uplot.Series(
                    label=c.label, stroke=c.stroke, width=c.width, **({"dash": c.dash} if c.dash else {})
                )
                for c in data.curves
            ),
            viser.uplot.Series(label="playback", stroke=MARKER_STROKE, width=2, scale=_MARKER_SCALE),
        )
        with self.folder:
            self.plot = self.front.server.gui.add_uplot(
                data=arrays,
                series=series,
                bands=tuple(
                    viser.uplot.Band(
                        series=(upper + 1, lower + 1), fill=_translucent(data.curves[upper].stroke)
                    )
                    for upper, lower in data.bands
                ),
                title=data.title,
                scales={
                    "x": viser.uplot.Scale(time=False, dir=-1 if data.descending else 1),
                    _MARKER_SCALE: viser.uplot.Scale(auto=False, range=(0.0, 1.0)),
                },
                legend=viser.uplot.Legend(live=False),
                aspect=1.2,
            )
        self._layout = layout


def _translucent(colour: str, alpha: float = 0.18) -> str:
    """``#rrggbb`` as an rgba() fill of opacity ``alpha``."""
    red, green, blue = (int(colour[i : i + 2], 16) for i in (1, 3, 5))
    return f"rgba({red}, {green}, {blue}, {alpha})"
