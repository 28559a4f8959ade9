"""Numeric first Lyapunov coefficient of a :class:`~normalform.model.NumericModel` (no SymPy).

The multilinear forms come from :func:`normalform.model.multilinear_form` (Taylor coefficients
along complex lines by the DFT on circles); the linear algebra is sparse (SuperLU), and c1 is
Kuznetsov's formula (:mod:`normalform.forms._kuznetsov`).
"""

from __future__ import annotations

import time
import types
import warnings
from dataclasses import dataclass, field
from typing import Mapping, Sequence

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sps
import scipy.sparse.linalg as spla

from .._frozen import FrozenResult, short_repr
from .._arrays import freeze as _freeze
from ..convention import CONVENTION  # the one pinned convention text
from ..errors import (
    ConvergenceError,
    DefectivePairError,
    IllConditionedWarning,
    NotAHopfPointError,
    OptionError,
    OptionTypeError,
    ResonanceError,
)
from ..model._numeric import (DEFAULT_POINTS, DEFAULT_RADIUS, NumericModel, _check_circle, _evaluation, _forms_at, _point,
                              _scale_vector)
from ._criticality import Coefficient, classify
from ._kuznetsov import c1_terms, project
from .._keywords import renamed_keywords
from .. import config as _config
from ..equilibria._hopf_point import HopfPoint
from ..progress import Progress, progress_reporter, report_progress
from ._at_hopf import point_of

__all__ = ["NumericLyapunov", "numeric_lyapunov"]

_DENSE_MAX = 8  # eigenvalue search by dense LAPACK eig for n <= this (ARPACK needs k < n - 1)
_COND_WARN = 1e10
_COND_FAIL = 1e13


class _LU:
    def __init__(self, M, label):
        self.M = sps.csc_matrix(M)
        self.label = label
        try:
            self.lu = spla.splu(self.M)
        except RuntimeError as exc:
            raise ResonanceError(f"{label} is singular ({exc}): an eigenvalue lies exactly at the shift.") from None
        self.norm1 = float(spla.norm(self.M, 1))

    def solve(self, b, trans="N"):
        b = np.asarray(b)
        if np.iscomplexobj(b) and self.M.dtype.kind != "c":
            return self.lu.solve(np.ascontiguousarray(b.real), trans=trans) + 1j * self.lu.solve(
                np.ascontiguousarray(b.imag), trans=trans)
        return self.lu.solve(np.ascontiguousarray(b, dtype=np.result_type(b, self.M.dtype)), trans=trans)

    def backward_error(self, x, b):
        den = self.norm1 * np.linalg.norm(x) + np.linalg.norm(b)
        return float(np.linalg.norm(self.M @ x - b) / den) if den > 0 else 0.0

    def condition(self):
        n = self.M.shape[0]
        dtype = np.result_type(self.M.dtype, np.float64)
        if n <= 2:
            return float(np.linalg.cond(self.M.toarray(), 1))
        inv = spla.LinearOperator((n, n), matvec=self.solve, rmatvec=lambda v: self.solve(v, trans="H"),
                                  dtype=dtype)
        return float(self.norm1 * spla.onenormest(inv))


def _nearest_eigenvalues(A, target: complex, k: int = 3) -> np.ndarray:
    """Eigenvalues of ``A`` nearest ``target`` (dense for small n, shift-invert ARPACK otherwise)."""
    n = A.shape[0]
    if n <= _DENSE_MAX:
        lam = sla.eigvals(A.toarray())
        return lam[np.argsort(np.abs(lam - target))][:k]
    k = max(1, min(k, n - 2))
    try:
        lam = spla.eigs(A.astype(complex), k=k, sigma=target, which="LM", return_eigenvectors=False)
    except spla.ArpackNoConvergence:
        raise ConvergenceError(
            f"ARPACK (shift-invert at {target:.6g}) did not converge: eigenvalues cluster near the shift. "
            "Give a closer omega_guess, or omega itself.") from None
    except (RuntimeError, spla.ArpackError) as exc:  # the shift is (numerically) an eigenvalue
        if "singular" in str(exc).lower():
            return np.array([target])
        raise
    return lam[np.argsort(np.abs(lam - target))]


