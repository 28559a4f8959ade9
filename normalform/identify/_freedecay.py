"""Linear grey-box identification from a free decay by prediction error (paper 001, (5.7)-(5.10)).

The model is the linearisation of a :class:`~normalform.System` at its equilibrium (the
origin) at fixed parameter values ``at`` (for the rig: zero wind, ``U = 0``)::

    z(k+1) = A_Ts(theta) z(k),  A_Ts(theta) = exp(B(theta) Ts),    (5.7), (5.8)
    y(k)   = C z(k) + w(k),

with ``B(theta)`` the model's Jacobian (:attr:`System.jacobian`, compiled once by
:func:`normalform.model.compile_expressions`) and ``C`` selecting the measured states.  The
unknown vector is configurable (:class:`GreyBoxParametrisation`): model parameters, derived
parameters tied to model parameters (e.g. the authors' ``r_a`` with ``I_a = m_w (b r_a)^2``,
``k_a = I_a w_a^2`` at a measured pitch frequency ``w_a``), and entries of the initial state.
The prediction error (5.9) of this output-error model is minimised in the weighted
least-squares sense (5.10) by :func:`scipy.optimize.least_squares` with the *exact*
discrete-time sensitivities (the sensitivity equations are propagated with the augmented
matrix ``exp([[B, 0], [dB/dtheta_j, B]] Ts)``); the channel weights are the inverse noise
levels, re-estimated from the residual (the Gaussian maximum-likelihood criterion for
independent channels).  Confidence intervals come from the Jacobian: ``cov = s^2 (J^T J)^-1``
(white noise), and a Newey-West (Bartlett) sandwich estimate that allows for coloured
residuals, both computed from the SVD of the column-scaled Jacobian (:mod:`._lsq`; its
condition number is reported).  Whiteness of the residual is tested (autocorrelation, Ljung-Box).

The default unknowns (:func:`free_parametrisation`) are the stiffness and damping of both
degrees of freedom (``k_h, c_h, k_a, c_a`` for the rig) and the full initial state, so a rig
configuration with another spring is identified without options; the paper's and the authors'
parametrisations (which tie ``k_a = I_a w_a^2`` to a measured pitch frequency) remain available.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import numpy as np
import scipy.linalg as sla
import scipy.optimize as sopt
import scipy.stats as sst
import sympy as sp

from .._frozen import FrozenResult
from ..errors import ConvergenceError, DataError, DegenerateError, ModelError, OptionError, ParameterError
from ..model._kernels import compile_expressions, system_kernels
from ..convention import CONVENTION
from ..equilibria._hopf_point import parameter_vector
from ._data import FreeDecayRecord, free_decay_record
from ._lsq import scaled_gauss_newton
from ._flutter import find_hopf
from ._progress import TaskReporter
from ..progress import Progress

__all__ = [
    "GreyBoxParametrisation",
    "default_free_parameters",
    "free_parametrisation",
    "paper_parametrisation",
    "authors_parametrisation",
    "LinearGreyBox",
    "FreeDecayFit",
    "LinearHopfEstimate",
    "Whiteness",
    "fit_free_decay",
    "simulate_free_decay",
    "whiteness_test",
]


# ---------------------------------------------------------------------- parametrisation
@dataclass(frozen=True)
class GreyBoxParametrisation:
    """Which quantities the free-decay fit identifies: the unknown vector ``theta`` of (5.10).

    Paper 001, Section 5(b), identifies ``theta = [I_a, c_a, c_h, h'(0), alpha'(0)]``; this
    class states any such choice: model parameters, derived parameters tied to model
    parameters, and entries of the initial state.  Usually built by
    :func:`free_parametrisation`, :func:`paper_parametrisation` or
    :func:`authors_parametrisation`.

    Parameters
    ----------
    free : tuple of str
        Identified parameters: model parameters (``"I_a"``) or derived names (``"r_a"``)
        that ``tied`` maps onto model parameters.
    tied : mapping of str to str or sympy.Expr, optional
        Model parameters computed from the free ones, other model parameters and
        ``constants`` (e.g. ``{"k_a": "I_a*w_a**2"}``: a measured pitch frequency).
    constants : mapping of str to float, optional
        Fixed numbers used in ``tied`` (e.g. ``w_a``).
    initial_state : tuple of str, default ()
        States whose initial value is estimated; measured states not listed start at the
        first sample, unmeasured ones at zero.
    start : mapping of str to float, optional
        Start values of derived free names (model parameters start at their defaults).
    name : str, default "custom"
        Label used in reports.

    Raises
    ------
    OptionError
        ``free`` is empty, or a free parameter or an initial state is repeated.

    See Also
    --------
    free_parametrisation, fit_free_decay

    Examples
    --------
    >>> from normalform.identify import GreyBoxParametrisation
    >>> par = GreyBoxParametrisation(free=("I_a", "c_a"), tied={"k_a": "I_a*w_a**2"},
    ...                              constants={"w_a": 17.7}, initial_state=("alpha_dot",))
    >>> par.free, par.name
    (('I_a', 'c_a'), 'custom')
    """

    free: tuple[str, ...]
    tied: Mapping[str, Any] = field(default_factory=dict)
    constants: Mapping[str, float] = field(default_factory=dict)
    initial_state: tuple[str, ...] = ()
    start: Mapping[str, float] = field(default_factory=dict)
    name: str = "custom"

    def __post_init__(self):
        if not self.free:
            raise OptionError("a grey-box parametrisation needs at least one free parameter.")
        if len(set(self.free)) != len(self.free) or len(set(self.initial_state)) != len(self.initial_state):
            raise OptionError("free parameters and estimated initial states must not repeat.")


def _float_default(model, name):
    """The model's default of parameter ``name`` as a float; a ParameterError naming it if the model has none."""
    try:
        return float(model.defaults[name])
    except KeyError:
        raise ParameterError(
            f"this parametrisation needs the parameter {name!r}, which model {model.name!r} does not have "
            f"(its parameters: {', '.join(sorted(model.defaults))}); use free_parametrisation(model, ...) "
            f"for a model other than the rig of paper 001") from None


def default_free_parameters(model, outputs: Sequence[str] = ("h", "alpha"),
                            at: Mapping[str, float] | None = None) -> tuple[str, ...]:
    """The stiffness and damping of every measured degree of freedom of a mechanical model.

    For each measured coordinate ``q_i`` the parameters in the diagonal entries ``K[i, i]``
    and ``D[i, i]`` at the experiment's values ``at``: for the rig of paper 001
    ``("k_h", "c_h", "k_a", "c_a")``, so a changed spring (or damper) of either degree of
    freedom is identified without options.

    Parameters
    ----------
    model : System
        A model built by :meth:`~normalform.System.from_mechanical`.
    outputs : sequence of str, default ("h", "alpha")
        The measured coordinates.
    at : mapping of str to float, optional
        Parameter values of the experiment (default ``{"U": 0}`` when the model has ``U``).

    Returns
    -------
    tuple of str
        The parameter names, in the order stiffness, damping per output.

    Raises
    ------
    ModelError
        The model has no mechanical form, a measured state is not a coordinate, or a diagonal
        entry holds no parameter or several (then name the free set explicitly).

    Examples
    --------
    >>> from normalform.oracles import typical_section
    >>> rig = typical_section()  # a two-dof typical section, quasi-steady aero: a stand-in for the rig
    >>> from normalform.identify._freedecay import default_free_parameters
    >>> default_free_parameters(rig)
    ('k_h', 'c_h', 'k_a', 'c_a')
    """
    mech = model.mechanical
    if mech is None:
        raise ModelError(f"{model.name!r} is not a mechanical model, so its stiffness and damping parameters are not "
                         f"known: name the free parameters explicitly (free=..., --free k_a,c_a,...).")
    if at is None:
        at = {"U": 0.0} if "U" in model.parameter_names else {}
    sub = {model.parameter(k): v for k, v in at.items()}
    coords = [c.name for c in mech.coordinates]
    pars = set(model.parameters)
    out: list[str] = []
    for o in outputs:
        if o not in coords:
            raise ModelError(f"measured state {o!r} is not a coordinate of {model.name!r} ({coords}).")
        i = coords.index(o)
        for label, mat in (("stiffness K", mech.K), ("damping D", mech.D)):
            found = sorted(s.name for s in sp.sympify(mat[i, i]).xreplace(sub).free_symbols & pars)
            if len(found) != 1:
                raise ModelError(f"the {label}[{i},{i}] of {o!r} holds the parameters {found} at {dict(at)}; "
                                 f"name the free parameters explicitly (free=..., --free).")
            if found[0] not in out:
                out.append(found[0])
    return tuple(out)


