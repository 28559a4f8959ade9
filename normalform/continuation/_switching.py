"""Branch switching at a period-doubling point onto the branch of period-doubled cycles.

At a period doubling of a cycle ``x(t)`` of period ``T`` a Floquet multiplier is ``-1``: the
variational equation ``v' = f_x(x(t)) v`` has a solution with ``v(t + T) = -v(t)``, periodic
with period ``2 T``.  On the doubled cycle (``x`` traversed twice, period ``2 T``) the branch
of cycles has a pitchfork: the doubled original branch, and the branch of period-doubled
cycles leaving in the direction ``v`` (Kuznetsov 2004, Sec. 10.3.3; the AUTO-07P manual,
``ISW = -1`` at ``PD``).  The start is the one used at a Hopf point (:func:`~normalform.continuation.continue_from_hopf`): the
predictor ``x_2 + eps v`` is corrected on the hyperplane through it orthogonal to ``v``.
Because ``v`` is anti-periodic over ``T``, it is orthogonal (in the integral inner product
over the doubled period) to every ``T``-periodic function, so that hyperplane does not meet
the doubled original branch near the period doubling.

``v`` is computed from the collocation blocks of the located orbit: the eigenvector of the
monodromy matrix for the multiplier nearest ``-1``, propagated interval by interval with
the same transfer matrices (condensation of parameters), so it is the collocation solution of the
variational equation on the orbit's own mesh.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Sequence

import numpy as np

from ..progress import Progress, progress_reporter
from ..errors import OptionError
from ._arclength import ContinuationSettings, _Engine, _Problem, _run, _settings, _Start, parameter_window
from ._branch import Branch, SpecialPoint
from ._collocation import Collocation
from ..model._kernels import system_kernels
from ..equilibria._hopf_point import _index

__all__ = ["continue_from_period_doubling", "period_doubling_direction"]


def period_doubling_direction(system, orbit, parameter: str, pvec) -> tuple[np.ndarray, complex]:
    """The period-doubling eigenfunction on the nodes of ``orbit``: ``(V (n, nnodes), multiplier)``.

    ``V`` solves the collocated variational equation from the eigenvector of the monodromy
    matrix for the multiplier nearest ``-1``; it is normalised to unit largest entry.
    """
    k = system_kernels(system)
    c = Collocation(k, np.asarray(pvec, float), _index(system, parameter), np.asarray(orbit.mesh, float), orbit.ncol)
    pv = c.params(orbit.value)
    n, m = c.n, c.ncol
    _, C, _ = c.blocks(np.asarray(orbit.nodes, float), float(orbit.period), pv)
    Y = -np.linalg.solve(C[:, :, n:], C[:, :, :n])  # nodes 1..m of interval j from its node 0
    M = np.eye(n)
    for j in range(c.ntst):
        M = Y[j, -n:, :] @ M
    mult, vecs = np.linalg.eig(M)
    i = int(np.argmin(np.abs(mult + 1.0)))
    psi = np.real(vecs[:, i])
    V = np.empty((n, c.nnodes))
    V[:, 0] = psi
    for j in range(c.ntst):
        V[:, j * m + 1:(j + 1) * m + 1] = (Y[j] @ V[:, j * m]).reshape(m, n).T
    return V / np.abs(V).max(), complex(mult[i])


def continue_from_period_doubling(
    branch: Branch,
    point: SpecialPoint | None = None,
    *,
    to: float | None = None,
    window: Sequence[float] | None = None,
    bracket: Sequence[float] | None = None,
    amplitude: float | None = None,
    values: Sequence[float] = (),
    settings: ContinuationSettings | None = None,
    progress: Progress = False,
    **options,
) -> Branch:
    """Switch at a period-doubling point of ``branch`` onto the period-doubled cycles and continue them.

    Parameters
    ----------
    branch : Branch
        A branch with a located period doubling (``PD``), e.g. from
        :func:`~normalform.continuation.continue_from_hopf`.
    point : SpecialPoint, optional
        The PD point (default: the first).
    to, window, bracket, values, settings, progress
        As :func:`~normalform.continuation.continue_from_hopf`; the window is about the PD value.  The
        mesh is the PD orbit's, doubled (``2 NTST`` intervals), unless ``ntst`` is given.
    amplitude : float, optional
        ``eps`` of the predictor ``x_2 + eps v`` in the weighted norm (default ``ds``).
    **options
        Fields of :class:`~normalform.continuation.ContinuationSettings` overriding ``settings``.

    Returns
    -------
    Branch
        The period-doubled cycles (period about ``2 T``), starting at the doubled PD orbit
        (labelled ``PD``); ``.parent`` is the PD point of ``branch``.

    Examples
    --------
    The Rossler system (``b = 1/5``, ``c = 57/10``): the cycle born near ``a = 0``
    period-doubles at ``a = 0.10964``; the switched branch starts at twice the period
    (a run of a few seconds):

    >>> import normalform as nf
    >>> from normalform.continuation import continue_from_hopf, continue_from_period_doubling
    >>> ros = nf.System.from_equations(
    ...     ["x", "y", "z"], ["-y - z", "x + a*y", "b + z*(x - c)"], {"a": 0, "b": "1/5", "c": "57/10"},
    ...     name="rossler", hopf={"parameter": "a", "bracket": (-0.1, 0.1)})
    >>> branch = continue_from_hopf(ros, to=0.115)
    >>> pd = branch.special("PD")[0]
    >>> round(pd.value, 4)
    0.1096
    >>> doubled = continue_from_period_doubling(branch, to=0.12)
    >>> round(float(doubled.periods[0] / pd.period), 6), doubled.status
    (2.0, 'complete')
    """
    if point is None:
        pds = branch.special("PD")
        if not pds:
            raise OptionError("the branch has no period-doubling point (PD) to switch at.")
        point = pds[0]
    if point.kind != "PD":
        raise OptionError(f"branch switching onto period-doubled cycles needs a PD point, got {point.kind!r}.")
    system = branch.system
    pv = branch.diagnostics.get("parameter_values")
    if system is None or pv is None:
        raise OptionError("this branch does not record its model and parameter values; recompute it with "
                         "continue_from_hopf.")
    pvec = np.array([pv[name] for name in system.parameter_names], float)
    orb = branch.orbits[point.index]
    N = orb.mesh.size - 1
    base = _settings(settings, {})
    user_ntst = "ntst" in options or settings is not None
    s = _settings(replace(base, ncol=orb.ncol, ntst=2 * N if not user_ntst else base.ntst), options)
    V, mu = period_doubling_direction(system, orb, branch.parameter, pvec)
    X = np.asarray(orb.nodes, float)
    X2 = np.hstack([X[:, :-1], X])
    V2 = np.hstack([V[:, :-1], float(np.real(mu)) * V])
    V2[:, -1] = V2[:, 0]
    mesh2 = np.concatenate([orb.mesh / 2, 0.5 + orb.mesh[1:] / 2])
    eng = _Engine(system, branch.parameter, pvec, replace(s, ntst=2 * N), mesh=mesh2)
    c = eng.coll
    u0 = c.join(X2, 2 * orb.period, orb.value)
    d = c.join(V2, 0.0, 0.0)
    if s.ntst != 2 * N:  # onto a uniform mesh of the requested size
        eng = _Engine(system, branch.parameter, pvec, s)
        u0 = eng.coll.join(c.interpolate_to(X2, eng.coll), 2 * orb.period, orb.value)
        d = eng.coll.join(c.interpolate_to(V2, eng.coll), 0.0, 0.0)
    d = d / eng.wnorm(d)
    eps = s.ds if amplitude is None else float(amplitude)
    mult = np.asarray(point.multipliers, complex) ** 2
    start = _Start("PD", u0, u0 + eps * d, mult, hopf=None, parent=point, what="period doubling")
    win = parameter_window(orb.value, to, window, branch.parameter)
    values = tuple(float(v) for v in values)
    if win is not None:
        bad = [v for v in values if not win[0] <= v <= win[1]]
        if bad:
            raise OptionError(f"values {bad} are outside the window [{win[0]:g}, {win[1]:g}].")
    if bracket is not None:
        bracket = tuple(float(b) for b in bracket)
    request = (f"to = {to:g}" if to is not None else f"window [{win[0]:g}, {win[1]:g}]" if win is not None
               else "no window")
    return _run(_Problem(eng, start, win, bracket, values, progress_reporter(progress), request))
