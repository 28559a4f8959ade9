"""Modal linear-quadratic regulator in Jordan coordinates, paper 000 (27)-(55).

The steady Riccati equation (41),

    Q + A^T K + K A - K b R^{-1} b^T K = 0,

is solved by Potter's eigenvector method (42)-(47) carried out in the generalised modal coordinates
of A: with E = conj(V) E1, F = U F1 (49) the Hamiltonian eigenproblem (47) becomes (50)

    [[J^T, U^T Q U], [b1 R^{-1} b1^T, -J]] [E1; F1] = [E1; F1] J_C,     b1 = V^H b,

whose n eigenvalues with positive real part are retained.  Then K1 = E1 F1^{-1} = U^T K U (complex
symmetric), K = conj(V) K1 V^H (51), g0^T = -R^{-1} b1^T K1 (53), G0^T = -R^{-1} b^T K (48, 52),
g0^T = G0^T U, and the closed-loop modal matrix is H1 = J + b1 g0^T (55), whose eigenvalues are
-J_C.  For exactness the Hamiltonian uses V^H A U, which equals J up to the basis residual.

Every solution is cross-checked with :func:`scipy.linalg.solve_continuous_are` and with the
Riccati residual; both go into the result as diagnostics.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.linalg as sl

from .._frozen import FrozenResult
from .. import config as _config
from ..errors import ControlDesignError, IllConditionedWarning, UncontrollableError
from ._jordan import ExactModalBasis, ModalBasis, ModalControllability, _fmt, _fmt_matrix, jordan_chains, modal_controllability
from ._jordan import _order_clusters

__all__ = ["ModalLQR", "modal_lqr", "riccati_residual", "check_weights"]


def _as_input_matrix(b: Any, n: int) -> np.ndarray:
    b = np.asarray(b)
    if b.ndim == 1:
        b = b[:, None]
    if b.ndim != 2 or b.shape[0] != n:
        raise ControlDesignError(f"b must have shape ({n},) or ({n}, r) for a {n}-state system, got {np.shape(b)}.")
    if not np.all(np.isfinite(b)):
        raise ControlDesignError("b contains NaN or infinite entries.")
    return b


def check_weights(Q: Any, R: Any, n: int, r: int, tol: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Validate the weights of (27) of paper 000: Q symmetric positive semi-definite (n x n), R symmetric positive definite.

    Parameters
    ----------
    Q : array_like (n, n)
        State weight.
    R : float or array_like (r, r)
        Input weight.
    n : int
        Number of states.
    r : int
        Number of inputs.
    tol : float, default 1e-12
        Relative tolerance of the symmetry test.

    Returns
    -------
    Q, R : ndarray
        The weights as 2-D float arrays.

    Raises
    ------
    ControlDesignError
        With a message naming the offending eigenvalue and what to change.

    Examples
    --------
    >>> from normalform.control._lqr import check_weights
    >>> Q, R = check_weights([[1, 0], [0, 2]], 1.0, 2, 1)
    >>> R
    array([[1.]])
    >>> check_weights([[1, 0], [0, 2]], 0.0, 2, 1)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    normalform.errors.ControlDesignError: ...
    """
    tol = _config.resolve(tol, "control.weights_tol")
    Q = np.atleast_2d(np.asarray(Q, dtype=float))
    R = np.atleast_2d(np.asarray(R, dtype=float))
    if Q.shape != (n, n):
        raise ControlDesignError(f"Q must be {n} x {n} (one row per state), got {Q.shape}.")
    if R.shape != (r, r):
        raise ControlDesignError(f"R must be {r} x {r} (one row per input), got {R.shape}.")
    for name, M in (("Q", Q), ("R", R)):
        if not np.all(np.isfinite(M)):
            raise ControlDesignError(f"{name} contains NaN or infinite entries.")
        if np.linalg.norm(M - M.T) > tol * max(1.0, np.linalg.norm(M)):
            raise ControlDesignError(f"{name} must be symmetric; use ({name} + {name}.T)/2 if that is what you mean.")
    qmin = float(np.min(np.linalg.eigvalsh(Q)))
    if qmin < -1e-10 * max(1.0, np.linalg.norm(Q)):
        raise ControlDesignError(
            f"Q must be positive semi-definite (27), but its smallest eigenvalue is {qmin:.6g}; "
            "a state weight cannot reward large states. Fix the sign or use e.g. Q = C^T C."
        )
    rmin = float(np.min(np.linalg.eigvalsh(R)))
    if rmin <= 1e-14 * max(1.0, np.linalg.norm(R)):
        raise ControlDesignError(
            f"R must be positive definite (27), but its smallest eigenvalue is {rmin:.6g}; every input must be "
            "penalised (R > 0), otherwise the optimal control is unbounded."
        )
    return Q, R


