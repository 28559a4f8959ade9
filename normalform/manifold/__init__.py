"""Series and center manifold: sparse truncated series, Taylor jets of f, the parameter-dependent center manifold."""

from . import _series, _jets, _center_manifold
from ._series import *  # noqa: F401,F403
from ._jets import *  # noqa: F401,F403
from ._center_manifold import *  # noqa: F401,F403

# The contract is this list; the series and jet arithmetic (Field, FloatField, DomainField, SeriesRing,
# Series, JetRing, Jet, expand, NotExact, ParameterNotPolynomial) stays importable from ._series and ._jets.
__all__ = ["CenterManifold", "center_manifold", "CERTIFICATE_ORDER_TOL", "SUPPORTED_FUNCTIONS",
           "unsupported_functions"]
