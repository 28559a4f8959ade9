"""First and second Lyapunov coefficients by Kuznetsov's invariant (projection) formulas.

This is the *numeric* path to the Hopf normal-form coefficients: it never builds the
centre manifold symbolically.  It evaluates the multilinear forms B, C, D, E of the
model's derivatives at the Hopf point and solves one (bordered) linear system per Taylor
coefficient of the centre-manifold parametrisation, then projects on the adjoint
eigenvector.  Dense (LAPACK) and sparse (SuperLU) linear algebra are supported, so that
large discretised PDE models (n ~ 10^4) are cheap.

Convention (pinned, identical to ``normalform.CONVENTION``)
-----------------------------------------------------------
``x' = f(x, mu)``, equilibrium ``x0``, ``A = f_x(x0)`` with eigenvalues ``+-i omega``,
``omega > 0``; ``A q = i omega q``, ``A^T p = -i omega p``, ``<q, q> = 1``,
``<p, q> = 1`` with ``<a, b> = conj(a) . b``.  ``B, C, D, E`` are the 2nd..5th derivative
multilinear forms, ``B(u, v)_i = sum_jk d^2 f_i / dx_j dx_k u_j v_k`` etc.  On the centre
manifold

    x = x0 + w q + conj(w q) + sum_{j+k>=2} h_jk w^j wbar^k / (j! k!),
    w' = i omega w + c1 w |w|^2 + c2 w |w|^4 + ...,

with ``c1 = G21 / 2``, ``c2 = G32 / 12``, ``l1 = Re c1 / omega``, ``l2 = Re c2 / omega``,
and the Fredholm normalisation ``<p, h21> = 0`` (Kuznetsov 1999), which fixes ``Im c2``
(``Re c2`` does not depend on it).

The formulas (numbered K1..K9 here; each is the coefficient of ``w^j wbar^k`` of the
homological equation ``H_w G + H_wbar conj(G) = f(H)``, re-derived for this module)
-----------------------------------------------------------------------------------------
K1  h20 = (2 i omega - A)^-1 B(q, q)
K2  h11 = -A^-1 B(q, qbar)
K3  G21 = <p, C(q, q, qbar) + B(qbar, h20) + 2 B(q, h11)>,  c1 = G21 / 2
    (Kuznetsov, *Elements of Applied Bifurcation Theory*, 3rd ed., (3.20) for l1;
    Kuznetsov 1999, SIAM J. Numer. Anal. 36, 1104-1124, Section 3 (Hopf / Bautin)).
K4  h30 = (3 i omega - A)^-1 [C(q, q, q) + 3 B(q, h20)]
K5  [[i omega - A, q], [p^H, 0]] [h21; s] = [R21; 0],   R21 = C(q,q,qbar) + B(qbar,h20) + 2 B(q,h11),
    i.e. (i omega - A) h21 = R21 - G21 q with <p, h21> = 0, and s = G21 (a check).
K6  h40 = (4 i omega - A)^-1 [D(q,q,q,q) + 6 C(q,q,h20) + 4 B(q,h30) + 3 B(h20,h20)]
K7  h31 = (2 i omega - A)^-1 [D(q,q,q,qbar) + 3 C(q,q,h11) + 3 C(q,qbar,h20) + 3 B(q,h21)
                              + B(qbar,h30) + 3 B(h20,h11) - 3 G21 h20]
K8  h22 = -A^-1 [D(q,q,qbar,qbar) + 4 C(q,qbar,h11) + C(q,q,h02) + C(qbar,qbar,h20)
                 + 2 B(q,h12) + 2 B(qbar,h21) + B(h20,h02) + 2 B(h11,h11) - 2 (G21 + conj G21) h11]
    with h02 = conj(h20), h12 = conj(h21)
K9  G32 = <p, E(q,q,q,qbar,qbar) + D(q,q,q,h02) + 6 D(q,q,qbar,h11) + 3 D(q,qbar,qbar,h20)
              + 3 C(q,q,h12) + 6 C(q,qbar,h21) + C(qbar,qbar,h30) + 3 C(q,h20,h02)
              + 6 C(q,h11,h11) + 6 C(qbar,h20,h11) + 3 B(q,h22) + 2 B(qbar,h31)
              + 3 B(h20,h12) + 6 B(h11,h21) + B(h30,h02)>,   c2 = G32 / 12
    (Kuznetsov 1999, Section 3, generalised Hopf (Bautin) point; book 3rd ed., Section 8.7).

K9 is the projection of the ``w^3 wbar^2`` equation
``(i omega - A) h32 = R32 - 12 c2 q - (12 c1 + 6 conj c1) h21``; the ``h21`` term drops
because ``<p, h21> = 0``.  ``h40`` is not needed for ``c2``; it is returned for comparison
(``None`` when ``4 i omega`` is an eigenvalue).
"""

from __future__ import annotations

import types
import warnings
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sps
import scipy.sparse.linalg as spla

from .._frozen import FrozenResult, short_repr
from ..errors import (
    DefectivePairError,
    IllConditionedWarning,
    NotAHopfPointError,
    OptionError,
    OptionTypeError,
    ParameterError,
    ResonanceError,
)
from .._arrays import freeze as _freeze
from ..model._kernels import system_kernels
from . import _kuznetsov as kz
from ..convention import CONVENTION
from ..model._numeric import NumericModel, _check_circle, _forms_at, _scale_vector
from .._keywords import renamed_keywords
from .. import config as _config
from ..equilibria._hopf_point import HopfPoint
from ._at_hopf import point_of

__all__ = ["InvariantCoefficients", "invariant_coefficients"]

#: How the pinned convention (:data:`normalform.CONVENTION`) reads in these formulas.
FORMULA_NOTE = (
    "A q = i omega q, A^T p = -i omega p, <p,q> = 1, <a,b> = conj(a).b; "
    "x = x0 + w q + conj(w q) + sum h_jk w^j wbar^k/(j! k!), "
    "w' = i omega w + c1 w|w|^2 + c2 w|w|^4, c1 = G21/2, c2 = G32/12 with <p,h21> = 0 "
    "(Kuznetsov 1999); l1 = Re c1/omega, l2 = Re c2/omega"
)

