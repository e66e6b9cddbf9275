"""Names of the generalizer kinds, for loading a saved model by its ``kind``."""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING

from vmp.exceptions import SerializationError

if TYPE_CHECKING:
    from vmp.generalize.base import Generalizer

# kind -> "module:Class"; modules are imported on demand (torch only when an MDN is loaded).
KINDS: dict[str, str] = {
    "kernel_regression": "vmp.generalize.regression:KernelRegression",
    "lwr": "vmp.generalize.regression:LocallyWeightedRegression",
    "gpr": "vmp.generalize.regression:GaussianProcess",
    "svr": "vmp.generalize.regression:SupportVectorRegression",
    "moe": "vmp.generalize.moe:MixtureOfExperts",
    "mdn": "vmp.generalize.mdn:MDN",
    "nearest": "vmp.generalize.reference:NearestDemonstration",
    "zero_weights": "vmp.generalize.reference:ZeroWeights",
}


def generalizer_class(kind: object) -> type[Generalizer]:
    """The class registered for ``kind``."""
    if not isinstance(kind, str) or kind not in KINDS:
        raise SerializationError(f"unknown generalizer kind {kind!r}; known kinds: {sorted(KINDS)}")
    module_name, class_name = KINDS[kind].split(":")
    model_class: type[Generalizer] = getattr(import_module(module_name), class_name)
    return model_class
