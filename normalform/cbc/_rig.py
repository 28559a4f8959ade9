"""Simulated phase-locked control-based continuation (paper 001, Sec. 3(c), Sec. 4, Figure 1).

The "experiment" is any :class:`~normalform.model.System` with a PD controller on one
coordinate ``z_j`` (paper 001 (3.12)); the control ``u`` enters through the column ``b`` of
:func:`normalform.cbc.control_input_vector` (a force on a mechanical coordinate, or the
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
(:func:`normalform.model.system_kernels`), vectorised over the columns; no SymPy in loops.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import numpy as np
import sympy as sp

from .._frozen import FrozenResult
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

    The controller is the PD law of paper 001 (3.12) with the phase-locked target (3.29)
    (module docstring).

    Attributes
    ----------
    kp, kd : float
        PD gains (N/m and N s/m for ``input="force"``); default 0 and 60.
    dt : float
        Integration step = control period (s), default 2e-3.
    frequency_interval : float
        The response frequency (and mean) is re-estimated every this many s.
    settle : float
        Minimum waiting time after an ``A_hat`` step (s).
    window : float
        Measurement window (s); steady state when two consecutive windows give amplitudes
        within ``steady_tol`` (relative).
    steady_tol : float
        Relative tolerance of the steady-state test.
    max_wait : float
        Give up waiting after this long (the measurement is flagged not converged).
    noise : float
        Standard deviation of white measurement noise on ``z_j`` (units of ``z_j``).
    velocity_noise : float or None
        The same on ``z_j'`` (default ``noise * omega``).
    quantisation, velocity_quantisation : float
        Sensor resolution (0: none).
    force_limit : float
        Actuator saturation ``|u| <= force_limit`` (default: none).
    seed : int
        Random seed of the noise.

    Raises
    ------
    OptionError
        ``dt`` or ``window`` not positive, or ``frequency_interval < dt``.

    Examples
    --------
    >>> from normalform.cbc import CBCSettings
    >>> s = CBCSettings(kd=2.0, dt=0.02)
    >>> s.kp, s.kd, s.settle
    (0.0, 2.0, 6.0)
    >>> CBCSettings(dt=0.0)
    Traceback (most recent call last):
    ...
    normalform.errors.OptionError: dt, window must be > 0 and frequency_interval >= dt.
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


@dataclass(repr=False, frozen=True)
class Simulation(FrozenResult):
    """Time series of one batch run (columns = experiments).

    Attributes
    ----------
    t : ndarray (nt,)
        Time.
    z, z_meas, target, u : ndarray (nt, N)
        True and measured coordinate, target, control.
    omega : ndarray (nt, N)
        The controller's frequency estimate.
    feedback : ndarray (nt, N)
        ``K_p (z_j - m) + K_d z_j'`` from the measurements (``u = (A_hat/A_inst - 1) feedback``).
    x_end : ndarray (n, N)
        Final state.
    controller : object
        Final controller state (pass it to :meth:`CBCRig.simulate` to continue).
    wall_time : float
        Seconds the run took.

    Examples
    --------
    A forced oscillator whose cycles are exact circles: ``x'' + x = g(r^2) x'`` with
    ``g = mu + r^2 - r^4`` and ``r^2 = x^2 + x'^2`` has cycles ``r^2 = (1 +- sqrt(1 + 4 mu)) / 2``;
    at ``mu = -3/16`` an unstable one of amplitude 1/2 (and a stable one of amplitude 0.866),
    both of frequency 1 rad/s.

    >>> from normalform.cbc import CBCRig, CBCSettings, cbc_sweep, measure_xi, switch_off
    >>> from normalform.oracles import circular_oscillator
    >>> osc = circular_oscillator()  # x'' + x = (mu + r^2 - r^4) x', cycles r^2 = (1 +- sqrt(1 + 4 mu))/2
    >>> rig = CBCRig(osc, "x", parameter="mu")
    >>> settings = CBCSettings(kd=2.0, dt=0.02, settle=10.0, window=6.2832, frequency_interval=2.0)
    >>> sim = rig.simulate([-0.1875], [0.5], rig.mode_state(-0.1875, 0.5)[:, None], 1.0, settings)
    >>> sim.t.shape, sim.z.shape, sim.x_end.shape
    ((50,), (50, 1), (2, 1))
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

    The closed loop is ``z' = G(z, U) + b u`` with the PD law of paper 001 (3.12) and the
    phase-locked target (3.29) (module docstring).

    Parameters
    ----------
    system : System
        The model (e.g. the flutter rig).
    coordinate : str, default "h"
        Controlled and measured coordinate ``z_j``.
    velocity : str, optional
        Its derivative state (default: found from the model).
    input : {"force", "acceleration"}
        A force on a mechanical coordinate (default) or the acceleration of (3.12).
    parameter : str, optional
        The experiment's parameter (default: the model's Hopf parameter), e.g. ``U``.
    parameter_values : mapping, optional
        Other parameter values.

    Raises
    ------
    ModelError
        The input vector depends on the experiment parameter, or the coordinate is not
        controllable this way.

    See Also
    --------
    cbc_sweep : the Figure 1 scheme on the rig.

    Examples
    --------
    A forced oscillator whose cycles are exact circles: ``x'' + x = g(r^2) x'`` with
    ``g = mu + r^2 - r^4`` and ``r^2 = x^2 + x'^2`` has cycles ``r^2 = (1 +- sqrt(1 + 4 mu)) / 2``;
    at ``mu = -3/16`` an unstable one of amplitude 1/2 (and a stable one of amplitude 0.866),
    both of frequency 1 rad/s.

    >>> from normalform.cbc import CBCRig, CBCSettings, cbc_sweep, measure_xi, switch_off
    >>> from normalform.oracles import circular_oscillator
    >>> osc = circular_oscillator()  # x'' + x = (mu + r^2 - r^4) x', cycles r^2 = (1 +- sqrt(1 + 4 mu))/2
    >>> rig = CBCRig(osc, "x", parameter="mu")
    >>> settings = CBCSettings(kd=2.0, dt=0.02, settle=10.0, window=6.2832, frequency_interval=2.0)
    >>> rig
    CBCRig(circles, PD on x (force), parameter mu, b = [0. 1.])
    >>> x0, q, lam = rig.linear(-0.1875)  # lambda = mu/2 + i sqrt(1 - mu^2/4)
    >>> round(lam.real, 6), round(lam.imag, 6)
    (-0.09375, 0.995596)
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
        """Equilibrium, the least damped oscillatory mode shape (``z_j`` component 1) and its eigenvalue.

        Parameters
        ----------
        value : float
            Value of the experiment parameter.

        Returns
        -------
        tuple
            ``(x0, q, lambda)``: ndarray (n,), complex ndarray (n,), complex.

        Raises
        ------
        ModelError
            No oscillatory mode, or the mode does not move the coordinate.
        """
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
        """A state on the linear mode with ``z_j - x0_j = amplitude`` at phase 0.

        Parameters
        ----------
        value : float
            Value of the experiment parameter.
        amplitude : float
            Displacement of the coordinate from the equilibrium.

        Returns
        -------
        numpy.ndarray
            The state, shape (n,).
        """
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

        Pass ``controller`` (and ``t0``) from a previous :class:`Simulation` to continue.

        Parameters
        ----------
        values : array_like (N,)
            Parameter values.
        A_hat : array_like (N,) or float
            Target amplitudes.
        x0 : array_like (n, N)
            Initial states.
        duration : float
            Seconds to simulate.
        settings : CBCSettings
            Controller and sensor settings.
        controller : object, optional
            Controller state from a previous run.
        t0 : float, default 0
            Start time.
        control : bool or float, default True
            True, False, or a switch-off time (control on while ``t < control``).
        rng : numpy.random.Generator, optional
            Noise generator (default from ``settings.seed``).

        Returns
        -------
        Simulation
            The time series.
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


