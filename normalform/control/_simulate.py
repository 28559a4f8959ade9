"""Simulation of the nonlinear closed loop (10)/(85) with the designed laws, paper 000 Section 5.

    x' = f(x) + b z(t, x),    f = the model's right-hand side (A x + eps f_nl(x)).

Laws provided:

:func:`state_feedback`
    z = G^T x, e.g. the zero-order law G0 or the full-state law G0 + eps G1 of (14).
:func:`paper_feedforward_law`
    z = G0^T x + eps G1^T x0(t) of (82)-(83): the first-order term acts on the *predicted*
    zero-order solution x0(t), not on the measured state.

The multiple-scales x0(t) of (109)-(113) solves x' = (A1 + eps W diag(mu_e) W^{-1}) x (diagonal
mu only); neither law above reproduces it exactly, because the full mu of (66) has off-diagonal
entries of the same size as the diagonal ones.  :func:`compare_with_prediction` reports the
difference as it is.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Mapping, Sequence

import numpy as np
from scipy.integrate import solve_ivp

from .._frozen import FrozenResult
from .._keywords import renamed_keywords
from .. import config as _config
from ..errors import ControlDesignError, ModelError
from ._multiple_scales import FirstOrderCorrection, MultipleScalesSolution
from ..model._kernels import system_kernels

__all__ = [
    "ClosedLoopSimulation",
    "Comparison",
    "FeedbackLaw",
    "state_feedback",
    "paper_feedforward_law",
    "simulate_closed_loop",
    "compare_with_prediction",
]


@dataclass(frozen=True)
class FeedbackLaw:
    """A control law z(t, x) with a description of what it is.

    Parameters
    ----------
    func : callable
        ``func(t, x) -> float``, the control input of (10) of paper 000.
    description : str
        What the law is (kept with the simulation).

    Examples
    --------
    >>> import numpy as np
    >>> from normalform.control import FeedbackLaw
    >>> law = FeedbackLaw(lambda t, x: -float(x[0]), "z = -x1")
    >>> law(0.0, np.array([2.0, 0.0]))
    -2.0
    """

    func: Callable[[float, np.ndarray], float]
    description: str

    def __call__(self, t: float, x: np.ndarray) -> float:
        return self.func(t, x)


def state_feedback(G: Any, description: str | None = None) -> FeedbackLaw:
    """The full-state law z = G^T x (single input), paper 000, (14).

    Parameters
    ----------
    G : array_like (n,)
        The gain (e.g. ``ModalLQR.G0`` or ``FirstOrderCorrection.gain(eps)``).
    description : str, optional
        Description (default names the gain).

    Returns
    -------
    FeedbackLaw
        The law.

    Examples
    --------
    >>> import numpy as np
    >>> from normalform.control import state_feedback
    >>> law = state_feedback([1.0, -2.0])
    >>> law(0.0, np.array([3.0, 1.0])), law.description
    (1.0, 'state feedback z = G^T x, G = [1.0, -2.0]')
    """
    G = np.asarray(G, dtype=float).ravel()
    return FeedbackLaw(lambda t, x: float(G @ x), description or f"state feedback z = G^T x, G = {np.round(G, 6).tolist()}")


def paper_feedforward_law(correction: FirstOrderCorrection, solution: MultipleScalesSolution) -> FeedbackLaw:
    """The input of paper 000, (82)-(83): z = G0^T x + eps G1^T x0(t) (first-order term on the predicted x0(t)).

    Parameters
    ----------
    correction : FirstOrderCorrection
        The first-order design (G0, G1).
    solution : MultipleScalesSolution
        The predicted x0(t) and eps.

    Returns
    -------
    FeedbackLaw
        The law.

    Examples
    --------
    >>> import numpy as np
    >>> from normalform.oracles import paper000_airfoil
    >>> A, b, Q = paper000_airfoil()  # paper 000: the airfoil at p_c (88), pitch moment (95), weights (97)
    >>> from normalform.control import first_order_correction, modal_lqr, multiple_scales_solution
    >>> lqr = modal_lqr(A, b, Q, tol=1e-6, cluster_tol=1e-3)  # (88) carries 8 digits
    >>> corr = first_order_correction(lqr, {0: -1, 1: -3})  # (104): mu_11 = -1, mu_22 = -3
    >>> from normalform.control import paper_feedforward_law
    >>> law = paper_feedforward_law(corr, multiple_scales_solution(corr, [1, 0, 0, 0], 0.1))
    >>> round(law(0.0, np.array([1.0, 0, 0, 0])), 6)  # (G0 + eps G1)^T x(0) at t = 0
    4.193567
    """
    G0 = np.asarray(correction.lqr.G0, dtype=float).ravel()
    G1 = correction.G1
    eps = solution.eps

    def z(t, x):
        return float(G0 @ x + eps * (G1 @ solution(t)[:, 0]))

    return FeedbackLaw(z, "paper (82)-(83): z = G0^T x + eps G1^T x0(t) (feed-forward of the predicted x0)")


@dataclass(repr=False, frozen=True)
class ClosedLoopSimulation(FrozenResult):
    """A simulated closed-loop trajectory of paper 000, (85) with (10).

    Built by :func:`simulate_closed_loop`.

    Parameters
    ----------
    t : ndarray
        Times.
    x : ndarray
        States, shape (n, len(t)).
    z : ndarray
        Control input along the trajectory.
    law : str
        What law was applied.
    plant : str
        What right-hand side was integrated.
    success : bool
        The integrator succeeded.
    message : str
        The integrator's message.

    Examples
    --------
    >>> import numpy as np
    >>> from normalform.oracles import paper000_airfoil
    >>> A, b, Q = paper000_airfoil()  # paper 000: the airfoil at p_c (88), pitch moment (95), weights (97)
    >>> from normalform.control import modal_lqr, simulate_closed_loop, state_feedback
    >>> G0 = modal_lqr(A, b, Q, tol=1e-6, cluster_tol=1e-3).G0
    >>> sim = simulate_closed_loop(A, b, state_feedback(G0), [1, 0, 0, 0], (0, 20))
    >>> sim.success, bool(np.abs(sim.x[:, -1]).max() < 1e-2)
    (True, True)
    """

    t: np.ndarray
    x: np.ndarray
    z: np.ndarray
    law: str
    plant: str
    success: bool
    message: str

    def __str__(self) -> str:
        return (f"ClosedLoopSimulation: plant = {self.plant}; law = {self.law}; t in [{self.t[0]:g}, {self.t[-1]:g}] "
                f"({len(self.t)} points), max |x| = {np.max(np.abs(self.x)):.4g}, max |z| = {np.max(np.abs(self.z)):.4g}, "
                f"{'ok' if self.success else 'FAILED: ' + self.message}")


def _plant(system_or_rhs: Any, parameters: Mapping[str, Any] | None):
    if callable(system_or_rhs) and not hasattr(system_or_rhs, "rhs"):
        return system_or_rhs, getattr(system_or_rhs, "__name__", "user right-hand side")
    if isinstance(system_or_rhs, np.ndarray):
        A = np.asarray(system_or_rhs, dtype=float)
        return (lambda x: A @ x), "linear x' = A x"
    system = system_or_rhs

    vals = system.parameter_values(parameters or {})
    missing = [k for k, v in vals.items() if v is None]
    if missing:
        raise ModelError(f"parameters {missing} have no default; pass them in parameter_values=.")
    pvec = np.array([float(vals[p.name]) for p in system.parameters])
    f = system_kernels(system).f
    desc = f"model {system.name!r} at " + ", ".join(f"{k} = {float(v):.10g}" for k, v in vals.items())
    return (lambda x: np.asarray(f(x, pvec), dtype=float).ravel()), desc


@renamed_keywords({"parameters": "parameter_values"})
def simulate_closed_loop(
    system_or_rhs: Any,
    b: Any,
    law: FeedbackLaw | Callable[[float, np.ndarray], float],
    x_initial: Any,
    t_span: Sequence[float],
    *,
    t_eval: Any = None,
    parameter_values: Mapping[str, Any] | None = None,
    rtol: float | None = None,
    atol: float | None = None,
    method: str = "DOP853",
) -> ClosedLoopSimulation:
    """Integrate x' = f(x) + b z(t, x) with :func:`scipy.integrate.solve_ivp`, paper 000, (85) with (10).

    Parameters
    ----------
    system_or_rhs : normalform.System, ndarray or callable
        A model (its right-hand side is compiled by :func:`normalform.model.system_kernels`;
        ``parameter_values`` override the defaults, e.g. ``{"p": p_c}``), a matrix A (linear plant) or a
        callable f(x).
    b : array_like (n,)
        Input vector.
    law : FeedbackLaw or callable
        The control input z(t, x).
    x_initial : array_like (n,)
        x(0).
    t_span : tuple of two floats
        ``(t0, t1)``.
    t_eval : array_like, optional
        Times at which the solution is stored (default the integrator's).
    parameter_values : mapping of str to float, optional
        Parameter values of a model.
    rtol : float, default 1e-10
        Relative tolerance.
    atol : float, default 1e-12
        Absolute tolerance.
    method : str, default "DOP853"
        Integrator of :func:`scipy.integrate.solve_ivp`.

    Returns
    -------
    ClosedLoopSimulation
        Times, states, inputs and what was integrated.

    Raises
    ------
    ControlDesignError
        ``b`` and ``x_initial`` differ in size.
    ModelError
        A model parameter has no value.

    Examples
    --------
    The full-state law z = (G0 + eps G1)^T x is not the multiple-scales prediction x0(t) (it
    keeps the off-diagonal entries of mu):

    >>> import numpy as np
    >>> from normalform.oracles import paper000_airfoil
    >>> A, b, Q = paper000_airfoil()  # paper 000: the airfoil at p_c (88), pitch moment (95), weights (97)
    >>> from normalform.control import first_order_correction, modal_lqr, multiple_scales_solution
    >>> lqr = modal_lqr(A, b, Q, tol=1e-6, cluster_tol=1e-3)  # (88) carries 8 digits
    >>> corr = first_order_correction(lqr, {0: -1, 1: -3})  # (104): mu_11 = -1, mu_22 = -3
    >>> from normalform.control import compare_with_prediction, simulate_closed_loop, state_feedback
    >>> sol = multiple_scales_solution(corr, [1, 0, 0, 0], 0.1)
    >>> sim = simulate_closed_loop(A, b, state_feedback(corr.gain(0.1)), [1, 0, 0, 0], (0, 10),
    ...                            t_eval=np.linspace(0, 10, 201))
    >>> round(compare_with_prediction(sim, sol).max_abs_overall, 2)
    1.11
    """
    f, plant = _plant(system_or_rhs, parameter_values)
    b = np.asarray(b, dtype=float).ravel()
    x_initial = np.asarray(x_initial, dtype=float).ravel()
    if b.shape != x_initial.shape:
        raise ControlDesignError(f"b has {b.size} entries but x_initial has {x_initial.size}.")
    desc = law.description if isinstance(law, FeedbackLaw) else getattr(law, "__name__", "user law")

    def rhs(t, x):
        return f(x) + b * law(t, x)

    sol = solve_ivp(rhs, tuple(t_span), x_initial, t_eval=t_eval, rtol=_config.resolve(rtol, "simulate.rtol"), atol=_config.resolve(atol, "simulate.atol"), method=method)
    z = np.array([law(t, sol.y[:, k]) for k, t in enumerate(sol.t)])
    return ClosedLoopSimulation(t=sol.t, x=sol.y, z=z, law=desc, plant=plant, success=bool(sol.success),
                                message=str(sol.message))


@dataclass(repr=False, frozen=True)
class Comparison(FrozenResult):
    """Difference between a simulation and the multiple-scales prediction x0(t) of paper 000, (109)-(113).

    Built by :func:`compare_with_prediction`.

    Parameters
    ----------
    max_abs : ndarray
        Per state, ``max_t |x_sim - x0|``.
    max_abs_overall : float
        Largest of ``max_abs``.
    relative : float
        ``max_abs_overall / max_t |x_sim|``.
    description : str
        Which trajectory is which.

    Examples
    --------
    >>> import numpy as np
    >>> from normalform.oracles import paper000_airfoil
    >>> A, b, Q = paper000_airfoil()  # paper 000: the airfoil at p_c (88), pitch moment (95), weights (97)
    >>> from normalform.control import first_order_correction, modal_lqr, multiple_scales_solution
    >>> lqr = modal_lqr(A, b, Q, tol=1e-6, cluster_tol=1e-3)  # (88) carries 8 digits
    >>> corr = first_order_correction(lqr, {0: -1, 1: -3})  # (104): mu_11 = -1, mu_22 = -3
    >>> from normalform.control import compare_with_prediction, simulate_closed_loop
    >>> sol = multiple_scales_solution(corr, [1, 0, 0, 0], 0.1)
    >>> sim = simulate_closed_loop(sol.matrix, np.zeros(4), lambda t, x: 0.0, [1, 0, 0, 0], (0, 10),
    ...                            t_eval=np.linspace(0, 10, 11))  # the system x0 solves
    >>> compare_with_prediction(sim, sol).relative < 1e-8
    True
    """

    max_abs: np.ndarray
    max_abs_overall: float
    relative: float
    description: str

    def __str__(self) -> str:
        return (f"{self.description}: max |x_sim - x0| = {self.max_abs_overall:.4g} "
                f"(relative {self.relative:.3g}); per state " + ", ".join(f"{v:.3g}" for v in self.max_abs))


def compare_with_prediction(simulation: ClosedLoopSimulation, prediction: MultipleScalesSolution) -> Comparison:
    """The difference ``max |x_sim(t) - x0(t)|`` on the simulation's time grid, with an honest description.

    Parameters
    ----------
    simulation : ClosedLoopSimulation
        The simulated trajectory.
    prediction : MultipleScalesSolution
        The zero-order multiple-scales solution x0(t).

    Returns
    -------
    Comparison
        Per-state and overall differences, relative size and description.

    Examples
    --------
    >>> from normalform.oracles import paper000_airfoil
    >>> A, b, Q = paper000_airfoil()  # paper 000: the airfoil at p_c (88), pitch moment (95), weights (97)
    >>> from normalform.control import first_order_correction, modal_lqr, multiple_scales_solution
    >>> lqr = modal_lqr(A, b, Q, tol=1e-6, cluster_tol=1e-3)  # (88) carries 8 digits
    >>> corr = first_order_correction(lqr, {0: -1, 1: -3})  # (104): mu_11 = -1, mu_22 = -3
    >>> from normalform.control import compare_with_prediction, simulate_closed_loop, state_feedback
    >>> sol = multiple_scales_solution(corr, [1, 0, 0, 0], 0.1)
    >>> sim = simulate_closed_loop(A, b, state_feedback(corr.gain(0.1)), [1, 0, 0, 0], (0, 10))
    >>> print(compare_with_prediction(sim, sol))  # doctest: +ELLIPSIS
    simulation [linear x' = A x; state feedback ...] versus the zero-order multiple-scales solution x0(t) ...
    """
    x0 = prediction(simulation.t)
    diff = np.abs(simulation.x - x0)
    per = diff.max(axis=1)
    overall = float(per.max())
    rel = overall / max(float(np.max(np.abs(simulation.x))), 1e-300)
    desc = (f"simulation [{simulation.plant}; {simulation.law}] versus the zero-order multiple-scales "
            f"solution x0(t) of (109)-(113) (eps = {prediction.eps:g}, diagonal mu only)")
    return Comparison(max_abs=per, max_abs_overall=overall, relative=rel, description=desc)
