"""Continuation: periodic orbits from Hopf points, and two-parameter curves.

* One parameter: orthogonal collocation (:mod:`.collocation`), condensation of parameters
  (:mod:`.condensation`), pseudo-arclength continuation in a parameter window with step-size,
  angle control and mesh adaptation (:mod:`.arclength`), Floquet multipliers from the
  collocation blocks, detection and location of folds (LP), period doubling (PD) and
  Neimark-Sacker (NS) points, branch results with plot and CSV/JSON export (:mod:`.branch`);
  branch switching at period doubling (:mod:`.switching`).  Entry point:
  :func:`continue_from_hopf`.
* Two parameters (:mod:`.curves`): Hopf curves with Bautin, Bogdanov-Takens, zero-Hopf and
  double-Hopf points (:mod:`.hopf_curve`, :func:`continue_hopf_curve`) and curves of folds of
  cycles from a fold or a Bautin point (:mod:`.lpc`, :func:`continue_fold_of_cycles`).
"""

from ..errors import CurveError, WrongSideError
from ._arclength import ContinuationSettings, continue_from_hopf, parameter_window, resolve_hopf
from ._branch import (
    SPECIAL_KINDS,
    Branch,
    BranchLeftBracketError,
    ContinuationError,
    MaxStepsError,
    Orbit,
    SpecialPoint,
)
from ._collocation import Collocation
from ._curves import CURVE_POINT_KINDS, Curve, CurvePoint, plot_curves
from ._hopf_curve import CurveSettings, continue_hopf_curve
from ._lpc import FoldCurveSettings, continue_fold_of_cycles
from ._switching import continue_from_period_doubling

__all__ = [
    "continue_from_hopf",
    "resolve_hopf",
    "ContinuationSettings",
    "Branch",
    "Orbit",
    "SpecialPoint",
    "SPECIAL_KINDS",
    "ContinuationError",
    "BranchLeftBracketError",
    "MaxStepsError",
    "Collocation",
    "parameter_window",
    "WrongSideError",
    "continue_from_period_doubling",
    "Curve",
    "CurvePoint",
    "CURVE_POINT_KINDS",
    "plot_curves",
    "CurveSettings",
    "continue_hopf_curve",
    "FoldCurveSettings",
    "continue_fold_of_cycles",
    "CurveError",
]
