"""Force predictive models: a Bi-GRU mixture density network over force windows (sec. 5.2.2).

Velocities and forces in the tool's local frame are kept in a queue; the last L velocities
v (L, d_in) go into a bidirectional GRU, which outputs a Gaussian mixture over the L-step force
window F (L, d_out) seen over the same steps (fig. 5.11 left):

    p(F | v) = sum_k pi_k(v) N(vec F; mu_k(v), diag Sigma_k(v)),   trained by the NLL of eq. 5.12.

As eq. 5.12 writes it, one mixture covers the whole window: the mixing coefficients pi_k(v)
come from the GRU's final forward and backward states (softmax over K), while the means and
the diagonal variances of each component are read from the GRU's output at every step
("outputs a sequence of the force values"), stacked time-major into L * d_out numbers. The
variances are the exponential of a clipped output, as in :mod:`vmp.generalize.mdn_network`.

Velocities and forces are z-scored per dimension inside the network; every log-probability is
returned in the original units (a log density in [N]^-(L d_out) for forces in [N]), so the
densities of different models can be added. The **score** of a window is log p(F | v).
:class:`PredictiveMixture` is the thesis's mixture of experts: the probabilities of all models
are summed (the sum rule) and the score is the logarithm of the sum. The abnormal score (the
score's integral) is :class:`vmp.control.AbnormalScore`.

Example:
    >>> v_win, f_win = sliding_windows(velocities, 20), sliding_windows(forces, 20)
    >>> model = ForcePredictiveModel(20, 3, 3, n_steps=800).fit(v_win, f_win)
    >>> detector.update(model.score(v_win[-1], f_win[-1]), dt)
"""

from __future__ import annotations

import json
import math
import pickle
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import torch
from numpy.lib.stride_tricks import sliding_window_view
from torch import nn

from vmp._validate import count, finite_array, positive
from vmp.exceptions import ConfigError, NotFittedError, SerializationError, ShapeError
from vmp.generalize.base import Mixture
from vmp.generalize.mdn_costs import component_log_densities, negative_log_likelihood
from vmp.generalize.mdn_network import MixtureParameters

_KIND = "force_predictive_model"
_MIXTURE_KIND = "predictive_mixture"
_VERSION = 1


def sliding_windows(series: npt.ArrayLike, window: int) -> np.ndarray:
    """(n - L + 1, L, d) windows of L consecutive samples of an (n, d) or (n,) time series."""
    array = finite_array("series", series)
    array = array[:, None] if array.ndim == 1 else array
    length = count("window", window)
    if array.ndim != 2 or array.shape[0] < length:
        raise ShapeError(f"series must have shape (n, d) with n >= window={length}, got {array.shape}")
    return np.ascontiguousarray(sliding_window_view(array, length, axis=0).transpose(0, 2, 1))


class _BiGruMixture(nn.Module):
    """Bi-GRU over (m, L, d_in) standardised velocities -> mixture over (m, L * d_out) forces."""

    v_mean: torch.Tensor  # (d_in,) standardised v = (v - v_mean) / v_scale
    v_scale: torch.Tensor
    f_mean: torch.Tensor  # (d_out,) standardised F = (F - f_mean) / f_scale
    f_scale: torch.Tensor

    def __init__(self, n_inputs: int, n_outputs: int, hidden: int, n_layers: int, n_components: int) -> None:
        super().__init__()
        self.n_components, self.n_outputs = n_components, n_outputs
        self.gru = nn.GRU(n_inputs, hidden, num_layers=n_layers, batch_first=True, bidirectional=True)
        self.mixing = nn.Linear(2 * hidden, n_components)
        self.mean = nn.Linear(2 * hidden, n_components * n_outputs)
        self.log_variance = nn.Linear(2 * hidden, n_components * n_outputs)
        for name, size in (("v_mean", n_inputs), ("f_mean", n_outputs)):
            self.register_buffer(name, torch.zeros(size))
        for name, size in (("v_scale", n_inputs), ("f_scale", n_outputs)):
            self.register_buffer(name, torch.ones(size))

    def forward(self, v: torch.Tensor, low: float, high: float) -> MixtureParameters:
        outputs, final = self.gru(v)  # (m, L, 2H), (2 n_layers, m, H)
        last = torch.cat([final[-2], final[-1]], dim=1)  # last layer, forward and backward
        m, length = v.shape[0], v.shape[1]

        def per_step(head: nn.Linear) -> torch.Tensor:  # (m, L, 2H) -> (m, K, L * d_out)
            values = head(outputs).reshape(m, length, self.n_components, self.n_outputs)
            return values.permute(0, 2, 1, 3).reshape(m, self.n_components, length * self.n_outputs)

        log_variances = torch.clamp(per_step(self.log_variance), low, high)
        return MixtureParameters(
            torch.log_softmax(self.mixing(last), dim=1), per_step(self.mean), log_variances
        )


