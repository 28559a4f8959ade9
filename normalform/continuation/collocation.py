"""Orthogonal collocation of periodic orbits (the AUTO / COCO discretisation).

A periodic orbit of ``x' = f(x, p)`` with period ``T`` is written on the unit interval,
``x(tau) = x(T tau)``, ``dx/dtau = T f(x, p)``, ``x(0) = x(1)``.  The unit interval is cut
into ``NTST`` mesh intervals ``[tau_j, tau_j + h_j]``; on each the orbit is a polynomial of
degree ``NCOL`` given by its values at ``NCOL + 1`` equally spaced nodes (the last node of
an interval is the first of the next, so continuity is built in), and the differential
equation is imposed at the ``NCOL`` Gauss-Legendre points of every interval:

    sum_i L_i'(z_k) x_{j,i} - h_j T f(sum_i L_i(z_k) x_{j,i}, p) = 0,

with ``L_i`` the Lagrange basis on ``[0, 1]``.  Closing the system are the periodicity
condition ``x_{NTST, 0} - x_{0, 0} = 0`` and the integral phase condition

    int_0^1 <x(tau) - x_ref(tau), x_ref'(tau)> dtau = 0

(Doedel, Keller & Kernevez 1991, Int. J. Bifurcation Chaos 1, 493-520; the AUTO-07P manual,
Ch. 5; Dankowicz & Schilder 2013, *Recipes for Continuation*, Ch. 10 for COCO's 'po' toolbox).
Integrals are Gauss-Legendre quadratures on the collocation points, exact for the phase
condition's polynomial integrand.

Accuracy (de Boor & Swartz 1973; Ascher, Mattheij & Russell 1995, *Numerical Solution of
Boundary Value Problems for ODEs*, Thm. 5.140): the error is ``O(h^(NCOL+1))`` uniformly
and ``O(h^(2 NCOL))`` (superconvergence) at the mesh points, and so in the period.

The Jacobian is assembled sparsely from the compiled Jacobian of ``f``
(:attr:`normalform.kernels.SystemKernels.jac`), evaluated at all collocation points in one
vectorised call, and factorised with :func:`scipy.sparse.linalg.splu`.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import functools
import weakref

import numpy as np
import scipy.sparse as sps
from ..model._kernels import compile_expressions
from .condensation import CondensedLU, chain_product

__all__ = ["Collocation", "BorderedPattern", "lagrange_matrices", "gauss_legendre01"]


def gauss_legendre01(m: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre points and weights on ``[0, 1]``."""
    z, w = np.polynomial.legendre.leggauss(m)
    return (z + 1.0) / 2.0, w / 2.0


def lagrange_matrices(nodes: np.ndarray, points: np.ndarray, derivative: bool = True):
    """Values ``L[k, i] = L_i(points_k)`` and derivatives ``D[k, i] = L_i'(points_k)``.

    ``L_i`` is the Lagrange basis polynomial of ``nodes`` that is 1 at ``nodes_i``.  With
    ``derivative=False`` only ``L`` is computed (``D`` is ``None``).
    """
    nodes = np.asarray(nodes, float)
    points = np.asarray(points, float)
    m1 = nodes.size
    diff = points[:, None] - nodes[None, :]  # (K, m1)
    L = np.ones((points.size, m1))
    D = np.zeros((points.size, m1)) if derivative else None
    for i in range(m1):
        others = [r for r in range(m1) if r != i]
        denom = np.prod(nodes[i] - nodes[others])
        L[:, i] = np.prod(diff[:, others], axis=1) / denom
        if derivative:
            acc = np.zeros(points.size)
            for r in others:
                rest = [q for q in others if q != r]
                acc += np.prod(diff[:, rest], axis=1) if rest else 1.0
            D[:, i] = acc / denom
    return L, D


