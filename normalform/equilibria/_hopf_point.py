"""Linear analysis: equilibria, Jacobians, eigenvalue loci and Hopf points.

Hopf points are located by Newton's method on a *defining system* seeded from a coarse
eigenvalue sweep, not by bisecting sampled eigenvalues:

* simple pair (Kuznetsov 2004, Sec. 10.2.2; Govaerts 2000, Ch. 4)::

      f(x, p) = 0,  A(x, p) v_r + omega v_i = 0,  A(x, p) v_i - omega v_r = 0,
      w_r . v_r + w_i . v_i = 1,  w_r . v_i - w_i . v_r = 0,

  with unknowns ``(x, p, omega, v = v_r + i v_i)`` and a fixed reference vector ``w``;
* non-semi-simple pair (coalescence into a 2x2 Jordan block, paper 000 Sec. 5)::

      f(x, p) = 0,  (A - lambda I) u1 = 0,  (A - lambda I) u2 = u1,  w^H u1 = 1,  w^H u2 = 0,

  one equation more than unknowns (a complex double eigenvalue is codimension two
  generically; in paper 000's conservative model it occurs in one parameter), solved by
  Gauss-Newton, which converges quadratically on a consistent system.

Convention (see :data:`CONVENTION`): A q = i omega q, A^T p = -i omega p, omega > 0,
<q, q> = 1, <p, q> = 1 with <a, b> = conj(a).b; the component of q of largest modulus is
real and positive.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np
import scipy.optimize as sopt
import sympy as sp

from .._frozen import FrozenResult
from .. import config as _config
from ..errors import ConvergenceError, ModelError, NotAHopfPointError
from ..model._kernels import system_kernels
from ..model._system import System
from ..reporting._render import render_markdown_hopf
from ._validity import validity_warnings

__all__ = [
    "ImaginaryPair",
    "HopfPoint",
    "DefectiveHopfPoint",
    "parameter_vector",
    "equilibrium",
    "jacobian_at",
    "refine_hopf",
]

# ---------------------------------------------------------------------- helpers
def parameter_vector(system: System, values: Mapping[str, Any] | None = None) -> np.ndarray:
    """All parameter values (defaults with ``values`` applied) as a float vector in model order."""
    vals = system.parameter_values(values)
    out = np.empty(len(system.parameters))
    for i, p in enumerate(system.parameters):
        v = vals[p.name]
        if v is None:
            raise ModelError(f"parameter {p.name!r} of model {system.name!r} has no default; pass a value for it.")
        try:
            out[i] = float(v)
        except TypeError:
            raise ModelError(f"parameter {p.name!r} = {v} is not a real number.") from None
        if not np.isfinite(out[i]):
            raise ModelError(f"parameter {p.name!r} = {out[i]} is not finite.")
    return out


def _index(system: System, parameter: str) -> int:
    name = parameter.name if isinstance(parameter, sp.Symbol) else parameter
    for i, p in enumerate(system.parameters):
        if p.name == name:
            return i
    raise system._unknown_parameter(name, "bifurcation parameter")


def _resolve_parameter(system: System, parameter: str | None) -> str:
    if parameter is None:
        if system.hopf is None:
            raise ModelError(
                f"model {system.name!r} names no bifurcation parameter; pass parameter=... "
                "(or add a [hopf] table to the model file)."
            )
        parameter = system.hopf.parameter
    _index(system, parameter)
    return parameter.name if isinstance(parameter, sp.Symbol) else parameter


def _origin_is_equilibrium(system: System) -> bool:
    return system.origin_is_equilibrium


def _hess_vec(T, v, x, pv, n) -> np.ndarray:
    """d/dx (A(x) v): matrix M[i, l] = sum_j d2 f_i/dx_j dx_l v_j."""
    vals = T.values(x, pv) if T.nnz else np.zeros(0)
    out = np.zeros((n, n), dtype=np.result_type(vals, v, np.float64))
    if T.nnz:
        np.add.at(out, (T.index[:, 0], T.index[:, 2]), vals * v[T.index[:, 1]])
    return out


def _initial_state(system: System, guess) -> np.ndarray:
    if guess is None:
        if system.hopf is not None and system.hopf.equilibrium is not None:
            guess = system.hopf.equilibrium
        else:
            return np.zeros(system.n)
    if isinstance(guess, Mapping):
        bad = [k for k in guess if k not in system.state_names]
        if bad:
            raise ModelError(f"equilibrium guess names {bad}, which are not states {list(system.state_names)}.")
        return np.array([float(guess.get(s, 0.0)) for s in system.state_names])
    x = np.asarray(guess, dtype=float).reshape(-1)
    if x.size != system.n:
        raise ModelError(f"equilibrium guess has {x.size} entries, the model has {system.n} states.")
    return x


def equilibrium(
    system: System,
    parameter_values: Mapping[str, Any] | None = None,
    guess: Any = None,
    *,
    tol: float | None = None,
    maxiter: int = 50,
) -> np.ndarray:
    """Solve ``f(x, p) = 0`` by Newton's method with the exact Jacobian.

    The Jacobian is the compiled symbolic ``f_x`` (:mod:`normalform.model`); the iteration
    stops when ``|dx| <= tol (1 + |x|)``.

    Parameters
    ----------
    system : System
        The model.
    parameter_values : mapping name -> value, optional
        Parameter values overriding the model's defaults.
    guess : mapping state -> value or array, optional
        Starting point; default the model's ``hopf.equilibrium`` or the origin.
    tol : float, default 1e-13
        Relative step tolerance.
    maxiter : int, default 50
        Largest number of Newton steps.

    Returns
    -------
    numpy.ndarray, shape (n,)
        The equilibrium.

    Raises
    ------
    ConvergenceError
        Newton did not converge (singular Jacobian, or no equilibrium near the guess).
    ModelError
        The guess has the wrong number of entries.

    Examples
    --------
    The Brusselator's equilibrium is ``(A, B / A)``:

    >>> import normalform as nf
    >>> bru = nf.System.from_equations(
    ...     ["x", "y"], ["A - (B + 1)*x + x**2*y", "B*x - x**2*y"], {"A": 1, "B": 2},
    ...     name="brusselator", hopf={"parameter": "B", "bracket": (1.5, 3), "equilibrium": {"x": 1, "y": 2}})
    >>> nf.equilibrium(bru, {"B": 1.5}, guess=[1, 1])
    array([1. , 1.5])
    """
    tol = _config.resolve(tol, "equilibria.equilibrium_tol")
    pv = parameter_vector(system, parameter_values)
    return _newton_equilibrium(system, pv, _initial_state(system, guess), tol, maxiter)


def _newton_equilibrium(system, pv, x, tol=1e-13, maxiter=50):
    k = system_kernels(system)
    x = np.array(x, dtype=float)
    for it in range(maxiter):
        fx = k.f(x, pv)
        if not np.all(np.isfinite(fx)):
            raise ConvergenceError(f"f is not finite at x = {x} (parameters {pv}); start closer to an equilibrium.")
        J = k.jacobian(x, pv)
        try:
            dx = np.linalg.solve(J, -fx)
        except np.linalg.LinAlgError:
            if np.linalg.norm(fx) <= tol * (1 + np.linalg.norm(x)):
                return x
            raise ConvergenceError(
                "the Jacobian is singular at the current equilibrium iterate (a fold or a non-isolated "
                "equilibrium); give a different guess or parameter value."
            ) from None
        x = x + dx
        if np.linalg.norm(dx) <= tol * (1 + np.linalg.norm(x)):
            return x
    raise ConvergenceError(
        f"Newton for the equilibrium did not converge in {maxiter} iterations (last |dx| = "
        f"{np.linalg.norm(dx):.3g}); give a better guess."
    )


def jacobian_at(system: System, x: Any, parameter_values: Mapping[str, Any] | None = None) -> np.ndarray:
    """The dense Jacobian ``A = f_x(x, p)``.

    Parameters
    ----------
    system : System
        The model.
    x : array_like, shape (n,)
        The state.
    parameter_values : mapping name -> value, optional
        Parameter values overriding the model's defaults.

    Returns
    -------
    numpy.ndarray, shape (n, n)
        The Jacobian, from the compiled symbolic derivative.

    Examples
    --------
    >>> import normalform as nf
    >>> bru = nf.System.from_equations(
    ...     ["x", "y"], ["A - (B + 1)*x + x**2*y", "B*x - x**2*y"], {"A": 1, "B": 2},
    ...     name="brusselator", hopf={"parameter": "B", "bracket": (1.5, 3), "equilibrium": {"x": 1, "y": 2}})
    >>> nf.jacobian_at(bru, [1, 2])
    array([[ 1.,  1.],
           [-2., -1.]])
    """
    pv = parameter_vector(system, parameter_values)
    return system_kernels(system).jacobian(np.asarray(x, dtype=float), pv)


# ---------------------------------------------------------------------- loci


def _sorted_eigs(A: np.ndarray) -> np.ndarray:
    ev = np.linalg.eigvals(A)
    return ev[np.lexsort((-ev.imag, -ev.real))]


# ---------------------------------------------------------------------- results
def _pairs(z) -> list:
    return [[float(v.real), float(v.imag)] for v in z]


@dataclass(repr=False, frozen=True)
class ImaginaryPair(FrozenResult):
    """What every critical point with eigenvalues ``+-i omega`` carries (base of the two kinds).

    Attributes
    ----------
    system : System
        The model.
    parameter : str
        The bifurcation parameter.
    value : float
        Its critical value.
    omega : float, > 0
        The frequency of the pair ``+-i omega``.
    equilibrium : ndarray (n,)
        The equilibrium at the point.
    eigenvalues : ndarray (n,)
        Eigenvalues of the Jacobian at the point.
    jacobian : ndarray (n, n)
        The Jacobian ``A`` at the point.
    parameter_values : dict
        All parameter values at the point.
    diagnostics : dict
        Residuals, orthogonality errors, condition numbers, iterations.
    """

    system: System = field(repr=False)
    parameter: str
    value: float
    omega: float
    equilibrium: np.ndarray
    eigenvalues: np.ndarray
    jacobian: np.ndarray = field(repr=False)
    parameter_values: Mapping[str, float] = field(repr=False)
    diagnostics: Mapping[str, Any] = field(repr=False)

    kind = "imaginary pair"

    @property
    def frequency_hz(self) -> float:
        """The frequency ``omega / (2 pi)`` in Hz."""
        return self.omega / (2 * math.pi)

    def to_dict(self) -> dict:
        """The ``"hopf"`` entry of the JSON report (stable keys)."""
        return {
            "parameter": self.parameter,
            "value": float(self.value),
            "omega": float(self.omega),
            "equilibrium": {s: float(v) for s, v in zip(self.system.state_names, self.equilibrium)},
            "eigenvalues": _pairs(self.eigenvalues),
            "transversality": self.transversality,
            "kind": self.kind,
            "frequency_hz": self.frequency_hz,
            **self._extra_dict(),
            "diagnostics": _jsonable(self.diagnostics),
        }

    def _extra_dict(self) -> dict:
        return {}

    def _repr_markdown_(self) -> str:
        return render_markdown_hopf(self.to_dict(), self.system.state_names)

    def _summary(self) -> dict:
        d = self.to_dict()
        return {d["parameter"]: d["value"], "omega": d["omega"], f"dRe(lambda)/d{d['parameter']}": d["transversality"],
                "n": len(self.equilibrium), "kind": d["kind"]}


@dataclass(repr=False, frozen=True)
class HopfPoint(ImaginaryPair):
    """A simple Hopf point: one simple pair ``+-i omega`` on the imaginary axis.

    Found by Newton's method on the defining system of Kuznetsov (2004), Sec. 10.2.2 (module
    docstring).  The eigenvectors follow :data:`CONVENTION`: ``A q = i omega q``,
    ``A^T p = -i omega p``, ``<q, q> = 1``, ``<p, q> = 1`` (Kuznetsov 2004, Sec. 3.5, with
    ``<a, b> = conj(a).b``), the largest component of ``q`` real and positive.

    Attributes
    ----------
    system : System
        The model.
    parameter : str
        The bifurcation parameter.
    value : float
        Its critical value.
    omega : float, > 0
        The frequency of the pair ``+-i omega``.
    equilibrium : ndarray (n,)
        The equilibrium at the point.
    eigenvalues : ndarray (n,)
        Eigenvalues of the Jacobian at the point.
    jacobian : ndarray (n, n)
        The Jacobian ``A`` at the point.
    parameter_values : dict
        All parameter values at the point.
    diagnostics : dict
        Residuals, orthogonality errors, condition numbers, iterations.
    q, p : ndarray (n,) complex
        Right and left eigenvectors, normalised as in :data:`CONVENTION`.
    eigenvalue_derivative : complex
        ``d lambda / d parameter`` along the equilibrium branch,
        ``<p, A_p q + B(q, x_p)>`` with ``x_p = -A^{-1} f_p``.

    See Also
    --------
    hopf_point, hopf_points : find it.
    center_manifold, normal_form : the next steps.

    Examples
    --------
    The Brusselator with ``A = 1`` has its Hopf point at ``B = 1 + A^2 = 2`` with
    ``omega = A = 1`` and ``d Re(lambda)/dB = 1/2``:

    >>> import normalform as nf
    >>> bru = nf.System.from_equations(
    ...     ["x", "y"], ["A - (B + 1)*x + x**2*y", "B*x - x**2*y"], {"A": 1, "B": 2},
    ...     name="brusselator", hopf={"parameter": "B", "bracket": (1.5, 3), "equilibrium": {"x": 1, "y": 2}})
    >>> hp = nf.hopf_point(bru)
    >>> print(hp)
    Hopf point of brusselator: B = 2, omega = 1 rad/s (0.159155 Hz), dRe(lambda)/dB = 0.5
    >>> round(hp.value, 9), round(hp.omega, 9), round(hp.transversality, 9)
    (2.0, 1.0, 0.5)
    >>> import numpy as np
    >>> round(float(abs(np.vdot(hp.q, hp.q))), 12), round(float(abs(np.vdot(hp.p, hp.q))), 12)
    (1.0, 1.0)
    """

    q: np.ndarray
    p: np.ndarray
    eigenvalue_derivative: complex

    kind = "simple"

    @property
    def transversality(self) -> float:
        """``d Re(lambda) / d parameter`` at the Hopf point."""
        return float(self.eigenvalue_derivative.real)

    @property
    def resonances(self) -> list[str]:
        """Descriptions of the resonances found when the point was located (may be empty)."""
        return list(self.diagnostics.get("resonances", []))

    @property
    def validity_warnings(self) -> list[dict]:
        """Near-resonances ``k i omega`` (k = 1..4) and weakly damped modes.

        Each entry gives the relative distance (:func:`normalform.equilibria.validity_warnings`).
        """
        return validity_warnings(self.eigenvalues, self.omega, self.transversality)

    def _extra_dict(self) -> dict:
        return {"eigenvalue_derivative": _pairs([self.eigenvalue_derivative])[0], "q": _pairs(self.q),
                "p": _pairs(self.p), "validity_warnings": self.validity_warnings}

    def __str__(self) -> str:
        return (
            f"Hopf point of {self.system.name}: {self.parameter} = {self.value:.10g}, omega = {self.omega:.10g} "
            f"rad/s ({self.frequency_hz:.6g} Hz), dRe(lambda)/d{self.parameter} = {self.transversality:.6g}"
        )


@dataclass(repr=False, frozen=True)
class DefectiveHopfPoint(ImaginaryPair):
    """A non-semi-simple imaginary pair: ``+-i omega`` is a double eigenvalue with one Jordan block.

    The simple-Hopf normal form does not apply here (paper 000's case).  Near the point the
    pair splits as ``lambda ~ i omega +- sqrt(c (parameter - value))`` with the Puiseux
    coefficient ``c = v2^H A' u1`` (``A'`` the total derivative of the Jacobian).

    Attributes
    ----------
    system : System
        The model.
    parameter : str
        The bifurcation parameter.
    value : float
        Its critical value.
    omega : float, > 0
        The imaginary part of the double eigenvalue.
    equilibrium : ndarray (n,)
        The equilibrium at the point.
    eigenvalues : ndarray (n,)
        Eigenvalues of the Jacobian at the point.
    jacobian : ndarray (n, n)
        The Jacobian ``A`` at the point.
    parameter_values : dict
        All parameter values at the point.
    diagnostics : dict
        Residuals, condition numbers, iterations.
    eigenvalue : complex
        The double eigenvalue (its real part is a residual, ~0 on the axis).
    u1, u2 : ndarray (n,) complex
        Right Jordan chain, ``A u1 = lambda u1``, ``A u2 = lambda u2 + u1``, ``|u2| = 1``,
        ``u1`` orthogonal to ``u2``.
    v1, v2 : ndarray (n,) complex
        Left chain with ``V^H U = I`` on the block (``v2`` a left eigenvector).
    puiseux_coefficient : complex
        ``c`` of the splitting ``lambda ~ i omega +- sqrt(c (parameter - value))``.

    Examples
    --------
    Two oscillators coupled by a follower force, ``q'' + K q = 0`` with
    ``K = [[1, mu], [-mu, 2]]``: the frequencies ``omega^2 = (3 +- sqrt(1 - 4 mu^2)) / 2``
    coalesce at ``mu = 1/2`` with ``omega^2 = 3/2``, and ``(lambda - i omega)^2 ~ (mu - 1/2) / 6``:

    >>> import normalform as nf
    >>> m = nf.System.from_mechanical(["q1", "q2"], [[1, 0], [0, 1]], [[0, 0], [0, 0]],
    ...                               [[1, "mu"], ["-mu", 2]], parameters={"mu": 0})
    >>> d = nf.hopf_points(m, "mu", (0, 1))[0]
    >>> type(d).__name__, round(d.value, 9), round(d.omega**2, 9), round(d.puiseux_coefficient.real, 9)
    ('DefectiveHopfPoint', 0.5, 1.5, 0.166666667)
    >>> d.transversality is None
    True
    """

    eigenvalue: complex
    u1: np.ndarray
    u2: np.ndarray
    v1: np.ndarray
    v2: np.ndarray
    puiseux_coefficient: complex

    kind = "non-semi-simple"

    @property
    def transversality(self):
        """Not defined: the real part grows like ``sqrt(|parameter - value|)``; returns None."""
        return None

    def _extra_dict(self) -> dict:
        return {
            "puiseux_coefficient": _pairs([self.puiseux_coefficient])[0],
            "note": (
                "non-semi-simple (defective) imaginary pair: one 2x2 Jordan block per eigenvalue; "
                "the simple-Hopf normal form does not apply"
            ),
        }

    def __str__(self) -> str:
        return (
            f"Non-semi-simple imaginary pair of {self.system.name}: {self.parameter} = {self.value:.15g}, "
            f"lambda = +-{self.omega:.15g} i (double, one Jordan block); eigenvalues split as "
            f"i*omega +- sqrt({self.puiseux_coefficient.real:.9g}{self.puiseux_coefficient.imag:+.3g}j * "
            f"({self.parameter} - {self.parameter}_c))"
        )


def _jsonable(d: Mapping[str, Any]) -> dict:
    out = {}
    for k, v in d.items():
        if isinstance(v, (np.floating, float)):
            out[k] = float(v)
        elif isinstance(v, (np.integer, int)):
            out[k] = int(v)
        elif isinstance(v, (list, tuple)):
            out[k] = [str(x) if not isinstance(x, (int, float)) else x for x in v]
        else:
            out[k] = v if isinstance(v, (str, bool, type(None))) else str(v)
    return out


# ---------------------------------------------------------------------- location


def _upper(ev, tol):
    return ev[ev.imag > max(tol, 1e-7 * max(1.0, np.abs(ev).max()))]


def _classify(ev0, ev1, tol):
    u0, u1 = _upper(ev0, tol), _upper(ev1, tol)
    cp0, cp1 = int((u0.real > tol).sum()), int((u1.real > tol).sum())
    if cp0 == cp1:
        return None
    tot0, tot1 = int((ev0.real > tol).sum()), int((ev1.real > tol).sum())
    if tot1 - tot0 != 2 * (cp1 - cp0):
        return None  # a complex pair became real (or vice versa) off the axis: not a Hopf crossing
    cm0, cm1 = int((u0.real < -tol).sum()), int((u1.real < -tol).sum())
    if (cp1 - cp0) * (cm1 - cm0) > 0:
        return "defective"  # both half-planes gain (or lose) a pair: a collision on the axis
    return "simple"


def _simple_seed(a, b, xa, xb, ea, eb, tol):
    ua, ub = _upper(ea, tol), _upper(eb, tol)
    best = None
    for la in ua:
        lb = ub[np.argmin(np.abs(ub - la))]
        if la.real * lb.real <= 0 and la.real != lb.real:
            score = abs(la.real) + abs(lb.real) + abs(la.imag - lb.imag)
            if best is None or score < best[0]:
                best = (score, la, lb)
    if best is None:
        la = ua[np.argmin(np.abs(ua.real))]
        lb = ub[np.argmin(np.abs(ub - la))]
    else:
        _, la, lb = best
    t = 0.5 if la.real == lb.real else la.real / (la.real - lb.real)
    t = min(max(t, 0.0), 1.0)
    return a + t * (b - a), (1 - t) * xa + t * xb, (1 - t) * la.imag + t * lb.imag


def refine_hopf(
    system: System,
    parameter: str | None,
    value: float,
    *,
    parameter_values: Mapping[str, Any] | None = None,
    guess: Any = None,
    omega: float | None = None,
) -> HopfPoint:
    """Newton's method on the simple-Hopf defining system from a starting parameter value.

    Parameters
    ----------
    system : System
        The model.
    parameter : str or None
        The bifurcation parameter (None: the model's ``hopf`` specification's).
    value : float
        Starting value of the parameter.
    parameter_values : mapping, optional
        Values of the other parameters (default: the model's defaults).
    guess : array_like, optional
        Starting equilibrium (default: the model's ``hopf`` equilibrium guess, or the origin).
    omega : float, optional
        Starting frequency (default: from the eigenvalues at the starting point).

    Returns
    -------
    HopfPoint
        The refined Hopf point (equilibrium, parameter value, omega, eigenvectors q and p).

    Raises
    ------
    NotAHopfPointError
        No complex pair at the starting value, or a singular defining system (not a simple pair).
    ConvergenceError
        Newton did not converge (the same type as every Newton failure of the toolkit).

    Examples
    --------
    The Brusselator has its Hopf point at ``B = 1 + A**2`` with ``omega = A``:

    >>> import normalform as nf
    >>> bru = nf.System.from_equations(
    ...     ["x", "y"], ["A - (B + 1)*x + x**2*y", "B*x - x**2*y"], {"A": 1, "B": 2},
    ...     name="brusselator", hopf={"parameter": "B", "bracket": (1.5, 3), "equilibrium": {"x": 1, "y": 2}})
    >>> from normalform.equilibria import refine_hopf
    >>> h = refine_hopf(bru, "B", 1.9, guess=[1, 2])
    >>> round(h.value, 9), round(h.omega, 9)
    (2.0, 1.0)
    """
    parameter = _resolve_parameter(system, parameter)
    if value is None:
        raise ModelError("refine_hopf needs a starting parameter value.")
    pv = parameter_vector(system, parameter_values)
    idx = _index(system, parameter)
    pv[idx] = float(value)
    x = _initial_state(system, guess)
    x = _newton_equilibrium(system, pv, x)
    ev = _sorted_eigs(system_kernels(system).jacobian(x, pv))
    up = ev[ev.imag > 0]
    if up.size == 0:
        raise NotAHopfPointError(f"no complex eigenvalues at {parameter} = {value}; start closer to a Hopf point.")
    lam = up[np.argmin(np.abs(up.real))] if omega is None else up[np.argmin(np.abs(up - 1j * omega))]
    return _refine_simple(system, parameter, float(value), x, float(lam.imag), parameter_values=parameter_values)


def _eigvec(A, lam):
    n = A.shape[0]
    _, s, vh = np.linalg.svd(A - lam * np.eye(n))
    return vh[-1].conj(), s


def _refine_simple(system, parameter, p0, x0, omega0, *, parameter_values=None, maxiter=40):
    k = system_kernels(system)
    idx = _index(system, parameter)
    n = system.n
    pv = parameter_vector(system, parameter_values)
    pv[idx] = p0
    A = k.jacobian(x0, pv)
    v, _ = _eigvec(A, 1j * omega0)
    v = v / np.linalg.norm(v)
    w = v.copy()
    wr, wi = w.real, w.imag
    z = np.concatenate([x0, [p0, omega0], v.real, v.imag])
    T2 = k.derivative(2)
    dJdp = k.djac_dp(idx)
    fp = k.dfdp(idx)
    I = np.eye(n)
    history = []
    converged = False
    for it in range(maxiter):
        x, pp, om, vr, vi = z[:n], z[n], z[n + 1], z[n + 2:2 * n + 2], z[2 * n + 2:]
        pv[idx] = pp
        A = k.jacobian(x, pv)
        Ap = dJdp.dense(x, pv)
        R = np.concatenate([k.f(x, pv), A @ vr + om * vi, A @ vi - om * vr, [wr @ vr + wi @ vi - 1, wr @ vi - wi @ vr]])
        Jm = np.zeros((3 * n + 2, 3 * n + 2))
        Jm[:n, :n] = A
        Jm[:n, n] = fp(x, pv)
        Jm[n:2 * n, :n] = _hess_vec(T2, vr, x, pv, n)
        Jm[n:2 * n, n] = Ap @ vr
        Jm[n:2 * n, n + 1] = vi
        Jm[n:2 * n, n + 2:2 * n + 2] = A
        Jm[n:2 * n, 2 * n + 2:] = om * I
        Jm[2 * n:3 * n, :n] = _hess_vec(T2, vi, x, pv, n)
        Jm[2 * n:3 * n, n] = Ap @ vi
        Jm[2 * n:3 * n, n + 1] = -vr
        Jm[2 * n:3 * n, n + 2:2 * n + 2] = -om * I
        Jm[2 * n:3 * n, 2 * n + 2:] = A
        Jm[3 * n, n + 2:2 * n + 2] = wr
        Jm[3 * n, 2 * n + 2:] = wi
        Jm[3 * n + 1, n + 2:2 * n + 2] = -wi
        Jm[3 * n + 1, 2 * n + 2:] = wr
        if not np.all(np.isfinite(R)) or not np.all(np.isfinite(Jm)):
            raise ConvergenceError("non-finite values in the Hopf defining system; start closer to the Hopf point.")
        try:
            dz = np.linalg.solve(Jm, -R)
        except np.linalg.LinAlgError:
            raise NotAHopfPointError(
                f"the Hopf defining system is singular near {parameter} = {pp:.8g}: the pair is not simple "
                "or the crossing is not transversal."
            ) from None
        z = z + dz
        history.append(float(np.linalg.norm(dz)))
        if np.linalg.norm(dz) <= 4e-15 * (1 + np.linalg.norm(z)):
            converged = True
            break
    if not converged:
        raise ConvergenceError(
            f"Newton on the Hopf defining system did not converge from {parameter} = {p0:.6g} "
            f"(|dz| history {['%.2e' % h for h in history[-5:]]}); the pair may be defective or not crossing."
        )
    cond = float(np.linalg.cond(Jm))
    x, pp, om = z[:n], z[n], z[n + 1]
    if _origin_is_equilibrium(system) and np.linalg.norm(x) <= 1e-10 * (1 + np.linalg.norm(z)):
        x = np.zeros(n)  # the origin is an equilibrium for every parameter value: drop round-off
    v = z[n + 2:2 * n + 2] + 1j * z[2 * n + 2:]
    pv[idx] = pp
    return _finish_simple(system, parameter, idx, pv, x, pp, om, v, cond, it + 1, float(np.linalg.norm(R)))


def _fix_phase(q):
    j = int(np.argmax(np.abs(q) - 1e-12 * np.arange(q.size)))  # first of the largest entries
    return q * (abs(q[j]) / q[j])


def _finish_simple(system, parameter, idx, pv, x, pp, om, v, cond, iterations, residual):
    k = system_kernels(system)
    n = system.n
    A = k.jacobian(x, pv)
    if om < 0:
        om, v = -om, v.conj()
    q = _fix_phase(v / np.linalg.norm(v))
    pvec, _ = _eigvec(A.T, -1j * om)
    s = np.vdot(pvec, q)
    if abs(s) < 1e-10:
        raise NotAHopfPointError(
            f"<p, q> = {abs(s):.2e} ~ 0 at {parameter} = {pp:.10g}: the imaginary pair is defective "
            "(non-semi-simple); use hopf_points to classify it."
        )
    pvec = pvec / np.conj(s)
    xp = -np.linalg.solve(A, k.dfdp(idx)(x, pv))
    Ap = k.djac_dp(idx).dense(x, pv)
    B_q_xp = _hess_vec(k.derivative(2), q, x, pv, n) @ xp
    lam_p = complex(np.vdot(pvec, Ap @ q + B_q_xp))
    ev = _sorted_eigs(A)
    scale = max(1.0, float(np.abs(ev).max()))
    # the critical pair and the others
    i_plus = int(np.argmin(np.abs(ev - 1j * om)))
    i_minus = int(np.argmin(np.abs(ev + 1j * om)))
    others = np.delete(ev, [i_plus, i_minus])
    resonances = []
    for lam in others:
        if abs(lam.real) <= 1e-8 * scale:
            if abs(lam.imag) <= 1e-8 * scale:
                resonances.append("zero eigenvalue (fold-Hopf / Gavrilov-Guckenheimer)")
            elif lam.imag > 0:  # one entry per pair
                ratio = abs(lam.imag) / om
                resonances.append(f"another imaginary pair +-{abs(lam.imag):.6g}i (double Hopf, ratio {ratio:.6g})")
    sep = float(np.min(np.abs(others - 1j * om))) if others.size else float("inf")
    diagnostics = {
        "newton_iterations": iterations,
        "defining_system_residual": residual,
        "defining_system_condition": cond,
        "eigen_residual_q": float(np.linalg.norm(A @ q - 1j * om * q)),
        "eigen_residual_p": float(np.linalg.norm(A.T @ pvec + 1j * om * pvec)),
        "normalisation_error_pq": float(abs(np.vdot(pvec, q) - 1)),
        "normalisation_error_qq": float(abs(np.vdot(q, q) - 1)),
        "orthogonality_error_p_qbar": float(abs(np.vdot(pvec, q.conj()))),
        "equilibrium_residual": float(np.linalg.norm(k.f(x, pv))),
        "separation_from_other_eigenvalues": sep,
        "resonances": resonances,
    }
    values = {pp_.name: float(val) for pp_, val in zip(system.parameters, pv)}
    return HopfPoint(
        system=system, parameter=parameter, value=float(pp), omega=float(om), equilibrium=np.array(x),
        eigenvalues=ev, q=q, p=pvec, eigenvalue_derivative=lam_p, jacobian=A, parameter_values=values,
        diagnostics=diagnostics,
    )


def _closest_pair(ev, tol):
    u = _upper(ev, tol)
    best = None
    for i in range(len(u)):
        for j in range(i + 1, len(u)):
            d = abs(u[i] - u[j])
            if best is None or d < best[0]:
                best = (d, u[i], u[j])
    return best


def _refine_defective(system, parameter, a, b, xa, xb, *, parameter_values=None, tol=1e-9, maxiter=40):
    k = system_kernels(system)
    idx = _index(system, parameter)
    n = system.n
    pv = parameter_vector(system, parameter_values)
    origin = system.origin_is_equilibrium

    def state_at(val, x_guess):
        pv2 = pv.copy()
        pv2[idx] = val
        x = x_guess if origin else _newton_equilibrium(system, pv2, x_guess)
        return x, pv2

    def disc(val):
        x, pv2 = state_at(val, xa + (val - a) / (b - a) * (xb - xa))
        best = _closest_pair(np.linalg.eigvals(k.jacobian(x, pv2)), tol)
        return ((best[1] - best[2]) ** 2).real

    da, db = disc(a), disc(b)
    if da * db < 0:
        pc = sopt.brentq(disc, a, b, xtol=1e-15, rtol=1e-15, maxiter=200)
    else:
        pc = 0.5 * (a + b)
    x, pv2 = state_at(pc, 0.5 * (xa + xb))
    A = k.jacobian(x, pv2)
    best = _closest_pair(np.linalg.eigvals(A), tol)
    lam = 0.5 * (best[1] + best[2])
    # initial Jordan chain
    u1, _ = _eigvec(A, lam)
    Al = A - lam * np.eye(n)
    u2 = np.linalg.lstsq(Al, u1, rcond=None)[0]
    u2 = u2 - np.vdot(u1, u2) / np.vdot(u1, u1) * u1
    w = u1 / np.vdot(u1, u1).real ** 0.5
    c = np.vdot(w, u1)
    u1, u2 = u1 / c, u2 / c
    # Gauss-Newton on the Jordan-chain defining system (real unknowns x, p, lam_r, lam_i, u1, u2)
    z = np.concatenate([x, [pc, lam.real, lam.imag], u1.real, u1.imag, u2.real, u2.imag])
    T2 = k.derivative(2)
    dJdp = k.djac_dp(idx)
    fp = k.dfdp(idx)
    I = np.eye(n)
    history = []
    converged = False
    for it in range(maxiter):
        x = z[:n]
        pc, lr, li = z[n], z[n + 1], z[n + 2]
        u1 = z[n + 3:2 * n + 3] + 1j * z[2 * n + 3:3 * n + 3]
        u2 = z[3 * n + 3:4 * n + 3] + 1j * z[4 * n + 3:]
        lam = lr + 1j * li
        pv2[idx] = pc
        A = k.jacobian(x, pv2)
        Ap = dJdp.dense(x, pv2)
        Al = A - lam * I
        E = [k.f(x, pv2).astype(complex), Al @ u1, Al @ u2 - u1, np.array([np.vdot(w, u1) - 1]), np.array([np.vdot(w, u2)])]
        R = np.concatenate(E)
        m = R.size
        cols = np.zeros((m, 5 * n + 3), dtype=complex)
        # d/dx
        cols[:n, :n] = A
        cols[n:2 * n, :n] = _hess_vec(T2, u1, x, pv2, n)
        cols[2 * n:3 * n, :n] = _hess_vec(T2, u2, x, pv2, n)
        # d/dp
        cols[:n, n] = fp(x, pv2)
        cols[n:2 * n, n] = Ap @ u1
        cols[2 * n:3 * n, n] = Ap @ u2
        # d/dlam_r, d/dlam_i
        cols[n:2 * n, n + 1] = -u1
        cols[n:2 * n, n + 2] = -1j * u1
        cols[2 * n:3 * n, n + 1] = -u2
        cols[2 * n:3 * n, n + 2] = -1j * u2
        # d/du1 (real, imag)
        cols[n:2 * n, n + 3:2 * n + 3] = Al
        cols[n:2 * n, 2 * n + 3:3 * n + 3] = 1j * Al
        cols[2 * n:3 * n, n + 3:2 * n + 3] = -I
        cols[2 * n:3 * n, 2 * n + 3:3 * n + 3] = -1j * I
        cols[3 * n, n + 3:2 * n + 3] = w.conj()
        cols[3 * n, 2 * n + 3:3 * n + 3] = 1j * w.conj()
        # d/du2
        cols[2 * n:3 * n, 3 * n + 3:4 * n + 3] = Al
        cols[2 * n:3 * n, 4 * n + 3:] = 1j * Al
        cols[3 * n + 1, 3 * n + 3:4 * n + 3] = w.conj()
        cols[3 * n + 1, 4 * n + 3:] = 1j * w.conj()
        Jr = np.vstack([cols[:n].real, cols[n:].real, cols[n:].imag])
        Rr = np.concatenate([R[:n].real, R[n:].real, R[n:].imag])
        dz, *_ = np.linalg.lstsq(Jr, -Rr, rcond=None)
        z = z + dz
        history.append(float(np.linalg.norm(dz)))
        if np.linalg.norm(dz) <= 1e-14 * (1 + np.linalg.norm(z)):
            converged = True
            break
    if not converged:
        raise ConvergenceError(
            f"Gauss-Newton on the Jordan-chain system did not converge near {parameter} = {pc:.10g} "
            f"(|dz| history {['%.2e' % h for h in history[-5:]]})."
        )
    sv = np.linalg.svd(Jr, compute_uv=False)
    x = z[:n]
    pc, lam = z[n], z[n + 1] + 1j * z[n + 2]
    u1 = z[n + 3:2 * n + 3] + 1j * z[2 * n + 3:3 * n + 3]
    u2 = z[3 * n + 3:4 * n + 3] + 1j * z[4 * n + 3:]
    pv2[idx] = pc
    A = k.jacobian(x, pv2)
    if lam.imag < 0:
        lam, u1, u2 = lam.conjugate(), u1.conj(), u2.conj()
    # normalise: |u2| = 1, u1 ⟂ u2 (u2 -> u2 + a u1 keeps the chain), then fix the phase
    u2 = u2 - np.vdot(u1, u2) / np.vdot(u1, u1) * u1
    s = np.linalg.norm(u2)
    u1, u2 = u1 / s, u2 / s
    ph = _fix_phase(u1)[np.argmax(np.abs(u1))] / u1[np.argmax(np.abs(u1))]
    u1, u2 = u1 * ph, u2 * ph
    Al = A - lam * np.eye(n)
    v2, svals = _eigvec(Al.conj().T, 0.0)
    v2 = v2 / np.conj(np.vdot(v2, u2))
    v1 = np.linalg.lstsq(Al.conj().T, v2, rcond=None)[0]
    v1 = v1 - np.conj(np.vdot(v1, u2)) * v2  # enforce v1^H u2 = 0 (v2^H u2 = 1)
    xp = -np.linalg.solve(A, k.dfdp(idx)(x, pv2))  # motion of the equilibrium with the parameter
    # total derivative of A along the equilibrium branch: A_p + sum_l (d A / d x_l) x_p[l]
    # (the second-derivative tensor is symmetric, so this is _hess_vec with v = x_p)
    Atot = k.djac_dp(idx).dense(x, pv2) + _hess_vec(T2, xp, x, pv2, n)
    c = complex(np.vdot(v2, Atot @ u1))
    # numpy's eig splits a defective eigenvalue by ~sqrt(machine eps); report the double one
    ev = np.linalg.eigvals(A)
    for target in (lam, lam.conjugate()):
        near = np.argsort(np.abs(ev - target))[:2]
        ev[near] = target
    ev = ev[np.lexsort((-ev.imag, -ev.real))]
    diagnostics = {
        "gauss_newton_iterations": it + 1,
        "defining_system_residual": float(np.linalg.norm(Rr)),
        "defining_system_condition": float(sv[0] / sv[-1]),
        "chain_residual_u1": float(np.linalg.norm(Al @ u1)),
        "chain_residual_u2": float(np.linalg.norm(Al @ u2 - u1)),
        "left_chain_error": float(np.linalg.norm(np.array([[np.vdot(v1, u1), np.vdot(v1, u2)], [np.vdot(v2, u1), np.vdot(v2, u2)]]) - np.eye(2))),
        "smallest_singular_values_A_minus_lambda": [float(svals[-1]), float(svals[-2])],
        "real_part_of_double_eigenvalue": float(lam.real),
        "eigenvector_condition_numpy_eig": float(np.linalg.cond(np.linalg.eig(A)[1])),
    }
    values = {pp_.name: float(val) for pp_, val in zip(system.parameters, pv2)}
    return DefectiveHopfPoint(
        system=system, parameter=parameter, value=float(pc), omega=float(lam.imag), equilibrium=np.array(x),
        eigenvalues=ev, eigenvalue=complex(lam), u1=u1, u2=u2, v1=v1, v2=v2, puiseux_coefficient=c,
        jacobian=A, parameter_values=values, diagnostics=diagnostics,
    )
