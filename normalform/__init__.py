"""normalform: exact, verified Hopf normal forms and fast numeric kernels.

Convention (used everywhere): x' = f(x, mu), A = f_x at the Hopf point with eigenvalues
+-i omega, omega > 0; A q = i omega q, A^T p = -i omega p, <q, q> = 1, <p, q> = 1 with
<a, b> = conj(a).b; c1 and l1 = Re c1 / omega as in Kuznetsov (2004).
"""

from .errors import *  # noqa: F401,F403
from .errors import __all__ as _errors_all
from .convention import CONVENTION
from .equilibria._hopf_point import DefectiveHopfPoint, EigenvalueLoci, HopfPoint, eigenvalue_loci, equilibrium, hopf_point, hopf_points, jacobian_at
from .manifold._center_manifold import CenterManifold, center_manifold
from .forms._classical import LCOPrediction, NormalForm, lyapunov_coefficients, normal_form
from .forms._invariant import InvariantCoefficients, invariant_coefficients
from .model._system import HopfSpec, System, load_model
from .cbc._rig import CBCRig, CBCSettings, cbc_sweep, measure_xi, switch_off
from .cbc._forced import ControlUnfolding, ForcedHopf, control_unfolding, controlled_system, forced_hopf_symbolic
from .model._numeric import FormEvaluation, NumericModel, multilinear_form
from .forms._numeric import NumericLyapunov, numeric_lyapunov
from ._report import Report, build_report
from .forms._simplest import SimplestNormalForm, simplest_from_series, simplest_normal_form
from .continuation import Branch, ContinuationSettings, continue_from_hopf
from .equilibria._branch import EquilibriumBranch, EquilibriumSettings, SpecialEquilibrium, continue_equilibria

__version__ = "0.1.0"

__all__ = [
    "System",
    "HopfSpec",
    "load_model",
    "CONVENTION",
    "HopfPoint",
    "DefectiveHopfPoint",
    "EigenvalueLoci",
    "equilibrium",
    "jacobian_at",
    "eigenvalue_loci",
    "hopf_point",
    "hopf_points",
    "Report",
    "build_report",
    "CenterManifold",
    "center_manifold",
    "NormalForm",
    "LCOPrediction",
    "normal_form",
    "lyapunov_coefficients",
    "SimplestNormalForm",
    "simplest_normal_form",
    "simplest_from_series",
    "InvariantCoefficients",
    "invariant_coefficients",
    "NumericModel",
    "NumericLyapunov",
    "FormEvaluation",
    "multilinear_form",
    "numeric_lyapunov",
    "ForcedHopf",
    "forced_hopf_symbolic",
    "controlled_system",
    "control_unfolding",
    "ControlUnfolding",
    "CBCRig",
    "CBCSettings",
    "cbc_sweep",
    "measure_xi",
    "switch_off",
    "Branch",
    "ContinuationSettings",
    "continue_from_hopf",
    "EquilibriumBranch",
    "EquilibriumSettings",
    "SpecialEquilibrium",
    "continue_equilibria",
    *_errors_all,
]