@functools.lru_cache(maxsize=32)
def _core_pattern(n: int, m: int, N: int):
    """Row/column indices of the collocation + periodicity block on the node columns.

    Entries: the dense interval blocks ``C`` (N, m n, (m+1) n) in C order, then the
    periodicity ``+I`` on the last node and ``-I`` on the first.  Depends on the sizes only.
    """
    r = np.arange(m * n)
    c = np.arange((m + 1) * n)
    j = np.arange(N)[:, None, None]
    rows = (j * m * n + r[None, :, None] + 0 * c[None, None, :]).ravel()
    cols = (j * m * n + c[None, None, :] + 0 * r[None, :, None]).ravel()
    a = np.arange(n)
    R0 = N * m * n
    nnodes = N * m + 1
    rows = np.concatenate([rows, R0 + a, R0 + a])
    cols = np.concatenate([cols, (nnodes - 1) * n + a, a])
    return rows, cols


@functools.lru_cache(maxsize=32)
def _bordered_pattern(n: int, m: int, N: int, extra_cols: int, extra_rows: int) -> "BorderedPattern":
    rows, cols = _core_pattern(n, m, N)
    return BorderedPattern(rows, cols, n * N * m + n, n * (N * m + 1), extra_cols, extra_rows)


_FUSED: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()


def fused_kernel(kernels, pindex: int | tuple[int, ...]):
    """One compiled kernel for ``f``, the Jacobian entries and ``df/dp`` of the parameters ``pindex``.

    Compiled through :func:`normalform.kernels.compile_expressions` (common subexpressions
    eliminated across all of them), cached per model: the collocation blocks need the three
    at the same points.
    """
    idx = (pindex,) if isinstance(pindex, (int, np.integer)) else tuple(pindex)
    cache = _FUSED.setdefault(kernels, {})
    if idx not in cache:
        system = kernels.system
        exprs = [*kernels.f.exprs, *kernels.jac.values.exprs]
        for k in idx:
            exprs += list(kernels.dfdp(k).exprs)
        cache[idx] = compile_expressions(exprs, [list(system.states), list(system.parameters)],
                                         f"{system.name}.collocation")
    return cache[idx]


@functools.lru_cache(maxsize=16)
def _reference_basis(m: int):
    """Gauss points and weights, nodes, and the Lagrange values / derivatives on [0, 1] (read-only)."""
    z, w = gauss_legendre01(m)
    s = np.linspace(0.0, 1.0, m + 1)
    L, D = lagrange_matrices(s, z)
    for a in (z, w, s, L, D):
        a.setflags(write=False)
    return z, w, s, L, D


@functools.lru_cache(maxsize=16)
def _derivative_identity(m: int, n: int) -> np.ndarray:
    D = _reference_basis(m)[4]
    out = D[:, None, :, None] * np.eye(n)[None, :, None, :]
    out.setflags(write=False)
    return out


@functools.lru_cache(maxsize=16)
def _vander_inverse(m: int) -> np.ndarray:
    s = _reference_basis(m)[2]
    out = np.linalg.inv(np.vander(s, m + 1, increasing=True))
    out.setflags(write=False)
    return out


def _broadcast_rows(vals: np.ndarray, rows: int, npts: int) -> np.ndarray:
    """Compiled kernels return constant outputs without the point axis; restore it."""
    vals = np.asarray(vals, dtype=float)
    if vals.ndim == 1:
        vals = np.broadcast_to(vals[:, None], (rows, npts))
    return vals


class BorderedPattern:
    """A fixed CSC sparsity pattern ``[[core, dense columns], [dense rows]]``, filled in place.

    ``core`` is given by its (row, col) entries on an ``n_rows x n_cols`` block; ``extra_cols``
    dense columns span the core rows, ``extra_rows`` dense rows span all columns.  The index
    arithmetic (COO -> CSC) is done once; :meth:`matrix` only scatters the values.
    """

    def __init__(self, rows, cols, n_rows: int, n_cols: int, extra_cols: int, extra_rows: int):
        ec, er = extra_cols, extra_rows
        R = [np.asarray(rows), (np.arange(n_rows)[:, None] + 0 * np.arange(ec)[None, :]).ravel(),
             (n_rows + np.arange(er)[:, None] + 0 * np.arange(n_cols + ec)[None, :]).ravel()]
        Cc = [np.asarray(cols), (n_cols + np.arange(ec)[None, :] + 0 * np.arange(n_rows)[:, None]).ravel(),
              (np.arange(n_cols + ec)[None, :] + 0 * np.arange(er)[:, None]).ravel()]
        R, Cc = np.concatenate(R), np.concatenate(Cc)
        self.shape = (n_rows + er, n_cols + ec)
        order = np.lexsort((R, Cc))
        self.indices = R[order].astype(np.int32)
        self.indptr = np.concatenate([[0], np.cumsum(np.bincount(Cc, minlength=self.shape[1]))]).astype(np.int32)
        self.where = np.empty(R.size, dtype=np.intp)
        self.where[order] = np.arange(R.size)
        self.nnz = R.size
        self._ncore = len(rows)

    def matrix(self, core_vals, col_vals, row_vals) -> sps.csc_matrix:
        """``col_vals`` (n_rows, extra_cols) and ``row_vals`` (extra_rows, n_cols + extra_cols).

        A new matrix object each call (callers may keep it), sharing the index arrays.
        """
        data = np.empty(self.nnz)
        data[self.where] = np.concatenate([np.ravel(core_vals), np.ravel(col_vals), np.ravel(row_vals)])
        M = sps.csc_matrix(self.shape)
        M.data, M.indices, M.indptr = data, self.indices, self.indptr
        M.has_canonical_format = True
        return M


