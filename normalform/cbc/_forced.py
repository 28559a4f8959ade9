"""Forced Hopf normal form and the stabilizability of a PD controller (paper 001, Sec. 3(b), 3(c)).

A PD controller acting on one coordinate ``z_j`` (paper 001 (3.12))

    z' = G(z, mu) + b (K_p (z*(t) - z_j) + K_d (z*'(t) - z_j')),

splits into an autonomous feedback part (3.13) (gains as extra unfolding parameters: the
codimension-3 unfolding (3.14), ``lambda = (mu, K_p, K_d)``) and a periodic forcing by the
target ``z*``.  Near the Hopf point the response obeys the forced Hopf normal form (3.19),
in physical time and, in the frame rotating with the forcing ``v = w e^{-i w t}``, (3.24):

    v' = (a1 + i (b1 - w)) v + (a2 + i b2) |v|^2 v + eps.

Phase-locked solutions ``v' = 0`` have ``|v| = R`` with (our derivation; the printed (3.26)
lacks the factor ``a2`` in the ``R^4`` term and has ``b1 + w`` for ``b1 - w``)

    P(R) = (a2^2 + b2^2) R^6 + 2 (a1 a2 + b2 (b1 - w)) R^4 + (a1^2 + (b1 - w)^2) R^2 - eps^2,

and are stable iff (both conditions of the 2x2 Jacobian; the printed (3.22) keeps only the
second, with the inequality reversed)

    tr J = 2 (a1 + 2 a2 R^2) < 0,
    det J = 3 (a2^2 + b2^2) R^4 + 4 (a1 a2 + b2 (b1 - w)) R^2 + a1^2 + (b1 - w)^2 = P'(R) / (2 R) > 0.

:func:`forced_hopf_symbolic` derives all of this with SymPy (and checks it); numeric work
uses the closed forms.  :func:`control_unfolding` computes the unfolding (3.13)-(3.14) of a
model with the toolkit's own engine (:func:`normalform.normal_form` on the controlled
system, once per unfolding parameter ``U``, ``K_p``, ``K_d``) and gives

* Lemma 3.2 (corrected): the noninvasive solution under a *fixed* periodic target
  ``z* = LCO`` is the phase-locked solution ``R = R_LCO`` of (3.24) with
  ``a1 + i b1 = lambda(mu) + Delta(K)`` and ``eps = -Delta R``; it is stable iff
  ``Re Delta + a2 R^2 < 0`` (trace) and ``|Delta|^2 + 2 Re(Delta conj(c1)) R^2 > 0`` (det);
* the phase-locked target (3.29): the control becomes the autonomous feedback
  ``u = (A_hat/A - 1)(K_p z_j + K_d z_j')``, the phase is free, and the amplitude equation
  ``r' = r (Re lambda + a2 r^2 + (1 - A_hat/A) Re Delta)`` gives the stability condition
  ``Re Delta(K) + 2 a2 R^2 < 0`` at the noninvasive point (``2 a2 R^2`` is the unstable
  Floquet exponent of the LCO).  Here ``Delta(K) = lambda_Kp K_p + lambda_Kd K_d``.

Convention: ``normalform.CONVENTION`` (``<q, q> = 1``, physical time, no time rescaling).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import numpy as np
import sympy as sp

from .._frozen import FrozenResult
from ..errors import ModelError, OptionError
from ..convention import CONVENTION
from ..equilibria._hopf_point import HopfPoint
from ..equilibria._search import hopf_point
from ..model._system import System
from ..forms._classical import normal_form

__all__ = [
    "ForcedHopfSymbolic",
    "forced_hopf_symbolic",
    "ForcedHopf",
    "PhaseLockedSolution",
    "PhaseLockedFamily",
    "ConstantFrequencyTest",
    "controlled_system",
    "ControlUnfolding",
    "control_unfolding",
    "StabilizabilityResult",
]


# ---------------------------------------------------------------------- symbolic derivation
@dataclass(frozen=True)
class ForcedHopfSymbolic(FrozenResult):
    """The forced Hopf normal form (3.24) derived symbolically.

    Attributes
    ----------
    symbols : dict name -> Symbol
        ``a1, b1, a2, b2, w, eps, R, x, y``.
    rhs : tuple of sympy.Expr
        ``(Re v', Im v')`` for ``v = x + i y``.
    jacobian : sympy.Matrix
        The 2x2 Jacobian of ``rhs`` in ``(x, y)``.
    P : sympy.Expr
        The amplitude polynomial (corrected (3.26)), from ``|(3.25)|^2``.
    trace, det : sympy.Expr
        Trace and determinant of the Jacobian at ``|v| = R`` (independent of the phase).
    paper_P : sympy.Expr
        The printed (3.26), kept to show the difference.
    checks : dict of sympy.Expr
        Expressions that simplify to zero (``det - P'(R)/(2R)``, phase independence).

    Examples
    --------
    The printed (3.26) lacks the factor ``a2`` in the ``R^4`` term and has ``b1 + w`` for
    ``b1 - w``:

    >>> import sympy as sp
    >>> from normalform.cbc import forced_hopf_symbolic
    >>> fh = forced_hopf_symbolic()
    >>> sp.factor(fh.P - fh.paper_P)
    -2*R**2*(-R**2*a1*a2 + R**2*a1 + 2*b1*w)
    """

    symbols: Mapping[str, sp.Symbol]
    rhs: tuple
    jacobian: sp.Matrix
    P: sp.Expr
    trace: sp.Expr
    det: sp.Expr
    paper_P: sp.Expr
    checks: Mapping[str, sp.Expr] = field(repr=False)

    def __repr__(self) -> str:
        return f"ForcedHopfSymbolic(P = {self.P}, tr J = {self.trace}, det J = {self.det})"


@functools.lru_cache(maxsize=1)
def forced_hopf_symbolic() -> ForcedHopfSymbolic:
    """Derive ``P(R)``, ``tr J`` and ``det J`` of (3.24) from scratch with SymPy.

    ``P`` is the squared modulus of (3.25), ``((a1 + a2 R^2) + i (b1 - w + b2 R^2)) v = -eps``;
    the Jacobian is that of (3.24) written in real coordinates ``v = x + i y``, evaluated
    on ``x = R cos(theta), y = R sin(theta)`` (the result does not depend on ``theta``).
    The result is cached (the derivation takes a few seconds).

    Returns
    -------
    ForcedHopfSymbolic
        ``P``, ``tr J``, ``det J``, the printed ``P`` and the zero checks.

    See Also
    --------
    ForcedHopf : the numeric closed forms.

    Examples
    --------
    >>> from normalform.cbc import forced_hopf_symbolic
    >>> fh = forced_hopf_symbolic()
    >>> fh.trace
    4*R**2*a2 + 2*a1
    >>> dict(fh.checks)
    {'det - dP/dR / (2R)': 0, 'd tr / d theta': 0, 'd det / d theta': 0}
    """
    a1, b1, a2, b2, w = sp.symbols("a1 b1 a2 b2 w", real=True)
    eps, R = sp.symbols("eps R", positive=True)
    x, y, th = sp.symbols("x y theta", real=True)
    v = x + sp.I * y
    F = (a1 + sp.I * (b1 - w)) * v + (a2 + sp.I * b2) * (x**2 + y**2) * v + eps
    Fr, Fi = sp.expand(sp.re(F)), sp.expand(sp.im(F))
    J = sp.Matrix([[sp.diff(Fr, x), sp.diff(Fr, y)], [sp.diff(Fi, x), sp.diff(Fi, y)]])
    on_circle = {x: R * sp.cos(th), y: R * sp.sin(th)}
    tr = sp.simplify(sp.trigsimp(J.trace().subs(on_circle)))
    det = sp.expand(sp.trigsimp(sp.expand(J.det().subs(on_circle))))
    # (3.25): factor multiplying v; |factor|^2 R^2 = eps^2
    factor = (a1 + a2 * R**2) + sp.I * ((b1 - w) + b2 * R**2)
    P = sp.expand(sp.expand(factor * sp.conjugate(factor)) * R**2 - eps**2)
    paper_P = ((a2**2 + b2**2) * R**6 + 2 * (a1 + b2 * (b1 - w)) * R**4
               + (a1**2 + (b1 + w)**2) * R**2 - eps**2)
    checks = {
        "det - dP/dR / (2R)": sp.simplify(det - sp.diff(P, R) / (2 * R)),
        "d tr / d theta": sp.simplify(sp.diff(tr, th)),
        "d det / d theta": sp.simplify(sp.diff(det, th)),
    }
    syms = dict(a1=a1, b1=b1, a2=a2, b2=b2, w=w, eps=eps, R=R, x=x, y=y)
    return ForcedHopfSymbolic(symbols=syms, rhs=(Fr, Fi), jacobian=J, P=P, trace=tr, det=det,
                              paper_P=sp.expand(paper_P), checks=checks)


# ---------------------------------------------------------------------- numeric forced Hopf
@dataclass(repr=False, frozen=True)
class PhaseLockedSolution(FrozenResult):
    """A phase-locked (stationary in the rotating frame) solution of (3.24).

    Attributes
    ----------
    R : float
        Amplitude ``|v|``.
    v : complex
        The solution in the rotating frame (its argument is the phase lag of the response
        behind the forcing).
    w, eps : float
        Forcing frequency and amplitude.
    trace, det : float
        Of the 2x2 Jacobian.
    stable : bool
        ``trace < 0 and det > 0``.
    kind : str
        "stable", "saddle" (det < 0: middle branch of the response curve) or
        "unstable focus/node" (det > 0, trace > 0: torus side).

    Examples
    --------
    At the Hopf point of a supercritical oscillator (``a1 = 0``, ``b1 = 1``, ``a2 = -1``,
    ``b2 = 0``) forced at resonance (``w = 1``), ``P(R) = R^6 - eps^2``: one phase-locked
    solution ``R = eps^(1/3)``, stable (``tr J = -4 R^2``, ``det J = 3 R^4``):

    >>> from normalform.cbc import ForcedHopf
    >>> F = ForcedHopf(a1=0.0, b1=1.0, a2=-1.0, b2=0.0)
    >>> sol, = F.phase_locked(1.0, 0.008)
    >>> round(sol.R, 9), sol.kind
    (0.2, 'stable')
    """

    R: float
    v: complex
    w: float
    eps: float
    trace: float
    det: float
    stable: bool
    kind: str


@dataclass(repr=False, frozen=True)
class ForcedHopf(FrozenResult):
    """Numeric forced Hopf normal form (3.19) / (3.24) in physical time.

    ``w' = (a1 + i b1) w + (a2 + i b2) |w|^2 w + eps e^{i w_f t}``; coefficients from
    ``lambda = a1 + i b1`` and ``c1 = a2 + i b2`` of :data:`normalform.CONVENTION`.
    Phase-locked amplitudes are the zeros of the corrected (3.26) (module docstring).

    Attributes
    ----------
    a1, b1 : float
        Real and imaginary parts of ``lambda``.
    a2, b2 : float
        Real and imaginary parts of ``c1``.

    See Also
    --------
    forced_hopf_symbolic : the derivation of the closed forms.

    Examples
    --------
    At the Hopf point of a supercritical oscillator (``a1 = 0``, ``b1 = 1``, ``a2 = -1``,
    ``b2 = 0``) forced at resonance (``w = 1``), ``P(R) = R^6 - eps^2``: one phase-locked
    solution ``R = eps^(1/3)``, stable (``tr J = -4 R^2``, ``det J = 3 R^4``):

    >>> from normalform.cbc import ForcedHopf
    >>> F = ForcedHopf(a1=0.0, b1=1.0, a2=-1.0, b2=0.0)
    >>> [(round(s.R, 9), s.stable) for s in F.phase_locked(1.0, 0.008)]
    [(0.2, True)]
    >>> round(float(F.trace(0.2)), 9), round(float(F.det(0.2, 1.0)), 9)
    (-0.16, 0.0048)
    """

    a1: float
    b1: float
    a2: float
    b2: float

    # closed forms (checked against forced_hopf_symbolic in the tests)
    def P(self, R, w, eps):
        """The amplitude polynomial (corrected (3.26)); zeros are phase-locked amplitudes.

        Parameters
        ----------
        R : float or array_like
            Amplitude(s).
        w : float
            Forcing frequency.
        eps : float
            Forcing amplitude.

        Returns
        -------
        numpy.ndarray
            ``P(R)``.
        """
        R = np.asarray(R, dtype=float)
        d = self.b1 - w
        return ((self.a2**2 + self.b2**2) * R**6 + 2 * (self.a1 * self.a2 + self.b2 * d) * R**4
                + (self.a1**2 + d**2) * R**2 - eps**2)

    def trace(self, R, w=None):
        """``tr J = 2 (a1 + 2 a2 R^2)`` at amplitude ``R`` (independent of ``w``).

        Parameters
        ----------
        R : float or array_like
            Amplitude(s).
        w : float, optional
            Forcing frequency (unused; for symmetry with :meth:`det`).

        Returns
        -------
        numpy.ndarray
            The trace.
        """
        return 2.0 * (self.a1 + 2.0 * self.a2 * np.asarray(R, dtype=float) ** 2)

    def det(self, R, w):
        """``det J = P'(R) / (2 R)`` at amplitude ``R`` and forcing frequency ``w``.

        Parameters
        ----------
        R : float or array_like
            Amplitude(s).
        w : float
            Forcing frequency.

        Returns
        -------
        numpy.ndarray
            The determinant.
        """
        R2 = np.asarray(R, dtype=float) ** 2
        d = self.b1 - w
        return 3 * (self.a2**2 + self.b2**2) * R2**2 + 4 * (self.a1 * self.a2 + self.b2 * d) * R2 + self.a1**2 + d**2

    def phase_locked(self, w: float, eps: float) -> tuple[PhaseLockedSolution, ...]:
        """All phase-locked solutions at forcing frequency ``w`` and amplitude ``eps > 0``.

        The cubic in ``s = R^2`` is solved by :func:`numpy.roots`; ``v`` follows from (3.25).

        Parameters
        ----------
        w : float
            Forcing frequency.
        eps : float
            Forcing amplitude, > 0.

        Returns
        -------
        tuple of PhaseLockedSolution
            By increasing ``R``.

        Raises
        ------
        OptionError
            ``eps <= 0``.
        """
        if eps <= 0:
            raise OptionError(f"eps must be > 0 (the forcing amplitude), got {eps}.")
        d = self.b1 - w
        coeffs = [self.a2**2 + self.b2**2, 2 * (self.a1 * self.a2 + self.b2 * d), self.a1**2 + d**2, -eps**2]
        if coeffs[0] == 0:
            coeffs = coeffs[1:] if coeffs[1] != 0 else coeffs[2:]
        roots = np.roots(coeffs)
        out = []
        scale = max(abs(c) for c in coeffs)
        for s in roots:
            if abs(s.imag) > 1e-7 * max(1.0, abs(s)) or s.real <= 0:
                continue
            R = math.sqrt(s.real)
            fac = (self.a1 + self.a2 * R**2) + 1j * (d + self.b2 * R**2)
            v = -eps / fac
            tr, de = float(self.trace(R)), float(self.det(R, w))
            stable = tr < 0 and de > 0
            kind = "stable" if stable else ("saddle" if de < 0 else "unstable focus/node")
            out.append(PhaseLockedSolution(R=R, v=complex(v), w=float(w), eps=float(eps), trace=tr, det=de,
                                           stable=stable, kind=kind))
        del scale
        return tuple(sorted(out, key=lambda p: p.R))

    def rhs(self, t, u, w, eps):
        """Right-hand side of (3.19) for ``u`` as (Re, Im) (non-rotating frame), for simulation.

        Parameters
        ----------
        t : float
            Time.
        u : sequence of float
            ``(Re w, Im w)``.
        w : float
            Forcing frequency.
        eps : float
            Forcing amplitude.

        Returns
        -------
        list of float
            ``(Re w', Im w')``.
        """
        z = u[0] + 1j * u[1]
        dz = (self.a1 + 1j * self.b1) * z + (self.a2 + 1j * self.b2) * abs(z) ** 2 * z + eps * np.exp(1j * w * t)
        return [dz.real, dz.imag]

    def family(self, eps: float, w_values: Sequence[float]) -> "PhaseLockedFamily":
        """``S_A`` of Definition 3.2: the stable phase-locked ``(R, w)`` at fixed ``eps``.

        Parameters
        ----------
        eps : float
            Forcing amplitude.
        w_values : sequence of float
            Forcing frequencies sampled.

        Returns
        -------
        PhaseLockedFamily
            The stable solutions.
        """
        pts = [(p.R, p.w) for w in w_values for p in self.phase_locked(float(w), eps) if p.stable]
        arr = np.array(pts, dtype=float).reshape(-1, 2)
        return PhaseLockedFamily(eps=float(eps), R=arr[:, 0], w=arr[:, 1])

    def constant_frequency(self, eps_values: Sequence[float], w_values: Sequence[float], tol: float) -> "ConstantFrequencyTest":
        """Definition 3.3: the spread ``varpi`` of ``W_A`` for every ``eps`` is below ``tol``.

        Parameters
        ----------
        eps_values : sequence of float
            Forcing amplitudes.
        w_values : sequence of float
            Forcing frequencies sampled.
        tol : float
            Largest allowed spread.

        Returns
        -------
        ConstantFrequencyTest
            The families, their spreads and the verdict.
        """
        fams = tuple(self.family(e, w_values) for e in eps_values)
        spreads = np.array([f.spread for f in fams])
        return ConstantFrequencyTest(families=fams, spreads=spreads, tol=float(tol),
                                     passed=bool(np.all(spreads <= tol)))


@dataclass(frozen=True)
class PhaseLockedFamily(FrozenResult):
    """Stable phase-locked solutions at one forcing amplitude (Def. 3.2), sampled over ``w``.

    Attributes
    ----------
    eps : float
        The forcing amplitude.
    R, w : ndarray
        Amplitude and forcing frequency of every stable solution.

    Examples
    --------
    >>> from normalform.cbc import ForcedHopf
    >>> F = ForcedHopf(a1=0.0, b1=1.0, a2=-1.0, b2=0.0)
    >>> fam = F.family(0.008, [0.9, 1.0, 1.1])
    >>> fam
    PhaseLockedFamily(eps=0.008, 3 stable points, frequency spread 0.2)
    >>> round(float(fam.R.max()), 9)  # R = eps^(1/3) at resonance
    0.2
    """

    eps: float
    R: np.ndarray = field(repr=False)
    w: np.ndarray = field(repr=False)

    @property
    def spread(self) -> float:
        """``sup |w_a - w_b|`` over the family (0 if empty or a single point)."""
        return float(self.w.max() - self.w.min()) if self.w.size else 0.0

    def __repr__(self) -> str:
        return f"PhaseLockedFamily(eps={self.eps:g}, {self.w.size} stable points, frequency spread {self.spread:.4g})"


@dataclass(repr=False, frozen=True)
class ConstantFrequencyTest(FrozenResult):
    """Result of the constant-frequency test (Def. 3.3).

    Attributes
    ----------
    families : tuple of PhaseLockedFamily
        One per forcing amplitude.
    spreads : ndarray
        The frequency spread of each family.
    tol : float
        The tolerance.
    passed : bool
        Every spread is at most ``tol``.

    Examples
    --------
    >>> from normalform.cbc import ForcedHopf
    >>> F = ForcedHopf(a1=0.0, b1=1.0, a2=-1.0, b2=0.0)
    >>> F.constant_frequency([0.004, 0.008], [0.9, 1.0, 1.1], tol=0.5).passed
    True
    """

    families: tuple = field(repr=False)
    spreads: np.ndarray
    tol: float
    passed: bool


# ---------------------------------------------------------------------- controlled system
def _velocity_row(system: System, coordinate: str, velocity: str | None, input: str):
    states = list(system.state_names)
    if coordinate not in states:
        raise ModelError(f"control coordinate {coordinate!r} is not a state of {system.name!r}: {states}.")
    j = states.index(coordinate)
    if velocity is None:
        if system.mechanical is not None and system.state(coordinate) in system.mechanical.coordinates:
            k = list(system.mechanical.coordinates).index(system.state(coordinate))
            velocity = system.mechanical.velocities[k].name
        elif j + 1 < len(states):
            velocity = states[j + 1]  # paper 001: z_{j+1} = z_j'
        else:
            raise ModelError("give velocity= (the state holding the derivative of the controlled coordinate).")
    if velocity not in states:
        raise ModelError(f"velocity {velocity!r} is not a state of {system.name!r}: {states}.")
    if input not in ("force", "acceleration"):
        raise OptionError(f"input must be 'force' or 'acceleration', got {input!r}.")
    if input == "force" and system.mechanical is None:
        raise ModelError("input='force' needs a mechanical model (System.from_mechanical); use input='acceleration' "
                         "to add the control to the velocity equation as in (3.12).")
    return j, states.index(velocity), velocity


def control_input_vector(system: System, coordinate: str = "h", velocity: str | None = None,
                         input: str = "force") -> sp.Matrix:
    """The column ``b`` through which the control ``u`` enters: ``z' = G + b u``.

    ``input="acceleration"``: ``b = e_{j+1}`` as in (3.12); ``input="force"``: ``u`` is a
    force on the coordinate of a mechanical model, ``b`` holds ``M^{-1} e_j`` in the rows
    of the velocities.
    """
    j, jv, _ = _velocity_row(system, coordinate, velocity, input)
    n = system.n
    b = sp.zeros(n, 1)
    if input == "acceleration":
        b[jv] = 1
        return b
    mech = system.mechanical
    k = list(mech.coordinates).index(system.state(coordinate))
    e = sp.zeros(len(mech.coordinates), 1)
    e[k] = 1
    col = mech.M.LUsolve(e)
    states = list(system.states)
    for i, vel in enumerate(mech.velocities):
        b[states.index(vel)] = col[i]
    return b


def controlled_system(system: System, coordinate: str = "h", velocity: str | None = None, *,
                      input: str = "force", gains: tuple[str, str] = ("K_p", "K_d")) -> System:
    """The autonomous controlled system (3.13): ``G(z) - b (K_p z_j + K_d z_j')``.

    The gains are new parameters (default 0), so the Hopf point of ``system`` is a Hopf
    point of the result in each of ``U``, ``K_p``, ``K_d`` (the unfolding (3.14)).

    Parameters
    ----------
    system : System
        The uncontrolled model.
    coordinate : str, default "h"
        The controlled coordinate ``z_j``.
    velocity : str, optional
        Its derivative state (default: found from the model).
    input : {"force", "acceleration"}
        How the control enters (see :func:`control_input_vector`).
    gains : (str, str), default ("K_p", "K_d")
        Names of the new gain parameters.

    Returns
    -------
    System
        The controlled system, named ``<name>+PD(<coordinate>)``.

    Raises
    ------
    ModelError
        A gain name is already a parameter or state, or the coordinate has no velocity.

    Examples
    --------
    >>> import normalform as nf
    >>> from normalform.cbc import controlled_system
    >>> vdp = nf.System.from_mechanical(["x"], [[1]], [["-mu"]], [[1]], N=["x**2*x_dot"],
    ...                                 parameters={"mu": 0}, name="vdp")
    >>> ctrl = controlled_system(vdp, "x")
    >>> ctrl
    System('vdp+PD(x)', states=['x', 'x_dot'], parameters={'mu': '0', 'K_p': '0', 'K_d': '0'})
    >>> ctrl.rhs[1]
    -K_d*x_dot - K_p*x + mu*x_dot - x**2*x_dot - x
    """
    j, jv, vel = _velocity_row(system, coordinate, velocity, input)
    for g in gains:
        if g in system.parameter_names or g in system.state_names:
            raise ModelError(f"gain name {g!r} clashes with a name of {system.name!r}; pass gains=(...).")
    Kp, Kd = (sp.Symbol(g, real=True) for g in gains)
    b = control_input_vector(system, coordinate, velocity, input)
    u = -Kp * system.states[j] - Kd * system.states[jv]
    rhs = [system.rhs[i] + b[i] * u for i in range(system.n)]
    params = {p.name: system.defaults[p.name] for p in system.parameters}
    params.update({gains[0]: 0, gains[1]: 0})
    hopf = None
    if system.hopf is not None:
        hopf = {"parameter": system.hopf.parameter, "bracket": system.hopf.bracket, "guess": system.hopf.guess,
                "equilibrium": system.hopf.equilibrium}
    return System.from_equations(system.state_names, rhs, params, name=f"{system.name}+PD({coordinate})",
                                 hopf=hopf, description=f"{system.description} with PD control on {coordinate} (3.13)")


# ---------------------------------------------------------------------- codimension-3 unfolding
@dataclass(repr=False, frozen=True)
class StabilizabilityResult(FrozenResult):
    """Stability of the noninvasive LCO under PD control at ``(mu, K_p, K_d)``.

    Attributes
    ----------
    mu, kp, kd : float
        Unfolding parameter offset and gains.
    R2 : float
        ``R^2`` of the uncontrolled LCO in normal-form coordinates (``<q,q> = 1``).
    delta : complex
        ``Delta = lambda_Kp K_p + lambda_Kd K_d`` (shift of the critical eigenvalue).
    floquet_exponent : float
        ``2 a2 R^2`` (the LCO's nontrivial Floquet exponent, > 0 if unstable).
    phase_locked_margin : float
        ``Re Delta + 2 a2 R^2`` (< 0: the phase-locked CBC (3.29) holds the LCO).
    fixed_trace, fixed_det : float
        Lemma 3.2 (corrected) for a fixed periodic target, with
        ``fixed_trace = 2 (Re Delta + a2 R^2)`` (< 0 needed) and
        ``fixed_det = |Delta|^2 + 2 Re(Delta conj(c1)) R^2`` (> 0 needed).
    phase_locked_stable, fixed_target_stable : bool
        The verdicts.

    Examples
    --------
    >>> import normalform as nf
    >>> from normalform.cbc import control_unfolding
    >>> m = nf.System.from_equations(
    ...     ["x", "v", "w"], ["v", "-x + mu*v + w/2 - x**2*v", "x - w"], {"mu": 0},
    ...     name="lagged_vdp", hopf={"parameter": "mu", "bracket": (-0.5, 0.5)})
    >>> unf = control_unfolding(m, "x", "v", input="acceleration")
    >>> r = unf.stabilizability(unf.value + 0.05, 0.0, 0.2)
    >>> r.phase_locked_stable, r.phase_locked_margin < 0
    (True, True)
    """

    mu: float
    kp: float
    kd: float
    R2: float
    delta: complex
    floquet_exponent: float
    phase_locked_margin: float
    fixed_trace: float
    fixed_det: float
    phase_locked_stable: bool
    fixed_target_stable: bool


@dataclass(repr=False, frozen=True)
class ControlUnfolding(FrozenResult):
    """The codimension-3 unfolding (3.13)-(3.14) of a Hopf point with PD gains.

    Attributes
    ----------
    system : System
        The controlled system (parameters include the gains).
    base : System
        The uncontrolled system.
    hopf : HopfPoint
        Of ``system`` in the bifurcation parameter at zero gains.
    normal_forms : dict parameter name -> NormalForm
        One per unfolding direction; each has the same ``c1``, a check of the engine.
    parameter : str
        The bifurcation parameter.
    value : float
        Its critical value.
    omega : float
        The Hopf frequency.
    lam : dict name -> complex
        ``d lambda / d name`` (``lambda_U``, ``lambda_Kp``, ``lambda_Kd``).
    lam2 : complex
        ``d^2 lambda / dU^2 / 2`` (from the U normal form, order >= 3).
    c1 : complex
        The first coefficient (``<q, q> = 1``).
    c1_spread : float
        Max ``|c1 difference|`` between the three normal forms.
    q_coordinate : complex
        ``q_j``, so that ``z_j ~ 2 Re(q_j w)`` (first-harmonic amplitude of the coordinate
        is ``2 |q_j| R``).
    coordinate : str
        The controlled coordinate.
    gains : (str, str)
        Names of the gain parameters.

    Examples
    --------
    A van der Pol oscillator with a lagged coupling (three states, so that ``K_p`` moves
    the damping too): its Hopf point is ``mu_c = 1 - 1/sqrt(2)``, ``omega = 2^(-1/4)``;
    ``K_d`` enters exactly as ``-mu`` does, so ``lambda_Kd = -lambda_mu``, and the three
    normal forms agree on ``c1``:

    >>> import normalform as nf
    >>> from normalform.cbc import control_unfolding
    >>> m = nf.System.from_equations(
    ...     ["x", "v", "w"], ["v", "-x + mu*v + w/2 - x**2*v", "x - w"], {"mu": 0},
    ...     name="lagged_vdp", hopf={"parameter": "mu", "bracket": (-0.5, 0.5)})
    >>> unf = control_unfolding(m, "x", "v", input="acceleration")
    >>> round(unf.value, 9), round(unf.omega, 9)
    (0.292893219, 0.840896415)
    >>> abs(unf.lam["K_d"] + unf.lam["mu"]) < 1e-12, unf.c1_spread < 1e-12
    (True, True)
    """

    system: System = field(repr=False)
    base: System = field(repr=False)
    hopf: HopfPoint = field(repr=False)
    normal_forms: Mapping[str, Any] = field(repr=False)
    parameter: str
    value: float
    omega: float
    lam: Mapping[str, complex]
    lam2: complex
    c1: complex
    c1_spread: float
    q_coordinate: complex
    coordinate: str
    gains: tuple

    def __str__(self) -> str:
        g0, g1 = self.gains
        return (f"ControlUnfolding({self.base.name}, {self.parameter}_c = {self.value:.6g}, omega = {self.omega:.6g}; "
                f"lambda_{self.parameter} = {self.lam[self.parameter]:.5g}, lambda_{g0} = {self.lam[g0]:.5g}, "
                f"lambda_{g1} = {self.lam[g1]:.5g}, c1 = {self.c1:.5g})\nConvention: {CONVENTION}")

    # --- the pieces -----------------------------------------------------------
    def eigenvalue(self, value: float, kp: float = 0.0, kd: float = 0.0) -> complex:
        """Critical eigenvalue ``lambda(U, K_p, K_d)`` to first order in the gains, second in ``U``.

        Parameters
        ----------
        value : float
            Value of the bifurcation parameter.
        kp, kd : float, default 0
            Gains.

        Returns
        -------
        complex
            ``lambda``.
        """
        mu = value - self.value
        g0, g1 = self.gains
        return (1j * self.omega + self.lam[self.parameter] * mu + self.lam2 * mu**2
                + self.lam[g0] * kp + self.lam[g1] * kd)

    def delta(self, kp: float, kd: float) -> complex:
        """``Delta(K) = lambda_Kp K_p + lambda_Kd K_d``, the shift of the critical eigenvalue.

        Parameters
        ----------
        kp, kd : float
            Gains.

        Returns
        -------
        complex
            ``Delta``.
        """
        g0, g1 = self.gains
        return self.lam[g0] * kp + self.lam[g1] * kd

    def lco_R2(self, value: float) -> float:
        """``R^2 = -Re lambda(U) / Re c1`` of the uncontrolled LCO (NaN where none exists).

        Parameters
        ----------
        value : float
            Value of the bifurcation parameter.

        Returns
        -------
        float
            ``R^2`` (``<q, q> = 1``).
        """
        r2 = -self.eigenvalue(value).real / self.c1.real
        return float(r2) if r2 > 0 else float("nan")

    def lco_amplitude(self, value: float) -> float:
        """First-harmonic amplitude of the controlled coordinate, ``2 |q_j| R``.

        Parameters
        ----------
        value : float
            Value of the bifurcation parameter.

        Returns
        -------
        float
            The amplitude (NaN where no LCO exists).
        """
        return 2.0 * abs(self.q_coordinate) * math.sqrt(self.lco_R2(value))

    def lco_frequency(self, value: float) -> float:
        """LCO angular frequency ``Im lambda(U) + Im c1 R^2``.

        Parameters
        ----------
        value : float
            Value of the bifurcation parameter.

        Returns
        -------
        float
            Rad per unit time.
        """
        return float(self.eigenvalue(value).imag + self.c1.imag * self.lco_R2(value))

    def forced(self, value: float, kp: float = 0.0, kd: float = 0.0) -> ForcedHopf:
        """The forced normal form (3.19) of the controlled system at ``(U, K_p, K_d)``.

        Parameters
        ----------
        value : float
            Value of the bifurcation parameter.
        kp, kd : float, default 0
            Gains.

        Returns
        -------
        ForcedHopf
            With ``a1 + i b1 = lambda(U, K_p, K_d)`` and ``a2 + i b2 = c1``.
        """
        lam = self.eigenvalue(value, kp, kd)
        return ForcedHopf(a1=lam.real, b1=lam.imag, a2=self.c1.real, b2=self.c1.imag)

    def stabilizability(self, value: float, kp: float, kd: float,
                        floquet_exponent: float | None = None) -> StabilizabilityResult:
        """Lemma 3.2 (corrected) and the phase-locked condition at ``(U, K_p, K_d)``.

        ``floquet_exponent``: the LCO's unstable Floquet exponent ``ln|m| / T`` from a
        continuation (e.g. :func:`normalform.continue_from_hopf`); it replaces the normal-form
        value ``2 a2 R^2`` (and ``a2 R^2`` by its half), which is only accurate close to the
        Hopf point.

        Parameters
        ----------
        value : float
            Value of the bifurcation parameter.
        kp, kd : float
            Gains.
        floquet_exponent : float, optional
            The LCO's unstable Floquet exponent from a continuation.

        Returns
        -------
        StabilizabilityResult
            Margins and verdicts for both kinds of target.
        """
        R2 = self.lco_R2(value)
        D = self.delta(kp, kd)
        a2 = self.c1.real
        gamma = 2 * a2 * R2
        if floquet_exponent is not None:
            gamma = float(floquet_exponent)
            R2 = gamma / (2 * a2)
        margin = D.real + gamma
        tr = 2 * (D.real + a2 * R2)
        det = abs(D) ** 2 + 2 * (D * self.c1.conjugate()).real * R2
        return StabilizabilityResult(mu=value - self.value, kp=float(kp), kd=float(kd), R2=R2, delta=complex(D),
                                     floquet_exponent=float(gamma), phase_locked_margin=float(margin),
                                     fixed_trace=float(tr), fixed_det=float(det),
                                     phase_locked_stable=bool(margin < 0),
                                     fixed_target_stable=bool(tr < 0 and det > 0))

    def stabilizing_region(self, value: float, kp_values: Sequence[float], kd_values: Sequence[float],
                           mode: str = "phase_locked") -> np.ndarray:
        """Boolean grid ``[i_kd, i_kp]``: gains that stabilize the LCO at ``value``.

        Parameters
        ----------
        value : float
            Value of the bifurcation parameter.
        kp_values, kd_values : sequence of float
            The gain grid.
        mode : {"phase_locked", "fixed"}
            Target (3.29) (default) or a fixed periodic target (Lemma 3.2).

        Returns
        -------
        numpy.ndarray of bool
            Shape ``(len(kd_values), len(kp_values))``.
        """
        out = np.zeros((len(kd_values), len(kp_values)), dtype=bool)
        for i, kd in enumerate(kd_values):
            for k, kp in enumerate(kp_values):
                r = self.stabilizability(value, kp, kd)
                out[i, k] = r.phase_locked_stable if mode == "phase_locked" else r.fixed_target_stable
        return out

    def critical_gain(self, value: float, which: str = "kd", other: float = 0.0, mode: str = "phase_locked",
                      floquet_exponent: float | None = None) -> float:
        """The gain at which stability is gained (the other gain fixed at ``other``).

        ``mode="phase_locked"``: ``Re Delta = -2 a2 R^2``; ``mode="fixed"``: the trace
        condition ``Re Delta = -a2 R^2`` (the determinant condition may add to it).

        Parameters
        ----------
        value : float
            Value of the bifurcation parameter.
        which : {"kd", "kp"}
            The gain solved for.
        other : float, default 0
            The value of the other gain.
        mode : {"phase_locked", "fixed"}
            Which condition.
        floquet_exponent : float, optional
            The LCO's unstable Floquet exponent from a continuation (replaces ``2 a2 R^2``).

        Returns
        -------
        float
            The critical gain.

        Raises
        ------
        OptionError
            ``which`` is neither "kp" nor "kd".
        """
        R2 = self.lco_R2(value) if floquet_exponent is None else floquet_exponent / (2 * self.c1.real)
        target = -(2 if mode == "phase_locked" else 1) * self.c1.real * R2
        g0, g1 = self.gains
        if which == "kd":
            return float((target - (self.lam[g0] * other).real) / self.lam[g1].real)
        if which == "kp":
            return float((target - (self.lam[g1] * other).real) / self.lam[g0].real)
        raise OptionError("which must be 'kp' or 'kd'.")

    def phase_locked_response(self, value: float, kp: float, kd: float, A_hat: float) -> tuple[float, float]:
        """Normal-form prediction of the CBC response (3.29) to target amplitude ``A_hat``.

        The phase-locked control is ``u = (A_hat/A - 1)(K_p z_j + K_d z_j')``; with
        ``A = 2 |q_j| r`` the amplitude equation ``0 = Re lambda + a2 r^2 + (1 - A_hat/A) g``,
        ``g = Re Delta``, is the cubic ``a2' A^3 + (Re lambda + g) A - g A_hat = 0``,
        ``a2' = a2 / (4 |q_j|^2)``.

        Parameters
        ----------
        value : float
            Value of the bifurcation parameter.
        kp, kd : float
            Gains.
        A_hat : float
            Target amplitude.

        Returns
        -------
        (float, float)
            ``(A, frequency)`` of the stable root (the one closest to ``A_hat``), or NaNs.
        """
        lam = self.eigenvalue(value)
        D = self.delta(kp, kd)
        s = 2 * abs(self.q_coordinate)
        a2p = self.c1.real / s**2
        roots = np.roots([a2p, 0.0, lam.real + D.real, -D.real * A_hat])
        best = None
        for A in roots:
            if abs(A.imag) > 1e-9 * max(1.0, abs(A)) or A.real <= 0:
                continue
            A = A.real
            slope = lam.real + D.real + 3 * a2p * A**2  # d/dA of the amplitude equation times A
            if slope < 0 and (best is None or abs(A - A_hat) < abs(best - A_hat)):
                best = A
        if best is None:
            return float("nan"), float("nan")
        freq = lam.imag + self.c1.imag * (best / s) ** 2 + (1 - A_hat / best) * D.imag
        return float(best), float(freq)


def _check_same_point(hp, hg, gain: str, gain_bracket: float = 1.0, rtol: float = 1e-7) -> None:
    """The Hopf point found in ``gain`` must be the zero-gain point ``hp``: gain 0, same omega and equilibrium.

    A bracket that holds another Hopf point of the controlled system (or none at zero gain) would
    otherwise give transversality coefficients and a c1 of a different point.
    """
    scale = 1.0 + float(np.max(np.abs(hp.equilibrium)))
    off = {"gain value": abs(float(hg.value)) / gain_bracket,
           "omega": abs(float(hg.omega) - float(hp.omega)) / float(hp.omega),
           "equilibrium": float(np.max(np.abs(np.asarray(hg.equilibrium) - np.asarray(hp.equilibrium)))) / scale}
    bad = {k: v for k, v in off.items() if v > rtol}
    if bad:
        raise ModelError(
            f"the Hopf point found in {gain} is not the zero-gain Hopf point at {hp.parameter} = {hp.value:.10g} "
            f"({gain} = {float(hg.value):.6g}, omega {float(hg.omega):.10g} against {float(hp.omega):.10g}; "
            f"off in {', '.join(bad)}); "
            f"narrow gain_bracket so that it holds only the zero-gain point")


def control_unfolding(system: System, coordinate: str = "h", velocity: str | None = None, *,
                      input: str = "force", parameter: str | None = None, bracket: Sequence[float] | None = None,
                      parameter_values: Mapping[str, Any] | None = None, order: int = 3,
                      gain_bracket: float = 1.0) -> ControlUnfolding:
    """Codimension-3 unfolding (3.13)-(3.14) by the center-manifold/normal-form engine.

    Builds :func:`controlled_system`, locates its Hopf point in the bifurcation parameter at
    zero gains, then the same point as a Hopf point in ``K_p`` and in ``K_d`` (bracket
    ``(-gain_bracket, gain_bracket)``), and computes :func:`normalform.normal_form` in each
    direction: ``lambda_*`` are the transversality coefficients, ``c1`` must agree.

    Parameters
    ----------
    system : System
        The uncontrolled model.
    coordinate : str, default "h"
        The controlled coordinate.
    velocity : str, optional
        Its derivative state (default: found from the model).
    input : {"force", "acceleration"}
        How the control enters.
    parameter : str, optional
        The bifurcation parameter (default the model's ``hopf.parameter``).
    bracket : (float, float), optional
        Where to find the Hopf point (default the model's).
    parameter_values : mapping, optional
        Other parameter values.
    order : int, default 3
        Order of the normal forms.
    gain_bracket : float, default 1.0
        The Hopf point is sought in each gain in ``(-gain_bracket, gain_bracket)``.

    Returns
    -------
    ControlUnfolding
        ``lambda_U``, ``lambda_Kp``, ``lambda_Kd``, ``c1`` and the predictions built on them.

    Raises
    ------
    ModelError
        The point is not a Hopf point in one of the gains (the gain does not move the
        critical eigenvalue across the axis), or the Hopf point found in a gain is another
        point (not at zero gain, or with another omega or equilibrium).
    HopfNotFoundError
        No Hopf point of the model in the bracket.

    Examples
    --------
    A van der Pol oscillator with a lagged coupling (three states, so that ``K_p`` moves
    the damping too): its Hopf point is ``mu_c = 1 - 1/sqrt(2)``, ``omega = 2^(-1/4)``;
    ``K_d`` enters exactly as ``-mu`` does, so ``lambda_Kd = -lambda_mu``, and the three
    normal forms agree on ``c1``:

    >>> import normalform as nf
    >>> from normalform.cbc import control_unfolding
    >>> m = nf.System.from_equations(
    ...     ["x", "v", "w"], ["v", "-x + mu*v + w/2 - x**2*v", "x - w"], {"mu": 0},
    ...     name="lagged_vdp", hopf={"parameter": "mu", "bracket": (-0.5, 0.5)})
    >>> unf = control_unfolding(m, "x", "v", input="acceleration")
    >>> round(unf.value, 9), round(unf.lam["mu"].real + unf.lam["K_d"].real, 12) + 0.0
    (0.292893219, 0.0)
    """
    ctrl = controlled_system(system, coordinate, velocity, input=input)
    hp = hopf_point(ctrl, parameter, bracket, parameter_values=parameter_values)
    par = hp.parameter
    pvals = dict(parameter_values or {})
    pvals[par] = hp.value
    nfs = {par: normal_form(ctrl, order, hopf=hp)}
    gains = ("K_p", "K_d")
    for g in gains:
        try:
            hg = hopf_point(ctrl, g, (-gain_bracket, gain_bracket), parameter_values=pvals)
        except Exception as exc:  # noqa: BLE001 -- re-raised with advice
            raise ModelError(f"the Hopf point is not a Hopf point in {g} (the gain does not move the critical "
                             f"eigenvalue across the axis?): {exc}") from exc
        _check_same_point(hp, hg, g, gain_bracket)
        nfs[g] = normal_form(ctrl, order, hopf=hg)
    lam = {k: complex(nf.evaluate(nf.eigenvalue[1])) for k, nf in nfs.items()}
    nfU = nfs[par]
    lam2 = complex(nfU.evaluate(nfU.eigenvalue[2])) if len(nfU.eigenvalue) > 2 else 0j
    c1s = [complex(nf.evaluate(nf.c(1))) for nf in nfs.values()]
    c1 = c1s[0]
    spread = max(abs(c - c1) for c in c1s)
    j = list(ctrl.state_names).index(coordinate)
    return ControlUnfolding(system=ctrl, base=system, hopf=hp, normal_forms=nfs, parameter=par, value=float(hp.value),
                            omega=float(hp.omega), lam=lam, lam2=lam2, c1=c1, c1_spread=float(spread),
                            q_coordinate=complex(hp.q[j]), coordinate=coordinate, gains=gains)
