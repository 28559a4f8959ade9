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
(:attr:`normalform.model.SystemKernels.jac`), evaluated at all collocation points in one
vectorised call, and factorised with :func:`scipy.sparse.linalg.splu`.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import functools
import math
import weakref

import numpy as np
import scipy.sparse as sps
from ..model._kernels import compile_expressions
from ._condensation import CondensedLU, chain_product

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
    eye = np.eye(m1, dtype=bool)
    denoms = np.prod(np.where(eye, 1.0, nodes[:, None] - nodes[None, :]), axis=1)
    # L[:, i] = prod_{r != i} diff[:, r] / denoms[i], all i at once (the factor 1 at r = i is exact)
    L = np.prod(np.where(eye[None], 1.0, diff[:, None, :]), axis=2) / denoms
    if not derivative:
        return L, None
    D = np.zeros((points.size, m1))
    for i in range(m1):
        others = [r for r in range(m1) if r != i]
        acc = np.zeros(points.size)
        for r in others:
            rest = [q for q in others if q != r]
            acc += np.prod(diff[:, rest], axis=1) if rest else 1.0
        D[:, i] = acc / denoms[i]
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

    Compiled through :func:`normalform.model.compile_expressions` (common subexpressions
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
def _lagrange_denominators(m: int) -> tuple[np.ndarray, np.ndarray]:
    """For the ``m + 1`` equally spaced nodes ``s_i`` on [0, 1]: the index rows ``others[i] = [r != i]``
    and the denominators ``prod_{r != i} (s_i - s_r)`` of the Lagrange basis (read-only)."""
    s = _reference_basis(m)[2]
    others = np.array([[r for r in range(m + 1) if r != i] for i in range(m + 1)], dtype=np.intp)
    denoms = np.prod(np.where(np.eye(m + 1, dtype=bool), 1.0, s[:, None] - s[None, :]), axis=1)
    for a in (others, denoms):
        a.setflags(write=False)
    return others, denoms


def _reference_lagrange_values(m: int, points: np.ndarray) -> np.ndarray:
    """``L[k, i] = L_i(points_k)`` for the equally spaced reference nodes (as :func:`lagrange_matrices`).

    The same products ``prod_{r != i} (points_k - s_r) / prod_{r != i} (s_i - s_r)``, with the
    index rows and denominators cached per ``m`` (remeshing evaluates this every few steps).
    """
    others, denoms = _lagrange_denominators(m)
    diff = points[:, None] - _reference_basis(m)[2][None, :]  # (K, m+1)
    return np.prod(diff[:, others], axis=2) / denoms


@functools.lru_cache(maxsize=16)
def _gram_reference(m: int) -> np.ndarray:
    """``L^T diag(w) L`` on the reference interval, (m + 1, m + 1) (read-only)."""
    _, w, _, L, _ = _reference_basis(m)
    out = L.T @ (w[:, None] * L)
    out.setflags(write=False)
    return out


@functools.lru_cache(maxsize=32)
def _interval_node_indices(m: int, N: int) -> np.ndarray:
    """Node index ``j m + i`` of node ``i`` of interval ``j``, (N, m + 1) (read-only)."""
    out = np.arange(N)[:, None] * m + np.arange(m + 1)[None, :]
    out.setflags(write=False)
    return out


@functools.lru_cache(maxsize=16)
def _uniform_points(k: int) -> np.ndarray:
    """``np.linspace(0, 1, k)`` (read-only, cached: the mesh adaptation's equidistribution targets)."""
    out = np.linspace(0.0, 1.0, k)
    out.setflags(write=False)
    return out


@functools.lru_cache(maxsize=32)
def _interval_gather_index(n: int, m: int, N: int) -> np.ndarray:
    """Positions ``(j m + i) n + a`` in a flat node-major vector of component ``a`` of node ``i`` of
    interval ``j``, (n, N, m + 1) (read-only): one take gathers the interval nodes of all states."""
    out = _interval_node_indices(m, N)[None, :, :] * n + np.arange(n)[:, None, None]
    out.setflags(write=False)
    return out


@functools.lru_cache(maxsize=32)
def _phase_operator(n: int, m: int, N: int) -> sps.csr_matrix:
    """The phase-condition operator of :attr:`Collocation._phase_matrix`; mesh-independent, so cached.

    Interval blocks ``L^T diag(w) D`` (``D`` the Lagrange derivatives in local ``s``; the width
    ``h_j`` cancels against ``dtau = h_j ds``), the same on every interval.  Shared between
    discretisations: never modify it.
    """
    _, w, _, L, D = _reference_basis(m)
    ref = L.T @ (w[:, None] * D)
    return _assemble_interval_operator(np.broadcast_to(ref, (N,) + ref.shape), n)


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


def _next_interval(a: np.ndarray) -> np.ndarray:
    """``a`` shifted so that entry ``j`` holds interval ``j + 1`` (periodic; ``np.roll(a, -1, -1)``)."""
    return np.concatenate([a[..., 1:], a[..., :1]], axis=-1)


def _previous_interval(a: np.ndarray) -> np.ndarray:
    """``a`` shifted so that entry ``j`` holds interval ``j - 1`` (periodic; ``np.roll(a, 1, -1)``)."""
    return np.concatenate([a[..., -1:], a[..., :-1]], axis=-1)


def _broadcast_rows(vals: np.ndarray, rows: int, npts: int) -> np.ndarray:
    """Compiled kernels return constant outputs without the point axis; restore it."""
    vals = np.asarray(vals, dtype=float)
    if vals.ndim == 1:
        vals = np.broadcast_to(vals[:, None], (rows, npts))
    return vals


def _kernel_rows(kernel, points: np.ndarray, pv: np.ndarray) -> np.ndarray:
    """A compiled kernel's outputs at ``points`` (n, npts) as one float array (nout, npts).

    Calls the lambdified function directly and writes each output into its row (constant
    outputs broadcast): :class:`~normalform.model.Kernel`'s generic call also finds the
    common shape and dtype, which at NTST = 40 costs a quarter of the evaluation.
    """
    vals = kernel.func(points, pv)
    out = np.empty((len(vals), points.shape[1]))
    for i, v in enumerate(vals):
        out[i] = v
    return out


@functools.lru_cache(maxsize=32)
def _interval_pair_pattern(n: int, m: int, N: int):
    """CSR structure of a node-major operator assembled from (m+1) x (m+1) interval blocks.

    The operator acts state by state (the block entry ``B_j[i, i']`` couples component ``a``
    of node ``j m + i`` with component ``a`` of node ``j m + i'``); blocks of neighbouring
    intervals overlap at their shared node.  Returns ``(indptr, indices, position)`` with
    ``position`` mapping every entry of the ``(N, m+1, m+1, n)`` block array to its CSR slot
    (duplicates summed by ``np.bincount``).
    """
    j, i, i2, a = np.meshgrid(np.arange(N), np.arange(m + 1), np.arange(m + 1), np.arange(n), indexing="ij")
    size = n * (N * m + 1)
    rows = ((j * m + i) * n + a).ravel()
    cols = ((j * m + i2) * n + a).ravel()
    keys, position = np.unique(rows * size + cols, return_inverse=True)  # sorted: row-major = CSR order
    indptr = np.concatenate([[0], np.cumsum(np.bincount(keys // size, minlength=size))]).astype(np.int32)
    return indptr, (keys % size).astype(np.int32), position.ravel()


@functools.lru_cache(maxsize=32)
def _gram_slot_weights(n: int, m: int, N: int):
    """The Gram matrix's CSR data as a function of the widths: ``data = h[j1] a1 + h[j2] a2``.

    A slot of :func:`_interval_pair_pattern` gets ``h_j ref[i, i']`` (``ref`` the reference
    Gram block) from one interval, or from two at a shared node (``j2 = j1 + 1``; else
    ``a2 = 0``); summed in interval order, as :func:`_assemble_interval_operator` does.
    """
    _, _, position = _interval_pair_pattern(n, m, N)
    ref = _gram_reference(m)
    per_interval = (m + 1) * (m + 1) * n
    entry_j = np.arange(position.size) // per_interval
    entry_ref = np.broadcast_to(ref[None, :, :, None], (N, m + 1, m + 1, n)).ravel()
    order = np.argsort(position, kind="stable")  # entries grouped by slot, in interval order
    counts = np.bincount(position)
    assert counts.max() <= 2
    start = np.concatenate([[0], np.cumsum(counts)[:-1]])
    first = order[start]
    second = order[np.where(counts == 2, start + 1, start)]
    a2 = np.where(counts == 2, entry_ref[second], 0.0)
    out = (entry_j[first], entry_ref[first], entry_j[second], a2)
    for a in out:
        a.setflags(write=False)
    return out


def _assemble_interval_operator(blocks: np.ndarray, n: int) -> sps.csr_matrix:
    """The node-major sparse operator of the interval blocks ``blocks`` (N, m+1, m+1)."""
    N, m1, _ = blocks.shape
    indptr, indices, position = _interval_pair_pattern(n, m1 - 1, N)
    size = n * (N * (m1 - 1) + 1)
    vals = np.broadcast_to(blocks[..., None], blocks.shape + (n,)).ravel()
    data = np.bincount(position, weights=vals, minlength=indices.size)
    return sps.csr_matrix((data, indices, indptr), shape=(size, size))


@functools.lru_cache(maxsize=32)
def _f_and_fp_rows(n: int, nnz: int, q: int) -> np.ndarray:
    """Rows of ``f`` and of the ``q`` parameter derivatives ``f_p`` among a fused kernel's outputs."""
    out = np.r_[0:n, n + nnz:n + nnz + q * n]
    out.setflags(write=False)
    return out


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

    Examples
    --------
    ``x'' + x = g(r^2) x'`` with ``g = mu + r^2 - r^4``, ``r^2 = x^2 + x'^2``, has the exact
    cycle ``x = cos t / 2`` at ``mu = -3/16`` (``g(1/4) = 0``).  On it the collocation residual
    is at the interpolation error, and the nontrivial Floquet multiplier is
    ``exp(int_0^{2 pi} 2 s sin^2 t g'(s) dt) = exp(pi / 4)`` (``s = 1/4``, ``g'(s) = 1/2``):

    >>> import numpy as np
    >>> import normalform as nf
    >>> from normalform.continuation._collocation import Collocation
    >>> from normalform.model import system_kernels
    >>> g = "(mu + (x**2 + x_dot**2) - (x**2 + x_dot**2)**2)"
    >>> osc = nf.System.from_mechanical(["x"], [[1]], [[0]], [[1]], N=[f"-{g}*x_dot"],
    ...                                 parameters={"mu": "-3/16"})
    >>> col = Collocation(system_kernels(osc), np.array([-0.1875]), 0, np.linspace(0, 1, 21), 4)
    >>> t = 2 * np.pi * col.node_times
    >>> X = 0.5 * np.array([np.cos(t), -np.sin(t)])
    >>> u = col.join(X, 2 * np.pi, -0.1875)
    >>> bool(np.abs(col.residual(u, col.phase_gradient(X), 0.0)).max() < 1e-6)
    True
    >>> col.first_harmonic(X).round(9) + 0.0
    array([0.5, 0.5])
    >>> m = np.sort(np.abs(np.linalg.eigvals(col.monodromy(u))))
    >>> bool(abs(m[0] - 1) < 1e-6), bool(abs(m[1] - np.exp(np.pi / 4)) < 1e-5)
    (True, True)
    """

    kernels: object
    pvec: np.ndarray
    pindex: int
    mesh: np.ndarray
    ncol: int

    # ---------------------------------------------------------------- sizes
    @cached_property
    def n(self) -> int:
        """Number of states."""
        return self.kernels.system.n

    @cached_property
    def ntst(self) -> int:
        """Number of mesh intervals (NTST)."""
        return self.mesh.size - 1

    @cached_property
    def nnodes(self) -> int:
        """Number of nodes, ``NTST NCOL + 1``."""
        return self.ntst * self.ncol + 1

    @cached_property
    def size(self) -> int:
        """Number of unknowns, ``n nnodes + 2``."""
        return self.n * self.nnodes + 2

    @cached_property
    def h(self) -> np.ndarray:
        """Mesh interval lengths."""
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
        """Time ``tau`` (in [0, 1]) of every collocation point."""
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
        """``(X, T, p)`` with ``X`` of shape ``(n, nnodes)``.

        Parameters
        ----------
        u : numpy.ndarray (size,)
            The unknown vector ``[x_0, ..., x_last, T, p]``.

        Returns
        -------
        (numpy.ndarray, float, float)
            ``X`` (n, nnodes), the period and the parameter.
        """
        X = u[:-2].reshape(self.nnodes, self.n).T
        return X, float(u[-2]), float(u[-1])

    def join(self, X: np.ndarray, T: float, p: float) -> np.ndarray:
        """The unknown vector from node values, period and parameter.

        Parameters
        ----------
        X : numpy.ndarray (n, nnodes)
            Node values of the orbit.
        T : float
            The period.
        p : float
            The parameter.

        Returns
        -------
        numpy.ndarray
            ``u``, the inverse of :meth:`split`.
        """
        return np.concatenate([np.asarray(X, float).T.ravel(), [T, p]])

    def params(self, p: float) -> np.ndarray:
        """The parameter vector with the continuation parameter set to ``p``.

        Parameters
        ----------
        p : float
            Value of the continuation parameter.

        Returns
        -------
        numpy.ndarray
            All parameter values.
        """
        pv = np.array(self.pvec, dtype=float)
        pv[self.pindex] = p
        return pv

    def _interval_values(self, X: np.ndarray) -> np.ndarray:
        """Node values (n, nnodes) gathered per interval: ``out[a, j, i] = X[a, j m + i]``, (n, N, m + 1).

        Gathered from the flat node-major vector (a view of ``u`` when ``X`` comes from
        :meth:`split`): one take, cheaper than indexing the strided ``X``.
        """
        n = X.shape[0]
        return X.T.reshape(-1)[_interval_gather_index(n, self.ncol, self.ntst)]

    def _apply(self, B: np.ndarray, X: np.ndarray) -> np.ndarray:
        """Interval-wise ``B`` (m, m+1) on node values (n, nnodes) -> (n, N m) (dense, vectorised)."""
        n = X.shape[0]
        return (self._interval_values(X) @ B.T).reshape(n, -1)

    def _apply_T(self, B: np.ndarray, Y: np.ndarray) -> np.ndarray:
        """Transpose of :meth:`_apply`: (n, N m) -> (n, nnodes)."""
        n, m = Y.shape[0], self.ncol
        W = Y.reshape(n, self.ntst, m) @ B
        G = np.zeros((n, self.nnodes))
        G[:, :-1] = W[:, :, :m].reshape(n, -1)
        G[:, m::m] += W[:, :, m]
        return G

    def _colloc_values_and_derivatives(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`at_colloc` and :meth:`d_colloc` of ``X`` from one gather of the interval nodes."""
        n = X.shape[0]
        Xi = self._interval_values(X)
        _, _, _, L, D = self._basis
        return (Xi @ L.T).reshape(n, -1), (Xi @ D.T).reshape(n, -1)

    def at_colloc(self, X: np.ndarray) -> np.ndarray:
        """Node values (n, nnodes) -> values at the collocation points (n, NTST NCOL).

        Parameters
        ----------
        X : numpy.ndarray (n, nnodes)
            Node values of the orbit.

        Returns
        -------
        numpy.ndarray (n, NTST NCOL)
            The values.
        """
        return self._apply(self._basis[3], X)

    def d_colloc(self, X: np.ndarray) -> np.ndarray:
        """Node values -> d/ds (local, no 1/h) at the collocation points (n, NTST NCOL).

        Parameters
        ----------
        X : numpy.ndarray (n, nnodes)
            Node values of the orbit.

        Returns
        -------
        numpy.ndarray (n, NTST NCOL)
            The derivatives in local ``s``.
        """
        return self._apply(self._basis[4], X)

    def inner(self, X: np.ndarray, Y: np.ndarray) -> float:
        """``int_0^1 <x, y> dtau`` by Gauss quadrature.

        Parameters
        ----------
        X : numpy.ndarray (n, nnodes)
            Node values of the orbit.
        Y : numpy.ndarray (n, nnodes)
            Node values of the second orbit.

        Returns
        -------
        float
            The integral.
        """
        return float(np.sum(self.at_colloc(X) * self.at_colloc(Y) * self.quad_weights))

    @cached_property
    def _gram(self) -> sps.csr_matrix:
        """The Gauss-quadrature Gram matrix on flat node-major vectors: ``int <x, y> dtau = x^T M y``.

        Assembled from the interval blocks ``h_j L^T diag(w) L`` (``L`` the Lagrange values
        at the Gauss points, ``w`` their weights), exactly the quadrature of :meth:`inner`.
        """
        indptr, indices, _ = _interval_pair_pattern(self.n, self.ncol, self.ntst)
        j1, a1, j2, a2 = _gram_slot_weights(self.n, self.ncol, self.ntst)
        h = self.h
        data = h[j1] * a1 + h[j2] * a2  # each slot: h_j ref[i, i'] of its (one or two) intervals
        return sps.csr_matrix((data, indices, indptr), shape=(self.size - 2, self.size - 2))

    @property
    def _phase_matrix(self) -> sps.csr_matrix:
        """The phase-condition operator: ``phase_gradient(X_ref) = Phi x_ref`` (flat, node-major).

        Interval blocks ``L^T diag(w) D``, the same on every interval and for every mesh
        (:func:`_phase_operator`, cached per sizes).
        """
        return _phase_operator(self.n, self.ncol, self.ntst)

    def inner_gradient(self, Y: np.ndarray) -> np.ndarray:
        """Gradient wrt the node values of ``int <x, y>``, as a flat (node-major) vector.

        Parameters
        ----------
        Y : numpy.ndarray (n, nnodes)
            Node values of ``y``.

        Returns
        -------
        numpy.ndarray
            The gradient, flat and node-major.
        """
        return self._gram @ np.ascontiguousarray(Y.T).ravel()

    def phase_gradient(self, Xref: np.ndarray) -> np.ndarray:
        """Gradient of ``int <x, x_ref'> dtau`` (the phase condition is linear in ``x``).

        Parameters
        ----------
        Xref : numpy.ndarray (n, nnodes)
            Node values of the reference orbit.

        Returns
        -------
        numpy.ndarray
            The gradient, flat and node-major.
        """
        return self._phase_matrix @ np.ascontiguousarray(Xref.T).ravel()

    # ---------------------------------------------------------------- residual / Jacobian
    def colloc_residual(self, X: np.ndarray, T: float, pv: np.ndarray) -> np.ndarray:
        """Collocation residuals ``D x - h T f(x)`` at every collocation point, (N m n,) point-major.

        Parameters
        ----------
        X : numpy.ndarray (n, nnodes)
            Node values of the orbit.
        T : float
            The period.
        pv : numpy.ndarray
            Parameter vector.

        Returns
        -------
        numpy.ndarray
            The residuals, point-major.
        """
        Xc, dXc = self._colloc_values_and_derivatives(X)
        F = _kernel_rows(self.kernels.f, Xc, pv)
        F *= T * self._hc
        return (dXc - F).T.ravel()

    def residual(self, u: np.ndarray, phase_grad: np.ndarray, phase_ref: float) -> np.ndarray:
        """Collocation, periodicity and phase residuals (length ``size - 1``).

        Parameters
        ----------
        u : numpy.ndarray (size,)
            The unknown vector ``[x_0, ..., x_last, T, p]``.
        phase_grad : numpy.ndarray
            Gradient of the phase condition (:meth:`phase_gradient`).
        phase_ref : float
            Its reference value.

        Returns
        -------
        numpy.ndarray
            Length ``size - 1``.
        """
        X, T, p = self.split(u)
        per = X[:, -1] - X[:, 0]
        ph = float(phase_grad @ u[:-2]) - phase_ref
        return np.concatenate([self.colloc_residual(X, T, self.params(p)), per, [ph]])

    @cached_property
    def _hc(self) -> np.ndarray:
        return np.repeat(self.h, self.ncol)

    def dense_jacobians(self, Xc: np.ndarray, pv: np.ndarray) -> np.ndarray:
        """``f_x`` at the collocation points as a dense (N m, n, n) array (one vectorised call).

        Parameters
        ----------
        Xc : numpy.ndarray (n, N m)
            States at the collocation points.
        pv : numpy.ndarray
            Parameter vector.

        Returns
        -------
        numpy.ndarray (N m, n, n)
            The Jacobians.
        """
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

        Parameters
        ----------
        X : numpy.ndarray (n, nnodes)
            Node values of the orbit.
        T : float
            The period.
        pv : numpy.ndarray
            Parameter vector.
        dp : tuple of int, default ()
            Indices of parameters to differentiate with respect to.

        Returns
        -------
        tuple
            ``(R, C, ...)`` as described above.
        """
        n, m, N = self.n, self.ncol, self.ntst
        nc = N * m
        q = len(dp)
        jk = self._jac
        Xc, dXc = self._colloc_values_and_derivatives(X)
        vals = _kernel_rows(fused_kernel(self.kernels, tuple(dp)), Xc, pv)  # f, f_x, f_p rows
        hc = self._hc
        # G: -h f (the T column) and -h T f_p (parameter columns), point-major rows
        Fs = vals[_f_and_fp_rows(n, jk.nnz, q)].reshape(1 + q, n, nc)
        Fs *= hc
        Fs[1:] *= T
        G = np.negative(Fs.transpose(2, 1, 0)).reshape(N, m * n, 1 + q)
        R = (dXc - T * Fs[0]).T.ravel()
        # C = D (x) I - h T L (x) f_x, assembled in (N, m, n, m+1, n) and viewed as interval blocks
        Jd = np.zeros((nc, n * n))
        if jk.nnz:
            Jd[:, self._jac_flat] = vals[n:n + jk.nnz].T
        hTL = (T * self.h)[:, None, None] * self._basis[3][None]  # (N, m, m+1)
        # the outer products h T L[k, i] f_x(z_jk)[a, b], in the layout (point jk, a, i b): f_x tiled
        # over i (np.repeat) times h T L repeated over b (contiguous rows of (m+1) n; a broadcast multiply or an
        # einsum over the short axes a, i, b costs 1.5-2 times more), then D (x) I minus them
        C = np.repeat(Jd.reshape(nc * n, 1, n), m + 1, axis=1).reshape(nc, n, (m + 1) * n)  # f_x tiled over i
        C *= np.repeat(hTL.reshape(nc, m + 1), n, axis=1)[:, None, :]
        C4 = C.reshape(N, m, n, (m + 1) * n)
        np.subtract(self._DI.reshape(m, n, (m + 1) * n), C4, out=C4)
        return R, C.reshape(N, m * n, (m + 1) * n), G

    @cached_property
    def _jac(self):
        """The model's compiled Jacobian (:attr:`~normalform.model.SystemKernels.jac`), looked up once."""
        return self.kernels.jac

    @cached_property
    def _jac_flat(self) -> np.ndarray:
        """Flat positions ``a n + b`` of the compiled Jacobian entries."""
        idx = self._jac.index
        return idx[:, 0] * self.n + idx[:, 1]

    @cached_property
    def _DI(self) -> np.ndarray:
        """``D[k, i] delta_ab`` as an (m, n, m + 1, n) array."""
        return _derivative_identity(self.ncol, self.n)

    def core_values(self, C: np.ndarray) -> np.ndarray:
        """Values for :attr:`_core_pattern` from the interval blocks.

        Parameters
        ----------
        C : numpy.ndarray
            The interval blocks of :meth:`blocks`.

        Returns
        -------
        numpy.ndarray
            The nonzero values in pattern order.
        """
        return np.concatenate([C.ravel(), np.ones(self.n), -np.ones(self.n)])

    def bordered_pattern(self, extra_cols: int, extra_rows: int) -> "BorderedPattern":
        """A fixed CSC pattern ``[[core, dense columns], [dense rows]]`` for these sizes (cached).

        Parameters
        ----------
        extra_cols : int
            Number of dense columns.
        extra_rows : int
            Number of dense rows.

        Returns
        -------
        BorderedPattern
            The pattern.
        """
        return _bordered_pattern(self.n, self.ncol, self.ntst, extra_cols, extra_rows)

    def jacobian(self, u: np.ndarray, phase_grad: np.ndarray) -> sps.spmatrix:
        """Sparse Jacobian (``size - 1`` rows, ``size`` columns) of :meth:`residual`.

        Filled into a fixed CSC pattern (:class:`BorderedPattern`) built once per mesh.

        Parameters
        ----------
        u : numpy.ndarray (size,)
            The unknown vector ``[x_0, ..., x_last, T, p]``.
        phase_grad : numpy.ndarray
            Gradient of the phase condition.

        Returns
        -------
        scipy.sparse.spmatrix
            The Jacobian.
        """
        X, T, p = self.split(u)
        _, C, G = self.blocks(X, T, self.params(p), (self.pindex,))
        cols = np.zeros((self.size - 2, 2))
        cols[:G.shape[0] * G.shape[1]] = G.reshape(-1, 2)
        rows = np.concatenate([phase_grad, [0.0, 0.0]])[None, :]
        return self.bordered_pattern(2, 1).matrix(self.core_values(C), cols, rows)

    def condensed(self, u: np.ndarray, border: np.ndarray):
        """Residual of the collocation and periodicity rows and a condensed LU of the bordered Jacobian.

        The factorisation is a :class:`~._condensation.CondensedLU` of the Jacobian bordered by
        ``border`` (2 rows over all unknowns).

        Parameters
        ----------
        u : numpy.ndarray (size,)
            The unknown vector ``[x_0, ..., x_last, T, p]``.
        border : numpy.ndarray (2, size)
            The two border rows.

        Returns
        -------
        tuple
            ``(residual, CondensedLU)``.
        """
        return self._condensed(u, border, True)

    def _condensed_blocks(self, C: np.ndarray, G: np.ndarray, border: np.ndarray):
        """A :class:`~._condensation.CondensedLU` from :meth:`blocks` ``C``, ``G`` (any number of
        globals) and ``border`` (as many rows as globals)."""
        return CondensedLU(C[:, :, :self.n], C[:, :, self.n:], G, border)

    def _condensed(self, u: np.ndarray, border: np.ndarray, general: bool):
        """:meth:`condensed`; ``general=False`` defers ``C1_j^-1`` (``CondensedLU._lazy``)."""
        X, T, p = self.split(u)
        R, C, G = self.blocks(X, T, self.params(p), (self.pindex,))
        n = self.n
        make = CondensedLU if general else CondensedLU._lazy
        lu = make(C[:, :, :n], C[:, :, n:], G, border)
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

        Parameters
        ----------
        u : numpy.ndarray (size,)
            The unknown vector ``[x_0, ..., x_last, T, p]``.

        Returns
        -------
        numpy.ndarray (n, n)
            The monodromy matrix.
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
        return _interval_node_indices(self.ncol, self.ntst)

    def interval_coefficients(self, X: np.ndarray) -> np.ndarray:
        """Monomial coefficients in local ``s`` of every interval: (n, NTST, NCOL + 1), low first.

        Parameters
        ----------
        X : numpy.ndarray (n, nnodes)
            Node values of the orbit.

        Returns
        -------
        numpy.ndarray (n, NTST, NCOL + 1)
            The coefficients.
        """
        return np.einsum("ci,nji->njc", self._vander_inv, X[:, self._interval_nodes])

    def evaluate(self, X: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """The piecewise polynomial at times ``tau`` (taken modulo 1): shape (n, len(tau)).

        Parameters
        ----------
        X : numpy.ndarray (n, nnodes)
            Node values of the orbit.
        tau : numpy.ndarray
            Times in units of the period.

        Returns
        -------
        numpy.ndarray (n, len(tau))
            The orbit.
        """
        tau = np.mod(np.asarray(tau, float), 1.0)
        j = np.clip(np.searchsorted(self.mesh, tau, side="right") - 1, 0, self.ntst - 1)
        s = (tau - self.mesh[j]) / self.h[j]
        L = _reference_lagrange_values(self.ncol, s)  # (len, m+1)
        return np.einsum("ti,nti->nt", L, X[:, self._interval_nodes[j]])

    def extrema(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Exact maximum and minimum over the orbit of every state (roots of the derivative).

        In the intervals next to the node of the largest (smallest) value, the critical points
        of the interval polynomials are the eigenvalues of the companion matrices of their
        derivatives (all states in one batched call); the extrema are the largest and
        smallest values there and at the nodes.

        Parameters
        ----------
        X : numpy.ndarray (n, nnodes)
            Node values of the orbit.

        Returns
        -------
        (numpy.ndarray, numpy.ndarray)
            Maximum and minimum of every state.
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
        """``2 |int_0^1 x(tau) exp(-2 pi i tau) dtau|`` per state (Gauss quadrature).

        Parameters
        ----------
        X : numpy.ndarray (n, nnodes)
            Node values of the orbit.

        Returns
        -------
        numpy.ndarray (n,)
            The first-harmonic amplitudes.
        """
        Xc = self.at_colloc(X)
        e = np.exp(-2j * np.pi * self.colloc_times) * self.quad_weights
        return 2.0 * np.abs(Xc @ e)

    def mean(self, X: np.ndarray) -> np.ndarray:
        """Time average of every state over the orbit (Gauss quadrature).

        Parameters
        ----------
        X : numpy.ndarray (n, nnodes)
            Node values of the orbit.

        Returns
        -------
        numpy.ndarray (n,)
            The means.
        """
        return self.at_colloc(X) @ self.quad_weights

    def _monitor_from_coefficients(self, C: np.ndarray, h: np.ndarray) -> np.ndarray:
        """:meth:`error_monitor` from interval coefficients ``C`` (..., n, NTST, NCOL+1) and widths ``h`` (..., NTST)."""
        return self._monitor_from_top(C[..., self.ncol], h)

    def _monitor_from_top(self, top: np.ndarray, h: np.ndarray) -> np.ndarray:
        """:meth:`error_monitor` from the top (degree NCOL) coefficients ``top`` (..., n, NTST) in local ``s``."""
        m = self.ncol
        dm = top * math.factorial(m) / h[..., None, :] ** m  # d^m x / dtau^m, constant per interval
        # differences with the next interval (periodic), divided by the mean width of the two
        hm = 0.5 * (h + _next_interval(h))
        jump = np.abs(_next_interval(dm) - dm) / hm[..., None, :]
        d = 0.5 * (jump + _previous_interval(jump))  # the two jumps at the ends of interval j
        d = np.sqrt(np.sum(d ** 2, axis=-2))
        return d * h ** (m + 1)

    # ---------------------------------------------------------------- mesh
    def error_monitor(self, X: np.ndarray) -> np.ndarray:
        """Per-interval estimate of ``|x^(NCOL+1)|`` from jumps of the NCOL-th derivative.

        The NCOL-th derivative of the interval polynomial is a constant per interval;
        differences between neighbours divided by the mean width approximate the
        ``(NCOL+1)``-th derivative (the monitor of AUTO's adaptive mesh, Russell & Christiansen
        1978, SIAM J. Numer. Anal. 15, 59-80).  Returns the local error indicator
        ``h_j^(NCOL+1) |x^(NCOL+1)|_j`` (in tau units) per interval.

        Parameters
        ----------
        X : numpy.ndarray (n, nnodes)
            Node values of the orbit.

        Returns
        -------
        numpy.ndarray (NTST,)
            The local error indicator of every interval.
        """
        # only the top coefficient of each interval polynomial enters: one row of V^-1
        top = X[:, self._interval_nodes] @ self._vander_inv[self.ncol]
        return self._monitor_from_top(top, self.h)

    def adapted_mesh(self, X: np.ndarray, ntst: int | None = None) -> np.ndarray:
        """A mesh equidistributing ``|x^(NCOL+1)|^(1/(NCOL+1))`` (de Boor's criterion).

        Parameters
        ----------
        X : numpy.ndarray (n, nnodes)
            Node values of the orbit.
        ntst : int, optional
            Number of intervals of the new mesh (default: the same).

        Returns
        -------
        numpy.ndarray (ntst + 1,)
            The new mesh.
        """
        ntst = self.ntst if ntst is None else ntst
        m = self.ncol
        ind = self.error_monitor(X) / self.h ** (m + 1)
        dens = ind ** (1.0 / (m + 1))
        dens = np.maximum(dens, 1e-3 * max(dens.max(), 1e-300) + 1e-300)
        # keep a floor so the mesh never empties a region
        dens = dens + 0.05 * np.sum(dens * self.h)
        cum = np.concatenate([[0.0], np.cumsum(dens * self.h)])
        cum /= cum[-1]
        new = np.interp(_uniform_points(ntst + 1), cum, self.mesh)
        new[0], new[-1] = 0.0, 1.0
        return new

    def remesh(self, X: np.ndarray, mesh: np.ndarray) -> "Collocation":
        """The same discretisation on another mesh.

        Parameters
        ----------
        X : numpy.ndarray (n, nnodes)
            Node values of the orbit.
        mesh : numpy.ndarray
            The new mesh.

        Returns
        -------
        Collocation
            The discretisation on ``mesh``.
        """
        return Collocation(self.kernels, self.pvec, self.pindex, np.asarray(mesh, float), self.ncol)

    def interpolate_to(self, X: np.ndarray, other: "Collocation") -> np.ndarray:
        """Node values of this orbit on the nodes of ``other``.

        Parameters
        ----------
        X : numpy.ndarray (n, nnodes)
            Node values of the orbit.
        other : Collocation
            The target discretisation.

        Returns
        -------
        numpy.ndarray (n, other.nnodes)
            The node values.
        """
        return np.concatenate([self.evaluate(X, other.node_times[:-1]), X[:, -1:]], axis=1)

    @staticmethod
    def _orbit_measures(colls, X: np.ndarray) -> dict:
        """Half-range amplitude, first harmonic, mean and largest mesh error of many orbits at once.

        ``colls[i]`` is the discretisation of orbit ``i`` (all with the same ``ntst`` and
        ``ncol``; the meshes may differ) and ``X`` (P, n, nnodes) its node values.  Row ``i``
        of each result is what :meth:`extrema` (half range), :meth:`first_harmonic`,
        :meth:`mean` and :meth:`error_monitor` (its maximum) give for orbit ``i``: the
        interval polynomials are mesh-free (local ``s``) and batched over all orbits; the mesh
        enters through the stacked widths and quadrature weights.
        """
        c0 = colls[0]
        P, n, nodes = X.shape
        mx, mn = c0.extrema(X.reshape(P * n, nodes))
        h = np.array([c.h for c in colls])  # (P, NTST)
        w = np.array([c.quad_weights for c in colls])  # (P, NTST NCOL)
        e = np.exp(-2j * np.pi * np.array([c.colloc_times for c in colls])) * w
        Xi = X[:, :, c0._interval_nodes]  # (P, n, NTST, NCOL + 1)
        Xc = (Xi @ c0._basis[3].T).reshape(P, n, -1)  # values at the Gauss points
        coef = np.einsum("ci,pnji->pnjc", c0._vander_inv, Xi)
        return dict(amplitude=(0.5 * (mx - mn)).reshape(P, n),
                    harmonic=2.0 * np.abs(np.einsum("pnc,pc->pn", Xc, e)),
                    mean=np.einsum("pnc,pc->pn", Xc, w),
                    mesh_error=c0._monitor_from_coefficients(coef, h).max(axis=-1))