class ForcePredictiveModel:
    """One force predictive model p(F | v) over windows of L steps (eq. 5.12).

    Args:
        window: Window length L >= 1 [samples].
        n_inputs: Velocity dimensions d_in (3 translational, or 6 with the rotational ones).
        n_outputs: Force dimensions d_out (3 forces, or 6 with the torques).
        hidden: GRU units per direction.
        n_layers: Stacked Bi-GRU layers.
        n_components: Mixture components K.
        learning_rate: Adam step size.
        n_steps: Training steps (each over one batch).
        batch_size: Windows per step; None for full-batch training.
        log_variance_range: (low, high) clip of the log variances in standardised units.
        seed: Seed of the initial weights and of the batch order (training runs on the CPU).
    """

    def __init__(
        self,
        window: int,
        n_inputs: int,
        n_outputs: int,
        *,
        hidden: int = 32,
        n_layers: int = 1,
        n_components: int = 3,
        learning_rate: float = 3e-3,
        n_steps: int = 500,
        batch_size: int | None = None,
        log_variance_range: tuple[float, float] = (-10.0, 4.0),
        seed: int = 0,
    ) -> None:
        self.window = count("window", window)
        self.n_inputs, self.n_outputs = count("n_inputs", n_inputs), count("n_outputs", n_outputs)
        self.hidden, self.n_layers = count("hidden", hidden), count("n_layers", n_layers)
        self.n_components, self.n_steps = count("n_components", n_components), count("n_steps", n_steps)
        self.batch_size = None if batch_size is None else count("batch_size", batch_size)
        self.learning_rate = positive("learning_rate", learning_rate)
        self.seed = count("seed", seed, minimum=0)
        low, high = (float(v) for v in log_variance_range)
        if not (math.isfinite(low) and math.isfinite(high) and low < high):
            raise ConfigError(
                f"log_variance_range must be finite (low, high), low < high, got {log_variance_range!r}"
            )
        self.log_variance_range = (low, high)
        #: Training NLL per window (standardised units), one value per step.
        self.history: list[float] = []
        self._network: _BiGruMixture | None = None

    # ---------------------------------------------------------------- training
    def fit(self, velocity_windows: npt.ArrayLike, force_windows: npt.ArrayLike) -> ForcePredictiveModel:
        """Train on m windows by minimising eq. 5.12 with Adam; returns self.

        Args:
            velocity_windows: (m, L, d_in) velocity windows, e.g. from :func:`sliding_windows`.
            force_windows: (m, L, d_out) the force windows observed over the same steps.
        """
        v, f = self._check(velocity_windows, force_windows)
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(self.seed)
            network = self._build()
            flat_v, flat_f = v.reshape(-1, self.n_inputs), f.reshape(-1, self.n_outputs)
            for name, values in (("v", flat_v), ("f", flat_f)):
                std = values.std(axis=0)
                getattr(network, f"{name}_mean").copy_(_tensor(values.mean(axis=0)))
                getattr(network, f"{name}_scale").copy_(_tensor(np.where(std > 1e-12, std, 1.0)))
            v_s, f_s = self._encode(network, v, f)
            optimizer = torch.optim.Adam(network.parameters(), lr=self.learning_rate)
            batch = v_s.shape[0] if self.batch_size is None else min(self.batch_size, v_s.shape[0])
            order = torch.randperm(v_s.shape[0])
            history, start = [], 0
            for _ in range(self.n_steps):
                if start + batch > v_s.shape[0]:
                    order, start = torch.randperm(v_s.shape[0]), 0
                rows = order[start : start + batch]
                start += batch
                loss = negative_log_likelihood(network(v_s[rows], *self.log_variance_range), f_s[rows])
                optimizer.zero_grad()
                loss.backward()
                optimizer.step()
                history.append(float(loss.detach()))
        self._network, self.history = network.eval(), history
        return self

    # ---------------------------------------------------------------- queries
    def log_prob(self, velocity_windows: npt.ArrayLike, force_windows: npt.ArrayLike) -> np.ndarray:
        """(m,) log p(F_i | v_i) of (m, L, d_out) force windows given (m, L, d_in) velocity windows."""
        network = self._fitted()
        v, f = self._check(velocity_windows, force_windows)
        v_s, f_s = self._encode(network, v, f)
        with torch.inference_mode():
            params = network(v_s, *self.log_variance_range)
            joint = params.log_weights + component_log_densities(params, f_s)  # (m, K)
            log_jacobian = self.window * torch.log(network.f_scale).sum()
            return (torch.logsumexp(joint, dim=1) - log_jacobian).double().numpy()

    def score(self, velocities: npt.ArrayLike, forces: npt.ArrayLike) -> float:
        """The score log p(F | v) of one window: velocities (L, d_in), forces (L, d_out)."""
        return float(self.log_prob(_one("velocities", velocities), _one("forces", forces))[0])

    def predict(self, velocity_windows: npt.ArrayLike) -> Mixture:
        """The force mixtures for (m, L, d_in) velocity windows, in the units of the forces.

        Means and variances are (m, K, L * d_out), time-major: reshape to (m, K, L, d_out).
        """
        network = self._fitted()
        v = self._check(velocity_windows)[0]
        with torch.inference_mode():
            params = network(self._encode(network, v)[0], *self.log_variance_range)
            scale = network.f_scale.repeat(self.window)  # (L * d_out,) time-major like the means
            means = params.means * scale + network.f_mean.repeat(self.window)
            variances = torch.exp(params.log_variances) * scale**2
            weights = torch.exp(params.log_weights)
        return Mixture(*(t.double().numpy() for t in (weights, means, variances)))

    # ---------------------------------------------------------------- persistence
    def config(self) -> dict[str, Any]:
        """The constructor's arguments as a JSON-compatible dict."""
        return {
            "window": self.window,
            "n_inputs": self.n_inputs,
            "n_outputs": self.n_outputs,
            "hidden": self.hidden,
            "n_layers": self.n_layers,
            "n_components": self.n_components,
            "learning_rate": self.learning_rate,
            "n_steps": self.n_steps,
            "batch_size": self.batch_size,
            "log_variance_range": list(self.log_variance_range),
            "seed": self.seed,
        }

    def save(self, directory: str | Path) -> None:
        """Write config.json and network.pt (a state dict, no pickled objects) to ``directory``."""
        network = self._fitted()
        path = Path(directory)
        path.mkdir(parents=True, exist_ok=True)
        (path / "config.json").write_text(json.dumps({"kind": _KIND, "version": _VERSION, **self.config()}))
        torch.save(network.state_dict(), path / "network.pt")

    @classmethod
    def load(cls, directory: str | Path) -> ForcePredictiveModel:
        """Read a model written by :meth:`save` (tensors loaded with ``weights_only=True``)."""
        path = Path(directory)
        config = _read_config(path, _KIND)
        try:
            options = {key: value for key, value in config.items() if key not in ("kind", "version")}
            options["log_variance_range"] = tuple(options["log_variance_range"])
            model = cls(**options)
            network = model._build()
            network.load_state_dict(torch.load(path / "network.pt", map_location="cpu", weights_only=True))
        except (OSError, RuntimeError, KeyError, TypeError, pickle.UnpicklingError) as error:
            raise SerializationError(f"cannot read the force predictive model in {path}: {error}") from error
        model._network = network.eval()
        return model

    # ---------------------------------------------------------------- helpers
    def _build(self) -> _BiGruMixture:
        return _BiGruMixture(self.n_inputs, self.n_outputs, self.hidden, self.n_layers, self.n_components)

    def _fitted(self) -> _BiGruMixture:
        if self._network is None:
            raise NotFittedError("ForcePredictiveModel must be fitted before it is queried or saved")
        return self._network

    def _check(
        self, velocity_windows: npt.ArrayLike, force_windows: npt.ArrayLike | None = None
    ) -> list[np.ndarray]:
        """Validated (m, L, d_in) velocity and (m, L, d_out) force windows with the same m."""
        arrays = [_windows("velocity_windows", velocity_windows, self.window, self.n_inputs)]
        if force_windows is not None:
            arrays.append(_windows("force_windows", force_windows, self.window, self.n_outputs))
            if arrays[1].shape[0] != arrays[0].shape[0]:
                raise ShapeError(
                    f"force_windows must hold as many windows as velocity_windows ({arrays[0].shape[0]}), "
                    f"got {arrays[1].shape[0]}"
                )
        return arrays

    def _encode(
        self, network: _BiGruMixture, v: np.ndarray, f: np.ndarray | None = None
    ) -> list[torch.Tensor]:
        """Standardised (m, L, d_in) velocities and, if given, (m, L * d_out) flattened forces."""
        encoded = [(_tensor(v) - network.v_mean) / network.v_scale]
        if f is not None:
            encoded.append(((_tensor(f) - network.f_mean) / network.f_scale).reshape(f.shape[0], -1))
        return encoded


