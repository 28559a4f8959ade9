"""Pseudo-arclength continuation of periodic orbits from a Hopf point (or a period doubling).

Method (Keller 1977, in *Applications of Bifurcation Theory*; Doedel, Keller & Kernevez 1991,
Int. J. Bifurcation Chaos 1, 745-772; the AUTO-07P manual):

* **Unknowns** ``u = (x(.), T, p)``; the collocation system ``F(u) = 0``
  (:mod:`._collocation`), with the phase condition taken relative to the previous orbit.
* **Weighted inner product** ``<u, v>_W = theta_x int_0^1 x.y dtau + theta_T T_u T_v +
  theta_p p_u p_v`` (``weights=``); tangents are unit vectors in this norm.
* **Predictor** ``u + ds t``; **corrector**: Newton on ``F(u) = 0, <t, u - u_pred>_W = 0``.
  The bordered Jacobian is factorised by condensation of parameters
  (:mod:`._condensation`, as AUTO) or, for large models, by SuperLU on a fixed sparsity
  pattern (``solver=``).  The corrector factorises at the predictor and then takes chord
  (simplified Newton) steps with that factorisation, refactorising only when a step
  contracts by less than ``chord_contraction``; it stops when the update is below
  ``newton_tol``.  The factorisation
  made at the accepted point serves its tangent and its Floquet multipliers, and the
  special-point locator's trial corrections from it (their border rows, a new tangent,
  enter through a rank-2 Sherman-Morrison-Woodbury update).
* **Step control**: the step grows by ``growth`` after an easy corrector (first update
  at most ``easy_correction``) and shrinks after a hard one; a failed corrector, or an angle
  between consecutive tangents above ``max_angle``, halves the step and retries.  Below
  ``ds_min`` the run stops with a :class:`~._branch.ContinuationError` carrying the branch.
* **Parameter window** (AUTO's ``RL0``/``RL1``): the run stops, complete, where the branch
  reaches either end of the window (located exactly, ``EP``).  ``to=VALUE`` means the
  window between the start value and ``VALUE``; folds inside it are passed and reported.
  If the branch is born outside the window (the side of the Hopf point where there are no
  cycles) the run stops at once with :class:`~normalform.errors.WrongSideError`.
* **Start at a Hopf point** (as AUTO): the zero-amplitude orbit ``x0`` with period
  ``2 pi / omega``; the first orbit is corrected from the linear predictor
  ``x0 + 2 Re(eps q e^(2 pi i tau))`` (or a user ``initial_guess``) on the hyperplane
  through the predictor orthogonal to the secant from the Hopf point, which fixes the
  amplitude and excludes the equilibrium.  The start at a period doubling
  (:mod:`._switching`) is the same construction with the doubled orbit and the
  period-doubling eigenfunction.
* **Mesh adaptation** every ``adapt`` steps by equidistribution of
  ``|x^(NCOL+1)|^(1/(NCOL+1))`` (de Boor 1973; Russell & Christiansen 1978), as AUTO's
  IAD; ``adapt=0`` keeps the uniform mesh.
* **Special points** are detected by sign changes of test functions between accepted
  points and located by the Illinois (modified regula falsi) iteration on the arclength
  step: folds by the parameter component of the tangent, period doubling by a real
  multiplier crossing -1, Neimark-Sacker by a complex pair crossing ``|m| = 1``
  (Kuznetsov 2004, Sec. 10.3.2; Doedel's AUTO notes).

The run is split as BifurcationKit.jl splits its iterator: :class:`_Problem` (what is
continued: engine, start, window, targets; immutable), :class:`_State` (where the
iteration is: point, tangent, factorisation, step; mutable), :class:`_Record` (what was
computed) and :func:`_step` (one accepted step, events included).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from typing import Any, Callable, Mapping, Sequence

import numpy as np
import scipy.sparse.linalg as spla

from .. import config as _config
from ..errors import (Advice, ConvergenceError, DefectivePairError, ModelError, NotAHopfPointError, OptionError,
                      OptionTypeError, WrongSideError)
from ..model._kernels import system_kernels
from ..equilibria._hopf_point import DefectiveHopfPoint, HopfPoint, _index, _resolve_parameter, parameter_vector, refine_hopf
from ..equilibria._search import hopf_point
from ..model._system import System
from ._branch import (
    Branch,
    BranchLeftBracketError,
    ContinuationError,
    MaxStepsError,
    Orbit,
    SpecialPoint,
)
from ._collocation import Collocation
from ..progress import Progress, progress_reporter, report_progress
from ..equilibria._hopf_point import equilibrium

__all__ = ["continue_from_hopf", "continue_orbit", "ContinuationSettings", "resolve_hopf", "parameter_window",
           "wrong_side_message"]

#: Models with more states than this use the sparse (SuperLU) solver by default.
CONDENSED_MAX_STATES = 40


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
    easy_correction, hard_correction : the step grows when the first corrector update is
        at most ``easy_correction`` (relative, max-norm; the predictor was good) and shrinks
        when it exceeds ``hard_correction`` or the corrector needed nearly ``newton_maxiter``
        iterations
    reuse_jacobian : start the corrector of a step with the factorisation made at the last
        point (chord steps); by default the corrector factorises at the predictor (the chord
        from the last point contracts slowly at the large steps the step control reaches).
        The locator of special points always reuses it (its trial steps are short)
    chord_contraction : refactorise the Jacobian when a chord iteration contracts by less
        (or when the contraction seen would need more than three further iterations)
    adapt : adapt the mesh every ``adapt`` accepted steps (0: never)
    weights : (theta_x, theta_T, theta_p) of the weighted inner product
    stability_tol : a multiplier is outside the unit circle if ``|m| > 1 + stability_tol``
    locate_tol : tolerance of the special-point locator (on the test function, relative)
    solver : ``"condensed"`` (condensation of parameters), ``"sparse"`` (SuperLU on the
        full system) or ``"auto"`` (condensed up to :data:`CONDENSED_MAX_STATES` states)

    See Also
    --------
    continue_from_hopf : takes ``settings=`` (keyword options override single fields).

    Examples
    --------
    >>> from normalform.continuation import ContinuationSettings
    >>> s = ContinuationSettings(ntst=20, max_steps=100)
    >>> s.ntst, s.ncol, s.max_steps
    (20, 4, 100)
    """

    ntst: int = 40
    ncol: int = 4
    ds: float = field(default_factory=_config.default("continuation.ds"))
    ds_min: float = field(default_factory=_config.default("continuation.ds_min"))
    ds_max: float = field(default_factory=_config.default("continuation.ds_max"))
    max_steps: int = 400
    max_angle: float = 0.2
    growth: float = 1.4
    newton_tol: float = field(default_factory=_config.default("continuation.newton_tol"))
    newton_maxiter: int = 12
    easy_correction: float = 1e-3
    hard_correction: float = 3e-2
    reuse_jacobian: bool = False
    chord_contraction: float = 0.5
    adapt: int = 3
    weights: tuple[float, float, float] = (1.0, 1.0, 1.0)
    stability_tol: float = field(default_factory=_config.default("continuation.stability_tol"))
    locate_tol: float = field(default_factory=_config.default("continuation.locate_tol"))
    solver: str = "auto"

    def __post_init__(self):
        if self.ntst < 2 or self.ncol < 1:
            raise ModelError(f"need ntst >= 2 and ncol >= 1, got ntst={self.ntst}, ncol={self.ncol}.")
        if not 0 < self.ds_min <= self.ds <= self.ds_max:
            raise ModelError(f"need 0 < ds_min <= ds <= ds_max, got {self.ds_min}, {self.ds}, {self.ds_max}.")
        if len(self.weights) != 3 or min(self.weights) < 0 or self.weights[0] <= 0:
            raise ModelError(f"weights must be (theta_x > 0, theta_T >= 0, theta_p >= 0), got {self.weights}.")
        if self.max_steps < 1 or self.newton_maxiter < 1:
            raise ModelError(f"need max_steps >= 1 and newton_maxiter >= 1, got {self.max_steps}, "
                             f"{self.newton_maxiter}.")
        if self.solver not in ("auto", "condensed", "sparse"):
            raise ModelError(f"solver must be 'auto', 'condensed' or 'sparse', got {self.solver!r}.")
        if not 0 < self.chord_contraction < 1:
            raise ModelError(f"chord_contraction must be in (0, 1), got {self.chord_contraction}.")