def riccati_residual(A: np.ndarray, b: np.ndarray, Q: np.ndarray, R: np.ndarray, K: np.ndarray) -> float:
    """Relative residual of (41) of paper 000: ||Q + A^T K + K A - K b R^-1 b^T K|| / (sum of the norms of the terms).

    Parameters
    ----------
    A : ndarray (n, n)
        State matrix.
    b : ndarray (n,) or (n, r)
        Input matrix.
    Q : ndarray (n, n)
        State weight.
    R : ndarray (r, r)
        Input weight.
    K : ndarray (n, n)
        A candidate Riccati solution.

    Returns
    -------
    float
        The relative residual (about machine precision for the solution).

    Examples
    --------
    >>> import numpy as np
    >>> from normalform.oracles import paper000_airfoil
    >>> A, b, Q = paper000_airfoil()  # paper 000: the airfoil at p_c (88), pitch moment (95), weights (97)
    >>> from normalform.control import modal_lqr
    >>> from normalform.control._lqr import riccati_residual
    >>> K = modal_lqr(A, b, Q, tol=1e-6, cluster_tol=1e-3).K
    >>> riccati_residual(A, b, Q, np.eye(1), K) < 1e-12
    True
    """
    b = np.atleast_2d(b.T).T if b.ndim == 1 else b
    S = b @ np.linalg.solve(R, b.T)
    terms = [Q, A.T @ K, K @ A, K @ S @ K]
    res = terms[0] + terms[1] + terms[2] - terms[3]
    return float(np.linalg.norm(res) / sum(np.linalg.norm(t) for t in terms))


@dataclass(repr=False, frozen=True)
class ModalLQR(FrozenResult):
    """Result of :func:`modal_lqr`: the zero-order optimal gain, paper 000, (27)-(55).

    Parameters
    ----------
    basis : ModalBasis
        U, V, J of A (normalisation-dependent).
    A, b, Q, R : ndarray
        Problem data (b as an n x r matrix).
    b1 : ndarray
        Modal input V^H b (26), n x r.
    controllability : ModalControllability
        Section 3.2 test of every Jordan block.
    hamiltonian : ndarray
        The modal Hamiltonian matrix of (50) (2n x 2n).
    S : ndarray
        The retained eigenvalues J_C of (50) (positive real parts), sorted by decreasing real part.
    E1, F1 : ndarray
        The retained eigenvectors of (50), split into their upper and lower halves.
    K1 : ndarray
        Modal Riccati matrix F1 E1^{-1} (complex symmetric).
    K : ndarray
        Riccati matrix conj(V) K1 V^H (51), real symmetric for real data.
    g0 : ndarray
        Modal gain (53).
    G0 : ndarray
        Physical gain (48), z = G0^T x.  Invariant.
    H1 : ndarray
        Closed-loop modal matrix J + b1 g0^T (55).
    closed_loop_eigenvalues : ndarray
        Eigenvalues of H1 (102).
    method : str
        ``"potter"`` (eigenvectors, as in the paper) or ``"schur"``.
    riccati_residual : float
        Relative residual of (41) at K.
    care_K : ndarray or None
        :func:`scipy.linalg.solve_continuous_are` solution (independent cross-check).
    care_difference : float
        ||K - care_K|| / ||care_K||.
    eigenvector_condition : tuple of float
        Condition numbers of [E1; F1] (Potter) and of F1.
    imaginary_part : float
        ||Im K|| / ||K|| before K was made real (diagnostic of the conjugate symmetry).
    warnings : tuple of str, default ()
        Conditioning messages.

    Examples
    --------
    >>> import numpy as np
    >>> from normalform.oracles import paper000_airfoil
    >>> A, b, Q = paper000_airfoil()  # paper 000: the airfoil at p_c (88), pitch moment (95), weights (97)
    >>> from normalform.control import modal_lqr
    >>> lqr = modal_lqr(A, b, Q, tol=1e-6, cluster_tol=1e-3)  # (88) has 8 digits
    >>> lqr.single_input, lqr.care_difference < 1e-10
    (True, True)
    >>> bool(np.all(np.linalg.eigvals(lqr.closed_loop_matrix).real < 0))
    True
    """

    basis: ModalBasis
    A: np.ndarray
    b: np.ndarray
    Q: np.ndarray
    R: np.ndarray
    b1: np.ndarray
    controllability: ModalControllability
    hamiltonian: np.ndarray
    S: np.ndarray
    E1: np.ndarray
    F1: np.ndarray
    K1: np.ndarray
    K: np.ndarray
    g0: np.ndarray
    G0: np.ndarray
    H1: np.ndarray
    closed_loop_eigenvalues: np.ndarray
    method: str
    riccati_residual: float
    care_K: np.ndarray | None = field(repr=False)
    care_difference: float
    eigenvector_condition: tuple[float, float]
    imaginary_part: float
    warnings: tuple[str, ...] = ()

    @property
    def single_input(self) -> bool:
        """Whether the design has one input (r = 1), as the multiple-scales correction needs.

        Returns
        -------
        bool
            ``b.shape[1] == 1``.
        """
        return self.b.shape[1] == 1

    @property
    def closed_loop_matrix(self) -> np.ndarray:
        """A + b G0^T (= A1 of (84)).

        Returns
        -------
        ndarray (n, n)
            The zero-order closed-loop matrix.
        """
        G = self.G0[:, None] if self.G0.ndim == 1 else self.G0
        return self.A + self.b @ G.T

    def __str__(self) -> str:
        lines = [f"ModalLQR (method={self.method!r}, basis normalization={self.basis.normalization!r})"]
        lines.append("retained Hamiltonian eigenvalues S (50): " + ", ".join(_fmt(s) for s in self.S))
        lines.append("closed-loop eigenvalues (102): " + ", ".join(_fmt(s) for s in self.closed_loop_eigenvalues))
        lines.append("G0 (48) = " + ", ".join(_fmt(v, 9) for v in np.ravel(self.G0)))
        lines.append("g0 (53) = " + ", ".join(_fmt(v, 9) for v in np.ravel(self.g0)))
        lines.append("K (51) =")
        lines.append(_fmt_matrix(self.K, 10))
        lines.append(
            f"diagnostics: Riccati residual {self.riccati_residual:.2e} (relative), |K - CARE|/|CARE| = "
            f"{self.care_difference:.2e}, cond([E1;F1]) = {self.eigenvector_condition[0]:.3g}, "
            f"cond(F1) = {self.eigenvector_condition[1]:.3g}, cond(U) = {self.basis.condition:.3g}"
        )
        for w in self.warnings:
            lines.append(f"warning: {w}")
        return "\n".join(lines)