def _bordered_vectors(A, omega: float, seed: int = 20240531):
    """Null vectors of ``i omega - A`` and of its adjoint from one bordered factorisation.

    ``K = [[i omega - A, b], [c^H, 0]]``; ``K [q; s] = e`` gives ``(i omega - A) q = -s b``
    (``s ~ 0`` at a Hopf point) and ``K^H [p; t] = e`` gives ``(-i omega - A^T) p = -t c``.
    """
    n = A.shape[0]
    rng = np.random.default_rng(seed)
    b = rng.standard_normal(n) + 1j * rng.standard_normal(n)
    c = rng.standard_normal(n) + 1j * rng.standard_normal(n)
    b /= np.linalg.norm(b)
    c /= np.linalg.norm(c)
    M = (1j * omega * sps.identity(n, dtype=complex, format="csc") - A).tocsc()
    K = sps.bmat([[M, sps.csc_matrix(b.reshape(-1, 1))], [sps.csc_matrix(c.conj().reshape(1, -1)), None]],
                 format="csc")
    lu = _LU(K, "the bordered matrix [[i omega - A, b], [c^H, 0]]")
    e = np.zeros(n + 1, dtype=complex)
    e[n] = 1.0
    return lu.solve(e)[:n], lu.solve(e, trans="H")[:n]


