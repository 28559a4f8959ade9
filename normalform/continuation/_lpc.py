"""Continuation of folds of cycles (LPC) in two parameters, from a fold of a branch or from a Bautin point.

Defining system (minimally augmented; Govaerts, Kuznetsov & Dhooge 2005, SIAM J. Sci.
Comput. 27, 231-252, Sec. 3.2; Kuznetsov, Govaerts, Doedel & Dhooge 2005, SIAM J. Numer.
Anal. 43, 1407-1435; MatCont's LPC curve)
-----------------------------------------------------------------------------------------
Unknowns ``u = (x(.), T, alpha_1, alpha_2)`` on the collocation mesh of
:mod:`._collocation`.  With ``F(u)`` the collocation, periodicity and phase equations and
``J = d F / d(x, T)`` (square), a fold of cycles is where ``J`` is singular.  The scalar

    [ J    b ] [ v ]   [ 0 ]
    [ c^T  0 ] [ g ] = [ 1 ]                                            (LPC)

vanishes exactly there (``b``, ``c`` approximate left and right null vectors of ``J``,
renewed at every accepted point), so the fold curve is ``F(u) = 0, g(u) = 0``: one equation
more than the periodic-orbit problem, one free parameter more.  The derivatives of ``g``
are ``g_z = -w^T (d J / d z) v`` with ``[w; h]`` from the transposed system; ``d J / d z``
applied to ``v`` needs the second derivatives ``f_xx``, ``f_xp`` and ``f_p`` at the
collocation points (compiled kernels, one vectorised call each).  Both bordered matrices
are factorised by SuperLU on patterns fixed per mesh.

Start at a Bautin point (MatCont's ``init_GH_LPC``; Kuznetsov 2004, Sec. 8.3)
---------------------------------------------------------------------------------
Near a generalised Hopf point the normal form is ``w' = lambda(alpha) w + c1(alpha) w|w|^2 +
c2 w|w|^4`` (this toolkit's convention, :data:`normalform.CONVENTION`); cycles have
``R = |w|^2`` with ``Re lambda + Re c1 R + Re c2 R^2 = 0`` and fold where also
``Re c1 + 2 Re c2 R = 0``:

    Re c1(alpha) = -2 Re c2 R,     Re lambda(alpha) = Re c2 R^2.

The first fixes the position ``s = -2 Re c2 R / (d Re c1 / ds)`` along the Hopf curve (so
the fold curve leaves on the side where ``l1`` has the sign opposite to ``l2``), the second
the offset ``Re c2 R^2 grad(Re lambda) / |grad(Re lambda)|^2`` off it (towards the stable
side of the equilibrium when ``l2 < 0``).  The predicted cycle is
``x0 + 2 sqrt(R) Re(q e^(i theta)) + R Re(h20 e^(2 i theta)) + R h11`` with period
``2 pi / (omega + Im c1 R)``; it is corrected on the hyperplane orthogonal to its secant
from the Bautin point, as the first orbit at a Hopf point (:mod:`._arclength`).

The curve stops at either end of the window of the second parameter (and of
``first_window``), or, approaching a Bautin point, when the cycles' amplitude falls below
``end_amplitude`` times the largest seen: the end point is then labelled ``GH`` at the
zero-amplitude limit extrapolated from the last points (``R`` scales as the distance to the
Bautin point along the curve).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from typing import Sequence

import numpy as np
import scipy.sparse.linalg as spla

from .. import config as _config
from ..errors import CurveError, DegenerateError, OptionError, OptionTypeError, WrongSideError
from ..model._kernels import system_kernels
from ..equilibria._hopf_point import _index, _newton_equilibrium, _resolve_parameter
from ._arclength import CONDENSED_MAX_STATES, parameter_window
from ._branch import Branch, Orbit, SpecialPoint
from ._collocation import Collocation, _broadcast_rows
from ._curves import Curve, CurvePoint
from ..progress import Progress, progress_reporter, report_progress
from ..forms._invariant import invariant_coefficients

__all__ = ["FoldCurveSettings", "continue_fold_of_cycles"]


@dataclass(frozen=True)
class FoldCurveSettings:
    """Numerical settings of a fold-of-cycles continuation.

    Attributes
    ----------
    ntst, ncol : mesh (a start on a branch keeps the branch's mesh and ``ncol``)
    ds, ds_min, ds_max : pseudo-arclength steps (scaled variables: parameters relative to
        their start values, the orbit relative to its amplitude, the period to its value)
    max_steps : step budget (per direction)
    max_angle : largest angle between consecutive tangents (radians)
    growth : step growth after an easy corrector (at most 3 Newton iterations)
    newton_tol, newton_maxiter : corrector tolerance (relative, max-norm) and iterations
    end_amplitude : stop when the amplitude falls below this fraction of the largest seen
        (the curve reaches a Bautin point)
    amplitude0 : the normal-form amplitude ``sqrt(R)`` of the first predicted cycle at a
        Bautin point (default: a step ``ds`` along the Hopf curve)

    Examples
    --------
    >>> from normalform.continuation import FoldCurveSettings
    >>> FoldCurveSettings(ntst=30).ntst
    30
    """

    ntst: int = 40
    ncol: int = 4
    ds: float = field(default_factory=_config.default("fold_curve.ds"))
    ds_min: float = field(default_factory=_config.default("fold_curve.ds_min"))
    ds_max: float = field(default_factory=_config.default("fold_curve.ds_max"))
    max_steps: int = 300
    max_angle: float = 0.3
    growth: float = 1.4
    newton_tol: float = field(default_factory=_config.default("fold_curve.newton_tol"))
    newton_maxiter: int = 10
    end_amplitude: float = 0.05
    amplitude0: float | None = None

    def __post_init__(self):
        if not 0 < self.ds_min <= self.ds <= self.ds_max:
            raise OptionError(f"need 0 < ds_min <= ds <= ds_max, got {self.ds_min}, {self.ds}, {self.ds_max}.")
        if self.ntst < 2 or self.ncol < 1:
            raise OptionError(f"need ntst >= 2 and ncol >= 1, got {self.ntst}, {self.ncol}.")
        if not 0 < self.end_amplitude < 1:
            raise OptionError(f"end_amplitude must be in (0, 1), got {self.end_amplitude}.")


# ---------------------------------------------------------------------- the defining system
class FoldOfCyclesSystem:
    """The collocation problem with the fold condition ``g = 0`` (module docstring), on one mesh."""

    def __init__(self, system, first: str, second: str, pvec, mesh, ncol):
        self.system = system
        self.k = system_kernels(system)
        self.n = system.n
        self.i = (_index(system, first), _index(system, second))
        self.names = (system.parameter_names[self.i[0]], system.parameter_names[self.i[1]])
        self.pvec = np.array(pvec, float)
        self.coll = Collocation(self.k, self.pvec, self.i[0], np.asarray(mesh, float), ncol)
        self.b = None
        self.c = None

    # layout u = [X (G n), T, a1, a2]
    @property
    def nx(self) -> int:
        return self.n * self.coll.nnodes

    def split(self, u):
        X = u[:self.nx].reshape(self.coll.nnodes, self.n).T
        return X, float(u[self.nx]), u[self.nx + 1:self.nx + 3]

    def join(self, X, T, a):
        return np.concatenate([np.asarray(X, float).T.ravel(), [T], np.asarray(a, float)])

    def params(self, a):
        pv = self.pvec.copy()
        pv[self.i[0]], pv[self.i[1]] = a[0], a[1]
        return pv

    def remesh(self, mesh):
        new = FoldOfCyclesSystem.__new__(FoldOfCyclesSystem)
        new.__dict__.update(self.__dict__)
        new.coll = self.coll.remesh(None, mesh)
        return new

    def phase(self, uref):
        X, _, _ = self.split(uref)
        g = self.coll.phase_gradient(X)
        return g, float(g @ uref[:self.nx])

    # the bordered J and g
    def _bordered(self, C, G, pg):
        c = self.coll
        nx = self.nx
        cols = np.zeros((nx, 2))
        cols[:G.shape[0] * G.shape[1], 0] = G[:, :, 0].ravel()
        cols[:, 1] = self.b[:nx]
        rows = np.zeros((2, nx + 2))
        rows[0, :nx] = pg
        rows[0, nx + 1] = self.b[nx]
        rows[1, :nx + 1] = self.c
        return c.bordered_pattern(2, 2).matrix(c.core_values(C), cols, rows)

    def fold_function(self, u, pg, blocks=None):
        """``g``, ``v`` (right null vector of J, (G n + 1)), ``w`` (left), the factorisation of the bordered J."""
        X, T, a = self.split(u)
        pv = self.params(a)
        if blocks is None:
            blocks = self.coll.blocks(X, T, pv, self.i)
        _, C, G = blocks
        M = self._bordered(C, G, pg)
        lu = spla.splu(M, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.1)
        e = np.zeros(self.nx + 2)
        e[-1] = 1.0
        sv = lu.solve(e)
        sw = lu.solve(e, trans="T")
        return float(sv[-1]), sv[:-1], sw[:-1], lu

    def fold_gradient(self, u, v, w) -> np.ndarray:
        """``g_u = -w^T (dJ/du) v`` over ``(X, T, a1, a2)``."""
        c = self.coll
        n, nc = self.n, c.ntst * c.ncol
        X, T, a = self.split(u)
        pv = self.params(a)
        V = v[:self.nx].reshape(c.nnodes, n).T
        vT = float(v[self.nx])
        W = w[:nc * n].reshape(nc, n).T  # collocation-row part, (n, nc)
        Xc = c.at_colloc(X)
        Vc = c.at_colloc(V)
        hc = c._hc
        k = self.k
        Jd = c.dense_jacobians(Xc, pv)  # (nc, n, n)
        T2 = k.derivative(2)
        fxx = np.zeros((n, nc))
        if T2.nnz:
            vals = _broadcast_rows(T2.values(Xc, pv), T2.nnz, nc)
            idx = T2.index
            np.add.at(fxx, idx[:, 2], vals * W[idx[:, 0]] * Vc[idx[:, 1]])
        JtW = np.einsum("cab,ac->bc", Jd, W)
        WX = -T * hc[None, :] * fxx - hc[None, :] * vT * JtW
        gX = -c._apply_T(c._basis[3], WX).T.ravel()
        JV = np.einsum("cab,bc->ac", Jd, Vc)
        gT = float(np.sum(hc[None, :] * W * JV))
        ga = np.empty(2)
        for col, idx_p in enumerate(self.i):
            fp = _broadcast_rows(k.dfdp(idx_p)(Xc, pv), n, nc)
            dJ = k.djac_dp(idx_p)
            fxpV = np.zeros((n, nc))
            if dJ.nnz:
                vals = _broadcast_rows(dJ.values(Xc, pv), dJ.nnz, nc)
                np.add.at(fxpV, dJ.index[:, 0], vals * Vc[dJ.index[:, 1]])
            ga[col] = float(np.sum(hc[None, :] * W * (T * fxpV + vT * fp)))
        return np.concatenate([gX, [gT], ga])

    def residual(self, u, pg, pref, g=None):
        X, T, a = self.split(u)
        pv = self.params(a)
        R = self.coll.colloc_residual(X, T, pv)
        if g is None:
            g = self.fold_function(u, pg)[0]
        return np.concatenate([R, X[:, -1] - X[:, 0], [pg @ u[:self.nx] - pref, g]])

    def newton_matrix(self, u, pg, blocks, grad, row):
        c = self.coll
        nx = self.nx
        _, C, G = blocks
        cols = np.zeros((nx, 3))
        cols[:G.shape[0] * G.shape[1]] = G.reshape(-1, 3)
        rows = np.zeros((3, nx + 3))
        rows[0, :nx] = pg
        rows[1] = grad
        rows[2] = row
        return c.bordered_pattern(3, 3).matrix(c.core_values(C), cols, rows)

    def init_borders(self, u, pg):
        """Bordering vectors from two inverse-iteration passes (any nonsingular start)."""
        rng = np.random.default_rng(1)
        self.b = rng.standard_normal(self.nx + 1)
        self.c = rng.standard_normal(self.nx + 1)
        self.b /= np.linalg.norm(self.b)
        self.c /= np.linalg.norm(self.c)
        for _ in range(2):
            _, v, w, _ = self.fold_function(u, pg)
            self.update_borders(v, w)

    def update_borders(self, v, w):
        self.c = v / np.linalg.norm(v)
        self.b = w / np.linalg.norm(w)


def _newton_factorisation(fs: FoldOfCyclesSystem, u, pg, blocks, grad, row):
    """The Newton matrix of the fold-curve corrector, factorised (anything with ``.solve``).

    It is the collocation Jacobian with the globals ``(T, alpha_1, alpha_2)`` bordered by the
    phase, ``g_u`` and arclength rows, so up to ``CONDENSED_MAX_STATES`` states it is factorised
    by condensation of parameters (:mod:`._condensation`, as the periodic-orbit corrector),
    beyond by SuperLU on :meth:`FoldOfCyclesSystem.newton_matrix`.
    """

    if fs.n > CONDENSED_MAX_STATES:
        K = fs.newton_matrix(u, pg, blocks, grad, row)
        return spla.splu(K, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.1)
    border = np.zeros((3, u.size))
    border[0, :fs.nx] = pg
    border[1] = grad
    border[2] = row
    return fs.coll._condensed_blocks(blocks[1], blocks[2], border)


def _amplitude(fs: FoldOfCyclesSystem, u) -> np.ndarray:
    X, _, _ = fs.split(u)
    mx, mn = fs.coll.extrema(X)
    return 0.5 * (mx - mn)


# ---------------------------------------------------------------------- continuation
@dataclass
class _P:
    u: np.ndarray
    fs: FoldOfCyclesSystem
    amp: np.ndarray
    step: float
    iterations: int
    residual: float


class _FoldRun:
    def __init__(self, fs: FoldOfCyclesSystem, u0, s: FoldCurveSettings, window, first_window, values, progress):
        self.s, self.window, self.first_window, self.values = s, window, first_window, values
        self.progress, self._reported = progress_reporter(progress), 0
        X, T, a = fs.split(u0)
        self.sx = max(float(np.abs(X - X.mean(axis=1, keepdims=True)).max()), 1e-12)
        self.sT = max(abs(T), 1e-12)
        self.sa = np.maximum(np.abs(a), 1.0)
        self.t_start = time.perf_counter()

    # weighted inner product in scaled variables
    def dot(self, fs, a, b):
        nx = fs.nx
        Xa = a[:nx].reshape(fs.coll.nnodes, fs.n).T
        Xb = b[:nx].reshape(fs.coll.nnodes, fs.n).T
        return (fs.coll.inner(Xa, Xb) / self.sx ** 2 + a[nx] * b[nx] / self.sT ** 2
                + float(np.sum(a[nx + 1:] * b[nx + 1:] / self.sa ** 2)))

    def grad(self, fs, t):
        nx = fs.nx
        Xt = t[:nx].reshape(fs.coll.nnodes, fs.n).T
        return np.concatenate([fs.coll.inner_gradient(Xt) / self.sx ** 2, [t[nx] / self.sT ** 2],
                               t[nx + 1:] / self.sa ** 2])

    def norm(self, fs, t):
        return math.sqrt(max(self.dot(fs, t, t), 0.0))

    def correct(self, fs, up, row, uref):
        s = self.s
        pg, pref = fs.phase(uref)
        c0 = float(row @ up)
        u = up.copy()
        last = np.inf
        with np.errstate(all="ignore"):
            for it in range(1, s.newton_maxiter + 1):
                try:
                    X, T, a = fs.split(u)
                    blocks = fs.coll.blocks(X, T, fs.params(a), fs.i)
                    g, v, w, _ = fs.fold_function(u, pg, blocks)
                    grad = fs.fold_gradient(u, v, w)
                    R = np.concatenate([blocks[0], X[:, -1] - X[:, 0], [pg @ u[:fs.nx] - pref, g, row @ u - c0]])
                    if not np.all(np.isfinite(R)):
                        return None
                    lu = _newton_factorisation(fs, u, pg, blocks, grad, row)
                    du = lu.solve(-R)
                except (RuntimeError, ValueError, np.linalg.LinAlgError):
                    return None
                if not np.all(np.isfinite(du)):
                    return None
                u = u + du
                step = np.abs(du).max()
                if step <= s.newton_tol * (1.0 + np.abs(u).max()):
                    res = float(np.abs(fs.residual(u, pg, pref, g=0.0)[:-1]).max())  # g (dropped) needs no factorisation
                    return u, it, res, lu, (v, w)
                if it >= 3 and step > 2 * last:
                    return None
                last = step
        return None

    def tangent(self, fs, u, lu, t_old):
        e = np.zeros(u.size)
        e[-1] = 1.0
        t = lu.solve(e)
        if not np.all(np.isfinite(t)):
            return None
        t = t / self.norm(fs, t)
        if t_old is not None and self.dot(fs, t, t_old) < 0:
            t = -t
        return t

    def _info(self, fs, p: _P, label=""):
        if not self.progress:
            return
        _, T, a = fs.split(p.u)
        info = dict(values=dict(zip(fs.names, map(float, a))), period=T, amplitude=p.amp, label=label, ds=p.step,
                    elapsed=time.perf_counter() - self.t_start)
        j = int(np.argmax(p.amp))
        line = (f"[fold of cycles] {label:3s} {fs.names[0]} = {a[0]:.10g}  {fs.names[1]} = {a[1]:.10g}  T = {T:.8g}  "
                f"amp({fs.system.state_names[j]}) = {p.amp[j]:.6g}  ds = {p.step:.3g}  {info['elapsed']:.1f}s")
        self._reported += 1
        report_progress(self.progress, "fold of cycles", self._reported, None, line, **info)

    def run(self, fs, u, t, first: _P | None, direction_row=None):
        """Continue from the corrected point ``u`` with tangent ``t``; ``first`` is recorded before it."""
        s = self.s
        pts = [] if first is None else [first]
        special = []
        amp = _amplitude(fs, u)
        pts.append(_P(u, fs, amp, 0.0 if first is None else first.step, 0, 0.0))
        self._info(fs, pts[-1])
        amax = float(amp.max())
        ds = s.ds
        steps = 0
        status, message = "max_steps", f"step budget max_steps={s.max_steps} used up"
        while steps < s.max_steps:
            out = self.correct(fs, u + ds * t, self.grad(fs, t), u)
            tn = None
            if out is not None:
                un, it, res, lu, (v, w) = out
                tn = self.tangent(fs, un, lu, t)
                if tn is not None:
                    ang = math.acos(max(-1.0, min(1.0, self.dot(fs, t, tn))))
                    if ang > s.max_angle and ds > s.ds_min * 1.0001:
                        tn = None
            if out is None or tn is None:
                ds *= 0.5
                if ds < s.ds_min:
                    a = fs.split(u)[2]
                    status, message = "newton_failed", (
                        f"the corrector failed at the smallest step ds_min={s.ds_min:g} near {fs.names[0]} = {a[0]:.8g}, "
                        f"{fs.names[1]} = {a[1]:.8g}")
                    break
                continue
            steps += 1
            fs.update_borders(v, w)
            ampn = _amplitude(fs, un)
            stop = self._events(fs, pts, special, u, t, ds, un, tn, ampn, it, res)
            if stop is not None:
                status, message = stop
                break
            pts.append(_P(un, fs, ampn, ds, it, res))
            self._info(fs, pts[-1])
            amax = max(amax, float(ampn.max()))
            if float(ampn.max()) < s.end_amplitude * amax:
                gh = _extrapolate_to_zero_amplitude(fs, pts)
                special.append(("GH", len(pts) - 1, 0.0, gh))
                status, message = "bautin", (
                    f"the fold of cycles approaches a Bautin point: the amplitude fell to {float(ampn.max()):.3g} "
                    f"({s.end_amplitude:g} of its largest); zero-amplitude limit {fs.names[0]} = {gh[0]:.10g}, "
                    f"{fs.names[1]} = {gh[1]:.10g}")
                break
            u, t = un, tn
            if it <= 3:
                ds = min(ds * s.growth, s.ds_max)
            elif it >= 6:
                ds = max(ds * 0.6, s.ds_min)
        return pts, special, status, message

    def _events(self, fs, pts, special, u, t, ds, un, tn, ampn, it, res):
        nx = fs.nx

        def crossing(ia, val):
            return (u[ia] - val) * (un[ia] - val) <= 0 and un[ia] != u[ia] and u[ia] != val

        hits = []
        for v in self.values:
            if crossing(nx + 2, v):
                hits.append(("UZ", nx + 2, v))
        for ia, win in ((nx + 2, self.window), (nx + 1, self.first_window)):
            if win is not None:
                for edge in win:
                    if crossing(ia, edge):
                        hits.append(("EP", ia, edge))
        hits.sort(key=lambda h: abs(h[2] - u[h[1]]) / max(abs(un[h[1]] - u[h[1]]), 1e-300))
        for kind, ia, val in hits:
            # pin the parameter: predictor by linear interpolation, corrector with row e_ia
            theta = (val - u[ia]) / (un[ia] - u[ia])
            up = u + theta * (un - u)
            up[ia] = val
            e = np.zeros(un.size)
            e[ia] = 1.0
            out = self.correct(fs, up, e, u)
            if out is None:
                continue
            uu, it2, res2, _, (v, w) = out
            pts.append(_P(uu, fs, _amplitude(fs, uu), theta * ds, it2, res2))
            special.append((kind, len(pts) - 1, float(uu[ia] - val), None))
            self._info(fs, pts[-1], kind)
            if kind == "EP":
                name = fs.names[ia - nx - 1]
                return "complete", f"reached the end {val:.10g} of the {name} window"
        return None


def _extrapolate_to_zero_amplitude(fs, pts) -> np.ndarray:
    """The parameters at zero amplitude: fit alpha = alpha_0 + a A^2 + b A^4 over the last points."""
    last = pts[-4:]
    A = np.array([float(p.amp.max()) for p in last])
    al = np.array([fs.split(p.u)[2] for p in last])
    if len(last) >= 3:
        V = np.vstack([np.ones_like(A), A ** 2, A ** 4]).T[:, :min(3, len(last))]
    else:
        V = np.vstack([np.ones_like(A), A ** 2]).T
    coef, *_ = np.linalg.lstsq(V, al, rcond=None)
    return coef[0]


# ---------------------------------------------------------------------- starts
def _start_from_branch(branch: Branch, point: SpecialPoint | None, second: str, s: FoldCurveSettings):
    if point is None:
        if not branch.folds:
            raise OptionError("the branch has no fold of cycles (LP) to start from; continue it through a fold first "
                             "(e.g. a wider window).")
        point = branch.folds[0]
    if point.kind != "LP":
        raise OptionError(f"a fold-of-cycles curve starts at an LP point, got {point.kind!r}.")
    system = branch.system
    pv = branch.diagnostics.get("parameter_values")
    if pv is None:
        raise OptionError("this branch does not record its parameter values; recompute it with continue_from_hopf.")
    first = branch.parameter
    second = _resolve_parameter(system, second)
    if second == first:
        raise OptionError(f"the second parameter must differ from the branch parameter {first!r}.")
    pvec = np.array([pv[name] for name in system.parameter_names], float)
    orb = branch.orbits[point.index]
    fs = FoldOfCyclesSystem(system, first, second, pvec, orb.mesh, orb.ncol)
    a = np.array([orb.value, pvec[fs.i[1]]])
    u = fs.join(orb.nodes, orb.period, a)
    return fs, u, point


def _predictor_at_bautin(gh: CurvePoint, s: FoldCurveSettings, R: float | None):
    """The first cycle of the fold-of-cycles curve near a Bautin point (module docstring)."""
    data = gh.internal
    hs = data.get("system")
    if hs is None or "on_curve" not in data or "dl1_ds" not in data:
        raise OptionError("this GH point does not carry the normal-form data of a Hopf curve; locate it with "
                         "continue_hopf_curve.")
    ic = data["coefficients"]
    om = float(ic.omega)
    rc2 = float(np.real(ic.c2))
    drc1 = om * float(data["dl1_ds"])  # d Re c1 / ds (l1 = 0 at GH)
    if rc2 == 0 or drc1 == 0:
        raise DegenerateError("degenerate Bautin point (l2 = 0 or l1 stationary along the Hopf curve): no fold-of-cycles "
                         "predictor.")
    if R is None:
        R = s.ds * abs(drc1) / (2 * abs(rc2))
    sv = -2 * rc2 * R / drc1
    zH = data["on_curve"](sv)
    if zH is None:
        raise CurveError("could not follow the Hopf curve to the predictor of the fold of cycles.")
    x, a, kap, _ = hs.split(zH)
    grad = np.asarray(data["grad_re_lambda"], float)
    a_star = a + rc2 * R ** 2 * grad / float(grad @ grad)
    pv = hs.params(a_star)
    x0 = _newton_equilibrium(hs.system, pv, x)

    icH = invariant_coefficients(hs.system, x0=x, parameter_values=hs.params(a), omega=math.sqrt(kap), order=1)
    return dict(hs=hs, R=R, a=a_star, x0=x0, q=np.asarray(icH.q), h20=np.asarray(icH.h20), h11=np.asarray(icH.h11),
                omega=math.sqrt(kap), imc1=float(np.imag(icH.c1)), s_along=sv, a_gh=np.array(list(gh.values.values())),
                x_gh=hs.split(data["z"])[0], omega_gh=om, l2=float(rc2 / om))


def _start_from_bautin(gh: CurvePoint, s: FoldCurveSettings):
    pred = _predictor_at_bautin(gh, s, None if s.amplitude0 is None else s.amplitude0 ** 2)
    hs = pred["hs"]
    first, second = hs.names
    fs = FoldOfCyclesSystem(hs.system, first, second, hs.pvec, np.linspace(0, 1, s.ntst + 1), s.ncol)
    tau = fs.coll.node_times
    e1 = np.exp(2j * math.pi * tau)
    R = pred["R"]
    X = (pred["x0"][:, None] + 2 * math.sqrt(R) * np.real(pred["q"][:, None] * e1[None, :])
         + R * np.real(pred["h20"][:, None] * e1[None, :] ** 2) + R * pred["h11"].real[:, None])
    T = 2 * math.pi / (pred["omega"] + pred["imc1"] * R)
    ug = fs.join(X, T, pred["a"])
    u_gh = fs.join(np.repeat(pred["x_gh"][:, None], tau.size, axis=1), 2 * math.pi / pred["omega_gh"], pred["a_gh"])
    return fs, ug, u_gh, pred


# ---------------------------------------------------------------------- public driver
def continue_fold_of_cycles(
    start: Branch | CurvePoint,
    *,
    second: str | None = None,
    point: SpecialPoint | None = None,
    to: float | None = None,
    window: Sequence[float] | None = None,
    first_window: Sequence[float] | None = None,
    values: Sequence[float] = (),
    settings: FoldCurveSettings | None = None,
    progress: Progress = False,
    **options,
) -> Curve:
    """Continue the curve of folds of cycles in two parameters.

    Parameters
    ----------
    start : Branch or CurvePoint
        A branch of cycles with a fold (``LP``; the first, or ``point``) — the curve is then
        in ``(branch.parameter, second)`` — or a Bautin point (``GH``) of a Hopf curve from
        :func:`~._hopf_curve.continue_hopf_curve`, where the curve starts from the normal-form
        predictor (module docstring) in the Hopf curve's parameters.
    second : str
        The second parameter (required for a branch; for a GH point it is the Hopf curve's).
    to, window : the window of ``second`` (as :func:`~._arclength.parameter_window`); a
        window around a fold start is followed in both directions.
    point : SpecialPoint, optional
        The fold of ``start`` to begin at (default: its first ``LP``).
    first_window : (lo, hi), optional
        Stop where the first parameter leaves this interval.
    values : sequence of float
        Values of ``second`` where points are labelled (``UZ``).
    settings : FoldCurveSettings, optional
        Numerical settings.
    progress : bool or callable
        True prints; a callable receives a :class:`normalform.progress.ProgressEvent` per point.
    **options
        Fields of :class:`FoldCurveSettings` overriding ``settings``.

    Returns
    -------
    Curve
        ``kind "fold_of_cycles"``; quantity ``period``; ``states`` the half peak-to-peak
        amplitudes; ``orbits``; special points ``GH`` (start, or the zero-amplitude limit at
        the end), ``UZ``, ``EP``.  ``status`` ``"complete"`` (an end of a window),
        ``"bautin"`` (the curve reached a Bautin point), ``"max_steps"``.

    Raises
    ------
    WrongSideError
        From a Bautin point, the window lies on the side where no fold of cycles emanates.
    CurveError
        The corrector failed or the step budget ran out inside the window (``.curve`` holds
        the part computed).

    Examples
    --------
    The Bautin normal form ``r' = r (mu1 + mu2 r^2 - r^4)``, ``theta' = 1`` in Cartesian
    coordinates: the Hopf curve is ``mu1 = 0`` with ``omega = 1``, ``l1 = 2 mu2`` and the
    Bautin point ``mu2 = 0`` with ``l2 = -4`` (for ``<q, q> = 1``); the cycles fold on
    ``mu1 = -mu2^2 / 4`` with period ``2 pi``.

    >>> import normalform as nf
    >>> from normalform.continuation import continue_hopf_curve, continue_fold_of_cycles
    >>> r2 = "(x**2 + y**2)"
    >>> bautin = nf.System.from_equations(
    ...     ["x", "y"], [f"x*(mu1 + mu2*{r2} - {r2}**2) - y", f"y*(mu1 + mu2*{r2} - {r2}**2) + x"],
    ...     {"mu1": 0, "mu2": "-1/2"}, name="bautin", hopf={"parameter": "mu1", "bracket": (-1, 1)})
    >>> hopf_curve = continue_hopf_curve(bautin, second="mu2", window=(-0.5, 0.5))
    >>> folds = continue_fold_of_cycles(hopf_curve.special("GH")[0], to=0.4)
    >>> end = folds.special("EP")[0]
    >>> round(end["mu2"], 9), round(end["mu1"], 6), round(float(folds["period"][-1]), 6)
    (0.4, -0.04, 6.283185)
    """
    s = settings or FoldCurveSettings()
    if options:
        bad = [k for k in options if k not in FoldCurveSettings.__dataclass_fields__]
        if bad:
            raise OptionTypeError(f"unknown fold-of-cycles option(s) {bad}; settings are "
                            f"{list(FoldCurveSettings.__dataclass_fields__)}.")
        s = replace(s, **options)
    values = tuple(float(v) for v in values)
    if isinstance(start, Branch):
        if second is None:
            raise OptionError("give the second parameter (second=...) of the fold-of-cycles curve.")
        fs, u0, lp = _start_from_branch(start, point, second, s)
        p2 = float(u0[fs.nx + 2])
        win = parameter_window(p2, to, window, fs.names[1])
        fwin = _first_window(first_window, float(u0[fs.nx + 1]), fs.names[0])
        _check_values(values, win, fs.names[1])
        run = _FoldRun(fs, u0, s, win, fwin, values, progress)
        pg, _ = fs.phase(u0)
        fs.init_borders(u0, pg)
        e = np.zeros(u0.size)
        e[fs.nx + 2] = 1.0
        out = run.correct(fs, u0, e, u0)
        if out is None:
            raise CurveError("the fold of the branch could not be corrected onto the fold-of-cycles system; "
                             "is it a located LP point?")
        u, it, res, lu, (v, w) = out
        fs.update_borders(v, w)
        t0 = run.tangent(fs, u, lu, None)
        directions = [+1, -1]
        if win is not None:
            directions = [d for d, edge in ((+1, win[1]), (-1, win[0])) if edge != p2]
        elif to is None:
            directions = [+1]
        parts = []
        for d in directions:
            fsd = fs if d == directions[0] else _copy_fs(fs)
            td = t0 if t0[fs.nx + 2] * d > 0 else -t0
            parts.append(run.run(fsd, u.copy(), td, None))
        return _assemble(parts, run, win, start_label=("LPC", lp))
    if isinstance(start, CurvePoint):
        if start.kind != "GH":
            raise OptionError(f"a fold-of-cycles curve starts at a GH (Bautin) point of a Hopf curve, got {start.kind!r}.")
        fs, ug, u_gh, pred = _start_from_bautin(start, s)
        if second is not None and _resolve_parameter(fs.system, second) != fs.names[1]:
            raise OptionError(f"the GH point is on a Hopf curve in {fs.names}; second must be {fs.names[1]!r}.")
        p2 = float(u_gh[fs.nx + 2])
        win = parameter_window(p2, to, window, fs.names[1])
        fwin = _first_window(first_window, float(u_gh[fs.nx + 1]), fs.names[0])
        _check_values(values, win, fs.names[1])
        run = _FoldRun(fs, ug, s, win, fwin, values, progress)
        side = ">" if ug[fs.nx + 2] > p2 else "<"
        if win is not None and not win[0] <= ug[fs.nx + 2] <= win[1]:
            other = "<" if side == ">" else ">"
            exc = WrongSideError(
                f"no fold of cycles emanates on the side {fs.names[1]} {other} {p2:.10g} of the Bautin point: with "
                f"l2 = {pred['l2']:.4g} it leaves towards {fs.names[1]} {side} {p2:.10g} (where l1 has the sign "
                f"opposite to l2), outside the window [{win[0]:.8g}, {win[1]:.8g}]. Continue towards "
                f"{fs.names[1]} {side} {p2:.6g}.")
            exc.info = dict(parameter=fs.names[1], start=p2, first=float(ug[fs.nx + 2]), side=side, window=win,
                            what="Bautin point")
            raise exc
        pg, _ = fs.phase(ug)
        fs.init_borders(ug, pg)
        secant = ug - u_gh
        row = run.grad(fs, secant / run.norm(fs, secant))
        out = run.correct(fs, ug, row, ug)
        if out is None:
            raise CurveError("the fold-of-cycles predictor at the Bautin point did not converge; try a smaller "
                             "amplitude0.")
        u, it, res, lu, (v, w) = out
        fs.update_borders(v, w)
        t = run.tangent(fs, u, lu, secant)
        first = _P(u_gh, fs, np.zeros(fs.n), 0.0, 0, 0.0)
        parts = [run.run(fs, u, t, first)]
        return _assemble(parts, run, win, start_label=("GH", start))
    raise OptionError(f"start must be a Branch with a fold or a GH CurvePoint, got {type(start).__name__}.")


def _copy_fs(fs):
    new = FoldOfCyclesSystem.__new__(FoldOfCyclesSystem)
    new.__dict__.update(fs.__dict__)
    new.b, new.c = fs.b.copy(), fs.c.copy()
    return new


def _first_window(first_window, p1, name):
    if first_window is None:
        return None
    lo, hi = (float(v) for v in first_window)
    if not (lo < hi and lo <= p1 <= hi):
        raise OptionError(f"first_window must be LO < HI around the start {name} = {p1:g}, got {(lo, hi)}.")
    return lo, hi


def _check_values(values, win, name):
    if win is not None:
        bad = [v for v in values if not win[0] <= v <= win[1]]
        if bad:
            raise OptionError(f"values {bad} of {name} are outside the window [{win[0]:g}, {win[1]:g}].")


def _assemble(parts, run: _FoldRun, win, start_label) -> Curve:
    pts, special = [], []
    statuses = []
    for k, (p, sp, status, message) in enumerate(parts):
        statuses.append((status, message))
        if k == 0:
            pts, special = list(p), list(sp)
            if len(parts) > 1:
                m = len(pts)
                pts = pts[::-1]
                special = [(kind, m - 1 - i, test, extra) for kind, i, test, extra in special]
        else:
            off = len(pts) - 1
            pts.extend(p[1:])
            special.extend((kind, off + i, test, extra) for kind, i, test, extra in sp)
    fs0 = pts[0].fs
    p1, p2 = fs0.names
    kind0, obj = start_label
    i0 = len(parts[0][0]) - 1 if len(parts) > 1 else 0  # the start, where the two directions join
    if kind0 == "GH":
        special.append(("GH", 0, 0.0, None))
    else:
        special.append(("LPC", i0, 0.0, None))
    cps = []
    for kind, i, test, extra in sorted(special, key=lambda r: r[1]):
        P = pts[i]
        _, T, a = P.fs.split(P.u)
        vals = {p1: float(a[0]), p2: float(a[1])}
        data = {"period": float(T), "amplitude": {s_: float(v) for s_, v in zip(fs0.system.state_names, P.amp)}}
        if kind == "GH" and extra is not None:
            vals = {p1: float(extra[0]), p2: float(extra[1])}
            data = {"extrapolated": True, "last_amplitude": float(P.amp.max()),
                    "last_point": {p1: float(a[0]), p2: float(a[1])}}
        elif kind == "GH" and kind0 == "GH":
            data = {"l2": float(obj.data.get("l2", float("nan"))), "omega": float(obj.data.get("omega", float("nan")))}
        cps.append(CurvePoint(kind, i, vals, data, float(test)))
    bad = [(st, msg) for st, msg in statuses if st not in ("complete", "bautin")]
    if bad:
        status, message = bad[0]
    elif any(st == "bautin" for st, _ in statuses):
        status, message = "bautin", [m for st, m in statuses if st == "bautin"][0]
    else:
        status, message = "complete", "; ".join(m for _, m in statuses)
    orbits = []
    for P in pts:
        X, T, a = P.fs.split(P.u)
        orbits.append(Orbit(float(a[0]), T, P.fs.coll.mesh.copy(), P.fs.coll.ncol, X.copy()))
    curve = Curve(
        kind="fold_of_cycles", parameters=fs0.names,
        values=np.array([P.fs.split(P.u)[2] for P in pts]),
        quantities={"period": [P.fs.split(P.u)[1] for P in pts]},
        states=np.array([P.amp for P in pts]), state_names=tuple(fs0.system.state_names),
        special_points=tuple(cps), status=status, message=message,
        diagnostics=dict(newton_iterations=[P.iterations for P in pts], residual=[P.residual for P in pts],
                         step=[P.step for P in pts], window=None if win is None else list(win),
                         ntst=fs0.coll.ntst, ncol=fs0.coll.ncol,
                         settings={k: getattr(run.s, k) for k in run.s.__dataclass_fields__},
                         elapsed_seconds=time.perf_counter() - run.t_start,
                         defining_system="collocation + g = 0 from the bordered Jacobian (minimally augmented)"),
        orbits=tuple(orbits), system=fs0.system)
    if status == "newton_failed" or (status == "max_steps" and win is not None):
        raise CurveError(f"the fold-of-cycles curve stopped early: {message}", curve)
    return curve
