"""Classical Hopf normal form, Lyapunov coefficients and the LCO predictor.

From the normal-form-style center manifold (:mod:`normalform.center_manifold`) the
reduced dynamics is the Poincare normal form (Kuznetsov, *Elements*, 3rd ed., (3.18),
(8.23))

    w' = lambda(mu) w + sum_{j >= 1} c_j(mu) w |w|^{2j},   lambda(0) = i omega,

with ``<q, q> = 1``, ``<p, q> = 1``; the Lyapunov coefficients are ``l_j = Re c_j(0) / omega``.
In polar form ``w = r e^{i theta}``::

    r'     = r (Re lambda(mu) + sum_j Re c_j(mu) r^{2j}),
    theta' = Im lambda(mu) + sum_j Im c_j(mu) r^{2j},

so a limit cycle has ``rho = r^2`` solving ``Re lambda(mu) + sum_j Re c_j(mu) rho^j = 0``;
:class:`LCOPrediction` gives ``rho(mu)`` and the frequency as series in ``mu`` and the
first-harmonic amplitude of every state through the center manifold:
``x_i = x0_i + 2 Re(a_i e^{i theta}) + ...`` with ``a_i = sum_{k,l} h_{k+1,k,l,i} r^{2k+1} mu^l``
(``2 |q_i| r`` at leading order).
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import numpy as np
import sympy as sp

from .._frozen import FrozenResult
from ._criticality import DEFAULT_RTOL, Coefficient, Criticality, classify
from .. import config as _config
from ..manifold._center_manifold import CenterManifold, center_manifold
from ..errors import CrossCheckWarning, DegenerateError, NormalFormError, OptionError, ParameterError, ValidityWarning
from ..model._kernels import compile_expressions
from ..convention import CONVENTION
from ..equilibria._hopf_point import HopfPoint
from ..model._system import System
from ..reporting._render import render_normal_form_markdown
from ._invariant import invariant_coefficients

__all__ = ["NormalForm", "LCOPrediction", "normal_form", "lyapunov_coefficients"]

MU = sp.Symbol("mu", real=True)


def _real_part(e: sp.Expr) -> sp.Expr:
    """Re of an expression in real symbols (handles complex denominators)."""
    e = sp.sympify(e)
    num, den = sp.fraction(sp.together(e))
    if den.has(sp.I):
        num, den = sp.expand(num * sp.conjugate(den)), sp.expand(den * sp.conjugate(den))
        return sp.cancel(sp.expand(sp.re(sp.expand(num))) / sp.re(den))
    return sp.expand(sp.re(sp.expand(num))) / den if den != 1 else sp.expand(sp.re(sp.expand(num)))


def _imag_part(e: sp.Expr) -> sp.Expr:
    return _real_part(-sp.I * sp.sympify(e))


@dataclass(repr=False, frozen=True)
class NormalForm(FrozenResult):
    """The classical Hopf normal form ``w' = lambda(mu) w + sum_j c_j(mu) w|w|^{2j}``.

    The Poincare normal form of Kuznetsov (2004), Sec. 3.5 and Sec. 8.7 (``c_2`` as in
    Kuznetsov 1999, SIAM J. Numer. Anal. 36), read from the reduced dynamics of the
    center manifold; ``l_j = Re c_j(0) / omega`` (:data:`CONVENTION`).

    Attributes
    ----------
    manifold : CenterManifold
        The center manifold it was read from (keeps ``H``, ``q``, ``p``).
    parameter : str
        The bifurcation parameter.
    value : float
        Critical value ``p_c``; ``mu = parameter - p_c``.
    omega : float
        The Hopf frequency.
    eigenvalue : tuple of sympy.Expr
        Coefficients of ``mu^l`` in ``lambda(mu)`` (``l = 0`` gives ``i omega``).
    coefficients : dict (j, l) -> sympy.Expr
        Coefficient of ``mu^l`` in ``c_j(mu)`` (normalised ``<q, q> = 1``).
    symbolic : tuple of sympy.Symbol
        Parameters kept symbolic.
    defaults : mapping sympy.Symbol -> float
        Default values of the symbolic parameters (used by :meth:`evaluate`).
    degeneracy_rtol : float
        ``l_j`` counts as zero below this times the size of its terms (:mod:`normalform.forms`).
    checks : mapping
        ``"certificate"``: the invariance equation against the model's own ``f``
        (:meth:`CenterManifold.certificate`); ``"invariant_formulas"``: ``c1`` (and ``c2`` at
        order >= 5) recomputed by Kuznetsov's invariant formulas (:mod:`normalform.forms`),
        ``{"c1_rel_diff", "c2_rel_diff", "tolerance", "ok"}``.  Empty with ``checks=False``.

    See Also
    --------
    normal_form : computes it.
    LCOPrediction : the limit cycles it predicts (:meth:`lco`).

    Examples
    --------
    For ``x'' - (mu - x^2) x' + x = 0``, ``c1 = -1/4`` and ``Re lambda'(0) = 1/2``:

    >>> import normalform as nf
    >>> vdp = nf.System.from_mechanical(["x"], [[1]], [["-mu"]], [[1]], N=["x**2*x_dot"],
    ...                                 parameters={"mu": 0}, name="vdp",
    ...                                 hopf={"parameter": "mu", "bracket": (-0.5, 0.5)})
    >>> form = nf.normal_form(vdp)
    >>> form.c(1), form.lyapunov(1), form.criticality, form.transversality
    (-1/4, -1/4, 'supercritical', 0.5)
    >>> form.checks["invariant_formulas"]["ok"], form.checks["certificate"]["ok"]
    (True, True)
    """

    manifold: CenterManifold = field(repr=False)
    parameter: str
    value: float
    omega: float
    eigenvalue: tuple
    coefficients: Mapping[tuple, sp.Expr] = field(repr=False)
    symbolic: tuple
    defaults: Mapping[sp.Symbol, float] = field(repr=False)
    degeneracy_rtol: float = DEFAULT_RTOL
    checks: Mapping[str, Any] = field(repr=False, default_factory=dict)

    @property
    def order(self) -> int:
        """The weighted order of the center manifold."""
        return self.manifold.order

    @property
    def system(self) -> System:
        """The model."""
        return self.manifold.system

    @property
    def hopf(self) -> HopfPoint:
        """The Hopf point."""
        return self.manifold.hopf

    @property
    def exact(self) -> bool:
        """Whether the coefficients were computed in exact arithmetic."""
        return self.manifold.exact

    @property
    def max_j(self) -> int:
        """The largest ``j`` with a computed ``c_j``."""
        return max((j for j, _ in self.coefficients), default=0)

    # coefficients ------------------------------------------------------------------
    def c(self, j: int, mu_power: int = 0) -> sp.Expr:
        """Coefficient of ``mu^mu_power`` in ``c_j(mu)`` (0 if beyond the computed order).

        Parameters
        ----------
        j : int
            Which coefficient, ``j >= 1``.
        mu_power : int, default 0
            Power of ``mu``.

        Returns
        -------
        sympy.Expr
            The coefficient (``<q, q> = 1``), in the symbolic parameters.

        Raises
        ------
        OptionError
            ``j < 1``, or ``c_j`` needs a higher order than computed.
        """
        if j < 1:
            raise OptionError(f"j must be >= 1 (c_1, c_2, ...), got {j}.")
        if (j, 0) not in self.coefficients and 2 * j + 1 > self.order:
            raise OptionError(f"c_{j} needs order >= {2 * j + 1}; this normal form has order {self.order}.")
        return self.coefficients.get((j, mu_power), sp.Integer(0))

    def c_series(self, j: int) -> sp.Expr:
        """``c_j(mu)`` as a polynomial in ``mu`` (the symbol ``normalform.forms.MU``).

        Parameters
        ----------
        j : int
            Which coefficient.

        Returns
        -------
        sympy.Expr
            The polynomial.
        """
        return sp.Add(*[c * MU**l for (jj, l), c in self.coefficients.items() if jj == j])

    def eigenvalue_series(self) -> sp.Expr:
        """``lambda(mu)`` as a polynomial in ``mu``.

        Returns
        -------
        sympy.Expr
            ``i omega + lambda'(0) mu + ...``.
        """
        return sp.Add(*[c * MU**l for l, c in enumerate(self.eigenvalue)])

    def lyapunov(self, j: int = 1) -> sp.Expr:
        """``l_j = Re c_j(0) / omega`` as an expression in the symbolic parameters.

        Parameters
        ----------
        j : int, default 1
            Which Lyapunov coefficient.

        Returns
        -------
        sympy.Expr
            ``l_j`` (Kuznetsov's convention).
        """
        return _real_part(self.c(j)) / self._omega_expr()

    def _omega_expr(self):
        return self.manifold.omega_expr

    def evaluate(self, expr: sp.Expr, **values: Any) -> complex:
        """Evaluate an expression at the model's defaults (overridden by ``values``).

        Parameters
        ----------
        expr : sympy.Expr
            An expression in the symbolic parameters (e.g. ``self.c(1)``).
        **values
            Values of symbolic parameters, ``name=value``.

        Returns
        -------
        complex
            The value.

        Raises
        ------
        ParameterError
            A name is not a symbolic parameter of this normal form.
        """
        subs = dict(self.defaults)
        for k, v in values.items():
            sym = next((s for s in self.symbolic if s.name == k), None)
            if sym is None:
                raise ParameterError(f"{k!r} is not a symbolic parameter of this normal form {[s.name for s in self.symbolic]}.")
            subs[sym] = v
        return complex(sp.N(sp.sympify(expr).xreplace(subs)))

    def lyapunov_value(self, j: int = 1, **values: Any) -> float:
        """The value of ``l_j`` at the defaults (overridden by ``values``).

        Parameters
        ----------
        j : int, default 1
            Which Lyapunov coefficient.
        **values
            Values of symbolic parameters, ``name=value``.

        Returns
        -------
        float
            ``l_j``.
        """
        return self.evaluate(self.lyapunov(j), **values).real

    @property
    def transversality(self) -> float:
        """``d Re lambda / d parameter`` from the normal form (equals the linear analysis's)."""
        return self.evaluate(self.eigenvalue[1]).real if len(self.eigenvalue) > 1 else float("nan")

    def kernel(self, name: str = "l1"):
        """A compiled vectorised callable of the symbolic parameters for one coefficient.

        ``name`` is ``"l<j>"`` (Lyapunov coefficient), ``"c<j>"`` (``c_j(0)``, complex) or
        ``"transversality"``; the callable takes the symbolic parameters as keywords (defaults:
        the model's values), e.g. ``nf.kernel("l1")(k_a2=k2_array, k_a3=k3_array)``.

        Parameters
        ----------
        name : str, default "l1"
            The coefficient.

        Returns
        -------
        callable
            ``f(**symbolic_values) -> ndarray`` (real for ``l<j>`` and transversality).

        Raises
        ------
        OptionError
            Unknown ``name``.
        """
        if name == "transversality":
            expr = _real_part(self.eigenvalue[1])
        elif len(name) > 1 and name[0] in "lc" and name[1:].isdigit():
            j = int(name[1:])
            expr = self.lyapunov(j) if name[0] == "l" else self.c(j)
        else:
            raise OptionError(f"unknown coefficient {name!r}; use 'l1', 'l2', ..., 'c1', ... or 'transversality'.")
        syms = list(self.symbolic)
        kern = compile_expressions([expr], syms, f"normal_form.{name}")
        names = [s.name for s in syms]
        defaults = {s.name: float(self.defaults[s]) for s in syms}

        def f(**values):
            bad = set(values) - set(names)
            if bad:
                raise ParameterError(f"{sorted(bad)} are not symbolic parameters of this normal form {names}.")
            out = kern(*[np.asarray(values.get(nm, defaults[nm]), dtype=float) for nm in names])[0]
            return np.real(out) if name[0] == "l" or name == "transversality" else out

        f.__doc__ = f"{name} of {self.system.name} as a function of {names}"
        return f

    # criticality --------------------------------------------------------------------
    def lyapunov_entry(self, j: int) -> Coefficient:
        """``l_j`` as the criticality rule sees it: value, size of its terms, exact zero or not.

        Parameters
        ----------
        j : int
            Which Lyapunov coefficient.

        Returns
        -------
        Coefficient
            The entry for :func:`normalform.forms.classify`.
        """
        expr = self.lyapunov(j)
        val = self.lyapunov_value(j)
        scale = self.manifold.coefficient_scales().get((j + 1, j, 0), 0.0) / self.omega
        exact_zero = None
        if self.exact:
            e = sp.sympify(expr)
            if e.free_symbols:
                if sp.simplify(e) == 0:
                    exact_zero = True
                else:
                    ev = sp.nsimplify(e.xreplace(dict(self.defaults))) if all(
                        sp.sympify(v).is_Rational for v in self.defaults.values()) else None
                    if ev is not None and ev.is_Rational:
                        exact_zero = ev == 0
            else:
                exact_zero = bool(sp.simplify(e) == 0)
        return Coefficient(j, val, scale, exact_zero)

    @property
    def criticality_info(self) -> Criticality:
        """The verdict of the one criticality rule on ``l_1 .. l_J`` (all computed ones).

        See :func:`normalform.forms.classify`.
        """
        cached = self.__dict__.get("_criticality_info")
        if cached is None:
            coeffs = [self.lyapunov_entry(j) for j in range(1, max(self.max_j, 1) + 1)]
            cached = classify(coeffs, self.degeneracy_rtol, next_order=2 * self.max_j + 3)
            self.__dict__["_criticality_info"] = cached  # a cache on the frozen result
        return cached

    @property
    def criticality(self) -> str:
        """``"supercritical"``, ``"subcritical"`` or ``"degenerate"``.

        Decided by the first non-vanishing ``l_j``; ``"degenerate"`` when every computed
        ``l_j`` vanishes (:mod:`normalform.forms`).
        """
        return self.criticality_info.verdict

    @property
    def degeneracy(self) -> dict | None:
        """``{"vanishing": ["l1"], "point": "Bautin"}`` and the like; None at a generic Hopf point."""
        return self.criticality_info.degeneracy

    def criticality_note(self) -> str:
        """A one-line statement of the verdict, e.g. ``"subcritical (l1 = 1)"``.

        Returns
        -------
        str
            The note printed in reports.
        """
        return self.criticality_info.note

    @property
    def validity_warnings(self) -> list[dict]:
        """Near-resonances and weakly damped modes of the Hopf point (:mod:`normalform.equilibria`)."""
        return self.hopf.validity_warnings

    # predictor ------------------------------------------------------------------------
    def lco(self) -> "LCOPrediction":
        """The limit-cycle predictor (radius, frequency, per-state amplitudes as series in mu).

        Returns
        -------
        LCOPrediction
            The prediction.
        """
        return _lco(self)

    def to_dict(self) -> dict:
        """The ``"normal_form"``, ``"lyapunov"``, ``"criticality"`` and ``"lco"`` report entries.

        Returns
        -------
        dict
            JSON-ready entries.
        """
        return _report_entries(self)

    def __str__(self) -> str:
        lines = [f"Hopf normal form of {self.system.name} at {self.parameter} = {self.value:.10g} (order {self.order}, "
                 f"{'exact' if self.exact else 'floating'}; mu = {self.parameter} - {self.parameter}_c)"]
        lines.append(f"  lambda(mu) = {sp.sstr(self.eigenvalue_series(), full_prec=False)}")
        for j in range(1, self.max_j + 1):
            lines.append(f"  c{j}(mu) = {sp.sstr(self.c_series(j), full_prec=False)}")
            lines.append(f"  l{j} = {sp.sstr(self.lyapunov(j), full_prec=False)}")
        lines.append(f"  {self.criticality_note()}")
        lines.append(f"  Convention: {CONVENTION}")
        return "\n".join(lines)

    def _repr_markdown_(self) -> str:
        return "\n".join(render_normal_form_markdown(_report_entries(self)))

    def _summary(self) -> dict:
        out = {"_order": f"order {self.order}", self.parameter: self.value, "omega": self.omega}
        for j in range(1, self.max_j + 1):
            out[f"l{j}"] = self.lyapunov_entry(j).value
        out["_criticality"] = self.criticality
        return out


def normal_form(
    system: System,
    order: int = 3,
    *,
    symbolic: Sequence[str] | str | None = None,
    hopf: HopfPoint | None = None,
    mu_weight: int = 1,
    exact: bool | str = "auto",
    degeneracy_rtol: float | None = None,
    checks: bool = True,
) -> NormalForm:
    """The classical Hopf normal form to weighted order ``order`` (any ``order >= 3``).

    ``w' = lambda(mu) w + sum_j c_j(mu) w |w|^{2j}`` (Kuznetsov 2004, Sec. 3.5 and Sec. 8.7):
    the reduced dynamics of :func:`center_manifold` with the ``"normal_form"`` choice of free
    parts, normalised to ``<q, q> = 1``, ``<p, q> = 1``; ``l_j = Re c_j(0) / omega``.  By
    default ``c_1`` (and ``c_2``) are cross-checked by Kuznetsov's invariant formulas
    (``c1 = <p, C(q,q,qbar) + B(qbar,h20) + 2 B(q,h11)>/2``, :mod:`normalform.forms`) and the
    center manifold is certified against the model's own ``f``.

    Parameters
    ----------
    system : System
        The model.
    order : int, default 3
        ``c_j`` is available for ``2 j + 1 <= order``.
    symbolic : str or sequence of str, optional
        Parameter names kept as symbols (e.g. ``"k_a2,k_a3"``).
    hopf : HopfPoint, optional
        The Hopf point (default: the model's first Hopf point).
    mu_weight : int, default 1
        See :func:`normalform.center_manifold`.
    exact : bool or "auto", default "auto"
        See :func:`normalform.center_manifold`.
    degeneracy_rtol : float, optional
        ``l_j`` counts as zero when ``|l_j|`` is below this times the size of its terms
        (default: ``normalform.config.defaults["criticality.rtol"]``).
    checks : bool
        Compute the certificate against the model's ``f`` and the cross-check by the invariant
        formulas (default; :attr:`NormalForm.checks`).  A failed check warns
        (:class:`~normalform.errors.CrossCheckWarning`); a near-resonance or weakly damped mode
        warns too (:class:`~normalform.errors.ValidityWarning`).

    Returns
    -------
    NormalForm
        The coefficients, with their checks.

    Raises
    ------
    OptionError
        ``order < 3``.
    DefectivePairError, ResonanceError, NonSmoothError, ParameterError, NotAHopfPointError
        As :func:`center_manifold`.

    Warns
    -----
    CrossCheckWarning
        The certificate or the invariant-formula cross-check failed.
    ValidityWarning
        A near-resonance or a weakly damped mode.

    See Also
    --------
    invariant_coefficients : ``c1``, ``c2`` by the invariant formulas alone.
    numeric_lyapunov : floating-point ``l1``, ``l2`` for large models.

    Examples
    --------
    The planar system ``x' = mu x - y + a x y^2``, ``y' = x + mu y + y^3`` has
    ``l1 = (a + 3) / 4`` (Guckenheimer-Holmes (3.4.11): ``l1 = 2 a_GH / omega`` with
    ``a_GH = (f_xyy + g_yyy) / 16``):

    >>> import normalform as nf
    >>> m = nf.System.from_equations(["x", "y"], ["mu*x - y + a*x*y**2", "x + mu*y + y**3"],
    ...                              {"mu": 0, "a": 1}, hopf={"parameter": "mu", "bracket": (-0.5, 0.5)})
    >>> form = nf.normal_form(m, symbolic="a")
    >>> form.lyapunov(1)
    a/4 + 3/4
    >>> form.lyapunov_value(1, a=3), form.criticality
    (1.5, 'subcritical')
    >>> form.kernel("l1")(a=[1, 2, 3])
    array([1.  , 1.25, 1.5 ])
    """
    if order < 3:
        raise OptionError(f"the normal form needs order >= 3 (c1 is cubic), got {order}.")
    cm = center_manifold(system, order, symbolic=symbolic, hopf=hopf, style="normal_form", mu_weight=mu_weight,
                         exact=exact)
    nf = _from_manifold(cm, _config.resolve(degeneracy_rtol, "criticality.rtol"), checks=checks)
    for w in nf.validity_warnings:
        warnings.warn(w["message"], ValidityWarning, stacklevel=2)
    return nf


#: Factory value of the relative tolerance of the cross-check by the invariant formulas (raised to
#: 100 u cond for ill-conditioned solves); the current one is ``config.defaults["checks.cross_check_rtol"]``.
CROSS_CHECK_RTOL = _config.defaults["checks.cross_check_rtol"]


def invariant_cross_check(nf: "NormalForm") -> dict:
    """``c1`` (and ``c2`` at order >= 5) recomputed by Kuznetsov's invariant formulas.

    An independent path (:func:`normalform.invariant_coefficients` with ``forms="circles"``:
    the multilinear forms are Taylor coefficients of the compiled original ``f`` on complex
    circles -- no expansion, no symbolic differentiation -- and one linear solve per Taylor
    coefficient of the manifold) at the same point and the defaults of any symbolic parameter.  ``c*_rel_diff = |c_nf - c_inv| / max(|c_nf|, |c_inv|,
    s, err)`` with ``s`` the size of the terms of K3 / K9 (so a vanishing coefficient is compared on
    the scale of its terms) and ``err`` the circles' error estimate (so two round-off zeros agree).  ``ok`` when every difference is below its tolerance
    ``max(CROSS_CHECK_RTOL, 100 u cond, 3 err / max(|c_nf|, |c_inv|, s))`` where ``err`` is the
    circles' own error estimate (radius 0.4 against 0.28, ``diagnostics["c*_circle_error"]``).
    """
    cm = nf.manifold
    hp = nf.hopf
    order = 2 if nf.order >= 5 else 1
    x0, p0 = cm.point
    pv = dict(cm.parameter_values or hp.parameter_values)  # the manifold's: symbolic ones at their defaults
    pv[hp.parameter] = p0
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            ic = invariant_coefficients(nf.system, x0=np.asarray(x0), parameter_values=pv, omega=hp.omega, order=order, estimate_condition=True,
                                        forms="circles", jacobian=hp.jacobian)
    except NormalFormError as exc:
        return {"ok": None, "status": f"not computed: {exc}", "c1_rel_diff": None, "c2_rel_diff": None}
    conds = [v for k, v in ic.diagnostics.items() if k.startswith("cond_") and np.isfinite(v)]
    base = max(_config.defaults["checks.cross_check_rtol"], 100 * np.finfo(float).eps * max(conds, default=1.0))

    def compare(name, a, b, scale):
        err = ic.diagnostics.get(f"{name}_circle_error", 0.0)
        den = max(abs(a), abs(b), scale, err)
        diff = float(abs(a - b) / den) if den > 0 else 0.0
        tol = max(base, 3 * err / den if den > 0 else 0.0)
        return diff, float(tol)

    c1 = nf.evaluate(nf.c(1))
    d1, t1 = compare("c1", c1, ic.c1, ic.diagnostics.get("c1_terms_scale", 0.0))
    out = {"c1": [c1.real, c1.imag], "c1_invariant": [ic.c1.real, ic.c1.imag], "c1_rel_diff": d1, "c2_rel_diff": None,
           "tolerance": t1}
    ok = d1 <= t1
    if order == 2:
        c2 = nf.evaluate(nf.c(2))
        d2, t2 = compare("c2", c2, ic.c2, ic.diagnostics.get("c2_terms_scale", 0.0))
        out.update(c2=[c2.real, c2.imag], c2_invariant=[ic.c2.real, ic.c2.imag], c2_rel_diff=d2, c2_tolerance=t2)
        ok = ok and d2 <= t2
    out["ok"] = bool(ok)
    out["paths"] = ["center-manifold normal form (normalform.normal_form)",
                    "Kuznetsov's invariant formulas (normalform.invariant_coefficients)"]
    return out


def _checks(nf: "NormalForm") -> dict:
    cert = nf.manifold.certificate()
    inv = invariant_cross_check(nf)
    if cert["ok"] is False:
        warnings.warn(
            f"the certificate of the normal form of {nf.system.name} failed: the invariance residual with the model's "
            f"own f scales like eps^{cert['observed_order']:.2f}, expected eps^{cert['expected_order']} "
            "(a wrong expansion, coefficient or equilibrium).", CrossCheckWarning, stacklevel=3)
    if inv["ok"] is False:
        warnings.warn(_disagreement(inv), CrossCheckWarning, stacklevel=3)
    return {"certificate": cert, "invariant_formulas": inv}


def _disagreement(inv: Mapping[str, Any]) -> str:
    parts = [f"c1 differs by {inv['c1_rel_diff']:.3g} (relative; tolerance {inv['tolerance']:.3g})"]
    if inv.get("c2_rel_diff") is not None:
        parts.append(f"c2 by {inv['c2_rel_diff']:.3g} (tolerance {inv['c2_tolerance']:.3g})")
    return "the center-manifold normal form and Kuznetsov's invariant formulas disagree: " + ", ".join(parts)


def _from_manifold(cm: CenterManifold, degeneracy_rtol: float = DEFAULT_RTOL, checks: bool = False) -> NormalForm:
    order, w = cm.order, cm.mu_weight
    lam = [sp.I * cm.omega_expr]
    for l in range(1, (order - 1) // w + 1):
        lam.append(cm.normalised_coefficient(cm.R, 1, 0, l, reduced=True))
    coeffs = {}
    for j in range(1, (order - 1) // 2 + 1):
        for l in range(0, (order - 2 * j - 1) // w + 1):
            coeffs[(j, l)] = cm.normalised_coefficient(cm.R, j + 1, j, l, reduced=True)
    defaults = {s: cm.system.defaults[s.name] for s in cm.symbolic}
    hp = cm.hopf
    nf = NormalForm(
        manifold=cm, parameter=hp.parameter, value=float(cm.point[1]) if cm.point else float(hp.value),
        omega=float(hp.omega), eigenvalue=tuple(lam),
        coefficients=coeffs, symbolic=cm.symbolic, defaults=defaults, degeneracy_rtol=degeneracy_rtol,
    )
    if checks:
        nf = dataclasses.replace(nf, checks=_checks(nf))
    return nf


def lyapunov_coefficients(system: System, order: int = 3, **kwargs) -> dict:
    """``{"l1": expr, "l2": expr, ...}`` (convenience wrapper over :func:`normal_form`).

    Parameters
    ----------
    system : System
        The model.
    order : int, default 3
        ``l_j`` is computed for ``2 j + 1 <= order``.
    **kwargs
        Passed to :func:`normal_form` (``symbolic``, ``hopf``, ``exact``, ...).

    Returns
    -------
    dict of str -> sympy.Expr
        ``l_j = Re c_j(0) / omega``.

    Raises
    ------
    NormalFormError
        As :func:`normal_form`.

    Examples
    --------
    >>> import normalform as nf
    >>> m = nf.System.from_equations(["x", "y"], ["mu*x - y + a*x*y**2", "x + mu*y + y**3"],
    ...                              {"mu": 0, "a": 1}, hopf={"parameter": "mu", "bracket": (-0.5, 0.5)})
    >>> nf.lyapunov_coefficients(m, symbolic="a")
    {'l1': a/4 + 3/4}
    """
    nf = normal_form(system, order, **kwargs)
    return {f"l{j}": nf.lyapunov(j) for j in range(1, nf.max_j + 1)}


# ---------------------------------------------------------------------- LCO predictor
@dataclass(repr=False, frozen=True)
class LCOPrediction(FrozenResult):
    """Limit cycles born at the Hopf point, as series in ``mu = parameter - p_c``.

    From the normal form in polar coordinates, ``r' = r (Re lambda(mu) + sum_j Re c_j(mu)
    r^{2j})``: ``r^2 = -Re lambda'(0) mu / Re c1(0) + ...`` (Kuznetsov 2004, Sec. 3.5); the
    state's first harmonic is ``2 r |q_i|`` to leading order (paper 001, Sec. 3).

    Attributes
    ----------
    normal_form : NormalForm
        The normal form it was computed from.
    side : {"above", "below"}
        The LCO exists for ``parameter > p_c`` ("above") or ``< p_c`` ("below").
    stable : bool
        Supercritical LCOs are stable, subcritical ones unstable (near p_c).
    radius_squared : tuple of sympy.Expr
        ``rho(mu) = r^2 = sum_{m>=1} rho_m mu^m`` (``rho_1 = -Re lambda'(0) / Re c1(0)``).
    frequency : tuple of sympy.Expr
        ``Omega(mu) = sum_m Omega_m mu^m`` (rad per unit time).
    harmonics : dict state -> tuple of sympy.Expr
        ``S_i(mu)`` with first-harmonic complex amplitude ``a_i = r S_i(mu)``; amplitude ``2 r |S_i|``.
    amplitude_coefficient : dict state -> float
        ``2 |q_i| |rho_1|^(1/(2 power))``: amplitude of state i ~ coefficient *
        ``|parameter - p_c|^amplitude_exponent``.
    n_terms : int
        Number of consistent terms of ``rho`` (``floor((order - 1) / 2)``; 1 at a degenerate point).
    power : int
        ``k`` when ``l_k`` decides (:mod:`normalform.forms`): ``rho^k = sum_m rho_m mu^m``,
        1 at a generic Hopf point, 2 at a Bautin point (``l1 = 0``; then
        ``r^4 = -Re lambda'(0) mu / Re c2(0)`` to leading order, amplitude ~ ``|mu|^(1/4)``,
        Kuznetsov, *Elements*, Sec. 8.3).  For ``power > 1`` only the leading term is given
        (``radius_squared = (rho_1,)``, ``frequency = (omega,)``, harmonics ``q``).

    See Also
    --------
    NormalForm.lco : computes it.
    continue_from_hopf : the cycles by collocation, to check the prediction.

    Examples
    --------
    ``x'' - (mu - x^2) x' + x = 0`` has a stable cycle of amplitude ``2 sqrt(mu)``:

    >>> import normalform as nf
    >>> vdp = nf.System.from_mechanical(["x"], [[1]], [["-mu"]], [[1]], N=["x**2*x_dot"],
    ...                                 parameters={"mu": 0}, name="vdp",
    ...                                 hopf={"parameter": "mu", "bracket": (-0.5, 0.5)})
    >>> lco = nf.normal_form(vdp).lco()
    >>> lco.side, lco.stable, lco.amplitude_expr("x")
    ('above', True, 2*sqrt(mu))
    >>> round(float(lco.amplitude("x", 0.04)), 9)
    0.4
    """

    normal_form: NormalForm = field(repr=False)
    side: str
    stable: bool
    radius_squared: tuple
    frequency: tuple
    harmonics: Mapping[str, tuple] = field(repr=False)
    amplitude_coefficient: Mapping[str, float]
    n_terms: int
    power: int = 1

    @property
    def amplitude_exponent(self) -> float:
        """The amplitude grows like ``|mu|^amplitude_exponent`` (1/2 generic, 1/4 Bautin)."""
        return 1.0 / (2 * self.power)

    def _mu_series(self, coeffs, start=0):
        return sp.Add(*[c * MU ** (m + start) for m, c in enumerate(coeffs)])

    def _rho_power_expr(self) -> sp.Expr:
        """``rho^power`` as a series in mu."""
        return self._mu_series(self.radius_squared, start=1)

    def radius_squared_expr(self) -> sp.Expr:
        """``rho(mu) = r^2`` (a series in mu; ``(rho_1 mu)^(1/power)`` at a degenerate point)."""
        e = self._rho_power_expr()
        return e if self.power == 1 else e ** sp.Rational(1, self.power)

    def frequency_expr(self) -> sp.Expr:
        """``Omega(mu)``, the cycle's angular frequency, as a series in mu.

        Returns
        -------
        sympy.Expr
            ``omega + Omega_1 mu + ...``.
        """
        return self._mu_series(self.frequency)

    def amplitude_expr(self, state: str) -> sp.Expr:
        """First-harmonic amplitude ``2 sqrt(rho(mu)) |S_i(mu)|`` as an expression in mu.

        Parameters
        ----------
        state : str
            A state name.

        Returns
        -------
        sympy.Expr
            The amplitude.

        Raises
        ------
        ParameterError
            ``state`` is not a state.
        """
        if state not in self.harmonics:
            raise ParameterError(f"{state!r} is not a state; states are {list(self.harmonics)}.")
        return 2 * sp.sqrt(self.radius_squared_expr()) * sp.Abs(self._mu_series(self.harmonics[state]))

    def kernel(self, what: str = "amplitude", state: str | None = None):
        """A compiled vectorised callable ``f(parameter_value, **symbolic_values)``.

        ``what`` is ``"amplitude"`` (first harmonic of ``state``), ``"radius"`` or
        ``"frequency"``.  NaN where no LCO exists (``rho(mu) < 0``: the wrong side of p_c).

        Parameters
        ----------
        what : {"amplitude", "radius", "frequency"}
            The quantity, default ``"amplitude"``.
        state : str, optional
            The state (needed for ``"amplitude"``).

        Returns
        -------
        callable
            ``f(parameter_value, **symbolic_values) -> ndarray``.

        Raises
        ------
        ParameterError
            ``state`` is not a state.
        OptionError
            Unknown ``what``.
        """
        nf = self.normal_form
        if what == "amplitude" and state not in self.harmonics:
            raise ParameterError(f"{state!r} is not a state; states are {list(self.harmonics)}.")
        if what not in ("amplitude", "radius", "frequency"):
            raise OptionError("what must be 'amplitude', 'radius' or 'frequency'.")
        P = sp.Symbol("P_", real=True)
        shift = {MU: P - sp.Float(nf.value, 17)}
        exprs = [self._rho_power_expr().xreplace(shift)]
        if what == "amplitude":
            exprs.append(self._mu_series(self.harmonics[state]).xreplace(shift))
        elif what == "frequency":
            exprs.append(self.frequency_expr().xreplace(shift))
        syms = list(nf.symbolic)
        kern = compile_expressions(exprs, [P, *syms], f"lco.{what}")
        names = [s.name for s in syms]
        defaults = {s.name: float(nf.defaults[s]) for s in syms}

        def f(parameter_value, **values):
            bad = set(values) - set(names)
            if bad:
                raise ParameterError(f"{sorted(bad)} are not symbolic parameters of this prediction {names}.")
            args = [np.asarray(values.get(nm, defaults[nm]), dtype=float) for nm in names]
            out = kern(np.asarray(parameter_value, dtype=float), *args)
            rho = np.real(out[0])
            with np.errstate(invalid="ignore"):
                r = np.where(rho >= 0, np.abs(rho), np.nan) ** (1.0 / (2 * self.power))
            if what == "radius":
                return r
            if what == "frequency":
                return np.where(np.isnan(r), np.nan, np.real(out[1]))
            return 2 * r * np.abs(out[1])

        f.__doc__ = f"{what} of the LCO of {nf.system.name} against {nf.parameter} (keywords: {names})"
        return f

    def amplitude(self, state: str, parameter_value, **values):
        """First-harmonic amplitude of ``state`` at the given parameter value(s).

        Parameters
        ----------
        state : str
            A state name.
        parameter_value : float or array_like
            Value(s) of the bifurcation parameter (not ``mu``).
        **values
            Values of symbolic parameters.

        Returns
        -------
        ndarray
            The amplitude, NaN on the side without cycles.
        """
        return self.kernel("amplitude", state)(parameter_value, **values)

    def to_dict(self) -> dict:
        """The ``"lco"`` entry of the JSON report.

        Returns
        -------
        dict
            Side, stability, power, exponent, coefficients and the series.
        """
        nf = self.normal_form
        return {
            "side": self.side,
            "stable": self.stable,
            "power": self.power,
            "amplitude_exponent": self.amplitude_exponent,
            "amplitude_coefficient": dict(self.amplitude_coefficient),
            "radius_squared_series": [{"mu_power": m + 1, "expr": _sstr(c), "value": nf.evaluate(c).real}
                                      for m, c in enumerate(self.radius_squared)],
            "frequency_series": [{"mu_power": m, "expr": _sstr(c), "value": nf.evaluate(c).real}
                                 for m, c in enumerate(self.frequency)],
        }


def _sstr(e) -> str:
    return sp.sstr(e, full_prec=False)


def _lco(nf: NormalForm) -> LCOPrediction:
    crit = nf.criticality_info
    if crit.verdict == "degenerate":
        raise DegenerateError(
            f"every computed Lyapunov coefficient vanishes: the LCO amplitude does not follow from order {nf.order} "
            f"(possibly a Bautin point, where l2 decides). {crit.note}."
        )
    if crit.deciding > 1:
        return _lco_leading(nf, crit.deciding, crit.verdict)
    kind = crit.verdict
    cm = nf.manifold
    order, w = cm.order, cm.mu_weight
    N = max(1, (order - 1) // 2)
    rho = sp.symbols(f"rho_1:{N + 1}")
    rho_series = sum(r * MU ** (m + 1) for m, r in enumerate(rho))
    # a_{j,l}: Re parts (lambda for j = 0)
    eq = sp.Integer(0)
    Im_terms = sp.Integer(0)
    for l, c in enumerate(nf.eigenvalue):
        if 1 <= l <= N:
            eq += _real_part(c) * MU**l
        if l <= N:
            Im_terms += _imag_part(c) * MU**l
    for (j, l), c in nf.coefficients.items():
        if j + l <= N:
            eq += _real_part(c) * MU**l * rho_series**j
            Im_terms += _imag_part(c) * MU**l * rho_series**j
    eq = sp.expand(eq)
    sol = {}
    for m in range(1, N + 1):
        cm_ = sp.expand(eq.coeff(MU, m).xreplace(sol))
        r = rho[m - 1]
        beta = cm_.coeff(r, 1)  # = Re c1(0): the equation is linear in rho_m
        alpha = cm_.coeff(r, 0)
        if beta == 0:
            raise DegenerateError(f"cannot solve for the mu^{m} term of the LCO radius (Re c1 = 0).")
        sol[r] = sp.cancel(-alpha / beta) if nf.exact else -alpha / beta
    rho_coeffs = tuple(sol[r] for r in rho)
    Im_terms = sp.expand(Im_terms.xreplace(sol))
    freq = tuple(sp.cancel(Im_terms.coeff(MU, m)) if nf.exact else Im_terms.coeff(MU, m) for m in range(0, N + 1))
    # first harmonics through the center manifold: S_i = sum_{k,l} h_{k+1,k,l,i} rho^k mu^l (k + l <= N - 1)
    rho_expr = sum(c * MU ** (m + 1) for m, c in enumerate(rho_coeffs))
    harmonics = {}
    states = cm.system.state_names
    for i, s in enumerate(states):
        S = sp.Integer(0)
        for k in range(0, N):
            for l in range(0, N - k):
                if 2 * k + 1 + w * l > order:
                    continue
                h = cm.normalised_coefficient(cm.H[i], k + 1, k, l, reduced=False)
                if h != 0:
                    S += h * rho_expr**k * MU**l
        S = sp.expand(S)
        harmonics[s] = tuple(S.coeff(MU, m) for m in range(0, N))
    rho1 = nf.evaluate(rho_coeffs[0]).real
    side = "above" if rho1 > 0 else "below"
    lead = {s: 2 * abs(nf.evaluate(harmonics[s][0])) * math.sqrt(abs(rho1)) for s in states}
    return LCOPrediction(
        normal_form=nf, side=side, stable=(kind == "supercritical"), radius_squared=rho_coeffs, frequency=freq,
        harmonics=harmonics, amplitude_coefficient=lead, n_terms=N,
    )


def _lco_leading(nf: NormalForm, k: int, kind: str) -> LCOPrediction:
    """Leading-order cycle where ``l_1 .. l_{k-1}`` vanish and ``l_k`` decides:
    ``r' = r (Re lambda'(0) mu + Re c_k(0) r^{2k})`` gives ``rho^k = -Re lambda'(0) mu / Re c_k(0)``."""
    cm = nf.manifold
    if len(nf.eigenvalue) < 2:
        raise DegenerateError("the normal form has no mu-dependence of lambda (order too low).")
    lam1 = _real_part(nf.eigenvalue[1])
    ck = _real_part(nf.c(k))
    rho1 = sp.cancel(-lam1 / ck) if nf.exact else -lam1 / ck
    if nf.evaluate(lam1).real == 0:
        raise DegenerateError("Re lambda'(0) = 0: the Hopf point is not transversal; no LCO prediction.")
    states = cm.system.state_names
    harmonics = {s: (cm.normalised_coefficient(cm.H[i], 1, 0, 0, reduced=False),) for i, s in enumerate(states)}
    val = nf.evaluate(rho1).real
    lead = {s: 2 * abs(nf.evaluate(harmonics[s][0])) * abs(val) ** (1.0 / (2 * k)) for s in states}
    return LCOPrediction(
        normal_form=nf, side="above" if val > 0 else "below", stable=(kind == "supercritical"), radius_squared=(rho1,),
        frequency=(nf._omega_expr(),), harmonics=harmonics, amplitude_coefficient=lead, n_terms=1, power=k,
    )


# ---------------------------------------------------------------------- report entries
def _report_entries(nf: NormalForm) -> dict:
    def entry(expr):
        v = nf.evaluate(expr)
        return {"expr": _sstr(expr), "value": v.real}

    def centry(expr, **extra):
        v = nf.evaluate(expr)
        return {**extra, "expr": _sstr(expr), "value": [v.real, v.imag]}

    crit = nf.criticality_info
    out = {
        "lyapunov": {f"l{j}": entry(nf.lyapunov(j)) for j in range(1, nf.max_j + 1)},
        "criticality": crit.verdict,
        "criticality_note": crit.note,
        "degeneracy": crit.degeneracy,
        "criticality_rule": crit.to_dict(),
        "normal_form": {
            "kind": "classical",
            "order": nf.order,
            "mu_weight": nf.manifold.mu_weight,
            "parameter": nf.parameter,
            "mu": f"{nf.parameter} - {nf.value!r}",
            "symbolic": [s.name for s in nf.symbolic],
            "exact": nf.exact,
            "equation": "w' = lambda(mu) w + sum_j c_j(mu) w |w|^(2j)",
            "eigenvalue": [centry(c, mu_power=l) for l, c in enumerate(nf.eigenvalue)],
            "coefficients": [centry(c, j=j, mu_power=l) for (j, l), c in sorted(nf.coefficients.items())],
            "invariance_residual": nf.manifold.residual,
            "convention": CONVENTION,
        },
    }
    if crit.verdict != "degenerate":
        out["lco"] = nf.lco().to_dict()
    else:
        out["lco"] = {"status": crit.note}
    out["checks"] = {k: dict(v) for k, v in nf.checks.items()}
    out["validity_warnings"] = nf.validity_warnings
    return out
