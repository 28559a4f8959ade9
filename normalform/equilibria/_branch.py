"""Equilibrium branches: pseudo-arclength continuation in one parameter, stability, special points.

The branch ``f(x, p) = 0`` of a :class:`~normalform.model.System` (dense, exact derivatives from
:mod:`normalform.model`) or of a :class:`~normalform.model.NumericModel` (sparse Jacobian,
sparse LU, shift-invert eigenvalues) is followed through folds by Keller's pseudo-arclength
method (Keller 1977; Kuznetsov 2004, Sec. 10.2.1; Govaerts 2000, Ch. 2):

* **unknowns** ``u = (x, p)``, weighted inner product ``<u, v>_W = x.y / n + p_u p_v`` (the
  states enter by their mean square, so the step means the same for 2 and 20 000 states);
* **tangent** ``t`` from ``[[f_x, f_p], [W t_prev]] t = [0, 1]`` (Kuznetsov (10.13)), unit in
  ``W``, oriented along the previous one;
* **predictor** ``u + ds t``; **corrector** damped Newton on ``f(u) = 0``,
  ``<t, u - u_pred>_W = 0`` (the step is halved until ``|G|`` decreases and ``f`` is finite);
* **step control**: the step grows by ``growth`` after an easy corrector and shrinks after a
  hard one; a failed corrector, or consecutive tangents further apart than ``max_angle``,
  halves it; below ``ds_min`` the equilibrium is declared lost there (reported, not raised);
  the parameter advances by at most ``max_parameter_step`` per step (eigenvalue resolution);
* **ends**: the parameter window ``[lo, hi]`` is left (the end point is computed exactly at
  the boundary), the step budget is spent, or the branch closes on itself (an isola).

Test functions between consecutive points (Kuznetsov 2004, Sec. 10.2.2; Govaerts 2000, Ch. 4):

* ``LP`` (fold): the parameter component ``t_p`` of the tangent changes sign; located by Newton
  on the minimally augmented system ``f = 0, g = 0`` with ``[[A, b], [c^T, 0]] [v; g] = [0; 1]``
  and ``g_z = -w^T A_z v`` (Govaerts 2000, Sec. 4.3; Kuznetsov (10.50));
* ``H`` (Hopf): a complex pair changes half-plane (the count of unstable complex pairs changes by
  one while the real eigenvalues stay put, which excludes neutral saddles); for a ``System``
  located by Newton on the standard defining system (:func:`normalform.equilibria.refine_hopf`),
  for a ``NumericModel`` on the minimally augmented complex system ``f = 0, g(x, p, omega) = 0``
  with ``[[A - i omega I, b], [c^H, 0]] [v; g] = [0; 1]`` (Govaerts 2000, Sec. 4.4; Kuznetsov
  (10.61)): ``n + 2`` real unknowns, one sparse LU of size ``n + 1`` per solve;
* ``BP`` (branch point): the sign of ``det [[A, f_p], [t^T]]`` changes (reported, not located);
* ``BT`` (Bogdanov-Takens): at a located fold, ``psi_BT = w.v / (|w| |v|)`` vanishes (the zero
  eigenvalue is not simple: a Jordan block), Kuznetsov 2004, Sec. 10.3.1;
* ``ZH`` (zero-Hopf, fold-Hopf): at a located fold a complex pair lies on the imaginary axis, or
  at a located Hopf point an eigenvalue is zero (``psi_ZH`` is the distance, relative).

Hopf points at a window end (the pair exactly on the axis at ``lo`` or ``hi``) are found by a
check of the end points themselves.

For a ``NumericModel`` the derivatives the Newton systems need besides ``f`` and the Jacobian
(``f_p``, ``A_p v``, ``(D^2 f) v``) are central differences of ``f`` and of the Jacobian (step
``1e-6`` relative): they enter only the Newton matrices, never the residuals, so the located
points are exact to round-off; only the rate of convergence depends on them.  The eigenvalues
of a ``NumericModel`` are the ``nev`` nearest each shift (default ``0``) by shift-invert ARPACK
(``scipy.sparse.linalg.eigs``): stability is judged from those, so pass shifts near the
imaginary axis where the critical eigenvalues may be (e.g. ``shifts=[0, 5j]``).

Examples
--------
>>> import normalform as nf
>>> m = nf.System.from_equations(["x"], ["p - x**2"], {"p": 1})
>>> b = nf.continue_equilibria(m, "p", (-1, 1), guess={"x": 1})
>>> [(s.type, round(s.value, 12)) for s in b.special_points if s.type == "LP"]
[('LP', 0.0)]
>>> b.interval
(0.0, 1.0)
"""

from __future__ import annotations

import csv
import io
import json
import math
import time
import types
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sps
import scipy.sparse.linalg as spla

from .._frozen import FrozenResult
from .. import config as _config
from .._arrays import freeze as _freeze
from ..errors import ConvergenceError, EquilibriumWarning, ModelError, NotAHopfPointError, OptionError, ParameterError
from ..model._kernels import system_kernels
from ..convention import CONVENTION
from ._hopf_point import _classify, _hess_vec, _index, _initial_state, _refine_defective, _refine_simple, _resolve_parameter, _simple_seed, _sorted_eigs, _upper, parameter_vector
from ..model._system import System
from ..model._numeric import NumericModel
from ..plotting import _pyplot
from ..progress import Progress, progress_reporter, report_progress

__all__ = [
    "EquilibriumSettings",
    "EquilibriumBranch",
    "SpecialEquilibrium",
    "SPECIAL_TYPES",
    "continue_equilibria",
]

#: Labels of special points on an equilibrium branch (MatCont's / AUTO's names).
SPECIAL_TYPES = {
    "LP": "fold (limit point) of equilibria: a real eigenvalue crosses zero, the branch turns back",
    "H": "Hopf point: a complex pair crosses the imaginary axis",
    "BT": "Bogdanov-Takens point: a fold with a double zero eigenvalue (Jordan block)",
    "ZH": "zero-Hopf (fold-Hopf) point: a zero eigenvalue and an imaginary pair at once",
    "BP": "branch point: another branch of equilibria crosses this one (not located)",
    "EP": "end point of the branch (window end, step budget, lost equilibrium or closed loop)",
}

_CODIM2_TOL = 1e-6  # |psi_BT|, |psi_ZH| below this (relative) flag BT / ZH at a located point


# ====================================================================== settings
@dataclass(frozen=True)
class EquilibriumSettings:
    """Numerical settings of an equilibrium continuation.

    Attributes
    ----------
    ds, ds_min, ds_max : float or None
        Initial, smallest and largest arclength step in the norm ``sqrt(|x|^2 / n + p^2)``;
        ``None``: ``ds_max = max(hi - lo, 1 + rms(x0)) / 10``, ``ds = ds_max / 10``,
        ``ds_min = 1e-9 ds_max``.
    max_parameter_step : float or None
        Largest change of the parameter per step (``None``: ``(hi - lo) / 100`` for a System,
        ``(hi - lo) / 25`` for a NumericModel, whose eigenvalues cost more); it bounds how far
        apart the eigenvalues are sampled, so two Hopf crossings closer than that may be missed.
    max_steps : int
        Step budget per direction.
    growth : float
        Step growth after a corrector that took at most 3 iterations.
    max_angle : float
        Largest angle (radians, in ``W``) between consecutive tangents.
    newton_tol : float
        Relative tolerance on the Newton update (max-norm).
    newton_maxiter : int
        Corrector iterations before the step is rejected.
    nev : int
        Eigenvalues per shift for sparse (``NumericModel``) continuation.
    shifts : tuple of complex
        Shifts of the shift-invert eigenvalue search (sparse only).
    eig_tol : float
        ARPACK relative tolerance (sparse only).
    stability_tol : float
        An eigenvalue counts as unstable when ``Re lambda > stability_tol * max(1, |lambda|_max)``.

    See Also
    --------
    continue_equilibria : takes ``settings=`` (or its fields as keywords).

    Examples
    --------
    >>> import normalform as nf
    >>> s = nf.equilibria.EquilibriumSettings(max_steps=200)
    >>> s.max_steps, s.newton_tol
    (200, 1e-11)
    """

    ds: float | None = None
    ds_min: float | None = None
    ds_max: float | None = None
    max_parameter_step: float | None = None
    max_steps: int = 1000
    growth: float = 1.5
    max_angle: float = 0.35
    newton_tol: float = field(default_factory=_config.default("equilibria.newton_tol"))
    newton_maxiter: int = 12
    nev: int = 8
    shifts: tuple = (0.0,)
    eig_tol: float = field(default_factory=_config.default("equilibria.eig_tol"))
    stability_tol: float = field(default_factory=_config.default("equilibria.stability_tol"))

    def __post_init__(self):
        for name in ("ds", "ds_min", "ds_max", "max_parameter_step"):
            v = getattr(self, name)
            if v is not None and not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise OptionError(f"{name} must be a positive number, got {v!r}.")
        if self.ds is not None and self.ds_max is not None and self.ds > self.ds_max:
            raise OptionError(f"need ds <= ds_max, got ds = {self.ds} > ds_max = {self.ds_max}.")
        if self.ds_min is not None and self.ds_max is not None and self.ds_min > self.ds_max:
            raise OptionError(f"need ds_min <= ds_max, got {self.ds_min} > {self.ds_max}.")
        if isinstance(self.max_steps, bool) or int(self.max_steps) != self.max_steps or self.max_steps < 1:
            raise OptionError(f"max_steps must be a positive integer, got {self.max_steps!r}.")
        if not self.growth >= 1:
            raise OptionError(f"growth must be >= 1, got {self.growth!r}.")
        if not 0 < self.max_angle < math.pi:
            raise OptionError(f"max_angle must be in (0, pi), got {self.max_angle!r}.")
        if isinstance(self.nev, bool) or int(self.nev) != self.nev or self.nev < 1:
            raise OptionError(f"nev must be a positive integer, got {self.nev!r}.")
        try:
            shifts = tuple(complex(s) for s in np.atleast_1d(self.shifts))
        except (TypeError, ValueError):
            raise OptionError(f"shifts must be numbers, got {self.shifts!r}.") from None
        if not shifts or not all(np.isfinite(s) for s in shifts):
            raise OptionError(f"shifts must be finite numbers, got {self.shifts!r}.")
        object.__setattr__(self, "shifts", shifts)


