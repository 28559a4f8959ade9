"""Equilibria and Hopf points: Newton on f, eigenvalue loci, Hopf detection and refinement, continuation of equilibrium branches."""

from . import _hopf_point, _search, _validity, _branch
from ._hopf_point import *  # noqa: F401,F403
from ._search import *  # noqa: F401,F403
from ._validity import *  # noqa: F401,F403
from ._branch import *  # noqa: F401,F403

__all__ = [*_hopf_point.__all__, *_search.__all__, *_validity.__all__, *_branch.__all__]