@dataclass(repr=False, frozen=True)
class XiMeasurement(FrozenResult):
    """Steady-state measurements of the control error ``Xi(A_hat) = A_hat - A`` (one per column).

    Attributes
    ----------
    values, A_hat, A : ndarray (N,)
        Parameter, target amplitude and measured first-harmonic amplitude.
    xi : ndarray (N,)
        ``A_hat - A``.
    frequency : ndarray (N,)
        Response frequency (rad/s, the controller's estimate).
    amplitude_pp : ndarray (N,)
        Half peak-to-peak of the true coordinate over the last window.
    control_rms : ndarray (N,)
        Rms control over the last window.
    relative_effort : ndarray (N,)
        ``rms(u) / rms(K_p (z_j - m) + K_d z_j')`` (0 when noninvasive).
    converged : ndarray (N,) of bool
        Steady-state test passed.
    waited : ndarray (N,)
        Seconds simulated.
    x_end : ndarray (n, N)
        Final states.
    last : Simulation or None
        The last window's time series (with ``keep_last=True``).

    Examples
    --------
    A forced oscillator whose cycles are exact circles: ``x'' + x = g(r^2) x'`` with
    ``g = mu + r^2 - r^4`` and ``r^2 = x^2 + x'^2`` has cycles ``r^2 = (1 +- sqrt(1 + 4 mu)) / 2``;
    at ``mu = -3/16`` an unstable one of amplitude 1/2 (and a stable one of amplitude 0.866),
    both of frequency 1 rad/s.

    >>> from normalform.cbc import CBCRig, CBCSettings, cbc_sweep, measure_xi, switch_off
    >>> from normalform.oracles import circular_oscillator
    >>> osc = circular_oscillator()  # x'' + x = (mu + r^2 - r^4) x', cycles r^2 = (1 +- sqrt(1 + 4 mu))/2
    >>> rig = CBCRig(osc, "x", parameter="mu")
    >>> settings = CBCSettings(kd=2.0, dt=0.02, settle=10.0, window=6.2832, frequency_interval=2.0)
    >>> m = measure_xi(rig, [-0.1875] * 3, [0.3, 0.5, 0.7], settings)
    >>> [round(float(a), 2) for a in m.A], [bool(x > 0) for x in m.xi], bool(m.converged.all())
    ([0.28, 0.5, 0.72], [True, True, False], True)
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
    """Set the targets, wait for steady state, measure ``Xi`` (one batch of experiments).

    One pass of the Figure 1 scheme of paper 001: each column holds ``A_hat`` until two
    consecutive windows agree, then ``Xi = A_hat - A`` with ``A`` the first-harmonic
    amplitude (least squares at the estimated frequency).

    Parameters
    ----------
    rig : CBCRig
        The experiment.
    values : array_like (N,)
        Parameter values.
    A_hat : array_like (N,) or float
        Target amplitudes.
    settings : CBCSettings
        Controller, measurement and waiting settings.
    x0 : array_like (n, N), optional
        Initial states (default: the linear mode at amplitude ``A_hat``).
    seed : int, optional
        Noise seed (default ``settings.seed``).
    keep_last : bool, default False
        Keep the last window's :class:`Simulation`.

    Returns
    -------
    XiMeasurement
        The steady-state measurements.

    Examples
    --------
    A forced oscillator whose cycles are exact circles: ``x'' + x = g(r^2) x'`` with
    ``g = mu + r^2 - r^4`` and ``r^2 = x^2 + x'^2`` has cycles ``r^2 = (1 +- sqrt(1 + 4 mu)) / 2``;
    at ``mu = -3/16`` an unstable one of amplitude 1/2 (and a stable one of amplitude 0.866),
    both of frequency 1 rad/s.
    ``Xi`` is positive below the unstable cycle's amplitude and negative above it:

    >>> from normalform.cbc import CBCRig, CBCSettings, cbc_sweep, measure_xi, switch_off
    >>> from normalform.oracles import circular_oscillator
    >>> osc = circular_oscillator()  # x'' + x = (mu + r^2 - r^4) x', cycles r^2 = (1 +- sqrt(1 + 4 mu))/2
    >>> rig = CBCRig(osc, "x", parameter="mu")
    >>> settings = CBCSettings(kd=2.0, dt=0.02, settle=10.0, window=6.2832, frequency_interval=2.0)
    >>> m = measure_xi(rig, [-0.1875] * 3, [0.3, 0.5, 0.7], settings)
    >>> [round(float(a), 2) for a in m.A]
    [0.28, 0.5, 0.72]
    """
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


@dataclass(repr=False, frozen=True)
class NoninvasivePoint(FrozenResult):
    """A zero of ``Xi`` found by the Figure 1 scheme: a noninvasive LCO.

    Attributes
    ----------
    value : float
        Parameter value (e.g. the wind speed).
    A_hat, A, xi : float
        Target amplitude, response amplitude, final control error.
    frequency : float
        Response frequency, rad/s (:attr:`frequency_hz` in Hz).
    amplitude_pp : float
        Half peak-to-peak of the true coordinate.
    control_rms, relative_effort : float
        Control effort at the point (should be ~0).
    kind : {"unstable", "stable"}
        "unstable" (Xi decreasing through 0: open-loop unstable LCO) or "stable".
    iterations : int
        Root-finder evaluations after bracketing.
    converged : bool
        ``|Xi| < delta``.
    state : ndarray (n,)
        Final state (a point on the LCO).
    A_hat_zero : float
        The zero of Xi by linear interpolation between the last point and the bracket end
        of opposite sign (unmodified Xi values); the LCO amplitude estimate, less sensitive
        to ``delta`` where ``Xi`` is flat (close to the Hopf point).

    Examples
    --------
    A forced oscillator whose cycles are exact circles: ``x'' + x = g(r^2) x'`` with
    ``g = mu + r^2 - r^4`` and ``r^2 = x^2 + x'^2`` has cycles ``r^2 = (1 +- sqrt(1 + 4 mu)) / 2``;
    at ``mu = -3/16`` an unstable one of amplitude 1/2 (and a stable one of amplitude 0.866),
    both of frequency 1 rad/s.

    >>> from normalform.cbc import CBCRig, CBCSettings, cbc_sweep, measure_xi, switch_off
    >>> from normalform.oracles import circular_oscillator
    >>> osc = circular_oscillator()  # x'' + x = (mu + r^2 - r^4) x', cycles r^2 = (1 +- sqrt(1 + 4 mu))/2
    >>> rig = CBCRig(osc, "x", parameter="mu")
    >>> settings = CBCSettings(kd=2.0, dt=0.02, settle=10.0, window=6.2832, frequency_interval=2.0)
    >>> sweep, = cbc_sweep(rig, [-0.1875], [0.4, 0.6], settings, delta=1e-4)
    >>> point = sweep.point("unstable")
    >>> point.kind, round(point.A, 3), round(point.frequency, 3), point.relative_effort < 1e-3
    ('unstable', 0.5, 1.0, True)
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
        """The response frequency in Hz."""
        return self.frequency / (2 * np.pi)