# ====================================================================== backends
class _DenseBackend:
    """A System: exact derivatives from the compiled kernels, dense linear algebra."""

    sparse = False

    def __init__(self, system: System, idx: int, pvec: np.ndarray):
        self.system = system
        self.k = system_kernels(system)
        self.idx = idx
        self.pvec = np.array(pvec, float)
        self.n = system.n
        self.name = system.name
        self.state_names = tuple(system.state_names)
        self.parameter_names = tuple(system.parameter_names)

    def pv(self, p):
        v = self.pvec.copy()
        v[self.idx] = p
        return v

    def f(self, x, p):
        with np.errstate(all="ignore"):
            return np.asarray(self.k.f(x, self.pv(p)), dtype=float).reshape(self.n)

    def fx(self, x, p):
        with np.errstate(all="ignore"):
            return self.k.jacobian(x, self.pv(p))

    def fp(self, x, p):
        return np.broadcast_to(np.asarray(self.k.dfdp(self.idx)(x, self.pv(p)), dtype=float), (self.n,)).copy()

    def fxp_v(self, x, p, v):
        return self.k.djac_dp(self.idx).dense(x, self.pv(p)) @ v

    def fxx_v(self, x, p, v):
        """``M[i, l] = sum_j d2 f_i / dx_j dx_l v_j`` (so ``w^T M`` is the gradient of ``w^T A(x) v``)."""
        return _hess_vec(self.k.derivative(2), v, x, self.pv(p), self.n)

    def eigenvalues(self, A, settings, vectors=False):
        return _sorted_eigs(A)

    def parameter_values(self, p):
        return {nm: float(v) for nm, v in zip(self.parameter_names, self.pv(p))}


class _SparseBackend:
    """A NumericModel: f and a sparse Jacobian; other derivatives by central differences."""

    sparse = True

    def __init__(self, model: NumericModel, idx: int, pvec: np.ndarray):
        self.model = model
        self.idx = idx
        self.pvec = np.array(pvec, float)
        self.n = model.n
        self.name = model.name
        self.state_names = tuple(model.state_names) if model.state_names is not None else tuple(
            f"x{i}" for i in range(model.n))
        self.parameter_names = tuple(model.parameters)

    def pv(self, p):
        v = self.pvec.copy()
        v[self.idx] = p
        return v

    def f(self, x, p):
        with np.errstate(all="ignore"):
            return np.asarray(self.model.evaluate(np.asarray(x, float), self.pv(p)), dtype=float).reshape(self.n)

    def fx(self, x, p):
        last = getattr(self, "_last", None)
        if last is not None and last[0] == p and np.array_equal(last[1], x):
            return last[2]  # the same point again (tangent, then eigenvalues)
        with np.errstate(all="ignore"):
            J = self.model.jacobian_at(x, self.pv(p))
        self._last = (p, np.array(x, dtype=float), J)
        return J

    def _dp(self, p):
        return 1e-6 * max(1.0, abs(p))

    def fp(self, x, p):
        h = self._dp(p)
        return (self.f(x, p + h) - self.f(x, p - h)) / (2 * h)

    def fxp_v(self, x, p, v):
        h = self._dp(p)
        return ((self.fx(x, p + h) - self.fx(x, p - h)) @ v) / (2 * h)

    def fxx_v(self, x, p, v):
        """``(D^2 f)(v, .)`` as a sparse matrix: the derivative of the Jacobian along ``v``."""
        out = None
        for part, unit in ((np.real(v), 1.0), (np.imag(v), 1j)):
            s = float(np.max(np.abs(part), initial=0.0))
            if s == 0:
                continue
            h = 1e-6 * max(1.0, float(np.max(np.abs(x), initial=0.0))) / s
            D = (self.fx(x + h * part, p) - self.fx(x - h * part, p)) / (2 * h)
            D = D * unit if unit != 1.0 else D
            out = D if out is None else out + D
        return out if out is not None else sps.csc_matrix((self.n, self.n))

    def eigenvalues(self, A, settings, vectors=False):
        return _sparse_eigs(A, settings.shifts, settings.nev, settings.eig_tol, vectors=vectors)

    def parameter_values(self, p):
        return {nm: float(v) for nm, v in zip(self.parameter_names, self.pv(p))}


def _sparse_eigs(A, shifts, nev, tol, vectors=False):
    """Eigenvalues nearest each shift (shift-invert ARPACK; dense eig for small n), sorted, deduplicated."""
    n = A.shape[0]
    if n <= max(2 * nev + 2, 16):
        lam, V = np.linalg.eig(A.toarray())
        order = np.lexsort((-lam.imag, -lam.real))
        return (lam[order], V[:, order]) if vectors else lam[order]
    k = min(nev, n - 2)
    lams, vecs = [], []
    for s in shifts:
        M = A.astype(complex) if s.imag != 0 else A
        try:
            res = spla.eigs(M, k=k, sigma=s if s.imag != 0 else s.real, which="LM", tol=tol,
                            return_eigenvectors=vectors)
        except spla.ArpackNoConvergence as exc:
            res = (exc.eigenvalues, exc.eigenvectors) if vectors else exc.eigenvalues
            if np.size(exc.eigenvalues) == 0:
                raise ConvergenceError(
                    f"ARPACK (shift-invert at {s:.6g}) did not converge: eigenvalues cluster near the shift; "
                    "change shifts= or nev=.") from None
        except RuntimeError as exc:  # the shift is an eigenvalue: move it a little
            if "singular" not in str(exc).lower() and "factor" not in str(exc).lower():
                raise
            s2 = s + 1e-7 * max(1.0, abs(s))
            res = spla.eigs(A.astype(complex), k=k, sigma=s2, which="LM", tol=tol, return_eigenvectors=vectors)
        if vectors:
            lams.append(res[0])
            vecs.append(res[1])
        else:
            lams.append(res)
    lam = np.concatenate(lams)
    if vectors:
        V = np.concatenate(vecs, axis=1)
        order = np.argsort(np.abs(lam - shifts[0]))
        return lam[order], V[:, order]
    # drop duplicates found from several shifts; complete conjugate pairs (the matrix is real)
    keep = []
    for i, z in enumerate(lam):
        if not any(abs(z - lam[j]) <= 1e-9 * max(1.0, abs(z)) for j in keep):
            keep.append(i)
    lam = lam[keep]
    extra = [z.conjugate() for z in lam if abs(z.imag) > 1e-9 * max(1.0, abs(z))
             and not np.any(np.abs(lam - z.conjugate()) <= 1e-7 * max(1.0, abs(z)))]
    if extra:
        lam = np.concatenate([lam, extra])
    return lam[np.lexsort((-lam.imag, -lam.real))]


class _Factor:
    """LU of a dense or sparse square matrix, with solves (plain and conjugate-transposed) and sign(det)."""

    def __init__(self, M, sparse: bool):
        self.sparse = sparse
        if sparse:
            try:
                self.lu = spla.splu(sps.csc_matrix(M))
            except RuntimeError as exc:
                raise np.linalg.LinAlgError(str(exc)) from None
        else:
            M = np.asarray(M)
            if not np.all(np.isfinite(M)):
                raise np.linalg.LinAlgError("non-finite matrix")
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                self.lu = sla.lu_factor(M, check_finite=False)
            d = np.abs(np.diag(self.lu[0]))
            if not d.size or d.min() == 0 or not np.isfinite(d).all():
                raise np.linalg.LinAlgError("singular matrix")

    def solve(self, b, adjoint: bool = False):
        if self.sparse:
            b = np.asarray(b)
            dt = np.result_type(b, self.lu.U.dtype)
            if np.iscomplexobj(b) and self.lu.U.dtype.kind != "c":
                return self.solve(b.real, adjoint) + 1j * self.solve(b.imag, adjoint)
            return self.lu.solve(np.ascontiguousarray(b, dtype=dt), trans="H" if adjoint else "N")
        return sla.lu_solve(self.lu, b, trans=2 if adjoint else 0, check_finite=False)

    def det_sign(self) -> int:
        if self.sparse:
            d = self.lu.U.diagonal()
            s = int(np.prod(np.sign(d.real))) if d.dtype.kind != "c" else 1
            return s * _parity(self.lu.perm_r) * _parity(self.lu.perm_c)
        lu, piv = self.lu
        s = int(np.prod(np.sign(np.diag(lu).real)))
        swaps = int(np.sum(piv != np.arange(piv.size)))
        return s * (-1 if swaps % 2 else 1)


def _parity(perm) -> int:
    from scipy.sparse.csgraph import connected_components

    n = perm.size
    G = sps.csr_matrix((np.ones(n), (np.arange(n), perm)), shape=(n, n))
    ncomp, _ = connected_components(G, directed=True, connection="weak")
    return -1 if (n - ncomp) % 2 else 1


def _bmat(A, cols, rows, corner, sparse):
    """``[[A, cols], [rows, corner]]`` with ``cols`` (n, k), ``rows`` (k, n), ``corner`` (k, k)."""
    cols = np.asarray(cols).reshape(A.shape[0], -1)
    rows = np.asarray(rows).reshape(-1, A.shape[1])
    corner = np.asarray(corner).reshape(rows.shape[0], cols.shape[1])
    if sparse:  # direct COO assembly (sps.bmat's checks cost more than the LU for small n)
        C = A.tocoo()
        n, m = A.shape
        k, j = rows.shape[0], cols.shape[1]
        dtype = np.result_type(C.data, cols, rows, corner)
        ri, ci = np.indices((n, j))
        rr, cr = np.indices((k, m))
        rc, cc = np.indices((k, j))
        data = np.concatenate([C.data.astype(dtype), cols.ravel(), rows.ravel(), corner.ravel()])
        r = np.concatenate([C.row, ri.ravel(), n + rr.ravel(), n + rc.ravel()])
        c = np.concatenate([C.col, m + ci.ravel(), cr.ravel(), m + cc.ravel()])
        return sps.csc_matrix((data, (r, c)), shape=(n + k, m + j))
    return np.block([[A, cols], [rows, corner]])


# ====================================================================== the runner
@dataclass
class _Point:
    x: np.ndarray
    p: float
    t: np.ndarray  # unit tangent (x part, p part) in W
    iterations: int
    residual: float
    det_sign: int
    ds: float
    eigenvalues: np.ndarray | None = None
    label: str = ""


