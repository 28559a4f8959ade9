"""First-order (multiple-scales) gain correction and the zero-order solution, paper 000 (58)-(84), (109)-(113).

With the zero-order design of :func:`~normalform.control.modal_lqr` (H1 = J + b1 g0^T), the closed-loop modal matrix H1 is
diagonalised, H1 U1 = U1 J1, V1^H U1 = I (59), J1 = diag(lambda_1i) (63).  The first-order gain
g1 (G1^T = g1^T V^H, i.e. g1 = U^T G1) enters the eps-equation (65) through mu = b2 g1^T U1 (66),
b2 = V1^H b1.  Removing secular terms (70) gives c_i(T1) = d_i exp(mu_ii T1) (71): the diagonal
entries mu_ii of mu shift the closed-loop exponents to lambda_1i + eps mu_ii (72).  Assigning them
in mu_e:

    P U1^T g1 = mu_e,   P = diag(b2)                      (74)-(75)
    g1 = M1 mu_e,       M1 = (P U1^T)^{-1}                 (76)-(77)
    G1 = M2 mu_e,       M2 = (P U1^T U^T)^{-1}             (78)-(79)

G1 must be real (80), so only half of mu_e is free; the rest is solved from Im(M2 mu_e) = 0.
A1 = A + b g0^T V^H and c = b g1^T V^H (84).

The zero-order solution (109)-(113) is x0(t) = U U1 zeta0(t), zeta0_i = d_i exp((lambda_1i + eps mu_ii) t),
d = V1^H V^H x(0) (73): the solution of x' = (A1 + eps W diag(mu_e) W^{-1}) x with W = U U1.  It is
*not* the response of the full-state law z = (G0 + eps G1)^T x, which keeps the off-diagonal
entries of mu too (x' = (A1 + eps W mu W^{-1}) x = (A + b (G0 + eps G1)^T) x); see
:func:`~normalform.control.simulate_closed_loop`.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import numpy as np

from .._frozen import FrozenResult
from .. import config as _config
from ..errors import ControlDesignError, UncontrollableError
from ._jordan import ModalBasis, _fmt, _fmt_matrix, jordan_chains
from ._lqr import ModalLQR

__all__ = ["FirstOrderCorrection", "MultipleScalesSolution", "first_order_correction", "multiple_scales_solution"]


@dataclass(repr=False, frozen=True)
class FirstOrderCorrection(FrozenResult):
    """Result of :func:`first_order_correction`, paper 000, (58)-(84).

    Parameters
    ----------
    lqr : ModalLQR
        The zero-order design (U, V, J, b1, g0, G0, H1, ...).
    closed_loop_basis : ModalBasis
        Modal matrices of H1: U1, V1, J1 (59), (63).
    U1, V1 : ndarray
        Right and left eigenvector matrices of H1.
    closed_loop_eigenvalues : ndarray
        diag(J1), ordered as in (102): upper half-plane first, then the conjugates.
    b2 : ndarray
        V1^H b1 (66).
    P : ndarray
        diag(b2) (75).
    M1, M2 : ndarray
        (P U1^T)^{-1} (77) and (P U1^T U^T)^{-1} (79).  M2 is invariant.
    mu_e : ndarray
        Assigned and solved diagonal coefficients mu_ii (75), (104)-(108).
    assigned : tuple of int
        Indices of the assigned entries.
    g1 : ndarray
        Modal first-order gain M1 mu_e (76) (the paper's (114) prints eps * g1 and calls it M2 mu_e).
    G1 : ndarray
        Physical first-order gain M2 mu_e (78), real (the paper's (115) prints eps * G1).  Invariant.
    mu_matrix : ndarray
        The full mu = b2 g1^T U1 (66).
    A1 : ndarray
        A + b g0^T V^H (84), real, with the eigenvalues (102).
    c : ndarray
        b g1^T V^H (84).
    imaginary_residual : float
        ||Im(M2 mu_e)|| / ||M2 mu_e|| before G1 was made real.
    conjugate_pairs : tuple of (int, int)
        Pairs of indices of conjugate closed-loop eigenvalues ((1,3), (2,4) in the paper, 1-based).
    warnings : tuple of str, default ()
        Conditioning messages.

    Examples
    --------
    >>> import numpy as np
    >>> from normalform.oracles import paper000_airfoil
    >>> A, b, Q = paper000_airfoil()  # paper 000: the airfoil at p_c (88), pitch moment (95), weights (97)
    >>> from normalform.control import first_order_correction, modal_lqr, multiple_scales_solution
    >>> lqr = modal_lqr(A, b, Q, tol=1e-6, cluster_tol=1e-3)  # (88) carries 8 digits
    >>> corr = first_order_correction(lqr, {0: -1, 1: -3})  # (104): mu_11 = -1, mu_22 = -3
    >>> corr.conjugate_pairs, np.round(corr.mu_e.real, 6).tolist()  # mu_33 = -1, mu_44 = -3 (108)
    (((0, 2), (1, 3)), [-1.0, -3.0, -1.0, -3.0])
    """

    lqr: ModalLQR
    closed_loop_basis: ModalBasis
    U1: np.ndarray
    V1: np.ndarray
    closed_loop_eigenvalues: np.ndarray
    b2: np.ndarray
    P: np.ndarray
    M1: np.ndarray
    M2: np.ndarray
    mu_e: np.ndarray
    assigned: tuple[int, ...]
    g1: np.ndarray
    G1: np.ndarray
    mu_matrix: np.ndarray
    A1: np.ndarray
    c: np.ndarray
    imaginary_residual: float
    conjugate_pairs: tuple[tuple[int, int], ...]
    warnings: tuple[str, ...] = ()

    def gain(self, eps: float) -> np.ndarray:
        """Full-state gain G0 + eps G1 of (14): z = (G0 + eps G1)^T x.

        Parameters
        ----------
        eps : float
            The small parameter (0.1 in Section 5).

        Returns
        -------
        ndarray (n,)
            The gain.
        """
        return self.lqr.G0 + eps * self.G1

    @property
    def W(self) -> np.ndarray:
        """U U1: the modal matrix of A1 (A1 W = W J1).

        Returns
        -------
        ndarray (n, n)
            W of (112).
        """
        return self.lqr.basis.U @ self.U1

    def __str__(self) -> str:
        lines = ["FirstOrderCorrection (58)-(84)"]
        lines.append("closed-loop eigenvalues (102): " + ", ".join(_fmt(v) for v in self.closed_loop_eigenvalues))
        lines.append("mu_e (108) = " + ", ".join(_fmt(v) for v in self.mu_e)
                     + f"  (assigned: {[i for i in self.assigned]}, solved from Im(M2 mu_e) = 0)")
        lines.append("G1 = M2 mu_e (78) = " + ", ".join(_fmt(v, 9) for v in self.G1))
        lines.append("g1 = M1 mu_e (76) = " + ", ".join(_fmt(v, 9) for v in self.g1))
        lines.append("M2 (79) =")
        lines.append(_fmt_matrix(self.M2, 8))
        lines.append("A1 (84) =")
        lines.append(_fmt_matrix(self.A1, 8))
        lines.append(f"diagnostics: ||Im(M2 mu_e)||/||M2 mu_e|| = {self.imaginary_residual:.2e}, "
                     f"cond(U1) = {self.closed_loop_basis.condition:.3g}, min |b2| = {np.min(np.abs(self.b2)):.3g}")
        for w in self.warnings:
            lines.append(f"warning: {w}")
        return "\n".join(lines)


def _conjugate_pairs(ev: np.ndarray, tol: float) -> tuple[tuple[int, int], ...]:
    pairs, used = [], set()
    for i, z in enumerate(ev):
        if i in used or abs(z.imag) <= tol:
            continue
        j = min((k for k in range(len(ev)) if k != i and k not in used), key=lambda k: abs(ev[k] - np.conj(z)), default=None)
        if j is not None and abs(ev[j] - np.conj(z)) <= max(tol, 1e-8 * abs(z)):
            pairs.append((i, j))
            used |= {i, j}
    return tuple(pairs)


def first_order_correction(
    lqr: ModalLQR,
    mu: Mapping[int, complex] | Sequence[complex | None],
    *,
    closed_loop_basis: ModalBasis | None = None,
    tol: float | None = None,
) -> FirstOrderCorrection:
    """First-order modification of the gain by assignment of the mu_ii, paper 000, (58)-(84).

    The method of multiple scales: the diagonal entries mu_ii of mu = b2 g1^T U1 (66) shift the
    closed-loop exponents to lambda_1i + eps mu_ii (72); assigning them gives
    g1 = M1 mu_e (76)-(77) and the real physical gain G1 = M2 mu_e (78)-(80).

    Parameters
    ----------
    lqr : ModalLQR
        Zero-order design from :func:`modal_lqr` (single input).
    mu : mapping of int to complex, or sequence of complex or None
        Assigned diagonal coefficients mu_ii (0-based indices in the order of
        ``closed_loop_eigenvalues``).  The paper assigns mu_11 = -1, mu_22 = -3 (104), i.e.
        ``{0: -1, 1: -3}``; the remaining entries are solved from Im(M2 mu_e) = 0 (80).
        Give one member of each conjugate pair; all zeros keeps the zero-order dynamics (81).
    closed_loop_basis : ModalBasis, optional
        Eigenvectors of H1 to use (e.g. with another scaling); by default :func:`jordan_chains`
        of H1 with the ``"unit"`` normalisation (unit columns, largest entry real positive: the
        normalisation printed in (103)).
    tol : float, default 1e-9
        Tolerance for the solvability of (80) and for b2_i != 0.

    Returns
    -------
    FirstOrderCorrection
        mu_e, g1, G1, M1, M2, A1 and the closed-loop modal matrices.

    Raises
    ------
    ControlDesignError
        Multi-input design, H1 defective, or Im(M2 mu_e) = 0 has no (unique) solution for the
        free entries.
    UncontrollableError
        Some b2_i = 0: that closed-loop mode cannot be shifted by g1 (74)-(76).

    Examples
    --------
    G1 of paper 000, Section 5 (the printed (115) is eps times it, eps = 0.1):

    >>> import numpy as np
    >>> from normalform.oracles import paper000_airfoil
    >>> A, b, Q = paper000_airfoil()  # paper 000: the airfoil at p_c (88), pitch moment (95), weights (97)
    >>> from normalform.control import first_order_correction, modal_lqr, multiple_scales_solution
    >>> lqr = modal_lqr(A, b, Q, tol=1e-6, cluster_tol=1e-3)  # (88) carries 8 digits
    >>> corr = first_order_correction(lqr, {0: -1, 1: -3})  # (104): mu_11 = -1, mu_22 = -3
    >>> np.round(corr.G1, 6).tolist()
    [21.285444, 1.821361, -0.760973, -8.190393]
    """
    tol = _config.resolve(tol, "control.tol")
    if not lqr.single_input:
        raise ControlDesignError("the first-order correction (58)-(84) is derived for a single input; b has "
                                 f"{lqr.b.shape[1]} columns.")
    n = lqr.A.shape[0]
    messages: list[str] = []
    if closed_loop_basis is None:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            closed_loop_basis = jordan_chains(lqr.H1, tol=tol, normalization="unit")
        for w in caught:
            messages.append(str(w.message))
            warnings.warn(w.message, w.category, stacklevel=2)
    cb = closed_loop_basis
    if not cb.is_semisimple:
        raise ControlDesignError(
            "the closed-loop modal matrix H1 (55) has a Jordan block; (63) requires distinct closed-loop "
            "eigenvalues. Change Q or R so that the optimal poles are distinct."
        )
    U1, V1 = cb.U, cb.V
    lam1 = cb.eigenvalues
    b1 = lqr.b1[:, 0]
    b2 = V1.conj().T @ b1
    small = np.abs(b2) <= tol * np.linalg.norm(b2)
    if np.any(small):
        raise UncontrollableError(
            f"b2 = V1^H b1 vanishes for closed-loop mode(s) {list(np.where(small)[0])} "
            f"(lambda = {', '.join(_fmt(v) for v in lam1[small])}): mu_ii of those modes cannot be assigned (74)-(76). "
            "Move the actuator."
        )
    P = np.diag(b2)
    U = lqr.basis.U
    M1 = np.linalg.inv(P @ U1.T)
    M2 = np.linalg.inv(P @ U1.T @ U.T)

    # ---- assignment (104)-(108)
    if isinstance(mu, Mapping):
        given = {int(k): complex(v) for k, v in mu.items()}
    else:
        mu = list(mu)
        if len(mu) != n:
            raise ControlDesignError(f"mu must have {n} entries (None for free ones), got {len(mu)}.")
        given = {i: complex(v) for i, v in enumerate(mu) if v is not None}
    bad = [k for k in given if not 0 <= k < n]
    if bad:
        raise ControlDesignError(f"mu indices {bad} out of range 0..{n - 1}.")
    free = [i for i in range(n) if i not in given]
    mu_e = np.zeros(n, dtype=complex)
    for k, v in given.items():
        mu_e[k] = v
    if free:
        # Im(M2_f (a + i b)) = -Im(M2_g mu_g):  [Im M2_f, Re M2_f] [a; b] = rhs
        Mf = M2[:, free]
        rhs = -(M2 @ mu_e).imag
        Amat = np.hstack([Mf.imag, Mf.real])
        sol, _, rank, sv = np.linalg.lstsq(Amat, rhs, rcond=None)
        if rank < Amat.shape[1]:
            raise ControlDesignError(
                f"Im(M2 mu_e) = 0 (80) does not determine the free entries {free} uniquely (rank {rank} < "
                f"{Amat.shape[1]}); assign exactly one member of each conjugate pair of closed-loop eigenvalues."
            )
        mu_e[free] = sol[: len(free)] + 1j * sol[len(free):]
    G1c = M2 @ mu_e
    imag_res = float(np.linalg.norm(G1c.imag) / max(np.linalg.norm(G1c), 1e-300))
    if imag_res > 1e-8:
        raise ControlDesignError(
            f"no real G1 exists for the assigned mu (||Im(M2 mu_e)||/||M2 mu_e|| = {imag_res:.2e}, (80)); assign "
            "mu for one member of each conjugate pair (the partner gets the conjugate) and leave the partners free."
        )
    G1 = G1c.real
    g1 = M1 @ mu_e
    mu_matrix = np.outer(b2, g1 @ U1)
    bvec = lqr.b[:, 0]
    A1 = lqr.A + np.outer(bvec, lqr.g0 @ lqr.basis.V.conj().T)
    if not np.iscomplexobj(lqr.A):
        if np.linalg.norm(A1.imag) > 1e-9 * np.linalg.norm(A1):
            messages.append(f"A1 has an imaginary part {np.linalg.norm(A1.imag):.2e}; the conjugate symmetry is broken.")
        A1 = A1.real
    c = np.outer(bvec, g1 @ lqr.basis.V.conj().T)
    if not np.iscomplexobj(lqr.A):
        c = c.real
    return FirstOrderCorrection(
        lqr=lqr, closed_loop_basis=cb, U1=U1, V1=V1, closed_loop_eigenvalues=lam1, b2=b2, P=P, M1=M1, M2=M2,
        mu_e=mu_e, assigned=tuple(sorted(given)), g1=g1, G1=G1, mu_matrix=mu_matrix, A1=A1, c=c,
        imaginary_residual=imag_res, conjugate_pairs=_conjugate_pairs(lam1, 1e-9), warnings=tuple(messages),
    )


@dataclass(repr=False, frozen=True)
class MultipleScalesSolution(FrozenResult):
    """Zero-order multiple-scales solution x0(t) = U U1 zeta0(t), paper 000, (72)-(73), (109)-(113).

    Built by :func:`multiple_scales_solution`; calling it gives x0(t).

    Parameters
    ----------
    correction : FirstOrderCorrection
        The first-order design.
    eps : float
        The small parameter.
    x_initial : ndarray
        x(0).
    d : ndarray
        zeta0(0) = V1^H V^H x(0) (73), (110) (normalisation-dependent).
    exponents : ndarray
        lambda_1i + eps mu_ii (109), (111).
    W : ndarray
        U U1 (112).
    terms : tuple
        Closed form (113): per conjugate pair (sigma, omega, C, S) with the contribution
        exp(sigma t) (C cos(omega t) + S sin(omega t)); per real exponent (sigma, 0, C, 0).

    Examples
    --------
    >>> import numpy as np
    >>> from normalform.oracles import paper000_airfoil
    >>> A, b, Q = paper000_airfoil()  # paper 000: the airfoil at p_c (88), pitch moment (95), weights (97)
    >>> from normalform.control import first_order_correction, modal_lqr, multiple_scales_solution
    >>> lqr = modal_lqr(A, b, Q, tol=1e-6, cluster_tol=1e-3)  # (88) carries 8 digits
    >>> corr = first_order_correction(lqr, {0: -1, 1: -3})  # (104): mu_11 = -1, mu_22 = -3
    >>> sol = multiple_scales_solution(corr, [1, 0, 0, 0], 0.1)
    >>> np.round(sol([0.0, 1.0]), 6)[:, 1].tolist()
    [0.255924, 0.891896, 0.688702, 0.229608]
    """

    correction: FirstOrderCorrection
    eps: float
    x_initial: np.ndarray
    d: np.ndarray
    exponents: np.ndarray
    W: np.ndarray
    terms: tuple = field(repr=False)

    @property
    def matrix(self) -> np.ndarray:
        """The linear system x0 solves: A1 + eps W diag(mu_e) W^{-1} (real).

        Returns
        -------
        ndarray (n, n)
            The matrix.
        """
        W = self.W
        M = self.correction.A1 + self.eps * W @ np.diag(self.correction.mu_e) @ np.linalg.inv(W)
        return M.real if np.linalg.norm(M.imag) <= 1e-10 * np.linalg.norm(M) else M

    def zeta0(self, t: Any) -> np.ndarray:
        """The modal coordinates zeta0(t) of (109)/(111), shape (n, len(t)).

        Parameters
        ----------
        t : float or array_like
            Times.

        Returns
        -------
        ndarray (n, len(t))
            ``d_i exp((lambda_1i + eps mu_ii) t)``.
        """
        t = np.atleast_1d(np.asarray(t, dtype=float))
        return self.d[:, None] * np.exp(np.outer(self.exponents, t))

    def __call__(self, t: Any) -> np.ndarray:
        """x0(t) (112), real, shape (n, len(t))."""
        x = self.W @ self.zeta0(t)
        return x.real

    def closed_form(self, names: Sequence[str] | None = None, digits: int = 6) -> str:
        """(113) as text: each state as a sum of exp(sigma t)(C cos(omega t) + S sin(omega t)).

        Parameters
        ----------
        names : sequence of str, optional
            State names (default ``x1, x2, ...``).
        digits : int, default 6
            Decimals printed.

        Returns
        -------
        str
            One line group per state.
        """
        n = self.W.shape[0]
        names = list(names) if names is not None else [f"x{i + 1}" for i in range(n)]
        lines = []
        for i in range(n):
            parts = []
            for sigma, omega, C, S in self.terms:
                if omega == 0:
                    parts.append(f"{C[i]:+.{digits}f} e^({sigma:.{digits}g} t)")
                else:
                    parts.append(f"e^({sigma:.{digits + 2}g} t) ({C[i]:.{digits}f} cos {omega:.{digits}f}t "
                                 f"{S[i]:+.{digits}f} sin {omega:.{digits}f}t)")
            lines.append(f"{names[i]} = " + "\n    + ".join(parts))
        return "\n".join(lines)

    def __str__(self) -> str:
        head = (f"MultipleScalesSolution (eps = {self.eps:g}): zero-order x0(t) of (109)-(113)\n"
                "d (110) = " + ", ".join(_fmt(v, 7) for v in self.d) + "\n"
                "exponents (111) = " + ", ".join(_fmt(v, 9) for v in self.exponents) + "\n")
        return head + self.closed_form()


def multiple_scales_solution(correction: FirstOrderCorrection, x_initial: Any, eps: float) -> MultipleScalesSolution:
    """The zero-order multiple-scales solution x0(t) of paper 000, (109)-(113), in closed form.

    ``x0(t) = U U1 zeta0(t)``, ``zeta0_i = d_i exp((lambda_1i + eps mu_ii) t)``,
    ``d = V1^H V^H x(0)`` (73): the solution of ``x' = (A1 + eps W diag(mu_e) W^{-1}) x``.  It is
    *not* the response of the full-state law ``z = (G0 + eps G1)^T x`` (see
    :func:`simulate_closed_loop`).

    Parameters
    ----------
    correction : FirstOrderCorrection
        The first-order design.
    x_initial : array_like (n,)
        x(0); the paper uses [1, 0, 0, 0].
    eps : float
        The small parameter of (10) (0.1 in Section 5).

    Returns
    -------
    MultipleScalesSolution
        Callable ``x0(t)`` with its closed form.

    Examples
    --------
    >>> import numpy as np
    >>> from normalform.oracles import paper000_airfoil
    >>> A, b, Q = paper000_airfoil()  # paper 000: the airfoil at p_c (88), pitch moment (95), weights (97)
    >>> from normalform.control import first_order_correction, modal_lqr, multiple_scales_solution
    >>> lqr = modal_lqr(A, b, Q, tol=1e-6, cluster_tol=1e-3)  # (88) carries 8 digits
    >>> corr = first_order_correction(lqr, {0: -1, 1: -3})  # (104): mu_11 = -1, mu_22 = -3
    >>> sol = multiple_scales_solution(corr, [1, 0, 0, 0], 0.1)
    >>> np.round(sol(0.0).ravel(), 12).tolist()
    [1.0, 0.0, 0.0, 0.0]
    >>> bool(np.all(sol.exponents.real < 0))
    True
    """
    x_initial = np.asarray(x_initial, dtype=float).ravel()
    U = correction.lqr.basis.U
    W = U @ correction.U1
    if x_initial.shape != (W.shape[0],):
        raise ControlDesignError(f"x_initial must have {W.shape[0]} entries, got {x_initial.shape}.")
    d = correction.V1.conj().T @ (correction.lqr.basis.V.conj().T @ x_initial)
    expo = correction.closed_loop_eigenvalues + eps * correction.mu_e
    terms = []
    pairs = correction.conjugate_pairs
    in_pair = {i for p in pairs for i in p}
    for i, j in pairs:
        k = i if expo[i].imag > 0 else j
        a = W[:, k] * d[k]
        terms.append((float(expo[k].real), float(expo[k].imag), 2 * a.real, -2 * a.imag))
    for i in range(len(expo)):
        if i not in in_pair:
            terms.append((float(expo[i].real), 0.0, (W[:, i] * d[i]).real, np.zeros(W.shape[0])))
    return MultipleScalesSolution(correction=correction, eps=float(eps), x_initial=x_initial, d=d, exponents=expo,
                                  W=W, terms=tuple(terms))