@dataclass(frozen=True)
class CBCSweep(FrozenResult):
    """Result of the Figure 1 scheme at one parameter value.

    Attributes
    ----------
    value : float
        The parameter value.
    grid_A_hat, grid_A, grid_xi, grid_frequency : ndarray
        The ``A_hat`` steps and their measured amplitude, ``Xi`` and frequency.
    points : tuple of NoninvasivePoint
        The zeros of ``Xi`` (increasing ``A_hat``).
    delta : float
        Zero tolerance.
    settings : CBCSettings
        The settings used.
    wall_time : float
        Seconds the sweep took.

    Examples
    --------
    A forced oscillator whose cycles are exact circles: ``x'' + x = g(r^2) x'`` with
    ``g = mu + r^2 - r^4`` and ``r^2 = x^2 + x'^2`` has cycles ``r^2 = (1 +- sqrt(1 + 4 mu)) / 2``;
    at ``mu = -3/16`` an unstable one of amplitude 1/2 (and a stable one of amplitude 0.866),
    both of frequency 1 rad/s.

    >>> from normalform.cbc import CBCRig, CBCSettings, cbc_sweep, measure_xi, switch_off
    >>> from normalform.oracles import circular_oscillator
    >>> osc = circular_oscillator()  # x'' + x = (mu + r^2 - r^4) x', cycles r^2 = (1 +- sqrt(1 + 4 mu))/2
    >>> rig = CBCRig(osc, "x", parameter="mu")
    >>> settings = CBCSettings(kd=2.0, dt=0.02, settle=10.0, window=6.2832, frequency_interval=2.0)
    >>> sweep, = cbc_sweep(rig, [-0.1875], [0.4, 0.6], settings, delta=1e-4)
    >>> point = sweep.point("unstable")
    >>> len(sweep.points), point.kind, round(point.A, 3)
    (1, 'unstable', 0.5)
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
        """The first noninvasive point of a kind.

        Parameters
        ----------
        kind : {"unstable", "stable"}
            Which kind.

        Returns
        -------
        NoninvasivePoint
            The point of lowest ``A_hat``.

        Raises
        ------
        ConvergenceError
            There is none (widen the ``A_hat`` grid).
        """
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

    Paper 001, Sec. 3(c) and Figure 1: step ``A_hat`` over the grid, measure
    ``Xi(A_hat) = A_hat - A`` at steady state, and refine every sign change by the Illinois
    iteration until ``|Xi| < delta``: a zero of ``Xi`` is a noninvasive (open-loop) LCO.

    Parameters
    ----------
    rig : CBCRig
        The experiment.
    values : sequence of float
        Parameter values (e.g. wind speeds).
    A_hat_grid : sequence of float
        Target amplitudes stepped over (the steps ``Delta`` of Figure 1), increasing.
    settings : CBCSettings
        Controller, measurement and waiting settings.
    delta : float
        Zero tolerance on ``|Xi|`` (units of the coordinate).
    max_iter : int, default 12
        Illinois iterations per root at most.
    progress : bool or callable, default False
        True to print, or a callable receiving a
        :class:`normalform.progress.ProgressEvent` per stage (``data``: ``stage``, ``message``).

    Returns
    -------
    tuple of CBCSweep
        One per value.

    Raises
    ------
    OptionError
        The grid is not increasing or has fewer than two points.

    Examples
    --------
    A forced oscillator whose cycles are exact circles: ``x'' + x = g(r^2) x'`` with
    ``g = mu + r^2 - r^4`` and ``r^2 = x^2 + x'^2`` has cycles ``r^2 = (1 +- sqrt(1 + 4 mu)) / 2``;
    at ``mu = -3/16`` an unstable one of amplitude 1/2 (and a stable one of amplitude 0.866),
    both of frequency 1 rad/s.

    >>> from normalform.cbc import CBCRig, CBCSettings, cbc_sweep, measure_xi, switch_off
    >>> from normalform.oracles import circular_oscillator
    >>> osc = circular_oscillator()  # x'' + x = (mu + r^2 - r^4) x', cycles r^2 = (1 +- sqrt(1 + 4 mu))/2
    >>> rig = CBCRig(osc, "x", parameter="mu")
    >>> settings = CBCSettings(kd=2.0, dt=0.02, settle=10.0, window=6.2832, frequency_interval=2.0)
    >>> sweep, = cbc_sweep(rig, [-0.1875], [0.4, 0.6], settings, delta=1e-4)
    >>> [(p.kind, round(p.A, 3), round(p.frequency, 3)) for p in sweep.points]
    [('unstable', 0.5, 1.0)]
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


@dataclass(repr=False, frozen=True)
class ControlOffResult(FrozenResult):
    """Figure 5: the response after the controller is switched off.

    Attributes
    ----------
    t, z, u : ndarray
        Time series (coordinate and control).
    t_off : float
        Switch-off time.
    A0 : float
        Amplitude of the noninvasive point started from.
    envelope_t, envelope : ndarray
        Per-cycle half peak-to-peak amplitude after switch-off.
    growth_rate : float
        Fitted exponential rate of ``|envelope - A0|`` (1/s) while it is small.
    final_amplitude : float
        Amplitude over the last cycles.
    outcome : {"stays", "decays", "grows"}
        "stays" when the final amplitude is within ``tol`` of A0.

    Examples
    --------
    A forced oscillator whose cycles are exact circles: ``x'' + x = g(r^2) x'`` with
    ``g = mu + r^2 - r^4`` and ``r^2 = x^2 + x'^2`` has cycles ``r^2 = (1 +- sqrt(1 + 4 mu)) / 2``;
    at ``mu = -3/16`` an unstable one of amplitude 1/2 (and a stable one of amplitude 0.866),
    both of frequency 1 rad/s.
    Averaging gives ``(r^2)' = r^2 g(r^2)``: the unstable cycle repels at the rate
    ``r^2 g'(r^2) = 1/8``, towards the stable equilibrium inside it:

    >>> from normalform.cbc import CBCRig, CBCSettings, cbc_sweep, measure_xi, switch_off
    >>> from normalform.oracles import circular_oscillator
    >>> osc = circular_oscillator()  # x'' + x = (mu + r^2 - r^4) x', cycles r^2 = (1 +- sqrt(1 + 4 mu))/2
    >>> rig = CBCRig(osc, "x", parameter="mu")
    >>> settings = CBCSettings(kd=2.0, dt=0.02, settle=10.0, window=6.2832, frequency_interval=2.0)
    >>> sweep, = cbc_sweep(rig, [-0.1875], [0.4, 0.6], settings, delta=1e-4)
    >>> point = sweep.point("unstable")
    >>> off = switch_off(rig, point, settings, duration=40.0)
    >>> off.outcome, abs(off.growth_rate - 0.125) < 0.01
    ('decays', True)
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
    """Start on a noninvasive point with the control on, switch it off at ``t_off`` (Fig. 5).

    Paper 001, Sec. 4 and Figure 5: an open-loop unstable LCO drifts away once the control
    is off; a stable one stays.

    Parameters
    ----------
    rig : CBCRig
        The experiment.
    point : NoninvasivePoint
        Where to start.
    settings : CBCSettings
        Controller settings.
    t_off : float, default 3.0
        Switch-off time (s).
    duration : float, default 30.0
        Total simulated time (s).
    tol : float, default 0.05
        Relative amplitude change that still counts as "stays".

    Returns
    -------
    ControlOffResult
        Time series, envelope, growth rate and outcome.

    Examples
    --------
    A forced oscillator whose cycles are exact circles: ``x'' + x = g(r^2) x'`` with
    ``g = mu + r^2 - r^4`` and ``r^2 = x^2 + x'^2`` has cycles ``r^2 = (1 +- sqrt(1 + 4 mu)) / 2``;
    at ``mu = -3/16`` an unstable one of amplitude 1/2 (and a stable one of amplitude 0.866),
    both of frequency 1 rad/s.

    >>> from normalform.cbc import CBCRig, CBCSettings, cbc_sweep, measure_xi, switch_off
    >>> from normalform.oracles import circular_oscillator
    >>> osc = circular_oscillator()  # x'' + x = (mu + r^2 - r^4) x', cycles r^2 = (1 +- sqrt(1 + 4 mu))/2
    >>> rig = CBCRig(osc, "x", parameter="mu")
    >>> settings = CBCSettings(kd=2.0, dt=0.02, settle=10.0, window=6.2832, frequency_interval=2.0)
    >>> sweep, = cbc_sweep(rig, [-0.1875], [0.4, 0.6], settings, delta=1e-4)
    >>> point = sweep.point("unstable")
    >>> switch_off(rig, point, settings, duration=40.0).outcome
    'decays'
    """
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
