"""Continuation: periodic orbits from Hopf points, and two-parameter curves.

* One parameter: orthogonal collocation, condensation of parameters, pseudo-arclength
  continuation in a parameter window with step-size, angle control and mesh adaptation
  (:class:`ContinuationSettings`), Floquet multipliers from the collocation blocks, detection
  and location of folds (LP), period doubling (PD) and Neimark-Sacker (NS) points, branch
  results with plot and CSV/JSON export (:class:`Branch`, :class:`Orbit`,
  :class:`SpecialPoint`); branch switching at period doubling
  (:func:`continue_from_period_doubling`).  Entry point: :func:`continue_from_hopf`.
* Two parameters (:class:`Curve`, :class:`CurvePoint`, :func:`plot_curves`): Hopf curves with
  Bautin, Bogdanov-Takens, zero-Hopf and double-Hopf points (:func:`continue_hopf_curve`,
  :class:`CurveSettings`) and curves of folds of cycles from a fold or a Bautin point
  (:func:`continue_fold_of_cycles`, :class:`FoldCurveSettings`).

The modules behind these names are private; the names above (``__all__``) are the interface.
"""

from ..errors import CurveError, WrongSideError
from ._arclength import ContinuationSettings, continue_from_hopf
from ._branch import (
    Branch,
    BranchLeftBracketError,
    ContinuationError,
    MaxStepsError,
    Orbit,
    SpecialPoint,
)
from ._curves import Curve, CurvePoint, plot_curves
from ._hopf_curve import CurveSettings, continue_hopf_curve
from ._lpc import FoldCurveSettings, continue_fold_of_cycles
from ._switching import continue_from_period_doubling

__all__ = [
    "continue_from_hopf",
    "ContinuationSettings",
    "Branch",
    "Orbit",
    "SpecialPoint",
    "ContinuationError",
    "BranchLeftBracketError",
    "MaxStepsError",
    "WrongSideError",
    "continue_from_period_doubling",
    "Curve",
    "CurvePoint",
    "plot_curves",
    "CurveSettings",
    "continue_hopf_curve",
    "FoldCurveSettings",
    "continue_fold_of_cycles",
    "CurveError",
]
