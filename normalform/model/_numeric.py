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
K1-K3 as :mod:`normalform.forms`)::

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
import types
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping, Sequence

import numpy as np
import scipy.sparse as sps

from .._frozen import FrozenResult
from .._arrays import freeze as _freeze
from ..errors import ModelError, OptionError, ParameterError
from .._keywords import renamed_keywords
from ._kernels import system_kernels

__all__ = [
    "NumericModel",
    "FormEvaluation",
    "multilinear_form",
]

DEFAULT_POINTS = 16
DEFAULT_RADIUS = 0.2
_CHUNK = 1 << 21  # complex entries per batch of f evaluations (32 MiB)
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

    See Also
    --------
    numeric_lyapunov, multilinear_form : use it.

    Examples
    --------
    ``f(x) = (x0^2, x0 x1)`` given by callables only:

    >>> import numpy as np
    >>> import normalform as nf
    >>> quad = nf.model.NumericModel(lambda x, p: np.array([x[0]**2, x[0]*x[1]]),
    ...                        lambda x, p: np.array([[2*x[0], 0], [x[1], x[0]]]), 2)
    >>> quad
    NumericModel(name='numeric_model', n=2, parameters={})
    >>> quad.evaluate(np.array([2.0, 3.0]), quad.parameter_vector())
    array([4., 6.])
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
        """The numeric model of a SymPy :class:`~normalform.System` (kernels of :mod:`normalform.model`).

        Meant for small models (compiling is the bottleneck for large ones) and for checking
        the numeric path against the symbolic one.  Parameters without a default get NaN
        and must be passed to :func:`numeric_lyapunov`.

        Parameters
        ----------
        system : System
            The SymPy model.

        Returns
        -------
        NumericModel
            Compiled ``f`` and sparse Jacobian, with the model's parameter defaults.
        """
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
    def parameter_vector(self, parameter_values: Mapping[str, float] | Sequence[float] | None = None) -> np.ndarray:
        """Parameter values as a float vector: defaults, a mapping of overrides, or a full sequence.

        Parameters
        ----------
        parameter_values : mapping name -> float, sequence of float, or None
            Overrides of the defaults, or every value in order; None: the defaults.

        Returns
        -------
        numpy.ndarray
            The vector, in the order of :attr:`parameters`.
        """
        names = list(self.parameters)
        if parameter_values is None or isinstance(parameter_values, Mapping):
            vals = dict(self.parameters)
            for k, v in (parameter_values or {}).items():
                key = getattr(k, "name", k)
                if key not in vals:
                    raise ParameterError(f"{key!r} is not a parameter of {self.name!r}; parameters are {names}.")
                vals[key] = float(v)
            vec = np.array([vals[k] for k in names], dtype=float)
        else:
            vec = np.asarray(parameter_values, dtype=float).reshape(-1)
            if vec.size != len(names):
                raise OptionError(f"parameter_values has {vec.size} entries but {self.name!r} has {len(names)} parameters "
                                 f"{names}; pass a mapping name -> value or one value per parameter.")
        bad = [names[i] for i in np.flatnonzero(~np.isfinite(vec))]
        if bad:
            raise ParameterError(f"parameter(s) {bad} of {self.name!r} have no finite value; pass them in parameter_values.")
        return vec

    def evaluate(self, x: np.ndarray, pvec: np.ndarray) -> np.ndarray:
        """``f`` at ``x`` of shape ``(n,)`` or ``(n, m)``, shape-checked.

        Columns are evaluated one by one if ``f`` is not vectorised.

        Parameters
        ----------
        x : numpy.ndarray, shape (n,) or (n, m)
            State(s), real or complex.
        pvec : numpy.ndarray
            Parameter vector (:meth:`parameter_vector`).

        Returns
        -------
        numpy.ndarray
            ``f(x)``, the shape of ``x``.
        """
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
        """The Jacobian at a real ``x`` as a real CSC matrix (shape-checked).

        Parameters
        ----------
        x : numpy.ndarray, shape (n,)
            A real state.
        pvec : numpy.ndarray
            Parameter vector (:meth:`parameter_vector`).

        Returns
        -------
        scipy.sparse.csc_matrix
            ``df/dx``, shape ``(n, n)``.
        """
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
class FormEvaluation(FrozenResult):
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
        The form's order ``k``, the circle's radius and samples, and the number of ``f``
        evaluations.

    See Also
    --------
    multilinear_form : computes it.

    Examples
    --------
    >>> import numpy as np
    >>> import normalform as nf
    >>> quad = nf.model.NumericModel(lambda x, p: np.array([x[0]**2, x[0]*x[1]]),
    ...                        lambda x, p: np.array([[2*x[0], 0], [x[1], x[0]]]), 2)
    >>> fe = nf.model.multilinear_form(quad, [0, 0], [np.array([1.0, 0.0]), np.array([0.0, 1.0])])
    >>> fe.order, np.round(fe.value.real, 12) + 0.0, fe.relative_error < 1e-12
    (2, array([0., 1.]), True)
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
        """``error / size``, the error estimate relative to the natural size of the form."""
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