@dataclass(frozen=True, eq=False)
class Collocation:
    """The collocation discretisation on one mesh: index maps, residual and Jacobian.

    The unknown vector is ``u = [x_0, x_1, ..., x_{NTST*NCOL}, T, p]`` (node-major, each
    ``x_g`` of length ``n``): ``n (NTST NCOL + 1) + 2`` unknowns.  The residual stacks the
    ``n NTST NCOL`` collocation equations, ``n`` periodicity equations and the phase
    condition.

    Parameters
    ----------
    kernels : SystemKernels
    pvec : ndarray
        All parameter values; entry ``pindex`` is replaced by the unknown ``p``.
    pindex : int
    mesh : ndarray (NTST + 1,)
        Mesh points, ``0 = tau_0 < ... < tau_NTST = 1``.
    ncol : int
    """

    kernels: object
    pvec: np.ndarray
    pindex: int
    mesh: np.ndarray
    ncol: int

    # ---------------------------------------------------------------- sizes
    @property
    def n(self) -> int:
        return self.kernels.system.n

    @property
    def ntst(self) -> int:
        return self.mesh.size - 1

    @property
    def nnodes(self) -> int:
        return self.ntst * self.ncol + 1

    @property
    def size(self) -> int:
        return self.n * self.nnodes + 2

    @cached_property
    def h(self) -> np.ndarray:
        return np.diff(self.mesh)

    @cached_property
    def _basis(self):
        return _reference_basis(self.ncol)

    @cached_property
    def node_times(self) -> np.ndarray:
        """Time ``tau`` (in [0, 1]) of every node."""
        _, _, s, _, _ = self._basis
        t = (self.mesh[:-1, None] + self.h[:, None] * s[None, :-1]).ravel()
        return np.append(t, 1.0)

    @cached_property
    def colloc_times(self) -> np.ndarray:
        z = self._basis[0]
        return (self.mesh[:-1, None] + self.h[:, None] * z[None, :]).ravel()

    @cached_property
    def quad_weights(self) -> np.ndarray:
        """Quadrature weights ``h_j w_k`` at the collocation points (sum to 1)."""
        w = self._basis[1]
        return (self.h[:, None] * w[None, :]).ravel()

    @cached_property
    def Q(self) -> sps.csr_matrix:
        """Sparse map node values -> collocation-point values, shape (NTST NCOL, nnodes)."""
        return self._interval_matrix(self._basis[3])

    @cached_property
    def Dm(self) -> sps.csr_matrix:
        """Sparse map node values -> d/ds at collocation points (local s, no 1/h)."""
        return self._interval_matrix(self._basis[4])

    def _interval_matrix(self, B):
        m, N = self.ncol, self.ntst
        rows = (np.arange(N)[:, None, None] * m + np.arange(m)[None, :, None]) * np.ones((1, 1, m + 1), int)
        cols = np.arange(N)[:, None, None] * m + np.arange(m + 1)[None, None, :] * np.ones((1, m, 1), int)
        vals = np.broadcast_to(B[None], (N, m, m + 1))
        return sps.csr_matrix((vals.ravel(), (rows.ravel(), cols.ravel())), shape=(N * m, self.nnodes))

    # ---------------------------------------------------------------- helpers
    def split(self, u: np.ndarray) -> tuple[np.ndarray, float, float]:
        """``(X, T, p)`` with ``X`` of shape ``(n, nnodes)``."""
        X = u[:-2].reshape(self.nnodes, self.n).T
        return X, float(u[-2]), float(u[-1])

    def join(self, X: np.ndarray, T: float, p: float) -> np.ndarray:
        return np.concatenate([np.asarray(X, float).T.ravel(), [T, p]])

    def params(self, p: float) -> np.ndarray:
        pv = np.array(self.pvec, dtype=float)
        pv[self.pindex] = p
        return pv

    def _apply(self, B: np.ndarray, X: np.ndarray) -> np.ndarray:
        """Interval-wise ``B`` (m, m+1) on node values (n, nnodes) -> (n, N m) (dense, vectorised)."""
        n = X.shape[0]
        return (X[:, self._interval_nodes] @ B.T).reshape(n, -1)

    def _apply_T(self, B: np.ndarray, Y: np.ndarray) -> np.ndarray:
        """Transpose of :meth:`_apply`: (n, N m) -> (n, nnodes)."""
        n, m = Y.shape[0], self.ncol
        W = Y.reshape(n, self.ntst, m) @ B
        G = np.zeros((n, self.nnodes))
        G[:, :-1] = W[:, :, :m].reshape(n, -1)
        G[:, m::m] += W[:, :, m]
        return G

    def at_colloc(self, X: np.ndarray) -> np.ndarray:
        """Node values (n, nnodes) -> values at the collocation points (n, NTST NCOL)."""
        return self._apply(self._basis[3], X)

    def d_colloc(self, X: np.ndarray) -> np.ndarray:
        """Node values -> d/ds (local, no 1/h) at the collocation points (n, NTST NCOL)."""
        return self._apply(self._basis[4], X)

    def inner(self, X: np.ndarray, Y: np.ndarray) -> float:
        """``int_0^1 <x, y> dtau`` by Gauss quadrature."""
        return float(np.sum(self.at_colloc(X) * self.at_colloc(Y) * self.quad_weights))

    def inner_gradient(self, Y: np.ndarray) -> np.ndarray:
        """Gradient wrt the node values of ``int <x, y>``, as a flat (node-major) vector."""
        return self._apply_T(self._basis[3], self.at_colloc(Y) * self.quad_weights).T.ravel()

    def phase_gradient(self, Xref: np.ndarray) -> np.ndarray:
        """Gradient of ``int <x, x_ref'> dtau`` (the phase condition is linear in ``x``)."""
        dref = self.d_colloc(Xref)  # d/ds at colloc points; h cancels against dtau = h ds
        wq = np.tile(self._basis[1], self.ntst)
        return self._apply_T(self._basis[3], dref * wq).T.ravel()

    # ---------------------------------------------------------------- residual / Jacobian
    def colloc_residual(self, X: np.ndarray, T: float, pv: np.ndarray) -> np.ndarray:
        """Collocation residuals ``D x - h T f(x)`` at every collocation point, (N m n,) point-major."""
        Xc = self.at_colloc(X)
        F = _broadcast_rows(self.kernels.f(Xc, pv), self.n, Xc.shape[1])
        R = self.d_colloc(X) - T * self._hc[None, :] * F
        return R.T.ravel()

    def residual(self, u: np.ndarray, phase_grad: np.ndarray, phase_ref: float) -> np.ndarray:
        """Collocation, periodicity and phase residuals (length ``size - 1``)."""
        X, T, p = self.split(u)
        per = X[:, -1] - X[:, 0]
        ph = float(phase_grad @ u[:-2]) - phase_ref
        return np.concatenate([self.colloc_residual(X, T, self.params(p)), per, [ph]])

    @cached_property
    def _hc(self) -> np.ndarray:
        return np.repeat(self.h, self.ncol)

    def dense_jacobians(self, Xc: np.ndarray, pv: np.ndarray) -> np.ndarray:
        """``f_x`` at the collocation points as a dense (N m, n, n) array (one vectorised call)."""
        n, nc = self.n, Xc.shape[1]
        jk = self.kernels.jac
        Jd = np.zeros((nc, n * n))
        if jk.nnz:
            Jv = _broadcast_rows(jk.values(Xc, pv), jk.nnz, nc)
            Jd[:, jk.index[:, 0] * n + jk.index[:, 1]] = Jv.T
        return Jd.reshape(nc, n, n)

    def blocks(self, X: np.ndarray, T: float, pv: np.ndarray, dp: tuple[int, ...] = ()):
        """Dense collocation blocks of interval ``j``, vectorised over the mesh.

        Returns ``R`` (N m n,) residuals, ``C`` (N, m n, (m+1) n) the derivative with respect
        to the ``m + 1`` nodes of each interval (node-major), and ``G`` (N, m n, 1 + len(dp)),
        the derivatives with respect to ``T`` and to the parameters of index ``dp``::

            C[j, k a, i b] = D[k, i] delta_ab - h_j T L[k, i] f_x(x(z_jk))[a, b]
            G[j, k a, 0]   = -h_j f_a(x(z_jk)),   G[j, k a, 1 + r] = -h_j T df_a/dp_r
        """
        n, m, N = self.n, self.ncol, self.ntst
        nc = N * m
        Xc = self.at_colloc(X)
        L = self._basis[3]
        jk = self.kernels.jac
        vals = fused_kernel(self.kernels, tuple(dp))(Xc, pv)
        if vals.ndim == 1:
            vals = np.broadcast_to(vals[:, None], (vals.shape[0], nc))
        elif vals.shape[1] != nc:
            vals = np.broadcast_to(vals, (vals.shape[0], nc))
        F = vals[:n]
        R = (self.d_colloc(X) - T * self._hc[None, :] * F).T.ravel()
        Jd = np.zeros((nc, n * n))
        if jk.nnz:
            Jd[:, jk.index[:, 0] * n + jk.index[:, 1]] = vals[n:n + jk.nnz].T
        Jd = Jd.reshape(N, m, n, n)
        hT = (T * self.h)[:, None, None, None, None]
        C = (self._DI[None] - hT * L[None, :, None, :, None] * Jd[:, :, :, None, :]).reshape(N, m * n, (m + 1) * n)
        G = np.empty((N, m * n, 1 + len(dp)))
        G[:, :, 0] = (-self._hc[None, :] * F).T.reshape(N, m * n)
        for r in range(len(dp)):
            Fp = vals[n + jk.nnz + r * n:n + jk.nnz + (r + 1) * n]
            G[:, :, 1 + r] = (-T * self._hc[None, :] * Fp).T.reshape(N, m * n)
        return R, C, G

    @cached_property
    def _DI(self) -> np.ndarray:
        """``D[k, i] delta_ab`` as an (m, n, m + 1, n) array."""
        return _derivative_identity(self.ncol, self.n)

    def core_values(self, C: np.ndarray) -> np.ndarray:
        """Values for :attr:`_core_pattern` from the interval blocks."""
        return np.concatenate([C.ravel(), np.ones(self.n), -np.ones(self.n)])

    def bordered_pattern(self, extra_cols: int, extra_rows: int) -> "BorderedPattern":
        """A fixed CSC pattern ``[[core, dense columns], [dense rows]]`` for these sizes (cached)."""
        return _bordered_pattern(self.n, self.ncol, self.ntst, extra_cols, extra_rows)

    def jacobian(self, u: np.ndarray, phase_grad: np.ndarray) -> sps.spmatrix:
        """Sparse Jacobian (``size - 1`` rows, ``size`` columns) of :meth:`residual`.

        Filled into a fixed CSC pattern (:class:`BorderedPattern`) built once per mesh.
        """
        X, T, p = self.split(u)
        _, C, G = self.blocks(X, T, self.params(p), (self.pindex,))
        cols = np.zeros((self.size - 2, 2))
        cols[:G.shape[0] * G.shape[1]] = G.reshape(-1, 2)
        rows = np.concatenate([phase_grad, [0.0, 0.0]])[None, :]
        return self.bordered_pattern(2, 1).matrix(self.core_values(C), cols, rows)

    def condensed(self, u: np.ndarray, border: np.ndarray):
        """Residual of the collocation + periodicity rows and a :class:`~.condensation.CondensedLU`
        of the Jacobian bordered by ``border`` (2 rows over all unknowns)."""
        X, T, p = self.split(u)
        R, C, G = self.blocks(X, T, self.params(p), (self.pindex,))
        n = self.n
        lu = CondensedLU(C[:, :, :n], C[:, :, n:], G, border)
        return np.concatenate([R, X[:, -1] - X[:, 0]]), lu

    # ---------------------------------------------------------------- Floquet
    def monodromy(self, u: np.ndarray) -> np.ndarray:
        """Monodromy matrix from the collocation blocks (condensation of parameters).

        The collocation equations of the variational equation ``v' = T f_x(x(tau)) v`` on
        interval ``j`` read ``C0_j v_{j,0} + C1_j [v_{j,1}; ...; v_{j,NCOL}] = 0``; eliminating
        the interior nodes gives ``v_{j+1,0} = M_j v_{j,0}`` and the monodromy matrix is
        ``M_{NTST-1} ... M_0`` (the collocation approximation of the fundamental matrix at
        ``T``; Doedel's AUTO notes, 'Floquet multipliers'; Fairgrieve & Jepson 1991, SIAM J.
        Numer. Anal. 28, 1446-1462, for the product formulation).  The multipliers inherit the
        collocation accuracy.  Multipliers far smaller than the largest are computed with
        absolute (not relative) accuracy, since the plain matrix product is used.
        """
        n = self.n
        X, T, p = self.split(u)
        _, C, _ = self.blocks(X, T, self.params(p))
        V = -np.linalg.solve(C[:, :, n:], C[:, :, :n])  # (N, m n, n)
        return chain_product(V[:, -n:, :])

    # ---------------------------------------------------------------- evaluation
    @cached_property
    def _vander_inv(self) -> np.ndarray:
        return _vander_inverse(self.ncol)

    @cached_property
    def _interval_nodes(self) -> np.ndarray:
        return np.arange(self.ntst)[:, None] * self.ncol + np.arange(self.ncol + 1)[None, :]

    def interval_coefficients(self, X: np.ndarray) -> np.ndarray:
        """Monomial coefficients in local ``s`` of every interval: (n, NTST, NCOL + 1), low first."""
        return np.einsum("ci,nji->njc", self._vander_inv, X[:, self._interval_nodes])

    def evaluate(self, X: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """The piecewise polynomial at times ``tau`` (taken modulo 1): shape (n, len(tau))."""
        tau = np.mod(np.asarray(tau, float), 1.0)
        j = np.clip(np.searchsorted(self.mesh, tau, side="right") - 1, 0, self.ntst - 1)
        s = (tau - self.mesh[j]) / self.h[j]
        L, _ = lagrange_matrices(self._basis[2], s, derivative=False)  # (len, m+1)
        idx = j[:, None] * self.ncol + np.arange(self.ncol + 1)[None, :]
        return np.einsum("ti,nti->nt", L, X[:, idx])

    def extrema(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Exact maximum and minimum over the orbit of every state (roots of the derivative).

        In the intervals next to the node of the largest (smallest) value, the critical points
        of the interval polynomials are the eigenvalues of the companion matrices of their
        derivatives (all states in one batched call); the extrema are the largest and
        smallest values there and at the nodes.
        """
        n, m = X.shape[0], self.ncol
        mx = X.max(axis=1)
        mn = X.min(axis=1)
        if m < 2:
            return mx, mn
        N = self.ntst
        # candidate intervals: the two touching the node of the largest / smallest value
        g = np.stack([np.argmax(X, axis=1), np.argmin(X, axis=1)], axis=1)  # (n, 2)
        J = np.stack([np.minimum(g // m, N - 1), (g - 1) // m % N], axis=2).reshape(n, 4)
        C = np.einsum("ci,nji->njc", self._vander_inv, X[np.arange(n)[:, None, None], self._interval_nodes[J]])
        dc = C[:, :, 1:] * np.arange(1, m + 1)  # derivative, degree m-1, (n, 4, m)
        scale = np.abs(dc).max(axis=2, keepdims=True) + 1e-300
        lead = dc[:, :, -1:]
        lead = np.where(np.abs(lead) < 1e-13 * scale, np.copysign(1e-13, lead) * scale, lead)
        d = m - 1
        if d == 1:
            roots = (-dc[:, :, :1] / lead).astype(complex)
        else:
            comp = np.zeros(dc.shape[:2] + (d, d))
            comp[..., 1:, :-1] = np.eye(d - 1)
            comp[..., :, -1] = -dc[:, :, :d] / lead
            roots = np.linalg.eigvals(comp)  # (n, N, d)
        ok = (np.abs(roots.imag) < 1e-10) & (roots.real >= 0) & (roots.real <= 1)
        r = np.where(ok, roots.real, 0.0)
        vals = np.einsum("njrc,njc->njr", r[..., None] ** np.arange(m + 1), C)  # p(r) per root
        big = np.where(ok, vals, -np.inf).reshape(n, -1).max(axis=1)
        small = np.where(ok, vals, np.inf).reshape(n, -1).min(axis=1)
        return np.maximum(mx, big), np.minimum(mn, small)

    def first_harmonic(self, X: np.ndarray) -> np.ndarray:
        """``2 |int_0^1 x(tau) exp(-2 pi i tau) dtau|`` per state (Gauss quadrature)."""
        Xc = self.at_colloc(X)
        e = np.exp(-2j * np.pi * self.colloc_times) * self.quad_weights
        return 2.0 * np.abs(Xc @ e)

    def mean(self, X: np.ndarray) -> np.ndarray:
        return self.at_colloc(X) @ self.quad_weights

    # ---------------------------------------------------------------- mesh
    def error_monitor(self, X: np.ndarray) -> np.ndarray:
        """Per-interval estimate of ``|x^(NCOL+1)|`` from jumps of the NCOL-th derivative.

        The NCOL-th derivative of the interval polynomial is a constant per interval;
        differences between neighbours divided by the mean width approximate the
        ``(NCOL+1)``-th derivative (the monitor of AUTO's adaptive mesh, Russell & Christiansen
        1978, SIAM J. Numer. Anal. 15, 59-80).  Returns the local error indicator
        ``h_j^(NCOL+1) |x^(NCOL+1)|_j`` (in tau units) per interval.
        """
        import math

        m = self.ncol
        C = self.interval_coefficients(X)
        dm = C[:, :, m] * math.factorial(m) / self.h[None, :] ** m  # d^m x / dtau^m
        dm_next = np.roll(dm, -1, axis=1)
        hm = 0.5 * (self.h + np.roll(self.h, -1))
        jump = np.abs(dm_next - dm) / hm[None, :]  # between j and j+1 (periodic)
        d = 0.5 * (jump + np.roll(jump, 1, axis=1))
        d = np.sqrt(np.sum(d ** 2, axis=0))
        return d * self.h ** (m + 1)

    def adapted_mesh(self, X: np.ndarray, ntst: int | None = None) -> np.ndarray:
        """A mesh equidistributing ``|x^(NCOL+1)|^(1/(NCOL+1))`` (de Boor's criterion)."""
        ntst = self.ntst if ntst is None else ntst
        m = self.ncol
        ind = self.error_monitor(X) / self.h ** (m + 1)
        dens = ind ** (1.0 / (m + 1))
        dens = np.maximum(dens, 1e-3 * max(dens.max(), 1e-300) + 1e-300)
        # keep a floor so the mesh never empties a region
        dens = dens + 0.05 * np.sum(dens * self.h)
        cum = np.concatenate([[0.0], np.cumsum(dens * self.h)])
        cum /= cum[-1]
        new = np.interp(np.linspace(0, 1, ntst + 1), cum, self.mesh)
        new[0], new[-1] = 0.0, 1.0
        return new

    def remesh(self, X: np.ndarray, mesh: np.ndarray) -> "Collocation":
        return Collocation(self.kernels, self.pvec, self.pindex, np.asarray(mesh, float), self.ncol)

    def interpolate_to(self, X: np.ndarray, other: "Collocation") -> np.ndarray:
        """Node values of this orbit on the nodes of ``other``."""
        return np.concatenate([self.evaluate(X, other.node_times[:-1]), X[:, -1:]], axis=1)
