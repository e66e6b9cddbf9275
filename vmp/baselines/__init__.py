"""Baseline movement primitives of the thesis (ch. 2): DMP, bio-inspired DMP and ProMP."""

from vmp.baselines.bio_dmp import BioDMP
from vmp.baselines.dmp import DMP, DmpBasis, DmpState, DynamicalPrimitive, IncrementalLWR, Rollout
from vmp.baselines.promp import ProMP

__all__ = ["DMP", "BioDMP", "DmpBasis", "DmpState", "DynamicalPrimitive", "IncrementalLWR", "ProMP", "Rollout"]
