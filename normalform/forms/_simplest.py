"""Simplest normal form (SNF) of a Hopf bifurcation with near-identity, time and parameter rescaling.

Paper 001, (3.5)-(3.10), after P. Yu and A.Y.T. Leung, *The simplest normal form of Hopf
bifurcation*, Nonlinearity 16 (2003) 277.  Starting from the reduced dynamics on the center
manifold, ``z' = i omega z + R(z, zbar, mu)`` (:func:`normalform.center_manifold` with
``style="graph"``: the general reduced dynamics of paper 001, App. A), we look for

* a near-identity transformation ``z = u + h(u, ubar, v)``                       (3.6)
* a time rescaling ``omega dt = (1 + T(u, ubar, v)) dtau`` with ``T`` real, ``T(0) = 0``
* a parameter rescaling ``mu = P(v) = v + sum_{m >= 2} p_m v^m``

such that, with ``' = d/dtau`` (the SNF, (3.9) and (3.10)),

    u' = (i + sigma v) u + a u^2 ubar + i b(v) u^2 ubar,        ("parameter" form, default)
    R' = sigma v R + a R^3,  theta' = 1 + b(v) R^2,            (u = R e^{i theta})

where ``sigma = Re lambda'(0) / omega`` (paper: ``a_1101``), ``a = Re c1 / omega = l1`` and
``b(v) = b_0 + b_1 v + ...`` is a functional modulus (``b(0) = Im c1/omega - Re c2/Re c1``,
checked against the classical normal form in tests/test_simplest.py).  The radial equation is *exactly* ``sigma v R + a R^3``: every higher
real term is removed, so the LCO amplitude is ``R(v) = sqrt(-sigma v / a)`` in closed form.
Alternatively ``angular="yu"`` keeps Yu-Leung's constant angular coefficients,
``theta' = 1 + sum_k b_k R^{2k}`` (the two are related on the cycle by
``b(v) = sum_k b_k s^{k-1}``, ``s = -sigma v / a``).

Grading: ``deg u = deg ubar = 1``, ``deg v = 2`` (``deg v = deg R^2``), which makes the
recursion triangular.  The computation is done in two honest recursions on truncated series
(:mod:`normalform.manifold`; SymPy only at the edges):

1. the Poincare recursion (Yu's (3.7) with ``T = 0``, ``P = id``): at degree ``d`` the
   non-resonant terms of ``E_d = [F(u + h_<d) - Dh_<d g_<d]_d`` are removed by
   ``h_jkl = E_jkl / (i (j - k - 1))``; resonant ones (``j = k + 1``) go into ``g``;
2. the orbital reduction of the rotationally symmetric result with ``w = u (1 + eta)``,
   ``E = (1 + eta)^2 = 1 + sum e_km s^k v^m`` (``s = |u|^2``), the time rescaling and ``P``:
   with ``Q = Re g / Im g`` (per ``w``) the equation is
   ``(1 + s E_s / E)(sigma v + a s) = Q(s E, P(v)) (1 + b(v) s)``, solved degree by degree in
   ``(s, v)``; at degree ``N`` the unknowns ``p_N``, ``e_{k, N-1-k}`` and one ``b`` coefficient
   enter through a triangular (Yu form: one 2x2 block) matrix built from ``sigma`` and ``a``;
   then ``1 + T = (1 + b s) / Im g(s E, P)``.

The composite transformation ``z = Phi(u, ubar, v)``, ``T`` and ``P`` are kept, and the
*certificate* substitutes them back into the reduced dynamics:
``Phi_u g + Phi_ubar conj(g) - (1 + T) F(Phi, conj(Phi), P(v))`` must vanish up to the order
(exactly for exact models).  Free choices (documented, fixed): resonant parts are real and
``h`` has no ``u v^m`` term; with ``closure=True`` the recursion runs two orders further so
that the top angular coefficient is the invariant one; otherwise it is fixed by setting the
corresponding time-rescaling coefficient to zero (paper 001's order-3 choice,
``b_0 = Im c1 / omega``).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import numpy as np
import sympy as sp

from .._frozen import FrozenResult
from ._criticality import Coefficient, Criticality, classify
from ..manifold._center_manifold import CenterManifold, center_manifold
from ..errors import CrossCheckWarning, DegenerateError, InternalError, OptionError, ParameterError, ValidityWarning
from ..model._kernels import compile_expressions
from ..convention import CONVENTION
from ..equilibria._hopf_point import HopfPoint
from ..model._system import System
from ..manifold._series import Series, SeriesRing
from ._classical import _real_part, normal_form
from ..progress import Progress, progress_reporter, report_progress

__all__ = [
    "SimplestNormalForm",
    "SNFCore",
    "simplest_normal_form",
    "simplest_from_series",
]

V = sp.Symbol("v", real=True)
MU = sp.Symbol("mu", real=True)
SNF_CONVENTION = (
    "SNF: omega dt = (1 + T(u, ubar, v)) dtau, z = u + h(u, ubar, v), mu = v + sum p_m v^m; "
    "u' = (i + sigma v) u + (a + i b) u|u|^2 in tau; deg v = 2; coefficients for <q,q> = 1"
)


# ---------------------------------------------------------------------- series helpers
class _F:
    """Field constants and real/imaginary parts of coefficients."""

    def __init__(self, field_):
        self.f = field_
        self.half = field_.from_sympy(sp.Rational(1, 2))
        self.i = field_.from_sympy(sp.I)
        self.mhalf_i = field_.from_sympy(-sp.I / 2)

    def re(self, c):
        return (c + self.f.conj(c)) * self.half

    def im(self, c):
        return (c - self.f.conj(c)) * self.mhalf_i

    def num(self, n):
        return self.f.from_sympy(sp.nsimplify(n) if isinstance(n, float) else sp.sympify(n))

    def inv(self, c):
        return self.f.one / c


def _coeffwise(S: Series, fn) -> Series:
    return Series(S.ring, {k: fn(c) for k, c in S.terms.items()})


def _shift(S: Series, key: int, ring: SeriesRing | None = None) -> Series:
    return Series(ring or S.ring, {k + key: c for k, c in S.terms.items()})


def _scalar(S: Series, what: str):
    """The coefficient of a series in the parameters only, if it is a pure number."""
    isz = S.ring.field.is_zero
    terms = {k: c for k, c in S.terms.items() if not isz(c)}
    if not terms:
        raise DegenerateError(f"{what} vanishes: the simplest normal form divides by it.")
    if set(terms) != {0}:
        raise DegenerateError(
            f"{what} depends on the symbolic parameters {[s.name for s in S.ring.params]}; the recursion divides by "
            "it beyond the lowest order. Keep these parameters numeric (not symbolic), or stop at order 3."
        )
    return terms[0]


def _powers(S: Series, n: int, maxdeg: int) -> list:
    out = [S.ring.const(S.ring.field.one)]
    for _ in range(n):
        out.append(out[-1].mul(S, maxdeg))
    return out


def _compose(F: Series, Z: Series, Zb: Series | None, M: Series, maxdeg: int, ring: SeriesRing) -> Series:
    """``F(Z, Zb, M)`` truncated at ``maxdeg`` (parameter exponents of ``F`` carried over)."""
    rin = F.ring
    jm = km = lm = 0
    for key in F.terms:
        j, k, l = rin.jkl(key)
        jm, km, lm = max(jm, j), max(km, k), max(lm, l)
    pz = _powers(Z, jm, maxdeg)
    pzb = _powers(Zb, km, maxdeg) if km else [ring.const(ring.field.one)]
    pm = _powers(M, lm, maxdeg)
    cache: dict = {}
    out = ring.zero()
    for key, c in F.terms.items():
        if rin.field.is_zero(c):
            continue
        j, k, l = rin.jkl(key)
        mono = cache.get((j, k, l))
        if mono is None:
            mono = pz[j].mul(pzb[k], maxdeg).mul(pm[l], maxdeg)
            cache[(j, k, l)] = mono
        pk = rin.param_part(key)
        for kk, cc in mono.terms.items():
            t = kk + pk
            out.terms[t] = out.terms.get(t, ring.field.zero) + c * cc
    return out


def _inverse(S: Series, maxdeg: int, what: str) -> Series:
    """``1 / S`` for a series with an invertible constant term."""
    c0 = _scalar(S.coefficient(0, 0, 0), what)
    ring = S.ring
    ic = ring.field.one / c0
    delta = Series(ring, {k: c * ic for k, c in S.terms.items() if k != 0})
    out = ring.const(ic)
    term = ring.const(ic)
    for _ in range(maxdeg):
        term = -(term.mul(delta, maxdeg))
        if not term.terms:
            break
        out = out + term
    return out


def _sqrt1(E: Series, maxdeg: int, F: _F) -> Series:
    """``sqrt(E)`` for ``E = 1 + delta``."""
    ring = E.ring
    delta = E - ring.const(ring.field.one)
    out = ring.const(ring.field.one)
    term = ring.const(ring.field.one)
    for n in range(1, maxdeg + 1):
        term = term.mul(delta, maxdeg)
        if not term.terms:
            break
        out.iadd(term, F.num(sp.binomial(sp.Rational(1, 2), n)))
    return out


def _clean(S: Series) -> Series:
    return S.prune()


def _solve_dense(M: list, rhs: list, ring: SeriesRing) -> list:
    """Gaussian elimination: scalar matrix ``M`` (field elements), right-hand sides are Series."""
    f = ring.field
    n = len(M)
    M = [row[:] for row in M]
    rhs = [r.copy() for r in rhs]
    for c in range(n):
        if f.exact:
            piv = next((r for r in range(c, n) if not f.is_zero(M[r][c])), None)
        else:
            piv = max(range(c, n), key=lambda r: abs(M[r][c]))
            if M[piv][c] == 0:
                piv = None
        if piv is None:
            raise DegenerateError("the simplest-normal-form recursion is singular (sigma = 0 or a = 0).")
        M[c], M[piv] = M[piv], M[c]
        rhs[c], rhs[piv] = rhs[piv], rhs[c]
        inv = f.one / M[c][c]
        for r in range(n):
            if r != c and not f.is_zero(M[r][c]):
                fac = M[r][c] * inv
                for cc in range(c, n):
                    M[r][cc] = M[r][cc] - fac * M[c][cc]
                rhs[r].iadd(rhs[c], -fac)
    return [rhs[c].scale(f.one / M[c][c]) for c in range(n)]


# ---------------------------------------------------------------------- core recursion
@dataclass(repr=False, frozen=True)
class SNFCore(FrozenResult):
    """The SNF of a scalar complex vector field ``z' = F(z, zbar, mu)`` (``F = i z + ...``).

    All series are in the input coordinates (time already divided by omega).

    Attributes
    ----------
    order : int
        Weighted degree of the SNF (``deg v = 2``), odd.
    angular : {"parameter", "yu"}
    closure : bool
        Whether the recursion ran two orders further (invariant top angular coefficient).
    sigma, a : param-only Series
        ``sigma = a_1101`` (coefficient of ``v u``), ``a`` (coefficient of ``u^2 ubar``), real.
    b : Series in ``(s, v)``: ``b(v)`` ("parameter": terms ``v^m``) or ``sum_k b_k s^k`` ("yu").
    g : Series, the SNF ``u' = g(u, ubar, v)`` (3.9).
    Phi : Series, ``z = Phi(u, ubar, v)`` (the composite near-identity transformation (3.6)).
    T : Series, real, ``omega dt = (1 + T) dtau``.
    P : Series in v only, ``mu = P(v)``.
    E : Series in ``(s, v)``, ``|w|^2 = s E(s, v)`` in Poincare coordinates ``w``.
    poincare_h, poincare_g : the Poincare stage (``z = w + h(w, wbar, mu)``, ``w' = g``).
    residual : float
        Certificate: max |coefficient| of ``Phi_u g + Phi_ubar gbar - (1 + T) F(Phi, Phibar, P)``
        up to the order, relative to the largest coefficient of ``(1 + T) F(...)`` (parameter
        monomials weighted by ``weights``); exactly 0.0 for exact arithmetic.
    residual_exact_zero : bool
    """

    order: int
    angular: str
    closure: bool
    sigma: Series = field(repr=False)
    a: Series = field(repr=False)
    b: Series = field(repr=False)
    g: Series = field(repr=False)
    Phi: Series = field(repr=False)
    T: Series = field(repr=False)
    P: Series = field(repr=False)
    E: Series = field(repr=False)
    poincare_h: Series = field(repr=False)
    poincare_g: Series = field(repr=False)
    ring: SeriesRing = field(repr=False)
    sring: SeriesRing = field(repr=False)
    residual: float
    residual_exact_zero: bool
    timings: Mapping[str, float] = field(repr=False, default_factory=dict)


def _poincare(F: Series, ring: SeriesRing, K: int, Fh: _F, progress=None):
    """Stage 1: remove every non-resonant term (resonant parts of h are zero)."""
    f = ring.field
    u = ring.monomial(1, 0, 0)
    v = ring.monomial(0, 0, 1)
    h = ring.zero()
    g = ring.monomial(1, 0, 0, Fh.i)
    for d in range(2, K + 1):
        Phi = u + h
        rhs = _compose(F, Phi, Phi.conj(), v, d, ring).part(d)
        lhs = (h.diff_z(0).mul(g, d) + h.diff_z(1).mul(g.conj(), d)).part(d)
        res = rhs - lhs
        for key, c in res.terms.items():
            if f.is_zero(c):
                continue
            j, k, _ = ring.jkl(key)
            if j == k + 1:
                g.terms[key] = g.terms.get(key, f.zero) + c
            else:
                h.terms[key] = c * f.from_sympy(1 / (sp.I * (j - k - 1)))
        report_progress(progress, "simplest normal form", d, K, f"poincare: degree {d} of {K}", stage="poincare",
                        degree=d, of=K)
    return h.prune(), g.prune()


def _to_sring(gA: Series, ring: SeriesRing, sring: SeriesRing, Fh: _F):
    """Resonant part of g (per w): A(s, mu) = Re, B(s, mu) = Im of the coefficient of w |w|^{2k} mu^m."""
    A, B = sring.zero(), sring.zero()
    for key, c in gA.terms.items():
        j, k, l = ring.jkl(key)
        if j != k + 1:
            raise InternalError("non-resonant term left by the Poincare stage")
        nk = sring.key(k, 0, l) + ring.param_part(key)
        re, im = Fh.re(c), Fh.im(c)
        if not sring.field.is_zero(re):
            A.terms[nk] = A.terms.get(nk, sring.field.zero) + re
        if not sring.field.is_zero(im):
            B.terms[nk] = B.terms.get(nk, sring.field.zero) + im
    return A, B


def _orbital(A: Series, B: Series, sring: SeriesRing, Nmax: int, Nint: int, angular: str, Fh: _F, progress=None):
    """Stage 2 in (s, v): returns E, P, b, T (all truncated at Nmax)."""
    f = sring.field
    one = f.one
    s1 = sring.monomial(1, 0, 0)
    v1 = sring.monomial(0, 0, 1)
    L0 = A.part(1)  # sigma v + a s
    sigma_s = A.coefficient(0, 0, 1)
    a_s = A.coefficient(1, 0, 0)
    sigma = _scalar(sigma_s, "sigma = Re lambda'(0)/omega (transversality)")
    Binv_needed = Nint
    Q = A.mul(_inverse(B, Binv_needed, "omega"), Nint)
    E = sring.const(one)
    P = v1.copy()
    b = sring.zero()
    a = None

    def residual(N):
        Einv = _inverse(E, N, "E(0)")
        lhs = (sring.const(one) + s1.mul(E.diff_z(0), N).mul(Einv, N)).mul(L0, N)
        Qc = _compose(Q, s1.mul(E, N), None, P, N, sring)
        fac = sring.const(one) + (s1.mul(b, N) if angular == "parameter" else b)
        return (lhs - Qc.mul(fac, N)).part(N)

    for N in range(1, Nint + 1):
        res = residual(N)
        r0 = res.coefficient(0, 0, N)
        if N == 1:
            if any(not f.is_zero(c) for c in r0.terms.values()):
                raise InternalError("the linear part is not sigma v at order 1")
        else:
            P = P + _shift(r0.scale(one / sigma), sring.key(0, 0, N))
        if N == 1:
            continue
        if a is None:
            a = _scalar(a_s, "a = Re c1/omega (the first Lyapunov coefficient l1)")
        Mx = [[f.zero] * N for _ in range(N)]
        for k in range(1, N):  # e_k = e_{k, N-1-k}: column k-1
            Mx[k - 1][k - 1] = Mx[k - 1][k - 1] + Fh.num(k) * sigma
            if k + 1 <= N:
                Mx[k][k - 1] = Mx[k][k - 1] + Fh.num(k - 1) * a
        if angular == "parameter":  # b_{N-2} v^{N-2}
            Mx[0][N - 1] = Mx[0][N - 1] - sigma
            Mx[1][N - 1] = Mx[1][N - 1] - a
        else:  # b_{N-1} s^{N-1}
            Mx[N - 2][N - 1] = Mx[N - 2][N - 1] - sigma
            Mx[N - 1][N - 1] = Mx[N - 1][N - 1] - a
        rhs = [-(res.coefficient(k, 0, N - k)) for k in range(1, N + 1)]
        sol = _solve_dense(Mx, rhs, sring)
        for k in range(1, N):
            E = E + _shift(sol[k - 1], sring.key(k, 0, N - 1 - k))
        bkey = sring.key(0, 0, N - 2) if angular == "parameter" else sring.key(N - 1, 0, 0)
        b = b + _shift(sol[N - 1], bkey)
        report_progress(progress, "simplest normal form", 2 * N + 1, 2 * Nint + 1,
                        f"orbital: degree {2 * N + 1} of {2 * Nint + 1}", stage="orbital", degree=2 * N + 1,
                        of=2 * Nint + 1)
    # truncate to the SNF order
    E = E.truncate(Nmax).prune()
    P = P.truncate(Nmax).prune()
    b = b.truncate(Nmax - 1 if angular == "parameter" else Nmax).prune()

    def time_rescaling(b):
        Bc = _compose(B, s1.mul(E, Nmax), None, P, Nmax, sring)
        fac = sring.const(one) + (s1.mul(b, Nmax) if angular == "parameter" else b)
        return (fac.mul(_inverse(Bc, Nmax, "omega"), Nmax) - sring.const(one)).truncate(Nmax).prune()

    T = time_rescaling(b)
    if Nint == Nmax:  # no closure: top angular coefficient from T_top = 0
        tk = (1, 0, Nmax - 1) if angular == "parameter" else (Nmax, 0, 0)
        ct = T.coefficient(*tk)
        bkey = sring.key(0, 0, Nmax - 1) if angular == "parameter" else sring.key(Nmax, 0, 0)
        b = (b - _shift(ct, bkey)).prune()
        T = time_rescaling(b)
    return E, P, b, T


def simplest_from_series(
    F: Series,
    order: int,
    *,
    angular: str = "parameter",
    closure: bool = True,
    weights: Sequence[float] | None = None,
    progress: Progress = None,
) -> SNFCore:
    """The SNF of ``z' = F(z, zbar, mu)`` with ``F = i z + O(2)`` (time already divided by omega).

    Parameters
    ----------
    F : Series
        In a ring with ``mu_weight = 2`` and order at least ``order`` (``order + 2`` if
        ``closure``); the full right-hand side, linear part ``i z`` included.
    order : int
        Odd SNF order ``K >= 3`` (an even order is rounded down).
    angular : {"parameter", "yu"}
        ``theta' = 1 + b(v) R^2`` (the default) or ``1 + sum_k b_k R^{2k}`` (Yu-Leung, paper (3.9)).
    closure : bool
        Run the recursion two orders further (needs ``a`` numeric); otherwise the top angular
        coefficient is fixed by a vanishing time-rescaling coefficient.
    weights : sequence of float, optional
        Values of the symbolic parameters used to weigh the certificate residual.
    progress : bool or callable, optional
        As :func:`simplest_normal_form`.

    Returns
    -------
    SNFCore
        The SNF ``u' = g(u, ubar, v)``, the transformations ``Phi``, ``T``, ``P`` and the
        certificate residual, in the coordinates of ``F``.

    Raises
    ------
    OptionError
        Unknown ``angular``, ``order < 3``, a ring without ``mu_weight = 2`` or of too low
        an order, or a linear part other than ``i z``.
    DegenerateError
        ``sigma = 0`` or ``a = 0`` (a Bautin point), where the recursion divides by them.

    See Also
    --------
    simplest_normal_form : the same from a model.

    Examples
    --------
    The planar oracle's reduced dynamics (``omega = 1``) from a center manifold in the
    ``"graph"`` style with ``deg mu = 2``; with ``<q0, q0> = 2`` the coefficient ``a`` is
    ``l1 <q0, q0> = 2``, and ``sigma = Re lambda'(0) / omega = 1``:

    >>> import sympy as sp
    >>> import normalform as nf
    >>> planar = nf.System.from_equations(
    ...     ["x", "y"], ["mu*x - y + x*y**2", "x + mu*y + y**3"], {"mu": 0},
    ...     hopf={"parameter": "mu", "bracket": (-0.5, 0.5)})
    >>> cm = nf.center_manifold(planar, 5, style="graph", mu_weight=2)
    >>> ring = cm.R.ring
    >>> F = cm.R + ring.monomial(1, 0, 0, ring.field.from_sympy(sp.I))  # add i z
    >>> from normalform.forms._simplest import simplest_from_series
    >>> core = simplest_from_series(F, 3)
    >>> core.a.param_expr(), core.sigma.param_expr(), core.residual
    (2, 1, 0.0)
    """
    import time

    progress = progress_reporter(progress)

    if angular not in ("parameter", "yu"):
        raise OptionError(f"angular must be 'parameter' or 'yu', got {angular!r}.")
    if order < 3:
        raise OptionError(f"the simplest normal form needs order >= 3, got {order}.")
    K = order if order % 2 else order - 1
    rin = F.ring
    if rin.mu_weight != 2:
        raise OptionError("the SNF recursion grades deg v = 2: build the series with mu_weight = 2.")
    Nmax = (K - 1) // 2
    Nint = Nmax + 1 if closure else Nmax
    Kint = 2 * Nint + 1
    if rin.order < Kint:
        raise OptionError(f"the input series has order {rin.order}; order {K} needs {Kint}"
                         f"{' (closure)' if closure else ''}.")
    field_ = rin.field
    Fh = _F(field_)
    ring = SeriesRing(field_, Kint, 2, rin.params)
    sring = SeriesRing(field_, Nint, 1, rin.params)
    F = Series(ring, dict(F.truncate(Kint).terms))
    lin = F.coefficient(1, 0, 0).terms
    dev = lin.get(0, field_.zero) - Fh.i
    bad = (not field_.is_zero(dev)) if field_.exact else abs(dev) > 1e-12
    if bad or any(not field_.is_zero(c) for k, c in lin.items() if k):
        raise OptionError("F must have linear part i z at mu = 0 (divide the reduced dynamics by omega).")
    t0 = time.perf_counter()
    hA, gA = _poincare(F, ring, Kint, Fh, progress)
    t1 = time.perf_counter()
    A, B = _to_sring(gA, ring, sring, Fh)
    E, P, b, T = _orbital(A, B, sring, Nmax, Nint, angular, Fh, progress)
    t2 = time.perf_counter()
    # ---- back to the complex ring at the SNF order
    cring = SeriesRing(field_, K, 2, rin.params)
    eta = (_sqrt1(E, Nmax, Fh) - sring.const(field_.one)).prune()
    PhiB = cring.monomial(1, 0, 0)
    for key, c in eta.terms.items():
        k, _, m = sring.jkl(key)
        PhiB.terms[cring.key(k + 1, k, m) + sring.param_part(key)] = c
    TC = Series(cring, {cring.key(k, k, m) + sring.param_part(key): c
                        for key, c in T.terms.items() for k, _, m in [sring.jkl(key)]})
    PC = Series(cring, {cring.key(0, 0, m) + sring.param_part(key): c
                        for key, c in P.terms.items() for _, _, m in [sring.jkl(key)]})
    sig = A.coefficient(0, 0, 1)
    acoef = A.coefficient(1, 0, 0)
    g = cring.monomial(1, 0, 0, Fh.i)
    g.iadd(_shift(sig, cring.key(1, 0, 1), cring))
    g.iadd(_shift(acoef, cring.key(2, 1, 0), cring))
    for key, c in b.terms.items():
        k, _, m = sring.jkl(key)
        ck = cring.key(2, 1, m) if angular == "parameter" else cring.key(k + 1, k, 0)
        ck += sring.param_part(key)
        g.terms[ck] = g.terms.get(ck, field_.zero) + Fh.i * c
    g = g.truncate(K).prune()
    PhiA = Series(cring, dict(hA.truncate(K).terms))
    PhiA.terms[cring.key(1, 0, 0)] = field_.one
    Phi = _compose(PhiA, PhiB, PhiB.conj(), PC, K, cring).prune()
    # ---- certificate
    Fc = Series(cring, dict(F.truncate(K).terms))
    lhs = Phi.diff_z(0).mul(g, K) + Phi.diff_z(1).mul(g.conj(), K)
    rhs = (cring.const(field_.one) + TC).mul(_compose(Fc, Phi, Phi.conj(), PC, K, cring), K)
    res = (lhs - rhs).truncate(K)
    t3 = time.perf_counter()
    exact_zero = all(field_.is_zero(c) for c in res.terms.values())
    if field_.exact:
        residual = 0.0 if exact_zero else float("inf")
        if not exact_zero:
            try:
                residual = max(abs(field_.to_complex(c)) for c in res.terms.values())
            except (TypeError, ValueError):
                pass
    else:
        w = list(weights) if weights is not None else [1.0] * len(rin.params)

        def wt(key):
            e = cring.unpack(key)[3:]
            return math.prod(abs(float(x)) ** p for x, p in zip(w, e))

        scale = max((abs(c) * wt(k) for k, c in rhs.terms.items()), default=1.0) or 1.0
        residual = max((abs(c) * wt(k) for k, c in res.terms.items()), default=0.0) / scale
    return SNFCore(order=K, angular=angular, closure=bool(closure), sigma=sig, a=acoef, b=b, g=g, Phi=Phi, T=TC,
                   P=PC, E=E, poincare_h=hA, poincare_g=gA, ring=cring, sring=sring, residual=float(residual),
                   residual_exact_zero=exact_zero,
                   timings={"poincare": t1 - t0, "orbital": t2 - t1, "certificate": t3 - t2})


# ---------------------------------------------------------------------- model-level result
def _series_expr(S: Series, scale_fn, u, ub, v) -> sp.Expr:
    """SymPy expression of a series with coefficient of ``u^j ubar^k v^l`` scaled by ``scale_fn(j, k)``."""
    ring = S.ring
    out = []
    for key, c in S.terms.items():
        if ring.field.is_zero(c):
            continue
        e = ring.unpack(key)
        mono = u ** e[0] * ub ** e[1] * v ** e[2]
        for s, pe in zip(ring.params, e[3:]):
            mono *= s ** pe
        out.append(ring.field.to_sympy(c) * scale_fn(e[0], e[1]) * mono)
    return sp.Add(*out)


def _peak(y: np.ndarray) -> np.ndarray:
    """Maximum over the last (periodic, uniform) axis, refined by a parabola through the largest sample."""
    i = np.argmax(np.nan_to_num(y, nan=-np.inf), axis=-1)
    n = y.shape[-1]
    take = lambda k: np.take_along_axis(y, ((i + k) % n)[..., None], axis=-1)[..., 0]
    ym, y0, yp = take(-1), take(0), take(1)
    den = ym - 2 * y0 + yp
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = np.where(den < 0, -(yp - ym) ** 2 / (8 * den), 0.0)
    return y0 + corr


def _v_of_mu(P_expr: sp.Expr, n: int) -> sp.Expr:
    """Series reversion of ``mu = P(v)``: ``v(mu)`` through ``mu^n``."""
    vm = MU
    for _ in range(n):
        vm = sp.expand(MU - (P_expr.xreplace({V: vm}) - vm))
        vm = sp.Add(*[t for t in sp.Add.make_args(vm) if sp.degree(t, MU) <= n])
    return vm


def _truncate_mu(e: sp.Expr, n: int) -> sp.Expr:
    e = sp.expand(e)
    return sp.Add(*[e.coeff(MU, m) * MU**m for m in range(n + 1)])


@dataclass(repr=False, frozen=True)
class SimplestNormalForm(FrozenResult):
    """Simplest normal form of a model at a Hopf point, paper 001 (3.5)-(3.10).

    ``u' = (i + sigma v) u + a u^2 ubar + i b(v) u^2 ubar`` in ``tau`` (``omega dt = (1 + T) dtau``),
    polar form ``R' = sigma v R + a R^3``, ``theta' = 1 + b(v) R^2``; ``mu = P(v)``,
    ``z = Phi(u, ubar, v)`` on the center manifold ``x = x0 + H(z, zbar, mu)``.

    Attributes
    ----------
    manifold : CenterManifold
        The center manifold (style "graph", mu_weight 2) the SNF was computed from.
    core : SNFCore
        The series in the manifold's internal parametrisation ``q0``.
    order : int
        Odd weighted order (``deg v = 2``).
    angular : {"parameter", "yu"}
        Form of the angular equation.
    closure : bool
        Whether the recursion ran two orders further (invariant top angular coefficient).
    sigma : sympy.Expr
        ``a_1101 = Re lambda'(0) / omega``.
    a : sympy.Expr
        ``a = l1`` (for ``<q, q> = 1``).
    b : tuple of sympy.Expr
        "parameter": coefficients of ``v^m`` in ``b(v)``; "yu": ``b_k`` of ``R^{2k}`` (``k = 1, ...``).
    p : tuple of sympy.Expr
        ``mu = v + p_2 v^2 + ...`` (``p[0]`` is the coefficient of ``v``).
    residual : float
        The certificate (0.0 exactly for exact models).
    exact : bool
        Whether the series were computed in exact arithmetic.
    symbolic : tuple of sympy.Symbol
        Parameters kept symbolic.
    defaults : mapping
        Default values of the symbolic parameters.
    states : mapping str -> sympy.Expr
        The states on the manifold as expressions (used by :meth:`orbit_exprs`).
    criticality_info : normalform.forms.Criticality
        The one criticality rule applied to ``a = l1`` (``a`` is nonzero by construction: at a
        point where it vanishes :func:`simplest_normal_form` raises DegenerateError).
    checks : mapping
        ``"certificate"``: the center manifold's invariance equation against the model's own
        ``f`` (:meth:`CenterManifold.certificate`).

    See Also
    --------
    simplest_normal_form : computes it.
    NormalForm : the classical (Poincare) normal form.

    Examples
    --------
    For the Brusselator with ``A = 1``: ``a = l1 = -(A^2 + 2) / (2 A (2 A^2 + 1)) = -1/2``,
    ``sigma = Re lambda'(0) / omega = 1/2`` and the orbital invariant ``b(0) / a = 5/27``:

    >>> import normalform as nf
    >>> bru = nf.System.from_equations(
    ...     ["x", "y"], ["A - (B + 1)*x + x**2*y", "B*x - x**2*y"], {"A": 1, "B": 2},
    ...     name="brusselator", hopf={"parameter": "B", "bracket": (1.5, 3), "equilibrium": {"x": 1, "y": 2}})
    >>> snf = nf.simplest_normal_form(bru, 3)
    >>> snf.a, snf.sigma, snf.b[0] / snf.a
    (-1/2, 1/2, 5/27)
    >>> snf.polar_form()
    (-R**3/2 + R*v/2, 1 - 5*R**2/54)
    """

    manifold: CenterManifold = field(repr=False)
    core: SNFCore = field(repr=False)
    order: int
    angular: str
    closure: bool
    sigma: sp.Expr
    a: sp.Expr
    b: tuple
    p: tuple
    residual: float
    exact: bool
    symbolic: tuple
    defaults: Mapping = field(repr=False, default_factory=dict)
    states: Mapping[str, sp.Expr] = field(repr=False, default_factory=dict)
    criticality_info: Any = field(repr=False, default=None)
    checks: Mapping[str, Any] = field(repr=False, default_factory=dict)

    # ---------------------------------------------------------------- basics
    @property
    def criticality(self) -> str:
        """``"supercritical"`` (``a = l1 < 0``) or ``"subcritical"``, by :mod:`normalform.forms`."""
        if self.criticality_info is not None:
            return self.criticality_info.verdict
        return "supercritical" if self.evaluate(self.a).real < 0 else "subcritical"

    @property
    def validity_warnings(self) -> list[dict]:
        """Near-resonances and weakly damped modes of the Hopf point (:mod:`normalform.equilibria`)."""
        return self.hopf.validity_warnings
    @property
    def system(self) -> System:
        """The model."""
        return self.manifold.system

    @property
    def hopf(self) -> HopfPoint:
        """The Hopf point."""
        return self.manifold.hopf

    @property
    def parameter(self) -> str:
        """The bifurcation parameter."""
        return self.hopf.parameter

    @property
    def omega(self) -> float:
        """The Hopf frequency."""
        return float(self.hopf.omega)

    @property
    def _qn2(self) -> sp.Expr:
        return self.manifold.ring.field.to_sympy(self.manifold.q_norm2)

    def _omega_expr(self):
        return self.manifold.omega_expr

    def evaluate(self, expr, **values) -> complex:
        """Evaluate an expression at the defaults of the symbolic parameters (or ``values``).

        Parameters
        ----------
        expr : sympy.Expr
            An expression in the symbolic parameters.
        **values
            Values of symbolic parameters, ``name=value``.

        Returns
        -------
        complex
            The value.

        Raises
        ------
        ParameterError
            A name is not a symbolic parameter.
        """
        subs = dict(self.defaults)
        for k, val in values.items():
            sym = next((s for s in self.symbolic if s.name == k), None)
            if sym is None:
                raise ParameterError(f"{k!r} is not a symbolic parameter of this SNF {[s.name for s in self.symbolic]}.")
            subs[sym] = val
        return complex(sp.N(sp.sympify(expr).xreplace(subs)))

    # ---------------------------------------------------------------- forms (normalised, <q,q> = 1)
    def _scaled(self, S: Series, kind: str, u=None, ub=None, v=V):
        u = sp.Symbol("u") if u is None else u
        ub = sp.Symbol("ubar") if ub is None else ub
        q = self._qn2
        if kind == "reduced":
            fn = lambda j, k: q ** sp.Rational(1 - j - k, 2)
        elif kind == "scalar":
            fn = lambda j, k: q ** sp.Rational(-(j + k), 2)
        else:
            fn = lambda j, k: sp.Integer(1)
        e = _series_expr(S, fn, u, ub, v)
        return sp.expand(e) if self.exact else e

    def complex_form(self) -> sp.Expr:
        """Right-hand side of (3.9), ``du/dtau = g(u, ubar, v)`` (``<q, q> = 1``)."""
        return self._scaled(self.core.g, "reduced")

    def polar_form(self) -> tuple:
        """``(dR/dtau, dtheta/dtau)`` of (3.10) as expressions in ``R`` and ``v``."""
        R = sp.Symbol("R", nonnegative=True)
        if self.angular == "parameter":
            ang = 1 + sp.Add(*[c * V**m for m, c in enumerate(self.b)]) * R**2
        else:
            ang = 1 + sp.Add(*[c * R ** (2 * (k + 1)) for k, c in enumerate(self.b)])
        return self.sigma * V * R + self.a * R**3, ang

    def transformation(self) -> sp.Expr:
        """``z = Phi(u, ubar, v)`` (the near-identity transformation (3.6), ``<q, q> = 1``)."""
        return self._scaled(self.core.Phi, "reduced")

    def time_rescaling(self) -> sp.Expr:
        """``T(u, ubar, v)`` with ``omega dt = (1 + T) dtau``."""
        return self._scaled(self.core.T, "scalar")

    def parameter_rescaling(self) -> sp.Expr:
        """``P(v)`` with ``mu = parameter - parameter_c = P(v)``."""
        return sp.Add(*[c * V ** (m + 1) for m, c in enumerate(self.p)])

    # ---------------------------------------------------------------- LCO
    def _s_star(self):
        """``s = |u|^2`` on the cycle in the internal parametrisation."""
        a_int = self.a * self._qn2
        return -self.sigma * V / a_int

    def amplitude_expr(self) -> sp.Expr:
        """``R(v) = sqrt(-sigma v / a)`` (``<q, q> = 1``), the exact LCO amplitude of (3.10)."""
        return sp.sqrt(-self.sigma * V / self.a)

    def _b_on_cycle(self, s):
        """``b(v) s`` ("parameter") or ``sum b_k s^k`` ("yu"), internal s."""
        q = self._qn2
        if self.angular == "parameter":
            return sp.Add(*[c * q * V**m for m, c in enumerate(self.b)]) * s
        return sp.Add(*[c * q ** (k + 1) * s ** (k + 1) for k, c in enumerate(self.b)])

    def frequency_expr(self) -> sp.Expr:
        """Physical angular frequency ``omega (1 + b(v) R^2) / (1 + T(R^2, v))`` of the LCO."""
        s = self._s_star()
        Texpr = sp.Integer(0)
        ring = self.core.ring
        for key, c in self.core.T.terms.items():
            j, k, l = ring.jkl(key)
            mono = s ** j * V**l
            for sym, pe in zip(ring.params, ring.unpack(key)[3:]):
                mono *= sym**pe
            Texpr += ring.field.to_sympy(c) * mono
        return self._omega_expr() * (1 + self._b_on_cycle(s)) / (1 + Texpr)

    def floquet_log_expr(self) -> sp.Expr:
        """``ln m`` of the nontrivial Floquet multiplier predicted by the SNF.

        ``2 pi (-2 sigma v) / (1 + b(v) R^2)`` (the orbital check of the SNF).
        """
        return 2 * sp.pi * (-2 * self.sigma * V) / (1 + self._b_on_cycle(self._s_star()))

    def orbit_exprs(self) -> dict:
        """State values on the LCO as expressions in ``(v, theta)`` (and the symbolic parameters)."""
        th = sp.Symbol("theta", real=True)
        return {name: e for name, e in self._orbit(th).items()}, th

    def _orbit(self, th):
        Rint = sp.sqrt(self._s_star())
        u, ub = Rint * sp.exp(sp.I * th), Rint * sp.exp(-sp.I * th)
        return {name: S.to_expr(u, ub, V) if isinstance(S, Series) else S for name, S in self.states.items()}

    def kernel(self, what: str = "amplitude"):
        """Compiled vectorised callable (via :func:`normalform.model.compile_expressions`).

        ``"amplitude"``: ``R(v)``; ``"frequency"``: ``Omega(v)``; ``"parameter"``: the model parameter
        ``p_c + P(v)``; ``"orbit"``: ``f(v, theta)`` with the states stacked on axis 0 (the LCO in
        the original coordinates, through the inverse transformations). Keyword arguments
        override the symbolic parameters.

        Parameters
        ----------
        what : {"amplitude", "frequency", "parameter", "orbit"}
            The quantity, default ``"amplitude"``.

        Returns
        -------
        callable
            ``f(v, **symbolic_values)`` (``f(v, theta, ...)`` for ``"orbit"``).

        Raises
        ------
        OptionError
            Unknown ``what``.
        """
        syms = list(self.symbolic)
        th = sp.Symbol("theta", real=True)
        if what == "amplitude":
            exprs, args = [self.amplitude_expr()], [V]
        elif what == "frequency":
            exprs, args = [self.frequency_expr()], [V]
        elif what == "parameter":
            exprs, args = [sp.Float(self.hopf.value, 17) + self.parameter_rescaling()], [V]
        elif what == "orbit":
            exprs, args = list(self._orbit(th).values()), [V, th]
        else:
            raise OptionError("what must be 'amplitude', 'frequency', 'parameter' or 'orbit'.")
        kern = compile_expressions(exprs, [*args, *syms], f"snf.{what}")
        names = [s.name for s in syms]
        defaults = {s.name: float(self.defaults[s]) for s in syms}

        def f(*xs, **values):
            bad = set(values) - set(names)
            if bad:
                raise ParameterError(f"{sorted(bad)} are not symbolic parameters of this SNF {names}.")
            pv = [np.asarray(values.get(nm, defaults[nm]), dtype=float) for nm in names]
            with np.errstate(invalid="ignore"):
                out = kern(*[np.asarray(x, dtype=float) for x in xs], *pv)
            out = np.real(out) if what == "orbit" else out[0]
            if np.iscomplexobj(out):
                out = np.where(np.abs(out.imag) <= 1e-12 * (1 + np.abs(out)), out.real, np.nan)
            return out

        f.__doc__ = f"SNF {what} of {self.system.name} (args: {'v, theta' if what == 'orbit' else 'v'}, {names})"
        return f

    def v_of_parameter(self, values, **params) -> np.ndarray:
        """``v`` on the SNF branch for parameter value(s).

        The root of ``P(v) = value - p_c`` on the segment from ``v = 0`` to the first extremum
        of ``P`` (the SNF's fold); NaN beyond it or on the side without an LCO.

        Parameters
        ----------
        values : float or array_like
            Values of the bifurcation parameter.
        **params
            Values of symbolic parameters.

        Returns
        -------
        numpy.ndarray
            ``v`` for each value.
        """
        vals = np.atleast_1d(np.asarray(values, dtype=float))
        coeffs = [0.0] + [self.evaluate(c, **params).real for c in self.p]
        poly = np.polynomial.Polynomial(coeffs)
        sgn = -np.sign(self.evaluate(self.sigma).real * self.evaluate(self.a, **params).real)
        dP = poly.deriv()
        crit = [r.real for r in dP.roots() if abs(r.imag) < 1e-12 and r.real * sgn > 0] if len(coeffs) > 2 else []
        vmax = min((abs(r) for r in crit), default=np.inf)
        out = np.full(vals.shape, np.nan)
        mu = vals - float(self.hopf.value)
        for i, m in enumerate(mu):
            roots = (poly - m).roots()
            cand = [r.real for r in roots if abs(r.imag) <= 1e-9 * (1 + abs(r)) and r.real * sgn >= 0
                    and abs(r.real) <= vmax * (1 + 1e-12)]
            if cand:
                out[i] = min(cand, key=abs)
        return out

    def lco(self, values, n_theta: int = 256, **params) -> dict:
        """LCO at parameter value(s) predicted by the SNF.

        Parameters
        ----------
        values : float or array_like
            Values of the bifurcation parameter.
        n_theta : int, default 256
            Number of phase points on each orbit.
        **params
            Values of symbolic parameters.

        Returns
        -------
        dict
            ``values``, ``v``, ``R``, physical ``frequency`` and ``amplitudes`` (the half
            peak-to-peak amplitude of every state; NaN where the SNF branch has no point).
        """
        v = self.v_of_parameter(values, **params)
        th = np.linspace(0.0, 2 * np.pi, n_theta, endpoint=False)
        orb = self.kernel("orbit")(v[:, None], th[None, :], **params)
        amps = {name: 0.5 * (_peak(orb[i]) + _peak(-orb[i])) for i, name in enumerate(self.states)}
        return {"values": np.atleast_1d(np.asarray(values, float)), "v": v,
                "R": self.kernel("amplitude")(v, **params), "frequency": self.kernel("frequency")(v, **params),
                "amplitudes": amps}

    # ---------------------------------------------------------------- series in mu (comparison)
    def _n_terms(self):
        return (self.order - 1) // 2

    def harmonic_amplitude_squared_series(self, state: str, n: int | None = None) -> sp.Expr:
        """Squared first-harmonic amplitude of ``state`` on the LCO as a series in ``mu``.

        Parameters
        ----------
        state : str
            A state name.
        n : int, optional
            Highest power of ``mu``; default the number of consistent terms.

        Returns
        -------
        sympy.Expr
            The series through ``mu^n``.
        """
        n = self._n_terms() if n is None else n
        S = self.states[state]
        ring = S.ring
        s = self._s_star()
        c = sp.Integer(0)
        for key, coef in S.terms.items():
            j, k, l = ring.jkl(key)
            if j == k + 1:
                mono = s**k * V**l
                for sym, pe in zip(ring.params, ring.unpack(key)[3:]):
                    mono *= sym**pe
                c += ring.field.to_sympy(coef) * mono
        sq = sp.expand(4 * s * c * sp.conjugate(c))
        vm = _v_of_mu(sp.expand(self.parameter_rescaling()), n)
        return _truncate_mu(sq.xreplace({V: vm}), n)

    def frequency_series(self, n: int | None = None) -> sp.Expr:
        """Physical LCO frequency as a series in ``mu`` through ``mu^n``.

        Parameters
        ----------
        n : int, optional
            Highest power of ``mu``; default the number of consistent terms.

        Returns
        -------
        sympy.Expr
            The series.
        """
        n = self._n_terms() if n is None else n
        f = sp.series(self.frequency_expr(), V, 0, n + 1).removeO()
        vm = _v_of_mu(sp.expand(self.parameter_rescaling()), n)
        return _truncate_mu(sp.expand(f).xreplace({V: vm}), n)

    def to_dict(self) -> dict:
        """The ``"simplest_normal_form"`` entries of the JSON report.

        Returns
        -------
        dict
            JSON-ready entries.
        """
        return _entries(self)

    def __str__(self) -> str:
        dR, dth = self.polar_form()
        return "\n".join([
            f"Simplest normal form of {self.system.name} at {self.parameter} = {self.hopf.value:.10g}, order {self.order} "
            f"({'exact' if self.exact else 'floating'}, angular {self.angular!r}, closure {self.closure})",
            f"  mu = {self.parameter} - {self.parameter}_c = {sp.sstr(self.parameter_rescaling(), full_prec=False)}",
            f"  dR/dtau = {sp.sstr(dR, full_prec=False)}",
            f"  dtheta/dtau = {sp.sstr(dth, full_prec=False)}",
            f"  certificate residual {self.residual:.3g}",
            f"  Convention: {CONVENTION.rstrip('.')}; {SNF_CONVENTION}",
        ])


def simplest_normal_form(
    system: System,
    order: int = 3,
    *,
    symbolic: Sequence[str] | str | None = None,
    hopf: HopfPoint | None = None,
    angular: str = "parameter",
    closure: bool | str = "auto",
    exact: bool | str = "auto",
    progress: Progress = None,
) -> SimplestNormalForm:
    """Simplest normal form (paper 001 (3.5)-(3.10); Yu and Leung 2003) to order ``order``.

    With time rescaled by ``omega(mu)`` and the parameter by ``mu = P(v)``, the form is
    ``R' = sigma v R + a R^3`` exactly and ``theta' = 1 + b(v) R^2`` (paper 001 (3.10)), with
    ``a = l1`` for ``<q, q> = 1`` and ``b(0) = Im c1 / omega - Re c2 / Re c1``.

    Parameters
    ----------
    system : System
        The model.
    order : int, default 3
        Odd weighted order ``K >= 3`` (``deg v = 2``); even orders are rounded down.
    symbolic : str or sequence of str, optional
        Parameters kept as symbols (e.g. ``"k_a2,k_a3"``); beyond order 3 the recursion
        divides by ``a = l1``, which must then be numeric.
    hopf : HopfPoint, optional
        The Hopf point (default: the model's first).
    angular : {"parameter", "yu"}
        ``theta' = 1 + b(v) R^2`` (default) or Yu-Leung's ``1 + sum_k b_k R^{2k}``.
    closure : bool or "auto", default "auto"
        Run the recursion two orders further so the top angular coefficient is the invariant
        one ("auto": when ``a`` is numeric).
    exact : bool or "auto", default "auto"
        See :func:`normalform.center_manifold`.
    progress : bool or callable, optional
        True prints; a callable receives a :class:`normalform.progress.ProgressEvent` per degree
        (``data``: ``stage``, ``degree``, ``of``).

    Returns
    -------
    SimplestNormalForm
        The coefficients, transformations and certificate.

    Raises
    ------
    DegenerateError
        ``a = l1 = 0`` (a Bautin point: the SNF divides by ``a``).
    OptionError
        Invalid ``angular`` or ``order``.
    DefectivePairError, ResonanceError, NonSmoothError, ParameterError
        As :func:`center_manifold`.

    See Also
    --------
    normal_form : the classical normal form.

    Examples
    --------
    The Brusselator (``A = 1``): ``a = l1 = -1/2``, ``sigma = 1/2``, ``b(0) / a = 5/27``:

    >>> import normalform as nf
    >>> bru = nf.System.from_equations(
    ...     ["x", "y"], ["A - (B + 1)*x + x**2*y", "B*x - x**2*y"], {"A": 1, "B": 2},
    ...     name="brusselator", hopf={"parameter": "B", "bracket": (1.5, 3), "equilibrium": {"x": 1, "y": 2}})
    >>> snf = nf.simplest_normal_form(bru, 3)
    >>> snf.a, snf.sigma, snf.b[0] / snf.a, snf.criticality
    (-1/2, 1/2, 5/27, 'supercritical')
    """
    if not isinstance(order, (int, np.integer)) or order < 3:
        raise OptionError(f"the simplest normal form needs an integer order >= 3, got {order!r}.")
    K = int(order) if order % 2 else int(order) - 1
    progress = progress_reporter(progress)
    want = closure
    cm = center_manifold(system, K + 2 if want in (True, "auto") else K, symbolic=symbolic, hopf=hopf, style="graph",
                         mu_weight=2, exact=exact)
    crit, symbolic_l1 = _l1_criticality(cm)
    if crit.verdict == "degenerate" and not symbolic_l1:
        _refuse_degenerate(system, K, symbolic, cm.hopf, exact, crit)
    f = cm.ring.field
    w = f.from_sympy(cm.omega_expr) if f.exact else complex(float(cm.hopf.omega))
    iw = f.one / w
    F = cm.R.scale(iw)
    F.terms[cm.ring.key(1, 0, 0)] = F.terms.get(cm.ring.key(1, 0, 0), f.zero) + f.from_sympy(sp.I)
    defaults = {s: cm.system.defaults[s.name] for s in cm.symbolic}
    weights = [float(defaults[s]) for s in cm.ring.params]
    try:
        core = simplest_from_series(F, K, angular=angular, closure=want in (True, "auto"), weights=weights,
                                    progress=progress)
    except DegenerateError:
        if want != "auto":
            raise
        core = simplest_from_series(F, K, angular=angular, closure=False, weights=weights, progress=progress)
    qn2 = f.to_sympy(cm.q_norm2)
    simp = sp.expand if cm.exact else (lambda e: e)
    sigma = simp(core.sigma.param_expr())
    a = simp(core.a.param_expr() / qn2)
    b = []
    if angular == "parameter":
        top = (K - 1) // 2 - 1
        for m in range(top + 1):
            b.append(simp(core.b.coefficient(0, 0, m).param_expr() / qn2))
    else:
        for k in range(1, (K - 1) // 2 + 1):
            b.append(simp(core.b.coefficient(k, 0, 0).param_expr() / qn2**k))
    p = tuple(simp(core.P.coefficient(0, 0, m).param_expr()) for m in range(1, (K - 1) // 2 + 1))
    # LCO in the original coordinates: x = x0 + H(Phi, conj(Phi), P(v))
    cring = core.ring
    states = {}
    x0 = cm.hopf.equilibrium
    for i, name in enumerate(cm.system.state_names):
        Hi = cm.H[i]
        Xi = _compose(Hi, core.Phi, core.Phi.conj(), core.P, K, cring)
        c0 = f.from_sympy(sp.nsimplify(x0[i]) if cm.exact else float(x0[i]))
        Xi.terms[0] = Xi.terms.get(0, f.zero) + c0
        states[name] = Xi.prune()
    for wmsg in cm.hopf.validity_warnings:
        warnings.warn(wmsg["message"], ValidityWarning, stacklevel=2)
    cert = cm.certificate()
    if cert["ok"] is False:
        warnings.warn(f"the certificate of the center manifold under the SNF of {system.name} failed: residual ~ "
                      f"eps^{cert['observed_order']:.2f}, expected eps^{cert['expected_order']}.", CrossCheckWarning,
                      stacklevel=2)
    return SimplestNormalForm(
        manifold=cm, core=core, order=K, angular=angular, closure=core.closure, sigma=sigma, a=a, b=tuple(b), p=p,
        residual=core.residual, exact=cm.exact, symbolic=tuple(cm.symbolic), defaults=defaults, states=states,
        criticality_info=crit, checks={"certificate": cert})


def _l1_criticality(cm: CenterManifold) -> tuple[Criticality, bool]:
    """The criticality rule on ``l1`` from the graph-style reduced dynamics, before the SNF
    recursion divides by ``a = l1``; and whether ``l1`` depends on the symbolic parameters
    (then it is judged at their defaults, and a vanishing value there is not refused: the
    order-3 SNF stays valid as a function of the parameters).

    With ``r_jk`` the coefficients of ``z^j zbar^k`` of ``R`` (for ``<q, q> = 1``) the planar
    formula (Kuznetsov, *Elements*, (3.20); Guckenheimer and Holmes (3.4.11)) reads
    ``c1 = r21 + i/(2 omega) (2 r20 r11 - 2 |r11|^2 - 4/3 |r02|^2)``; the size of its terms is
    ``M(r21) + (2 |r20 r11| + 2 |r11|^2 + 4/3 |r02|^2) / (2 omega)`` with ``M`` the majorant of
    :meth:`CenterManifold.coefficient_scales`.
    """
    def r(j, k):
        return cm.normalised_coefficient(cm.R, j, k, 0, reduced=True)

    w = cm.omega_expr
    c1 = r(2, 1) + sp.I / (2 * w) * (2 * r(2, 0) * r(1, 1) - 2 * r(1, 1) * sp.conjugate(r(1, 1))
                                     - sp.Rational(4, 3) * r(0, 2) * sp.conjugate(r(0, 2)))
    l1 = _real_part(sp.expand(c1)) / w
    subs = {s: cm.system.defaults[s.name] for s in cm.symbolic}

    def num(e):
        return complex(sp.N(sp.sympify(e).xreplace(subs)))

    omega = float(cm.hopf.omega)
    scale = (cm.coefficient_scales().get((2, 1, 0), 0.0)
             + (2 * abs(num(r(2, 0)) * num(r(1, 1))) + 2 * abs(num(r(1, 1))) ** 2
                + 4 / 3 * abs(num(r(0, 2))) ** 2) / (2 * omega)) / omega
    exact_zero = None
    depends = bool(sp.sympify(l1).free_symbols)
    if cm.exact:
        e = sp.simplify(l1)
        depends = bool(e.free_symbols)
        if not depends:
            exact_zero = bool(e == 0)
    return classify([Coefficient(1, num(l1).real, scale, exact_zero)]), depends


def _refuse_degenerate(system, K, symbolic, hopf, exact, crit: Criticality):
    """l1 vanishes: the SNF does not exist; raise with the verdict of the classical normal form."""
    order = max(K, 5)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        nf = normal_form(system, order, symbolic=symbolic, hopf=hopf, exact=exact, checks=False)
    verdict = nf.criticality_info
    exc = DegenerateError(
        f"l1 vanishes at this Hopf point ({crit.coefficients[0].why(crit.rtol)}): the simplest normal form "
        f"divides by a = l1 and does not exist here. The classical normal form of order {order} says: "
        f"{verdict.note}. Use normalform.normal_form(model, {order}), or the report without --normal-form simplest."
    )
    exc.criticality = verdict
    raise exc


# ---------------------------------------------------------------------- report entries
def _sstr(e) -> str:
    return sp.sstr(e, full_prec=False)


def _entries(snf: SimplestNormalForm) -> dict:
    def entry(expr, **extra):
        v = snf.evaluate(expr)
        return {**extra, "expr": _sstr(expr), "value": v.real if abs(v.imag) <= 1e-14 * (1 + abs(v)) else [v.real, v.imag]}

    dR, dth = snf.polar_form()
    core = snf.core
    u, ub = sp.Symbol("u"), sp.Symbol("ubar")

    def terms(expr_series, kind):
        ring = expr_series.ring
        out = []
        for key in sorted(expr_series.terms, key=lambda k: (ring.degree(k), ring.unpack(k))):
            j, k, l = ring.jkl(key)
            sub = Series(ring, {key: expr_series.terms[key]})
            e = snf._scaled(sub, kind, u, ub)
            coef = sp.expand(e / (u**j * ub**k * V**l)) if e != 0 else e
            out.append(entry(coef, j=j, k=k, l=l))
        return out

    doc = {
        "kind": "simplest",
        "order": snf.order,
        "angular": snf.angular,
        "closure": snf.closure,
        "parameter": snf.parameter,
        "mu": f"{snf.parameter} - {snf.hopf.value!r}",
        "symbolic": [s.name for s in snf.symbolic],
        "exact": snf.exact,
        "source": "reduced dynamics on the center manifold, style 'graph', mu_weight 2 (paper 001 App. A)",
        "complex_form": "u' = (i + sigma v) u + a u^2 ubar + i b(v) u^2 ubar" if snf.angular == "parameter"
        else "u' = (i + sigma v) u + a u^2 ubar + i sum_k b_k u^(k+1) ubar^k",
        "polar_form": {"dR/dtau": _sstr(dR), "dtheta/dtau": _sstr(dth)},
        "sigma": entry(snf.sigma),
        "a": entry(snf.a),
        "b": [entry(c, power=m + (0 if snf.angular == "parameter" else 1)) for m, c in enumerate(snf.b)],
        "b_variable": "v" if snf.angular == "parameter" else "R^2",
        "b_top_note": ("top angular coefficient is the invariant one (recursion closed two orders further)"
                       if snf.closure else "top angular coefficient fixed by a vanishing time-rescaling coefficient "
                       "(not invariant; paper 001's order-3 choice)"),
        "parameter_rescaling": {"expr": _sstr(snf.parameter_rescaling()),
                                "p": [entry(c, power=m + 1) for m, c in enumerate(snf.p)]},
        "transformation": {"h": terms(core.Phi, "reduced"), "T": terms(core.T, "scalar")},
        "lco": {"amplitude": _sstr(snf.amplitude_expr()), "side": None},
        "certificate": {"residual": snf.residual, "exact_zero": core.residual_exact_zero,
                        "meaning": "Phi_u g + Phi_ubar conj(g) - (1 + T) F(Phi, conj(Phi), P(v)) up to the order"},
        "criticality": snf.criticality,
        "criticality_rule": snf.criticality_info.to_dict() if snf.criticality_info is not None else None,
        "checks": {k: dict(v) for k, v in snf.checks.items()},
        "validity_warnings": snf.validity_warnings,
        "convention": f"{CONVENTION.rstrip('.')}; {SNF_CONVENTION}",
    }
    try:
        sig, a = snf.evaluate(snf.sigma).real, snf.evaluate(snf.a).real
        doc["lco"]["side"] = "below" if sig / a > 0 else "above"
        doc["lco"]["stable"] = a < 0
    except (TypeError, ValueError):  # pragma: no cover
        pass
    return {"normal_form": doc}


def snf_report_entries(system: System, hopf_point: HopfPoint | None, order: int, symbolic=None) -> dict:
    """JSON entries for ``normalform report MODEL --normal-form simplest --order K``.

    Returns ``{"normal_form": {"kind": "simplest", ...}}`` (the SNF, the transformation, the
    certificate and the convention).
    """
    snf = simplest_normal_form(system, order, symbolic=symbolic, hopf=hopf_point)
    return _entries(snf)
