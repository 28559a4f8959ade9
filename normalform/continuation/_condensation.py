"""Condensation of parameters: the Newton systems of periodic-orbit collocation, solved fast.

The bordered collocation Jacobian of a periodic orbit (:class:`~._collocation.Collocation`),
with ``k`` global unknowns (the period, the parameter, ...) and ``k`` border rows (the phase
condition, the pseudo-arclength condition, ...), has on mesh interval ``j`` the block row

    C0_j x_{j,0} + C1_j [x_{j,1}; ...; x_{j,NCOL}] + G_j g = r_j

(``C0_j``: ``n NCOL x n``, ``C1_j``: ``n NCOL x n NCOL``; the last node of interval ``j`` is
the first of interval ``j + 1``).  As in AUTO (Doedel, Keller & Kernevez 1991, Int. J.
Bifurcation Chaos 1, 745-772, Sec. 3; the AUTO-07P manual, "condensation of parameters")
the interior nodes are eliminated interval by interval:

    [x_{j,1}; ...; x_{j,NCOL}] = C1_j^-1 (r_j - C0_j x_{j,0} - G_j g),              (C)

a batched dense solve over all intervals at once.  What is left is a system in the mesh
values ``b_j = x_{j,0}`` (``j = 0..NTST``) and ``g`` only,

    P_j b_j + b_{j+1} + K_j g = e_j,   b_NTST - b_0 = r_per,   border rows,        (R)

with ``[P_j, K_j] = C1_j^-1 [C0_j, G_j]`` restricted to the last node.  It has
``n (NTST + 1) + k`` unknowns (a quarter of the full system for NCOL = 4) and a
block-bidiagonal pattern fixed for a mesh (built once, filled in place).  It is factorised
with partial pivoting, so that, unlike single shooting, the elimination stays stable for
strongly stable or unstable orbits: by LAPACK ``getrf`` on the dense matrix up to
:data:`_DENSE_MAX` unknowns (at NTST = 40 and n <= 4 that is faster than SuperLU's set-up),
by SuperLU beyond.  One factorisation serves every right-hand side (Newton steps, the
tangent, chord iterations), and the transfer matrices ``-P_j`` multiply to the monodromy
matrix (the collocation approximation of the fundamental matrix, Fairgrieve & Jepson 1991,
SIAM J. Numer. Anal. 28, 1446-1462), so the Floquet multipliers come with the
factorisation.

Cost.  (C) needs ``Y_j = C1_j^-1 [C0_j, G_j]`` and, for a right-hand side that does not
vanish on the collocation rows, ``C1_j^-1 r_j``; the corrector's Newton systems are of that
kind and are solved with the stored inverses ``C1_j^-1`` (one batched matrix product per
solve).  The tangent (``J t = e_last``) and the Sherman-Morrison-Woodbury columns of a
border change have right-hand sides that vanish there, so a factorisation made for them
(``general=False``: the one at a converged point) solves for ``Y`` only (LU of each
``C1_j`` with ``n + k`` right-hand sides, about half the work of the inverse at n = 6) and
forms ``C1_j^-1`` when a general right-hand side first comes.
"""

from __future__ import annotations

import functools
from functools import cached_property

import numpy as np
import scipy.sparse as sps
import scipy.sparse.linalg as spla
from scipy.linalg import lapack

__all__ = ["ReducedPattern", "reduced_pattern", "CondensedLU"]

#: Condensed systems with at most this many unknowns are factorised densely (LAPACK getrf).
#: Measured on the periodic-orbit benchmarks (NTST = 40): dense 36 us vs SuperLU 140 us at
#: 84 unknowns (n = 2), about equal at 166 (n = 4), SuperLU ahead from 248 (n = 6) on.
_DENSE_MAX = 200


