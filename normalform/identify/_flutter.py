"""Flutter speed and frequency from measured LCOs (paper 001, Fig. 8).

Near a Hopf point the squared LCO amplitude and the frequency are linear in the parameter
(Assumption 3.1, truncation at third order): ``A^2 = a + b U`` vanishes at the flutter speed
``U_f = -a / b``, and ``f = c + d U`` gives the flutter frequency ``f(U_f)``.  Both are fitted
by ordinary least squares; uncertainties by the delta method with ``s^2 = RSS / (M - 2)``
(and Student-t intervals with ``M - 2`` degrees of freedom).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.stats as sst

from .._frozen import FrozenResult
from ..errors import DataError, HopfNotFoundError, ModelError
from ._data import LCOMeasurements
from ..equilibria._search import hopf_point
from ._progress import TaskReporter
from ..progress import Progress

__all__ = ["FlutterEstimate", "flutter_from_lcos", "find_hopf"]


def find_hopf(model, parameter: str | None = None, bracket=None, *, widen: float = 2.0, max_widen: int = 6,
              parameter_values=None, progress: Progress = False):
    """The model's first Hopf point (its flutter speed), wherever it lies.

    With ``bracket`` given, only that interval is scanned (:func:`normalform.hopf_point`).
    Otherwise the model's ``[hopf]`` bracket ``(lo, hi)`` is tried and, while no Hopf point is
    found, widened to ``(lo / widen, hi * widen)`` up to ``max_widen`` times (for the rig's
    ``(5, 25)`` m/s: ``(2.5, 50)``, ..., ``(0.08, 1600)``), so an identified model whose flutter
    speed moved out of the original bracket is still found.

    Parameters
    ----------
    model : System
        The model (with a ``hopf`` specification unless ``bracket`` is given).
    parameter : str, optional
        The bifurcation parameter (default the model's).
    bracket : sequence of two floats, optional
        Interval scanned, without widening.
    widen : float, default 2.0
        Factor by which the bracket is widened at each try.
    max_widen : int, default 6
        Number of widenings.
    parameter_values : mapping of str to float, optional
        Values of the other parameters (default the model's defaults).
    progress : bool or callable, default False
        True prints a line each time the bracket is widened; a callable receives a
        :class:`~normalform.progress.ProgressEvent` then (task ``"find_hopf"``, ``done``
        brackets tried of ``total``, ``data``: ``bracket``; a last event ``"found"`` with
        ``value`` ends the task).

    Returns
    -------
    HopfPoint
        The first Hopf point found.

    Raises
    ------
    HopfNotFoundError
        No Hopf point in the widest bracket (the message lists the brackets tried).
    ModelError
        The model has no bracket and ``bracket`` is not given.

    Examples
    --------
    >>> from normalform.oracles import typical_section
    >>> rig = typical_section()  # a two-dof typical section, quasi-steady aero: a stand-in for the rig
    >>> from normalform.identify._flutter import find_hopf  # internal: FreeDecayFit.hopf() calls it
    >>> round(find_hopf(rig).value, 4)
    12.3867
    >>> round(find_hopf(rig.with_defaults(k_a=150.0)).value, 2)  # outside the model's (5, 25) m/s
    30.43
    """
    if bracket is not None:
        return hopf_point(model, parameter, tuple(float(b) for b in bracket), parameter_values=parameter_values)
    spec = model.hopf
    if spec is None or spec.bracket is None:
        if spec is not None and spec.guess is not None:
            return hopf_point(model, parameter, parameter_values=parameter_values)
        raise ModelError(f"{model.name!r} has no [hopf] bracket: give a bracket (--bracket LO HI).")
    lo, hi = spec.bracket
    tried = []
    report = TaskReporter(progress, "find_hopf", max_widen + 1)
    for k in range(max_widen + 1):
        try:
            hp = hopf_point(model, parameter, (lo, hi), parameter_values=parameter_values)
        except HopfNotFoundError:
            tried.append((lo, hi))
            report("widen", f"no Hopf point in [{lo:g}, {hi:g}]; widening", bracket=(lo, hi))
            lo = lo / widen if lo > 0 else lo * widen - (hi - lo)
            hi = hi * widen if hi > 0 else hi / widen + (hi - lo)
            continue
        if tried:
            report("found", f"Hopf point at {hp.parameter} = {hp.value:.6g} in [{lo:g}, {hi:g}]", done=report.total,
                   bracket=(lo, hi), value=float(hp.value))
        return hp
    raise HopfNotFoundError(f"no Hopf point of {model.name!r} in the brackets {tried}; the identified model may not "
                            f"flutter at all: check the identified parameters, or give --bracket LO HI.")


def _ols(x, y):
    X = np.column_stack([np.ones_like(x), x])
    coef, *_ = np.linalg.lstsq(X, y, rcond=None)
    r = y - X @ coef
    dof = x.size - 2
    s2 = float(r @ r / dof)
    cov = s2 * np.linalg.inv(X.T @ X)
    return coef, cov, r, s2


@dataclass(frozen=True)
class FlutterEstimate(FrozenResult):
    """Flutter speed and frequency from LCO measurements (paper 001, Fig. 8).

    Near the Hopf point ``A^2 = a + b U`` (truncation at third order, Assumption 3.1 of paper
    001) vanishes at ``U_f = -a / b``; ``f = c + d U`` gives ``f(U_f)``.  Built by
    :func:`flutter_from_lcos`.

    Parameters
    ----------
    speed, speed_std : float
        ``U_f`` (m/s) where the fitted ``A^2`` line crosses zero, and its standard deviation
        (delta method).
    frequency_hz, frequency_std_hz : float
        The fitted frequency line at ``U_f`` (Hz); NaN without frequencies.
    amp2_coef, amp2_cov : ndarray
        ``(a, b)`` of ``A^2 = a + b U`` and their covariance.
    freq_coef, freq_cov : ndarray or None
        ``(c, d)`` of ``f = c + d U`` and their covariance.
    amp2_residual, freq_residual : ndarray or None
        Regression residuals.
    dof : int
        ``M - 2``.
    measurements : LCOMeasurements
        The data.

    Examples
    --------
    >>> from normalform import datasets
    >>> from normalform.identify import flutter_from_lcos
    >>> est = flutter_from_lcos(datasets.flutter_rig_lcos())
    >>> round(est.speed, 2), round(est.omega, 2)
    (17.89, 15.83)
    >>> lo, hi = est.interval("speed")
    >>> round(lo, 2), round(hi, 2)
    (16.29, 19.5)
    """

    speed: float
    speed_std: float
    frequency_hz: float
    frequency_std_hz: float
    amp2_coef: np.ndarray = field(repr=False)
    amp2_cov: np.ndarray = field(repr=False)
    freq_coef: np.ndarray | None = field(repr=False)
    freq_cov: np.ndarray | None = field(repr=False)
    amp2_residual: np.ndarray = field(repr=False)
    freq_residual: np.ndarray | None = field(repr=False)
    dof: int = field(repr=False)
    measurements: LCOMeasurements = field(repr=False)

    def interval(self, what: str = "speed", level: float = 0.95) -> tuple[float, float]:
        """Student-t interval (``M - 2`` dof) for ``"speed"`` or ``"frequency"`` (Hz).

        Parameters
        ----------
        what : {"speed", "frequency"}, default "speed"
            Which quantity.
        level : float, default 0.95
            Confidence level.

        Returns
        -------
        tuple of float
            ``(low, high)``.
        """
        tq = float(sst.t.ppf(0.5 + level / 2, self.dof))
        v, s = (self.speed, self.speed_std) if what == "speed" else (self.frequency_hz, self.frequency_std_hz)
        return (v - tq * s, v + tq * s)

    @property
    def omega(self) -> float:
        """Flutter frequency in rad/s.

        Returns
        -------
        float
            ``2 pi frequency_hz``.
        """
        return 2 * math.pi * self.frequency_hz

    def compare(self, speed: float, speed_std: float = 0.0, frequency_hz: float | None = None,
                frequency_std_hz: float = 0.0) -> dict:
        """Compare with a model's Hopf point: differences and z-scores (combined standard deviations).

        Parameters
        ----------
        speed : float
            The model's flutter speed (m/s).
        speed_std : float, default 0.0
            Its standard deviation.
        frequency_hz : float, optional
            The model's flutter frequency (Hz).
        frequency_std_hz : float, default 0.0
            Its standard deviation.

        Returns
        -------
        dict
            ``speed_difference``, ``speed_z`` and, with a frequency, ``frequency_difference_hz``,
            ``frequency_z``.
        """
        out = {"speed_difference": speed - self.speed,
               "speed_z": (speed - self.speed) / math.hypot(speed_std, self.speed_std)}
        if frequency_hz is not None and np.isfinite(self.frequency_hz):
            d = frequency_hz - self.frequency_hz
            out.update(frequency_difference_hz=d, frequency_z=d / math.hypot(frequency_std_hz, self.frequency_std_hz))
        return out

    def __repr__(self) -> str:
        return (f"FlutterEstimate(U_f = {self.speed:.4f} +- {self.speed_std:.4f} m/s, "
                f"f_f = {self.frequency_hz:.4f} +- {self.frequency_std_hz:.4f} Hz; {self.measurements.n} LCOs, "
                f"{self.measurements.column}, {self.measurements.frequency_column})")

    def plot(self, fig=None):
        """Fig. 8 of paper 001: squared amplitude and frequency against U with the fitted lines.

        Parameters
        ----------
        fig : matplotlib.figure.Figure, optional
            Figure to draw in (default a new one).

        Returns
        -------
        matplotlib.figure.Figure
            The figure (not shown).
        """
        import matplotlib.pyplot as plt

        m = self.measurements
        fig = fig or plt.figure(figsize=(9, 3.4))
        ax1, ax2 = fig.subplots(1, 2)
        U = np.linspace(min(m.wind_speed.min(), self.speed) - 0.3, max(m.wind_speed.max(), self.speed) + 0.3, 50)
        ax1.plot(m.wind_speed, m.amplitude**2 * 1e6, "ko", mfc="none", label="measured (unstable LCO)")
        ax1.plot(U, (self.amp2_coef[0] + self.amp2_coef[1] * U) * 1e6, "k-", label="linear regression")
        ax1.axvline(self.speed, color="C0", ls=":", label=f"$U_f$ = {self.speed:.2f} $\\pm$ {self.speed_std:.2f}")
        ax1.set_xlabel("U (m/s)")
        ax1.set_ylabel("heave amplitude$^2$ (mm$^2$)")
        ax1.legend(fontsize=7)
        if m.frequency is not None:
            ax2.plot(m.wind_speed, m.frequency, "ko", mfc="none", label="measured")
            ax2.plot(U, self.freq_coef[0] + self.freq_coef[1] * U, "k-", label="linear regression")
            ax2.plot([self.speed], [self.frequency_hz], "C0s", label=f"$f_0$ = {self.frequency_hz:.3f} Hz")
            ax2.set_xlabel("U (m/s)")
            ax2.set_ylabel("frequency (Hz)")
            ax2.legend(fontsize=7)
        fig.tight_layout()
        return fig


def flutter_from_lcos(meas: LCOMeasurements) -> FlutterEstimate:
    """Flutter speed and frequency from LCO amplitudes and frequencies (paper 001, Fig. 8).

    Ordinary least squares of ``A^2 = a + b U`` (zero at ``U_f = -a / b``) and of
    ``f = c + d U``; uncertainties by the delta method with ``s^2 = RSS / (M - 2)``.

    Parameters
    ----------
    meas : LCOMeasurements
        Unstable LCOs near the Hopf point (amplitudes, optionally frequencies).

    Returns
    -------
    FlutterEstimate
        Speed, frequency, their uncertainty and the regressions.

    Raises
    ------
    DataError
        Fewer than 3 LCOs (no residual degree of freedom), all at one wind speed, or a fitted
        ``A^2`` line that does not cross zero (slope zero).

    See Also
    --------
    FreeDecayFit.hopf : the flutter speed of the model identified from a free decay.

    Examples
    --------
    >>> from normalform import datasets
    >>> from normalform.identify import flutter_from_lcos
    >>> est = flutter_from_lcos(datasets.flutter_rig_lcos())
    >>> est
    FlutterEstimate(U_f = 17.8923 +- 0.5046 m/s, f_f = 2.5198 +- 0.0140 Hz; 5 LCOs, heave_amp_cbc_m, frequency_cbc_hz)
    >>> abs(est.compare(17.96)["speed_z"]) < 1  # agrees with the paper's model, U_f = 17.96 m/s
    True
    """
    U, A = meas.wind_speed, meas.amplitude
    if U.size < 3:
        raise DataError(f"flutter speed from LCOs needs at least 3 LCO points, got {U.size}.")
    if np.ptp(U) == 0:
        raise DataError("all LCOs are at the same wind speed; the regression needs several speeds.")
    coef, cov, r, _ = _ols(U, A**2)
    a, b = coef
    if b == 0:
        raise DataError("the squared amplitude does not change with U: no flutter speed.")
    Uf = -a / b
    g = np.array([-1 / b, a / b**2])
    Uf_std = float(math.sqrt(g @ cov @ g))
    fc = fcov = fr = None
    f, f_std = math.nan, math.nan
    if meas.frequency is not None:
        fc, fcov, fr, _ = _ols(U, meas.frequency)
        f = float(fc[0] + fc[1] * Uf)
        gf = np.array([1.0, Uf])
        f_std = float(math.sqrt(gf @ fcov @ gf + (fc[1] * Uf_std) ** 2))
    return FlutterEstimate(speed=float(Uf), speed_std=Uf_std, frequency_hz=f, frequency_std_hz=f_std, amp2_coef=coef,
                           amp2_cov=cov, freq_coef=fc, freq_cov=fcov, amp2_residual=r, freq_residual=fr,
                           dof=U.size - 2, measurements=meas)