def modal_lqr(
    A: Any,
    b: Any,
    Q: Any,
    R: Any = 1.0,
    *,
    basis: ModalBasis | ExactModalBasis | None = None,
    normalization: str = "unit",
    tol: float | None = None,
    cluster_tol: float | None = None,
    controllability_tol: float | None = None,
    method: str = "potter",
    near_defective: bool = True,
) -> ModalLQR:
    """Zero-order modal optimal gain by Potter's algorithm in Jordan coordinates, paper 000, (27)-(55).

    Minimises (27) ``J = int (x^T Q x + z^T R z) dt`` for ``x' = A x + b z``: the modal Riccati
    equation is solved through the stable invariant subspace of the modal Hamiltonian (50)
    ``[[J^T, U^T Q U], [b1 R^-1 b1^T, -J]]``, which also holds at a non-semi-simple Hopf point,
    and mapped back, ``K = conj(V) K1 V^H`` (51), ``G0 = -R^-1 b^T K`` (48); cross-checked with
    :func:`scipy.linalg.solve_continuous_are`.

    Parameters
    ----------
    A : array_like (n, n)
        State matrix of the linear part (5), (88).
    b : array_like (n,) or (n, r)
        Actuator distribution (10), (95).
    Q : array_like (n, n)
        State weight of (27), symmetric positive semi-definite.
    R : float or array_like (r, r), default 1.0
        Input weight of (27), symmetric positive definite.
    basis : ModalBasis or ExactModalBasis, optional
        Precomputed modal matrices of A (e.g. with another normalisation); computed by
        :func:`jordan_chains` with ``tol``, ``cluster_tol`` and ``normalization`` otherwise.
    normalization : {"unit", "paper", "none"}, default "unit"
        Chain normalisation of a basis computed here.
    tol : float, default 1e-9
        Rank tolerance of a basis computed here.
    cluster_tol : float, optional
        Eigenvalue clustering radius of a basis computed here.
    controllability_tol : float, default 1e-9
        Relative threshold of the Section 3.2 test.
    method : {"potter", "schur"}, default "potter"
        Eigenvectors of (50) (Potter, the paper's choice) or an ordered Schur basis of the same
        invariant subspace (robust when (50) itself is defective).
    near_defective : bool, default True
        When the basis is computed here and its eigenvector matrix is ill-conditioned
        (cond(U) > 1e3: close to, but not at, a defective point), recompute it with the rank
        tolerance raised to 1e-4 so that near-defective clusters become Jordan blocks of the
        nearby defective matrix (the near-defective modal approach of the paper's ref. 16).  The
        Hamiltonian uses the exact V^H A U, so the design stays exact; a message records it.

    Returns
    -------
    ModalLQR
        Gains, Riccati matrix, closed-loop eigenvalues and diagnostics.

    Raises
    ------
    ControlDesignError
        Q not positive semi-definite, R not positive definite, wrong shapes, or (A, Q) not
        detectable (the Hamiltonian has eigenvalues on the imaginary axis).
    UncontrollableError
        A Jordan block that is not asymptotically stable is not controllable by b (Section 3.2).

    See Also
    --------
    first_order_correction : the first-order gain of the method of multiple scales.

    Examples
    --------
    The design of paper 000, Section 5 (closed-loop eigenvalues (102)):

    >>> import numpy as np
    >>> from normalform.oracles import paper000_airfoil
    >>> A, b, Q = paper000_airfoil()  # paper 000: the airfoil at p_c (88), pitch moment (95), weights (97)
    >>> from normalform.control import modal_lqr
    >>> lqr = modal_lqr(A, b, Q, 1.0, tol=1e-6, cluster_tol=1e-3)  # (88) carries 8 digits
    >>> np.round(lqr.G0, 6).tolist()
    [2.065023, -0.704254, -0.080565, -1.133306]
    >>> sorted(np.round(lqr.closed_loop_eigenvalues, 6).tolist(), key=lambda z: (z.real, z.imag))
    [(-1.084343-0.663583j), (-1.084343+0.663583j), (-0.310525-0.625549j), (-0.310525+0.625549j)]
    """
    tol = _config.resolve(tol, "control.tol")
    controllability_tol = _config.resolve(controllability_tol, "control.tol")
    A, bm, Q, R = _problem_data(A, b, Q, R, method)
    n, r = A.shape[0], bm.shape[1]
    basis, messages = _modal_basis(A, basis, n, tol, normalization, cluster_tol, near_defective)
    ctrl = _controllability(basis, bm, controllability_tol)
    b1, Lam, Hm, hscale = _modal_hamiltonian(A, bm, Q, R, basis)
    S, EF = _stable_eigenspace(Hm, n, hscale, method)
    E1, F1, cond_EF, cond_F1 = _graph_blocks(EF, n, method, messages)
    K1, Kc, K, imag, real_data = _riccati_matrices(A, bm, basis, E1, F1)
    g0, G0, H1 = _gains(K1, K, Lam, b1, bm, R)
    cl_basis_eigs = np.linalg.eigvals(A + bm @ G0.T)

    order, _ = _order_clusters([complex(z) for z in cl_basis_eigs], True, 1e-9)
    cl = cl_basis_eigs[order]
    res, care_K, care_diff = _cross_check(A, bm, Q, R, K, Kc, real_data, messages)
    single = r == 1
    return ModalLQR(
        basis=basis, A=A, b=bm, Q=Q, R=R, b1=b1, controllability=ctrl, hamiltonian=Hm, S=S, E1=E1, F1=F1,
        K1=K1, K=K, g0=g0[:, 0] if single else g0, G0=G0[:, 0] if single else G0, H1=H1,
        closed_loop_eigenvalues=cl, method=method, riccati_residual=res, care_K=care_K,
        care_difference=care_diff, eigenvector_condition=(cond_EF, cond_F1), imaginary_part=imag,
        warnings=tuple(messages),
    )