#: Dimension from which ``sparse="auto"`` switches to sparse linear algebra.
SPARSE_THRESHOLD = 300
#: ``normalization=`` of :func:`invariant_coefficients`: the convention (<q, q> = 1, <p, q> = 1) or a given q as it is.
NORMALIZATIONS = ("convention", "none")

_COND_WARN = 1e10  # IllConditionedWarning above this 1-norm condition estimate
_COND_FAIL = 1e13  # ResonanceError above this (the solve has lost almost all digits)


@dataclass(frozen=True, repr=False)
class InvariantCoefficients(FrozenResult):
    """Hopf normal-form coefficients from Kuznetsov's invariant formulas.

    Attributes
    ----------
    c1, c2 : complex
        Coefficients of ``w' = i omega w + c1 w|w|^2 + c2 w|w|^4`` (``c2`` is ``None``
        for ``order=1``).  ``c1 = G21/2`` (K3), ``c2 = G32/12`` (K9).
    l1, l2 : float
        ``Re c1 / omega`` and ``Re c2 / omega`` (``l2`` is ``None`` for ``order=1``).
    omega : float
    q, p : ndarray (complex)
        The eigenvectors used: ``A q = i omega q``, ``A^T p = -i omega p``, ``<p, q> = 1``.
        ``<q, q> = 1`` unless the caller passed ``q`` with ``normalization="none"``; then the
        coefficients refer to that ``q`` (they scale as ``c_k -> |s|^(2k) c_k`` under
        ``q -> s q``).
    h20, h11, h30, h21, h40, h31, h22 : ndarray or None
        Taylor coefficients of the centre manifold (K1, K2, K4-K8); ``h11`` and ``h22``
        are real.  Those above ``order`` are ``None``.
    G21, G32 : complex
        Kuznetsov's ``G21 = 2 c1`` and ``G32 = 12 c2``.
    order : int
        1 (``c1`` only) or 2 (``c1`` and ``c2``).
    sparse : bool
        Whether sparse linear algebra was used.
    diagnostics : mapping str -> float
        ``eig_residual_q = ||A q - i omega q|| / (scale ||q||)`` and ``eig_residual_p``
        (``scale = max(||A||_1, omega)``), ``pq_error = |<p,q> - 1|``,
        ``qq_error = |<q,q> - 1|``, ``equilibrium_residual = ||f(x0)||_inf``,
        ``residual_<h>`` (normwise backward error of each solve), ``cond_<k>`` (1-norm
        condition estimates of ``k i omega - A`` and of the bordered matrix),
        ``G21_bordered_error = |s - G21| / |G21|`` from K5 (0 if ``G21 = 0``),
        ``c1_terms_scale`` and ``c2_terms_scale``: the sums of the absolute values of the
        projected terms of K3 and K9 (``/2``, ``/12``), the size against which a vanishing
        ``c1`` or ``c2`` is judged (:mod:`normalform.forms`).

    See Also
    --------
    invariant_coefficients : computes them.
    NormalForm : the same coefficients from the center manifold.

    Examples
    --------
    The Stuart-Landau oscillator ``z' = (mu + i) z + c3 z|z|^2 + c5 z|z|^4`` in Cartesian form
    (``z = x + i y``) has ``l1 = 2 Re c3`` and ``l2 = 4 Re c5`` for ``<q, q> = 1``; here
    ``c3 = -1``, ``c5 = 1/2``:

    >>> import normalform as nf
    >>> r2 = "(x**2 + y**2)"
    >>> sl = nf.System.from_equations(
    ...     ["x", "y"], [f"mu*x - y - x*{r2} + x*{r2}**2/2", f"x + mu*y - y*{r2} + y*{r2}**2/2"],
    ...     {"mu": 0}, name="stuart_landau")
    >>> ic = nf.invariant_coefficients(sl, x0=[0, 0], omega=1.0)
    >>> round(ic.l1, 9), round(ic.l2, 9)
    (-2.0, 2.0)
    """

    c1: complex
    c2: complex | None
    l1: float
    l2: float | None
    omega: float
    q: np.ndarray
    p: np.ndarray
    h20: np.ndarray
    h11: np.ndarray
    h30: np.ndarray | None = None
    h21: np.ndarray | None = None
    h40: np.ndarray | None = None
    h31: np.ndarray | None = None
    h22: np.ndarray | None = None
    G21: complex = 0j
    G32: complex | None = None
    order: int = 1
    sparse: bool = False
    diagnostics: Mapping[str, float] = field(default_factory=dict)

    @property
    def convention(self) -> str:
        """The convention and formulas these coefficients follow (printed in reports)."""
        qq = float(np.vdot(self.q, self.q).real)
        norm = "<q,q> = 1" if abs(qq - 1.0) <= 1e-12 else f"<q,q> = {qq:.12g} (caller's q, not renormalised)"
        return f"{CONVENTION.rstrip('.')}; formulas: {FORMULA_NOTE}; {norm}"

    def _summary(self) -> dict:
        out = {"c1": self.c1, "l1": self.l1, "c2": self.c2, "l2": self.l2, "omega": self.omega, "n": self.q.size,
               "order": self.order}
        qq = float(np.vdot(self.q, self.q).real)
        if abs(qq - 1.0) > 1e-12:
            out["_norm"] = f"<q,q> = {qq:.12g}"
        return out

    def __repr__(self) -> str:
        return short_repr("InvariantCoefficients", self._summary())

    def __str__(self) -> str:
        def c(z):
            return "None" if z is None else f"{z.real:.15g}{z.imag:+.15g}j"

        def r(x):
            return "None" if x is None else f"{x:.15g}"

        return (
            f"InvariantCoefficients(c1={c(self.c1)}, l1={r(self.l1)}, c2={c(self.c2)}, l2={r(self.l2)}, "
            f"omega={self.omega:.15g}, n={self.q.size}, order={self.order}, sparse={self.sparse}; "
            f"convention: {self.convention})"
        )