# ====================================================================== result
@dataclass(frozen=True, repr=False)
class NumericLyapunov(FrozenResult):
    """First Lyapunov coefficient of a numeric model (Kuznetsov (3.20), forms from circles).

    Attributes
    ----------
    c1 : complex
        ``w' = i omega w + c1 w|w|^2`` for ``<q, q> = 1``.
    l1 : float
        ``Re c1 / omega``.
    omega : float
    q, p : ndarray
        ``A q = i omega q``, ``A^T p = -i omega p``, ``<q, q> = 1``, ``<p, q> = 1``.
    h20, h11 : ndarray
        ``(2 i omega - A)^-1 B(q, q)`` and ``-A^-1 B(q, qbar)`` (real).
    eigenvalue : complex
        The Rayleigh quotient ``<p, A q>`` (``~ i omega``; its real part is the distance of the
        point from the Hopf point in the damping direction).
    forms : mapping
        The form values at the primary radius: ``"B(q,q)"``, ``"B(q,qbar)"``,
        ``"C(q,q,qbar)"``, ``"B(qbar,h20)"``, ``"B(q,h11)"``.
    diagnostics : mapping str -> float
        ``equilibrium_residual`` (``||f(x0)||_inf``), ``eig_residual_q``/``_p``
        (``||A q - i omega q|| / (||A||_1 ||q||)``), ``re_lambda`` (``|Re eigenvalue|``),
        ``pq_error``, ``qq_error``, ``residual_h20``/``_h11`` (backward errors),
        ``cond_2``/``cond_0`` (1-norm condition estimates of ``2 i omega - A`` and ``A``),
        ``form_error_<form>`` (``||F(r) - F(r/2)||_inf``, relative to
        ``max(||F(r)||_inf, |f| / r^k)``, see :class:`FormEvaluation`),
        ``form_roundoff_<form>`` (the a priori ``eps |f| / r^k`` bound relative to ``||F||_inf``,
        capped at 1),
        ``c1_radius_error`` (``|c1(r) - c1(r/2)| / |c1(r)|``), ``radius``, ``points``,
        ``f_evaluations``, ``imag_h11`` (``||Im B(q,qbar)||_inf`` relative as above; it is
        real in exact arithmetic, so this is round-off), ``c1_terms_scale``
        (``(|<p,C(q,q,qbar)>| + |<p,B(qbar,h20)>| + 2 |<p,B(q,h11)>|) / 2``, the size against which
        a vanishing ``c1`` is judged).
    timings : mapping str -> float
        Wall seconds: ``"eigenvectors"``, ``"forms"``, ``"solves"``, ``"total"``.
    model : NumericModel
        The model.
    x0 : ndarray
        The equilibrium at the Hopf point.

    See Also
    --------
    numeric_lyapunov : computes it.

    Examples
    --------
    >>> import normalform as nf
    >>> r2 = "(x**2 + y**2)"
    >>> sl = nf.System.from_equations(
    ...     ["x", "y"], [f"mu*x - y - x*{r2} + x*{r2}**2/2", f"x + mu*y - y*{r2} + y*{r2}**2/2"],
    ...     {"mu": 0}, name="stuart_landau")
    >>> res = nf.numeric_lyapunov(nf.model.NumericModel.from_system(sl), x0=[0, 0], omega=1.0)
    >>> round(res.l1, 9), res.criticality
    (-2.0, 'supercritical')
    """

    c1: complex
    l1: float
    omega: float
    q: np.ndarray
    p: np.ndarray
    h20: np.ndarray
    h11: np.ndarray
    eigenvalue: complex
    forms: Mapping[str, np.ndarray]
    diagnostics: Mapping[str, float]
    timings: Mapping[str, float]
    model: NumericModel = field(default=None)
    x0: np.ndarray = field(default=None)

    @property
    def convention(self) -> str:
        """The convention the coefficients follow (:data:`normalform.CONVENTION`)."""
        return CONVENTION

    @property
    def criticality_info(self):
        """The one criticality rule (:mod:`normalform.forms`) applied to ``l1``.

        ``l1`` vanishes when ``|l1|`` is below ``DEFAULT_RTOL`` times the size of its terms
        (``diagnostics["c1_terms_scale"] / omega``) or below the path's own uncertainty
        ``|c1(r) - c1(r/2)| / omega``.  This path computes ``l1`` only, so a vanishing ``l1`` is
        "degenerate" with the advice to compute ``l2`` elsewhere."""
        d = self.diagnostics
        unc = d.get("c1_radius_error", 0.0) * abs(self.c1) / self.omega
        coeff = Coefficient(1, float(self.l1), d.get("c1_terms_scale", abs(self.c1)) / self.omega, None, unc)
        return classify([coeff], advice=(
            "numeric_lyapunov computes l1 only: get l2 from normalform.normal_form(system, 5) or "
            "normalform.invariant_coefficients(..., order=2) on the symbolic model"))

    @property
    def criticality(self) -> str:
        """``"supercritical"``, ``"subcritical"`` or ``"degenerate"``.

        ``"degenerate"`` when l1 vanishes (see :attr:`criticality_info`).
        """
        return self.criticality_info.verdict

    @property
    def degeneracy(self) -> dict | None:
        """``{"vanishing": ["l1"], ...}`` when ``l1`` vanishes; None otherwise."""
        return self.criticality_info.degeneracy

    def _summary(self) -> dict:
        d = self.diagnostics
        return {"c1": self.c1, "l1": self.l1, "omega": self.omega, "n": self.q.size, "_criticality": self.criticality,
                "c1_radius_error": d.get("c1_radius_error"), "re_lambda": d.get("re_lambda")}

    def __repr__(self) -> str:
        return short_repr("NumericLyapunov", self._summary())

    def __str__(self) -> str:
        d = self.diagnostics
        return (f"NumericLyapunov(c1={self.c1.real:.15g}{self.c1.imag:+.15g}j, l1={self.l1:.15g}, "
                f"omega={self.omega:.15g}, n={self.q.size}, {self.criticality}; "
                f"c1_radius_error={d.get('c1_radius_error', float('nan')):.2g}, "
                f"re_lambda={d.get('re_lambda', float('nan')):.2g}, time={self.timings.get('total', 0):.3g} s; "
                f"convention: {CONVENTION})")