class _Runner:
    def __init__(self, be, settings: EquilibriumSettings, lo: float, hi: float, progress=None, parameter="p"):
        self.be = be
        self.parameter = parameter
        self.s = settings
        self.lo, self.hi = lo, hi
        self.n = be.n
        self.wx = 1.0 / be.n
        self.progress = progress
        self.n_factor = 0
        self.t_eig = 0.0

    # W inner product on (x, p)
    def wdot(self, a, b):
        return self.wx * float(a[:-1] @ b[:-1]) + float(a[-1] * b[-1])

    def wvec(self, t):
        out = t.copy()
        out[:-1] *= self.wx
        return out

    def wnorm(self, a):
        return math.sqrt(max(self.wdot(a, a), 0.0))

    def factor(self, M):
        self.n_factor += 1
        return _Factor(M, self.be.sparse)

    # ------------------------------------------------------------------ Newton at fixed p
    def newton_fixed(self, x, p, maxiter=60):
        be = self.be
        x = np.array(x, float)
        F = be.f(x, p)
        if not np.all(np.isfinite(F)):
            raise ConvergenceError(
                f"f is not finite at the starting guess (parameter {p:.6g}); give an equilibrium guess where f "
                "is defined.")
        nF = np.linalg.norm(F)
        for it in range(maxiter):
            try:
                dx = self.factor(be.fx(x, p)).solve(-F)
            except ModelError as exc:
                raise ConvergenceError(f"the Jacobian is not finite at the iterate ({exc}).") from None
            except np.linalg.LinAlgError:
                if nF <= 1e-12 * (1 + np.linalg.norm(x)):
                    return x, it
                raise ConvergenceError(
                    f"the Jacobian is singular at the equilibrium iterate (parameter {p:.6g}): a fold or a "
                    "non-isolated equilibrium; start at another parameter value or give another guess.") from None
            if not np.all(np.isfinite(dx)):
                raise ConvergenceError(f"Newton produced a non-finite step at parameter {p:.6g}.")
            lam = 1.0
            small = np.abs(dx).max() <= 1e-9 * (1 + np.abs(x).max())
            while True:
                xn = x + lam * dx
                Fn = be.f(xn, p)
                if np.all(np.isfinite(Fn)) and (small or np.linalg.norm(Fn) <= (1 - 1e-4 * lam) * nF):
                    break
                lam *= 0.5
                if lam < 1e-8:
                    raise ConvergenceError(
                        f"damped Newton stalled at parameter {p:.6g} (|f| = {nF:.3g}; f is not finite or does "
                        "not decrease along the Newton direction): no equilibrium near the guess.")
            x, F, nF = xn, Fn, np.linalg.norm(Fn)
            if np.abs(lam * dx).max() <= self.s.newton_tol * (1 + np.abs(x).max()):
                return x, it + 1
        raise ConvergenceError(f"Newton did not converge in {maxiter} iterations at parameter {p:.6g} "
                               f"(|f| = {nF:.3g}).")

    # ------------------------------------------------------------------ tangent
    def tangent(self, x, p, t_prev):
        """Unit tangent at (x, p) and sign(det [[A, f_p], [t^T]]) (the branch-point test function).

        With the bordering row ``r = W t_prev`` the solution of ``[[A, f_p], [r]] t = e`` has
        ``r.t = 1 > 0``, so it is oriented along ``t_prev``; ``det [[A, f_p], [r]]`` is linear in
        ``r`` and equals ``c (r . t)`` with ``c`` the sign-carrying cofactor, so its sign is ``psi_BP``.
        """
        be = self.be
        A = be.fx(x, p)
        fp = be.fp(x, p)
        r = self.wvec(t_prev)
        M = _bmat(A, fp, r[None, :-1], r[-1], be.sparse)
        lu = self.factor(M)
        rhs = np.zeros(self.n + 1)
        rhs[-1] = 1.0
        t = lu.solve(rhs).real
        if not np.all(np.isfinite(t)):
            raise np.linalg.LinAlgError("non-finite tangent")
        return t / self.wnorm(t), lu.det_sign()

    def initial_tangent(self, x, p, direction):
        be = self.be
        A = be.fx(x, p)
        fp = be.fp(x, p)
        try:
            xp = self.factor(A).solve(-fp)
            t = np.append(xp, 1.0)
        except np.linalg.LinAlgError:
            if be.sparse:
                raise ConvergenceError(
                    f"the Jacobian is singular at the starting point (parameter {p:.6g}): start the "
                    "continuation away from a fold.") from None
            _, _, vh = np.linalg.svd(np.column_stack([A, fp]))
            t = vh[-1]
        t = t / self.wnorm(t)
        if t[-1] * direction < 0 or (t[-1] == 0 and direction < 0):
            t = -t
        return t

    # ------------------------------------------------------------------ corrector
    def correct(self, u_pred, t):
        be, n = self.be, self.n
        row = self.wvec(t)
        c0 = float(row @ u_pred)
        u = u_pred.copy()

        def G(u):
            F = be.f(u[:n], u[n])
            return np.append(F, row @ u - c0)

        R = G(u)
        if not np.all(np.isfinite(R)):
            return None, "f is not finite at the predicted point"
        last = np.inf
        for it in range(1, self.s.newton_maxiter + 1):
            x, p = u[:n], u[n]
            try:
                M = _bmat(be.fx(x, p), be.fp(x, p), row[None, :-1], row[-1], be.sparse)
                du = self.factor(M).solve(-R).real
            except (np.linalg.LinAlgError, ModelError, ValueError) as exc:
                return None, f"singular corrector matrix ({exc})"
            if not np.all(np.isfinite(du)):
                return None, "non-finite Newton step"
            lam = 1.0
            nR = np.linalg.norm(R)
            small = np.abs(du).max() <= 1e-8 * (1 + np.abs(u).max())
            while True:
                un = u + lam * du
                Rn = G(un)
                if np.all(np.isfinite(Rn)) and (small or np.linalg.norm(Rn) <= (1 - 1e-4 * lam) * nR):
                    break
                lam *= 0.5
                if lam < 1e-4:
                    return None, "damped Newton stalled (f not finite or not decreasing)"
            u, R = un, Rn
            step = np.abs(lam * du).max()
            if step <= self.s.newton_tol * (1 + np.abs(u).max()):
                return (u, it, float(np.abs(R[:n]).max())), ""
            if it >= 3 and step > 2 * last:
                return None, "Newton diverging"
            last = step
        return None, f"no convergence in {self.s.newton_maxiter} iterations"

    # ------------------------------------------------------------------ one direction
    def run(self, x0, p0, direction):
        be, s, n = self.be, self.s, self.n
        lo, hi = self.lo, self.hi
        width = hi - lo
        t = self.initial_tangent(x0, p0, direction)
        _, det0 = self.tangent(x0, p0, t)
        first = _Point(x0.copy(), p0, t, 0, float(np.abs(be.f(x0, p0)).max()), det0, 0.0)
        pts = [first]
        rms0 = float(np.sqrt(np.mean(x0 ** 2)))
        ds_max = s.ds_max if s.ds_max is not None else max(width, 1.0 + rms0) / 10
        ds = s.ds if s.ds is not None else ds_max / 10
        ds = min(ds, ds_max)
        ds_min = s.ds_min if s.ds_min is not None else 1e-9 * ds_max
        dp_max = s.max_parameter_step if s.max_parameter_step is not None else width / (25 if be.sparse else 100)
        status, message = "max_steps", f"the step budget ({s.max_steps}) was spent"
        eps_p = 1e-12 * max(1.0, abs(lo), abs(hi))
        # at a window end and pointing out of the window: nothing to do in this direction
        if (p0 >= hi - eps_p and t[-1] > 0) or (p0 <= lo + eps_p and t[-1] < 0):
            return pts, "window_end", f"the start is at the window end {p0:.10g}"
        u = np.append(x0, p0)
        cos_max = math.cos(s.max_angle)
        steps = 0
        while steps < s.max_steps:
            h = min(ds, dp_max / abs(t[-1])) if t[-1] != 0 else ds
            res, why = self.correct(u + h * t, t)
            ok = res is not None
            if ok:
                un, its, resid = res
                try:
                    tn, det = self.tangent(un[:n], un[n], t)
                except (np.linalg.LinAlgError, ModelError) as exc:
                    ok, why = False, f"singular tangent system ({exc})"
                if ok and self.wdot(tn, t) < cos_max:
                    ok, why = False, "the tangent turned too sharply"
                if ok and abs(un[n] - u[n]) > 1.5 * dp_max:
                    ok, why = False, "the parameter step was too large"
            if not ok:
                ds = h / 2
                if ds < ds_min:
                    status = "lost"
                    message = (f"lost the equilibrium beyond {self.parameter} = {u[n]:.10g} "
                               f"(arclength step {ds:.3g} below ds_min; last corrector: {why})")
                    break
                continue
            steps += 1
            pn = un[n]
            # at the window end (to round-off): stop here
            if abs(pn - hi) <= eps_p or abs(pn - lo) <= eps_p:
                pts.append(_Point(un[:n].copy(), pn, tn, its, resid, det, h, label="EP"))
                status, message = "window_end", f"reached the window end {pn:.10g}"
                break
            # left the window: end exactly at the boundary
            if pn > hi + eps_p or pn < lo - eps_p:
                bound = hi if pn > hi else lo
                theta = (bound - u[n]) / (pn - u[n])
                xg = u[:n] + theta * (un[:n] - u[:n])
                try:
                    xb, _ = self.newton_fixed(xg, bound)
                    tb, detb = self.tangent(xb, bound, t)
                    pts.append(_Point(xb, bound, tb, 0, float(np.abs(be.f(xb, bound)).max()), detb, h * theta, label="EP"))
                except (ConvergenceError, np.linalg.LinAlgError):
                    pts.append(_Point(un[:n].copy(), pn, tn, its, resid, det, h, label="EP"))
                status, message = "window_end", f"reached the window end {bound:.10g}"
                break
            pts.append(_Point(un[:n].copy(), pn, tn, its, resid, det, h))
            t0 = time.perf_counter()
            pts[-1].eigenvalues = be.eigenvalues(be.fx(un[:n], pn), s)
            self.t_eig += time.perf_counter() - t0
            if self.progress:
                self.progress(f"  point {len(pts) - 1}: {pn:.10g} (ds {h:.3g}, {its} Newton iterations)")
            # closed loop (isola): back at the start, heading the same way
            if steps > 3 and self.wnorm(un - np.append(x0, p0)) < 0.5 * h and self.wdot(tn, first.t) > 0:
                status, message = "closed", "the branch closed on itself (an isola)"
                pts[-1].label = "EP"
                break
            u, t = un, tn
            if its <= 3:
                ds = min(ds_max, max(ds, h) * s.growth)
            elif its >= 7:
                ds = max(h * 0.5, ds_min)
            else:
                ds = h
        if pts[-1].label != "EP":
            pts[-1].label = "EP"
        return pts, status, message


