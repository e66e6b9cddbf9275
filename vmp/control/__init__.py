"""Adaptation and control in contact (thesis sec. 5.1.1 and 5.2): force coupling, adaptive stiffness.

:class:`ForceCoupling` learns the surface's normal offset c(s) of y = h + f + c(s) (eq. 5.6-5.9);
:class:`AbnormalScore` and :class:`StiffnessSchedule` are the adaptive strategy (eq. 5.10-5.11).
The force predictive models (sec. 5.2.2) need torch and live in :mod:`vmp.control.predictive`,
imported on demand.
"""

from vmp.control.coupling import ForceCoupling
from vmp.control.stiffness import AbnormalScore, Gains, Mode, StiffnessSchedule

__all__ = ["AbnormalScore", "ForceCoupling", "Gains", "Mode", "StiffnessSchedule"]