def _settings(settings: ContinuationSettings | None, options: Mapping[str, Any]) -> ContinuationSettings:
    settings = settings or ContinuationSettings()
    if options:
        bad = [k for k in options if k not in ContinuationSettings.__dataclass_fields__]
        if bad:
            raise OptionTypeError(f"unknown continuation option(s) {bad}; settings are "
                            f"{list(ContinuationSettings.__dataclass_fields__)}.")
        settings = replace(settings, **options)
    return settings


def parameter_window(start: float, to: float | None = None, window: Sequence[float] | None = None,
                     name: str = "parameter") -> tuple[float, float] | None:
    """The window ``[lo, hi]`` a branch from ``start`` is continued in (AUTO's RL0, RL1).

    ``to`` gives ``[min(start, to), max(start, to)]``; ``window`` is taken as given and must
    contain ``start``.  Neither: ``None`` (no window).

    Parameters
    ----------
    start : float
        The parameter value the branch starts at (the Hopf value).
    to : float, optional
        The other end of the window.
    window : (float, float), optional
        The window itself.
    name : str, default "parameter"
        Name used in error messages.

    Returns
    -------
    (float, float) or None
        ``(lo, hi)``, or None when neither ``to`` nor ``window`` is given.

    Raises
    ------
    OptionError
        Both are given, ``to`` equals ``start``, or ``start`` is outside ``window``.

    Examples
    --------
    >>> from normalform.continuation._arclength import parameter_window
    >>> parameter_window(2.0, to=1.5), parameter_window(2.0, window=(1, 3)), parameter_window(2.0)
    ((1.5, 2.0), (1.0, 3.0), None)
    """
    if to is not None and window is not None:
        raise OptionError("give a target (to) or a window, not both: the target is one end of the window "
                         "whose other end is the start value.")
    if window is not None:
        lo, hi = (float(w) for w in window)
        if not (np.isfinite(lo) and np.isfinite(hi) and lo < hi):
            raise OptionError(f"the window must be two finite values LO < HI, got {tuple(window)}.")
        if not lo <= start <= hi:
            raise OptionError(f"the start {name} = {start:.10g} is outside the window [{lo:g}, {hi:g}]; "
                             "choose a window that contains it.")
        return lo, hi
    if to is None:
        return None
    to = float(to)
    if not np.isfinite(to):
        raise OptionError(f"the target must be a finite number, got {to}.")
    if abs(to - start) <= 1e-12 * (1 + abs(start)):
        raise OptionError(f"the target {name} = {to:g} is the start value itself; give a value on one side of it.")
    return (min(start, to), max(start, to))


# ---------------------------------------------------------------------- Hopf start
_LOCATE_HOPF = Advice(
    api="Use normalform.hopf_points(system, parameter, bracket) to locate the Hopf point.",
    cli="Leave out --hopf to start at the model's Hopf point, or give --hopf-bracket LO HI to locate one "
        "(`normalform continue MODEL --equilibria --window LO HI` lists the Hopf points H).")
_SIMPLE_START = Advice(
    api="To continue cycles, start from a simple Hopf point (hopf= another value, hopf_bracket=(lo, hi), or "
        "parameter_values= that make the pair simple); normalform.hopf_points returns this one as a "
        "DefectiveHopfPoint with its Jordan chains and Puiseux coefficient.",
    cli="To continue cycles, start from a simple Hopf point (--hopf VALUE or --hopf-bracket LO HI, or --set other "
        "parameters so that the pair is simple); `normalform report MODEL` gives the Jordan-chain data and the "
        "Puiseux coefficient of this one.")


