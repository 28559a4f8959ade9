"""Equilibria and Hopf points: Newton on f, eigenvalue loci, Hopf detection and refinement, continuation of equilibrium branches."""

from ._hopf_point import (ImaginaryPair, HopfPoint, DefectiveHopfPoint, parameter_vector, equilibrium, jacobian_at,
                          refine_hopf)
from ._search import EigenvalueLoci, eigenvalue_loci, hopf_points, hopf_point
from ._validity import VALIDITY_DISTANCE, validity_warnings
from ._branch import EquilibriumSettings, EquilibriumBranch, SpecialEquilibrium, SPECIAL_TYPES, continue_equilibria

__all__ = [
    "EigenvalueLoci",
    "ImaginaryPair",
    "HopfPoint",
    "DefectiveHopfPoint",
    "parameter_vector",
    "equilibrium",
    "jacobian_at",
    "eigenvalue_loci",
    "hopf_points",
    "hopf_point",
    "refine_hopf",
    "EquilibriumSettings",
    "EquilibriumBranch",
    "SpecialEquilibrium",
    "SPECIAL_TYPES",
    "continue_equilibria",
    "VALIDITY_DISTANCE",
    "validity_warnings",
]