# ---------------------------------------------------------------------- multilinear forms
class _Form:
    """The k-th derivative multilinear form at a point, entries evaluated once."""

    def __init__(self, tensor, x0, pvec):
        self.n = tensor.shape[0]
        self.k = len(tensor.shape) - 1
        self.index = tensor.index
        if tensor.nnz:
            vals = np.asarray(tensor.values(x0, pvec))
            if np.iscomplexobj(vals):
                vals = vals.real
            self.vals = np.asarray(vals, dtype=float).reshape(tensor.nnz)
        else:
            self.vals = np.zeros(0)

    def __call__(self, *vectors: np.ndarray) -> np.ndarray:
        if len(vectors) != self.k:
            raise OptionTypeError(f"a {self.k}-linear form takes {self.k} vectors, got {len(vectors)}")
        if not self.vals.size:
            return np.zeros(self.n, dtype=complex)
        terms = self.vals.astype(complex)
        for m, v in enumerate(vectors):
            terms = terms * np.asarray(v)[self.index[:, m + 1]]
        rows = self.index[:, 0]
        return np.bincount(rows, weights=terms.real, minlength=self.n) + 1j * np.bincount(
            rows, weights=terms.imag, minlength=self.n
        )


class _CircleForms:
    """``B, C, D, E`` as Taylor coefficients of the compiled ``f`` on complex circles.

    ``D^k f(x0)(v1..vk)`` from ``f(x0 + t w)`` on ``|t| = radius`` by the DFT and polarisation
    (the machinery of :func:`normalform.model.multilinear_form`).
    """

    def __init__(self, system, x0, pvec, radius, points, diag):
        self.model = NumericModel.from_system(system)
        self.x0, self.pvec = np.asarray(x0, dtype=float), np.asarray(pvec, dtype=float)
        self.radius, self.points = _check_circle(radius, points)
        self.scale = _scale_vector(self.model, self.x0, None)
        self.cache: dict = {}
        self.roundoff = 0.0  # the largest a-priori round-off bound of the forms evaluated

    def _key(self, vectors):
        return tuple(np.ascontiguousarray(v, dtype=complex).tobytes() for v in vectors)

    def prefetch(self, requests) -> None:
        """Evaluate several forms in one batch of ``f`` calls (the formulas then hit the cache)."""
        todo = [tuple(r) for r in requests if self._key(r) not in self.cache]
        if not todo:
            return
        vals, rounds, _, _ = _forms_at(self.model, self.x0, self.pvec, todo, self.scale, (self.radius,), self.points)
        for r, v, ro in zip(todo, vals, rounds):
            self.cache[self._key(r)] = v[0]
            self.roundoff = max(self.roundoff, float(ro[0]))

    def form(self, k: int):
        def evaluate(*vectors):
            if len(vectors) != k:
                raise TypeError(f"a {k}-linear form takes {k} vectors, got {len(vectors)}")
            key = self._key(vectors)
            if key not in self.cache:
                self.prefetch([vectors])
            return self.cache[key]

        return evaluate


# ---------------------------------------------------------------------- linear algebra
class _Solve:
    """A factorised square matrix M with its solve, product and 1-norm condition estimate."""

    def __init__(self, matrix, sparse: bool, label: str):
        self.label = label
        self.sparse = sparse
        self.M = matrix
        if sparse:
            self.M = sps.csc_matrix(matrix)
            try:
                self.lu = spla.splu(self.M)
            except RuntimeError as exc:  # "Factor is exactly singular"
                raise ResonanceError(f"{label} is singular ({exc}).") from None
        else:
            self.M = np.asarray(matrix)
            with warnings.catch_warnings():
                warnings.simplefilter("error", sla.LinAlgWarning)
                try:
                    self.lu = sla.lu_factor(self.M, check_finite=True)
                except (sla.LinAlgWarning, np.linalg.LinAlgError) as exc:
                    raise ResonanceError(f"{label} is singular ({exc}).") from None
        self.norm1 = float(spla.norm(self.M, 1) if sparse else np.linalg.norm(self.M, 1))

    def solve(self, b: np.ndarray, trans: str = "N") -> np.ndarray:
        b = np.asarray(b)
        if self.sparse:
            if np.iscomplexobj(b) and self.M.dtype.kind != "c":
                return self.lu.solve(np.ascontiguousarray(b.real), trans=trans) + 1j * self.lu.solve(
                    np.ascontiguousarray(b.imag), trans=trans
                )
            return self.lu.solve(np.ascontiguousarray(b.astype(np.result_type(b, self.M.dtype))), trans=trans)
        code = {"N": 0, "T": 1, "H": 2}[trans]
        return sla.lu_solve(self.lu, b, trans=code)

    def matvec(self, v: np.ndarray) -> np.ndarray:
        return self.M @ v

    def backward_error(self, x: np.ndarray, b: np.ndarray) -> float:
        r = np.linalg.norm(self.matvec(x) - b)
        den = self.norm1 * np.linalg.norm(x) + np.linalg.norm(b)
        return float(r / den) if den > 0 else 0.0

    def condition(self) -> float:
        """1-norm condition estimate ``||M||_1 ||M^-1||_1`` (Higham's estimator when sparse)."""
        n = self.M.shape[0]
        if not self.sparse:
            rcond = sla.lapack.get_lapack_funcs("gecon", (self.lu[0],))(self.lu[0], self.norm1, norm="1")[0]
            return float(np.inf if rcond == 0 else 1.0 / rcond)
        dtype = np.result_type(self.M.dtype, np.float64)
        inv = spla.LinearOperator(
            (n, n), matvec=lambda v: self.solve(v), rmatvec=lambda v: self.solve(v, trans="H"), dtype=dtype
        )
        return float(self.norm1 * spla.onenormest(inv))