def resolve_hopf(system: System, hopf=None, parameter: str | None = None, *, bracket=None,
                 parameter_values: Mapping[str, Any] | None = None, rel_tol: float = 1e-3) -> HopfPoint:
    """The Hopf point to start from, checked.

    ``hopf`` may be a :class:`~normalform.equilibria.HopfPoint`, a parameter value (checked: the
    equilibrium there must have a complex pair with ``|Re lambda| <= rel_tol |lambda|``, then
    refined by Newton), or ``None`` (the first Hopf point in ``bracket`` or the model's).

    Parameters
    ----------
    system : System
        The model.
    hopf : HopfPoint, float or None
        The start (see above).
    parameter : str, optional
        The bifurcation parameter; default the model's ``hopf.parameter``.
    bracket : (float, float), optional
        Where to search when ``hopf`` is None.
    parameter_values : mapping, optional
        Values of the other parameters.
    rel_tol : float, default 1e-3
        How close to the axis a given parameter value's pair must be.

    Returns
    -------
    HopfPoint
        The checked (and refined) Hopf point.

    Raises
    ------
    NotAHopfPointError
        The linearisation at the given point has no complex pair on (or next to) the
        imaginary axis.
    DefectivePairError
        The point is a defective (non-semi-simple) imaginary pair.

    Examples
    --------
    A parameter value near the van der Pol Hopf point ``mu = 0`` is refined by Newton:

    >>> import normalform as nf
    >>> from normalform.continuation import continue_from_hopf
    >>> vdp = nf.System.from_mechanical(["x"], [[1]], [["-mu"]], [[1]], N=["x**2*x_dot"],
    ...                                 parameters={"mu": 0}, name="vdp",
    ...                                 hopf={"parameter": "mu", "bracket": (-0.5, 0.5)})
    >>> from normalform.continuation._arclength import resolve_hopf
    >>> hp = resolve_hopf(vdp, 1e-4)
    >>> abs(hp.value) < 1e-12, round(hp.omega, 9)
    (True, 1.0)
    """
    k = system_kernels(system)
    if hopf is None:
        hp = hopf_point(system, parameter, bracket, parameter_values=parameter_values)
        _check_simple(hp)
        return hp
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
    _check_simple(hopf)
    try:
        value = float(hopf)
    except (TypeError, ValueError):
        raise ModelError(f"hopf must be a HopfPoint, a parameter value or None, got {hopf!r}.") from None
    parameter = _resolve_parameter(system, parameter)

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
            f"(eigenvalues {np.round(ev, 6)}).", advice=_LOCATE_HOPF)
    lam = up[np.argmin(np.abs(up.real) / np.abs(up))]
    if abs(lam.real) > rel_tol * abs(lam):
        raise NotAHopfPointError(
            f"{parameter} = {value:g} is not a Hopf point: the complex pair nearest the imaginary axis is "
            f"{lam.real:.6g} +- {lam.imag:.6g}i (|Re/lambda| = {abs(lam.real) / abs(lam):.3g} > {rel_tol:g}).",
            advice=_LOCATE_HOPF)
    return refine_hopf(system, parameter, value, parameter_values=parameter_values, guess=x0, omega=float(lam.imag))


def _check_simple(hp) -> None:
    """A defective pair cannot start a branch: say what applies instead."""
    if isinstance(hp, DefectiveHopfPoint):
        raise DefectivePairError(
            f"the imaginary pair at {hp.parameter} = {hp.value:.10g} is non-semi-simple (a Jordan block: the "
            "eigenvalues split like the square root of the parameter distance), not a simple Hopf point, so the "
            "Hopf theorem does not apply and no single branch of periodic orbits is born there. What applies "
            "instead is the unfolding of this 1:1 resonance (a double imaginary pair with one Jordan block, as in "
            "the reversible or Hamiltonian Hopf bifurcation).", advice=_SIMPLE_START)


# ---------------------------------------------------------------------- linear algebra
class _Linearization:
    """The bordered Jacobian at one point, factorised; solves with other border rows too.

    ``J = [[F_u], [border]]`` with ``k`` border rows.  For border rows ``B'`` the matrix is
    ``J + E (B' - B)`` (``E`` selects the last ``k`` rows), solved by the
    Sherman-Morrison-Woodbury formula with ``k`` extra solves (cached).
    """

    def __init__(self, solve: Callable, border: np.ndarray, monodromy: Callable):
        self.base = solve
        self.border = np.array(border, float)
        self._monodromy = monodromy
        self._Z = None

    @property
    def monodromy(self) -> np.ndarray:
        if callable(self._monodromy):
            self._monodromy = self._monodromy()
        return self._monodromy

    def solver(self, border: np.ndarray) -> Callable | None:
        dB = border - self.border
        if not np.any(dB):
            return self.base
        k, size = self.border.shape
        if self._Z is None:
            E = np.zeros(size)
            Z = np.empty((size, k))
            for i in range(k):
                E[:] = 0.0
                E[size - k + i] = 1.0
                Z[:, i] = self.base(E)
            self._Z = Z
        Z = self._Z
        S = np.eye(k) + dB @ Z
        if not np.all(np.isfinite(S)) or np.linalg.cond(S) > 1e8:
            return None
        Si = np.linalg.inv(S)

        def solve(r):
            x = self.base(r)
            return x - Z @ (Si @ (dB @ x))

        return solve


