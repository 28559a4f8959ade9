"""Robust continuation-based fit of nonlinear coefficients to measured unstable LCOs (paper 001, (5.13)).

The forward model maps the coefficients ``theta`` of a structure (:mod:`._structure`; the
paper's ``k_a2, k_a3`` by default) to the first-harmonic heave amplitudes of the *unstable*
periodic orbits at the measured wind speeds, computed by collocation continuation from the
model's Hopf point (:func:`normalform.continue_from_hopf`; the orbits are located exactly at the
measured speeds, ``values=``).  The least-squares problem (5.13)

    min_theta  sum_i (A(s U_i; theta) - A_i)^2

(``s`` the wind-speed normalisation of the calibration, 1 otherwise) is solved by a
trust-region Gauss-Newton method (:func:`scipy.optimize.least_squares`, ``trf``, finite-difference
Jacobian with steps scaled to each coefficient).  What makes it robust:

* **Start from the order-3 band.**  At order 3 the amplitude is
  ``A = 2 |q_h| sqrt(Re lambda' (U_f - U) / (omega l1))`` (Kuznetsov's normalisation), so the data
  fix ``l1`` by linear least squares in ``l1^-1/2``.  The order-3 normal form of the structure
  gives ``l1(theta)`` (quadratic in ``k_a2``, linear in the cubic terms); the starts are points
  of the band ``l1(theta) = l1_hat``: ``k_a2`` on a grid, the first cubic coefficient solved
  from ``l1``, others 0.
* **Multi-start.**  Each start is evaluated once; the fit begins at the best *feasible* one (all
  measured speeds on the unstable branch).
* **Homotopy in the data.**  When no start is feasible for all records, the fit starts on the
  records nearest the flutter speed (where the normal form is accurate) and adds the lower
  speeds one at a time, each fit starting from the last.
* **Every evaluation protected.**  A failed or infeasible continuation is a large residual,
  never an abort: a measured speed below the branch's fold is predicted as the fold amplitude
  growing steeply with the distance below the fold (doubling every 0.5 % of the flutter speed;
  continuous at the fold, so the optimiser sees the way back, and steep, so that no optimum lies
  outside the feasible region); no unstable branch at all (a supercritical point) is a flat
  ``10 max A``.

Uncertainty: the Gauss-Newton covariance ``s^2 (J^T J)^+`` from the SVD of the column-scaled
Jacobian (:mod:`._lsq`), and profile-likelihood intervals: the coefficient's values whose
profile ``min_{others} RSS`` stays below ``RSS_min + k^2 s^2`` with ``s^2 = RSS_min / (M - p)``
(``k = 2``: the level of the delta-method ``+- 2 sigma``, so the two agree for a linear model
and differ by the nonlinearity; :meth:`BranchFit.profile_end`).  The fold's interval is the
range of the fold over points on the boundary of that likelihood-ratio region: the ends of the
coefficients' profiles and the two points along the fold's delta-method extremal direction.  With few records the two kinds differ a lot: on the rig's five
model-1 LCOs the delta method gives ``k_a2`` to +-10 %, while the profile reaches ``k_a2 = 0``.

Symmetry: the rig is symmetric under ``(h, alpha, w) -> -(h, alpha, w)`` with the even-power
coefficients changing sign, so amplitudes fix ``k_a2`` only up to its sign; the fit reports
``k_a2 >= 0``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from typing import Any, Mapping, Sequence

import numpy as np
import scipy.optimize as sopt
import sympy as sp

from .._frozen import FrozenResult
from ..errors import (ConvergenceError, DataError, FlutterSpeedMismatchError, InfeasibleStartError, ModelError,
                      NormalFormError, ParameterError)
from ..convention import CONVENTION
from ._data import LCOMeasurements
from ._lsq import scaled_gauss_newton
from ._flutter import find_hopf
from ..equilibria._hopf_point import refine_hopf
from ..continuation import ContinuationError, continue_from_hopf
from ..forms._classical import normal_form
from ..model._kernels import compile_expressions
from ..forms._simplest import simplest_normal_form
from ..errors import DegenerateError
from ._structure import augment_model, parse_term
from ._progress import TaskReporter
from ..progress import Progress

__all__ = ["LCOEvaluation", "BranchForward", "KernelForward", "BranchFit", "LCOPrediction", "fit_lco_branch",
           "order3_band", "Order3Band", "predict_lco_branch"]

#: Continuation settings of the forward model (coarse mesh: the first harmonic converges fast).
FORWARD_SETTINGS = dict(ntst=16, ncol=4, ds=0.1, ds_max=2.0, adapt=0)


# ---------------------------------------------------------------------- evaluations
@dataclass(repr=False, frozen=True)
class LCOEvaluation(FrozenResult):
    """One forward evaluation of the fit (5.13) of paper 001 at the measured speeds.

    Parameters
    ----------
    speeds : ndarray
        Model speeds (``scale * U``).
    amplitude : ndarray
        First-harmonic amplitudes on the unstable branch (NaN where there is none).
    fold_speed, fold_amplitude : float
        The first fold of the branch (model speed; NaN if not reached).
    hopf_speed : float
        The Hopf (flutter) speed of the evaluated model.
    ok : bool
        A branch was computed.
    message : str
        Why not, or ``""``.

    Examples
    --------
    >>> from normalform.oracles import typical_section
    >>> rig = typical_section()  # a two-dof typical section, quasi-steady aero: a stand-in for the rig
    >>> import numpy as np
    >>> from normalform.identify import BranchForward, fit_lco_branch, lco_measurements
    >>> soft = rig.with_defaults(k_a2=0.0)  # a softening cubic pitch spring only
    >>> U = np.array([11.0, 11.4, 11.8, 12.1])  # synthetic unstable LCOs below U_f = 12.39 m/s
    >>> A = BranchForward(soft, ["k_a3"]).unstable([-8000.0], U).amplitude
    >>> meas = lco_measurements(U, A * np.array([1.01, 0.99, 1.005, 0.995]))
    >>> ev = BranchForward(soft, ["k_a3"]).unstable([-8000.0], U)
    >>> ev.feasible, round(ev.hopf_speed, 4)
    (True, 12.3867)
    """

    speeds: np.ndarray
    amplitude: np.ndarray
    fold_speed: float = math.nan
    fold_amplitude: float = math.nan
    hopf_speed: float = math.nan
    ok: bool = True
    message: str = ""

    @property
    def feasible(self) -> bool:
        """Every measured speed lies on the computed unstable branch.

        Returns
        -------
        bool
            True when the branch was computed and covers every speed.
        """
        return bool(self.ok and np.all(np.isfinite(self.amplitude)))

    def predicted(self, measured) -> np.ndarray:
        """Return the amplitudes with the continuous penalty where the branch misses a speed.

        A speed below the fold is predicted as the fold amplitude growing steeply with the distance
        below the fold (doubling every 0.5 % of the flutter speed); a speed at or above the flutter
        speed as 0; no branch at all as ``10 max A``.

        Parameters
        ----------
        measured : array_like
            The measured amplitudes (for the size of the penalty).

        Returns
        -------
        ndarray
            The amplitudes entering the residual.
        """
        A = np.asarray(measured, dtype=float)
        big = 10.0 * float(np.max(A)) + 1e-3
        if not self.ok:
            return np.full(A.shape, big)
        out = np.array(self.amplitude, dtype=float)
        miss = ~np.isfinite(out)
        if not miss.any():
            return out
        if math.isfinite(self.fold_speed) and math.isfinite(self.fold_amplitude):
            dU = 0.005 * max(abs(self.hopf_speed), 1.0) if math.isfinite(self.hopf_speed) else 0.1
            below = miss & (self.speeds < self.fold_speed)
            out[below] = self.fold_amplitude * (1.0 + (self.fold_speed - self.speeds[below]) / dU)
            above = miss & ~below & np.isfinite(self.hopf_speed) & (self.speeds >= self.hopf_speed)
            out[above] = 0.0
            out[~np.isfinite(out)] = big
        else:
            above = miss & (math.isfinite(self.hopf_speed)) & (self.speeds >= self.hopf_speed)
            out[above] = 0.0
            out[~np.isfinite(out)] = big
        return out


@dataclass(frozen=True)
class BranchQuantities:
    """A full branch (Hopf -> fold -> stable branch) evaluated at given speeds (model units)."""

    speeds: np.ndarray
    unstable: np.ndarray
    stable: np.ndarray
    fold_speed: float
    fold_amplitude: float
    hopf_speed: float
    branch: Any = field(repr=False, default=None)
    message: str = ""

    def vector(self) -> np.ndarray:
        return np.concatenate([[self.fold_speed, self.fold_amplitude], self.unstable, self.stable])


class BranchForward:
    """LCO amplitudes by continuation of the full model, every evaluation protected.

    The continuation forward model of the fit (5.13) of paper 001: each evaluation runs
    :func:`normalform.continue_from_hopf` from the Hopf point with the coefficients set, and
    locates the orbits at exactly the measured speeds.  ``extra`` parameter values (e.g. a
    calibrated ``rho``) change the linear part: the Hopf point is then refined by Newton from
    the cached one.

    Parameters
    ----------
    model : System
        The model, with the structure's terms.
    names : sequence of str
        The fitted coefficients.
    state : str, default "h"
        Measured state; amplitudes are its first harmonic.
    hopf : HopfPoint, optional
        Hopf point of the model (independent of the nonlinear coefficients); default found.
    settings : mapping, optional
        Continuation settings (default ``ntst=16, ncol=4, ds=0.1, ds_max=2.0, adapt=0``).
    bracket : sequence of two floats, optional
        Hopf bracket when ``hopf`` is not given.

    Raises
    ------
    ParameterError
        A name is not a parameter of the model.

    See Also
    --------
    KernelForward : the normal-form forward model (fast, accurate near the Hopf point only).

    Examples
    --------
    >>> from normalform.oracles import typical_section
    >>> rig = typical_section()  # a two-dof typical section, quasi-steady aero: a stand-in for the rig
    >>> import numpy as np
    >>> from normalform.identify import BranchForward, fit_lco_branch, lco_measurements
    >>> soft = rig.with_defaults(k_a2=0.0)  # a softening cubic pitch spring only
    >>> U = np.array([11.0, 11.4, 11.8, 12.1])  # synthetic unstable LCOs below U_f = 12.39 m/s
    >>> A = BranchForward(soft, ["k_a3"]).unstable([-8000.0], U).amplitude
    >>> meas = lco_measurements(U, A * np.array([1.01, 0.99, 1.005, 0.995]))
    >>> np.round(1e3 * A, 3).tolist()
    [6.376, 5.397, 4.192, 2.951]
    """

    kind = "continuation"

    def __init__(self, model, names: Sequence[str], state: str = "h", hopf=None, settings: Mapping | None = None,
                 bracket=None):
        self.model, self.names, self.state = model, tuple(names), state
        for n in self.names:
            if n not in model.parameter_names:
                raise model._unknown_parameter(n, "fitted coefficient")
        self.hopf = hopf if hopf is not None else find_hopf(model, bracket=bracket)
        self.settings = {**FORWARD_SETTINGS, **dict(settings or {})}
        self._hopf_cache = {(): self.hopf}
        self.linear = _linear_names(model, self.names)
        self.calls = 0
        self.failures = 0
        self.time = 0.0

    def __repr__(self) -> str:
        return f"BranchForward({self.model.name}, {list(self.names)}, state {self.state!r}; {self.calls} runs)"

    def _split(self, theta, extra):
        """``(nonlinear values, extra with the fitted linear values)``: a fitted linear parameter (a
        calibration factor such as ``rho``) moves the Hopf point, the nonlinear ones do not."""
        nl, ex = {}, dict(extra or {})
        for n, v in zip(self.names, theta):
            (ex if n in self.linear else nl)[n] = float(v)
        return nl, ex

    def hopf_for(self, extra: Mapping[str, float] | None = None):
        """The Hopf point at changed linear parameters ``extra`` (refined from the cached one).

        Parameters
        ----------
        extra : mapping of str to float, optional
            Values of linear parameters (e.g. ``rho``).

        Returns
        -------
        HopfPoint
            The Hopf point.
        """
        key = tuple(sorted((extra or {}).items()))
        if key not in self._hopf_cache:
            hp0 = self.hopf
            self._hopf_cache[key] = refine_hopf(self.model, hp0.parameter, hp0.value,
                                                parameter_values={**dict(hp0.parameter_values), **dict(extra or {})},
                                                guess=hp0.equilibrium, omega=hp0.omega)
        return self._hopf_cache[key]

    def _start(self, theta, extra):
        nl, ex = self._split(theta, extra)
        hp = self.hopf_for(ex)
        return replace(hp, parameter_values={**dict(hp.parameter_values), **nl})

    def _continue(self, theta, window, values, extra, max_steps):
        """One protected run in the parameter ``window`` (it stops, complete, at either end)."""
        t0 = time.perf_counter()
        self.calls += 1
        msg = ""
        try:
            hp = self._start(theta, extra)
            br = continue_from_hopf(self.model, hp, window=window, values=tuple(float(v) for v in values),
                                    max_steps=max_steps, **self.settings)
        except ContinuationError as exc:
            br, msg = exc.branch, str(exc)
        except (NormalFormError, np.linalg.LinAlgError, FloatingPointError, ValueError, ZeroDivisionError) as exc:
            br, msg = None, f"{type(exc).__name__}: {exc}"
        if br is None or len(br) < 2:
            self.failures += 1
        self.time += time.perf_counter() - t0
        return br, msg

    def unstable(self, theta, speeds, *, scale: float = 1.0, extra: Mapping[str, float] | None = None) -> LCOEvaluation:
        """Compute the amplitudes on the unstable branch at measured ``speeds`` (model speeds ``scale * speeds``).

        Parameters
        ----------
        theta : array_like
            Values of the fitted coefficients.
        speeds : array_like
            Measured wind speeds.
        scale : float, default 1.0
            Model speed per measured speed.
        extra : mapping of str to float, optional
            Other parameter values.

        Returns
        -------
        LCOEvaluation
            Amplitudes (NaN off the branch) with the fold and Hopf speeds.
        """
        U = scale * np.atleast_1d(np.asarray(speeds, dtype=float))
        try:
            Uf = float(self.hopf_for(self._split(theta, extra)[1]).value)
        except NormalFormError as exc:
            return LCOEvaluation(U, np.full(U.size, np.nan), ok=False, message=str(exc))
        inside = U[U < Uf]
        if inside.size == 0:
            return LCOEvaluation(U, np.full(U.size, np.nan), hopf_speed=Uf, ok=True,
                                 message="every speed is at or above the flutter speed")
        target = float(inside.min()) - 0.02 * max(1.0, float(np.ptp(inside)))
        # window [target, U_f]: down to below the slowest LCO, or through a fold and back up to U_f
        br, msg = self._continue(theta, (target, Uf), np.unique(inside), extra, self.settings.get("max_steps", 150))
        if br is None or len(br) < 2:
            return LCOEvaluation(U, np.full(U.size, np.nan), hopf_speed=Uf, ok=False, message=msg)
        j = br.state_index(self.state)
        lp = [s for s in br.special_points if s.kind == "LP"]
        first = lp[0].index if lp else len(br)
        amp = {}
        for s in br.special_points:
            if s.kind == "UZ" and s.index < first:
                amp.setdefault(round(s.value, 9), float(br.harmonics[s.index, j]))
        out = np.array([amp.get(round(u, 9), np.nan) for u in U])
        # the unstable branch must come down from the Hopf point (a subcritical bifurcation)
        if len(br) > 1 and br.values[1] > Uf and not amp:
            msg = msg or "the branch leaves the Hopf point towards higher speeds (supercritical)"
        return LCOEvaluation(U, out, fold_speed=float(lp[0].value) if lp else math.nan,
                             fold_amplitude=float(br.harmonics[lp[0].index, j]) if lp else math.nan,
                             hopf_speed=Uf, ok=True, message=msg)

    def full(self, theta, speeds, *, scale: float = 1.0, extra: Mapping[str, float] | None = None,
             to: float | None = None) -> BranchQuantities:
        """The branch from the Hopf point through the fold and back up; orbits at ``scale * speeds``.

        Parameters
        ----------
        theta : array_like
            Values of the fitted coefficients.
        speeds : array_like
            Measured wind speeds.
        scale : float, default 1.0
            Model speed per measured speed.
        extra : mapping of str to float, optional
            Other parameter values.
        to : float, optional
            End of the continuation (default 0.5 above the larger of the flutter speed and the
            speeds).

        Returns
        -------
        BranchQuantities
            Unstable and stable amplitudes at the speeds, fold and Hopf speeds.
        """
        U = scale * np.atleast_1d(np.asarray(speeds, dtype=float))
        hp = self.hopf_for(self._split(theta, extra)[1])
        Uf = float(hp.value)
        top = float(max(Uf, U.max() if U.size else Uf)) + 0.5 if to is None else float(to)
        low = min(0.3 * Uf, float(U.min()) - 1.0) if U.size else 0.3 * Uf
        # window [low, top]: down from U_f through the fold and back up past the fastest speed
        br, msg = self._continue(theta, (low, top), np.unique(U), extra, self.settings.get("max_steps_full", 400))
        nan = np.full(U.size, np.nan)
        if br is None or len(br) < 2:
            return BranchQuantities(U, nan, nan.copy(), math.nan, math.nan, Uf, None, msg)
        j = br.state_index(self.state)
        lp = [s for s in br.special_points if s.kind == "LP"]
        first = lp[0].index if lp else None
        uns, stb = nan.copy(), nan.copy()
        key = {round(u, 9): k for k, u in enumerate(U)}
        for s in br.special_points:
            if s.kind != "UZ":
                continue
            k = key.get(round(s.value, 9))
            if k is None:
                for kk, u in enumerate(U):
                    if abs(u - s.value) <= 1e-7 * max(1.0, abs(u)):
                        k = kk
            if k is None:
                continue
            a = float(br.harmonics[s.index, j])
            if bool(br.stable[s.index]):
                if np.isnan(stb[k]):
                    stb[k] = a
            elif first is None or s.index < first:
                if np.isnan(uns[k]):
                    uns[k] = a
        return BranchQuantities(U, uns, stb, float(lp[0].value) if lp else math.nan,
                                float(br.harmonics[lp[0].index, j]) if lp else math.nan, Uf, br, msg)


def _linear_names(model, names) -> tuple:
    """Those of ``names`` that enter the linearisation at the origin (they move the Hopf point)."""
    zero = {x: 0 for x in model.states}
    J = model.jacobian.xreplace(zero)
    syms = {s.name for s in J.free_symbols}
    return tuple(n for n in names if n in syms)


class KernelForward:
    """LCO amplitudes from the lambdified normal form of the structure (``"normal-form"`` / ``"simplest"``).

    The classical Hopf normal form of order ``order`` (``normal_form(model, order,
    symbolic=names).lco().kernel("amplitude", state)``; at order 3 the corrected (5.12) of
    paper 001), or P. Yu's simplest normal form; NaN where the normal form has no LCO.
    Milliseconds per evaluation, accurate near the Hopf point only; the fold and the stable
    branch are always predicted by continuation.

    Parameters
    ----------
    model : System
        The model with the structure's terms.
    names : sequence of str
        The fitted coefficients.
    state : str, default "h"
        Measured state.
    hopf : HopfPoint, optional
        Hopf point of the model; default found.
    order : int, default 5
        Order of the normal form.
    form : {"classical", "simplest"}, default "classical"
        Which normal form.
    bracket : sequence of two floats, optional
        Hopf bracket when ``hopf`` is not given.

    Examples
    --------
    >>> from normalform.oracles import typical_section
    >>> rig = typical_section()  # a two-dof typical section, quasi-steady aero: a stand-in for the rig
    >>> import numpy as np
    >>> from normalform.identify import BranchForward, fit_lco_branch, lco_measurements
    >>> soft = rig.with_defaults(k_a2=0.0)  # a softening cubic pitch spring only
    >>> U = np.array([11.0, 11.4, 11.8, 12.1])  # synthetic unstable LCOs below U_f = 12.39 m/s
    >>> A = BranchForward(soft, ["k_a3"]).unstable([-8000.0], U).amplitude
    >>> meas = lco_measurements(U, A * np.array([1.01, 0.99, 1.005, 0.995]))
    >>> from normalform.identify._branchfit import KernelForward  # internal: fit_lco_branch(forward="normal-form")
    >>> kf = KernelForward(soft, ["k_a3"], order=3)
    >>> np.round(1e3 * kf.unstable([-8000.0], U).amplitude, 3).tolist()
    [6.535, 5.512, 4.25, 2.971]
    """

    kind = "normal_form"

    def __init__(self, model, names: Sequence[str], state: str = "h", hopf=None, order: int = 5,
                 form: str = "classical", bracket=None):
        self.model, self.names, self.state, self.order, self.form = model, tuple(names), state, int(order), form
        self.hopf = hopf if hopf is not None else find_hopf(model, bracket=bracket)
        self._kernels: dict = {}
        self._hopf_cache = {(): self.hopf}
        self.linear = _linear_names(model, self.names)
        self.calls = 0
        self.failures = 0
        self.time = 0.0
        self._kernel(())

    def __repr__(self) -> str:
        return f"KernelForward({self.form}, order {self.order}, {list(self.names)})"

    def hopf_for(self, extra=None):
        """The Hopf point at changed linear parameters ``extra`` (refined from the cached one).

        Parameters
        ----------
        extra : mapping of str to float, optional
            Values of linear parameters (e.g. ``rho``).

        Returns
        -------
        HopfPoint
            The Hopf point.
        """
        return BranchForward.hopf_for(self, extra)

    def _kernel(self, key):
        if key in self._kernels:
            return self._kernels[key]

        m = self.model.with_defaults(**dict(key)) if key else self.model
        hp = self.hopf_for(dict(key))
        sym = ",".join(n for n in self.names if n not in self.linear)
        if self.form == "classical":
            nf = normal_form(m, self.order, symbolic=sym, hopf=hp)
            k = nf.lco().kernel("amplitude", self.state)
        elif self.form == "simplest":
            snf = simplest_normal_form(m, self.order, symbolic=sym, hopf=hp)
            syms = list(snf.symbolic)
            e = snf.harmonic_amplitude_squared_series(self.state)
            mu = [x for x in e.free_symbols if x not in set(syms)]
            P = sp.Symbol("P_", real=True)
            e = e.xreplace({mu[0]: P - sp.Float(snf.hopf.value, 17)}) if mu else e
            kern = compile_expressions([sp.sqrt(e)], [P, *syms], "snf.harmonic_amplitude")
            order_names = [x.name for x in syms]

            def k(U, **vals):
                with np.errstate(invalid="ignore"):
                    out = kern(np.asarray(U, dtype=float), *[np.asarray(vals[nm], dtype=float) for nm in order_names])[0]
                return np.where(np.abs(np.imag(out)) <= 1e-12 * (1 + np.abs(out)), np.real(out), np.nan)
        else:
            raise ParameterError(f"form must be 'classical' or 'simplest', got {self.form!r}.")
        self._kernels[key] = (k, float(hp.value))
        return self._kernels[key]

    def unstable(self, theta, speeds, *, scale: float = 1.0, extra=None) -> LCOEvaluation:
        """Normal-form amplitudes at measured ``speeds`` (model speeds ``scale * speeds``).

        Parameters
        ----------
        theta : array_like
            Values of the fitted coefficients.
        speeds : array_like
            Measured wind speeds.
        scale : float, default 1.0
            Model speed per measured speed.
        extra : mapping of str to float, optional
            Other parameter values.

        Returns
        -------
        LCOEvaluation
            Amplitudes (NaN where the normal form has no LCO or at and above the flutter speed).
        """
        t0 = time.perf_counter()
        self.calls += 1
        U = scale * np.atleast_1d(np.asarray(speeds, dtype=float))
        nl, ex = BranchForward._split(self, theta, extra)
        try:
            k, Uf = self._kernel(tuple(sorted(ex.items())))
            with np.errstate(invalid="ignore", divide="ignore"):
                a = np.asarray(k(U, **nl), dtype=float)
        except (NormalFormError, FloatingPointError, ValueError, ZeroDivisionError) as exc:
            self.failures += 1
            return LCOEvaluation(U, np.full(U.size, np.nan), ok=False, message=str(exc))
        a = np.where(np.isfinite(a) & (a > 0) & (U < Uf), a, np.nan)
        self.time += time.perf_counter() - t0
        return LCOEvaluation(U, a, hopf_speed=Uf, ok=True)

    def full(self, *args, **kwargs):  # pragma: no cover - the pipeline predicts by continuation
        """Not available: the normal-form forward model predicts only unstable amplitudes.

        Parameters
        ----------
        *args, **kwargs
            Ignored.

        Returns
        -------
        None
            Never returns.

        Raises
        ------
        ModelError
            Always; use :meth:`BranchForward.full`.
        """
        raise ModelError("the normal-form forward model predicts only unstable amplitudes; use BranchForward.full.")


# ---------------------------------------------------------------------- order-3 band
@dataclass(frozen=True)
class Order3Band:
    """The order-3 estimate: ``l1`` from the amplitudes, and ``l1(theta)`` of the structure.

    ``A_i = g_i / sqrt(l1)`` with ``g = 2 |q_h| sqrt(Re lambda' (U_f - U) / omega)`` (Kuznetsov's
    normalisation); ``l1_hat = (g.g / g.A)^2`` (linear least squares in ``l1^-1/2``).
    """

    l1: float
    l1_std: float
    g: np.ndarray = field(repr=False)
    rss: float = field(repr=False)
    polynomial: Any = field(repr=False)
    symbols: tuple = field(repr=False)

    def l1_of(self, values: Mapping[str, float]) -> float:
        return float(self.polynomial.xreplace({s: float(values.get(s.name, 0.0)) for s in self.symbols}))

    def coefficient(self, name: str, power: int, at: Mapping[str, float] | None = None) -> float:
        s = next(x for x in self.symbols if x.name == name)
        e = sp.expand(self.polynomial).coeff(s, power)
        return float(e.xreplace({x: float((at or {}).get(x.name, 0.0)) for x in self.symbols if x is not s}))


def order3_band(model, hopf, meas: LCOMeasurements, names: Sequence[str], *, scale: float = 1.0,
                state: str = "h") -> Order3Band:
    """The order-3 estimate of ``l1`` from the amplitudes, and ``l1(theta)`` of the structure.

    At order 3, ``A_i = g_i / sqrt(l1)`` with ``g = 2 |q_h| sqrt(Re lambda' (U_f - U) / omega)``
    (Kuznetsov's normalisation; the corrected (5.12) of paper 001), so
    ``l1_hat = (g.g / g.A)^2`` by linear least squares in ``l1^-1/2``; ``l1(theta)`` is the
    first Lyapunov coefficient of the order-3 normal form with ``names`` (and the cubic
    companions of quintic terms) symbolic.  The start band of :func:`fit_lco_branch`.

    Parameters
    ----------
    model : System
        The model with the structure's terms.
    hopf : HopfPoint
        Its Hopf point.
    meas : LCOMeasurements
        Unstable LCOs.
    names : sequence of str
        The coefficients of the structure.
    scale : float, default 1.0
        Model speed per measured speed.
    state : str, default "h"
        Measured state.

    Returns
    -------
    Order3Band
        ``l1``, its standard deviation and the polynomial ``l1(theta)``.

    Raises
    ------
    FlutterSpeedMismatchError
        A measured (model) speed is at or above the model's flutter speed: an unstable LCO of a
        subcritical Hopf point cannot exist there.
    DegenerateError
        The measured amplitudes give no positive ``l1`` (not a subcritical family).

    Examples
    --------
    >>> import normalform as nf
    >>> from normalform.oracles import typical_section
    >>> rig = typical_section()  # a two-dof typical section, quasi-steady aero: a stand-in for the rig
    >>> import numpy as np
    >>> from normalform.identify import BranchForward, fit_lco_branch, lco_measurements
    >>> soft = rig.with_defaults(k_a2=0.0)  # a softening cubic pitch spring only
    >>> U = np.array([11.0, 11.4, 11.8, 12.1])  # synthetic unstable LCOs below U_f = 12.39 m/s
    >>> A = BranchForward(soft, ["k_a3"]).unstable([-8000.0], U).amplitude
    >>> meas = lco_measurements(U, A * np.array([1.01, 0.99, 1.005, 0.995]))
    >>> from normalform.identify._branchfit import order3_band  # internal: the start of fit_lco_branch
    >>> band = order3_band(soft, nf.hopf_point(soft), meas, ["k_a3"])
    >>> round(band.l1, 3), round(band.l1_of({"k_a3": -8000.0}), 3)
    (0.443, 0.427)
    """
    U = scale * meas.wind_speed
    Uf = float(hopf.value)
    if np.any(U >= Uf):
        bad = meas.wind_speed[U >= Uf]
        raise FlutterSpeedMismatchError(
            f"the measured unstable LCOs at {', '.join(f'{u:g}' for u in bad)} m/s lie at or above the model's flutter "
            f"speed {Uf / scale:.4g} m/s, where the model has no unstable LCO: the linear model's flutter speed is too "
            f"low. Calibrate it to the CBC flutter speed (identify run --calibration aero-factor or wind-speed), or "
            f"check the linear identification (--free).")
    j = hopf.system.state_names.index(state)
    lam = complex(hopf.eigenvalue_derivative)
    g = 2 * abs(hopf.q[j]) * np.sqrt(np.maximum(lam.real * (Uf - U) / hopf.omega, 0.0))
    A = meas.amplitude
    s = float(g @ A / (g @ g))
    if not s > 0:
        raise DegenerateError("the order-3 fit of the LCO amplitudes gives no positive l1; are the LCOs unstable "
                              "(a subcritical Hopf point)?")
    r = A - g * s
    dof = max(1, A.size - 1)
    sd_s = math.sqrt(float(r @ r) / dof / float(g @ g))
    syms = [n for n in names]
    for n in names:  # cubic companions of higher odd powers, for the scales
        if n[-1].isdigit() and int(n.rsplit("_", 1)[-1][-1]) >= 5:
            comp = n[:-1] + "3"
            if comp in model.parameter_names and comp not in syms:
                syms.append(comp)
    nf = normal_form(model, 3, symbolic=",".join(syms), hopf=hopf)
    poly = sp.expand(nf.lyapunov(1))
    return Order3Band(l1=s**-2, l1_std=2 * s**-3 * sd_s, g=g, rss=float(r @ r), polynomial=poly,
                      symbols=tuple(nf.symbolic))


# ---------------------------------------------------------------------- results
@dataclass(frozen=True)
class BranchFit(FrozenResult):
    """Result of :func:`fit_lco_branch`: the estimate of (5.13) of paper 001 with its uncertainty.

    Parameters
    ----------
    names : tuple of str
        The fitted coefficients.
    estimate, stderr : ndarray
        Estimate and Gauss-Newton standard errors.
    covariance : ndarray
        ``s^2 (J^T J)^+``.
    profile : mapping
        Name -> (lower, upper) likelihood-ratio interval at 2 sigma (empty until
        :meth:`with_profile`); ``profile_points`` the parameter vectors at its ends.
    sigma, dof, rss : float, int, float
        Residual standard deviation ``sqrt(RSS / (M - p))``, ``M - p``, RSS.
    prediction, residual : ndarray
        At the measured speeds.
    jacobian, singular_values, condition, rank
        Of the column-scaled Jacobian.
    band : object
        The order-3 normal-form estimate the fit started from: ``band.l1`` and ``band.l1_std``
        identified from the amplitudes, ``band.l1_of(values)`` the structure's l1 (an
        internal record).
    starts : tuple of dict
        Every start tried, its RSS, feasible.
    start_method : str
        ``"given"``, ``"multi-start"`` or ``"homotopy"``.
    forward : BranchForward or KernelForward
        The forward model.
    scale : float
        Wind-speed normalisation.
    extra : mapping
        Other parameter values.
    model : System
        The model fitted (structure terms present).
    fixed : tuple of str
        Nonlinear coefficients held at 0.
    measurements : LCOMeasurements
        The data fitted.
    profile_points : mapping
        Name -> the parameter vectors at the ends of its profile interval and how each was
        found.
    scales : ndarray
        Scale of each coefficient (from the order-3 band; finite-difference steps).
    prior : tuple of two floats or None
        ``(U_0, sd_0)`` of a flutter-speed prior.
    residual_full : ndarray
        Residuals including the prior's row.
    nfev, elapsed, message
        Solver figures.

    Examples
    --------
    >>> from normalform.oracles import typical_section
    >>> rig = typical_section()  # a two-dof typical section, quasi-steady aero: a stand-in for the rig
    >>> import numpy as np
    >>> from normalform.identify import BranchForward, fit_lco_branch, lco_measurements
    >>> soft = rig.with_defaults(k_a2=0.0)  # a softening cubic pitch spring only
    >>> U = np.array([11.0, 11.4, 11.8, 12.1])  # synthetic unstable LCOs below U_f = 12.39 m/s
    >>> A = BranchForward(soft, ["k_a3"]).unstable([-8000.0], U).amplitude
    >>> meas = lco_measurements(U, A * np.array([1.01, 0.99, 1.005, 0.995]))
    >>> fit = fit_lco_branch(soft, meas, ["k_a3"], forward="normal-form")  # order 5
    >>> round(fit.value("k_a3"), -2), fit.names
    (-7900.0, ('k_a3',))
    >>> 1e3 * fit.rms < 0.1
    True
    """

    names: tuple
    estimate: np.ndarray
    stderr: np.ndarray
    covariance: np.ndarray = field(repr=False)
    sigma: float = field(repr=False, default=math.nan)
    dof: int = field(repr=False, default=0)
    rss: float = field(repr=False, default=math.nan)
    prediction: np.ndarray = field(repr=False, default=None)
    residual: np.ndarray = field(repr=False, default=None)
    jacobian: np.ndarray = field(repr=False, default=None)
    singular_values: np.ndarray = field(repr=False, default=None)
    condition: float = field(repr=False, default=math.nan)
    rank: int = field(repr=False, default=0)
    band: Any = field(repr=False, default=None)
    starts: tuple = field(repr=False, default=())
    start_method: str = field(repr=False, default="")
    forward: Any = field(repr=False, default=None)
    scale: float = field(repr=False, default=1.0)
    extra: Mapping = field(repr=False, default_factory=dict)
    model: Any = field(repr=False, default=None)
    fixed: tuple = field(repr=False, default=())
    measurements: Any = field(repr=False, default=None)
    profile: Mapping = field(repr=False, default_factory=dict)
    profile_points: Mapping = field(repr=False, default_factory=dict)
    scales: np.ndarray = field(repr=False, default=None)
    prior: tuple | None = field(repr=False, default=None)
    residual_full: np.ndarray = field(repr=False, default=None)
    nfev: int = field(repr=False, default=0)
    elapsed: float = field(repr=False, default=0.0)
    message: str = field(repr=False, default="")

    def value(self, name: str) -> float:
        """The estimate of one coefficient.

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

    @property
    def rms(self) -> float:
        """Root mean square of the amplitude residuals (m).

        Returns
        -------
        float
            The rms.
        """
        return float(math.sqrt(np.mean(np.asarray(self.residual) ** 2)))

    def values(self) -> dict:
        """The estimate by name.

        Returns
        -------
        dict of str to float
            Coefficient -> estimate.
        """
        return {n: float(v) for n, v in zip(self.names, self.estimate)}

    def residuals(self, theta, meas=None) -> np.ndarray:
        """Residual vector ``A(theta) - A`` (with the penalty where infeasible), and the prior's row.

        The flutter-speed prior's row is ``s_A (U_f(theta) - U_0) / sd_0`` when the fit has one.

        Parameters
        ----------
        theta : array_like
            Values of the coefficients.
        meas : LCOMeasurements, optional
            Data (default the fitted ones).

        Returns
        -------
        ndarray
            The residuals.
        """
        m = self.measurements if meas is None else meas
        ev = self.forward.unstable(theta, m.wind_speed, scale=self.scale, extra=self.extra)
        r = ev.predicted(m.amplitude) - m.amplitude
        return r if self.prior is None else np.append(r, _prior_row(ev, self.prior, m.amplitude))

    @property
    def flutter_speed(self) -> float:
        """The fitted model's flutter speed (model units; it moves when a linear parameter is fitted).

        Returns
        -------
        float
            The flutter speed.
        """
        return float(self.forward.hopf_for(self.forward._split(self.estimate, self.extra)[1]).value)

    def table(self) -> str:
        """The fit as text: figures of merit and one line per coefficient.

        Returns
        -------
        str
            A few lines.
        """
        lines = [f"{self.forward.kind} fit of {'+'.join(self.names)} to {self.measurements.n} unstable LCOs: "
                 f"rms {1e3 * self.rms:.3f} mm, sigma {1e3 * self.sigma:.3f} mm, "
                 f"dof {self.dof}, condition {self.condition:.3g}, start {self.start_method}, {self.nfev} evaluations, "
                 f"{self.elapsed:.1f} s"]
        for n, v, s in zip(self.names, self.estimate, self.stderr):
            pr = self.profile.get(n)
            ptxt = f"; profile [{pr[0]:.6g}, {pr[1]:.6g}]" if pr else ""
            lines.append(f"  {n} = {v:.6g} +- {s:.3g} (2 sigma [{v - 2 * s:.6g}, {v + 2 * s:.6g}]{ptxt})")
        if self.fixed:
            lines.append(f"  held at 0: {', '.join(self.fixed)}")
        return "\n".join(lines)

    def __repr__(self) -> str:
        return f"BranchFit({self.table()})"

    # -- profile likelihood
    def threshold(self, k: float = 2.0) -> float:
        """``RSS_min + k^2 s^2``: the likelihood-ratio region at the level of ``+- k sigma``.

        Parameters
        ----------
        k : float, default 2.0
            Number of standard deviations.

        Returns
        -------
        float
            The RSS threshold.
        """
        return float(self.rss + k**2 * self.sigma**2)

    def profile_end(self, name: str, sign: int, *, k: float = 2.0, max_points: int = 8, inner: int = 3,
                    refine: int = 1, fixed: Sequence[str] = ()):
        """One end of the profile-likelihood interval of coefficient ``name`` (``sign`` -1 or +1).

        Marches ``theta_name = t`` away from the estimate and minimises the RSS over the other
        coefficients at each ``t`` (Gauss-Newton with a Broyden-updated Jacobian, started from the
        extrapolated profile trace), until the profile RSS crosses :meth:`threshold`; the crossing
        is refined by regula falsi in ``sqrt(RSS - RSS_min)`` (until within 5 % of the threshold or
        a tenth of a standard deviation) and interpolated.  The first step goes to the delta-method
        end (``k`` standard deviations); later steps adapt to the profile's growth.  The canonical
        quadratic coefficient (``k_a2 >= 0``) stops at 0: the region then contains the mirror point.

        Parameters
        ----------
        name : str
            The profiled coefficient.
        sign : {-1, 1}
            Lower or upper end.
        k : float, default 2.0
            Level in standard deviations.
        max_points : int, default 8
            Largest number of profile points.
        inner : int, default 3
            Gauss-Newton steps per profile point.
        refine : int, default 1
            Regula-falsi refinements of the crossing.
        fixed : sequence of str, default ()
            Coefficients held at the estimate (a conditional profile).

        Returns
        -------
        end : float
            The end (``+-inf`` if unbounded).
        theta : ndarray or None
            The parameter vector there.
        how : str
            ``"crossing"``, ``"symmetry"`` (reached 0) or ``"unbounded"`` (no crossing within
            ``max_points`` or 50 standard deviations).
        """
        i = self.names.index(name)
        o = [j for j in range(len(self.names)) if j != i and self.names[j] not in fixed]
        thr = self.threshold(k)
        qstar = math.sqrt(max(thr - self.rss, 0.0))
        sd = float(self.stderr[i]) if math.isfinite(self.stderr[i]) and self.stderr[i] > 0 else float(self.scales[i])
        sym = name in self._sign_canonical()
        J = np.array(self.jacobian[:, o], dtype=float) if o and self.jacobian is not None else np.zeros((self.dof, 0))
        cov = self.covariance
        slope = (cov[o, i] / cov[i, i]) if o and cov[i, i] > 0 else np.zeros(len(o))
        t_prev, th_prev, q_prev = float(self.estimate[i]), self.estimate.copy(), 0.0
        trace = [(t_prev, th_prev.copy())]
        canon = [j for j in o if self.names[j] in self._sign_canonical()]
        step = k * sd  # the delta-method end: one point suffices for a nearly quadratic profile
        hstep = self._steps()
        sd_all = np.where(np.isfinite(self.stderr) & (self.stderr > 0), self.stderr, self.scales)
        cap = 3.0 * sd_all[o]

        def inner_min(t):
            th = th_prev.copy()
            if len(trace) >= 2:
                (t1, a1), (t2, a2) = trace[-2], trace[-1]
                th[o] = a2[o] + (a2[o] - a1[o]) * (t - t2) / (t2 - t1) if t2 != t1 else a2[o]
            else:
                th[o] = th_prev[o] + slope * (t - t_prev)
            th[canon] = np.abs(th[canon])  # the mirror point is equivalent
            th[i] = t
            r = self.residuals(th)
            rss = float(r @ r)
            if len(trace) < 2:  # no profile trace to extrapolate yet: the valley follows l1 = const
                g = self._band_guess(th, i, th_prev)
                if g is not None:
                    rg = self.residuals(g)
                    if float(rg @ rg) < rss:
                        th, r, rss = g, rg, float(rg @ rg)
            nonlocal J
            converged = not o
            fresh = False
            it = 0
            while o and it < inner:
                d = -np.linalg.lstsq(J, r, rcond=None)[0]
                big = float(np.max(np.abs(d) / cap)) if cap.size else 0.0
                if big > 1.0:
                    d = d / big  # trust region: at most 3 standard deviations per step
                improved = False
                for frac in (1.0, 0.5):
                    cand = th.copy()
                    cand[o] += frac * d
                    cand[canon] = np.abs(cand[canon])
                    rn = self.residuals(cand)
                    J = J + np.outer(rn - r - J @ (frac * d), frac * d) / max(float(frac * frac * (d @ d)), 1e-300)
                    if float(rn @ rn) < rss:
                        improved = True
                        break
                if not improved:
                    if not fresh:  # a stale (Broyden) Jacobian: a fresh one, then try again
                        for c, jo in enumerate(o):
                            e = np.zeros(th.size)
                            e[jo] = hstep[jo]
                            J[:, c] = (self.residuals(th + e) - r) / hstep[jo]
                        fresh = True
                        continue
                    converged = it > 0
                    break
                gain = (rss - float(rn @ rn)) / rss
                th, r, rss = cand, rn, float(rn @ rn)
                it += 1
                if gain < 1e-2:  # 1 % of the RSS moves the end by far less than its uncertainty
                    converged = True
                    break
            return th, rss, converged

        for _ in range(max_points):
            for attempt in range(4):
                t = t_prev + sign * step
                at_zero = bool(sym and sign < 0 and t <= 0.0)
                if at_zero:
                    t = 0.0
                th, rss, converged = inner_min(t)
                q = math.sqrt(max(rss - self.rss, 0.0))
                if q >= qstar and not converged and attempt < 2:
                    step *= 0.5  # an inner solve that failed is no evidence of a crossing: shorter step
                    continue
                break
            if q >= qstar:
                # refine the crossing (the profile need not be quadratic over a long step)
                for _ in range(refine):
                    if abs(t - t_prev) <= 0.1 * sd or q - qstar <= 0.05 * qstar:
                        break
                    w = (qstar - q_prev) / (q - q_prev) if q > q_prev else 0.5
                    tm = t_prev + min(max(w, 0.1), 0.9) * (t - t_prev)
                    trace.append((t_prev, th_prev.copy()))
                    thm, rssm, _ = inner_min(tm)
                    qm = math.sqrt(max(rssm - self.rss, 0.0))
                    if qm >= qstar:
                        t, th, q = tm, thm, qm
                    else:
                        t_prev, th_prev, q_prev = tm, thm, qm
                w = (qstar - q_prev) / (q - q_prev) if q > q_prev else 1.0
                end = t_prev + w * (t - t_prev)
                return float(end), th_prev + w * (th - th_prev), "crossing"
            if at_zero:
                return 0.0, th, "symmetry"
            if abs(t - self.estimate[i]) > 50 * sd:
                break
            dq = (q - q_prev) / step
            step = float(np.clip(1.2 * (qstar - q) / dq, 0.5 * step, 2 * step)) if dq > 0 else 2 * step
            t_prev, th_prev, q_prev = t, th, q
            trace.append((t, th.copy()))
        return (math.inf if sign > 0 else -math.inf), None, "unbounded"

    def refit_without(self, mask, *, iterations: int = 4, tol: float = 1e-3):
        """The fit to the records ``mask``, from the estimate (for leave-one-out).

        Gauss-Newton steps with a Broyden-updated Jacobian (one forward run per step; the final
        Jacobian's accuracy does not matter for the minimiser).

        Parameters
        ----------
        mask : array_like of bool
            The records kept.
        iterations : int, default 4
            Largest number of steps.
        tol : float, default 1e-3
            Relative step size at which to stop.

        Returns
        -------
        theta : ndarray
            The refitted coefficients.
        residual_all : ndarray
            The residuals at *all* measured speeds, so a left-out record's prediction comes with the
            same run.
        """
        mask = np.asarray(mask, dtype=bool)
        if self.prior is not None:
            mask = np.append(mask, True)  # the prior stays
        th = self.estimate.copy()
        r = np.array(self.residual_full if self.residual_full is not None else self.residual, dtype=float)
        J = np.array(self.jacobian, dtype=float)
        cost = float(r[mask] @ r[mask])
        for _ in range(iterations):
            d = -np.linalg.lstsq(J[mask], r[mask], rcond=None)[0]
            improved = False
            for frac in (1.0, 0.5):
                cand = th + frac * d
                rn = self.residuals(cand)
                J = J + np.outer(rn - r - J @ (frac * d), frac * d) / max(float(frac * frac * (d @ d)), 1e-300)
                cn = float(rn[mask] @ rn[mask])
                if cn < cost:
                    gain = (cost - cn) / cost
                    th, r, cost, improved = cand, rn, cn, True
                    break
            if not improved or gain < tol:
                break
        return th, r

    def boundary_along(self, d, *, k: float = 2.0, max_iter: int = 6):
        """The point ``theta_hat + s d`` (``s > 0``) where the RSS reaches :meth:`threshold`.

        Secant on ``sqrt(RSS - RSS_min)``, from the linearised crossing.

        Parameters
        ----------
        d : array_like
            Direction in coefficient space.
        k : float, default 2.0
            Level in standard deviations.
        max_iter : int, default 6
            Secant iterations.

        Returns
        -------
        ndarray or None
            The point, or ``None`` if not found.
        """
        d = np.asarray(d, dtype=float)
        thr = self.threshold(k)
        qstar = math.sqrt(max(thr - self.rss, 0.0))
        J = np.asarray(self.jacobian, dtype=float)
        lin = float(np.linalg.norm(J @ d))
        if not lin > 0:
            return None
        s0, q0 = 0.0, 0.0
        s1 = qstar / lin  # where the linearised residual reaches the threshold
        for _ in range(max_iter):
            r = self.residuals(self.estimate + s1 * d)
            q1 = math.sqrt(max(float(r @ r) - self.rss, 0.0))
            if abs(q1 - qstar) <= 0.03 * qstar:
                return self.estimate + s1 * d
            s_new = s0 + (qstar - q0) * (s1 - s0) / (q1 - q0) if q1 != q0 else 2 * s1
            if q1 < qstar:
                s0, q0 = s1, q1
            s1 = float(np.clip(s_new, 0.25 * s1, 4 * s1)) if s_new > 0 else 0.5 * s1
        return self.estimate + s1 * d

    def _steps(self) -> np.ndarray:
        """Finite-difference steps: 0.05 standard deviations, at most 1e-3 of the coefficient's scale."""
        sd = np.where(np.isfinite(self.stderr) & (self.stderr > 0), self.stderr, np.inf)
        return np.minimum(0.05 * sd, 1e-3 * self.scales)

    def _band_guess(self, th, fixed: int, ref=None):
        """``th`` moved along the order-3 band (``l1`` kept at the estimate's) in one free coefficient.

        The fitted amplitudes depend on the coefficients mostly through ``l1``, so the profile's
        valley follows the band (``l1`` of ``ref``, the last profile point, default the estimate):
        the first coefficient entering ``l1`` linearly is solved for (or,
        when that one is profiled, the quadratic one).  ``None`` when the structure has neither.
        """
        b = self.band
        if b is None:
            return None
        names = list(self.names)
        val = lambda x: dict(zip(names, map(float, x)))
        target = b.l1_of(val(self.estimate if ref is None else ref))
        lin = [j for j, n in enumerate(names) if j != fixed and any(x.name == n for x in b.symbols)
               and b.coefficient(n, 2) == 0 and b.coefficient(n, 1) != 0]
        quad = [j for j, n in enumerate(names) if j != fixed and any(x.name == n for x in b.symbols)
                and b.coefficient(n, 2) != 0]
        g = np.array(th, dtype=float)
        if lin:
            j = lin[0]
            g[j] = 0.0
            rest = b.l1_of(val(g))
            g[j] = (target - rest) / b.coefficient(names[j], 1, val(g))
            return g
        if quad:
            j = quad[0]
            g[j] = 0.0
            a2 = b.coefficient(names[j], 2, val(g))
            rest = b.l1_of(val(g))
            g[j] = math.sqrt(max((target - rest) / a2, 0.0)) if a2 > 0 else 0.0
            return g
        return None

    def _sign_canonical(self) -> tuple:
        if self.band is None:
            return ()
        quad = [n for n in self.names if any(x.name == n for x in self.band.symbols) and self.band.coefficient(n, 2) != 0]
        return tuple(quad[:1])

    def with_profile(self, k: float = 2.0, names: Sequence[str] | None = None, progress: Progress = False,
                     fixed: Sequence[str] = ()) -> "BranchFit":
        """A copy with profile-likelihood intervals of the coefficients at ``+- k sigma`` (:meth:`profile_end`).

        Parameters
        ----------
        k : float, default 2.0
            Level in standard deviations.
        names : sequence of str, optional
            Coefficients profiled (default all).
        progress : bool or callable, default False
            True prints one line per interval; a callable receives a
            :class:`~normalform.progress.ProgressEvent` per interval (task ``"profile"``, ``done``
            intervals of ``total``, ``data``: ``stage`` ``"interval"``, ``name``, ``lower``, ``upper``, ``lower_end``).
        fixed : sequence of str, default ()
            Coefficients held at the estimate, e.g. a jointly fitted calibration factor.

        Returns
        -------
        BranchFit
            The fit with ``profile`` and ``profile_points`` filled in.
        """
        names = tuple(names or self.names)
        report = TaskReporter(progress, "profile", len(names))
        prof, pts = dict(self.profile), dict(self.profile_points)
        for n in names:
            lo, th_lo, how_lo = self.profile_end(n, -1, k=k, fixed=fixed)
            hi, th_hi, how_hi = self.profile_end(n, +1, k=k, fixed=fixed)
            prof[n] = (lo, hi)
            pts[n] = (th_lo, th_hi, how_lo, how_hi)
            note = " (lower end at the symmetry point 0: the sign is not identifiable)" if how_lo == "symmetry" else ""
            report("interval", f"{n}: [{lo:.6g}, {hi:.6g}]{note}", name=n, lower=float(lo), upper=float(hi),
                   lower_end=how_lo)
        return replace(self, profile=prof, profile_points=pts)

    def to_dict(self) -> dict:
        """The fit as plain data (JSON-serialisable).

        Returns
        -------
        dict
            Coefficients with standard errors and profiles, residuals, starts and figures.
        """
        def f(x):
            return float(x) if math.isfinite(x) else None

        return {
            "structure": list(self.names),
            "parameters": {n: {"value": float(v), "stderr": f(s),
                               **({"profile": [f(self.profile[n][0]), f(self.profile[n][1])]} if n in self.profile else {})}
                           for n, v, s in zip(self.names, self.estimate, self.stderr)},
            "held_at_zero": list(self.fixed), "forward": self.forward.kind, "rms": f(self.rms),
            "sigma": f(self.sigma), "dof": self.dof, "condition": f(self.condition), "rank": self.rank,
            "singular_values": [float(x) for x in self.singular_values], "start": self.start_method,
            "order3_l1": {"value": self.band.l1, "stderr": self.band.l1_std} if self.band is not None else None,
            "evaluations": self.nfev, "elapsed_s": self.elapsed, "residual": [float(x) for x in self.residual],
            "convention": CONVENTION,
        }


# ---------------------------------------------------------------------- the fit
def _prior_row(ev: LCOEvaluation, prior, measured) -> float:
    """``s_A (U_f - U_0) / sd_0`` (a large value when the Hopf point could not be computed)."""
    U0, sd0, sA = prior
    if not math.isfinite(ev.hopf_speed):
        return 10.0 * float(np.max(measured))
    return float(sA * (ev.hopf_speed - U0) / sd0)


def _fd_jacobian(fun, x, h, f0=None, central: bool = False):
    x = np.asarray(x, dtype=float)
    f0 = fun(x) if f0 is None and not central else f0
    cols = []
    for i in range(x.size):
        e = np.zeros(x.size)
        e[i] = h[i]
        if central:
            cols.append((fun(x + e) - fun(x - e)) / (2 * h[i]))
        else:
            cols.append((fun(x + e) - f0) / h[i])
    return np.column_stack(cols)


def _scales(model, hopf, band: Order3Band, names, A_max, state="h"):
    """A natural magnitude of each coefficient: the change that moves ``l1`` by its estimate.

    ``sqrt(l1 / a)`` for a coefficient entering ``l1`` as ``a theta^2`` (quadratic stiffness),
    ``l1 / |b|`` for one entering as ``b theta`` (cubic terms); a term of higher power ``n`` gets the
    scale of its cubic companion divided by ``q_typ^(n - 3)``, ``q_typ`` the typical amplitude of
    its variable (the largest measured heave amplitude times the Hopf eigenvector's ratio).
    """
    j = model.state_names.index(state)
    out = []
    for n in names:
        a2 = abs(band.coefficient(n, 2)) if any(x.name == n for x in band.symbols) else 0.0
        a1 = abs(band.coefficient(n, 1)) if any(x.name == n for x in band.symbols) else 0.0
        if a2 > 0:
            sc = math.sqrt(band.l1 / a2)
        elif a1 > 0:
            sc = band.l1 / a1
        else:
            try:
                t = parse_term(model, n)
            except (ParameterError, ModelError):
                t = None
            if t is None:
                sc = 1.0
            else:
                comp = n[:-len(str(t.power))] + "3"
                b = abs(band.coefficient(comp, 1)) if any(x.name == comp for x in band.symbols) else 0.0
                qv = abs(hopf.q[model.state_names.index(t.coordinate)] / hopf.q[j])
                q_typ = max(A_max * qv * (hopf.omega if t.kind == "damping" else 1.0), 1e-12)
                sc = (band.l1 / b if b > 0 else 1.0) / q_typ ** (t.power - 3)
        out.append(sc if math.isfinite(sc) and sc > 0 else 1.0)
    return np.array(out)


def _band_starts(band: Order3Band, names, defaults: Mapping[str, float], grid=(0.0, 0.5, 1.0, 1.25, 1.5)):
    """Points of the band ``l1(theta) = l1_hat`` (module docstring)."""
    quad = [n for n in names if band.coefficient(n, 2) != 0.0] if band is not None else []
    lin = [n for n in names if n not in quad and band.coefficient(n, 1) != 0.0]
    base = {n: 0.0 for n in names}
    starts = []
    if lin:
        c = lin[0]
        b = band.coefficient(c, 1)
        k2_list = [None]
        if quad:
            a2 = band.coefficient(quad[0], 2)
            k2s = math.sqrt(band.l1 / a2) if a2 > 0 else 1.0
            k2_list = [f * k2s for f in grid]
            d = defaults.get(quad[0])
            if d is not None and d > 0 and all(abs(d - v) > 0.05 * k2s for v in k2_list):
                k2_list.append(float(d))
        for k2 in k2_list:
            th = dict(base)
            if k2 is not None:
                th[quad[0]] = k2
            l1_rest = band.l1_of({**th, c: 0.0})
            th[c] = (band.l1 - l1_rest) / b
            starts.append(th)
    elif quad:
        a2 = band.coefficient(quad[0], 2)
        th = dict(base)
        th[quad[0]] = math.sqrt(band.l1 / a2) if a2 > 0 else 1.0
        starts.append(th)
    else:
        starts.append(dict(base))
    return [np.array([s[n] for n in names]) for s in starts]


def fit_lco_branch(model, meas: LCOMeasurements, structure: Sequence[str] = ("k_a2", "k_a3"), *,
                   scale: float = 1.0, extra: Mapping[str, float] | None = None, hopf=None,
                   forward: str | Any = "continuation", order: int = 5, start: Mapping[str, float] | None = None,
                   multistart: bool = True, homotopy: bool = True, max_nfev: int = 40,
                   settings: Mapping | None = None, bracket=None, need_covariance: bool = True,
                   calibrate: str | None = None, prior: tuple[float, float] | None = None,
                   progress: Progress = False) -> BranchFit:
    """Fit the nonlinear coefficients of ``structure`` to unstable-LCO amplitudes, (5.13) of paper 001.

    ``min_theta sum_i (A(s U_i; theta) - A_i)^2`` by a trust-region Gauss-Newton method
    (:func:`scipy.optimize.least_squares`, ``trf``), the amplitudes by continuation of the full
    model (or a normal form); robust through an order-3 band start (the coefficients the order-3 normal form allows),
    multi-start, homotopy in the data and protected evaluations.  The paper's (5.14) constraint
    ``S > 0`` (subcritical) holds on every feasible start.

    Parameters
    ----------
    model : System
        The (calibrated) linear model; the structure's terms are added if missing and the other
        nonlinear coefficients held at 0.
    meas : LCOMeasurements
        Unstable LCOs (first-harmonic heave amplitudes, m).
    structure : sequence of str, default ("k_a2", "k_a3")
        Names of the fitted coefficients.
    scale : float, default 1.0
        Wind-speed normalisation (model speed per measured speed).
    extra : mapping of str to float, optional
        Other parameter values (e.g. a calibrated ``rho``), applied to the model first.
    hopf : HopfPoint, optional
        Hopf point of the model (default found, bracket widened).
    forward : {"continuation", "normal-form", "simplest"} or forward model, default "continuation"
        The forward model, or an object with ``.unstable(theta, U, scale=, extra=)`` (reuse it).
    order : int, default 5
        Order of a normal-form forward model.
    start : mapping of str to float, optional
        Start values by name; default (and when infeasible) the order-3 band multi-start.
    multistart : bool, default True
        Try the band's starts and begin at the best feasible one.
    homotopy : bool, default True
        When no start is feasible, add the records one at a time from the flutter speed down.
    max_nfev : int, default 40
        Evaluation budget of the trust-region solver per stage.
    settings : mapping, optional
        Continuation settings of the forward model.
    bracket : sequence of two floats, optional
        Hopf bracket.
    need_covariance : bool, default True
        Compute the final Jacobian and covariance.
    calibrate : str, optional
        A parameter of the linear part fitted with the coefficients (``"rho"``: the aerodynamic
        correction factor identified from the LCO amplitudes, which carry the flutter speed); it
        starts at the model's value.
    prior : tuple of two floats, optional
        ``(U_0, sd_0)``, an independent estimate of the flutter speed (the free-decay model's)
        added as one more residual ``s_A (U_f(theta) - U_0) / sd_0``, with ``s_A`` the amplitude
        noise level.
    progress : bool or callable, default False
        True prints the stages; a callable receives a :class:`~normalform.progress.ProgressEvent`
        per stage (task ``"fit_lco_branch"``; ``data["stage"]`` is ``"start"`` with ``start``,
        ``rss``, ``feasible``, ``kind`` per start tried, ``"homotopy"`` with ``records``, ``"fit"``
        with ``estimate``, ``rms``, ``nfev``, ``elapsed`` at the end).

    Returns
    -------
    BranchFit
        Estimate, covariance, residuals, starts and diagnostics.

    Raises
    ------
    FlutterSpeedMismatchError
        A measured speed is at or above the model's flutter speed.
    InfeasibleStartError
        Neither a start nor the homotopy gives a computable unstable branch through the data.
    DataError
        Fewer records than coefficients + 1.

    See Also
    --------
    predict_lco_branch : the fitted model's branch through the fold, with bands.
    compare_structures : which nonlinear terms the data support.

    Examples
    --------
    Recover a softening cubic pitch spring from four synthetic unstable LCOs (the rig's,
    :func:`normalform.datasets.flutter_rig_lcos`, are fitted the same way, in about a minute):

    >>> from normalform.oracles import typical_section
    >>> rig = typical_section()  # a two-dof typical section, quasi-steady aero: a stand-in for the rig
    >>> import numpy as np
    >>> from normalform.identify import BranchForward, fit_lco_branch, lco_measurements
    >>> soft = rig.with_defaults(k_a2=0.0)  # a softening cubic pitch spring only
    >>> U = np.array([11.0, 11.4, 11.8, 12.1])  # synthetic unstable LCOs below U_f = 12.39 m/s
    >>> A = BranchForward(soft, ["k_a3"]).unstable([-8000.0], U).amplitude
    >>> meas = lco_measurements(U, A * np.array([1.01, 0.99, 1.005, 0.995]))
    >>> fit = fit_lco_branch(soft, meas, ["k_a3"])
    >>> lo, hi = fit.value("k_a3") - 2 * fit.stderr[0], fit.value("k_a3") + 2 * fit.stderr[0]
    >>> bool(lo < -8000.0 < hi), fit.start_method
    (True, 'multi-start')
    """
    t0 = time.perf_counter()
    report = TaskReporter(progress, "fit_lco_branch")
    structure = tuple(structure)
    names = ((calibrate,) if calibrate else ()) + structure
    M = meas.n
    n_obs = M + (1 if prior is not None else 0)
    if n_obs < len(names) + 1:
        raise DataError(f"{M} LCO records for {len(names)} coefficient(s) ({', '.join(names)}): at least "
                        f"{len(names) + 1 - n_obs + M} are needed (one degree of freedom for the noise).")
    if calibrate and calibrate not in model.parameter_names:
        raise model._unknown_parameter(calibrate, "calibrated parameter")
    if isinstance(forward, str):
        base = model.with_defaults(**dict(extra)) if extra else model
        sysm, added, fixed = augment_model(base, structure)
        if hopf is not None and hopf.system is not sysm:  # refine on the augmented model (same linear part)

            hp = refine_hopf(sysm, hopf.parameter, hopf.value, guess=hopf.equilibrium, omega=hopf.omega)
        else:
            hp = hopf if hopf is not None else find_hopf(sysm, bracket=bracket)
        if forward == "continuation":
            fwd = BranchForward(sysm, names, meas.state, hopf=hp, settings=settings)
        elif forward in ("normal-form", "normal_form", "classical", "simplest"):
            fwd = KernelForward(sysm, names, meas.state, hopf=hp, order=order,
                                form="simplest" if forward == "simplest" else "classical")
        else:
            raise ParameterError(f"forward must be 'continuation', 'normal-form' or 'simplest', got {forward!r}.")
        extra_eval: dict = {}
    else:
        fwd = forward
        sysm, fixed = fwd.model, ()
        hp = fwd.hopf
        extra_eval = dict(extra or {})
    band = order3_band(sysm, fwd.hopf_for(extra_eval) if extra_eval else hp, meas, structure, scale=scale,
                       state=meas.state)
    scales = _scales(sysm, hp, band, structure, float(meas.amplitude.max()), meas.state)
    c0 = float(sysm.defaults[calibrate]) if calibrate else None
    if calibrate:
        scales = np.concatenate([[0.05 * max(abs(c0), 1e-12)], scales])
    A = meas.amplitude
    nfev = [0]
    pri = None
    if prior is not None:
        s_A = math.sqrt(band.rss / max(1, M - 1))
        pri = (float(prior[0]), float(prior[1]), s_A)

    def evaluate(theta, sub=None):
        nfev[0] += 1
        m = meas if sub is None else sub
        return fwd.unstable(theta, m.wind_speed, scale=scale, extra=extra_eval or None)

    def full_resid(ev, m):
        r = ev.predicted(m.amplitude) - m.amplitude
        return r if pri is None else np.append(r, _prior_row(ev, pri, m.amplitude))

    cache: dict = {}

    def resid(theta, sub=None):
        key = (None if sub is None else sub.wind_speed.tobytes(), np.asarray(theta, dtype=float).tobytes())
        if key not in cache:
            m = meas if sub is None else sub
            if len(cache) > 512:
                cache.clear()
            cache[key] = full_resid(evaluate(theta, sub), m)
        return cache[key].copy()

    # -- starts
    tried = []
    candidates = []
    if start:
        bad = [k for k in start if k not in names]
        if bad:
            raise ParameterError(f"start values for {bad}, which are not in the structure {list(names)}.")
        candidates.append(("given", np.array([float(start.get(n, sysm.defaults[n])) for n in names])))
    if multistart or not start:
        defaults = {n: float(sysm.defaults[n]) for n in structure}
        for th in _band_starts(band, structure, {**defaults, **{n: float(model.defaults[n]) for n in structure
                                                                  if n in model.parameter_names}}):
            candidates.append(("multi-start", np.concatenate([[c0], th]) if calibrate else th))
    best = None
    for label, th in candidates:
        ev = evaluate(th)
        r = full_resid(ev, meas)
        cache[(None, np.asarray(th, dtype=float).tobytes())] = r
        rec = {"start": dict(zip(names, map(float, th))), "rss": float(r @ r), "feasible": ev.feasible,
               "kind": label}
        tried.append(rec)
        report("start", f"{label} {rec['start']}: RSS {rec['rss']:.4g}"
               + ("" if ev.feasible else f" (infeasible: {ev.message or 'branch misses a measured speed'})"), **rec)
        if ev.feasible and (best is None or rec["rss"] < best[2]):
            best = (label, th, rec["rss"])
        if label == "given" and ev.feasible and not multistart:
            break
    # tolerances: a relative step of 1e-4 or a relative cost change of 1e-5 is far below the noise
    lsq = dict(method="trf", x_scale=scales, xtol=1e-4, ftol=1e-5, gtol=1e-8)
    h = 1e-4 * scales

    a_scale = float(np.max(A))  # residuals made dimensionless, so that the tolerances mean what they say

    def solve(x0, sub=None, budget=max_nfev):
        def jac(x):
            return _fd_jacobian(lambda t: resid(t, sub), x, h) / a_scale

        sol = sopt.least_squares(lambda t: resid(t, sub) / a_scale, x0, jac=jac, max_nfev=budget, **lsq)
        sol.jac = sol.jac * a_scale
        return sol

    method = ""
    sol = None
    if best is not None:
        method = best[0]
        sol = solve(best[1])
        x = sol.x
    elif homotopy:
        method = "homotopy"
        order_idx = np.argsort(-meas.wind_speed)  # nearest the flutter speed first
        k = min(M, max(len(names) + 1, 2))
        x = None
        while k <= M:
            sub = meas.subset(np.isin(np.arange(M), order_idx[:k]))
            pool = [x] if x is not None else [th for _, th in candidates]
            feas = []
            for th in pool:
                ev = fwd.unstable(th, sub.wind_speed, scale=scale, extra=extra_eval or None)
                nfev[0] += 1
                if ev.feasible:
                    r = full_resid(ev, sub)
                    feas.append((float(r @ r), th))
            if not feas:
                if x is None:
                    k += 1
                    continue
                raise InfeasibleStartError(f"homotopy in the data: no feasible fit after adding the LCO at "
                                           f"{sub.wind_speed.min():g} m/s.")
            sol = solve(min(feas, key=lambda t: t[0])[1], sub)
            x = sol.x
            report("homotopy", f"{k}/{M} records fitted", records=k)
            k += 1
        if x is None:
            raise InfeasibleStartError(
                f"no start of the {'+'.join(names)} fit gives an unstable LCO branch through the measured speeds "
                f"(tried {len(candidates)} points of the order-3 band and the homotopy from the records nearest the "
                f"flutter speed). Check the calibration of the flutter speed and the structure.")
    else:
        raise InfeasibleStartError(f"no feasible start among {len(candidates)} (multi-start: {multistart}).")
    # canonical sign of the quadratic coefficient (symmetry z -> -z)
    quad = [i for i, n in enumerate(names) if n in structure and band.coefficient(n, 2) != 0.0]
    flip = np.ones(len(names))
    if quad and x[quad[0]] < 0:
        even = [i for i, n in enumerate(names) if n in structure and n[-1].isdigit() and int(n[-1]) % 2 == 0]
        flip[even] = -1.0
        x = x * flip
    ev = evaluate(x)
    if not ev.feasible:
        raise InfeasibleStartError(f"the fit of {'+'.join(names)} ended at an infeasible point {dict(zip(names, x))}: "
                                   f"{ev.message or 'the branch misses a measured speed'}.")
    if pri is not None:  # the prior's weight with the fit's own noise level (a second pass if it moved)
        s_fit = math.sqrt(float(np.sum((ev.amplitude - A) ** 2)) / max(1, n_obs - len(names)))
        if not 0.67 < s_fit / pri[2] < 1.5:
            pri = (pri[0], pri[1], s_fit)
            cache.clear()
            sol = solve(x)
            x = sol.x * flip
            ev = evaluate(x)
    pred = ev.amplitude
    r = pred - A
    r_full = full_resid(ev, meas)
    rss = float(r_full @ r_full)
    dof = n_obs - len(names)
    s2 = rss / dof
    if need_covariance:
        if sol is not None and np.array_equal(sol.x * flip, x) and sol.jac.shape == (n_obs, len(names)):
            J = np.asarray(sol.jac, dtype=float) * flip  # forward differences at the solution (steps 1e-4 scale)
        else:
            J = _fd_jacobian(resid, x, 1e-4 * scales)
        gn = scaled_gauss_newton(J)
        cov = s2 * gn.inverse
        sv, cond, rank = gn.singular_values, gn.condition, gn.rank
        std = np.sqrt(np.maximum(np.diag(cov), 0.0))
        if rank < len(names):
            std = np.where(np.abs(gn.V[:, rank:]).max(axis=1) > 1e-6, np.inf, std)
    else:
        J, cov, std = None, np.full((len(names),) * 2, np.nan), np.full(len(names), np.nan)
        sv, cond, rank = np.array([]), math.nan, 0
    elapsed = time.perf_counter() - t0
    report("fit", f"{'+'.join(names)} = {np.round(x, 4).tolist()}, rms {1e3 * math.sqrt(rss / M):.3f} mm "
           f"({nfev[0]} evaluations, {elapsed:.1f} s)", estimate=dict(zip(names, map(float, x))),
           rms=math.sqrt(rss / M), nfev=nfev[0], elapsed=elapsed)
    return BranchFit(names=names, estimate=x, stderr=std, covariance=cov, sigma=math.sqrt(s2), dof=dof, rss=rss,
                     prediction=pred, residual=r, jacobian=J, singular_values=sv, condition=cond, rank=rank, band=band,
                     starts=tuple(tried), start_method=method, forward=fwd, scale=float(scale), extra=extra_eval,
                     model=sysm, fixed=tuple(fixed), measurements=meas, scales=scales, nfev=nfev[0],
                     elapsed=time.perf_counter() - t0, message="", prior=pri, residual_full=r_full)


# ---------------------------------------------------------------------- prediction with bands
@dataclass(frozen=True)
class LCOPrediction(FrozenResult):
    """The identified model's LCO branch at given (measured) speeds, with 2-sigma delta-method bands.

    Built by :func:`predict_lco_branch`.

    Parameters
    ----------
    speeds : ndarray
        Measured wind speeds (m/s).
    unstable, stable : ndarray
        First-harmonic amplitudes (m; NaN where there is no such LCO).
    unstable_std, stable_std : ndarray
        Their standard deviations (fit covariance and calibration).
    fold_speed, fold_std, fold_amplitude, fold_amplitude_std : float
        First fold (measured speed units).
    hopf_speed : float
        Flutter speed of the identified model (measured units).
    fold_profile : tuple of two floats or None
        Likelihood-ratio interval of the fold speed.
    quantities : BranchQuantities
        At the estimate (its ``branch`` for plots).
    gradient : mapping
        ``d(quantities)/d(theta)`` and, when calibrated, the total ``d/d(calibration factor)``.
    fit : BranchFit
        The fit.

    Examples
    --------
    >>> from normalform.oracles import typical_section
    >>> rig = typical_section()  # a two-dof typical section, quasi-steady aero: a stand-in for the rig
    >>> import numpy as np
    >>> from normalform.identify import BranchForward, fit_lco_branch, lco_measurements
    >>> soft = rig.with_defaults(k_a2=0.0)  # a softening cubic pitch spring only
    >>> U = np.array([11.0, 11.4, 11.8, 12.1])  # synthetic unstable LCOs below U_f = 12.39 m/s
    >>> A = BranchForward(soft, ["k_a3"]).unstable([-8000.0], U).amplitude
    >>> meas = lco_measurements(U, A * np.array([1.01, 0.99, 1.005, 0.995]))
    >>> from normalform.identify import predict_lco_branch
    >>> fit = fit_lco_branch(soft, meas, ["k_a3"], forward="normal-form")
    >>> pred = predict_lco_branch(fit, [11.0])  # by continuation of the full model
    >>> round(pred.fold_speed, 2), round(1e3 * pred.at(11.0)[0], 1)
    (10.05, 13.8)
    """

    speeds: np.ndarray
    unstable: np.ndarray
    stable: np.ndarray
    unstable_std: np.ndarray
    stable_std: np.ndarray
    fold_speed: float
    fold_std: float
    fold_amplitude: float
    fold_amplitude_std: float
    hopf_speed: float
    fold_profile: tuple | None = None
    quantities: Any = field(repr=False, default=None)
    gradient: Mapping = field(repr=False, default_factory=dict)
    fit: Any = field(repr=False, default=None)

    def at(self, U: float, kind: str = "stable") -> tuple[float, float]:
        """``(amplitude, std)`` at one of the prediction speeds.

        Parameters
        ----------
        U : float
            One of ``speeds``.
        kind : {"stable", "unstable"}, default "stable"
            Which LCO.

        Returns
        -------
        tuple of float
            Amplitude (m) and standard deviation.
        """
        i = int(np.flatnonzero(np.isclose(self.speeds, U, rtol=0, atol=1e-9))[0])
        a, s = (self.stable, self.stable_std) if kind == "stable" else (self.unstable, self.unstable_std)
        return float(a[i]), float(s[i])

    def branch_rows(self, k: float = 2.0) -> list:
        """The prediction as rows ``{"U", "stable", "unstable"}`` with ``k``-sigma bounds.

        Parameters
        ----------
        k : float, default 2.0
            Number of standard deviations of the bounds.

        Returns
        -------
        list of dict
            One row per speed; an LCO is ``None`` where absent.
        """
        rows = []
        for i, U in enumerate(self.speeds):
            row = {"U": float(U)}
            for kind, a, s in (("stable", self.stable, self.stable_std), ("unstable", self.unstable, self.unstable_std)):
                if math.isfinite(a[i]):
                    sd = s[i] if math.isfinite(s[i]) else math.nan
                    row[kind] = {"amplitude": float(a[i]),
                                 "lower": float(a[i] - k * sd) if math.isfinite(sd) else None,
                                 "upper": float(a[i] + k * sd) if math.isfinite(sd) else None}
                else:
                    row[kind] = None
            rows.append(row)
        return rows

    def __repr__(self) -> str:
        return (f"LCOPrediction(fold at {self.fold_speed:.4f} +- {self.fold_std:.4f} m/s, heave "
                f"{1e3 * self.fold_amplitude:.2f} mm; flutter {self.hopf_speed:.4f} m/s; {self.speeds.size} speeds)")


def predict_lco_branch(fit: BranchFit, speeds, *, calibration=None, k: float = 2.0, profile: bool = False,
                       progress: Progress = False) -> LCOPrediction:
    """Continue the identified model through the fold; orbits at exactly ``speeds`` (measured units).

    Bands: the delta method on forward differences (steps of 0.05 standard deviations) of the
    fold, and of the unstable and stable amplitudes at ``speeds``, with the fit covariance; with
    a ``calibration`` (:class:`~normalform.identify.Calibration`) the factor's variance is added
    through the total derivative ``dq/dc + dq/dtheta dtheta/dc``, ``dtheta/dc = -(J^T J)^+ J^T dr/dc``
    (the fit re-solved for a changed factor, to first order).  With ``profile`` the fold's
    likelihood-ratio interval is computed too: the range of the fold over points on the boundary of
    the likelihood-ratio region, the ends of the coefficients' profile intervals
    (:meth:`BranchFit.with_profile` first) and the two points along the delta method's extremal
    direction of the fold (:meth:`BranchFit.boundary_along`), widened by the calibration's
    contribution in quadrature.

    Parameters
    ----------
    fit : BranchFit
        The fit.
    speeds : array_like
        Wind speeds of the prediction (measured units).
    calibration : Calibration, optional
        The flutter-speed calibration whose uncertainty is added.
    k : float, default 2.0
        Level of the profile interval in standard deviations.
    profile : bool, default False
        Compute the fold's likelihood-ratio interval.
    progress : bool or callable, default False
        True prints the stages; a callable receives a :class:`~normalform.progress.ProgressEvent`
        per stage (task ``"predict_lco_branch"``, ``done`` of ``total`` stages; ``data["stage"]``
        is ``"predict"`` with ``fold_speed`` at the estimate, ``"sensitivity"`` with ``name`` per
        coefficient (and ``"calibration"``), ``"profile"`` with ``lower``, ``upper`` of the fold).

    Returns
    -------
    LCOPrediction
        Amplitudes, fold and bands.

    Raises
    ------
    ConvergenceError
        The identified model's branch has no fold up to the prediction range.

    Examples
    --------
    >>> from normalform.oracles import typical_section
    >>> rig = typical_section()  # a two-dof typical section, quasi-steady aero: a stand-in for the rig
    >>> import numpy as np
    >>> from normalform.identify import BranchForward, fit_lco_branch, lco_measurements
    >>> soft = rig.with_defaults(k_a2=0.0)  # a softening cubic pitch spring only
    >>> U = np.array([11.0, 11.4, 11.8, 12.1])  # synthetic unstable LCOs below U_f = 12.39 m/s
    >>> A = BranchForward(soft, ["k_a3"]).unstable([-8000.0], U).amplitude
    >>> meas = lco_measurements(U, A * np.array([1.01, 0.99, 1.005, 0.995]))
    >>> from normalform.identify import predict_lco_branch
    >>> pred = predict_lco_branch(fit_lco_branch(soft, meas, ["k_a3"], forward="normal-form"), [11.0])
    >>> pred.fold_std < 1e-6  # a pure cubic spring scales the amplitudes, not the fold speed
    True
    """
    c_sd = calibration.propagation_std if calibration is not None else 0.0
    with_cal = calibration is not None and c_sd > 0 and math.isfinite(c_sd)
    report = TaskReporter(progress, "predict_lco_branch",
                          1 + len(fit.names) + with_cal + bool(profile and fit.profile_points))
    fwd = fit.forward
    if not isinstance(fwd, BranchForward):
        fwd = BranchForward(fit.model, fit.names, fit.measurements.state, hopf=fit.forward.hopf)
    U = np.atleast_1d(np.asarray(speeds, dtype=float))
    s = fit.scale

    def quantities(theta, scale=s, extra=None):
        q = fwd.full(theta, U, scale=scale, extra={**fit.extra, **(extra or {})} or None)
        v = q.vector().copy()
        v[0] /= scale  # fold speed in measured units
        return q, v

    q0, v0 = quantities(fit.estimate)
    if not math.isfinite(v0[0]):
        raise ConvergenceError(f"the identified model's branch has no fold up to the prediction range ({q0.message}).")
    report("predict", f"branch at the estimate: fold {v0[0]:.4f} m/s", fold_speed=float(v0[0]))
    p = len(fit.names)
    h = np.where(np.isfinite(fit.stderr) & (fit.stderr > 0), 0.05 * fit.stderr, 1e-3 * fit.scales)

    def diff(fp, fm, step):
        out = np.full(v0.size, np.nan)
        both = np.isfinite(fp) & np.isfinite(fm)
        out[both] = (fp[both] - fm[both]) / (2 * step)
        onep = np.isfinite(fp) & ~both & np.isfinite(v0)
        out[onep] = (fp[onep] - v0[onep]) / step
        onem = np.isfinite(fm) & ~both & np.isfinite(v0)
        out[onem] = (v0[onem] - fm[onem]) / step
        return out

    G = np.empty((v0.size, p))
    for i in range(p):  # forward differences (0.05 sigma): ample for the delta method
        e = np.zeros(p)
        e[i] = h[i]
        G[:, i] = diff(quantities(fit.estimate + e)[1], np.full(v0.size, np.nan), h[i])
        report("sensitivity", f"sensitivity to {fit.names[i]}", name=fit.names[i])
    var = np.einsum("ij,jk,ik->i", G, fit.covariance, G)
    grad = {"theta": G}
    if with_cal:
        hc = 0.05 * c_sd
        sc_p, ex_p = calibration.apply(calibration.factor + hc)
        meas = fit.measurements
        ev = fwd.unstable(fit.estimate, meas.wind_speed, scale=sc_p, extra={**fit.extra, **ex_p} or None)
        drdc = (ev.predicted(meas.amplitude) - meas.amplitude - fit.residual) / hc
        if fit.prior is not None:
            drdc = np.append(drdc, 0.0)  # the model-unit flutter speed does not move with the speed map
        if fit.jacobian is not None:
            dth = -scaled_gauss_newton(fit.jacobian).solve(fit.jacobian.T @ drdc)
        else:
            dth = np.zeros(p)
        dq = diff(quantities(fit.estimate, sc_p, ex_p)[1], np.full(v0.size, np.nan), hc)
        total = dq + G @ dth
        var = var + total**2 * c_sd**2
        grad.update(calibration=total, theta_per_factor=dth)
        report("sensitivity", "sensitivity to the calibration", name="calibration")
    sd = np.sqrt(np.maximum(var, 0.0))
    n = U.size
    fold_prof = None
    if profile and fit.profile_points:
        folds = [v0[0]]
        ends = [th for (th_lo, th_hi, *_rest) in fit.profile_points.values() for th in (th_lo, th_hi)]
        if np.all(np.isfinite(G[0])):  # and where the linearised fold is extremal on the region's boundary
            d = fit.covariance @ G[0]
            for sgn in (-1, 1):
                ends.append(fit.boundary_along(sgn * d, k=k))
        for th in ends:
            if th is None:
                folds.append(math.nan)
            else:
                qe = fwd.full(th, [], scale=s, extra=fit.extra or None)  # the fold only: no orbits located
                folds.append(qe.fold_speed / s)
        folds = np.array(folds)
        if np.any(np.isnan(folds[1:])):
            lo, hi = -math.inf, math.inf  # an unbounded coefficient profile (or no fold there): not bounded
        else:
            lo, hi = float(folds.min()), float(folds.max())
        if "calibration" in grad:
            extra_sd = abs(grad["calibration"][0]) * c_sd
            lo, hi = v0[0] - math.hypot(v0[0] - lo, k * extra_sd), v0[0] + math.hypot(hi - v0[0], k * extra_sd)
        fold_prof = (float(lo), float(hi))
        report("profile", f"fold: [{lo:.4f}, {hi:.4f}] m/s", lower=float(lo), upper=float(hi))
    return LCOPrediction(speeds=U, unstable=v0[2:2 + n], stable=v0[2 + n:], unstable_std=sd[2:2 + n],
                         stable_std=sd[2 + n:], fold_speed=float(v0[0]), fold_std=float(sd[0]),
                         fold_amplitude=float(v0[1]), fold_amplitude_std=float(sd[1]), hopf_speed=float(q0.hopf_speed / s),
                         fold_profile=fold_prof, quantities=q0, gradient=grad, fit=fit)
