"""One exception hierarchy for the whole toolkit.

Every error the toolkit raises on purpose derives from :class:`NormalFormError`, so a
caller can catch them all at once; each subclass names one cause, and its message says
what to do about it.  Errors about the user's input also derive from :class:`ValueError`
(and from :class:`TypeError` or :class:`KeyError` where Python would raise those).

The command line (:mod:`normalform.cli`) prints every :class:`NormalFormError` as one line
``normalform: error: ...`` and exits with status 2; :class:`InternalError` (a failed
consistency check of the toolkit itself) and any other exception exit with status 1 and a
hint to rerun with ``--debug`` for the traceback.
"""

from __future__ import annotations

__all__ = [
    "NormalFormError",
    "ModelError",
    "ModelFileError",
    "UnknownSymbolError",
    "UnknownNameError",
    "ParameterError",
    "NonSmoothError",
    "HopfNotFoundError",
    "NotAHopfPointError",
    "DefectivePairError",
    "ResonanceError",
    "DegenerateError",
    "ConvergenceError",
    "ContinuationError",
    "BranchLeftBracketError",
    "MaxStepsError",
    "OptionError",
    "OptionTypeError",
    "OutputPathError",
    "MissingDependencyError",
    "StateError",
    "DataError",
    "IdentificationError",
    "ControlDesignError",
    "UncontrollableError",
    "InternalError",
    "IllConditionedWarning",
    "EquilibriumWarning",
    "ClusterError",
    "WrongSideError",
    "CurveError",
    "UnsupportedFunctionError",
    "ValidityWarning",
    "CrossCheckWarning",
]


class NormalFormError(Exception):
    """Base class of every error raised by :mod:`normalform`."""


class ModelError(NormalFormError, ValueError):
    """A model definition is inconsistent (shapes, names, singular mass matrix, ...)."""


class ModelFileError(ModelError):
    """A model file cannot be read: bad syntax, missing keys, unparsable expressions."""


class UnknownSymbolError(ModelError):
    """An expression uses a symbol that is neither a state nor a parameter of the model."""


class UnknownNameError(UnknownSymbolError, ModelFileError):
    """Text (a model file's expression, an option value) uses a name the expression language does not know."""


class ParameterError(ModelError, KeyError):
    """A parameter named by the caller is not a parameter of the model."""

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0]) if self.args else ""


class NonSmoothError(ModelError):
    """The right-hand side is not smooth at the point of expansion (Abs, sign, Piecewise, ...)."""


class HopfNotFoundError(NormalFormError):
    """No Hopf point was found where one was asked for (e.g. in a parameter bracket)."""


class NotAHopfPointError(NormalFormError):
    """The linearisation at the given point has no simple purely imaginary pair."""


class DefectivePairError(NotAHopfPointError):
    """The imaginary pair is non-semi-simple (a Jordan block): the simple-Hopf theory does not apply."""


class ResonanceError(NotAHopfPointError):
    """Another eigenvalue lies on the imaginary axis (zero, or a multiple of i*omega)."""


class DegenerateError(NormalFormError):
    """A coefficient the analysis divides by vanishes (e.g. l1 = 0: go to a higher order)."""


class ConvergenceError(NormalFormError):
    """An iterative solver (Newton, continuation, fit) did not converge."""


class ContinuationError(ConvergenceError):
    """Continuation stopped before its target; ``.branch`` holds the part computed so far.

    ``.branch.status`` says why (``"newton_failed"``, ``"left_bracket"``, ``"max_steps"``).
    """

    def __init__(self, message: str, branch=None):
        super().__init__(message)
        self.branch = branch


class BranchLeftBracketError(ContinuationError):
    """The branch left the parameter bracket before reaching the target value."""


class MaxStepsError(ContinuationError):
    """The step budget ran out before the target value was reached."""


class OptionError(NormalFormError, ValueError):
    """An option or argument has an invalid value (``order=2``, ``--samples 0``, an unknown kind)."""


class OptionTypeError(OptionError, TypeError):
    """An unknown keyword option, or an argument of the wrong type."""


class OutputPathError(OptionError):
    """An output file cannot be written (missing directory, a directory, no permission, disk full)."""


class MissingDependencyError(NormalFormError, ImportError):
    """An optional dependency is not installed; the message names the extra to install."""


class StateError(ModelError, KeyError):
    """A state named by the caller is not a state of the model."""

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0]) if self.args else ""


class DataError(NormalFormError, ValueError):
    """Measured data are unusable as given (NaNs, too short, inconsistent units or sampling)."""


class IdentificationError(DataError):
    """The model cannot explain the data as asked (e.g. LCOs measured where the model has none)."""


class ControlDesignError(NormalFormError, ValueError):
    """A controller cannot be designed as asked (weights not definite, wrong shapes, ...)."""


class UncontrollableError(ControlDesignError):
    """A mode (Jordan block) cannot be influenced by the input."""


class InternalError(NormalFormError, RuntimeError):
    """A consistency check of the toolkit itself failed: a bug, please report it (with ``--debug``)."""


class IllConditionedWarning(UserWarning):
    """A computation is ill-conditioned (e.g. eigenvectors near a defective eigenvalue)."""


class EquilibriumWarning(UserWarning):
    """The equilibrium branch folds, or is lost, inside the parameter window: results cover part of it."""


class ClusterError(NormalFormError, ConnectionError):
    """A Dask cluster cannot be reached or started (wrong scheduler address, no workers)."""


class WrongSideError(NormalFormError, ValueError):
    """The requested parameter window lies on the side of a bifurcation point where no branch is born.

    ``.branch`` holds what was computed (the start point only).
    """

    def __init__(self, message: str, branch=None):
        super().__init__(message)
        self.branch = branch


class CurveError(ConvergenceError):
    """A two-parameter curve (Hopf, fold of cycles) stopped before its target.

    ``.curve`` holds the part computed so far; ``.curve.status`` says why.
    """

    def __init__(self, message: str, curve=None):
        super().__init__(message)
        self.curve = curve


class UnsupportedFunctionError(ModelError):
    """The right-hand side uses a function the Taylor (jet) expansion cannot expand."""


class ValidityWarning(UserWarning):
    """A result holds only in a small neighbourhood (near-resonance, weakly damped modes)."""


class CrossCheckWarning(UserWarning):
    """Two independent computations of the same coefficient disagree, or a certificate failed."""


# ---------------------------------------------------------------------- identification (issue 13)
class FlutterSpeedMismatchError(DataError):
    """Measured unstable LCOs lie at or above the model's flutter speed: the model cannot produce them
    (calibrate the flutter speed, e.g. ``identify run --calibration aero-factor``)."""


class InfeasibleStartError(ConvergenceError):
    """No start of a fit (multi-start or homotopy) gives a computable prediction of the data."""


__all__ += ["FlutterSpeedMismatchError", "InfeasibleStartError"]