def free_parametrisation(model, free: Sequence[str] | None = None, *, outputs: Sequence[str] = ("h", "alpha"),
                         initial_state: Sequence[str] | None = None,
                         at: Mapping[str, float] | None = None) -> GreyBoxParametrisation:
    """Free model parameters chosen by name, with the full structural initial state estimated.

    The default unknown vector of the prediction-error fit (5.10) of paper 001.

    Parameters
    ----------
    model : System
        The model whose parameters are identified.
    free : sequence of str, optional
        Names of model parameters (default :func:`default_free_parameters`: stiffness and
        damping of both degrees of freedom, ``k_h, c_h, k_a, c_a`` for the rig).
    outputs : sequence of str, default ("h", "alpha")
        The measured states.
    initial_state : sequence of str, optional
        States whose initial value is estimated (default: every measured coordinate and its
        velocity, e.g. ``h, h_dot, alpha, alpha_dot``).
    at : mapping of str to float, optional
        Parameter values of the experiment (default ``{"U": 0}`` when the model has ``U``).

    Returns
    -------
    GreyBoxParametrisation
        The parametrisation, named ``"free (k_h, ..., x0)"``.

    Raises
    ------
    ParameterError
        A name in ``free`` is not a parameter of the model.
    ModelError
        See :func:`default_free_parameters` (when ``free`` is not given).

    Examples
    --------
    >>> from normalform.oracles import typical_section
    >>> rig = typical_section()  # a two-dof typical section, quasi-steady aero: a stand-in for the rig
    >>> from normalform.identify import free_parametrisation
    >>> par = free_parametrisation(rig)
    >>> par.free, par.initial_state
    (('k_h', 'c_h', 'k_a', 'c_a'), ('h', 'h_dot', 'alpha', 'alpha_dot'))
    >>> free_parametrisation(rig, ["k_a", "c_a"]).free
    ('k_a', 'c_a')
    """
    if free is None:
        free = default_free_parameters(model, outputs, at)
    free = tuple(free)
    for f in free:
        if f not in model.parameter_names:
            raise model._unknown_parameter(f, "free parameter")
    if initial_state is None:
        init = []
        vel = {}
        if model.mechanical is not None:
            vel = {c.name: v.name for c, v in zip(model.mechanical.coordinates, model.mechanical.velocities)}
        for o in outputs:
            init.append(o)
            if o in vel:
                init.append(vel[o])
            elif f"{o}_dot" in model.state_names:
                init.append(f"{o}_dot")
        initial_state = tuple(init)
    return GreyBoxParametrisation(free=free, initial_state=tuple(initial_state), name=f"free ({', '.join(free)}, x0)")


def paper_parametrisation(model, w_a: float | None = None) -> GreyBoxParametrisation:
    """Paper 001, Section 5(b): ``theta = [I_a, c_a, c_h, h'(0), alpha'(0)]`` of (5.10).

    The pitch frequency ``w_a = sqrt(k_a / I_a)`` counts as measured, so ``k_a = I_a w_a^2``
    moves with ``I_a``.  ``h(0)`` and ``alpha(0)`` are the first samples.

    Parameters
    ----------
    model : System
        A model with parameters ``I_a``, ``k_a``, ``c_a``, ``c_h`` (the rig of paper 001).
    w_a : float, optional
        Measured pitch frequency (rad/s); default the model's ``sqrt(k_a / I_a)``.

    Returns
    -------
    GreyBoxParametrisation
        Free ``I_a, c_a, c_h``; tied ``k_a = I_a w_a^2``; initial ``h_dot, alpha_dot``.

    Raises
    ------
    ParameterError
        The model has no ``k_a`` or ``I_a`` (it is not the rig of paper 001): use
        :func:`free_parametrisation`.

    See Also
    --------
    authors_parametrisation, free_parametrisation

    Examples
    --------
    >>> import normalform as nf
    >>> from normalform.identify import paper_parametrisation
    >>> sec = nf.System.from_mechanical(
    ...     ["h", "alpha"], M=[[17.5, 0], [0, "I_a"]], D=[["c_h", 0], [0, "c_a"]], K=[["k_h", 0], [0, "k_a"]],
    ...     parameters={"I_a": 0.1724, "c_a": 0.56, "c_h": 14.6, "k_h": 3529.4, "k_a": 54.11},
    ...     ordering="interleaved")
    >>> par = paper_parametrisation(sec)
    >>> par.free, dict(par.tied), par.initial_state
    (('I_a', 'c_a', 'c_h'), {'k_a': 'I_a*w_a**2'}, ('h_dot', 'alpha_dot'))
    >>> round(par.constants["w_a"], 4)
    17.7162
    """
    if w_a is None:
        w_a = math.sqrt(_float_default(model, "k_a") / _float_default(model, "I_a"))
    return GreyBoxParametrisation(free=("I_a", "c_a", "c_h"), tied={"k_a": "I_a*w_a**2"}, constants={"w_a": float(w_a)},
                                  initial_state=("h_dot", "alpha_dot"), name="paper (5.10)")


def authors_parametrisation(model, w_a: float | None = None) -> GreyBoxParametrisation:
    """The authors' later script (``Linear_system_ID.m``): ``r_a, c_a, c_h`` with an estimated initial state.

    A variant of the unknown vector of (5.10) of paper 001: ``I_a = m_w (b r_a)^2`` and
    ``k_a = I_a w_a^2`` (measured ``w_a``); all four structural initial states
    ``h, h', alpha, alpha'`` are estimated (greyest ``InitialState = estimate``).

    Parameters
    ----------
    model : System
        A model with parameters ``I_a``, ``k_a``, ``m_w``, ``b``, ``c_a``, ``c_h`` (the rig of
        paper 001); its defaults give the start value of ``r_a``.
    w_a : float, optional
        Measured pitch frequency (rad/s); default the model's ``sqrt(k_a / I_a)``.

    Returns
    -------
    GreyBoxParametrisation
        Free ``r_a, c_a, c_h``; tied ``I_a`` and ``k_a``; initial ``h, h_dot, alpha, alpha_dot``.

    See Also
    --------
    paper_parametrisation, free_parametrisation

    Examples
    --------
    >>> import normalform as nf
    >>> from normalform.identify import authors_parametrisation
    >>> sec = nf.System.from_mechanical(
    ...     ["h", "alpha"], M=[[17.5, "m_w*0.24*b"], ["m_w*0.24*b", "I_a"]], D=[["c_h", 0], [0, "c_a"]],
    ...     K=[["k_h", 0], [0, "k_a"]], ordering="interleaved",
    ...     parameters={"I_a": 0.1724, "m_w": 5.3, "b": 0.15, "c_a": 0.56, "c_h": 14.6, "k_h": 3529.4, "k_a": 54.11})
    >>> par = authors_parametrisation(sec, w_a=17.72)
    >>> par.free, par.initial_state
    (('r_a', 'c_a', 'c_h'), ('h', 'h_dot', 'alpha', 'alpha_dot'))
    >>> round(par.start["r_a"], 4)
    1.2024
    """
    if w_a is None:
        w_a = math.sqrt(_float_default(model, "k_a") / _float_default(model, "I_a"))
    r_a0 = math.sqrt(_float_default(model, "I_a") / _float_default(model, "m_w")) / _float_default(model, "b")
    return GreyBoxParametrisation(free=("r_a", "c_a", "c_h"),
                                  tied={"I_a": "m_w*(b*r_a)**2", "k_a": "m_w*(b*r_a)**2*w_a**2"},
                                  constants={"w_a": float(w_a)}, initial_state=("h", "h_dot", "alpha", "alpha_dot"),
                                  start={"r_a": r_a0}, name="authors (r_a, c_a, c_h, x0)")