# ====================================================================== results
@dataclass(repr=False, frozen=True)
class SpecialEquilibrium(FrozenResult):
    """A special point of an equilibrium branch (see :data:`SPECIAL_TYPES`).

    Attributes
    ----------
    type : str
        ``"LP"``, ``"H"``, ``"BT"``, ``"ZH"``, ``"BP"`` or ``"EP"``.
    index : int
        The point lies between branch points ``index`` and ``index + 1`` (at ``index`` for EP).
    parameter, value : str, float
        The continuation parameter and its value at the point.
    state : ndarray (n,)
        The equilibrium.
    eigenvalues : ndarray
        Of the Jacobian there (all for a System; those near the shifts otherwise).
    omega : float or None
        The frequency at Hopf-type points.
    residual : float
        Max-norm of the defining system at the located point (``nan`` if not located).
    test_functions : mapping name -> float
        ``psi_BT`` (``w.v / (|w||v|)``), ``psi_ZH`` (relative distance of the other eigenvalue from
        the axis or from zero), ``transversality`` (``w.f_p / (|w||f_p|)`` at a fold; zero at a
        branch point), ``newton_iterations``.
    parameter_values : mapping
        Every parameter value at the point.
    hopf : HopfPoint or None
        For a Hopf-type point of a System, the refined :class:`~normalform.equilibria.HopfPoint`.
    note : str
        A remark from the locator (empty if none).

    Examples
    --------
    The Brusselator's Hopf point ``B = 1 + A^2 = 2``, ``omega = A = 1`` (``A = 1``):

    >>> import normalform as nf
    >>> bru = nf.System.from_equations(
    ...     ["x", "y"], ["A - (B + 1)*x + x**2*y", "B*x - x**2*y"], {"A": 1, "B": 2}, name="brusselator")
    >>> br = nf.continue_equilibria(bru, "B", (1, 3), guess=[1, 2])
    >>> h = br.hopf_points[0]
    >>> h.type, round(h.value, 9), round(h.omega, 9), h.equilibrium
    ('H', 2.0, 1.0, array([1., 2.]))
    >>> h.description
    'Hopf point: a complex pair crosses the imaginary axis'
    """

    type: str
    index: int
    parameter: str
    value: float
    state: np.ndarray = field(repr=False)
    eigenvalues: np.ndarray = field(repr=False)
    omega: float | None = None
    residual: float = float("nan")
    test_functions: Mapping[str, float] = field(default_factory=dict, repr=False)
    parameter_values: Mapping[str, float] = field(default_factory=dict, repr=False)
    hopf: Any = field(default=None, repr=False)
    note: str = ""

    def __post_init__(self):
        for name in ("test_functions", "parameter_values"):
            object.__setattr__(self, name, types.MappingProxyType(dict(getattr(self, name))))

    @property
    def description(self) -> str:
        """What the type means, in words (:data:`SPECIAL_TYPES`)."""
        return SPECIAL_TYPES[self.type]

    @property
    def equilibrium(self) -> np.ndarray:
        """The equilibrium (same as :attr:`state`)."""
        return self.state

    def to_dict(self, state_names: Sequence[str] | None = None, include_state: bool = True) -> dict:
        """JSON-ready dict of the point.

        Parameters
        ----------
        state_names : sequence of str, optional
            Names for the state entries (default ``x0, x1, ...``).
        include_state : bool, default True
            Include the equilibrium.

        Returns
        -------
        dict
            Type, index, value, omega, residual, state, eigenvalues, test functions.
        """
        d = {"type": self.type, "index": int(self.index), self.parameter: float(self.value),
             "value": float(self.value)}
        if self.omega is not None:
            d["omega"] = float(self.omega)
        d["residual"] = _num(self.residual)
        if include_state:
            names = state_names or [f"x{i}" for i in range(self.state.size)]
            d["state"] = {s: float(v) for s, v in zip(names, self.state)}
        d["eigenvalues"] = [[float(z.real), float(z.imag)] for z in self.eigenvalues]
        d["test_functions"] = {k: _num(v) for k, v in self.test_functions.items()}
        d["description"] = self.description
        if self.note:
            d["note"] = self.note
        return d

    def __str__(self) -> str:
        om = f", omega {self.omega:.10g}" if self.omega is not None else ""
        res = f", residual {self.residual:.2g}" if np.isfinite(self.residual) else ""
        return f"{self.type} at {self.parameter} = {self.value:.12g}{om}{res}" + (f" ({self.note})" if self.note else "")


def _num(v):
    v = float(v)
    return v if math.isfinite(v) else None


