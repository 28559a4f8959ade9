"""Classical and simplest Hopf normal forms and the coefficient formulas (invariant and numeric paths, criticality, validity)."""

from ._classical import NormalForm, LCOPrediction, normal_form, lyapunov_coefficients
from ._simplest import SimplestNormalForm, SNFCore, simplest_normal_form, simplest_from_series
from ._invariant import InvariantCoefficients, invariant_coefficients
from ._numeric import NumericLyapunov, numeric_lyapunov
from ._criticality import Coefficient, Criticality, classify, DEFAULT_RTOL

__all__ = [
    "NormalForm",
    "LCOPrediction",
    "normal_form",
    "lyapunov_coefficients",
    "SimplestNormalForm",
    "SNFCore",
    "simplest_normal_form",
    "simplest_from_series",
    "InvariantCoefficients",
    "invariant_coefficients",
    "NumericLyapunov",
    "numeric_lyapunov",
    "Coefficient",
    "Criticality",
    "classify",
    "DEFAULT_RTOL",
]
