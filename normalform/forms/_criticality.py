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

from .. import config as _config

__all__ = ["Coefficient", "Criticality", "classify", "DEFAULT_RTOL"]

#: Factory value of the relative threshold ``|l_j| <= rtol * (size of its terms)`` (counts as zero);
#: the current one is ``normalform.config.defaults["criticality.rtol"]``.
DEFAULT_RTOL = _config.defaults["criticality.rtol"]


@dataclass(frozen=True)
class Coefficient:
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
    """

    j: int
    value: float
    scale: float
    exact_zero: bool | None = None
    uncertainty: float = 0.0

    def vanishes(self, rtol: float) -> bool:
        if self.exact_zero is not None:
            return bool(self.exact_zero)
        return self.value == 0 or abs(self.value) <= max(rtol * abs(self.scale), abs(self.uncertainty))

    def why(self, rtol: float) -> str:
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


@dataclass(frozen=True)
class Criticality:
    """The verdict of :func:`classify`.

    Attributes
    ----------
    verdict : {"supercritical", "subcritical", "degenerate"}
    deciding : int or None
        ``j`` of the deciding ``l_j`` (None when degenerate).
    coefficients : tuple of Coefficient
    rtol : float
    advice : str
        What to do when degenerate ("" otherwise).
    """

    verdict: str
    deciding: int | None
    coefficients: tuple = field(repr=False)
    rtol: float = DEFAULT_RTOL
    advice: str = ""

    @property
    def vanishing(self) -> list[str]:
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
