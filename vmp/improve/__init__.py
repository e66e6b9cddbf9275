"""Black-box policy improvement of MP weights (thesis sec. 6.2.2): CMA-ES and PI^BB.

Needs the ``cma`` package (the ``learn`` extra).
"""

from vmp.improve.cmaes import CMAES
from vmp.improve.pibb import PIBB, pibb_weights
from vmp.improve.runner import METHODS, START_SPREAD, improve, make_search
from vmp.improve.search import Improvement, Search, Update, improve_all

__all__ = [
    "CMAES",
    "METHODS",
    "PIBB",
    "START_SPREAD",
    "Improvement",
    "Search",
    "Update",
    "improve",
    "improve_all",
    "make_search",
    "pibb_weights",
]
