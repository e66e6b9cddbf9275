"""Generalization (thesis ch. 4): from task parameters to distributions over MP weights.

Submodules are imported on demand: ``regression`` and ``moe`` need scikit-learn (and torch for
MLP experts), ``mdn`` needs torch.
"""

from vmp.generalize.base import Generalizer, Mixture
from vmp.generalize.generation import Attempt, SuccessCheck, success_by_samples, try_samples

__all__ = ["Attempt", "Generalizer", "Mixture", "SuccessCheck", "success_by_samples", "try_samples"]
