"""One exception hierarchy for the whole toolkit.

Every error the toolkit raises on purpose derives from :class:`NormalFormError`, so a
caller can catch them all at once; each subclass names one cause, and its message says
what to do about it.  Errors about the user's input also derive from :class:`ValueError`.
"""

from __future__ import annotations

__all__ = [
    "NormalFormError",
    "ModelError",
    "ModelFileError",
    "UnknownSymbolError",
    "ParameterError",
    "NonSmoothError",
    "HopfNotFoundError",
    "NotAHopfPointError",
    "DefectivePairError",
    "ResonanceError",
    "DegenerateError",
    "ConvergenceError",
    "DataError",
    "ControlDesignError",
    "UncontrollableError",
    "IllConditionedWarning",
]


class NormalFormError(Exception):
    """Base class of every error raised by :mod:`normalform`."""


class ModelError(NormalFormError, ValueError):
    """A model definition is inconsistent (shapes, names, singular mass matrix, ...)."""


class ModelFileError(ModelError):
    """A model file cannot be read: bad syntax, missing keys, unparsable expressions."""


class UnknownSymbolError(ModelError):
    """An expression uses a symbol that is neither a state nor a parameter of the model."""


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


class DataError(NormalFormError, ValueError):
    """Measured data are unusable as given (NaNs, too short, inconsistent units or sampling)."""


class ControlDesignError(NormalFormError, ValueError):
    """A controller cannot be designed as asked (weights not definite, wrong shapes, ...)."""


class UncontrollableError(ControlDesignError):
    """A mode (Jordan block) cannot be influenced by the input."""


class IllConditionedWarning(UserWarning):
    """A computation is ill-conditioned (e.g. eigenvectors near a defective eigenvalue)."""


# ---------------------------------------------------------------------- identification (issue 13)
class FlutterSpeedMismatchError(DataError):
    """Measured unstable LCOs lie at or above the model's flutter speed: the model cannot produce them
    (calibrate the flutter speed, e.g. ``identify run --calibration aero-factor``)."""


class InfeasibleStartError(ConvergenceError):
    """No start of a fit (multi-start or homotopy) gives a computable prediction of the data."""


__all__ += ["FlutterSpeedMismatchError", "InfeasibleStartError"]
