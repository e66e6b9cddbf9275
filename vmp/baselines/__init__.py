"""Baseline movement primitives of the thesis (ch. 2): DMP, bio-inspired DMP and ProMP."""

from vmp.baselines.bio_dmp import BioDMP
from vmp.baselines.dmp import DMP, DmpState, DynamicalPrimitive, Rollout
from vmp.baselines.promp import ProMP
from vmp.lwr import DmpBasis, IncrementalLWR

__all__ = [
    "DMP",
    "BioDMP",
    "DmpBasis",
    "DmpState",
    "DynamicalPrimitive",
    "IncrementalLWR",
    "ProMP",
    "Rollout",
]