# ====================================================================== main entry
@renamed_keywords({"params": "parameter_values"})
def numeric_lyapunov(
    model: NumericModel,
    hopf: HopfPoint | None = None,
    *,
    parameter_values: Mapping[str, float] | Sequence[float] | None = None,
    x0: Sequence[float] | None = None,
    omega: float | None = None,
    omega_guess: float | None = None,
    q: np.ndarray | None = None,
    p: np.ndarray | None = None,
    radius: float = DEFAULT_RADIUS,
    points: int = DEFAULT_POINTS,
    scale: float | Sequence[float] | None = None,
    tol: float | None = None,
    estimate_condition: bool = True,
    progress: Progress = None,
) -> NumericLyapunov:
    """First Lyapunov coefficient ``l1 = Re c1 / omega`` of a numeric model at a Hopf point.

    Kuznetsov, *Elements of Applied Bifurcation Theory*, 3rd ed., (3.20) (= K1-K3 of
    :mod:`normalform.forms`), with the multilinear forms ``B``, ``C`` extracted from
    evaluations of ``f`` on complex circles (module docstring) and sparse LU solves.

    Parameters
    ----------
    model : NumericModel
    hopf : HopfPoint, optional
        The Hopf point (:func:`normalform.hopf_point`): its equilibrium, parameter values,
        ``omega``, ``q`` and ``p`` are used.  Located from ``model.system`` when neither
        ``hopf`` nor ``x0`` is given.
    parameter_values : mapping or sequence, optional, keyword-only
        With ``x0``: parameter values (mapping: overrides of the defaults; sequence: all, in order).
    x0 : array (n,), keyword-only
        Instead of ``hopf``: the equilibrium at the Hopf point (checked: ``||f(x0)||_inf`` small).
    omega : float, optional
        The Hopf frequency if known: ``q``, ``p`` then come from one bordered sparse LU at
        ``i omega`` (checked by the Rayleigh quotient).
    omega_guess : float, optional
        Otherwise: a guess; the eigenvalue nearest ``i omega_guess`` is found by
        shift-invert ARPACK (``scipy.sparse.linalg.eigs``, ``sigma = i omega_guess``; dense
        ``eig`` for ``n <= 8``), must lie on the imaginary axis (``|Re lambda| <= tol |lambda|``),
        and ``omega = Im lambda``.  For ``n <= 8`` both may be omitted (the pair closest to
        the imaginary axis is taken).
    q, p : array, optional
        Eigenvectors to use instead (checked, normalised to the convention).
    radius, points, scale : keyword-only
        The circles (module docstring): ``points`` samples on ``|t| = radius`` after scaling
        each direction to ``max_i |w_i| / scale_i = 1``; default 16 points, radius 0.2,
        ``scale = max(1, ||x0||_inf)``.  Exact (to round-off ``~ eps |f| / radius^k``) for
        polynomial ``f`` of degree < ``points``.
    tol : float, keyword-only, optional
        Tolerance (default ``normalform.config.defaults["numeric.tol"]``) of the Hopf checks: ``|Re lambda| <= tol |lambda|``,
        ``|lambda - i omega| <= tol omega``, eigenvector residuals ``<= tol``, and
        ``||f(x0)||_inf <= tol max(1, ||A||_1 ||x0||_inf)``.
    estimate_condition : bool, keyword-only
        1-norm condition estimates of ``2 i omega - A`` and ``A`` (detect resonances; a few
        extra solves).
    progress : bool or callable, optional
        True prints; a callable receives a :class:`normalform.progress.ProgressEvent` as each
        stage starts (``data["stage"]`` is its name).

    Returns
    -------
    NumericLyapunov
        ``c1``, ``l1``, the eigenvectors, ``h20``, ``h11`` and the diagnostics.

    Raises
    ------
    NotAHopfPointError
        ``x0`` is not an equilibrium; no eigenvalue near ``i omega_guess`` on the imaginary
        axis (the message gives the eigenvalue found and ``|Re lambda|``); ``i omega`` is
        not an eigenvalue.
    ResonanceError
        ``A`` or ``2 i omega - A`` is (numerically) singular.
    DefectivePairError
        ``<p, q> ~ 0`` (non-semi-simple pair).
    OptionError
        Bad shapes or options; ``n > 8`` with neither ``omega`` nor ``omega_guess`` (a ``ValueError``).
    ConvergenceError
        ARPACK did not converge near ``i omega_guess``.

    Warns
    -----
    IllConditionedWarning
        A condition estimate exceeds 1e10.

    See Also
    --------
    invariant_coefficients : the same formulas with symbolic derivatives (and ``l2``).

    Examples
    --------
    The Stuart-Landau oscillator with ``c3 = -1`` has ``l1 = 2 Re c3 = -2``:

    >>> import normalform as nf
    >>> r2 = "(x**2 + y**2)"
    >>> sl = nf.System.from_equations(
    ...     ["x", "y"], [f"mu*x - y - x*{r2} + x*{r2}**2/2", f"x + mu*y - y*{r2} + y*{r2}**2/2"],
    ...     {"mu": 0}, name="stuart_landau")
    >>> model = nf.model.NumericModel.from_system(sl)
    >>> res = nf.numeric_lyapunov(model, x0=[0, 0])  # n <= 8: the pair nearest the axis
    >>> round(res.l1, 9), round(res.omega, 9)
    (-2.0, 1.0)

    Notes
    -----
    Cost: one ``eigs`` (when ``omega`` is not given), one bordered complex LU, LUs of
    ``2 i omega - A`` (complex) and ``A`` (real), and ``f`` on ``26`` circles of ``points``
    samples (416 evaluations by default), batched as ``(n, m)`` arrays.  The spectrum is
    never computed, so other eigenvalues on the imaginary axis are not detected unless they
    are resonant (0 or ``2 i omega``: caught by the condition estimates); eigenvalues near
    ``i omega_guess`` that cluster (e.g. slowly damped spatial modes) are separated by
    ARPACK, which returns the one nearest the shift.  Accuracy: forms exact to round-off
    ``~ eps |f| / r^k`` for polynomial ``f`` of degree < ``points`` (spectral for analytic
    ``f``; see ``diagnostics['c1_radius_error']`` and ``form_error_*``), then limited by
    the conditioning of the solves (``cond_2``, ``cond_0``): for the sparse Brusselator the
    relative error of ``l1`` grows from 1e-14 (n = 1000) to ~1e-11 (n = 20000), as
    ``cond(A) ~ 1/h^2``.
    """
    t_start = time.perf_counter()
    tol = _config.resolve(tol, "numeric.tol")
    reporter = progress_reporter(progress)
    stages = ("eigenvectors", "forms", "solves", "forms (second stage)")

    def say(stage):
        report_progress(reporter, "numeric_lyapunov", stages.index(stage), len(stages), f"numeric_lyapunov: {stage}",
                        stage=stage)

    if not isinstance(model, NumericModel):
        raise OptionTypeError(f"model must be a NumericModel (use NumericModel.from_system for a System), got {type(model).__name__}.")
    x0, params, omega, q, p, hopf = point_of("numeric_lyapunov", model.system, hopf, x0, parameter_values, omega, q, p)
    radius, points = _check_circle(radius, points)
    n = model.n
    x0 = _point(model, x0)
    pvec = model.parameter_vector(params)
    sc = _scale_vector(model, x0, scale)
    for name, v in (("omega", omega), ("omega_guess", omega_guess)):
        if v is not None and (not np.isfinite(float(v)) or float(v) <= 0):
            raise OptionError(f"{name} must be a positive frequency (eigenvalues +-i omega, omega > 0), got {v!r}.")
    diag: dict[str, float] = {"radius": radius, "points": float(points)}
    timings: dict[str, float] = {}

    # ---- the pipeline: linearisation, the pair +-i omega, its eigenvectors, forms, solves, c1
    say("eigenvectors")
    t0 = time.perf_counter()
    A, normA = _linearisation(model, x0, pvec, tol, diag)
    omega, q, p = _imaginary_pair(A, normA, n, omega, omega_guess, q, p, tol)
    q, p, lam_rq = _normalised_pair(A, normA, n, omega, q, p, tol, diag)
    timings["eigenvectors"] = time.perf_counter() - t0

    say("forms")
    t0 = time.perf_counter()
    qb = q.conj()
    r2 = radius / 2
    V1, RO1, S1, nev1 = _forms_at(model, x0, pvec, [(q, q), (q, qb), (q, q, qb)], sc, (radius, r2), points)
    timings["forms"] = time.perf_counter() - t0

    say("solves")
    t0 = time.perf_counter()
    L2, L0 = _factorisations(A, n, omega, estimate_condition, diag)
    sols = [_h_vectors(L2, L0, V1[0][j], V1[1][j]) for j in range(2)]
    h20, h11 = sols[0]
    diag["residual_h20"] = L2.backward_error(h20, V1[0][0])
    diag["residual_h11"] = L0.backward_error(h11, V1[1][0].real)
    diag["imag_h11"] = float(np.max(np.abs(V1[1][0].imag)) / S1[1][0]) if S1[1][0] > 0 else 0.0
    timings["solves"] = time.perf_counter() - t0

    # ---- forms, stage 2 (at both radii, each with its own h20, h11)
    say("forms (second stage)")
    t0 = time.perf_counter()
    # the primary h20, h11 at both radii (the forms' own error estimates) ...
    V2, RO2, S2, nev2 = _forms_at(model, x0, pvec, [(qb, h20), (q, h11)], sc, (radius, r2), points)
    # ... and the second radius's h20, h11 at the second radius (c1 entirely from radius / 2)
    V2b, _, _, nev2b = _forms_at(model, x0, pvec, [(qb, sols[1][0]), (q, sols[1][1])], sc, (r2,), points)
    timings["forms"] += time.perf_counter() - t0

    c1 = _c1_at_both_radii(p, V1, V2, V2b, diag)
    evals = _form_evaluations(V1, RO1, S1, V2, RO2, S2, radius, points, diag)
    diag["f_evaluations"] = float(nev1 + nev2 + nev2b)
    timings["total"] = time.perf_counter() - t_start
    return NumericLyapunov(
        c1=c1, l1=c1.real / omega, omega=omega, q=_freeze(q), p=_freeze(p), h20=_freeze(h20), h11=_freeze(h11),
        eigenvalue=lam_rq, forms=types.MappingProxyType({nm: fe.value for nm, fe in evals.items()}),
        diagnostics=types.MappingProxyType(diag), timings=types.MappingProxyType(timings),
        model=model, x0=_freeze(x0),
    )


