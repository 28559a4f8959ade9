"""Generalised modal analysis: Jordan chains, left/right modal matrices, modal controllability.

Paper 000 (Wang et al., OCAM 41 (2020)), Sections 2 and 3.2, equations (7)-(9) and (19)-(26):

    A U = U J,    A^H V = V J^H,    V^H U = I,

with J in Jordan form.  A Jordan block of size m for the eigenvalue lambda is spanned by a chain
u_1, ..., u_m with (A - lambda I) u_1 = 0 and (A - lambda I) u_{k+1} = u_k, i.e. the block is
[[lambda, 1, 0, ...], [0, lambda, 1, ...], ...] (ones on the super-diagonal).

Numerically the chains are *never* taken from ``numpy.linalg.eig``: at a defective point it splits
the multiple eigenvalue by ~sqrt(machine epsilon) and returns an almost singular eigenvector matrix.
Instead, eigenvalues are clustered, an orthonormal basis of each cluster's invariant subspace is
obtained from an ordered Schur decomposition, and the Jordan structure of the (nilpotent) restriction
is decided from the ranks of its powers by SVD with a user-settable tolerance.  The exact variant
(:func:`jordan_chains_exact`) uses SymPy.

The freedom in a chain is U_block -> U_block T with T upper-triangular Toeplitz (T commutes with the
Jordan block); two normalisations are offered:

``"unit"``
    ||u_1|| = 1, u_k orthogonal to u_1 for k >= 2, the largest-modulus entry of u_1 real positive.
``"paper"``
    The normalisation printed in (92): ||u_m|| = 1, u_m orthogonal to u_1..u_{m-1},
    u_k = (A - lambda I)^{m-k} u_m, the largest-modulus entry of u_1 real and positive.

For a real matrix the chain of the conjugate eigenvalue is the complex conjugate of the chain, and
blocks are ordered: upper half-plane eigenvalues (by decreasing imaginary part), then their
conjugates in the same order, then real eigenvalues (by increasing real part).  The same ordering is
applied to complex matrices whose spectrum is symmetric (as the closed-loop H1 of (55)).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np
import scipy.linalg as sl
import sympy as sp

from .._frozen import FrozenResult
from .. import config as _config
from ..errors import ControlDesignError, IllConditionedWarning, ModelError

__all__ = [
    "JordanBlock",
    "ModalBasis",
    "ModalControllability",
    "jordan_chains",
    "jordan_chains_exact",
    "ExactModalBasis",
    "modal_controllability",
    "admissible_transform",
    "puiseux_coefficient",
]

NORMALIZATIONS = ("unit", "paper", "none")


def _fmt(z: complex, digits: int = 8) -> str:
    z = complex(z)
    if abs(z.imag) <= 1e-14 * max(1.0, abs(z.real)):
        return f"{z.real:.{digits}g}"
    if abs(z.real) <= 1e-14 * max(1.0, abs(z.imag)):
        return f"{z.imag:.{digits}g}j"
    return f"{z.real:.{digits}g}{z.imag:+.{digits}g}j"


def _fmt_matrix(M: np.ndarray, digits: int = 6) -> str:
    M = np.atleast_2d(M)
    rows = ["  [" + ", ".join(_fmt(v, digits) for v in row) + "]" for row in M]
    return "\n".join(rows)


@dataclass(repr=False, frozen=True)
class JordanBlock(FrozenResult):
    """One Jordan block of J (paper 000, (9)): eigenvalue, size and the columns of U it occupies.

    Parameters
    ----------
    eigenvalue : complex
        The eigenvalue.
    size : int
        Length m of the chain u_1..u_m (1 for a semi-simple eigenvalue).
    columns : tuple of int
        Indices of u_1..u_m in U (and of v_1..v_m in V); ``columns[-1]`` is the position of the
        last chain vector, whose entry of b1 decides controllability (Section 3.2).
    conjugate : int or None, default None
        Index (in ``ModalBasis.blocks``) of the block of the conjugate eigenvalue, if paired.

    Examples
    --------
    >>> from normalform.control import JordanBlock
    >>> blk = JordanBlock(0.6731888j, 2, (0, 1), conjugate=1)
    >>> blk.size, blk.last
    (2, 1)
    """

    eigenvalue: complex
    size: int
    columns: tuple[int, ...]
    conjugate: int | None = None

    @property
    def last(self) -> int:
        """Column of the last chain vector u_m (its entry of b1 decides controllability).

        Returns
        -------
        int
            ``columns[-1]``.
        """
        return self.columns[-1]


@dataclass(repr=False, frozen=True)
class ModalBasis(FrozenResult):
    """Right and left generalised modal matrices of A, paper 000, (7), (19)-(23).

    Built by :func:`jordan_chains` (or :meth:`ExactModalBasis.numeric`).

    Parameters
    ----------
    A : ndarray
        The matrix analysed.
    U, V : ndarray
        Right and left modal matrices, A U = U J, A^H V = V J^H, V^H U = I.
    J : ndarray
        Jordan form (ones on the super-diagonal of each block), (8)-(9).
    blocks : tuple of JordanBlock
        The Jordan blocks, in the order of the columns of U.
    normalization : str
        ``"unit"``, ``"paper"`` or ``"none"`` (see the module docstring), or ``"transformed"``
        after :meth:`transformed`.
    tol, cluster_tol : float
        Rank tolerance (relative to max(1, ||A||)) and eigenvalue-clustering radius used.
    residual : float
        ||A U - U J|| / (||A|| ||U||), a diagnostic (small at a genuinely defective point; equal to
        the neglected splitting when a near-defective cluster is treated as a Jordan block).
    biorthogonality_error : float
        ||V^H U - I||.
    condition : float
        2-norm condition number of U (large near, but not at, a defective point).
    rank_singular_values : tuple, default ()
        Per cluster, the singular values of the powers of the restricted nilpotent part used for the
        rank decisions (diagnostic: shows how clear-cut the decisions were).
    warnings : tuple of str, default ()
        Ill-conditioning messages (also issued as :class:`IllConditionedWarning`).

    Examples
    --------
    >>> from normalform.oracles import paper000_airfoil
    >>> A, b, Q = paper000_airfoil()  # paper 000: the airfoil at p_c (88), pitch moment (95), weights (97)
    >>> from normalform.control import jordan_chains
    >>> basis = jordan_chains(A, normalization="paper", tol=1e-6, cluster_tol=1e-3)
    >>> [(blk.size, round(blk.eigenvalue.imag, 8)) for blk in basis.blocks]
    [(2, 0.67318887), (2, -0.67318887)]
    >>> basis.is_semisimple, basis.residual < 1e-8
    (False, True)
    """

    A: np.ndarray
    U: np.ndarray
    V: np.ndarray
    J: np.ndarray
    blocks: tuple[JordanBlock, ...]
    normalization: str
    tol: float
    cluster_tol: float
    residual: float
    biorthogonality_error: float
    condition: float
    rank_singular_values: tuple = field(default=(), repr=False)
    warnings: tuple[str, ...] = ()

    @property
    def n(self) -> int:
        """Dimension of A.

        Returns
        -------
        int
            Number of rows of A.
        """
        return self.A.shape[0]

    @property
    def eigenvalues(self) -> np.ndarray:
        """Diagonal of J, in the order of the columns of U.

        Returns
        -------
        ndarray
            The eigenvalues, repeated by block size.
        """
        return np.diag(self.J).copy()

    @property
    def is_semisimple(self) -> bool:
        """True when every block has size 1 (A diagonalisable).

        Returns
        -------
        bool
            Whether A is diagonalisable.
        """
        return all(b.size == 1 for b in self.blocks)

    @property
    def modal_matrix(self) -> np.ndarray:
        """V^H A U: equals J up to :attr:`residual`; used where exactness matters (Potter).

        Returns
        -------
        ndarray
            The modal form of A.
        """
        return self.V.conj().T @ self.A @ self.U

    def modal_input(self, b: Any) -> np.ndarray:
        """The modal input b1 = V^H b of (26).

        Parameters
        ----------
        b : array_like (n,) or (n, r)
            Input vector or matrix.

        Returns
        -------
        ndarray
            b1.
        """
        return self.V.conj().T @ np.asarray(b)

    def controllability(self, b: Any, tol: float = 1e-9) -> "ModalControllability":
        """Controllability of every Jordan block by the input b (Section 3.2).

        Parameters
        ----------
        b : array_like (n,) or (n, r)
            Input vector or matrix.
        tol : float, default 1e-9
            Relative threshold of :func:`modal_controllability`.

        Returns
        -------
        ModalControllability
            Per block, the decisive entry of b1 and the verdict.
        """
        return modal_controllability(self, b, tol=tol)

    def transformed(self, T: Any, check: bool = True) -> "ModalBasis":
        """The same Jordan form with U -> U T (T must commute with J), V -> V T^{-H}.

        Use it to change normalisations; invariants of the control design must not change.

        Parameters
        ----------
        T : array_like (n, n)
            A matrix commuting with J (:func:`admissible_transform`).
        check : bool, default True
            Check that T commutes with J.

        Returns
        -------
        ModalBasis
            The basis with normalisation ``"transformed"``.

        Raises
        ------
        ControlDesignError
            T does not commute with J.
        """
        T = np.asarray(T, dtype=complex)
        if check:
            comm = np.linalg.norm(T @ self.J - self.J @ T) / max(1.0, np.linalg.norm(T) * np.linalg.norm(self.J))
            if comm > 1e-10:
                raise ControlDesignError(
                    f"T does not commute with J (relative commutator {comm:.2e}); an admissible change of "
                    "normalisation is block diagonal with upper-triangular Toeplitz blocks "
                    "(see normalform.control.admissible_transform)."
                )
        U = self.U @ T
        V = np.linalg.inv(U).conj().T
        return _finish(self.A, U, V, self.J, self.blocks, "transformed", self.tol, self.cluster_tol,
                       self.rank_singular_values, self.warnings)

    def __str__(self) -> str:
        lines = [f"ModalBasis (normalization={self.normalization!r}, n={self.n})"]
        for k, blk in enumerate(self.blocks):
            conj = f", conjugate of block {blk.conjugate}" if blk.conjugate is not None else ""
            lines.append(f"  block {k}: lambda = {_fmt(blk.eigenvalue, 12)}, size {blk.size}, columns {list(blk.columns)}{conj}")
        lines.append("U =")
        lines.append(_fmt_matrix(self.U))
        lines.append("V =")
        lines.append(_fmt_matrix(self.V))
        lines.append(
            f"diagnostics: ||AU-UJ||/(||A|| ||U||) = {self.residual:.2e}, ||V^H U - I|| = {self.biorthogonality_error:.2e}, "
            f"cond(U) = {self.condition:.3g}"
        )
        for w in self.warnings:
            lines.append(f"warning: {w}")
        return "\n".join(lines)


@dataclass(repr=False, frozen=True)
class ModalControllability(FrozenResult):
    """Controllability of each Jordan block by the input, paper 000, Section 3.2.

    A Jordan block is controllable iff the entry of b1 = V^H b at its *last* chain vector is non-zero
    (for several blocks of one eigenvalue: those rows of b1 must be linearly independent).

    Parameters
    ----------
    b1 : ndarray
        Modal input V^H b (26).
    blocks : tuple of JordanBlock
        The Jordan blocks.
    last_entries : tuple
        Per block, the row of b1 at the block's last chain vector.
    measure : tuple of float
        Per block, ``|b1[last]| / ||b1||`` (relative; multi-block eigenvalues: smallest singular value of
        the stacked rows, relative).
    controllable : tuple of bool
        Per block, the verdict.
    tol : float
        The relative threshold used.

    Examples
    --------
    >>> from normalform.oracles import paper000_airfoil
    >>> A, b, Q = paper000_airfoil()  # paper 000: the airfoil at p_c (88), pitch moment (95), weights (97)
    >>> from normalform.control import jordan_chains, modal_controllability
    >>> c = modal_controllability(jordan_chains(A, tol=1e-6, cluster_tol=1e-3), b)
    >>> c.controllable, c.uncontrollable_blocks()
    ((True, True), [])
    """

    b1: np.ndarray
    blocks: tuple[JordanBlock, ...]
    last_entries: tuple
    measure: tuple[float, ...]
    controllable: tuple[bool, ...]
    tol: float

    @property
    def all_controllable(self) -> bool:
        """Whether every Jordan block is controllable.

        Returns
        -------
        bool
            ``all(controllable)``.
        """
        return all(self.controllable)

    def uncontrollable_blocks(self) -> list[int]:
        """List the blocks the input cannot control.

        Returns
        -------
        list of int
            Indices into ``blocks``.
        """
        return [k for k, c in enumerate(self.controllable) if not c]

    def __str__(self) -> str:
        lines = ["Modal controllability (Section 3.2: last entry of b1 per Jordan block)"]
        for k, (blk, e, m, c) in enumerate(zip(self.blocks, self.last_entries, self.measure, self.controllable)):
            ent = ", ".join(_fmt(v) for v in np.atleast_1d(e))
            lines.append(f"  block {k} (lambda = {_fmt(blk.eigenvalue)}, size {blk.size}): b1[last] = {ent}, "
                         f"relative {m:.3g} -> {'controllable' if c else 'UNCONTROLLABLE'}")
        return "\n".join(lines)


# ----------------------------------------------------------------------------- numeric chains
def _cluster(ev: np.ndarray, radius: float) -> list[list[int]]:
    """Single-linkage clusters of eigenvalues closer than ``radius``."""
    n = len(ev)
    parent = list(range(n))

    def find(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for i in range(n):
        for j in range(i + 1, n):
            if abs(ev[i] - ev[j]) <= radius:
                parent[find(i)] = find(j)
    groups: dict[int, list[int]] = {}
    for i in range(n):
        groups.setdefault(find(i), []).append(i)
    return list(groups.values())


def _invariant_subspace(A: np.ndarray, center: complex, radius: float, m: int) -> tuple[np.ndarray, np.ndarray]:
    """Orthonormal basis W (n x m) of the invariant subspace of the eigenvalues within radius of center."""
    T, Z, sdim = sl.schur(A.astype(complex), output="complex", sort=lambda z: abs(z - center) <= radius)
    if sdim != m:
        raise ControlDesignError(
            f"the ordered Schur decomposition found {sdim} eigenvalues near {_fmt(center)} instead of {m}; "
            "the eigenvalue cluster is not well separated. Change cluster_tol."
        )
    return Z[:, :m], T[:m, :m]


def _null_basis(M: np.ndarray, thresh: float) -> tuple[np.ndarray, np.ndarray]:
    """Orthonormal basis of the numerical null space of M (singular values <= thresh) and the singular values."""
    if M.size == 0:
        return np.zeros((M.shape[1], 0), dtype=complex), np.zeros(0)
    _, s, Vh = np.linalg.svd(M)
    rank = int(np.sum(s > thresh))
    return Vh[rank:].conj().T, s


def _complement_directions(Z: np.ndarray, S: np.ndarray, count: int) -> np.ndarray:
    """``count`` directions of span(Z) that are as far as possible from span(S)."""
    if S.shape[1]:
        Qs, _ = np.linalg.qr(S)
        Zp = Z - Qs @ (Qs.conj().T @ Z)
    else:
        Zp = Z
    Uz, _, _ = np.linalg.svd(Zp, full_matrices=False)
    return Uz[:, :count]


def _nilpotent_chains(N: np.ndarray, thresh_of_power, m: int):
    """Jordan chains of a (numerically) nilpotent m x m matrix N.

    Returns a list of chains (each a list of vectors u_1..u_k with N u_1 = 0, N u_{j+1} = u_j),
    longest first, and the singular values of the powers used for the rank decisions; ``None`` if N
    is not nilpotent at the tolerance.
    """
    kernels = [np.zeros((m, 0), dtype=complex)]
    svals = []
    P = np.eye(m, dtype=complex)
    for k in range(1, m + 1):
        P = N @ P
        Z, s = _null_basis(P, thresh_of_power(k))
        svals.append(s)
        kernels.append(Z)
        if Z.shape[1] == m:
            break
    if kernels[-1].shape[1] != m:
        return None, svals
    depth = len(kernels) - 1
    dims = [Z.shape[1] for Z in kernels]
    # number of blocks of size >= k: dims[k] - dims[k-1]
    n_ge = [0] + [dims[k] - dims[k - 1] for k in range(1, depth + 1)]
    heads: list[tuple[int, np.ndarray]] = []  # (length, top vector)
    for k in range(depth, 0, -1):
        n_new = n_ge[k] - (n_ge[k + 1] if k + 1 <= depth else 0)
        if n_new <= 0:
            continue
        existing = [np.linalg.matrix_power(N, L - k) @ w for L, w in heads]  # level-k vectors of longer chains
        S = np.column_stack([kernels[k - 1]] + existing) if existing else kernels[k - 1]
        new = _complement_directions(kernels[k], S, n_new)
        for j in range(new.shape[1]):
            heads.append((k, new[:, j]))
    chains = []
    for L, w in heads:
        vecs = [np.linalg.matrix_power(N, L - 1 - i) @ w for i in range(L)]
        chains.append(vecs)
    return chains, svals


def _normalize_chain(Uc: np.ndarray, normalization: str) -> np.ndarray:
    """Apply an admissible (upper-triangular Toeplitz) change to one chain, columns u_1..u_m."""
    m = Uc.shape[1]
    if normalization == "none":
        return Uc
    if normalization == "unit":
        # a_0 from ||u_1|| = 1; then u_k -> u_k - (u_1^H u_k) u_1 keeps the chain relation only if the same
        # coefficient is applied down the chain: u_k -> sum_j a_j u_{k-j} (Toeplitz).
        a = np.zeros(m, dtype=complex)
        a[0] = 1.0 / np.linalg.norm(Uc[:, 0])
        out = np.zeros_like(Uc)
        out[:, 0] = a[0] * Uc[:, 0]
        u1 = out[:, 0]
        for k in range(1, m):
            partial = sum(a[j] * Uc[:, k - j] for j in range(k))
            # choose a_k so that (partial + a_k u1_raw) is orthogonal to u1
            a[k] = -(u1.conj() @ partial) / (u1.conj() @ Uc[:, 0])
            out[:, k] = partial + a[k] * Uc[:, 0]
        T = _toeplitz(a)
        out = Uc @ T
    elif normalization == "paper":
        a = np.zeros(m, dtype=complex)
        a[0] = 1.0
        if m > 1:
            # u_m <- u_m + sum_{j>=1} a_j u_{m-j}, orthogonal to span(u_1..u_{m-1})
            L = Uc[:, : m - 1][:, ::-1]  # columns u_{m-1}, ..., u_1 -> coefficients a_1..a_{m-1}
            coef, *_ = np.linalg.lstsq(L, -Uc[:, m - 1], rcond=None)
            a[1:] = coef
        out = Uc @ _toeplitz(a)
        out = out / np.linalg.norm(out[:, m - 1])
    else:
        raise ControlDesignError(f"normalization must be one of {NORMALIZATIONS}, got {normalization!r}.")
    # phase: largest-modulus entry of u_1 real and positive
    u1 = out[:, 0]
    i = int(np.argmax(np.abs(u1) * (1 + 1e-9 * np.arange(len(u1))[::-1])))  # ties -> first index
    out = out * (abs(u1[i]) / u1[i])
    return out


def _toeplitz(a: np.ndarray) -> np.ndarray:
    m = len(a)
    T = np.zeros((m, m), dtype=complex)
    for i in range(m):
        for j in range(i, m):
            T[i, j] = a[j - i]
    return T


def admissible_transform(basis: "ModalBasis", coefficients: Sequence[Sequence[complex]] | None = None,
                         rng: np.random.Generator | None = None, keep_conjugate: bool = True) -> np.ndarray:
    """A matrix T commuting with J: block diagonal, upper-triangular Toeplitz per Jordan block.

    The freedom in the Jordan chains of paper 000, (19)-(23): U T is again a modal matrix for
    any such T, so the invariants of the design (G0, G1, K, A1) must not change under it.

    Parameters
    ----------
    basis : ModalBasis
        The basis whose J is kept.
    coefficients : sequence of sequence of complex, optional
        Per block the Toeplitz coefficients a_0..a_{m-1} (a_0 != 0).  Random when omitted.
    rng : numpy.random.Generator, optional
        For random coefficients.
    keep_conjugate : bool, default True
        If True, conjugate blocks get the conjugate coefficients (keeps U's conjugate structure).

    Returns
    -------
    ndarray (n, n)
        The transform T (complex).

    Raises
    ------
    ControlDesignError
        A leading coefficient a_0 is zero.

    Examples
    --------
    >>> import numpy as np
    >>> from normalform.oracles import paper000_airfoil
    >>> A, b, Q = paper000_airfoil()  # paper 000: the airfoil at p_c (88), pitch moment (95), weights (97)
    >>> from normalform.control import jordan_chains
    >>> from normalform.control._jordan import admissible_transform
    >>> basis = jordan_chains(A, tol=1e-6, cluster_tol=1e-3)
    >>> T = admissible_transform(basis, rng=np.random.default_rng(0))
    >>> bool(np.allclose(T @ basis.J, basis.J @ T))
    True
    """
    rng = np.random.default_rng() if rng is None else rng
    n = basis.n
    T = np.zeros((n, n), dtype=complex)
    coefs: dict[int, np.ndarray] = {}
    for k, blk in enumerate(basis.blocks):
        if coefficients is not None:
            a = np.asarray(coefficients[k], dtype=complex)
        elif keep_conjugate and blk.conjugate is not None and blk.conjugate in coefs:
            a = coefs[blk.conjugate].conj()
        else:
            a = rng.normal(size=blk.size) + 1j * rng.normal(size=blk.size)
            a[0] = (0.5 + rng.random()) * np.exp(2j * np.pi * rng.random())
        if a[0] == 0:
            raise ControlDesignError("the leading coefficient a_0 of an admissible transform must be non-zero.")
        coefs[k] = a
        idx = np.array(blk.columns)
        T[np.ix_(idx, idx)] = _toeplitz(a)
    return T


def _order_clusters(centers: list[complex], real_matrix: bool, tol: float) -> tuple[list[int], dict[int, int]]:
    """Order: upper half-plane by decreasing Im (ties: Re), then conjugates in the same order, then the rest."""
    idx = list(range(len(centers)))
    upper = sorted([i for i in idx if centers[i].imag > tol], key=lambda i: (-centers[i].imag, centers[i].real))
    lower = [i for i in idx if centers[i].imag < -tol]
    real = sorted([i for i in idx if abs(centers[i].imag) <= tol], key=lambda i: (centers[i].real, centers[i].imag))
    order, partner = [], {}
    used = set()
    for i in upper:
        order.append(i)
    lower_order = []
    for i in upper:
        cands = [j for j in lower if j not in used]
        if not cands:
            break
        j = min(cands, key=lambda j: abs(centers[j] - np.conj(centers[i])))
        if abs(centers[j] - np.conj(centers[i])) <= max(tol, 1e-6 * abs(centers[i])):
            used.add(j)
            lower_order.append(j)
            partner[i] = j
    rest_lower = sorted([j for j in lower if j not in used], key=lambda j: (centers[j].imag, centers[j].real))
    order += lower_order + rest_lower + real
    return order, partner


def jordan_chains(
    A: Any,
    tol: float | None = None,
    normalization: str = "unit",
    cluster_tol: float | None = None,
    cond_warn: float = 1e3,
) -> ModalBasis:
    """Jordan chains and left/right modal matrices of a square matrix, paper 000, (7)-(9), (19)-(23).

    A U = U J with J in Jordan form (blocks of size m for a non-semi-simple eigenvalue:
    A u_1 = lambda u_1, A u_k = lambda u_k + u_{k-1}) and V = U^{-H}, found by rank decisions on the
    powers of the restricted nilpotent part (never from :func:`numpy.linalg.eig`, which splits a
    double defective eigenvalue by ~1e-8).

    Parameters
    ----------
    A : array_like (n, n)
        The matrix.
    tol : float, default 1e-9
        Rank tolerance: a singular value of the k-th power of the restricted nilpotent part counts
        as zero if it is <= tol * max(1, ||A||)^k.  At a genuinely defective point the decisive
        singular value is ~1e-16; raising ``tol`` (e.g. to 1e-4) treats a near-defective cluster as
        a Jordan block (the neglected splitting then shows in :attr:`ModalBasis.residual`).
    normalization : {"unit", "paper", "none"}, default "unit"
        Chain normalisation (module docstring); ``"paper"`` reproduces U of (92).
    cluster_tol : float, optional
        Eigenvalues closer than this are analysed together (default 10 sqrt(tol) max(1, ||A||):
        a double eigenvalue split by 2 delta has a rank-decisive singular value ~delta^2, so this
        radius is consistent with ``tol``; it is well above the ~1e-8 splitting that rounding causes
        at a double defective eigenvalue).
    cond_warn : float, default 1e3
        Issue :class:`IllConditionedWarning` when cond(U) exceeds this (modal quantities then lose
        about 2 log10(cond(U)) digits; the invariants computed from them lose fewer).

    Returns
    -------
    ModalBasis
        U, V, J, the blocks and diagnostics.

    Raises
    ------
    ModelError
        A is not square or not finite.

    See Also
    --------
    jordan_chains_exact : the same in exact arithmetic.

    Examples
    --------
    The airfoil of paper 000 at its critical point has a double, non-semi-simple pair
    ``+-0.67318887j`` (91); the printed (88) carries 8 digits, so the chains need a looser
    rank tolerance:

    >>> import numpy as np
    >>> from normalform.oracles import paper000_airfoil
    >>> A, b, Q = paper000_airfoil()  # paper 000: the airfoil at p_c (88), pitch moment (95), weights (97)
    >>> from normalform.control import jordan_chains
    >>> basis = jordan_chains(A, normalization="paper", tol=1e-6, cluster_tol=1e-3)
    >>> [blk.size for blk in basis.blocks], np.round(basis.eigenvalues.imag, 8).tolist()
    ([2, 2], [0.67318887, 0.67318887, -0.67318887, -0.67318887])
    >>> round(float(basis.U[2, 0].real), 7)  # (92), first column: 0.15665366
    0.1566537
    """
    tol = _config.resolve(tol, "control.tol")
    A = np.asarray(A)
    if A.ndim != 2 or A.shape[0] != A.shape[1]:
        raise ModelError(f"A must be a square matrix, got shape {A.shape}.")
    if not np.all(np.isfinite(A)):
        raise ModelError("A contains NaN or infinite entries.")
    if normalization not in NORMALIZATIONS:
        raise ControlDesignError(f"normalization must be one of {NORMALIZATIONS}, got {normalization!r}.")
    n = A.shape[0]
    real_matrix = not np.iscomplexobj(A) or np.all(A.imag == 0)
    if real_matrix:
        A = np.real(A).astype(float)
    scale = max(1.0, np.linalg.norm(A, 2))
    if cluster_tol is None:
        cluster_tol = 10.0 * np.sqrt(tol) * scale
    ev = sl.eigvals(A)  # eigenvalues only (locations); chains come from the Schur subspaces below
    groups = _cluster(ev, cluster_tol)
    centers = [complex(np.mean(ev[g])) for g in groups]
    order, partner = _order_clusters(centers, real_matrix, cluster_tol)
    partner_of = {**partner, **{v: k for k, v in partner.items()}}

    chains_by_cluster: dict[int, list[list[np.ndarray]]] = {}
    lam_by_cluster: dict[int, list[complex]] = {}
    svals_by_cluster: dict[int, Any] = {}
    messages: list[str] = []
    for gi in order:
        if real_matrix and gi in partner.values():
            continue  # filled in by conjugation
        g = groups[gi]
        m = len(g)
        center = centers[gi]
        if m == 1:
            W, T = _invariant_subspace(A, ev[g[0]], 0.5 * min([abs(ev[g[0]] - e) for j, e in enumerate(ev) if j != g[0]] + [1.0]), 1)
            lam = complex(T[0, 0])
            chains_by_cluster[gi] = [[W[:, 0]]]
            lam_by_cluster[gi] = [lam]
            svals_by_cluster[gi] = ()
            continue
        # radius covering the cluster but excluding the others
        others = [abs(e - center) for j, e in enumerate(ev) if j not in g]
        spread = max(abs(ev[j] - center) for j in g)
        r = spread + 0.5 * ((min(others) if others else 1.0) - spread)
        W, T = _invariant_subspace(A, center, r, m)
        lam = complex(np.trace(T) / m)
        N = T - lam * np.eye(m)
        chains, svals = _nilpotent_chains(N, lambda k: tol * scale**k, m)
        svals_by_cluster[gi] = tuple(svals)
        if chains is None:
            # several distinct (close) eigenvalues: diagonalise the small restricted matrix
            w, X = np.linalg.eig(T)
            chains = [[W @ X[:, j]] for j in range(m)]
            lams = [complex(v) for v in w]
            # order within the cluster by the same rule
            srt = sorted(range(m), key=lambda j: (-lams[j].imag, lams[j].real))
            chains_by_cluster[gi] = [chains[j] for j in srt]
            lam_by_cluster[gi] = [lams[j] for j in srt]
            sep = min(abs(lams[i] - lams[j]) for i in range(m) for j in range(i + 1, m))
            messages.append(
                f"eigenvalues near {_fmt(center)} are distinct but only {sep:.2e} apart (rank test at tol={tol:g} "
                "says not defective): the eigenvectors are nearly parallel. If you are near a defective "
                "point, raise tol to treat the cluster as a Jordan block."
            )
        else:
            chains_by_cluster[gi] = [[W @ v for v in c] for c in chains]
            lam_by_cluster[gi] = [lam] * len(chains)

    # assemble U and J in the chosen order
    cols: list[np.ndarray] = []
    blocks: list[JordanBlock] = []
    block_of_cluster: dict[int, list[int]] = {}
    for gi in order:
        if real_matrix and gi in partner.values():
            src = partner_of[gi]
            clist = [[v.conj() for v in c] for c in chains_by_cluster[src]]
            lams = [np.conj(l) for l in lam_by_cluster[src]]
        else:
            clist = chains_by_cluster[gi]
            lams = lam_by_cluster[gi]
        block_of_cluster[gi] = []
        for chain, lam in zip(clist, lams):
            Uc = np.column_stack(chain)
            if not (real_matrix and gi in partner.values()):
                Uc = _normalize_chain(Uc, normalization)
                if real_matrix and abs(lam.imag) <= cluster_tol:
                    if np.linalg.norm(Uc.imag) <= 1e-10 * np.linalg.norm(Uc):
                        Uc = Uc.real.astype(complex)
                    lam = complex(lam.real)
            start = len(cols)
            cols.extend(Uc.T)
            block_of_cluster[gi].append(len(blocks))
            blocks.append(JordanBlock(complex(lam), Uc.shape[1], tuple(range(start, start + Uc.shape[1]))))
    if real_matrix:
        # conjugate chains: recompute from the normalised partner so they are exact conjugates
        for gi, gj in partner.items():
            for bi, bj in zip(block_of_cluster[gi], block_of_cluster[gj]):
                ci, cj = blocks[bi].columns, blocks[bj].columns
                for a, c in zip(ci, cj):
                    cols[c] = cols[a].conj()
    # pair blocks
    final_blocks = []
    for k, blk in enumerate(blocks):
        conj = None
        for gi, lst in block_of_cluster.items():
            if k in lst and gi in partner_of:
                other = block_of_cluster[partner_of[gi]]
                pos = lst.index(k)
                if pos < len(other):
                    conj = other[pos]
        final_blocks.append(JordanBlock(blk.eigenvalue, blk.size, blk.columns, conj))
    U = np.column_stack(cols).astype(complex)
    J = np.zeros((n, n), dtype=complex)
    for blk in final_blocks:
        for i, c in enumerate(blk.columns):
            J[c, c] = blk.eigenvalue
            if i + 1 < blk.size:
                J[c, blk.columns[i + 1]] = 1.0
    try:
        V = np.linalg.inv(U).conj().T
    except np.linalg.LinAlgError:
        raise ControlDesignError("the generalised modal matrix U is singular; the chains are not independent. "
                                 "Try a different tol or cluster_tol.") from None
    basis = _finish(A, U, V, J, tuple(final_blocks), normalization, tol, cluster_tol,
                    tuple(svals_by_cluster[g] for g in order if g in svals_by_cluster), tuple(messages), cond_warn)
    return basis


def _finish(A, U, V, J, blocks, normalization, tol, cluster_tol, svals, messages, cond_warn=1e3) -> ModalBasis:
    res = np.linalg.norm(A @ U - U @ J) / max(np.linalg.norm(A), 1e-300) / np.linalg.norm(U)
    bio = np.linalg.norm(V.conj().T @ U - np.eye(U.shape[0]))
    cond = np.linalg.cond(U)
    messages = list(messages)
    if cond > cond_warn:
        msg = (f"the modal matrix U has condition number {cond:.3g} (> {cond_warn:g}): close to a defective "
               "eigenvalue the eigenvectors are nearly parallel and quantities computed in modal coordinates "
               f"lose about {2 * np.log10(cond):.0f} digits. Raise tol (e.g. tol=1e-4) to treat the near-defective "
               "cluster as a Jordan block (well-conditioned chains; the splitting then shows in the residual).")
        if msg not in messages:
            messages.append(msg)
    for msg in messages:
        warnings.warn(msg, IllConditionedWarning, stacklevel=3)
    return ModalBasis(A=A, U=U, V=V, J=J, blocks=blocks, normalization=normalization, tol=tol,
                      cluster_tol=cluster_tol, residual=float(res), biorthogonality_error=float(bio),
                      condition=float(cond), rank_singular_values=svals, warnings=tuple(messages))


# ----------------------------------------------------------------------------- controllability
def modal_controllability(basis: ModalBasis, b: Any, tol: float | None = None) -> ModalControllability:
    """Controllability of each Jordan block by b: the last entry of b1 = V^H b (paper 000, Section 3.2).

    Parameters
    ----------
    basis : ModalBasis
        The modal matrices of A.
    b : array_like (n,) or (n, r)
        Input vector or matrix.
    tol : float, default 1e-9
        A block is declared uncontrollable if ``|b1[last]| <= tol * ||b1||`` (for several blocks of one
        eigenvalue: the smallest singular value of the stacked last rows, relative).

    Returns
    -------
    ModalControllability
        Per block, the decisive entry, its relative size and the verdict.

    Examples
    --------
    >>> from normalform.oracles import paper000_airfoil
    >>> A, b, Q = paper000_airfoil()  # paper 000: the airfoil at p_c (88), pitch moment (95), weights (97)
    >>> from normalform.control import jordan_chains, modal_controllability
    >>> basis = jordan_chains(A, tol=1e-6, cluster_tol=1e-3)
    >>> modal_controllability(basis, b).all_controllable
    True
    >>> modal_controllability(basis, [0, 0, 1.0, 0]).all_controllable  # a displacement input
    True
    """
    tol = _config.resolve(tol, "control.tol")
    b = np.asarray(b, dtype=complex)
    if b.ndim == 1:
        b = b[:, None]
    if b.shape[0] != basis.n:
        raise ControlDesignError(f"b must have {basis.n} rows (one per state), got shape {b.shape}.")
    b1 = basis.V.conj().T @ b
    scale = max(np.linalg.norm(b1), 1e-300)
    last, meas, ok = [], [], []
    for k, blk in enumerate(basis.blocks):
        # blocks of one (numerically identical) eigenvalue share its value exactly by construction
        same = [j for j, o in enumerate(basis.blocks) if o.eigenvalue == blk.eigenvalue]
        rows = b1[[basis.blocks[j].last for j in same], :]
        s = np.linalg.svd(rows, compute_uv=False)
        smin = s[-1] if len(same) <= b.shape[1] else 0.0
        last.append(b1[blk.last, :].copy() if b.shape[1] > 1 else complex(b1[blk.last, 0]))
        meas.append(float(smin / scale))
        ok.append(bool(smin > tol * scale))
    return ModalControllability(b1=b1 if b.shape[1] > 1 else b1[:, 0], blocks=basis.blocks, last_entries=tuple(last),
                                measure=tuple(meas), controllable=tuple(ok), tol=tol)


def puiseux_coefficient(basis: ModalBasis, dA: Any, block: int = 0) -> complex:
    """First-order Puiseux coefficient v_m^H A_p u_1 of a Jordan block (paper 000, (93)-(94)).

    For a block of size m, the eigenvalues near p_c split as
    lambda ~ lambda_c + (eps v_m^H A_p u_1)^(1/m), where v_m is the left vector paired with u_m
    (v_m^H u_m = 1: the left eigenvector), u_1 the right eigenvector and A_p = dA/dp.  The product
    is independent of the chain normalisation.

    Parameters
    ----------
    basis : ModalBasis
        The modal matrices at p_c.
    dA : array_like (n, n)
        The derivative A_p = dA/dp at p_c.
    block : int, default 0
        Index of the Jordan block.

    Returns
    -------
    complex
        v_m^H A_p u_1.

    Examples
    --------
    >>> import numpy as np
    >>> from normalform.oracles import paper000_airfoil
    >>> A, b, Q = paper000_airfoil()  # paper 000: the airfoil at p_c (88), pitch moment (95), weights (97)
    >>> from normalform.control import jordan_chains, puiseux_coefficient
    >>> basis = jordan_chains(A, tol=1e-6, cluster_tol=1e-3)
    >>> p = 1.32567735
    >>> dA = np.zeros((4, 4))
    >>> dA[:2, 2:] = -np.linalg.inv([[1, 0.25], [0.25, 0.5]]) @ [[0, 2 * p / 5], [0, -4 * p / 25]]
    >>> c = puiseux_coefficient(basis, dA)
    >>> round(c.real, 8), round(float(np.sqrt(0.001 * c.real)), 8)  # (93)-(94): +-0.0114059092
    (0.13009476, 0.01140591)
    """
    blk = basis.blocks[block]
    u1 = basis.U[:, blk.columns[0]]
    vm = basis.V[:, blk.columns[-1]]
    return complex(vm.conj() @ np.asarray(dA) @ u1)


# ----------------------------------------------------------------------------- exact chains
@dataclass(repr=False, frozen=True)
class ExactModalBasis(FrozenResult):
    """Exact (SymPy) Jordan chains: A U = U J and V = U^{-H}, verified symbolically.

    Built by :func:`jordan_chains_exact`.

    Parameters
    ----------
    A, U, J, V : sympy.ImmutableMatrix
        The matrix, the right modal matrix, the Jordan form and the left modal matrix.
    blocks : tuple of JordanBlock
        Eigenvalues stored numerically (complex); exact ones in ``eigenvalues``.
    eigenvalues : tuple of sympy.Expr
        The exact eigenvalues, in the order of the columns of U.

    Examples
    --------
    >>> import sympy as sp
    >>> from normalform.control import jordan_chains_exact
    >>> ex = jordan_chains_exact(sp.Matrix([[0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1], [-1, 0, -2, 0]]))
    >>> ex.eigenvalues, [blk.size for blk in ex.blocks]
    ((I, -I), [2, 2])
    """

    A: sp.ImmutableMatrix
    U: sp.ImmutableMatrix
    J: sp.ImmutableMatrix
    V: sp.ImmutableMatrix
    blocks: tuple[JordanBlock, ...]
    eigenvalues: tuple

    def numeric(self, normalization: str = "unit", dps: int = 30, tol: float = 1e-9) -> ModalBasis:
        """Evaluate to floating point (via ``dps`` digits) and apply a normalisation chain by chain.

        Parameters
        ----------
        normalization : {"unit", "paper", "none"}, default "unit"
            Chain normalisation (see :func:`jordan_chains`).
        dps : int, default 30
            Decimal digits of the evaluation.
        tol : float, default 1e-9
            Rank tolerance recorded in the basis.

        Returns
        -------
        ModalBasis
            The numeric basis.
        """
        U = np.array(sp.N(self.U, dps).tolist(), dtype=complex)
        A = np.array(sp.N(self.A, dps).tolist(), dtype=complex)
        if np.all(A.imag == 0):
            A = A.real
        J = np.array(sp.N(self.J, dps).tolist(), dtype=complex)
        cols = []
        for blk in self.blocks:
            Uc = U[:, list(blk.columns)]
            if blk.conjugate is not None and blk.conjugate < self.blocks.index(blk):
                Uc = np.column_stack(cols)[:, list(self.blocks[blk.conjugate].columns)].conj()
            else:
                Uc = _normalize_chain(Uc, normalization)
            cols.extend(Uc.T)
        U = np.column_stack(cols)
        V = np.linalg.inv(U).conj().T
        return _finish(A, U, V, J, self.blocks, normalization, tol, 0.0, (), ())


def jordan_chains_exact(A: Any, simplify: bool = True) -> ExactModalBasis:
    """Exact Jordan chains of a matrix with exact (SymPy) entries, paper 000, (7)-(9).

    Uses :meth:`sympy.Matrix.jordan_form` (whose chains satisfy A P = P J with J having ones on the
    super-diagonal), reorders the blocks as :func:`jordan_chains` does, and verifies A U - U J = 0
    and V^H U = I symbolically.

    Parameters
    ----------
    A : array_like or sympy.Matrix (n, n)
        A matrix with exact entries.
    simplify : bool, default True
        Simplify the chains and the verification.

    Returns
    -------
    ExactModalBasis
        Exact U, J, V and eigenvalues.

    Raises
    ------
    ModelError
        A is not square.
    ControlDesignError
        SymPy cannot find the Jordan form, or the verification fails.

    Examples
    --------
    ``(s^2 + 1)^2``: a double, non-semi-simple pair ``+-i``:

    >>> import sympy as sp
    >>> from normalform.control import jordan_chains_exact
    >>> ex = jordan_chains_exact(sp.Matrix([[0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1], [-1, 0, -2, 0]]))
    >>> ex.J[0, 1], ex.numeric().eigenvalues.round(12).tolist()
    (1, [1j, 1j, -1j, -1j])
    """
    A = sp.Matrix(A)
    if A.shape[0] != A.shape[1]:
        raise ModelError(f"A must be square, got shape {A.shape}.")
    try:
        P, J = A.jordan_form()
    except Exception as exc:  # MatrixError when eigenvalues cannot be found exactly
        raise ControlDesignError(f"SymPy could not compute the Jordan form exactly ({exc}); use jordan_chains "
                                 "on the numeric matrix instead.") from exc
    n = A.shape[0]
    # blocks from J
    raw = []
    i = 0
    while i < n:
        j = i
        while j + 1 < n and J[j, j + 1] == 1:
            j += 1
        raw.append((J[i, i], list(range(i, j + 1))))
        i = j + 1
    centers = [complex(sp.N(lam, 30)) for lam, _ in raw]
    order, partner = _order_clusters(centers, True, 1e-12)
    # (for blocks with identical eigenvalue the ordering is by appearance)
    cols, blocks, exact_lams = [], [], []
    pos_of = {}
    for gi in order:
        lam, idx = raw[gi]
        start = len(cols)
        for c in idx:
            cols.append(P[:, c])
        pos_of[gi] = len(blocks)
        blocks.append((complex(sp.N(lam, 30)), len(idx), tuple(range(start, start + len(idx))), gi))
        exact_lams.append(lam)
    partner_of = {**partner, **{v: k for k, v in partner.items()}}
    final = [JordanBlock(l, s, c, pos_of.get(partner_of.get(gi)) if gi in partner_of else None) for l, s, c, gi in blocks]
    U = sp.Matrix.hstack(*cols)
    Jn = sp.zeros(n, n)
    for blk, lam in zip(final, exact_lams):
        for k, c in enumerate(blk.columns):
            Jn[c, c] = lam
            if k + 1 < blk.size:
                Jn[c, blk.columns[k + 1]] = 1
    Uinv = U.inv()
    V = Uinv.H
    if simplify:
        V = V.applyfunc(sp.simplify)
    check = (A * U - U * Jn).applyfunc(sp.simplify)
    if not check.is_zero_matrix:
        raise ControlDesignError("exact verification A U = U J failed (SymPy could not simplify the residual to 0).")
    return ExactModalBasis(A=sp.ImmutableMatrix(A), U=sp.ImmutableMatrix(U), J=sp.ImmutableMatrix(Jn),
                           V=sp.ImmutableMatrix(V), blocks=tuple(final), eigenvalues=tuple(exact_lams))