@dataclass(frozen=True)
class EquilibriumBranch(FrozenResult):
    """A branch of equilibria ``f(x, p) = 0`` followed by pseudo-arclength continuation.

    Attributes
    ----------
    model : str
    parameter : str
    state_names : tuple of str
    values : ndarray (K,) parameter value of every point, in arclength order
    states : ndarray (K, n) the equilibria
    eigenvalues : ndarray (K, m) complex, sorted by decreasing real part; for a NumericModel the
        ``m`` eigenvalues found nearest the shifts (padded with NaN)
    n_unstable : ndarray (K,) int, eigenvalues with ``Re > stability_tol``
    stable : ndarray (K,) bool
    tangent_p : ndarray (K,) parameter component of the unit tangent (the fold test function)
    special_points : tuple of SpecialEquilibrium (LP, H, BT, ZH, BP, EP), in branch order
    window : (lo, hi) the parameter window asked for
    interval : (min, max) of the parameter over the computed branch (the covered interval)
    start : index of the starting point in the arrays
    status : mapping ``{"backward": ..., "forward": ...}`` with ``"window_end"``, ``"lost"``,
        ``"max_steps"`` or ``"closed"``
    warnings : tuple of str
        Folds, lost equilibria and the like, in words.
    eigenvalue_note : str
        How the eigenvalues were computed.
    diagnostics : mapping
        Newton iterations and residual per point, step sizes, factorisations, time.
    labels : tuple of str
        Label of every point (``""`` for plain points).

    See Also
    --------
    continue_equilibria : computes it.

    Examples
    --------
    >>> import normalform as nf
    >>> bru = nf.System.from_equations(
    ...     ["x", "y"], ["A - (B + 1)*x + x**2*y", "B*x - x**2*y"], {"A": 1, "B": 2}, name="brusselator")
    >>> br = nf.continue_equilibria(bru, "B", (1, 3), guess=[1, 2])
    >>> dict(br.status), [round(v, 9) for v in br.interval]
    ({'backward': 'window_end', 'forward': 'window_end'}, [1.0, 3.0])
    >>> [(s.type, round(s.value, 9)) for s in br.hopf_points]
    [('H', 2.0)]
    >>> fig = br.plot("y")
    """

    model: str
    parameter: str
    state_names: tuple[str, ...]
    values: np.ndarray
    states: np.ndarray = field(repr=False)
    eigenvalues: np.ndarray = field(repr=False)
    n_unstable: np.ndarray = field(repr=False)
    stable: np.ndarray = field(repr=False)
    tangent_p: np.ndarray = field(repr=False)
    special_points: tuple[SpecialEquilibrium, ...]
    window: tuple[float, float]
    interval: tuple[float, float]
    start: int
    status: Mapping[str, str]
    warnings: tuple[str, ...] = ()
    eigenvalue_note: str = ""
    diagnostics: Mapping[str, Any] = field(default_factory=dict, repr=False)
    labels: tuple[str, ...] = field(default=(), repr=False)

    def __len__(self) -> int:
        return int(self.values.size)

    # ------------------------------------------------------------------ access
    @property
    def n(self) -> int:
        """Number of states."""
        return len(self.state_names)

    def of_type(self, *types: str) -> list[SpecialEquilibrium]:
        """The special points of the given types, in branch order.

        Parameters
        ----------
        *types : str
            ``"LP"``, ``"H"``, ``"BT"``, ``"ZH"``, ``"BP"``, ``"EP"``.

        Returns
        -------
        list of SpecialEquilibrium
            The points.
        """
        return [s for s in self.special_points if s.type in types]

    @property
    def folds(self) -> list[SpecialEquilibrium]:
        """Folds (LP and BT points), in branch order."""
        return self.of_type("LP", "BT")

    @property
    def hopf_points(self) -> list[SpecialEquilibrium]:
        """Hopf-type points (H and ZH), in branch order."""
        return self.of_type("H", "ZH")

    def state(self, name: str | int) -> np.ndarray:
        """One state along the branch.

        Parameters
        ----------
        name : str or int
            The state.

        Returns
        -------
        numpy.ndarray
            Its value at every point.
        """
        return self.states[:, self._state_index(name)]

    def _state_index(self, name) -> int:
        if isinstance(name, (int, np.integer)):
            if not -self.n <= int(name) < self.n:
                raise ModelError(f"state index {name} out of range for {self.n} states.")
            return int(name)
        try:
            return self.state_names.index(str(name))
        except ValueError:
            raise ModelError(f"{name!r} is not a state; states are {list(self.state_names)[:10]}"
                             f"{' ...' if self.n > 10 else ''}.") from None

    @property
    def max_real_part(self) -> np.ndarray:
        """The largest real part of the eigenvalues at every point."""
        return np.nanmax(self.eigenvalues.real, axis=1)

    # ------------------------------------------------------------------ export
    def rows(self, include_states: bool | None = None) -> list[dict]:
        """One dict per point and per special point (inserted in branch order), for CSV.

        Parameters
        ----------
        include_states : bool, optional
            Include the states (default: when ``n <= 50``).

        Returns
        -------
        list of dict
            The rows.
        """
        inc = self.n <= 50 if include_states is None else include_states
        rows = []
        sp_by_index: dict[int, list] = {}
        for s in self.special_points:
            if s.type != "EP":
                sp_by_index.setdefault(s.index, []).append(s)
        ep = {s.index: s for s in self.special_points if s.type == "EP"}
        for i in range(len(self)):
            rows.append(self._row(ep[i].type if i in ep else "", self.values[i], self.states[i],
                                  bool(self.stable[i]), int(self.n_unstable[i]), float(self.max_real_part[i]),
                                  None, inc, i))
            for s in sp_by_index.get(i, []):
                ev = s.eigenvalues
                nun = int(np.sum(ev.real > self.diagnostics.get("stability_threshold", 0.0)))
                rows.append(self._row(s.type, s.value, s.state, nun == 0, nun,
                                      float(np.max(ev.real)) if ev.size else float("nan"), s.omega, inc, i))
        return rows

    def _row(self, label, value, x, stable, nun, maxre, omega, inc, i):
        r = {"label": label, "index": i, self.parameter: float(value), "stable": int(stable), "n_unstable": nun,
             "max_re": maxre, "omega": "" if omega is None else float(omega),
             "norm": float(np.sqrt(np.mean(np.asarray(x) ** 2)))}
        if inc:
            r.update({s: float(v) for s, v in zip(self.state_names, x)})
        return r

    def to_csv(self, path: str | Path | None = None, include_states: bool | None = None) -> str:
        """CSV of :meth:`rows` (written to ``path`` if given); returns the text.

        Parameters
        ----------
        path : str or pathlib.Path, optional
            File to write.
        include_states : bool, optional
            As :meth:`rows`.

        Returns
        -------
        str
            The CSV text.
        """
        rows = self.rows(include_states)
        buf = io.StringIO()
        w = csv.DictWriter(buf, fieldnames=list(rows[0].keys()), lineterminator="\n")
        w.writeheader()
        w.writerows(rows)
        text = buf.getvalue()
        if path is not None:
            Path(path).write_text(text)
        return text

    def to_dict(self, include_states: bool | None = None) -> dict:
        """JSON-ready dict: points, special points, interval, status, warnings (stable keys).

        Parameters
        ----------
        include_states : bool, optional
            As :meth:`rows`.

        Returns
        -------
        dict
            The document.
        """
        inc = self.n <= 50 if include_states is None else include_states
        pts = []
        for i in range(len(self)):
            ev = self.eigenvalues[i]
            ev = ev[np.isfinite(ev)]
            d = {"label": self.labels[i] if self.labels else "", self.parameter: float(self.values[i]),
                 "stable": bool(self.stable[i]), "n_unstable": int(self.n_unstable[i]),
                 "norm": float(np.sqrt(np.mean(self.states[i] ** 2))),
                 "eigenvalues": [[float(z.real), float(z.imag)] for z in ev]}
            if inc:
                d["state"] = {s: float(v) for s, v in zip(self.state_names, self.states[i])}
            pts.append(d)
        return {
            "kind": "equilibria",
            "model": self.model,
            "parameter": self.parameter,
            "states": list(self.state_names) if inc else len(self.state_names),
            "window": [float(self.window[0]), float(self.window[1])],
            "interval": [float(self.interval[0]), float(self.interval[1])],
            "start": int(self.start),
            "status": dict(self.status),
            "eigenvalues": self.eigenvalue_note,
            "points": pts,
            "special_points": [s.to_dict(self.state_names, inc) for s in self.special_points],
            "warnings": list(self.warnings),
            "convention": CONVENTION,
        }

    def to_json(self, path: str | Path | None = None, include_states: bool | None = None) -> str:
        """The :meth:`to_dict` document as JSON text, optionally written to ``path``.

        Parameters
        ----------
        path : str or pathlib.Path, optional
            File to write.
        include_states : bool, optional
            As :meth:`rows`.

        Returns
        -------
        str
            The JSON text.
        """
        text = json.dumps(self.to_dict(include_states), indent=1)
        if path is not None:
            Path(path).write_text(text + "\n")
        return text

    # ------------------------------------------------------------------ plot
    def plot(self, state: str | int | None = None, ax=None):
        """Bifurcation diagram: ``state`` against the parameter.

        Stable parts solid, unstable dashed; special points marked and labelled.

        Parameters
        ----------
        state : str or int, optional
            The state (default the first, or the RMS norm for n > 50).
        ax : matplotlib Axes, optional
            Draw into it instead of a new figure.

        Returns
        -------
        matplotlib.figure.Figure
            The figure (``show`` is never called).
        """
        plt = _pyplot()
        if ax is None:
            fig, ax = plt.subplots(figsize=(6, 4.5))
        else:
            fig = ax.figure
        if state is None:
            state = 0 if self.n <= 50 else "norm"
        if state == "norm":
            y = np.sqrt(np.mean(self.states ** 2, axis=1))
            ylabel = "rms(x)"
            ysp = lambda s: float(np.sqrt(np.mean(s.state ** 2)))  # noqa: E731
        else:
            j = self._state_index(state)
            y = self.states[:, j]
            ylabel = self.state_names[j]
            ysp = lambda s: float(s.state[j])  # noqa: E731
        p = self.values
        st = self.stable
        style = {True: dict(color="C0", ls="-", lw=1.8), False: dict(color="C3", ls="--", lw=1.4)}
        between = {s.index: s for s in self.special_points if s.type in ("LP", "H", "BT", "ZH")}
        start = 0
        for i in range(1, len(p) + 1):
            if i == len(p) or st[i] != st[start]:
                ax.plot(p[start:i], y[start:i], **style[bool(st[start])])
                if i < len(p):
                    s = between.get(i - 1)
                    mid = (ysp(s), s.value) if s is not None else (0.5 * (y[i - 1] + y[i]), 0.5 * (p[i - 1] + p[i]))
                    ax.plot([p[i - 1], mid[1]], [y[i - 1], mid[0]], **style[bool(st[i - 1])])
                    ax.plot([mid[1], p[i]], [mid[0], y[i]], **style[bool(st[i])])
                start = i
        markers = {"LP": "o", "H": "s", "BT": "D", "ZH": "^", "BP": "x", "EP": "|"}
        for s in self.special_points:
            if s.type == "EP":
                continue
            ax.plot([s.value], [ysp(s)], markers[s.type], color="k", ms=6, mfc="none" if s.type == "LP" else "k")
            ax.annotate(s.type, (s.value, ysp(s)), textcoords="offset points", xytext=(5, 5))
        ax.plot([], [], **style[True], label="stable")
        ax.plot([], [], **style[False], label="unstable")
        ax.legend(loc="best", fontsize="small")
        ax.set_xlabel(self.parameter)
        ax.set_ylabel(ylabel)
        ax.set_title(f"{self.model}: equilibria along {self.parameter}")
        return fig

    # ------------------------------------------------------------------ text
    def __str__(self) -> str:
        lines = [f"equilibrium branch of {self.model} in {self.parameter}: {len(self)} points, covered "
                 f"[{self.interval[0]:.10g}, {self.interval[1]:.10g}] of the window "
                 f"[{self.window[0]:.10g}, {self.window[1]:.10g}] (backward: {self.status['backward']}, "
                 f"forward: {self.status['forward']})"]
        for s in self.special_points:
            if s.type != "EP":
                lines.append(f"  {s}")
        for w in self.warnings:
            lines.append(f"  warning: {w}")
        return "\n".join(lines)

    def __repr__(self) -> str:
        kinds = ", ".join(f"{s.type} {s.value:.6g}" for s in self.special_points if s.type != "EP")
        return (f"EquilibriumBranch({self.model}, {self.parameter} in [{self.interval[0]:.6g}, {self.interval[1]:.6g}], "
                f"{len(self)} points; {kinds or 'no special points'})")

    def _summary(self) -> dict:
        out = {"model": str(self.model), "parameter": self.parameter, f"{self.parameter} from": self.interval[0],
               f"{self.parameter} to": self.interval[1], "points": len(self), "status": getattr(self, "status", None)}
        for i, s in enumerate([s for s in self.special_points if s.type != "EP"][:8]):
            out[f"{s.type} {i + 1}"] = float(s.value)
        return out


# ====================================================================== locators
def _null_vectors(be, A, rng):
    """Approximate right/left null vectors of a (nearly) singular A from one bordered solve."""
    n = be.n
    b = rng.standard_normal(n)
    c = rng.standard_normal(n)
    K = _Factor(_bmat(A, b, c[None, :], 0.0, be.sparse), be.sparse)
    e = np.zeros(n + 1)
    e[n] = 1.0
    v = K.solve(e)[:n].real
    w = K.solve(e, adjoint=True)[:n].real
    return v / np.linalg.norm(v), w / np.linalg.norm(w)


def _newton_done(hist, size) -> bool:
    """Newton has converged: the update is at round-off (1e-14 relative), or it has stopped
    shrinking at a level below 1e-10 relative (the floor set by the round-off of f)."""
    h = hist[-1]
    if h <= 1e-14 * size:
        return True
    return len(hist) >= 2 and h <= 1e-10 * size and h >= 0.2 * hist[-2]


def _locate_fold(be, x0, p0, fp_scale=0.0, maxiter=30):
    """Newton on the minimally augmented fold system (Govaerts 2000, Sec. 4.3): returns dict or None."""
    n = be.n
    rng = np.random.default_rng(12345)
    x, p = np.array(x0, float), float(p0)
    try:
        v, w = _null_vectors(be, be.fx(x, p), rng)
    except np.linalg.LinAlgError:
        return None
    b, c = w.copy(), v.copy()
    e = np.zeros(n + 1)
    e[n] = 1.0
    hist = []
    for it in range(1, maxiter + 1):
        A = be.fx(x, p)
        try:
            K = _Factor(_bmat(A, b, c[None, :], 0.0, be.sparse), be.sparse)
        except np.linalg.LinAlgError:
            return None
        sol = K.solve(e).real
        adj = K.solve(e, adjoint=True).real
        v, g = sol[:n], sol[n]
        w = adj[:n]
        F = be.f(x, p)
        R = np.append(F, g)
        if not np.all(np.isfinite(R)):
            return None
        gx = -np.asarray(be.fxx_v(x, p, v).T @ w).reshape(n)
        gp = -float(w @ be.fxp_v(x, p, v))
        fp = be.fp(x, p)
        J = _bmat(A, fp, gx[None, :], gp, be.sparse)
        try:
            dz = _Factor(J, be.sparse).solve(-R).real
        except np.linalg.LinAlgError:
            return None
        x, p = x + dz[:n], p + dz[n]
        hist.append(float(np.abs(dz).max()))
        if _newton_done(hist, 1 + max(np.abs(x).max(), abs(p))):
            break
        if it > 6 and hist[-1] > hist[-2] > hist[-3]:
            break
    if not _newton_done(hist, 1 + max(np.abs(x).max(), abs(p))) and min(hist) > 1e-10 * (1 + np.abs(x).max()):
        return None
    A = be.fx(x, p)
    K = _Factor(_bmat(A, b, c[None, :], 0.0, be.sparse), be.sparse)
    sol, adj = K.solve(e).real, K.solve(e, adjoint=True).real
    v, g, w = sol[:n], sol[n], adj[:n]
    F = be.f(x, p)
    fp = be.fp(x, p)
    nv, nw = np.linalg.norm(v), np.linalg.norm(w)
    # w.f_p relative to the size of f_p on the branch nearby: at a branch point of a symmetric
    # branch (a pitchfork) f_p itself vanishes, so |f_p| at the point would make it 0/0
    fscale = max(np.linalg.norm(fp), fp_scale, 1e-300)
    return dict(x=x, p=p, residual=float(max(np.abs(F).max(), abs(g))), iterations=it,
                psi_BT=float(w @ v / (nv * nw)), transversality=float(w @ fp / (nw * fscale)),
                v=v / nv, w=w / nw)


