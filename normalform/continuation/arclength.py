"""Pseudo-arclength continuation of periodic orbits from a Hopf point.

Method (Keller 1977, in *Applications of Bifurcation Theory*; Doedel, Keller & Kernevez 1991,
Int. J. Bifurcation Chaos 1, 745-772; the AUTO-07P manual):

* **Unknowns** ``u = (x(.), T, p)``; the collocation system ``F(u) = 0``
  (:mod:`.collocation`), with the phase condition taken relative to the previous orbit.
* **Weighted inner product** ``<u, v>_W = theta_x int_0^1 x.y dtau + theta_T T_u T_v +
  theta_p p_u p_v`` (``weights=``); tangents are unit vectors in this norm.
* **Predictor** ``u + ds t``; **corrector**: Newton on ``F(u) = 0, <t, u - u_pred>_W = 0``
  with the sparse Jacobian factorised by SuperLU.
* **Step control**: the step grows by ``growth`` after an easy corrector (<= 3 iterations)
  and shrinks after a hard one; a failed corrector, or an angle between consecutive
  tangents above ``max_angle``, halves the step and retries.  Below ``ds_min`` the run
  stops with a :class:`~.branch.ContinuationError` carrying the computed branch.
* **Start at a Hopf point** (as AUTO): the zero-amplitude orbit ``x0`` with period
  ``2 pi / omega``; the first orbit is corrected from the linear predictor
  ``x0 + 2 Re(eps q e^(2 pi i tau))`` (or a user ``initial_guess``) on the hyperplane
  through the predictor orthogonal to the secant from the Hopf point, which fixes the
  amplitude and excludes the equilibrium.
* **Mesh adaptation** every ``adapt`` steps by equidistribution of
  ``|x^(NCOL+1)|^(1/(NCOL+1))`` (de Boor 1973; Russell & Christiansen 1978), as AUTO's
  IAD; ``adapt=0`` keeps the uniform mesh.  The local error indicator is kept per point.
* **Special points** are detected by sign changes of test functions between accepted
  points and located by the Illinois (modified regula falsi) iteration on the arclength
  step: folds by the parameter component of the tangent, period doubling by a real
  multiplier crossing -1, Neimark-Sacker by a complex pair crossing ``|m| = 1``
  (Kuznetsov 2004, Sec. 10.3.2; Doedel's AUTO notes).
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass
from typing import Any, Callable, Mapping, Sequence

import numpy as np
import scipy.sparse as sps
import scipy.sparse.linalg as spla

from ..errors import ConvergenceError, ModelError, NotAHopfPointError, OptionTypeError
from ..kernels import system_kernels
from ..linear import HopfPoint, _index, _resolve_parameter, hopf_point, parameter_vector, refine_hopf
from ..model import System
from .branch import (
    Branch,
    BranchLeftBracketError,
    ContinuationError,
    MaxStepsError,
    Orbit,
    SpecialPoint,
)
from .collocation import Collocation

__all__ = ["continue_from_hopf", "continue_orbit", "ContinuationSettings", "resolve_hopf"]


@dataclass(frozen=True)
class ContinuationSettings:
    """Numerical settings of a continuation run (defaults after AUTO-07P's).

    Attributes
    ----------
    ntst, ncol : mesh intervals and collocation points per interval
    ds, ds_min, ds_max : initial, smallest and largest arclength step (weighted norm)
    max_steps : step budget
    max_angle : largest angle (radians) between consecutive tangents
    growth : step growth factor after an easy corrector
    newton_tol : relative tolerance on the Newton update (max-norm)
    newton_maxiter : corrector iterations before the step is rejected
    adapt : adapt the mesh every ``adapt`` accepted steps (0: never)
    weights : (theta_x, theta_T, theta_p) of the weighted inner product
    stability_tol : a multiplier is outside the unit circle if ``|m| > 1 + stability_tol``
    locate_tol : tolerance of the special-point locator (on the test function, relative)
    """

    ntst: int = 40
    ncol: int = 4
    ds: float = 0.02
    ds_min: float = 1e-8
    ds_max: float = 0.5
    max_steps: int = 400
    max_angle: float = 0.2
    growth: float = 1.4
    newton_tol: float = 1e-10
    newton_maxiter: int = 10
    adapt: int = 3
    weights: tuple[float, float, float] = (1.0, 1.0, 1.0)
    stability_tol: float = 1e-6
    locate_tol: float = 1e-10

    def __post_init__(self):
        if self.ntst < 2 or self.ncol < 1:
            raise ModelError(f"need ntst >= 2 and ncol >= 1, got ntst={self.ntst}, ncol={self.ncol}.")
        if not 0 < self.ds_min <= self.ds <= self.ds_max:
            raise ModelError(f"need 0 < ds_min <= ds <= ds_max, got {self.ds_min}, {self.ds}, {self.ds_max}.")
        if len(self.weights) != 3 or min(self.weights) < 0 or self.weights[0] <= 0:
            raise ModelError(f"weights must be (theta_x > 0, theta_T >= 0, theta_p >= 0), got {self.weights}.")


# ---------------------------------------------------------------------- Hopf start
def resolve_hopf(system: System, hopf=None, parameter: str | None = None, *, bracket=None,
                 parameter_values: Mapping[str, Any] | None = None, rel_tol: float = 1e-3) -> HopfPoint:
    """The Hopf point to start from, checked.

    ``hopf`` may be a :class:`~normalform.linear.HopfPoint`, a parameter value (checked: the
    equilibrium there must have a complex pair with ``|Re lambda| <= rel_tol |lambda|``, then
    refined by Newton), or ``None`` (the first Hopf point in ``bracket`` or the model's).

    Raises
    ------
    NotAHopfPointError
        The linearisation at the given point has no complex pair on (or next to) the
        imaginary axis, or ``hopf`` is a defective (non-semi-simple) point.
    """
    k = system_kernels(system)
    if hopf is None:
        return hopf_point(system, parameter, bracket, parameter_values=parameter_values)
    if isinstance(hopf, HopfPoint):
        pv = parameter_vector(system, hopf.parameter_values)
        A = k.jacobian(np.asarray(hopf.equilibrium, float), pv)
        fx = k.f(np.asarray(hopf.equilibrium, float), pv)
        ev = np.linalg.eigvals(A)
        gap = np.min(np.abs(ev - 1j * hopf.omega))
        scale = max(1.0, np.abs(ev).max())
        if np.abs(fx).max() > 1e-8 * scale or gap > 1e-6 * scale:
            raise NotAHopfPointError(
                f"the given HopfPoint is not a Hopf point of {system.name!r}: |f(x0)| = {np.abs(fx).max():.3g}, "
                f"distance of i*omega from the spectrum = {gap:.3g}. Was it computed for another model or "
                "other parameter values?")
        return hopf
    if getattr(hopf, "kind", None) == "defective":
        raise NotAHopfPointError(
            "a non-semi-simple (defective) Hopf pair cannot start a simple periodic-orbit branch.")
    try:
        value = float(hopf)
    except (TypeError, ValueError):
        raise ModelError(f"hopf must be a HopfPoint, a parameter value or None, got {hopf!r}.") from None
    parameter = _resolve_parameter(system, parameter)
    from ..linear import equilibrium

    vals = dict(parameter_values or {})
    vals[parameter] = value
    guess = None
    if system.hopf is not None and system.hopf.equilibrium is not None:
        guess = system.hopf.equilibrium
    try:
        x0 = equilibrium(system, vals, guess)
    except ConvergenceError as exc:
        raise ConvergenceError(f"no equilibrium found at {parameter} = {value:g} ({exc}).") from exc
    ev = np.linalg.eigvals(k.jacobian(x0, parameter_vector(system, vals)))
    up = ev[ev.imag > 1e-12 * max(1.0, np.abs(ev).max())]
    if up.size == 0:
        raise NotAHopfPointError(
            f"{parameter} = {value:g} is not a Hopf point: the Jacobian has no complex eigenvalues "
            f"(eigenvalues {np.round(ev, 6)}). Use normalform.linear.hopf_points to locate one.")
    lam = up[np.argmin(np.abs(up.real) / np.abs(up))]
    if abs(lam.real) > rel_tol * abs(lam):
        raise NotAHopfPointError(
            f"{parameter} = {value:g} is not a Hopf point: the complex pair nearest the imaginary axis is "
            f"{lam.real:.6g} +- {lam.imag:.6g}i (|Re/lambda| = {abs(lam.real) / abs(lam):.3g} > {rel_tol:g}). "
            "Use normalform.linear.hopf_points(system, parameter, bracket) to locate the Hopf point.")
    return refine_hopf(system, parameter, value, parameter_values=parameter_values, guess=x0, omega=float(lam.imag))


# ---------------------------------------------------------------------- the engine
class _Engine:
    def __init__(self, system: System, parameter: str, pvec: np.ndarray, settings: ContinuationSettings):
        self.system = system
        self.kernels = system_kernels(system)
        self.pindex = _index(system, parameter)
        self.pvec = np.array(pvec, float)
        self.s = settings
        self.coll = Collocation(self.kernels, self.pvec, self.pindex, np.linspace(0.0, 1.0, settings.ntst + 1),
                                settings.ncol)
        self.n_lu = 0
        self.last_lu = None

    # weighted inner product
    def wdot(self, a: np.ndarray, b: np.ndarray) -> float:
        c = self.coll
        tx, tT, tp = self.s.weights
        Xa, Xb = a[:-2].reshape(c.nnodes, c.n).T, b[:-2].reshape(c.nnodes, c.n).T
        return tx * c.inner(Xa, Xb) + tT * a[-2] * b[-2] + tp * a[-1] * b[-1]

    def wgrad(self, t: np.ndarray) -> np.ndarray:
        """Gradient of u -> <t, u>_W."""
        c = self.coll
        tx, tT, tp = self.s.weights
        Xt = t[:-2].reshape(c.nnodes, c.n).T
        return np.concatenate([tx * c.inner_gradient(Xt), [tT * t[-2], tp * t[-1]]])

    def wnorm(self, a):
        return math.sqrt(max(self.wdot(a, a), 0.0))

    def phase(self, uref):
        Xref = uref[:-2].reshape(self.coll.nnodes, self.coll.n).T
        g = self.coll.phase_gradient(Xref)
        return g, float(g @ uref[:-2])

    def _factor(self, J):
        self.n_lu += 1
        return spla.splu(sps.csc_matrix(J), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.1)

    def extended(self, u, pg, row):
        J = self.coll.jacobian(u, pg)
        return sps.vstack([J, sps.csr_matrix(row[None, :])], format="csc")

    def correct(self, upred, direction, uref):
        """Newton on F(u) = 0, <direction, u - upred>_W = 0. Returns (u, iterations, residual) or None."""
        with np.errstate(all="ignore"):
            return self._correct(upred, direction, uref)

    def _correct(self, upred, direction, uref):
        pg, pref = self.phase(uref)
        row = self.wgrad(direction)
        c0 = float(row @ upred)
        u = upred.copy()
        last = np.inf
        for it in range(1, self.s.newton_maxiter + 1):
            F = np.append(self.coll.residual(u, pg, pref), row @ u - c0)
            if not np.all(np.isfinite(F)):
                return None
            try:
                lu = self._factor(self.extended(u, pg, row))
                du = lu.solve(-F)
            except (RuntimeError, ValueError):
                return None
            if not np.all(np.isfinite(du)):
                return None
            u = u + du
            step = np.abs(du).max()
            if step <= self.s.newton_tol * (1.0 + np.abs(u).max()):
                Fend = np.append(self.coll.residual(u, pg, pref), row @ u - c0)
                if not np.all(np.isfinite(Fend)):
                    return None
                # the factorisation at the last iterate (|du| <= tol away) serves the tangent
                self.last_lu = (lu, direction, uref)
                return u, it, float(np.abs(Fend).max())
            if it >= 3 and step > 2 * last:
                return None  # diverging
            last = step
        return None

    def tangent(self, u, t_old, uref):
        """Unit tangent (weighted norm) at ``u``, oriented along ``t_old``.

        Reuses the corrector's last factorisation when it was built with the same bordering
        row and phase reference (it is then the Jacobian at an iterate within the Newton
        tolerance of ``u``).
        """
        last = self.last_lu
        if last is not None and last[1] is t_old and last[2] is uref:
            lu = last[0]
        else:
            pg, _ = self.phase(uref)
            row = self.wgrad(t_old)
            try:
                lu = self._factor(self.extended(u, pg, row))
            except RuntimeError:
                return None
        rhs = np.zeros(u.size)
        rhs[-1] = 1.0
        t = lu.solve(rhs)
        t = t / self.wnorm(t)
        if self.wdot(t, t_old) < 0:
            t = -t
        return t

    # point data
    def describe(self, u):
        c = self.coll
        X, T, p = c.split(u)
        mx, mn = c.extrema(X)
        M = c.monodromy(u)
        mult = np.linalg.eigvals(M)
        mult = mult[np.argsort(-np.abs(mult), kind="stable")]
        itriv = int(np.argmin(np.abs(mult - 1.0)))
        nontriv = np.delete(mult, itriv)
        tol = self.s.stability_tol
        nun = int(np.sum(np.abs(nontriv) > 1 + tol))
        return dict(value=p, period=T, amp=0.5 * (mx - mn), harm=c.first_harmonic(X), mean=c.mean(X),
                    mult=mult, itriv=itriv, n_unstable=nun, triv_err=float(abs(mult[itriv] - 1.0)),
                    mesh_error=float(c.error_monitor(X).max()), nodes=X.copy(), mesh=c.mesh.copy())

    def counts(self, d):
        """(#real > +1, #real < -1, #complex outside) among non-trivial multipliers."""
        m = np.delete(d["mult"], d["itriv"])
        tol = self.s.stability_tol
        out = np.abs(m) > 1 + tol
        real = np.abs(m.imag) <= 1e-8 * np.maximum(1.0, np.abs(m))
        return (int(np.sum(out & real & (m.real > 0))), int(np.sum(out & real & (m.real < 0))),
                int(np.sum(out & ~real)))


def _test_pd(d):
    m = np.delete(d["mult"], d["itriv"])
    real = m[np.abs(m.imag) <= 1e-8 * np.maximum(1.0, np.abs(m))].real
    neg = real[real < 0]
    if neg.size == 0:
        return np.nan
    r = neg[np.argmin(np.abs(neg + 1))]
    return float(-r - 1.0)


def _test_ns(d):
    m = np.delete(d["mult"], d["itriv"])
    cx = m[np.abs(m.imag) > 1e-8 * np.maximum(1.0, np.abs(m))]
    if cx.size == 0:
        return np.nan
    a = np.abs(cx)
    return float(a[np.argmin(np.abs(a - 1))] - 1.0)


# ---------------------------------------------------------------------- public driver
def continue_from_hopf(
    system: System,
    hopf: HopfPoint | float | None = None,
    *,
    parameter: str | None = None,
    to: float | None = None,
    bracket: Sequence[float] | None = None,
    parameter_values: Mapping[str, Any] | None = None,
    hopf_bracket: Sequence[float] | None = None,
    initial_guess: Callable | tuple | None = None,
    amplitude0: float | None = None,
    values: Sequence[float] = (),
    settings: ContinuationSettings | None = None,
    progress: bool | Callable[[dict], None] = False,
    **options,
) -> Branch:
    """Continue the branch of periodic orbits born at a Hopf point.

    Parameters
    ----------
    system : System
    hopf : HopfPoint, float or None
        The start (see :func:`resolve_hopf`); ``None`` locates the first Hopf point in
        ``hopf_bracket`` (default: the model's ``[hopf]`` bracket).
    parameter : str, optional
        Continuation parameter (default: the model's Hopf parameter).
    to : float, optional
        Stop when the branch first reaches this parameter value (located exactly, labelled
        ``EP``).  Without it the run ends after ``max_steps`` (status ``"max_steps"``).
    bracket : (lo, hi), optional
        The parameter region the branch must stay in; leaving it raises
        :class:`BranchLeftBracketError` (``.branch`` holds the part inside, ending at the exit
        point).
    parameter_values : mapping, optional
        Values of the other parameters.
    initial_guess : callable or tuple, optional
        Predictor for the first orbit, e.g. the normal-form LCO predictor: a callable
        ``g(tau) -> (X, period, value)`` with ``tau`` the node times in ``[0, 1]`` and
        ``X`` shape ``(n, len(tau))``, or a tuple ``(tau, X, period, value)`` (interpolated
        periodically onto the mesh).  Default: the linear predictor
        ``x0 + 2 Re(eps q exp(2 pi i tau))`` at the Hopf value, ``eps = amplitude0``.
    amplitude0 : float, optional
        ``eps`` of the linear predictor (default: such that the first step has weighted
        length ``ds``).
    values : sequence of float
        Parameter values at which to locate and label orbits (``UZ``).
    settings : ContinuationSettings, optional; keyword ``options`` override its fields.
    progress : bool or callable
        ``True`` prints one line per accepted point to stderr; a callable receives a dict.

    Returns
    -------
    Branch
        ``status == "complete"`` when ``to`` was reached, else ``"max_steps"``.

    Raises
    ------
    NotAHopfPointError
        ``hopf`` is not a Hopf point.
    ContinuationError
        The corrector failed at the smallest step (``status "newton_failed"``), or the step
        budget ran out before ``to`` (:class:`MaxStepsError`); ``.branch`` holds the points
        computed so far.
    BranchLeftBracketError
        The branch left ``bracket``.
    """
    settings = settings or ContinuationSettings()
    if options:
        from dataclasses import replace

        bad = [k for k in options if k not in ContinuationSettings.__dataclass_fields__]
        if bad:
            raise OptionTypeError(f"unknown continuation option(s) {bad}; settings are "
                            f"{list(ContinuationSettings.__dataclass_fields__)}.")
        settings = replace(settings, **options)
    if parameter is None and isinstance(hopf, HopfPoint):
        parameter = hopf.parameter
    parameter = _resolve_parameter(system, parameter)
    hp = resolve_hopf(system, hopf, parameter, bracket=hopf_bracket, parameter_values=parameter_values)
    if hp.parameter != parameter:
        raise ModelError(f"the Hopf point is in {hp.parameter!r}, the continuation parameter is {parameter!r}.")
    if bracket is not None:
        lo, hi = (float(b) for b in bracket)
        if not lo < hi:
            raise ModelError(f"bracket must satisfy lo < hi, got {bracket}.")
        if not lo <= hp.value <= hi:
            raise ModelError(f"the Hopf point {parameter} = {hp.value:g} is outside the bracket [{lo:g}, {hi:g}].")
        if to is not None and not lo <= to <= hi:
            raise ModelError(f"target {to:g} is outside the bracket [{lo:g}, {hi:g}].")
        bracket = (lo, hi)
    pvec = parameter_vector(system, hp.parameter_values)
    eng = _Engine(system, parameter, pvec, settings)
    return _run(eng, hp, to=to, bracket=bracket, initial_guess=initial_guess, amplitude0=amplitude0,
                values=tuple(float(v) for v in values), progress=progress)


def continue_orbit(*args, **kwargs) -> Branch:  # pragma: no cover - alias
    """Alias of :func:`continue_from_hopf`."""
    return continue_from_hopf(*args, **kwargs)


def _start_guess(eng: _Engine, hp: HopfPoint, initial_guess, amplitude0):
    c = eng.coll
    tau = c.node_times
    x0 = np.asarray(hp.equilibrium, float)
    T0 = 2 * math.pi / hp.omega
    uH = c.join(np.repeat(x0[:, None], tau.size, axis=1), T0, hp.value)
    if initial_guess is None:
        phi = 2.0 * np.real(np.asarray(hp.q)[:, None] * np.exp(2j * math.pi * tau)[None, :])
        if amplitude0 is None:
            nphi = math.sqrt(eng.s.weights[0] * c.inner(phi, phi))
            amplitude0 = eng.s.ds / nphi
        X = x0[:, None] + amplitude0 * phi
        return uH, c.join(X, T0, hp.value)
    if callable(initial_guess):
        X, T, p = initial_guess(tau)
    else:
        tg, Xg, T, p = initial_guess
        tg = np.asarray(tg, float)
        Xg = np.atleast_2d(np.asarray(Xg, float))
        order = np.argsort(np.mod(tg, 1.0))
        tg, Xg = np.mod(tg, 1.0)[order], Xg[:, order]
        X = np.vstack([np.interp(tau, tg, row, period=1.0) for row in Xg])
    X = np.asarray(X, float)
    if X.shape != (c.n, tau.size):
        raise ModelError(f"initial_guess must give X of shape {(c.n, tau.size)}, got {X.shape}.")
    X[:, -1] = X[:, 0]
    return uH, c.join(X, float(T), float(p))


def _run(eng: _Engine, hp: HopfPoint, *, to, bracket, initial_guess, amplitude0, values, progress):
    s = eng.s
    sysm = eng.system
    t_start = time.perf_counter()
    rec = dict(d=[], step=[], it=[], res=[], label=[])
    special: list[tuple[str, int, float]] = []

    def record(u, d, ds_used, it, res, label=None, test=0.0):
        rec["d"].append(d)
        rec["step"].append(ds_used)
        rec["it"].append(it)
        rec["res"].append(res)
        if label:
            special.append((label, len(rec["d"]) - 1, test))
        if progress:
            info = dict(point=len(rec["d"]) - 1, value=d["value"], period=d["period"], amplitude=d["amp"],
                        stable=d["n_unstable"] == 0, label=label or "", ds=ds_used,
                        elapsed=time.perf_counter() - t_start)
            if callable(progress):
                progress(info)
            else:
                j = int(np.argmax(d["amp"]))
                print(f"[continue] {info['point']:4d} {label or '':2s} {eng.system.parameter_names[eng.pindex]} = "
                      f"{d['value']:.8g}  T = {d['period']:.8g}  amp({sysm.state_names[j]}) = {d['amp'][j]:.6g}  "
                      f"{'stable' if info['stable'] else 'unstable'}  ds = {ds_used:.3g}  "
                      f"{info['elapsed']:.1f}s", file=sys.stderr, flush=True)

    def build(status, message):
        D = rec["d"]
        return Branch(
            parameter=sysm.parameter_names[eng.pindex],
            state_names=tuple(sysm.state_names),
            values=np.array([d["value"] for d in D]),
            periods=np.array([d["period"] for d in D]),
            amplitudes=np.array([d["amp"] for d in D]),
            harmonics=np.array([d["harm"] for d in D]),
            means=np.array([d["mean"] for d in D]),
            multipliers=np.array([d["mult"] for d in D]),
            stable=np.array([d["n_unstable"] == 0 for d in D]),
            n_unstable=np.array([d["n_unstable"] for d in D], dtype=int),
            special_points=tuple(
                SpecialPoint(kind, i, D[i]["value"], D[i]["period"],
                             dict(zip(sysm.state_names, map(float, D[i]["amp"]))), D[i]["mult"], test)
                for kind, i, test in special),
            orbits=tuple(Orbit(d["value"], d["period"], d["mesh"], s.ncol, d["nodes"]) for d in D),
            status=status,
            message=message,
            ntst=s.ntst,
            ncol=s.ncol,
            diagnostics=dict(
                newton_iterations=np.array(rec["it"]), residual=np.array(rec["res"]),
                mesh_error=np.array([d["mesh_error"] for d in D]),
                trivial_multiplier_error=np.array([d["triv_err"] for d in D]),
                step=np.array(rec["step"]), factorizations=eng.n_lu,
                elapsed_seconds=time.perf_counter() - t_start,
                settings={k: getattr(s, k) for k in s.__dataclass_fields__},
            ),
            hopf=hp,
            system=sysm,
        )

    # ---- the Hopf point itself
    uH, ug = _start_guess(eng, hp, initial_guess, amplitude0)
    c = eng.coll
    dH = eng.describe(uH)
    # exact multipliers of the equilibrium: exp(lambda T)
    T0 = 2 * math.pi / hp.omega
    mH = np.exp(np.asarray(hp.eigenvalues) * T0)
    dH["mult"] = mH[np.argsort(-np.abs(mH), kind="stable")]
    dH["itriv"] = int(np.argmin(np.abs(dH["mult"] - 1)))
    dH["n_unstable"] = int(np.sum(np.abs(np.delete(dH["mult"], dH["itriv"])) > 1 + s.stability_tol))
    dH["triv_err"] = float(abs(dH["mult"][dH["itriv"]] - 1))
    record(uH, dH, 0.0, 0, 0.0, "HB")

    # ---- first orbit
    secant = ug - uH
    sn = eng.wnorm(secant)
    if not sn > 0:
        raise ModelError("the initial guess coincides with the Hopf equilibrium; give a nonzero amplitude.")
    d0 = secant / sn
    out = eng.correct(ug, d0, ug)
    if out is None:
        raise ContinuationError(
            "the corrector did not converge from the start predictor at the Hopf point; try a smaller "
            "ds/amplitude0 or a better initial_guess.", build("newton_failed", "no convergence at the start"))
    u, it, res = out
    if eng.wnorm(u - uH) < 1e-3 * sn:
        raise ContinuationError("the first orbit collapsed onto the equilibrium.", build("newton_failed", "collapse"))
    t = eng.tangent(u, d0, ug)
    d = eng.describe(u)
    record(u, d, sn, it, res)
    uprev_ref = u
    ds = s.ds
    tests = _tests(eng, u, t, d)
    target_tests = []
    if to is not None:
        target_tests.append(("EP", float(to)))
    for v in values:
        target_tests.append(("UZ", float(v)))

    def fail(kind, msg, exc=ContinuationError):
        raise exc(msg, build(kind, msg))

    steps = 1
    while True:
        if steps >= s.max_steps:
            msg = f"step budget max_steps={s.max_steps} used up at {sysm.parameter_names[eng.pindex]} = {u[-1]:.6g}"
            if to is None:
                return build("max_steps", msg)
            fail("max_steps", msg + f" before reaching {to:g}", MaxStepsError)
        upred = u + ds * t
        out = eng.correct(upred, t, u)
        tn = None
        if out is not None:
            un, it, res = out
            tn = eng.tangent(un, t, u)
            if tn is not None:
                cosang = np.clip(eng.wdot(t, tn), -1.0, 1.0)
                if math.acos(cosang) > s.max_angle and ds > s.ds_min * 1.0001:
                    tn = None
        if out is None or tn is None:
            ds *= 0.5
            if ds < s.ds_min:
                fail("newton_failed", f"the corrector failed at the smallest step ds_min={s.ds_min:g} near "
                     f"{sysm.parameter_names[eng.pindex]} = {u[-1]:.8g} (period {u[-2]:.6g}); the branch may end "
                     "(infinite period, singular model) or need a finer mesh or smaller ds_max")
            continue
        steps += 1
        dn = eng.describe(un)
        # -- special points between u and un (in order of arclength)
        events = []
        tests_n = _tests(eng, un, tn, dn)
        ca, cb = eng.counts(d), eng.counts(dn)
        if np.sign(tests["LP"]) != np.sign(tests_n["LP"]) and tests["LP"] != 0:
            events.append(("LP", lambda uu, tt, dd: tt[-1]))
        if ca[1] != cb[1] and np.isfinite(tests["PD"]) and np.isfinite(tests_n["PD"]):
            events.append(("PD", lambda uu, tt, dd: _test_pd(dd)))
        if ca[2] != cb[2] and np.isfinite(tests["NS"]) and np.isfinite(tests_n["NS"]):
            events.append(("NS", lambda uu, tt, dd: _test_ns(dd)))
        for kind, val in target_tests:
            if (u[-1] - val) * (un[-1] - val) <= 0 and un[-1] != u[-1] and u[-1] != val:
                events.append((kind, (lambda v: (lambda uu, tt, dd: uu[-1] - v))(val), val))
        if bracket is not None and not bracket[0] <= un[-1] <= bracket[1]:
            edge = bracket[0] if un[-1] < bracket[0] else bracket[1]
            events.append(("BR", (lambda v: (lambda uu, tt, dd: uu[-1] - v))(edge), edge))
        located = []
        for kind, fn, *target in events:
            loc = _locate(eng, u, t, d, ds, fn, un, tn, dn)
            if target:
                loc = _pin(eng, loc, u, target[0]) or loc
            located.append((loc[0], kind, loc))
        located.sort(key=lambda r: (r[0], r[1] == "EP"))
        stop = None
        for sval, kind, (_, uu, tt, dd, it2, res2, test) in located:
            if kind == "BR":
                record(uu, dd, sval, it2, res2, "EP", test)
                stop = ("left_bracket", f"the branch left the bracket [{bracket[0]:g}, {bracket[1]:g}] at "
                        f"{sysm.parameter_names[eng.pindex]} = {uu[-1]:.8g}")
                break
            if kind == "EP" and special and special[-1][0] == "UZ" and rec["d"][special[-1][1]]["value"] == uu[-1]:
                special.append(("EP", special[-1][1], test))  # the same orbit, two labels
            else:
                record(uu, dd, sval, it2, res2, kind, test)
            if kind == "EP":
                stop = ("complete", f"reached {to:g}")
                break
        if stop is not None:
            if stop[0] == "complete":
                return build(*stop)
            fail(stop[0], stop[1], BranchLeftBracketError)
        record(un, dn, ds, it, res)
        u, t, d, tests = un, tn, dn, tests_n
        # -- step control
        if it <= 3:
            ds = min(ds * s.growth, s.ds_max)
        elif it >= 6:
            ds = max(ds * 0.7, s.ds_min)
        # -- mesh adaptation
        if s.adapt and steps % s.adapt == 0:
            u, t = _adapt(eng, u, t)


def _tests(eng, u, t, d):
    return {"LP": float(t[-1]), "PD": _test_pd(d), "NS": _test_ns(d)}


def _locate(eng: _Engine, ua, ta, da, ds, fn, ub, tb, db):
    """Illinois iteration on the arclength step for a zero of fn(u, t, d) between ua and ub."""
    fa = fn(ua, ta, da)
    fb = fn(ub, tb, db)
    sa, sb = 0.0, ds
    best = (sb, ub, tb, db, 0, 0.0, fb)
    scale = max(abs(fa), abs(fb), 1e-300)
    for _ in range(40):
        if fb == fa:
            break
        sc = sb - fb * (sb - sa) / (fb - fa)
        if not (min(sa, sb) < sc < max(sa, sb)):
            sc = 0.5 * (sa + sb)
        out = eng.correct(ua + sc * ta, ta, ua)
        if out is None:
            sc = 0.5 * (sa + sb)
            out = eng.correct(ua + sc * ta, ta, ua)
            if out is None:
                break
        uc, it, res = out
        tc = eng.tangent(uc, ta, ua)
        if tc is None:
            break
        dc = eng.describe(uc)
        fc = fn(uc, tc, dc)
        best = (sc, uc, tc, dc, it, res, fc)
        if not np.isfinite(fc) or abs(fc) <= eng.s.locate_tol * max(1.0, scale) or abs(sb - sa) <= 1e-13 * ds:
            break
        if np.sign(fc) != np.sign(fb):
            sa, fa = sb, fb
        else:
            fa *= 0.5  # Illinois modification
        sb, fb = sc, fc
    sc, uc, tc, dc, it, res, fc = best
    return sc, uc, tc, dc, it, res, float(fc)


def _pin(eng: _Engine, loc, uref, value):
    """Re-correct a located point with the parameter pinned to ``value`` exactly."""
    sc, uc, tc, dc, it, res, fc = loc
    if fc == 0.0:
        return None
    up = uc.copy()
    up[-1] = value
    e = np.zeros(uc.size)
    e[-1] = 1.0
    if eng.s.weights[2] == 0:
        return None
    out = eng.correct(up, e, uref)
    if out is None:
        return None
    un, it2, res2 = out
    tn = eng.tangent(un, tc, uref)
    if tn is None:
        return None
    return sc, un, tn, eng.describe(un), it2, res2, float(un[-1] - value)


def _adapt(eng: _Engine, u, t):
    c = eng.coll
    X, T, p = c.split(u)
    new_mesh = c.adapted_mesh(X)
    if np.max(np.abs(new_mesh - c.mesh)) < 1e-3 / c.ntst:
        return u, t
    nc = c.remesh(X, new_mesh)
    Xt, tT, tp = c.split(t)
    Xn = c.interpolate_to(X, nc)
    Xtn = c.interpolate_to(Xt, nc)
    eng.coll = nc
    un = nc.join(Xn, T, p)
    tn = nc.join(Xtn, tT, tp)
    tn = tn / eng.wnorm(tn)
    return un, tn