class ReducedPattern:
    """The fixed pattern of the condensed system (R) for ``(ntst, n, k)``; data filled in place.

    Unknowns ``[b_0, ..., b_NTST, g]``; rows ``[interval equations (n NTST), periodicity (n),
    border rows (k)]``.  Blocks are dense: ``P_j`` (``n x n``) and the identity on the
    interval rows, the ``K_j`` columns, the periodicity identities and dense border rows.
    The entries are addressed both in a CSC matrix (for SuperLU) and in a dense
    column-major array (for LAPACK, when ``size <= _DENSE_MAX``).
    """

    def __init__(self, ntst: int, n: int, k: int):
        self.ntst, self.n, self.k = ntst, n, k
        N = ntst
        size = n * (N + 1) + k
        self.size = size
        rows, cols = [], []
        # slot groups, in the order the values are supplied:
        j = np.arange(N)[:, None, None]
        a = np.arange(n)[None, :, None]
        b = np.arange(n)[None, None, :]
        # P_j: rows j n + a, cols j n + b                        (N, n, n)
        rows.append((j * n + a + 0 * b).ravel())
        cols.append((j * n + b + 0 * a).ravel())
        # identity on b_{j+1}: rows j n + a, cols (j + 1) n + a   (N, n)
        jj = np.arange(N)[:, None]
        aa = np.arange(n)[None, :]
        rows.append((jj * n + aa).ravel())
        cols.append(((jj + 1) * n + aa).ravel())
        # K_j: rows j n + a, cols n (N + 1) + c                  (N, n, k)
        c = np.arange(k)[None, None, :]
        rows.append((j * n + a + 0 * c).ravel())
        cols.append((n * (N + 1) + c + 0 * a + 0 * j).ravel())
        # periodicity: rows N n + a: +1 on b_N, -1 on b_0          (n) + (n)
        ar = np.arange(n)
        rows.append(N * n + ar)
        cols.append(N * n + ar)
        rows.append(N * n + ar)
        cols.append(ar)
        # border rows: dense over all columns                      (k, size)
        rr = np.arange(k)[:, None]
        cc = np.arange(size)[None, :]
        rows.append((n * (N + 1) + rr + 0 * cc).ravel())
        cols.append((cc + 0 * rr).ravel())
        R = np.concatenate(rows)
        Cc = np.concatenate(cols)
        # CSC order: sort by column, then row
        order = np.lexsort((R, Cc))
        self.indices = R[order].astype(np.int32)
        counts = np.bincount(Cc, minlength=size)
        self.indptr = np.concatenate([[0], np.cumsum(counts)]).astype(np.int32)
        # position in the CSC data of the q-th supplied value
        self.where = np.empty(R.size, dtype=np.intp)
        self.where[order] = np.arange(R.size)
        self.nnz = R.size
        # the constant entries (identities) and the slots of P, K and the border rows
        nP, nI, nK = N * n * n, N * n, N * n * k
        self._slots = (slice(0, nP), slice(nP + nI, nP + nI + nK), slice(nP + nI + nK + 2 * n, R.size))
        self._const = np.zeros(R.size)
        self._const[nP:nP + nI] = 1.0
        self._const[nP + nI + nK:nP + nI + nK + n] = 1.0
        self._const[nP + nI + nK + n:nP + nI + nK + 2 * n] = -1.0
        self.dense = size <= _DENSE_MAX
        self._flat_f = Cc * size + R  # position in the column-major dense matrix

    def _values(self, P: np.ndarray, K: np.ndarray, border: np.ndarray) -> np.ndarray:
        """The entries, in supply order, from ``P`` (N, n, n), ``K`` (N, n, k), ``border`` (k, size)."""
        vals = self._const.copy()
        sP, sK, sB = self._slots
        vals[sP] = P.ravel()
        vals[sK] = K.ravel()
        vals[sB] = border.ravel()
        return vals

    def matrix(self, P: np.ndarray, K: np.ndarray, border: np.ndarray) -> sps.csc_matrix:
        """The condensed matrix (CSC) from ``P`` (N, n, n), ``K`` (N, n, k) and ``border`` (k, size).

        One matrix object per pattern, its ``data`` overwritten in place (no index checks).
        """
        vals = self._values(P, K, border)
        M = self.__dict__.get("_M")
        if M is None:
            M = self._M = sps.csc_matrix((np.zeros(self.nnz), self.indices, self.indptr), shape=(self.size, self.size))
            M.has_canonical_format = True
        M.data[self.where] = vals
        return M

    def _dense_matrix(self, P: np.ndarray, K: np.ndarray, border: np.ndarray) -> np.ndarray:
        """The condensed matrix as a new dense column-major array (LAPACK's layout)."""
        buf = np.zeros(self.size * self.size)
        buf[self._flat_f] = self._values(P, K, border)
        return buf.reshape((self.size, self.size), order="F")


