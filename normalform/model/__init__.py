"""Model statement and compilation: the System, its TOML/Python model files, the safe expression parser, and the compiled numeric kernels."""

from . import _system, _expressions, _kernels, _numeric
from ._system import *  # noqa: F401,F403
from ._expressions import *  # noqa: F401,F403
from ._kernels import *  # noqa: F401,F403
from ._numeric import *  # noqa: F401,F403

__all__ = [*_system.__all__, *_expressions.__all__, *_kernels.__all__, *_numeric.__all__]