@renamed_keywords({"params": "parameter_values"})
def multilinear_form(
    model: NumericModel,
    x0: Sequence[float],
    vectors: Sequence[np.ndarray],
    parameter_values: Mapping[str, float] | Sequence[float] | None = None,
    *,
    radius: float = DEFAULT_RADIUS,
    points: int = DEFAULT_POINTS,
    scale: float | Sequence[float] | None = None,
) -> FormEvaluation:
    """``D^k f(x0)(v1, ..., vk)`` (``k = len(vectors)``; B for k = 2, C for k = 3) without derivatives.

    ``B(u, v)_i = sum_jk d^2 f_i/dx_j dx_k u_j v_k`` and so on (the convention of
    :mod:`normalform.forms`).  Taylor coefficients of ``t -> f(x0 + t w)`` are read
    off by the DFT of ``points`` samples on the circle ``|t| = radius`` (after scaling ``w`` to
    ``max_i |w_i| / scale_i = 1``); mixed forms by polarisation (module docstring).  Exact up
    to round-off ``~ eps |f| / radius^k`` for polynomial ``f`` of degree ``< points``;
    spectrally accurate for analytic ``f``.  The form is also evaluated at ``radius / 2``;
    ``error`` is the difference.

    Parameters
    ----------
    model : NumericModel
        The model.
    x0 : sequence of float
        The point ``x0``.
    vectors : sequence of numpy.ndarray
        ``v1, ..., vk`` (complex allowed).
    parameter_values : mapping or sequence, optional
        Parameter values (mapping: overrides of the defaults; sequence: all, in order).
    radius : float, default 0.2
        Radius of the circles, in units of ``scale``.
    points : int, default 16
        Samples per circle.
    scale : float or sequence of float, optional
        Size of each state's direction; default ``max(1, ||x0||_inf)``.

    Returns
    -------
    FormEvaluation
        The value with its error estimate and round-off bound.

    Raises
    ------
    OptionError
        Invalid ``radius``, ``points`` or ``scale``, or ``x0`` of the wrong shape.

    Examples
    --------
    ``B(u, v) = (2 u0 v0, u0 v1 + u1 v0)`` for ``f(x) = (x0^2, x0 x1)``, so ``B(e0, e1) = (0, 1)``:

    >>> import numpy as np
    >>> import normalform as nf
    >>> quad = nf.model.NumericModel(lambda x, p: np.array([x[0]**2, x[0]*x[1]]),
    ...                        lambda x, p: np.array([[2*x[0], 0], [x[1], x[0]]]), 2)
    >>> fe = nf.model.multilinear_form(quad, [0, 0], [np.array([1.0, 0.0]), np.array([0.0, 1.0])])
    >>> np.round(fe.value.real, 12) + 0.0
    array([0., 1.])
    """
    x0 = _point(model, x0)
    pvec = model.parameter_vector(parameter_values)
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
