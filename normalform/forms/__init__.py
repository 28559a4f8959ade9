"""Classical and simplest Hopf normal forms and the coefficient formulas (Kuznetsov's formulas once, the invariant and numeric paths, the criticality rule)."""

from . import _classical, _simplest, _invariant, _numeric, _criticality
from ._classical import *  # noqa: F401,F403
from ._simplest import *  # noqa: F401,F403
from ._invariant import *  # noqa: F401,F403
from ._numeric import *  # noqa: F401,F403
from ._criticality import *  # noqa: F401,F403

__all__ = [*_classical.__all__, *_simplest.__all__, *_invariant.__all__, *_numeric.__all__, *_criticality.__all__]