# ---------------------------------------------------------------------- the steps of modal_lqr
def _problem_data(A, b, Q, R, method):
    """Step 1: validate the problem data of (27) (A square, b of (10), Q >= 0, R > 0, the method)."""
    A = np.asarray(A)
    if A.ndim != 2 or A.shape[0] != A.shape[1]:
        raise ControlDesignError(f"A must be a square matrix, got shape {A.shape}.")
    n = A.shape[0]
    bm = _as_input_matrix(b, n)
    r = bm.shape[1]
    Q, R = check_weights(Q, R, n, r)
    if method not in ("potter", "schur"):
        raise ControlDesignError(f"method must be 'potter' or 'schur', got {method!r}.")
    return A, bm, Q, R


def _modal_basis(A, basis, n, tol, normalization, cluster_tol, near_defective):
    """Step 2: the modal matrices U, V, J of A (Jordan chains, (19)-(26)), near-defective fallback.

    Returns the basis and the messages so far; warnings are re-issued at the caller of
    :func:`modal_lqr` (``stacklevel=3``).
    """
    pre_messages: list[str] = []
    if basis is None:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            basis = jordan_chains(A, tol=tol, normalization=normalization, cluster_tol=cluster_tol)
        if near_defective and basis.condition > 1e3 and tol < 1e-4:
            with warnings.catch_warnings(record=True) as caught2:
                warnings.simplefilter("always")
                nd = jordan_chains(A, tol=1e-4, normalization=normalization)
            if nd.condition < basis.condition:
                pre_messages.append(
                    f"near-defective: cond(U) = {basis.condition:.3g} with tol={tol:g}; used the Jordan chains of the "
                    f"nearby defective matrix instead (tol=1e-4, cond(U) = {nd.condition:.3g}, "
                    f"||AU-UJ||/(||A|| ||U||) = {nd.residual:.2e}); the design uses the exact V^H A U. "
                    "Pass near_defective=False to keep the eigenvector basis."
                )
                basis, caught = nd, caught2
                warnings.warn(pre_messages[-1], IllConditionedWarning, stacklevel=3)
        for w in caught:
            warnings.warn(w.message, w.category, stacklevel=3)
    elif isinstance(basis, ExactModalBasis):
        basis = basis.numeric(normalization)
    if basis.n != n:
        raise ControlDesignError(f"the modal basis is for {basis.n} states, A has {n}.")
    return basis, pre_messages + list(basis.warnings)


