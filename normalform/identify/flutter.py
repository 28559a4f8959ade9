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
from typing import Any

import numpy as np
import scipy.stats as sst

from .._frozen import FrozenResult
from ..errors import DataError, HopfNotFoundError, ModelError
from .data import LCOMeasurements
from ..equilibria._search import hopf_point

__all__ = ["FlutterEstimate", "flutter_from_lcos", "find_hopf"]


def find_hopf(model, parameter: str | None = None, bracket=None, *, widen: float = 2.0, max_widen: int = 6,
              parameter_values=None, progress=None):
    """The model's first Hopf point (its flutter speed), wherever it lies.

    With ``bracket`` given, only that interval is scanned (:func:`normalform.hopf_point`).
    Otherwise the model's ``[hopf]`` bracket ``(lo, hi)`` is tried and, while no Hopf point is
    found, widened to ``(lo / widen, hi * widen)`` up to ``max_widen`` times (for the rig's
    ``(5, 25)`` m/s: ``(2.5, 50)``, ..., ``(0.08, 1600)``), so an identified model whose flutter
    speed moved out of the original bracket is still found.

    Raises
    ------
    HopfNotFoundError
        No Hopf point in the widest bracket (the message lists the brackets tried).

    Examples
    --------
    >>> from normalform import load_model
    >>> rig = load_model("models/flutter_rig.py").with_defaults(k_a=70.343)
    >>> round(find_hopf(rig).value, 2)   # outside the model's (5, 25) m/s
    26.17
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
    for k in range(max_widen + 1):
        try:
            return hopf_point(model, parameter, (lo, hi), parameter_values=parameter_values)
        except HopfNotFoundError:
            tried.append((lo, hi))
            if progress:
                progress({"stage": "hopf", "message": f"no Hopf point in [{lo:g}, {hi:g}]; widening"})
            lo = lo / widen if lo > 0 else lo * widen - (hi - lo)
            hi = hi * widen if hi > 0 else hi / widen + (hi - lo)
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
    """Flutter speed/frequency from LCO measurements.

    Attributes
    ----------
    speed, speed_std : U_f (m/s) where the fitted ``A^2`` line crosses zero
    frequency_hz, frequency_std_hz : the fitted frequency line at ``U_f``
    amp2_coef, amp2_cov : ``(a, b)`` of ``A^2 = a + b U`` and covariance
    freq_coef, freq_cov : ``(c, d)`` of ``f = c + d U``
    amp2_residual, freq_residual : residuals; dof : M - 2
    measurements : LCOMeasurements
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
        """Student-t interval (``M - 2`` dof) for ``"speed"`` or ``"frequency"`` (Hz)."""
        tq = float(sst.t.ppf(0.5 + level / 2, self.dof))
        v, s = (self.speed, self.speed_std) if what == "speed" else (self.frequency_hz, self.frequency_std_hz)
        return (v - tq * s, v + tq * s)

    @property
    def omega(self) -> float:
        return 2 * math.pi * self.frequency_hz

    def compare(self, speed: float, speed_std: float = 0.0, frequency_hz: float | None = None,
                frequency_std_hz: float = 0.0) -> dict:
        """Differences from a model's Hopf point and the z-scores (combined standard deviations)."""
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
        """Fig. 8: squared amplitude and frequency against U with the fitted lines (a new figure)."""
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
    """Flutter speed and frequency from LCO amplitudes and frequencies (Fig. 8).

    Raises
    ------
    DataError
        Fewer than 3 LCOs (no residual degree of freedom), all at one wind speed, or a fitted
        ``A^2`` line that does not cross zero (slope zero).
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