def _linearisation(model, x0, pvec, tol, diag):
    """Step 1: ``A = f_x(x0)`` and the equilibrium check ``||f(x0)||_inf <= tol max(1, ||A||_1 ||x0||_inf)``."""
    A = model.jacobian_at(x0, pvec)
    normA = float(spla.norm(A, 1))
    fx = model.evaluate(x0.astype(float), pvec)
    diag["equilibrium_residual"] = float(np.max(np.abs(fx)))
    if not diag["equilibrium_residual"] <= tol * max(1.0, normA * float(np.max(np.abs(x0)))):
        raise NotAHopfPointError(f"x0 is not an equilibrium of {model.name!r}: ||f(x0)||_inf = "
                                 f"{diag['equilibrium_residual']:.3g}. Pass the equilibrium at the Hopf point.")
    return A, normA


def _hopf_eigenvalue(A, normA, n, omega_guess, tol):
    """Step 2a: the eigenvalue ``i omega`` (dense ``eig`` for small n, else shift-invert at ``i omega_guess``)."""
    if omega_guess is None:
        if n > _DENSE_MAX:
            raise OptionError("pass omega (the Hopf frequency) or omega_guess (for the shift-invert "
                             f"eigenvalue search at i*omega_guess); n = {n} is too large for a dense search.")
        lam = sla.eigvals(A.toarray())
        up = lam[lam.imag > tol * max(1.0, normA)]
        if up.size == 0:
            raise NotAHopfPointError(f"A has no complex eigenvalue pair (eigenvalues {np.round(lam, 6)}).")
        lam_found = complex(up[np.argmin(np.abs(up.real) / np.abs(up))])
    else:
        lam_found = complex(_nearest_eigenvalues(A, 1j * float(omega_guess), 1)[0])
    if lam_found.imag < 0:
        lam_found = lam_found.conjugate()
    if not abs(lam_found.real) <= tol * abs(lam_found) or lam_found.imag <= 0:
        where = f"near i*{omega_guess:.12g}" if omega_guess is not None else "closest to the imaginary axis"
        raise NotAHopfPointError(
            f"the eigenvalue of A {where} is {lam_found:.12g}: |Re lambda| = {abs(lam_found.real):.3g} > "
            f"tol |lambda| = {tol * abs(lam_found):.3g}, so this is not a Hopf point (move the parameter "
            "to where Re lambda = 0, or give a better omega_guess).")
    return lam_found.imag