class PredictiveMixture:
    """Mixture of experts of force predictive models: the probabilities are summed (sec. 5.2.2).

    The score of a window is log sum_j p_j(F | v), the sum rule applied to the models' outputs
    as the thesis states it (no 1 / n_models: with n equal priors the score would only shift by
    the constant log n). A new model is added after a failed recovery, trained on the velocity and
    force windows recorded then (step 3 of "Learning Multiple Force Predictive Models").

    Args:
        models: The initial models; all must share L, d_in and d_out.
    """

    def __init__(self, models: Iterable[ForcePredictiveModel] = ()) -> None:
        self.models: list[ForcePredictiveModel] = []
        for model in models:
            self.add(model)

    def add(self, model: ForcePredictiveModel) -> None:
        """Append a fitted model with the same window and dimensions as the others."""
        model._fitted()
        if self.models:
            first = self.models[0]
            shape, expected = (
                (model.window, model.n_inputs, model.n_outputs),
                (first.window, first.n_inputs, first.n_outputs),
            )
            if shape != expected:
                raise ConfigError(
                    f"a model must have (window, n_inputs, n_outputs) = {expected}, got {shape}"
                )
        self.models.append(model)

    def log_prob(self, velocity_windows: npt.ArrayLike, force_windows: npt.ArrayLike) -> np.ndarray:
        """(m,) log sum_j p_j(F_i | v_i) over the models; arrays as in ForcePredictiveModel.log_prob."""
        if not self.models:
            raise NotFittedError("PredictiveMixture holds no model yet; add() one first")
        per_model = np.stack([model.log_prob(velocity_windows, force_windows) for model in self.models])
        top = per_model.max(axis=0)
        return top + np.log(np.exp(per_model - top).sum(axis=0))

    def score(self, velocities: npt.ArrayLike, forces: npt.ArrayLike) -> float:
        """The score of one window: velocities (L, d_in), forces (L, d_out)."""
        return float(self.log_prob(_one("velocities", velocities), _one("forces", forces))[0])

    def save(self, directory: str | Path) -> None:
        """Write mixture.json and one subdirectory model_<j> per model."""
        path = Path(directory)
        path.mkdir(parents=True, exist_ok=True)
        for j, model in enumerate(self.models):
            model.save(path / f"model_{j}")
        config = {"kind": _MIXTURE_KIND, "version": _VERSION, "n_models": len(self.models)}
        (path / "config.json").write_text(json.dumps(config))

    @classmethod
    def load(cls, directory: str | Path) -> PredictiveMixture:
        """Read a mixture written by :meth:`save`."""
        path = Path(directory)
        n_models = _read_config(path, _MIXTURE_KIND).get("n_models")
        if not isinstance(n_models, int) or n_models < 0:
            raise SerializationError(f"{path / 'config.json'} must give n_models >= 0, got {n_models!r}")
        return cls(ForcePredictiveModel.load(path / f"model_{j}") for j in range(n_models))