def _shifted(A, shift: complex, sparse: bool):
    """``shift I - A`` (real when the shift is 0)."""
    n = A.shape[0]
    if sparse:
        eye = sps.identity(n, format="csc", dtype=complex if shift != 0 else float)
        return (shift * eye - A).tocsc() if shift != 0 else (-A).tocsc()
    return shift * np.eye(n) - A if shift != 0 else -np.asarray(A, dtype=float)


def _bordered(M, b: np.ndarray, c: np.ndarray, sparse: bool):
    """``[[M, b], [c^H, 0]]``."""
    if sparse:
        return sps.bmat(
            [[sps.csc_matrix(M), sps.csc_matrix(b.reshape(-1, 1))], [sps.csc_matrix(c.conj().reshape(1, -1)), None]],
            format="csc",
        )
    n = M.shape[0]
    K = np.zeros((n + 1, n + 1), dtype=complex)
    K[:n, :n] = M
    K[:n, n] = b
    K[n, :n] = c.conj()
    return K


# ---------------------------------------------------------------------- inputs
def _parameter_vector(system, parameter_values) -> np.ndarray:
    pars = system.parameters
    if parameter_values is None:
        parameter_values = {}
    if isinstance(parameter_values, Mapping):
        vals = system.parameter_values(parameter_values)  # checks names
        missing = [p.name for p in pars if vals[p.name] is None]
        if missing:
            raise ParameterError(f"no value for parameter(s) {missing} (they have no default); pass them explicitly.")
        return np.array([complex(vals[p.name]).real for p in pars], dtype=float)
    vec = np.asarray(parameter_values, dtype=float).reshape(-1)
    if vec.size != len(pars):
        raise OptionError(
            f"parameter_values has {vec.size} entries but the model has {len(pars)} parameters "
            f"{list(system.parameter_names)}; pass a mapping name -> value or one value per parameter."
        )
    return vec


def _state_vector(system, x0) -> np.ndarray:
    if isinstance(x0, Mapping):
        names = {(k.name if hasattr(k, "name") else str(k)): v for k, v in x0.items()}
        bad = sorted(set(names) - set(system.state_names))
        missing = [s for s in system.state_names if s not in names]
        if bad or missing:
            raise OptionError(f"x0 must give every state {list(system.state_names)}; unknown {bad}, missing {missing}.")
        return np.array([float(names[s]) for s in system.state_names])
    x = np.asarray(x0, dtype=float).reshape(-1)
    if x.size != system.n:
        raise OptionError(f"x0 has {x.size} entries but the model has {system.n} states.")
    return x


def _fix_phase(v: np.ndarray) -> np.ndarray:
    j = int(np.argmax(np.abs(v)))
    return v * (abs(v[j]) / v[j])


# ---------------------------------------------------------------------- eigenvectors
def _dense_eigvecs(A: np.ndarray, omega: float, tol: float, scale: float, order: int):
    lam, vl, vr = sla.eig(A, left=True, right=True)
    target = 1j * omega
    dist = np.abs(lam - target)
    j = int(np.argmin(dist))
    if dist[j] > tol * scale:
        near = lam[j]
        raise NotAHopfPointError(
            f"A has no eigenvalue i*omega = {target:.12g}: the nearest is {near:.12g} (distance {dist[j]:.3g}, "
            f"tolerance {tol * scale:.3g}). Locate the Hopf point first (or pass the right omega)."
        )
    cluster = np.flatnonzero(np.abs(lam - target) <= max(tol, 1e-6) * scale)
    if cluster.size > 1:
        V = vr[:, cluster] / np.linalg.norm(vr[:, cluster], axis=0)
        sv = np.linalg.svd(V, compute_uv=False)
        if sv[-1] < 1e-6 * sv[0]:
            raise DefectivePairError(
                f"i*omega = {target:.12g} is a non-semi-simple (defective) eigenvalue of A: its eigenvectors "
                "coincide (a Jordan block), so the simple-Hopf theory does not apply."
            )
        raise ResonanceError(
            f"i*omega = {target:.12g} is an eigenvalue of A of multiplicity {cluster.size} (1:1 resonance); "
            "the simple-Hopf formulas do not apply."
        )
    others = np.delete(lam, j)
    ks = (0, 2) if order == 1 else (0, 2, 3)
    for k in ks:
        hit = others[np.abs(others - k * target) <= tol * scale]
        if hit.size:
            raise ResonanceError(
                f"A has the eigenvalue {hit[0]:.12g} = {k} i omega, so {k} i omega - A is singular "
                f"({'zero eigenvalue' if k == 0 else f'1:{k} resonance'}); the formulas K1-K9 need it invertible."
            )
    q = vr[:, j]
    p = vl[:, j]  # vl^H A = lam vl^H  <=>  A^T vl = conj(lam) vl = -i omega vl
    qn, pn = q / np.linalg.norm(q), p / np.linalg.norm(p)
    if abs(np.vdot(pn, qn)) < 1e-8:
        raise DefectivePairError(
            "the left and right eigenvectors of i*omega are (nearly) orthogonal: the pair is non-semi-simple "
            "(a Jordan block), so the simple-Hopf theory does not apply."
        )
    imag_axis = int(np.sum(np.abs(others.real) <= tol * scale)) - 1  # minus the conjugate partner
    return q, p, max(imag_axis, 0)