def _imaginary_pair(A, normA, n, omega, omega_guess, q, p, tol):
    """Step 2: ``omega`` and raw ``q``, ``p`` (``A q = i omega q``, ``A^T p = -i omega p``; bordered LU)."""
    if q is None or p is None:
        if omega is None:
            omega = _hopf_eigenvalue(A, normA, n, omega_guess, tol)
        omega = float(omega)
        qb_, pb_ = _bordered_vectors(A, omega)
        q = qb_ if q is None else q
        p = pb_ if p is None else p
    else:
        if omega is None:
            qa = np.asarray(q, dtype=complex).reshape(-1)
            if qa.size != n:
                raise OptionError(f"q must have {n} entries, got {qa.size}.")
            omega = float((np.vdot(qa, A @ qa) / np.vdot(qa, qa)).imag)
            if omega <= 0:
                raise OptionError("with q, p given and no omega, q must belong to +i omega, omega > 0.")
    return omega, q, p


def _normalised_pair(A, normA, n, omega, q, p, tol, diag):
    """Step 3: the convention ``<q, q> = 1``, ``<p, q> = 1`` (largest entry of q real), checked by residuals."""
    for name, v in (("q", q), ("p", p)):
        v = np.asarray(v)
        if v.size != n:
            raise OptionError(f"{name} must have {n} entries, got {v.size}.")
    q = np.asarray(q, dtype=complex).reshape(n).copy()
    p = np.asarray(p, dtype=complex).reshape(n).copy()
    for name, v in (("q", q), ("p", p)):
        if not np.all(np.isfinite(v)) or not np.any(v):
            raise NotAHopfPointError(f"the eigenvector {name} is zero or not finite: i omega is not a simple eigenvalue.")
    q /= np.linalg.norm(q)
    j = int(np.argmax(np.abs(q)))
    q *= abs(q[j]) / q[j]
    pq = np.vdot(p, q)
    if abs(pq) < 1e-8 * np.linalg.norm(p):  # numerical guard: <p, q> ~ 0 means a Jordan block
        raise DefectivePairError("<p, q> is (nearly) zero: the imaginary pair is non-semi-simple (a Jordan block) "
                                 "or p is not the adjoint eigenvector of q.")
    p = p / np.conj(pq)
    Aq = A @ q
    lam_rq = complex(np.vdot(p, Aq))  # <p, A q> with <p, q> = 1
    diag["eig_residual_q"] = float(np.linalg.norm(Aq - 1j * omega * q) / max(normA, omega))
    diag["eig_residual_p"] = float(np.linalg.norm(A.T @ p + 1j * omega * p) / (max(normA, omega) * np.linalg.norm(p)))
    diag["re_lambda"] = abs(lam_rq.real)
    bad = abs(lam_rq - 1j * omega) > tol * omega or diag["eig_residual_q"] > tol or diag["eig_residual_p"] > tol
    if bad:
        near = _nearest_eigenvalues(A, 1j * omega, 1)[0]
        raise NotAHopfPointError(
            f"i*omega = {1j * omega:.12g} is not an eigenvalue of A at x0: the nearest eigenvalue is {near:.12g} "
            f"(|Re lambda| = {abs(near.real):.3g}, |lambda - i omega| = {abs(near - 1j * omega):.3g}; eigenvector "
            f"residuals {diag['eig_residual_q']:.2g}, {diag['eig_residual_p']:.2g}). Pass the Hopf point's omega, "
            "or omega_guess to search for it.")
    diag["pq_error"] = float(abs(np.vdot(p, q) - 1))
    diag["qq_error"] = float(abs(np.vdot(q, q) - 1))
    return q, p, lam_rq