class _Engine:
    """The numerics of one continuation: collocation, corrector, tangent, multipliers."""

    def __init__(self, system: System, parameter: str, pvec: np.ndarray, settings: ContinuationSettings,
                 mesh: np.ndarray | None = None):
        self.system = system
        self.kernels = system_kernels(system)
        self.pindex = _index(system, parameter)
        self.parameter = system.parameter_names[self.pindex]
        self.pvec = np.array(pvec, float)
        self.s = settings
        mesh = np.linspace(0.0, 1.0, settings.ntst + 1) if mesh is None else np.asarray(mesh, float)
        self.coll = Collocation(self.kernels, self.pvec, self.pindex, mesh, settings.ncol)
        solver = settings.solver
        if solver == "auto":
            solver = "condensed" if system.n <= CONDENSED_MAX_STATES else "sparse"
        self.solver = solver
        self.n_lu = 0
        self.n_residuals = 0

    # weighted inner product <a, b>_W = theta_x int a_x . b_x dtau + theta_T a_T b_T + theta_p a_p b_p,
    # through the mesh's Gram matrix (one sparse product)
    def wgrad(self, t: np.ndarray) -> np.ndarray:
        """Gradient of u -> <t, u>_W."""
        tx, tT, tp = self.s.weights
        g = np.empty(t.size)
        g[:-2] = self.coll._gram @ t[:-2]
        if tx != 1.0:
            g[:-2] *= tx
        g[-2] = tT * t[-2]
        g[-1] = tp * t[-1]
        return g

    def wdot(self, a: np.ndarray, b: np.ndarray) -> float:
        return float(a @ self.wgrad(b))

    def wnorm(self, a):
        return math.sqrt(max(self.wdot(a, a), 0.0))

    def phase(self, uref):
        """Gradient and value at ``uref`` of the integral phase condition relative to ``uref``."""
        g = self.coll._phase_matrix @ uref[:-2]
        return g, float(g @ uref[:-2])

    # linearisation
    def linearize(self, u: np.ndarray, border: np.ndarray, general: bool = True) -> _Linearization:
        """Factorise the Jacobian at ``u`` bordered by ``border`` (2 rows).

        The collocation and periodicity residuals at ``u``, computed on the way, are kept
        (``.core_residual``) so that the corrector does not evaluate them again.  ``general``
        (condensed solver): Newton steps will be solved (see
        :class:`~._condensation.CondensedLU`); ``False`` at a converged point, whose
        factorisation serves the tangent and the multipliers first.
        """
        self.n_lu += 1
        c = self.coll
        if self.solver == "condensed":
            R, lu = c._condensed(u, border, general)
            lin = _Linearization(lu.solve, border, lambda: lu.monodromy)
            lin.core_residual = R
            return lin
        X, T, p = c.split(u)
        R, C, G = c.blocks(X, T, c.params(p), (self.pindex,))
        cols = np.zeros((c.size - 2, 2))
        cols[:G.shape[0] * G.shape[1]] = G.reshape(-1, 2)
        J = c.bordered_pattern(2, 2).matrix(c.core_values(C), cols, border)
        lu = spla.splu(J, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.1)
        lin = _Linearization(lu.solve, border, lambda: c.monodromy(u))
        lin.core_residual = np.concatenate([R, X[:, -1] - X[:, 0]])
        return lin

    def full_residual(self, core, u, pg, pref, row, c0) -> np.ndarray:
        """The corrector's residual from the collocation + periodicity part ``core``."""
        F = np.empty(u.size)
        F[:-2] = core
        F[-2] = pg @ u[:-2] - pref
        F[-1] = row @ u - c0
        return F

    def residual(self, u, pg, pref, row, c0) -> np.ndarray:
        """Collocation, periodicity, phase and arclength residuals at ``u``."""
        self.n_residuals += 1
        c = self.coll
        n, nx = c.n, u.size - 2
        X, T, p = c.split(u)
        F = np.empty(u.size)
        F[:nx - n] = c.colloc_residual(X, T, c.params(p))
        F[nx - n:nx] = u[nx - n:nx] - u[:n]
        F[-2] = pg @ u[:-2] - pref
        F[-1] = row @ u - c0
        return F

    def correct(self, upred, direction, uref, lin: _Linearization | None = None, direction_grad=None):
        """Newton on F(u) = 0, <direction, u - upred>_W = 0 with phase reference ``uref``.

        Returns ``(u, iterations, residual, linearization at u)`` or ``None``.  ``lin`` (the
        factorisation at a nearby point) is used as a chord Jacobian while it contracts.
        ``direction_grad``: ``wgrad(direction)`` when the caller has it (the arclength row).
        """
        with np.errstate(all="ignore"):
            try:
                return self._correct(upred, direction, uref, lin, direction_grad)
            except (RuntimeError, ValueError, np.linalg.LinAlgError):
                return None

    def _correct(self, upred, direction, uref, lin, direction_grad=None):
        pg, pref = self.phase(uref)
        row = self.wgrad(direction) if direction_grad is None else direction_grad
        c0 = float(row @ upred)
        border = np.zeros((2, row.size))  # [phase condition; arclength condition]
        border[0, :-2] = pg
        border[1] = row
        s = self.s
        self.first_correction = np.inf
        solve = lin.solver(border) if lin is not None else None
        u = upred.copy()
        fresh = solve is None
        known = None  # the residual at u when a factorisation there computed it
        if fresh:
            lin_u = self.linearize(u, border)
            solve, known = lin_u.base, lin_u.core_residual
        last = np.inf
        since = 0  # iterations with the current factorisation
        refactored = 0
        for it in range(1, s.newton_maxiter + 1):
            F = self.residual(u, pg, pref, row, c0) if known is None else \
                self.full_residual(known, u, pg, pref, row, c0)
            known = None
            if not np.isfinite(F).all():
                return None
            du = solve(-F)
            step = np.abs(du).max()  # NaN or inf unless du is finite
            if not math.isfinite(step):
                return None
            u = u + du
            since += 1
            scale = 1.0 + np.abs(u).max()
            tol = s.newton_tol * scale
            if it == 1:
                self.first_correction = step / scale
            ratio = step / last
            if step <= tol:
                return self._finish(u, it, pg, pref, row, c0, border)
            if fresh and since >= 2 and ratio > 1.0:
                return None  # not contracting even with a fresh Jacobian: reject the step
            # refactorise when the chord steps contract too slowly to finish in a few more
            slow = ratio >= s.chord_contraction or (ratio > 0 and math.log(tol / step) / math.log(ratio) > 3)
            if (since >= 2 and slow) or (ratio > 1.0 and not fresh):
                if refactored >= 3:
                    return None
                lin_u = self.linearize(u, border)  # a Newton step from here
                solve, known = lin_u.base, lin_u.core_residual
                fresh, since, step, refactored = True, 0, np.inf, refactored + 1
            last = step
        return None

    def _finish(self, u, it, pg, pref, row, c0, border):
        lin = self.linearize(u, border, general=False)  # for the tangent and the multipliers first
        Fend = self.full_residual(lin.core_residual, u, pg, pref, row, c0)
        if not np.isfinite(Fend).all():
            return None
        return u, it, float(np.abs(Fend).max()), lin

    def tangent(self, u, lin: _Linearization, t_old, t_old_grad=None):
        """Unit tangent (weighted norm) at ``u``, oriented along ``t_old``: ``J t = e_last``.

        ``t_old_grad``: ``wgrad(t_old)`` when the caller has it (the corrector's arclength row).
        """
        rhs = np.zeros(u.size)
        rhs[-1] = 1.0
        t = lin.base(rhs)
        if not np.isfinite(t).all():
            return None
        t = t / self.wnorm(t)
        g_old = self.wgrad(t_old) if t_old_grad is None else t_old_grad
        if float(t @ g_old) < 0:  # <t, t_old>_W
            t = -t
        return t

    # point data
    def multipliers(self, lin: _Linearization) -> dict:
        mult = np.linalg.eigvals(lin.monodromy)
        return self.classify(mult)

    def classify(self, mult) -> dict:
        """Sorted multipliers, the trivial one, stability, and what the event tests need.

        Computed once per point: ``nontriv`` (the non-trivial multipliers), ``real`` (which of
        them are real, ``|Im m| <= 1e-8 max(1, |m|)``) and ``counts`` (:meth:`counts`), which
        the test functions of this step and of the next read.
        """
        mult = np.asarray(mult, complex)
        mult = mult[np.argsort(-np.abs(mult), kind="stable")]
        itriv = int(np.argmin(np.abs(mult - 1.0)))
        nontriv = np.concatenate([mult[:itriv], mult[itriv + 1:]])
        tol = self.s.stability_tol
        size = np.abs(nontriv)
        out = size > 1 + tol
        real = np.abs(nontriv.imag) <= 1e-8 * np.maximum(1.0, size)
        out_real = out & real
        counts = (int(np.count_nonzero(out_real & (nontriv.real > 0))),
                  int(np.count_nonzero(out_real & (nontriv.real < 0))), int(np.count_nonzero(out & ~real)))
        return dict(mult=mult, itriv=itriv, n_unstable=int(np.count_nonzero(out)),
                    triv_err=float(abs(mult[itriv] - 1.0)), nontriv=nontriv, real=real, counts=counts)

    def counts(self, d):
        """(#real > +1, #real < -1, #complex outside) among non-trivial multipliers."""
        return d["counts"]