def _locate_hopf_sparse(be, x0, p0, omega0, settings, maxiter=30):
    """Newton on the minimally augmented Hopf system (Govaerts 2000, Sec. 4.4) for a sparse model.

    Unknowns ``(x, p, omega)``; equations ``f(x, p) = 0``, ``Re g = Im g = 0`` with
    ``[[A - i omega I, b], [c^H, 0]] [v; g] = [0; 1]`` and its adjoint
    ``[[A^T + i omega I, c], [b^H, 0]] [w; h] = [0; 1]``, so that ``g_z = -w^H (A - i omega I)_z v``:
    ``g_x = -(D^2 f(v, .))^T conj(w)``, ``g_p = -w^H A_p v``, ``g_omega = i w^H v``.
    ``c`` is the right eigenvector near ``i omega0``, ``b`` the left one (both from shift-invert
    ARPACK), which keeps the bordered matrix well conditioned.
    """
    n = be.n
    x, p, om = np.array(x0, float), float(p0), float(omega0)
    A = be.fx(x, p)
    try:
        lam, V = _sparse_eigs(A, (1j * om,), 1, 1e-10, vectors=True)
        c = V[:, 0]
        om = float(abs(lam[0].imag)) if abs(lam[0].imag) > 0 else om
        if lam[0].imag < 0:
            c = c.conj()
        # left null vector of A - i om I: (A^T + i om I) b = 0, an eigenvector of A^T at -i om
        lamL, W = _sparse_eigs(sps.csc_matrix(A.T), (-1j * om,), 1, 1e-10, vectors=True)
        b = W[:, 0] if lamL[0].imag < 0 else W[:, 0].conj()
    except (ConvergenceError, RuntimeError, ValueError, np.linalg.LinAlgError):
        return None
    c = c / np.linalg.norm(c)
    b = b / np.linalg.norm(b)
    I = sps.identity(n, dtype=complex, format="csc")
    e = np.zeros(n + 1, dtype=complex)
    e[n] = 1.0

    def bordered(x, p, om):
        M = (be.fx(x, p).astype(complex) - 1j * om * I).tocsc()
        K = _Factor(_bmat(M, b, c.conj()[None, :], 0.0, True), True)
        sol, adj = K.solve(e), K.solve(e, adjoint=True)
        return sol[:n], sol[n], adj[:n]

    hist = []
    converged = False
    for it in range(1, maxiter + 1):
        try:
            v, g, w = bordered(x, p, om)
        except np.linalg.LinAlgError:
            return None
        F = be.f(x, p)
        R = np.concatenate([F, [g.real, g.imag]])
        if not np.all(np.isfinite(R)):
            return None
        gx = -np.asarray(be.fxx_v(x, p, v).T @ w.conj()).reshape(n)
        gp = -complex(np.vdot(w, be.fxp_v(x, p, v)))
        gom = 1j * complex(np.vdot(w, v))
        fp = be.fp(x, p)
        J = _bmat(be.fx(x, p), np.column_stack([fp, np.zeros(n)]), np.vstack([gx.real, gx.imag]),
                  np.array([[gp.real, gom.real], [gp.imag, gom.imag]]), True)
        try:
            dz = _Factor(J, True).solve(-R).real
        except np.linalg.LinAlgError:
            return None
        if not np.all(np.isfinite(dz)):
            return None
        x, p, om = x + dz[:n], p + dz[n], om + dz[n + 1]
        hist.append(float(np.abs(dz).max()))
        if it == 1:  # re-border with the current null vectors (same zero set, better conditioned)
            c = v / np.linalg.norm(v)
            b = w / np.linalg.norm(w)
        if _newton_done(hist, 1 + max(np.abs(x).max(), abs(p), abs(om))):
            converged = True
            break
        if it > 6 and hist[-1] > hist[-2] > hist[-3]:
            break
    if not converged and min(hist) > 1e-10 * (1 + np.abs(x).max()):
        return None
    v, g, w = bordered(x, p, om)
    F = be.f(x, p)
    if om < 0:
        om = -om
    return dict(x=x, p=p, omega=om, residual=float(max(np.abs(F).max(), abs(g))), iterations=it,
                q=v / np.linalg.norm(v))


def _codim2_at_fold(ev, scale):
    """psi_ZH at a fold: smallest |Re lambda| / |lambda| over the complex eigenvalues (inf if none)."""
    cx = ev[np.abs(ev.imag) > 1e-6 * scale]
    return float(np.min(np.abs(cx.real) / np.abs(cx))) if cx.size else float("inf")


def _codim2_at_hopf(ev, omega, scale):
    """psi_ZH at a Hopf point: smallest |lambda| / scale over the eigenvalues other than +-i omega."""
    others = ev.copy()
    for target in (1j * omega, -1j * omega):
        if others.size:
            others = np.delete(others, int(np.argmin(np.abs(others - target))))
    return float(np.min(np.abs(others)) / scale) if others.size else float("inf")


# ====================================================================== driver
def _setup(model, parameter, bracket, parameter_values, guess):
    if isinstance(model, NumericModel):
        names = list(model.parameters)
        if parameter is None:
            raise ModelError(f"give the continuation parameter (one of {names}).")
        parameter = getattr(parameter, "name", parameter)
        if parameter not in names:
            raise ParameterError(f"{parameter!r} is not a parameter of {model.name!r}; parameters are {names}.")
        pvec = model.parameter_vector(parameter_values)
        idx = names.index(parameter)
        be = _SparseBackend(model, idx, pvec)
        if guess is None:
            x0 = np.zeros(model.n)
        elif isinstance(guess, Mapping):
            raise ModelError("for a NumericModel give the equilibrium guess as an array of n values.")
        else:
            x0 = np.asarray(guess, dtype=float).reshape(-1)
            if x0.size != model.n:
                raise ModelError(f"the equilibrium guess has {x0.size} entries, the model has {model.n} states.")
        if bracket is None:
            raise ModelError("give the parameter window (lo, hi) to continue in.")
    elif isinstance(model, System):
        parameter = _resolve_parameter(model, parameter)
        if not model.is_autonomous:
            raise ModelError("the model is forced (depends on t); equilibria need an autonomous model.")
        idx = _index(model, parameter)
        pvec = parameter_vector(model, parameter_values)
        be = _DenseBackend(model, idx, pvec)
        x0 = _initial_state(model, guess)
        if bracket is None:
            if model.hopf is None or model.hopf.bracket is None:
                raise ModelError("give the parameter window (lo, hi) to continue in (or a hopf bracket in the model).")
            bracket = model.hopf.bracket
    else:
        raise ModelError(f"model must be a normalform.System or a NumericModel, got {type(model).__name__}.")
    try:
        lo, hi = (float(b) for b in bracket)
    except (TypeError, ValueError):
        raise OptionError(f"the window must be two numbers (lo, hi), got {bracket!r}.") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        raise OptionError(f"the window must satisfy lo < hi (finite), got ({lo}, {hi}).")
    if not np.all(np.isfinite(x0)):
        raise ModelError("the equilibrium guess must be finite.")
    return be, parameter, idx, lo, hi, x0


def _progress_fn(progress):
    """The runner's ``say(message)``: one :class:`~normalform.progress.ProgressEvent` per message (None: silent)."""
    reporter = progress_reporter(progress)
    if reporter is None:
        return None
    count = iter(range(1 << 62))
    return lambda msg: report_progress(reporter, "equilibria", next(count), None, msg)


def continue_equilibria(
    model: System | NumericModel,
    parameter: str | None = None,
    window: Sequence[float] | None = None,
    *,
    start: float | None = None,
    guess: Any = None,
    parameter_values: Mapping[str, Any] | None = None,
    settings: EquilibriumSettings | None = None,
    progress: Progress = None,
    locate: bool = True,
    **options,
) -> EquilibriumBranch:
    """Continue the equilibrium through ``start`` in ``parameter`` both ways across ``window``.

    Pseudo-arclength continuation (module docstring) from the equilibrium found by damped
    Newton at ``start`` (default: the parameter's value in ``parameter_values`` / the model's
    default, or the window end nearest it), with folds (LP), Hopf points (H), Bogdanov-Takens
    (BT), zero-Hopf (ZH) and branch points (BP) detected by test functions and located by
    Newton on their defining systems (Kuznetsov 2004, Sec. 10.2; Govaerts 2000, Ch. 4).

    Parameters
    ----------
    model : System or NumericModel
        The model.
    parameter : str, optional
        The continuation parameter (default the System's ``[hopf]`` parameter).
    window : (lo, hi), optional
        The parameter window (default the System's ``[hopf]`` bracket).
    start : float, optional
        Where to start (clipped into the window).
    guess : mapping or array, optional
        Equilibrium guess at ``start`` (default the model's ``hopf.equilibrium`` or the origin).
    parameter_values : mapping, optional
        Other parameter values (and the start value of ``parameter``, if ``start`` is not given).
    settings : EquilibriumSettings, optional
        Numerical settings (default ``EquilibriumSettings()``).
    progress : bool or callable, optional
        True (a bar, or one line per point on stderr) or a callable receiving
        :class:`normalform.progress.ProgressEvent` objects.
    locate : bool, default True
        Locate the special points by Newton; otherwise only detect them.
    **options
        Fields of :class:`EquilibriumSettings`, as a shortcut (e.g. ``max_steps=200``).

    Returns
    -------
    EquilibriumBranch
        Never raises when the equilibrium is lost or the branch folds: ``status`` and
        ``warnings`` say where and why.

    Raises
    ------
    ConvergenceError
        No equilibrium near the guess at the start.
    ModelError, ParameterError
        Bad input (window, parameter, guess, settings).

    Examples
    --------
    >>> import normalform as nf
    >>> m = nf.System.from_equations(["x", "y"], ["y", "b1 + x**2 - x*y"], {"b1": -1})
    >>> br = nf.continue_equilibria(m, "b1", (-1, 0.5), guess={"x": -1})
    >>> [s.type for s in br.special_points if s.type != "EP"]
    ['BT']
    """
    if settings is None:
        settings = EquilibriumSettings(**options)
    elif options:
        raise OptionError(f"give either settings= or the options {sorted(options)}, not both.")
    be, parameter, idx, lo, hi, x0 = _setup(model, parameter, window, parameter_values, guess)
    if start is None:
        start = be.pvec[idx]
    try:
        start = float(start)
    except (TypeError, ValueError):
        raise OptionError(f"start must be a number, got {start!r}.") from None
    if not math.isfinite(start):
        raise OptionError(f"the start value of {parameter!r} is not finite ({start}); pass start= or a value.")
    p0 = min(max(start, lo), hi)
    return _continue(be, parameter, lo, hi, x0, p0, settings, _progress_fn(progress), locate)