def _factorisations(A, n, omega, estimate_condition, diag):
    """Step 5: sparse LUs of ``2 i omega - A`` and ``-A`` (the operators of K1, K2), with condition estimates."""
    iw = 1j * omega
    L2 = _LU((2 * iw * sps.identity(n, dtype=complex, format="csc") - A).tocsc(), "2 i omega - A")
    L0 = _LU((-A).tocsc(), "A")
    if estimate_condition:
        for key, lu in (("cond_2", L2), ("cond_0", L0)):
            diag[key] = lu.condition()
            if not np.isfinite(diag[key]) or diag[key] > _COND_FAIL:
                raise ResonanceError(
                    f"{lu.label} is numerically singular (1-norm condition estimate {diag[key]:.3g}): "
                    f"{'a zero eigenvalue' if key == 'cond_0' else 'an eigenvalue at 2 i omega (1:2 resonance)'}; "
                    "the formula for c1 needs it invertible.")
            if diag[key] > _COND_WARN:
                warnings.warn(f"{lu.label} is ill-conditioned (condition estimate {diag[key]:.3g}).",
                              IllConditionedWarning, stacklevel=4)
    return L2, L0


def _h_vectors(L2, L0, Bqq, Bqqb):
    """Step 6: K1 ``h20 = (2 i omega - A)^-1 B(q, q)``, K2 ``h11 = -A^-1 B(q, qbar)`` (Kuznetsov 2004, (3.20))."""
    h20 = L2.solve(Bqq)
    h11 = L0.solve(np.ascontiguousarray(Bqqb.real)).real
    return h20, h11


