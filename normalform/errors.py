"""One exception hierarchy for the whole toolkit.

Every error the toolkit raises on purpose derives from :class:`NormalFormError`, so a
caller can catch them all at once; each subclass names one cause, and its message says
what to do about it.  Errors about the user's input also derive from :class:`ValueError`
(and from :class:`TypeError` or :class:`KeyError` where Python would raise those).

The command line (:mod:`normalform.cli`) prints every :class:`NormalFormError` as one line
``normalform: error: ...`` and exits with status 2; :class:`InternalError` (a failed
consistency check of the toolkit itself) and any other exception exit with status 1 and a
hint to rerun with ``--debug`` for the traceback.

What to do about an error can be carried as data, an :class:`Advice` with one wording per
interface: ``str(error)`` shows the Python wording (keywords, functions), the command line shows
its own (flags, commands).  Nothing rewrites one interface's message into the other's terms.
"""

from __future__ import annotations

from typing import NamedTuple

__all__ = [
    "Advice",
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


class Advice(NamedTuple):
    """What to do about an error, worded for each interface that can meet it.

    The message of a :class:`NormalFormError` says what happened; its ``advice`` says what to do
    in the terms of the interface the user called: ``api`` names functions and keywords (shown by
    ``str(error)``), ``cli`` names commands and flags (shown by the command line).  Keep the facts
    in the message and only the remedy here.

    Parameters
    ----------
    api : str
        The remedy in Python terms.
    cli : str, optional
        The remedy in command-line terms; ``None`` (default) uses the ``api`` wording.

    Examples
    --------
    >>> from normalform.errors import Advice, NotAHopfPointError
    >>> exc = NotAHopfPointError("mu = 0.5 is not a Hopf point.",
    ...                          advice=Advice(api="Pass hopf=None.", cli="Leave out --hopf."))
    >>> str(exc)
    'mu = 0.5 is not a Hopf point. Pass hopf=None.'
    >>> exc.render("cli")
    'mu = 0.5 is not a Hopf point. Leave out --hopf.'
    """

    api: str
    cli: str | None = None

    def render(self, interface: str = "api") -> str:
        """The wording for ``interface`` (``"api"`` or ``"cli"``).

        Parameters
        ----------
        interface : {"api", "cli"}
            The interface the user called.

        Returns
        -------
        str
            The remedy in that interface's terms (the ``api`` wording where ``cli`` is ``None``).

        Raises
        ------
        ValueError
            For another interface name.

        Examples
        --------
        >>> from normalform.errors import Advice
        >>> Advice(api="Raise max_steps.").render("cli")
        'Raise max_steps.'
        """
        if interface not in ("api", "cli"):
            raise ValueError(f"interface must be 'api' or 'cli', got {interface!r}.")
        text = self.cli if interface == "cli" else self.api
        return self.api if text is None else text


class NormalFormError(Exception):
    """Base class of every error raised by :mod:`normalform`.

    Catch it to handle every deliberate error of the toolkit at once; each subclass names one
    cause and its message says what to do.  The command line prints it as one line
    ``normalform: error: ...`` and exits with status 2.

    Parameters
    ----------
    *args
        The message (what happened), as for any exception.
    advice : Advice, optional
        What to do, per interface; ``str(error)`` appends its ``api`` wording and
        :meth:`render` the wording of the interface asked for.  A subclass may set a class
        default.

    Examples
    --------
    >>> from normalform.errors import Advice, NormalFormError
    >>> exc = NormalFormError("the step budget ran out.", advice=Advice("Raise max_steps.", "Raise --max-steps."))
    >>> print(exc)
    the step budget ran out. Raise max_steps.
    >>> exc.advice.cli
    'Raise --max-steps.'
    """

    #: What to do, per interface (:class:`Advice`), or ``None``.
    advice: Advice | None = None

    def __init__(self, *args, advice: Advice | None = None):
        super().__init__(*args)
        if advice is not None:
            self.advice = advice

    def render(self, interface: str = "api") -> str:
        """The message with the advice worded for ``interface`` (``"api"`` or ``"cli"``).

        Parameters
        ----------
        interface : {"api", "cli"}
            The interface the user called; ``str(error)`` is ``render("api")``.

        Returns
        -------
        str
            The message, followed by the advice in that interface's terms (if any).

        Examples
        --------
        >>> from normalform.errors import Advice, OptionError
        >>> OptionError("order=2 is too low.", advice=Advice("Give order=3.", "Give --order 3.")).render("cli")
        'order=2 is too low. Give --order 3.'
        """
        # the message itself, never quoted (KeyError would quote it) nor shown as a tuple for one argument
        text = str(self.args[0]) if len(self.args) == 1 else BaseException.__str__(self)
        if self.advice is None:
            return text
        remedy = self.advice.render(interface)
        return f"{text} {remedy}" if text else remedy

    def __str__(self) -> str:
        return self.render("api")


class ModelError(NormalFormError, ValueError):
    """A model definition is inconsistent (shapes, names, singular mass matrix, ...).

    Raised when a :class:`~normalform.System` is built or used: matrices of the wrong shape, a
    name used twice, a mass matrix that cannot be inverted, a model without the form an analysis
    needs (e.g. no mechanical ``M, D, K`` for an identification).  Fix the model definition as
    the message says.
    """


class ModelFileError(ModelError):
    """A model file cannot be read: bad syntax, missing keys, unparsable expressions.

    Raised by :func:`~normalform.load_model` and the readers of identified model files; the
    message names the file and the construct.  Fix the file (or the path).
    """


class UnknownSymbolError(ModelError):
    """An expression uses a symbol that is neither a state nor a parameter of the model.

    Declare the symbol as a parameter (with a default) or correct its spelling.
    """


class UnknownNameError(UnknownSymbolError, ModelFileError):
    """Text (a model file's expression, an option value) uses a name the expression language does not know.

    Raised by the safe expression parser, which never evaluates Python; the message lists the
    names it accepts.  Use one of those, or declare the name as a parameter.
    """


class ParameterError(ModelError, KeyError):
    """A parameter named by the caller is not a parameter of the model.

    Also raised for parameter values that cannot be used (circular tied expressions, a fitted
    coefficient that is not in the model).  The message lists the model's parameters; use one of
    them.
    """


class NonSmoothError(ModelError):
    """The right-hand side is not smooth at the point of expansion (Abs, sign, Piecewise, ...).

    A Taylor expansion (center manifold, normal form) needs derivatives there.  Expand about
    another point, or replace the non-smooth term by a smooth model of it.
    """


class HopfNotFoundError(NormalFormError):
    """No Hopf point was found where one was asked for (e.g. in a parameter bracket).

    Raised by :func:`~normalform.hopf_point` and the searches built on it (the identified model's
    flutter speed, a sweep sample).  Widen or move the bracket (``--bracket LO HI``), or check
    that the model flutters at all.
    """


class NotAHopfPointError(NormalFormError):
    """The linearisation at the given point has no simple purely imaginary pair.

    Raised when a normal form, center manifold or continuation is asked for at a point that is
    not a (simple) Hopf point.  Locate the Hopf point first (:func:`~normalform.hopf_point`).
    """


class DefectivePairError(NotAHopfPointError):
    """The imaginary pair is non-semi-simple (a Jordan block): the simple-Hopf theory does not apply.

    At such a point (paper 000's airfoil at ``p_c``) use the modal analysis of
    :mod:`normalform.control` (:func:`~normalform.control.jordan_chains`) instead.
    """


class ResonanceError(NotAHopfPointError):
    """Another eigenvalue lies on the imaginary axis (zero, or a multiple of i*omega).

    The point is a higher-codimension bifurcation; the simple-Hopf normal form does not exist
    there.  Move the parameters away from the resonance.
    """


class DegenerateError(NormalFormError):
    """A coefficient the analysis divides by vanishes (e.g. l1 = 0: go to a higher order).

    Also raised when an unknown of a fit does not affect the data (a zero Jacobian column).
    Do what the message says: a higher order, another parametrisation, or other data.
    """


class ConvergenceError(NormalFormError):
    """An iterative solver (Newton, continuation, fit) did not converge.

    The message names the solver and where it stopped; give a better start, a smaller step or
    a larger budget, as it says.
    """


class ContinuationError(ConvergenceError):
    """Continuation stopped before its target; ``.branch`` holds the part computed so far.

    ``.branch.status`` says why (``"newton_failed"``, ``"left_bracket"``, ``"max_steps"``).

    Parameters
    ----------
    message : str
        What happened and what to do.
    branch : Branch, optional
        The part of the branch computed before the stop.
    advice : Advice, optional
        What to do, per interface (see :class:`NormalFormError`).
    """

    def __init__(self, message: str, branch=None, *, advice: Advice | None = None):
        super().__init__(message, advice=advice)
        self.branch = branch


class BranchLeftBracketError(ContinuationError):
    """The branch left the parameter bracket before reaching the target value.

    Widen the bracket (``window=``) or choose a target inside it; ``.branch`` holds the part
    computed.
    """


class MaxStepsError(ContinuationError):
    """The step budget ran out before the target value was reached.

    Raise ``max_steps`` or the step size; ``.branch`` holds the part computed.
    """


class OptionError(NormalFormError, ValueError):
    """An option or argument has an invalid value (``order=2``, ``--samples 0``, an unknown kind).

    Raised before any computation starts; the message names the option in the terms of the
    interface called (a keyword for Python, a flag for the command line) and the accepted values.
    """


class OptionTypeError(OptionError, TypeError):
    """An unknown keyword option, or an argument of the wrong type.

    Check the spelling of the keyword against the function's signature.
    """


class OutputPathError(OptionError):
    """An output file cannot be written (missing directory, a directory, no permission, disk full).

    Checked before the computation starts; choose a writable path.
    """


class MissingDependencyError(NormalFormError, ImportError):
    """An optional dependency is not installed; the message names the extra to install.

    For example ``pip install 'normalform[sweep]'`` for :mod:`normalform.sweep` or
    ``'normalform[plots]'`` for figures.
    """


class StateError(ModelError, KeyError):
    """A state named by the caller is not a state of the model.

    The message lists the model's states; use one of them.
    """


class DataError(NormalFormError, ValueError):
    """Measured data are unusable as given (NaNs, too short, inconsistent units or sampling).

    Raised by the readers and validators of :mod:`normalform.identify` (e.g.
    :func:`~normalform.identify.load_free_decay`, :func:`~normalform.identify.lco_measurements`)
    and by fits that need more data than given.  Clean, convert or select the data as the
    message says.
    """


class IdentificationError(DataError):
    """The model cannot explain the data as asked (e.g. LCOs measured where the model has none).

    Change the model structure or the calibration, or check the data.
    """


class ControlDesignError(NormalFormError, ValueError):
    """A controller cannot be designed as asked (weights not definite, wrong shapes, ...).

    Raised by :mod:`normalform.control` (e.g. :func:`~normalform.control.modal_lqr`, whose weights
    ``Q``, ``R`` are checked first); the message names the offending weight or matrix and what to
    change.
    """


class UncontrollableError(ControlDesignError):
    """A mode (Jordan block) cannot be influenced by the input.

    Raised by :func:`~normalform.control.modal_lqr` when an unstable or critical Jordan block
    has a zero entry of ``b1 = V^H b`` at its last chain vector (paper 000, Section 3.2), and by
    :func:`~normalform.control.first_order_correction` when a closed-loop mode cannot be
    shifted.  Move or add an actuator.
    """


class InternalError(NormalFormError, RuntimeError):
    """A consistency check of the toolkit itself failed: a bug, please report it (with ``--debug``).

    The command line exits with status 1 and asks for the traceback (``--debug``).
    """


class IllConditionedWarning(UserWarning):
    """A computation is ill-conditioned (e.g. eigenvectors near a defective eigenvalue).

    Issued by :func:`~normalform.control.jordan_chains` and the designs built on it; modal
    quantities then lose about ``2 log10(cond)`` digits.  Treat the near-defective cluster as a
    Jordan block (a larger ``tol``) or check the results' invariants.
    """


class EquilibriumWarning(UserWarning):
    """The equilibrium branch folds, or is lost, inside the parameter window: results cover part of it.

    Issued when equilibria are followed in a parameter (e.g. in a Hopf search); check the
    window, or follow the other branch from the reported point.
    """


class ClusterError(NormalFormError, ConnectionError):
    """A Dask cluster cannot be reached or started (wrong scheduler address, no workers).

    Raised by :func:`~normalform.sweep.sweep` before any work; check ``scheduler=`` (or
    ``--scheduler``), or use ``scheduler="synchronous"`` to run in this process.
    """


class WrongSideError(NormalFormError, ValueError):
    """The requested parameter window lies on the side of a bifurcation point where no branch is born.

    ``.branch`` holds what was computed (the start point only).  Continue to the other side of
    the Hopf point (or fold) instead; the default :attr:`advice` says how (``to``/``window``,
    ``--to``/``--window``).

    Parameters
    ----------
    message : str
        What happened (which side the branch goes to).
    branch : Branch, optional
        What was computed.
    advice : Advice, optional
        What to do, if not the default.
    """

    advice = Advice(api="Give a target `to` on that side, or a `window` reaching over it.",
                    cli="Give --to on that side, or --window LO HI reaching over it.")

    def __init__(self, message: str, branch=None, *, advice: Advice | None = None):
        super().__init__(message, advice=advice)
        self.branch = branch


class CurveError(ConvergenceError):
    """A two-parameter curve (Hopf, fold of cycles) stopped before its target.

    ``.curve`` holds the part computed so far; ``.curve.status`` says why.

    Parameters
    ----------
    message : str
        What happened and what to do.
    curve : object, optional
        The part of the curve computed before the stop.
    advice : Advice, optional
        What to do, per interface (see :class:`NormalFormError`).
    """

    def __init__(self, message: str, curve=None, *, advice: Advice | None = None):
        super().__init__(message, advice=advice)
        self.curve = curve


class UnsupportedFunctionError(ModelError):
    """The right-hand side uses a function the Taylor (jet) expansion cannot expand.

    Rewrite the term with supported elementary functions, or give its series.
    """


class ValidityWarning(UserWarning):
    """A result holds only in a small neighbourhood (near-resonance, weakly damped modes).

    Issued with normal forms whose range of validity is small; check the prediction against
    continuation or simulation.
    """


class CrossCheckWarning(UserWarning):
    """Two independent computations of the same coefficient disagree, or a certificate failed.

    Do not trust the coefficient; the warning says which computations disagree and by how much.
    """


# ---------------------------------------------------------------------- identification (issue 13)
class FlutterSpeedMismatchError(DataError):
    """Measured unstable LCOs lie at or above the model's flutter speed: the model cannot produce them.

    Raised by the nonlinear fits of :mod:`normalform.identify` (e.g.
    :func:`~normalform.identify.fit_lco_branch`, :func:`~normalform.identify.calibrate_flutter`
    with ``method="none"``): an unstable LCO of a subcritical Hopf point exists only below the
    flutter speed.  Calibrate the flutter speed (``identify run --calibration aero-factor``,
    ``calibration="aero-factor"``) or check the linear identification.
    """


class InfeasibleStartError(ConvergenceError):
    """No start of a fit (multi-start or homotopy) gives a computable prediction of the data.

    Raised by :func:`~normalform.identify.fit_lco_branch`; give start values (``start=``), another
    structure, or check that the data are unstable LCOs of this model.
    """


__all__ += ["FlutterSpeedMismatchError", "InfeasibleStartError"]


class IdentifiabilityWarning(UserWarning):
    """Fitted parameters are not identified by the data: their standard error exceeds their value.

    Issued by :func:`~normalform.identify.identify_run` when a nonlinear coefficient's one-sigma
    interval contains zero (or its standard error is not finite); its band, and the bands built on
    it, mean little.  Fit fewer coefficients (``structure=`` / ``--structure``), use the
    continuation forward model, or add LCO records further from the Hopf point.
    """


__all__ += ["IdentifiabilityWarning"]