def _continue(be, parameter, lo, hi, x0, p0, settings, progress, locate, find_hopf=True) -> EquilibriumBranch:
    """Newton at the start, continuation both ways, then :func:`_analyse`."""
    t_start = time.perf_counter()
    runner = _Runner(be, settings, lo, hi, progress, parameter)
    try:
        x0, _ = runner.newton_fixed(x0, p0)
    except ConvergenceError as exc:
        raise ConvergenceError(
            f"no equilibrium found near the guess at {parameter} = {p0:.10g} ({exc}); give an equilibrium guess "
            "(guess=..., or [hopf] equilibrium in the model file).") from None
    if progress:
        progress(f"equilibrium continuation of {be.name} in {parameter} from {p0:.10g} over [{lo:.10g}, {hi:.10g}]")
    back, st_b, msg_b = runner.run(x0, p0, -1)
    if progress:
        progress(f"  backward: {msg_b} ({len(back) - 1} points)")
    fwd, st_f, msg_f = runner.run(x0, p0, +1)
    if progress:
        progress(f"  forward: {msg_f} ({len(fwd) - 1} points)")
    for q in back:  # the combined branch runs backward end -> forward end
        q.t = -q.t
        q.det_sign = -q.det_sign  # det [[A, f_p], [t^T]] is linear in t
    pts = back[::-1] + fwd[1:]
    return _analyse(be, parameter, lo, hi, pts, len(back) - 1, (st_b, msg_b), (st_f, msg_f), settings, locate,
                    runner.n_factor, t_start, progress, find_hopf, time.perf_counter() - t_start - runner.t_eig,
                    runner.t_eig)


def _analyse(be, parameter, lo, hi, pts, istart, back, fwd, settings, locate, n_factor, t_start, progress=None,
             find_hopf=True, t_cont=0.0, t_eig_run=0.0) -> EquilibriumBranch:
    """Eigenvalues, stability and special points of a computed list of branch points."""
    system = None if be.sparse else be.system
    (st_b, msg_b), (st_f, msg_f) = back, fwd
    K = len(pts)
    if progress:
        progress(f"  eigenvalues at {K} points")
    t0 = time.perf_counter()
    eig_list = [q.eigenvalues if q.eigenvalues is not None else be.eigenvalues(be.fx(q.x, q.p), settings)
                for q in pts]
    t_eig = time.perf_counter() - t0
    m = max(ev.size for ev in eig_list)
    eigs = np.full((K, m), np.nan + 1j * np.nan, dtype=complex)
    for i, ev in enumerate(eig_list):
        eigs[i, :ev.size] = ev
    finite = eigs[np.isfinite(eigs)]
    scale = max(1.0, float(np.abs(finite).max())) if finite.size else 1.0
    thr = settings.stability_tol * scale
    tol = 1e-9 * scale  # the threshold of the Hopf classification (as in linear.hopf_points)
    n_unstable = np.array([int(np.sum(ev.real > thr)) for ev in eig_list])
    values = np.array([q.p for q in pts])
    states = np.array([q.x for q in pts])
    tp = np.array([q.t[-1] for q in pts])
    warns: list[str] = []

    def pvals(p):
        return be.parameter_values(p)

    def eig_at(x, p):
        return be.eigenvalues(be.fx(x, p), settings)

    # ---- folds: t_p changes sign
    folds = []
    for i in range(K - 1):
        if not tp[i] * tp[i + 1] < 0:
            continue
        th = tp[i] / (tp[i] - tp[i + 1])  # where t_p = 0 on the secant
        xs = (1 - th) * states[i] + th * states[i + 1]
        ps = (1 - th) * values[i] + th * values[i + 1]
        fp_scale = max(np.linalg.norm(be.fp(states[i], values[i])), np.linalg.norm(be.fp(states[i + 1], values[i + 1])))
        loc = _locate_fold(be, xs, ps, fp_scale) if locate else None
        if loc is None:
            j = i if abs(tp[i]) <= abs(tp[i + 1]) else i + 1
            note = "detected, not located" + (" (Newton on the fold system failed)" if locate else "")
            folds.append(SpecialEquilibrium("LP", i, parameter, float(values[j]), _freeze(states[j]),
                                            _freeze(eig_list[j]), parameter_values=pvals(values[j]), note=note))
            if locate:
                warns.append(f"a fold (LP) between {parameter} = {values[i]:.10g} and {values[i + 1]:.10g} could not "
                             "be located by Newton; the nearer branch point is reported.")
            continue
        ev = eig_at(loc["x"], loc["p"])
        psi_zh = _codim2_at_fold(ev, scale)
        tf = {"psi_BT": loc["psi_BT"], "psi_ZH": psi_zh, "transversality": loc["transversality"],
              "newton_iterations": float(loc["iterations"])}
        typ, note, omega = "LP", "", None
        if abs(loc["transversality"]) <= _CODIM2_TOL:
            typ, note = "BP", "f_p lies in the range of A (w.f_p = 0): a branch point, not a fold"
        elif abs(loc["psi_BT"]) <= _CODIM2_TOL:
            typ, note = "BT", "double zero eigenvalue (w.v = 0 at the fold)"
        elif psi_zh <= _CODIM2_TOL:
            cx = ev[np.abs(ev.imag) > 1e-6 * scale]
            typ, note = "ZH", "a pair +-i omega on the imaginary axis at the fold"
            omega = float(abs(cx[np.argmin(np.abs(cx.real))].imag))
        folds.append(SpecialEquilibrium(typ, i, parameter, float(loc["p"]), _freeze(loc["x"]), _freeze(ev),
                                        omega=omega, residual=loc["residual"], test_functions=tf,
                                        parameter_values=pvals(loc["p"]), note=note))
    # ---- branch points: sign of det [[A, f_p], [t^T]] changes (not at a fold)
    bps = []
    for i in range(K - 1):
        if pts[i].det_sign * pts[i + 1].det_sign < 0 and not tp[i] * tp[i + 1] < 0:
            p = 0.5 * (values[i] + values[i + 1])
            bps.append(SpecialEquilibrium("BP", i, parameter, float(p), _freeze(0.5 * (states[i] + states[i + 1])),
                                          _freeze(eig_list[i]), parameter_values=pvals(p),
                                          note="detected by the sign of det [[A, f_p], [t^T]], not located"))
            warns.append(f"a branch point (BP) lies between {parameter} = {values[i]:.10g} and {values[i + 1]:.10g}: "
                         "another branch of equilibria crosses here; the continuation followed one of them.")
    # ---- Hopf points: a complex pair changes half-plane between consecutive points
    hopfs: list[SpecialEquilibrium] = []

    def locate_hopf(i, pa, pb, xa, xb, ea, eb, kind):
        seed = _simple_seed(pa, pb, xa, xb, ea, eb, tol)
        if not locate:
            return dict(x=seed[1], p=seed[0], omega=seed[2], note="detected, not located")
        if system is not None:
            try:
                if kind == "simple":
                    h = _refine_simple(system, parameter, *seed, parameter_values=pvals(seed[0]))
                else:
                    h = _refine_defective(system, parameter, pa, pb, xa, xb, parameter_values=pvals(pa), tol=tol)
            except (NotAHopfPointError, ConvergenceError) as exc:
                warns.append(f"a Hopf crossing between {parameter} = {pa:.10g} and {pb:.10g} could not be refined "
                             f"({exc}).")
                return None
            d = h.diagnostics
            return dict(x=np.asarray(h.equilibrium), p=h.value, omega=h.omega, hopf=h, eigenvalues=h.eigenvalues,
                        residual=d.get("defining_system_residual", np.nan), kind=kind,
                        iterations=d.get("newton_iterations", d.get("gauss_newton_iterations", np.nan)),
                        transversality=h.transversality,
                        note="" if kind == "simple" else "non-semi-simple (defective) pair")
        info = _locate_hopf_sparse(be, seed[1], seed[0], seed[2], settings)
        if info is None:
            warns.append(f"a Hopf crossing between {parameter} = {pa:.10g} and {pb:.10g} could not be located by "
                         "Newton on the minimally augmented system.")
        return info

    def add_hopf(i, info):
        x, p, om = info["x"], info["p"], info["omega"]
        for o in hopfs:
            if (abs(p - o.value) <= 1e-9 * (1 + abs(p)) and abs(om - o.omega) <= 1e-9 * (1 + om)
                    and np.abs(x - o.state).max() <= 1e-7 * (1 + np.abs(x).max())):
                return
        ev = info.get("eigenvalues")
        if ev is None:
            ev = eig_at(x, p)
        psi = _codim2_at_hopf(ev, om, scale) if info.get("kind", "simple") == "simple" else float("inf")
        typ, note = "H", info.get("note", "")
        if psi <= _CODIM2_TOL:
            typ, note = "ZH", "a zero eigenvalue at the Hopf point"
        tf = {"psi_ZH": psi, "newton_iterations": float(info.get("iterations", np.nan))}
        if info.get("transversality") is not None:
            tf["transversality"] = float(info["transversality"])
        hopfs.append(SpecialEquilibrium(typ, i, parameter, float(p), _freeze(x), _freeze(ev), omega=float(om),
                                        residual=float(info.get("residual", np.nan)), test_functions=tf,
                                        parameter_values=pvals(p), hopf=info.get("hopf"), note=note))

    for i in range(K - 1 if find_hopf else 0):
        kind = _classify(eig_list[i], eig_list[i + 1], tol)
        if kind is not None:
            info = locate_hopf(i, values[i], values[i + 1], states[i], states[i + 1], eig_list[i], eig_list[i + 1], kind)
            if info is not None:
                add_hopf(i, info)
    # a pair exactly on the axis at an end of the branch (a Hopf point at a window end)
    # (a pair that stays on the axis at the neighbouring point, as in a conservative model, is not a crossing)
    for i in sorted({0, K - 1}) if find_hopf else ():
        up = _upper(eig_list[i], tol)
        axis = up[np.abs(up.real) <= tol]
        if K > 1 and axis.size:
            nb = _upper(eig_list[1 if i == 0 else K - 2], tol)
            axis = [z for z in axis if nb.size and abs(nb[np.argmin(np.abs(nb - z))].real) > tol]
        if len(axis):
            info = locate_hopf(i, values[i], values[i], states[i], states[i], eig_list[i], eig_list[i], "simple")
            if info is not None:
                add_hopf(i, info)
    # ---- a fold and a Hopf point at the same place are one codimension-two point
    special = []
    for h in hopfs:
        twin = [f for f in folds if abs(f.value - h.value) <= 1e-8 * (1 + abs(h.value))
                and np.abs(f.state - h.state).max() <= 1e-6 * (1 + np.abs(h.state).max())]
        if twin:
            f = twin[0]
            folds.remove(f)
            tf = {**f.test_functions, **{f"hopf_{k}": v for k, v in h.test_functions.items()}}
            h = SpecialEquilibrium("BT" if f.type == "BT" else "ZH", h.index, parameter, h.value, h.state,
                                   h.eigenvalues, omega=h.omega, residual=float(np.nanmax([h.residual, f.residual])),
                                   test_functions=tf, parameter_values=h.parameter_values, hopf=h.hopf,
                                   note=f"the fold ({f.type}) and the Hopf point coincide")
        special.append(h)
    # a zero-Hopf point found as a fold is also a Hopf point: refine it as one (System)
    if system is not None and locate and find_hopf:
        for k, f in enumerate(folds):
            if f.type == "ZH" and f.hopf is None:
                try:
                    h = _refine_simple(system, parameter, f.value, np.asarray(f.state), f.omega,
                                       parameter_values=pvals(f.value))
                except np.linalg.LinAlgError:
                    warns.append(f"the zero-Hopf point at {parameter} = {f.value:.10g} is not a simple Hopf point "
                                 f"in {parameter}: the branch folds there, so d(Re lambda)/d{parameter} is undefined.")
                    continue
                except (NotAHopfPointError, ConvergenceError) as exc:
                    warns.append(f"the zero-Hopf point at {parameter} = {f.value:.10g} could not be refined as a "
                                 f"Hopf point ({exc}).")
                    continue
                folds[k] = SpecialEquilibrium("ZH", f.index, parameter, f.value, f.state, f.eigenvalues,
                                              omega=h.omega, residual=f.residual,
                                              test_functions={**f.test_functions, "hopf_value": h.value},
                                              parameter_values=f.parameter_values, hopf=h, note=f.note)
    special = sorted(folds + bps + special, key=lambda s: (s.index, s.value))
    # ---- end points
    ends = [SpecialEquilibrium("EP", 0, parameter, float(values[0]), _freeze(states[0]), _freeze(eig_list[0]),
                               parameter_values=pvals(values[0]), note=f"backward: {msg_b}")]
    if K > 1:
        ends.append(SpecialEquilibrium("EP", K - 1, parameter, float(values[-1]), _freeze(states[-1]),
                                       _freeze(eig_list[-1]), parameter_values=pvals(values[-1]),
                                       note=f"forward: {msg_f}"))
    special = [ends[0]] + special + ends[1:]
    # ---- warnings: folds, losses
    located = [s.value for s in special if np.isfinite(s.residual)]
    interval = (float(min(values.min(), *located)) if located else float(values.min()),
                float(max(values.max(), *located)) if located else float(values.max()))
    for s in special:
        if s.type == "BP" and np.isfinite(s.residual):
            warns.append(f"a branch point (BP) at {parameter} = {s.value:.10g}: another branch of equilibria crosses "
                         "here (w.f_p = 0); the continuation followed one of them.")
        if s.type in ("LP", "BT") or (s.type == "ZH" and "psi_BT" in s.test_functions):
            warns.append(f"the equilibrium branch folds at {parameter} = {s.value:.10g} ({s.type}); it was followed "
                         f"through the fold (covered {parameter} in [{interval[0]:.10g}, {interval[1]:.10g}]).")
    for st, msg in ((st_b, msg_b), (st_f, msg_f)):
        if st in ("lost", "max_steps"):
            warns.append(f"{msg}; special points are reported for {parameter} in [{interval[0]:.10g}, "
                         f"{interval[1]:.10g}] only.")
    labels = [""] * K
    labels[0] = labels[-1] = "EP"
    diag = {
        "newton_iterations": _freeze([q.iterations for q in pts]),
        "residual": _freeze([q.residual for q in pts]),
        "step": _freeze([q.ds for q in pts]),
        "factorisations": n_factor,
        "stability_threshold": thr,
        "hopf_threshold": tol,
        "time": time.perf_counter() - t_start,
        "time_continuation": t_cont,
        "time_eigenvalues": t_eig + t_eig_run,
        "time_special_points": time.perf_counter() - t0 - t_eig,
        "messages": {"backward": msg_b, "forward": msg_f},
    }
    note = ("all eigenvalues (dense)" if not be.sparse else
            f"the {settings.nev} eigenvalues nearest each shift {[complex(z) for z in settings.shifts]} "
            "(shift-invert ARPACK); stability is judged from these")
    return EquilibriumBranch(
        model=be.name, parameter=parameter, state_names=be.state_names, values=_freeze(values),
        states=_freeze(states), eigenvalues=_freeze(eigs), n_unstable=_freeze(n_unstable),
        stable=_freeze(n_unstable == 0), tangent_p=_freeze(tp), special_points=tuple(special),
        window=(lo, hi), interval=interval, start=istart,
        status=types.MappingProxyType({"backward": st_b, "forward": st_f}),
        warnings=tuple(dict.fromkeys(warns)), eigenvalue_note=note, diagnostics=types.MappingProxyType(diag),
        labels=tuple(labels),
    )