# ---------------------------------------------------------------------- propagation
def _orbit(A: np.ndarray, X0: np.ndarray, N: int) -> np.ndarray:
    """``A^k X0`` for ``k = 0..N-1`` (shape ``(N,) + X0.shape``), by blocks of ``sqrt(N)`` steps.

    Exactly the recursion ``z(k+1) = A z(k)`` up to rounding (no eigendecomposition, so
    defective ``A`` such as the augmented sensitivity matrix is fine).
    """
    X0 = np.asarray(X0)
    d = A.shape[0]
    X = X0.reshape(d, -1)
    m = max(1, math.isqrt(N))
    first = np.empty((m, d, X.shape[1]), dtype=np.result_type(A, X))
    x = X
    for i in range(m):
        first[i] = x
        x = A @ x
    Am = np.linalg.matrix_power(A, m)
    nb = -(-N // m)
    out = np.empty((nb * m, d, X.shape[1]), dtype=first.dtype)
    blk = first
    for j in range(nb):
        out[j * m:(j + 1) * m] = blk
        if j + 1 < nb:
            blk = np.einsum("ab,ibk->iak", Am, blk)
    return out[:N].reshape((N,) + X0.shape)


# ---------------------------------------------------------------------- the grey-box model
class LinearGreyBox:
    """The discrete-time grey-box model ``z(k+1) = exp(B(theta) Ts) z(k), y = C z`` of (5.7)-(5.8).

    Paper 001, (5.7)-(5.8): ``B(theta)`` is the model's Jacobian at the origin at the
    experiment's parameter values, compiled once with its derivatives ``dB/dtheta_j``; the
    exact discrete-time sensitivities come from ``exp([[B, 0], [dB/dtheta_j, B]] Ts)``.
    :func:`fit_free_decay` builds one; use it directly to simulate a parametrisation.

    Parameters
    ----------
    model : System
        The model (linearised about the origin, which must be an equilibrium at ``at``).
    parametrisation : GreyBoxParametrisation
        The unknowns.
    outputs : sequence of str, default ("h", "alpha")
        States measured, in the order of the data columns.
    at : mapping of str to float, optional
        Parameter values of the experiment (default ``{"U": 0}`` if the model has ``U``).

    Raises
    ------
    ModelError
        An output or initial state is not a state of the model, or the origin is not an
        equilibrium at ``at``.
    ParameterError
        A tied or constant name clashes or is unknown, tied expressions are circular, or a
        derived free parameter has no start value.

    Examples
    --------
    >>> from normalform.oracles import typical_section
    >>> rig = typical_section()  # a two-dof typical section, quasi-steady aero: a stand-in for the rig
    >>> from normalform.identify import free_parametrisation
    >>> from normalform.identify._freedecay import LinearGreyBox
    >>> gb = LinearGreyBox(rig, free_parametrisation(rig, ["k_a", "c_a"]))
    >>> gb.names
    ('k_a', 'c_a', 'h(0)', 'h_dot(0)', 'alpha(0)', 'alpha_dot(0)')
    >>> gb.B(gb.theta_start()).shape
    (4, 4)
    """

    def __init__(self, model, parametrisation: GreyBoxParametrisation, outputs: Sequence[str] = ("h", "alpha"),
                 at: Mapping[str, float] | None = None):
        self.model = model
        self.par = parametrisation
        self.outputs = tuple(outputs)
        names = model.state_names
        for s in self.outputs + tuple(parametrisation.initial_state):
            if s not in names:
                raise ModelError(f"{s!r} is not a state of {model.name!r}; states are {list(names)}.")
        if at is None:
            at = {"U": 0.0} if "U" in model.parameter_names else {}
        self.at = dict(at)
        self.base = model.parameter_values(self.at)  # checks names
        self.n = model.n
        pnames = model.parameter_names
        self.model_free = [f for f in parametrisation.free if f in pnames]
        extra_free = [f for f in parametrisation.free if f not in pnames]
        for t in parametrisation.tied:
            if t not in pnames:
                raise ParameterError(f"tied parameter {t!r} is not a parameter of {model.name!r}.")
            if t in parametrisation.free:
                raise ParameterError(f"{t!r} is both free and tied.")
        for c in parametrisation.constants:
            if c in pnames or c in parametrisation.free:
                raise ParameterError(f"constant {c!r} clashes with a parameter name.")
        sym = {p.name: p for p in model.parameters}
        self.extra_syms = [sp.Symbol(n, real=True) for n in extra_free]
        self.const_syms = [sp.Symbol(n, real=True) for n in parametrisation.constants]
        local = dict(sym)
        local.update({s.name: s for s in self.extra_syms + self.const_syms})
        tied = {}
        for k, e in parametrisation.tied.items():
            expr = sp.sympify(e, locals=local) if isinstance(e, str) else sp.sympify(e)
            unknown = {s.name for s in expr.free_symbols} - set(local)
            if unknown:
                raise ParameterError(f"tied expression for {k!r} uses unknown names {sorted(unknown)}.")
            tied[sym[k]] = expr
        for _ in range(len(tied) + 1):  # resolve chains (k_a = I_a w_a^2 with I_a tied)
            tied = {k: v.xreplace(tied) for k, v in tied.items()}
        if any(v.has(k) for k, v in tied.items()):
            raise ParameterError("tied expressions are circular.")
        self.tied = tied
        for s in self.extra_syms:
            if s.name not in parametrisation.start:
                raise ParameterError(f"derived free parameter {s.name!r} needs a start value (parametrisation.start).")
        self.theta_syms = [sym[f] if f in pnames else next(s for s in self.extra_syms if s.name == f)
                           for f in parametrisation.free]
        J = model.jacobian.xreplace(tied)
        fr = model.rhs.xreplace(tied)
        args = [list(model.states), list(model.parameters), self.extra_syms + self.const_syms]
        self._J = compile_expressions(list(J), args, f"{model.name}.B(theta)")
        self._dJ = [compile_expressions([sp.diff(e, th) for e in J], args, f"{model.name}.dB/d{th}")
                    for th in self.theta_syms]
        self._df = [compile_expressions([sp.diff(e, th) for e in fr], args, f"{model.name}.df/d{th}")
                    for th in self.theta_syms]
        self._tied_k = compile_expressions(list(tied.values()), args[1:], "tied") if tied else None
        self._f = system_kernels(model).f
        self.const_values = np.array([float(v) for v in parametrisation.constants.values()])
        self.pvec0 = parameter_vector(model, self.at)
        self.x0 = np.zeros(self.n)
        fx = np.asarray(self._f(self.x0, self.pvec0), dtype=float).ravel()
        if np.max(np.abs(fx)) > 1e-12:
            raise ModelError("the free-decay model linearises about the origin, but f(0) != 0 at the experiment's "
                             "parameter values; shift the model to its equilibrium.")
        self.C = np.zeros((len(self.outputs), self.n))
        for i, s in enumerate(self.outputs):
            self.C[i, names.index(s)] = 1.0
        self.init_idx = [names.index(s) for s in parametrisation.initial_state]
        self.pidx = {p.name: i for i, p in enumerate(model.parameters)}
        self.names = tuple(parametrisation.free) + tuple(f"{s}(0)" for s in parametrisation.initial_state)

    # -- parameter bookkeeping
    def theta_start(self) -> np.ndarray:
        """Start values of the free parameters (model defaults or ``parametrisation.start``).

        Returns
        -------
        ndarray
            One value per free parameter.
        """
        out = []
        for f in self.par.free:
            out.append(float(self.par.start[f]) if f in self.par.start else float(self.model.defaults[f]))
        return np.array(out)

    def _vectors(self, theta, pvec=None):
        pv = np.array(self.pvec0 if pvec is None else pvec, dtype=float)
        extra = []
        for f, v in zip(self.par.free, theta):
            if f in self.pidx:
                pv[self.pidx[f]] = v
            else:
                extra.append(v)
        return pv, np.concatenate([np.asarray(extra, dtype=float), self.const_values])

    def model_values(self, theta) -> dict[str, float]:
        """Compute the values of the free model parameters and the tied ones for ``theta``.

        Parameters
        ----------
        theta : array_like
            Values of the free parameters.

        Returns
        -------
        dict of str to float
            Model parameter name -> value (free and tied).
        """
        pv, ex = self._vectors(theta)
        out = {f: float(v) for f, v in zip(self.par.free, theta) if f in self.pidx}
        if self._tied_k is not None:
            vals = self._tied_k(pv, ex)
            out.update({k.name: float(v) for k, v in zip(self.tied, vals)})
        return out

    def B(self, theta, pvec=None, x=None) -> np.ndarray:
        """``B(theta)``: the Jacobian at ``x`` (default the origin) at the experiment's parameters.

        Parameters
        ----------
        theta : array_like
            Values of the free parameters.
        pvec : array_like, optional
            Full parameter vector (default the experiment's).
        x : array_like, optional
            State (default the origin).

        Returns
        -------
        ndarray (n, n)
            The Jacobian.
        """
        pv, ex = self._vectors(theta, pvec)
        return np.asarray(self._J(self.x0 if x is None else x, pv, ex), dtype=float).reshape(self.n, self.n)

    def dB(self, theta, pvec=None, x=None) -> list[np.ndarray]:
        """Compute the derivatives ``dB/dtheta_j`` of the Jacobian, one per free parameter.

        Parameters
        ----------
        theta : array_like
            Values of the free parameters.
        pvec : array_like, optional
            Full parameter vector (default the experiment's).
        x : array_like, optional
            State (default the origin).

        Returns
        -------
        list of ndarray (n, n)
            ``dB/dtheta_j``.
        """
        pv, ex = self._vectors(theta, pvec)
        xx = self.x0 if x is None else x
        return [np.asarray(k(xx, pv, ex), dtype=float).reshape(self.n, self.n) for k in self._dJ]

    def df(self, theta, pvec=None, x=None) -> list[np.ndarray]:
        """Compute the derivatives ``df/dtheta_j`` of the right-hand side, one per free parameter.

        Parameters
        ----------
        theta : array_like
            Values of the free parameters.
        pvec : array_like, optional
            Full parameter vector (default the experiment's).
        x : array_like, optional
            State (default the origin).

        Returns
        -------
        list of ndarray (n,)
            ``df/dtheta_j``.
        """
        pv, ex = self._vectors(theta, pvec)
        xx = self.x0 if x is None else x
        return [np.asarray(k(xx, pv, ex), dtype=float).ravel() for k in self._df]

    def initial_state(self, x, y0) -> np.ndarray:
        """Full initial state: estimated entries from ``x``, measured ones from ``y0``, others 0.

        Parameters
        ----------
        x : array_like
            The unknowns (free parameters, then estimated initial states).
        y0 : array_like
            The first measured sample, one entry per output.

        Returns
        -------
        ndarray (n,)
            The initial state ``z(0)``.
        """
        p = len(self.par.free)
        z0 = np.zeros(self.n)
        for i, s in enumerate(self.outputs):
            z0[self.model.state_names.index(s)] = y0[i]
        z0[self.init_idx] = x[p:]
        return z0

    # -- simulation and sensitivities
    def simulate(self, x, N: int, Ts: float, y0, jac: bool = False):
        """Predicted outputs ``(N, n_out)`` for unknowns ``x``; with ``jac`` also ``dy/dx`` ``(N, n_out, len(x))``.

        Parameters
        ----------
        x : array_like
            The unknowns (free parameters, then estimated initial states).
        N : int
            Number of samples.
        Ts : float
            Sampling interval (s).
        y0 : array_like
            The first measured sample (initial values of the measured states not estimated).
        jac : bool, default False
            Also return the exact sensitivities.

        Returns
        -------
        ndarray or tuple of ndarray
            The prediction ``yhat(k|theta)`` of (5.9); with ``jac`` the pair ``(yhat, dyhat/dx)``.
        """
        p = len(self.par.free)
        theta = x[:p]
        z0 = self.initial_state(x, y0)
        B = self.B(theta)
        n = self.n
        if not jac:
            A = sla.expm(B * Ts)
            Z = _orbit(A, z0, N)
            return Z @ self.C.T
        dBs = self.dB(theta)
        big = np.zeros((n * (p + 1), n * (p + 1)))
        for j in range(p + 1):
            big[j * n:(j + 1) * n, j * n:(j + 1) * n] = B
        for j, dB in enumerate(dBs):
            big[(j + 1) * n:(j + 2) * n, :n] = dB
        Abig = sla.expm(big * Ts)
        A = Abig[:n, :n]
        X0 = np.zeros(n * (p + 1))
        X0[:n] = z0
        X = _orbit(Abig, X0, N)  # (N, n(p+1))
        Y = X[:, :n] @ self.C.T
        Jm = np.empty((N, len(self.outputs), p + len(self.init_idx)))
        for j in range(p):
            Jm[:, :, j] = X[:, (j + 1) * n:(j + 2) * n] @ self.C.T
        if self.init_idx:
            E = np.zeros((n, len(self.init_idx)))
            E[self.init_idx, np.arange(len(self.init_idx))] = 1.0
            S = _orbit(A, E, N)  # (N, n, k)
            Jm[:, :, p:] = np.einsum("on,tnk->tok", self.C, S)
        return Y, Jm


# ---------------------------------------------------------------------- whiteness
@dataclass(repr=False, frozen=True)
class Whiteness(FrozenResult):
    """Whiteness of a residual channel: autocorrelation and Ljung-Box test.

    The residual of a good output-error fit (5.9) of paper 001 is white; :func:`whiteness_test`
    builds this result.

    Parameters
    ----------
    lags : ndarray
        Lags ``0..max_lag``.
    acf : ndarray
        Normalised autocorrelation at ``lags``.
    bound : float
        95 % band ``1.96 / sqrt(N)`` for white noise.
    fraction_outside : float
        Fraction of lags ``1..L`` outside the band; about 0.05 if white.
    ljung_box : float
        The Ljung-Box statistic ``Q``.
    p_value : float
        Its chi-square p-value.
    white : bool
        ``p_value > 0.05``.
    decorrelation_lag : int
        First lag with ``|acf| < bound``.

    Examples
    --------
    >>> import numpy as np
    >>> from normalform.identify import whiteness_test
    >>> w = whiteness_test(np.random.default_rng(1).standard_normal(2000), max_lag=20)
    >>> w.white, round(w.bound, 4)
    (True, 0.0438)
    """

    lags: np.ndarray = field(repr=False)
    acf: np.ndarray = field(repr=False)
    bound: float
    fraction_outside: float
    ljung_box: float
    p_value: float
    white: bool
    decorrelation_lag: int


def whiteness_test(e, max_lag: int = 50) -> Whiteness:
    """Autocorrelation of ``e`` up to ``max_lag`` and the Ljung-Box portmanteau test (Ljung 1999, 16.6).

    ``Q = N (N + 2) sum_{l=1}^{L} acf_l^2 / (N - l)``, compared with chi-square on ``L``
    degrees of freedom.

    Parameters
    ----------
    e : array_like
        A residual channel.
    max_lag : int, default 50
        Largest lag ``L`` (reduced to ``N // 3`` for a residual of fewer than ``3 * max_lag``
        samples).

    Returns
    -------
    Whiteness
        The autocorrelation, the band and the test.

    Examples
    --------
    >>> import numpy as np
    >>> from normalform.identify import whiteness_test
    >>> e = np.random.default_rng(0).standard_normal(3000)
    >>> whiteness_test(e).white
    True
    >>> whiteness_test(np.cumsum(e)).white  # a random walk is not white
    False
    """
    e = np.asarray(e, dtype=float).ravel()
    N = e.size
    if N < 3 * max_lag:
        max_lag = max(1, N // 3)
    e = e - e.mean()
    nfft = 1 << (2 * N - 1).bit_length()
    F = np.fft.rfft(e, nfft)
    r = np.fft.irfft(F * np.conj(F), nfft)[:N]
    acf = r / r[0]
    lags = np.arange(max_lag + 1)
    a = acf[: max_lag + 1]
    bound = 1.96 / math.sqrt(N)
    Q = N * (N + 2) * float(np.sum(a[1:] ** 2 / (N - lags[1:])))
    pval = float(sst.chi2.sf(Q, max_lag))
    below = np.flatnonzero(np.abs(acf[1:]) < bound)
    dec = int(below[0] + 1) if below.size else N
    return Whiteness(lags=lags, acf=a, bound=bound, fraction_outside=float(np.mean(np.abs(a[1:]) > bound)),
                     ljung_box=Q, p_value=pval, white=pval > 0.05, decorrelation_lag=dec)


# ---------------------------------------------------------------------- results
@dataclass(frozen=True)
class LinearHopfEstimate(FrozenResult):
    """Hopf (flutter) point of an identified linear model, with delta-method uncertainty.

    ``gradient`` holds ``dU_f/dtheta`` and ``domega/dtheta`` from the eigenvalue sensitivity
    ``dlambda/dtheta = <p, (A_theta + B(., x_theta)) q>`` at the Hopf point, so that
    ``dU_f/dtheta = -Re(lambda_theta) / Re(lambda_U)`` and
    ``domega/dtheta = Im(lambda_theta) + Im(lambda_U) dU_f/dtheta`` (Re lambda = 0 is kept);
    the standard deviations are ``sqrt(g^T cov g)`` with the fit's covariance of (5.10).
    Built by :meth:`FreeDecayFit.hopf`.

    Parameters
    ----------
    hopf : HopfPoint
        The identified model's Hopf point.
    value : float
        Flutter speed ``U_f`` (m/s).
    omega : float
        Flutter frequency (rad/s).
    value_std, omega_std : float
        Their standard deviations (white-noise covariance).
    value_std_hac, omega_std_hac : float
        The same with the Newey-West covariance (coloured residuals).
    gradient : mapping of str to ndarray
        ``"value"`` and ``"omega"``: derivatives with respect to the free parameters.

    Examples
    --------
    >>> from normalform.oracles import typical_section
    >>> rig = typical_section()  # a two-dof typical section, quasi-steady aero: a stand-in for the rig
    >>> from normalform.identify import fit_free_decay, simulate_free_decay
    >>> rec = simulate_free_decay(rig, {}, {"h": 0.01, "alpha": 0.02}, N=2000, Ts=2e-3,
    ...                           noise=(1e-5, 1e-4), rng=0, method="expm")
    >>> est = fit_free_decay(rig, rec).hopf()
    >>> round(est.value, 2), round(est.frequency_hz, 3)
    (12.39, 2.389)
    """

    hopf: Any = field(repr=False)
    value: float
    omega: float
    value_std: float
    omega_std: float
    value_std_hac: float
    omega_std_hac: float
    gradient: Mapping[str, np.ndarray] = field(repr=False)

    @property
    def frequency_hz(self) -> float:
        """Flutter frequency in Hz, ``omega / (2 pi)``.

        Returns
        -------
        float
            The frequency (Hz).
        """
        return self.omega / (2 * math.pi)

    @property
    def frequency_std_hz(self) -> float:
        """Standard deviation of the flutter frequency in Hz.

        Returns
        -------
        float
            ``omega_std / (2 pi)``.
        """
        return self.omega_std / (2 * math.pi)

    def __repr__(self) -> str:
        return (f"LinearHopfEstimate(U_f = {self.value:.4f} +- {self.value_std:.4f} m/s (white), "
                f"+- {self.value_std_hac:.4f} (coloured); f = {self.frequency_hz:.4f} +- "
                f"{self.frequency_std_hz:.4f} Hz; omega = {self.omega:.4f} rad/s)")


@dataclass(frozen=True)
class FreeDecayFit(FrozenResult):
    """Result of :func:`fit_free_decay`: the estimate of (5.10) of paper 001 with its diagnostics.

    Parameters
    ----------
    names : tuple of str
        Free parameters, then estimated initial states (``"h_dot(0)"``).
    estimate : ndarray
        The estimate ``theta_hat``.
    stderr : ndarray
        White-noise standard errors, from ``s^2 (J^T J)^-1``.
    stderr_hac : ndarray
        Newey-West sandwich standard errors with ``hac_lags`` Bartlett lags (allow coloured
        residuals).
    covariance, covariance_hac, correlation : ndarray
        The covariance matrices and the correlation matrix.
    model_values : dict
        The model parameters set by the fit (free and tied).
    sigma : ndarray
        Noise level of each output channel, from the residual.
    prediction, residual : ndarray (N, n_out)
        ``yhat(k|theta)`` and the prediction error (5.9).
    fit_percent : ndarray
        Per channel, ``100 (1 - |y - yhat| / |y - mean y|)``, as MATLAB's ``compare``.
    whiteness : tuple of Whiteness
        One per channel.
    jacobian_singular_values : ndarray
        Of the weighted, column-scaled Jacobian.
    condition : float
        Their ratio.
    cost, nfev, status, message, passes, elapsed
        Solver diagnostics.
    hac_lags : int
        Bartlett lags of ``stderr_hac``.
    record : FreeDecayRecord
        The fitted data.
    greybox : LinearGreyBox
        The model.
    initial_state : ndarray
        The full estimated ``z(0)``.

    See Also
    --------
    fit_free_decay

    Examples
    --------
    >>> from normalform.oracles import typical_section
    >>> rig = typical_section()  # a two-dof typical section, quasi-steady aero: a stand-in for the rig
    >>> from normalform.identify import fit_free_decay, simulate_free_decay
    >>> rec = simulate_free_decay(rig, {"k_a": 50.0}, {"h": 0.01, "alpha": 0.02}, N=2000, Ts=2e-3,
    ...                           noise=(1e-5, 1e-4), rng=0, method="expm")
    >>> fit = fit_free_decay(rig, rec)
    >>> round(fit.value("k_a"), 2), fit.std("k_a") < 0.01
    (50.0, True)
    >>> sorted(fit.to_dict()["parameters"])[:2]
    ['alpha(0)', 'alpha_dot(0)']
    """

    names: tuple[str, ...]
    estimate: np.ndarray
    stderr: np.ndarray
    stderr_hac: np.ndarray
    covariance: np.ndarray = field(repr=False)
    covariance_hac: np.ndarray = field(repr=False)
    correlation: np.ndarray = field(repr=False)
    model_values: Mapping[str, float] = field(repr=False)
    sigma: np.ndarray = field(repr=False)
    prediction: np.ndarray = field(repr=False)
    residual: np.ndarray = field(repr=False)
    fit_percent: np.ndarray = field(repr=False)
    whiteness: tuple = field(repr=False)
    jacobian_singular_values: np.ndarray = field(repr=False)
    condition: float = field(repr=False)
    cost: float = field(repr=False)
    nfev: int = field(repr=False)
    status: int = field(repr=False)
    message: str = field(repr=False)
    passes: int = field(repr=False)
    elapsed: float = field(repr=False)
    hac_lags: int = field(repr=False)
    record: FreeDecayRecord = field(repr=False)
    greybox: LinearGreyBox = field(repr=False)
    initial_state: np.ndarray = field(repr=False)

    def value(self, name: str) -> float:
        """The estimate of one unknown.

        Parameters
        ----------
        name : str
            A name of ``names``.

        Returns
        -------
        float
            Its estimate.
        """
        return float(self.estimate[self.names.index(name)])

    def std(self, name: str, kind: str = "white") -> float:
        """The standard error of one unknown.

        Parameters
        ----------
        name : str
            A name of ``names``.
        kind : {"white", "hac"}, default "white"
            White-noise or Newey-West (coloured-noise) standard error.

        Returns
        -------
        float
            The standard error.
        """
        s = self.stderr if kind == "white" else self.stderr_hac
        return float(s[self.names.index(name)])

    def interval(self, name: str, k: float = 2.0, kind: str = "white") -> tuple[float, float]:
        """``estimate +- k * stderr`` (``kind`` ``"white"`` or ``"hac"``).

        Parameters
        ----------
        name : str
            A name of ``names``.
        k : float, default 2.0
            Number of standard errors.
        kind : {"white", "hac"}, default "white"
            Which standard error.

        Returns
        -------
        tuple of float
            ``(low, high)``.
        """
        v, s = self.value(name), self.std(name, kind)
        return (v - k * s, v + k * s)

    @property
    def theta(self) -> np.ndarray:
        """The estimated free parameters (without the initial states).

        Returns
        -------
        ndarray
            The first ``len(free)`` entries of ``estimate``.
        """
        return self.estimate[: len(self.greybox.par.free)]

    def identified_model(self, system=None):
        """``model.with_defaults(**model_values)`` (the identified linear part; ``U`` unchanged).

        Parameters
        ----------
        system : System, optional
            The model to update (default the fitted one).

        Returns
        -------
        System
            The model with the identified values as defaults.
        """
        return (system or self.greybox.model).with_defaults(**self.model_values)

    def hopf(self, bracket: Sequence[float] | None = None, parameter: str | None = None, hac_lags=None) -> LinearHopfEstimate:
        """Hopf point of the identified model with delta-method standard deviations of ``U_f`` and ``omega``.

        The first Hopf point of ``identified_model()``: the model's bracket,
        widened until a Hopf point is found, unless ``bracket`` is given.

        Parameters
        ----------
        bracket : sequence of float, optional
            Interval of the bifurcation parameter searched.
        parameter : str, optional
            The bifurcation parameter (default the model's).
        hac_lags : int, optional
            Bartlett lags of the coloured-noise standard deviations (default the fit's).

        Returns
        -------
        LinearHopfEstimate
            The flutter speed and frequency with their uncertainty.

        Raises
        ------
        HopfNotFoundError
            No Hopf point in the (widened) bracket.
        """
        gb = self.greybox
        hp = find_hopf(self.identified_model(), parameter=parameter, bracket=bracket)
        pv = parameter_vector(gb.model, hp.parameter_values)
        theta = self.theta
        dA = gb.dB(theta, pvec=pv, x=hp.equilibrium)
        dfs = gb.df(theta, pvec=pv, x=hp.equilibrium)
        k2 = system_kernels(gb.model).derivative(2)
        lam_th = []
        for dAj, dfj in zip(dA, dfs):
            v = dAj @ hp.q
            if np.max(np.abs(dfj)) > 0:
                x_th = -np.linalg.solve(hp.jacobian, dfj)
                v = v + k2.contract([hp.q, x_th], hp.equilibrium, pv)
            lam_th.append(np.vdot(hp.p, v))
        lam_th = np.array(lam_th)
        lam_U = hp.eigenvalue_derivative
        dU = -lam_th.real / lam_U.real
        dw = lam_th.imag + lam_U.imag * dU
        p = theta.size

        def sd(g, cov):
            return float(math.sqrt(max(0.0, g @ cov[:p, :p] @ g)))

        return LinearHopfEstimate(hopf=hp, value=float(hp.value), omega=float(hp.omega),
                                  value_std=sd(dU, self.covariance), omega_std=sd(dw, self.covariance),
                                  value_std_hac=sd(dU, self.covariance_hac), omega_std_hac=sd(dw, self.covariance_hac),
                                  gradient={"value": dU, "omega": dw})

    def table(self) -> str:
        """The estimates and standard errors as a text table.

        Returns
        -------
        str
            One line per unknown (and per tied parameter).
        """
        lines = [f"{'parameter':>12} {'estimate':>12} {'std(white)':>11} {'std(colour)':>11}"]
        for n, v, s, h in zip(self.names, self.estimate, self.stderr, self.stderr_hac):
            lines.append(f"{n:>12} {v:12.6g} {s:11.3g} {h:11.3g}")
        for k, v in self.model_values.items():
            if k not in self.names:
                lines.append(f"{k:>12} {v:12.6g}   (tied)")
        return "\n".join(lines)

    def __repr__(self) -> str:
        w = ", ".join(f"{o}: fit {f:.1f}%, LB p = {wt.p_value:.2g}" for o, f, wt in
                      zip(self.greybox.outputs, self.fit_percent, self.whiteness))
        return (f"FreeDecayFit({self.greybox.par.name}; {self.record.n} samples; {w}; cond {self.condition:.3g})\n"
                + self.table())

    def to_dict(self) -> dict:
        """The fit as plain data (JSON-serialisable), with the convention.

        Returns
        -------
        dict
            Parameters, model values, correlation, noise levels, fit percentages, whiteness,
            condition and solver figures.
        """
        return {
            "parametrisation": self.greybox.par.name,
            "parameters": {n: {"estimate": float(v), "std": float(s), "std_hac": float(h)}
                           for n, v, s, h in zip(self.names, self.estimate, self.stderr, self.stderr_hac)},
            "model_values": dict(self.model_values),
            "correlation": self.correlation.tolist(),
            "sigma": dict(zip(self.greybox.outputs, map(float, self.sigma))),
            "fit_percent": dict(zip(self.greybox.outputs, map(float, self.fit_percent))),
            "whiteness": {o: {"ljung_box": w.ljung_box, "p_value": w.p_value, "white": w.white,
                              "fraction_outside": w.fraction_outside, "decorrelation_lag": w.decorrelation_lag}
                          for o, w in zip(self.greybox.outputs, self.whiteness)},
            "condition": self.condition, "hac_lags": self.hac_lags, "samples": self.record.n,
            "Ts": self.record.Ts, "cost": self.cost, "nfev": self.nfev, "convention": CONVENTION,
        }

    def plot(self, fig=None):
        """Measured and predicted outputs, residuals and residual autocorrelation.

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

        k = len(self.greybox.outputs)
        fig = fig or plt.figure(figsize=(10, 2.6 * k + 0.5))
        axs = fig.subplots(k, 2, squeeze=False, gridspec_kw={"width_ratios": [3, 1]})
        t = self.record.t
        units = {"h": "m", "alpha": "rad"}
        for i, o in enumerate(self.greybox.outputs):
            ax = axs[i, 0]
            ax.plot(t, self.record.y[:, i], "k", lw=0.8, label="measured")
            ax.plot(t, self.prediction[:, i], "C1--", lw=0.8, label=f"model (fit {self.fit_percent[i]:.1f}%)")
            ax.plot(t, self.residual[:, i], "C2", lw=0.6, label="residual")
            ax.set_ylabel(f"{o} ({units.get(o, '')})")
            ax.legend(fontsize=7, loc="upper right")
            w = self.whiteness[i]
            ax = axs[i, 1]
            ax.plot(w.lags[1:], w.acf[1:], color="C0", lw=1)  # a curve: 200 stems would merge into a solid block
            ax.axhline(w.bound, color="r", lw=0.7)
            ax.axhline(-w.bound, color="r", lw=0.7)
            ax.set_title(f"residual ACF ({o}); Ljung-Box p = {w.p_value:.2g}", fontsize=8)
            ax.set_xlabel("lag (samples)")
        axs[-1, 0].set_xlabel("t (s)")
        fig.tight_layout()
        return fig


# ---------------------------------------------------------------------- the fit
def _hac(Jw: np.ndarray, rw: np.ndarray, n_out: int, lags: int) -> np.ndarray:
    """Newey-West ``Omega = sum_l w_l (G_l + G_l^T)``, ``g_k = J_k^T r_k`` summed over channels."""
    p = Jw.shape[1]
    g = (Jw * rw[:, None]).reshape(-1, n_out, p).sum(axis=1)  # (N, p)
    Om = g.T @ g
    for l in range(1, lags + 1):
        G = g[l:].T @ g[:-l]
        Om += (1 - l / (lags + 1)) * (G + G.T)
    return Om


def fit_free_decay(model, record: FreeDecayRecord, parametrisation: GreyBoxParametrisation | None = None, *,
                   at: Mapping[str, float] | None = None, start: Mapping[str, float] | None = None,
                   sigma: Sequence[float] | None = None, passes: int = 3, hac_lags: int | None = None,
                   whiteness_lags: int = 200, max_nfev: int = 200, progress: Progress = False) -> FreeDecayFit:
    """Prediction-error identification of the linear grey-box model from a free decay, (5.7)-(5.10).

    Paper 001, (5.7)-(5.10): the output-error model ``z(k+1) = exp(B(theta) Ts) z(k)``,
    ``y = C z + w`` is fitted by minimising the weighted prediction error ``V_N(theta)`` (5.10)
    with :func:`scipy.optimize.least_squares` and exact discrete-time sensitivities; the
    channel weights are the inverse noise levels, re-estimated from the residual in ``passes``
    fits (Gaussian maximum likelihood for independent channels).  Covariances come from the SVD
    of the column-scaled Jacobian, white and Newey-West.

    Parameters
    ----------
    model : System
        The model (e.g. the flutter rig); its defaults give the known parameters.
    record : FreeDecayRecord
        The data (:func:`load_free_decay`); the whole record is fitted, so pass the
        identification segment.
    parametrisation : GreyBoxParametrisation, optional
        The unknowns (default :func:`free_parametrisation`: stiffness and damping of both
        degrees of freedom and the full initial state).
    at : mapping of str to float, optional
        Parameter values of the experiment (default ``U = 0``).
    start : mapping of str to float, optional
        Start values by name, including ``"h_dot(0)"``-style initial states (default: model
        defaults, initial velocities from finite differences, measured first samples).
    sigma : sequence of float, optional
        Known noise level per channel; default re-estimated from the residual.
    passes : int, default 3
        Weighted fits with re-estimated noise levels (1 when ``sigma`` is given).
    hac_lags : int, optional
        Bartlett lags of the coloured-noise covariance (default ``5 x`` the residual's
        decorrelation lag, at most ``N / 4``).
    whiteness_lags : int, default 200
        Largest lag of the residual whiteness tests.
    max_nfev : int, default 200
        Evaluation budget of each least-squares pass.
    progress : bool or callable, default False
        True prints a line per pass; a callable receives a :class:`~normalform.progress.ProgressEvent`
        per least-squares pass (task ``"fit_free_decay"``, ``done`` passes of at most ``total``,
        ``data``: ``pass``, ``cost``, ``nfev``, ``x`` the unknowns by name).

    Returns
    -------
    FreeDecayFit
        Estimate, covariances, residuals, whiteness and conditioning.

    Raises
    ------
    DataError
        Fewer than ``20 x`` (number of unknowns) samples, or a record shorter than two periods
        of the slowest oscillatory mode of the start model.
    DegenerateError
        An unknown does not affect the outputs (a zero Jacobian column: e.g. an unobservable
        initial state).
    ConvergenceError
        ``least_squares`` failed.

    See Also
    --------
    simulate_free_decay : synthetic data with known parameters.
    FreeDecayFit.hopf : the identified model's flutter speed with its uncertainty.

    Examples
    --------
    Recover a changed pitch spring from a synthetic noisy free decay (the rig's record,
    :func:`normalform.datasets.flutter_rig_free_decay`, is fitted the same way):

    >>> from normalform.oracles import typical_section
    >>> rig = typical_section()  # a two-dof typical section, quasi-steady aero: a stand-in for the rig
    >>> from normalform.identify import fit_free_decay, simulate_free_decay
    >>> rec = simulate_free_decay(rig, {"k_a": 50.0}, {"h": 0.01, "alpha": 0.02}, N=2000, Ts=2e-3,
    ...                           noise=(1e-5, 1e-4), rng=0, method="expm")
    >>> fit = fit_free_decay(rig, rec)
    >>> fit.names[:4]
    ('k_h', 'c_h', 'k_a', 'c_a')
    >>> lo, hi = fit.interval("k_a")
    >>> lo < 50.0 < hi
    True
    >>> [round(float(f)) for f in fit.fit_percent]
    [100, 99]
    """
    t0 = time.perf_counter()
    par = parametrisation or free_parametrisation(model, outputs=record.outputs, at=at)
    gb = LinearGreyBox(model, par, outputs=record.outputs, at=at)
    N, Ts, y = record.n, record.Ts, record.y
    nx = len(gb.names)
    if N < 20 * nx:
        raise DataError(f"the record has {N} samples; fitting {nx} unknowns needs at least {20 * nx}.")
    x = np.concatenate([gb.theta_start(), gb.initial_state(np.zeros(nx), y[0])[gb.init_idx]])
    if gb.init_idx:  # start velocities from finite differences of the data, positions from the data
        for k, s in enumerate(par.initial_state):
            if s in record.outputs:
                x[len(par.free) + k] = y[0, record.outputs.index(s)]
            elif s.endswith("_dot") and s[:-4] in record.outputs:
                col = record.outputs.index(s[:-4])
                m = min(5, N - 1)
                x[len(par.free) + k] = (y[m, col] - y[0, col]) / (m * Ts)
    for k, v in (start or {}).items():
        if k not in gb.names:
            raise ParameterError(f"start value for unknown {k!r}; unknowns are {list(gb.names)}.")
        x[gb.names.index(k)] = float(v)
    ev = np.linalg.eigvals(gb.B(x[: len(par.free)]))
    osc = ev[np.abs(ev.imag) > 1e-9]
    if osc.size:
        T_slow = 2 * math.pi / float(np.min(np.abs(osc.imag)))
        if N * Ts < 2 * T_slow:
            raise DataError(f"the record lasts {N * Ts:.4g} s, shorter than two periods ({2 * T_slow:.4g} s) of the "
                            f"slowest mode of the start model: too short to identify damping and stiffness.")
    n_out = len(record.outputs)
    sig = np.asarray(sigma, dtype=float) if sigma is not None else np.std(y, axis=0)
    if np.any(sig <= 0):
        raise DataError("an output channel is constant (zero variance); it carries no information.")
    known_sigma = sigma is not None
    y0 = y[0]

    def res(xx, w):
        return ((gb.simulate(xx, N, Ts, y0) - y) / w).ravel()

    def jac(xx, w):
        _, Jm = gb.simulate(xx, N, Ts, y0, jac=True)
        return (Jm / w[None, :, None]).reshape(N * n_out, -1)

    Jc = jac(x, sig)
    zero = np.flatnonzero(np.linalg.norm(Jc, axis=0) == 0)
    if zero.size:
        raise DegenerateError(f"unknown(s) {[gb.names[i] for i in zero]} do not affect the measured outputs "
                              f"(zero sensitivity): remove them from the parametrisation.")
    sol = None
    npass = 1 if known_sigma else max(1, passes)
    report = TaskReporter(progress, "fit_free_decay", npass)
    for k in range(npass):
        sol = sopt.least_squares(res, x, jac=jac, args=(sig,), x_scale="jac", method="lm" if N * n_out > nx else "trf",
                                 xtol=1e-12, ftol=1e-12, gtol=1e-12, max_nfev=max_nfev)
        if not sol.success and sol.status <= 0:
            raise ConvergenceError(f"least squares did not converge: {sol.message}")
        x = sol.x
        e = sol.fun.reshape(N, n_out) * sig
        if not known_sigma:
            sig_new = np.sqrt(np.mean(e**2, axis=0) * N / max(1, N - nx / n_out))
            change = float(np.max(np.abs(sig_new / sig - 1)))
            sig = sig_new
        report("pass", f"{k + 1}: cost {sol.cost:.6g}, nfev {sol.nfev}", done=k + 1, **{"pass": k + 1},
               cost=float(sol.cost), nfev=int(sol.nfev), x=dict(zip(gb.names, map(float, x))))
        if not known_sigma and k > 0 and change < 1e-3:
            break
    Jw = jac(x, sig)
    rw = res(x, sig)
    dof = N * n_out - nx
    s2 = float(rw @ rw / dof)
    gn = scaled_gauss_newton(Jw)  # SVD of the column-scaled Jacobian, never inv(J^T J)
    sv, cond, Hinv = gn.singular_values, gn.condition, gn.inverse
    cov = s2 * Hinv if not known_sigma else Hinv
    pred = gb.simulate(x, N, Ts, y0)
    resid = y - pred
    white = tuple(whiteness_test(resid[:, i], whiteness_lags) for i in range(n_out))
    if hac_lags is None:
        dec = max(w.decorrelation_lag for w in white)
        hac_lags = int(min(N // 4, 5 * dec))
    Om = _hac(Jw, rw, n_out, hac_lags)
    cov_hac = Hinv @ Om @ Hinv
    std = np.sqrt(np.diag(cov))
    d = np.where(std > 0, std, 1)
    fitp = 100 * (1 - np.linalg.norm(resid, axis=0) / np.linalg.norm(y - y.mean(axis=0), axis=0))
    return FreeDecayFit(
        names=gb.names, estimate=x.copy(), stderr=std, stderr_hac=np.sqrt(np.abs(np.diag(cov_hac))),
        covariance=cov, covariance_hac=cov_hac, correlation=cov / np.outer(d, d), model_values=gb.model_values(x[: len(par.free)]),
        sigma=sig, prediction=pred, residual=resid, fit_percent=fitp, whiteness=white, jacobian_singular_values=sv,
        condition=cond, cost=float(sol.cost), nfev=int(sol.nfev), status=int(sol.status), message=str(sol.message),
        passes=k + 1, elapsed=time.perf_counter() - t0, hac_lags=hac_lags, record=record, greybox=gb,
        initial_state=gb.initial_state(x, y0),
    )


def simulate_free_decay(model, values: Mapping[str, float], initial_state: Mapping[str, float], *, N: int, Ts: float,
                        noise: Sequence[float] = (0.0, 0.0), outputs: Sequence[str] = ("h", "alpha"),
                        at: Mapping[str, float] | None = None, rng=None, t0: float = 0.0,
                        method: str = "ode") -> FreeDecayRecord:
    """Synthetic free decay of the *linearised* model with white Gaussian noise of std ``noise`` per channel.

    Data for the output-error model (5.7) of paper 001 with known parameters: the test
    oracle of :func:`fit_free_decay`.  ``method="ode"`` integrates ``z' = J z`` with
    :func:`scipy.integrate.solve_ivp` (DOP853, rtol 1e-11), independently of the fit's
    discrete propagation; ``"expm"`` uses ``exp(J Ts)`` powers.

    Parameters
    ----------
    model : System
        The model, linearised about the origin.
    values : mapping of str to float
        Parameter values overriding the model defaults.
    initial_state : mapping of str to float
        Initial value of states (others 0).
    N : int
        Number of samples.
    Ts : float
        Sampling interval (s).
    noise : sequence of float, default (0.0, 0.0)
        Standard deviation of the noise per output.
    outputs : sequence of str, default ("h", "alpha")
        Measured states.
    at : mapping of str to float, optional
        Parameter values of the experiment (default ``{"U": 0}`` when the model has ``U``).
    rng : int or numpy.random.Generator, optional
        Seed or generator of the noise.
    t0 : float, default 0.0
        Time of the first sample (s).
    method : {"ode", "expm"}, default "ode"
        Integration method.

    Returns
    -------
    FreeDecayRecord
        The validated synthetic record.

    Examples
    --------
    >>> from normalform.oracles import typical_section
    >>> rig = typical_section()  # a two-dof typical section, quasi-steady aero: a stand-in for the rig
    >>> from normalform.identify import simulate_free_decay
    >>> rec = simulate_free_decay(rig, {}, {"h": 0.01}, N=500, Ts=2e-3)
    >>> rec
    FreeDecayRecord('synthetic_free_decay': 500 samples, Ts = 0.002 s, t = 0..0.998 s, outputs ['h', 'alpha'], U = 0 m/s)
    >>> round(float(rec.y[0, 0]), 4)
    0.01
    """
    import scipy.integrate as sint

    if at is None:
        at = {"U": 0.0} if "U" in model.parameter_names else {}
    sysv = model.with_defaults(**{**dict(values), **dict(at)})
    pv = parameter_vector(sysv)
    J = system_kernels(sysv).jacobian(np.zeros(model.n), pv)
    z0 = np.zeros(model.n)
    for k, v in initial_state.items():
        z0[model.state_names.index(k)] = v
    t = t0 + Ts * np.arange(N)
    if method == "ode":
        sol = sint.solve_ivp(lambda _t, z: J @ z, (t[0], t[-1]), z0, t_eval=t, method="DOP853", rtol=1e-11,
                             atol=1e-14 * max(1.0, np.max(np.abs(z0))))
        Z = sol.y.T
    else:
        Z = _orbit(sla.expm(J * Ts), z0, N)
    idx = [model.state_names.index(o) for o in outputs]
    rng = np.random.default_rng(rng)
    Y = Z[:, idx] + rng.standard_normal((N, len(outputs))) * np.asarray(noise, dtype=float)
    return free_decay_record(t, Y, outputs=tuple(outputs), Ts=Ts, name="synthetic_free_decay")