def _test_pd(d):
    """Period-doubling test: ``-m - 1`` for the real negative multiplier nearest -1 (NaN if none)."""
    m = d["nontriv"]
    real = m[d["real"]].real
    neg = real[real < 0]
    if neg.size == 0:
        return np.nan
    r = neg[np.argmin(np.abs(neg + 1))]
    return float(-r - 1.0)


def _test_ns(d):
    """Neimark-Sacker test: ``|m| - 1`` for the complex multiplier nearest the unit circle (NaN if none)."""
    m = d["nontriv"]
    cx = m[~d["real"]]
    if cx.size == 0:
        return np.nan
    a = np.abs(cx)
    return float(a[np.argmin(np.abs(a - 1))] - 1.0)


def _tests(u, t, d):
    return {"LP": float(t[-1]), "PD": _test_pd(d), "NS": _test_ns(d)}


# ---------------------------------------------------------------------- iterator: problem, state, record
@dataclass(frozen=True)
class _Start:
    """Where a branch starts: the bifurcation point as a (degenerate) orbit and a predictor off it."""

    label: str  # "HB" or "PD"
    u0: np.ndarray  # the start point on the engine's mesh (zero amplitude orbit, or doubled orbit)
    guess: np.ndarray  # predictor of the first orbit of the new branch
    multipliers: np.ndarray  # at the start point
    hopf: Any = None
    parent: Any = None
    what: str = "Hopf point"


@dataclass(frozen=True)
class _Problem:
    engine: _Engine
    start: _Start
    window: tuple[float, float] | None
    bracket: tuple[float, float] | None
    values: tuple[float, ...]
    progress: Any
    request: str  # how the user asked for the window (for messages)


@dataclass
class _Point:
    u: np.ndarray
    coll: Collocation
    mult: dict
    step: float
    iterations: int
    residual: float


@dataclass
class _Record:
    """The points computed so far and the labels of special points."""

    points: list = field(default_factory=list)
    special: list = field(default_factory=list)  # (kind, index, test value)
    t_start: float = field(default_factory=time.perf_counter)

    def add(self, problem: _Problem, u, d, ds_used, it, res, label=None, test=0.0):
        eng = problem.engine
        self.points.append(_Point(u.copy(), eng.coll, d, ds_used, it, res))
        if label:
            self.special.append((label, len(self.points) - 1, test))
        if problem.progress:
            self._progress(problem, label)

    def _progress(self, problem, label):
        eng = problem.engine
        pt = self.points[-1]
        X, T, p = pt.coll.split(pt.u)
        mx, mn = pt.coll.extrema(X)
        amp = 0.5 * (mx - mn)
        info = dict(point=len(self.points) - 1, value=p, period=T, amplitude=amp, stable=pt.mult["n_unstable"] == 0,
                    label=label or "", ds=pt.step, elapsed=time.perf_counter() - self.t_start)
        j = int(np.argmax(amp))
        line = (f"[continue] {info['point']:4d} {label or '':2s} {eng.parameter} = {p:.8g}  T = {T:.8g}  "
                f"amp({eng.system.state_names[j]}) = {amp[j]:.6g}  "
                f"{'stable' if info['stable'] else 'unstable'}  ds = {pt.step:.3g}  "
                f"{info['elapsed']:.1f}s")
        report_progress(problem.progress, "continue", info["point"], None, line, **info)

    def build(self, problem: _Problem, status: str, message: str) -> Branch:
        eng = problem.engine
        s = eng.s
        sysm = eng.system
        P = self.points
        X = np.array([pt.u[:-2].reshape(pt.coll.nnodes, pt.coll.n).T for pt in P])  # (points, n, nodes)
        meas = Collocation._orbit_measures([pt.coll for pt in P], X)  # all points in one batched pass
        rows = [dict(value=float(pt.u[-1]), period=float(pt.u[-2]), amp=meas["amplitude"][i],
                     harm=meas["harmonic"][i], mean=meas["mean"][i], mesh_error=float(meas["mesh_error"][i]),
                     nodes=X[i], mesh=pt.coll.mesh.copy()) for i, pt in enumerate(P)]
        return Branch(
            parameter=eng.parameter,
            state_names=tuple(sysm.state_names),
            values=np.array([r["value"] for r in rows]),
            periods=np.array([r["period"] for r in rows]),
            amplitudes=np.array([r["amp"] for r in rows]),
            harmonics=np.array([r["harm"] for r in rows]),
            means=np.array([r["mean"] for r in rows]),
            multipliers=np.array([pt.mult["mult"] for pt in P]),
            stable=np.array([pt.mult["n_unstable"] == 0 for pt in P]),
            n_unstable=np.array([pt.mult["n_unstable"] for pt in P], dtype=int),
            special_points=tuple(
                SpecialPoint(kind, i, rows[i]["value"], rows[i]["period"],
                             dict(zip(sysm.state_names, map(float, rows[i]["amp"]))), P[i].mult["mult"], test)
                for kind, i, test in self.special),
            orbits=tuple(Orbit(r["value"], r["period"], r["mesh"], s.ncol, r["nodes"]) for r in rows),
            status=status,
            message=message,
            ntst=s.ntst,
            ncol=s.ncol,
            diagnostics=dict(
                newton_iterations=np.array([pt.iterations for pt in P]), residual=np.array([pt.residual for pt in P]),
                mesh_error=np.array([r["mesh_error"] for r in rows]),
                trivial_multiplier_error=np.array([pt.mult["triv_err"] for pt in P]),
                step=np.array([pt.step for pt in P]), factorizations=eng.n_lu, residual_evaluations=eng.n_residuals,
                solver=eng.solver, window=None if problem.window is None else list(problem.window),
                parameter_values={name: float(v) for name, v in zip(sysm.parameter_names, eng.pvec)},
                elapsed_seconds=time.perf_counter() - self.t_start,
                settings={k: getattr(s, k) for k in s.__dataclass_fields__},
            ),
            hopf=problem.start.hopf,
            system=sysm,
            parent=problem.start.parent,
        )


