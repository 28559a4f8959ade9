"""Simulated phase-locked control-based continuation (paper 001, Sec. 3(c), Sec. 4, Figure 1).

The "experiment" is any :class:`~normalform.model.System` with a PD controller on one
coordinate ``z_j`` (paper 001 (3.12)); the control ``u`` enters through the column ``b`` of
:func:`normalform.forced.control_input_vector` (a force on a mechanical coordinate, or the
acceleration ``e_{j+1}`` of (3.12))::

    z' = G(z, U) + b u,    u = K_p (z* - z_j) + K_d (z*' - z_j').

Phase-locked target (3.29): from the *measured* signals (noise, quantisation), with the
running mean ``m`` and the response frequency ``phi'`` re-estimated every
``frequency_interval`` seconds (Schmitt-trigger up-crossings of ``z_j - m``),

    A_inst = sqrt((z_j - m)^2 + (z_j' / phi')^2),  cos(phi) = (z_j - m) / A_inst,
    z* = m + A_hat cos(phi),   z*' = -A_hat phi' sin(phi) = A_hat z_j' / A_inst,

so that ``u = (A_hat / A_inst - 1)(K_p (z_j - m) + K_d z_j')``: the control vanishes exactly
when the response amplitude equals the target amplitude (noninvasive, Def. 3.1).  The
control is a zero-order hold at the integration step (the real-time controller's rate) and
can be saturated at ``force_limit``.

The Figure 1 scheme (:func:`cbc_sweep`): step ``A_hat`` over a grid, wait for steady state,
measure the first-harmonic response amplitude ``A`` (least squares at the estimated
frequency over a window), form ``Xi(A_hat) = A_hat - A``, and refine each sign change by the
Illinois (modified regula falsi) iteration until ``|Xi| < delta``.  In the simulation the
grid points (and the refinements of all brackets, at all wind speeds) run as one
vectorised batch; each column is an independent experiment started from the linear mode
shape at amplitude ``A_hat`` (refinements start from the nearest evaluated steady state).

Integration: fixed-step classical RK4 on the compiled right-hand side
(:func:`normalform.kernels.system_kernels`), vectorised over the columns; no SymPy in loops.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from typing import Any, Mapping, Sequence

import numpy as np
import sympy as sp

from .. import config as _config
from ..errors import ConvergenceError, ModelError, OptionError
from ._forced import control_input_vector, _velocity_row
from ..model._kernels import system_kernels
from ..equilibria._hopf_point import _index, _resolve_parameter, equilibrium, parameter_vector
from ..model._system import System
from ..progress import Progress, progress_reporter, report_progress

__all__ = [
    "CBCSettings",
    "CBCRig",
    "Simulation",
    "XiMeasurement",
    "NoninvasivePoint",
    "CBCSweep",
    "measure_xi",
    "cbc_sweep",
    "switch_off",
    "ControlOffResult",
]


@dataclass(frozen=True)
class CBCSettings:
    """Controller, measurement and waiting settings of a simulated CBC experiment.

    Attributes
    ----------
    kp, kd : PD gains (N/m and N s/m for ``input="force"``)
    dt : integration step = control period (s)
    frequency_interval : the response frequency (and mean) is re-estimated every this many s
    settle : minimum waiting time after an ``A_hat`` step (s)
    window : measurement window (s); steady state when two consecutive windows give
        amplitudes within ``steady_tol`` (relative)
    steady_tol : relative tolerance of the steady-state test
    max_wait : give up waiting after this long (the measurement is flagged not converged)
    noise : standard deviation of white measurement noise on ``z_j`` (units of ``z_j``)
    velocity_noise : on ``z_j'`` (default ``noise * omega``)
    quantisation, velocity_quantisation : sensor resolution (0: none)
    force_limit : actuator saturation ``|u| <= force_limit``
    seed : random seed of the noise
    """

    kp: float = 0.0
    kd: float = 60.0
    dt: float = 2e-3
    frequency_interval: float = 1.0
    settle: float = 6.0
    window: float = 2.0
    steady_tol: float = field(default_factory=_config.default("cbc.steady_tol"))
    max_wait: float = 40.0
    noise: float = 0.0
    velocity_noise: float | None = None
    quantisation: float = 0.0
    velocity_quantisation: float = 0.0
    force_limit: float = math.inf
    seed: int = 0

    def __post_init__(self):
        if not self.dt > 0 or not self.window > 0 or not self.frequency_interval >= self.dt:
            raise OptionError("dt, window must be > 0 and frequency_interval >= dt.")


@dataclass(frozen=True)
class Simulation:
    """Time series of one batch run (columns = experiments).

    Attributes
    ----------
    t : (nt,) time
    z, z_meas, target, u : (nt, N) true and measured coordinate, target, control
    feedback : (nt, N) ``K_p (z_j - m) + K_d z_j'`` from the measurements (``u = (A_hat/A_inst - 1) feedback``)
    omega : (nt, N) the controller's frequency estimate
    x_end : (n, N) final state; controller : final controller state (to continue)
    """

    t: np.ndarray = field(repr=False)
    z: np.ndarray = field(repr=False)
    z_meas: np.ndarray = field(repr=False)
    target: np.ndarray = field(repr=False)
    u: np.ndarray = field(repr=False)
    omega: np.ndarray = field(repr=False)
    feedback: np.ndarray = field(repr=False)
    x_end: np.ndarray = field(repr=False)
    controller: Any = field(repr=False)
    wall_time: float = 0.0


class _Controller:
    """State of the phase-locking controller for N columns."""

    def __init__(self, N, omega0, mean0):
        self.omega = np.array(omega0, dtype=float) * np.ones(N)
        self.mean = np.array(mean0, dtype=float) * np.ones(N)
        self.s = np.zeros(N)  # Schmitt state: 0 unknown, +1 high, -1 low
        self.first = np.full(N, np.nan)
        self.last = np.full(N, np.nan)
        self.count = np.zeros(N, dtype=int)
        self.cum = np.zeros(N)  # running sum of the measurement (for whole-cycle means)
        self.ncum = 0
        self.cum_first = np.zeros(N)
        self.n_first = np.zeros(N)
        self.cum_last = np.zeros(N)
        self.n_last = np.zeros(N)
        self.nacc = 0
        self.y_prev = None
        self.t_int = 0.0


class CBCRig:
    """A model with a PD controller on one coordinate: the simulated CBC experiment.

    Parameters
    ----------
    system : System (e.g. the flutter rig)
    coordinate : controlled/measured coordinate (``z_j``); ``velocity`` its derivative state
    input : "force" (mechanical models) or "acceleration" ((3.12))
    parameter : the experiment's parameter (default: the model's Hopf parameter), e.g. ``U``
    parameter_values : other parameter values
    """

    def __init__(self, system: System, coordinate: str = "h", velocity: str | None = None, *,
                 input: str = "force", parameter: str | None = None,
                 parameter_values: Mapping[str, Any] | None = None):
        self.system = system
        self.coordinate = coordinate
        self.j, self.jv, self.velocity = _velocity_row(system, coordinate, velocity, input)
        self.input = input
        self.parameter = _resolve_parameter(system, parameter)
        self.parameter_values = dict(parameter_values or {})
        self.kernels = system_kernels(system)
        self.pvec = parameter_vector(system, self.parameter_values)
        self.ip = _index(system, self.parameter)
        b = control_input_vector(system, coordinate, velocity, input)
        subs = {p: self.pvec[i] for i, p in enumerate(system.parameters)}
        self.b = np.array([float(sp.sympify(e).subs(subs)) for e in b])
        if any(sp.sympify(e).free_symbols & {system.parameters[self.ip]} for e in b):
            raise ModelError("the control input vector depends on the experiment parameter; not supported.")
        self._eq_cache: dict[float, tuple[np.ndarray, np.ndarray, complex]] = {}

    def __repr__(self) -> str:
        return (f"CBCRig({self.system.name}, PD on {self.coordinate} ({self.input}), parameter {self.parameter}, "
                f"b = {np.round(self.b, 6)})")

    def linear(self, value: float):
        """Equilibrium, the least damped oscillatory mode shape (``z_j`` component 1) and its eigenvalue."""
        key = float(value)
        if key not in self._eq_cache:
            pv = self.pvec.copy()
            pv[self.ip] = key
            x0 = equilibrium(self.system, {**self.parameter_values, self.parameter: key})
            A = self.kernels.jacobian(x0, pv)
            ev, V = np.linalg.eig(A)
            osc = np.where(ev.imag > 1e-9)[0]
            if not osc.size:
                raise ModelError(f"no oscillatory mode at {self.parameter} = {key}.")
            k = osc[np.argmax(ev[osc].real)]
            q = V[:, k]
            if abs(q[self.j]) < 1e-12 * np.abs(q).max():
                raise ModelError(f"the critical mode does not move {self.coordinate}: the controller cannot see it.")
            self._eq_cache[key] = (x0, q / q[self.j], complex(ev[k]))
        return self._eq_cache[key]

    def mode_state(self, value: float, amplitude: float) -> np.ndarray:
        """A state on the linear mode with ``z_j - x0_j = amplitude`` at phase 0."""
        x0, q, _ = self.linear(value)
        return x0 + amplitude * q.real

    def _pmatrix(self, values):
        values = np.asarray(values, dtype=float)
        P = np.repeat(self.pvec[:, None], values.size, axis=1)
        P[self.ip] = values
        return P

    # ------------------------------------------------------------------ simulation
    def simulate(self, values, A_hat, x0, duration: float, settings: CBCSettings, *,
                 controller: _Controller | None = None, t0: float = 0.0, control: bool | float = True,
                 rng: np.random.Generator | None = None) -> Simulation:
        """Run N experiments (columns) for ``duration`` seconds.

        ``values``, ``A_hat``: (N,) parameter values and target amplitudes; ``x0``: (n, N);
        ``control``: True, False, or a switch-off time (control on while ``t < control``).
        Pass ``controller`` (and ``t0``) from a previous :class:`Simulation` to continue.
        """
        tic = time.perf_counter()
        values = np.atleast_1d(np.asarray(values, dtype=float))
        N = values.size
        A_hat = np.broadcast_to(np.asarray(A_hat, dtype=float), (N,)).copy()
        x = np.array(x0, dtype=float).reshape(self.system.n, N).copy()
        P = self._pmatrix(values)
        f = self.kernels.f
        b = self.b[:, None]
        s = settings
        dt = s.dt
        nsteps = int(round(duration / dt))
        n_int = max(1, int(round(s.frequency_interval / dt)))
        rng = rng if rng is not None else np.random.default_rng(s.seed)
        if controller is None:
            omega0 = np.array([self.linear(v)[2].imag for v in values])
            mean0 = np.array([self.linear(v)[0][self.j] for v in values])
            controller = _Controller(N, omega0, mean0)
        c = controller
        vnoise = s.velocity_noise if s.velocity_noise is not None else s.noise * float(np.mean(c.omega))
        off_time = math.inf if control is True else (-math.inf if control is False else float(control))
        rec = {k: np.empty((nsteps, N)) for k in ("z", "zm", "tg", "u", "om", "fb")}
        tt = t0 + dt * np.arange(nsteps)
        kp, kd = s.kp, s.kd
        thr = 3.0 * s.noise + s.quantisation
        for k in range(nsteps):
            t = tt[k]
            zm = x[self.j]
            vm = x[self.jv]
            if s.noise > 0:
                zm = zm + s.noise * rng.standard_normal(N)
            if vnoise > 0:
                vm = vm + vnoise * rng.standard_normal(N)
            if s.quantisation > 0:
                zm = np.round(zm / s.quantisation) * s.quantisation
            if s.velocity_quantisation > 0:
                vm = np.round(vm / s.velocity_quantisation) * s.velocity_quantisation
            y = zm - c.mean
            Ainst = np.sqrt(y * y + (vm / c.omega) ** 2)
            Ainst = np.maximum(Ainst, 1e-300)
            ratio = A_hat / Ainst
            tg = c.mean + ratio * y
            if t < off_time:
                u = kp * (tg - zm) + kd * (ratio * vm - vm)
                if math.isfinite(s.force_limit):
                    u = np.clip(u, -s.force_limit, s.force_limit)
            else:
                u = np.zeros(N)
            rec["z"][k] = x[self.j]
            rec["zm"][k] = zm
            rec["tg"][k] = tg
            rec["u"][k] = u
            rec["om"][k] = c.omega
            rec["fb"][k] = kp * y + kd * vm
            # RK4 with the control held over the step
            bu = b * u
            k1 = f(x, P) + bu
            k2 = f(x + 0.5 * dt * k1, P) + bu
            k3 = f(x + 0.5 * dt * k2, P) + bu
            k4 = f(x + dt * k3, P) + bu
            x = x + (dt / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)
            # frequency estimate: Schmitt-trigger up-crossings of y
            if c.y_prev is not None:
                up = (c.s <= 0) & (y > thr) & (c.y_prev <= thr)
                if np.any(up):
                    frac = (thr - c.y_prev[up]) / (y[up] - c.y_prev[up])
                    tc = t - dt + dt * frac
                    first = np.isnan(c.first[up])
                    idx = np.where(up)[0]
                    c.first[idx[first]] = tc[first]
                    c.cum_first[idx[first]] = c.cum[idx[first]]
                    c.n_first[idx[first]] = c.ncum
                    c.last[idx] = tc
                    c.cum_last[idx] = c.cum[idx]
                    c.n_last[idx] = c.ncum
                    c.count[idx] += 1
                c.s = np.where(y > thr, 1.0, np.where(y < -thr, -1.0, c.s))
            c.y_prev = y
            c.cum = c.cum + zm
            c.ncum += 1
            c.nacc += 1
            if c.nacc >= n_int:
                ok = c.count >= 2
                if np.any(ok):
                    c.omega[ok] = 2 * np.pi * (c.count[ok] - 1) / (c.last[ok] - c.first[ok])
                    # mean over whole cycles (between the first and last up-crossing)
                    c.mean[ok] = (c.cum_last[ok] - c.cum_first[ok]) / (c.n_last[ok] - c.n_first[ok])
                # keep the last crossing as the first of the next interval (no lost cycle)
                keep = c.count >= 1
                c.first = np.where(keep, c.last, np.nan)
                c.cum_first = np.where(keep, c.cum_last, 0.0)
                c.n_first = np.where(keep, c.n_last, 0.0)
                c.count = np.where(keep, 1, 0)
                c.nacc = 0
        return Simulation(t=tt, z=rec["z"], z_meas=rec["zm"], target=rec["tg"], u=rec["u"], omega=rec["om"],
                          feedback=rec["fb"], x_end=x, controller=c, wall_time=time.perf_counter() - tic)


def _harmonic_fit(t, y, omega):
    """First-harmonic amplitude of each column of ``y`` at frequency ``omega`` (least squares)."""
    N = y.shape[1]
    out = np.empty(N)
    for i in range(N):
        M = np.column_stack([np.ones_like(t), np.cos(omega[i] * t), np.sin(omega[i] * t)])
        coef, *_ = np.linalg.lstsq(M, y[:, i], rcond=None)
        out[i] = math.hypot(coef[1], coef[2])
    return out


@dataclass(frozen=True)
class XiMeasurement:
    """Steady-state measurements of the control error ``Xi(A_hat) = A_hat - A`` (one per column).

    Attributes
    ----------
    values, A_hat, A : (N,) parameter, target amplitude and measured first-harmonic amplitude
    xi : ``A_hat - A``
    frequency : (N,) response frequency (rad/s, the controller's estimate)
    amplitude_pp : (N,) half peak-to-peak of the true coordinate over the last window
    control_rms : (N,) rms control over the last window
    relative_effort : (N,) ``rms(u) / rms(K_p (z_j - m) + K_d z_j')`` (0 when noninvasive)
    converged : (N,) steady-state test passed; waited : (N,) seconds simulated
    x_end : (n, N) final states
    """

    values: np.ndarray
    A_hat: np.ndarray
    A: np.ndarray
    xi: np.ndarray
    frequency: np.ndarray
    amplitude_pp: np.ndarray
    control_rms: np.ndarray
    relative_effort: np.ndarray
    converged: np.ndarray
    waited: np.ndarray
    x_end: np.ndarray = field(repr=False)
    last: Simulation | None = field(repr=False, default=None)


def measure_xi(rig: CBCRig, values, A_hat, settings: CBCSettings, x0=None, *, seed: int | None = None,
               keep_last: bool = False) -> XiMeasurement:
    """Set the targets, wait for steady state, measure ``Xi`` (one batch of experiments)."""
    values = np.atleast_1d(np.asarray(values, dtype=float))
    A_hat = np.broadcast_to(np.asarray(A_hat, dtype=float), values.shape).copy()
    N = values.size
    if x0 is None:
        x0 = np.column_stack([rig.mode_state(v, a) for v, a in zip(values, A_hat)])
    s = settings
    rng = np.random.default_rng(s.seed if seed is None else seed)
    # settle
    sim = rig.simulate(values, A_hat, x0, s.settle, s, rng=rng)
    t = s.settle
    prevA = None
    done = np.zeros(N, dtype=bool)
    res = {k: np.full(N, np.nan) for k in ("A", "f", "pp", "rms", "rel", "wait")}
    while True:
        sim = rig.simulate(values, A_hat, sim.x_end, s.window, s, controller=sim.controller, t0=t, rng=rng)
        t += s.window
        om = sim.omega[-1]
        A = _harmonic_fit(sim.t, sim.z_meas, om)
        fb = sim.feedback
        rms = np.sqrt(np.mean(sim.u**2, axis=0))
        rel = rms / np.maximum(np.sqrt(np.mean(fb**2, axis=0)), 1e-300)
        pp = 0.5 * (sim.z.max(axis=0) - sim.z.min(axis=0))
        if prevA is not None:
            ok = (~done) & (np.abs(A - prevA) <= s.steady_tol * np.maximum(np.maximum(A, A_hat), 1e-300))
            timeout = (~done) & (t >= s.max_wait)
            for k, val in (("A", A), ("f", om), ("pp", pp), ("rms", rms), ("rel", rel)):
                res[k][ok | timeout] = val[ok | timeout]
            res["wait"][ok | timeout] = t
            conv = np.zeros(N, dtype=bool) if "conv" not in res else res["conv"]
            conv = conv | ok
            res["conv"] = conv
            done |= ok | timeout
        prevA = A
        if done.all():
            break
    return XiMeasurement(values=values, A_hat=A_hat, A=res["A"], xi=A_hat - res["A"], frequency=res["f"],
                         amplitude_pp=res["pp"], control_rms=res["rms"], relative_effort=res["rel"],
                         converged=res["conv"].astype(bool), waited=res["wait"], x_end=sim.x_end,
                         last=sim if keep_last else None)


@dataclass(frozen=True)
class NoninvasivePoint:
    """A zero of ``Xi`` found by the Figure 1 scheme: a noninvasive LCO.

    Attributes
    ----------
    value : parameter (wind speed)
    A_hat, A, xi : target amplitude, response amplitude, final control error
    frequency : rad/s; frequency_hz
    amplitude_pp : half peak-to-peak of the true coordinate
    control_rms, relative_effort : control effort at the point (should be ~0)
    kind : "unstable" (Xi decreasing through 0: open-loop unstable LCO) or "stable"
    iterations : root-finder evaluations after bracketing; converged : ``|Xi| < delta``
    state : (n,) final state (a point on the LCO)
    A_hat_zero : the zero of Xi by linear interpolation between the last point and the bracket
        end of opposite sign (unmodified Xi values); the LCO amplitude estimate, less
        sensitive to ``delta`` where ``Xi`` is flat (close to the Hopf point)
    """

    value: float
    A_hat: float
    A: float
    xi: float
    frequency: float
    amplitude_pp: float
    control_rms: float
    relative_effort: float
    kind: str
    iterations: int
    converged: bool
    state: np.ndarray = field(repr=False)
    A_hat_zero: float = float("nan")

    @property
    def frequency_hz(self) -> float:
        return self.frequency / (2 * np.pi)


@dataclass(frozen=True)
class CBCSweep:
    """Result of the Figure 1 scheme at one parameter value.

    Attributes
    ----------
    value : parameter
    grid : XiMeasurement of the ``A_hat`` steps (columns of this value only)
    points : tuple of NoninvasivePoint (increasing ``A_hat``)
    delta : zero tolerance; settings : CBCSettings
    """

    value: float
    grid_A_hat: np.ndarray
    grid_A: np.ndarray
    grid_xi: np.ndarray
    grid_frequency: np.ndarray
    points: tuple
    delta: float
    settings: CBCSettings = field(repr=False)
    wall_time: float = 0.0

    def point(self, kind: str) -> NoninvasivePoint:
        pts = [p for p in self.points if p.kind == kind]
        if not pts:
            raise ConvergenceError(f"no {kind} noninvasive point found at {self.value:g}; widen the A_hat grid.")
        return pts[0]

    def __repr__(self) -> str:
        pts = ", ".join(f"{p.kind} A={p.A:.5g} (Xi={p.xi:.2g}, f={p.frequency_hz:.4g} Hz, effort {p.relative_effort:.2g})"
                        for p in self.points)
        return f"CBCSweep(value={self.value:g}, {len(self.points)} noninvasive points: {pts})"


def cbc_sweep(rig: CBCRig, values, A_hat_grid: Sequence[float], settings: CBCSettings, delta: float, *,
              max_iter: int = 12, progress: Progress = False) -> tuple[CBCSweep, ...]:
    """The Figure 1 scheme at each parameter value (all run as one vectorised batch).

    Parameters
    ----------
    rig : CBCRig
    values : parameter values (wind speeds)
    A_hat_grid : target amplitudes stepped over (the steps ``Delta`` of Figure 1)
    settings : CBCSettings
    delta : zero tolerance on ``|Xi|`` (units of the coordinate)
    max_iter : Illinois iterations per root at most
    progress : True to print, or a callable receiving a :class:`normalform.progress.ProgressEvent` per
        stage (``data``: ``stage``, ``message``)

    Returns
    -------
    tuple of CBCSweep, one per value
    """
    tic = time.perf_counter()
    reporter, events = progress_reporter(progress), iter(range(1 << 62))

    def report(d):
        report_progress(reporter, "cbc", next(events), None, f"[cbc] {d['stage']}: {d['message']}", **d)

    values = [float(v) for v in np.atleast_1d(values)]
    grid = np.asarray(A_hat_grid, dtype=float)
    if grid.ndim != 1 or grid.size < 2 or np.any(np.diff(grid) <= 0):
        raise OptionError("A_hat_grid must be an increasing sequence of at least two amplitudes.")
    V = np.repeat(values, grid.size)
    AH = np.tile(grid, len(values))
    meas = measure_xi(rig, V, AH, settings)
    report({"stage": "grid", "message": f"{V.size} steps of A_hat measured ({time.perf_counter() - tic:.1f} s)"})
    brackets = []  # [value index, lo, hi, xi_lo, xi_hi, x_lo, x_hi, side, iterations, kind, best]
    for iv in range(len(values)):
        sl = slice(iv * grid.size, (iv + 1) * grid.size)
        xi = meas.xi[sl]
        for k in range(grid.size - 1):
            if np.isfinite(xi[k]) and np.isfinite(xi[k + 1]) and xi[k] * xi[k + 1] < 0:
                kind = "unstable" if xi[k] > 0 else "stable"
                brackets.append(dict(iv=iv, lo=grid[k], hi=grid[k + 1], flo=xi[k], fhi=xi[k + 1],
                                     xlo=meas.x_end[:, sl][:, k], xhi=meas.x_end[:, sl][:, k + 1], side=0, it=0,
                                     rlo=xi[k], rhi=xi[k + 1], kind=kind, best=None, done=False, zero=np.nan))
            elif np.isfinite(xi[k]) and abs(xi[k]) < delta and k > 0 and xi[k - 1] * xi[k + 1] < 0:
                pass  # handled by the neighbouring brackets
    for it in range(max_iter):
        active = [b for b in brackets if not b["done"]]
        if not active:
            break
        newA, x0s, vals = [], [], []
        for b in active:
            fl, fh = b["flo"], b["fhi"]
            a = (b["lo"] * fh - b["hi"] * fl) / (fh - fl)
            newA.append(a)
            xs = b["xlo"] if abs(a - b["lo"]) < abs(a - b["hi"]) else b["xhi"]
            ref = b["lo"] if abs(a - b["lo"]) < abs(a - b["hi"]) else b["hi"]
            x0 = rig.linear(values[b["iv"]])[0]
            x0s.append(x0 + (xs - x0) * (a / ref))
            vals.append(values[b["iv"]])
        m = measure_xi(rig, vals, newA, settings, np.column_stack(x0s), seed=settings.seed + 1000 * (it + 1))
        for i, b in enumerate(active):
            b["it"] += 1
            f_new = m.xi[i]
            b["best"] = (m, i)
            if np.isfinite(f_new):
                a0, f0 = (b["hi"], b["rhi"]) if f_new * b["rhi"] < 0 else (b["lo"], b["rlo"])
                b["zero"] = newA[i] - f_new * (a0 - newA[i]) / (f0 - f_new) if f0 != f_new else newA[i]
            if not np.isfinite(f_new) or abs(f_new) < delta:
                b["done"] = True
                continue
            if f_new * b["fhi"] < 0:  # root in [new, hi]
                b["lo"], b["flo"], b["xlo"], b["rlo"] = newA[i], f_new, m.x_end[:, i], f_new
                if b["side"] == -1:
                    b["fhi"] *= 0.5  # Illinois
                b["side"] = -1
            else:
                b["hi"], b["fhi"], b["xhi"], b["rhi"] = newA[i], f_new, m.x_end[:, i], f_new
                if b["side"] == 1:
                    b["flo"] *= 0.5
                b["side"] = 1
        report({"stage": "refine", "message": f"iteration {it + 1}: {len(active)} brackets, "
                f"max |Xi| = {np.nanmax(np.abs(m.xi)):.3g} ({time.perf_counter() - tic:.1f} s)"})
    out = []
    for iv, v in enumerate(values):
        sl = slice(iv * grid.size, (iv + 1) * grid.size)
        pts = []
        for b in brackets:
            if b["iv"] != iv or b["best"] is None:
                continue
            m, i = b["best"]
            pts.append(NoninvasivePoint(value=v, A_hat=float(m.A_hat[i]), A=float(m.A[i]), xi=float(m.xi[i]),
                                        frequency=float(m.frequency[i]), amplitude_pp=float(m.amplitude_pp[i]),
                                        control_rms=float(m.control_rms[i]), relative_effort=float(m.relative_effort[i]),
                                        kind=b["kind"], iterations=b["it"], converged=bool(abs(m.xi[i]) < delta),
                                        state=m.x_end[:, i].copy(), A_hat_zero=float(b["zero"])))
        pts.sort(key=lambda p: p.A_hat)
        out.append(CBCSweep(value=v, grid_A_hat=grid.copy(), grid_A=meas.A[sl].copy(), grid_xi=meas.xi[sl].copy(),
                            grid_frequency=meas.frequency[sl].copy(), points=tuple(pts), delta=float(delta),
                            settings=settings, wall_time=time.perf_counter() - tic))
    return tuple(out)


@dataclass(frozen=True)
class ControlOffResult:
    """Figure 5: the response after the controller is switched off.

    Attributes
    ----------
    t, z, u : time series (coordinate and control)
    t_off : switch-off time
    envelope_t, envelope : per-cycle half peak-to-peak amplitude after switch-off
    growth_rate : fitted exponential rate of ``|envelope - A0|`` (1/s) while it is small
    final_amplitude : amplitude over the last cycles
    outcome : "stays" (final within ``tol`` of A0), "decays" or "grows"
    """

    t: np.ndarray = field(repr=False)
    z: np.ndarray = field(repr=False)
    u: np.ndarray = field(repr=False)
    t_off: float
    A0: float
    envelope_t: np.ndarray = field(repr=False)
    envelope: np.ndarray = field(repr=False)
    growth_rate: float
    final_amplitude: float
    outcome: str


def switch_off(rig: CBCRig, point: NoninvasivePoint, settings: CBCSettings, *, t_off: float = 3.0,
               duration: float = 30.0, tol: float = 0.05) -> ControlOffResult:
    """Start on a noninvasive point with the control on, switch it off at ``t_off`` (Fig. 5)."""
    sim = rig.simulate([point.value], [point.A_hat], point.state[:, None], duration, settings, control=t_off)
    t, z = sim.t, sim.z[:, 0]
    x0 = rig.linear(point.value)[0][rig.j]
    y = z - x0
    # per-cycle envelope from the local maxima of |y| between up-crossings of zero
    up = np.where((y[:-1] < 0) & (y[1:] >= 0))[0]
    et, ev = [], []
    for a, b in zip(up[:-1], up[1:]):
        et.append(t[(a + b) // 2])
        ev.append(0.5 * (y[a:b + 1].max() - y[a:b + 1].min()))
    et, ev = np.array(et), np.array(ev)
    A0 = point.amplitude_pp
    after = et > t_off + 0.5
    dev = np.abs(ev[after] - A0)
    small = dev < 0.3 * A0
    rate = float("nan")
    if small.sum() >= 4 and np.all(dev[small] > 0):
        rate = float(np.polyfit(et[after][small], np.log(dev[small]), 1)[0])
    final = float(ev[-3:].mean()) if ev.size >= 3 else float("nan")
    if abs(final - A0) <= tol * A0:
        outcome = "stays"
    else:
        outcome = "decays" if final < A0 else "grows"
    return ControlOffResult(t=t, z=z, u=sim.u[:, 0], t_off=float(t_off), A0=float(A0), envelope_t=et, envelope=ev,
                            growth_rate=rate, final_amplitude=final, outcome=outcome)
