"""Hopf coefficients of purely numeric models (large sparse Jacobians, no SymPy).

A :class:`NumericModel` is a right-hand side ``f(x, params)`` (a vectorised NumPy
callable that accepts complex states) and a Jacobian ``jacobian(x, params)`` returning a
``scipy.sparse`` matrix -- what a user of a PDE discretisation writes by hand.  Nothing
is differentiated symbolically: the multilinear forms are Taylor coefficients of ``f``
along complex lines, extracted by the discrete Fourier transform on circles (Cauchy's
integral formula with the trapezoidal rule), and the linear algebra is sparse (SuperLU).
The cost is a few sparse factorisations and a few hundred evaluations of ``f``, i.e.
close to linear in ``n`` for local (banded-like) couplings.

Convention (pinned, identical to ``normalform.CONVENTION``)
------------------------------------------------------------
``x' = f(x)``, equilibrium ``x0``, ``A = f_x(x0)``; ``A q = i omega q``,
``A^T p = -i omega p``, ``<q, q> = 1``, ``<p, q> = 1``, ``<a, b> = conj(a) . b``,
``omega > 0``;  ``x = x0 + w q + conj(w q) + sum h_jk w^j wbar^k / (j! k!)``,
``w' = i omega w + c1 w |w|^2 + ...``, ``l1 = Re c1 / omega``.

Formulas (Kuznetsov, *Elements of Applied Bifurcation Theory*, 3rd ed., (3.20); the same
K1-K3 as :mod:`normalform.invariant`)::

    h20 = (2 i omega - A)^-1 B(q, q),     h11 = -A^-1 B(q, qbar),
    c1  = <p, C(q, q, qbar) + B(qbar, h20) + 2 B(q, h11)> / 2.

Multilinear forms from circles
------------------------------
For a direction ``w`` the line ``g(t) = f(x0 + t w)`` is analytic, ``g(t) = sum_k a_k t^k``
with ``a_k = D^k f(x0)(w, ..., w) / k!``.  On ``M`` equispaced points ``t_j = r e^{2 pi i j/M}``
the DFT gives ``a_k r^k + a_{k+M} r^{k+M} + a_{k+2M} r^{k+2M} + ...`` (no negative powers):
the coefficient is *exact* (up to round-off) for a polynomial ``f`` of degree ``< k + M``,
in particular of degree below the number of points ``M``, and *spectrally* accurate
(error ``~ (r / R)^M`` relative, ``R`` the radius of convergence along the line) for analytic
``f``.  The round-off error of ``a_k`` is about ``eps max_j |g(t_j)| / r^k``.  Mixed forms
come from the polarisation identity

    D^k f(v1, ..., vk) = 2^(1-k) sum_{e2..ek = +-1} e2 ... ek  a_k[v1 + e2 v2 + ... + ek vk]

(``2^(k-1)`` circles for ``k`` distinct vectors; ``B(u, u)`` needs one).
Each direction is first scaled so that ``max_i |w_i| / scale_i = 1``; the circle radius
``r`` is therefore the largest displacement of any state in units of its ``scale``.

Defaults: ``points = 16``, ``radius = 0.2`` and ``scale = max(1, ||x0||_inf)``: exact for
polynomials of degree < 16, and for an analytic ``f`` whose nonlinearity varies on the
scale of the states (``R ~ 1`` in scaled units) a truncation error ``~ 0.2^16 ~ 7e-12``
relative.  Every form is evaluated a second time at ``radius / 2``; the difference is the
reported error estimate (it measures truncation at ``radius``, and round-off, which is
``2^k`` larger at the smaller radius).  ``c1`` is recomputed from the second-radius forms
and ``|c1(r) - c1(r/2)| / |c1(r)|`` is ``diagnostics["c1_radius_error"]``.
"""

from __future__ import annotations

import itertools
import math
import time
import types
import warnings
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping, Sequence

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sps
import scipy.sparse.linalg as spla