@dataclass
class _State:
    """Mutable iterator state: the last accepted point and what is needed to step from it."""

    u: np.ndarray
    t: np.ndarray
    d: dict
    lin: _Linearization | None
    tests: dict
    ds: float
    steps: int = 1
    tgrad: np.ndarray | None = None  # wgrad(t), when known


class _Stop(Exception):
    def __init__(self, status: str, message: str, error=None, info=None):
        super().__init__(message)
        self.status, self.message, self.error, self.info = status, message, error, info


def _first_orbit(problem: _Problem, rec: _Record) -> _State:
    """Record the start point, correct the first orbit of the new branch, check the window."""
    eng, st = problem.engine, problem.start
    s = eng.s
    d0 = eng.classify(st.multipliers)
    rec.add(problem, st.u0, d0, 0.0, 0, 0.0, st.label)
    secant = st.guess - st.u0
    sn = eng.wnorm(secant)
    if not sn > 0:
        raise ModelError("the initial guess coincides with the start point; give a nonzero amplitude.")
    d_dir = secant / sn
    out = eng.correct(st.guess, d_dir, st.guess)
    if out is None:
        raise _Stop("newton_failed", f"the corrector did not converge from the start predictor at the {st.what}; "
                    "try a smaller ds/amplitude0 or a better initial_guess.")
    u, it, res, lin = out
    if eng.wnorm(u - st.u0) < 1e-3 * sn:
        raise _Stop("newton_failed", "the first orbit collapsed onto the start point.")
    t = eng.tangent(u, lin, d_dir)
    if t is None:
        raise _Stop("newton_failed", "singular Jacobian at the first orbit.")
    d = eng.multipliers(lin)
    p0, p1 = float(st.u0[-1]), float(u[-1])
    if problem.window is not None:
        lo, hi = problem.window
        tol = 1e-12 * (1.0 + abs(p0))
        if not lo - tol <= p1 <= hi + tol:
            info = dict(parameter=eng.parameter, start=p0, first=p1, side=">" if p1 > p0 else "<",
                        window=(lo, hi), what=st.what)
            raise _Stop("wrong_side", wrong_side_message(info), WrongSideError, info)
    rec.add(problem, u, d, sn, it, res)
    return _State(u=u, t=t, d=d, lin=lin, tests=_tests(u, t, d), ds=s.ds)


def wrong_side_message(info: Mapping[str, Any]) -> str:
    """Why a branch was not continued: it is born on the other side of its start.

    What to do is the :attr:`~normalform.errors.WrongSideError.advice`, worded per interface.
    """
    par, p0, side = info["parameter"], info["start"], info["side"]
    other = "<" if side == ">" else ">"
    lo, hi = info["window"]
    return (f"no periodic orbits are born on the side {par} {other} {p0:.10g} of the {info['what']}: the branch "
            f"starting there goes to {par} {side} {p0:.10g} (first orbit at {par} = {info['first']:.8g}), outside "
            f"the window [{lo:.8g}, {hi:.8g}]. Continue towards {par} {side} {p0:.6g}, through the fold if the "
            "branch has one.")


def _step(problem: _Problem, state: _State, rec: _Record) -> None:
    """One accepted step from ``state`` (updated in place); raises :class:`_Stop` at the end."""
    eng = problem.engine
    s = eng.s
    if state.steps >= s.max_steps:
        msg = f"step budget max_steps={s.max_steps} used up at {eng.parameter} = {state.u[-1]:.6g}"
        if problem.window is None:
            raise _Stop("max_steps", msg)
        raise _Stop("max_steps", msg + f" inside the window [{problem.window[0]:g}, {problem.window[1]:g}]",
                    MaxStepsError)
    u, t = state.u, state.t
    # W t, the gradient of <t, .>_W: the arclength row of the corrector and the orientation of the
    # new tangent; kept from the angle test of the last step, W t_new
    tgrad = eng.wgrad(t) if state.tgrad is None else state.tgrad
    while True:
        ds = state.ds
        out = eng.correct(u + ds * t, t, u, state.lin if s.reuse_jacobian else None, tgrad)
        tn = None
        if out is not None:
            un, it, res, lin_n = out
            tn = eng.tangent(un, lin_n, t, tgrad)
            if tn is not None:
                tgrad_n = eng.wgrad(tn)
                cosang = min(max(float(t @ tgrad_n), -1.0), 1.0)  # <t, tn>_W
                if math.acos(cosang) > s.max_angle and ds > s.ds_min * 1.0001:
                    tn = None
        if out is not None and tn is not None:
            break
        state.ds *= 0.5
        if state.ds < s.ds_min:
            raise _Stop("newton_failed", f"the corrector failed at the smallest step ds_min={s.ds_min:g} near "
                        f"{eng.parameter} = {u[-1]:.8g} (period {u[-2]:.6g}); the branch may end "
                        "(infinite period, singular model) or need a finer mesh or smaller ds_max",
                        ContinuationError)
    state.steps += 1
    dn = eng.multipliers(lin_n)
    tests_n = _tests(un, tn, dn)
    events = _events(problem, state, un, tn, dn, tests_n)
    located = []
    for kind, fn, *target in events:
        loc = _pin_between(eng, state, ds, un, lin_n, target[0]) if target else None
        if loc is None:
            loc = _locate(eng, state, fn, ds, un, tn, dn)
            if target:
                loc = _pin(eng, loc, u, target[0]) or loc
        located.append((loc[0], kind, loc))
    located.sort(key=lambda r: (r[0], r[1] == "EP"))
    for sval, kind, (_, uu, tt, dd, it2, res2, test) in located:
        if kind == "BR":
            rec.add(problem, uu, dd, sval, it2, res2, "EP", test)
            b = problem.bracket
            raise _Stop("left_bracket", f"the branch left the bracket [{b[0]:g}, {b[1]:g}] at "
                        f"{eng.parameter} = {uu[-1]:.8g}", BranchLeftBracketError)
        same = (kind == "EP" and rec.special and rec.special[-1][0] == "UZ"
                and rec.points[rec.special[-1][1]].u[-1] == uu[-1])
        if same:
            rec.special.append(("EP", rec.special[-1][1], test))  # the same orbit, two labels
        else:
            rec.add(problem, uu, dd, sval, it2, res2, kind, test)
        if kind == "EP":
            raise _Stop("complete", f"reached the end {uu[-1]:.10g} of the window")
    rec.add(problem, un, dn, ds, it, res)
    state.u, state.t, state.d, state.lin, state.tests, state.tgrad = un, tn, dn, lin_n, tests_n, tgrad_n
    # step control
    e0 = eng.first_correction
    if e0 <= s.easy_correction:
        state.ds = min(ds * s.growth, s.ds_max)
    elif e0 > s.hard_correction or it >= s.newton_maxiter - 3:
        state.ds = max(ds * 0.7, s.ds_min)
    if s.adapt and state.steps % s.adapt == 0:
        _adapt(eng, state)