@functools.lru_cache(maxsize=32)
def reduced_pattern(ntst: int, n: int, k: int) -> ReducedPattern:
    """The (cached) pattern for these sizes; it does not depend on the mesh."""
    return ReducedPattern(ntst, n, k)


class CondensedLU:
    """A factorisation of the bordered collocation Jacobian by condensation of parameters.

    Parameters
    ----------
    C0 : ndarray (N, m n, n)
        Collocation-row block acting on the first node of each interval.
    C1 : ndarray (N, m n, m n)
        Block acting on the other ``m`` nodes of the interval (its last node is the next
        interval's first).
    G : ndarray (N, m n, k)
        Collocation-row entries of the ``k`` global unknowns.
    border : ndarray (k, n (N m + 1) + k)
        The ``k`` border rows over all unknowns (node-major, then the globals); the
        periodicity rows ``x_last - x_0`` are built in.
    pattern : ReducedPattern, optional
        Reused between calls with the same ``(N, n, k)``.

    The full system has ``n (N m + 1) + k`` unknowns ordered ``[x_0, ..., x_{Nm}, g]`` and
    rows ``[collocation (N m n), periodicity (n), border (k)]``, as
    :meth:`~._collocation.Collocation.jacobian` builds it.  This constructor forms the
    inverses ``C1_j^-1`` at once (Newton right-hand sides will come); :meth:`_lazy` builds the
    factorisation without them, for right-hand sides that vanish on the collocation rows
    (module docstring, "Cost").
    """

    def __init__(self, C0, C1, G, border, pattern: ReducedPattern | None = None):
        self._build(C0, C1, G, border, pattern, True)

    @classmethod
    def _lazy(cls, C0, C1, G, border, pattern: ReducedPattern | None = None) -> "CondensedLU":
        """The factorisation with ``C1_j^-1`` formed only when a general right-hand side comes."""
        self = cls.__new__(cls)
        self._build(C0, C1, G, border, pattern, False)
        return self

    def _build(self, C0, C1, G, border, pattern, general: bool) -> None:
        N, mn, n = C0.shape
        k = G.shape[2]
        m = mn // n
        self.N, self.m, self.n, self.k = N, m, n, k
        self.G = G
        self._C1 = C1
        C0G = np.concatenate([C0, G], axis=2)  # (N, mn, n + k)
        if general:
            self.__dict__["Ci"] = Ci = np.linalg.inv(C1)
            Y = Ci @ C0G
        else:
            Y = np.linalg.solve(C1, C0G)  # (C) for [C0, G]
        self.Y = Y
        self.Y0, self.YG = Y[:, :, :n], Y[:, :, n:]  # (N, mn, n), (N, mn, k)
        if pattern is None or (pattern.ntst, pattern.n, pattern.k) != (N, n, k):
            pattern = reduced_pattern(N, n, k)
        self.pattern = pattern
        self.border = border
        # border entries on the interior nodes of each interval, (k, N, m n); the right node of
        # interval j is b_{j+1}, not eliminated, so its entries are zeroed
        nodes = N * m + 1
        bn = border[:, :-k].reshape(k, nodes, n)
        rho = bn[:, 1:, :].reshape(k, N, mn).copy()
        rho[:, :, -n:] = 0.0
        self._rho_flat = rho.reshape(k, -1)
        # reduced border rows (R): the border minus its interior part eliminated by (C)
        RY = np.matmul(rho.transpose(1, 0, 2), Y)  # (N, k, n + k)
        red = np.empty((k, pattern.size))
        red_b = red[:, :(N + 1) * n].reshape(k, N + 1, n)
        red_b[:] = bn[:, ::m, :]
        red_b[:, :N, :] -= RY[:, :, :n].transpose(1, 0, 2)
        red[:, (N + 1) * n:] = border[:, -k:] - RY[:, :, n:].sum(axis=0)
        self.P = P = Y[:, -n:, :n]
        K = Y[:, -n:, n:]
        if pattern.dense:
            lu, piv, info = lapack.dgetrf(pattern._dense_matrix(P, K, red), overwrite_a=True)
            if info != 0:
                raise RuntimeError("singular condensed system")
            self._getrf = (lu, piv)
        else:
            self.lu = spla.splu(pattern.matrix(P, K, red), permc_spec="COLAMD", diag_pivot_thresh=0.1)

    @cached_property
    def Ci(self) -> np.ndarray:
        """``C1_j^-1`` (N, m n, m n), formed on first use when ``general=False``."""
        return np.linalg.inv(self._C1)

    @property
    def size(self) -> int:
        return self.n * (self.N * self.m + 1) + self.k

    def _reduced_solve(self, rhs: np.ndarray) -> np.ndarray:
        if self.pattern.dense:
            z, info = lapack.dgetrs(*self._getrf, rhs)
            return z
        return self.lu.solve(rhs)

    def solve(self, r: np.ndarray) -> np.ndarray:
        """Solve the full system ``J du = r`` (``r`` of length :attr:`size`)."""
        N, m, n, k = self.N, self.m, self.n, self.k
        mn = m * n
        nc = N * mn
        rhs = np.empty(self.pattern.size)
        rc = r[:nc]
        if rc.any():
            y = np.matmul(self.Ci, rc.reshape(N, mn, 1)).reshape(N, mn)  # C1^-1 r_j, (C)
            rhs[:N * n] = y[:, -n:].ravel()
            rhs[(N + 1) * n:] = r[nc + n:] - self._rho_flat @ y.ravel()
        else:  # the tangent, the Sherman-Morrison-Woodbury columns: (C) needs Y only
            y = None
            rhs[:N * n] = 0.0
            rhs[(N + 1) * n:] = r[nc + n:]
        rhs[N * n:(N + 1) * n] = r[nc:nc + n]
        z = self._reduced_solve(rhs)
        if not np.isfinite(z).all():
            raise RuntimeError("singular condensed system")
        # back substitution (C): interior nodes y_j - Y_j [b_j; g]
        bg = np.empty((N, n + k, 1))
        bg[:, :n, 0] = z[:N * n].reshape(N, n)
        bg[:, n:, 0] = z[(N + 1) * n:]
        loc = np.matmul(self.Y, bg).reshape(nc)
        out = np.empty(self.size)
        out[:n] = z[:n]
        if y is None:
            np.negative(loc, out=out[n:n + nc])
        else:
            np.subtract(y.reshape(nc), loc, out=out[n:n + nc])
        out[n + nc:] = z[(N + 1) * n:]
        return out

    @cached_property
    def monodromy(self) -> np.ndarray:
        """Product of the interval transfer matrices ``-P_{N-1} ... -P_0`` (n x n)."""
        return chain_product(-self.P)

    def transfer(self) -> np.ndarray:
        """``-C1_j^-1 C0_j`` (N, m n, n): the variational solution on interval ``j`` from its first node."""
        return -self.Y0


def chain_product(M: np.ndarray) -> np.ndarray:
    """``M[N-1] @ ... @ M[1] @ M[0]`` by pairwise (tree) products, vectorised per level."""
    M = np.asarray(M)
    while M.shape[0] > 1:
        if M.shape[0] % 2:
            last = M[-1:]
            M = np.concatenate([M[1:-1:2] @ M[0:-1:2], last]) if M.shape[0] > 1 else M
        else:
            M = M[1::2] @ M[0::2]
    return M[0]