from .._arrays import freeze as _freeze
from ..convention import CONVENTION  # the one pinned convention text
from ..errors import (
    ConvergenceError,
    DefectivePairError,
    IllConditionedWarning,
    ModelError,
    NotAHopfPointError,
    OptionError,
    OptionTypeError,
    ParameterError,
    ResonanceError,
)

__all__ = [
    "NumericModel",
    "FormEvaluation",
    "NumericLyapunov",
    "multilinear_form",
    "numeric_lyapunov",
    "CONVENTION",
]

DEFAULT_POINTS = 16
DEFAULT_RADIUS = 0.2
_DENSE_MAX = 8  # eigenvalue search by dense LAPACK eig for n <= this (ARPACK needs k < n - 1)
_CHUNK = 1 << 21  # complex entries per batch of f evaluations (32 MiB)
_COND_WARN = 1e10
_COND_FAIL = 1e13
_EPS = np.finfo(float).eps


# ====================================================================== the model
@dataclass(frozen=True, repr=False)
class NumericModel:
    """A model given by numeric callables only: ``x' = f(x, params)``.

    Parameters
    ----------
    f : callable ``f(x, params) -> ndarray``
        The right-hand side.  ``x`` has shape ``(n,)`` or ``(n, m)`` (``m`` states at once,
        one per column) and may be **complex**; the result has the same shape.  ``params``
        is the float vector of parameter values in the order of ``parameters``.  Write it
        with NumPy operations only (``np.sin``, ``np.exp``, sparse ``L @ x`` ...), which
        work on complex arrays and on trailing axes.  If it only accepts one state at a
        time, pass ``vectorized=False`` (it is then called column by column).
    jacobian : callable ``jacobian(x, params) -> scipy.sparse matrix``
        ``df/dx`` at a real ``x`` (shape ``(n, n)``; a dense array is accepted and converted).
    n : int
        Number of states.
    name : str
    parameters : mapping name -> float, optional
        Parameter names (in the order of the ``params`` vector) and default values.
    state_names : sequence of str, optional
    vectorized : bool
        Whether ``f`` accepts ``(n, m)`` arrays (default True).
    system : normalform.System, optional
        The SymPy model this was built from (set by :meth:`from_system`).
    """

    f: Callable[[np.ndarray, np.ndarray], np.ndarray]
    jacobian: Callable[[np.ndarray, np.ndarray], Any]
    n: int
    name: str = "numeric_model"
    parameters: Mapping[str, float] = field(default_factory=dict)
    state_names: tuple[str, ...] | None = None
    vectorized: bool = True
    system: Any = None

    def __post_init__(self):
        if isinstance(self.n, bool) or not isinstance(self.n, (int, np.integer)) or self.n < 1:
            raise ModelError(f"n must be a positive integer (the number of states), got {self.n!r}.")
        object.__setattr__(self, "n", int(self.n))
        for what in ("f", "jacobian"):
            if not callable(getattr(self, what)):
                raise ModelError(f"{what} must be a callable {what}(x, params), got {type(getattr(self, what)).__name__}.")
        pars = {}
        for k, v in dict(self.parameters).items():
            try:
                pars[str(k)] = float(v)
            except (TypeError, ValueError):
                raise ModelError(f"parameter {k!r} has a non-numeric default {v!r}.") from None
        object.__setattr__(self, "parameters", types.MappingProxyType(pars))
        if self.state_names is not None:
            names = tuple(str(s) for s in self.state_names)
            if len(names) != self.n:
                raise ModelError(f"state_names has {len(names)} entries but n = {self.n}.")
            object.__setattr__(self, "state_names", names)

    def __repr__(self) -> str:
        pars = ", ".join(f"{k}={v:.6g}" for k, v in self.parameters.items())
        return f"NumericModel(name={self.name!r}, n={self.n}, parameters={{{pars}}})"

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_system(cls, system) -> "NumericModel":
        """The numeric model of a SymPy :class:`~normalform.System` (kernels of :mod:`normalform.kernels`).

        Meant for small models (compiling is the bottleneck for large ones) and for checking
        the numeric path against the symbolic one.  Parameters without a default get NaN
        and must be passed to :func:`numeric_lyapunov`.
        """
        from ._kernels import system_kernels

        kern = system_kernels(system)
        n = system.n

        def f(x, params):
            x = np.asarray(x)
            out = kern.f(x, params)
            return np.broadcast_to(out, (n,) + x.shape[1:])

        def jacobian(x, params):
            return kern.jac.to_scipy(np.asarray(x, dtype=float), params)

        defaults = {}
        for p in system.parameters:
            v = system.defaults.get(p.name)
            try:
                defaults[p.name] = float(v) if v is not None else float("nan")
            except TypeError:
                defaults[p.name] = float("nan")
        return cls(f=f, jacobian=jacobian, n=n, name=system.name, parameters=defaults,
                   state_names=tuple(system.state_names), vectorized=True, system=system)

    # ------------------------------------------------------------------ evaluation
    def parameter_vector(self, params: Mapping[str, float] | Sequence[float] | None = None) -> np.ndarray:
        """Parameter values as a float vector: defaults, a mapping of overrides, or a full sequence."""
        names = list(self.parameters)
        if params is None or isinstance(params, Mapping):
            vals = dict(self.parameters)
            for k, v in (params or {}).items():
                key = getattr(k, "name", k)
                if key not in vals:
                    raise ParameterError(f"{key!r} is not a parameter of {self.name!r}; parameters are {names}.")
                vals[key] = float(v)
            vec = np.array([vals[k] for k in names], dtype=float)
        else:
            vec = np.asarray(params, dtype=float).reshape(-1)
            if vec.size != len(names):
                raise OptionError(f"params has {vec.size} entries but {self.name!r} has {len(names)} parameters "
                                 f"{names}; pass a mapping name -> value or one value per parameter.")
        bad = [names[i] for i in np.flatnonzero(~np.isfinite(vec))]
        if bad:
            raise ParameterError(f"parameter(s) {bad} of {self.name!r} have no finite value; pass them in params.")
        return vec

    def evaluate(self, x: np.ndarray, pvec: np.ndarray) -> np.ndarray:
        """``f`` at ``x`` of shape ``(n,)`` or ``(n, m)``, shape-checked (columns one by one if not vectorised)."""
        x = np.asarray(x)
        if x.shape[0] != self.n:
            raise OptionError(f"x must have {self.n} rows, got shape {x.shape}.")
        if x.ndim == 1 or self.vectorized:
            out = np.asarray(self.f(x, pvec))
        else:
            out = np.stack([np.asarray(self.f(x[:, j], pvec)).reshape(-1) for j in range(x.shape[1])], axis=1)
        if out.shape != x.shape:
            if out.size == x.size:
                out = out.reshape(x.shape)
            else:
                hint = "" if x.ndim == 1 else " (if f cannot take an (n, m) array of states, pass vectorized=False)"
                raise ModelError(f"f of {self.name!r} returned shape {out.shape} for x of shape {x.shape}{hint}.")
        return out

    def jacobian_at(self, x: np.ndarray, pvec: np.ndarray) -> sps.csc_matrix:
        """The Jacobian at a real ``x`` as a real CSC matrix (shape-checked)."""
        J = self.jacobian(np.asarray(x, dtype=float), pvec)
        J = sps.csc_matrix(J) if not sps.issparse(J) else J.tocsc()
        if J.shape != (self.n, self.n):
            raise ModelError(f"jacobian of {self.name!r} returned shape {J.shape}, expected {(self.n, self.n)}.")
        if np.iscomplexobj(J.data):
            if np.any(J.data.imag != 0):
                raise ModelError("the Jacobian at a real state must be real.")
            J = J.real.tocsc()
        J = J.astype(float)
        if not np.all(np.isfinite(J.data)):
            raise ModelError(f"the Jacobian of {self.name!r} has non-finite entries at x0.")
        return J


