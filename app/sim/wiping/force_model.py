"""The force predictive model of the wiping hand (eq. 5.12) and its abnormal-score detector:
training on a run's velocity -> force windows, calibration on normal wiping, and the normal
force a model predicts along a run.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from app.sim.wiping.records import WipingLog
from vmp.control import AbnormalScore
from vmp.control.predictive import ForcePredictiveModel, PredictiveMixture
from vmp.exceptions import ConfigError

#: A force predictive model or a mixture of them.
Predictor = ForcePredictiveModel | PredictiveMixture


def fit_force_model(
    log: WipingLog,
    window: int = 16,
    seed: int = 0,
    *,
    hidden: int = 16,
    n_components: int = 2,
    n_steps: int = 300,
    batch_size: int | None = 128,
) -> ForcePredictiveModel:
    """A force predictive model (Bi-GRU MDN, eq. 5.12) trained on a run's velocity -> force windows.

    Args:
        log: The run (normal wiping, or a failed recovery).
        window: L [samples].
        seed: Seed of the network's initial weights and batches.
        hidden, n_components, n_steps, batch_size: As in
            :class:`~vmp.control.predictive.ForcePredictiveModel`.
    """
    model = ForcePredictiveModel(
        window,
        3,
        3,
        hidden=hidden,
        n_components=n_components,
        n_steps=n_steps,
        batch_size=batch_size,
        seed=seed,
    )
    return model.fit(*log.windows(window))


def detector_from_normal(
    scores: npt.ArrayLike, dt: float, horizon: float = 1.0, tolerance: float = 0.5, percentile: float = 1.0
) -> AbnormalScore:
    """An abnormal-score detector calibrated on the scores of normal wiping (held-out windows).

    Rule (ours; the thesis gives no numbers): each score is clipped from below at the
    ``percentile``-th percentile of the normal scores (the floor), so every window below it
    counts as equally abnormal, (mean - floor) dt per step. The threshold lies below the lowest
    normal A over the horizon by ``tolerance`` (mean - floor): abnormal windows adding up to less
    than about ``tolerance`` seconds within a horizon do not alarm, more do (the thesis: the
    integral "avoids the reaction to short disturbances or noisy force sensor measurement").

    Args:
        scores: (n,) scores of normal wiping at the control step ``dt``; n dt >= horizon.
        dt: Control step [s].
        horizon: Integration horizon T [s].
        tolerance: Tolerated abnormal time per horizon [s], in (0, horizon).
        percentile: Percentile of the normal scores taken as the floor, in (0, 50).
    """
    values = np.asarray(scores, dtype=float)
    if not 0.0 < tolerance < horizon:
        raise ConfigError(f"tolerance must lie in (0, horizon={horizon}), got {tolerance!r}")
    if not 0.0 < percentile < 50.0:
        raise ConfigError(f"percentile must lie in (0, 50), got {percentile!r}")
    floor = float(np.percentile(values, percentile))
    normal = AbnormalScore.from_normal(values, dt, horizon, 0.0, floor)
    return AbnormalScore(normal.threshold - tolerance * (float(values.mean()) - floor), horizon, floor)


def predicted_normal_force(model: ForcePredictiveModel, log: WipingLog) -> tuple[np.ndarray, np.ndarray]:
    """(n,) mean and (n,) std [N] of the normal force the model predicts at each step of ``log``.

    For step i >= L - 1 the prediction is the last sample of the window ending at i (the
    model's K components moment-matched); the first L - 1 steps are nan.
    """
    velocities, _ = log.windows(model.window)
    mean, std = last_normal_force(model, velocities)
    pad = np.full(model.window - 1, np.nan)
    return np.concatenate([pad, mean]), np.concatenate([pad, std])


def last_normal_force(
    model: ForcePredictiveModel, velocity_windows: npt.ArrayLike
) -> tuple[np.ndarray, np.ndarray]:
    """(m,) mean and (m,) std [N] of the normal force (board z) the model predicts at the last
    sample of each of the (m, L, 3) velocity windows (its K components moment-matched)."""
    mixture = model.predict(velocity_windows)
    m, k = mixture.means.shape[:2]
    means = mixture.means.reshape(m, k, model.window, 3)[:, :, -1, 2]
    variances = mixture.variances.reshape(m, k, model.window, 3)[:, :, -1, 2]
    weights = mixture.weights
    mean = np.sum(weights * means, axis=1)
    variance = np.sum(weights * (variances + means**2), axis=1) - mean**2
    return mean, np.sqrt(np.clip(variance, 0.0, None))
