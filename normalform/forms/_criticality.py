"""One criticality rule for every path (classical normal form, numeric model, SNF, report).

In the normal form ``r' = r (Re lambda'(0) mu + sum_j Re c_j r^{2j})`` the first Lyapunov
coefficient ``l_j = Re c_j / omega`` that does not vanish decides the direction of the
bifurcation (Kuznetsov, *Elements of Applied Bifurcation Theory*, 3rd ed., Sec. 3.5 for
``l1``, Sec. 8.3 for the Bautin point ``l1 = 0, l2 != 0``): ``l_j < 0`` supercritical (stable
cycles), ``l_j > 0`` subcritical.

The rule
--------
``l_j`` *vanishes* when

* it was computed in exact arithmetic (no floats, no free symbols) and is exactly zero, or
* ``|l_j| <= max(rtol * s_j, u_j)`` where ``s_j`` is the size of the terms whose sum is
  ``l_j`` (so a sum that cancels to round-off counts as zero, whatever the units) and ``u_j``
  an a-priori uncertainty of the path (numeric forms), if any.

The first non-vanishing ``l_j`` decides; when every computed ``l_j`` vanishes the verdict is
``"degenerate"`` with the advice to raise the order.  ``l2 = 0`` exactly is degenerate, never
sub- or supercritical.  Where ``l1`` vanishes and ``l2`` decides (a Bautin point) the verdict is
``l2``'s, with ``degeneracy = {"vanishing": ["l1"], "point": "Bautin"}``; the LCO then grows
like ``|mu|^(1/4)`` (generally ``|mu|^(1/(2k))`` when ``l_k`` decides).

Examples
--------
>>> from normalform.forms import classify, Coefficient
>>> v = classify([Coefficient(1, 3e-18, 1.0), Coefficient(2, -0.25, 1.0)])
>>> v.verdict, v.degeneracy
('supercritical', {'vanishing': ['l1'], 'point': 'Bautin'})
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence
from .._frozen import FrozenResult

import numpy as np

from .. import config as _config

__all__ = ["Coefficient", "Criticality", "classify", "classify_values", "DEFAULT_RTOL"]

#: Factory value of the relative threshold ``|l_j| <= rtol * (size of its terms)`` (counts as zero);
#: the current one is ``normalform.config.defaults["criticality.rtol"]``.
DEFAULT_RTOL = _config.defaults["criticality.rtol"]


@dataclass(repr=False, frozen=True)
class Coefficient(FrozenResult):
    """One Lyapunov coefficient as the rule sees it.

    Attributes
    ----------
    j : int
        The index (``l_j``).
    value : float
        ``l_j`` (at the defaults of any symbolic parameter).
    scale : float
        Size of the terms that make ``l_j`` up (same units; ``>= |value|`` for a sum).
    exact_zero : bool or None
        True / False when ``l_j`` was computed exactly (and has no free symbols); None
        for floating-point values (the threshold then decides).
    uncertainty : float
        A-priori absolute uncertainty of the path (0 if none).

    Examples
    --------
    >>> from normalform.forms import Coefficient
    >>> c = Coefficient(1, 1e-12, 1.0)
    >>> c.vanishes(1e-9), c.why(1e-9)
    (True, '|l1| = 1e-12 <= 1e-09 (1e-09 x size of its terms 1)')
    >>> Coefficient(1, -0.5, 1.0).vanishes(1e-9)
    False
    """

    j: int
    value: float
    scale: float
    exact_zero: bool | None = None
    uncertainty: float = 0.0

    def vanishes(self, rtol: float) -> bool:
        """Whether ``l_j`` counts as zero at the relative threshold ``rtol``.

        Parameters
        ----------
        rtol : float
            Relative threshold on ``|value| / scale``.

        Returns
        -------
        bool
            The exact verdict when known, else ``|value| <= max(rtol |scale|, |uncertainty|)``.
        """
        if self.exact_zero is not None:
            return bool(self.exact_zero)
        return self.value == 0 or abs(self.value) <= max(rtol * abs(self.scale), abs(self.uncertainty))

    def why(self, rtol: float) -> str:
        """The reason for the verdict of :meth:`vanishes`, in words.

        Parameters
        ----------
        rtol : float
            Relative threshold on ``|value| / scale``.

        Returns
        -------
        str
            For example ``"l1 = -0.5"`` or ``"|l1| = 1e-12 <= 1e-09 (...)"``.
        """
        if self.exact_zero is not None:
            return f"l{self.j} = 0 exactly" if self.exact_zero else f"l{self.j} = {self.value:.6g}"
        if self.vanishes(rtol):
            bound = max(rtol * abs(self.scale), abs(self.uncertainty))
            return (f"|l{self.j}| = {abs(self.value):.3g} <= {bound:.3g} "
                    f"({'uncertainty of the path' if abs(self.uncertainty) > rtol * abs(self.scale) else f'{rtol:g} x size of its terms {abs(self.scale):.3g}'})")
        return f"l{self.j} = {self.value:.6g}"


def _point_name(nvanish: int) -> str | None:
    if nvanish == 0:
        return None
    if nvanish == 1:
        return "Bautin"
    return f"degenerate Hopf of codimension {nvanish + 1}"


@dataclass(repr=False, frozen=True)
class Criticality(FrozenResult):
    """The verdict of :func:`classify`.

    Attributes
    ----------
    verdict : {"supercritical", "subcritical", "degenerate"}
        The criticality of the Hopf bifurcation.
    deciding : int or None
        ``j`` of the deciding ``l_j`` (None when degenerate).
    coefficients : tuple of Coefficient
        The coefficients the rule looked at, sorted by ``j``.
    rtol : float
        The relative threshold used.
    advice : str
        What to do when degenerate ("" otherwise).

    Examples
    --------
    At a Bautin point ``l1 = 0`` and ``l2`` decides:

    >>> from normalform.forms import Coefficient, classify
    >>> crit = classify([Coefficient(1, 0.0, 1.0, exact_zero=True), Coefficient(2, -3.0, 3.0)])
    >>> crit.verdict, crit.deciding, crit.vanishing, crit.amplitude_exponent
    ('supercritical', 2, ['l1'], 0.25)
    >>> crit.to_dict()["degeneracy"]
    {'vanishing': ['l1'], 'point': 'Bautin'}
    """

    verdict: str
    deciding: int | None
    coefficients: tuple = field(repr=False)
    rtol: float = DEFAULT_RTOL
    advice: str = ""

    @property
    def vanishing(self) -> list[str]:
        """Names (``"l1"``, ...) of the coefficients that vanish before the deciding one."""
        return [f"l{c.j}" for c in self.coefficients if c.vanishes(self.rtol)
                and (self.deciding is None or c.j < self.deciding)]

    @property
    def degeneracy(self) -> dict | None:
        """``{"vanishing": ["l1", ...], "point": "Bautin" | ...}``, None at a non-degenerate point."""
        van = self.vanishing
        if not van:
            return None
        return {"vanishing": van, "point": _point_name(len(van)) if self.deciding is not None
                else ("Bautin or more degenerate" if len(van) == 1 else f"codimension >= {len(van) + 1}")}

    @property
    def amplitude_exponent(self) -> float | None:
        """The LCO amplitude grows like ``|mu|^exponent``: ``1/(2k)`` when ``l_k`` decides."""
        return None if self.deciding is None else 1.0 / (2 * self.deciding)

    @property
    def note(self) -> str:
        """The verdict with its reason, one line (printed in reports)."""
        parts = [c.why(self.rtol) for c in self.coefficients
                 if self.deciding is None or c.j <= self.deciding]
        why = "; ".join(parts)
        if self.verdict == "degenerate":
            return f"degenerate: {why}; {self.advice}" if self.advice else f"degenerate: {why}"
        if self.deciding == 1:
            return f"{self.verdict} ({why})"
        point = _point_name(self.deciding - 1)
        k = self.deciding
        return (f"{self.verdict}: {why}; a {point} point{' (generalised Hopf)' if point == 'Bautin' else ''}, "
                f"so l{k} decides: the order-{2 * k + 1} normal form is {self.verdict}; LCO amplitude ~ |mu|^(1/{2 * k})")

    def to_dict(self) -> dict:
        """The verdict as plain data (JSON-ready).

        Returns
        -------
        dict
            ``verdict``, ``deciding`` (``"l1"``, ... or None), ``degeneracy``, ``note``, ``rtol``
            and one entry per coefficient.
        """
        return {
            "verdict": self.verdict,
            "deciding": None if self.deciding is None else f"l{self.deciding}",
            "degeneracy": self.degeneracy,
            "note": self.note,
            "rtol": self.rtol,
            "coefficients": [{"name": f"l{c.j}", "value": float(c.value), "scale": float(c.scale),
                              "exact_zero": c.exact_zero, "vanishes": c.vanishes(self.rtol)}
                             for c in self.coefficients],
        }


def classify(coefficients: Sequence[Coefficient], rtol: float | None = None, *, advice: str | None = None,
             next_order: int | None = None) -> Criticality:
    """Apply the rule of the module docstring to ``l_1, l_2, ...`` (in order).

    Parameters
    ----------
    coefficients : sequence of Coefficient
        Every computed ``l_j``, ``j = 1, 2, ...``.
    rtol : float, optional
        Relative threshold (default: ``normalform.config.defaults["criticality.rtol"]``, read now).
    advice : str, optional
        Advice when all vanish (default: raise the order to ``next_order``, i.e.
        ``2 J + 3`` for ``J`` computed coefficients).
    next_order : int, optional
        The normal-form order the default advice asks for.

    Returns
    -------
    Criticality
        The verdict, the deciding coefficient and the advice when degenerate.

    Raises
    ------
    ValueError
        No coefficient given.

    Examples
    --------
    The first ``l_j`` that does not vanish decides, by its sign:

    >>> from normalform.forms import Coefficient, classify
    >>> classify([Coefficient(1, 0.25, 1.0)]).verdict
    'subcritical'
    >>> crit = classify([Coefficient(1, 1e-15, 1.0)])
    >>> crit.verdict, crit.advice
    ('degenerate', 'recompute with order >= 5 to get l2')
    """
    rtol = _config.resolve(rtol, "criticality.rtol")
    coeffs = tuple(sorted(coefficients, key=lambda c: c.j))
    if not coeffs:
        raise ValueError("classify needs at least one Lyapunov coefficient.")
    for c in coeffs:
        if not c.vanishes(rtol):
            return Criticality("supercritical" if c.value < 0 else "subcritical", c.j, coeffs, rtol, "")
    J = coeffs[-1].j
    if advice is None:
        order = next_order if next_order is not None else 2 * J + 3
        advice = f"recompute with order >= {order} to get l{J + 1}"
    return Criticality("degenerate", None, coeffs, rtol, advice)


def classify_values(l1, scale1, l2=None, scale2=None, rtol: float = DEFAULT_RTOL, *, uncertainty1=0.0,
                    uncertainty2=0.0) -> np.ndarray:
    """:func:`classify` for many points at once: the verdict of each ``(l1, l2)``, as labels.

    Element by element the same rule as :func:`classify` on floating-point coefficients
    (``Coefficient(1, l1, scale1, None, uncertainty1)`` and, when ``l2`` is given,
    ``Coefficient(2, l2, scale2, None, uncertainty2)``): ``l_j`` vanishes when it is 0 or
    ``|l_j| <= max(rtol * |scale_j|, |uncertainty_j|)``; the first non-vanishing one decides
    (``"supercritical"`` below zero, ``"subcritical"`` above); ``"degenerate"`` when all
    vanish.  Where ``l1`` is not finite there is no verdict: ``""``.  A non-finite ``l2``
    (not computed there) at a point where ``l1`` vanishes gives ``"degenerate"``.

    Parameters
    ----------
    l1, scale1 : array_like
        ``l1`` and the size of its terms (broadcast together).
    l2, scale2 : array_like, optional
        ``l2`` and the size of its terms (``scale2`` defaults to ``|l2|``, so that only an
        exact zero vanishes).
    rtol : float
        Relative threshold (default :data:`DEFAULT_RTOL`).
    uncertainty1, uncertainty2 : array_like
        A-priori absolute uncertainties of the path (0 if none).

    Returns
    -------
    ndarray of str
        ``"supercritical"``, ``"subcritical"``, ``"degenerate"`` or ``""``, shaped like the
        broadcast inputs.

    Examples
    --------
    >>> from normalform.forms import classify_values
    >>> classify_values([-0.5, 3e-18, 0.0, 0.2], [1.0, 1.0, 1.0, 1.0], l2=[1.0, -0.25, 0.0, 1.0],
    ...                 scale2=[1.0, 1.0, 1.0, 1.0]).tolist()
    ['supercritical', 'supercritical', 'degenerate', 'subcritical']
    """
    l1 = np.asarray(l1, dtype=float)
    with np.errstate(invalid="ignore"):
        van1 = (l1 == 0) | (np.abs(l1) <= np.maximum(rtol * np.abs(np.asarray(scale1, dtype=float)),
                                                      np.abs(np.asarray(uncertainty1, dtype=float))))
        out = np.where(l1 < 0, "supercritical", "subcritical").astype(object)
        shape = np.broadcast(l1, van1).shape
        out = np.broadcast_to(out, shape).copy()
        van1 = np.broadcast_to(van1, shape)
        if l2 is None:
            decided2 = np.full(shape, "degenerate", dtype=object)
        else:
            l2 = np.broadcast_to(np.asarray(l2, dtype=float), shape)
            s2 = np.abs(l2) if scale2 is None else np.abs(np.asarray(scale2, dtype=float))
            van2 = (l2 == 0) | (np.abs(l2) <= np.maximum(rtol * s2, np.abs(np.asarray(uncertainty2, dtype=float))))
            decided2 = np.where(van2 | ~np.isfinite(l2), "degenerate",
                                np.where(l2 < 0, "supercritical", "subcritical")).astype(object)
        out = np.where(van1, decided2, out)
        out = np.where(np.isfinite(np.broadcast_to(l1, shape)), out, "")
    return out.astype(str)