# ====================================================================== multilinear forms
@dataclass(frozen=True, repr=False)
class FormEvaluation:
    """A multilinear form ``D^k f(x0)(v1, ..., vk)`` computed on circles.

    Attributes
    ----------
    value : ndarray (complex, n)
        The form at ``radius``.
    value_second_radius : ndarray
        The same at ``radius / 2``.
    error : float
        ``||value - value_second_radius||_inf`` (the error estimate, absolute).
    roundoff : float
        A priori round-off bound ``sum |weight| eps max_j |f(x0 + t_j w)|_inf / r^k`` over
        the circles (absolute).
    size : float
        The larger of ``||value||_inf`` and ``roundoff / eps`` (the natural size
        ``|f| / r^k`` of the coefficients): ``relative_error`` is relative to it, so a form
        that vanishes (``C = 0`` for a quadratic ``f``) has a relative error ~ eps, not 0/0.
    order, radius, points, evaluations : int, float, int, int
    """

    value: np.ndarray
    value_second_radius: np.ndarray
    error: float
    roundoff: float
    size: float
    order: int
    radius: float
    points: int
    evaluations: int

    @property
    def relative_error(self) -> float:
        return self.error / self.size if self.size > 0 else self.error

    @property
    def relative_roundoff(self) -> float:
        """``roundoff / max(||value||_inf, roundoff)`` (1: the value may be pure round-off)."""
        den = max(float(np.max(np.abs(self.value), initial=0.0)), self.roundoff)
        return self.roundoff / den if den > 0 else 0.0

    def __repr__(self) -> str:
        return (f"FormEvaluation(order={self.order}, n={self.value.size}, |value|_inf={np.max(np.abs(self.value)):.6g}, "
                f"error={self.error:.3g}, roundoff={self.roundoff:.3g}, radius={self.radius:g}, points={self.points})")