def _controllability(basis, bm, controllability_tol):
    """Step 3: the Section 3.2 test -- every Jordan block that is not asymptotically stable must
    be reached by b1 = V^H b (26) at its last chain vector."""
    ctrl = modal_controllability(basis, bm, tol=controllability_tol)
    bad = [k for k in ctrl.uncontrollable_blocks() if basis.blocks[k].eigenvalue.real >= -1e-12]
    if bad:
        desc = "; ".join(
            f"block {k} (lambda = {_fmt(basis.blocks[k].eigenvalue)}, size {basis.blocks[k].size}): "
            f"b1 at its last chain vector = {_fmt(np.ravel(ctrl.last_entries[k])[0])}"
            for k in bad
        )
        raise UncontrollableError(
            "the input b cannot influence every Jordan block that needs stabilising (Section 3.2: the entry of "
            f"b1 = V^H b at the last vector of each block must be non-zero): {desc}. Move or add an actuator "
            "so that b has a component along the left eigenvector of that block."
        )
    return ctrl


def _modal_hamiltonian(A, bm, Q, R, basis):
    """Step 4: the modal Hamiltonian matrix of (50), [[J^T, U^T Q U], [b1 R^-1 b1^T, -J]].

    Uses V^H A U (= J up to the basis residual) for exactness; returns ``(b1, V^H A U, H, hscale)``
    with ``hscale`` the scale of the physical Hamiltonian (47), on which the axis test is judged.
    """
    U, V = basis.U, basis.V
    Lam = basis.modal_matrix  # = J up to the basis residual
    b1 = V.conj().T @ bm  # (26)
    Qm = U.T @ Q @ U
    S_in = b1 @ np.linalg.solve(R, b1.T)
    Hm = np.block([[Lam.T, Qm], [S_in, -Lam]])  # (50)
    # eigenvalues of (50) are those of the physical Hamiltonian (47): judge the axis test on its scale
    hscale = max(1.0, np.linalg.norm(A, 2), np.linalg.norm(Q, 2), np.linalg.norm(bm @ np.linalg.solve(R, bm.T), 2))
    return b1, Lam, Hm, hscale


