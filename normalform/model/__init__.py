"""Model statement and compilation: the System, its TOML/Python model files, the safe expression parser, and the compiled numeric kernels."""

from . import _system, _expressions, _kernels, _numeric
from ._system import *  # noqa: F401,F403
from ._expressions import *  # noqa: F401,F403
from ._kernels import *  # noqa: F401,F403
from ._numeric import *  # noqa: F401,F403

# The contract is this list (the user-facing API); the helpers of the private modules
# (parse_number, parse_name, names_in, numeric_constants, SparseTensor, TIME) stay importable from them.
__all__ = [
    "System", "HopfSpec", "MechanicalForm", "load_model",
    "parse_expression", "parse_assignment", "latex_of", "FUNCTIONS", "CONSTANTS", "LIMITS",
    "compile_expressions", "Kernel", "SystemKernels", "system_kernels",
    "NumericModel", "FormEvaluation", "multilinear_form",
]