def _scale_vector(model: NumericModel, x0: np.ndarray, scale) -> np.ndarray:
    if scale is None:
        s = max(1.0, float(np.max(np.abs(x0), initial=0.0)))
        return np.full(model.n, s)
    s = np.broadcast_to(np.asarray(scale, dtype=float), (model.n,)).copy()
    if not np.all(np.isfinite(s)) or np.any(s <= 0):
        raise OptionError("scale must be positive and finite (a float or one value per state).")
    return s


class _CircleBatch:
    """Collects lines ``f(x0 + t w)`` and evaluates them on circles in batched calls of ``f``."""

    def __init__(self, model, x0, pvec, scale, radius, points):
        self.model, self.x0, self.pvec, self.scale = model, x0, pvec, scale
        self.radius, self.points = float(radius), int(points)
        self.dirs: list[np.ndarray] = []
        self.sigma: list[float] = []
        self.evaluations = 0

    def add(self, w: np.ndarray) -> int:
        sigma = float(np.max(np.abs(w) / self.scale))
        self.dirs.append(w / sigma if sigma > 0 else w)
        self.sigma.append(sigma)
        return len(self.dirs) - 1

    def run(self, orders: Sequence[int], radius: float):
        """Coefficients ``[t^k] f(x0 + t w)`` (k in ``orders``) for every direction, and round-off bounds."""
        M, n = self.points, self.model.n
        roots = np.exp(2j * np.pi * np.arange(M) / M)
        coeffs = np.empty((len(self.dirs), len(orders), n), dtype=complex)
        fmax = np.empty(len(self.dirs))
        per_chunk = max(1, _CHUNK // (n * M))
        for start in range(0, len(self.dirs), per_chunk):
            idx = range(start, min(start + per_chunk, len(self.dirs)))
            W = np.stack([self.dirs[d] for d in idx], axis=1)  # (n, d)
            X = self.x0[:, None, None] + W[:, :, None] * (radius * roots)[None, None, :]  # (n, d, M)
            G = self.model.evaluate(X.reshape(n, -1), self.pvec).reshape(n, len(idx), M)
            self.evaluations += len(idx) * M
            if not np.all(np.isfinite(G)):
                raise ModelError(f"f of {self.model.name!r} is not finite on the circle of radius {radius:g} "
                                 "around x0 (complex states); pass a smaller radius or fix f for complex input.")
            F = np.fft.fft(G, axis=2) / M  # F[:, :, k] = sum_m a_{k+mM} r^{k+mM}
            for a, k in enumerate(orders):
                coeffs[start:start + len(idx), a] = (F[:, :, k] / radius**k).T
            fmax[start:start + len(idx)] = np.max(np.abs(G), axis=(0, 2))
        return coeffs, fmax


def _polarisation_terms(vectors: Sequence[np.ndarray]):
    """``[(weight, direction)]`` with ``D^k f(v1..vk) = sum weight * a_k[direction]``.

    ``a_k[w]`` is the ``t^k`` Taylor coefficient of ``f(x0 + t w)``, i.e. ``D^k f(w..w) / k!``:
    one term of weight ``k!`` when all vectors are equal, otherwise the polarisation identity
    ``D^k f(v1..vk) = 2^(1-k) sum_{e2..ek = +-1} e2...ek a_k[v1 + e2 v2 + ... + ek vk]``.
    """
    k = len(vectors)
    if all(v is vectors[0] or np.array_equal(v, vectors[0]) for v in vectors[1:]):
        return [(float(math.factorial(k)), vectors[0])]
    terms = []
    for signs in itertools.product((1.0, -1.0), repeat=k - 1):
        w = vectors[0] + sum(s * v for s, v in zip(signs, vectors[1:]))
        if np.any(w != 0):
            terms.append((float(np.prod(signs)) / 2 ** (k - 1), w))
    return terms


def _forms_at(model, x0, pvec, requests, scale, radii, points):
    """Evaluate several forms (each a tuple of vectors) at each radius in ``radii``.

    Returns ``values[i][j]`` (form ``i`` at radius ``j``), ``roundoff[i][j]`` (a priori
    bound ``sum |weight| eps max|f| sigma^k / r^k``), ``sizes[i][j]`` (the larger of
    ``||value||_inf`` and ``roundoff / eps``, i.e. the natural size ``|f| / r^k`` of a
    ``k``-th Taylor coefficient: the scale against which errors are relative) and the number of ``f`` evaluations.
    """
    if not requests:
        return [], [], [], 0
    batch = _CircleBatch(model, x0, pvec, scale, radii[0], points)
    plan = []
    for vecs in requests:
        k = len(vecs)
        if k < 1:
            raise OptionError("a form needs at least one vector.")
        if points <= k:
            raise OptionError(f"points = {points} must exceed the order {k} of the form.")
        vecs = [np.asarray(v, dtype=complex).reshape(-1) for v in vecs]
        for v in vecs:
            if v.size != model.n:
                raise OptionError(f"form vectors must have {model.n} entries, got {v.size}.")
            if not np.all(np.isfinite(v)):
                raise OptionError("form vectors must be finite.")
        norms = [float(np.max(np.abs(v) / scale)) for v in vecs]
        if min(norms) == 0:
            plan.append((k, 0.0, []))
            continue
        unit = [v / s for v, s in zip(vecs, norms)]
        terms = [(wt, batch.add(w)) for wt, w in _polarisation_terms(unit)]
        plan.append((k, float(np.prod(norms)), terms))
    orders = sorted({k for k, _, _ in plan})
    col = {k: i for i, k in enumerate(orders)}
    runs = [batch.run(orders, r) if batch.dirs else (None, None) for r in radii]
    values = [[None] * len(radii) for _ in plan]
    rounds = [[0.0] * len(radii) for _ in plan]
    sizes = [[0.0] * len(radii) for _ in plan]
    for i, (k, prod, terms) in enumerate(plan):
        for j, ((coeffs, fmax), r) in enumerate(zip(runs, radii)):
            v = np.zeros(model.n, dtype=complex)
            ro = 0.0
            for wt, d in terms:
                sig = batch.sigma[d]
                v += (wt * sig**k) * coeffs[d, col[k]]
                ro += abs(wt) * sig**k * _EPS * fmax[d] / r**k
            values[i][j] = v * prod
            rounds[i][j] = ro * prod
            sizes[i][j] = max(ro, float(np.max(np.abs(v))) * _EPS) * prod / _EPS
    return values, rounds, sizes, batch.evaluations


def _evaluation(v1, v2, ro, size, k, radius, points, evaluations):
    return FormEvaluation(
        value=_freeze(v1), value_second_radius=_freeze(v2),
        error=float(np.max(np.abs(v1 - v2), initial=0.0)), roundoff=float(ro), size=float(size),
        order=k, radius=float(radius), points=int(points), evaluations=int(evaluations))


def _point(model: NumericModel, x0) -> np.ndarray:
    x = np.asarray(x0, dtype=float).reshape(-1)
    if x.size != model.n:
        raise OptionError(f"x0 has {x.size} entries but {model.name!r} has {model.n} states.")
    if not np.all(np.isfinite(x)):
        raise OptionError("x0 must be finite.")
    return x


def multilinear_form(
    model: NumericModel,
    x0: Sequence[float],
    vectors: Sequence[np.ndarray],
    params: Mapping[str, float] | Sequence[float] | None = None,
    *,
    radius: float = DEFAULT_RADIUS,
    points: int = DEFAULT_POINTS,
    scale: float | Sequence[float] | None = None,
) -> FormEvaluation:
    """``D^k f(x0)(v1, ..., vk)`` (``k = len(vectors)``; B for k = 2, C for k = 3) without derivatives.

    ``B(u, v)_i = sum_jk d^2 f_i/dx_j dx_k u_j v_k`` and so on (the convention of
    :mod:`normalform.invariant`).  Taylor coefficients of ``t -> f(x0 + t w)`` are read
    off by the DFT of ``points`` samples on the circle ``|t| = radius`` (after scaling ``w`` to
    ``max_i |w_i| / scale_i = 1``); mixed forms by polarisation (module docstring).  Exact up
    to round-off ``~ eps |f| / radius^k`` for polynomial ``f`` of degree ``< points``;
    spectrally accurate for analytic ``f``.  The form is also evaluated at ``radius / 2``;
    ``error`` is the difference.

    Returns
    -------
    FormEvaluation
    """
    x0 = _point(model, x0)
    pvec = model.parameter_vector(params)
    radius, points = _check_circle(radius, points)
    vectors = tuple(vectors)
    vals, rounds, sizes, nev = _forms_at(model, x0, pvec, [vectors], _scale_vector(model, x0, scale),
                                         (radius, radius / 2), points)
    return _evaluation(vals[0][0], vals[0][1], rounds[0][0], sizes[0][0], len(vectors), radius, points, nev)


def _check_circle(radius, points):
    radius = float(radius)
    if not np.isfinite(radius) or radius <= 0:
        raise OptionError(f"radius must be positive, got {radius!r}.")
    if isinstance(points, bool) or int(points) != points or points < 4:
        raise OptionError(f"points must be an integer >= 4, got {points!r}.")
    return radius, int(points)


# ====================================================================== linear algebra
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
class NumericLyapunov:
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
        return CONVENTION

    @property
    def criticality_info(self):
        """The one criticality rule (:mod:`normalform.criticality`) on ``l1``: it vanishes when
        ``|l1|`` is below ``DEFAULT_RTOL`` times the size of its terms
        (``diagnostics["c1_terms_scale"] / omega``) or below the path's own uncertainty
        ``|c1(r) - c1(r/2)| / omega``.  This path computes ``l1`` only, so a vanishing ``l1`` is
        "degenerate" with the advice to compute ``l2`` elsewhere."""
        from ..forms._criticality import Coefficient, classify

        d = self.diagnostics
        unc = d.get("c1_radius_error", 0.0) * abs(self.c1) / self.omega
        coeff = Coefficient(1, float(self.l1), d.get("c1_terms_scale", abs(self.c1)) / self.omega, None, unc)
        return classify([coeff], advice=(
            "numeric_lyapunov computes l1 only: get l2 from normalform.normal_form(system, 5) or "
            "normalform.invariant_coefficients(..., order=2) on the symbolic model"))

    @property
    def criticality(self) -> str:
        """``"supercritical"``, ``"subcritical"`` or ``"degenerate"`` (l1 vanishes; see
        :attr:`criticality_info`)."""
        return self.criticality_info.verdict

    @property
    def degeneracy(self) -> dict | None:
        return self.criticality_info.degeneracy

    def __repr__(self) -> str:
        d = self.diagnostics
        return (f"NumericLyapunov(c1={self.c1.real:.15g}{self.c1.imag:+.15g}j, l1={self.l1:.15g}, "
                f"omega={self.omega:.15g}, n={self.q.size}, {self.criticality}; "
                f"c1_radius_error={d.get('c1_radius_error', float('nan')):.2g}, "
                f"re_lambda={d.get('re_lambda', float('nan')):.2g}, time={self.timings.get('total', 0):.3g} s; "
                f"convention: {CONVENTION})")


# ====================================================================== main entry
def numeric_lyapunov(
    model: NumericModel,
    x0: Sequence[float],
    params: Mapping[str, float] | Sequence[float] | None = None,
    omega: float | None = None,
    omega_guess: float | None = None,
    q: np.ndarray | None = None,
    p: np.ndarray | None = None,
    *,
    radius: float = DEFAULT_RADIUS,
    points: int = DEFAULT_POINTS,
    scale: float | Sequence[float] | None = None,
    tol: float = 1e-8,
    estimate_condition: bool = True,
    progress: Callable[[str], None] | None = None,
) -> NumericLyapunov:
    """First Lyapunov coefficient ``l1 = Re c1 / omega`` of a numeric model at a Hopf point.

    Kuznetsov, *Elements of Applied Bifurcation Theory*, 3rd ed., (3.20) (= K1-K3 of
    :mod:`normalform.invariant`), with the multilinear forms ``B``, ``C`` extracted from
    evaluations of ``f`` on complex circles (module docstring) and sparse LU solves.

    Parameters
    ----------
    model : NumericModel
    x0 : array (n,)
        The equilibrium at the Hopf point (checked: ``||f(x0)||_inf`` small).
    params : mapping or sequence, optional
        Parameter values (mapping: overrides of the defaults; sequence: all, in order).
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
    tol : float, keyword-only
        Tolerance of the Hopf checks: ``|Re lambda| <= tol |lambda|``,
        ``|lambda - i omega| <= tol omega``, eigenvector residuals ``<= tol``, and
        ``||f(x0)||_inf <= tol max(1, ||A||_1 ||x0||_inf)``.
    estimate_condition : bool, keyword-only
        1-norm condition estimates of ``2 i omega - A`` and ``A`` (detect resonances; a few
        extra solves).
    progress : callable(str), optional
        Called with the name of each stage as it starts.

    Returns
    -------
    NumericLyapunov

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
    ValueError
        Bad shapes or options; ``n > 8`` with neither ``omega`` nor ``omega_guess``.
    ConvergenceError
        ARPACK did not converge near ``i omega_guess``.

    Warns
    -----
    IllConditionedWarning
        A condition estimate exceeds 1e10.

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
    say = progress or (lambda stage: None)
    if not isinstance(model, NumericModel):
        raise OptionTypeError(f"model must be a NumericModel (use NumericModel.from_system for a System), got {type(model).__name__}.")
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

    # ---- linearisation and equilibrium
    say("eigenvectors")
    t0 = time.perf_counter()
    A = model.jacobian_at(x0, pvec)
    normA = float(spla.norm(A, 1))
    fx = model.evaluate(x0.astype(float), pvec)
    diag["equilibrium_residual"] = float(np.max(np.abs(fx)))
    if not diag["equilibrium_residual"] <= tol * max(1.0, normA * float(np.max(np.abs(x0)))):
        raise NotAHopfPointError(f"x0 is not an equilibrium of {model.name!r}: ||f(x0)||_inf = "
                                 f"{diag['equilibrium_residual']:.3g}. Pass the equilibrium at the Hopf point.")

    # ---- the imaginary eigenvalue
    lam_found = None
    if q is None or p is None:
        if omega is None:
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
            omega = lam_found.imag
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
    if abs(pq) < 1e-8 * np.linalg.norm(p):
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
    timings["eigenvectors"] = time.perf_counter() - t0

    # ---- forms, stage 1
    say("forms")
    t0 = time.perf_counter()
    qb = q.conj()
    r2 = radius / 2
    V1, RO1, S1, nev1 = _forms_at(model, x0, pvec, [(q, q), (q, qb), (q, q, qb)], sc, (radius, r2), points)
    timings["forms"] = time.perf_counter() - t0

    # ---- solves
    say("solves")
    t0 = time.perf_counter()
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
                              IllConditionedWarning, stacklevel=2)

    def h_vectors(Bqq, Bqqb):
        h20 = L2.solve(Bqq)
        h11 = L0.solve(np.ascontiguousarray(Bqqb.real)).real
        return h20, h11

    sols = [h_vectors(V1[0][j], V1[1][j]) for j in range(2)]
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

    c1s = []
    for j, (B1, B2) in enumerate(((V2[0][0], V2[1][0]), (V2b[0][0], V2b[1][0]))):
        R21 = V1[2][j] + B1 + 2 * B2
        c1s.append(complex(np.vdot(p, R21)) / 2)
    c1, c1b = c1s
    diag["c1_radius_error"] = abs(c1 - c1b) / abs(c1) if c1 != 0 else abs(c1b)
    # the size of the three terms of 2 c1 (Kuznetsov (3.20)), for the criticality rule
    diag["c1_terms_scale"] = 0.5 * float(abs(np.vdot(p, V1[2][0])) + abs(np.vdot(p, V2[0][0]))
                                         + 2 * abs(np.vdot(p, V2[1][0])))
    names = ["B(q,q)", "B(q,qbar)", "C(q,q,qbar)", "B(qbar,h20)", "B(q,h11)"]
    orders = [2, 2, 3, 2, 2]
    pairs = [(V1[i][0], V1[i][1], RO1[i][0], S1[i][0]) for i in range(3)] + [
        (V2[i][0], V2[i][1], RO2[i][0], S2[i][0]) for i in range(2)]
    evals = {nm: _evaluation(a, b, ro, sz, k, radius, points, 0)
             for nm, k, (a, b, ro, sz) in zip(names, orders, pairs)}
    for nm, fe in evals.items():
        diag[f"form_error_{nm}"] = fe.relative_error
        diag[f"form_roundoff_{nm}"] = fe.relative_roundoff
    diag["f_evaluations"] = float(nev1 + nev2 + nev2b)
    timings["total"] = time.perf_counter() - t_start
    return NumericLyapunov(
        c1=c1, l1=c1.real / omega, omega=omega, q=_freeze(q), p=_freeze(p), h20=_freeze(h20), h11=_freeze(h11),
        eigenvalue=lam_rq, forms=types.MappingProxyType({nm: fe.value for nm, fe in evals.items()}),
        diagnostics=types.MappingProxyType(diag), timings=types.MappingProxyType(timings),
        model=model, x0=_freeze(x0),
    )
