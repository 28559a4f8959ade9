"""Equilibria and Hopf points: Newton on f, eigenvalue loci, Hopf detection and refinement, continuation of equilibrium branches."""

from . import _hopf_point, _search, _validity, _branch
from ._hopf_point import *  # noqa: F401,F403
from ._search import *  # noqa: F401,F403
from ._validity import *  # noqa: F401,F403
from ._branch import *  # noqa: F401,F403

# The contract is this list; ImaginaryPair (the base of the Hopf-point classes) and parameter_vector
# stay importable from ._hopf_point.
__all__ = [
    "HopfPoint", "DefectiveHopfPoint", "equilibrium", "jacobian_at", "refine_hopf",
    "EigenvalueLoci", "eigenvalue_loci", "hopf_points", "hopf_point",
    "VALIDITY_DISTANCE", "validity_warnings",
    "EquilibriumSettings", "EquilibriumBranch", "SpecialEquilibrium", "SPECIAL_TYPES", "continue_equilibria",
]
