"""Covariance of a least-squares estimate from the column-scaled Jacobian (never ``inv(J^T J)``).

For residuals ``r(theta)`` with Jacobian ``J`` at the estimate, the Gauss-Newton covariance is
``s^2 (J^T J)^-1``.  Forming ``J^T J`` squares the condition number; instead the columns are
scaled to unit norm, ``J = Js S`` with ``S = diag(|J_j|)``, and the thin SVD
``Js = U Sigma V^T`` gives

    (J^T J)^+ = S^-1 V Sigma^-2 V^T S^-1,

with singular values below ``rcond * sigma_max`` treated as zero (a pseudo-inverse: the
unidentifiable directions get no variance and are flagged by ``rank < p``).  The condition
number ``sigma_max / sigma_min`` of ``Js`` is the one reported with every fit (column scaling
makes it independent of the parameters' units).

Examples
--------
>>> import numpy as np
>>> J = np.array([[1.0, 0.0], [0.0, 1e6], [1.0, 1e6]])
>>> info = scaled_gauss_newton(J)
>>> bool(np.allclose(info.inverse, np.linalg.inv(J.T @ J)))
True
>>> round(info.condition, 6)
1.732051
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["GaussNewtonInverse", "scaled_gauss_newton"]


@dataclass(frozen=True)
class GaussNewtonInverse:
    """``(J^T J)^+`` from the column-scaled SVD, and its diagnostics.

    Attributes
    ----------
    inverse : ndarray (p, p), ``(J^T J)^+``
    singular_values : ndarray, of the column-scaled Jacobian (descending)
    condition : float, ``sigma_max / sigma_min`` (``inf`` if rank-deficient)
    rank : int
    scale : ndarray (p,), column norms of ``J``
    V : ndarray (p, p), right singular vectors (rows of ``V^T`` as columns)
    """

    inverse: np.ndarray
    singular_values: np.ndarray
    condition: float
    rank: int
    scale: np.ndarray
    V: np.ndarray

    def solve(self, b: np.ndarray) -> np.ndarray:
        """``(J^T J)^+ b``."""
        return self.inverse @ b


def scaled_gauss_newton(J: np.ndarray, rcond: float | None = None) -> GaussNewtonInverse:
    """``(J^T J)^+`` by the SVD of the column-scaled ``J`` (see the module docstring)."""
    J = np.asarray(J, dtype=float)
    m, p = J.shape
    scale = np.linalg.norm(J, axis=0)
    safe = np.where(scale > 0, scale, 1.0)
    _, sv, Vt = np.linalg.svd(J / safe, full_matrices=False)
    tol = (max(m, p) * np.finfo(float).eps if rcond is None else rcond) * (sv[0] if sv.size else 0.0)
    keep = sv > tol
    inv_s2 = np.where(keep, 1.0 / np.where(keep, sv, 1.0) ** 2, 0.0)
    core = (Vt.T * inv_s2) @ Vt
    inverse = core / np.outer(safe, safe)
    inverse[scale == 0, :] = 0.0
    inverse[:, scale == 0] = 0.0
    rank = int(keep.sum())
    cond = float(sv[0] / sv[-1]) if sv.size and sv[-1] > 0 and rank == p else math.inf
    return GaussNewtonInverse(inverse=0.5 * (inverse + inverse.T), singular_values=sv, condition=cond, rank=rank,
                              scale=scale, V=Vt.T)
