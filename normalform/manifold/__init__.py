"""Series and center manifold: sparse truncated series, Taylor jets of f, the parameter-dependent center manifold."""

from ._series import Field, FloatField, DomainField, SeriesRing, Series
from ._jets import JetRing, Jet, expand, SUPPORTED_FUNCTIONS, unsupported_functions, NotExact, ParameterNotPolynomial
from ._center_manifold import CenterManifold, center_manifold, CERTIFICATE_ORDER_TOL

__all__ = [
    "Field",
    "FloatField",
    "DomainField",
    "SeriesRing",
    "Series",
    "JetRing",
    "Jet",
    "expand",
    "SUPPORTED_FUNCTIONS",
    "unsupported_functions",
    "NotExact",
    "ParameterNotPolynomial",
    "CenterManifold",
    "center_manifold",
    "CERTIFICATE_ORDER_TOL",
]