def _events(problem, state, un, tn, dn, tests_n):
    """Special points between the state and the new point: (kind, test function[, target])."""
    eng = problem.engine
    u, d, tests = state.u, state.d, state.tests
    events = []
    ca, cb = eng.counts(d), eng.counts(dn)
    if np.sign(tests["LP"]) != np.sign(tests_n["LP"]) and tests["LP"] != 0:
        events.append(("LP", lambda uu, tt, dd: tt[-1]))
    if ca[1] != cb[1] and np.isfinite(tests["PD"]) and np.isfinite(tests_n["PD"]):
        events.append(("PD", lambda uu, tt, dd: _test_pd(dd)))
    if ca[2] != cb[2] and np.isfinite(tests["NS"]) and np.isfinite(tests_n["NS"]):
        events.append(("NS", lambda uu, tt, dd: _test_ns(dd)))

    def crossing(val):
        return (u[-1] - val) * (un[-1] - val) <= 0 and un[-1] != u[-1] and u[-1] != val

    def at(v):
        return lambda uu, tt, dd: uu[-1] - v

    for v in problem.values:
        if crossing(v):
            events.append(("UZ", at(v), v))
    if problem.window is not None:
        for edge in problem.window:
            if crossing(edge):
                events.append(("EP", at(edge), edge))
    if problem.bracket is not None and not problem.bracket[0] <= un[-1] <= problem.bracket[1]:
        edge = problem.bracket[0] if un[-1] < problem.bracket[0] else problem.bracket[1]
        events.append(("BR", at(edge), edge))
    return events


def _run(problem: _Problem) -> Branch:
    rec = _Record()
    try:
        state = _first_orbit(problem, rec)
        while True:
            _step(problem, state, rec)
    except _Stop as stop:
        branch = rec.build(problem, stop.status, stop.message)
        if stop.error is None:
            return branch
        exc = stop.error(stop.message, branch)
        exc.info = stop.info
        raise exc from None


def _locate(eng: _Engine, state: _State, fn, ds, ub, tb, db):
    """Illinois iteration on the arclength step for a zero of fn(u, t, d) between the state and ub."""
    ua, ta, da = state.u, state.t, state.d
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
        out = eng.correct(ua + sc * ta, ta, ua, state.lin)
        if out is None:
            sc = 0.5 * (sa + sb)
            out = eng.correct(ua + sc * ta, ta, ua, state.lin)
            if out is None:
                break
        uc, it, res, lin_c = out
        tc = eng.tangent(uc, lin_c, ta)
        if tc is None:
            break
        dc = eng.multipliers(lin_c)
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


def _pin_between(eng: _Engine, state: _State, ds, un, lin_n, value):
    """The orbit at parameter ``value`` between the state and ``un``, by one corrector.

    A test function linear in the parameter (an end of the window, a ``values`` entry, a
    bracket edge) needs no root finding: the predictor interpolates linearly between the two
    points at the crossing fraction ``theta``, and the corrector pins the parameter (border
    row ``e_p``, phase relative to the state's orbit, as :func:`_pin`), starting with the
    factorisation of the nearer point (chord steps; the border change enters by
    Sherman-Morrison-Woodbury).  Returns what :func:`_locate` returns, or ``None`` (the
    caller then locates and pins).
    """
    if eng.s.weights[2] == 0:
        return None
    u = state.u
    theta = (value - u[-1]) / (un[-1] - u[-1])
    up = u + theta * (un - u)
    up[-1] = value
    e = np.zeros(u.size)
    e[-1] = 1.0
    out = eng.correct(up, e, u, lin_n if theta >= 0.5 else state.lin)
    if out is None:
        return None
    uu, it, res, lin = out
    return theta * ds, uu, None, eng.multipliers(lin), it, res, float(uu[-1] - value)


def _pin(eng: _Engine, loc, uref, value):
    """Re-correct a located point with the parameter pinned to ``value`` exactly."""
    sc, uc, tc, dc, it, res, fc = loc
    if fc == 0.0 or eng.s.weights[2] == 0:
        return None
    up = uc.copy()
    up[-1] = value
    e = np.zeros(uc.size)
    e[-1] = 1.0
    out = eng.correct(up, e, uref)
    if out is None:
        return None
    un, it2, res2, lin = out
    return sc, un, tc, eng.multipliers(lin), it2, res2, float(un[-1] - value)


def _adapt(eng: _Engine, state: _State) -> None:
    c = eng.coll
    X, T, p = c.split(state.u)
    new_mesh = c.adapted_mesh(X)
    if np.max(np.abs(new_mesh - c.mesh)) < 1e-3 / c.ntst:
        return
    nc = c.remesh(X, new_mesh)
    Xt, tT, tp = c.split(state.t)
    both = c.interpolate_to(np.vstack([X, Xt]), nc)  # the orbit and the tangent in one evaluation
    Xn, Xtn = both[:c.n], both[c.n:]
    eng.coll = nc
    state.u = nc.join(Xn, T, p)
    tn = nc.join(Xtn, tT, tp)
    state.t = tn / eng.wnorm(tn)
    state.tgrad = None  # another tangent, another Gram matrix
    state.lin = None  # another discretisation: refactorise at the next step


