"""Grey-box identification of the nonlinear stiffness from measured LCO amplitudes (paper 001, (5.12)-(5.14)).

The forward model maps the wind speeds ``U_M`` of the measured unstable LCOs and the unknown
nonlinear parameters (``k_a2, k_a3``) to heave first-harmonic amplitudes:

* ``"normal_form"``: the lambdified LCO amplitude of the classical Hopf normal form,
  ``normal_form(model, order, symbolic="k_a2,k_a3").lco().kernel("amplitude", "h")``
  (the corrected (5.12); order 3, 5, ...); ``"simplest"`` is the hook for the simplest
  normal form (:mod:`normalform.forms`, written separately);
* ``"continuation"``: the first-harmonic heave amplitude of the periodic orbit computed by
  collocation continuation from the Hopf point (``continue_from_hopf(..., values=U_M)``),
  on the unstable branch (before the first fold).

The prediction error (5.13) ``sum_M (A(U_M, theta) - A_M)^2`` is minimised under the
subcriticality constraint (5.14) ``l1 > 0``.  The constraint is imposed exactly by fitting
in the coordinates ``u = (k_a2, l1)`` with the bound ``l1 > 0`` (``l1`` is linear in
``k_a3`` for a stiffness ``k_a2 alpha^2 + k_a3 alpha^3``), and results are mapped back to
``(k_a2, k_a3)``.

At order 3 the amplitude depends on ``(k_a2, k_a3)`` only through ``l1``: the data fix one
combination, the Jacobian has rank one, and the confidence region in the ``(k_a2, k_a3)``
plane is the band between two parabolas ``l1(k_a2, k_a3) = l1_hat +- 2 sigma``, not an
ellipse.  The fit then estimates ``l1`` alone (``k_a2`` held at a reference value) and
reports the band (:meth:`NonlinearFit.band`).  Higher orders and continuation make both
parameters identifiable in principle; the reported condition number and correlation say
how well.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from typing import Any, Mapping, Sequence

import numpy as np
import scipy.optimize as sopt
import scipy.stats as sst
import sympy as sp

from .._frozen import FrozenResult
from .. import config as _config
from ..errors import (ConvergenceError, DataError, DegenerateError, IdentificationError, OptionError,
                      ParameterError)
from ..model._kernels import compile_expressions
from ..convention import CONVENTION
from ..equilibria._search import hopf_point
from ._data import LCOMeasurements
from ..forms._classical import normal_form
from ..forms._simplest import simplest_normal_form
from ..continuation import ContinuationError, continue_from_hopf
from ._progress import TaskReporter
from ..progress import Progress

__all__ = [
    "NormalFormForward",
    "ContinuationForward",
    "NonlinearFit",
    "BranchPrediction",
    "fit_lco_amplitudes",
    "predict_branch",
]


# ---------------------------------------------------------------------- forward models
class NormalFormForward:
    """LCO amplitude from the lambdified normal form (the forward model of (5.12) of paper 001).

    The amplitude of the classical Hopf normal form of order ``order``,
    ``normal_form(model, order, symbolic="k_a2,k_a3").lco()``, compiled once as a function of
    the wind speed and the two nonlinear parameters (the corrected (5.12); at order 3 the
    amplitude depends on them only through ``l1``).

    Parameters
    ----------
    model : System
        The model, with its linear part identified.
    order : int, default 3
        Order of the normal form (3, 5, ...).
    symbolic : sequence of two str, default ("k_a2", "k_a3")
        The (quadratic, cubic) coefficient names kept symbolic.
    state : str, default "h"
        Measured state whose first-harmonic amplitude is predicted.
    form : {"classical", "simplest"}, default "classical"
        The classical normal form or the simplest normal form (:mod:`normalform.forms`).
    hopf : HopfPoint, optional
        The model's Hopf point (default found).

    Raises
    ------
    ParameterError
        ``symbolic`` does not name exactly two parameters.

    See Also
    --------
    ContinuationForward : the same amplitude by continuation of the full model.

    Examples
    --------
    >>> from normalform.oracles import typical_section
    >>> rig = typical_section()  # a two-dof typical section, quasi-steady aero: a stand-in for the rig
    >>> import numpy as np
    >>> from normalform.identify import NormalFormForward, fit_lco_amplitudes, lco_measurements
    >>> fw = NormalFormForward(rig)  # order 3, symbolic k_a2, k_a3
    >>> U = np.array([11.0, 11.4, 11.8, 12.1])  # synthetic unstable LCOs below U_f = 12.39 m/s
    >>> meas = lco_measurements(U, fw(U, 750.0, 5000.0) * np.array([1.01, 0.99, 1.005, 0.995]))
    >>> np.round(1e3 * fw(U, 750.0, 5000.0), 3).tolist()
    [6.559, 5.532, 4.266, 2.982]
    >>> round(fw.l1(750.0, 5000.0), 4)
    0.424
    """

    kind = "normal_form"

    def __init__(self, model, order: int = 3, symbolic: Sequence[str] = ("k_a2", "k_a3"), state: str = "h",
                 form: str = "classical", hopf=None):
        t0 = time.perf_counter()
        self.model, self.order, self.state, self.form = model, int(order), state, form
        self.symbolic = tuple(symbolic)
        if len(self.symbolic) != 2:
            raise ParameterError("the nonlinear fit identifies exactly two parameters (quadratic, cubic stiffness).")
        if form == "classical":
            nf = normal_form(model, order, symbolic=",".join(self.symbolic), hopf=hopf)
            lco = nf.lco()
        elif form == "simplest":
            snf = simplest_normal_form(model, order, symbolic=",".join(self.symbolic), hopf=hopf)
            self.normal_form, self.lco = snf, None
            syms = list(snf.symbolic)
            e = snf.harmonic_amplitude_squared_series(state)
            mu = [x for x in e.free_symbols if x not in set(syms)]
            P = sp.Symbol("P_", real=True)
            e = e.xreplace({mu[0]: P - sp.Float(snf.hopf.value, 17)}) if mu else e
            kern = compile_expressions([sp.sqrt(e)], [P, *syms], "snf.harmonic_amplitude")
            order_names = [x.name for x in syms]
            defaults = {x.name: float(snf.defaults[x]) for x in syms}

            def kernel(U, **vals):
                args = [np.asarray(vals.get(nm, defaults[nm]), dtype=float) for nm in order_names]
                with np.errstate(invalid="ignore"):
                    out = kern(np.asarray(U, dtype=float), *args)[0]
                return np.where(np.abs(np.imag(out)) <= 1e-12 * (1 + np.abs(out)), np.real(out), np.nan)

            self.kernel, self.hopf = kernel, snf.hopf
            self._l1 = _L1Map(snf.a, *[next(x for x in syms if x.name == n) for n in self.symbolic])
            self.build_time = time.perf_counter() - t0
            return
        else:
            raise OptionError(f"form must be 'classical' or 'simplest', got {form!r}.")
        self.normal_form, self.lco = nf, lco
        if lco.side != "below" and lco.stable:
            pass
        self.kernel = lco.kernel("amplitude", state)
        self.hopf = nf.manifold.hopf
        syms = list(nf.symbolic)
        names = [s.name for s in syms]
        if sorted(names) != sorted(self.symbolic):
            raise ParameterError(f"normal form symbolic parameters {names} differ from {list(self.symbolic)}.")
        self._l1 = _L1Map(nf.lyapunov(1), *[next(s for s in syms if s.name == n) for n in self.symbolic])
        self.build_time = time.perf_counter() - t0

    def l1(self, k2, k3) -> float:
        """First Lyapunov coefficient ``l1(k2, k3)`` at the Hopf point (positive: subcritical).

        Parameters
        ----------
        k2, k3 : float
            Values of the quadratic and cubic coefficients.

        Returns
        -------
        float
            ``l1`` (Kuznetsov's normalisation, ``normalform.CONVENTION``).
        """
        return self._l1.l1(k2, k3)

    def __call__(self, U, k2: float, k3: float) -> np.ndarray:
        kw = {self.symbolic[0]: k2, self.symbolic[1]: k3}
        return np.asarray(self.kernel(np.asarray(U, dtype=float), **kw), dtype=float)

    def __repr__(self) -> str:
        return f"NormalFormForward({self.form}, order {self.order}, state {self.state!r}, {self.model.name})"


class _L1Map:
    """``l1(k2, k3) = a(k2) + b(k2) k3`` and its inverse ``k3(k2, l1)``."""

    def __init__(self, l1_expr, s2, s3):
        e = sp.expand(l1_expr)
        if sp.degree(e, s3) != 1:
            raise DegenerateError(f"l1 = {e} is not linear in {s3}; the (k2, l1) coordinates need it.")
        self.expr = e
        b = e.coeff(s3, 1)
        a = sp.expand(e - b * s3)
        self._k = compile_expressions([e, a, b, sp.diff(a, s2), sp.diff(b, s2)], [s2, s3], "l1map")

    def l1(self, k2, k3):
        return float(self._k(k2, k3)[0])

    def k3(self, k2, l1):
        _, a, b, _, _ = self._k(k2, 0.0)
        return float((l1 - a) / b)

    def jac(self, k2, l1):
        """d(k2, k3)/d(k2, l1)."""
        _, a, b, da, db = self._k(k2, 0.0)
        k3 = (l1 - a) / b
        return np.array([[1.0, 0.0], [float((-da - k3 * db) / b), float(1 / b)]])


class ContinuationForward:
    """LCO amplitude from numerical continuation of the full model (collocation, pseudo-arclength).

    The continuation forward model of the fit (5.13) of paper 001.  Each call runs
    :func:`normalform.continue_from_hopf` with ``k2, k3`` set, from the model's Hopf point
    (independent of the nonlinear parameters) down to just below the smallest measured speed,
    labelling the orbits at the measured speeds (``values=``); the first-harmonic amplitude of
    ``state`` on the first (unstable) part of the branch is returned.

    Parameters
    ----------
    model : System
        The model.
    symbolic : sequence of two str, default ("k_a2", "k_a3")
        The (quadratic, cubic) coefficient names.
    state : str, default "h"
        Measured state.
    hopf : HopfPoint, optional
        The model's Hopf point (default found).
    l1_map : object, optional
        The map ``(k2, k3) -> l1`` (default from the order-3 normal form; shared with a
        :class:`NormalFormForward` to save building it twice).
    ntst : int, default 16
        Collocation intervals.
    ncol : int, default 4
        Collocation points per interval.
    ds : float, default 0.1
        Initial arclength step.
    ds_max : float, default 2.0
        Largest arclength step.
    adapt : int, default 0
        Mesh adaptation interval (0: none).
    **settings
        Further options of :func:`normalform.continue_from_hopf`.

    Raises
    ------
    ConvergenceError
        (on call) The branch folds before reaching the smallest speed or does not cover all of
        them.

    Examples
    --------
    >>> from normalform.oracles import typical_section
    >>> rig = typical_section()  # a two-dof typical section, quasi-steady aero: a stand-in for the rig
    >>> import numpy as np
    >>> from normalform.identify import ContinuationForward
    >>> cf = ContinuationForward(rig)
    >>> np.round(1e3 * cf([11.0, 12.1], 750.0, 5000.0), 2).tolist()
    [7.37, 3.03]
    """

    kind = "continuation"

    def __init__(self, model, symbolic: Sequence[str] = ("k_a2", "k_a3"), state: str = "h", hopf=None,
                 l1_map: _L1Map | None = None, ntst: int = 16, ncol: int = 4, ds: float = 0.1,
                 ds_max: float = 2.0, adapt: int = 0, **settings):
        self.model, self.state, self.symbolic = model, state, tuple(symbolic)
        self.hopf = hopf or hopf_point(model)
        self.settings = dict(ntst=ntst, ncol=ncol, ds=ds, ds_max=ds_max, adapt=adapt, **settings)
        if l1_map is None:
            nf = normal_form(model, 3, symbolic=",".join(self.symbolic), hopf=self.hopf)
            syms = {s.name: s for s in nf.symbolic}
            l1_map = _L1Map(nf.lyapunov(1), syms[self.symbolic[0]], syms[self.symbolic[1]])
        self._l1 = l1_map
        self.order = None
        self.calls = 0
        self.time = 0.0

    def l1(self, k2, k3) -> float:
        """First Lyapunov coefficient ``l1(k2, k3)`` at the Hopf point (positive: subcritical).

        Parameters
        ----------
        k2, k3 : float
            Values of the quadratic and cubic coefficients.

        Returns
        -------
        float
            ``l1`` (Kuznetsov's normalisation).
        """
        return self._l1.l1(k2, k3)

    def branch(self, k2, k3, to: float, values=(), **kw):
        """The periodic-orbit branch from the Hopf point at ``k2, k3``.

        Parameters
        ----------
        k2, k3 : float
            Values of the quadratic and cubic coefficients.
        to : float
            End value of the wind speed (below the flutter speed: the window ``[to, U_f]``;
            above it, through the fold and back up, a window down to half the flutter speed).
        values : sequence of float, default ()
            Speeds at which orbits are labelled (``UZ`` points).
        **kw
            Further options of :func:`normalform.continue_from_hopf`.

        Returns
        -------
        Branch
            The continuation result.
        """
        vals = {self.symbolic[0]: float(k2), self.symbolic[1]: float(k3)}
        hp = replace(self.hopf, parameter_values={**dict(self.hopf.parameter_values), **vals})
        # below the flutter speed: the window [to, U_f]; above it (through the fold and back up):
        # a window reaching down to half the flutter speed
        end = dict(to=to) if to < hp.value else dict(window=(0.5 * hp.value, to))
        return continue_from_hopf(self.model, hp, values=tuple(values), **end, **{**self.settings, **kw})

    def __call__(self, U, k2: float, k3: float) -> np.ndarray:
        t0 = time.perf_counter()
        U = np.atleast_1d(np.asarray(U, dtype=float))
        target = float(U.min()) - 0.02 * max(1.0, float(np.ptp(U)))
        try:
            br = self.branch(k2, k3, to=target, values=np.unique(U), max_steps=self.settings.get("max_steps", 300),
                             bracket=(target - 3.0, self.hopf.value + 1.0))
        except ContinuationError as exc:
            raise ConvergenceError(f"continuation at {self.symbolic} = ({k2:g}, {k3:g}) did not reach "
                                   f"U = {target:g} ({exc}).") from exc
        if br.folds if hasattr(br, "folds") else False:
            raise ConvergenceError(f"the branch folds before U = {target:g} at ({k2:g}, {k3:g}).")
        j = br.state_index(self.state)
        amp = {}
        for sp_ in br.special_points:
            if sp_.kind == "LP":
                break
            if sp_.kind == "UZ":
                amp.setdefault(round(sp_.value, 9), float(br.harmonics[sp_.index, j]))
        try:
            out = np.array([amp[round(u, 9)] for u in U])
        except KeyError:
            raise ConvergenceError(f"the unstable branch at ({k2:g}, {k3:g}) does not cover all measured speeds.") from None
        self.calls += 1
        self.time += time.perf_counter() - t0
        return out

    def __repr__(self) -> str:
        return f"ContinuationForward(state {self.state!r}, {self.model.name}, settings {self.settings})"


# ---------------------------------------------------------------------- results
@dataclass(frozen=True)
class NonlinearFit(FrozenResult):
    """Result of :func:`fit_lco_amplitudes`: the estimate of (5.14) of paper 001.

    Parameters
    ----------
    forward : NormalFormForward or ContinuationForward
        The forward model.
    names : tuple of two str
        ``(k2 name, k3 name)``.
    estimate : ndarray (2,)
        ``(k_a2, k_a3)``.
    stderr : ndarray (2,)
        Standard errors (infinite when not identifiable).
    l1, l1_std : float
        The identified first Lyapunov coefficient (always identifiable) and its std.
    identifiable : bool
        Both parameters identifiable (full-rank Jacobian).
    covariance : ndarray (2, 2)
        Of ``(k_a2, k_a3)`` (NaN if not identifiable).
    correlation : float
        Their correlation.
    u, u_covariance : ndarray
        The fit coordinates ``(k_a2, l1)`` and their covariance.
    sigma : float
        Residual standard deviation ``sqrt(RSS / (M - p))``.
    dof : int
        ``M - p``.
    prediction, residual : ndarray (M,)
        Predicted amplitudes and residuals.
    jacobian_singular_values : ndarray
        Of the column-scaled Jacobian in ``u``.
    condition : float
        Their ratio.
    measurements : LCOMeasurements
        The data.
    elapsed : float
        Seconds spent in the fit (forward-model construction excluded).
    nfev : int
        Forward-model evaluations.
    k2_reference : float or None
        Value at which ``k2`` was held when only ``l1`` is identifiable.

    Examples
    --------
    >>> from normalform.oracles import typical_section
    >>> rig = typical_section()  # a two-dof typical section, quasi-steady aero: a stand-in for the rig
    >>> import numpy as np
    >>> from normalform.identify import NormalFormForward, fit_lco_amplitudes, lco_measurements
    >>> fw = NormalFormForward(rig)  # order 3, symbolic k_a2, k_a3
    >>> U = np.array([11.0, 11.4, 11.8, 12.1])  # synthetic unstable LCOs below U_f = 12.39 m/s
    >>> meas = lco_measurements(U, fw(U, 750.0, 5000.0) * np.array([1.01, 0.99, 1.005, 0.995]))
    >>> fit = fit_lco_amplitudes(rig, meas, fw)
    >>> fit.identifiable, round(fit.l1, 3)  # order 3: only l1 is fixed by the data
    (False, 0.423)
    >>> fit.contains(750.0, 5000.0)
    True
    """

    forward: Any = field(repr=False)
    names: tuple[str, str]
    estimate: np.ndarray
    stderr: np.ndarray
    l1: float
    l1_std: float
    identifiable: bool
    covariance: np.ndarray = field(repr=False)
    correlation: float = field(repr=False)
    u: np.ndarray = field(repr=False)
    u_covariance: np.ndarray = field(repr=False)
    sigma: float = field(repr=False)
    dof: int = field(repr=False)
    prediction: np.ndarray = field(repr=False)
    residual: np.ndarray = field(repr=False)
    jacobian_singular_values: np.ndarray = field(repr=False)
    condition: float = field(repr=False)
    measurements: LCOMeasurements = field(repr=False)
    elapsed: float = field(repr=False)
    nfev: int = field(repr=False)
    k2_reference: float | None = field(repr=False, default=None)

    @property
    def label(self) -> str:
        """The forward model in words (``"normal form (classical, order 3)"`` or ``"continuation"``).

        Returns
        -------
        str
            The label.
        """
        f = self.forward
        if f.kind == "normal_form":
            return f"normal form ({f.form}, order {f.order})"
        return "continuation"

    def value(self, name: str) -> float:
        """The estimate of one parameter.

        Parameters
        ----------
        name : str
            One of ``names``.

        Returns
        -------
        float
            Its estimate.
        """
        return float(self.estimate[self.names.index(name)])

    def interval(self, name: str, level: float | None = None, k: float = 2.0) -> tuple[float, float]:
        """``estimate +- k std`` (default 2 sigma) or a Student-t interval at ``level`` (dof ``M - p``).

        For ``"l1"`` as well as the two parameters; infinite when not identifiable.

        Parameters
        ----------
        name : str
            One of ``names``, or ``"l1"``.
        level : float, optional
            Confidence level of a Student-t interval (instead of ``k`` sigma).
        k : float, default 2.0
            Number of standard deviations.

        Returns
        -------
        tuple of float
            ``(low, high)``.
        """
        if name == "l1":
            v, s = self.l1, self.l1_std
        else:
            i = self.names.index(name)
            v, s = float(self.estimate[i]), float(self.stderr[i])
        q = float(sst.t.ppf(0.5 + level / 2, self.dof)) if level is not None else k
        return (v - q * s, v + q * s) if np.isfinite(s) else (-math.inf, math.inf)

    def band(self, k2_values, k: float = 2.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The ``k``-sigma confidence band in the ``(k_a2, k_a3)`` plane along the ``l1`` line.

        The region ``l1_hat - k sigma < l1(k2, k3) < l1_hat + k sigma``, clipped to ``l1 > 0``.

        Parameters
        ----------
        k2_values : array_like
            Values of ``k2``.
        k : float, default 2.0
            Number of standard deviations.

        Returns
        -------
        k3_centre, k3_low, k3_high : ndarray
            ``k3`` on the line ``l1 = l1_hat`` and the band's edges, for each ``k2``.
        """
        m = self.forward._l1
        k2v = np.atleast_1d(np.asarray(k2_values, dtype=float))
        lo = max(self.l1 - k * self.l1_std, 1e-300)
        hi = self.l1 + k * self.l1_std
        c = np.array([m.k3(x, self.l1) for x in k2v])
        a = np.array([m.k3(x, lo) for x in k2v])
        b = np.array([m.k3(x, hi) for x in k2v])
        return c, np.minimum(a, b), np.maximum(a, b)

    def contains(self, k2: float, k3: float, k: float = 2.0) -> bool:
        """Whether ``(k2, k3)`` lies in the ``k``-sigma confidence region (band or ellipse).

        Parameters
        ----------
        k2, k3 : float
            The point.
        k : float, default 2.0
            Number of standard deviations.

        Returns
        -------
        bool
            True inside the region.
        """
        if not self.identifiable:
            l1 = self.forward._l1.l1(k2, k3)
            return abs(l1 - self.l1) <= k * self.l1_std
        d = np.array([k2, k3]) - self.estimate
        return float(d @ np.linalg.solve(self.covariance, d)) <= k**2

    def predict(self, U) -> np.ndarray:
        """Predict the amplitudes with the forward model at the estimate.

        Parameters
        ----------
        U : array_like
            Wind speeds (m/s).

        Returns
        -------
        ndarray
            Predicted amplitudes.
        """
        return self.forward(U, *self.estimate)

    def table(self) -> str:
        """The estimate as text: ``l1``, both parameters, correlation and condition.

        Returns
        -------
        str
            A few lines.
        """
        lines = [f"{self.label}: l1 = {self.l1:.5g} +- {self.l1_std:.2g} (subcritical l1 > 0), "
                 f"sigma = {1e3 * self.sigma:.3g} mm, dof {self.dof}"]
        for n, v, s in zip(self.names, self.estimate, self.stderr):
            lines.append(f"  {n} = {v:.6g} +- {s:.3g}" + ("" if np.isfinite(s) else
                         "  (not identifiable: only l1 is fixed by the data; k_a2 held at the reference)"))
        if self.identifiable:
            lines.append(f"  correlation {self.correlation:+.4f}, condition {self.condition:.3g}")
        return "\n".join(lines)

    def __repr__(self) -> str:
        return f"NonlinearFit({self.table()})"

    def to_dict(self) -> dict:
        """The fit as plain data (JSON-serialisable), with the convention.

        Returns
        -------
        dict
            Parameters, ``l1``, identifiability, residuals and data.
        """
        return {"forward": self.label, "parameters": {n: {"estimate": float(v), "std": float(s)}
                                                      for n, v, s in zip(self.names, self.estimate, self.stderr)},
                "l1": {"estimate": self.l1, "std": self.l1_std}, "identifiable": self.identifiable,
                "correlation": self.correlation, "sigma": self.sigma, "dof": self.dof,
                "condition": self.condition, "residual": self.residual.tolist(),
                "wind_speed": self.measurements.wind_speed.tolist(), "measured": self.measurements.amplitude.tolist(),
                "predicted": self.prediction.tolist(), "convention": CONVENTION}


def fit_lco_amplitudes(model, meas: LCOMeasurements, forward: str | Any = "normal_form", *, order: int = 3,
                       symbolic: Sequence[str] = ("k_a2", "k_a3"), start: Mapping[str, float] | None = None,
                       k2_reference: float | None = None, identifiability_tol: float | None = None,
                       diff_step: float = 1e-5, l1_min: float = 1e-12, progress: Progress = False,
                       **forward_options) -> NonlinearFit:
    """Fit the nonlinear stiffness to measured unstable-LCO amplitudes, (5.13)-(5.14) of paper 001.

    Minimises the prediction error (5.13) ``sum_M (A(U_M, theta) - A_M)^2`` under the
    subcriticality constraint (5.14) ``l1 > 0``, imposed exactly by fitting in the coordinates
    ``u = (k_a2, l1)`` with the bound ``l1 > 0``.  At order 3 only ``l1`` is identifiable; the fit
    then holds ``k_a2`` at ``k2_reference`` and reports the band (:meth:`NonlinearFit.band`).

    Parameters
    ----------
    model : System
        The model with its identified linear part (e.g. :meth:`FreeDecayFit.identified_model`).
    meas : LCOMeasurements
        Unstable LCOs (heave amplitudes, m).
    forward : {"normal_form", "simplest", "continuation"} or forward model, default "normal_form"
        The forward model, or a :class:`NormalFormForward` / :class:`ContinuationForward`
        (reuse one to avoid rebuilding the kernel).
    order : int, default 3
        Order of the normal-form forward model.
    symbolic : sequence of two str, default ("k_a2", "k_a3")
        The fitted (quadratic, cubic) coefficients.
    start : mapping of str to float, optional
        Start values ``{k2: .., k3: ..}`` (default the model's defaults); must be subcritical.
    k2_reference : float, optional
        Value at which ``k2`` is held when only ``l1`` is identifiable (default the start).
    identifiability_tol : float, default 1e-6
        The ``k2`` direction counts as unidentifiable when the column-scaled Jacobian's smallest
        singular value is below this times the largest.
    diff_step : float, default 1e-5
        Relative finite-difference step of the Jacobian.
    l1_min : float, default 1e-12
        Lower bound of ``l1`` (the constraint (5.14)).
    progress : bool or callable, default False
        True prints the cost of each evaluation; a callable receives a
        :class:`~normalform.progress.ProgressEvent` per evaluation (task ``"fit_lco_amplitudes"``,
        ``done`` evaluations, ``data``: ``k2``, ``l1``, ``rss``).
    **forward_options
        Options of the forward model built from a string.

    Returns
    -------
    NonlinearFit
        Estimate, ``l1``, identifiability and covariance.

    Raises
    ------
    DataError
        Fewer than 2 LCO points (3 for two identifiable parameters).
    ParameterError
        The start is supercritical (``l1 <= 0``).
    IdentificationError
        LCOs measured on the unstable side of the model's flutter point, where the model has
        no unstable LCO.
    OptionError
        Unknown ``forward``.
    ConvergenceError
        The optimiser failed, or (continuation) the branch cannot be computed at the start.

    See Also
    --------
    fit_lco_branch : the robust fit of any structure by continuation.

    Examples
    --------
    >>> from normalform.oracles import typical_section
    >>> rig = typical_section()  # a two-dof typical section, quasi-steady aero: a stand-in for the rig
    >>> import numpy as np
    >>> from normalform.identify import NormalFormForward, fit_lco_amplitudes, lco_measurements
    >>> fw = NormalFormForward(rig)  # order 3, symbolic k_a2, k_a3
    >>> U = np.array([11.0, 11.4, 11.8, 12.1])  # synthetic unstable LCOs below U_f = 12.39 m/s
    >>> meas = lco_measurements(U, fw(U, 750.0, 5000.0) * np.array([1.01, 0.99, 1.005, 0.995]))
    >>> fit = fit_lco_amplitudes(rig, meas, fw)
    >>> fit.identifiable
    False
    >>> lo, hi = fit.interval("l1")
    >>> lo < fw.l1(750.0, 5000.0) < hi
    True
    """
    identifiability_tol = _config.resolve(identifiability_tol, "identify.identifiability_tol")
    if isinstance(forward, str):
        if forward in ("normal_form", "classical"):
            fwd = NormalFormForward(model, order, symbolic, meas.state, "classical", **forward_options)
        elif forward == "simplest":
            fwd = NormalFormForward(model, order, symbolic, meas.state, "simplest", **forward_options)
        elif forward == "continuation":
            fwd = ContinuationForward(model, symbolic, meas.state, **forward_options)
        else:
            raise OptionError(f"forward must be 'normal_form', 'simplest' or 'continuation', got {forward!r}.")
    else:
        fwd = forward
    t0 = time.perf_counter()
    U, A = meas.wind_speed, meas.amplitude
    M = U.size
    if M < 2:
        raise DataError(f"only {M} LCO point(s): fitting the nonlinear stiffness needs at least 2 "
                        f"(3 for two identifiable parameters).")
    s2n, s3n = fwd.symbolic
    st = dict(start or {})
    k2_0 = float(st.get(s2n, model.defaults[s2n]))
    k3_0 = float(st.get(s3n, model.defaults[s3n]))
    l1_0 = fwd.l1(k2_0, k3_0)
    if not l1_0 > 0:
        raise ParameterError(f"start ({s2n}, {s3n}) = ({k2_0:g}, {k3_0:g}) is supercritical (l1 = {l1_0:.3g}); "
                             f"the measured LCOs are unstable, start from a subcritical point (l1 > 0).")
    hp = getattr(fwd, "hopf", None)
    if hp is not None and getattr(hp, "transversality", None):
        wrong = U >= hp.value if hp.transversality > 0 else U <= hp.value  # unstable LCOs live where Re lambda < 0
        if np.any(wrong):
            raise IdentificationError(
                f"LCOs measured at {hp.parameter} = {sorted(set(np.round(U[wrong], 4).tolist()))}, on the unstable side "
                f"of the model's flutter point {hp.parameter} = {hp.value:.5g}, where the model has no unstable LCO to "
                "fit; check the linear model (normalform identify linear) or leave those points out.")
    m = fwd._l1
    nfev = [0]
    report = TaskReporter(progress, "fit_lco_amplitudes")

    def amp(u):
        nfev[0] += 1
        return fwd(U, u[0], m.k3(u[0], u[1]))

    def res(u):
        try:
            r = amp(u) - A
        except ConvergenceError:
            if getattr(fwd, "kind", "") != "continuation" or nfev[0] <= 1:
                raise
            r = 10 * A + 1.0  # no unstable branch through the measured speeds here: reject the step
        report("evaluation", f"k2 = {u[0]:.6g}, l1 = {u[1]:.6g}, RSS = {r @ r:.6g}", done=nfev[0], k2=float(u[0]),
               l1=float(u[1]), rss=float(r @ r))
        return r

    def fd_jac(u, cols=(0, 1)):
        J = np.empty((M, len(cols)))
        for c, i in enumerate(cols):
            h = diff_step * max(abs(u[i]), 1e-300 if i == 1 else 1.0)
            up, dn = u.copy(), u.copy()
            up[i] += h
            dn[i] -= h
            J[:, c] = (amp(up) - amp(dn)) / (2 * h)
        return J

    u0 = np.array([k2_0, l1_0])
    # identifiability at the start: is the k2 direction (at fixed l1) visible in the data?
    J0 = fd_jac(u0)
    sc = np.linalg.norm(J0, axis=0)
    sv0 = np.linalg.svd(J0 / np.where(sc > 0, sc, 1), compute_uv=False) if sc.min() > 0 else np.array([1.0, 0.0])
    full = sc.min() > identifiability_tol * sc.max() * 1e-3 and sv0[-1] > identifiability_tol * sv0[0] and M >= 3
    if full:
        if M < 3:
            raise DataError("two identifiable parameters need at least 3 LCO points.")
        cheap = getattr(fwd, "kind", "") == "normal_form"
        sol = sopt.least_squares(res, u0, jac=(lambda u: fd_jac(u)) if cheap else "2-point",
                                 diff_step=None if cheap else 10 * diff_step,
                                 bounds=([-np.inf, l1_min], [np.inf, np.inf]),
                                 x_scale=np.array([max(abs(k2_0), 1.0), l1_0]), method="trf",
                                 xtol=1e-10 if cheap else 1e-7, ftol=1e-12 if cheap else 1e-8,
                                 gtol=1e-12 if cheap else 1e-8, max_nfev=100)
        u = sol.x
        J = fd_jac(u)
        p = 2
    else:
        k2r = k2_0 if k2_reference is None else float(k2_reference)

        def res1(v):
            return res(np.array([k2r, v[0]]))

        def jac1(v):
            return fd_jac(np.array([k2r, v[0]]), cols=(1,))

        sol = sopt.least_squares(res1, [fwd.l1(k2r, m.k3(k2r, l1_0))], jac=jac1, bounds=([l1_min], [np.inf]),
                                 x_scale=[l1_0], method="trf", xtol=1e-12, ftol=1e-14, gtol=1e-14, max_nfev=100)
        u = np.array([k2r, sol.x[0]])
        J = jac1(sol.x)
        p = 1
    if not sol.success:
        raise ConvergenceError(f"the nonlinear fit did not converge: {sol.message}")
    r = amp(u) - A
    dof = M - p
    if dof < 1:
        raise DataError(f"{M} LCO points for {p} parameter(s): no degree of freedom left to estimate the noise; "
                        f"measure more LCOs.")
    s2 = float(r @ r / dof)
    sc = np.linalg.norm(J, axis=0)
    sv = np.linalg.svd(J / np.where(sc > 0, sc, 1), compute_uv=False)
    cond = float(sv[0] / sv[-1]) if sv[-1] > 0 else math.inf
    H = J.T @ J
    covu_small = s2 * np.linalg.inv(H)
    k3 = m.k3(u[0], u[1])
    if p == 2:
        covu = covu_small
        T = m.jac(u[0], u[1])
        cov = T @ covu @ T.T
        std = np.sqrt(np.diag(cov))
        corr = float(cov[0, 1] / (std[0] * std[1]))
        l1_std = float(math.sqrt(covu[1, 1]))
    else:
        covu = np.array([[math.inf, math.nan], [math.nan, covu_small[0, 0]]])
        cov = np.full((2, 2), math.nan)
        std = np.array([math.inf, math.inf])
        corr = math.nan
        l1_std = float(math.sqrt(covu_small[0, 0]))
    return NonlinearFit(forward=fwd, names=(s2n, s3n), estimate=np.array([u[0], k3]), stderr=std, l1=float(u[1]),
                        l1_std=l1_std, identifiable=(p == 2), covariance=cov, correlation=corr, u=u, u_covariance=covu,
                        sigma=math.sqrt(s2), dof=dof, prediction=r + A, residual=r, jacobian_singular_values=sv,
                        condition=cond, measurements=meas, elapsed=time.perf_counter() - t0, nfev=nfev[0],
                        k2_reference=None if p == 2 else float(u[0]))


# ---------------------------------------------------------------------- branch prediction
@dataclass(frozen=True)
class BranchPrediction(FrozenResult):
    """The full LCO branch of the identified model, with a delta-method confidence band.

    Built by :func:`predict_branch` from a :class:`NonlinearFit`.

    Parameters
    ----------
    branch : Branch
        The branch at the estimate (from the Hopf point through the fold up to ``to``).
    fold_speed, fold_speed_std : float
        Wind speed of the fold (LP) and its standard deviation.
    fold_amplitude, fold_amplitude_std : float
        Amplitude at the fold and its standard deviation.
    grid : ndarray
        Wind speeds of the band.
    unstable, stable : ndarray
        First-harmonic amplitudes on the grid (NaN where absent).
    unstable_std, stable_std : ndarray
        Their standard deviations.
    fit : NonlinearFit
        The fit.

    Examples
    --------
    >>> from normalform.oracles import typical_section
    >>> rig = typical_section()  # a two-dof typical section, quasi-steady aero: a stand-in for the rig
    >>> import numpy as np
    >>> from normalform.identify import NormalFormForward, fit_lco_amplitudes, lco_measurements
    >>> fw = NormalFormForward(rig)  # order 3, symbolic k_a2, k_a3
    >>> U = np.array([11.0, 11.4, 11.8, 12.1])  # synthetic unstable LCOs below U_f = 12.39 m/s
    >>> meas = lco_measurements(U, fw(U, 750.0, 5000.0) * np.array([1.01, 0.99, 1.005, 0.995]))
    >>> from normalform.identify import predict_branch
    >>> pred = predict_branch(fit_lco_amplitudes(rig, meas, fw), grid=[11.0, 12.0], to=13.0)
    >>> round(pred.fold_speed, 2), pred.fold_speed_std  # order 3: only l1 known, no band
    (10.39, inf)
    """

    branch: Any = field(repr=False)
    fold_speed: float
    fold_speed_std: float
    fold_amplitude: float
    fold_amplitude_std: float
    grid: np.ndarray = field(repr=False)
    unstable: np.ndarray = field(repr=False)
    stable: np.ndarray = field(repr=False)
    unstable_std: np.ndarray = field(repr=False)
    stable_std: np.ndarray = field(repr=False)
    fit: Any = field(repr=False)

    def stable_at(self, U: float) -> tuple[float, float]:
        """The stable amplitude and its standard deviation at the grid speed nearest ``U``.

        Parameters
        ----------
        U : float
            Wind speed (m/s).

        Returns
        -------
        tuple of float
            ``(amplitude, std)``.
        """
        i = int(np.argmin(np.abs(self.grid - U)))
        return float(self.stable[i]), float(self.stable_std[i])

    def __repr__(self) -> str:
        return (f"BranchPrediction(fold at U = {self.fold_speed:.4f} +- {self.fold_speed_std:.4f} m/s, heave "
                f"{1e3 * self.fold_amplitude:.2f} +- {1e3 * self.fold_amplitude_std:.2f} mm; {self.fit.label})")

    def plot(self, ax=None, measured_stable=None, state_label="heave amplitude (mm)"):
        """Bifurcation diagram: branch, 2-sigma band, measured unstable LCOs (and stable ones if given).

        Parameters
        ----------
        ax : matplotlib.axes.Axes, optional
            Axes to draw in (default a new figure).
        measured_stable : tuple of array_like, optional
            ``(speeds, amplitudes)`` of measured stable LCOs.
        state_label : str, default "heave amplitude (mm)"
            Label of the amplitude axis.

        Returns
        -------
        matplotlib.figure.Figure
            The figure (not shown).
        """
        import matplotlib.pyplot as plt

        if ax is None:
            fig, ax = plt.subplots(figsize=(6, 4))
        br = self.branch
        j = br.state_index(self.fit.measurements.state)
        a = br.harmonics[:, j] * 1e3
        st = br.stable
        ax.plot(np.where(st, br.values, np.nan), np.where(st, a, np.nan), "k-", label="stable (model)")
        ax.plot(np.where(~st, br.values, np.nan), np.where(~st, a, np.nan), "k--", label="unstable (model)")
        for y, s in ((self.unstable, self.unstable_std), (self.stable, self.stable_std)):
            ok = np.isfinite(y) & np.isfinite(s)
            ax.fill_between(self.grid[ok], 1e3 * (y - 2 * s)[ok], 1e3 * (y + 2 * s)[ok], color="C0", alpha=0.25)
        m = self.fit.measurements
        ax.plot(m.wind_speed, m.amplitude * 1e3, "o", mfc="none", mec="C3", label="measured unstable (CBC)")
        if measured_stable is not None:
            ax.plot(measured_stable[0], 1e3 * np.asarray(measured_stable[1]), "o", color="C3", label="measured stable")
        band = math.isfinite(self.fold_speed_std)  # no band when only l1 is identifiable
        ax.errorbar([self.fold_speed], [1e3 * self.fold_amplitude], xerr=[2 * self.fold_speed_std] if band else None,
                    fmt="s", color="C0", ms=4, label=f"fold {self.fold_speed:.2f} $\\pm$ {2 * self.fold_speed_std:.2f} m/s "
                    "(2$\\sigma$)" if band else f"fold {self.fold_speed:.2f} m/s (no band: only l1 identifiable)")
        ax.set_xlabel("U (m/s)")
        ax.set_ylabel(state_label)
        ax.legend(fontsize=7)
        return ax.figure


def _branch_quantities(fwd: ContinuationForward, k2, k3, grid, to):
    br = fwd.branch(k2, k3, to=to, values=grid)
    j = br.state_index(fwd.state)
    lps = [s for s in br.special_points if s.kind == "LP"]
    if not lps:
        raise ConvergenceError(f"no fold on the branch at ({k2:g}, {k3:g}) up to U = {to:g}.")
    lp = lps[0]
    uns = np.full(grid.size, np.nan)
    stb = np.full(grid.size, np.nan)
    for s in br.special_points:
        if s.kind != "UZ":
            continue
        i = int(np.argmin(np.abs(grid - s.value)))
        if s.index < lp.index:
            uns[i] = br.harmonics[s.index, j]
        elif np.isnan(stb[i]):
            stb[i] = br.harmonics[s.index, j]
    return br, np.concatenate([[lp.value, br.harmonics[lp.index, j]], uns, stb])


def predict_branch(fit: NonlinearFit, grid=None, to: float | None = None, rel_step: float = 1e-4,
                   forward: ContinuationForward | None = None, **settings) -> BranchPrediction:
    """Continue the identified model through the fold and propagate the parameter covariance.

    The band is the delta method on central differences in the fit coordinates ``(k2, l1)``
    (both identifiable fits only; an order-3 normal-form fit fixes only ``l1``, so its fold is
    undetermined: the band is infinite, use :meth:`NonlinearFit.band` and sweep ``k2``).

    Parameters
    ----------
    fit : NonlinearFit
        The fit of (5.14).
    grid : array_like, optional
        Wind speeds of the band (default 25 points between the fold and the flutter speed).
    to : float, optional
        End of the continuation (default ``U_f + 0.5``).
    rel_step : float, default 1e-4
        Relative step of the central differences.
    forward : ContinuationForward, optional
        Continuation forward model to reuse (default the fit's, or one built from it).
    **settings
        Options of a :class:`ContinuationForward` built here.

    Returns
    -------
    BranchPrediction
        Branch, fold and bands.

    Raises
    ------
    ConvergenceError
        No fold on the branch up to ``to``.

    Examples
    --------
    >>> from normalform.oracles import typical_section
    >>> rig = typical_section()  # a two-dof typical section, quasi-steady aero: a stand-in for the rig
    >>> import numpy as np
    >>> from normalform.identify import NormalFormForward, fit_lco_amplitudes, lco_measurements
    >>> fw = NormalFormForward(rig)  # order 3, symbolic k_a2, k_a3
    >>> U = np.array([11.0, 11.4, 11.8, 12.1])  # synthetic unstable LCOs below U_f = 12.39 m/s
    >>> meas = lco_measurements(U, fw(U, 750.0, 5000.0) * np.array([1.01, 0.99, 1.005, 0.995]))
    >>> from normalform.identify import predict_branch
    >>> pred = predict_branch(fit_lco_amplitudes(rig, meas, fw), grid=[11.0, 12.0], to=13.0)
    >>> pred  # doctest: +ELLIPSIS
    BranchPrediction(fold at U = 10.39... m/s, heave 12.5... mm; normal form (classical, order 3))
    """
    if forward is None:
        fwd = fit.forward if isinstance(fit.forward, ContinuationForward) else ContinuationForward(
            fit.forward.model, fit.forward.symbolic, fit.measurements.state, hopf=getattr(fit.forward, "hopf", None),
            l1_map=fit.forward._l1, **settings)
    else:
        fwd = forward
    Uf = fwd.hopf.value
    to = float(Uf + 0.5 if to is None else to)
    if grid is None:
        br0, _ = _branch_quantities(fwd, *fit.estimate, np.array([]), to)
        lp = [s for s in br0.special_points if s.kind == "LP"][0].value
        grid = np.round(np.linspace(lp + 0.02, Uf - 0.02, 25), 6)
    grid = np.asarray(grid, dtype=float)
    br, q0 = _branch_quantities(fwd, *fit.estimate, grid, to)
    m = fwd._l1
    if fit.identifiable:
        cols = []
        for i in range(2):
            h = rel_step * max(abs(fit.u[i]), 1.0 if i == 0 else 1e-300)
            up, dn = fit.u.copy(), fit.u.copy()
            up[i] += h
            dn[i] -= h
            _, qp = _branch_quantities(fwd, up[0], m.k3(up[0], up[1]), grid, to)
            _, qm = _branch_quantities(fwd, dn[0], m.k3(dn[0], dn[1]), grid, to)
            cols.append((qp - qm) / (2 * h))
        G = np.column_stack(cols)
        var = np.einsum("ij,jk,ik->i", G, fit.u_covariance, G)
        sd = np.sqrt(np.maximum(var, 0))
    else:
        sd = np.full(q0.size, np.inf)
    n = grid.size
    return BranchPrediction(branch=br, fold_speed=float(q0[0]), fold_speed_std=float(sd[0]),
                            fold_amplitude=float(q0[1]), fold_amplitude_std=float(sd[1]), grid=grid,
                            unstable=q0[2:2 + n], stable=q0[2 + n:], unstable_std=sd[2:2 + n], stable_std=sd[2 + n:],
                            fit=fit)