def _sparse_eigvecs(A, omega: float, need_q: bool, need_p: bool, q=None, p=None):
    """Null vectors of ``i omega - A`` and ``-i omega - A^T`` from one bordered factorisation.

    With borders ``b, c`` (``b`` not in the range, ``c`` not orthogonal to the kernel),
    ``[[M, b], [c^H, 0]] [v; s] = [0; 1]`` gives ``M v = 0`` and
    ``[[M, b], [c^H, 0]]^H [u; t] = [0; 1]`` gives ``M^H u = 0``.
    """
    n = A.shape[0]
    rng = np.random.default_rng(20240531)
    b = p if p is not None else rng.standard_normal(n) + 1j * rng.standard_normal(n)
    c = q if q is not None else rng.standard_normal(n) + 1j * rng.standard_normal(n)
    b = b / np.linalg.norm(b)
    c = c / np.linalg.norm(c)
    M = _shifted(A, 1j * omega, True)
    K = _Solve(_bordered(M, b, c, True), True, "the bordered matrix for the eigenvectors")
    e = np.zeros(n + 1, dtype=complex)
    e[n] = 1.0
    if need_q:
        q = K.solve(e)[:n]
    if need_p:
        p = K.solve(e, trans="H")[:n]
    return q, p


# ---------------------------------------------------------------------- main entry
@renamed_keywords({"normalize": "normalization"})
def invariant_coefficients(
    system,
    hopf: HopfPoint | None = None,
    *,
    parameter_values: Mapping[str, Any] | Sequence[float] | None = None,
    x0: Sequence[float] | Mapping[str, float] | None = None,
    omega: float | None = None,
    q: np.ndarray | None = None,
    p: np.ndarray | None = None,
    order: int = 2,
    sparse: bool | str = "auto",
    normalization: str = "convention",
    tol: float | None = None,
    estimate_condition: bool = True,
    forms: str = "derivatives",
    radius: float = 0.4,
    points: int = 32,
    jacobian: np.ndarray | None = None,
) -> InvariantCoefficients:
    """First (and second) Lyapunov coefficients at a given Hopf point, by Kuznetsov's formulas.

    Evaluates K1-K3 (``order=1``) or K1-K9 (``order=2``) of the module docstring:
    Kuznetsov, *Elements of Applied Bifurcation Theory*, 3rd ed., (3.20) for ``l1`` and
    Section 8.7 for ``l2``; Kuznetsov (1999), SIAM J. Numer. Anal. 36, 1104-1124, Section 3.
    The singular equation for ``h21`` is solved with the bordered matrix
    ``[[i omega - A, q], [p^H, 0]]`` (Fredholm alternative, ``<p, h21> = 0``).

    Parameters
    ----------
    system : normalform.System
    hopf : HopfPoint, optional
        The Hopf point (:func:`normalform.hopf_point`): its equilibrium, parameter values,
        ``omega``, ``q``, ``p`` and Jacobian are used.  Located from the model when neither
        ``hopf`` nor ``x0`` is given.
    parameter_values : mapping name -> value, sequence, or None, keyword-only
        With ``x0``: parameter values at the Hopf point (a mapping overrides the defaults; a
        sequence gives every parameter in ``system.parameters`` order).
    x0 : sequence of float or mapping state -> value, keyword-only
        Instead of ``hopf``: the equilibrium at the Hopf point (checked: ``||f(x0)||`` must be small).
    omega : float, keyword-only
        With ``x0``: the Hopf frequency, ``omega > 0``; ``i omega`` must be an eigenvalue of ``A``.
    q, p : ndarray, optional
        Right and adjoint eigenvectors (``A q = i omega q``, ``A^T p = -i omega p``).
        Computed when not given (dense: LAPACK ``eig``; sparse: a bordered solve at
        ``i omega``).  Given vectors are checked.
    order : {1, 2}
        1: ``c1``, ``l1``; 2: also ``c2``, ``l2``.
    sparse : bool or "auto"
        Sparse (SuperLU) linear algebra; ``"auto"`` uses it for ``n >= 300``.  The sparse
        path never forms a dense ``n x n`` matrix.
    normalization : {"convention", "none"}, keyword-only
        ``"convention"`` (default): scale ``q`` to ``<q, q> = 1`` (keeping the phase of a given ``q``)
        and ``p`` to ``<p, q> = 1``.  ``"none"``: use a given ``q`` as it is (the coefficients
        then refer to that ``q``; ``c_k`` scales as ``|s|^(2k)``), and a given ``p`` must
        already satisfy ``<p, q> = 1``; a computed ``p`` is scaled to it.
    tol : float, keyword-only, optional
        Relative tolerance of the eigenpair check (``||A q - i omega q|| <= tol scale ||q||``,
        ``scale = max(||A||_1, omega)``) and of the equilibrium check (default
        ``normalform.config.defaults["invariant.tol"]``).
    estimate_condition : bool, keyword-only
        Compute 1-norm condition estimates of the solves (a few extra solves when sparse).
    forms : {"derivatives", "circles"}, keyword-only
        How ``B, C, D, E`` are evaluated: ``"derivatives"`` (default) from the compiled
        symbolic derivative tensors (:meth:`normalform.model.SystemKernels.derivative`);
        ``"circles"`` as Taylor coefficients of the compiled ``f`` on complex circles
        (Cauchy's formula by the DFT, polarisation for mixed forms; :mod:`normalform.forms`),
        which needs no symbolic differentiation: cheap for transcendental right-hand sides,
        where the fifth derivatives of nested functions are large expressions.  The whole
        computation is repeated with circles of ``0.7 radius``: ``diagnostics["c1_circle_error"]``
        and ``["c2_circle_error"]`` are the absolute differences, but at least ten times
        ``sum |p_i|`` times the forms' a-priori round-off bound (error estimates; about
        ``1e-15`` absolute on O(1) models, i.e. limited by round-off ``eps |f| / r^5`` in ``E``).
    jacobian : ndarray, keyword-only, optional
        ``A = f_x(x0)`` if already known (e.g. the Hopf point's); otherwise it is compiled from
        the model (one symbolic differentiation).
    radius, points : keyword-only
        The circles of ``forms="circles"`` (radius in units of ``max(1, |x0|_inf)``; default
        0.4 and 32 points: exact for polynomials of degree < 32).

    Returns
    -------
    InvariantCoefficients

    Raises
    ------
    OptionError
        ``order`` is not 1 or 2, ``omega <= 0``, or shapes are wrong (a ``ValueError``).
    NotAHopfPointError
        ``x0`` is not an equilibrium, or ``i omega`` is not an eigenvalue of ``A``
        (or a given ``q`` / ``p`` is not an eigenvector).
    ResonanceError
        ``i omega`` is multiple, or ``k i omega - A`` (k = 0, 2, 3) is singular.
    DefectivePairError
        The pair is non-semi-simple (``<p, q>`` would vanish).

    Warns
    -----
    IllConditionedWarning
        Another (non-resonant) eigenvalue lies on the imaginary axis (dense path only), or
        a solve has a condition estimate above 1e10.

    Notes
    -----
    The dense path detects resonances from the spectrum of ``A`` (LAPACK ``eig``); the
    sparse path never computes the spectrum and detects them only through the condition
    estimates of ``k i omega - A`` (``ResonanceError`` above 1e13), so with
    ``estimate_condition=False`` a resonant sparse model is not caught.  The numeric cost
    is a handful of sparse LU factorisations; compiling the derivative tensors
    (:func:`normalform.model.system_kernels`, once per system) usually dominates.
    ``Re c2`` is independent of the normalisation of ``h21``; ``Im c2`` is Kuznetsov's
    (``<p, h21> = 0``).

    See Also
    --------
    normal_form : the center-manifold path (cross-checked against this one).
    numeric_lyapunov : ``l1`` of a model given by numeric callables.

    Examples
    --------
    The Stuart-Landau oscillator ``z' = (mu + i) z + c3 z|z|^2 + c5 z|z|^4`` in Cartesian form
    (``z = x + i y``) has ``l1 = 2 Re c3`` and ``l2 = 4 Re c5`` for ``<q, q> = 1``; here
    ``c3 = -1``, ``c5 = 1/2``:

    >>> import normalform as nf
    >>> r2 = "(x**2 + y**2)"
    >>> sl = nf.System.from_equations(
    ...     ["x", "y"], [f"mu*x - y - x*{r2} + x*{r2}**2/2", f"x + mu*y - y*{r2} + y*{r2}**2/2"],
    ...     {"mu": 0}, name="stuart_landau")
    >>> ic = nf.invariant_coefficients(sl, x0=[0, 0], omega=1.0)
    >>> round(ic.c1.real, 9), round(ic.c2.real, 9), round(ic.l1, 9), round(ic.l2, 9)
    (-2.0, 2.0, -2.0, 2.0)
    """
    if order not in (1, 2) or isinstance(order, bool):
        raise OptionError(f"order must be 1 (c1, l1) or 2 (c1, c2, l1, l2), got {order!r}.")
    if normalization not in NORMALIZATIONS:
        raise OptionError(f"normalization must be one of {NORMALIZATIONS}, got {normalization!r}.")
    normalize = normalization == "convention"
    tol = _config.resolve(tol, "invariant.tol")
    x0, parameter_values, omega, q, p, hopf = point_of("invariant_coefficients", system, hopf, x0, parameter_values,
                                                       omega, q, p)
    if hopf is not None and jacobian is None:
        jacobian = hopf.jacobian
    omega = float(omega)
    if not np.isfinite(omega) or omega <= 0:
        raise OptionError(f"omega must be a positive frequency (eigenvalues +-i omega, omega > 0), got {omega!r}.")
    if sparse not in (True, False, "auto"):
        raise OptionError(f"sparse must be True, False or 'auto', got {sparse!r}.")
    if forms not in ("derivatives", "circles"):
        raise OptionError(f"forms must be 'derivatives' or 'circles', got {forms!r}.")
    n = system.n
    use_sparse = (n >= SPARSE_THRESHOLD) if sparse == "auto" else bool(sparse)
    x0 = _state_vector(system, x0)
    pvec = _parameter_vector(system, parameter_values)
    kern = system_kernels(system)
    diag: dict[str, float] = {}

    # ---- the pipeline: linearisation, eigenvectors, forms, then K1-K3 (and K4-K9) per set of forms
    A, normA, scale = _linearisation(kern, x0, pvec, n, omega, jacobian, use_sparse, tol, diag)
    q, p = _eigenvectors(A, n, omega, q, p, use_sparse, tol, scale, order, normalize, diag)
    providers, circles = _form_providers(system, kern, x0, pvec, forms, radius, points, diag)
    solvers = _Solvers(A, omega, use_sparse, estimate_condition)

    def kuznetsov(B, C, more, prefetch, diag):
        """K1-K9 of the module docstring with the forms B, C (and D, E from ``more()``)."""
        result = _first_coefficient(B, C, prefetch, solvers, q, p, omega, order, diag)
        if order == 2:
            result.update(_second_coefficient(B, C, more, prefetch, solvers, A, q, p, omega, n, use_sparse,
                                              estimate_condition, result, diag))
        return result

    result = kuznetsov(*providers[0], diag)
    if len(providers) > 1:
        second = kuznetsov(*providers[1], {})
        # error estimate: the two radii, but never below the round-off of the forms (all-zero forms)
        floor = 10 * float(np.sum(np.abs(p))) * max(c.roundoff for c in circles)
        diag["c1_circle_error"] = max(float(abs(result["c1"] - second["c1"])), floor)
        if order == 2:
            diag["c2_circle_error"] = max(float(abs(result["c2"] - second["c2"])), floor)

    result.pop("R21")
    arrays = {k: _freeze(v) for k, v in result.items() if k.startswith("h")}
    scalars = {k: v for k, v in result.items() if not k.startswith("h")}
    return InvariantCoefficients(
        omega=omega, q=_freeze(q), p=_freeze(p), order=order, sparse=use_sparse,
        diagnostics=types.MappingProxyType(diag), **scalars, **arrays,
    )


