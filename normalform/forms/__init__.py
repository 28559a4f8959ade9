"""Classical and simplest Hopf normal forms and the coefficient formulas (Kuznetsov's formulas once, the invariant and numeric paths, the criticality rule)."""

from . import _classical, _simplest, _invariant, _numeric, _criticality
from ._classical import *  # noqa: F401,F403
from ._simplest import *  # noqa: F401,F403
from ._invariant import *  # noqa: F401,F403
from ._numeric import *  # noqa: F401,F403
from ._criticality import *  # noqa: F401,F403

# The contract is this list; SNFCore and simplest_from_series stay importable from ._simplest.
__all__ = [
    "NormalForm", "LCOPrediction", "normal_form", "lyapunov_coefficients",
    "SimplestNormalForm", "simplest_normal_form",
    "InvariantCoefficients", "invariant_coefficients",
    "NumericLyapunov", "numeric_lyapunov",
    "Coefficient", "Criticality", "classify", "classify_values", "DEFAULT_RTOL",
]
