"""Continuation of Hopf curves in two parameters, with Bautin, Bogdanov-Takens, zero-Hopf and double-Hopf points.

Defining system
---------------
With ``alpha = (P1, P2)``, ``A = f_x(x, alpha)`` and the unknowns
``z = (x, alpha_1, alpha_2, kappa, v)`` (``v`` real), the Hopf curve is the solution curve of

    f(x, alpha) = 0,   (A^2 + kappa I) v = 0,   c_1 . v = 1,   c_2 . v = 0          (H)

(``2n + 2`` equations, ``2n + 3`` unknowns).  On it ``A`` has the eigenvalues
``+-i sqrt(kappa)``: ``v`` spans, with ``A v``, the real invariant plane of the pair, and
``q = (A + i omega) v`` is the eigenvector (``A q = i omega q``, ``omega = sqrt(kappa)``).
This is the real "squared-Jacobian" system of Roose & Hlavacek (1985, SIAM J. Appl. Math.
45, 879-894; Kuznetsov 2004, Sec. 10.2.2, (10.40)); the bordering vectors ``c_1 = v / |v|^2``,
``c_2`` (the part of ``A v`` orthogonal to ``v``) are renewed at every point, as MatCont
renews its borders.  Chosen over the complex system ``A q = i omega q`` (used by
:func:`normalform.equilibria.refine_hopf` for one parameter) because

* it is **regular at Bogdanov-Takens points**: ``kappa`` passes through zero (on to the
  curve of neutral saddles, ``kappa < 0``), so BT is a regular zero of the test function
  ``kappa`` and is located like any other point, where the complex system degenerates
  (``omega -> 0`` makes ``v`` and its conjugate coincide);
* it is real, with ``n x n`` blocks, and its Jacobian needs only the second derivatives the
  kernels already compile (:mod:`normalform.model`);
* for the small dense models this toolkit continues in two parameters it is cheaper than a
  minimally augmented system built on the bialternate product (``n (n - 1) / 2`` unknowns).

Along the curve
---------------
At every point ``omega = sqrt(kappa)`` and the first (and, with ``lyapunov_order=2``, the
second) Lyapunov coefficient come from the normal-form engine
(:func:`normalform.invariant_coefficients`, Kuznetsov's invariant formulas in this
toolkit's convention, :data:`normalform.CONVENTION`).  Test functions (Kuznetsov 2004, Sec.
10.2.2; Govaerts 2000, Ch. 4; MatCont's Hopf curve):

* GH (Bautin, generalised Hopf): ``l1``;
* BT (Bogdanov-Takens): ``kappa``; the Hopf curve ends there and the run stops;
* ZH (zero-Hopf): the product of the other ``n - 2`` eigenvalues (a real one crosses 0);
* HH (double Hopf): ``prod_{i<j} (lambda_i + lambda_j)`` over the other eigenvalues (a
  second pair reaches the axis; zeros from a real pair ``+-a``, a neutral saddle of the
  other eigenvalues, are not reported).

A sign change between two accepted points is located by the secant iteration on the
arclength, safeguarded by bisection (Illinois), each iterate corrected onto the curve by
Newton's method; at a Bautin point ``l2`` is computed there (order-2 invariant formulas) with
what the fold-of-cycles curve emanating from it needs (:func:`~normalform.continuation.continue_fold_of_cycles`).

The step is a pseudo-arclength step in the scaled variables ``x / s_x``, ``alpha_k / s_k``
(``s_k = max(|alpha_k|, 1)`` at the start) and ``kappa / kappa_0``; ``ds = 0.05`` is a 5 %
step in the parameters.  The curve stops at either end of the window of the second
parameter (``to`` or ``window``, as for :func:`~normalform.continuation.continue_from_hopf`) and, if given, of
the first (``first_window``); a window around the start is followed in both directions.
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass, field, replace
from typing import Any, Mapping, Sequence

import numpy as np

from .. import config as _config
from ..errors import CurveError, NormalFormError, OptionError, OptionTypeError
from ..model._kernels import system_kernels
from ..equilibria._hopf_point import HopfPoint, _hess_vec, _index, _resolve_parameter, parameter_vector
from ..model._system import System
from ._arclength import parameter_window, resolve_hopf
from ._curves import Curve, CurvePoint
from ..progress import Progress, progress_reporter, report_progress
from ..forms._invariant import invariant_coefficients

__all__ = ["CurveSettings", "continue_hopf_curve", "HopfCurveSystem"]


@dataclass(frozen=True)
class CurveSettings:
    """Numerical settings of a two-parameter curve continuation.

    Attributes
    ----------
    ds, ds_min, ds_max : initial, smallest, largest pseudo-arclength step (scaled variables)
    max_steps : step budget (per direction)
    max_angle : largest angle (radians) between consecutive tangents
    growth : step growth after an easy corrector (at most 3 Newton iterations)
    newton_tol : relative tolerance of the corrector (max-norm of the update)
    newton_maxiter : corrector iterations before a step is rejected
    locate_tol : tolerance of the special-point locator (relative to the test function)
    lyapunov_order : 1 (``l1`` along the curve) or 2 (also ``l2``)
    detect : which codimension-two points to detect

    Examples
    --------
    >>> from normalform.continuation import CurveSettings
    >>> CurveSettings(lyapunov_order=2).lyapunov_order
    2
    """

    ds: float = field(default_factory=_config.default("hopf_curve.ds"))
    ds_min: float = field(default_factory=_config.default("hopf_curve.ds_min"))
    ds_max: float = field(default_factory=_config.default("hopf_curve.ds_max"))
    max_steps: int = 400
    max_angle: float = 0.3
    growth: float = 1.5
    newton_tol: float = field(default_factory=_config.default("hopf_curve.newton_tol"))
    newton_maxiter: int = 12
    locate_tol: float = field(default_factory=_config.default("hopf_curve.locate_tol"))
    lyapunov_order: int = 1
    detect: tuple[str, ...] = ("GH", "BT", "ZH", "HH")

    def __post_init__(self):
        if not 0 < self.ds_min <= self.ds <= self.ds_max:
            raise OptionError(f"need 0 < ds_min <= ds <= ds_max, got {self.ds_min}, {self.ds}, {self.ds_max}.")
        if self.lyapunov_order not in (1, 2):
            raise OptionError(f"lyapunov_order must be 1 (l1) or 2 (l1 and l2), got {self.lyapunov_order!r}.")
        bad = [d for d in self.detect if d not in ("GH", "BT", "ZH", "HH")]
        if bad:
            raise OptionError(f"detect takes 'GH', 'BT', 'ZH', 'HH'; got {bad}.")
        if self.max_steps < 1:
            raise OptionError(f"max_steps must be at least 1, got {self.max_steps}.")


def _curve_settings(settings, options) -> CurveSettings:
    settings = settings or CurveSettings()
    if options:
        bad = [k for k in options if k not in CurveSettings.__dataclass_fields__]
        if bad:
            raise OptionTypeError(f"unknown curve option(s) {bad}; settings are {list(CurveSettings.__dataclass_fields__)}.")
        settings = replace(settings, **options)
    return settings


# ---------------------------------------------------------------------- the defining system (H)
class HopfCurveSystem:
    """The defining system (H) of the module docstring and its exact Jacobian.

    ``z = (x, alpha_1, alpha_2, kappa, v)``; ``c1, c2`` are the bordering vectors.
    """

    def __init__(self, system: System, first: str, second: str, pvec: np.ndarray):
        self.system = system
        self.k = system_kernels(system)
        self.n = system.n
        self.i = (_index(system, first), _index(system, second))
        self.names = (system.parameter_names[self.i[0]], system.parameter_names[self.i[1]])
        self.pvec = np.array(pvec, float)
        self.size = 2 * self.n + 3

    def split(self, z):
        n = self.n
        return z[:n], z[n:n + 2], float(z[n + 2]), z[n + 3:]

    def params(self, a) -> np.ndarray:
        pv = self.pvec.copy()
        pv[self.i[0]], pv[self.i[1]] = a[0], a[1]
        return pv

    def jacobian_matrix(self, z) -> np.ndarray:
        x, a, _, _ = self.split(z)
        return self.k.jacobian(x, self.params(a))

    def residual(self, z, c1, c2) -> np.ndarray:
        x, a, kap, v = self.split(z)
        pv = self.params(a)
        A = self.k.jacobian(x, pv)
        Av = A @ v
        return np.concatenate([np.asarray(self.k.f(x, pv), float).reshape(-1), A @ Av + kap * v,
                               [c1 @ v - 1.0, c2 @ v]])

    def jacobian(self, z, c1, c2) -> np.ndarray:
        n = self.n
        x, a, kap, v = self.split(z)
        pv = self.params(a)
        k = self.k
        A = k.jacobian(x, pv)
        Av = A @ v
        T2 = k.derivative(2)
        J = np.zeros((2 * n + 2, 2 * n + 3))
        J[:n, :n] = A
        J[n:2 * n, :n] = _hess_vec(T2, Av, x, pv, n) + A @ _hess_vec(T2, v, x, pv, n)
        for col, idx in enumerate(self.i):
            J[:n, n + col] = np.asarray(k.dfdp(idx)(x, pv), float).reshape(-1)
            Ap = k.djac_dp(idx).dense(x, pv)
            J[n:2 * n, n + col] = Ap @ Av + A @ (Ap @ v)
        J[n:2 * n, n + 2] = v
        J[n:2 * n, n + 3:] = A @ A + kap * np.eye(n)
        J[2 * n, n + 3:] = c1
        J[2 * n + 1, n + 3:] = c2
        return J

    def borders(self, z):
        """Bordering vectors for the point ``z``: ``c1 = v/|v|^2``, ``c2`` = unit part of ``A v`` normal to ``v``."""
        _, _, _, v = self.split(z)
        A = self.jacobian_matrix(z)
        c1 = v / (v @ v)
        w = A @ v
        w = w - (w @ v) / (v @ v) * v
        nw = np.linalg.norm(w)
        if not nw > 1e-300:
            rng = np.random.default_rng(0)
            w = rng.standard_normal(self.n)
            w = w - (w @ v) / (v @ v) * v
            nw = np.linalg.norm(w)
        return c1, w / nw

    def start(self, hp: HopfPoint) -> np.ndarray:
        """The point of (H) at a Hopf point of the first parameter."""
        pv = parameter_vector(self.system, hp.parameter_values)
        v = np.real(np.asarray(hp.q))
        x = np.asarray(hp.equilibrium, float)
        a = np.array([pv[self.i[0]], pv[self.i[1]]])
        return np.concatenate([x, a, [hp.omega ** 2], v / np.linalg.norm(v)])


# ---------------------------------------------------------------------- point data, test functions
def _pair_and_others(ev: np.ndarray, kap: float):
    target = np.sqrt(complex(-kap))  # +-i omega (kappa > 0) or +-sqrt(-kappa) (kappa < 0)
    i1 = int(np.argmin(np.abs(ev - target)))
    rest = np.delete(np.arange(ev.size), i1)
    i2 = rest[int(np.argmin(np.abs(ev[rest] + target)))]
    return np.delete(ev, [i1, i2])


def _psi_zh(others) -> float:
    return float(np.real(np.prod(others))) if others.size else 1.0


def _psi_hh(others) -> float:
    m = others.size
    if m < 2:
        return 1.0
    s = others[:, None] + others[None, :]
    iu = np.triu_indices(m, 1)
    return float(np.real(np.prod(s[iu])))


class _Evaluator:
    """Frequency, Lyapunov coefficients, eigenvalues and test functions at points of the curve."""

    def __init__(self, hs: HopfCurveSystem, order: int):
        self.hs, self.order = hs, order

    def __call__(self, z, order: int | None = None) -> dict:
        hs = self.hs
        x, a, kap, v = hs.split(z)
        pv = hs.params(a)
        A = hs.k.jacobian(x, pv)
        ev = np.linalg.eigvals(A)
        others = _pair_and_others(ev, kap)
        out = dict(kappa=kap, omega=math.sqrt(kap) if kap > 0 else float("nan"), eigenvalues=ev,
                   l1=float("nan"), l2=float("nan"), c1=complex("nan"), c2=complex("nan"), coefficients=None,
                   l1_scale=float("nan"), l2_scale=float("nan"))
        order = self.order if order is None else order
        if kap > 0:
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    ic = invariant_coefficients(hs.system, x0=x, parameter_values=pv, omega=out["omega"], order=order,
                                                estimate_condition=True)
                out.update(l1=float(ic.l1), c1=complex(ic.c1), coefficients=ic,
                           l1_scale=float(ic.diagnostics.get("c1_terms_scale", abs(ic.c1))) / out["omega"])
                if order == 2:
                    out.update(l2=float(ic.l2), c2=complex(ic.c2),
                               l2_scale=float(ic.diagnostics.get("c2_terms_scale", abs(ic.c2))) / out["omega"])
            except NormalFormError as exc:  # resonant (near BT / ZH): no l1 there
                out["why_no_l1"] = str(exc)
        out["tests"] = {"GH": out["l1"], "BT": kap, "ZH": _psi_zh(others), "HH": _psi_hh(others)}
        out["others"] = others
        return out


# ---------------------------------------------------------------------- continuation engine
@dataclass
class _Pt:
    z: np.ndarray
    data: dict
    step: float
    iterations: int
    residual: float


class _HopfCurveRun:
    def __init__(self, hs: HopfCurveSystem, z0: np.ndarray, s: CurveSettings, window, first_window, values,
                 progress):
        self.hs, self.s = hs, s
        self.window, self.first_window, self.values = window, first_window, values
        self.progress, self._reported = progress_reporter(progress), 0
        n = hs.n
        x0, a0, kap0, _ = hs.split(z0)
        w = np.zeros(hs.size)
        w[:n] = 1.0 / max(1.0, float(np.abs(x0).max())) ** 2
        w[n] = 1.0 / max(abs(a0[0]), 1.0) ** 2
        w[n + 1] = 1.0 / max(abs(a0[1]), 1.0) ** 2
        w[n + 2] = 1.0 / max(abs(kap0), 1e-12) ** 2
        self.w = w  # metric weights; v is not measured (it follows)
        self.evaluate = _Evaluator(hs, s.lyapunov_order)
        self.t_start = time.perf_counter()

    def norm(self, t):
        return math.sqrt(float(np.sum(self.w * t * t)))

    def dot(self, a, b):
        return float(np.sum(self.w * a * b))

    def correct(self, zp, t, c1, c2):
        hs, s = self.hs, self.s
        z = zp.copy()
        row = self.w * t
        c0 = float(row @ zp)
        last = np.inf
        with np.errstate(all="ignore"):
            for it in range(1, s.newton_maxiter + 1):
                F = np.append(hs.residual(z, c1, c2), row @ z - c0)
                if not np.all(np.isfinite(F)):
                    return None
                J = np.vstack([hs.jacobian(z, c1, c2), row])
                try:
                    dz = np.linalg.solve(J, -F)
                except np.linalg.LinAlgError:
                    return None
                if not np.all(np.isfinite(dz)):
                    return None
                z = z + dz
                step = np.abs(dz).max()
                if step <= s.newton_tol * (1.0 + np.abs(z).max()):
                    res = float(np.abs(hs.residual(z, c1, c2)).max())
                    return z, it, res
                if it >= 3 and step > 2 * last:
                    return None
                last = step
        return None

    def tangent(self, z, t_old, c1, c2):
        J = np.vstack([self.hs.jacobian(z, c1, c2), self.w * t_old if t_old is not None else np.ones(z.size)])
        rhs = np.zeros(z.size)
        rhs[-1] = 1.0
        try:
            t = np.linalg.solve(J, rhs)
        except np.linalg.LinAlgError:
            return None
        t = t / self.norm(t)
        if t_old is not None and self.dot(t, t_old) < 0:
            t = -t
        return t

    def _info(self, pt: _Pt, label):
        if not self.progress:
            return
        a = self.hs.split(pt.z)[1]
        info = dict(point=None, values=dict(zip(self.hs.names, map(float, a))), omega=pt.data["omega"],
                    l1=pt.data["l1"], label=label or "", ds=pt.step, elapsed=time.perf_counter() - self.t_start)
        p1, p2 = self.hs.names
        line = (f"[hopf curve] {label or '':2s} {p1} = {a[0]:.10g}  {p2} = {a[1]:.10g}  omega = {pt.data['omega']:.8g}"
                f"  l1 = {pt.data['l1']:.6g}  ds = {pt.step:.3g}  {info['elapsed']:.1f}s")
        self._reported += 1
        report_progress(self.progress, "hopf curve", self._reported, None, line, **info)

    # one direction
    def run(self, z0, direction: int):
        hs, s = self.hs, self.s
        c1, c2 = hs.borders(z0)
        out = self.correct(z0, np.eye(hs.size)[hs.n + 1], c1, c2)  # pin the second parameter, solve (H)
        if out is None:
            raise CurveError("the start is not a point of the Hopf defining system (Newton did not converge); "
                             "start from a located Hopf point.")
        z, it, res = out
        c1, c2 = hs.borders(z)
        t = self.tangent(z, None, c1, c2)
        if t is None:
            raise CurveError("the Hopf defining system is singular at the start (a codimension-two point?).")
        if t[hs.n + 1] * direction < 0 or (t[hs.n + 1] == 0 and t[hs.n] * direction < 0):
            t = -t
        d = self.evaluate(z)
        pts = [_Pt(z, d, 0.0, it, res)]
        special = []
        self._info(pts[0], None)
        ds = s.ds
        status, message = "max_steps", f"step budget max_steps={s.max_steps} used up"
        steps = 0
        while steps < s.max_steps:
            out = self.correct(z + ds * t, t, c1, c2)
            tn = None
            if out is not None:
                zn, it, res = out
                c1n, c2n = hs.borders(zn)
                tn = self.tangent(zn, t, c1n, c2n)
                if tn is not None:
                    ang = math.acos(max(-1.0, min(1.0, self.dot(t, tn))))
                    if ang > s.max_angle and ds > s.ds_min * 1.0001:
                        tn = None
            if out is None or tn is None:
                ds *= 0.5
                if ds < s.ds_min:
                    status, message = "newton_failed", (
                        f"the corrector failed at the smallest step ds_min={s.ds_min:g} near "
                        f"{hs.names[0]} = {z[hs.n]:.8g}, {hs.names[1]} = {z[hs.n + 1]:.8g}")
                    break
                continue
            steps += 1
            dn = self.evaluate(zn)
            stop = self._events(pts, special, z, t, d, ds, zn, tn, dn, c1, c2)
            if stop is not None:
                status, message = stop
                break
            pts.append(_Pt(zn, dn, ds, it, res))
            self._info(pts[-1], None)
            z, t, d, c1, c2 = zn, tn, dn, c1n, c2n
            if it <= 3:
                ds = min(ds * s.growth, s.ds_max)
            elif it >= 6:
                ds = max(ds * 0.6, s.ds_min)
        return pts, special, status, message

    def _events(self, pts, special, z, t, d, ds, zn, tn, dn, c1, c2):
        hs, s = self.hs, self.s
        n = hs.n
        events = []
        for kind in s.detect:
            fa, fb = d["tests"][kind], dn["tests"][kind]
            if np.isfinite(fa) and np.isfinite(fb) and fa != 0 and np.sign(fa) != np.sign(fb):
                events.append((kind, lambda zz, dd, k=kind: dd["tests"][k], None))

        def crossing(ia, val):
            return (z[ia] - val) * (zn[ia] - val) <= 0 and zn[ia] != z[ia] and z[ia] != val

        def pin(ia, val):
            return lambda zz, dd: zz[ia] - val

        for v in self.values:
            if crossing(n + 1, v):
                events.append(("UZ", pin(n + 1, v), (n + 1, v)))
        for ia, win in ((n + 1, self.window), (n, self.first_window)):
            if win is not None:
                for edge in win:
                    if crossing(ia, edge):
                        events.append(("EP", pin(ia, edge), (ia, edge)))
        located = []
        for kind, fn, target in events:
            loc = self._locate(z, t, d, ds, fn, zn, dn, c1, c2, target)
            located.append((loc[0], kind, loc, target))
        located.sort(key=lambda r: (r[0], r[1] in ("EP", "BT")))
        for sval, kind, (_, zz, dd, it2, res2, test), target in located:
            if kind == "HH" and not _is_double_hopf(dd):
                continue  # a neutral saddle of the other eigenvalues
            if kind == "GH":
                dd = self._bautin_data(zz, dd, t, c1, c2)
            pts.append(_Pt(zz, dd, sval, it2, res2))
            special.append((kind, len(pts) - 1, test))
            self._info(pts[-1], kind)
            if kind == "EP":
                ia = target[0]
                return "complete", f"reached the end {zz[ia]:.10g} of the {hs.names[ia - n]} window"
            if kind == "BT":
                return "bogdanov_takens", (f"the Hopf curve ends at a Bogdanov-Takens point ({hs.names[0]} = "
                                           f"{zz[n]:.10g}, {hs.names[1]} = {zz[n + 1]:.10g}): omega -> 0")
        return None

    def _locate(self, za, ta, da, ds, fn, zb, db, c1, c2, target):
        """Secant (Illinois) iteration on the arclength, each iterate corrected onto the curve."""
        s = self.s
        fa, fb = fn(za, da), fn(zb, db)
        sa, sb = 0.0, ds
        best = (sb, zb, db, 0, 0.0, fb)
        scale = max(abs(fa), abs(fb), 1e-300)
        for _ in range(60):
            if fb == fa:
                break
            sc = sb - fb * (sb - sa) / (fb - fa)
            if not min(sa, sb) < sc < max(sa, sb):
                sc = 0.5 * (sa + sb)
            out = self.correct(za + sc * ta, ta, c1, c2)
            if out is None:
                break
            zc, it, res = out
            dc = self.evaluate(zc)
            fc = fn(zc, dc)
            best = (sc, zc, dc, it, res, fc)
            if not np.isfinite(fc) or abs(fc) <= s.locate_tol * max(1.0, scale) or abs(sb - sa) <= 1e-15 * ds:
                break
            if np.sign(fc) != np.sign(fb):
                sa, fa = sb, fb
            else:
                fa *= 0.5
            sb, fb = sc, fc
        if target is not None:  # pin the parameter exactly
            ia, val = target
            zp = best[1].copy()
            zp[ia] = val
            out = self.correct(zp, np.eye(zp.size)[ia], c1, c2)
            if out is not None:
                zc, it, res = out
                best = (best[0], zc, self.evaluate(zc), it, res, float(zc[ia] - val))
        return best

    def _bautin_data(self, z, d, t, c1, c2):
        """At a Bautin point: l2 (order-2 formulas), and what the fold-of-cycles predictor needs.

        ``dl1_ds`` and ``dalpha_ds`` are derivatives along the curve in its (scaled)
        pseudo-arclength ``s``, by central differences of corrected points; ``on_curve(s)``
        gives the corrected point at ``s`` (same parametrisation); ``grad_re_lambda`` is the
        gradient of the real part of the critical eigenvalue in the two parameters.
        """
        hs = self.hs
        n = hs.n
        dd = dict(self.evaluate(z, order=2))
        cg1, cg2 = hs.borders(z)
        tg = self.tangent(z, t, cg1, cg2)
        dd["grad_re_lambda"] = _grad_re_lambda(hs, z, dd)
        dd["z"] = z.copy()
        if tg is None:
            return dd

        def on_curve(sv, z=z.copy(), tg=tg, cg1=cg1, cg2=cg2):
            out = self.correct(z + sv * tg, tg, cg1, cg2)
            return None if out is None else out[0]

        h = 1e-4
        zp, zm = on_curve(h), on_curve(-h)
        if zp is not None and zm is not None:
            lp, lm = self.evaluate(zp)["l1"], self.evaluate(zm)["l1"]
            dd["dl1_ds"] = (lp - lm) / (2 * h)
            dd["dalpha_ds"] = (zp[n:n + 2] - zm[n:n + 2]) / (2 * h)
        dd["on_curve"] = on_curve
        return dd


def _is_double_hopf(d) -> bool:
    others = d["others"]
    if others.size < 2:
        return False
    scale = max(1.0, float(np.abs(d["eigenvalues"]).max()))
    return bool(np.any((np.abs(others.real) <= 1e-6 * scale) & (np.abs(others.imag) > 1e-6 * scale)))


def _grad_re_lambda(hs: HopfCurveSystem, z, d) -> np.ndarray:
    """``d Re lambda / d alpha_k`` along the equilibria: ``Re <p, A_k q + B(q, x_k)>``, ``x_k = -A^-1 f_k``."""
    ic = d.get("coefficients")
    if ic is None:
        return np.full(2, np.nan)
    x, a, _, _ = hs.split(z)
    pv = hs.params(a)
    k = hs.k
    A = k.jacobian(x, pv)
    q, p = np.asarray(ic.q), np.asarray(ic.p)
    g = np.empty(2)
    for col, idx in enumerate(hs.i):
        xk = -np.linalg.solve(A, np.asarray(k.dfdp(idx)(x, pv), float).reshape(-1))
        Ak = k.djac_dp(idx).dense(x, pv)
        Bqx = _hess_vec(k.derivative(2), q, x, pv, hs.n) @ xk
        g[col] = float(np.real(np.vdot(p, Ak @ q + Bqx)))
    return g


# ---------------------------------------------------------------------- public driver
def continue_hopf_curve(
    system: System,
    hopf: HopfPoint | float | None = None,
    *,
    second: str,
    parameter: str | None = None,
    to: float | None = None,
    window: Sequence[float] | None = None,
    first_window: Sequence[float] | None = None,
    parameter_values: Mapping[str, Any] | None = None,
    hopf_bracket: Sequence[float] | None = None,
    values: Sequence[float] = (),
    settings: CurveSettings | None = None,
    progress: Progress = False,
    **options,
) -> Curve:
    """Continue the Hopf curve through a Hopf point in the parameters ``(parameter, second)``.

    Parameters
    ----------
    system : System
    hopf : HopfPoint, float or None
        The start, a Hopf point in ``parameter`` at the current value of ``second`` (as for
        :func:`~normalform.continuation.continue_from_hopf`; ``None``: the model's Hopf point).
    second : str
        The second free parameter.
    parameter : str, optional
        The first (default: the model's Hopf parameter).
    to, window : float, (lo, hi)
        The window of ``second``: between its start value and ``to``, or ``window`` (which
        must contain the start; it is then followed in both directions).  The run stops at
        either end (``EP``).
    first_window : (lo, hi), optional
        Stop also where ``parameter`` leaves this interval.
    parameter_values : mapping, optional
        Values of the other parameters.
    hopf_bracket : (lo, hi), optional
        Where to locate the starting Hopf point when ``hopf`` is None.
    values : sequence of float
        Values of ``second`` at which to label points (``UZ``).
    settings : CurveSettings, optional
        Numerical settings.
    progress : bool or callable
        ``True`` prints; a callable receives a :class:`normalform.progress.ProgressEvent` per point.
    **options
        Fields of :class:`CurveSettings` overriding ``settings`` (``lyapunov_order=2`` gives
        ``l2`` along the curve).

    Returns
    -------
    Curve
        ``kind "hopf"``; quantities ``omega``, ``kappa``, ``l1`` (``l2``); special points GH
        (with ``l2``), BT (end), ZH, HH, UZ, EP.  ``status``: ``"complete"`` (an end of the
        window), ``"bogdanov_takens"`` (the curve ended at a BT point), ``"max_steps"``.

    Raises
    ------
    CurveError
        The corrector failed, or the step budget ran out inside the window; ``.curve``
        holds the part computed.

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
    >>> [(p.kind, round(p["mu2"], 9) + 0.0) for p in hopf_curve.special_points]
    [('GH', 0.0), ('EP', 0.5)]
    >>> round(hopf_curve.special("GH")[0].data["l2"], 6)
    -4.0
    """
    s = _curve_settings(settings, options)
    if parameter is None and isinstance(hopf, HopfPoint):
        parameter = hopf.parameter
    parameter = _resolve_parameter(system, parameter)
    second = _resolve_parameter(system, second)
    if second == parameter:
        raise OptionError(f"the second parameter must differ from the first ({parameter!r}).")
    hp = resolve_hopf(system, hopf, parameter, bracket=hopf_bracket, parameter_values=parameter_values)
    pvec = parameter_vector(system, hp.parameter_values)
    hs = HopfCurveSystem(system, parameter, second, pvec)
    z0 = hs.start(hp)
    p2 = float(z0[hs.n + 1])
    win = parameter_window(p2, to, window, second)
    fwin = None
    if first_window is not None:
        fwin = tuple(float(v) for v in first_window)
        if not (fwin[0] < fwin[1] and fwin[0] <= hp.value <= fwin[1]):
            raise OptionError(f"first_window must be LO < HI around the start {parameter} = {hp.value:g}, got {fwin}.")
    values = tuple(float(v) for v in values)
    if win is not None:
        bad = [v for v in values if not win[0] <= v <= win[1]]
        if bad:
            raise OptionError(f"values {bad} of {second} are outside the window [{win[0]:g}, {win[1]:g}].")
    run = _HopfCurveRun(hs, z0, s, win, fwin, values, progress)
    directions = [+1, -1]
    if win is not None:
        lo, hi = win
        directions = [d for d, edge in ((+1, hi), (-1, lo)) if edge != p2]
    elif to is None:
        directions = [+1]
    parts = [run.run(z0, d) for d in directions]
    return _assemble(hs, run, parts, win)


def _assemble(hs: HopfCurveSystem, run: _HopfCurveRun, parts, win) -> Curve:
    """Join the runs of both directions (the first reversed) into one Curve."""
    pts, special = [], []
    statuses = []
    for k, (p, sp, status, message) in enumerate(parts):
        statuses.append((status, message))
        if k == 0:
            pts, special = list(p), list(sp)
            if len(parts) > 1:
                m = len(pts)
                pts = pts[::-1]
                special = [(kind, m - 1 - i, test) for kind, i, test in special]
        else:
            off = len(pts) - 1
            pts.extend(p[1:])
            special.extend((kind, off + i, test) for kind, i, test in sp)
    bad = [(st, msg) for st, msg in statuses if st not in ("complete", "bogdanov_takens")]
    if bad and win is None and all(st == "max_steps" for st, _ in bad):
        status, message = "max_steps", bad[0][1]
    elif bad:
        status, message = bad[0]
    elif any(st == "bogdanov_takens" for st, _ in statuses):
        status, message = "bogdanov_takens", [m for st, m in statuses if st == "bogdanov_takens"][0]
    else:
        status, message = "complete", "; ".join(m for _, m in statuses)
    n = hs.n
    p1, p2 = hs.names
    cps = []
    for kind, i, test in sorted(special, key=lambda r: r[1]):
        d = pts[i].data
        z = pts[i].z
        data = {"omega": d["omega"], "l1": d["l1"]}
        if kind == "GH":
            data["l2"] = d["l2"]
            data["c2"] = d["c2"]
        if kind in ("ZH", "HH", "BT"):
            data["eigenvalues"] = [complex(e) for e in d["eigenvalues"]]
        internal = {k: d[k] for k in ("dl1_ds", "dalpha_ds", "grad_re_lambda", "z", "coefficients", "on_curve")
                    if k in d}
        internal["system"] = hs
        cps.append(CurvePoint(kind, i, {p1: float(z[n]), p2: float(z[n + 1])}, data, float(test), internal))
    q = {"omega": [p.data["omega"] for p in pts], "kappa": [p.data["kappa"] for p in pts],
         "l1": [p.data["l1"] for p in pts], "l1_scale": [p.data.get("l1_scale", math.nan) for p in pts]}
    if run.s.lyapunov_order == 2:
        q["l2"] = [p.data["l2"] for p in pts]
        q["l2_scale"] = [p.data.get("l2_scale", math.nan) for p in pts]
    curve = Curve(
        kind="hopf", parameters=hs.names, values=np.array([p.z[n:n + 2] for p in pts]), quantities=q,
        states=np.array([p.z[:n] for p in pts]), state_names=tuple(hs.system.state_names),
        special_points=tuple(cps), status=status, message=message,
        diagnostics=dict(newton_iterations=[p.iterations for p in pts], residual=[p.residual for p in pts],
                         step=[p.step for p in pts], window=None if win is None else list(win),
                         settings={k: getattr(run.s, k) for k in run.s.__dataclass_fields__},
                         elapsed_seconds=time.perf_counter() - run.t_start,
                         defining_system="f = 0, (A^2 + kappa I) v = 0, c1.v = 1, c2.v = 0 (Roose-Hlavacek)"),
        system=hs.system)
    if status in ("newton_failed",) or (status == "max_steps" and win is not None):
        raise CurveError(f"the Hopf curve stopped early: {message}", curve)
    return curve