def _linearisation(kern, x0, pvec, n, omega, jacobian, use_sparse, tol, diag):
    """Step 1: ``A = f_x(x0)`` (given or compiled; dense or sparse) and the equilibrium check on ``f(x0)``."""
    if jacobian is not None:
        J = jacobian.toarray() if sps.issparse(jacobian) else np.asarray(jacobian)
        if J.shape != (n, n) or not np.all(np.isfinite(J)) or np.iscomplexobj(J) and np.any(J.imag != 0):
            raise ValueError(f"jacobian must be a real finite {n}x{n} matrix, got shape {J.shape}.")
        J = np.asarray(J.real, dtype=float)
    if use_sparse:
        A = sps.csc_matrix(kern.jac.to_scipy(x0, pvec) if jacobian is None else J, dtype=float)
        normA = float(spla.norm(A, 1))
    else:
        A = np.asarray(kern.jac.dense(x0, pvec) if jacobian is None else J, dtype=float).reshape(n, n)
        normA = float(np.linalg.norm(A, 1))
    scale = max(normA, omega)
    fx = np.asarray(kern.f(x0, pvec), dtype=float).reshape(n)
    diag["equilibrium_residual"] = float(np.max(np.abs(fx))) if n else 0.0
    if diag["equilibrium_residual"] > tol * max(1.0, normA * float(np.max(np.abs(x0), initial=0.0))):
        raise NotAHopfPointError(
            f"x0 is not an equilibrium: ||f(x0)||_inf = {diag['equilibrium_residual']:.3g}. "
            "Pass the equilibrium at the Hopf point."
        )
    return A, normA, scale