# ---------------------------------------------------------------------- public driver
def continue_from_hopf(
    system: System,
    hopf: HopfPoint | float | None = None,
    *,
    parameter: str | None = None,
    to: float | None = None,
    window: Sequence[float] | None = None,
    bracket: Sequence[float] | None = None,
    parameter_values: Mapping[str, Any] | None = None,
    hopf_bracket: Sequence[float] | None = None,
    initial_guess: Callable | tuple | None = None,
    amplitude0: float | None = None,
    values: Sequence[float] = (),
    settings: ContinuationSettings | None = None,
    progress: Progress = False,
    **options,
) -> Branch:
    """Continue the branch of periodic orbits born at a Hopf point.

    Parameters
    ----------
    system : System
    hopf : HopfPoint, float or None
        The start: a HopfPoint, or the parameter value near which one is refined;
        ``None`` locates the first Hopf point in
        ``hopf_bracket`` (default: the model's ``[hopf]`` bracket).
    parameter : str, optional
        Continuation parameter (default: the model's Hopf parameter).
    to : float, optional
        One end of the parameter window; the other is the Hopf value (AUTO's RL0/RL1).  The
        branch stops, ``status "complete"``, where it first reaches either end (located
        exactly, ``EP``); a fold inside the window is reported (``LP``) and passed.
    window : (lo, hi), optional
        The window itself (instead of ``to``); it must contain the Hopf value.  Without
        ``to`` and ``window`` the run ends after ``max_steps`` (status ``"max_steps"``).
    bracket : (lo, hi), optional
        A region the branch must not leave; leaving it raises
        :class:`BranchLeftBracketError` (``.branch`` holds the part inside, ending at the exit
        point).  Use ``window`` for a normal stop.
    parameter_values : mapping, optional
        Values of the other parameters.
    hopf_bracket : (lo, hi), optional
        Where to locate the Hopf point when ``hopf`` is None (default: the model's).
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
        Parameter values at which to locate and label orbits (``UZ``); inside the window.
    settings : ContinuationSettings, optional
        Numerical settings (default ``ContinuationSettings()``).
    progress : bool or callable
        ``True`` prints (a bar, or one line per accepted point on stderr); a callable receives a
        :class:`normalform.progress.ProgressEvent` per accepted point (``data``: ``point``, ``value``, ``period``,
        ``amplitude``, ``stable``, ``label``, ``ds``, ``elapsed``).
    **options
        Fields of :class:`ContinuationSettings` overriding ``settings`` (e.g. ``ntst=20``).

    Returns
    -------
    Branch
        ``status == "complete"`` when an end of the window was reached, else ``"max_steps"``.

    Raises
    ------
    NotAHopfPointError
        ``hopf`` is not a Hopf point (:class:`~normalform.errors.DefectivePairError` for a
        non-semi-simple pair).
    WrongSideError
        The window lies on the side of the Hopf point where no cycles are born.
    ContinuationError
        The corrector failed at the smallest step (``status "newton_failed"``), or the step
        budget ran out inside the window (:class:`MaxStepsError`); ``.branch`` holds the
        points computed so far.
    BranchLeftBracketError
        The branch left ``bracket``.

    See Also
    --------
    NormalForm.lco : the normal-form prediction the branch checks.
    continue_from_period_doubling : switch at a period doubling.

    Examples
    --------
    The van der Pol oscillator ``x'' - (mu - x^2) x' + x = 0``: amplitude ``2 sqrt(mu)``,
    period ``2 pi (1 + mu^2 / 16 + O(mu^3))``:

    >>> import normalform as nf
    >>> from normalform.continuation import continue_from_hopf
    >>> vdp = nf.System.from_mechanical(["x"], [[1]], [["-mu"]], [[1]], N=["x**2*x_dot"],
    ...                                 parameters={"mu": 0}, name="vdp",
    ...                                 hopf={"parameter": "mu", "bracket": (-0.5, 0.5)})
    >>> branch = continue_from_hopf(vdp, to=0.04)
    >>> print(f"{branch.values[-1]:.6f} {branch.amplitude('x')[-1]:.4f} {branch.periods[-1]:.4f}")
    0.040000 0.4000 6.2838
    """
    settings = _settings(settings, options)
    if parameter is None and isinstance(hopf, HopfPoint):
        parameter = hopf.parameter
    parameter = _resolve_parameter(system, parameter)
    hp = resolve_hopf(system, hopf, parameter, bracket=hopf_bracket, parameter_values=parameter_values)
    if hp.parameter != parameter:
        raise ModelError(f"the Hopf point is in {hp.parameter!r}, the continuation parameter is {parameter!r}.")
    win = parameter_window(hp.value, to, window, parameter)
    values = tuple(float(v) for v in values)
    if win is not None:
        bad = [v for v in values if not win[0] <= v <= win[1]]
        if bad:
            raise OptionError(f"values {bad} are outside the window [{win[0]:g}, {win[1]:g}].")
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
    start = _hopf_start(eng, hp, initial_guess, amplitude0)
    request = (f"to = {to:g}" if to is not None else
               f"window [{win[0]:g}, {win[1]:g}]" if win is not None else "no window")
    return _run(_Problem(eng, start, win, bracket, values, progress_reporter(progress), request))


def continue_orbit(*args, **kwargs) -> Branch:  # pragma: no cover - alias
    """Alias of :func:`continue_from_hopf`."""
    return continue_from_hopf(*args, **kwargs)


def _hopf_start(eng: _Engine, hp: HopfPoint, initial_guess, amplitude0) -> _Start:
    c = eng.coll
    tau = c.node_times
    x0 = np.asarray(hp.equilibrium, float)
    T0 = 2 * math.pi / hp.omega
    uH = c.join(np.repeat(x0[:, None], tau.size, axis=1), T0, hp.value)
    mult = np.exp(np.asarray(hp.eigenvalues) * T0)  # exact multipliers of the equilibrium
    if initial_guess is None:
        phi = 2.0 * np.real(np.asarray(hp.q)[:, None] * np.exp(2j * math.pi * tau)[None, :])
        if amplitude0 is None:
            nphi = math.sqrt(eng.s.weights[0] * c.inner(phi, phi))
            amplitude0 = eng.s.ds / nphi
        X = x0[:, None] + amplitude0 * phi
        return _Start("HB", uH, c.join(X, T0, hp.value), mult, hp)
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
    return _Start("HB", uH, c.join(X, float(T), float(p)), mult, hp)