def _tensor(array: np.ndarray) -> torch.Tensor:
    return torch.as_tensor(array, dtype=torch.float32)


def _windows(name: str, value: npt.ArrayLike, window: int, n_dims: int) -> np.ndarray:
    array = finite_array(name, value)
    if array.ndim != 3 or array.shape[0] < 1 or array.shape[1:] != (window, n_dims):
        raise ShapeError(f"{name} must have shape (m, {window}, {n_dims}) with m >= 1, got {array.shape}")
    return array


def _one(name: str, value: npt.ArrayLike) -> np.ndarray:
    """A single (L, d) window as a batch of one (1, L, d)."""
    array = finite_array(name, value)
    if array.ndim != 2:
        raise ShapeError(f"{name} must be one window of shape (L, d), got shape {array.shape}")
    return array[None]


def _read_config(path: Path, kind: str) -> dict[str, Any]:
    try:
        config = json.loads((path / "config.json").read_text())
    except (OSError, ValueError) as error:
        raise SerializationError(f"cannot read {path / 'config.json'}: {error}") from error
    if not isinstance(config, dict) or config.get("kind") != kind:
        found = config.get("kind") if isinstance(config, dict) else config
        raise SerializationError(f"{path} holds {found!r}, not a {kind!r}")
    if config.get("version") != _VERSION:
        raise SerializationError(
            f"{path} has version {config.get('version')!r}; this reader knows {_VERSION}"
        )
    return config