def _eigenvectors(A, n, omega, q, p, use_sparse, tol, scale, order, normalize, diag):
    """Step 2: ``A q = i omega q``, ``A^T p = -i omega p``, checked, then ``<q, q> = 1``, ``<p, q> = 1``."""
    for name, v in (("q", q), ("p", p)):
        if v is not None and np.asarray(v).reshape(-1).size != n:
            raise OptionError(f"{name} must have {n} entries, got {np.asarray(v).size}.")
    q = None if q is None else np.asarray(q, dtype=complex).reshape(n).copy()
    p = None if p is None else np.asarray(p, dtype=complex).reshape(n).copy()
    q_given, p_given = q is not None, p is not None
    imag_axis = 0
    if not (q_given and p_given):
        if use_sparse:
            q, p = _sparse_eigvecs(A, omega, not q_given, not p_given, q, p)
        else:
            qc, pc, imag_axis = _dense_eigvecs(A, omega, tol, scale, order)
            q = q if q_given else qc
            p = p if p_given else pc
    for name, v in (("q", q), ("p", p)):
        if not np.all(np.isfinite(v)) or np.linalg.norm(v) == 0:
            raise NotAHopfPointError(f"the eigenvector {name} is zero or not finite: i omega is not a simple eigenvalue.")
    diag["eig_residual_q"] = float(np.linalg.norm(A @ q - 1j * omega * q) / (scale * np.linalg.norm(q)))
    diag["eig_residual_p"] = float(np.linalg.norm(A.T @ p + 1j * omega * p) / (scale * np.linalg.norm(p)))
    for name in ("q", "p"):
        if diag[f"eig_residual_{name}"] > tol:
            raise NotAHopfPointError(
                f"{name} is not an eigenvector for {'+' if name == 'q' else '-'}i omega "
                f"(relative residual {diag[f'eig_residual_{name}']:.3g} > tol = {tol:g}): i*omega = {1j * omega:.12g} "
                "is not an eigenvalue of A at this point, or the given vector is wrong."
            )
    if normalize or not q_given:
        q = q / np.linalg.norm(q)
        if not q_given:
            q = _fix_phase(q)
    pq = np.vdot(p, q)
    if abs(pq) < 1e-8 * np.linalg.norm(p) * np.linalg.norm(q):  # numerical guard: <p, q> ~ 0 is a Jordan block
        raise DefectivePairError(
            "<p, q> is (nearly) zero: the imaginary pair is non-semi-simple (a Jordan block) "
            "or p is not the adjoint eigenvector of q."
        )
    if normalize or not p_given:
        p = p / np.conj(pq)
    elif abs(pq - 1) > 1e-8:  # numerical guard on a given normalisation
        raise OptionError(f"normalization='none' needs <p, q> = 1 for the given p and q, got {pq:.12g}.")
    diag["pq_error"] = float(abs(np.vdot(p, q) - 1))
    diag["qq_error"] = float(abs(np.vdot(q, q) - 1))
    diag["imaginary_axis_eigenvalues"] = float(imag_axis)
    if imag_axis:
        warnings.warn(
            f"A has {imag_axis} other eigenvalue(s) on the imaginary axis: the centre manifold is "
            "higher-dimensional; c1, c2 are those of the i omega pair only.",
            IllConditionedWarning,
            stacklevel=4,
        )
    return q, p


def _form_providers(system, kern, x0, pvec, forms, radius, points, diag):
    """Step 3: the multilinear forms ``B, C`` (and ``D, E``): derivative tensors, or circles at two radii."""
    if forms == "derivatives":
        providers = [(_Form(kern.derivative(2), x0, pvec), _Form(kern.derivative(3), x0, pvec),
                      lambda: (_Form(kern.derivative(4), x0, pvec), _Form(kern.derivative(5), x0, pvec)),
                      lambda requests: None)]
        return providers, []
    # the circles at radius and at 0.7 radius: the difference of the coefficients is their error estimate
    providers = []
    circles = []
    for r in (radius, 0.7 * radius):
        circ = _CircleForms(system, x0, pvec, r, points, diag)
        circles.append(circ)
        providers.append((circ.form(2), circ.form(3), lambda circ=circ: (circ.form(4), circ.form(5)),
                          circ.prefetch))
    return providers, circles