# ====================================================================== used by normalform.equilibria
def _trivial_points(be, lo, hi, samples):
    """The branch x = 0 of a model whose origin is an equilibrium for every parameter value."""
    n = be.n
    vals = np.linspace(lo, hi, samples)
    t = np.zeros(n + 1)
    t[-1] = 1.0
    pts = []
    for v in vals:
        A = be.fx(np.zeros(n), v)
        try:
            sign = _Factor(A, be.sparse).det_sign()
        except np.linalg.LinAlgError:
            sign = 0
        pts.append(_Point(np.zeros(n), float(v), t.copy(), 0, 0.0, sign, 0.0))
    pts[0].label = pts[-1].label = "EP"
    return pts


def _system_branch(system, parameter, lo, hi, parameter_values, guess, samples, progress=None):
    """The equilibrium branch of a System over [lo, hi] for the Hopf search.

    The origin branch (``f(0, p) = 0`` for all ``p``, no guess given) is sampled on ``samples``
    equispaced values as before; any other branch is continued from the model's value of the
    parameter (or the bracket end nearest it) both ways, with at most ``(hi - lo) / (samples - 1)``
    between consecutive parameter values (the resolution of the eigenvalue test).
    """
    idx = _index(system, parameter)
    pvec = parameter_vector(system, parameter_values)
    be = _DenseBackend(system, idx, pvec)
    settings = EquilibriumSettings(max_parameter_step=(hi - lo) / max(samples - 1, 1))
    origin = guess is None and (system.hopf is None or system.hopf.equilibrium is None) and \
        system.origin_is_equilibrium
    if origin:
        pts = _trivial_points(be, lo, hi, samples)
        done = ("window_end", f"reached the window end {lo:.10g}"), ("window_end", f"reached the window end {hi:.10g}")
        return _analyse(be, parameter, lo, hi, pts, 0, done[0], done[1], settings, True, 0, time.perf_counter())
    p0 = min(max(float(pvec[idx]), lo), hi)
    return _continue(be, parameter, lo, hi, _initial_state(system, guess), p0, settings, _progress_fn(progress),
                     True)


def _hopf_search(system, parameter, lo, hi, parameter_values, guess, samples):
    """Hopf points of the equilibrium branch over [lo, hi] (for :func:`normalform.equilibria.hopf_points`).

    Returns ``(points, branch)``: the refined HopfPoint / DefectiveHopfPoint objects in increasing
    parameter order, and the EquilibriumBranch they were found on.  Folds and a lost equilibrium
    are reported as :class:`~normalform.errors.EquilibriumWarning`.
    """
    branch = _system_branch(system, parameter, lo, hi, parameter_values, guess, samples)
    for w in branch.warnings:
        warnings.warn(w, EquilibriumWarning, stacklevel=3)
    pts = sorted((s.hopf for s in branch.hopf_points if s.hopf is not None), key=lambda h: h.value)
    return pts, branch


def _loci_states(system, parameter, values, parameter_values, guess):
    """Equilibria at the given parameter values, following the branch (for eigenvalue_loci).

    The branch is continued over ``[min(values), max(values)]`` from the model's value of the
    parameter (or the value nearest it); each requested value is then solved by Newton from the
    branch interpolated there.  A fold or a lost equilibrium inside the range is an error that
    names where (a value then has several equilibria, or none on this branch).
    """
    values = np.asarray(values, dtype=float)
    n = system.n
    origin = guess is None and (system.hopf is None or system.hopf.equilibrium is None) and \
        system.origin_is_equilibrium
    if origin:
        return np.zeros((values.size, n))
    idx = _index(system, parameter)
    pvec = parameter_vector(system, parameter_values)
    be = _DenseBackend(system, idx, pvec)
    lo, hi = float(values.min()), float(values.max())
    runner = _Runner(be, EquilibriumSettings(), lo, hi, None, parameter)
    p0 = min(max(float(pvec[idx]), lo), hi)
    if lo == hi:
        x, _ = runner.newton_fixed(_initial_state(system, guess), lo)
        return np.tile(x, (values.size, 1))
    branch = _continue(be, parameter, lo, hi, _initial_state(system, guess), p0,
                       EquilibriumSettings(max_parameter_step=(hi - lo) / 20), None, True, find_hopf=False)
    folds = [s for s in branch.special_points if s.type in ("LP", "BT", "BP") or
             (s.type == "ZH" and "psi_BT" in s.test_functions)]
    if folds:
        raise ConvergenceError(
            f"the equilibrium branch folds at {parameter} = {folds[0].value:.10g} ({folds[0].type}) inside the "
            f"requested values [{lo:.10g}, {hi:.10g}], so a value there has several equilibria; keep the values on "
            "one side of it, or use normalform.continue_equilibria to follow the branch through the fold.")
    bv, bx = branch.values, branch.states
    if branch.interval[0] > lo or branch.interval[1] < hi:
        raise ConvergenceError(
            f"lost the equilibrium: the branch covers {parameter} in [{branch.interval[0]:.10g}, "
            f"{branch.interval[1]:.10g}] only ({'; '.join(branch.warnings)}); narrow the values or give an "
            "equilibrium guess.")
    order = np.argsort(bv)
    bv, bx = bv[order], bx[order]
    out = np.empty((values.size, n))
    for m, v in enumerate(values):
        j = int(np.clip(np.searchsorted(bv, v), 1, bv.size - 1))
        th = 0.0 if bv[j] == bv[j - 1] else (v - bv[j - 1]) / (bv[j] - bv[j - 1])
        out[m], _ = runner.newton_fixed((1 - th) * bx[j - 1] + th * bx[j], float(v))
    return out
