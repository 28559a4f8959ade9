"""Condensation of parameters: the Newton systems of periodic-orbit collocation, solved fast.

The bordered collocation Jacobian of a periodic orbit (:class:`~.collocation.Collocation`),
with ``k`` global unknowns (the period, the parameter, ...) and ``k`` border rows (the phase
condition, the pseudo-arclength condition, ...), has on mesh interval ``j`` the block row

    C0_j x_{j,0} + C1_j [x_{j,1}; ...; x_{j,NCOL}] + G_j g = r_j

(``C0_j``: ``n NCOL x n``, ``C1_j``: ``n NCOL x n NCOL``; the last node of interval ``j`` is
the first of interval ``j + 1``).  As in AUTO (Doedel, Keller & Kernevez 1991, Int. J.
Bifurcation Chaos 1, 745-772, Sec. 3; the AUTO-07P manual, "condensation of parameters")
the interior nodes are eliminated interval by interval:

    [x_{j,1}; ...; x_{j,NCOL}] = C1_j^-1 (r_j - C0_j x_{j,0} - G_j g),

a batched dense solve over all intervals at once.  What is left is a system in the mesh
values ``b_j = x_{j,0}`` (``j = 0..NTST``) and ``g`` only,

    P_j b_j + b_{j+1} + K_j g = e_j,   b_NTST - b_0 = r_per,   border rows,

with ``P_j = C1_j^-1 C0_j`` restricted to the last node.  It has ``n (NTST + 1) + k``
unknowns (a quarter of the full system for NCOL = 4), a block-bidiagonal pattern that is
fixed for a mesh (built once, filled in place) and is factorised by SuperLU with partial
pivoting, so that, unlike single shooting, the elimination stays stable for strongly
stable or unstable orbits.  One factorisation serves every right-hand side (Newton steps,
the tangent, chord iterations), and the transfer matrices ``-P_j`` multiply to the
monodromy matrix (the collocation approximation of the fundamental matrix, Fairgrieve &
Jepson 1991, SIAM J. Numer. Anal. 28, 1446-1462), so the Floquet multipliers come with the
factorisation.
"""

from __future__ import annotations

import functools
from functools import cached_property

import numpy as np
import scipy.sparse as sps
import scipy.sparse.linalg as spla

__all__ = ["ReducedPattern", "reduced_pattern", "CondensedLU"]


class ReducedPattern:
    """The fixed CSC pattern of the condensed system for ``(ntst, n, k)``; data filled in place.

    Unknowns ``[b_0, ..., b_NTST, g]``; rows ``[interval equations (n NTST), periodicity (n),
    border rows (k)]``.  Blocks are dense: ``P_j`` (``n x n``) and the identity on the
    interval rows, the ``K_j`` columns, the periodicity identities and dense border rows.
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
        self._group_sizes = [r.size for r in rows]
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
        self._id_n = np.ones(N * n)
        self._per = np.concatenate([np.ones(n), -np.ones(n)])

    def matrix(self, P: np.ndarray, K: np.ndarray, border: np.ndarray) -> sps.csc_matrix:
        """The condensed matrix from ``P`` (N, n, n), ``K`` (N, n, k) and ``border`` (k, size).

        One matrix object per pattern, its ``data`` overwritten in place (no index checks).
        """
        vals = np.concatenate([P.ravel(), self._id_n, K.ravel(), self._per, border.ravel()])
        M = self.__dict__.get("_M")
        if M is None:
            M = self._M = sps.csc_matrix((np.zeros(self.nnz), self.indices, self.indptr), shape=(self.size, self.size))
            M.has_canonical_format = True
        M.data[self.where] = vals
        return M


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
    :meth:`~.collocation.Collocation.jacobian` builds it.
    """

    def __init__(self, C0, C1, G, border, pattern: ReducedPattern | None = None):
        N, mn, n = C0.shape
        k = G.shape[2]
        m = mn // n
        self.N, self.m, self.n, self.k = N, m, n, k
        self.G = G
        self.Ci = np.linalg.inv(C1)  # (N, mn, mn): C1 is the local collocation IVP matrix
        Y = self.Ci @ np.concatenate([C0, G], axis=2)
        self.Y0, self.YG = Y[:, :, :n], Y[:, :, n:]  # (N, mn, n), (N, mn, k)
        nodes = N * m + 1
        self.border = border
        bn = border[:, :-k].reshape(k, nodes, n)
        # border entries on the interior nodes of each interval (the right node of interval j
        # is b_{j+1}, not eliminated), (k, N, m n)
        rho_int = bn[:, 1:, :].reshape(k, N, m * n).copy()
        rho_int[:, :, -n:] = 0.0
        self._rho_int = rho_int
        self._rho_flat = rho_int.reshape(k, -1)
        # reduced border rows: on b_j (j = 0..N), on g
        red = bn[:, ::m, :].copy()
        red[:, :N, :] -= (rho_int.transpose(1, 0, 2) @ Y[:, :, :n]).transpose(1, 0, 2)
        redg = border[:, -k:] - self._rho_flat @ Y[:, :, n:].reshape(N * mn, k)
        red_border = np.concatenate([red.reshape(k, -1), redg], axis=1)
        if pattern is None or (pattern.ntst, pattern.n, pattern.k) != (N, n, k):
            pattern = reduced_pattern(N, n, k)
        self.pattern = pattern
        P = self.Y0[:, -n:, :]
        K = self.YG[:, -n:, :]
        self.P = P
        self.lu = spla.splu(pattern.matrix(P, K, red_border), permc_spec="COLAMD", diag_pivot_thresh=0.1)

    @property
    def size(self) -> int:
        return self.n * (self.N * self.m + 1) + self.k

    def solve(self, r: np.ndarray) -> np.ndarray:
        """Solve the full system ``J du = r`` (``r`` of length :attr:`size`)."""
        N, m, n = self.N, self.m, self.n
        nc = N * m * n
        y = (self.Ci @ r[:nc].reshape(N, m * n, 1))[:, :, 0]  # C1^-1 r_j
        rhs = np.empty(self.pattern.size)
        rhs[:N * n] = y[:, -n:].ravel()
        rhs[N * n:(N + 1) * n] = r[nc:nc + n]
        rhs[(N + 1) * n:] = r[nc + n:] - self._rho_flat @ y.ravel()
        z = self.lu.solve(rhs)
        if not np.all(np.isfinite(z)):
            raise RuntimeError("singular condensed system")
        b = z[:(N + 1) * n].reshape(N + 1, n)
        g = z[(N + 1) * n:]
        loc = y - (self.Y0 @ b[:N, :, None])[:, :, 0] - self.YG @ g
        X = np.empty((N * m + 1, n))
        X[0] = b[0]
        X[1:] = loc.reshape(N * m, n)
        return np.concatenate([X.ravel(), g])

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