class _Solvers:
    """Step 4: the factorisations of ``k i omega - A`` (k = 0, 2, 3, 4), each made once, with residuals."""

    def __init__(self, A, omega, use_sparse, estimate_condition):
        self.A, self.iw, self.use_sparse, self.estimate_condition = A, 1j * omega, use_sparse, estimate_condition
        self._cache: dict[Any, _Solve] = {}

    def get(self, k: int, diag) -> _Solve:
        if k not in self._cache:
            label = "A" if k == 0 else f"{k} i omega - A"
            s = _Solve(_shifted(self.A, k * self.iw, self.use_sparse), self.use_sparse, label)
            if self.estimate_condition:
                cond = s.condition()
                diag[f"cond_{k}"] = cond
                _check_condition(cond, label)
            self._cache[k] = s
        return self._cache[k]

    def solve(self, k: int, rhs: np.ndarray, name: str, diag, real: bool = False) -> np.ndarray:
        """``(k i omega - A) h = rhs`` (``-A h = rhs`` for k = 0), its backward error in ``diag``."""
        s = self.get(k, diag)
        if real:
            rhs = rhs.real
        h = s.solve(rhs)
        if real:
            h = np.asarray(h).real
        diag[f"residual_{name}"] = s.backward_error(h, rhs)
        return h


def _first_coefficient(B, C, prefetch, solvers, q, p, omega, order, diag):
    """Step 5: K1 h20, K2 h11, K3 ``c1 = <p, C(q,q,qbar) + B(qbar,h20) + 2 B(q,h11)> / 2`` (Kuznetsov (3.20))."""
    qb = q.conj()
    # K1, K2, K3 (``prefetch`` batches the forms each stage needs: circles make one set of ``f`` calls)
    prefetch([(q, q), (q, qb), (q, q, qb)] + ([(q, q, q), (q, q, q, q), (q, q, q, qb), (q, q, qb, qb),
                                              (q, q, q, qb, qb)] if order == 2 else []))
    h20 = solvers.solve(2, kz.rhs_h20(B, q), "h20", diag)
    h11 = solvers.solve(0, kz.rhs_h11(B, q), "h11", diag, real=True)
    h02 = h20.conj()
    prefetch([(qb, h20), (q, h11)] + ([
        (q, h20), (q, q, h20), (h20, h20), (q, q, h11), (q, qb, h20), (h20, h11), (q, qb, h11), (q, q, h02),
        (qb, qb, h20), (h20, h02), (h11, h11), (q, q, q, h02), (q, q, qb, h11), (q, qb, qb, h20), (q, h20, h02),
        (q, h11, h11), (qb, h20, h11)] if order == 2 else []))
    parts21 = kz.c1_terms(C(q, q, qb), B(qb, h20), B(q, h11))
    R21 = np.sum(parts21, axis=0)
    c1, diag["c1_terms_scale"] = kz.project(p, parts21, 2)
    G21 = 2 * c1
    return dict(c1=c1, l1=c1.real / omega, c2=None, l2=None, G21=G21, G32=None, h20=h20, h11=h11, R21=R21)


def _second_coefficient(B, C, more, prefetch, solvers, A, q, p, omega, n, use_sparse, estimate_condition, first, diag):
    """Step 6: K4-K9 of the module docstring: ``h30, h21`` (bordered), ``h40, h31, h22`` and ``c2`` (Kuznetsov 8.7)."""
    qb = q.conj()
    iw = 1j * omega
    h20, h11, G21, R21 = first["h20"], first["h11"], first["G21"], first["R21"]
    h02 = h20.conj()
    D, E = more()
    # K5: bordered (Fredholm) solve for h21
    Kb = _Solve(_bordered(_shifted(A, iw, use_sparse), q, p, use_sparse), use_sparse,
                "the bordered matrix [[i omega - A, q], [p^H, 0]]")
    rhs = np.concatenate([R21, [0.0]])
    sol = Kb.solve(rhs)
    h21, s21 = sol[:n], complex(sol[n])
    diag["residual_h21"] = Kb.backward_error(sol, rhs)
    diag["G21_bordered_error"] = float(abs(s21 - G21) / abs(G21)) if G21 != 0 else float(abs(s21))
    diag["ph21"] = float(abs(np.vdot(p, h21)))
    if estimate_condition:
        diag["cond_bordered"] = Kb.condition()
        _check_condition(diag["cond_bordered"], "the bordered matrix")
    h12 = h21.conj()
    # K4
    h30 = solvers.solve(3, kz.rhs_h30(B, C, q, h20), "h30", diag)
    prefetch([(q, h30), (q, h21), (qb, h30), (q, h12), (qb, h21), (q, q, h12), (q, qb, h21), (qb, qb, h30),
              (h20, h12), (h11, h21), (h30, h02)])
    # K6 (not needed for c2; None if 4 i omega is an eigenvalue)
    try:
        h40 = solvers.solve(4, kz.rhs_h40(B, C, D, q, h20, h30), "h40", diag)
    except ResonanceError:
        h40 = None
    # K7
    h31 = solvers.solve(2, kz.rhs_h31(B, C, D, q, h20, h11, h21, h30, G21), "h31", diag)
    # K8
    h22 = solvers.solve(0, kz.rhs_h22(B, C, D, q, h20, h11, h21, G21), "h22", diag, real=True)
    prefetch([(q, h22), (qb, h31)])
    # K9
    parts32 = kz.c2_terms(B, C, D, E, q, h20, h11, h21, h30, h31, h22)
    c2, diag["c2_terms_scale"] = kz.project(p, parts32, 12)
    G32 = 12 * c2
    return dict(c2=c2, l2=c2.real / omega, G32=G32, h30=h30, h21=h21, h40=h40, h31=h31, h22=h22)


def _check_condition(cond: float, label: str) -> None:
    if not np.isfinite(cond) or cond > _COND_FAIL:
        raise ResonanceError(
            f"{label} is numerically singular (1-norm condition estimate {cond:.3g}): another eigenvalue "
            "lies at a resonant point (0 or a multiple of i omega), or i omega is not simple."
        )
    if cond > _COND_WARN:
        warnings.warn(f"{label} is ill-conditioned (1-norm condition estimate {cond:.3g}); expect lost digits.",
                      IllConditionedWarning, stacklevel=3)