def _c1_at_both_radii(p, V1, V2, V2b, diag):
    """Step 8: K3 ``c1 = <p, C(q,q,qbar) + B(qbar,h20) + 2 B(q,h11)> / 2`` (Kuznetsov 2004 (3.20)) at both radii."""
    # the size of its three terms for the criticality rule
    (c1, diag["c1_terms_scale"]), (c1b, _) = (
        project(p, c1_terms(V1[2][j], B1, B2), 2)
        for j, (B1, B2) in enumerate(((V2[0][0], V2[1][0]), (V2b[0][0], V2b[1][0]))))
    diag["c1_radius_error"] = abs(c1 - c1b) / abs(c1) if c1 != 0 else abs(c1b)
    return c1


def _form_evaluations(V1, RO1, S1, V2, RO2, S2, radius, points, diag):
    """Step 9: each multilinear form with its error and round-off estimates (diagnostics ``form_*``)."""
    names = ["B(q,q)", "B(q,qbar)", "C(q,q,qbar)", "B(qbar,h20)", "B(q,h11)"]
    orders = [2, 2, 3, 2, 2]
    pairs = [(V1[i][0], V1[i][1], RO1[i][0], S1[i][0]) for i in range(3)] + [
        (V2[i][0], V2[i][1], RO2[i][0], S2[i][0]) for i in range(2)]
    evals = {nm: _evaluation(a, b, ro, sz, k, radius, points, 0)
             for nm, k, (a, b, ro, sz) in zip(names, orders, pairs)}
    for nm, fe in evals.items():
        diag[f"form_error_{nm}"] = fe.relative_error
        diag[f"form_roundoff_{nm}"] = fe.relative_roundoff
    return evals
