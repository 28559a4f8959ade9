"""How far a Hopf normal form can be trusted: near-resonances and weakly damped modes.

The center-manifold coefficients solve ``(A - i kappa omega) h = ...`` for ``kappa = j - k``
(:mod:`normalform.manifold`, (*)); on the stable part of the spectrum this divides by
``lambda_s - i kappa omega``.  Two spectral situations make the result hold only in a small
neighbourhood of the Hopf point although nothing is singular:

* **near-resonance** ``lambda_s ~ i k omega`` (``k = 1..4``; ``k = 2, 3`` enter ``c1`` through
  ``h20``, ``c2`` through ``h30``, ``h31``; ``k = 4`` through ``h40`` at order 5; ``k = 1`` is a
  second pair near the critical one): with the relative distance
  ``d = |lambda_s - i k omega| / omega`` the coefficients grow like ``1/d`` (the issue's
  example: a pair at ``2 i omega - 0.01`` gives ``l1 = 498``), the next order like ``1/d^2``, so
  the truncated normal form describes the dynamics only while ``|z|^2 << d`` and
  ``|Re lambda'(0) mu| << d omega``;
* **weak damping** ``|Re lambda_s| << omega`` (``lambda_s`` near the imaginary axis, e.g. near a
  fold-Hopf or double-Hopf point): the center manifold attracts at the rate ``|Re lambda_s|``,
  so the reduction holds only for ``|Re lambda'(0) mu| << |Re lambda_s|``.

Both are flagged at ``d < VALIDITY_DISTANCE = 0.1``: there the small-divisor amplification is
at least ten, the range of validity in amplitude at most ``sqrt(0.1) ~ 0.3`` of its generic
size, and in ``mu`` at most a tenth -- beyond the ``O(1)`` constants a user expects; at larger
``d`` the effect is of the same size as those constants.  Each warning carries the distance
and an estimate of the ``|mu|`` below which the prediction can be trusted
(``d omega / |Re lambda'(0)|``).

Examples
--------
>>> import numpy as np
>>> w = validity_warnings(np.array([1j, -1j, -0.01 + 2j, -0.01 - 2j]), 1.0, 1.0)
>>> w[0]["kind"], w[0]["k"], round(w[0]["distance"], 6)
('near-resonance', 2, 0.01)
"""

from __future__ import annotations

import numpy as np

__all__ = ["VALIDITY_DISTANCE", "validity_warnings"]

#: Relative distance below which a near-resonance or a weakly damped mode is reported.
VALIDITY_DISTANCE = 0.1


def _fmt(z: complex) -> str:
    return f"{z.real:.6g}{z.imag:+.6g}i"


def validity_warnings(eigenvalues, omega: float, transversality: float | None = None, *,
                      distance: float = VALIDITY_DISTANCE, kmax: int = 4) -> list[dict]:
    """The validity warnings of a Hopf point (module docstring).

    Parameters
    ----------
    eigenvalues : array
        All eigenvalues of the Jacobian at the Hopf point (the critical pair included).
    omega : float
        The Hopf frequency (``> 0``).
    transversality : float, optional
        ``Re lambda'(0)``, for the estimate of the trustworthy ``|mu|``.
    distance : float
        Relative threshold (default :data:`VALIDITY_DISTANCE`).
    kmax : int
        Resonances ``k omega`` with ``k = 1..kmax``.

    Returns
    -------
    list of dict
        One per warning, with ``kind`` ("near-resonance" or "weakly damped"), ``eigenvalue``
        ``[re, im]``, ``distance`` (relative to omega), ``k`` (resonances), ``mu_limit`` and
        ``message``.

    Examples
    --------
    A third eigenvalue at ``2.05 i`` lies within 10 % of the resonance ``2 omega``:

    >>> from normalform.equilibria import validity_warnings
    >>> ws = validity_warnings([1j, -1j, -0.01 + 2.05j, -0.01 - 2.05j, -3.0], 1.0)
    >>> [(w["kind"], w["k"], round(w["distance"], 4)) for w in ws]  # |2.05i - 0.01 - 2i| / omega
    [('near-resonance', 2, 0.051)]
    >>> validity_warnings([1j, -1j, -3.0], 1.0)
    []
    """
    ev = np.asarray(eigenvalues, dtype=complex).ravel()
    omega = float(omega)
    if omega <= 0 or ev.size == 0:
        return []
    # drop the critical pair
    others = list(ev)
    for target in (1j * omega, -1j * omega):
        if others:
            i = int(np.argmin([abs(v - target) for v in others]))
            others.pop(i)
    out = []
    tr = abs(float(transversality)) if transversality not in (None, 0) and np.isfinite(transversality) else None
    for lam in others:
        if lam.imag < 0:
            continue  # the conjugate is reported
        best = None
        for k in range(1, kmax + 1):
            d = abs(lam - 1j * k * omega) / omega
            if d < distance and (best is None or d < best[1]):
                best = (k, d)
        if best is not None:
            k, d = best
            mu_lim = d * omega / tr if tr else None
            out.append({
                "kind": "near-resonance", "k": k, "eigenvalue": [float(lam.real), float(lam.imag)],
                "distance": float(d), "mu_limit": mu_lim,
                "message": (f"eigenvalue {_fmt(lam)} is near the 1:{k} resonance {k} i omega (relative distance "
                            f"{d:.3g} < {distance:g}): the coefficients carry a small divisor ~1/{d:.3g}; the normal "
                            f"form holds only for |z|^2 << {d:.3g}" + (f" and |mu| << {mu_lim:.3g}" if mu_lim else "")),
            })
            continue
        d = abs(lam.real) / omega
        if d < distance:
            mu_lim = abs(lam.real) / tr if tr else None
            out.append({
                "kind": "weakly damped", "k": None, "eigenvalue": [float(lam.real), float(lam.imag)],
                "distance": float(d), "mu_limit": mu_lim,
                "message": (f"eigenvalue {_fmt(lam)} is close to the imaginary axis (|Re lambda| / omega = {d:.3g} "
                            f"< {distance:g}): the center manifold attracts slowly; the reduction holds only for "
                            + (f"|mu| << {mu_lim:.3g}" if mu_lim else "small |mu|")),
            })
    return out
