"""Where the Hopf points are: eigenvalue loci along the branch of equilibria and the crossings of the imaginary axis.

:func:`hopf_points` follows the equilibria over the bracket (:mod:`normalform.equilibria._branch`),
detects every complex pair crossing the imaginary axis and refines each crossing
(:func:`normalform.equilibria.refine_hopf`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import numpy as np

from .._frozen import FrozenResult
from ..errors import HopfNotFoundError, ModelError
from ..model._kernels import system_kernels
from ..model._system import System
from ..plotting import plot_eigenvalue_loci
from ._branch import _hopf_search, _loci_states
from ._hopf_point import (_index, _resolve_parameter, _sorted_eigs, parameter_vector, refine_hopf)

__all__ = ["EigenvalueLoci", "eigenvalue_loci", "hopf_points", "hopf_point"]


@dataclass(frozen=True)
class EigenvalueLoci(FrozenResult):
    """Eigenvalues of the Jacobian along a parameter sweep (following the equilibrium).

    Attributes
    ----------
    parameter : str
    values : ndarray, shape (N,)
    eigenvalues : ndarray, shape (N, n)
        Sorted at each value by decreasing real part, then imaginary part.
    equilibria : ndarray, shape (N, n)
        The equilibrium at each value.
    system_name : str
        Name of the model.

    See Also
    --------
    eigenvalue_loci : computes them.

    Examples
    --------
    >>> import normalform as nf
    >>> bru = nf.System.from_equations(
    ...     ["x", "y"], ["A - (B + 1)*x + x**2*y", "B*x - x**2*y"], {"A": 1, "B": 2},
    ...     name="brusselator", hopf={"parameter": "B", "bracket": (1.5, 3), "equilibrium": {"x": 1, "y": 2}})
    >>> import numpy as np
    >>> loci = nf.eigenvalue_loci(bru, "B", np.linspace(1.5, 2.5, 5), guess=[1, 2])
    >>> loci
    EigenvalueLoci(brusselator, B in [1.5, 2.5], 5 points, max Re = 0.25)
    >>> fig = loci.plot()
    >>> len(fig.axes)
    2
    """

    system_name: str
    parameter: str
    values: np.ndarray
    eigenvalues: np.ndarray
    equilibria: np.ndarray

    def plot(self, kind: str = "parameter", ax=None, **kwargs):
        """Plot the loci; returns the matplotlib Figure (never calls ``show``).

        ``kind="parameter"``: real and imaginary parts against the parameter (paper 001,
        Fig. 9); ``kind="plane"``: paths in the complex plane (paper 000, Fig. 1).

        Parameters
        ----------
        kind : {"parameter", "plane"}
            Which plot, default ``"parameter"``.
        ax : matplotlib Axes (or two Axes for ``kind="parameter"``), optional
            Draw into these instead of a new figure.
        **kwargs
            Passed to :func:`normalform.plotting.plot_eigenvalue_loci` (e.g. ``points=``).

        Returns
        -------
        matplotlib.figure.Figure
            The figure.
        """
        return plot_eigenvalue_loci(self, kind=kind, ax=ax, **kwargs)

    def __repr__(self) -> str:
        return (
            f"EigenvalueLoci({self.system_name}, {self.parameter} in [{self.values[0]:.6g}, "
            f"{self.values[-1]:.6g}], {len(self.values)} points, max Re = {self.eigenvalues.real.max():.4g})"
        )


def eigenvalue_loci(
    system: System,
    parameter: str | None = None,
    values: Sequence[float] | None = None,
    *,
    parameter_values: Mapping[str, Any] | None = None,
    guess: Any = None,
) -> EigenvalueLoci:
    """Eigenvalues of ``f_x`` at the equilibrium for each value of ``parameter``.

    The equilibrium is followed by Newton's method from one value to the next (the origin
    is used directly when it is an equilibrium for every parameter value).

    Parameters
    ----------
    system : System
        The model.
    parameter : str, optional
        The swept parameter; default the model's ``hopf.parameter``.
    values : sequence of float, optional
        Parameter values; default 201 points across the model's ``hopf.bracket``.
    parameter_values : mapping name -> value, optional
        Values of the other parameters (default: the model's defaults).
    guess : mapping state -> value or array, optional
        Starting point of the equilibrium.

    Returns
    -------
    EigenvalueLoci
        Values, sorted eigenvalues and equilibria.

    Raises
    ------
    ModelError
        No ``values`` and no ``hopf.bracket`` in the model.
    ParameterError
        ``parameter`` is not a parameter of the model.
    ConvergenceError
        No equilibrium is found near the guess.

    Examples
    --------
    The Brusselator's pair ``(B - 2)/2 +- i sqrt(1 - ((B - 2)/2)^2)`` (``A = 1``) crosses the
    axis at ``B = 2``:

    >>> import normalform as nf
    >>> bru = nf.System.from_equations(
    ...     ["x", "y"], ["A - (B + 1)*x + x**2*y", "B*x - x**2*y"], {"A": 1, "B": 2},
    ...     name="brusselator", hopf={"parameter": "B", "bracket": (1.5, 3), "equilibrium": {"x": 1, "y": 2}})
    >>> loci = nf.eigenvalue_loci(bru, "B", [1.5, 2.0, 2.5], guess=[1, 2])
    >>> [round(float(ev[0].real), 6) + 0.0 for ev in loci.eigenvalues]
    [-0.25, 0.0, 0.25]
    """
    parameter = _resolve_parameter(system, parameter)
    if values is None:
        if system.hopf is None or system.hopf.bracket is None:
            raise ModelError("give the parameter values to sweep (or a hopf bracket in the model).")
        values = np.linspace(*system.hopf.bracket, 201)
    values = np.asarray(values, dtype=float)
    eqs, eigs = _sweep(system, parameter, values, parameter_values, guess)
    return EigenvalueLoci(system.name, parameter, values, eigs, eqs)


def _sweep(system, parameter, values, parameter_values, guess):
    """Equilibria and sorted eigenvalues at ``values``, following the branch by continuation
    from the model's value of the parameter (:func:`normalform.equilibria._loci_states`)."""
    k = system_kernels(system)
    idx = _index(system, parameter)
    pv = parameter_vector(system, parameter_values)
    eqs = _loci_states(system, parameter, values, parameter_values, guess)
    eigs = np.empty((len(values), system.n), dtype=complex)
    for m, val in enumerate(values):
        pv = pv.copy()
        pv[idx] = val
        eigs[m] = _sorted_eigs(k.jacobian(eqs[m], pv))
    return eqs, eigs


def hopf_points(
    system: System,
    parameter: str | None = None,
    bracket: Sequence[float] | None = None,
    *,
    parameter_values: Mapping[str, Any] | None = None,
    guess: Any = None,
    samples: int = 201,
) -> list:
    """All Hopf points of the equilibrium branch in ``bracket``, in increasing parameter order.

    The equilibrium is followed across the bracket by pseudo-arclength continuation
    (:mod:`normalform.equilibria`), started where the guess converges (the model's value of
    the parameter, or the bracket end nearest it) and continued both ways, through folds;
    the intervals between branch points where a complex pair crosses the imaginary axis (and
    a pair exactly on the axis at either end) are refined to machine precision by Newton's
    method on the defining system (module docstring).  A fold, or an equilibrium lost inside
    the bracket, is reported by an :class:`~normalform.errors.EquilibriumWarning` (naming
    where, and the interval covered), and the Hopf points of the covered part are returned.
    ``samples`` sets the largest parameter step, ``(hi - lo) / (samples - 1)``.  A crossing
    where two imaginary eigenvalues collide and leave the axis is located as a
    :class:`DefectiveHopfPoint` (non-semi-simple pair).

    Parameters
    ----------
    system : System
        The model (autonomous and smooth).
    parameter : str, optional
        The bifurcation parameter; default the model's ``hopf.parameter``.
    bracket : (float, float), optional
        The interval ``(lo, hi)`` to search; default the model's ``hopf.bracket``.
    parameter_values : mapping name -> value, optional
        Values of the other parameters (default: the model's defaults).
    guess : mapping state -> value or array, optional
        Starting point of the equilibrium; default the model's ``hopf.equilibrium`` or the
        origin.
    samples : int, default 201
        Sets the largest parameter step of the equilibrium continuation.

    Returns
    -------
    list of HopfPoint or DefectiveHopfPoint
        The points found, in increasing parameter order.

    Raises
    ------
    HopfNotFoundError
        No complex pair crosses the imaginary axis in the bracket.
    ParameterError
        ``parameter`` is not a parameter of the model.
    ModelError
        No bracket (and none in the model), ``lo >= hi``, or a forced model.
    NonSmoothError
        The right-hand side is not smooth in the states.
    ConvergenceError
        No equilibrium near the guess.

    See Also
    --------
    hopf_point : the first of them.
    continue_equilibria : the whole equilibrium branch with its special points.

    Examples
    --------
    >>> import normalform as nf
    >>> bru = nf.System.from_equations(
    ...     ["x", "y"], ["A - (B + 1)*x + x**2*y", "B*x - x**2*y"], {"A": 1, "B": 2},
    ...     name="brusselator", hopf={"parameter": "B", "bracket": (1.5, 3), "equilibrium": {"x": 1, "y": 2}})
    >>> [(type(h).__name__, round(h.value, 9)) for h in nf.hopf_points(bru, "B", (1, 3))]
    [('HopfPoint', 2.0)]
    """
    parameter = _resolve_parameter(system, parameter)
    system.check_smooth()
    if not system.is_autonomous:
        raise ModelError("the model is forced (depends on t); Hopf analysis needs an autonomous model.")
    if bracket is None:
        if system.hopf is None or system.hopf.bracket is None:
            raise ModelError("give a bracket=(lo, hi) for the bifurcation parameter (or a hopf bracket in the model).")
        bracket = system.hopf.bracket
    lo, hi = (float(b) for b in bracket)
    if not lo < hi:
        raise ModelError(f"bracket must satisfy lo < hi, got ({lo}, {hi}).")

    found, branch = _hopf_search(system, parameter, lo, hi, parameter_values, guess, samples)
    if not found:
        maxre = branch.max_real_part
        folds = [f"{s.type} at {s.value:.6g}" for s in branch.special_points if s.type in ("LP", "BT", "BP", "ZH")]
        cover = (f"; the equilibrium branch covers {parameter} in [{branch.interval[0]:g}, {branch.interval[1]:g}]"
                 if branch.interval != (lo, hi) or folds else "")
        raise HopfNotFoundError(
            f"no complex pair crosses the imaginary axis for {parameter} in [{lo:g}, {hi:g}] "
            f"(largest real part goes from {maxre[0]:.4g} to {maxre[-1]:.4g}{cover}"
            f"{'; special points: ' + ', '.join(folds) if folds else ''}); widen the bracket or check the parameter."
        )
    return found


def hopf_point(system: System, parameter: str | None = None, bracket: Sequence[float] | None = None, **kwargs):
    """The first Hopf point in ``bracket`` (see :func:`hopf_points`).

    The point solves the defining system of Kuznetsov (2004), Sec. 10.2.2 (module docstring)
    to machine precision.  When no bracket is given and the model's ``[hopf]`` gives only a
    guess of the parameter, Newton starts there directly (:func:`refine_hopf`).

    Parameters
    ----------
    system : System
        The model.
    parameter : str, optional
        The bifurcation parameter; default the model's ``hopf.parameter``.
    bracket : (float, float), optional
        The interval to search; default the model's ``hopf.bracket``.
    **kwargs
        Passed to :func:`hopf_points` (``parameter_values``, ``guess`` (an equilibrium
        guess), ``samples``) or to :func:`refine_hopf`.

    Returns
    -------
    HopfPoint or DefectiveHopfPoint
        The point of lowest parameter value in the bracket (a non-semi-simple pair is
        returned as a :class:`DefectiveHopfPoint`).

    Raises
    ------
    HopfNotFoundError
        No complex pair crosses the imaginary axis in the bracket.
    ParameterError, ModelError, ConvergenceError
        As :func:`hopf_points`.

    Examples
    --------
    The Brusselator's Hopf point is ``B = 1 + A^2`` with ``omega = A`` (here ``A = 1``):

    >>> import normalform as nf
    >>> bru = nf.System.from_equations(
    ...     ["x", "y"], ["A - (B + 1)*x + x**2*y", "B*x - x**2*y"], {"A": 1, "B": 2},
    ...     name="brusselator", hopf={"parameter": "B", "bracket": (1.5, 3), "equilibrium": {"x": 1, "y": 2}})
    >>> hp = nf.hopf_point(bru)
    >>> round(hp.value, 9), round(hp.omega, 9), round(hp.transversality, 9)
    (2.0, 1.0, 0.5)
    """
    if bracket is None and system.hopf is not None and system.hopf.bracket is None:
        return refine_hopf(system, parameter, system.hopf.guess, **kwargs)
    return hopf_points(system, parameter, bracket, **kwargs)[0]
