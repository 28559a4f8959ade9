"""Flutter-speed calibration of an identified linear model against CBC (paper 001, Fig. 8 and Section 5).

The free decay is measured at zero wind: it identifies the structure, not the aerodynamics.
The unstable LCOs measured by CBC fix the flutter speed ``U_cbc`` independently (the zero of
the regression line of the squared amplitudes, :func:`~normalform.identify.flutter_from_lcos`).
A *calibration* is a one-parameter correction that makes the model's flutter speed equal to
``U_cbc``:

* ``"wind-speed"`` -- the authors' normalisation: measured wind speeds are mapped to model
  speeds by ``U_model = s U``, ``s = U_f,model / U_cbc`` (in a written model file: ``U`` replaced
  by ``U_scale * U``);
* ``"aero-factor"`` -- one aerodynamic correction factor identified: every aerodynamic force
  scales with the air density, so ``rho -> kappa rho``.  :func:`calibrate_flutter` solves
  ``U_f(kappa) = U_cbc`` by the secant method on refined Hopf points (the model keeps the
  measured speeds); the pipeline then identifies ``kappa`` *with* the nonlinear coefficients
  from the LCO amplitudes themselves, the free-decay flutter speed a prior
  (:func:`joint_calibration`): the amplitudes carry the flutter speed through the full model,
  free of the Fig. 8 line's truncation bias (on the rig's own model-1 branch the line falls
  0.8 % short; on the simulated second configuration it overshoots by 0.4 %);
* ``"none"`` -- the model as identified (measured LCOs above its flutter speed then raise
  :class:`~normalform.errors.FlutterSpeedMismatchError`).

``"auto"`` applies the aero factor only when the two flutter speeds differ significantly
(``|z| >= 2`` combined standard deviations) or an LCO lies above the model's flutter speed, and
keeps the model otherwise: the Fig. 8 line is itself biased by the curvature of ``A^2(U)`` away
from the Hopf point (about -0.8 % on the rig's own model-1 branch).  On the rig's model-1 data
the default (the aero factor) is what reproduces the measured fold: the free-decay model's
17.73 m/s (against CBC's 17.89) puts the fold at 14.1 m/s, the calibrated one at 14.7.

Uncertainty (delta method): the factor ``c`` depends on ``U_cbc`` and on the identified linear
parameters ``theta`` (through ``U_f,model``), independent sources, so
``var c = (dc/dU_cbc)^2 var U_cbc + grad_theta c . Sigma_theta . grad_theta c`` with
``dc/dtheta = -(dU_f/dtheta) / (dU_f/dc)`` (finite differences of refined Hopf points); that is
the factor's reported standard deviation and its covariance in an identified model file.  What
the predicted branch carries on is the calibrated *flutter speed's* uncertainty: CBC's
``sd(U_cbc)`` (the linear parameters' part of ``var c`` only compensates their effect on the
flutter speed), or for ``"none"`` the linear model's own ``sd(U_f)``, moved through the same
factor (:attr:`Calibration.propagation_std`, :func:`~normalform.identify.predict_lco_branch`).

:func:`calibrate_flutter` also compares the methods (:attr:`Calibration.comparison`): the factor,
the calibrated model's flutter frequency against the CBC one, and the rms of the order-3 normal
form fit of the LCO amplitudes under each.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import numpy as np

from .._frozen import FrozenResult
from .. import config as _config
from ..errors import ConvergenceError, FlutterSpeedMismatchError, NormalFormError, ParameterError
from ..equilibria._hopf_point import refine_hopf
from ._flutter import find_hopf
from ..model._system import System

__all__ = ["Calibration", "calibrate_flutter", "joint_calibration", "CALIBRATIONS"]

CALIBRATIONS = ("aero-factor", "wind-speed", "none")  # and "auto", which picks one of the first and the last


@dataclass(frozen=True)
class Calibration(FrozenResult):
    """A flutter-speed calibration: the identified model's flutter speed made equal to CBC's.

    Paper 001 (Fig. 8, Section 5) identifies the structure from a zero-wind free decay and
    measures the flutter speed by CBC; a calibration is the one-parameter correction that makes
    them agree (``"aero-factor"``: ``rho -> kappa rho``; ``"wind-speed"``: ``U_model = s U``;
    ``"none"``), with its delta-method uncertainty.  Built by :func:`calibrate_flutter`.

    Parameters
    ----------
    method : str
        ``"aero-factor"``, ``"wind-speed"`` or ``"none"``.
    parameter : str or None
        The corrected quantity (``"rho"``, ``"U_scale"`` or ``None``).
    factor, std : float
        The correction factor (``kappa`` or ``s``; 1 for none) and its standard deviation.
    base_value : float
        The uncorrected value of ``parameter`` (``rho``; 1 for ``U_scale``).
    model : System
        The calibrated model (``rho`` set for the aero factor; unchanged otherwise).
    scale : float
        Model speed per measured speed (``s`` for wind-speed, else 1).
    hopf : HopfPoint
        The calibrated model's Hopf point (model speed units).
    flutter_cbc : FlutterEstimate
        The flutter speed from the LCOs.
    linear_speed, linear_std : float
        The identified linear model's flutter speed and its standard deviation.
    gradient : mapping
        ``{"theta": dc/dtheta (by linear_names), "cbc": dc/dU_cbc}``.
    linear_names : tuple of str
        The identified linear parameters.
    comparison : tuple of dict
        One per method (factor, flutter frequency, order-3 rms).
    flutter_sources : mapping
        ``{"theta": ..., "cbc": ...}``: the calibrated flutter speed's sensitivity to the linear
        parameters and to ``U_cbc`` (what :attr:`flutter_std` is made of).
    dfactor_dflutter : float
        ``dc/dU_f``: how the factor moves the calibrated flutter speed.
    perturbed : str, default "rho"
        The parameter the factor scales when the uncertainty is propagated.
    decision : str
        Why this method was chosen (``"auto"``).
    linear_covariance : ndarray, optional
        Covariance of the identified linear parameters.
    linear_gradient : ndarray, optional
        ``dU_f,model/dtheta``.
    joint_std : float, optional
        Standard deviation of the flutter speed when the factor was fitted jointly with the
        nonlinear coefficients (``joint_calibration``).
    start_factor : float, optional
        The factor from CBC's flutter speed that started a joint fit.

    Examples
    --------
    >>> from normalform.oracles import typical_section
    >>> rig = typical_section()  # a two-dof typical section, quasi-steady aero: a stand-in for the rig
    >>> import numpy as np
    >>> from normalform.identify import calibrate_flutter, flutter_from_lcos, lco_measurements
    >>> U = np.array([11.5, 12.0, 12.5, 12.8])  # synthetic CBC LCOs that put U_f near 13 m/s
    >>> meas = lco_measurements(U, np.sqrt(2e-5 * (13.0 - U)) * np.array([1.01, 0.99, 1.0, 1.005]),
    ...                         [2.37, 2.38, 2.39, 2.395])
    >>> cbc = flutter_from_lcos(meas)
    >>> cal = calibrate_flutter(rig, cbc, linear_speed=12.3867, linear_std=0.01, meas=meas)
    >>> cal.method, round(cal.factor, 4), round(cal.flutter_speed, 3)
    ('aero-factor', 0.9006, 12.99)
    >>> round(cal.apply_to(rig).defaults["rho"], 4)
    1.0843
    """

    method: str
    parameter: str | None
    factor: float
    std: float
    base_value: float
    model: Any = field(repr=False)
    scale: float = 1.0
    hopf: Any = field(repr=False, default=None)
    flutter_cbc: Any = field(repr=False, default=None)
    linear_speed: float = math.nan
    linear_std: float = math.nan
    gradient: Mapping = field(repr=False, default_factory=dict)
    linear_names: tuple = field(repr=False, default=())
    comparison: tuple = field(repr=False, default=())
    flutter_sources: Mapping = field(repr=False, default_factory=dict)
    dfactor_dflutter: float = field(repr=False, default=math.nan)
    perturbed: str = field(repr=False, default="rho")
    decision: str = field(repr=False, default="")
    linear_covariance: Any = field(repr=False, default=None)
    linear_gradient: Any = field(repr=False, default=None)
    joint_std: float | None = field(repr=False, default=None)
    start_factor: float | None = field(repr=False, default=None)

    def apply(self, c: float) -> tuple[float, dict]:
        """``(scale, extra parameter values)`` of the calibration with factor ``c``.

        For ``"none"`` the factor scales ``rho`` too: the way the linear model's flutter-speed
        uncertainty is moved.

        Parameters
        ----------
        c : float
            A value of the factor.

        Returns
        -------
        scale : float
            Model speed per measured speed.
        extra : dict
            Parameter values to set (``{"rho": c * rho}`` or empty).
        """
        if self.method == "wind-speed":
            return float(c), {}
        return 1.0, {self.perturbed: float(c) * self.base_value}

    @property
    def propagation_std(self) -> float:
        """Standard deviation of the factor that moves the calibrated flutter speed by its own uncertainty.

        The uncertainty :attr:`flutter_std` is what the predicted branch carries on.  The factor's
        full variance also holds the linear parameters' part, which only compensates their effect on
        the flutter speed (the calibrated flutter speed is CBC's whatever they are), so it is not
        propagated into the branch; see :func:`calibrate_flutter`.

        Returns
        -------
        float
            ``|dc/dU_f| * flutter_std``.
        """
        return float(abs(self.dfactor_dflutter) * self.flutter_std)

    def apply_to(self, system):
        """``system`` with the calibration built in.

        ``rho`` scaled (aero factor), or ``U`` replaced by ``U_scale * U`` in the equations with
        the new parameter ``U_scale = s`` (wind speed), so that the model's speed is the measured
        one; unchanged for ``"none"``.

        Parameters
        ----------
        system : System
            The model to calibrate.

        Returns
        -------
        System
            The calibrated model.
        """
        if self.method == "aero-factor":
            return system.with_defaults(**{self.parameter: self.factor * self.base_value})
        if self.method != "wind-speed":
            return system
        return _scale_speed(system, self.hopf.parameter, self.factor)

    @property
    def flutter_speed(self) -> float:
        """The calibrated model's flutter speed in measured wind-speed units.

        Returns
        -------
        float
            ``hopf.value / scale`` (m/s).
        """
        return float(self.hopf.value / self.scale)

    @property
    def flutter_std(self) -> float:
        """The calibrated flutter speed's standard deviation: CBC's, or the linear model's for ``"none"``.

        Returns
        -------
        float
            The standard deviation (m/s).
        """
        if self.joint_std is not None:
            return float(self.joint_std)
        g = self.flutter_sources
        if self.method == "none" and self.linear_covariance is not None and len(self.linear_names):
            th = np.asarray(g.get("theta"), dtype=float)
            return float(math.sqrt(max(th @ np.asarray(self.linear_covariance) @ th, 0.0)))
        return float(self.flutter_cbc.speed_std) if self.method != "none" else float(self.linear_std)

    @property
    def frequency_hz(self) -> float:
        """The calibrated model's flutter frequency.

        Returns
        -------
        float
            Frequency (Hz).
        """
        return float(self.hopf.frequency_hz)

    @property
    def consistency_z(self) -> float:
        """Say whether a correction is needed: ``(U_f,model - U_cbc) / sqrt(sd_model^2 + sd_cbc^2)``.

        Returns
        -------
        float
            The z-score.
        """
        f = self.flutter_cbc
        return float((self.linear_speed - f.speed) / math.hypot(self.linear_std, f.speed_std))

    def __repr__(self) -> str:
        par = f"{self.parameter} x {self.factor:.5f} +- {self.std:.5f}" if self.parameter else "no correction"
        return (f"Calibration({self.method}: {par}; flutter {self.flutter_speed:.4f} m/s (CBC {self.flutter_cbc.speed:.4f} "
                f"+- {self.flutter_cbc.speed_std:.4f}; linear model {self.linear_speed:.4f} +- {self.linear_std:.4f}, "
                f"z = {self.consistency_z:+.2f}))")

    def table(self) -> str:
        """The comparison of the methods as a text table.

        Returns
        -------
        str
            One line per method: factor, flutter speed and frequency, frequency z-score, order-3 rms.
        """
        lines = [f"{'method':<12} {'factor':>10} {'+-':>8} {'U_f (m/s)':>10} {'f_f (Hz)':>9} {'z(f)':>6} {'NF3 rms (mm)':>12}"]
        for r in self.comparison:
            if not r["feasible"]:
                lines.append(f"{r['method']:<12} {'':>10} {'':>8} {r['flutter_speed']:10.4f} {r['frequency_hz']:9.4f} "
                             f"{r['frequency_z']:6.2f}   {r['message']}")
                continue
            lines.append(f"{r['method']:<12} {r['factor']:10.5f} {r['factor_std']:8.5f} {r['flutter_speed']:10.4f} "
                         f"{r['frequency_hz']:9.4f} {r['frequency_z']:6.2f} {1e3 * r['order3_rms']:12.3f}")
        return "\n".join(lines)

    def to_dict(self) -> dict:
        """The calibration as plain data (JSON-serialisable).

        Returns
        -------
        dict
            Method, flutter speeds, factor, decision, propagated uncertainty and comparison.
        """
        f = self.flutter_cbc

        def fin(x):
            return float(x) if x is not None and math.isfinite(x) else None

        return {
            "method": self.method,
            "flutter_speed_cbc": {"value": float(f.speed), "stderr": float(f.speed_std)},
            "frequency_cbc_hz": {"value": fin(f.frequency_hz), "stderr": fin(f.frequency_std_hz)},
            "factor": {"parameter": self.parameter, "value": float(self.factor), "stderr": float(self.std),
                       **({"fig8_match": float(self.start_factor)} if self.start_factor is not None else {})},
            "flutter_speed": {"value": self.flutter_speed, "stderr": self.flutter_std},
            "frequency_hz": self.frequency_hz,
            "linear_flutter_speed": {"value": float(self.linear_speed), "stderr": float(self.linear_std)},
            "consistency_z": fin(self.consistency_z), "decision": self.decision,
            "propagated": {"parameter": self.perturbed if self.method != "wind-speed" else "U_scale",
                           "stderr": fin(self.propagation_std),
                           "note": "the calibrated flutter speed's uncertainty, carried into the bands"},
            "compare": [{k: (fin(v) if isinstance(v, float) else v) for k, v in r.items()} for r in self.comparison],
        }


def joint_calibration(cal: Calibration, fit) -> Calibration:
    """The calibration whose factor was identified with the nonlinear coefficients (``fit`` has it).

    The aero factor fitted to the LCO amplitudes (which carry the flutter speed through the full
    model, not only the order-3 line of Fig. 8), with the free-decay flutter speed as a prior:
    its value and standard deviation are the fit's; the Fig. 8 match is kept as ``start_factor``.
    """
    import dataclasses

    i = fit.names.index(cal.parameter)
    rho, sd = float(fit.estimate[i]), float(fit.stderr[i])
    hp = fit.forward.hopf_for(fit.forward._split(fit.estimate, fit.extra)[1])
    k, k_sd = rho / cal.base_value, sd / cal.base_value
    dU_dk = 1.0 / cal.dfactor_dflutter
    U0, sd0 = fit.prior[:2] if fit.prior is not None else (math.nan, math.nan)
    decision = (f"{cal.parameter} x {k:.5f} identified with the nonlinear coefficients from the {fit.measurements.n} "
                f"LCO amplitudes" + (f", the free-decay flutter speed {U0:.4g} +- {sd0:.2g} m/s a prior" if fit.prior else "")
                + f"; the Fig. 8 match would be x {cal.factor:.5f}")
    row = dict(method="aero-factor (joint fit)", parameter=cal.parameter, factor=k, factor_std=k_sd,
               flutter_speed=float(hp.value), frequency_hz=float(hp.frequency_hz), feasible=True, message="",
               frequency_z=float((hp.frequency_hz - cal.flutter_cbc.frequency_hz) / cal.flutter_cbc.frequency_std_hz)
               if cal.flutter_cbc.frequency_std_hz and math.isfinite(cal.flutter_cbc.frequency_hz) else math.nan,
               order3_rms=math.nan, fit_rms=fit.rms)
    return dataclasses.replace(cal, factor=k, std=k_sd, model=cal.model.with_defaults(**{cal.parameter: rho}), hopf=hp,
                               decision=decision, joint_std=abs(dU_dk) * k_sd, start_factor=cal.factor,
                               comparison=tuple(cal.comparison) + (row,))


def _order3_rms(hp, meas, scale) -> float:
    j = hp.system.state_names.index(meas.state)
    U = scale * meas.wind_speed
    lam = complex(hp.eigenvalue_derivative)
    g = 2 * abs(hp.q[j]) * np.sqrt(np.maximum(lam.real * (hp.value - U) / hp.omega, 0.0))
    A = meas.amplitude
    s = float(g @ A / (g @ g))
    r = A - s * g
    return float(math.sqrt(r @ r / A.size))


def _refine(model, hp, values: Mapping[str, float]):
    return refine_hopf(model, hp.parameter, hp.value, parameter_values={**dict(hp.parameter_values), **dict(values)},
                       guess=hp.equilibrium, omega=hp.omega)


def calibrate_flutter(model, flutter, *, linear_speed: float, linear_std: float, linear_names: Sequence[str] = (),
                      linear_covariance=None, method: str = "aero-factor", hopf=None, parameter: str = "rho",
                      bracket=None, meas=None, compare: bool = True, z_threshold: float = 2.0,
                      tol: float | None = None) -> Calibration:
    """Make the identified linear ``model`` agree with the CBC flutter speed (paper 001, Fig. 8).

    ``"aero-factor"`` solves ``U_f(kappa) = U_cbc`` with ``rho -> kappa rho`` by the secant
    method on refined Hopf points; ``"wind-speed"`` sets ``s = U_f,model / U_cbc``.  The
    factor's variance is ``(dc/dU_cbc)^2 var U_cbc + grad_theta c . Sigma_theta . grad_theta c``
    with ``dc/dtheta = -(dU_f/dtheta) / (dU_f/dc)`` (delta method, finite differences of refined
    Hopf points).

    Parameters
    ----------
    model : System
        The identified linear model (nonlinear terms irrelevant).
    flutter : FlutterEstimate
        The flutter speed from the unstable LCOs (:func:`~normalform.identify.flutter_from_lcos`).
    linear_speed : float
        The model's flutter speed (free-decay fit, :meth:`FreeDecayFit.hopf`).
    linear_std : float
        Its standard deviation.
    linear_names : sequence of str, default ()
        Identified linear parameters (for the factor's variance through ``U_f,model``).
    linear_covariance : array_like, optional
        Their covariance.
    method : {"aero-factor", "wind-speed", "none", "auto"}, default "aero-factor"
        ``"auto"``: ``"aero-factor"`` when the two flutter speeds differ by ``z_threshold``
        combined standard deviations or more, or when an LCO lies above the model's flutter
        speed; else ``"none"``.
    hopf : HopfPoint, optional
        The model's Hopf point (default: found in the model's bracket, widened until found).
    parameter : str, default "rho"
        The aerodynamic quantity scaled by the factor.
    bracket : sequence of two floats, optional
        Hopf bracket (default the model's, widened).
    meas : LCOMeasurements, optional
        For the order-3 comparison and the check that every LCO lies below the calibrated
        flutter speed.
    compare : bool, default True
        Compute every method for :attr:`Calibration.comparison`.
    z_threshold : float, default 2.0
        Threshold of ``"auto"``.
    tol : float, default 1e-10
        Tolerance of the secant iteration.

    Returns
    -------
    Calibration
        Factor, calibrated model and Hopf point, uncertainty and comparison.

    Raises
    ------
    ParameterError
        Unknown ``method``, or ``parameter`` is not a parameter of the model.
    FlutterSpeedMismatchError
        ``method="none"`` and a measured unstable LCO lies at or above the model's flutter speed.
    ConvergenceError
        The aero factor could not be solved for (no Hopf point near the target).

    Examples
    --------
    >>> from normalform.oracles import typical_section
    >>> rig = typical_section()  # a two-dof typical section, quasi-steady aero: a stand-in for the rig
    >>> import numpy as np
    >>> from normalform.identify import calibrate_flutter, flutter_from_lcos, lco_measurements
    >>> U = np.array([11.5, 12.0, 12.5, 12.8])  # synthetic CBC LCOs that put U_f near 13 m/s
    >>> meas = lco_measurements(U, np.sqrt(2e-5 * (13.0 - U)) * np.array([1.01, 0.99, 1.0, 1.005]),
    ...                         [2.37, 2.38, 2.39, 2.395])
    >>> cbc = flutter_from_lcos(meas)
    >>> cal = calibrate_flutter(rig, cbc, linear_speed=12.3867, linear_std=0.01, meas=meas)
    >>> cal  # doctest: +NORMALIZE_WHITESPACE
    Calibration(aero-factor: rho x 0.90059 +- 0.00353; flutter 12.9902 m/s (CBC 12.9902 +- 0.0209;
    linear model 12.3867 +- 0.0100, z = -26.09))
    >>> [r["method"] for r in cal.comparison]
    ['aero-factor', 'wind-speed', 'none']
    """
    tol = _config.resolve(tol, "identify.calibration_tol")
    if method not in CALIBRATIONS + ("auto",):
        raise ParameterError(f"calibration must be one of {CALIBRATIONS + ('auto',)}, got {method!r}.")
    hp0 = hopf if hopf is not None else find_hopf(model, bracket=bracket)
    Uc, sc = float(flutter.speed), float(flutter.speed_std)
    names = tuple(linear_names)
    cov = np.asarray(linear_covariance, dtype=float) if linear_covariance is not None else np.zeros((len(names),) * 2)
    try:
        base = float(model.defaults[parameter])
    except KeyError:
        raise ParameterError(f"the aero-factor calibration scales {parameter!r}, which is not a parameter of "
                             f"{model.name!r}.") from None

    def dUf_dtheta(m, hp):
        g = np.zeros(len(names))
        for i, n in enumerate(names):
            v = float(m.defaults[n])
            h = 1e-6 * max(abs(v), 1e-6)
            g[i] = (_refine(m, hp, {n: v + h}).value - _refine(m, hp, {n: v - h}).value) / (2 * h)
        return g

    def dUf_dkappa(m, hp, k):
        h = 1e-6 * k
        return (_refine(m, hp, {parameter: (k + h) * base}).value - _refine(m, hp, {parameter: (k - h) * base}).value) / (2 * h)

    g_lin = dUf_dtheta(model, hp0) if names else np.zeros(0)
    var_lin = float(g_lin @ cov @ g_lin) if names else float(linear_std) ** 2
    z = (float(hp0.value) - Uc) / math.hypot(math.sqrt(var_lin) if names else linear_std, sc)
    above = meas is not None and bool(np.any(meas.wind_speed >= hp0.value))
    decision = ""
    if method == "auto":
        method = "aero-factor" if abs(z) >= z_threshold or above else "none"
        decision = (f"auto: the model's flutter speed differs from CBC's by z = {z:+.2f}"
                    + (" and LCOs lie above it" if above else "") + f" -> {method}")
    results = {}
    # -- none: the flutter speed is the linear model's, with its uncertainty (moved by rho to propagate it)
    kd0 = dUf_dkappa(model, hp0, 1.0)
    results["none"] = dict(factor=1.0, std=0.0, model=model, scale=1.0, hopf=hp0,
                           gradient={"theta": np.zeros(len(names)), "cbc": 0.0},
                           flutter_sources={"theta": g_lin, "cbc": 0.0}, dfactor_dflutter=1.0 / kd0)
    # -- wind-speed normalisation
    s = float(hp0.value) / Uc
    grad_s = {"theta": g_lin / Uc, "cbc": -float(hp0.value) / Uc**2}
    var_s = grad_s["cbc"] ** 2 * sc**2 + (float(grad_s["theta"] @ cov @ grad_s["theta"]) if names
                                          else (linear_std / Uc) ** 2)
    results["wind-speed"] = dict(factor=s, std=math.sqrt(var_s), model=model, scale=s, hopf=hp0, gradient=grad_s,
                                 flutter_sources={"theta": np.zeros(len(names)), "cbc": 1.0},
                                 dfactor_dflutter=-s / Uc)
    # -- aerodynamic factor
    if method == "aero-factor" or compare:
        k0, k1 = 1.0, (float(hp0.value) / Uc) ** 2  # dynamic pressure ~ rho U^2
        hp_prev = hp0
        f0 = float(hp0.value) - Uc
        hp1 = None
        try:
            for _ in range(30):
                hp1 = _refine(model, hp_prev, {parameter: k1 * base})
                f1 = float(hp1.value) - Uc
                if abs(f1) <= tol * Uc:
                    break
                k0, k1, f0 = k1, k1 - f1 * (k1 - k0) / (f1 - f0), f1
                hp_prev = hp1
            else:
                raise ConvergenceError("the secant iteration for the aero factor did not converge.")
        except NormalFormError as exc:
            if method == "aero-factor":
                raise ConvergenceError(f"cannot solve for the aerodynamic factor making the flutter speed {Uc:.4g} m/s "
                                       f"({exc}); try --calibration wind-speed.") from exc
            hp1 = None
        if hp1 is not None:
            mk = model.with_defaults(**{parameter: k1 * base})
            hpk = _refine(mk, hp1, {})
            dU_dk = dUf_dkappa(mk, hpk, k1)
            g_th = -dUf_dtheta(mk, hpk) / dU_dk if names else np.zeros(0)
            grad_k = {"theta": g_th, "cbc": 1.0 / dU_dk}
            var_k = grad_k["cbc"] ** 2 * sc**2 + (float(g_th @ cov @ g_th) if names else (linear_std / dU_dk) ** 2)
            results["aero-factor"] = dict(factor=float(k1), std=math.sqrt(var_k), model=mk, scale=1.0, hopf=hpk,
                                          gradient=grad_k, flutter_sources={"theta": np.zeros(len(names)), "cbc": 1.0},
                                          dfactor_dflutter=1.0 / dU_dk)
    rows = []
    for mth in CALIBRATIONS:
        if mth not in results:
            continue
        r = results[mth]
        hp = r["hopf"]
        fz = math.nan
        if flutter.frequency_hz is not None and math.isfinite(flutter.frequency_hz) and flutter.frequency_std_hz > 0:
            fz = (hp.frequency_hz - flutter.frequency_hz) / flutter.frequency_std_hz
        row = dict(method=mth, parameter={"aero-factor": parameter, "wind-speed": "U_scale"}.get(mth),
                   factor=float(r["factor"]), factor_std=float(r["std"]), flutter_speed=float(hp.value / r["scale"]),
                   frequency_hz=float(hp.frequency_hz), frequency_z=float(fz), feasible=True, message="",
                   order3_rms=math.nan)
        if meas is not None:
            U = r["scale"] * meas.wind_speed
            if np.any(U >= hp.value):
                row.update(feasible=False, message=f"LCOs at or above the flutter speed {hp.value / r['scale']:.4g} m/s")
            else:
                row["order3_rms"] = _order3_rms(hp, meas, r["scale"])
        rows.append(row)
    if method not in results:
        raise ConvergenceError(f"calibration {method!r} could not be computed.")
    r = results[method]
    chosen = next(x for x in rows if x["method"] == method)
    if meas is not None and not chosen["feasible"]:
        bad = meas.wind_speed[r["scale"] * meas.wind_speed >= r["hopf"].value]
        raise FlutterSpeedMismatchError(
            f"the measured unstable LCOs at {', '.join(f'{u:g}' for u in bad)} m/s lie at or above the model's flutter "
            f"speed {r['hopf'].value / r['scale']:.4g} m/s (CBC: {Uc:.4g} +- {sc:.2g} m/s), where the model has no "
            f"unstable LCO. Calibrate the flutter speed (--calibration aero-factor or wind-speed) or check the linear "
            f"identification (--free).")
    return Calibration(method=method, parameter={"aero-factor": parameter, "wind-speed": "U_scale"}.get(method),
                       factor=float(r["factor"]), std=float(r["std"]),
                       base_value=base if method in ("aero-factor", "none") else 1.0,
                       model=r["model"], scale=float(r["scale"]), hopf=r["hopf"], flutter_cbc=flutter,
                       linear_speed=float(linear_speed), linear_std=float(linear_std), gradient=r["gradient"],
                       linear_names=names, comparison=tuple(rows), flutter_sources=r["flutter_sources"],
                       dfactor_dflutter=float(r["dfactor_dflutter"]), perturbed=parameter, decision=decision,
                       linear_covariance=cov, linear_gradient=g_lin)


def _scale_speed(system, parameter: str, s: float, name: str = "U_scale"):
    """``system`` with ``parameter`` replaced by ``name * parameter`` (new parameter ``name = s``)."""
    import sympy as sp


    U = system.parameter(parameter)
    Us = sp.Symbol(name, real=True)
    sub = {U: Us * U}
    defaults = {**dict(system.defaults), name: s}
    hopf = system.hopf
    if hopf is not None and hopf.bracket is not None:
        from dataclasses import replace

        hopf = replace(hopf, bracket=(hopf.bracket[0] / s, hopf.bracket[1] / s))
    mech = system.mechanical
    if mech is not None:
        return System.from_mechanical(
            [c.name for c in mech.coordinates], mech.M.xreplace(sub), mech.D.xreplace(sub), mech.K.xreplace(sub),
            mech.N.xreplace(sub), mech.F.xreplace(sub), defaults, ordering=mech.ordering,
            velocity_names=[v.name for v in mech.velocities], name=system.name, hopf=hopf,
            description=system.description)
    return System.from_equations(list(system.state_names), list(system.rhs.xreplace(sub)), defaults, name=system.name,
                                 hopf=hopf, description=system.description)
