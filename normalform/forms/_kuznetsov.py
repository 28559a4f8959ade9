"""Kuznetsov's formulas for c1 and c2 from the multilinear forms B, C, D, E, written once.

Used by the invariant path (:func:`normalform.invariant_coefficients`) and the numeric path
(:func:`normalform.numeric_lyapunov`).  The forms are callables ``B(u, v)``, ``C(u, v, w)``, ...
(or, for :func:`c1_terms`, the evaluated vectors), the vectors NumPy arrays; the linear solves
belong to the caller.  Convention: :data:`normalform.CONVENTION` (``<q, q> = 1``, ``<p, q> = 1``,
``<a, b> = conj(a) . b``) and ``x = x0 + w q + conj(w q) + sum h_jk w^j wbar^k / (j! k!)``.

References: Kuznetsov, *Elements of Applied Bifurcation Theory*, 3rd ed. (2004), (3.20) for c1
and Section 8.7 / (8.23) for the normal form; Kuznetsov (1999), SIAM J. Numer. Anal. 36,
1104-1124, Section 3 (the formula MatCont implements) for c2.  The labels K1..K9 are those of
:mod:`normalform.forms._invariant`.
"""

from __future__ import annotations

from typing import Callable, Sequence

import numpy as np

__all__ = ["rhs_h20", "rhs_h11", "c1_terms", "project", "rhs_h30", "rhs_h40", "rhs_h31", "rhs_h22", "c2_terms"]

Form = Callable[..., np.ndarray]


def rhs_h20(B: Form, q: np.ndarray) -> np.ndarray:
    """K1: ``(2 i omega - A) h20 = B(q, q)`` (Kuznetsov 2004, (3.20))."""
    return B(q, q)


def rhs_h11(B: Form, q: np.ndarray) -> np.ndarray:
    """K2: ``-A h11 = B(q, qbar)`` (Kuznetsov 2004, (3.20))."""
    return B(q, q.conj())


def c1_terms(C_qqqb: np.ndarray, B_qbh20: np.ndarray, B_qh11: np.ndarray) -> list[np.ndarray]:
    """K3: the three terms of ``R21 = C(q, q, qbar) + B(qbar, h20) + 2 B(q, h11)``.

    ``G21 = <p, R21>`` and ``c1 = G21 / 2`` (Kuznetsov 2004, (3.20)); :func:`project` with
    ``factor = 2`` gives ``c1`` and the size of its terms.
    """
    return [C_qqqb, B_qbh20, 2 * B_qh11]


def project(p: np.ndarray, terms: Sequence[np.ndarray], factor: float) -> tuple[complex, float]:
    """``<p, sum(terms)> / factor`` and ``sum |<p, term>| / factor`` (the scale of the cancellation).

    ``factor`` is 2 for ``c1 = G21 / 2`` and 12 for ``c2 = G32 / 12``.
    """
    value = complex(np.vdot(p, np.sum(terms, axis=0))) / factor
    scale = float(sum(abs(np.vdot(p, t)) for t in terms)) / factor
    return value, scale


def rhs_h30(B: Form, C: Form, q, h20) -> np.ndarray:
    """K4: ``(3 i omega - A) h30 = C(q, q, q) + 3 B(q, h20)``."""
    return C(q, q, q) + 3 * B(q, h20)


def rhs_h40(B: Form, C: Form, D: Form, q, h20, h30) -> np.ndarray:
    """K6: ``(4 i omega - A) h40 = D(q,q,q,q) + 6 C(q,q,h20) + 4 B(q,h30) + 3 B(h20,h20)``."""
    return D(q, q, q, q) + 6 * C(q, q, h20) + 4 * B(q, h30) + 3 * B(h20, h20)


def rhs_h31(B: Form, C: Form, D: Form, q, h20, h11, h21, h30, G21: complex) -> np.ndarray:
    """K7: ``(2 i omega - A) h31 = D(q,q,q,qbar) + 3 C(q,q,h11) + 3 C(q,qbar,h20) + 3 B(q,h21)
    + B(qbar,h30) + 3 B(h20,h11) - 3 G21 h20`` (Kuznetsov 1999, Section 3)."""
    qb = q.conj()
    R31 = (D(q, q, q, qb) + 3 * C(q, q, h11) + 3 * C(q, qb, h20) + 3 * B(q, h21) + B(qb, h30)
           + 3 * B(h20, h11))
    return R31 - 3 * G21 * h20


def rhs_h22(B: Form, C: Form, D: Form, q, h20, h11, h21, G21: complex) -> np.ndarray:
    """K8: ``-A h22 = D(q,q,qbar,qbar) + 4 C(q,qbar,h11) + C(q,q,h02) + C(qbar,qbar,h20) + 2 B(q,h12)
    + 2 B(qbar,h21) + B(h20,h02) + 2 B(h11,h11) - 4 Re(G21) h11`` (Kuznetsov 1999, Section 3)."""
    qb, h02, h12 = q.conj(), h20.conj(), h21.conj()
    R22 = (D(q, q, qb, qb) + 4 * C(q, qb, h11) + C(q, q, h02) + C(qb, qb, h20) + 2 * B(q, h12)
           + 2 * B(qb, h21) + B(h20, h02) + 2 * B(h11, h11))
    return R22 - 4 * G21.real * h11


def c2_terms(B: Form, C: Form, D: Form, E: Form, q, h20, h11, h21, h30, h31, h22) -> list[np.ndarray]:
    """K9: the terms of ``R32``; ``G32 = <p, R32>``, ``c2 = G32 / 12`` with ``<p, h21> = 0``
    (Kuznetsov 1999, Section 3, the generalised Hopf point; MatCont's formula)."""
    qb, h02, h12 = q.conj(), h20.conj(), h21.conj()
    return [E(q, q, q, qb, qb), D(q, q, q, h02), 6 * D(q, q, qb, h11), 3 * D(q, qb, qb, h20),
            3 * C(q, q, h12), 6 * C(q, qb, h21), C(qb, qb, h30), 3 * C(q, h20, h02),
            6 * C(q, h11, h11), 6 * C(qb, h20, h11),
            3 * B(q, h22), 2 * B(qb, h31), 3 * B(h20, h12), 6 * B(h11, h21), B(h30, h02)]
