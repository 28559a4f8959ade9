"""Parameter-dependent center manifold at a Hopf point, by the projection method.

At a simple Hopf point ``(x0, p0)`` of ``x' = f(x, p)`` write ``x = x0 + y``,
``p = p0 + mu`` (suspended as ``mu' = 0``) and ``f = A y + G(y, mu)``.  The center manifold
is parametrised as

    y = H(z, zbar, mu) = q z + conj(q) zbar + sum h_{jkl} z^j zbar^k mu^l,
    z' = R(z, zbar, mu) = i omega z + sum r_{jkl} z^j zbar^k mu^l,

and the invariance equation ``A H + G(H, mu) = H_z R + H_zbar conj(R)`` is solved degree
by degree in the original coordinates (Kuznetsov, *Elements of Applied Bifurcation
Theory*, 3rd ed., Sec. 8.7; Beyn, Champneys, Doedel, Govaerts, Kuznetsov, Sandstede,
*Handbook of Dynamical Systems* 2 (2002), Sec. 4.2): at the monomial ``(j, k, l)``

    (A - i omega (j - k) I) h_{jkl} - q r_{jkl} - conj(q) conj(r_{kjl}) = E_{jkl},      (*)

where ``E_{jkl} = [H_z R + H_zbar conj(R)]_{jkl} - [G(H, mu)]_{jkl}`` collects products of
lower-order terms.  Only linear solves with ``A - i kappa omega I`` and bordered systems
with the critical eigenvectors are needed; the stable part is never diagonalised.

Two choices of the free parts (``style``):

* ``"normal_form"`` (default): ``r_{jkl} = 0`` unless ``j - k = 1`` and
  ``<p, h_{jkl}> = 0`` for those; then ``R`` *is* the classical Poincare normal form
  ``z' = lambda(mu) z + sum_j c_j(mu) z |z|^{2j}`` (Kuznetsov's convention for ``c_2``:
  ``h_{21}`` orthogonal to ``p``);
* ``"graph"``: ``<p, h> = <conj(p), h> = 0`` for every nonlinear ``h`` (the manifold is a
  graph over the center eigenspace, as in paper 001, Appendix A), and ``R`` is the
  general reduced dynamics ``r_{jkl} = -<p, E_{jkl}>``.

The equilibrium shift ``h_{00l}`` is solved in full in both styles, so ``z = 0`` stays the
equilibrium.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import numpy as np
import scipy.linalg as sla
import sympy as sp
from sympy.polys.matrices import DomainMatrix

from .._frozen import FrozenResult, freeze, jsonable
from ..errors import (
    DefectivePairError,
    ModelError,
    NotAHopfPointError,
    OptionError,
    ParameterError,
    ResonanceError,
    UnsupportedFunctionError,
)
from ._jets import SUPPORTED_FUNCTIONS, JetRing, NotExact, ParameterNotPolynomial, expand, unsupported_functions
from ..convention import CONVENTION
from ..equilibria._hopf_point import DefectiveHopfPoint, HopfPoint
from ..equilibria._search import hopf_point
from ..model._system import System
from ._series import DomainField, FloatField, Series, SeriesRing
from ..model._kernels import system_kernels

__all__ = ["CenterManifold", "center_manifold", "CERTIFICATE_ORDER_TOL"]

#: The certificate passes when the observed order in eps is at least the expected one minus this.
CERTIFICATE_ORDER_TOL = 0.25


@dataclass(repr=False, frozen=True)
class CenterManifold(FrozenResult):
    """Center manifold and reduced dynamics at a Hopf point (see the module docstring).

    The series are stored in the internal parametrisation ``y = q0 z + ...`` with the
    eigenvector ``q0`` kept in the results; for exact models ``q0`` is exact (its
    largest component is 1) and ``<q0, q0> = q_norm2``.  The pinned convention uses
    ``q = q0 / sqrt(q_norm2)``: a coefficient of ``z^j zbar^k`` of ``R`` scales by
    ``q_norm2^((1 - j - k)/2)`` and one of ``H`` by ``q_norm2^(-(j + k)/2)``
    (:meth:`normalised_coefficient` does it).

    Attributes
    ----------
    system : System
        The model.
    hopf : HopfPoint
        Its Hopf point.
    order : int
        Truncation (weighted degree).
    mu_weight : int
        Weight of ``mu``.
    style : {"normal_form", "graph"}
        Choice of the free parts (module docstring).
    symbolic : tuple of sympy.Symbol
        Parameters kept symbolic.
    H : tuple of Series
        The manifold ``H(z, zbar, mu)``, one series per state.
    R : Series
        The reduced dynamics ``R(z, zbar, mu)``.
    q0, p0 : numpy arrays, or SymPy matrices when exact
        Critical eigenvectors used.
    q_norm2 : number
        ``<q0, q0>``.
    exact : bool
        Whether the series were computed in exact arithmetic.
    residual : float
        Max ``|coefficient|`` of the invariance-equation residual up to ``order`` (exactly 0
        for exact models); a consistency check of the series against the *expansion*, see
        :meth:`certificate` for the check against the model's own ``f``.
    ring : SeriesRing
        The truncated series ring the series live in.
    omega_expr : sympy.Expr or None
        ``omega`` as an expression (symbolic when the linear part is).
    diagnostics : mapping
        Timings, condition numbers of the linear solves.
    taylor : tuple
        The expansion ``G`` of ``f(x0 + y, p0 + mu)`` minus its linear part (per equation,
        ``alpha -> Series``), as the recursion used it.
    point : tuple
        ``(x0, p0)`` in floating point, the expansion point (the snapped exact point when
        exact).
    parameter_values : mapping
        Every parameter's value at the point (symbolic ones at their defaults).

    See Also
    --------
    center_manifold : computes it.
    normal_form : reads the normal form from it.

    Examples
    --------
    For the planar oracle the reduced dynamics is ``z' = (mu + i) z + c1 z^2 zbar`` with
    ``c1 = 1`` for ``<q, q> = 1`` (Guckenheimer-Holmes (3.4.11) gives ``l1 = 1``):

    >>> import normalform as nf
    >>> planar = nf.System.from_equations(
    ...     ["x", "y"], ["mu*x - y + x*y**2", "x + mu*y + y**3"], {"mu": 0},
    ...     name="planar", hopf={"parameter": "mu", "bracket": (-0.5, 0.5)})
    >>> cm = nf.center_manifold(planar, 3)
    >>> cm.exact, cm.residual, cm.parameter, cm.omega
    (True, 0.0, 'mu', 1.0)
    >>> cm.normalised_coefficient(cm.R, 2, 1, 0, reduced=True)
    1
    >>> cm.certificate()["ok"]
    True
    """

    system: System = field(repr=False)
    hopf: HopfPoint = field(repr=False)
    order: int
    mu_weight: int
    style: str
    symbolic: tuple
    H: tuple = field(repr=False)
    R: Series = field(repr=False)
    q0: Any = field(repr=False)
    p0: Any = field(repr=False)
    q_norm2: Any = field(repr=False)
    exact: bool
    residual: float
    ring: SeriesRing = field(repr=False)
    omega_expr: Any = field(repr=False, default=None)
    diagnostics: Mapping[str, Any] = field(repr=False, default_factory=dict)
    taylor: tuple = field(repr=False, default=())
    point: tuple = field(repr=False, default=None)
    parameter_values: Mapping[str, float] = field(repr=False, default_factory=dict)

    @property
    def parameter(self) -> str:
        """The bifurcation parameter."""
        return self.hopf.parameter

    # numeric views -------------------------------------------------------------------
    def _number(self, c) -> complex:
        f = self.ring.field
        if not f.exact:
            return complex(c)
        if hasattr(c, "x") and hasattr(c, "y"):  # a Gaussian rational
            return complex(float(c.x), float(c.y))
        e = f.to_sympy(c)
        if e.free_symbols:
            e = e.xreplace({s: self.system.defaults[s.name] for s in self.symbolic})
        return complex(sp.N(e))

    def _vector_entry(self, v) -> complex:
        if isinstance(v, sp.Basic):
            if v.free_symbols:
                v = v.xreplace({s: self.system.defaults[s.name] for s in self.symbolic})
            return complex(sp.N(v))
        return complex(v)

    def numeric_terms(self, series: Series, absolute: bool = False) -> dict:
        """``{(j, k, l): coefficient}`` with symbolic parameters at their defaults.

        Parameters
        ----------
        series : Series
            One of :attr:`H` or :attr:`R`.
        absolute : bool, default False
            Give the sum of the absolute values of the parameter monomials instead of the
            complex coefficient.

        Returns
        -------
        dict of (int, int, int) -> complex or float
            Coefficient of ``z^j zbar^k mu^l`` (internal parametrisation ``q0``).
        """
        ring = series.ring
        defaults = [float(self.system.defaults[s.name]) for s in ring.params]
        out: dict = {}
        for key, c in series.terms.items():
            w = 1.0
            if defaults:
                for d, e in zip(defaults, ring.unpack(key)[3:]):
                    w *= d ** e
            v = self._number(c) * w
            jkl = ring.jkl(key)
            out[jkl] = out.get(jkl, 0) + (abs(v) if absolute else v)
        return out

    def coefficient_scales(self) -> dict:
        """Size of the terms that make up each coefficient of ``R`` (for ``<q, q> = 1``).

        Every reduced coefficient is ``r_jkl = -<p0, E_jkl>`` (module docstring, (*)), where
        ``E_jkl`` sums products of lower-order coefficients of ``G``, ``H`` and ``R``.  The same
        sums with every coefficient replaced by its absolute value (a majorant series) give
        ``M_jkl >= |E_jkl|`` componentwise; the scale is ``sum_i |p0_i| M_jkl,i`` times the
        normalisation factor of :meth:`normalised_coefficient`.  ``|r_jkl| <= scale``, with
        near-equality unless the terms cancel.  Returns ``{(j, k, l): scale}``.
        """
        cache = self.__dict__.get("_scales")
        if cache is not None:
            return cache
        fring = SeriesRing(FloatField(), self.order, self.mu_weight, ())

        def absolute(series):
            t = self.numeric_terms(series, absolute=True)
            return Series(fring, {fring.key(*jkl): complex(v) for jkl, v in t.items()})

        H = [absolute(h) for h in self.H]
        R = absolute(self.R)
        G = []
        for Gi in self.taylor:
            d = {}
            for alpha, coef in Gi.items():
                v = sum(self.numeric_terms(coef, absolute=True).values())
                if v:
                    d[alpha] = Series(fring, {0: complex(v)})
            G.append(d)
        mu_s = fring.monomial(0, 0, 1)
        Gh = _compose(G, H, mu_s, self.order, fring)
        lin = (fring.key(1, 0, 0), fring.key(0, 1, 0))
        pabs = np.abs(np.array([self._vector_entry(v) for v in self.p0], dtype=complex))
        Rc = R.conj()
        total: dict = {}
        for i in range(self.system.n):
            Hn = Series(fring, {k: c for k, c in H[i].terms.items() if k not in lin})
            M = Gh[i] + Hn.diff_z(0).mul(R) + Hn.diff_z(1).mul(Rc)
            for key, c in M.terms.items():
                total[key] = total.get(key, 0.0) + pabs[i] * abs(c)
        qn2 = abs(self._number(self.q_norm2))
        out = {}
        for key, v in total.items():
            j, k, l = fring.jkl(key)
            out[(j, k, l)] = float(v) * qn2 ** ((1 - j - k) / 2)
        out = self.__dict__["_scales"] = freeze(out)  # a cache on the frozen result (read-only too)
        return out

    def certificate(self, eps_max: float = 0.5, n_eps: int = 30, n_theta: int = 7,
                    mu_multipliers: Sequence[float] = (-1.0, 0.0, 1.0), margin: float = 100.0,
                    window: int = 4) -> dict:
        """The invariance equation checked against the model's own ``f`` (not the expansion).

        On ``z = eps e^{i theta}``, ``mu = m eps^mu_weight`` the residual

            rho(eps) = max_{theta, m} || f(x0 + H(z, zbar, mu), p0 + mu)
                                          - H_z R(z, zbar, mu) - H_zbar conj(R(z, zbar, mu)) ||_inf

        (``R`` the full reduced dynamics, ``i omega z`` included) must scale like
        ``eps^(K+1)`` at order ``K``: every term of weighted degree ``<= K`` cancels.  ``f`` is
        compiled from the model's expressions (:func:`normalform.model.system_kernels`), so
        a wrong expansion, a wrong coefficient or a wrong equilibrium leaves a term of lower
        degree and shows up as a lower observed order.

        ``eps`` runs over ``eps_max 2^(-j/2)``, ``j < n_eps``; points whose residual is below
        ``margin`` times the round-off floor are not used.  The floor is the larger of
        ``64 u`` times the size of the terms and the noise: the residual seen at the three
        smallest ``eps`` (where only round-off is left: it catches cancellation inside ``f``,
        e.g. ``log(1 + x y)``) or ``2 ||f(x0, p0)||`` (the Newton residue), capped at ``1e-11``
        times the size of the terms at ``eps_max`` (so a wrong equilibrium, a residual that does
        not decrease, is never taken for round-off).  The observed order is the least-squares
        slope of ``log rho`` against ``log eps`` over the ``window`` smallest usable ``eps``.
        The check passes when ``observed >= expected - 0.25`` (:data:`CERTIFICATE_ORDER_TOL`; a
        correct expansion gives the expected order to a few hundredths), or when the residual
        is at round-off for every ``eps`` (then ``observed_order`` is None).

        Sensitivity: an error ``delta`` in a coefficient of degree ``d <= K`` leaves a term
        ``~ delta eps^d``; it is seen when it exceeds the true residual ``C eps^(K+1)`` at the
        smallest usable ``eps`` (limited by double precision: ``eps ~ 1e-3..1e-2``).  Errors in
        the expansion or the equilibrium (degree 0..2) are always far above; small errors in
        the top coefficients are the cross-check's business (:func:`normalform.forms.invariant_cross_check`).

        Parameters
        ----------
        eps_max : float, default 0.5
            Largest ``eps``.
        n_eps : int, default 30
            Number of ``eps`` values.
        n_theta : int, default 7
            Number of angles ``theta``.
        mu_multipliers : sequence of float, default (-1, 0, 1)
            The values ``m`` of ``mu = m eps^mu_weight``.
        margin : float, default 100
            Points below ``margin`` times the round-off floor are not used.
        window : int, default 4
            Number of smallest usable ``eps`` in the fit.

        Returns
        -------
        dict
            ``eps``, ``residual`` (the fitted window), ``observed_order``,
            ``expected_order``, ``ok``, ``floor`` and ``note``.
        """
        n = self.system.n
        w = self.mu_weight
        x0, p0 = self.point if self.point is not None else (tuple(self.hopf.equilibrium), float(self.hopf.value))
        x0 = np.asarray(x0, dtype=float)
        eps = eps_max * 2.0 ** (-np.arange(n_eps) / 2)
        th = 2 * np.pi * (np.arange(n_theta) + 0.3) / n_theta
        mm = np.asarray(mu_multipliers, dtype=float)
        E, T, Mm = np.meshgrid(eps, th, mm, indexing="ij")
        z = (E * np.exp(1j * T)).ravel()
        zb = z.conj()
        mu = (Mm * E ** w).ravel()

        # every series as a coefficient row over one table of monomials z^j zbar^k mu^l
        rows = {"H": [], "Hz": [], "Hzb": []}
        monos: dict = {}

        def row(terms):
            out = {}
            for jkl, c in terms.items():
                if c != 0:
                    out[monos.setdefault(jkl, len(monos))] = c
            return out

        for h in self.H:
            t = self.numeric_terms(h)
            rows["H"].append(row(t))
            rows["Hz"].append(row({(j - 1, k, l): c * j for (j, k, l), c in t.items() if j}))
            rows["Hzb"].append(row({(j, k - 1, l): c * k for (j, k, l), c in t.items() if k}))
        Rrow = row(self.numeric_terms(self.R))
        Rrow[monos.setdefault((1, 0, 0), len(monos))] = Rrow.get(monos[(1, 0, 0)], 0) + 1j * float(self.hopf.omega)
        top = max((max(jkl) for jkl in monos), default=0) + 1
        zp, zbp, mup = (np.array([v ** e for e in range(top)]) for v in (z, zb, mu.astype(complex)))
        table = np.empty((len(monos), z.size), dtype=complex)
        for (j, k, l), i in monos.items():
            table[i] = zp[j] * zbp[k] * mup[l]

        def matrix(rws):
            C = np.zeros((len(rws), len(monos)), dtype=complex)
            for r, d in enumerate(rws):
                for i, c in d.items():
                    C[r, i] = c
            return C

        Hv, Hz, Hzb = (matrix(rows[k]) @ table for k in ("H", "Hz", "Hzb"))
        Rv = (matrix([Rrow]) @ table)[0]
        kern = system_kernels(self.system)
        names = [p.name for p in self.system.parameters]
        at = self.parameter_values or {}
        pvals = [float(at[nm]) if nm in at else float(self.system.defaults[nm]) for nm in names]
        pvals = [np.full(z.shape, v) for v in pvals]
        pvals[names.index(self.parameter)] = p0 + mu
        X = x0[:, None] + Hv.real
        with np.errstate(all="ignore"):
            F = np.asarray(kern.f(list(X), pvals), dtype=complex).reshape(n, -1)
            F0 = np.asarray(kern.f(list(x0), [float(v[0]) if i != names.index(self.parameter) else p0
                                               for i, v in enumerate(pvals)]), dtype=complex).reshape(n)
        flow = Hz * Rv[None, :] + Hzb * Rv.conj()[None, :]
        res = np.abs(F - flow).max(axis=0).reshape(E.shape).max(axis=(1, 2))
        size = (np.abs(F) + np.abs(Hz * Rv[None, :]) + np.abs(Hzb * Rv.conj()[None, :]) + np.abs(Hv.imag)
                ).max(axis=0).reshape(E.shape).max(axis=(1, 2))
        finite = np.isfinite(res)
        tail = res[-3:][np.isfinite(res[-3:])]
        ref = size[np.isfinite(size)]
        seen = max(float(tail.max()) if tail.size else 0.0, 2 * float(np.max(np.abs(F0))))
        noise = min(seen, 1e-11 * float(ref[0]) if ref.size else 0.0)
        floor = np.maximum(64 * np.finfo(float).eps * size, noise)
        usable = finite & (res > margin * floor)
        idx = np.flatnonzero(usable)
        K = int(self.order)
        out = {"expected_order": K + 1, "mu_multipliers": [float(v) for v in mm], "n_theta": int(n_theta)}
        if idx.size == 0:
            ok = bool(np.all(finite))
            out.update(eps=[float(e) for e in eps[:window]], residual=[float(r) for r in res[:window]],
                       observed_order=None, ok=ok, floor=float(floor[0]),
                       note="residual at round-off level for every eps (the manifold is exact to this order)"
                       if ok else "the model's f is not finite on the manifold")
            return out
        # the window: the smallest usable eps (they are the most asymptotic)
        last = idx[-1]
        first = last
        while first - 1 >= 0 and usable[first - 1] and last - first + 1 < window:
            first -= 1
        sel = np.arange(first, last + 1)
        le, lr = np.log(eps[sel]), np.log(res[sel])
        if sel.size >= 2:
            slope = float(np.polyfit(le, lr, 1)[0])
        else:
            slope = None
        ok = slope is not None and slope >= K + 1 - CERTIFICATE_ORDER_TOL
        out.update(eps=[float(e) for e in eps[sel]], residual=[float(r) for r in res[sel]],
                   observed_order=slope, ok=bool(ok), floor=float(floor[sel[-1]]),
                   note=(f"residual ~ eps^{slope:.2f} (expected eps^{K + 1})" if slope is not None
                         else "only one eps above round-off: order not resolved"))
        return out

    @property
    def omega(self):
        """The Hopf frequency ``omega``."""
        return self.hopf.omega

    def normalised_coefficient(self, series: Series, j: int, k: int, l: int, reduced: bool) -> sp.Expr:
        """Coefficient of ``z^j zbar^k mu^l`` for ``<q, q> = 1`` as a SymPy expression.

        Parameters
        ----------
        series : Series
            One of :attr:`H` or :attr:`R`.
        j, k, l : int
            Powers of ``z``, ``zbar`` and ``mu``.
        reduced : bool
            True for a coefficient of ``R`` (scales by ``q_norm2^((1 - j - k)/2)``), False for
            one of ``H`` (``q_norm2^(-(j + k)/2)``).

        Returns
        -------
        sympy.Expr
            The coefficient in the pinned convention.
        """
        c = series.coefficient(j, k, l).param_expr()
        s = self.ring.field.to_sympy(self.q_norm2)
        power = sp.Rational(1 - j - k, 2) if reduced else sp.Rational(-(j + k), 2)
        return sp.simplify(c * s**power) if self.exact else c * s**power

    def reduced_dynamics(self) -> sp.Expr:
        """``R(z, zbar, mu)`` as a SymPy expression (internal parametrisation ``q0``)."""
        return self.R.to_expr()

    def manifold(self) -> list[sp.Expr]:
        """``H(z, zbar, mu)`` per state as SymPy expressions (internal parametrisation ``q0``)."""
        return [h.to_expr() for h in self.H]

    def __str__(self) -> str:
        return (
            f"CenterManifold({self.system.name}, order {self.order}, style {self.style!r}, "
            f"{'exact' if self.exact else 'floating'}, symbolic {[s.name for s in self.symbolic]}, "
            f"invariance residual {self.residual:.3g})\nConvention: {CONVENTION}"
        )

    def to_dict(self) -> dict:
        """The manifold's key data and diagnostics as JSON data.

        Returns
        -------
        dict
            ``order``, ``style``, ``exact``, ``residual`` (the invariance residual), the Hopf
            point (``HopfPoint.to_dict()``), the number of terms of ``H`` and ``R``, the
            expansion point and parameter values, and the diagnostics.
        """
        return {"model": self.system.name, "order": int(self.order), "mu_weight": int(self.mu_weight),
                "style": self.style, "exact": bool(self.exact), "symbolic": [str(s) for s in self.symbolic],
                "residual": jsonable(self.residual), "hopf": self.hopf.to_dict(),
                "terms": {"H": [len(h) for h in self.H], "R": len(self.R)},
                "point": jsonable(self.point), "parameter_values": jsonable(self.parameter_values),
                "diagnostics": jsonable(self.diagnostics)}

    def _summary(self) -> dict:
        return {"_order": f"order {self.order}", self.hopf.parameter: self.hopf.value, "omega": self.hopf.omega,
                "n": len(self.H), "style": self.style, "exact": bool(self.exact), "residual": self.residual}


# ---------------------------------------------------------------------- set-up
def _symbols_to_keep(system: System, symbolic, parameter: str) -> tuple:
    if symbolic is None:
        return ()
    if isinstance(symbolic, str):
        symbolic = [s.strip() for s in symbolic.split(",") if s.strip()]
    out = []
    for name in symbolic:
        sym = system.parameter(name)  # ParameterError if unknown
        if sym.name == parameter:
            raise ParameterError(
                f"{sym.name!r} is the bifurcation parameter; it enters as mu = {sym.name} - {sym.name}_c "
                "and cannot also be kept symbolic."
            )
        if sym not in out:
            out.append(sym)
    return tuple(out)


def _exact_number(v: float, tol: float = 1e-12, max_den: int = 10**6):
    """A rational with a small denominator equal to v within tol, or None."""
    from fractions import Fraction

    fr = Fraction(float(v)).limit_denominator(max_den)
    if abs(float(fr) - float(v)) > tol * max(1.0, abs(float(v))):
        return None
    return sp.Rational(fr.numerator, fr.denominator)


def _is_exact_expr(e: sp.Expr) -> bool:
    """Rational constants only: no floats, no pi/E, no I, no irrational numbers.

    Functions (``sin``, ``exp``, ...) and non-integer powers are allowed: the jet expansion
    decides whether their values at the point are rational (``sin 0 = 0``, ``sqrt 4 = 2``) and
    falls back to floating point otherwise.
    """
    if e.atoms(sp.Float) or e.atoms(sp.NumberSymbol) or e.has(sp.I):
        return False
    return all(a.is_Rational for a in e.atoms(sp.Number))


def _exact_hopf_data(system, hopf, keep, subs_exact):
    """Try to make the Hopf point exact: rational x0, p0 and omega in the coefficient field.

    Returns (x0, p0, omega) with SymPy numbers/expressions, or None if the point is not exact.
    """
    par = system.parameter(hopf.parameter)
    rhs = [e.xreplace(subs_exact) for e in system.rhs]
    if not all(_is_exact_expr(e) for e in rhs):
        return None
    p0 = _exact_number(hopf.value)
    x0 = [_exact_number(v) for v in hopf.equilibrium]
    if p0 is None or any(v is None for v in x0):
        return None
    point = {**dict(zip(system.states, x0)), par: p0}
    if any(sp.expand(e.xreplace(point)) != 0 for e in rhs):
        return None
    from sympy import QQ
    A = sp.Matrix(system.jacobian.xreplace(subs_exact).xreplace(point))
    K = QQ.frac_field(*keep) if keep else QQ
    try:
        Ad = DomainMatrix([[K.from_sympy(A[i, j]) for j in range(system.n)] for i in range(system.n)], A.shape, K)
    except (sp.CoercionFailed, sp.PolificationFailed, ValueError, TypeError):
        return None
    lam = sp.Symbol("lambda_")
    cp = sp.Poly([K.to_sympy(c) for c in Ad.charpoly()], lam)
    W = None
    for fac, mult in sp.factor_list(cp.as_expr(), lam)[1]:
        P = sp.Poly(fac, lam)
        if P.degree() == 2 and P.coeff_monomial(lam) == 0:
            c0 = sp.cancel(P.coeff_monomial(1) / P.LC())
            num = c0.xreplace({s: system.defaults[s.name] for s in keep}) if keep else c0
            if abs(float(sp.N(num)) - hopf.omega**2) <= 1e-8 * max(1.0, hopf.omega**2):
                if mult != 1:
                    return None
                W = c0
                break
    if W is None:
        return None
    if keep:
        # omega must be a rational function of the kept symbols: W a perfect square
        coeff, facs = sp.factor_list(W)
        if any(m % 2 for _, m in facs) or not coeff > 0:
            return None
        root = sp.sqrt(coeff)
        if not root.is_Rational:
            return None
        omega = root * sp.Mul(*[f ** (m // 2) for f, m in facs])
        if float(sp.N(omega.xreplace({s: system.defaults[s.name] for s in keep}))) < 0:
            omega = -omega
        return x0, p0, omega
    omega = sp.sqrt(W)
    if not omega.is_Rational:
        return None
    return x0, p0, omega


def _exact_field(keep):
    """Gaussian rationals, or rational functions over them of the symbols in the linear part."""
    from sympy import QQ_I

    if keep:
        return DomainField(QQ_I.frac_field(*keep))
    return DomainField(QQ_I)


def _taylor(system, par, keep, gen_params, subs, x0, p0, order, mu_weight, field_, ring):
    """Taylor polynomial of f(x0 + y, p0 + mu) minus its linear part, as Series coefficients.

    Expanded by jet arithmetic (:mod:`normalform.manifold`) on the original expressions: exact
    when ``field_`` is exact (the point then is exact: a Newton residue was snapped away by
    :func:`_exact_hopf_data`), in floating point at the given point otherwise.

    Returns a list (per equation) of dicts ``alpha -> Series`` where ``alpha`` is a tuple of
    exponents of ``(y_1 .. y_n, mu)`` and the Series holds the parameter dependence.

    Raises
    ------
    jets.NotExact, jets.ParameterNotPolynomial (handled by the caller)
    """
    from sympy import QQ

    n = system.n
    exact = field_.exact
    carried = tuple(keep) if gen_params else ()
    domain = (QQ.frac_field(*keep) if keep and not gen_params else QQ) if exact else None
    jr = JetRing(n + 1, order, [1] * n + [mu_weight], len(carried), exact=exact, domain=domain)
    num = jr.ops.number
    leaves = {}
    for i, s in enumerate(system.states):
        leaves[s] = jr.variable(i, num(x0[i]))
    leaves[par] = jr.variable(n, num(p0))
    for i, s in enumerate(carried):
        leaves[s] = jr.parameter(i)
    if exact and keep and not gen_params:
        leaves.update({s: s for s in keep})
    for p, v in subs.items():
        leaves[p] = v if exact else float(v)
    jets = expand(list(system.rhs), leaves, jr)
    if exact:
        src = jr.ops.domain
        conv = lambda c: field_.domain.convert_from(c, src)
    else:
        conv = complex
    defaults = [float(system.defaults[s.name]) for s in carried]
    out = []
    for i, jet in enumerate(jets):
        res = 0.0
        for key, c in jet.c[0].items():
            e = jr.unpack(key)
            res += abs(float(c) if not (exact and keep and not gen_params) else complex(sp.N(
                jr.ops.to_sympy(c).xreplace({s: system.defaults[s.name] for s in keep})))) * math.prod(
                d ** pe for d, pe in zip(defaults, e[n + 1:]))
        if res > 1e-10:
            raise NotAHopfPointError(
                f"the symbolic parameter(s) {[s.name for s in keep]} move the equilibrium (d{system.states[i].name}/dt "
                "is not 0 at the Hopf point once they leave their default values), and the center manifold "
                "is expanded about one fixed equilibrium: keep them numeric (not symbolic)"
                if keep else f"f({system.states[i].name}') = {res:.3g} at the Hopf point: x0 is not an equilibrium."
            )
        terms: dict = {}
        for comp in jet.c[1:]:
            for key, c in comp.items():
                e = jr.unpack(key)
                alpha = e[: n + 1]
                if alpha[n] == 0 and sum(alpha[:n]) == 1:
                    continue  # linear part: A
                coeff = conv(c)
                if field_.is_zero(coeff):
                    continue
                s = terms.setdefault(alpha, ring.zero())
                k = ring.key(0, 0, 0, e[n + 1:])
                s.terms[k] = s.terms.get(k, field_.zero) + coeff
        out.append(terms)
    return out


def _compose(G, H, mu_series, maxdeg, ring):
    """G(H, mu) truncated at ``maxdeg`` (monomials of H cached and shared)."""
    variables = list(H) + [mu_series]
    cache: dict = {}

    def mono(alpha):
        r = cache.get(alpha)
        if r is not None:
            return r
        t = max(i for i, a in enumerate(alpha) if a)
        beta = alpha[:t] + (alpha[t] - 1,) + alpha[t + 1:]
        if not any(beta):
            r = variables[t].truncate(maxdeg)
        else:
            r = mono(beta).mul(variables[t], maxdeg)
        cache[alpha] = r
        return r

    out = []
    for Gi in G:
        s = ring.zero()
        for alpha, coef in Gi.items():
            s.iadd(coef.mul(mono(alpha), maxdeg))
        out.append(s)
    return out


# ---------------------------------------------------------------------- linear algebra
class _FloatLinear:
    def __init__(self, A, q, p, omega):
        self.A = np.asarray(A, dtype=complex)
        self.n = self.A.shape[0]
        self.q, self.p, self.omega = np.asarray(q, complex), np.asarray(p, complex), float(omega)
        self._lu = {}
        self.conditions = {}

    def _factor(self, m, bordered_sign):
        key = (m, bordered_sign)
        if key not in self._lu:
            n = self.n
            M = self.A - 1j * m * self.omega * np.eye(n)
            if bordered_sign:
                B = np.zeros((n + 1, n + 1), complex)
                B[:n, :n] = M
                B[:n, n] = bordered_sign * self.q
                B[n, :n] = self.p.conj()
                M = B
            self.conditions[key] = float(np.linalg.cond(M))
            self._lu[key] = sla.lu_factor(M)
        return self._lu[key]

    def solve(self, m, rhs):
        return sla.lu_solve(self._factor(m, 0), rhs)

    def solve_bordered(self, rhs, sign):
        n = self.n
        ext = np.vstack([rhs, np.zeros((1, rhs.shape[1]), complex)])
        sol = sla.lu_solve(self._factor(1, sign), ext)
        return sol[:n], sol[n]

    def pdot(self, E):  # <p, E> column-wise
        return self.p.conj() @ E

    def pbar_dot(self, E):
        return self.p @ E


class _ExactLinear:
    def __init__(self, A, q, p, omega, field_: DomainField):
        K = field_.domain
        self.K, self.field = K, field_
        self.n = A.shape[0]
        conv = lambda e: K.from_sympy(e)
        self.A = DomainMatrix([[conv(A[i, j]) for j in range(self.n)] for i in range(self.n)], (self.n, self.n), K)
        self.q = [conv(v) for v in q]
        self.p = [conv(v) for v in p]
        self.pc = [field_.conj(v) for v in self.p]
        self.qc = [field_.conj(v) for v in self.q]
        self.iomega = K.from_sympy(sp.I * omega)
        self._inv = {}
        self.conditions = {}

    def _inverse(self, m, sign):
        key = (m, sign)
        if key not in self._inv:
            n, K = self.n, self.K
            M = self.A - DomainMatrix.eye(n, K) * (self.iomega * K.from_sympy(sp.Integer(m)))
            if sign:
                rows = M.to_list()
                s = K.from_sympy(sp.Integer(sign))
                rows = [rows[i] + [s * self.q[i]] for i in range(n)] + [self.pc + [K.zero]]
                M = DomainMatrix(rows, (n + 1, n + 1), K)
            if M.det() == K.zero:
                raise ResonanceError(f"A - {m} i omega I is singular: resonance of order {m} (another eigenvalue {m} i omega).")
            self._inv[key] = M.inv()
        return self._inv[key]

    def _apply(self, Minv, cols):
        K = self.K
        X = DomainMatrix(cols, (len(cols), len(cols[0])), K).transpose()
        return (Minv * X).transpose().to_list()

    def solve(self, m, cols):
        return self._apply(self._inverse(m, 0), cols)

    def solve_bordered(self, cols, sign):
        K = self.K
        ext = [c + [K.zero] for c in cols]
        sol = self._apply(self._inverse(1, sign), ext)
        return [s[:-1] for s in sol], [s[-1] for s in sol]

    def pdot(self, col):
        return sum((a * b for a, b in zip(self.pc, col)), self.K.zero)

    def pbar_dot(self, col):
        return sum((a * b for a, b in zip(self.p, col)), self.K.zero)


# ---------------------------------------------------------------------- main entry
def center_manifold(
    system: System,
    order: int = 3,
    *,
    symbolic: Sequence[str] | str | None = None,
    hopf: HopfPoint | None = None,
    style: str = "normal_form",
    mu_weight: int = 1,
    exact: bool | str = "auto",
) -> CenterManifold:
    """Parameter-dependent center manifold and reduced dynamics to weighted order ``order``.

    Parameters
    ----------
    system : System
    order : int
        Weighted degree kept, ``j + k + mu_weight * l <= order``; at least 2.
    symbolic : sequence of parameter names (or "k_a2,k_a3"), optional
        Parameters kept as symbols; all others take their default values.  Parameters that
        enter only nonlinear terms are carried as polynomial variables (fast); parameters in
        the linear part need an exact model (rational-function coefficients).
    hopf : HopfPoint, optional
        The Hopf point (default: :func:`normalform.hopf_point` of the model).
    style : {"normal_form", "graph"}
        Choice of the free parts of ``H`` (module docstring).
    mu_weight : {1, 2}
        Degree of ``mu``: 1 (total degree, as paper 001) or 2 (``mu ~ |z|^2``).
    exact : bool or "auto"
        Exact arithmetic (Gaussian rationals) when the Hopf point is rational: ``"auto"``
        uses it when possible, ``True`` requires it, ``False`` forces floating point.

    Returns
    -------
    CenterManifold
        ``H``, ``R``, the eigenvectors and the checks.

    Raises
    ------
    DefectivePairError
        The imaginary pair is non-semi-simple (e.g. paper 000's airfoil at p_c).
    ResonanceError
        Another eigenvalue on the imaginary axis (zero, or k i omega).
    NonSmoothError
        The right-hand side is not smooth in the states.
    ParameterError
        A name in ``symbolic`` is not a parameter.
    NotAHopfPointError
        ``hopf`` is not a Hopf point of this model.

    See Also
    --------
    normal_form : the classical normal form read from ``R``.
    simplest_normal_form : P. Yu's simplest normal form.

    Examples
    --------
    The planar oracle ``x' = mu x - y + x y^2``, ``y' = x + mu y + y^3``:
    ``R = (mu + i) z + 2 z^2 zbar`` in the internal parametrisation (``<q0, q0> = 2``), i.e.
    ``c1 = 1`` for ``<q, q> = 1``.  The series ``R`` holds the terms beyond ``i omega z``:

    >>> import normalform as nf
    >>> planar = nf.System.from_equations(
    ...     ["x", "y"], ["mu*x - y + x*y**2", "x + mu*y + y**3"], {"mu": 0},
    ...     name="planar", hopf={"parameter": "mu", "bracket": (-0.5, 0.5)})
    >>> cm = nf.center_manifold(planar, 3)
    >>> cm.reduced_dynamics()
    mu*z + 2*z**2*zbar
    >>> cm.normalised_coefficient(cm.R, 2, 1, 0, reduced=True)  # c1 = 2 / <q0, q0>
    1
    """
    _check_options(style, mu_weight, order)
    hopf = _simple_hopf_point(system, hopf)
    par = system.parameter(hopf.parameter)
    keep = _symbols_to_keep(system, symbolic, par.name)
    values = _point_parameter_values(system, hopf, keep, par)
    subs_exact, exact_params, in_linear = _fixed_parameters(system, hopf, keep, values, par)
    linear_has_keep = bool(in_linear)
    exact_data = _exact_data_or_refuse(system, hopf, keep, subs_exact, exact, exact_params, in_linear)
    x0, p0, omega, field_, subs, ring, G = _expansion_or_fallback(
        system, hopf, par, keep, values, subs_exact, linear_has_keep, order, mu_weight, exact, exact_data)
    n = system.n
    if field_.exact:
        lin, qc, qn2, q0_out, p0_out = _exact_linear_data(system, par, keep, subs, x0, p0, omega, field_)
    else:
        lin, qc, qn2, q0_out, p0_out = _float_linear_data(hopf, omega, order)
    H, R, mu_s = _initial_series(ring, field_, qc, n)
    _solve_degree_by_degree(G, H, R, mu_s, ring, lin, field_, style, n, order)
    # ---- certificate: residual of the invariance equation up to `order`
    iw_f = field_.from_sympy(sp.I * omega) if field_.exact else 1j * omega
    residual = _invariance_residual(G, H, R, mu_s, ring, lin, field_, iw_f, n)
    diagnostics = {"solve_conditions": {str(k): v for k, v in getattr(lin, "conditions", {}).items()}}
    return CenterManifold(
        system=system, hopf=hopf, order=int(order), mu_weight=int(mu_weight), style=style, symbolic=tuple(keep),
        H=tuple(H), R=R, q0=q0_out, p0=p0_out, q_norm2=qn2, exact=field_.exact, residual=residual, ring=ring,
        omega_expr=omega if field_.exact else sp.Float(omega), diagnostics=diagnostics, taylor=tuple(G),
        point=(tuple(float(v) for v in x0), float(p0)),
        parameter_values={p.name: (float(p0) if p == par else float(system.defaults[p.name]) if p in keep
                                   else float(values[p.name])) for p in system.parameters},
    )


# ---------------------------------------------------------------------- the steps of center_manifold
def _check_options(style, mu_weight, order):
    """Step 1: validate the options (the free parts ``style``, the weight of ``mu``, the order)."""
    if style not in ("normal_form", "graph"):
        raise OptionError(f"style must be 'normal_form' or 'graph', got {style!r}.")
    if mu_weight not in (1, 2):
        raise OptionError(f"mu_weight must be 1 or 2, got {mu_weight!r}.")
    if not isinstance(order, (int, np.integer)) or order < 2:
        raise OptionError(f"order must be an integer >= 2, got {order!r}.")
    if order > 60:
        raise OptionError("order above 60 is not supported (packed exponents).")


def _simple_hopf_point(system, hopf):
    """Step 2: the simple Hopf point the expansion is built on (a semi-simple pair +-i omega and
    no other eigenvalue on the axis: a two-dimensional center manifold, Kuznetsov Sec. 3.5)."""
    system.check_smooth()
    if hopf is None:
        hopf = hopf_point(system)
    if isinstance(hopf, DefectiveHopfPoint):
        raise DefectivePairError(
            f"the imaginary pair +-{hopf.omega:.10g}i at {hopf.parameter} = {hopf.value:.12g} is non-semi-simple "
            "(a 2x2 Jordan block): the simple-Hopf center manifold and normal form do not apply. "
            "Use the modal (Jordan-chain) analysis of normalform.control instead."
        )
    if not isinstance(hopf, HopfPoint):
        raise NotAHopfPointError(f"expected a HopfPoint, got {type(hopf).__name__}.")
    if hopf.resonances:
        raise ResonanceError(
            f"the Hopf point at {hopf.parameter} = {hopf.value:.10g} has {'; '.join(hopf.resonances)}: "
            "the center manifold is not two-dimensional; a codimension-two normal form is needed."
        )
    return hopf


def _fixed_parameters(system, hopf, keep, values, par):
    """Step 3: the substitution of the parameters that are neither kept nor the bifurcation
    parameter, whether it is exact, and the kept symbols that enter the linear part ``A``."""
    # exact or floating substitution of the other parameters
    exact_params = all(isinstance(values[p.name], sp.Rational) or values[p.name].is_Rational for p in system.parameters
                       if p not in keep and p != par)
    subs_exact = {p: values[p.name] for p in system.parameters if p not in keep and p != par}
    A_at = ()
    if keep:  # which kept symbols enter the linear part (the symbolic Jacobian is costly: only then)
        A_at = sp.ImmutableMatrix(system.jacobian.xreplace({**subs_exact, par: sp.Float(hopf.value)}).xreplace(
            dict(zip(system.states, [sp.Float(v) for v in hopf.equilibrium]))))
    in_linear = [s.name for s in keep if any(e.has(s) for e in A_at)] if keep else []
    return subs_exact, exact_params, in_linear


def _exact_data_or_refuse(system, hopf, keep, subs_exact, exact, exact_params, in_linear):
    """Step 4: the exact (Gaussian-rational) Hopf data when requested and possible; refuse what
    cannot be computed (``exact=True`` without an exact point, kept symbols in the linear part of
    a floating model, functions the jet expansion does not support)."""
    exact_data = None
    if exact is not False and exact_params:
        exact_data = _exact_hopf_data(system, hopf, keep, subs_exact)
    if exact is True and exact_data is None:
        raise ModelError(
            "exact=True, but the Hopf point is not exact (the equilibrium, critical value or omega is not "
            "rational) or a parameter default is a float; use exact='auto' or give exact defaults."
        )
    if in_linear and exact_data is None:
        raise ModelError(
            f"symbolic parameter(s) {in_linear} enter the linear part; "
            "that needs an exact model with a rational Hopf point (then coefficients are rational functions). "
            "Keep symbolic only parameters of the nonlinear terms, or give exact defaults."
        )
    unsupported = unsupported_functions(list(system.rhs), system.states)
    if unsupported:
        raise UnsupportedFunctionError(
            f"the right-hand side uses {', '.join(unsupported)}, which the Taylor (jet) expansion does not support; "
            f"supported: {', '.join(SUPPORTED_FUNCTIONS)} and + - * / powers. Rewrite the model with these."
        )
    return exact_data


def _expansion(system, hopf, par, keep, values, subs_exact, linear_has_keep, order, mu_weight, exact_data):
    """Step 5: the Taylor expansion ``f(x0 + y, p0 + mu) = A y + G(y, mu)`` at the Hopf point in
    the series ring of weighted order ``order`` (exact field when ``exact_data`` is given)."""
    if exact_data is not None:
        x0, p0, omega = exact_data
        field_ = _exact_field(keep if linear_has_keep else ())
        gen_params = not linear_has_keep
        subs = subs_exact
    else:
        field_ = FloatField()
        x0 = [float(v) for v in hopf.equilibrium]
        p0 = float(hopf.value)
        omega = hopf.omega
        gen_params = True
        subs = {p: sp.Float(float(values[p.name]), 17) if not values[p.name].is_Rational else values[p.name]
                for p in system.parameters if p not in keep and p != par}
    ring = SeriesRing(field_, int(order), int(mu_weight), tuple(keep) if gen_params else ())
    G = _taylor(system, par, keep, gen_params, subs, x0, p0, order, mu_weight, field_, ring)
    return x0, p0, omega, field_, subs, ring, G


def _expansion_or_fallback(system, hopf, par, keep, values, subs_exact, linear_has_keep, order, mu_weight, exact,
                           exact_data):
    """Step 5 with its fallback: exact expansion, or floating point when a function of the model
    takes an irrational value at the point (unless exactness was required)."""
    args = (system, hopf, par, keep, values, subs_exact, linear_has_keep, order, mu_weight)
    try:
        try:
            return _expansion(*args, exact_data)
        except NotExact:
            if exact is True or linear_has_keep:
                raise ModelError(
                    "exact arithmetic was needed (exact=True, or symbolic parameters in the linear part), but a "
                    "function of the model takes an irrational value at the Hopf point (e.g. exp(1/2)); use "
                    "exact='auto' and keep symbolic only parameters of the nonlinear terms."
                ) from None
            return _expansion(*args, None)
    except ParameterNotPolynomial:
        raise ModelError(
            f"symbolic parameters {[s.name for s in keep]} enter non-polynomially (under a function, a "
            "non-integer power or in a denominator); keep them numeric (symbolic=None) or give an exact model."
        ) from None


def _exact_linear_data(system, par, keep, subs, x0, p0, omega, field_):
    """Step 6 (exact): the critical eigenvectors ``A q = i omega q``, ``A^T p = -i omega p`` of
    the exact Jacobian, with ``<p, q> = 1`` and the largest entry of ``q`` equal to 1 (``<q, q>``
    is normalised later, :meth:`CenterManifold.normalised_coefficient`); the solver of (*)."""
    n = system.n
    point = dict(zip(system.states, x0))
    A_ex = sp.Matrix(system.jacobian.xreplace({**subs, par: p0}).xreplace(point))
    K = field_.domain
    conv = K.from_sympy
    Am = DomainMatrix([[conv(A_ex[i, j]) for j in range(n)] for i in range(n)], (n, n), K)
    iw = conv(sp.I * omega)
    ns = (Am - DomainMatrix.eye(n, K) * iw).nullspace()
    if ns.shape[0] != 1:
        raise NotAHopfPointError(f"i omega is not a simple eigenvalue of the exact Jacobian (nullity {ns.shape[0]}).")
    q0 = [K.to_sympy(v) for v in ns.to_list()[0]]
    nsp = (Am.transpose() + DomainMatrix.eye(n, K) * iw).nullspace()
    p_raw = [K.to_sympy(v) for v in nsp.to_list()[0]]
    # scale q0: its numerically largest component becomes 1
    num = lambda e: complex(sp.N(e.xreplace({s: system.defaults[s.name] for s in keep}) if keep else e))
    jmax = int(np.argmax([abs(num(v)) for v in q0]))
    q0 = [sp.cancel(v / q0[jmax]) for v in q0]
    s = sp.cancel(sum(sp.conjugate(a) * b for a, b in zip(p_raw, q0)))
    p0v = [sp.cancel(v / sp.conjugate(s)) for v in p_raw]
    qn2 = field_.from_sympy(sp.cancel(sum(sp.conjugate(v) * v for v in q0)))
    lin = _ExactLinear(A_ex, q0, p0v, omega, field_)
    qc = [field_.from_sympy(v) for v in q0]
    return lin, qc, qn2, sp.Matrix(q0), sp.Matrix(p0v)


def _float_linear_data(hopf, omega, order):
    """Step 6 (floating point): the Hopf point's ``q``, ``p`` (``<q, q> = <p, q> = 1``) and the
    solver of (*); refuses a ``m:1`` resonance, ``A - i m omega I`` singular for ``m <= order``."""
    A_num = hopf.jacobian
    n = A_num.shape[0]
    lin = _FloatLinear(A_num, hopf.q, hopf.p, omega)
    qc = [complex(v) for v in hopf.q]
    for m in range(0, int(order) + 1):
        M = A_num - 1j * m * omega * np.eye(n)
        if m != 1 and np.linalg.cond(M) > 1e13:
            raise ResonanceError(f"A - {m} i omega I is singular: {m}:1 resonance with another eigenvalue.")
    return lin, qc, 1.0 + 0j, hopf.q.copy(), hopf.p.copy()


def _initial_series(ring, field_, qc, n):
    """Step 7: the linear terms ``H = q z + conj(q) zbar`` and ``R = 0`` (its linear part
    ``i omega z`` is implicit), and the series ``mu``."""
    H = []
    for i in range(n):
        s = ring.zero()
        if not field_.is_zero(qc[i]):
            s.terms[ring.key(1, 0, 0)] = qc[i]
            s.terms[ring.key(0, 1, 0)] = field_.conj(qc[i])
        H.append(s)
    R = ring.zero()  # nonlinear part of R only
    return H, R, ring.monomial(0, 0, 1)


def _solve_degree_by_degree(G, H, R, mu_s, ring, lin, field_, style, n, order):
    """Step 8: the homological equations (*) degree by degree, ``m = 1 .. order``: the right-hand
    side ``E_jkl = [H_z R + H_zbar conj(R)]_jkl - [G(H, mu)]_jkl`` from the lower degrees, then
    :func:`_solve_degree` (fills ``H`` and ``R`` in place)."""
    linear_keys = (ring.key(1, 0, 0), ring.key(0, 1, 0))
    for m in range(1, int(order) + 1):
        Gm = _compose(G, H, mu_s, m, ring)
        Rc = R.conj()
        E = []
        for i in range(n):
            Hn = Series(ring, {k: c for k, c in H[i].terms.items() if k not in linear_keys})
            lhs = Hn.diff_z(0).mul(R, m) + Hn.diff_z(1).mul(Rc, m)
            Ei = (lhs - Gm[i]).part(m)
            E.append(Ei)
        _solve_degree(m, E, H, R, ring, lin, field_, style, n)


def _point_parameter_values(system, hopf, keep, par):
    """The values of the fixed parameters at the Hopf point: the model's defaults (exact ones stay
    exact), unless the Hopf point was located at other values (``hopf_point(...,
    parameter_values=...)``): then those, so that the expansion, the linear data and the
    certificate all refer to the same point."""
    values = dict(system.parameter_values())
    at = dict(getattr(hopf, "parameter_values", None) or {})
    for p in system.parameters:
        if p in keep or p == par or p.name not in at:
            continue
        v, h = values.get(p.name), float(at[p.name])
        if v is None or abs(float(v) - h) > 1e-12 * max(1.0, abs(h)):
            values[p.name] = sp.Float(h, 17)
    return values


def _solve_degree(m, E, H, R, ring, lin, field_, style, n):
    """Solve (*) for all monomials of weighted degree m with j >= k."""
    groups: dict[int, dict[int, list]] = {}
    lower: dict[int, list] = {}  # keys with j < k: h by conjugation, but R has its own r (graph style)
    zero = field_.zero
    for i in range(n):
        for key, c in E[i].terms.items():
            j, k, l = ring.jkl(key)
            if l == 0 and (j, k) in ((1, 0), (0, 1)):
                continue
            if j < k:
                if style == "graph":
                    lower.setdefault(key, [zero] * n)[i] = c
                continue
            col = groups.setdefault(j - k, {}).setdefault(key, [zero] * n)
            col[i] = c
    for key, col in lower.items():
        r = -lin.pdot(col) if field_.exact else -(lin.p.conj() @ np.array(col, dtype=complex))
        if not field_.is_zero(r):
            R.terms[key] = r
    # keys at this degree with j >= k that have no E entries still need nothing (h = 0, r = 0)
    for dj, cols in groups.items():
        keys = list(cols)
        if field_.exact:
            colvals = [cols[k] for k in keys]
        else:
            mat = np.array([cols[k] for k in keys], dtype=complex).T  # n x ncols
        if dj == 1:
            if style == "normal_form":
                if field_.exact:
                    hs, rs = lin.solve_bordered(colvals, -1)
                else:
                    hmat, rs = lin.solve_bordered(mat, -1)
                    hs = hmat.T
            else:
                # graph style: r = -<p, E>, rhs projected onto the stable subspace
                if field_.exact:
                    rs = [-lin.pdot(c) for c in colvals]
                    proj = []
                    for c, r in zip(colvals, rs):
                        rb = lin.pbar_dot(c)
                        proj.append([c[i] + lin.q[i] * r - lin.qc[i] * rb for i in range(n)])
                    hs, _ = lin.solve_bordered(proj, 1)
                else:
                    rs = -lin.pdot(mat)
                    rb = lin.pbar_dot(mat)
                    proj = mat + np.outer(lin.q, rs) - np.outer(lin.q.conj(), rb)
                    hmat, _ = lin.solve_bordered(proj, 1)
                    hs = hmat.T
            for key, h, r in zip(keys, hs, rs):
                _store(H, R, ring, field_, key, h, r, n)
        else:
            if style == "graph":
                rs = []
                newcols = []
                for key, c in (zip(keys, colvals) if field_.exact else zip(keys, mat.T)):
                    j, k, l = ring.jkl(key)
                    if j == 0 and k == 0:
                        rs.append(None)
                        newcols.append(c)
                        continue
                    if field_.exact:
                        r = -lin.pdot(c)
                        rb = lin.pbar_dot(c)
                        newcols.append([c[i] + lin.q[i] * r - lin.qc[i] * rb for i in range(n)])
                    else:
                        r = -(lin.p.conj() @ c)
                        rb = lin.p @ c
                        newcols.append(c + lin.q * r - lin.q.conj() * rb)
                    rs.append(r)
                if field_.exact:
                    hs = lin.solve(dj, newcols)
                else:
                    hs = lin.solve(dj, np.array(newcols, dtype=complex).T).T
            else:
                rs = [None] * len(keys)
                hs = lin.solve(dj, colvals) if field_.exact else lin.solve(dj, mat).T
            for key, h, r in zip(keys, hs, rs):
                _store(H, R, ring, field_, key, h, r, n)


def _store(H, R, ring, field_, key, h, r, n):
    ck = ring.conj_key(key)
    j, k, _ = ring.jkl(key)
    isz = field_.is_zero
    for i in range(n):
        v = h[i]
        if isz(v):
            continue
        H[i].terms[key] = v
        if j != k:
            H[i].terms[ck] = field_.conj(v)
    if r is not None and not isz(r):
        R.terms[key] = r


def _invariance_residual(G, H, R, mu_s, ring, lin, field_, iw, n):
    """max |coefficient| of A H + G(H) - H_z R_full - H_zbar conj(R_full), up to the order."""
    order = ring.order
    Rfull = R.copy()
    Rfull.terms[ring.key(1, 0, 0)] = Rfull.terms.get(ring.key(1, 0, 0), field_.zero) + iw
    Rc = Rfull.conj()
    Gh = _compose(G, H, mu_s, order, ring)
    worst = 0.0
    if field_.exact:
        A = lin.A.to_list()
    else:
        A = lin.A
    for i in range(n):
        s = Gh[i] - (H[i].diff_z(0).mul(Rfull, order) + H[i].diff_z(1).mul(Rc, order))
        for jj in range(n):
            a = A[i][jj] if field_.exact else A[i, jj]
            if not field_.is_zero(a):
                s.iadd(H[jj], a)
        for c in s.terms.values():
            if field_.is_zero(c):
                continue
            try:
                worst = max(worst, abs(field_.to_complex(c)))
            except (TypeError, ValueError):  # a rational function of symbols: not zero
                worst = float("inf")
    return float(worst)
