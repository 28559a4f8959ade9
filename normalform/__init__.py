"""normalform: exact, verified Hopf normal forms and fast numeric kernels.

Convention (used everywhere): x' = f(x, mu), A = f_x at the Hopf point with eigenvalues
+-i omega, omega > 0; A q = i omega q, A^T p = -i omega p, <q, q> = 1, <p, q> = 1 with
<a, b> = conj(a).b; c1 and l1 = Re c1 / omega as in Kuznetsov (2004).

The pipeline's names are here; every other name lives in its subpackage (``normalform.cbc``,
``normalform.errors``, ...).  ``import normalform`` is cheap: the names are resolved on first
use (PEP 562), so neither SymPy nor SciPy is imported until a computation needs them.
"""

import importlib
import sys

__version__ = "0.1.0"

#: public name -> the module that defines it (imported on first access)
_PUBLIC = {
    **dict.fromkeys(["System", "HopfSpec", "load_model"], "normalform.model"),
    "CONVENTION": "normalform.convention",
    **dict.fromkeys(["HopfPoint", "DefectiveHopfPoint", "EigenvalueLoci", "equilibrium", "jacobian_at",
                     "eigenvalue_loci", "hopf_point", "hopf_points", "continue_equilibria", "EquilibriumBranch"],
                    "normalform.equilibria"),
    **dict.fromkeys(["CenterManifold", "center_manifold"], "normalform.manifold"),
    **dict.fromkeys(["NormalForm", "LCOPrediction", "normal_form", "lyapunov_coefficients", "SimplestNormalForm",
                     "simplest_normal_form", "InvariantCoefficients", "invariant_coefficients", "NumericLyapunov",
                     "numeric_lyapunov"], "normalform.forms"),
    **dict.fromkeys(["Branch", "continue_from_hopf"], "normalform.continuation"),
    **dict.fromkeys(["Report", "build_report"], "normalform._report"),
    "NormalFormError": "normalform.errors",
}
_SUBPACKAGES = ("errors", "config", "progress", "model", "equilibria", "manifold", "forms", "continuation", "cbc", "identify", "control",
                "sweep", "datasets", "reporting", "plotting")

__all__ = [*_PUBLIC, *_SUBPACKAGES]


def _lazy_namespace(package: str, names: dict[str, str]):
    """``__getattr__`` and ``__dir__`` (PEP 562) of a package whose ``names`` (name -> defining module,
    or the subpackage itself) are imported on first use and then kept in the package."""

    def __getattr__(name: str):
        if name not in names:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        module = importlib.import_module(names[name])
        value = module if module.__name__ == f"{package}.{name}" else getattr(module, name)
        setattr(sys.modules[package], name, value)  # resolved once
        return value

    def __dir__():
        return sorted(set(vars(sys.modules[package])) | set(names))

    return __getattr__, __dir__


__getattr__, __dir__ = _lazy_namespace(__name__, {**_PUBLIC, **{s: f"{__name__}.{s}" for s in _SUBPACKAGES}})
