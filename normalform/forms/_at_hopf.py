"""The point an analysis at a Hopf point works at: from a :class:`HopfPoint`, or from its numbers."""

from __future__ import annotations

from typing import Any

from ..equilibria._hopf_point import HopfPoint
from ..equilibria._search import hopf_point
from ..errors import OptionError, OptionTypeError

__all__ = ["point_of"]


def point_of(caller: str, system: Any, hopf: Any, x0: Any, parameter_values: Any, omega: Any, q: Any, p: Any):
    """``(x0, parameter_values, omega, q, p, hopf)`` for ``caller`` (the documented path is ``hopf=``).

    ``hopf`` given: its equilibrium, parameter values, frequency and eigenvectors (``q``/``p``
    given explicitly take precedence).  Neither ``hopf`` nor ``x0``: the Hopf point of
    ``system`` is located (:func:`normalform.hopf_point`, the model's ``[hopf]`` section), as
    :func:`normalform.normal_form` does.  Otherwise the explicit keywords are used as they are.
    """
    if hopf is not None:
        if not isinstance(hopf, HopfPoint):
            raise OptionTypeError(
                f"{caller}(): hopf must be a HopfPoint (normalform.hopf_point(...)), got {type(hopf).__name__}; "
                f"to give the point by its numbers pass x0=, parameter_values= and omega= as keywords.")
        if x0 is not None or omega is not None or parameter_values is not None:
            raise OptionError(f"{caller}(): give either hopf= or x0=/parameter_values=/omega=, not both "
                              f"(the HopfPoint carries the equilibrium, the parameter values and omega).")
        return (hopf.equilibrium, dict(hopf.parameter_values), hopf.omega,
                hopf.q if q is None else q, hopf.p if p is None else p, hopf)
    if x0 is None:
        if system is None:
            raise OptionError(f"{caller}(): pass the Hopf point (hopf=normalform.hopf_point(model)) or x0= "
                              f"(this model has no symbolic System to locate it from).")
        if omega is not None or parameter_values is not None:
            raise OptionError(f"{caller}(): omega= and parameter_values= need x0= (the equilibrium at the Hopf point); "
                              f"or pass hopf=.")
        found = hopf_point(system)
        return (found.equilibrium, dict(found.parameter_values), found.omega,
                found.q if q is None else q, found.p if p is None else p, found)
    return x0, parameter_values, omega, q, p, None