def _stable_eigenspace(Hm, n, hscale, method):
    """Step 5: the n eigenvalues J_C of (50) with positive real part and their eigenvectors
    [E1; F1] (Potter, (42)-(47), (50)) or an ordered Schur basis of the same subspace."""
    if method == "potter":
        w, X = sl.eig(Hm)
        on_axis = np.abs(w.real) <= 1e-7 * hscale  # defective axis eigenvalues split by ~sqrt(eps)
        if np.any(on_axis):
            raise ControlDesignError(
                "the Hamiltonian (50) has eigenvalues on the imaginary axis (" + ", ".join(_fmt(v) for v in w[on_axis])
                + "): a mode on or beyond the imaginary axis is not seen by Q ((A, Q) not detectable) or not "
                "stabilisable. Weight that mode in Q."
            )
        keep = np.where(w.real > 0)[0]
        if len(keep) != n:
            raise ControlDesignError(f"(50) has {len(keep)} eigenvalues with positive real part instead of {n}.")
        keep = keep[np.lexsort((-w[keep].imag, -np.round(w[keep].real, 10)))]
        return w[keep], X[:, keep]
    T, Z, sdim = sl.schur(Hm, output="complex", sort="rhp")
    w = np.diag(T)
    if np.any(np.abs(w.real) <= 1e-7 * hscale) or sdim != n:
        raise ControlDesignError(
            "the Hamiltonian (50) has eigenvalues on the imaginary axis: (A, Q) is not detectable or (A, b) not "
            "stabilisable. Weight every unstable or undamped mode in Q."
        )
    S = np.diag(T)[:n]
    S = S[np.lexsort((-S.imag, -np.round(S.real, 10)))]
    return S, Z[:, :n]


def _graph_blocks(EF, n, method, messages):
    """Step 6: split [E1; F1] (49) and check that F1 is invertible (the subspace is a graph,
    K1 = E1 F1^-1 exists); appends a warning to ``messages`` when Potter's vectors are nearly
    dependent."""
    E1, F1 = EF[:n], EF[n:]
    cond_EF = float(np.linalg.cond(EF))
    cond_F1 = float(np.linalg.cond(F1))
    if not np.isfinite(cond_F1) or cond_F1 > 1e12:
        raise ControlDesignError(
            f"F1 of (50) is singular (cond {cond_F1:.3g}); the stable invariant subspace is not a graph. "
            "Check that (A, b) is stabilisable and (A, Q) detectable."
        )
    if method == "potter" and cond_EF > 1e10:
        msg = (f"Potter's eigenvectors of (50) are nearly dependent (cond {cond_EF:.3g}); "
               "use method='schur' for a robust basis of the same subspace.")
        messages.append(msg)
        warnings.warn(msg, IllConditionedWarning, stacklevel=3)
    return E1, F1, cond_EF, cond_F1


def _riccati_matrices(A, bm, basis, E1, F1):
    """Step 7: K1 = E1 F1^-1 = U^T K U (53) and K = conj(V) K1 V^H (51), made real symmetric for
    real data; returns ``(K1, K complex, K, ||Im K||/||K||, real_data)``."""
    V = basis.V
    K1 = E1 @ np.linalg.inv(F1)
    Kc = V.conj() @ K1 @ V.conj().T
    imag = float(np.linalg.norm(Kc.imag) / max(np.linalg.norm(Kc), 1e-300))
    real_data = not np.iscomplexobj(A) and not np.iscomplexobj(bm)
    if real_data:
        K = Kc.real
    else:
        K = Kc
    K = 0.5 * (K + K.conj().T)
    return K1, Kc, K, imag, real_data


def _gains(K1, K, Lam, b1, bm, R):
    """Step 8: modal gain g0^T = -R^-1 b1^T K1 (53), physical gain G0^T = -R^-1 b^T K (48), (52)
    and the closed-loop modal matrix H1 = J + b1 g0^T (55)."""
    Rinv = np.linalg.inv(R)
    g0 = -(K1.T @ b1 @ Rinv.T)  # g0^T = -R^-1 b1^T K1  ->  g0 = -K1^T b1 R^-T
    G0 = -(K @ bm @ Rinv.T)
    H1 = Lam + b1 @ g0.T
    return g0, G0, H1


def _cross_check(A, bm, Q, R, K, Kc, real_data, messages):
    """Step 9: the diagnostics -- relative Riccati residual of (41) and the difference from
    :func:`scipy.linalg.solve_continuous_are` (an independent solver; real data only)."""
    res = riccati_residual(A, bm, Q, R, K if real_data else Kc)
    care_K, care_diff = None, float("nan")
    if real_data:
        try:
            care_K = sl.solve_continuous_are(A.astype(float), bm.astype(float), Q, R)
            care_diff = float(np.linalg.norm(K - care_K) / np.linalg.norm(care_K))
        except (np.linalg.LinAlgError, ValueError) as exc:  # pragma: no cover - diagnostic only
            messages.append(f"scipy solve_continuous_are failed for the cross-check: {exc}")
    return res, care_K, care_diff
