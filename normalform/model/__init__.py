"""Model statement and compilation: the System, its TOML/Python model files, the safe expression parser, and the compiled numeric kernels."""

from ._system import System, HopfSpec, MechanicalForm, load_model, TIME
from ._expressions import parse_expression, parse_number, parse_name, parse_assignment, names_in, latex_of, FUNCTIONS, CONSTANTS, LIMITS
from ._kernels import compile_expressions, numeric_constants, Kernel, SparseTensor, SystemKernels, system_kernels
from ._numeric import NumericModel, FormEvaluation, multilinear_form

__all__ = [
    "System",
    "HopfSpec",
    "MechanicalForm",
    "load_model",
    "TIME",
    "parse_expression",
    "parse_number",
    "parse_name",
    "parse_assignment",
    "names_in",
    "latex_of",
    "FUNCTIONS",
    "CONSTANTS",
    "LIMITS",
    "compile_expressions",
    "numeric_constants",
    "Kernel",
    "SparseTensor",
    "SystemKernels",
    "system_kernels",
    "NumericModel",
    "FormEvaluation",
    "multilinear_form",
]
