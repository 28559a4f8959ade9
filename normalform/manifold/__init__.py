"""Series and center manifold: sparse truncated series, Taylor jets of f, the parameter-dependent center manifold."""

from . import _series, _jets, _center_manifold
from ._series import *  # noqa: F401,F403
from ._jets import *  # noqa: F401,F403
from ._center_manifold import *  # noqa: F401,F403

__all__ = [*_series.__all__, *_jets.__all__, *_center_manifold.__all__]
